//! lambda_min and the verdicts beyond the paper's data: families with small, large and zero
//! delays, thin boxes, one member, a gain spread no lambda survives. Every number is checked
//! against a reference written differently from the library:
//!
//! * CDT: the largest stability limit over members of the box. One member q is stable under
//!   the IMC-PD iff lambda > |L(jw_pc, q; lambda = 1)| at its phase crossovers (L scales as
//!   1/lambda); the crossovers are found here by a dense scan of the unwrapped phase and
//!   bisection. The members are the box's 12 edges sampled densely, the best refined by a
//!   golden section. No value set, critical line or edge image is involved.
//! * Disk: l(w) = max over the box of |p/p0 - 1|, by brute force over K in {K-, K+} (|aK - 1|
//!   is convex in K), tau sampled densely and refined, and theta in closed form (a rotation);
//!   then for each w the largest lambda with |T0(jw)| l(w) >= 1 from |T0| evaluated by complex
//!   arithmetic and bisection in lambda, maximised over a dense log grid of w.

use num_complex::Complex64;
use robust_servo_core::analysis::Verdict;
use robust_servo_core::analysis::design::{DesignSearch, LambdaMin, RobustnessTest};
use robust_servo_core::model::{
    Family, Member, Param, PlantParams, UncertainPlant, nominal_stability_limit,
};
use std::f64::consts::PI;

fn family(rows: &[(f64, f64, f64)]) -> Family {
    Family::new(
        rows.iter()
            .enumerate()
            .map(|(i, &(k, tau, theta))| Member {
                label: format!("m{i}"),
                amplitude_rev: None,
                params: PlantParams::new(k, tau, theta).unwrap(),
            })
            .collect(),
    )
    .unwrap()
}

fn table2_scaled(theta_factor: f64, tau_factor: f64) -> Family {
    Family::table2()
        .edited(|ms| {
            for m in ms {
                let p = m.params;
                m.params = PlantParams::new(p.k(), p.tau() * tau_factor, p.theta() * theta_factor)
                    .unwrap();
            }
        })
        .unwrap()
}

/// L(jw, q; lambda = 1) under the IMC-PD of the nominal.
fn loop1(q: &PlantParams, n: &PlantParams, w: f64) -> Complex64 {
    let jw = Complex64::new(0.0, w);
    q.k() / n.k() * (1.0 + jw * n.tau()) * Complex64::from_polar(1.0, -w * q.theta())
        / (jw * (1.0 + jw * q.tau()))
}

/// The stability limit of one member: max |L1| over its phase crossovers (0 if none).
fn member_limit(q: &PlantParams, n: &PlantParams) -> f64 {
    if q.theta() == 0.0 {
        return 0.0;
    }
    // Unwrapped phase: -pi/2 - w theta - atan(w tau) + atan(w tau0); scan until it is far
    // below -5 pi (|L1| falls like 1/w, so the first crossovers dominate).
    let phase = |w: f64| -PI / 2.0 - w * q.theta() - (w * q.tau()).atan() + (w * n.tau()).atan();
    let w_end = 12.0 * PI / q.theta();
    let w_start = 1e-3 / (q.theta() + q.tau() + n.tau());
    let steps = 4000;
    let mut best: f64 = 0.0;
    let mut prev = w_start;
    for i in 1..=steps {
        let w = w_start * (w_end / w_start).powf(i as f64 / steps as f64);
        for k in 0..3 {
            let target = -PI - 2.0 * PI * k as f64;
            let (fa, fb) = (phase(prev) - target, phase(w) - target);
            if fa > 0.0 && fb <= 0.0 || fa < 0.0 && fb >= 0.0 {
                let (mut a, mut b) = (prev, w);
                for _ in 0..100 {
                    let m = 0.5 * (a + b);
                    if (phase(m) - target > 0.0) == (fa > 0.0) {
                        a = m;
                    } else {
                        b = m;
                    }
                }
                best = best.max(loop1(q, n, 0.5 * (a + b)).norm());
            }
        }
        prev = w;
    }
    best
}

/// Golden-section maximum of f on [a, b].
fn golden(f: &dyn Fn(f64) -> f64, mut a: f64, mut b: f64) -> (f64, f64) {
    let r = (5f64.sqrt() - 1.0) / 2.0;
    let mut c = b - r * (b - a);
    let mut d = a + r * (b - a);
    for _ in 0..60 {
        if f(c) >= f(d) {
            b = d;
        } else {
            a = c;
        }
        c = b - r * (b - a);
        d = a + r * (b - a);
    }
    let x = 0.5 * (a + b);
    (x, f(x))
}

/// The CDT reference: max over the box's 12 edges, densely sampled and refined.
fn cdt_reference(up: &UncertainPlant) -> f64 {
    let (n, b) = (&up.nominal(), &up.param_box());
    let mut best: f64 = 0.0;
    let samples = 40;
    let lerp = |lo: f64, hi: f64, s: f64| lo + (hi - lo) * s;
    for a in b.k().bounds() {
        for c in b.tau().bounds() {
            for d in b.theta().bounds() {
                // The three edges through this vertex, varying one parameter each.
                let edges: [Box<dyn Fn(f64) -> PlantParams>; 3] = [
                    Box::new(move |s| {
                        PlantParams::new(lerp(b.k().lo(), b.k().hi(), s), c, d).unwrap()
                    }),
                    Box::new(move |s| {
                        PlantParams::new(a, lerp(b.tau().lo(), b.tau().hi(), s), d).unwrap()
                    }),
                    Box::new(move |s| {
                        PlantParams::new(a, c, lerp(b.theta().lo(), b.theta().hi(), s)).unwrap()
                    }),
                ];
                for edge in &edges {
                    let f = |s: f64| member_limit(&edge(s), n);
                    let mut best_s = 0.0;
                    let mut best_v = f64::NEG_INFINITY;
                    for i in 0..=samples {
                        let s = i as f64 / samples as f64;
                        let v = f(s);
                        if v > best_v {
                            (best_s, best_v) = (s, v);
                        }
                    }
                    let h = 1.0 / samples as f64;
                    let (_, refined) = golden(&f, (best_s - h).max(0.0), (best_s + h).min(1.0));
                    best = best.max(best_v).max(refined);
                }
            }
        }
    }
    best
}

/// l(w) by brute force over the box.
fn l_reference(up: &UncertainPlant, w: f64) -> f64 {
    let (n, b) = (&up.nominal(), &up.param_box());
    let jw = Complex64::new(0.0, w);
    let at_tau = |tau: f64| -> f64 {
        let mut best: f64 = 0.0;
        for k in b.k().bounds() {
            // z e^{-j w (theta - theta0)}, theta in the box: the rotation angle phi ranges over
            // [w (theta- - theta0), w (theta+ - theta0)].
            let z = k / n.k() * (1.0 + jw * n.tau()) / (1.0 + jw * tau);
            let (p0, p1) = (
                w * (b.theta().lo() - n.theta()),
                w * (b.theta().hi() - n.theta()),
            );
            let end = |phi: f64| (z * Complex64::from_polar(1.0, -phi) - 1.0).norm();
            best = best.max(end(p0)).max(end(p1));
            // The farthest point from 1 is where z e^{-j phi} = -|z|: phi = arg z - pi (mod 2 pi).
            let phi_star = z.arg() - PI;
            let turns = ((p0 - phi_star) / (2.0 * PI)).ceil();
            if phi_star + turns * 2.0 * PI <= p1 {
                best = best.max(z.norm() + 1.0);
            }
        }
        best
    };
    let samples = 60;
    let mut best_t = b.tau().lo();
    let mut best_v = f64::NEG_INFINITY;
    for i in 0..=samples {
        let t = b.tau().lo() + b.tau().width() * i as f64 / samples as f64;
        let v = at_tau(t);
        if v > best_v {
            (best_t, best_v) = (t, v);
        }
    }
    if b.tau().width() > 0.0 {
        let h = b.tau().width() / samples as f64;
        let (_, v) = golden(
            &at_tau,
            (best_t - h).max(b.tau().lo()),
            (best_t + h).min(b.tau().hi()),
        );
        best_v = best_v.max(v);
    }
    best_v
}

/// |T0(jw; lambda)| by complex arithmetic.
fn t0_abs(n: &PlantParams, lambda: f64, w: f64) -> f64 {
    let l0 = Complex64::from_polar(1.0, -w * n.theta()) / (Complex64::new(0.0, w) * lambda);
    (l0 / (1.0 + l0)).norm()
}

/// The largest lambda failing the disk test at w (0 if none), by bisection on |T0| l >= 1:
/// |T0| grows as lambda shrinks past the resonance, so the failing set is an interval and its
/// upper end is found from a lambda that passes.
fn disk_fail_reference(n: &PlantParams, l: f64, w: f64) -> f64 {
    // Scan lambda on a log grid for the largest failing value, then bisect above it.
    let fails = |lambda: f64| t0_abs(n, lambda, w) * l >= 1.0;
    let (lo, hi) = (1e-9 / w, 1e3 / w);
    let steps = 400;
    let mut last_fail = None;
    for i in 0..=steps {
        let lambda = lo * (hi / lo).powf(i as f64 / steps as f64);
        if fails(lambda) {
            last_fail = Some(lambda);
        }
    }
    let Some(mut a) = last_fail else {
        return 0.0;
    };
    let mut b = a * (hi / lo).powf(1.0 / steps as f64);
    for _ in 0..100 {
        let m = 0.5 * (a + b);
        if fails(m) {
            a = m;
        } else {
            b = m;
        }
    }
    a
}

/// The disk reference: max over a dense log grid of w (its own wide range), refined.
fn disk_reference(up: &UncertainPlant) -> f64 {
    let n = &up.nominal();
    let t = up
        .param_box()
        .tau()
        .hi()
        .max(up.param_box().theta().hi())
        .max(n.tau());
    let (lo, hi) = (
        1e-3 / t,
        1e4 / n.theta().max(up.param_box().tau().lo() * 1e-3),
    );
    let f = |w: f64| disk_fail_reference(n, l_reference(up, w), w);
    let steps = 600;
    let ws: Vec<f64> = (0..=steps)
        .map(|i| lo * (hi / lo).powf(i as f64 / steps as f64))
        .collect();
    let vals: Vec<f64> = ws.iter().map(|&w| f(w)).collect();
    let i = (0..vals.len())
        .max_by(|&a, &b| vals[a].total_cmp(&vals[b]))
        .unwrap();
    if vals[i] == 0.0 {
        return 0.0;
    }
    let (a, b) = (ws[i.saturating_sub(1)], ws[(i + 1).min(steps)]);
    let (_, v) = golden(&|x: f64| f(x.exp()), a.ln(), b.ln());
    vals[i].max(v)
}

fn lambda_of(m: LambdaMin) -> f64 {
    m.lambda_s().expect("a lambda passes")
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

/// lambda_min by both tests against both references, and the verdicts on both sides of it.
fn check_family(f: &Family, name: &str) -> (LambdaMin, LambdaMin) {
    let up = f.uncertain_plant();
    let search = DesignSearch::new(&up).unwrap();
    let limit = nominal_stability_limit(&up.nominal());
    let disk = search.lambda_min(RobustnessTest::Disk);
    let cdt = search.lambda_min(RobustnessTest::Cdt);
    let cdt_ref = cdt_reference(&up).max(limit);
    let disk_ref = disk_reference(&up).max(limit);
    let (got_disk, got_cdt) = (lambda_of(disk), lambda_of(cdt));
    assert!(
        rel(got_cdt, cdt_ref) < 1e-4 || cdt_ref == 0.0 && got_cdt == 0.0,
        "{name}: CDT lambda_min {got_cdt} vs reference {cdt_ref}"
    );
    assert!(
        rel(got_disk, disk_ref) < 1e-4 || disk_ref == 0.0 && got_disk == 0.0,
        "{name}: disk lambda_min {got_disk} vs reference {disk_ref}"
    );
    // The verdicts from the peaks agree with lambda_min on both sides (where it is set by a
    // peak: at the nominal limit the loop below is nominally unstable).
    for (test, lm) in [
        (RobustnessTest::Disk, got_disk),
        (RobustnessTest::Cdt, got_cdt),
    ] {
        if lm > limit * (1.0 + 1e-3) {
            let above = search.peak(test, lm * (1.0 + 1e-3)).value;
            let below = search.peak(test, lm * (1.0 - 1e-3)).value;
            assert!(
                above < 1.0,
                "{name} {test:?}: peak {above} just above lambda_min"
            );
            assert!(
                below > 1.0,
                "{name} {test:?}: peak {below} just below lambda_min"
            );
        }
    }
    (disk, cdt)
}

#[test]
fn table2_against_both_references() {
    let (disk, cdt) = check_family(&Family::table2(), "table 2");
    assert!((lambda_of(disk) - 0.2635).abs() < 1e-3);
    assert!((lambda_of(cdt) - 0.19599).abs() < 1e-4);
}

#[test]
fn small_delays_theta_over_100_and_over_1000() {
    // The case: theta / 100 gave CDT lambda_min = 0.0006 at the old grid's end; a dense
    // independent search gives 0.00312.
    let (_, cdt) = check_family(&table2_scaled(0.01, 1.0), "theta/100");
    assert!((lambda_of(cdt) - 0.00312).abs() < 2e-5, "{cdt:?}");
    check_family(&table2_scaled(1e-3, 1.0), "theta/1000 (theta0 = 1e-4 s)");
}

#[test]
fn large_delays_theta0_near_10_s() {
    check_family(&table2_scaled(100.0, 1.0), "theta x 100 (theta0 = 10 s)");
    check_family(&table2_scaled(100.0, 100.0), "theta and tau x 100");
}

#[test]
fn delay_free_family_is_cdt_robust_for_every_lambda() {
    let f = table2_scaled(0.0, 1.0);
    let (disk, cdt) = check_family(&f, "theta = 0");
    assert_eq!(cdt, LambdaMin::NominalLimit { lambda_s: 0.0 });
    // The disk test still needs a lambda: l(w) exceeds 1 at high w (tau spread).
    assert!(lambda_of(disk) > 0.0, "{disk:?}");
    let up = f.uncertain_plant();
    let search = DesignSearch::new(&up).unwrap();
    // k_N stays well below 1 as lambda -> 0.
    for lambda in [1e-4, 1e-2, 1.0] {
        let p = search.peak(RobustnessTest::Cdt, lambda);
        assert!(p.value < 0.5, "lambda {lambda}: {p:?}");
    }
    let v = search.verdicts(1e-4);
    assert!(v.nominal_stable);
    assert_eq!(v.cdt, Verdict::Robust);
    assert_eq!(v.disk, Verdict::NotRobust);
}

#[test]
fn mixed_family_with_one_delay_free_member() {
    let f = Family::table2()
        .edited(|ms| ms[0].params = ms[0].params.with(Param::Theta, 0.0).unwrap())
        .unwrap();
    check_family(&f, "theta- = 0");
}

#[test]
fn thin_boxes_one_parameter_uncertain() {
    // K alone uncertain: the value set is a segment on a ray, k_N is a spike at the nominal's
    // phase crossover pi / (2 theta0), and the exact answer is the K+ member's own limit:
    // lambda_min,CDT = (K+ / K0) 2 theta0 / pi.
    let f = family(&[(2.0, 0.25, 0.1), (2.6, 0.25, 0.1), (3.2, 0.25, 0.1)]);
    let (_, cdt) = check_family(&f, "K only");
    let exact = 3.2 / 2.6 * 2.0 * 0.1 / PI;
    assert!(rel(lambda_of(cdt), exact) < 1e-9, "{cdt:?} vs {exact}");
    // Just below it the CDT must say "not robust" although no grid point sees the spike.
    let up = f.uncertain_plant();
    let search = DesignSearch::new(&up).unwrap();
    let v = search.verdicts(exact * 0.999);
    assert_eq!(v.cdt, Verdict::NotRobust);
    check_family(
        &family(&[(2.6, 0.1, 0.1), (2.6, 0.25, 0.1), (2.6, 0.4, 0.1)]),
        "tau only",
    );
    check_family(
        &family(&[(2.6, 0.25, 0.07), (2.6, 0.25, 0.1), (2.6, 0.25, 0.15)]),
        "theta only",
    );
}

#[test]
fn one_member_is_robust_as_soon_as_the_nominal_is_stable() {
    let f = family(&[(2.6, 0.25, 0.1)]);
    let up = f.uncertain_plant();
    let search = DesignSearch::new(&up).unwrap();
    let limit = 2.0 * 0.1 / PI;
    for test in [RobustnessTest::Disk, RobustnessTest::Cdt] {
        assert_eq!(
            search.lambda_min(test),
            LambdaMin::NominalLimit { lambda_s: limit }
        );
    }
    // The first case: lambda = 0.05 < 0.0637 was called robust by both tests.
    let v = search.verdicts(0.05);
    assert!(!v.nominal_stable);
    assert_eq!(
        (v.disk, v.cdt),
        (Verdict::NominalUnstable, Verdict::NominalUnstable)
    );
    let v = search.verdicts(0.07);
    assert_eq!((v.disk, v.cdt), (Verdict::Robust, Verdict::Robust));
}

#[test]
fn a_gain_spread_no_lambda_survives_gives_no_disk_lambda_min() {
    // One member with ten times the gain: l(0) = max |K/K0 - 1| = 3.7 > 1 at every lambda.
    let mut rows = vec![(1.0, 0.25, 0.1); 7];
    rows.push((10.0, 0.25, 0.1));
    let f = family(&rows);
    let up = f.uncertain_plant();
    let search = DesignSearch::new(&up).unwrap();
    let disk = search.lambda_min(RobustnessTest::Disk);
    assert_eq!(disk.lambda_s(), None, "{disk:?}");
    assert!(disk.reason().unwrap().contains("l(0)"), "{disk:?}");
    // No lambda in a wide range passes, and the peak is the w -> 0 limit, not a grid end.
    for lambda in [0.1, 10.0, 1000.0] {
        let p = search.peak(RobustnessTest::Disk, lambda);
        assert!(p.value >= 3.7 - 1e-6, "lambda {lambda}: {p:?}");
    }
    // The CDT still has one, against the member reference.
    let cdt = search.lambda_min(RobustnessTest::Cdt);
    assert!(rel(lambda_of(cdt), cdt_reference(&up)) < 1e-4, "{cdt:?}");
}

#[test]
fn the_range_follows_the_family_and_a_peak_never_sits_on_its_end() {
    for f in [
        table2_scaled(0.01, 1.0),
        table2_scaled(1e-3, 1.0),
        table2_scaled(100.0, 1.0),
    ] {
        let up = f.uncertain_plant();
        let search = DesignSearch::new(&up).unwrap();
        let lambda = 1.5 * lambda_of(search.lambda_min(RobustnessTest::Cdt));
        let peaks = search.peaks(lambda);
        let [lo, hi] = peaks.omega_range_rad_s();
        for p in [peaks.disk, peaks.cdt] {
            assert!(
                p.omega_rad_s > lo * 1.5 && p.omega_rad_s < hi / 1.5,
                "peak {p:?} at the end of [{lo}, {hi}]"
            );
        }
    }
}
