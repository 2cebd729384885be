//! One dragged controller's analysis (`analyse_controller_in` and `margins_in`, what the app
//! computes on a drag) against slow paths that share none of its shortcuts, over random
//! families (scales 1e-6 to 1e6, boxes with a parameter fixed at lo == hi) and random PD, PI
//! and PID controllers:
//!
//! * the peaks of |T0| l and k_N: each is the value the plain one-frequency analysis
//!   ([`FrequencyAnalysis::new`], the loop's own frame, every edge intersected) gives at the peak's
//!   frequency, and no lower than that analysis' maximum over a dense grid;
//! * the curves: each point's k_N and |T0| l are that analysis' at the point's frequency;
//! * Ms and Mt: no lower than the largest |S| and |T| of members sampled along the box's 12
//!   edges on a dense grid (their loops written in the test, tests/common), and attained by
//!   the member the margin names at its frequency;
//! * the path through the family's cache against the path that builds every frame
//!   ([`analyse_controller`], [`ControllerAnalysis::margins`]), and the IMC-PD given as a PD
//!   against the lambda path's margins ([`family_margins`]), its w -> 0 and w -> infinity
//!   limits (Mt = 1, Ms = 1) included.

use crate::common::member_loop;
use crate::common::seeded_runner;
use proptest::prelude::*;
use robust_servo_core::analysis::design::RobustnessTest;
use robust_servo_core::analysis::{
    ControllerAnalysis, DesignSearch, FrequencyAnalysis, NegativeReach, analyse_controller,
    analyse_controller_in, family_margins,
};
use robust_servo_core::model::{
    Controller, ImcPd, Interval, ParamBox, PlantParams, UncertainPlant,
};

/// A random family about K0, tau0, theta0 at the time scale `scale_s`; `fixed` (0..3) pins
/// one parameter's interval to a point (lo == hi), 3 pins none.
fn family(v: &[f64; 7], scale_s: f64, fixed: u8) -> UncertainPlant {
    let k0 = 0.5 + 4.0 * v[0];
    let tau0 = scale_s * (0.2 + 2.0 * v[1]);
    let theta0 = scale_s * (0.02 + 0.5 * v[2]);
    let around = |w: f64, x: f64, pinned: bool| {
        if pinned {
            Interval::new(x, x).unwrap()
        } else {
            Interval::new(x * (1.0 - 0.4 * w), x * (1.0 + 0.4 * w)).unwrap()
        }
    };
    UncertainPlant::new(
        PlantParams::new(k0, tau0, theta0).unwrap(),
        ParamBox::new(
            around(v[3], k0, fixed == 0),
            around(v[4], tau0, fixed == 1),
            around(v[5], theta0, fixed == 2),
        )
        .unwrap(),
    )
}

fn log_grid([lo, hi]: [f64; 2], n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| lo * (hi / lo).powf(i as f64 / (n - 1) as f64))
        .collect()
}

/// Members along the 12 edges of the box, `per_edge` points each (the vertices included).
fn edge_members(b: &ParamBox, per_edge: usize) -> Vec<PlantParams> {
    let at = |iv: &Interval, t: f64| iv.lo() + (iv.hi() - iv.lo()) * t;
    let mut out = Vec::new();
    for i in 0..per_edge {
        let t = i as f64 / (per_edge - 1) as f64;
        for (x, y) in [(0.0, 0.0), (0.0, 1.0), (1.0, 0.0), (1.0, 1.0)] {
            out.push(PlantParams::new(at(&b.k(), t), at(&b.tau(), x), at(&b.theta(), y)).unwrap());
            out.push(PlantParams::new(at(&b.k(), x), at(&b.tau(), t), at(&b.theta(), y)).unwrap());
            out.push(PlantParams::new(at(&b.k(), x), at(&b.tau(), y), at(&b.theta(), t)).unwrap());
        }
    }
    out
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    a == b || (a - b).abs() <= rel * a.abs().max(b.abs())
}

/// Everything the module docs list, for one family and controller.
fn check_drag(up: &UncertainPlant, c: &Controller) -> Result<(), TestCaseError> {
    let fail = |e: &dyn std::fmt::Display| TestCaseError::fail(e.to_string());
    let search = DesignSearch::new(up).map_err(|e| fail(&e))?;
    let (a, curves) = analyse_controller_in(&search, c).map_err(|e| fail(&e))?;
    let fresh = analyse_controller(up, c).map_err(|e| fail(&e))?;
    prop_assert_eq!(a.verdicts, fresh.verdicts);
    for (x, y) in [
        (a.peaks.disk.value, fresh.peaks.disk.value),
        (a.peaks.cdt.value, fresh.peaks.cdt.value),
    ] {
        prop_assert!(close(x, y, 1e-9), "cached {} against fresh {}", x, y);
    }
    // The curves, point by point, against the loop frame's own analysis.
    for p in curves.iter().step_by(7) {
        let at = FrequencyAnalysis::with_controller(up, c, p.omega_rad_s);
        prop_assert!(
            (p.k_n - at.cpr.k_n).abs() <= 1e-7 * (1.0 + at.cpr.k_n),
            "k_N at {}: {} against {}",
            p.omega_rad_s,
            p.k_n,
            at.cpr.k_n
        );
        let t0_l = at.t0_abs * at.l_mult;
        prop_assert!(
            (p.t0_l - t0_l).abs() <= 1e-7 * (1.0 + t0_l),
            "|T0| l at {}: {} against {}",
            p.omega_rad_s,
            p.t0_l,
            t0_l
        );
    }
    // The peaks: attained at their frequency, and no lower than a dense grid's maximum.
    let dense = log_grid(a.omega_range_rad_s, 3000);
    let (mut disk_max, mut cdt_max) = (0.0f64, 0.0f64);
    for &w in &dense {
        let at = FrequencyAnalysis::with_controller(up, c, w);
        disk_max = disk_max.max(at.t0_abs * at.l_mult);
        cdt_max = cdt_max.max(at.cpr.k_n);
    }
    // A peak at w = 0 is the curve's w -> 0 limit, which its search followed until flat to
    // 1e-12: the value at the lowest frequency examined.
    let at_peak = |p: &robust_servo_core::analysis::Peak| {
        let w = if p.omega_rad_s > 0.0 {
            p.omega_rad_s
        } else {
            p.range_rad_s[0]
        };
        FrequencyAnalysis::with_controller(up, c, w)
    };
    let at_disk = at_peak(&a.peaks.disk);
    let at_cdt = at_peak(&a.peaks.cdt);
    if a.event.is_none() {
        prop_assert!(
            close(a.peaks.disk.value, at_disk.t0_abs * at_disk.l_mult, 1e-9),
            "disk peak {} against {} at its frequency",
            a.peaks.disk.value,
            at_disk.t0_abs * at_disk.l_mult
        );
        prop_assert!(
            close(a.peaks.cdt.value, at_cdt.cpr.k_n, 1e-9),
            "k_N peak {} against {} at its frequency",
            a.peaks.cdt.value,
            at_cdt.cpr.k_n
        );
    }
    prop_assert!(
        a.peaks.disk.value >= disk_max * (1.0 - 1e-9),
        "disk peak {} below the dense grid's {}",
        a.peaks.disk.value,
        disk_max
    );
    prop_assert!(
        a.peaks.cdt.value >= cdt_max * (1.0 - 1e-9),
        "k_N peak {} below the dense grid's {}",
        a.peaks.cdt.value,
        cdt_max
    );
    check_margins(up, c, &a, &search, &dense)?;
    Ok(())
}

fn check_margins(
    up: &UncertainPlant,
    c: &Controller,
    a: &ControllerAnalysis,
    search: &DesignSearch,
    dense: &[f64],
) -> Result<(), TestCaseError> {
    let m = a.margins_in(search);
    let slow = a.margins(up);
    for (name, x, y) in [
        ("gm", m.gain_margin, slow.gain_margin),
        ("pm", m.phase_margin_deg, slow.phase_margin_deg),
        ("dm", m.delay_margin_s, slow.delay_margin_s),
        ("ms", m.ms, slow.ms),
        ("mt", m.mt, slow.mt),
    ] {
        match (x.value, y.value) {
            (Some(u), Some(v)) => {
                prop_assert!(
                    close(u, v, 1e-7),
                    "{}: cached {} against fresh {}",
                    name,
                    u,
                    v
                )
            }
            (u, v) => prop_assert_eq!(u, v, "{}", name),
        }
    }
    if !m.robust {
        return Ok(());
    }
    let members = edge_members(&up.param_box(), 9);
    let (mut s_max, mut t_max) = (0.0f64, 0.0f64);
    for &w in dense.iter().step_by(2) {
        for q in &members {
            let l = member_loop(c, q, w);
            s_max = s_max.max(1.0 / (1.0 + l).norm());
            t_max = t_max.max((l / (1.0 + l)).norm());
        }
    }
    for (name, margin, sampled, of) in [
        (
            "ms",
            m.ms,
            s_max,
            (|l: num_complex::Complex64| 1.0 / (1.0 + l).norm()) as fn(_) -> f64,
        ),
        ("mt", m.mt, t_max, |l: num_complex::Complex64| {
            (l / (1.0 + l)).norm()
        }),
    ] {
        let value = margin.value.unwrap();
        // Never below the limits w -> infinity (|S| -> 1) and w -> 0 (|T(0)| = 1).
        prop_assert!(
            value >= 1.0,
            "{} {} below 1 ({:?})",
            name,
            value,
            margin.reason
        );
        prop_assert!(
            value >= sampled * (1.0 - 1e-9),
            "{} {} below the sampled members' {}",
            name,
            value,
            sampled
        );
        if let (Some(w), Some(q)) = (margin.omega_rad_s, margin.plant) {
            let own = of(member_loop(c, &q, w));
            prop_assert!(
                close(value, own, 1e-6),
                "{} {} but its member gives {} at {}",
                name,
                value,
                own,
                w
            );
        }
    }
    Ok(())
}

#[test]
fn a_dragged_controller_matches_the_slow_paths() {
    let unit = || 0.0..1.0f64;
    let strategy = (
        prop::array::uniform7(unit()),
        prop::array::uniform4(unit()),
        0u8..3,
        prop::sample::select(vec![1e-6, 1e-3, 1.0, 1e3, 1e6]),
        0u8..4,
    );
    seeded_runner(24, 0x0d7a_66ed_2002)
        .run(&strategy, |(fv, cv, kind, scale, fixed)| {
            let up = family(&fv, scale, fixed);
            let c = crate::common::random_controller(kind, &cv, &up);
            check_drag(&up, &c)
        })
        .unwrap();
}

#[test]
fn the_imc_pd_as_a_dragged_pd_has_the_lambda_paths_margins() {
    let strategy = (
        prop::array::uniform7(0.0..1.0f64),
        // Up to 20 lambda_min: slow loops, whose Mt is the w -> 0 limit.
        0.8..20.0f64,
        prop::sample::select(vec![1e-6, 1.0, 1e6]),
        0u8..4,
    );
    seeded_runner(12, 0x1a3b_da00_2002)
        .run(&strategy, |(fv, over, scale, fixed)| {
            let up = family(&fv, scale, fixed);
            let search = DesignSearch::new(&up).unwrap();
            // lambda about lambda_min CDT, on both sides of it.
            let lambda = match search.lambda_min(RobustnessTest::Cdt).lambda_s() {
                Some(l) if l > 0.0 => l * over,
                _ => up.nominal().theta().max(1e-3 * up.nominal().tau()) * over,
            };
            let imc = ImcPd::design(&up.nominal(), lambda).unwrap();
            let n = &up.nominal();
            let pd =
                Controller::pd(1.0 / (lambda * n.k()), n.tau() / (lambda * n.k()), 0.0).unwrap();
            let (a, _) = analyse_controller_in(&search, &pd).unwrap();
            let ours = a.margins_in(&search);
            let theirs =
                family_margins(&search, NegativeReach::of(&search).as_ref(), lambda).unwrap();
            prop_assert_eq!(ours.robust, theirs.robust, "lambda {} ({:?})", lambda, imc);
            if !ours.robust {
                return Ok(());
            }
            for (name, x, y) in [
                ("pm", ours.phase_margin_deg, theirs.phase_margin_deg),
                ("ms", ours.ms, theirs.ms),
                ("mt", ours.mt, theirs.mt),
            ] {
                // A limit (Mt = 1 as w -> 0, Ms = 1 as w -> oo, value 1 with its reason) on
                // both paths alike; a maximum just above 1 may be a limit on the other path.
                let (Some(u), Some(v)) = (x.value, y.value) else {
                    prop_assert_eq!(x.value, y.value, "{} at lambda {}", name, lambda);
                    continue;
                };
                prop_assert!(
                    (u - v).abs() <= 1e-6 * u.abs().max(1.0),
                    "{} at lambda {}: {} against {}",
                    name,
                    lambda,
                    u,
                    v
                );
                if (v - 1.0).abs() > 1e-6 {
                    prop_assert_eq!(x.reason, y.reason, "{} at lambda {}", name, lambda);
                }
            }
            Ok(())
        })
        .unwrap();
}
