//! Exactness at the edges: thin boxes (one or two parameters of zero or tiny width), extreme
//! scales, and the margins' own bounds. Verdicts, lambda_min, the worst member and the margins
//! must agree with each other and with member stability decided by closed-loop poles (Newton
//! on the characteristic quasi-polynomial with the argument principle, not the value sets).

use proptest::prelude::*;
use robust_servo_core::analysis::design::{DesignSearch, RobustnessTest};
use robust_servo_core::analysis::poles::{imc_pd_hints, rightmost_pole};
use robust_servo_core::analysis::{
    FamilyMargins, FrequencyAnalysis, NegativeReach, Verdict, family_margins, worst_member,
};
use robust_servo_core::model::{
    Controller, Family, ImcPd, Interval, ParamBox, PlantParams, UncertainPlant,
    nominal_stability_limit,
};

/// A family from `K,tau,theta` rows.
fn family(rows: &[(f64, f64, f64)]) -> UncertainPlant {
    let mut csv = String::from("label,K,tau,theta\n");
    for (i, (k, tau, theta)) in rows.iter().enumerate() {
        csv.push_str(&format!("m{i},{k},{tau},{theta}\n"));
    }
    Family::from_csv_str(&csv, "test")
        .unwrap()
        .uncertain_plant()
}

/// The real part of the rightmost closed-loop pole of member `q` at `lambda_s`, with the check
/// that no pole lies further right.
fn pole_re(up: &UncertainPlant, q: &PlantParams, lambda_s: f64, hint: Option<f64>) -> f64 {
    let c = ImcPd::design(&up.nominal(), lambda_s).unwrap();
    let p = rightmost_pole(&Controller::imc_pd(&c), q, &imc_pd_hints(q, &c, hint));
    assert!(
        p.verified,
        "pole of {q:?} at lambda {lambda_s} not verified"
    );
    p.pole.re
}

fn inside(b: &ParamBox, q: &PlantParams) -> bool {
    b.k().contains(q.k()) && b.tau().contains(q.tau()) && b.theta().contains(q.theta())
}

fn margins(search: &DesignSearch, lambda_s: f64) -> FamilyMargins {
    family_margins(search, NegativeReach::of(search).as_ref(), lambda_s).unwrap()
}

/// Everything `analyze`, `worst` and `margins` say at one lambda agrees: the CDT verdict, the
/// k_N peak, the worst member's stability and the gain margin.
fn assert_consistent(up: &UncertainPlant, search: &DesignSearch, lambda_s: f64) {
    let lmin_cdt = search.lambda_min(RobustnessTest::Cdt).lambda_s().unwrap();
    let v = search.verdicts(lambda_s);
    let peaks = search.peaks(lambda_s);
    if !v.nominal_stable {
        assert_eq!(v.cdt, Verdict::NominalUnstable);
        return;
    }
    let robust = lambda_s > lmin_cdt;
    assert_eq!(
        v.cdt.is_robust(),
        robust,
        "lambda {lambda_s} vs lambda_min {lmin_cdt}"
    );
    assert_eq!(
        peaks.cdt.value >= 1.0,
        !robust,
        "k_N peak {} at lambda {lambda_s}, lambda_min {lmin_cdt}",
        peaks.cdt.value
    );
    let m = margins(search, lambda_s);
    assert_eq!(m.robust, robust);
    if let Some(gm) = m.gain_margin.value {
        assert_eq!(gm > 1.0, robust, "GM {gm}");
    }
    let worst = worst_member(search, lambda_s, None).unwrap();
    assert!(inside(&up.param_box(), &worst.plant), "{:?}", worst.plant);
    if lambda_s < lmin_cdt * (1.0 - 1e-6) {
        assert!(
            worst.destabilising,
            "below lambda_min the worst member must be unstable: {worst:?}"
        );
        let re = pole_re(up, &worst.plant, lambda_s, Some(worst.omega_rad_s));
        assert!(re > 0.0, "pole {re}");
    }
    if robust {
        assert!(!worst.destabilising, "{worst:?}");
    }
}

#[test]
fn a_box_with_k_fixed_is_not_robust_below_its_lambda_min() {
    let up = family(&[
        (1.0, 0.0225, 0.779),
        (1.0, 0.0135, 1.136),
        (1.0, 0.031, 0.853),
    ]);
    let search = DesignSearch::new(&up).unwrap();
    let lmin = search.lambda_min(RobustnessTest::Cdt).lambda_s().unwrap();
    // The corners with theta = 1.136 are unstable at 0.588 (poles at +0.127 +- 1.47j by
    // Newton on the quasi-polynomial): lambda_min must lie above 0.588.
    for q in up.param_box().vertices() {
        if q.theta() == 1.136 {
            assert!(pole_re(&up, &q, 0.588, None) > 0.1, "{q:?}");
        }
    }
    assert!((lmin / 0.7284 - 1.0).abs() < 1e-3, "{lmin}");
    let v = search.verdicts(0.588);
    assert_eq!(v.cdt, Verdict::NotRobust);
    assert_eq!(v.disk, Verdict::NotRobust);
    assert_consistent(&up, &search, 0.588);
}

#[test]
fn a_box_with_only_tau_uncertain_agrees_everywhere() {
    let up = family(&[(1.0, 500.0, 0.1), (1.0, 4000.0, 0.1)]);
    let search = DesignSearch::new(&up).unwrap();
    let v = search.verdicts(0.07);
    assert_eq!(v.cdt, Verdict::NotRobust);
    let m = margins(&search, 0.07);
    assert!(m.gain_margin.value.unwrap() < 1.0);
    assert!(m.ms.value.is_none() && m.ms.reason.is_some());
    assert_consistent(&up, &search, 0.07);
    let worst = worst_member(&search, 0.07, None).unwrap();
    assert!(worst.destabilising);
}

#[test]
fn a_box_with_only_theta_uncertain_agrees_everywhere() {
    let up = family(&[(1.0, 1.0, 0.9), (1.0, 1.0, 1.0)]);
    let search = DesignSearch::new(&up).unwrap();
    let lmin = search.lambda_min(RobustnessTest::Cdt).lambda_s().unwrap();
    // The vertex theta = 1 is stable just above lambda_min and unstable just below.
    let q = PlantParams::new(1.0, 1.0, 1.0).unwrap();
    assert!(pole_re(&up, &q, lmin * (1.0 + 1e-6), None) < 0.0);
    assert!(pole_re(&up, &q, lmin * (1.0 - 1e-6), None) > 0.0);
    assert_eq!(search.verdicts(0.62).cdt, Verdict::NotRobust);
    assert!(margins(&search, 0.62).gain_margin.value.unwrap() < 1.0);
    assert_consistent(&up, &search, 0.62);
}

#[test]
fn a_narrow_box_keeps_the_disk_test_above_the_exact_one() {
    let up = family(&[(1.0, 1.0, 1.0), (1.01, 1.0, 1.0)]);
    let search = DesignSearch::new(&up).unwrap();
    let disk = search.lambda_min(RobustnessTest::Disk).lambda_s().unwrap();
    let cdt = search.lambda_min(RobustnessTest::Cdt).lambda_s().unwrap();
    let limit = nominal_stability_limit(&up.nominal());
    assert!(cdt > limit * (1.0 + 1e-6), "{cdt} vs {limit}");
    assert!(disk >= cdt, "disk {disk} < cdt {cdt}");
    // K only: the member K+ has its crossover at pi / (2 theta) with |L| = K+ / K0 * 2 theta / pi.
    let exact = 1.01 / up.nominal().k() * 2.0 / std::f64::consts::PI;
    assert!((cdt / exact - 1.0).abs() < 1e-9, "{cdt} vs {exact}");
    // The disk test at 0.64: between the two limits it fails by the disk, holds by the CDT.
    let v = search.verdicts(0.64);
    assert_eq!(v.cdt.is_robust(), 0.64 > cdt);
    assert_eq!(v.disk.is_robust(), 0.64 > disk);
    let peaks = search.peaks(0.64);
    assert_eq!(peaks.disk.value >= 1.0, !v.disk.is_robust(), "{peaks:?}");
}

#[test]
fn lambda_min_is_exact_for_a_very_slow_lag() {
    let up = family(&[(1.0, 1e8, 1e-4), (1.3, 2e8, 1.5e-4)]);
    let search = DesignSearch::new(&up).unwrap();
    let cdt = search.lambda_min(RobustnessTest::Cdt).lambda_s().unwrap();
    let disk = search.lambda_min(RobustnessTest::Disk).lambda_s().unwrap();
    assert!((cdt / 1.619e-4 - 1.0).abs() < 1e-3, "{cdt}");
    assert!(disk >= cdt, "{disk} {cdt}");
    // The vertex (K+, tau-, theta+) sits on the boundary at lambda_min, by its poles.
    let q = PlantParams::new(1.3, 1e8, 1.5e-4).unwrap();
    assert!(pole_re(&up, &q, cdt * (1.0 + 1e-5), None) < 0.0);
    assert!(pole_re(&up, &q, cdt * (1.0 - 1e-5), None) > 0.0);
}

#[test]
fn margins_obey_their_bounds_on_a_nearly_point_box() {
    let up = family(&[(1.0, 1.0, 0.1), (1.000000001, 1.01, 0.1000000001)]);
    let search = DesignSearch::new(&up).unwrap();
    let m = margins(&search, 0.2);
    let (ms, mt) = (m.ms.value.unwrap(), m.mt.value.unwrap());
    assert!(ms >= 1.0 && mt >= 1.0, "{ms} {mt}");
    assert!((ms - mt).abs() <= 1.0 + 1e-12, "Ms {ms} Mt {mt}");
    // The nominal's own |T| peak, dense on w: the box is almost a point.
    let c = ImcPd::design(&up.nominal(), 0.2).unwrap();
    let mut t_max: f64 = 1.0;
    for i in 0..200_000 {
        let w = 1e-2 * 10f64.powf(i as f64 * 5.0 / 200_000.0);
        let l = up.nominal().freq_response(w) * c.freq_response(w);
        t_max = t_max.max((l / (1.0 + l)).norm());
    }
    assert!(
        (mt / t_max - 1.0).abs() < 1e-2,
        "Mt {mt} vs nominal {t_max}"
    );
}

#[test]
fn margins_follow_a_large_lambda_and_refuse_an_unstable_nominal() {
    let up = Family::table2().uncertain_plant();
    let search = DesignSearch::new(&up).unwrap();
    let m = margins(&search, 100.0);
    assert!(m.ms.value.unwrap() >= 1.0, "{:?}", m.ms);
    assert!(m.mt.value.unwrap() >= 1.0, "{:?}", m.mt);
    let unstable = margins(&search, 1e-4);
    assert!(!unstable.nominal_stable);
    for x in [
        unstable.gain_margin,
        unstable.phase_margin_deg,
        unstable.delay_margin_s,
        unstable.ms,
        unstable.mt,
    ] {
        assert!(x.value.is_none() && x.reason.is_some(), "{x:?}");
    }
}

#[test]
fn the_phase_margin_of_an_unstable_member_is_negative_not_wrapped() {
    let up = Family::table2().uncertain_plant();
    let search = DesignSearch::new(&up).unwrap();
    let lmin = search.lambda_min(RobustnessTest::Cdt).lambda_s().unwrap();
    let limit = nominal_stability_limit(&up.nominal());
    let lambda = 0.5 * (lmin + limit);
    let m = margins(&search, lambda);
    assert!(!m.robust);
    assert!(
        m.phase_margin_deg.value.unwrap() <= 0.0,
        "{:?}",
        m.phase_margin_deg
    );
    assert!(m.delay_margin_s.value.is_none());
}

#[test]
fn worst_refuses_frequencies_far_outside_the_family_range() {
    let up = Family::table2().uncertain_plant();
    let search = DesignSearch::new(&up).unwrap();
    for w in [1e100, 1e200, 1e-100] {
        assert!(worst_member(&search, 0.265, Some(w)).is_err(), "{w}");
    }
    let w = worst_member(&search, 0.265, Some(1e5)).unwrap();
    assert!(inside(&up.param_box(), &w.plant));
}

/// An interval of `lo` with a width that is zero, 1e-9 relative, or up to `max_rel` of it.
fn thin_interval(log_lo: std::ops::Range<f64>, max_rel: f64) -> impl Strategy<Value = Interval> {
    (log_lo, 0..4u8, 0.0..1.0f64).prop_map(move |(e, kind, t)| {
        let lo = 10f64.powf(e);
        let width = match kind {
            0 => 0.0,
            1 => 1e-9 * lo,
            _ => t * max_rel * lo,
        };
        Interval::new(lo, lo + width).unwrap()
    })
}

/// Boxes at any scale, each parameter fixed, tiny or wide, with the nominal inside.
fn any_box() -> impl Strategy<Value = UncertainPlant> {
    (
        thin_interval(-6.0..6.0, 1.0),
        thin_interval(-6.0..8.0, 3.0),
        thin_interval(-6.0..8.0, 1.0),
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

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// The CDT's w -> 0 limit (the peak reported at w = 0 where k_N still rises at the end of
    /// its search) is k_N itself at a frequency six decades below the loop's slowest time
    /// scale, computed from the value set's edges (no formula shared), on any box and lambda
    /// from just above the nominal limit to 1000 times it.
    #[test]
    fn the_cdt_low_frequency_limit_is_k_n_far_below_the_time_scales(
        up in any_box(),
        f in 0.0..3.0f64,
    ) {
        let Ok(search) = DesignSearch::new(&up) else { return Ok(()); };
        let (n, b) = (&up.nominal(), &up.param_box());
        let lambda = nominal_stability_limit(n).max(1e-3 * n.tau()) * 1.01 * 10f64.powf(f);
        let slow = [b.tau().hi(), b.theta().hi(), n.tau(), lambda].into_iter().fold(0.0, f64::max);
        let w = 1e-6 / slow;
        // The oracle reads the strip's width, w (theta+ + tau+ - tau0 - theta0) relative to
        // |L0|, on value sets computed in f64: below 1e-9 that width is rounding (a box thin in
        // both delay and lag at 1e5 s gave k_N 2e-4 against the limit 5e-14), not the limit.
        let spread = b.theta().hi() + b.tau().hi() - n.tau() - n.theta();
        prop_assume!(spread == 0.0 || w * spread >= 1e-9);
        let c = Controller::imc_pd(&ImcPd::design(n, lambda).unwrap());
        let k_n = FrequencyAnalysis::with_controller(&up, &c, w).cpr.k_n;
        let limit = search.low_frequency_limit(RobustnessTest::Cdt, lambda);
        prop_assert!(
            (limit - k_n).abs() <= 1e-5,
            "lambda {}: limit {} against k_N {} at {} rad/s ({:?})",
            lambda, limit, k_n, w, up
        );
    }

    /// CDT robust <=> lambda > lambda_min <=> k_N peak < 1 <=> GM > 1 <=> the worst member is
    /// stable; lambda_min (CDT) <= lambda_min (disk); the critical member is on the stability
    /// boundary at lambda_min by its own poles; sampled members are stable where it says robust.
    #[test]
    fn verdicts_margins_and_worst_agree_on_any_box(up in any_box(), f in 0.3..3.0f64) {
        let Ok(search) = DesignSearch::new(&up) else { return Ok(()); };
        let cdt = search.lambda_min(RobustnessTest::Cdt).lambda_s().unwrap();
        if let Some(disk) = search.lambda_min(RobustnessTest::Disk).lambda_s() {
            prop_assert!(disk >= cdt * (1.0 - 1e-12), "disk {} < cdt {}", disk, cdt);
        }
        let lambda = cdt * f;
        if search.check_lambda(lambda).is_err() {
            return Ok(());
        }
        assert_consistent(&up, &search, lambda);
        let m = margins(&search, lambda);
        if m.robust {
            let (ms, mt) = (m.ms.value.unwrap(), m.mt.value.unwrap());
            prop_assert!(ms >= 1.0 && mt >= 1.0, "Ms {} Mt {}", ms, mt);
            prop_assert!((ms - mt).abs() <= 1.0 + 1e-9 * ms.max(mt), "Ms {} Mt {}", ms, mt);
            prop_assert!(m.phase_margin_deg.value.is_none_or(|pm| pm > 0.0));
            // Every vertex is stable by its poles.
            for q in up.param_box().vertices() {
                let re = pole_re(&up, &q, lambda, None);
                prop_assert!(re < 1e-9, "vertex {:?} pole {} at lambda {} (lambda_min {})", q, re, lambda, cdt);
            }
        }
        for x in [m.gain_margin, m.phase_margin_deg, m.delay_margin_s, m.ms, m.mt] {
            if let Some(q) = x.plant {
                prop_assert!(inside(&up.param_box(), &q), "{:?} outside {:?}", q, up.param_box());
            }
            prop_assert!(x.value.is_some() || x.reason.is_some(), "{:?}", x);
        }
        if let Some(c) = search.critical_member()
            && cdt > nominal_stability_limit(&up.nominal()) * (1.0 + 1e-6)
        {
            prop_assert!(pole_re(&up, &c.plant, cdt * (1.0 + 1e-5), Some(c.omega_rad_s)) < 0.0);
            prop_assert!(pole_re(&up, &c.plant, cdt * (1.0 - 1e-5), Some(c.omega_rad_s)) > 0.0);
        }
    }

    /// tau, theta and lambda times c, K times a: lambda_min scales by c, the peaks, the gain
    /// margin and Ms, Mt are unchanged and their frequencies scale by 1/c.
    #[test]
    fn every_output_obeys_the_scaling_law(up in any_box(), f in 0.5..3.0f64, log_c in -3.0..3.0f64, log_a in -3.0..3.0f64) {
        let (c, a) = (10f64.powf(log_c), 10f64.powf(log_a));
        let scaled = {
            let s = |i: Interval, x: f64| Interval::new(i.lo() * x, i.hi() * x).unwrap();
            let b = &up.param_box();
            UncertainPlant::new(PlantParams::new(up.nominal().k() * a, up.nominal().tau() * c, up.nominal().theta() * c).unwrap(), ParamBox::new(s(b.k(), a), s(b.tau(), c), s(b.theta(), c)).unwrap())
        };
        let (Ok(s1), Ok(s2)) = (DesignSearch::new(&up), DesignSearch::new(&scaled)) else {
            return Ok(());
        };
        let rel = |x: f64, y: f64| (x - y).abs() / x.abs().max(y.abs()).max(1e-300);
        // The tau-arcs' geometry (centre and radius w tau times the points' distance from the
        // origin) rounds at a few ulps of w tau, a few roundings deep (1e-15 w tau): at the
        // peaks' frequencies of a slow lag the outputs carry that much, beyond the 1e-9 of the
        // law itself. With lambda down to 1e-9 of the lag (the accepted range's floor) that is
        // 1e-7 relative, what Ms and Mt measured there (3e-7 of Mt at tau 1.3e5 s, theta 1.3e-4 s).
        let conditioning = |lambda: f64| {
            let [_, w_hi] = robust_servo_core::analysis::frequency::omega_range_rad_s(&up, lambda);
            1e-9 + 1e-15 * w_hi * up.param_box().tau().hi() / robust_servo_core::analysis::frequency::TAIL_FACTOR
        };
        for test in [RobustnessTest::Cdt, RobustnessTest::Disk] {
            let (m1, m2) = (s1.lambda_min(test).lambda_s(), s2.lambda_min(test).lambda_s());
            match (m1, m2) {
                (Some(x), Some(y)) => prop_assert!(rel(x * c, y) < conditioning(x), "{:?}: {} {}", test, x * c, y),
                (None, None) => {}
                _ => prop_assert!(false, "{:?}: {:?} {:?}", test, m1, m2),
            }
        }
        let lambda = s1.lambda_min(RobustnessTest::Cdt).lambda_s().unwrap() * f;
        if s1.check_lambda(lambda).is_err() || s2.check_lambda(lambda * c).is_err() {
            return Ok(());
        }
        let (v1, v2) = (s1.verdicts(lambda), s2.verdicts(lambda * c));
        prop_assert_eq!(v1, v2);
        let (g1, g2) = (margins(&s1, lambda), margins(&s2, lambda * c));
        if let (Some(x), Some(y)) = (g1.gain_margin.value, g2.gain_margin.value) {
            prop_assert!(rel(x, y) < 1e-9, "GM {} {}", x, y);
        }
        // Ms = 1 / min dist(-1, V) and Mt alike: an absolute error e in the distance is a
        // relative error of about e Ms in Ms, large just above lambda_min (where Ms is large).
        if let (Some(x), Some(y)) = (g1.ms.value, g2.ms.value) {
            prop_assert!(rel(x, y) < conditioning(lambda) * x, "Ms {} {}", x, y);
        }
        if let (Some(x), Some(y)) = (g1.mt.value, g2.mt.value) {
            prop_assert!(rel(x, y) < conditioning(lambda) * x, "Mt {} {}", x, y);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    /// l(w) = max |L - L0| / |L0| <= |L| / |L0| + 1 <= (K+ / K0) max(1, tau0 / tau-) + 1 at
    /// every frequency the analysis answers for, however far out, and it is no smaller than
    /// the farthest of dense edge samples evaluated directly from L(jw, q).
    #[test]
    fn l_never_exceeds_its_bound(up in any_box(), t in 0.0..=1.0f64, f in 0.5..3.0f64) {
        let limit = nominal_stability_limit(&up.nominal()).max(1e-9);
        let lambda = limit * f;
        let [lo, hi] = robust_servo_core::analysis::frequency::omega_limits_rad_s(&up, lambda);
        let w = lo * (hi / lo).powf(t);
        let c = ImcPd::design(&up.nominal(), lambda).unwrap();
        let fa = robust_servo_core::analysis::FrequencyAnalysis::new(&up, &c, w);
        let (n, b) = (&up.nominal(), &up.param_box());
        let bound = b.k().hi() / n.k() * (n.tau() / b.tau().lo()).max(1.0) + 1.0;
        prop_assert!(fa.l_mult <= bound * (1.0 + 1e-12), "l {} > {} at w {}", fa.l_mult, bound, w);
        let l0 = crate::common::loop_value(n, n, lambda, w);
        let sampled = crate::common::edge_samples(b, n, lambda, w, 65)
            .into_iter()
            .map(|z| (z - l0).norm() / l0.norm())
            .fold(0.0, f64::max);
        // Direct evaluation is well conditioned; the exact maximum can only be larger (up to
        // the rounding of 1e-16 w T in the tau-arcs' geometry).
        let slack = (1e-12 + 1e-15 * w * b.tau().hi().max(b.theta().hi()).max(n.tau())) * (1.0 + sampled);
        prop_assert!(fa.l_mult >= sampled - slack, "l {} < sampled {} at w {}", fa.l_mult, sampled, w);
    }
}

#[test]
fn l_stays_within_its_bound_far_above_the_paper_range() {
    let up = Family::table2().uncertain_plant();
    let c = ImcPd::design(&up.nominal(), 0.265).unwrap();
    let (n, b) = (&up.nominal(), &up.param_box());
    let bound = b.k().hi() / n.k() * (n.tau() / b.tau().lo()).max(1.0) + 1.0;
    let [_, hi] = robust_servo_core::analysis::frequency::omega_limits_rad_s(&up, 0.265);
    for w in [1e3, 1e5, 1e7, hi] {
        let fa = robust_servo_core::analysis::FrequencyAnalysis::new(&up, &c, w);
        assert!(fa.l_mult <= bound, "l {} at w {w}", fa.l_mult);
    }
}
