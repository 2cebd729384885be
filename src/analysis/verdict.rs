//! The verdicts of the two robustness tests: the one place that decides them, for the CLI,
//! the app and the browser.
//!
//! Both theorems assume a stable nominal loop: Eq. (21) (Morari and Zafiriou's condition
//! |T0| l <= 1) and the CDT theorem of Eq. (22) (k_N < 1). With the IMC-PD the nominal loop
//! L0 = e^{-theta0 s} / (lambda s) is stable iff lambda > 2 theta0 / pi
//! ([`crate::model::nominal_stability_limit`]); below it, neither test says anything and the
//! verdict is [`Verdict::NominalUnstable`].
//!
//! One convention at exactly 1 for both tests: **robust iff the peak over w is < 1**. At a
//! peak of exactly 1 a member of the box sits on the stability boundary (a closed-loop pole on
//! the imaginary axis for the CDT, which is exact), so the loop is not robustly stable; the
//! lambda_min of each test is that boundary, and every lambda above it is robust.

use super::design::Peaks;
use crate::model::{PlantParams, nominal_stability_limit};
use serde::Serialize;

/// The verdict of one test at one lambda.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// The nominal loop is stable and the test's peak is < 1.
    Robust,
    /// The nominal loop is stable and the test's peak is >= 1.
    NotRobust,
    /// lambda <= 2 theta0 / pi: the nominal loop itself is unstable.
    NominalUnstable,
}

impl Verdict {
    /// The verdict of a test whose peak over w is `peak` at `lambda_s`.
    pub fn of(nominal: &PlantParams, lambda_s: f64, peak: f64) -> Self {
        if !nominal_stable(nominal, lambda_s) {
            Verdict::NominalUnstable
        } else if peak < 1.0 {
            Verdict::Robust
        } else {
            Verdict::NotRobust
        }
    }

    pub fn is_robust(self) -> bool {
        self == Verdict::Robust
    }

    /// The verdict in words, as the CLI and the app print it.
    pub fn text(self) -> &'static str {
        match self {
            Verdict::Robust => "robust",
            Verdict::NotRobust => "NOT robust",
            Verdict::NominalUnstable => "nominal loop unstable (lambda <= 2 theta0/pi)",
        }
    }
}

/// Whether the nominal IMC-PD loop is stable at `lambda_s`: lambda > 2 theta0 / pi.
pub fn nominal_stable(nominal: &PlantParams, lambda_s: f64) -> bool {
    lambda_s > nominal_stability_limit(nominal)
}

/// Both verdicts at one lambda.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Verdicts {
    pub nominal_stable: bool,
    pub disk: Verdict,
    pub cdt: Verdict,
}

impl Verdicts {
    /// The verdicts from the peaks at `lambda_s`.
    pub fn of(nominal: &PlantParams, lambda_s: f64, peaks: &Peaks) -> Self {
        Self {
            nominal_stable: nominal_stable(nominal, lambda_s),
            disk: Verdict::of(nominal, lambda_s, peaks.disk.value),
            cdt: Verdict::of(nominal, lambda_s, peaks.cdt.value),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn below_the_nominal_limit_no_test_passes() {
        let n = PlantParams::new(2.6, 0.25, 0.1);
        // 2 theta0 / pi = 0.0637
        assert_eq!(Verdict::of(&n, 0.05, 0.1), Verdict::NominalUnstable);
        assert_eq!(Verdict::of(&n, 0.07, 0.1), Verdict::Robust);
        assert_eq!(Verdict::of(&n, 0.07, 1.0), Verdict::NotRobust);
        assert_eq!(Verdict::of(&n, 0.07, 0.999_999), Verdict::Robust);
        let free = PlantParams::new(2.6, 0.25, 0.0);
        assert_eq!(Verdict::of(&free, 1e-9, 0.5), Verdict::Robust);
    }
}
