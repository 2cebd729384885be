//! Where the Levenberg-Marquardt runs of a fit start.
//!
//! [`STARTS`] are in the paper's units (K 2.5, tau 0.2, theta 0.1, and two more); the first
//! is tried alone unless its fit is poor (it fails, leaves a residual above 2 % of the
//! output's span or ends on a face of the box, theta -> 0 included). For a plant far from
//! them more starts are scaled from the experiment ([`grid_starts`]): the best point of a
//! 12 x 12 grid of tau over [2T, D/2] and theta over {0} and [T/2, D/4] (D the experiment's
//! duration), with K and the initial output from linear least squares at each point (the
//! output is affine in them), and, while the fit still ends on a face, the best points with
//! theta > 0 on three other rows of tau. A fit at theta -> 0 cannot leave it: the output's
//! derivative in ln theta is theta times that in theta, zero there. Without the grid a slow
//! plant (K 0.05, tau 2 s, theta 0.4 s) is fitted with theta -> 0 and tau 2.41 s, the delay
//! traded for the time constant (tests/cli/ident_rig.rs).

use super::{FitBounds, Problem};
use nalgebra::Vector4;

/// Starting points (K, tau, theta) tried by [`super::fit_samples`].
pub(crate) const STARTS: [(f64, f64, f64); 3] =
    [(2.5, 0.2, 0.1), (2.5, 0.08, 0.16), (3.0, 0.4, 0.05)];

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
pub(super) fn grid_starts(problem: &Problem<'_>, bounds: &FitBounds) -> Vec<Vector4<f64>> {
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
