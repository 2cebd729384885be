//! The servo's own lambda limit: the smallest IMC filter time constant at which the nonlinear
//! servo's step still settles (the servo hardly answers lambda).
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
//!
//! # Slices and cancellation
//! [`LambdaLimitSearch`] runs that search one step simulation at a time, and
//! [`ServoLimitRunner`] the table over the amplitudes, checking a [`CancelToken`] before each
//! simulation (a few milliseconds): a worker thread ends soon after a cancel, and a frame loop
//! without threads (the browser) spreads the search over frames.

use super::servo::ServoParams;
use super::{PlantReason, SimError, simulate_step_nonlinear};
use crate::cancel::{CancelToken, Cancelled};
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
    /// Stopped by its [`CancelToken`] before the search ended.
    #[error("cancelled")]
    Cancelled,
}

impl From<Cancelled> for LambdaLimitError {
    fn from(_: Cancelled) -> Self {
        LambdaLimitError::Cancelled
    }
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
        .map_err(|e| LambdaLimitError::Sim(SimError::BadController(e)))?;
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
    let mut search = LambdaLimitSearch::new(*servo, *nominal, amplitude_rev, *options);
    while !search.is_done() {
        search.step();
    }
    search
        .take_result()
        .unwrap_or(Err(LambdaLimitError::Cancelled))
}

/// Where [`LambdaLimitSearch`] stands (lambda as its natural logarithm).
#[derive(Debug, Clone, Copy, PartialEq)]
enum SearchStage {
    /// The step at the top of the scan.
    Top,
    /// The grid value `index` of the scan, below `passing` (the last value that settled).
    Scan {
        index: usize,
        passing: f64,
    },
    /// Bisection between `good` (settles) and `bad` (fails with `failure`).
    Bisect {
        good: f64,
        bad: f64,
        failure: Settling,
    },
    Done,
}

/// The search of [`servo_lambda_limit`] in slices of work: one step simulation per
/// [`LambdaLimitSearch::step`] (a GUI frame loop, the web build without threads, a worker that
/// checks a cancel token between simulations). Gives the same result as
/// [`servo_lambda_limit`].
#[derive(Debug, Clone)]
pub struct LambdaLimitSearch {
    servo: ServoParams,
    nominal: PlantParams,
    amplitude_rev: f64,
    options: LambdaLimitOptions,
    stage: SearchStage,
    result: Option<Result<ServoLambdaLimit, LambdaLimitError>>,
    simulations: usize,
}

impl LambdaLimitSearch {
    pub fn new(
        servo: ServoParams,
        nominal: PlantParams,
        amplitude_rev: f64,
        options: LambdaLimitOptions,
    ) -> Self {
        let (stage, result) = match options.validate() {
            Ok(()) => (SearchStage::Top, None),
            Err(e) => (SearchStage::Done, Some(Err(e))),
        };
        Self {
            servo,
            nominal,
            amplitude_rev,
            options,
            stage,
            result,
            simulations: 0,
        }
    }

    pub fn is_done(&self) -> bool {
        self.stage == SearchStage::Done
    }

    /// The step simulations run so far.
    pub fn simulations(&self) -> usize {
        self.simulations
    }

    /// About how many simulations the search takes: the scan's grid and the bisection of
    /// one grid interval (the scan ends earlier where the step fails higher up).
    pub fn expected_simulations(&self) -> usize {
        let o = &self.options;
        let interval = (o.lambda_hi_s / o.lambda_lo_s).ln() / (o.grid_points.max(2) - 1) as f64;
        let bisections = (interval / o.rel_tol.ln_1p()).log2().ceil().max(0.0) as usize;
        o.grid_points + bisections
    }

    /// The result once done (taken: None afterwards).
    pub fn take_result(&mut self) -> Option<Result<ServoLambdaLimit, LambdaLimitError>> {
        self.result.take()
    }

    /// Ends the search with `result`.
    fn finish(&mut self, result: Result<ServoLambdaLimit, LambdaLimitError>) {
        self.stage = SearchStage::Done;
        self.result = Some(result);
    }

    fn check(&mut self, lambda_s: f64) -> Result<Settling, LambdaLimitError> {
        self.simulations += 1;
        step_settling(
            &self.servo,
            &self.nominal,
            lambda_s,
            self.amplitude_rev,
            &self.options,
        )
    }

    /// The bisection goes on while its ends differ by the factor 1 + rel_tol or more.
    fn bisect_or_finish(&mut self, good: f64, bad: f64, failure: Settling) {
        if good - bad > self.options.rel_tol.ln_1p() {
            self.stage = SearchStage::Bisect { good, bad, failure };
        } else {
            self.finish(Ok(ServoLambdaLimit::Limit {
                lambda_s: good.exp(),
                fails_at_s: bad.exp(),
                failure,
            }));
        }
    }

    /// Runs one step simulation of the search (nothing once done).
    pub fn step(&mut self) {
        let o = self.options;
        let (l_hi, l_lo) = (o.lambda_hi_s.ln(), o.lambda_lo_s.ln());
        match self.stage {
            SearchStage::Done => {}
            SearchStage::Top => match self.check(o.lambda_hi_s) {
                Err(e) => self.finish(Err(e)),
                Ok(top) if !top.settles() => self.finish(Ok(ServoLambdaLimit::FailsAtTop {
                    lambda_s: o.lambda_hi_s,
                    failure: top,
                })),
                Ok(_) => {
                    self.stage = SearchStage::Scan {
                        index: 1,
                        passing: l_hi,
                    }
                }
            },
            SearchStage::Scan { index, passing } => {
                let n = o.grid_points;
                let l = l_hi + (l_lo - l_hi) * index as f64 / (n - 1) as f64;
                match self.check(l.exp()) {
                    Err(e) => self.finish(Err(e)),
                    Ok(r) if r.settles() => {
                        if index + 1 < n {
                            self.stage = SearchStage::Scan {
                                index: index + 1,
                                passing: l,
                            };
                        } else {
                            self.finish(Ok(ServoLambdaLimit::BelowScan {
                                lowest_s: o.lambda_lo_s,
                            }));
                        }
                    }
                    // Bisection between the failing l and the passing value above it.
                    Ok(r) => self.bisect_or_finish(passing, l, r),
                }
            }
            // One halving per step (the search is resumable between simulations, so it keeps
            // its own ends rather than running bisection::boundary's loop).
            SearchStage::Bisect { good, bad, failure } => {
                let mid = crate::numerics::bisection::Midpoint::Arithmetic.of(good, bad);
                match self.check(mid.exp()) {
                    Err(e) => self.finish(Err(e)),
                    Ok(r) if r.settles() => self.bisect_or_finish(mid, bad, failure),
                    Ok(r) => self.bisect_or_finish(good, mid, r),
                }
            }
        }
    }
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
    let mut runner = ServoLimitRunner::new(*servo, *nominal, amplitudes_rev, *options);
    while !runner.is_done() {
        runner.step();
    }
    runner
        .take_result()
        .unwrap_or(Err(LambdaLimitError::Cancelled))
}

/// [`servo_limit_table`] in slices of work, one step simulation per
/// [`ServoLimitRunner::step`], that stops at a [`CancelToken`]; it reports which amplitude
/// it searches and its progress. Gives the same result as [`servo_limit_table`].
#[derive(Debug, Clone)]
pub struct ServoLimitRunner {
    servo: ServoParams,
    nominal: PlantParams,
    amplitudes_rev: Vec<f64>,
    options: LambdaLimitOptions,
    cancel: CancelToken,
    /// The search of amplitude `rows.len()`, while there is one.
    search: Option<LambdaLimitSearch>,
    rows: Vec<ServoLimitRow>,
    result: Option<Result<Vec<ServoLimitRow>, LambdaLimitError>>,
    done: bool,
}

impl ServoLimitRunner {
    pub fn new(
        servo: ServoParams,
        nominal: PlantParams,
        amplitudes_rev: &[f64],
        options: LambdaLimitOptions,
    ) -> Self {
        let mut runner = Self {
            servo,
            nominal,
            amplitudes_rev: amplitudes_rev.to_vec(),
            options,
            cancel: CancelToken::new(),
            search: None,
            rows: Vec::new(),
            result: None,
            done: false,
        };
        runner.next_search();
        runner
    }

    /// The runner stops at `cancel`: the step after the request ends it with
    /// [`LambdaLimitError::Cancelled`].
    pub fn with_cancel(mut self, cancel: CancelToken) -> Self {
        self.cancel = cancel;
        self
    }

    /// Starts the next amplitude's search, or ends with the rows.
    fn next_search(&mut self) {
        match self.amplitudes_rev.get(self.rows.len()) {
            Some(&a) => {
                self.search = Some(LambdaLimitSearch::new(
                    self.servo,
                    self.nominal,
                    a,
                    self.options,
                ))
            }
            None => {
                let rows = std::mem::take(&mut self.rows);
                self.finish(Ok(rows));
            }
        }
    }

    fn finish(&mut self, result: Result<Vec<ServoLimitRow>, LambdaLimitError>) {
        self.search = None;
        self.done = true;
        self.result = Some(result);
    }

    /// Runs one step simulation (nothing once done).
    pub fn step(&mut self) {
        if self.done {
            return;
        }
        if self.cancel.is_cancelled() {
            self.finish(Err(LambdaLimitError::Cancelled));
            return;
        }
        let Some(search) = self.search.as_mut() else {
            return;
        };
        search.step();
        if !search.is_done() {
            return;
        }
        match search.take_result() {
            Some(Ok(limit)) => {
                let amplitude_rev = self.amplitudes_rev[self.rows.len()];
                self.rows.push(ServoLimitRow {
                    amplitude_rev,
                    limit,
                });
                self.next_search();
            }
            Some(Err(e)) => self.finish(Err(e)),
            None => self.finish(Err(LambdaLimitError::Cancelled)),
        }
    }

    pub fn is_done(&self) -> bool {
        self.done
    }

    /// The amplitude searched now: its index and the number of amplitudes (the index equals
    /// the number once done).
    pub fn amplitude(&self) -> (usize, usize) {
        let n = self.amplitudes_rev.len();
        if self.done {
            (n, n)
        } else {
            (self.rows.len(), n)
        }
    }

    /// Progress in [0, 1]: the amplitudes done, and the share of the current amplitude's
    /// expected simulations run (at most 1); never decreasing, 1 once done.
    pub fn progress(&self) -> f64 {
        let n = self.amplitudes_rev.len().max(1) as f64;
        if self.done {
            return 1.0;
        }
        let within = self.search.as_ref().map_or(0.0, |s| {
            (s.simulations() as f64 / s.expected_simulations().max(1) as f64).min(1.0)
        });
        ((self.rows.len() as f64 + within) / n).min(1.0)
    }

    /// The rows once done (taken: None afterwards).
    pub fn take_result(&mut self) -> Option<Result<Vec<ServoLimitRow>, LambdaLimitError>> {
        self.result.take()
    }
}

/// The stability limit of one linear plant `q` under the ideal IMC-PD designed on `nominal`:
/// the loop L(s; lambda) = q(s) c(s) scales as 1/lambda, so the loop is stable for lambda
/// above `max |q(jw) c(jw; lambda = 1)|` over the phase crossovers w of q c, and this is that
/// maximum (0 for a delay-free q, stable for every lambda). Applied to
/// [`ServoParams::small_signal_plant`], it is the limit the servo would have if it were its
/// own small-signal linearisation.
pub fn linear_lambda_limit(q: &PlantParams, nominal: &PlantParams) -> Result<f64, SimError> {
    let limit = crate::analysis::member_lambda_limit(q, nominal);
    if limit.is_finite() {
        Ok(limit)
    } else {
        Err(SimError::BadPlant(PlantReason::LimitOverflow {
            k: q.k(),
            k0: nominal.k(),
        }))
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
    let c = ImcPd::design(nominal, lambda_s).map_err(SimError::BadController)?;
    FIG7_AMPLITUDES_REV
        .iter()
        .map(|&a| simulate_step_nonlinear(servo, &c, a, duration_s, 0))
        .collect()
}
