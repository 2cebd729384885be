//! The control loops: the sampled loop on the nonlinear servo and the linear references.
//!
//! # Sampled controllers (period T, output held by a ZOH)
//! * Proportional: `u_k = Kp (r_k - y_k)`, with Kp = 1 for the identification experiments
//!   (Section 2.1.2).
//! * IMC-PD (Eqs. 18-20) with a realisable filtered derivative:
//!   `c(s) = Kc (1 + Td s / (1 + Tf s))`, `Tf = a Td` with `a = derivative_filter_ratio`
//!   (default 0.1: the derivative acts up to about 1/Tf = 39 rad/s, well beyond the
//!   crossover 1/lambda of about 4 rad/s), discretised by backward Euler:
//!   `D_k = (Tf D_{k-1} + Td (e_k - e_{k-1})) / (Tf + T)`, `u_k = Kc (e_k + D_k)`,
//!   with e = r - y. A step in r gives the derivative kick `Kc Td/(Tf + T) A`, which the
//!   drive clips at 12 V. `a = 0` gives the unfiltered backward difference.
//!
//! # Linear references
//! * [`nominal_loop_step`]: the exact nominal continuous loop of the analysis,
//!   L0 = e^{-theta0 s}/(lambda s) with unity feedback (ideal IMC-PD on p0), whose step
//!   response obeys `lambda y'(t) = r(t - theta0) - y(t - theta0)`. It is solved exactly by
//!   the method of steps: with x = y - A and s = t - theta0, x(s) = -A on s <= 0 and
//!   x'(s) = -x(s - theta0)/lambda, so x is a polynomial of degree n on the n-th interval
//!   [n theta0, (n+1) theta0]. Each piece is kept in the local variable sigma in [0, 1]:
//!   `x_n(sigma) = x_{n-1}(1) - (theta0/lambda) int_0^sigma x_{n-1}`, whose coefficients
//!   decay like (theta0/lambda)^j / j! (no cancellation, unlike the global power series).
//! * [`plant_loop_step`]: any member K e^{-theta s}/(s (tau s + 1)) under the ideal
//!   continuous c(s) = Kc (1 + Td s), exact delay: with v = y',
//!   `tau v' + v = K Kc [ (r - y) + Td (r' - v) ](t - theta)`. The Dirac impulse of r' at the
//!   step enters as the velocity jump `K Kc Td A / tau` at t = theta. The rest is
//!   integrated by RK4 on a grid h = theta/M (so delayed values fall on grid points, the
//!   half-step ones interpolated) with M such that h <= T/64, sampled by cubic Hermite
//!   interpolation at the sampling instants.
//!
//! In both linear references the reported u is the controller output without the Dirac
//! impulse of the ideal derivative at t = 0.

use super::SimError;
use super::servo::{ServoModel, ServoParams, ServoState};
use crate::model::{ImcPd, PlantParams};
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, Normal};

/// A digital controller of the sampled loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SampledController {
    /// u = gain (r - y).
    Proportional { gain: f64 },
    /// The filtered IMC-PD (see the module docs).
    ImcPd {
        kc: f64,
        td_s: f64,
        tf_s: f64,
        prev_error: f64,
        derivative: f64,
    },
}

impl SampledController {
    /// Unity proportional control of the identification experiments.
    pub fn unity_proportional() -> Self {
        Self::Proportional { gain: 1.0 }
    }

    /// The IMC-PD with the derivative filter Tf = ratio Td.
    pub fn imc_pd(c: &ImcPd, filter_ratio: f64) -> Self {
        Self::ImcPd {
            kc: c.kc,
            td_s: c.td_s,
            tf_s: filter_ratio * c.td_s,
            prev_error: 0.0,
            derivative: 0.0,
        }
    }

    /// The output for the sample (r, y), sampling period `t_s`.
    #[inline]
    pub fn update(&mut self, r: f64, y: f64, t_s: f64) -> f64 {
        let e = r - y;
        match self {
            Self::Proportional { gain } => *gain * e,
            Self::ImcPd {
                kc,
                td_s,
                tf_s,
                prev_error,
                derivative,
            } => {
                *derivative = (*tf_s * *derivative + *td_s * (e - *prev_error)) / (*tf_s + t_s);
                *prev_error = e;
                *kc * (e + *derivative)
            }
        }
    }
}

/// The sampled signals of one closed-loop run.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LoopTrace {
    pub t_s: Vec<f64>,
    pub r_rev: Vec<f64>,
    pub u: Vec<f64>,
    pub y_rev: Vec<f64>,
}

/// Runs the sampled loop on the nonlinear servo for `setpoints_rev.len()` samples, from
/// rest at `initial_rev`. At sample k the sensor gives y_k, the controller computes u_k
/// (recorded), and u_{k - delay} is held over [kT, (k+1)T). Deterministic for a seed.
pub fn run_sampled_loop(
    servo: &ServoParams,
    mut controller: SampledController,
    setpoints_rev: &[f64],
    initial_rev: f64,
    seed: u64,
) -> Result<LoopTrace, SimError> {
    servo.validate()?;
    let model = ServoModel::new(servo);
    let n = setpoints_rev.len();
    let t = servo.sample_period_s;
    let mut state = ServoState::at_rest(initial_rev);
    let mut rng = StdRng::seed_from_u64(seed);
    let noise = if servo.noise_std_rev > 0.0 {
        Some(
            Normal::new(0.0, servo.noise_std_rev).map_err(|_| SimError::BadParameter {
                name: "noise_std_rev",
                value: servo.noise_std_rev,
            })?,
        )
    } else {
        None
    };
    let delay = servo.computation_delay_samples as usize;
    let mut trace = LoopTrace {
        t_s: Vec::with_capacity(n),
        r_rev: Vec::with_capacity(n),
        u: Vec::with_capacity(n),
        y_rev: Vec::with_capacity(n),
    };
    for (k, &r) in setpoints_rev.iter().enumerate() {
        let n_rev = noise.map(|d| d.sample(&mut rng)).unwrap_or(0.0);
        let y = model.measure(&state, n_rev);
        let u = controller.update(r, y, t);
        trace.t_s.push(k as f64 * t);
        trace.r_rev.push(r);
        trace.u.push(u);
        trace.y_rev.push(y);
        let applied = if k >= delay { trace.u[k - delay] } else { 0.0 };
        model.period(&mut state, applied);
    }
    if trace.y_rev.iter().any(|v| !v.is_finite()) || !state.disk_angle_rad.is_finite() {
        return Err(SimError::NonFinite);
    }
    Ok(trace)
}

/// Number of samples of a run of `duration_s` at period `t_s` (including t = 0).
pub fn sample_count(duration_s: f64, t_s: f64) -> usize {
    (duration_s / t_s + 1e-9).floor() as usize + 1
}

/// The exact step response of the nominal loop (see the module docs), sampled at
/// `sample_t_s` for `duration_s`. Returns (t, y, y') with y' the exact derivative.
pub fn nominal_loop_step(
    lambda_s: f64,
    theta0_s: f64,
    amplitude_rev: f64,
    duration_s: f64,
    sample_t_s: f64,
) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    const MAX_DEGREE: usize = 60;
    let a = amplitude_rev;
    let ratio = theta0_s / lambda_s;
    // Pieces of x on s in [n theta0, (n+1) theta0], coefficients in sigma.
    let pieces_needed = (duration_s / theta0_s).ceil() as usize + 2;
    let mut pieces: Vec<Vec<f64>> = Vec::with_capacity(pieces_needed);
    let mut prev = vec![-a]; // x on s <= 0
    for _ in 0..pieces_needed {
        let end: f64 = prev.iter().sum(); // x_{n-1}(1)
        let mut next = Vec::with_capacity((prev.len() + 1).min(MAX_DEGREE + 1));
        next.push(end);
        for (j, c) in prev.iter().enumerate() {
            if next.len() > MAX_DEGREE {
                break;
            }
            next.push(-ratio * c / (j as f64 + 1.0));
        }
        pieces.push(prev);
        prev = next;
    }
    pieces.push(prev);
    // pieces[0] is the history (s <= 0); pieces[n + 1] covers interval n.
    let eval_x = |s: f64| -> f64 {
        if s <= 0.0 {
            return -a;
        }
        let n = (s / theta0_s).floor() as usize;
        let n = n.min(pieces.len() - 2);
        let sigma = s / theta0_s - n as f64;
        pieces[n + 1]
            .iter()
            .rev()
            .fold(0.0, |acc, c| acc * sigma + c)
    };
    let n = sample_count(duration_s, sample_t_s);
    let mut t = Vec::with_capacity(n);
    let mut y = Vec::with_capacity(n);
    let mut dy = Vec::with_capacity(n);
    for k in 0..n {
        let tk = k as f64 * sample_t_s;
        let yk = if tk <= theta0_s {
            0.0
        } else {
            a + eval_x(tk - theta0_s)
        };
        // y'(t) = (r(t - theta0) - y(t - theta0)) / lambda, zero before the delay.
        let dyk = if tk <= theta0_s {
            0.0
        } else {
            let past = tk - theta0_s;
            let y_past = if past <= theta0_s {
                0.0
            } else {
                a + eval_x(past - theta0_s)
            };
            (a - y_past) / lambda_s
        };
        t.push(tk);
        y.push(yk);
        dy.push(dyk);
    }
    (t, y, dy)
}

/// The step response of `plant` under the ideal c(s) = Kc (1 + Td s), exact delay (see the
/// module docs), sampled at `sample_t_s`. Returns (t, y, u) with u without the impulse.
pub fn plant_loop_step(
    plant: &PlantParams,
    c: &ImcPd,
    amplitude_rev: f64,
    duration_s: f64,
    sample_t_s: f64,
) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let (k, tau, theta) = (plant.k, plant.tau, plant.theta);
    let (kc, td) = (c.kc, c.td_s);
    let a = amplitude_rev;
    let m = ((theta / (sample_t_s / 64.0)).ceil() as usize).max(1);
    let h = theta / m as f64;
    let steps = (duration_s / h).ceil() as usize + 2;
    // w_n = (r - y - Td v)(t_n), right limits; w = 0 for t < 0.
    let mut w = Vec::with_capacity(steps + 1);
    let mut ys = Vec::with_capacity(steps + 1);
    let mut vs = Vec::with_capacity(steps + 1);
    let (mut y, mut v) = (0.0_f64, 0.0_f64);
    let mut v_before_impulse = 0.0;
    let gain = k * kc;
    let delayed = |w: &Vec<f64>, idx: isize| -> f64 { if idx < 0 { 0.0 } else { w[idx as usize] } };
    for n in 0..=steps {
        if n == m {
            // Delayed Dirac impulse of Kc Td r'.
            v_before_impulse = v;
            v += gain * td * a / tau;
        }
        ys.push(y);
        vs.push(v);
        w.push(a - y - td * v);
        if n == steps {
            break;
        }
        let i0 = n as isize - m as isize;
        let w0 = delayed(&w, i0);
        let w1 = delayed(&w, i0 + 1);
        // Half-step value of the history by cubic-free linear interpolation.
        let wh = 0.5 * (w0 + w1);
        let f = |vv: f64, ww: f64| (gain * ww - vv) / tau;
        let k1v = f(v, w0);
        let k1y = v;
        let k2v = f(v + 0.5 * h * k1v, wh);
        let k2y = v + 0.5 * h * k1v;
        let k3v = f(v + 0.5 * h * k2v, wh);
        let k3y = v + 0.5 * h * k2v;
        let k4v = f(v + h * k3v, w1);
        let k4y = v + h * k3v;
        y += h / 6.0 * (k1y + 2.0 * k2y + 2.0 * k3y + k4y);
        v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
    }
    let n_out = sample_count(duration_s, sample_t_s);
    let mut t_out = Vec::with_capacity(n_out);
    let mut y_out = Vec::with_capacity(n_out);
    let mut u_out = Vec::with_capacity(n_out);
    for kk in 0..n_out {
        let t = kk as f64 * sample_t_s;
        let pos = t / h;
        let i = (pos.floor() as usize).min(steps - 1);
        let s = pos - i as f64;
        // Cubic Hermite on (y, v); v just after the impulse at i == m uses the right limit.
        let v1 = if i + 1 == m {
            v_before_impulse
        } else {
            vs[i + 1]
        };
        let (y0, y1, v0) = (ys[i], ys[i + 1], vs[i]);
        let h00 = 2.0 * s * s * s - 3.0 * s * s + 1.0;
        let h10 = s * s * s - 2.0 * s * s + s;
        let h01 = -2.0 * s * s * s + 3.0 * s * s;
        let h11 = s * s * s - s * s;
        let yk = h00 * y0 + h10 * h * v0 + h01 * y1 + h11 * h * v1;
        let vk = v0 + s * (v1 - v0);
        t_out.push(t);
        y_out.push(yk);
        u_out.push(kc * (a - yk - td * vk));
    }
    (t_out, y_out, u_out)
}
