//! The paper's numbers (Section 2.1.3 Eq. 6, Eq. 11, Section 3) and the invariants of the
//! design search, for the Table 2 family.

use crate::common;

use robust_servo_core::analysis::design::{DesignSearch, LambdaMin, RobustnessTest};
use robust_servo_core::analysis::{CurveCache, FrequencyAnalysis, OmegaGrid};
use robust_servo_core::model::{Family, ImcPd, nominal_stability_limit};

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

#[test]
fn nominal_box_and_controller_match_the_paper() {
    let f = Family::table2();
    let up = f.uncertain_plant();
    let n = up.nominal();
    assert!(close(n.k(), 2.6033, 5e-5), "K0 = {}", n.k());
    assert!(close(n.tau(), 0.2572, 5e-5), "tau0 = {}", n.tau());
    assert!(close(n.theta(), 0.1011, 5e-5), "theta0 = {}", n.theta());
    let b = up.param_box();
    for (got, want) in [
        (b.k().lo(), 2.2669),
        (b.k().hi(), 2.9354),
        (b.tau().lo(), 0.0883),
        (b.tau().hi(), 0.3658),
        (b.theta().lo(), 0.0687),
        (b.theta().hi(), 0.1499),
    ] {
        assert!(close(got, want, 1e-12), "{got} vs {want}");
    }
    let c = ImcPd::design(&n, 0.265).unwrap();
    assert!(close(c.kc(), 1.4495, 1e-4), "Kc = {}", c.kc());
    assert!(close(c.td_s(), 0.2572, 5e-5), "Td = {}", c.td_s());
}

#[test]
fn lambda_min_by_both_tests_match_the_paper() {
    let up = Family::table2().uncertain_plant();
    let search = DesignSearch::new(&up).unwrap();
    let disk = lambda_min_at(search.lambda_min(RobustnessTest::Disk));
    let cdt = lambda_min_at(search.lambda_min(RobustnessTest::Cdt));
    // Reference notes: exact 0.2635 +- 0.001 with the peak near 7.8 rad/s; CDT 0.1960 near 13.
    assert!(
        close(disk.lambda_s, 0.2635, 1e-3),
        "disk lambda_min {}",
        disk.lambda_s
    );
    assert!(
        close(cdt.lambda_s, 0.1960, 1e-3),
        "cdt lambda_min {}",
        cdt.lambda_s
    );
    assert!(
        (6.5..9.5).contains(&disk.omega_rad_s),
        "disk peak at {}",
        disk.omega_rad_s
    );
    assert!(
        (11.0..15.0).contains(&cdt.omega_rad_s),
        "cdt peak at {}",
        cdt.omega_rad_s
    );
    // The paper's conclusion: CDT is less conservative.
    assert!(cdt.lambda_s <= disk.lambda_s);
    // At lambda_min the peak is 1 (to the search's tolerance), just below it exceeds 1.
    let peaks = search.peaks(disk.lambda_s);
    assert!(close(peaks.disk.value, 1.0, 1e-5), "{}", peaks.disk.value);
    assert!(
        search
            .peak(RobustnessTest::Disk, disk.lambda_s * (1.0 - 1e-3))
            .value
            > 1.0
    );
    assert!(
        search
            .peak(RobustnessTest::Cdt, cdt.lambda_s * (1.0 - 1e-3))
            .value
            > 1.0
    );
    assert!(disk.lambda_s > nominal_stability_limit(&up.nominal()));
}

/// lambda_min and its frequency, where a peak sets it.
struct At {
    lambda_s: f64,
    omega_rad_s: f64,
}

fn lambda_min_at(m: LambdaMin) -> At {
    match m {
        LambdaMin::Frequency {
            lambda_s,
            omega_rad_s,
        } => At {
            lambda_s,
            omega_rad_s,
        },
        other => panic!("lambda_min not set by a peak: {other:?}"),
    }
}

#[test]
fn lambda_min_is_converged_in_the_grid_to_1e_4() {
    // A five times denser and wider grid must give the same lambda_min to 1e-4.
    let up = Family::table2().uncertain_plant();
    let coarse = DesignSearch::new(&up).unwrap();
    let fine =
        DesignSearch::with_grid(&up, OmegaGrid::log_space(3e-3, 3e3, 5000).unwrap()).unwrap();
    for test in [RobustnessTest::Disk, RobustnessTest::Cdt] {
        let (a, b) = (
            coarse.lambda_min(test).lambda_s().unwrap(),
            fine.lambda_min(test).lambda_s().unwrap(),
        );
        assert!(close(a, b, 1e-4), "{test:?}: {a} vs {b}");
    }
}

#[test]
fn robust_over_the_whole_grid_above_both_lambda_min() {
    let up = Family::table2().uncertain_plant();
    let search = DesignSearch::new(&up).unwrap();
    let top = search
        .lambda_min(RobustnessTest::Disk)
        .lambda_s()
        .unwrap()
        .max(search.lambda_min(RobustnessTest::Cdt).lambda_s().unwrap());
    let cache = CurveCache::new(&up, OmegaGrid::log_space(1e-2, 1e3, 4000).unwrap()).unwrap();
    for factor in [1.001, 1.05, 1.5, 3.0, 10.0] {
        let curves = cache.curves(top * factor);
        for p in &curves.points {
            assert!(
                p.k_n < 1.0 && p.t0_l < 1.0,
                "lambda {}: {p:?}",
                top * factor
            );
        }
    }
}

#[test]
fn peaks_at_the_paper_design() {
    // Fig. 5: at lambda = 0.265 the disk test is just met and k_N < 1 at every frequency.
    let up = Family::table2().uncertain_plant();
    let peaks = DesignSearch::new(&up).unwrap().peaks(0.265);
    assert!(
        peaks.disk.value < 1.0 && peaks.disk.value > 0.98,
        "{:?}",
        peaks.disk
    );
    assert!(peaks.cdt.value < 0.8, "{:?}", peaks.cdt);
}

#[test]
fn cached_curves_equal_the_direct_analysis() {
    // Two code paths: the lambda = 1 frame with the critical point at -lambda, and the
    // direct value set at lambda (L(lambda) = L(1) / lambda).
    let up = Family::table2().uncertain_plant();
    let grid = OmegaGrid::list(vec![0.05, 1.0, 5.0, 7.8, 13.0, 30.0, 120.0, 900.0]).unwrap();
    let cache = CurveCache::new(&up, grid.clone()).unwrap();
    for lambda in [0.1, 0.196, 0.265, 1.7] {
        let c = ImcPd::design(&up.nominal(), lambda).unwrap();
        let curves = cache.curves(lambda);
        for (p, &w) in curves.points.iter().zip(&grid.omega_rad_s) {
            let fa = FrequencyAnalysis::new(&up, &c, w);
            let rel = |a: f64, b: f64| (a - b).abs() <= 1e-9 * (1.0 + a.abs().max(b.abs()));
            assert!(rel(p.l_mult, fa.l_mult), "l at {w}");
            assert!(rel(p.t0_abs, fa.t0_abs), "T0 at {w}");
            assert!(
                rel(p.rho_c, fa.cpr.rho_c),
                "rho_c at {w}: {} vs {}",
                p.rho_c,
                fa.cpr.rho_c
            );
            assert!(rel(p.k_n, fa.cpr.k_n), "kN at {w}");
            // L(lambda) = L(1) / lambda, point by point.
            let unit = ImcPd::design(&up.nominal(), 1.0).unwrap();
            let fa1 = FrequencyAnalysis::new(&up, &unit, w);
            assert!(
                (fa1.value_set.l0 / lambda - fa.value_set.l0).norm()
                    <= 1e-12 * fa.value_set.l0.norm()
            );
            for (e1, e) in fa1.value_set.edges.iter().zip(&fa.value_set.edges) {
                let d = (e1.shape.point_at(0.3) / lambda - e.shape.point_at(0.3)).norm();
                assert!(d <= 1e-12 * (1.0 + e.shape.point_at(0.3).norm()));
            }
        }
    }
}

#[test]
fn independent_loop_values_agree_with_the_model() {
    let f = Family::table2();
    let up = f.uncertain_plant();
    let c = ImcPd::design(&up.nominal(), 0.265).unwrap();
    for m in f.members() {
        for w in [0.1, 3.0, 40.0] {
            let a = robust_servo_core::model::loop_response(&m.params, &c, w);
            let b = common::loop_value(&m.params, &up.nominal(), 0.265, w);
            assert!((a - b).norm() <= 1e-12 * b.norm());
        }
    }
    // The nominal loop is e^{-theta0 s}/(lambda s) (IMC, reference notes).
    let w = 2.0;
    let l0 = robust_servo_core::model::loop_response(&up.nominal(), &c, w);
    let expect = num_complex::Complex64::from_polar(
        1.0 / (0.265 * w),
        -w * up.nominal().theta() - std::f64::consts::FRAC_PI_2,
    );
    assert!((l0 - expect).norm() < 1e-12);
}

#[test]
fn peaks_from_cached_curves_equal_the_peaks() {
    // The app takes the peaks from the curves it already has; both paths must agree exactly.
    let up = Family::table2().uncertain_plant();
    let search = DesignSearch::new(&up).unwrap();
    for lambda in [0.12, 0.196, 0.265, 0.8] {
        let curves = search.cache().curves(lambda);
        assert_eq!(
            search.peaks_of(&curves),
            search.peaks(lambda),
            "lambda {lambda}"
        );
    }
    // Curves on another grid are not mistaken for the search's own.
    let other = CurveCache::new(&up, OmegaGrid::log_space(1.0, 10.0, 50).unwrap()).unwrap();
    assert_eq!(search.peaks_of(&other.curves(0.265)), search.peaks(0.265));
}
