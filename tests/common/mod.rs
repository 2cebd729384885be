//! Independent oracles for the analysis tests, written from the definitions and not from
//! the library's code paths.
#![allow(dead_code)]

use num_complex::Complex64;
use robust_servo_core::model::{ParamBox, PlantParams};
use std::f64::consts::PI;

/// L(jw, q) = K e^{-jw theta} (1 + jw tau0) / (lambda K0 jw (1 + jw tau)), straight from Eqs. 1, 18-20.
pub fn loop_value(q: &PlantParams, nominal: &PlantParams, lambda: f64, w: f64) -> Complex64 {
    let jw = Complex64::new(0.0, w);
    let c = (1.0 + jw * nominal.tau) / (lambda * nominal.k);
    q.k * (-jw * q.theta).exp() / (jw * (1.0 + jw * q.tau)) * c
}

/// Exact membership of z in the value set, in the form of the reference notes, solved with
/// a bisection on tau for the magnitude condition and an integer winding search for the phase:
/// z in V iff some tau in [tau-, tau+] makes r = z jw (1 + jw tau) / c real-positive-scaled
/// with |r| in [K-, K+] and arg r = -w theta + 2 pi n for some theta in [theta-, theta+], n integer.
pub fn in_value_set(
    z: Complex64,
    b: &ParamBox,
    nominal: &PlantParams,
    lambda: f64,
    w: f64,
) -> bool {
    let jw = Complex64::new(0.0, w);
    let c = (1.0 + jw * nominal.tau) / (lambda * nominal.k);
    let r_of = |tau: f64| z * jw * (1.0 + jw * tau) / c;
    let mag = |tau: f64| r_of(tau).norm();
    // |r| grows with tau: find the tau sub-interval where K- <= |r| <= K+ by bisection.
    let solve = |target: f64| -> f64 {
        // smallest tau in [lo, hi] with mag(tau) >= target (returns hi if none).
        let (mut lo, mut hi) = (b.tau.lo, b.tau.hi);
        if mag(lo) >= target {
            return lo;
        }
        if mag(hi) < target {
            return f64::INFINITY;
        }
        for _ in 0..110 {
            let mid = 0.5 * (lo + hi);
            if mag(mid) >= target {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        hi
    };
    let rel = 1e-12;
    let tau_a = solve(b.k.lo * (1.0 - rel));
    if !tau_a.is_finite() {
        return false;
    }
    let tau_b = {
        let target = b.k.hi * (1.0 + rel);
        if mag(b.tau.hi) <= target {
            b.tau.hi
        } else if mag(b.tau.lo) > target {
            return false;
        } else {
            let (mut lo, mut hi) = (b.tau.lo, b.tau.hi);
            for _ in 0..110 {
                let mid = 0.5 * (lo + hi);
                if mag(mid) <= target {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            lo
        }
    };
    if tau_b < tau_a {
        return false;
    }
    // Phase of r, unwrapped: arg r(tau) = arg r(tau_a) + atan(w tau) - atan(w tau_a).
    let phi_a = r_of(tau_a).arg();
    let phi_b = phi_a + (w * tau_b).atan() - (w * tau_a).atan();
    // Need 2 pi n in [w theta- + phi_a, w theta+ + phi_b] for an integer n.
    let lo = w * b.theta.lo + phi_a - 1e-12;
    let hi = w * b.theta.hi + phi_b + 1e-12;
    let n = (lo / (2.0 * PI)).ceil();
    2.0 * PI * n <= hi
}

/// A dense sample of the box: n^3 grid points.
pub fn box_grid(b: &ParamBox, n: usize) -> Vec<PlantParams> {
    let lin = |lo: f64, hi: f64, i: usize| {
        if n == 1 {
            lo
        } else {
            lo + (hi - lo) * i as f64 / (n - 1) as f64
        }
    };
    let mut out = Vec::with_capacity(n * n * n);
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                out.push(PlantParams::new(
                    lin(b.k.lo, b.k.hi, i),
                    lin(b.tau.lo, b.tau.hi, j),
                    lin(b.theta.lo, b.theta.hi, k),
                ));
            }
        }
    }
    out
}

/// Points along the 12 edges of the box, `per_edge` each, evaluated directly from L(jw, q).
pub fn edge_samples(
    b: &ParamBox,
    nominal: &PlantParams,
    lambda: f64,
    w: f64,
    per_edge: usize,
) -> Vec<Complex64> {
    let mut out = Vec::new();
    let lin = |lo: f64, hi: f64, i: usize| lo + (hi - lo) * i as f64 / (per_edge - 1) as f64;
    for &x in &[b.k.lo, b.k.hi] {
        for &y in &[b.tau.lo, b.tau.hi] {
            for i in 0..per_edge {
                let q = PlantParams::new(x, y, lin(b.theta.lo, b.theta.hi, i));
                out.push(loop_value(&q, nominal, lambda, w));
            }
        }
        for &y in &[b.theta.lo, b.theta.hi] {
            for i in 0..per_edge {
                let q = PlantParams::new(x, lin(b.tau.lo, b.tau.hi, i), y);
                out.push(loop_value(&q, nominal, lambda, w));
            }
        }
    }
    for &x in &[b.tau.lo, b.tau.hi] {
        for &y in &[b.theta.lo, b.theta.hi] {
            for i in 0..per_edge {
                let q = PlantParams::new(lin(b.k.lo, b.k.hi, i), x, y);
                out.push(loop_value(&q, nominal, lambda, w));
            }
        }
    }
    out
}

/// Exact membership of z in V(jw) by the tau interval in closed form (the fill coverage test's
/// oracle, tests/app/fill_coverage.rs's module docs): with a = z jw / c(jw), |a| sqrt(1 + (w
/// tau)^2) in [K-, K+] gives the tau interval, over which arg r = arg a + atan(w tau) sweeps
/// [phi0, phi1]; z is in V iff some 2 pi k shift of [-w theta+, -w theta-] meets it.
pub fn in_value_set_by_tau_interval(
    plant: &robust_servo_core::model::UncertainPlant,
    c: &robust_servo_core::model::ImcPd,
    w: f64,
    z: Complex64,
) -> bool {
    let q = &plant.param_box;
    let a = z * Complex64::new(0.0, w) / c.freq_response(w);
    let m = a.norm();
    if m == 0.0 {
        return false;
    }
    // |a| sqrt(1 + (w tau)^2) in [K-, K+]  <=>  w tau in [x_min, x_max].
    let x_for = |k: f64| ((k / m).powi(2) - 1.0).max(0.0).sqrt();
    if q.k.hi < m {
        return false;
    }
    let x_min = x_for(q.k.lo).max(w * q.tau.lo);
    let x_max = x_for(q.k.hi).min(w * q.tau.hi);
    if x_max < x_min {
        return false;
    }
    let phi0 = a.arg() + x_min.atan();
    let phi1 = a.arg() + x_max.atan();
    let (b0, b1) = (-w * q.theta.hi, -w * q.theta.lo);
    // Some k with [b0 + 2 pi k, b1 + 2 pi k] meeting [phi0, phi1].
    let k_lo = ((phi0 - b1) / (2.0 * PI)).ceil();
    let k_hi = ((phi1 - b0) / (2.0 * PI)).floor();
    k_lo <= k_hi
}
