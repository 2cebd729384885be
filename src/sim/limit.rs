//! The servo's own lambda limit: the smallest IMC filter time constant at which the nonlinear
//! servo's step still settles (issue 13, "the servo hardly answers lambda").
//!
//! The robust analysis gives lambda_min of a *family* (disk test, critical direction theory):
//! below it some member of the box may be unstable. One real loop, the nonlinear servo under
//! the digital filtered IMC-PD designed on the family's nominal, has a limit of its own, found
//! here by simulation.
//!
//! # Criterion
//! A step of amplitude A from rest at 0, simulated for `duration_s`
//! ([`super::simulate_step_nonlinear`]), **settles** when it stays finite and, over the last
//! `window_s` of the record, the output stays within `band_fraction |A|` of its mean over that
//! window (default: 2 %, the settling band of [`super::metrics`]): no sustained oscillation
//! (a limit cycle) and no divergence. A response that rests with a steady-state error (the
//! friction holds it) settles.
//!
//! # Search
//! lambda is scanned downward on a logarithmic grid of `grid_points` values from
//! `lambda_hi_s` to `lambda_lo_s`; at the first value that does not settle, the interval
//! between it and the grid value above (which settled) is bisected in log lambda until the
//! two ends differ by less than the factor `1 + rel_tol`. The limit is the bracket's upper
//! end: the smallest lambda found that settles, with every grid value above it settling too.
//! Where the step at `lambda_hi_s` already fails, or every value down to `lambda_lo_s`
//! settles, the result says so ([`ServoLambdaLimit`]).

use super::servo::ServoParams;
use super::{SimError, simulate_step_nonlinear};
use crate::model::{ImcPd, PlantParams};
use serde::{Deserialize, Serialize};

/// The options of the search (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LambdaLimitOptions {
    /// Simulated time of each step, s.
    pub duration_s: f64,
    /// The final part of the record the criterion looks at, s.
    pub window_s: f64,
    /// Half-width of the settling band, relative to |A|.
    pub band_fraction: f64,
    /// Top of the scan, s (the paper's lambda = 0.265 by default).
    pub lambda_hi_s: f64,
    /// Bottom of the scan, s.
    pub lambda_lo_s: f64,
    /// Grid values of the downward scan (at least 2).
    pub grid_points: usize,
    /// Relative width at which the bisection stops.
    pub rel_tol: f64,
}

impl Default for LambdaLimitOptions {
    fn default() -> Self {
        Self {
            duration_s: 8.0,
            window_s: 2.0,
            band_fraction: 0.02,
            lambda_hi_s: 0.265,
            lambda_lo_s: 0.005,
            grid_points: 40,
            rel_tol: 1e-3,
        }
    }
}

/// Errors of the search.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LambdaLimitError {
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error(
        "lambda limit options: need 0 < lambda_lo_s < lambda_hi_s, 0 < window_s < duration_s, \
         band_fraction > 0, 0 < rel_tol < 1 and grid_points in 2..=10000 (got {0})"
    )]
    BadOptions(String),
}

/// How one step ended (the criterion of the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Settling {
    /// Within the band over the final window; `peak_to_peak_rev` is the window's spread.
    Settles { peak_to_peak_rev: f64 },
    /// Outside the band over the final window (a sustained oscillation or a drift).
    Oscillates { peak_to_peak_rev: f64 },
    /// The simulation diverged (non-finite output).
    Diverges,
}

impl Settling {
    pub fn settles(&self) -> bool {
        matches!(self, Settling::Settles { .. })
    }
}

/// The result of [`servo_lambda_limit`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum ServoLambdaLimit {
    /// The step settles at `lambda_s` and above (on the scan's grid) and fails at
    /// `fails_at_s` (< lambda_s, within the factor 1 + rel_tol).
    Limit {
        lambda_s: f64,
        fails_at_s: f64,
        failure: Settling,
    },
    /// Every lambda of the scan settles, down to `lowest_s`: the limit is below it.
    BelowScan { lowest_s: f64 },
    /// The step already fails at the top of the scan.
    FailsAtTop { lambda_s: f64, failure: Settling },
}

impl ServoLambdaLimit {
    /// The limit in seconds where the scan found one.
    pub fn lambda_s(&self) -> Option<f64> {
        match *self {
            ServoLambdaLimit::Limit { lambda_s, .. } => Some(lambda_s),
            _ => None,
        }
    }
}

impl LambdaLimitOptions {
    fn validate(&self) -> Result<(), LambdaLimitError> {
        let ok = self.lambda_lo_s.is_finite()
            && self.lambda_hi_s.is_finite()
            && self.lambda_lo_s > 0.0
            && self.lambda_lo_s < self.lambda_hi_s
            && self.window_s.is_finite()
            && self.duration_s.is_finite()
            && self.window_s > 0.0
            && self.window_s < self.duration_s
            && self.band_fraction.is_finite()
            && self.band_fraction > 0.0
            && self.rel_tol.is_finite()
            && self.rel_tol > 0.0
            && self.rel_tol < 1.0
            && (2..=10_000).contains(&self.grid_points);
        if ok {
            Ok(())
        } else {
            Err(LambdaLimitError::BadOptions(format!("{self:?}")))
        }
    }
}

/// Whether the step of `amplitude_rev` under the IMC-PD with `lambda_s` designed on `nominal`
/// settles (see the module docs).
pub fn step_settling(
    servo: &ServoParams,
    nominal: &PlantParams,
    lambda_s: f64,
    amplitude_rev: f64,
    options: &LambdaLimitOptions,
) -> Result<Settling, LambdaLimitError> {
    options.validate()?;
    let c = ImcPd::design(nominal, lambda_s)
        .map_err(|e| LambdaLimitError::Sim(SimError::BadController(e.to_string())))?;
    let resp = match simulate_step_nonlinear(servo, &c, amplitude_rev, options.duration_s, 0) {
        Ok(r) => r,
        Err(SimError::NonFinite) => return Ok(Settling::Diverges),
        Err(e) => return Err(e.into()),
    };
    let s = &resp.signals;
    let t_from = options.duration_s - options.window_s;
    let window: Vec<f64> = s
        .t_s
        .iter()
        .zip(&s.y_rev)
        .filter(|(t, _)| **t >= t_from)
        .map(|(_, y)| *y)
        .collect();
    if window.is_empty() || window.iter().any(|y| !y.is_finite()) {
        return Ok(Settling::Diverges);
    }
    let mean = window.iter().sum::<f64>() / window.len() as f64;
    let (lo, hi) = window
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &y| {
            (lo.min(y), hi.max(y))
        });
    let band = options.band_fraction * amplitude_rev.abs();
    let peak_to_peak_rev = hi - lo;
    if hi - mean <= band && mean - lo <= band {
        Ok(Settling::Settles { peak_to_peak_rev })
    } else {
        Ok(Settling::Oscillates { peak_to_peak_rev })
    }
}

/// The smallest lambda at which the servo's step of `amplitude_rev` still settles (see the
/// module docs for the criterion and the search), the IMC-PD designed on `nominal`.
pub fn servo_lambda_limit(
    servo: &ServoParams,
    nominal: &PlantParams,
    amplitude_rev: f64,
    options: &LambdaLimitOptions,
) -> Result<ServoLambdaLimit, LambdaLimitError> {
    options.validate()?;
    let check = |lambda_s: f64| step_settling(servo, nominal, lambda_s, amplitude_rev, options);
    let top = check(options.lambda_hi_s)?;
    if !top.settles() {
        return Ok(ServoLambdaLimit::FailsAtTop {
            lambda_s: options.lambda_hi_s,
            failure: top,
        });
    }
    let (l_hi, l_lo) = (options.lambda_hi_s.ln(), options.lambda_lo_s.ln());
    let n = options.grid_points;
    let mut passing = l_hi;
    for i in 1..n {
        let l = l_hi + (l_lo - l_hi) * i as f64 / (n - 1) as f64;
        let result = check(l.exp())?;
        if result.settles() {
            passing = l;
            continue;
        }
        // Bisection between the failing l and the passing value above it.
        let mut failure = result;
        let (good, bad) = crate::bisection::boundary(
            passing,
            l,
            crate::bisection::Midpoint::Arithmetic,
            |good, bad| good - bad <= options.rel_tol.ln_1p(),
            |mid| {
                let r = check(mid.exp())?;
                let settles = r.settles();
                if !settles {
                    failure = r;
                }
                Ok::<bool, LambdaLimitError>(settles)
            },
        )?;
        return Ok(ServoLambdaLimit::Limit {
            lambda_s: good.exp(),
            fails_at_s: bad.exp(),
            failure,
        });
    }
    Ok(ServoLambdaLimit::BelowScan {
        lowest_s: options.lambda_lo_s,
    })
}

/// The amplitudes of Fig. 7 (and of the servo's lambda limit table), rev.
pub const FIG7_AMPLITUDES_REV: [f64; 3] = [0.25, 0.5, 1.0];

/// One row of [`servo_limit_table`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ServoLimitRow {
    pub amplitude_rev: f64,
    pub limit: ServoLambdaLimit,
}

/// The servo's lambda limit at each of `amplitudes_rev` (for the step view and the CLI's
/// `servo-limit`): [`servo_lambda_limit`] per amplitude.
pub fn servo_limit_table(
    servo: &ServoParams,
    nominal: &PlantParams,
    amplitudes_rev: &[f64],
    options: &LambdaLimitOptions,
) -> Result<Vec<ServoLimitRow>, LambdaLimitError> {
    amplitudes_rev
        .iter()
        .map(|&a| {
            Ok(ServoLimitRow {
                amplitude_rev: a,
                limit: servo_lambda_limit(servo, nominal, a, options)?,
            })
        })
        .collect()
}

/// The stability limit of one linear plant `q` under the ideal IMC-PD designed on `nominal`:
/// the loop L(s; lambda) = q(s) c(s) scales as 1/lambda, so the loop is stable for lambda
/// above `max |q(jw) c(jw; lambda = 1)|` over the phase crossovers w of q c, and this is that
/// maximum (0 for a delay-free q, stable for every lambda). Applied to
/// [`ServoParams::small_signal_plant`], it is the limit the servo would have if it were its
/// own small-signal linearisation.
pub fn linear_lambda_limit(q: &PlantParams, nominal: &PlantParams) -> Result<f64, SimError> {
    nominal
        .validate()
        .map_err(|e| SimError::BadPlant(e.to_string()))?;
    q.validate()
        .map_err(|e| SimError::BadPlant(e.to_string()))?;
    let limit = crate::analysis::member_lambda_limit(q, nominal);
    if limit.is_finite() {
        Ok(limit)
    } else {
        Err(SimError::BadPlant(format!(
            "the stability limit of K = {} under the IMC-PD designed on K0 = {} is beyond the \
             largest number (K/K0 = {:e})",
            q.k,
            nominal.k,
            q.k / nominal.k
        )))
    }
}

/// The steps of Fig. 7: the servo under the IMC-PD with `lambda_s` designed on `nominal`, one
/// step of `duration_s` per amplitude of [`FIG7_AMPLITUDES_REV`] (seed 0).
pub fn fig7_steps(
    servo: &ServoParams,
    nominal: &PlantParams,
    lambda_s: f64,
    duration_s: f64,
) -> Result<Vec<super::StepResponse>, SimError> {
    let c = ImcPd::design(nominal, lambda_s).map_err(|e| SimError::BadController(e.to_string()))?;
    FIG7_AMPLITUDES_REV
        .iter()
        .map(|&a| simulate_step_nonlinear(servo, &c, a, duration_s, 0))
        .collect()
}
