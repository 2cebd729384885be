//! The least-squares fit of K, tau, theta to one experiment (Section 2.1.3, Eqs. 2-5).
//!
//! # Model output
//! Eq. (2) is the convolution of the plant's impulse response with the input; Eq. (3)
//! approximates it by a rectangle rule. Here the convolution is evaluated exactly for the
//! input the plant actually received, the recorded u held by the ZOH: the plant
//! `K e^{-theta s}/(s (tau s + 1))` in the state form `y' = v`, `tau v' = -v + K u(t - theta)`
//! is propagated exactly over each sub-interval on which the delayed input is constant.
//! With `theta = d T + phi`, `0 <= phi < T`, the interval [nT, (n+1)T) sees `u_{n-d-1}` for
//! the first `phi` seconds and `u_{n-d}` for the remaining `T - phi`; over a length h with a
//! constant input w, with `a = e^{-h/tau}`:
//!
//! ```text
//! v(h) = a v + (1 - a) K w
//! y(h) = y + tau (1 - a) v + K w (h - tau (1 - a))
//! ```
//!
//! The output is therefore a smooth (C1) function of theta, also across whole samples, so
//! the fit reaches sub-sample delays.
//!
//! # Initial state
//! The experiment's initial output is not fitted where the record gives it
//! ([`InitialOutput`], chosen by `ident::fit_span`):
//! * **rest mean**: the step follows a settled rest (the end of the previous hold, see
//!   `ident`'s "Initial output"). The model runs, from rest, over the recorded inputs before
//!   the experiment (`u_before`, as many samples as the experiment has and at least the
//!   rest, or back to the record's start), so that the velocity at the step is the one those
//!   inputs give (a linear plant's velocity depends only on its input history, forgotten
//!   with `e^{-t/tau}`) and the delay feeds the pre-step inputs during the first `theta`
//!   seconds; its offset is fixed ([`Anchor`]) so that its mean over the rest's samples is
//!   the rest's measured mean. Pinning `y_0` to one noisy sample instead shifts the model
//!   by that sample's noise and biases the fit (theta by +5 % at a noise of 0.002 rev on a
//!   1/4 rev step); anchoring at the rest's mean of many samples does not, and the model's
//!   own movement over the rest (the loop's noise-driven wander, a residual oscillation) is
//!   not taken for an offset (pinning the output at the step to the rest's mean biased K by
//!   -0.08 %, 8 standard errors, at 0.002 rev). Without the history, the residual
//!   oscillation of a step held 4 s under a lightly damped loop biases theta by +1.6 % to
//!   +4.7 % (the rig-like records of `tests/core/ident_rig.rs`).
//! * **first sample**: a record whose noise is below one quantisation step (a simulation
//!   without noise): the samples are exact to one count, the first one is the output at the
//!   step (the plant has not yet reacted), and the model starts from rest with zero input
//!   before. This is the fit of the servo's calibration (`campaign`): on the nonlinear
//!   servo the input before the step (a steady error inside the dead zone, a transient that
//!   friction shaped) does not drive the plant as the linear model says, and running the
//!   model over it moves the campaign's members (K +0.2 %, theta -0.8 % at 1/8 rev); a
//!   rest's mean lags the output of a servo still creeping at the end of a hold.
//! * **fitted**: no settled rest before the step in a noisy record (the record starts with
//!   the step, or the previous hold is too short or not settled): `y_0` is a free fourth
//!   parameter, the model run over the history as for the rest mean. On the simulated
//!   servo a free offset absorbs the mismatch of the breakaway (dead zone, friction,
//!   backlash): theta 9-20 % longer, K 1-3 % lower than pinned.
//!
//! # Criterion and solver
//! The residuals are `yhat(kT) - y(kT)` over the experiment's samples (Eq. 5), minimised by
//! Levenberg-Marquardt (the MINPACK port of the `levenberg-marquardt` crate, as Matlab's
//! `leastsq`) over `p = (ln K, ln tau, ln theta)`, and `y_0 - y[0]` where the initial
//! output is fitted, which keeps the parameters positive and well scaled. The parameters are clamped to a box ([`FitBounds`]: tau within
//! [T/100, 10 D] and theta within [T/1000, D/2] for an experiment of duration D, K within
//! [e^-25, e^8]); a fit that ends on a face of the box (theta's lower face, theta -> 0,
//! included) is reported in [`RawFit::at_bound`]. The Jacobian
//! columns of ln K (`yhat - y_0`, or minus the anchor: the output is linear in K from
//! rest) and of `y_0` (one)
//! are analytic; those of ln tau and ln theta are central differences with a step of 1e-6,
//! checked against the crate's own numerical differentiation in the unit tests. Several
//! starting points are tried when the first fit is poor: it fails, leaves a residual above
//! 2 % of the output's span or ends on a face of the box (theta -> 0 included); the lowest
//! residual is kept. Those starts are in the paper's units (K 2.5, tau 0.2, theta 0.1); for
//! a plant far from them more starts are scaled from the experiment: the best point of a
//! 12 x 12 grid of tau over [2T, D/2] and theta over {0} and [T/2, D/4] (D the experiment's
//! duration), with K and the initial output from linear least squares at each point (the
//! output is affine in them), and, while the fit still ends on a face, the best points with
//! theta > 0 on three other rows of tau. A fit at theta -> 0 cannot leave it: the output's
//! derivative in ln theta is theta times that in theta, zero there. Without the grid a slow
//! plant (K 0.05, tau 2 s, theta 0.4 s) is fitted with theta -> 0 and tau 2.41 s, the delay
//! traded for the time constant (tests/core/ident_rig.rs).
//!
//! # Cancellation
//! [`fit_samples_cancellable`] checks its [`CancelToken`] before each start, on each row of
//! the grid and at every residual and Jacobian evaluation (a cancelled problem has none,
//! which ends the solver's run), so a fit stops within one model evaluation of the request.
//!
//! # Standard errors
//! At the solution, with the residual variance `s^2 = SSR / (m - n)` (m samples, n = 3
//! parameters, or 4 with a fitted initial output) and the Jacobian J of the residuals in p, the covariance of p is
//! `s^2 (J^T J)^-1` (the Gauss-Newton linearisation; the residuals of a closed-loop record
//! with the recorded input are white measurement noise when the model is right). The
//! standard errors of K, tau, theta follow by the delta method (`se(K) = K se(ln K)`). A
//! singular `J^T J` (an input that does not excite the plant) gives no standard error.

use crate::cancel::CancelToken;
use crate::model::PlantParams;
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt, TerminationReason};
use nalgebra::{DMatrix, DVector, Dyn, Owned, U3, U4, Vector3, Vector4};
use serde::{Deserialize, Serialize};

/// The model output yhat for inputs `u` (one per sample) from `y0` at rest, period `sample_period_s`,
/// with zero input before the start. Writes `out[n]` for n = 0..u.len().
pub fn model_output(
    params: &PlantParams,
    u: &[f64],
    y0: f64,
    sample_period_s: f64,
    out: &mut Vec<f64>,
) {
    model_output_with_history(params, &[], u, y0, sample_period_s, out);
}

/// [`model_output`] with the inputs before the start: `u_before` (its last element the
/// sample just before `u[0]`). The plant is at rest (v = 0) at the start of `u_before` and
/// driven by it, so that its velocity at `u[0]` is what that input history gives; the
/// output at `u[0]` is `y0`. Inputs before `u_before` are zero.
pub fn model_output_with_history(
    params: &PlantParams,
    u_before: &[f64],
    u: &[f64],
    y0: f64,
    sample_period_s: f64,
    out: &mut Vec<f64>,
) {
    let nb = u_before.len();
    model_trajectory(params, u_before, u, sample_period_s, out);
    let c = y0 - out[nb];
    out.drain(..nb);
    for v in out.iter_mut() {
        *v += c;
    }
}

/// The model output over `u_before` and `u` from rest at y = 0 at the start of `u_before`:
/// `out[n]` for n = 0..u_before.len() + u.len().
fn model_trajectory(
    params: &PlantParams,
    u_before: &[f64],
    u: &[f64],
    sample_period_s: f64,
    out: &mut Vec<f64>,
) {
    out.clear();
    let (k, tau, theta) = (params.k, params.tau, params.theta.max(0.0));
    let nb = u_before.len();
    let total = nb + u.len();
    let d = (theta / sample_period_s).floor();
    let phi = theta - d * sample_period_s;
    // Delays beyond the record's span only ever see zero input; the clamp keeps the index
    // arithmetic finite for any theta.
    let d = d.min((total + 2) as f64) as isize;
    let h1 = phi;
    let h2 = sample_period_s - phi;
    let a1 = (-h1 / tau).exp();
    let a2 = (-h2 / tau).exp();
    let (b1, b2) = (tau * (1.0 - a1), tau * (1.0 - a2));
    let (c1, c2) = (h1 - b1, h2 - b2);
    let (e1, e2) = (k * (1.0 - a1), k * (1.0 - a2));
    let input = |i: isize| -> f64 {
        if i < 0 {
            0.0
        } else if (i as usize) < nb {
            u_before[i as usize]
        } else {
            u[i as usize - nb]
        }
    };
    let (mut y, mut v) = (0.0, 0.0_f64);
    for n in 0..total {
        out.push(y);
        let n = n as isize;
        let w1 = input(n - d - 1);
        let w2 = input(n - d);
        // First sub-interval, length phi, input u_{n-d-1}.
        y += b1 * v + k * w1 * c1;
        v = a1 * v + e1 * w1;
        // Second, length T - phi, input u_{n-d}.
        y += b2 * v + k * w2 * c2;
        v = a2 * v + e2 * w2;
    }
}

/// Standard errors of K (rev/(unit s)), tau (s) and theta (s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ParamStdError {
    #[serde(rename = "K")]
    pub k: f64,
    pub tau_s: f64,
    pub theta_s: f64,
}

impl ParamStdError {
    pub fn is_finite(&self) -> bool {
        self.k.is_finite() && self.tau_s.is_finite() && self.theta_s.is_finite()
    }
}

/// Which parameter ended on which face of the fit's box.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AtBound {
    /// "K", "tau" or "theta".
    pub param: String,
    /// The bound it sits on (K in rev/(unit s), tau and theta in s).
    pub bound: f64,
    /// True for the upper face.
    pub upper: bool,
}

/// The box the parameters are clamped to (natural logarithms of K, tau, theta).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitBounds {
    pub lo: [f64; 3],
    pub hi: [f64; 3],
}

const LOG_K_MIN: f64 = -25.0;
const LOG_K_MAX: f64 = 8.0;
/// theta's lower bound, in sample periods: no record resolves a thousandth of a sample, and
/// in ln theta a fit creeping towards 0 stops anywhere below (the output's derivative in
/// ln theta is theta times that in theta), so that a bound above that creep makes
/// "theta -> 0" a face of the box.
const THETA_MIN_PERIODS: f64 = 1e-3;
const FD_STEP: f64 = 1e-6;
/// A parameter within this (in its logarithm) of a face of the box is "at the bound".
const AT_BOUND_LOG: f64 = 1e-4;
/// The step of theta's one-sided derivative at theta -> 0, in sample periods.
const THETA_FD_STEP_PERIODS: f64 = 1e-4;

impl FitBounds {
    /// The box for an experiment of `samples` samples at period `sample_period_s`: tau in
    /// [T/100, 10 D], theta in [T/1000, D/2], K in [e^-25, e^8], D = samples T.
    pub fn for_experiment(samples: usize, sample_period_s: f64) -> Self {
        let d = samples as f64 * sample_period_s;
        let tau_lo = (sample_period_s / 100.0).ln();
        let tau_hi = (10.0 * d).ln().max(tau_lo + 1.0);
        let theta_lo = (THETA_MIN_PERIODS * sample_period_s).ln();
        let theta_hi = (0.5 * d).ln().max(theta_lo + 1.0);
        Self {
            lo: [LOG_K_MIN, tau_lo, theta_lo],
            hi: [LOG_K_MAX, tau_hi, theta_hi],
        }
    }

    fn clamp(&self, p: &Vector4<f64>) -> Vector4<f64> {
        let mut q = *p;
        for i in 0..3 {
            q[i] = if q[i].is_nan() {
                self.lo[i]
            } else {
                q[i].clamp(self.lo[i], self.hi[i])
            };
        }
        if !q[3].is_finite() {
            q[3] = 0.0;
        }
        q
    }

    /// The faces of the box that `p` sits on (theta's lower face, theta -> 0, included).
    fn faces(&self, p: &Vector4<f64>) -> Vec<AtBound> {
        let names = ["K", "tau", "theta"];
        let mut out = Vec::new();
        for i in 0..3 {
            if p[i] - self.lo[i] < AT_BOUND_LOG {
                out.push(AtBound {
                    param: names[i].into(),
                    bound: self.lo[i].exp(),
                    upper: false,
                });
            }
            if self.hi[i] - p[i] < AT_BOUND_LOG {
                out.push(AtBound {
                    param: names[i].into(),
                    bound: self.hi[i].exp(),
                    upper: true,
                });
            }
        }
        out
    }
}

/// Where the model's initial output y_0 of an experiment comes from (see `ident`'s
/// "Initial output").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InitialOutput {
    /// The mean of the settled rest before the step, held fixed.
    RestMean,
    /// The experiment's first sample, held fixed (no rest before the step in a record
    /// without measurable noise).
    FirstSample,
    /// A free parameter of the fit (no rest before the step in a noisy record).
    Fitted,
}

impl InitialOutput {
    /// The JSON spelling.
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::RestMean => "rest_mean",
            Self::FirstSample => "first_sample",
            Self::Fitted => "fitted",
        }
    }
}

/// The result of fitting one experiment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExperimentFit {
    /// Set point before the step, rev (the first segment of a record: its first output).
    pub from_rev: f64,
    /// Set point of the experiment, rev.
    pub to_rev: f64,
    /// Start and end time of the experiment in the record, s.
    pub from_s: f64,
    pub to_s: f64,
    /// The fitted plant.
    pub params: PlantParams,
    /// The model's initial output y_0, rev.
    pub offset_rev: f64,
    /// Where `offset_rev` comes from.
    pub initial_output: InitialOutput,
    /// The samples of the rest averaged into `offset_rev` (0 unless `RestMean`).
    pub rest_samples: usize,
    /// Standard errors of the parameters (None where `J^T J` is singular).
    pub std_error: Option<ParamStdError>,
    /// RMS of the residuals, rev.
    pub rms_rev: f64,
    /// `rms_rev` over the record's noise estimate.
    pub rms_to_noise: f64,
    /// The solver's termination (Debug form of the crate's `TerminationReason`).
    pub termination: String,
    /// Whether the solver reported a successful termination.
    pub converged: bool,
    /// Parameters that ended on a face of the fit's box.
    pub at_bound: Vec<AtBound>,
    /// Whether the output had settled before the next set-point change.
    pub settled: bool,
    /// Whether the experiment started at rest (the previous segment settled).
    pub started_at_rest: bool,
    /// Whether the experiment enters the mean (no `reasons`).
    pub used: bool,
    /// Why the experiment is not used (empty when used).
    pub reasons: Vec<super::Unusable>,
    /// Poor-fit reasons waived by the [`super::IdentifyOptions`]: the experiment is used in
    /// spite of them.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub accepted: Vec<super::Unusable>,
    /// Residual evaluations spent.
    pub evaluations: usize,
    /// Times and model output of the fitted model over the experiment ("fit vs record").
    pub t_s: Vec<f64>,
    pub y_model: Vec<f64>,
}

impl ExperimentFit {
    /// The reasons as one line ("" when used).
    pub fn reason_text(&self) -> String {
        join_reasons(&self.reasons)
    }

    /// The waived poor-fit reasons as one line ("" when none).
    pub fn accepted_text(&self) -> String {
        join_reasons(&self.accepted)
    }
}

fn join_reasons(reasons: &[super::Unusable]) -> String {
    reasons
        .iter()
        .map(|r| r.to_string())
        .collect::<Vec<_>>()
        .join("; ")
}

/// The least-squares problem of one experiment.
#[derive(Debug, Clone)]
struct Problem<'a> {
    u_before: &'a [f64],
    u: &'a [f64],
    y: &'a [f64],
    sample_period_s: f64,
    bounds: FitBounds,
    /// The initial output when it is not a parameter (then `p[3]` stays 0).
    fixed_y0: Option<Anchor>,
    p: Vector4<f64>,
    buf: std::cell::RefCell<Vec<f64>>,
    /// Once cancelled, residuals and Jacobian are refused, which ends the
    /// Levenberg-Marquardt run at its next evaluation.
    cancel: &'a CancelToken,
}

fn params_of(p: &Vector4<f64>) -> PlantParams {
    PlantParams::new(p[0].exp(), p[1].exp(), p[2].exp())
}

impl Problem<'_> {
    /// The model output over the experiment; the initial output where the model is
    /// anchored (see [`Anchor`]) or `y[0] + p[3]`.
    fn output(&self, p: &Vector4<f64>, out: &mut Vec<f64>) {
        let nb = self.u_before.len();
        model_trajectory(
            &params_of(p),
            self.u_before,
            self.u,
            self.sample_period_s,
            out,
        );
        let c = match self.fixed_y0 {
            Some(Anchor { value, samples }) if samples > 0 && samples <= nb => {
                value - out[nb - samples..nb].iter().sum::<f64>() / samples as f64
            }
            Some(Anchor { value, .. }) => value - out[nb],
            None => self.y[0] + p[3] - out[nb],
        };
        out.drain(..nb);
        for v in out.iter_mut() {
            *v += c;
        }
    }

    /// Residual vector r = yhat - y for the parameters p.
    fn residuals_at(&self, p: &Vector4<f64>) -> DVector<f64> {
        let mut buf = self.buf.borrow_mut();
        self.output(p, &mut buf);
        DVector::from_iterator(self.y.len(), buf.iter().zip(self.y).map(|(m, y)| m - y))
    }
}

impl LeastSquaresProblem<f64, Dyn, U4> for Problem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, U4>;
    type ParameterStorage = Owned<f64, U4>;

    fn set_params(&mut self, x: &Vector4<f64>) {
        self.p = self.bounds.clamp(x);
        if self.fixed_y0.is_some() {
            self.p[3] = 0.0;
        }
    }

    fn params(&self) -> Vector4<f64> {
        self.p
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        if self.cancel.is_cancelled() {
            return None;
        }
        let r = self.residuals_at(&self.p);
        r.iter().all(|v| v.is_finite()).then_some(r)
    }

    fn jacobian(&self) -> Option<nalgebra::Matrix<f64, Dyn, U4, Owned<f64, Dyn, U4>>> {
        if self.cancel.is_cancelled() {
            return None;
        }
        let m = self.y.len();
        let mut jac = nalgebra::Matrix::<f64, Dyn, U4, _>::zeros(m);
        let mut buf = self.buf.borrow_mut();
        // d yhat / d ln K = yhat - (its anchor): the output is linear in K from rest, the
        // anchor (y0, or the rest's mean) fixed; d yhat / d y0 = 1.
        self.output(&self.p, &mut buf);
        let y0 = match self.fixed_y0 {
            Some(a) => a.value,
            None => self.y[0] + self.p[3],
        };
        for i in 0..m {
            jac[(i, 0)] = buf[i] - y0;
            jac[(i, 3)] = 1.0;
        }
        let mut plus = Vec::with_capacity(m);
        for col in 1..3 {
            let mut pp = self.p;
            let mut pm = self.p;
            pp[col] += FD_STEP;
            pm[col] -= FD_STEP;
            self.output(&pp, &mut plus);
            self.output(&pm, &mut buf);
            for i in 0..m {
                jac[(i, col)] = (plus[i] - buf[i]) / (2.0 * FD_STEP);
            }
        }
        jac.iter().all(|v| v.is_finite()).then_some(jac)
    }
}

/// How a fixed initial output enters the model: with `samples == 0` the output at the
/// experiment's start is `value`; otherwise the model's mean over the last `samples` of
/// the inputs before the experiment (a rest) is `value` (the rest's measured mean), so
/// that the model's own movement over the rest, driven by the recorded input, is not
/// mistaken for an offset.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Anchor {
    pub value: f64,
    pub samples: usize,
}

/// The problem with a fixed initial output: the parameters K, tau, theta alone.
struct Fixed<'a>(Problem<'a>);

impl LeastSquaresProblem<f64, Dyn, U3> for Fixed<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, U3>;
    type ParameterStorage = Owned<f64, U3>;

    fn set_params(&mut self, x: &Vector3<f64>) {
        LeastSquaresProblem::<f64, Dyn, U4>::set_params(
            &mut self.0,
            &Vector4::new(x[0], x[1], x[2], 0.0),
        );
    }

    fn params(&self) -> Vector3<f64> {
        self.0.p.fixed_rows::<3>(0).into_owned()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        LeastSquaresProblem::<f64, Dyn, U4>::residuals(&self.0)
    }

    fn jacobian(&self) -> Option<nalgebra::Matrix<f64, Dyn, U3, Owned<f64, Dyn, U3>>> {
        LeastSquaresProblem::<f64, Dyn, U4>::jacobian(&self.0)
            .map(|j| j.fixed_columns::<3>(0).into_owned())
    }
}

/// Starting points (K, tau, theta) tried by [`fit_samples`].
pub(crate) const STARTS: [(f64, f64, f64); 3] =
    [(2.5, 0.2, 0.1), (2.5, 0.08, 0.16), (3.0, 0.4, 0.05)];

/// Fitted parameters, RMS, termination and evaluations of one experiment.
#[derive(Debug, Clone, PartialEq)]
pub struct RawFit {
    pub params: PlantParams,
    /// The initial output of the model (fitted, or the fixed one given), rev.
    pub offset_rev: f64,
    pub std_error: Option<ParamStdError>,
    pub rms_rev: f64,
    pub termination: String,
    pub converged: bool,
    pub at_bound: Vec<AtBound>,
    pub evaluations: usize,
    /// The model output at the solution.
    pub y_model: Vec<f64>,
}

/// Fits K, tau, theta and the initial output to samples of one experiment: the plant input
/// `u` and the measured output `y` (same length), period `sample_period_s`, with zero input before.
/// Returns None when there are fewer than 5 samples or no fit gives finite residuals.
pub fn fit_samples(u: &[f64], y: &[f64], sample_period_s: f64) -> Option<RawFit> {
    fit_samples_with_history(&[], u, y, sample_period_s, None)
}

/// [`fit_samples`] with the recorded inputs before the experiment (`u_before`, its last
/// element the sample just before `u[0]`) and, with `fixed_y0`, the initial output held
/// at that value (K, tau, theta fitted alone) instead of fitted.
pub fn fit_samples_with_history(
    u_before: &[f64],
    u: &[f64],
    y: &[f64],
    sample_period_s: f64,
    fixed_y0: Option<Anchor>,
) -> Option<RawFit> {
    fit_samples_cancellable(
        u_before,
        u,
        y,
        sample_period_s,
        fixed_y0,
        &CancelToken::new(),
    )
}

/// [`fit_samples_with_history`] that stops once `cancel` is cancelled: the grid of starts
/// and each start are skipped, a running Levenberg-Marquardt run ends at its next
/// evaluation, and the result is None.
pub fn fit_samples_cancellable(
    u_before: &[f64],
    u: &[f64],
    y: &[f64],
    sample_period_s: f64,
    fixed_y0: Option<Anchor>,
    cancel: &CancelToken,
) -> Option<RawFit> {
    if fixed_y0.is_some_and(|a| !a.value.is_finite()) {
        return None;
    }
    if u.len() != y.len() || u.len() < 5 || !sample_period_s.is_finite() || sample_period_s <= 0.0 {
        return None;
    }
    let bounds = FitBounds::for_experiment(u.len(), sample_period_s);
    let solver = LevenbergMarquardt::new().with_patience(200);
    let problem_at = |p: Vector4<f64>| Problem {
        u_before,
        u,
        y,
        sample_period_s,
        bounds,
        fixed_y0,
        p,
        buf: std::cell::RefCell::new(Vec::with_capacity(u.len())),
        cancel,
    };
    // One Levenberg-Marquardt run from `start`, if its residual is finite. Only the best
    // run is made into a fit (its model output and standard errors).
    let run = |start: Vector4<f64>| -> Option<Candidate<'_>> {
        if cancel.is_cancelled() {
            return None;
        }
        let (problem, report) = if fixed_y0.is_some() {
            let (fixed, report) = solver.minimize(Fixed(problem_at(start)));
            (fixed.0, report)
        } else {
            solver.minimize(problem_at(start))
        };
        let r = problem.residuals_at(&problem.p);
        let ssr = r.norm_squared();
        let rms_rev = (ssr / r.len() as f64).sqrt();
        rms_rev.is_finite().then_some(Candidate {
            problem,
            termination: report.termination,
            evaluations: report.number_of_evaluations,
            ssr,
            rms_rev,
        })
    };
    let better = |fit: &Candidate<'_>, best: &Option<Candidate<'_>>| match best {
        None => true,
        Some(b) => {
            fit.rms_rev < b.rms_rev * (1.0 - 1e-9)
                || (!b.converged() && fit.converged() && fit.rms_rev <= b.rms_rev)
        }
    };
    // A fit that failed, left a residual above 2 % of the output's span or ended on a face
    // of the box (theta -> 0 included; see the module docs) is worth the other starts.
    let span = y_span(y).max(1e-12);
    let poor = |b: &Candidate<'_>| {
        !b.converged() || b.rms_rev >= 0.02 * span || !bounds.faces(&b.problem.p).is_empty()
    };
    let mut best: Option<Candidate<'_>> = None;
    for (i, &(k0, tau0, theta0)) in STARTS.iter().enumerate() {
        let start = bounds.clamp(&Vector4::new(k0.ln(), tau0.ln(), theta0.ln(), 0.0));
        if let Some(fit) = run(start)
            && better(&fit, &best)
        {
            best = Some(fit);
        }
        if i == 0 && best.as_ref().is_some_and(|b| !poor(b)) {
            break;
        }
    }
    // The starts above are in the paper's units. A plant far from them (a slow one whose
    // delay the fit traded for tau, ending at theta -> 0) or a poor fit gets one more start
    // scaled from the experiment itself: the best point of a grid of tau and theta over the
    // experiment's duration, K (and the initial output) solved by linear least squares.
    // If its best point's fit ends on a face too (e.g. at theta -> 0, which a start there
    // cannot leave), the best points with a delay on other rows of tau are tried as well.
    let at_face = |b: &Candidate<'_>| !bounds.faces(&b.problem.p).is_empty();
    if best.as_ref().is_none_or(poor) && !cancel.is_cancelled() {
        for (i, start) in grid_starts(&problem_at(Vector4::zeros()), &bounds)
            .into_iter()
            .enumerate()
        {
            if i > 0 && best.as_ref().is_some_and(|b| !at_face(b)) {
                break;
            }
            if let Some(fit) = run(start)
                && better(&fit, &best)
            {
                best = Some(fit);
            }
        }
    }
    if cancel.is_cancelled() {
        return None;
    }
    best.map(|b| b.into_fit(&bounds))
}

/// One Levenberg-Marquardt run of [`fit_samples_with_history`], before it is made a fit.
struct Candidate<'a> {
    problem: Problem<'a>,
    termination: TerminationReason,
    evaluations: usize,
    ssr: f64,
    rms_rev: f64,
}

impl Candidate<'_> {
    fn converged(&self) -> bool {
        self.termination.was_successful()
    }

    fn into_fit(self, bounds: &FitBounds) -> RawFit {
        let problem = &self.problem;
        let mut y_model = Vec::with_capacity(problem.u.len());
        problem.output(&problem.p, &mut y_model);
        RawFit {
            params: params_of(&problem.p),
            offset_rev: y_model[0],
            std_error: std_errors(problem, self.ssr),
            rms_rev: self.rms_rev,
            termination: termination_text(&self.termination),
            converged: self.converged(),
            at_bound: bounds.faces(&problem.p),
            evaluations: self.evaluations,
            y_model,
        }
    }
}

/// Grid points of tau and of theta of [`grid_starts`].
const GRID_TAU: usize = 12;
const GRID_THETA: usize = 12;
/// Starts of the grid tried after its best point, while the fit still ends on a face.
const GRID_EXTRA_STARTS: usize = 3;

/// Starting points scaled from the experiment (D = its duration, T the sampling period):
/// tau log-spaced over [2T, D/2], theta 0 and log-spaced over [T/2, D/4]; at each point the
/// output is affine in K (and in the initial output when it is fitted), so those come from
/// linear least squares. Returned: the point of least residual, then up to
/// [`GRID_EXTRA_STARTS`] more, the best points with theta > 0 of other rows of tau (empty if
/// no point has a positive K). A start at theta -> 0 cannot leave it: the output's
/// derivative in ln theta is theta times that in theta and vanishes there.
fn grid_starts(problem: &Problem<'_>, bounds: &FitBounds) -> Vec<Vector4<f64>> {
    let n = problem.y.len();
    let t = problem.sample_period_s;
    let d = n as f64 * t;
    let log_space = |lo: f64, hi: f64, k: usize, m: usize| {
        let (lo, hi) = (lo.ln(), hi.max(lo * 1.0001).ln());
        (lo + (hi - lo) * k as f64 / (m - 1) as f64).exp()
    };
    let free_y0 = problem.fixed_y0.is_none();
    let (mut one, mut two) = (Vec::with_capacity(n), Vec::with_capacity(n));
    let mut points: Vec<GridPoint> = Vec::new();
    for i in 0..GRID_TAU {
        if problem.cancel.is_cancelled() {
            return Vec::new();
        }
        let tau = log_space(2.0 * t, 0.5 * d, i, GRID_TAU);
        for j in 0..GRID_THETA {
            let theta = if j == 0 {
                bounds.lo[2].exp()
            } else {
                log_space(0.5 * t, 0.25 * d, j - 1, GRID_THETA - 1)
            };
            // yhat = a + K b: b from K = 2 minus K = 1, with p[3] = 0.
            let p1 = Vector4::new(0.0, tau.ln(), theta.ln(), 0.0);
            let p2 = Vector4::new(2f64.ln(), tau.ln(), theta.ln(), 0.0);
            problem.output(&p1, &mut one);
            problem.output(&p2, &mut two);
            let b: Vec<f64> = two.iter().zip(&one).map(|(x2, x1)| x2 - x1).collect();
            let a: Vec<f64> = one.iter().zip(&b).map(|(x1, bi)| x1 - bi).collect();
            // Least squares of y - a = K b (+ c when the initial output is free).
            let r: Vec<f64> = problem.y.iter().zip(&a).map(|(y, a)| y - a).collect();
            let (sb, sbb, sr, srb) = b.iter().zip(&r).fold((0.0, 0.0, 0.0, 0.0), |s, (b, r)| {
                (s.0 + b, s.1 + b * b, s.2 + r, s.3 + r * b)
            });
            let nf = n as f64;
            let (k, c) = if free_y0 {
                let det = nf * sbb - sb * sb;
                if det.abs() <= f64::EPSILON * nf * sbb {
                    continue;
                }
                ((nf * srb - sb * sr) / det, (sbb * sr - sb * srb) / det)
            } else if sbb > 0.0 {
                (srb / sbb, 0.0)
            } else {
                continue;
            };
            if !(k.is_finite() && k > 0.0 && c.is_finite()) {
                continue;
            }
            let ssr: f64 = r.iter().zip(&b).map(|(r, b)| (r - k * b - c).powi(2)).sum();
            if ssr.is_finite() {
                points.push(GridPoint {
                    ssr,
                    tau_index: i,
                    delay: j > 0,
                    p: bounds.clamp(&Vector4::new(k.ln(), tau.ln(), theta.ln(), c)),
                });
            }
        }
    }
    points.sort_by(|a, b| a.ssr.total_cmp(&b.ssr));
    let Some(first) = points.first() else {
        return Vec::new();
    };
    let mut starts = vec![first.p];
    let mut rows = vec![first.tau_index];
    for g in points.iter().skip(1).filter(|g| g.delay) {
        if starts.len() > GRID_EXTRA_STARTS {
            break;
        }
        if !rows.contains(&g.tau_index) {
            rows.push(g.tau_index);
            starts.push(g.p);
        }
    }
    starts
}

/// One point of [`grid_starts`]' grid.
struct GridPoint {
    ssr: f64,
    tau_index: usize,
    /// theta above 0.
    delay: bool,
    p: Vector4<f64>,
}

/// `s^2 (J^T J)^-1` at the solution, mapped to K, tau, theta by the delta method.
/// With a fixed initial output the parameters are K, tau, theta alone (3 columns). At
/// theta's lower face (theta -> 0) the delta method's `theta se(ln theta)` vanishes with
/// theta whatever the record says; there theta's column is the one-sided derivative in
/// theta itself (a forward difference of [`THETA_FD_STEP_PERIODS`] T) and its standard
/// error is in seconds directly.
fn std_errors(problem: &Problem<'_>, ssr: f64) -> Option<ParamStdError> {
    let m = problem.y.len();
    let n = if problem.fixed_y0.is_some() { 3 } else { 4 };
    if m <= n {
        return None;
    }
    let full = LeastSquaresProblem::<f64, Dyn, U4>::jacobian(problem)?;
    let mut jac = DMatrix::from_fn(m, n, |i, j| full[(i, j)]);
    let theta_floor = problem.p[2] - problem.bounds.lo[2] < AT_BOUND_LOG;
    if theta_floor {
        let h = THETA_FD_STEP_PERIODS * problem.sample_period_s;
        let mut shifted = problem.p;
        shifted[2] = (problem.p[2].exp() + h).ln();
        let (mut at, mut plus) = (Vec::with_capacity(m), Vec::with_capacity(m));
        problem.output(&problem.p, &mut at);
        problem.output(&shifted, &mut plus);
        for i in 0..m {
            jac[(i, 2)] = (plus[i] - at[i]) / h;
        }
    }
    let jtj = jac.transpose() * &jac;
    // Scale to unit diagonal before inverting, so that the condition test is scale-free.
    let diag = DVector::from_fn(n, |i, _| jtj[(i, i)].sqrt());
    if diag.iter().any(|d| !(d.is_finite() && *d > 0.0)) {
        return None;
    }
    let scaled = DMatrix::from_fn(n, n, |i, j| jtj[(i, j)] / (diag[i] * diag[j]));
    let chol = scaled.cholesky()?;
    let inv = chol.inverse();
    // A scaled inverse this large means columns that are numerically dependent.
    if inv.diagonal().iter().any(|v| !(v.is_finite() && *v < 1e12)) {
        return None;
    }
    let s2 = ssr / (m - n) as f64;
    // A rest's mean as the anchor carries the noise of its samples (variance s^2 / n_rest):
    // its effect on p, `-(J^T J)^-1 J^T 1` per unit of offset, adds to the covariance.
    let mut extra = vec![0.0; n];
    if let Some(Anchor { samples, .. }) = problem.fixed_y0
        && samples > 0
    {
        let jt1 = DVector::from_fn(n, |i, _| jac.column(i).sum() / diag[i]);
        let g = &inv * jt1;
        for (i, x) in extra.iter_mut().enumerate() {
            *x = (g[i] / diag[i]).powi(2) * s2 / samples as f64;
        }
    }
    let se = |i: usize| (s2 * inv[(i, i)] / (diag[i] * diag[i]) + extra[i]).sqrt();
    let q = params_of(&problem.p);
    let out = ParamStdError {
        k: q.k * se(0),
        tau_s: q.tau * se(1),
        theta_s: if theta_floor { se(2) } else { q.theta * se(2) },
    };
    out.is_finite().then_some(out)
}

fn y_span(y: &[f64]) -> f64 {
    let (lo, hi) = y
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    hi - lo
}

/// A short text of the termination reason.
pub fn termination_text(t: &TerminationReason) -> String {
    match t {
        TerminationReason::Converged { ftol, xtol } => match (ftol, xtol) {
            (true, true) => "converged (ftol, xtol)".into(),
            (true, false) => "converged (ftol)".into(),
            _ => "converged (xtol)".into(),
        },
        TerminationReason::ResidualsZero => "residuals zero".into(),
        TerminationReason::Orthogonal => "orthogonal (gtol)".into(),
        TerminationReason::LostPatience => "lost patience (evaluation limit)".into(),
        TerminationReason::NoImprovementPossible(what) => {
            format!("no improvement possible ({what})")
        }
        TerminationReason::Numerical(what) => format!("numerical failure ({what})"),
        TerminationReason::User(what) => format!("user ({what})"),
        other => format!("{other:?}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A check of the numerical Jacobian against the crate's differentiation (for tests):
    /// returns the largest relative difference at the parameters `q` (initial output y[0]).
    fn jacobian_check(u: &[f64], y: &[f64], sample_period_s: f64, q: &PlantParams) -> f64 {
        let mut problem = Problem {
            u_before: &[],
            u,
            y,
            sample_period_s,
            bounds: FitBounds::for_experiment(u.len(), sample_period_s),
            fixed_y0: None,
            p: Vector4::new(q.k.ln(), q.tau.ln(), q.theta.ln(), 0.0),
            buf: std::cell::RefCell::new(Vec::new()),
            cancel: &CancelToken::new(),
        };
        let ours = problem
            .jacobian()
            .map(|j| DMatrix::from_iterator(j.nrows(), 4, j.iter().copied()));
        let theirs = levenberg_marquardt::differentiate_numerically(&mut problem)
            .map(|j| DMatrix::from_iterator(j.nrows(), 4, j.iter().copied()));
        match (ours, theirs) {
            (Some(a), Some(b)) => {
                let scale = b.abs().max().max(1e-12);
                (a - b).abs().max() / scale
            }
            _ => f64::INFINITY,
        }
    }

    #[test]
    fn the_jacobian_matches_the_crates_numerical_differentiation() {
        // A record of the exact model (a held input step, then rest), and a point away from
        // the optimum, where the Jacobian matters.
        let sample_period_s = 0.0084;
        let truth = PlantParams::new(2.6, 0.25, 0.1);
        let u: Vec<f64> = (0..360).map(|i| if i < 240 { 0.25 } else { 0.0 }).collect();
        let mut y = Vec::new();
        model_output(&truth, &u, 0.0, sample_period_s, &mut y);
        let err = jacobian_check(&u, &y, sample_period_s, &PlantParams::new(2.2, 0.3, 0.0873));
        assert!(err < 1e-5, "relative Jacobian difference {err}");
    }
}
