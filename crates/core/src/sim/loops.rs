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
//! * Any PD, PI or PID `C(s) = Kp + Ki/s + Kd s/(Tf s + 1)` ([`Controller`]), discretised by
//!   the same backward-Euler rule:
//!   `D_k = (Tf D_{k-1} + Kd (e_k - e_{k-1})) / (Tf + T)`, `I_k = I_{k-1} + Ki T e_k`,
//!   `u_k = Kp e_k + D_k + I_k`. On the rig ([`SampledController::rig`]) a controller
//!   without a derivative filter (Tf = 0) gets the rig's, `Tf = a |Kd / Kp|` (the IMC-PD's
//!   `a Td`), so that the IMC-PD written as a PD (Kp = Kc, Kd = Kc Td) runs as the IMC-PD
//!   does; a given Tf > 0 is kept. Without Kp the derivative is the plain backward difference.
//!   The IMC-PD's `Kc (e_k + D_k)` and the PD's `Kp e_k + D_k` differ only by rounding.
//! * Anti-windup by conditional integration (clamping): the drive saturates beyond
//!   `|u| = u_max` ([`ServoParams::saturation_output_limit`]); at a sample where the output
//!   with the new integral, `Kp e_k + D_k + I_{k-1} + Ki T e_k`, lies beyond `u_max` and the
//!   integration step `Ki T e_k` pushes it further out, the integral is held
//!   (`I_k = I_{k-1}`). The integral therefore never grows while the output is saturated in
//!   its direction, and it unwinds at once when the error changes sign. The output itself is
//!   not clipped (the drive clips it), so below saturation the controller is the linear one.
//!   `u_max = inf` switches the anti-windup off.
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
//!   At most [`MAX_STEP_PIECES`] pieces are built ([`nominal_loop_pieces`]), whatever
//!   duration/theta0 is. Past them (s >= 2000 theta0), and for theta0 = 0, the response is
//!   the residue expansion of Y(s) = A e^{-theta0 s}/(s (lambda s + e^{-theta0 s})):
//!   `y(t) = A [1 - sum_k e^{p_k t}/(1 + theta0 p_k)]` over the roots of
//!   lambda p + e^{-theta0 p} = 0, p_k = W_k(-theta0/lambda)/theta0 (Lambert W). Only the
//!   dominant root W0 (and its conjugate W_{-1} when theta0/lambda > 1/e) is kept: every
//!   other root has Re(theta0 p) <= -1, so its term is below e^{-2000} there. For
//!   theta0/lambda < 1e-3, W0 comes from its series (exact to rounding, and right for
//!   theta0 = 0 or subnormal, where y = A (1 - e^{-t/lambda})); otherwise from Halley's
//!   iteration on w e^w = -theta0/lambda.
//! * [`plant_loop_step`]: any member K e^{-theta s}/(s (tau s + 1)) under the ideal
//!   continuous c(s) = Kc (1 + Td s), exact delay, theta >= 0: with v = y' and
//!   w = r - y - Td v, `tau v' + v = K Kc [w + Td r'](t - theta)`. The Dirac impulse of r' at
//!   the step enters as the velocity jump `K Kc Td A / tau` at t = theta. The rest is
//!   integrated by RK4 with a fixed step h = min(T, s/10)/4, s the loop's fastest time
//!   scale ([`loop_time_scale_s`]), and at most tau/2 ([`controller_loop_plan`]), cut at
//!   theta, 2 theta and 3 theta (the jumps and kinks of the solution). The delayed
//!   w(t - theta) is the cubic Hermite interpolant (values and slopes w' = -v - Td v') of the
//!   stored steps, kept only as far back as theta (a ring of at most [`MAX_HISTORY_SEGMENTS`]
//!   steps); where it jumps (at theta and 2 theta), a step ending there integrates with its
//!   left limit and the next starts from its right one, which keeps RK4's fourth order (the
//!   error falls 16 times per halving of h on Table 2's members). Where
//!   theta is shorter than the step, t - theta falls in the step being taken: its interpolant
//!   is predicted by extrapolation and corrected three times from the step's end state
//!   (an implicit continuous Runge-Kutta). theta = 0 is the delay-free 2nd-order loop, w
//!   taken from each stage's own state. The samples are the cubic Hermite interpolants of y
//!   and v. Memory and work are bounded (at most [`MAX_RK_STEPS`] steps, else an error),
//!   never proportional to duration/theta.
//! * [`controller_loop_step`]: the same for any PD, PI or PID C(s) = Kp + Ki/s +
//!   Kd s/(Tf s + 1) (continuous, exact delay): the controller's states enter the RK4 state
//!   with the plant's, z = int e (z' = e) and, for Tf > 0, the derivative filter x
//!   (Tf x' = e - x, x(0) = 0), so that u = Kp e + Ki z + (Kd/Tf)(e - x); with Tf = 0 the
//!   derivative is ideal, u = Kp e + Ki z - Kd v for t > 0, and its impulse Kd A delta(t)
//!   enters as the velocity jump `K Kd A / tau` at t = theta. The delayed u is the cubic
//!   Hermite interpolant of the stored steps (values and slopes u'), the grid and the cuts
//!   are those of [`plant_loop_step`], with the step also at most Tf/2 and
//!   sqrt(Tf tau / (K |Kd|))/2 where Tf > 0 (the filter's and the filtered derivative's
//!   modes, for RK4's stability). The IMC-PD is the instance Kp = Kc, Kd = Kc Td, Ki = 0,
//!   Tf = 0: [`plant_loop_step`] is computed by it.
//!
//! In the linear references the reported u is the controller output without the Dirac
//! impulse of the ideal derivative at t = 0.

use super::SimError;
use super::servo::{ServoModel, ServoParams, ServoState};
use super::signals::Signals;
use crate::model::Controller;
use crate::model::{ImcPd, PlantParams};
use crate::seeded::SeededRng;
use rand::SeedableRng;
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
    /// Any PD, PI or PID, with anti-windup beyond `output_limit` (see the module docs).
    Pid {
        kp: f64,
        ki_per_s: f64,
        kd_s: f64,
        tf_s: f64,
        /// |u| beyond which the drive saturates (controller units; infinite: no anti-windup).
        output_limit: f64,
        prev_error: f64,
        derivative: f64,
        integral: f64,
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
            kc: c.kc(),
            td_s: c.td_s(),
            tf_s: filter_ratio * c.td_s(),
            prev_error: 0.0,
            derivative: 0.0,
        }
    }

    /// Any PD, PI or PID with the derivative filter `tf_s` and the anti-windup limit
    /// `output_limit` (> 0; `f64::INFINITY`: none), from rest.
    pub fn pid(c: &Controller, tf_s: f64, output_limit: f64) -> Self {
        Self::Pid {
            kp: c.kp(),
            ki_per_s: c.ki(),
            kd_s: c.kd(),
            tf_s,
            output_limit,
            prev_error: 0.0,
            derivative: 0.0,
            integral: 0.0,
        }
    }

    /// `c` as the rig runs it: its Tf, or where it has none the rig's derivative filter
    /// `Tf = derivative_filter_ratio |Kd / Kp|`, and the anti-windup at the drive's
    /// saturation ([`ServoParams::saturation_output_limit`]); see the module docs.
    pub fn rig(c: &Controller, servo: &ServoParams) -> Self {
        let tf_s = if c.tf_s() > 0.0 {
            c.tf_s()
        } else if c.kd() != 0.0 && c.kp() != 0.0 {
            servo.derivative_filter_ratio * (c.kd() / c.kp()).abs()
        } else {
            0.0
        };
        Self::pid(c, tf_s, servo.saturation_output_limit())
    }

    /// The derivative filter's time constant Tf, s (0: none, or no derivative term).
    pub fn derivative_filter_s(&self) -> f64 {
        match self {
            Self::Proportional { .. } => 0.0,
            Self::ImcPd { tf_s, .. } | Self::Pid { tf_s, .. } => *tf_s,
        }
    }

    /// The integral term I_k of a PI or PID (None for the other controllers).
    pub fn integral(&self) -> Option<f64> {
        match self {
            Self::Pid { integral, .. } => Some(*integral),
            _ => None,
        }
    }

    /// The output for the sample (r, y), sampling period `sample_period_s`.
    #[inline]
    pub fn update(&mut self, r: f64, y: f64, sample_period_s: f64) -> f64 {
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
                *derivative =
                    (*tf_s * *derivative + *td_s * (e - *prev_error)) / (*tf_s + sample_period_s);
                *prev_error = e;
                *kc * (e + *derivative)
            }
            Self::Pid {
                kp,
                ki_per_s,
                kd_s,
                tf_s,
                output_limit,
                prev_error,
                derivative,
                integral,
            } => {
                *derivative =
                    (*tf_s * *derivative + *kd_s * (e - *prev_error)) / (*tf_s + sample_period_s);
                *prev_error = e;
                let step = *ki_per_s * sample_period_s * e;
                let ahead = *kp * e + *derivative + *integral + step;
                // Conditional integration: hold the integral where the step pushes a
                // saturated output further out.
                if !(ahead.abs() > *output_limit && step * ahead > 0.0) {
                    *integral += step;
                }
                *kp * e + *derivative + *integral
            }
        }
    }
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
) -> Result<Signals, SimError> {
    servo.validate()?;
    let model = ServoModel::new(servo);
    let n = setpoints_rev.len();
    let t = servo.sample_period_s;
    let mut state = ServoState::at_rest(initial_rev);
    let mut rng = SeededRng::seed_from_u64(seed);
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
    let mut trace = Signals::with_capacity(n);
    for (k, &r) in setpoints_rev.iter().enumerate() {
        let n_rev = noise.map(|d| d.sample(&mut rng)).unwrap_or(0.0);
        let y = model.measure(&state, n_rev);
        let u = controller.update(r, y, t);
        trace.push(k as f64 * t, r, u, y);
        let applied = if k >= delay { trace.u[k - delay] } else { 0.0 };
        model.period(&mut state, applied);
    }
    if trace.y_rev.iter().any(|v| !v.is_finite()) || !state.disk_angle_rad.is_finite() {
        return Err(SimError::NonFinite);
    }
    Ok(trace)
}

/// Number of samples of a run of `duration_s` at period `sample_period_s` (including t = 0).
pub fn sample_count(duration_s: f64, sample_period_s: f64) -> usize {
    (duration_s / sample_period_s + 1e-9).floor() as usize + 1
}

/// Most pieces of the method of steps that [`nominal_loop_step`] builds (each a polynomial of
/// degree <= 60, at most about 1 MB in all); past them the response is the dominant-mode
/// expansion (see the module docs).
pub const MAX_STEP_PIECES: usize = 2000;

/// Highest polynomial degree of a piece of the method of steps.
const MAX_DEGREE: usize = 60;

/// How many pieces of the method of steps [`nominal_loop_step`] builds for these inputs:
/// ceil(duration / theta0) + 2, at most [`MAX_STEP_PIECES`], and none for theta0 = 0.
pub fn nominal_loop_pieces(theta0_s: f64, duration_s: f64) -> usize {
    if theta0_s <= 0.0 {
        return 0;
    }
    let n = (duration_s / theta0_s).ceil();
    if n.is_finite() && n + 2.0 <= MAX_STEP_PIECES as f64 {
        n as usize + 2
    } else {
        MAX_STEP_PIECES
    }
}

/// The dominant closed-loop pole(s) of the nominal loop, p = W0(-theta0/lambda)/theta0, and
/// 1 + theta0 p = 1 + W0 (the residue's denominator). `pair` when p is complex (its
/// conjugate is the other dominant pole, W_{-1}).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DominantMode {
    pub pole: num_complex::Complex64,
    pub one_plus_w: num_complex::Complex64,
    pub pair: bool,
}

/// W0(-x), x > 0, by Halley's iteration on w e^w + x = 0 (principal branch, Im w >= 0).
fn lambert_w0_of_minus(x: f64) -> num_complex::Complex64 {
    use num_complex::Complex64 as C;
    let z = C::new(-x, 0.0);
    let mut w = if x <= 0.25 {
        C::new(-x - x * x - 1.5 * x * x * x, 0.0)
    } else if x <= 3.0 {
        // Series at the branch point -1/e: p = sqrt(2 (1 + e z)).
        let p = (2.0 * (1.0 + std::f64::consts::E * z)).sqrt();
        let p = if p.im < 0.0 { -p } else { p };
        -1.0 + p - p * p / 3.0 + 11.0 / 72.0 * p * p * p
    } else {
        let l1 = C::new(x.ln(), std::f64::consts::PI);
        l1 - l1.ln()
    };
    for _ in 0..100 {
        let ew = w.exp();
        let f = w * ew - z;
        let wp1 = w + 1.0;
        if wp1.norm() < 1e-300 {
            break;
        }
        let step = f / (ew * wp1 - (w + 2.0) * f / (2.0 * wp1));
        w -= step;
        if step.norm() <= 1e-16 * w.norm().max(1e-300) {
            break;
        }
    }
    w
}

/// The dominant mode of the nominal loop lambda y' = A - y(t - theta0) (see the module docs).
pub fn nominal_dominant_mode(lambda_s: f64, theta0_s: f64) -> DominantMode {
    use num_complex::Complex64 as C;
    let x = theta0_s / lambda_s;
    if x < 1e-3 {
        // W0(-x) = -sum n^{n-1} x^n / n!, so p = W0/theta0 = -(1/lambda) sum n^{n-1} x^{n-1}/n!:
        // exact to rounding for x < 1e-3 with 8 terms, and right for theta0 = 0 or subnormal.
        let mut sum = 0.0;
        let mut xp = 1.0;
        let mut fact = 1.0;
        for n in 1..=8_i32 {
            fact *= f64::from(n);
            sum += f64::from(n).powi(n - 1) / fact * xp;
            xp *= x;
        }
        return DominantMode {
            pole: C::new(-sum / lambda_s, 0.0),
            one_plus_w: C::new(1.0 - x * sum, 0.0),
            pair: false,
        };
    }
    let w = lambert_w0_of_minus(x);
    let pair = w.im.abs() > 1e-12 * w.norm();
    let w = if pair { w } else { C::new(w.re, 0.0) };
    DominantMode {
        pole: w / theta0_s,
        one_plus_w: 1.0 + w,
        pair,
    }
}

impl DominantMode {
    /// sum over the dominant pole(s) of e^{p t} / (1 + theta0 p) (real), t >= 0.
    fn term(&self, t: f64) -> f64 {
        let pt = self.pole * t;
        if pt.re.is_nan() || pt.re <= -745.0 {
            return 0.0;
        }
        let v = pt.exp() / self.one_plus_w;
        if self.pair { 2.0 * v.re } else { v.re }
    }
}

/// The exact step response of the nominal loop (see the module docs), sampled at
/// `sample_period_s` for `duration_s`. Returns (t, y, y') with y' the exact derivative.
/// theta0 = 0 is the delay-free loop y = A (1 - e^{-t/lambda}).
pub fn nominal_loop_step(
    lambda_s: f64,
    theta0_s: f64,
    amplitude_rev: f64,
    duration_s: f64,
    sample_period_s: f64,
) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let a = amplitude_rev;
    let ratio = theta0_s / lambda_s;
    let count = nominal_loop_pieces(theta0_s, duration_s);
    // Pieces of x = y(t) - A, s = t - theta0, on s in [n theta0, (n+1) theta0], in sigma.
    let mut pieces: Vec<Vec<f64>> = Vec::with_capacity(count + 1);
    let mut prev = vec![-a]; // x on s <= 0
    for _ in 0..count {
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
    // pieces[0] is the history (s <= 0); pieces[n + 1] covers interval n, n < count.
    let mode = nominal_dominant_mode(lambda_s, theta0_s);
    let covered_s = count as f64 * theta0_s;
    // y(t): 0 up to theta0, then the pieces, then A (1 - dominant modes).
    let eval_y = |t: f64| -> f64 {
        if t <= theta0_s {
            return 0.0;
        }
        let s = t - theta0_s;
        if count > 0 && s < covered_s {
            let n = ((s / theta0_s).floor() as usize).min(count - 1);
            let sigma = s / theta0_s - n as f64;
            a + pieces[n + 1]
                .iter()
                .rev()
                .fold(0.0, |acc, c| acc * sigma + c)
        } else {
            a * (1.0 - mode.term(t))
        }
    };
    let n = sample_count(duration_s, sample_period_s);
    let mut t = Vec::with_capacity(n);
    let mut y = Vec::with_capacity(n);
    let mut dy = Vec::with_capacity(n);
    for k in 0..n {
        let tk = k as f64 * sample_period_s;
        // y'(t) = (r(t - theta0) - y(t - theta0)) / lambda, zero before the delay.
        let dyk = if theta0_s > 0.0 && tk <= theta0_s {
            0.0
        } else {
            (a - eval_y(tk - theta0_s)) / lambda_s
        };
        t.push(tk);
        y.push(eval_y(tk));
        dy.push(dyk);
    }
    (t, y, dy)
}

/// Most segments of the delay history of [`plant_loop_step`] (48 bytes each).
pub const MAX_HISTORY_SEGMENTS: usize = 1 << 18;
/// Most integration steps of [`plant_loop_step`].
pub const MAX_RK_STEPS: usize = 1 << 25;

/// The integration grid [`plant_loop_step`] uses: step, history bound and step count.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantLoopPlan {
    /// Integration step h, s.
    pub step_s: f64,
    /// Bound on the segments of the delay history kept at once.
    pub history_segments: usize,
    /// Number of integration steps over the duration (breakpoints included).
    pub steps: usize,
}

/// The grid of [`plant_loop_step`] for a plant alone: [`controller_loop_plan`]'s with tau
/// as the only time scale, h = min(T, tau/10)/4 and at most tau/2 (RK4 stability of the
/// velocity mode), lengthened where the delay history over min(theta, duration) would exceed
/// [`MAX_HISTORY_SEGMENTS`]; an error where that breaks the stability bound or needs more than
/// [`MAX_RK_STEPS`] steps.
pub fn plant_loop_plan(
    plant: &PlantParams,
    duration_s: f64,
    sample_period_s: f64,
) -> Result<PlantLoopPlan, SimError> {
    loop_plan(
        plant,
        0.5 * plant.tau(),
        plant.tau(),
        duration_s,
        sample_period_s,
        ACCURATE_STEPS_PER_SAMPLE,
    )
}

/// RK4 steps per sampling period (and per tenth of the loop's fastest time scale, where that
/// is shorter) of [`plant_loop_step`]: every number printed. On Table 2's members under the
/// IMC-PD the response is within 2e-8 of the step of a 128 times finer integration, and
/// within the tolerances of independent solutions (tests/core/sim_linear.rs).
pub const ACCURATE_STEPS_PER_SAMPLE: f64 = 4.0;
/// RK4 steps per sampling period for display ([`plant_loop_step_with`]): 4 times fewer than
/// [`ACCURATE_STEPS_PER_SAMPLE`], within 5e-6 of the step of the accurate response on
/// Table 2's members from lambda = 0.07 to 0.265 s (1.6e-6 measured; tests/core/sim_linear.rs),
/// far under a pixel.
pub const DISPLAY_STEPS_PER_SAMPLE: f64 = 1.0;
/// Steps per fastest time scale of the loop at one step per sample: the grid follows a loop
/// faster than the paper's (at Table 2's scale the sampling period, 0.0084 s, is about a tenth
/// of the fastest member's tau) instead of staying at the sampling period.
pub const STEPS_PER_TIME_SCALE: f64 = 10.0;

/// The grid of [`controller_loop_step`] for `c`: h = min(T, s/10)/`steps_per_sample`, s the
/// loop's fastest time scale ([`loop_time_scale_s`]), and at most the RK4 stability bounds
/// tau/2 and, where Tf > 0, Tf/2 and sqrt(Tf tau / (K |Kd|))/2 (module docs).
pub fn controller_loop_plan(
    plant: &PlantParams,
    c: &Controller,
    duration_s: f64,
    sample_period_s: f64,
    steps_per_sample: f64,
) -> Result<PlantLoopPlan, SimError> {
    let mut h_stable = 0.5 * plant.tau();
    let tf = c.tf_s();
    if tf > 0.0 {
        h_stable = h_stable.min(0.5 * tf);
        if c.kd() != 0.0 {
            h_stable = h_stable.min(0.5 * (tf * plant.tau() / (plant.k() * c.kd().abs())).sqrt());
        }
    }
    loop_plan(
        plant,
        h_stable,
        loop_time_scale_s(plant, c),
        duration_s,
        sample_period_s,
        steps_per_sample,
    )
}

/// The fastest time scale of the loop of `plant` under `c`, s: the plant's tau, and those the
/// controller's terms give the loop (each the time over which that term alone would move the
/// loop by its own size): tau/(K |Kd|) for the ideal derivative, Tf and
/// sqrt(Tf tau/(K |Kd|)) for the filtered one, sqrt(tau/(K |Kp|)) for the proportional
/// term's oscillation and (tau/(K |Ki|))^(1/3) for the integral's. A pure delay adds none: the
/// grid is cut at its multiples.
pub fn loop_time_scale_s(plant: &PlantParams, c: &Controller) -> f64 {
    let (k, tau) = (plant.k().abs(), plant.tau());
    let (kp, ki, kd, tf) = (c.kp().abs(), c.ki().abs(), c.kd().abs(), c.tf_s());
    let mut s = tau;
    let mut fold = |x: f64| {
        if x.is_finite() && x > 0.0 {
            s = s.min(x);
        }
    };
    if kd > 0.0 {
        if tf > 0.0 {
            fold(tf);
            fold((tf * tau / (k * kd)).sqrt());
        } else {
            fold(tau / (k * kd));
        }
    }
    if kp > 0.0 {
        fold((tau / (k * kp)).sqrt());
    }
    if ki > 0.0 {
        fold((tau / (k * ki)).cbrt());
    }
    s
}

fn loop_plan(
    plant: &PlantParams,
    h_stable: f64,
    time_scale_s: f64,
    duration_s: f64,
    sample_period_s: f64,
    steps_per_sample: f64,
) -> Result<PlantLoopPlan, SimError> {
    let mut h =
        (sample_period_s.min(time_scale_s / STEPS_PER_TIME_SCALE) / steps_per_sample).min(h_stable);
    let span = plant.theta().min(duration_s);
    if span / h > (MAX_HISTORY_SEGMENTS - 8) as f64 {
        h = span / (MAX_HISTORY_SEGMENTS - 8) as f64;
        if h > h_stable {
            return Err(SimError::TooManySteps {
                what: "delay-history segments",
                needed: span / h_stable,
                max: MAX_HISTORY_SEGMENTS,
            });
        }
    }
    let steps = (duration_s / h).ceil() + 4.0;
    if steps.is_nan() || steps > MAX_RK_STEPS as f64 {
        return Err(SimError::TooManySteps {
            what: "integration steps",
            needed: steps,
            max: MAX_RK_STEPS,
        });
    }
    Ok(PlantLoopPlan {
        step_s: h,
        history_segments: ((span / h).ceil() as usize + 4).min(MAX_HISTORY_SEGMENTS),
        steps: steps as usize,
    })
}

/// Which limit a query of the delayed input takes where it jumps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Side {
    Left,
    Right,
}

/// One step of the history of the controller output u: cubic Hermite data on [t0, t1], right
/// limits at t0, left limits at t1.
#[derive(Debug, Clone, Copy)]
struct Segment {
    t0: f64,
    t1: f64,
    w0: f64,
    dw0: f64,
    w1: f64,
    dw1: f64,
}

impl Segment {
    fn eval(&self, q: f64) -> f64 {
        let h = self.t1 - self.t0;
        if h <= 0.0 {
            return self.w0;
        }
        let s = ((q - self.t0) / h).clamp(0.0, 1.0);
        hermite(s, h, self.w0, self.dw0, self.w1, self.dw1)
    }
}

fn hermite(s: f64, h: f64, y0: f64, d0: f64, y1: f64, d1: f64) -> f64 {
    let s2 = s * s;
    let s3 = s2 * s;
    (2.0 * s3 - 3.0 * s2 + 1.0) * y0
        + (s3 - 2.0 * s2 + s) * h * d0
        + (-2.0 * s3 + 3.0 * s2) * y1
        + (s3 - s2) * h * d1
}

/// Sampled (t, y, u) of a linear reference.
pub type SampledSignals = (Vec<f64>, Vec<f64>, Vec<f64>);

/// The step response of `plant` under the ideal c(s) = Kc (1 + Td s), exact delay (see the
/// module docs), sampled at `sample_period_s`. Returns (t, y, u) with u without the impulse.
pub fn plant_loop_step(
    plant: &PlantParams,
    c: &ImcPd,
    amplitude_rev: f64,
    duration_s: f64,
    sample_period_s: f64,
) -> Result<SampledSignals, SimError> {
    plant_loop_step_with(
        plant,
        c,
        amplitude_rev,
        duration_s,
        sample_period_s,
        ACCURATE_STEPS_PER_SAMPLE,
    )
}

/// [`plant_loop_step`] with h = [`controller_loop_plan`]'s for `steps_per_sample`:
/// [`ACCURATE_STEPS_PER_SAMPLE`] there, [`DISPLAY_STEPS_PER_SAMPLE`] for plots that follow a
/// slider. The IMC-PD's loop is [`controller_loop_step`]'s with Kp = Kc, Kd = Kc Td.
pub fn plant_loop_step_with(
    plant: &PlantParams,
    c: &ImcPd,
    amplitude_rev: f64,
    duration_s: f64,
    sample_period_s: f64,
    steps_per_sample: f64,
) -> Result<SampledSignals, SimError> {
    controller_loop_step(
        plant,
        &Controller::imc_pd(c),
        amplitude_rev,
        duration_s,
        sample_period_s,
        steps_per_sample,
    )
}

/// The state of [`controller_loop_step`]: the plant's y and v = y', the integral z of e and
/// the derivative filter's x.
#[derive(Debug, Clone, Copy, Default)]
struct LoopState {
    y: f64,
    v: f64,
    z: f64,
    x: f64,
}

impl LoopState {
    /// self + h d.
    fn plus(&self, h: f64, d: &LoopState) -> Self {
        Self {
            y: self.y + h * d.y,
            v: self.v + h * d.v,
            z: self.z + h * d.z,
            x: self.x + h * d.x,
        }
    }

    fn is_finite(&self) -> bool {
        self.y.is_finite() && self.v.is_finite() && self.z.is_finite() && self.x.is_finite()
    }
}

/// The step response of `plant` under any continuous PD, PI or PID `c`, exact delay (see the
/// module docs), sampled at `sample_period_s`, with h = [`controller_loop_plan`]'s. Returns
/// (t, y, u) with u without the ideal derivative's impulse.
pub fn controller_loop_step(
    plant: &PlantParams,
    c: &Controller,
    amplitude_rev: f64,
    duration_s: f64,
    sample_period_s: f64,
    steps_per_sample: f64,
) -> Result<SampledSignals, SimError> {
    use std::collections::VecDeque;
    let plan = controller_loop_plan(plant, c, duration_s, sample_period_s, steps_per_sample)?;
    let (k, tau, theta) = (plant.k(), plant.tau(), plant.theta());
    let (kp, ki, kd, tf) = (c.kp(), c.ki(), c.kd(), c.tf_s());
    let a = amplitude_rev;
    let h = plan.step_s;
    // The ideal derivative's impulse Kd A delta(t), delayed, as a jump of v.
    let jump = if tf > 0.0 { 0.0 } else { k * kd * a / tau };
    // The controller's output and its slope (given v') for t > 0.
    let u_of = |s: &LoopState| -> f64 {
        let e = a - s.y;
        let d = if tf > 0.0 {
            kd / tf * (e - s.x)
        } else {
            -kd * s.v
        };
        kp * e + ki * s.z + d
    };
    let du_of = |s: &LoopState, dv: f64| -> f64 {
        let e = a - s.y;
        let dd = if tf > 0.0 {
            kd / tf * (-s.v - (e - s.x) / tf)
        } else {
            -kd * dv
        };
        -kp * s.v + ki * e + dd
    };
    // The state's derivative under the delayed controller output ud.
    let deriv = |s: &LoopState, ud: f64| -> LoopState {
        let e = a - s.y;
        LoopState {
            y: s.v,
            v: (k * ud - s.v) / tau,
            z: e,
            x: if tf > 0.0 { (e - s.x) / tf } else { 0.0 },
        }
    };
    let mut history: VecDeque<Segment> = VecDeque::with_capacity(plan.history_segments + 2);
    // The delayed u at time q = s - theta: 0 before the step, else the history or the
    // provisional segment of the current step (delay shorter than the step). u jumps where
    // segments meet (at t = 0, and at theta under the ideal derivative's impulse), so a query
    // at a boundary says which side it wants: `Side::Right` at the start of a step (the value
    // the step starts from), `Side::Left` for the stages inside a step and at its end (a step
    // that ends at a jump of the delayed input integrates up to it, not past it; taking the
    // right limit there costs an O(h) error that no finer step removes).
    let delayed = |history: &VecDeque<Segment>, prov: &Segment, q: f64, side: Side| -> f64 {
        let starts_by = |t0: f64| match side {
            Side::Right => t0 <= q,
            Side::Left => t0 < q,
        };
        if q < 0.0 || (side == Side::Left && q == 0.0) {
            0.0
        } else if starts_by(prov.t0) {
            prov.eval(q)
        } else {
            // Unreachable without a segment: the first one (t0 = 0) is kept while a query
            // q >= 0 can come (theta <= end + h).
            let i = history.partition_point(|sg| starts_by(sg.t0));
            history
                .get(i.saturating_sub(1))
                .map_or(prov.w0, |sg| sg.eval(q))
        }
    };
    let n_out = sample_count(duration_s, sample_period_s);
    let mut t_out = Vec::with_capacity(n_out);
    let mut y_out = Vec::with_capacity(n_out);
    let mut u_out = Vec::with_capacity(n_out);
    let mut t = 0.0_f64;
    let mut st = LoopState::default();
    let breakpoints = [theta, 2.0 * theta, 3.0 * theta];
    if theta == 0.0 {
        st.v += jump;
    }
    let mut ud_now = if theta == 0.0 { u_of(&st) } else { 0.0 };
    let mut next_sample = 0usize;
    let t_end = (n_out - 1) as f64 * sample_period_s;
    let mut guard = 0usize;
    loop {
        // Step end: h, cut at the breakpoints (kinks of the solution) and the end.
        let mut t1 = t + h;
        for &b in &breakpoints {
            if b > t && b < t1 + 1e-9 * h {
                t1 = b;
                break;
            }
        }
        let hs = t1 - t;
        let d0 = deriv(&st, ud_now);
        let u0 = u_of(&st);
        let du0 = du_of(&st, d0.v);
        // RK4 on the state; the delayed u from the history, or with theta = 0 from the stage.
        let mut prov = Segment {
            t0: t,
            t1,
            w0: u0,
            dw0: du0,
            w1: u0 + hs * du0,
            dw1: du0,
        };
        let overlap = theta > 0.0 && t1 - theta > t;
        let passes = if overlap { 4 } else { 1 };
        let (mut st1, mut ud1, mut d1) = (st, ud_now, d0);
        for _ in 0..passes {
            let ud = |s: f64, x: &LoopState, side: Side| {
                if theta == 0.0 {
                    u_of(x)
                } else {
                    delayed(&history, &prov, s - theta, side)
                }
            };
            let f = |s: f64, x: &LoopState| deriv(x, ud(s, x, Side::Left));
            let k1 = d0;
            let k2 = f(t + 0.5 * hs, &st.plus(0.5 * hs, &k1));
            let k3 = f(t + 0.5 * hs, &st.plus(0.5 * hs, &k2));
            let k4 = f(t1, &st.plus(hs, &k3));
            let mut sum = k1;
            for (kk, wgt) in [(k2, 2.0), (k3, 2.0), (k4, 1.0)] {
                sum = sum.plus(wgt, &kk);
            }
            st1 = st.plus(hs / 6.0, &sum);
            // The end of this step (left limit: its samples' slope, its segment's end) and
            // the start of the next (right limit).
            d1 = deriv(&st1, ud(t1, &st1, Side::Left));
            ud1 = ud(t1, &st1, Side::Right);
            prov.w1 = u_of(&st1);
            prov.dw1 = du_of(&st1, d1.v);
        }
        // Samples in [t, t1) (and the last one at the end), by cubic Hermite on the state.
        while next_sample < n_out {
            let ts = next_sample as f64 * sample_period_s;
            let last = t1 >= t_end;
            if !(ts < t1 || (last && ts <= t1 + 1e-9 * h)) {
                break;
            }
            let s = if hs > 0.0 {
                ((ts - t) / hs).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let at = LoopState {
                y: hermite(s, hs, st.y, d0.y, st1.y, d1.y),
                v: hermite(s, hs, st.v, d0.v, st1.v, d1.v),
                z: hermite(s, hs, st.z, d0.z, st1.z, d1.z),
                x: hermite(s, hs, st.x, d0.x, st1.x, d1.x),
            };
            t_out.push(ts);
            y_out.push(at.y);
            u_out.push(u_of(&at));
            next_sample += 1;
        }
        if !st1.is_finite() {
            return Err(SimError::NonFinite);
        }
        if next_sample >= n_out {
            break;
        }
        // Keep the segments a later query can reach: t1 >= (next t) - theta - h.
        if t + theta <= t_end + h {
            history.push_back(prov);
        }
        while history.len() > 1 && history[1].t1 < t1 - theta - 2.0 * h {
            history.pop_front();
        }
        t = t1;
        st = st1;
        ud_now = ud1;
        if theta > 0.0 && t == theta {
            // The delayed Dirac impulse of Kd r'.
            st.v += jump;
            ud_now = delayed(&history, &prov, 0.0, Side::Right);
        }
        guard += 1;
        if guard > plan.steps + 8 {
            return Err(SimError::TooManySteps {
                what: "integration steps",
                needed: guard as f64,
                max: plan.steps,
            });
        }
    }
    Ok((t_out, y_out, u_out))
}
