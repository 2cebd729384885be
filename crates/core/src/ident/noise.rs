//! The record's measurement noise, estimated from the record itself ([`estimate_noise`]).
//!
//! sigma comes from the second differences `d_k = y_{k+1} - 2 y_k + y_{k-1}` of the output, whose
//! noise part has the standard deviation `sqrt(6) sigma` for white noise, by the median
//! absolute deviation: `sigma = 1.4826 MAD(d) / sqrt(6)`. The MAD ignores the minority of
//! samples in transients, and at T = 8.4 ms a servo's curvature contributes only
//! `y'' T^2` (about 2e-4 rev for a 1/4 rev step) to `d_k` anyway. A quantised output that
//! rests exactly (MAD = 0) gets the quantisation noise `q / sqrt(12)` instead, with q the
//! smallest nonzero step of y in the record; the estimate is never below 1e-12 rev.
//!
//! The set-point threshold that makes a change an experiment is `max(THRESHOLD_SIGMAS sigma,
//! MIN_THRESHOLD_REV)` ([`THRESHOLD_SIGMAS`] = 10, [`MIN_THRESHOLD_REV`] = 1e-9 rev).

use super::Record;
use serde::{Deserialize, Serialize};

/// A set-point change is an experiment above this many noise standard deviations.
pub const THRESHOLD_SIGMAS: f64 = 10.0;
/// Smallest set-point change threshold, rev (noise-free records).
pub const MIN_THRESHOLD_REV: f64 = 1e-9;

/// The record's measurement noise and the set-point threshold derived from it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct NoiseEstimate {
    /// Standard deviation of the measurement noise, rev.
    pub sigma_rev: f64,
    /// Smallest nonzero step of y in the record, rev (the quantum of a quantised output).
    pub quantum_rev: f64,
    /// Smallest set-point change that makes an experiment, rev.
    pub threshold_rev: f64,
}

impl NoiseEstimate {
    /// Whether the noise is below one quantisation step (`sigma <= q`): the samples of a
    /// rest are then exact to one count, and a rest's first sample is its output.
    pub fn below_quantum(&self) -> bool {
        self.sigma_rev <= self.quantum_rev
    }
}

/// Estimates the noise of a record's output (see the module docs).
pub fn estimate_noise(record: &Record) -> NoiseEstimate {
    let y = &record.signals.y_rev;
    let mut d2: Vec<f64> = y
        .windows(3)
        .map(|w| w[2] - 2.0 * w[1] + w[0])
        .filter(|v| v.is_finite())
        .collect();
    let sigma_mad = match median(&mut d2) {
        Some(med) => {
            let mut dev: Vec<f64> = d2.iter().map(|v| (v - med).abs()).collect();
            median(&mut dev).unwrap_or(0.0) * 1.4826 / 6f64.sqrt()
        }
        None => 0.0,
    };
    let quantum_rev = y
        .windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .filter(|d| *d > 0.0 && d.is_finite())
        .fold(f64::INFINITY, f64::min);
    let quantum_rev = if quantum_rev.is_finite() {
        quantum_rev
    } else {
        0.0
    };
    let sigma_rev = sigma_mad.max(quantum_rev / 12f64.sqrt()).max(1e-12);
    NoiseEstimate {
        sigma_rev,
        quantum_rev,
        threshold_rev: (THRESHOLD_SIGMAS * sigma_rev).max(MIN_THRESHOLD_REV),
    }
}

pub(super) fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::seeded::SeededRng;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    /// A record of steps (no plant: y is a smoothed copy of r plus white noise).
    fn noisy_steps(sigma: f64, seed: u64) -> Record {
        let mut rng = SeededRng::seed_from_u64(seed);
        let normal = Normal::new(0.0, sigma).unwrap();
        let n = 2000;
        let t: Vec<f64> = (0..n).map(|i| i as f64 * 0.01).collect();
        let r: Vec<f64> = (0..n)
            .map(|i| if (i / 500) % 2 == 1 { 0.3 } else { 0.0 })
            .collect();
        let mut y = Vec::with_capacity(n);
        let mut s = 0.0;
        for &ri in &r {
            s += 0.05 * (ri - s);
            y.push(s + normal.sample(&mut rng));
        }
        Record::new(t, r, vec![0.0; n], y, "steps").unwrap()
    }

    #[test]
    fn the_noise_estimate_finds_white_noise_under_steps() {
        for sigma in [1e-4, 2e-3, 1e-2] {
            let est = estimate_noise(&noisy_steps(sigma, 3));
            assert!(
                (est.sigma_rev / sigma - 1.0).abs() < 0.1,
                "{} vs {sigma}",
                est.sigma_rev
            );
            assert!((est.threshold_rev - THRESHOLD_SIGMAS * est.sigma_rev).abs() < 1e-15);
        }
    }

    #[test]
    fn a_quantised_resting_output_gets_the_quantisation_noise() {
        let n = 100;
        let q = 1.0 / 4096.0;
        let y: Vec<f64> = (0..n).map(|i| if i < 50 { 0.0 } else { q }).collect();
        let rec = Record::new(
            (0..n).map(|i| i as f64 * 0.01).collect(),
            vec![0.0; n],
            vec![0.0; n],
            y,
            "q",
        )
        .unwrap();
        let est = estimate_noise(&rec);
        assert!((est.quantum_rev - q).abs() < 1e-15);
        assert!((est.sigma_rev - q / 12f64.sqrt()).abs() < 1e-12);
    }
}
