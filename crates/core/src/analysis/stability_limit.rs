//! The exact robust stability limit of the IMC-PD loop over the box: which lambda make some
//! member unstable, and which member.
//!
//! # Every phase crossover is a downward crossing
//! Under the IMC-PD (Kc = 1 / (lambda K0), Td = tau0) a member q = (K, tau, theta) has the loop
//! L(jw, q) = (K / K0) (1 + j w tau0) e^{-j w theta} / (lambda j w (1 + j w tau)), with phase
//! phi(w) = -pi/2 - atan(w tau) + atan(w tau0) - w theta and a magnitude that falls strictly
//! with w (d ln|L| / dw = -1 / (w (1 + w^2 tau0^2)) - w tau^2 / (1 + w^2 tau^2) < 0).
//!
//! At a phase crossover, phi(w) = -pi - 2 pi k (k >= 0), we have
//! w theta = pi/2 - atan(w tau) + atan(w tau0) + 2 pi k > atan(w tau0), and with u = w tau0,
//! atan(u) >= u / (1 + u^2) (equal at 0, and the derivative of the difference is
//! 2 u^2 / (1 + u^2)^2 >= 0), so theta > tau0 / (1 + u^2). Then
//! phi'(w) = tau0 / (1 + u^2) - tau / (1 + w^2 tau^2) - theta < 0: **the phase crosses each
//! level -pi - 2 pi k exactly once, downwards.** The k-th crossover w_k rises with k and the
//! magnitudes x_k = lambda |L(j w_k, q)| (the lambda-free magnitude, frame of lambda = 1) fall.
//!
//! # The member's limit and the box's
//! L has one pole at s = 0 and none in the right half-plane, so by the Nyquist criterion the
//! closed loop is stable iff the curve does not encircle -1. Each crossover left of -1 is a
//! clockwise crossing of the negative real axis and none is counter-clockwise, so member q is
//! stable iff lambda > x_0(q): its **first crossover reach**. At lambda = x_0(q) it has a pole
//! at j w_0; below, a pair in the right half-plane.
//!
//! The box is robustly stable iff lambda > sup over Q of x_0(q). The phase does not depend on
//! K, so w_0 does not, and x_0 grows linearly with K; theta only moves w_0 down
//! (dw_0/dtheta = -w / phi_w-derivative < 0) where |L| is larger, so x_0 grows with theta. The
//! supremum is therefore on the edge K = K+, theta = theta+, a maximum over tau in
//! [tau-, tau+] of a smooth function of one variable: sampled in log tau and refined by golden
//! sections. This holds for any box, thin (a parameter of zero width) or not, at any scale:
//! no frequency grid is involved.
//!
//! The nominal (tau = tau0) has w_0 = pi / (2 theta0) and x_0 = 2 theta0 / pi, the nominal
//! limit. For every lambda between that limit and the box's, the member q(t) on the segment
//! from the nominal to the box's critical member with x_0(q(t)) = lambda (continuity,
//! bisection) has L(j w_0, q(t)) = -1 exactly: the **event** at lambda, where -1 lies in the
//! value set V(j w_0), so the critical direction test's k_N and the disk test's |T0| l are both
//! >= 1 there. The design search puts those events into the peaks it reports.
//!
//! For theta+ = 0 no member has a crossover: every lambda > 0 is robust.

use crate::model::{PlantParams, UncertainPlant};
use crate::numerics::grid::log_grid_n;
use crate::numerics::maxima::refine_maxima;
use std::f64::consts::{FRAC_PI_2, PI};

/// A member of the box with its first phase crossover (frame of lambda = 1).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Crossover {
    pub plant: PlantParams,
    /// w_0, rad/s.
    pub omega_rad_s: f64,
    /// x_0 = |L(j w_0, q)| at lambda = 1, seconds: the member is stable iff lambda > x_0.
    pub reach_s: f64,
}

/// Samples of tau per decade of [tau-, tau+] (and at least [`MIN_TAU_SAMPLES`]).
const TAU_SAMPLES_PER_DECADE: f64 = 24.0;
const MIN_TAU_SAMPLES: usize = 33;
const MAX_TAU_SAMPLES: usize = 400;

/// The first phase crossover of `q` under the IMC-PD with Td = `tau0` (the unique root of
/// h(w) = w theta + atan(w tau) - atan(w tau0) - pi/2), None for theta = 0.
pub fn first_crossover_rad_s(q: &PlantParams, tau0: f64) -> Option<f64> {
    if q.theta().is_nan() || q.theta() <= 0.0 || !q.theta().is_finite() {
        return None;
    }
    let h = |w: f64| w * q.theta() + (w * q.tau()).atan() - (w * tau0).atan() - FRAC_PI_2;
    // h < 0 where w (theta + tau) <= pi/2 (atan x <= x), h > 0 where w theta >= pi (the atan
    // terms differ by less than pi/2); the root is unique (module docs), so plain bisection in
    // log w converges to it.
    let lo = FRAC_PI_2 / (q.theta() + q.tau());
    let hi = PI / q.theta();
    if !(lo > 0.0 && hi.is_finite()) {
        return None;
    }
    let h_lo = h(lo);
    if h_lo >= 0.0 {
        return Some(lo);
    }
    Some(crate::numerics::bisection::root(
        h,
        lo,
        hi,
        h_lo,
        crate::numerics::bisection::Midpoint::Geometric,
    ))
}

/// |L(jw, q)| at lambda = 1 under the IMC-PD of nominal gain `k0` and Td = `tau0`, computed
/// without overflow for large w tau.
pub fn unit_loop_magnitude(q: &PlantParams, k0: f64, tau0: f64, omega_rad_s: f64) -> f64 {
    let w = omega_rad_s;
    (q.k() / k0) * (w * tau0).hypot(1.0) / (w * (w * q.tau()).hypot(1.0))
}

/// The member's first crossover and its reach, None without a crossover.
pub fn crossover_of(q: &PlantParams, k0: f64, tau0: f64) -> Option<Crossover> {
    let w = first_crossover_rad_s(q, tau0)?;
    Some(Crossover {
        plant: *q,
        omega_rad_s: w,
        reach_s: unit_loop_magnitude(q, k0, tau0, w),
    })
}

/// The member of the box with the largest first-crossover reach: lambda_min of the exact
/// (critical direction) test is its reach. None for a delay-free box.
pub fn critical_member(plant: &UncertainPlant) -> Option<Crossover> {
    let (n, b) = (&plant.nominal(), &plant.param_box());
    if b.theta().hi().is_nan() || b.theta().hi() <= 0.0 {
        return None;
    }
    let member = |tau: f64| b.member(b.k().hi(), tau, b.theta().hi());
    let reach = |tau: f64| crossover_of(&member(tau), n.k(), n.tau()).map_or(0.0, |c| c.reach_s);
    let (lo, hi) = (b.tau().lo(), b.tau().hi());
    let best_tau = if hi > lo {
        let decades = (hi / lo).log10();
        let count = ((decades * TAU_SAMPLES_PER_DECADE).ceil() as usize)
            .clamp(MIN_TAU_SAMPLES, MAX_TAU_SAMPLES);
        let samples: Vec<(f64, f64)> = log_grid_n(lo, hi, count - 1)
            .into_iter()
            .map(|tau| (tau, reach(tau)))
            .collect();
        refine_maxima(&samples, reach).0
    } else {
        lo
    };
    crossover_of(&member(best_tau), n.k(), n.tau())
}

/// The event at `lambda_s`: a member on the segment from the nominal to `critical` whose first
/// crossover reach is `lambda_s` (so L(j w_0, q; lambda) = -1). None unless `lambda_s` lies
/// between the nominal's reach 2 theta0 / pi and the critical member's.
pub fn event_at(plant: &UncertainPlant, critical: &Crossover, lambda_s: f64) -> Option<Crossover> {
    let n = &plant.nominal();
    let q0 = n;
    let q1 = critical.plant;
    let along = |t: f64| {
        let b = &plant.param_box();
        b.member(
            q0.k() + t * (q1.k() - q0.k()),
            q0.tau() + t * (q1.tau() - q0.tau()),
            q0.theta() + t * (q1.theta() - q0.theta()),
        )
    };
    let reach = |t: f64| crossover_of(&along(t), n.k(), n.tau()).map_or(0.0, |c| c.reach_s);
    let (r_lo, r_hi) = (reach(0.0), critical.reach_s);
    if !(lambda_s >= r_lo && lambda_s <= r_hi) {
        return None;
    }
    let (_, hi) = crate::numerics::bisection::boundary_of(
        0.0,
        1.0,
        crate::numerics::bisection::Midpoint::Arithmetic,
        crate::numerics::bisection::to_machine_precision,
        |t| reach(t) < lambda_s,
    );
    crossover_of(&along(hi), n.k(), n.tau())
}
