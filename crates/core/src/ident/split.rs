//! Splitting a record into experiments (Section 2.1.2: each set-point change is one
//! experiment, held until steady state).
//!
//! The record is cut into segments of constant set point: a new segment begins at the
//! first sample whose set point differs from the segment's first by more than the
//! threshold of the noise estimate ([`NoiseEstimate::threshold_rev`]). A
//! segment is an **experiment** when its set point differs from the previous segment's (for
//! the first segment: from the first recorded output) by more than the threshold and it
//! has at least [`MIN_EXPERIMENT_SAMPLES`] samples. A rest at the start of a record (set
//! point equal to the output, up to noise, at any absolute offset) is therefore no
//! experiment.
//!
//! Each experiment also says whether the output settled before the next change and before
//! the step, and the mean of the rest before the step (see the initial output of
//! `experiment_fit`): the samples, back from the end of the previous hold, within
//! `REST_BAND_SIGMAS sigma` (3) of its final value (the median of its last
//! [`MIN_REST_SAMPLES`]), in at most its last half, at least [`MIN_REST_SAMPLES`] (8).
//! Settled: over the segment's last quarter (at least 8 samples) the least-squares line
//! through y moves by at most `0.05 |step| + 4 sigma sqrt(12 / n)` (n samples in the window;
//! the second term is 4 standard errors of that movement under white noise of sigma).

use super::noise::{NoiseEstimate, estimate_noise, median};
use super::{IdentError, Record};
use serde::{Deserialize, Serialize};

/// Fewest samples of one experiment; shorter segments are skipped.
pub const MIN_EXPERIMENT_SAMPLES: usize = 20;
/// Settled: the final quarter moves by at most this share of the step (plus noise).
pub const SETTLED_STEP_FRACTION: f64 = 0.05;
/// Fewest samples of a rest whose mean is an experiment's initial output.
pub const MIN_REST_SAMPLES: usize = 8;
/// The rest: the samples, back from the end of the previous hold, within this many noise
/// standard deviations of its final value ...
pub const REST_BAND_SIGMAS: f64 = 3.0;
/// ... in at most this share of the hold (its last part).
pub const REST_MAX_FRACTION: f64 = 0.5;

/// One experiment of a record: samples [start, end) after a set-point change.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ExperimentSpan {
    pub start: usize,
    pub end: usize,
    pub from_rev: f64,
    pub to_rev: f64,
    /// The output settled before the next change.
    pub settled: bool,
    /// The output had settled before the step (the first segment of a record: assumed).
    pub started_at_rest: bool,
    /// The mean of the rest before the step, rev, and its number of samples (None: no
    /// previous hold, not settled, or fewer than [`MIN_REST_SAMPLES`] samples in the band).
    pub rest: Option<(f64, usize)>,
    /// The record's noise estimate.
    pub noise: NoiseEstimate,
}

/// Whether `y` has settled at its end: the least-squares line through its last quarter (at
/// least 8 samples) moves by at most `SETTLED_STEP_FRACTION scale + 4 sigma sqrt(12 / n)`.
fn settled(y: &[f64], sigma_rev: f64, scale_rev: f64) -> bool {
    let n = (y.len() / 4).max(8).min(y.len());
    if n < 3 {
        return false;
    }
    let w = &y[y.len() - n..];
    let nf = n as f64;
    let xm = (nf - 1.0) / 2.0;
    let ym = w.iter().sum::<f64>() / nf;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (i, v) in w.iter().enumerate() {
        let dx = i as f64 - xm;
        sxy += dx * (v - ym);
        sxx += dx * dx;
    }
    let movement = (sxy / sxx * (nf - 1.0)).abs();
    movement <= SETTLED_STEP_FRACTION * scale_rev.abs() + 4.0 * sigma_rev * (12.0 / nf).sqrt()
}

/// The mean of the rest at the end of a hold `y` (see the module docs): the samples back
/// from its end within `REST_BAND_SIGMAS sigma` of its final value (the median of its last
/// [`MIN_REST_SAMPLES`]), in at most its last [`REST_MAX_FRACTION`]; None when fewer than
/// [`MIN_REST_SAMPLES`].
fn rest_mean(y: &[f64], sigma_rev: f64) -> Option<(f64, usize)> {
    if y.len() < MIN_REST_SAMPLES {
        return None;
    }
    let len = ((y.len() as f64 * REST_MAX_FRACTION) as usize).clamp(MIN_REST_SAMPLES, y.len());
    let window = &y[y.len() - len..];
    let mut last = window[len - MIN_REST_SAMPLES..].to_vec();
    let reference = median(&mut last)?;
    let band = REST_BAND_SIGMAS * sigma_rev;
    let n = window
        .iter()
        .rev()
        .take_while(|v| (*v - reference).abs() <= band)
        .count();
    if n < MIN_REST_SAMPLES {
        return None;
    }
    let mean = window[len - n..].iter().sum::<f64>() / n as f64;
    mean.is_finite().then_some((mean, n))
}

/// Splits a record into experiments with its own noise estimate (see the module docs).
pub fn split_experiments(record: &Record) -> Vec<ExperimentSpan> {
    split_experiments_with(record, &estimate_noise(record))
}

/// Splits a record into experiments with the given noise estimate.
pub fn split_experiments_with(record: &Record, noise: &NoiseEstimate) -> Vec<ExperimentSpan> {
    let n = record.len();
    let thr = noise.threshold_rev;
    // Segments of constant set point (within the threshold).
    let mut segments = Vec::new();
    let mut start = 0;
    for i in 1..=n {
        if i == n || (record.signals.r_rev[i] - record.signals.r_rev[start]).abs() > thr {
            segments.push((start, i));
            start = i;
        }
    }
    let mut spans = Vec::new();
    let mut from = record.signals.y_rev.first().copied().unwrap_or(0.0);
    let mut prev: Option<(usize, usize)> = None;
    for &(s, e) in &segments {
        let to = record.signals.r_rev[s];
        let step = to - from;
        if step.abs() > thr && e - s >= MIN_EXPERIMENT_SAMPLES {
            let started_at_rest = match prev {
                None => true,
                Some((ps, pe)) => settled(&record.signals.y_rev[ps..pe], noise.sigma_rev, step),
            };
            let rest = match prev {
                Some((ps, pe)) if started_at_rest => {
                    rest_mean(&record.signals.y_rev[ps..pe], noise.sigma_rev)
                }
                _ => None,
            };
            spans.push(ExperimentSpan {
                start: s,
                end: e,
                from_rev: from,
                to_rev: to,
                settled: settled(&record.signals.y_rev[s..e], noise.sigma_rev, step),
                started_at_rest,
                rest,
                noise: *noise,
            });
        }
        from = to;
        prev = Some((s, e));
    }
    spans
}

/// The noise estimate and the experiments of a record, or the error that it has none.
pub(crate) fn experiment_spans(
    record: &Record,
) -> Result<(NoiseEstimate, Vec<ExperimentSpan>), IdentError> {
    let noise = estimate_noise(record);
    let spans = split_experiments_with(record, &noise);
    if spans.is_empty() {
        return Err(IdentError::NoExperiments {
            file: record.source.clone(),
            threshold_rev: noise.threshold_rev,
        });
    }
    Ok((noise, spans))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::seeded::SeededRng;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    #[test]
    fn settled_sees_a_ramp_and_not_the_noise() {
        let mut rng = SeededRng::seed_from_u64(1);
        let normal = Normal::new(0.0, 0.002).unwrap();
        let flat: Vec<f64> = (0..400).map(|_| 0.25 + normal.sample(&mut rng)).collect();
        assert!(settled(&flat, 0.002, 0.25));
        // Still moving by 10 % of the step over the last quarter.
        let ramp: Vec<f64> = flat
            .iter()
            .enumerate()
            .map(|(i, v)| v + 0.025 * i as f64 / 100.0)
            .collect();
        assert!(!settled(&ramp, 0.002, 0.25));
    }

    #[test]
    fn the_first_segment_counts_from_the_first_output() {
        // The record starts with the set point away from the output: an experiment.
        let n = 100;
        let rec = Record::new(
            (0..n).map(|i| i as f64 * 0.01).collect(),
            vec![0.25; n],
            vec![0.0; n],
            vec![0.0; n],
            "first",
        )
        .unwrap();
        let spans = split_experiments(&rec);
        assert_eq!(spans.len(), 1);
        assert_eq!((spans[0].from_rev, spans[0].to_rev), (0.0, 0.25));
        assert!(spans[0].started_at_rest);
    }
}
