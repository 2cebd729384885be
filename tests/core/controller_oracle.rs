//! Any PD, PI or PID over the box, against oracles that share no code path with the library:
//! closed-loop poles by Newton's method on 1 + C(s) p(s, q) from many starts (tests/common),
//! sampled members, the IMC-PD's lambda_min from the design search.

use crate::common::{closed_loop_unstable, member_loop, rightmost_root};
use num_complex::Complex64;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use robust_servo_core::analysis::design::RobustnessTest;
use robust_servo_core::analysis::{
    DesignSearch, MarginReason, NegativeReach, Verdict, analyse_controller, family_margins,
    gain_ray,
};
use robust_servo_core::model::{
    Controller, Family, ImcPd, Interval, Param, ParamBox, PlantParams, UncertainPlant,
};

fn table2() -> UncertainPlant {
    Family::table2().uncertain_plant()
}

/// The box's vertices, its centre and `n` points drawn from `rng`.
fn members(b: &ParamBox, picks: &[(f64, f64, f64)]) -> Vec<PlantParams> {
    let mut out = Vec::new();
    for k in b.k().bounds() {
        for tau in b.tau().bounds() {
            for theta in b.theta().bounds() {
                out.push(PlantParams::new(k, tau, theta).unwrap());
            }
        }
    }
    let at = |iv: &Interval, t: f64| iv.lo() + (iv.hi() - iv.lo()) * t;
    for &(a, c, d) in picks {
        out.push(PlantParams::new(at(&b.k(), a), at(&b.tau(), c), at(&b.theta(), d)).unwrap());
    }
    out
}

#[test]
fn the_imc_pd_ray_gives_lambda_min_cdt_over_its_margin() {
    let up = table2();
    let search = DesignSearch::new(&up).unwrap();
    let lambda_min = search.lambda_min(RobustnessTest::Cdt).lambda_s().unwrap();
    assert!((lambda_min - 0.19599).abs() < 1e-4, "{lambda_min}");
    for lambda in [0.1, 0.15, 0.19, 0.265, 0.4, 1.0] {
        let imc = ImcPd::design(&up.nominal(), lambda).unwrap();
        let c = Controller::imc_pd(&imc);
        let ray = gain_ray(&up, &c).unwrap();
        let m = ray.margin();
        let value = m.value.expect("a delay box has a finite margin");
        assert!(
            (lambda / value / lambda_min - 1.0).abs() < 1e-6,
            "lambda {lambda}: margin {value}, lambda/margin {} vs {lambda_min}",
            lambda / value
        );
        assert_eq!(m.robust, lambda > lambda_min, "lambda {lambda}");
        // The member at the margin has its loop through -1/g there.
        let (w, q) = (m.omega_rad_s.unwrap(), m.plant.unwrap());
        let l = member_loop(&c, &q, w) * value;
        assert!((l + 1.0).norm() < 1e-6, "lambda {lambda}: {l} at {w}");
    }
    let c = Controller::imc_pd(&ImcPd::design(&up.nominal(), 0.265).unwrap());
    let v = gain_ray(&up, &c).unwrap().margin().value.unwrap();
    assert!((v - 1.35209).abs() < 2e-4, "{v}");
}

#[test]
fn the_imc_pd_as_a_pd_gives_the_lambda_numbers() {
    let up = table2();
    let search = DesignSearch::new(&up).unwrap();
    for lambda in [0.15, 0.265, 0.5] {
        let imc = ImcPd::design(&up.nominal(), lambda).unwrap();
        let k0 = up.nominal().k();
        let pd =
            Controller::pd(1.0 / (lambda * k0), up.nominal().tau() / (lambda * k0), 0.0).unwrap();
        let a = analyse_controller(&up, &pd).unwrap();
        let b = analyse_controller(&up, &Controller::imc_pd(&imc)).unwrap();
        let rel = |x: f64, y: f64| (x - y).abs() <= 1e-9 * x.abs().max(y.abs());
        assert!(rel(
            a.robust_gain_margin.value.unwrap(),
            b.robust_gain_margin.value.unwrap()
        ));
        let verdicts = search.verdicts(lambda);
        assert_eq!(a.verdicts.cdt, verdicts.cdt, "lambda {lambda}");
        assert_eq!(a.verdicts.disk, verdicts.disk, "lambda {lambda}");
        let peaks = search.peaks(lambda);
        assert!(
            (a.peaks.cdt.value - peaks.cdt.value).abs() < 2e-3 * peaks.cdt.value.max(1.0),
            "lambda {lambda}: kN {} vs {}",
            a.peaks.cdt.value,
            peaks.cdt.value
        );
        assert!(
            (a.peaks.disk.value - peaks.disk.value).abs() < 2e-3 * peaks.disk.value.max(1.0),
            "lambda {lambda}: disk {} vs {}",
            a.peaks.disk.value,
            peaks.disk.value
        );
    }
}

#[test]
fn a_slow_imc_pd_as_a_pd_gives_the_lambda_paths_peaks_and_margins() {
    // lambda far above lambda_min: the loops cross over at about 1/lambda, decades below the
    // plants' time scales, where the peaks are their w -> 0 limits and Mt its limit 1.
    let up = table2();
    let search = DesignSearch::new(&up).unwrap();
    let reach = NegativeReach::of(&search);
    let n = &up.nominal();
    for lambda in [5.0, 100.0, 1e4, 3e5] {
        let pd = Controller::pd(1.0 / (lambda * n.k()), n.tau() / (lambda * n.k()), 0.0).unwrap();
        let a = analyse_controller(&up, &pd).unwrap();
        let peaks = search.peaks(lambda);
        for (name, ours, theirs) in [
            ("disk", a.peaks.disk.value, peaks.disk.value),
            ("cdt", a.peaks.cdt.value, peaks.cdt.value),
        ] {
            assert!(
                (ours - theirs).abs() <= 1e-3 * theirs,
                "lambda {lambda}: {name} peak {ours} against {theirs}"
            );
        }
        let ours = a.margins(&up);
        let theirs = family_margins(&search, reach.as_ref(), lambda).unwrap();
        for (name, x, y) in [
            ("pm", ours.phase_margin_deg, theirs.phase_margin_deg),
            ("dm", ours.delay_margin_s, theirs.delay_margin_s),
            ("ms", ours.ms, theirs.ms),
            ("mt", ours.mt, theirs.mt),
        ] {
            let (u, v) = (x.value.unwrap(), y.value.unwrap());
            assert!(
                (u - v).abs() <= 1e-6 * v.abs(),
                "lambda {lambda}: {name} {u} against {v}"
            );
            assert_eq!(x.reason, y.reason, "lambda {lambda}: {name}");
        }
    }
}

#[test]
fn a_tiny_gain_has_its_crossovers_phase_and_delay_margins() {
    // A PD of tiny Kp crosses over at about K Kp, far below the plants' time scales; also on a
    // box pinned to one member, whose value set is a point that meets the unit circle at one
    // frequency only. Oracle: each vertex's crossover by bisection of |L| = 1 on the test's
    // own loop, its phase margin 180 + arg L in degrees.
    let c = Controller::pd(1e-4, 0.0, 0.0).unwrap();
    let one = PlantParams::new(2.6, 0.25, 0.1).unwrap();
    let point = UncertainPlant::new(
        one,
        ParamBox::new(
            Interval::new(2.6, 2.6).unwrap(),
            Interval::new(0.25, 0.25).unwrap(),
            Interval::new(0.1, 0.1).unwrap(),
        )
        .unwrap(),
    );
    for up in [table2(), point] {
        let (mut pm_min, mut dm_min) = (f64::INFINITY, f64::INFINITY);
        for q in members(&up.param_box(), &[]) {
            let (mut lo, mut hi) = (1e-9f64, 1e3f64);
            for _ in 0..200 {
                let mid = (lo * hi).sqrt();
                if member_loop(&c, &q, mid).norm() > 1.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let l = member_loop(&c, &q, lo);
            let pm = 180.0 + l.arg().to_degrees();
            pm_min = pm_min.min(pm);
            dm_min = dm_min.min(pm.to_radians() / lo);
        }
        let m = analyse_controller(&up, &c).unwrap().margins(&up);
        let pm = m.phase_margin_deg.value.unwrap();
        let dm = m.delay_margin_s.value.unwrap();
        assert!((pm - pm_min).abs() < 1e-6 * pm_min, "{pm} against {pm_min}");
        assert!((dm - dm_min).abs() < 1e-6 * dm_min, "{dm} against {dm_min}");
        assert!(pm > 89.0 && dm > 5000.0, "{pm} deg, {dm} s");
    }
    // The smallest gain a controller takes, 1e-100: its loops cross over near 2.6e-100 rad/s,
    // where |L| = x with phase -90 deg to 1e-98, so |S| = 1/sqrt(1 + x^2) and |T| =
    // x/sqrt(1 + x^2) stay below 1: both maxima are their limits, and PM is 90 deg.
    let up = table2();
    let c = Controller::pd(1e-100, 0.0, 0.0).unwrap();
    let m = analyse_controller(&up, &c).unwrap().margins(&up);
    assert!(
        (m.phase_margin_deg.value.unwrap() - 90.0).abs() < 1e-6,
        "{m:?}"
    );
    for x in [m.ms, m.mt] {
        assert_eq!(x.value, Some(1.0), "{x:?}");
        assert!(
            matches!(
                x.reason,
                Some(MarginReason::MsAtInfinity | MarginReason::MtAtZero)
            ),
            "{x:?}"
        );
    }
}

#[test]
fn degenerate_controllers_are_refused_with_reasons() {
    let e = Controller::pd(0.0, 1.0, 0.0).unwrap_err().to_string();
    assert!(e.contains("cancels the plant's integrator"), "{e}");
    let e = Controller::pid(1.0, 1.0, 1.0, -1.0)
        .unwrap_err()
        .to_string();
    assert!(e.contains("Tf = -1"), "{e}");
    // A lag-free member (tau = 0) is no plant: its box cannot be built.
    let b = table2().param_box();
    let lag_free = Interval::new(0.0, b.tau().hi()).unwrap();
    assert!(b.with(Param::Tau, lag_free).is_err());
}

/// A random family: a box around a random nominal (spreads up to about 40 %).
fn family(rng_vals: &[f64; 7], scale_s: f64) -> UncertainPlant {
    let k0 = 0.5 + 4.0 * rng_vals[0];
    let tau0 = scale_s * (0.2 + 2.0 * rng_vals[1]);
    let theta0 = scale_s * (0.02 + 0.5 * rng_vals[2]);
    let s = |v: f64, x: f64| Interval::new(x * (1.0 - 0.4 * v), x * (1.0 + 0.4 * v)).unwrap();
    UncertainPlant::new(
        PlantParams::new(k0, tau0, theta0).unwrap(),
        ParamBox::new(
            s(rng_vals[3], k0),
            s(rng_vals[4], tau0),
            s(rng_vals[5], theta0),
        )
        .unwrap(),
    )
}

#[test]
fn robust_exactly_when_every_sampled_member_is_stable() {
    let mut bytes = [0u8; 32];
    bytes[..8].copy_from_slice(&0x5eed_c0de_2002_u64.to_le_bytes());
    let mut runner = TestRunner::new_with_rng(
        Config {
            cases: 24,
            failure_persistence: None,
            ..Config::default()
        },
        TestRng::from_seed(RngAlgorithm::ChaCha, &bytes),
    );
    let unit = || 0.0..1.0f64;
    let strategy = (
        prop::array::uniform7(unit()),
        prop::array::uniform4(unit()),
        0u8..3,
        prop::collection::vec((unit(), unit(), unit()), 6),
        prop::sample::select(vec![1e-3, 1.0, 1e3]),
    );
    let robust_seen = std::cell::Cell::new(0);
    let fragile_seen = std::cell::Cell::new(0);
    runner
        .run(&strategy, |(fv, cv, kind, picks, scale)| {
            let up = family(&fv, scale);
            let c = crate::common::random_controller(kind, &cv, &up);
            let a = analyse_controller(&up, &c).map_err(|e| TestCaseError::fail(e.to_string()))?;
            let nominal_unstable = closed_loop_unstable(&c, &up.nominal());
            prop_assert_eq!(
                a.verdicts.nominal_stable,
                !nominal_unstable,
                "nominal under {:?} on {:?}",
                c,
                up
            );
            let sample = members(&up.param_box(), &picks);
            if a.verdicts.cdt == Verdict::Robust {
                robust_seen.set(robust_seen.get() + 1);
                for q in &sample {
                    let r = rightmost_root(&c, q);
                    prop_assert!(r.re < 0.0, "robust but {:?} has a root at {} ({:?})", q, r, c);
                }
            } else {
                fragile_seen.set(fragile_seen.get() + 1);
                let w = a.worst_member(&up, None).map_err(|e| TestCaseError::fail(e.to_string()))?;
                let r = rightmost_root(&c, &w.plant);
                prop_assert!(
                    r.re > -1e-6 * (1.0 + r.norm()),
                    "not robust, but the worst member {:?} has its rightmost root at {} ({:?} on {:?})",
                    w.plant,
                    r,
                    c,
                    up
                );
                prop_assert!(up.param_box().k().contains(w.plant.k()));
            }
            Ok(())
        })
        .unwrap();
    assert!(
        robust_seen.get() > 0 && fragile_seen.get() > 0,
        "{} {}",
        robust_seen.get(),
        fragile_seen.get()
    );
}

#[test]
fn the_interval_ends_are_members_through_minus_one_over_g() {
    let mut bytes = [0u8; 32];
    bytes[..8].copy_from_slice(&0x0dd_ba11_u64.to_le_bytes());
    let mut runner = TestRunner::new_with_rng(
        Config {
            cases: 24,
            failure_persistence: None,
            ..Config::default()
        },
        TestRng::from_seed(RngAlgorithm::ChaCha, &bytes),
    );
    let unit = || 0.0..1.0f64;
    let strategy = (
        prop::array::uniform7(unit()),
        prop::array::uniform4(unit()),
        0u8..3,
        prop::sample::select(vec![1e-4, 1.0, 1e4]),
    );
    let ends = std::cell::Cell::new(0);
    runner
        .run(&strategy, |(fv, cv, kind, scale)| {
            let up = family(&fv, scale);
            let c = crate::common::random_controller(kind, &cv, &up);
            let ray = gain_ray(&up, &c).map_err(|e| TestCaseError::fail(e.to_string()))?;
            for i in &ray.robust_intervals {
                for end in [i.lo_at, i.hi_at].into_iter().flatten() {
                    ends.set(ends.get() + 1);
                    let l = member_loop(&c, &end.plant, end.omega_rad_s) * end.gain;
                    prop_assert!((l + 1.0).norm() < 1e-6, "{:?}: {} ", end, l);
                    // Past the end, that member is unstable or on the boundary.
                    let past = if Some(end.gain) == i.hi {
                        1.0 + 1e-6
                    } else {
                        1.0 - 1e-6
                    };
                    let g = c.scaled(end.gain * past).unwrap();
                    let r = rightmost_root(&g, &end.plant);
                    prop_assert!(r.re > -1e-5 * (1.0 + r.norm()), "{:?}: {}", end, r);
                }
                // Inside: the sampled members are stable.
                let g_in = match i.hi {
                    Some(h) if i.lo > 0.0 => (i.lo * h).sqrt(),
                    Some(h) => 0.5 * h,
                    None => 2.0 * i.lo + 1.0,
                };
                let inside = c.scaled(g_in).unwrap();
                for q in members(&up.param_box(), &[(0.5, 0.5, 0.5)]) {
                    let r = rightmost_root(&inside, &q);
                    prop_assert!(r.re < 0.0, "gain {} {:?}: {}", g_in, q, r);
                }
            }
            // The margin is the end of the interval holding 1.
            let m = ray.margin();
            if let Some(i) = ray.robust_interval_at(1.0) {
                prop_assert_eq!(m.value, i.hi);
            }
            Ok(())
        })
        .unwrap();
    assert!(
        ends.get() >= 24,
        "only {} interval ends checked",
        ends.get()
    );
}

#[test]
fn tiny_and_huge_scales_give_the_same_relative_numbers() {
    let up = table2();
    let c = Controller::pid(1.2, 0.8, 0.3, 0.02).unwrap();
    let base = gain_ray(&up, &c).unwrap();
    for s in [1e-6, 1e6] {
        // Time scaled by s: tau, theta, Tf by s, Ki by 1/s, Kd by s.
        let (n, b) = (up.nominal(), up.param_box());
        let times = |iv: Interval| Interval::new(iv.lo() * s, iv.hi() * s).unwrap();
        // K in rev/(unit s): p(s') with s' = s / scale keeps K / scale.
        let over = |iv: Interval| Interval::new(iv.lo() / s, iv.hi() / s).unwrap();
        let scaled = UncertainPlant::new(
            PlantParams::new(n.k() / s, n.tau() * s, n.theta() * s).unwrap(),
            ParamBox::new(over(b.k()), times(b.tau()), times(b.theta())).unwrap(),
        );
        let cs = Controller::pid(1.2, 0.8 / s, 0.3 * s, 0.02 * s).unwrap();
        let other = gain_ray(&scaled, &cs).unwrap();
        assert_eq!(base.robust_intervals.len(), other.robust_intervals.len());
        for (a, b) in base.robust_intervals.iter().zip(&other.robust_intervals) {
            assert!(
                (a.lo - b.lo).abs() <= 1e-6 * a.lo.max(1e-300),
                "{a:?} {b:?}"
            );
            match (a.hi, b.hi) {
                (Some(x), Some(y)) => assert!((x / y - 1.0).abs() < 1e-6, "{x} {y}"),
                (x, y) => assert_eq!(x, y),
            }
        }
    }
}

#[test]
fn a_delay_free_pd_box_is_robust_for_every_gain() {
    let up = table2();
    let up = UncertainPlant::new(
        up.nominal().with(Param::Theta, 0.0).unwrap(),
        up.param_box()
            .with(Param::Theta, Interval::new(0.0, 0.0).unwrap())
            .unwrap(),
    );
    let ray = gain_ray(&up, &Controller::pd(1.0, 0.3, 0.0).unwrap()).unwrap();
    assert_eq!(ray.robust_intervals.len(), 1, "{:?}", ray.robust_intervals);
    assert_eq!(ray.robust_intervals[0].lo, 0.0);
    assert_eq!(ray.robust_intervals[0].hi, None);
    assert_eq!(ray.margin().value, None);
    let _ = Complex64::new(0.0, 0.0);
}
