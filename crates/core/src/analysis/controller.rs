//! What the analysis needs of any PD, PI or PID controller C ([`Controller`]): the continuous
//! phase of the loop it makes with a member, its magnitude and gain crossovers.
//!
//! # The continuous phase
//! j C(jw) = N(jw) / (w (1 + j w Tf)), N(s) = (Kp Tf + Kd) s^2 + (Kp + Ki Tf) s + Ki, so
//! psi(w) = arg N(jw) - atan(w Tf), with arg N(jw) the sum
//! over N's roots z of arg(jw - z), each continuous in w unless z lies on the imaginary axis
//! (then L passes through 0 at |z| and its phase jumps by pi there: a crossing of the negative
//! real axis at x = 0, which no finite gain reaches). psi is fixed to the principal value of
//! arg(j C) at low frequency. The loop of member q then has the continuous phase
//! Phi(w, q) = psi(w) - pi - atan(w tau) - w theta, and |L| = K |N(jw)| / (w^2 |1 + j w Tf|
//! |1 + j w tau|).

use crate::model::{Controller, PlantParams};
use num_complex::Complex64;
use std::f64::consts::{FRAC_PI_2, PI, TAU};

/// The continuous phase psi(w) of j C(jw) (module docs), from N's roots.
#[derive(Debug, Clone)]
pub struct LoopPhase {
    /// arg of N's leading coefficient (0 or pi), plus the 2 pi offset that makes psi the
    /// principal value at low frequency.
    offset: f64,
    roots: Vec<Complex64>,
    tf_s: f64,
}

/// arg(jw - z), continuous in w for Re z != 0.
fn root_arg(z: Complex64, w: f64) -> f64 {
    let (x, y) = (-z.re, w - z.im);
    if x > 0.0 {
        (y / x).atan()
    } else if x < 0.0 {
        PI - (y / -x).atan()
    } else if y > 0.0 {
        FRAC_PI_2
    } else if y < 0.0 {
        -FRAC_PI_2
    } else {
        0.0
    }
}

impl LoopPhase {
    pub fn new(c: &Controller) -> Self {
        let (lead, roots) = c.numerator_roots();
        let mut phase = Self {
            offset: lead,
            roots,
            tf_s: c.tf_s(),
        };
        // Fix the 2 pi offset at a frequency below every time scale of the controller.
        let slow = c
            .time_scales_s()
            .into_iter()
            .fold(1e-300_f64, f64::max)
            .max(1e-300);
        let w_ref = 1e-6 / slow;
        let w_ref = if w_ref.is_finite() { w_ref } else { 1e-6 };
        let principal = (c.numerator_at(w_ref) / Complex64::new(1.0, w_ref * c.tf_s())).arg();
        let raw = phase.psi(w_ref);
        phase.offset -= TAU * ((raw - principal) / TAU).round();
        phase
    }

    /// psi(w) = arg N(jw) - atan(w Tf), continuous in w.
    pub fn psi(&self, omega_rad_s: f64) -> f64 {
        let w = omega_rad_s;
        self.offset + self.roots.iter().map(|&z| root_arg(z, w)).sum::<f64>()
            - (w * self.tf_s).atan()
    }

    /// dpsi/dw.
    pub fn psi_slope(&self, omega_rad_s: f64) -> f64 {
        let w = omega_rad_s;
        let mut d = -self.tf_s / (1.0 + (w * self.tf_s).powi(2));
        for z in &self.roots {
            let den = z.re * z.re + (w - z.im).powi(2);
            if den > 0.0 {
                d += -z.re / den;
            }
        }
        d
    }

    /// A frequency above which dpsi/dw < `slope` > 0 for every w: each root adds at most
    /// |Re z| / (w - |z|)^2 beyond |z|.
    pub fn slope_below_from(&self, slope: f64) -> f64 {
        let n = self.roots.len().max(1) as f64;
        self.roots
            .iter()
            .map(|z| z.norm() + (n * z.re.abs() / slope).sqrt() * 1.0001)
            .fold(0.0, f64::max)
    }

    /// N's roots (the controller's zeros, and 0 for a controller without Ki).
    pub fn roots(&self) -> &[Complex64] {
        &self.roots
    }
}

/// The loop's continuous phase h(w; q) + pi = psi(w) - atan(w tau) - w theta: a member's loop
/// crosses the negative real axis where h = -2 pi k, k an integer.
pub fn phase_residual(phase: &LoopPhase, q: &PlantParams, omega_rad_s: f64) -> f64 {
    let w = omega_rad_s;
    phase.psi(w) - (w * q.tau()).atan() - w * q.theta()
}

/// |L(jw, q)| = K |N(jw)| / (w^2 |1 + j w Tf| |1 + j w tau|).
pub fn loop_magnitude(c: &Controller, q: &PlantParams, omega_rad_s: f64) -> f64 {
    q.k() * plant_free_magnitude(c, omega_rad_s) / (omega_rad_s * q.tau()).hypot(1.0)
}

/// The frequencies in [`lo`, `hi`] where member `q`'s |L(jw, q)| crosses 1 (its gain
/// crossovers), ascending: the sign changes of |L| - 1 on a geometric scan of `per_decade`
/// points a decade, each a root to machine precision ([`crate::numerics::bisection::root`]). |L| need
/// not fall monotonically (a PID's lead may lift it again), so every change the scan sees
/// counts; two crossings closer than the scan's step are missed.
pub fn gain_crossovers_rad_s(
    c: &Controller,
    q: &PlantParams,
    [lo, hi]: [f64; 2],
    per_decade: f64,
) -> Vec<f64> {
    let excess = |w: f64| loop_magnitude(c, q, w) - 1.0;
    let grid = crate::numerics::grid::log_grid(lo, hi, per_decade);
    let mut out = Vec::new();
    let mut prev = (grid[0], excess(grid[0]));
    for &w in &grid[1..] {
        let v = excess(w);
        if (prev.1 > 0.0) != (v > 0.0) {
            let m = crate::numerics::bisection::Midpoint::Geometric;
            out.push(crate::numerics::bisection::root(
                excess, prev.0, w, prev.1, m,
            ));
        }
        prev = (w, v);
    }
    out
}

/// |G(jw)| = |C(jw)| / w = |N(jw)| / (w^2 |1 + j w Tf|).
pub fn plant_free_magnitude(c: &Controller, omega_rad_s: f64) -> f64 {
    let w = omega_rad_s;
    c.numerator_at(w).norm() / (w * w * (w * c.tf_s()).hypot(1.0))
}

/// L(jw, q) = C(jw) p(jw, q).
pub fn loop_response(c: &Controller, q: &PlantParams, omega_rad_s: f64) -> Complex64 {
    c.freq_response(omega_rad_s) * q.freq_response(omega_rad_s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_phase_is_continuous_and_matches_the_response() {
        for c in [
            Controller::pd(1.4, 0.37, 0.0).unwrap(),
            Controller::pi(2.0, 3.0).unwrap(),
            Controller::pid(1.0, 0.4, 0.3, 0.01).unwrap(),
            Controller::pid(0.05, 4.0, 1.0, 0.02).unwrap(),
            Controller::pid(0.01, 4.0, 1.0, 0.0).unwrap(),
        ] {
            let phase = LoopPhase::new(&c);
            let mut prev = phase.psi(1e-4);
            for i in 1..4000 {
                let w = 1e-4 * 10f64.powf(i as f64 / 500.0);
                let psi = phase.psi(w);
                let jc = Complex64::new(0.0, 1.0) * c.freq_response(w);
                let d = (psi - jc.arg()).rem_euclid(TAU);
                assert!(d.min(TAU - d) < 1e-9, "{c:?} at {w}: {psi} vs {}", jc.arg());
                // A lightly damped zero turns the phase by up to pi quickly; a 2 pi jump is a
                // wrapping error.
                assert!((psi - prev).abs() < 3.0, "{c:?} jumps at {w}");
                prev = psi;
            }
        }
    }
}
