//! Independent oracles for the analysis tests, written from the definitions and not from
//! the library's code paths.
#![allow(dead_code)]

use num_complex::Complex64;
use robust_servo_core::model::{ParamBox, PlantParams};
use std::f64::consts::PI;

/// A proptest runner of `cases` cases drawn from the ChaCha stream of `seed` (the same cases
/// on every run and machine) that writes no regression file.
pub fn seeded_runner(cases: u32, seed: u64) -> proptest::test_runner::TestRunner {
    seeded_runner_shrinking(
        cases,
        seed,
        proptest::test_runner::Config::default().max_shrink_iters,
    )
}

/// [`seeded_runner`] that shrinks a failing case at most `max_shrink_iters` times (a case
/// that costs seconds would otherwise shrink for an hour).
pub fn seeded_runner_shrinking(
    cases: u32,
    seed: u64,
    max_shrink_iters: u32,
) -> proptest::test_runner::TestRunner {
    use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
    let mut bytes = [0u8; 32];
    bytes[..8].copy_from_slice(&seed.to_le_bytes());
    TestRunner::new_with_rng(
        Config {
            cases,
            max_shrink_iters,
            failure_persistence: None,
            ..Config::default()
        },
        TestRng::from_seed(RngAlgorithm::ChaCha, &bytes),
    )
}

/// L(jw, q) = K e^{-jw theta} (1 + jw tau0) / (lambda K0 jw (1 + jw tau)), straight from Eqs. 1, 18-20.
pub fn loop_value(q: &PlantParams, nominal: &PlantParams, lambda: f64, w: f64) -> Complex64 {
    let jw = Complex64::new(0.0, w);
    let c = (1.0 + jw * nominal.tau()) / (lambda * nominal.k());
    q.k() * (-jw * q.theta()).exp() / (jw * (1.0 + jw * q.tau())) * c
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
    let c = (1.0 + jw * nominal.tau()) / (lambda * nominal.k());
    let r_of = |tau: f64| z * jw * (1.0 + jw * tau) / c;
    let mag = |tau: f64| r_of(tau).norm();
    // |r| grows with tau: find the tau sub-interval where K- <= |r| <= K+ by bisection.
    let solve = |target: f64| -> f64 {
        // smallest tau in [lo, hi] with mag(tau) >= target (returns hi if none).
        let (mut lo, mut hi) = (b.tau().lo(), b.tau().hi());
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
    let tau_a = solve(b.k().lo() * (1.0 - rel));
    if !tau_a.is_finite() {
        return false;
    }
    let tau_b = {
        let target = b.k().hi() * (1.0 + rel);
        if mag(b.tau().hi()) <= target {
            b.tau().hi()
        } else if mag(b.tau().lo()) > target {
            return false;
        } else {
            let (mut lo, mut hi) = (b.tau().lo(), b.tau().hi());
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
    let lo = w * b.theta().lo() + phi_a - 1e-12;
    let hi = w * b.theta().hi() + phi_b + 1e-12;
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
                out.push(
                    PlantParams::new(
                        lin(b.k().lo(), b.k().hi(), i),
                        lin(b.tau().lo(), b.tau().hi(), j),
                        lin(b.theta().lo(), b.theta().hi(), k),
                    )
                    .unwrap(),
                );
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
    for &x in &[b.k().lo(), b.k().hi()] {
        for &y in &[b.tau().lo(), b.tau().hi()] {
            for i in 0..per_edge {
                let q = PlantParams::new(x, y, lin(b.theta().lo(), b.theta().hi(), i)).unwrap();
                out.push(loop_value(&q, nominal, lambda, w));
            }
        }
        for &y in &[b.theta().lo(), b.theta().hi()] {
            for i in 0..per_edge {
                let q = PlantParams::new(x, lin(b.tau().lo(), b.tau().hi(), i), y).unwrap();
                out.push(loop_value(&q, nominal, lambda, w));
            }
        }
    }
    for &x in &[b.tau().lo(), b.tau().hi()] {
        for &y in &[b.theta().lo(), b.theta().hi()] {
            for i in 0..per_edge {
                let q = PlantParams::new(lin(b.k().lo(), b.k().hi(), i), x, y).unwrap();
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
    let q = &plant.param_box();
    let a = z * Complex64::new(0.0, w) / c.freq_response(w);
    let m = a.norm();
    if m == 0.0 {
        return false;
    }
    // |a| sqrt(1 + (w tau)^2) in [K-, K+]  <=>  w tau in [x_min, x_max].
    let x_for = |k: f64| ((k / m).powi(2) - 1.0).max(0.0).sqrt();
    if q.k().hi() < m {
        return false;
    }
    let x_min = x_for(q.k().lo()).max(w * q.tau().lo());
    let x_max = x_for(q.k().hi()).min(w * q.tau().hi());
    if x_max < x_min {
        return false;
    }
    let phi0 = a.arg() + x_min.atan();
    let phi1 = a.arg() + x_max.atan();
    let (b0, b1) = (-w * q.theta().hi(), -w * q.theta().lo());
    // Some k with [b0 + 2 pi k, b1 + 2 pi k] meeting [phi0, phi1].
    let k_lo = ((phi0 - b1) / (2.0 * PI)).ceil();
    let k_hi = ((phi1 - b0) / (2.0 * PI)).floor();
    k_lo <= k_hi
}

/// L(jw) = C(jw) p(jw, q) for C = Kp + Ki/s + Kd s/(Tf s + 1), straight from the definitions.
pub fn member_loop(c: &robust_servo_core::model::Controller, q: &PlantParams, w: f64) -> Complex64 {
    loop_at(c, q, Complex64::new(0.0, w))
}

fn loop_at(c: &robust_servo_core::model::Controller, q: &PlantParams, s: Complex64) -> Complex64 {
    let cs = c.kp() + c.ki() / s + c.kd() * s / (c.tf_s() * s + 1.0);
    cs * q.k() * (-q.theta() * s).exp() / (s * (q.tau() * s + 1.0))
}

/// The rightmost root of 1 + C(s) p(s, q) = 0 that Newton's method (central-difference
/// derivative) finds from a grid of starts over the region of the closed right half-plane where
/// roots can lie (|C p| >= 1 needs |s| <= R, from |e^{-theta s}| <= 1 there), from the frequencies
/// where the member's Nyquist curve crosses the negative real axis (a dense scan), and from the
/// real axis. Roots at the loop's poles (s = 0, -1/tau, -1/Tf) are discarded.
pub fn rightmost_root(c: &robust_servo_core::model::Controller, q: &PlantParams) -> Complex64 {
    let f = |s: Complex64| 1.0 + loop_at(c, q, s);
    let bound = |r: f64| {
        q.k() * (c.kp().abs() + c.ki().abs() / r + c.kd().abs() * r / (c.tf_s() * r).max(1.0))
            / (r * (q.tau() * r).max(1.0))
    };
    let mut r = 1e-12;
    while bound(r) >= 1.0 && r < 1e300 {
        r *= 1.5;
    }
    let r = r * 1.5;
    let mut starts = Vec::new();
    for a in [0.0, 0.01, 0.1, 0.4, 1.0] {
        starts.push(Complex64::new(a * r, 0.0));
        for i in 0..=40 {
            let b = r * 1e-4 * 1e4f64.powf(i as f64 / 40.0);
            starts.push(Complex64::new(a * r, b));
        }
    }
    // Crossings of the negative real axis, from a dense scan of Im L.
    let (lo, hi) = (r * 1e-6, r * 2.0);
    let n = 20000;
    let mut prev: Option<(f64, Complex64)> = None;
    for i in 0..=n {
        let w = lo * (hi / lo).powf(i as f64 / n as f64);
        let l = member_loop(c, q, w);
        if let Some((wp, lp)) = prev
            && lp.im.signum() != l.im.signum()
            && (lp.re < 0.0 || l.re < 0.0)
        {
            starts.push(Complex64::new(0.0, (wp * w).sqrt()));
        }
        prev = Some((w, l));
    }
    let poles = [
        0.0,
        -1.0 / q.tau(),
        if c.tf_s() > 0.0 { -1.0 / c.tf_s() } else { 0.0 },
    ];
    let mut best = Complex64::new(f64::NEG_INFINITY, 0.0);
    for s0 in starts {
        let mut s = s0;
        let mut ok = false;
        for _ in 0..80 {
            let h = 1e-7 * (1.0 + s.norm());
            let fs = f(s);
            let d = (f(s + h) - f(s - h)) / (2.0 * h);
            if !fs.is_finite() || !d.is_finite() || d.norm() == 0.0 {
                break;
            }
            let step = fs / d;
            s -= step;
            if step.norm() < 1e-13 * (1.0 + s.norm()) {
                ok = true;
                break;
            }
        }
        let at_pole = poles
            .iter()
            .any(|&p| (s - p).norm() < 1e-6 * (1.0 + p.abs()));
        if ok && !at_pole && f(s).norm() < 1e-8 && s.re > best.re {
            best = s;
        }
    }
    best
}

/// Whether the member's closed loop under C has a root with Re s >= 0.
pub fn closed_loop_unstable(c: &robust_servo_core::model::Controller, q: &PlantParams) -> bool {
    rightmost_root(c, q).re >= 0.0
}

/// A random controller of the kind `kind` (0 PD, 1 PI, 2 PID) on the family's scales, from four
/// numbers in [0, 1): gains about the IMC-PD's at lambda ~ theta0 .. 10 theta0.
pub fn random_controller(
    kind: u8,
    v: &[f64; 4],
    up: &robust_servo_core::model::UncertainPlant,
) -> robust_servo_core::model::Controller {
    use robust_servo_core::model::Controller;
    let n = &up.nominal();
    let kc = 1.0 / ((0.5 + 8.0 * v[0]) * n.theta().max(1e-3 * n.tau()) * n.k());
    let td = n.tau() * (0.1 + 2.0 * v[1]);
    let ti = (n.tau() + n.theta()) * (0.3 + 8.0 * v[2]);
    let tf = td * 0.1 * v[3];
    match kind {
        0 => Controller::pd(kc, kc * td, tf).unwrap(),
        1 => Controller::pi(kc * 0.3, kc * 0.3 / ti).unwrap(),
        _ => Controller::pid(kc, kc / ti, kc * td, tf).unwrap(),
    }
}
