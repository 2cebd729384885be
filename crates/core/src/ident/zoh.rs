//! The plant's exact output under the zero-order hold, with a fractional delay.
//!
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

use crate::model::PlantParams;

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
    model_trajectory(
        [params.k(), params.tau(), params.theta()],
        u_before,
        u,
        sample_period_s,
        out,
    );
    let c = y0 - out[nb];
    out.drain(..nb);
    for v in out.iter_mut() {
        *v += c;
    }
}

/// The model output over `u_before` and `u` from rest at y = 0 at the start of `u_before`:
/// `out[n]` for n = 0..u_before.len() + u.len().
pub(super) fn model_trajectory(
    [k, tau, theta]: [f64; 3],
    u_before: &[f64],
    u: &[f64],
    sample_period_s: f64,
    out: &mut Vec<f64>,
) {
    out.clear();
    let theta = theta.max(0.0);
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
