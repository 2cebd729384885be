//! The verdicts of the two robustness tests: the one place that decides them, for the CLI,
//! the app and the browser.
//!
//! Both theorems assume a stable nominal loop: Eq. (21) (Morari and Zafiriou's condition
//! |T0| l <= 1) and the CDT theorem of Eq. (22) (k_N < 1). With the IMC-PD the nominal loop
//! L0 = e^{-theta0 s} / (lambda s) is stable iff lambda > 2 theta0 / pi
//! ([`crate::model::nominal_stability_limit`]); below it, neither test says anything and the
//! verdict is [`Verdict::NominalUnstable`].
//!
//! **A test holds at lambda iff the nominal loop is stable and lambda > lambda_min of that
//! test.** lambda_min comes from exact events, not from a frequency grid
//! ([`crate::analysis::design`], [`crate::analysis::stability_limit`]): for the CDT it is the
//! largest first-crossover reach over the box, and a member is unstable exactly for lambda
//! below its own reach, so the set of failing lambda is (0, lambda_min]; for the disk test it
//! is the largest lambda of the failing bands [lambda_1(w), lambda_2(w)]. The peaks the design
//! search reports include the frequencies of those events, so a peak is >= 1 exactly where the
//! verdict fails. At lambda = lambda_min a member sits on the stability boundary (a pole on the
//! imaginary axis), so the loop is not robustly stable there: lambda_min itself fails.

use super::design::LambdaMin;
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
    /// The verdict of a test whose smallest robust lambda is `lambda_min` at `lambda_s`.
    pub fn of(nominal: &PlantParams, lambda_s: f64, lambda_min: &LambdaMin) -> Self {
        if !nominal_stable(nominal, lambda_s) {
            Verdict::NominalUnstable
        } else if lambda_min.lambda_s().is_some_and(|m| lambda_s > m) {
            Verdict::Robust
        } else {
            Verdict::NotRobust
        }
    }

    pub fn is_robust(self) -> bool {
        self == Verdict::Robust
    }

    /// The verdict in words, as the CLI and the app print it. Why the nominal loop is
    /// unstable depends on the design (the IMC-PD's lambda <= 2 theta0/pi, a free
    /// controller's gains): the design's lines say it.
    pub fn text(self) -> &'static str {
        match self {
            Verdict::Robust => "robust",
            Verdict::NotRobust => "NOT robust",
            Verdict::NominalUnstable => "nominal loop unstable",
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
    /// The verdicts at `lambda_s` from both tests' lambda_min.
    pub fn of(nominal: &PlantParams, lambda_s: f64, disk: &LambdaMin, cdt: &LambdaMin) -> Self {
        Self {
            nominal_stable: nominal_stable(nominal, lambda_s),
            disk: Verdict::of(nominal, lambda_s, disk),
            cdt: Verdict::of(nominal, lambda_s, cdt),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn below_the_nominal_limit_no_test_passes() {
        let n = PlantParams::new(2.6, 0.25, 0.1).unwrap();
        // 2 theta0 / pi = 0.0637
        let at = |m: f64| LambdaMin::Frequency {
            lambda_s: m,
            omega_rad_s: 10.0,
        };
        assert_eq!(Verdict::of(&n, 0.05, &at(0.01)), Verdict::NominalUnstable);
        assert_eq!(Verdict::of(&n, 0.07, &at(0.065)), Verdict::Robust);
        assert_eq!(Verdict::of(&n, 0.07, &at(0.07)), Verdict::NotRobust);
        assert_eq!(Verdict::of(&n, 0.07, &at(0.08)), Verdict::NotRobust);
        let none = LambdaMin::NoLambda {
            reason: super::super::design::NoLambdaReason::GainSpread { l_zero: 1.2 },
        };
        assert_eq!(Verdict::of(&n, 100.0, &none), Verdict::NotRobust);
        let free = PlantParams::new(2.6, 0.25, 0.0).unwrap();
        let limit = LambdaMin::NominalLimit { lambda_s: 0.0 };
        assert_eq!(Verdict::of(&free, 1e-9, &limit), Verdict::Robust);
    }
}
