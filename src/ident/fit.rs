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
//! the fit reaches sub-sample delays. As in Eq. (3), the experiment starts from the recorded
//! output y_0 at rest (v = 0) and inputs before the experiment's start are zero.
//!
//! # Criterion and solver
//! The residuals are `yhat(kT) - y(kT)` over the experiment's samples (Eq. 5), minimised by
//! Levenberg-Marquardt (the MINPACK port of the `levenberg-marquardt` crate, as Matlab's
//! `leastsq`) over `p = (ln K, ln tau, ln theta)`, which keeps the parameters positive and
//! well scaled. The Jacobian column of ln K is analytic (yhat - y_0 is linear in K); those of
//! ln tau and ln theta are central differences with a step of 1e-6, checked against the
//! crate's own numerical differentiation in the unit tests. Several starting points are
//! tried when the first fit fails or leaves a residual above 2 % of the output's span, and
//! the lowest residual is kept.

use crate::model::PlantParams;
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt, TerminationReason};
use nalgebra::{DMatrix, DVector, Dyn, Owned, U3, Vector3};
use serde::{Deserialize, Serialize};

/// The model output yhat for inputs `u` (one per sample) from `y0` at rest, period `t_s`.
/// Writes `out[n]` for n = 0..u.len().
pub fn model_output(params: &PlantParams, u: &[f64], y0: f64, t_s: f64, out: &mut Vec<f64>) {
    out.clear();
    let (k, tau, theta) = (params.k, params.tau, params.theta.max(0.0));
    let d = (theta / t_s).floor();
    let phi = theta - d * t_s;
    let d = d as isize;
    let h1 = phi;
    let h2 = t_s - phi;
    let a1 = (-h1 / tau).exp();
    let a2 = (-h2 / tau).exp();
    let (b1, b2) = (tau * (1.0 - a1), tau * (1.0 - a2));
    let (c1, c2) = (h1 - b1, h2 - b2);
    let (e1, e2) = (k * (1.0 - a1), k * (1.0 - a2));
    let input = |i: isize| -> f64 { if i < 0 { 0.0 } else { u[i as usize] } };
    let (mut y, mut v) = (y0, 0.0_f64);
    for n in 0..u.len() {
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

/// The result of fitting one experiment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExperimentFit {
    /// Set point before the step, rev.
    pub from_rev: f64,
    /// Set point of the experiment, rev.
    pub to_rev: f64,
    /// Start and end time of the experiment in the record, s.
    pub from_s: f64,
    pub to_s: f64,
    /// The fitted plant.
    pub params: PlantParams,
    /// RMS of the residuals, rev.
    pub rms_rev: f64,
    /// The solver's termination (Debug form of the crate's `TerminationReason`).
    pub termination: String,
    /// Whether the solver reported a successful termination.
    pub converged: bool,
    /// Residual evaluations spent.
    pub evaluations: usize,
    /// Times and model output of the fitted model over the experiment ("fit vs record").
    pub t_s: Vec<f64>,
    pub y_model: Vec<f64>,
}

/// The least-squares problem of one experiment.
#[derive(Debug, Clone)]
struct Problem<'a> {
    u: &'a [f64],
    y: &'a [f64],
    t_s: f64,
    p: Vector3<f64>,
    buf: std::cell::RefCell<Vec<f64>>,
}

const LOG_MIN: f64 = -25.0;
const LOG_MAX: f64 = 8.0;
const FD_STEP: f64 = 1e-6;

fn params_of(p: &Vector3<f64>) -> PlantParams {
    PlantParams::new(p[0].exp(), p[1].exp(), p[2].exp())
}

impl Problem<'_> {
    fn output(&self, p: &Vector3<f64>, out: &mut Vec<f64>) {
        model_output(&params_of(p), self.u, self.y[0], self.t_s, out);
    }

    /// Residual vector r = yhat - y for the parameters p.
    fn residuals_at(&self, p: &Vector3<f64>) -> DVector<f64> {
        let mut buf = self.buf.borrow_mut();
        self.output(p, &mut buf);
        DVector::from_iterator(self.y.len(), buf.iter().zip(self.y).map(|(m, y)| m - y))
    }
}

impl LeastSquaresProblem<f64, Dyn, U3> for Problem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, U3>;
    type ParameterStorage = Owned<f64, U3>;

    fn set_params(&mut self, x: &Vector3<f64>) {
        self.p = x.map(|v| v.clamp(LOG_MIN, LOG_MAX));
    }

    fn params(&self) -> Vector3<f64> {
        self.p
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        let r = self.residuals_at(&self.p);
        r.iter().all(|v| v.is_finite()).then_some(r)
    }

    fn jacobian(&self) -> Option<nalgebra::Matrix<f64, Dyn, U3, Owned<f64, Dyn, U3>>> {
        let m = self.y.len();
        let mut jac = nalgebra::Matrix::<f64, Dyn, U3, _>::zeros(m);
        let mut buf = self.buf.borrow_mut();
        // d yhat / d ln K = yhat - y0 (linear in K from rest).
        self.output(&self.p, &mut buf);
        let y0 = self.y[0];
        for i in 0..m {
            jac[(i, 0)] = buf[i] - y0;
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

/// Starting points (K, tau, theta) tried by [`fit_experiment`].
pub const STARTS: [(f64, f64, f64); 3] = [(2.5, 0.2, 0.1), (2.5, 0.08, 0.16), (3.0, 0.4, 0.05)];

/// Fitted parameters, RMS, termination and evaluations of one experiment.
#[derive(Debug, Clone, PartialEq)]
pub struct RawFit {
    pub params: PlantParams,
    pub rms_rev: f64,
    pub termination: String,
    pub converged: bool,
    pub evaluations: usize,
}

/// Fits K, tau, theta to samples of one experiment: the plant input `u` and the measured
/// output `y` (same length, y[0] the initial output), period `t_s`. Returns None when
/// there are fewer than 4 samples.
pub fn fit_samples(u: &[f64], y: &[f64], t_s: f64) -> Option<RawFit> {
    if u.len() != y.len() || u.len() < 4 || !t_s.is_finite() || t_s <= 0.0 {
        return None;
    }
    let solver = LevenbergMarquardt::new().with_patience(200);
    let mut best: Option<RawFit> = None;
    for (i, &(k0, tau0, theta0)) in STARTS.iter().enumerate() {
        let problem = Problem {
            u,
            y,
            t_s,
            p: Vector3::new(k0.ln(), tau0.ln(), theta0.ln()),
            buf: std::cell::RefCell::new(Vec::with_capacity(u.len())),
        };
        let (problem, report) = solver.minimize(problem);
        let r = problem.residuals_at(&problem.p);
        let rms = (r.norm_squared() / r.len() as f64).sqrt();
        let converged = report.termination.was_successful();
        let fit = RawFit {
            params: params_of(&problem.p),
            rms_rev: rms,
            termination: termination_text(&report.termination),
            converged,
            evaluations: report.number_of_evaluations,
        };
        let better = match &best {
            None => true,
            Some(b) => {
                rms.is_finite()
                    && (rms < b.rms_rev * (1.0 - 1e-9)
                        || (!b.converged && converged && rms <= b.rms_rev))
            }
        };
        if better {
            best = Some(fit);
        }
        // A converged fit whose residual is below 2 % of the output's span: the other
        // starts are only tried for poor or failed fits.
        if i == 0
            && let Some(b) = &best
            && b.converged
            && b.rms_rev < 0.02 * y_span(y).max(1e-12)
        {
            break;
        }
    }
    best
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

/// A check of the numerical Jacobian against the crate's differentiation (for tests):
/// returns the largest relative difference at the parameters `q`.
pub fn jacobian_check(u: &[f64], y: &[f64], t_s: f64, q: &PlantParams) -> f64 {
    let mut problem = Problem {
        u,
        y,
        t_s,
        p: Vector3::new(q.k.ln(), q.tau.ln(), q.theta.ln()),
        buf: std::cell::RefCell::new(Vec::new()),
    };
    let ours = problem
        .jacobian()
        .map(|j| DMatrix::from_iterator(j.nrows(), 3, j.iter().copied()));
    let theirs = levenberg_marquardt::differentiate_numerically(&mut problem)
        .map(|j| DMatrix::from_iterator(j.nrows(), 3, j.iter().copied()));
    match (ours, theirs) {
        (Some(a), Some(b)) => {
            let scale = b.abs().max().max(1e-12);
            (a - b).abs().max() / scale
        }
        _ => f64::INFINITY,
    }
}
