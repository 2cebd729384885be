//! The least-squares fit of K, tau, theta to one experiment (Section 2.1.3, Eqs. 2-5): the
//! Levenberg-Marquardt problem and its solution. The model output is [`super::zoh`]'s, the
//! starting points are [`starts`]', the standard errors [`std_error`]'s.
//!
//! # Initial state
//! The experiment's initial output is not fitted where the record gives it
//! ([`InitialOutput`](super::InitialOutput), chosen by [`super::fit_span`]):
//! * **rest mean**: the step follows a settled rest (the end of the previous hold, see
//!   `experiment_fit`'s "Initial output"). The model runs, from rest, over the recorded inputs before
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
//!   +4.7 % (the rig-like records of `tests/cli/ident_rig.rs`).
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
//! output is fitted, which keeps the parameters positive and well scaled. The parameters
//! are clamped to a box ([`FitBounds`]: tau within [T/100, 10 D] and theta within
//! [T/1000, D/2] for an experiment of duration D, K within [e^-25, e^8]); a fit that ends on
//! a face of the box (theta's lower face, theta -> 0, included) is reported in
//! [`RawFit::at_bound`]. The Jacobian columns of ln K (`yhat - y_0`, or minus the anchor:
//! the output is linear in K from rest) and of `y_0` (one) are analytic; those of ln tau and
//! ln theta are central differences with a step of 1e-6, checked against the crate's own
//! numerical differentiation in the unit tests. Several starting points are tried when the
//! first fit is poor ([`starts`]); the lowest residual is kept.
//!
//! # Cancellation
//! [`fit_samples_cancellable`] checks its [`CancelToken`] before each start, on each row of
//! the grid and at every residual and Jacobian evaluation (a cancelled problem has none,
//! which ends the solver's run), so a fit stops within one model evaluation of the request.

mod starts;
mod std_error;

pub(crate) use starts::STARTS;
pub use std_error::ParamStdError;

use super::zoh::model_trajectory;
use crate::cancel::CancelToken;
use crate::model::{Param, PlantParams};
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt, TerminationReason};
use nalgebra::{DVector, Dyn, Owned, U3, U4, Vector3, Vector4};
use serde::{Deserialize, Serialize};
use starts::grid_starts;
use std_error::std_errors;

/// Which parameter ended on which face of the fit's box.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AtBound {
    /// K, tau or theta (written "K", "tau", "theta").
    pub param: Param,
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
        let mut out = Vec::new();
        for (i, param) in Param::ALL.into_iter().enumerate() {
            if p[i] - self.lo[i] < AT_BOUND_LOG {
                out.push(AtBound {
                    param,
                    bound: self.lo[i].exp(),
                    upper: false,
                });
            }
            if self.hi[i] - p[i] < AT_BOUND_LOG {
                out.push(AtBound {
                    param,
                    bound: self.hi[i].exp(),
                    upper: true,
                });
            }
        }
        out
    }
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

/// (K, tau, theta) of the fit's point `p` (their logarithms and the offset): within the
/// fit's box, not yet checked as a plant.
fn params_of(p: &Vector4<f64>) -> [f64; 3] {
    [p[0].exp(), p[1].exp(), p[2].exp()]
}

impl Problem<'_> {
    /// The model output over the experiment; the initial output where the model is
    /// anchored (see [`Anchor`]) or `y[0] + p[3]`.
    fn output(&self, p: &Vector4<f64>, out: &mut Vec<f64>) {
        let nb = self.u_before.len();
        model_trajectory(
            params_of(p),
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
    best.and_then(|b| b.into_fit(&bounds))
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

    /// The fit; None where its point is not a plant (a box of an experiment whose sample
    /// period puts tau's lower face at 0).
    fn into_fit(self, bounds: &FitBounds) -> Option<RawFit> {
        let problem = &self.problem;
        let mut y_model = Vec::with_capacity(problem.u.len());
        problem.output(&problem.p, &mut y_model);
        let [k, tau, theta] = params_of(&problem.p);
        Some(RawFit {
            params: PlantParams::new(k, tau, theta).ok()?,
            offset_rev: y_model[0],
            std_error: std_errors(problem, self.ssr),
            rms_rev: self.rms_rev,
            termination: termination_text(&self.termination),
            converged: self.converged(),
            at_bound: bounds.faces(&problem.p),
            evaluations: self.evaluations,
            y_model,
        })
    }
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
    use crate::ident::zoh::model_output;
    use nalgebra::DMatrix;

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
            p: Vector4::new(q.k().ln(), q.tau().ln(), q.theta().ln(), 0.0),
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
        let truth = PlantParams::new(2.6, 0.25, 0.1).unwrap();
        let u: Vec<f64> = (0..360).map(|i| if i < 240 { 0.25 } else { 0.0 }).collect();
        let mut y = Vec::new();
        model_output(&truth, &u, 0.0, sample_period_s, &mut y);
        let err = jacobian_check(
            &u,
            &y,
            sample_period_s,
            &PlantParams::new(2.2, 0.3, 0.0873).unwrap(),
        );
        assert!(err < 1e-5, "relative Jacobian difference {err}");
    }
}
