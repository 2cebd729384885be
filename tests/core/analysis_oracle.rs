//! Property tests of the exact analysis against oracles written differently (tests/common):
//! the membership test of the reference notes, direct evaluation of L(jw, q), dense samples.

use crate::common;

use common::{box_grid, edge_samples, in_value_set, loop_value};
use num_complex::Complex64;
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;
use robust_servo_core::analysis::{CurveCache, FrequencyAnalysis, OmegaGrid};
use robust_servo_core::model::{
    ImcPd, Interval, ParamBox, PlantParams, UncertainPlant, nominal_stability_limit,
};

/// An interval with lower end in [lo, hi) and a width that is zero one time in five.
fn interval(lo: f64, hi: f64, max_width: f64) -> impl Strategy<Value = Interval> {
    (lo..hi, 0.0..1.0f64, 0..5u8).prop_map(move |(a, t, z)| {
        let w = if z == 0 { 0.0 } else { t * max_width };
        Interval::new(a, a + w).unwrap()
    })
}

/// A random box and a nominal inside it (not at its centre in general).
fn plant() -> impl Strategy<Value = UncertainPlant> {
    (
        interval(0.5, 5.0, 2.0),
        interval(0.01, 1.0, 0.6),
        interval(0.005, 0.3, 0.25),
        (0.0..=1.0f64, 0.0..=1.0f64, 0.0..=1.0f64),
    )
        .prop_map(|(k, tau, theta, (a, b, c))| {
            UncertainPlant::new(
                PlantParams::new(
                    k.lo() + a * k.width(),
                    tau.lo() + b * tau.width(),
                    theta.lo() + c * theta.width(),
                )
                .unwrap(),
                ParamBox::new(k, tau, theta).unwrap(),
            )
        })
}

fn case() -> impl Strategy<Value = (UncertainPlant, f64, f64)> {
    (plant(), -2.0..3.0f64, 1.02..20.0f64).prop_map(|(p, log_w, lambda_factor)| {
        let lambda = nominal_stability_limit(&p.nominal()) * lambda_factor;
        (p, 10f64.powf(log_w), lambda)
    })
}

/// The library's analysis at w of the plant under the IMC-PD of its nominal at lambda.
fn analysed(p: &UncertainPlant, w: f64, lambda: f64) -> FrequencyAnalysis {
    let c = ImcPd::design(&p.nominal(), lambda).unwrap();
    FrequencyAnalysis::new(p, &c, w)
}

fn scale(fa: &FrequencyAnalysis) -> f64 {
    fa.value_set.l0.norm() + fa.disk.radius
}

/// rho_c is the largest alpha with L0 + alpha d_c in V: just before it the line is in V
/// (or touches V there), and no point beyond it is in V.
fn rho_c_is_where_the_critical_line_leaves_the_value_set_at(
    p: &UncertainPlant,
    w: f64,
    lambda: f64,
) -> Result<(), TestCaseError> {
    let fa = analysed(p, w, lambda);
    let (l0, d, rho) = (fa.value_set.l0, fa.critical_line.d_c, fa.cpr.rho_c);
    let inside = |z: Complex64| in_value_set(z, &p.param_box(), &p.nominal(), lambda, w);
    prop_assert!(rho.is_finite() && fa.cpr.k_n.is_finite() && fa.l_mult.is_finite());
    prop_assert!(inside(l0), "the nominal is in V");
    let before = l0 + d * (rho * (1.0 - 1e-6));
    if !inside(before) {
        // The line only touches V at rho_c: some point right around it is in V.
        let hit = l0 + d * rho;
        let r = 1e-6 * scale(&fa);
        let touches = (0..64).any(|i| {
            inside(hit + Complex64::from_polar(r, i as f64 * std::f64::consts::TAU / 64.0))
        }) || inside(hit);
        prop_assert!(
            touches,
            "neither before rho_c = {rho} nor around it is in V"
        );
    }
    // The margin past rho_c is 1e-6 relative plus 1e-9 of the set's scale (|L0| reaches
    // 1e5 at low w, where an absolute 1e-9 is below the rounding of the oracle itself).
    let radius = fa.disk.radius;
    let margin = 1e-9 * scale(&fa);
    // A set of zero width (one parameter varies) seen nearly edge-on, as at low w where
    // d_c is within 1/|L0| of the segment, lets the oracle's own rounding accept points
    // past rho_c: such a point must lie within 1e-9 of the scale of V's boundary, so a
    // nudge that small takes it out. A point deep inside V takes no such nudge.
    let eps = 1e-9 * scale(&fa);
    for i in 0..40 {
        let alpha =
            rho * (1.0 + 1e-6) + margin + (i as f64 / 39.0).powi(2) * (2.0 * radius + margin);
        let z = l0 + d * alpha;
        let on_boundary =
            || (0..16).any(|j| !inside(z + Complex64::from_polar(eps, j as f64 * 0.39)));
        prop_assert!(
            !inside(z) || on_boundary(),
            "alpha {alpha} > rho_c {rho} is in V"
        );
    }
    // The reported point is on the line and in V.
    prop_assert!((fa.cpr.point - (l0 + d * rho)).norm() <= 1e-7 * scale(&fa));
    Ok(())
}

/// Every point of a dense sample of the box lies in the disk; l is attained on the edges.
fn disk_contains_the_box_and_l_is_attained_at(
    p: &UncertainPlant,
    w: f64,
    lambda: f64,
) -> Result<(), TestCaseError> {
    let fa = analysed(p, w, lambda);
    let l0 = loop_value(&p.nominal(), &p.nominal(), lambda, w);
    let radius = fa.disk.radius;
    let tol = 1e-9 * (l0.norm() + radius);
    for q in box_grid(&p.param_box(), 9) {
        let z = loop_value(&q, &p.nominal(), lambda, w);
        prop_assert!((z - l0).norm() <= radius + tol, "{q:?} outside the disk");
    }
    // Sampled edges never exceed l and come within the sampling error of it.
    let samples = edge_samples(&p.param_box(), &p.nominal(), lambda, w, 4001);
    let far = samples.iter().map(|z| (z - l0).norm()).fold(0.0, f64::max);
    prop_assert!(far <= radius + tol);
    prop_assert!(
        far >= radius * (1.0 - 2e-4) - tol,
        "sampled max {far} vs radius {radius}"
    );
    prop_assert!(((fa.l_point - l0).norm() - radius).abs() <= tol);
    prop_assert!(
        in_value_set(fa.l_point, &p.param_box(), &p.nominal(), lambda, w) || radius <= tol
    );
    // rho_c cannot exceed the disk radius, so k_N <= l |T0|.
    let k_n_bound = fa.l_mult * fa.t0_abs;
    prop_assert!(fa.cpr.rho_c <= radius + tol);
    prop_assert!(fa.cpr.k_n <= k_n_bound * (1.0 + 1e-9) + 1e-12);
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    /// rho_c is the largest alpha with L0 + alpha d_c in V: just before it the line is in V
    /// (or touches V there), and no point beyond it is in V.
    #[test]
    fn rho_c_is_where_the_critical_line_leaves_the_value_set((p, w, lambda) in case()) {
        rho_c_is_where_the_critical_line_leaves_the_value_set_at(&p, w, lambda)?;
    }

    /// Every point of a dense sample of the box lies in the disk; l is attained on the edges.
    #[test]
    fn disk_contains_the_box_and_l_is_attained((p, w, lambda) in case()) {
        disk_contains_the_box_and_l_is_attained_at(&p, w, lambda)?;
    }

    /// The library's closed-form membership agrees with the oracle away from the boundary.
    #[test]
    fn membership_agrees_with_the_oracle((p, w, lambda) in case(), pts in prop::collection::vec((-1.5..1.5f64, -1.5..1.5f64), 50)) {
        let fa = analysed(&p, w, lambda);
        let r = fa.disk.radius.max(1e-3 * fa.value_set.l0.norm());
        for (x, y) in pts {
            let z = fa.value_set.l0 + Complex64::new(x, y) * r;
            let a = fa.value_set.contains(z);
            let b = in_value_set(z, &p.param_box(), &p.nominal(), lambda, w);
            if a != b {
                // Only a point within rounding of the boundary may disagree: nudging it
                // by 1e-9 of the scale in some direction must flip the oracle.
                let eps = 1e-9 * scale(&fa);
                let flips = (0..16).any(|i| in_value_set(z + Complex64::from_polar(eps, i as f64 * 0.39), &p.param_box(), &p.nominal(), lambda, w) != b);
                prop_assert!(flips, "contains {a} vs oracle {b} at {z}");
            }
        }
    }

    /// The cached curves at random lambda respect k_N <= l |T0| and stay finite.
    #[test]
    fn curves_are_finite_and_ordered(p in plant(), lambda_factor in 1.02..20.0f64) {
        let lambda = nominal_stability_limit(&p.nominal()) * lambda_factor;
        let cache = CurveCache::new(&p, OmegaGrid::log_space(1e-2, 1e3, 200).unwrap()).unwrap();
        for pt in cache.curves(lambda).points {
            prop_assert!(pt.l_mult.is_finite() && pt.t0_abs.is_finite() && pt.rho_c.is_finite() && pt.k_n.is_finite());
            prop_assert!(pt.k_n <= pt.t0_l * (1.0 + 1e-9) + 1e-12, "{pt:?}");
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// The direct brute force: march along the critical line with the oracle.
    #[test]
    fn rho_c_agrees_with_a_march_along_the_line((p, w, lambda) in case()) {
        let fa = analysed(&p, w, lambda);
        let (l0, d) = (fa.value_set.l0, fa.critical_line.d_c);
        let n = 2000;
        let reach = 1.5 * fa.disk.radius + 1e-12;
        let step = reach / n as f64;
        let last = (0..=n)
            .map(|i| i as f64 * step)
            .filter(|&a| in_value_set(l0 + d * a, &p.param_box(), &p.nominal(), lambda, w))
            .fold(0.0, f64::max);
        prop_assert!(last <= fa.cpr.rho_c * (1.0 + 1e-6) + 1e-9, "march {last} > rho_c {}", fa.cpr.rho_c);
        // Beyond the march's last inside point the line may only touch V (a tangent point).
        if fa.cpr.rho_c - last > 2.0 * step {
            let hit = fa.cpr.point;
            prop_assert!(in_value_set(hit, &p.param_box(), &p.nominal(), lambda, w)
                || (0..64).any(|i| in_value_set(hit + Complex64::from_polar(1e-6 * scale(&fa), i as f64 * 0.098), &p.param_box(), &p.nominal(), lambda, w)));
        }
    }
}

fn table2() -> UncertainPlant {
    robust_servo_core::model::Family::table2().uncertain_plant()
}

#[test]
fn degenerate_boxes_give_finite_results() {
    let base = table2();
    let point = |i: Interval| Interval::new(i.lo(), i.lo()).unwrap();
    let mut cases = Vec::new();
    let b = base.param_box();
    cases.push(ParamBox::new(point(b.k()), point(b.tau()), point(b.theta())).unwrap());
    cases.push(ParamBox::new(point(b.k()), b.tau(), b.theta()).unwrap());
    cases.push(ParamBox::new(b.k(), point(b.tau()), b.theta()).unwrap());
    cases.push(ParamBox::new(b.k(), b.tau(), point(b.theta())).unwrap());
    cases.push(ParamBox::new(point(b.k()), point(b.tau()), b.theta()).unwrap());
    for param_box in cases {
        let nominal = PlantParams::new(
            param_box.k().lo(),
            param_box.tau().lo(),
            param_box.theta().lo(),
        )
        .unwrap();
        let up = UncertainPlant::new(nominal, param_box);
        for w in [0.01, 1.0, 15.5, 200.0, 1000.0] {
            let c = ImcPd::design(&nominal, 0.2).unwrap();
            let fa = FrequencyAnalysis::new(&up, &c, w);
            assert!(fa.cpr.rho_c.is_finite() && fa.cpr.k_n.is_finite() && fa.l_mult.is_finite());
            assert!(fa.cpr.k_n <= fa.l_mult * fa.t0_abs * (1.0 + 1e-9) + 1e-12);
        }
    }
    // A single member: the value set is the nominal point.
    let single = robust_servo_core::model::Family::from_csv_str(
        "label,K,tau,theta\nonly,2,0.2,0.1\n",
        "x.csv",
    )
    .unwrap();
    let up = single.uncertain_plant();
    let c = ImcPd::design(&up.nominal(), 0.3).unwrap();
    let fa = FrequencyAnalysis::new(&up, &c, 5.0);
    // (Zero up to rounding: L0 and the edge ends are computed by different products.)
    assert!(
        fa.cpr.rho_c <= 1e-12 * fa.value_set.l0.norm(),
        "{}",
        fa.cpr.rho_c
    );
    assert!(fa.l_mult <= 1e-12, "{}", fa.l_mult);
    assert!(fa.cpr.k_n <= 1e-12, "{}", fa.cpr.k_n);
}

#[test]
fn nominal_on_the_real_axis_and_at_the_critical_point() {
    let up = table2();
    let theta0 = up.nominal().theta();
    // arg L0 = -pi/2 - w theta0: on the negative real axis at w = pi/(2 theta0), positive at 3 pi/(2 theta0).
    for w in [
        std::f64::consts::PI / (2.0 * theta0),
        3.0 * std::f64::consts::PI / (2.0 * theta0),
    ] {
        for lambda in [0.1, 0.3] {
            let c = ImcPd::design(&up.nominal(), lambda).unwrap();
            let fa = FrequencyAnalysis::new(&up, &c, w);
            assert!(fa.value_set.l0.im.abs() < 1e-12 * fa.value_set.l0.norm() + 1e-15);
            assert!(fa.cpr.rho_c.is_finite() && fa.cpr.k_n.is_finite());
            assert!(in_value_set(
                fa.cpr.point * (1.0 - 1e-7) + fa.value_set.l0 * 1e-7,
                &up.param_box(),
                &up.nominal(),
                lambda,
                w
            ));
        }
    }
    // At the nominal stability limit L0 = -1 at w = pi/(2 theta0): |1 + L0| ~ 0.
    let lambda = nominal_stability_limit(&up.nominal());
    let c = ImcPd::design(&up.nominal(), lambda).unwrap();
    let fa = FrequencyAnalysis::new(&up, &c, std::f64::consts::PI / (2.0 * theta0));
    assert!(fa.critical_line.distance_to_critical < 1e-12);
    assert!(
        fa.cpr.k_n.is_finite() && fa.cpr.k_n > 1e6,
        "k_N = {}",
        fa.cpr.k_n
    );
    assert!(fa.critical_line.d_c.norm().is_finite());
}

#[test]
fn wrapped_value_set_at_high_frequency() {
    // w (theta+ - theta-) > 2 pi: the theta-arcs wrap and V surrounds the origin.
    let up = table2();
    // The frequency where L0 points along the positive real axis (arg L0 = -pi/2 - w theta0 = -8 pi).
    let w = (8.0 * std::f64::consts::PI - std::f64::consts::FRAC_PI_2) / up.nominal().theta();
    assert!(w * up.param_box().theta().width() > std::f64::consts::TAU);
    let c = ImcPd::design(&up.nominal(), 0.265).unwrap();
    let fa = FrequencyAnalysis::new(&up, &c, w);
    let l0 = fa.value_set.l0;
    assert!(l0.re > 0.0 && l0.im.abs() < 1e-9 * l0.norm());
    // Points on every side of the origin at |L0| are in V; the origin is not.
    for i in 0..12 {
        let z = Complex64::from_polar(l0.norm(), i as f64 * std::f64::consts::FRAC_PI_6);
        assert!(in_value_set(z, &up.param_box(), &up.nominal(), 0.265, w));
        assert!(fa.value_set.contains(z));
    }
    assert!(!in_value_set(
        Complex64::new(0.0, 0.0),
        &up.param_box(),
        &up.nominal(),
        0.265,
        w
    ));
    // The critical line crosses the hole and leaves through the far side of the ring.
    assert!(fa.cpr.rho_c > l0.norm());
}

#[test]
fn table2_rho_c_agrees_with_a_march_over_the_frequency_range() {
    // Fig. 5's irregular k_N curve: at every frequency of a grid over 0.1 .. 300 rad/s the
    // exact rho_c is where a fine march along the critical line (with the oracle) leaves V.
    let up = table2();
    let lambda = 0.265;
    let c = ImcPd::design(&up.nominal(), lambda).unwrap();
    for i in 0..150 {
        let w = 10f64.powf(-1.0 + 3.5 * i as f64 / 149.0);
        let fa = FrequencyAnalysis::new(&up, &c, w);
        let (l0, d) = (fa.value_set.l0, fa.critical_line.d_c);
        let n = 3000;
        let step = 1.2 * fa.disk.radius / n as f64;
        let inside = |a: f64| in_value_set(l0 + d * a, &up.param_box(), &up.nominal(), lambda, w);
        let last = (0..=n)
            .map(|k| k as f64 * step)
            .filter(|&a| inside(a))
            .fold(0.0, f64::max);
        assert!(
            (last - fa.cpr.rho_c).abs() <= 1.5 * step,
            "w = {w}: march {last} vs rho_c {}",
            fa.cpr.rho_c
        );
    }
}

/// A box where only K varies (tau and theta fixed, the nominal at K's lower end), at a low w
/// and lambda near the nominal limit: the value set is a segment seen nearly edge-on. The case
/// proptest once shrank to, kept by value so that it runs whatever the strategies become.
#[test]
fn a_k_only_box_seen_edge_on_at_low_w() {
    let p = UncertainPlant::new(
        PlantParams::new(0.5, 0.01, 0.005).unwrap(),
        ParamBox::new(
            Interval::new(0.5, 1.2153549992935286).unwrap(),
            Interval::new(0.01, 0.01).unwrap(),
            Interval::new(0.005, 0.005).unwrap(),
        )
        .unwrap(),
    );
    let (w, lambda) = (0.012864535906130684, 0.0032467608390746652);
    rho_c_is_where_the_critical_line_leaves_the_value_set_at(&p, w, lambda).unwrap();
    disk_contains_the_box_and_l_is_attained_at(&p, w, lambda).unwrap();
}
