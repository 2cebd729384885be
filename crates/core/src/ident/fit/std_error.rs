//! The standard errors of a fit's K, tau and theta.
//!
//! At the solution, with the residual variance `s^2 = SSR / (m - n)` (m samples, n = 3
//! parameters, or 4 with a fitted initial output) and the Jacobian J of the residuals in p,
//! the covariance of p is `s^2 (J^T J)^-1` (the Gauss-Newton linearisation; the residuals of
//! a closed-loop record with the recorded input are white measurement noise when the model
//! is right). The standard errors of K, tau, theta follow by the delta method
//! (`se(K) = K se(ln K)`); at theta's lower face, theta's is the one-sided derivative's (see
//! `std_errors`). A rest's mean as a fixed initial output adds its own noise. A singular
//! `J^T J` (an input that does not excite the plant) gives no standard error.

use super::{AT_BOUND_LOG, Anchor, Problem, params_of};
use levenberg_marquardt::LeastSquaresProblem;
use nalgebra::{DMatrix, DVector, Dyn, U4};
use serde::{Deserialize, Serialize};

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

/// The step of theta's one-sided derivative at theta -> 0, in sample periods.
const THETA_FD_STEP_PERIODS: f64 = 1e-4;

/// `s^2 (J^T J)^-1` at the solution, mapped to K, tau, theta by the delta method.
/// With a fixed initial output the parameters are K, tau, theta alone (3 columns). At
/// theta's lower face (theta -> 0) the delta method's `theta se(ln theta)` vanishes with
/// theta whatever the record says; there theta's column is the one-sided derivative in
/// theta itself (a forward difference of [`THETA_FD_STEP_PERIODS`] T) and its standard
/// error is in seconds directly.
pub(super) fn std_errors(problem: &Problem<'_>, ssr: f64) -> Option<ParamStdError> {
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
    let [k, tau, theta] = params_of(&problem.p);
    let out = ParamStdError {
        k: k * se(0),
        tau_s: tau * se(1),
        theta_s: if theta_floor { se(2) } else { theta * se(2) },
    };
    out.is_finite().then_some(out)
}
