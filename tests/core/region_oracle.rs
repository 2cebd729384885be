//! The region of robust controllers in a plane, against oracles written differently: the gain
//! ray of the controller at each boundary point, the IMC-PD's lambda_min from the design
//! search, the verdicts of the one-controller analysis at sampled points, closed-loop poles of
//! sampled members by Newton on 1 + C p (tests/common), and the D-partition along lines of the
//! PD plane against the gain rays.

use crate::common::{closed_loop_unstable, rightmost_root};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha12Rng as TestRng;
use robust_servo_core::analysis::design::RobustnessTest;
use robust_servo_core::analysis::region::Line;
use robust_servo_core::analysis::{
    AnalysisError, DesignSearch, GainInterval, Plane, Region, RegionError, RegionSet,
    analyse_controller, gain_ray, region,
};
use robust_servo_core::cancel::CancelToken;
use robust_servo_core::model::{
    Controller, ControllerKind, Family, Interval, ParamBox, PlantParams, UncertainPlant,
};

fn table2() -> UncertainPlant {
    Family::table2().uncertain_plant()
}

fn rng(seed: u64) -> TestRng {
    TestRng::seed_from_u64(seed)
}

/// A random family: a box around a random nominal (spreads up to about 40 %), time scaled.
fn random_family(rng: &mut TestRng, scale_s: f64) -> UncertainPlant {
    let k0 = 0.5 + 4.0 * rng.random::<f64>();
    let tau0 = scale_s * (0.2 + 2.0 * rng.random::<f64>());
    let theta0 = scale_s * (0.02 + 0.5 * rng.random::<f64>());
    let mut s = |x: f64| {
        let v: f64 = rng.random();
        Interval::new(x * (1.0 - 0.4 * v), x * (1.0 + 0.4 * v)).unwrap()
    };
    UncertainPlant::new(
        PlantParams::new(k0, tau0, theta0).unwrap(),
        ParamBox::new(s(k0), s(tau0), s(theta0)).unwrap(),
    )
}

/// The box's vertices and centre.
fn corners(b: &ParamBox) -> Vec<PlantParams> {
    let mut out = b.vertices().to_vec();
    out.push(
        PlantParams::new(
            0.5 * (b.k().lo() + b.k().hi()),
            0.5 * (b.tau().lo() + b.tau().hi()),
            0.5 * (b.theta().lo() + b.theta().hi()),
        )
        .unwrap(),
    );
    out
}

fn rel(a: f64, b: f64) -> f64 {
    if a == b { 0.0 } else { (a / b - 1.0).abs() }
}

/// Whether some interval has an end within `tol` relative of `g`.
fn has_end_near(intervals: &[GainInterval], g: f64, tol: f64) -> bool {
    intervals
        .iter()
        .any(|i| (i.lo > 0.0 && rel(i.lo, g) < tol) || i.hi.is_some_and(|h| rel(h, g) < tol))
}

fn inside(intervals: &[GainInterval], g: f64) -> bool {
    intervals.iter().any(|i| i.contains(g))
}

/// Gains strictly inside each interval, away from its ends.
fn inner_gains(intervals: &[GainInterval]) -> Vec<f64> {
    let mut out = Vec::new();
    for i in intervals {
        let hi = i.hi.unwrap_or(i.lo.max(1e-300) * 100.0 + 1.0);
        for f in [0.1, 0.5, 0.9] {
            let g = if i.lo > 0.0 {
                i.lo * (hi / i.lo).powf(f)
            } else {
                hi * f
            };
            out.push(g);
        }
    }
    out
}

fn pd_region(up: &UncertainPlant, rays: usize) -> Region {
    region(up, &Plane::pd(0.0), rays, &CancelToken::new()).unwrap()
}

#[test]
fn each_boundary_point_is_where_its_controllers_gain_ray_ends() {
    let up = table2();
    for plane in [Plane::pd(0.0), Plane::pd(0.01), Plane::pi()] {
        let r = region(&up, &plane, 48, &CancelToken::new()).unwrap();
        let mut ends = 0;
        for ray in &r.rays {
            for i in &ray.box_intervals {
                // The ray through a controller inside the interval: its robust gain margin,
                // times that controller's gain, is the interval's upper end.
                let g_in = match i.hi {
                    Some(h) if i.lo > 0.0 => (i.lo * h).sqrt(),
                    Some(h) => 0.5 * h,
                    None => 2.0 * i.lo + 1.0,
                };
                let c = plane.controller_at(ray.point(g_in)).unwrap();
                let m = gain_ray(&up, &c).unwrap().margin();
                assert!(m.robust, "{plane:?} {:?} at {g_in}", ray.direction);
                match (i.hi, m.value) {
                    (Some(h), Some(v)) => {
                        assert!(rel(h, g_in * v) < 1e-6, "{h} vs {}", g_in * v);
                        ends += 1;
                    }
                    (None, None) => {}
                    (h, v) => panic!("{plane:?}: interval end {h:?}, margin {v:?}"),
                }
            }
        }
        assert!(ends > 0, "{plane:?}: no finite boundary");
    }
}

#[test]
fn the_imc_line_leaves_the_regions_at_both_lambda_min() {
    let up = table2();
    let search = DesignSearch::new(&up).unwrap();
    let cdt = search.lambda_min(RobustnessTest::Cdt).lambda_s().unwrap();
    let disk = search.lambda_min(RobustnessTest::Disk).lambda_s().unwrap();
    let r = pd_region(&up, 16);
    let line = r
        .imc_line
        .expect("the PD plane with Tf = 0 has the IMC line");
    let k0 = up.nominal().k();
    let p = line.lambda_min_cdt.unwrap();
    assert!(
        rel(p[0], 1.0 / (cdt * k0)) < 1e-6,
        "{p:?} vs Kc {}",
        1.0 / (cdt * k0)
    );
    assert!(rel(p[1], up.nominal().tau() / (cdt * k0)) < 1e-6);
    assert!(rel(line.lambda_min_cdt_s.unwrap(), cdt) < 1e-6);
    let p = line.lambda_min_disk.unwrap();
    assert!(
        rel(p[0], 1.0 / (disk * k0)) < 1e-6,
        "{p:?} vs Kc {}",
        1.0 / (disk * k0)
    );
    assert!(rel(line.lambda_min_disk_s.unwrap(), disk) < 1e-6);
    assert!(!line.ticks.is_empty());
    for (lambda, p) in &line.ticks {
        assert!(rel(p[0], 1.0 / (lambda * k0)) < 1e-12);
        assert!(rel(p[1] / p[0], up.nominal().tau()) < 1e-12);
    }
    // No IMC line where the plane does not hold the IMC-PD.
    let pi = region(&up, &Plane::pi(), 8, &CancelToken::new()).unwrap();
    assert!(pi.imc_line.is_none());
}

#[test]
fn disk_inside_box_inside_nominal_and_the_verdicts_agree() {
    let up = table2();
    for plane in [Plane::pd(0.0), Plane::pi()] {
        let r = region(&up, &plane, 24, &CancelToken::new()).unwrap();
        let mut checked = 0;
        for ray in &r.rays {
            for g in inner_gains(&ray.nominal_intervals)
                .into_iter()
                .chain(inner_gains(&ray.box_intervals))
                .chain(inner_gains(&ray.disk_intervals))
            {
                let (n, b, d) = (
                    inside(&ray.nominal_intervals, g),
                    inside(&ray.box_intervals, g),
                    inside(&ray.disk_intervals, g),
                );
                assert!(!d || b, "disk outside the box's region at {g}");
                assert!(!b || n, "box outside the nominal's region at {g}");
                // The one-controller analysis, its own peaks and verdicts.
                let c = plane.controller_at(ray.point(g)).unwrap();
                let a = analyse_controller(&up, &c).unwrap();
                assert_eq!(
                    a.verdicts.nominal_stable, n,
                    "{plane:?} {:?} {g}",
                    ray.direction
                );
                assert_eq!(
                    a.verdicts.cdt.is_robust(),
                    b,
                    "{plane:?} {:?} {g}",
                    ray.direction
                );
                assert_eq!(
                    a.verdicts.disk.is_robust(),
                    d,
                    "{plane:?} {:?} {g}",
                    ray.direction
                );
                checked += 1;
            }
        }
        assert!(checked > 20);
    }
}

#[test]
fn a_pi_rays_disk_region_keeps_away_from_the_origin() {
    // On a PI ray the nominal's phase margin tends to 0 with the gain, so |T0| l(0) exceeds 1
    // at small gains (l(w) >= l(0) = max |K/K0 - 1|: the members K+-, tau0, theta0). Oracle:
    // the nominal's |T0| on a dense grid, from the test's own loop.
    let up = table2();
    let n = up.nominal();
    let b = &up.param_box();
    let l_zero = (b.k().hi() / n.k() - 1.0).max(1.0 - b.k().lo() / n.k());
    let plane = Plane::pi();
    let r = region(&up, &plane, 128, &CancelToken::new()).unwrap();
    let mut checked = 0;
    // The Kp axis (Ki = 0) is the P controller's, without the integral's phase lag.
    for ray in r.rays.iter().filter(|r| r.direction[1] > 0.0) {
        let (Some(first_box), Some(first_disk)) =
            (ray.box_intervals.first(), ray.disk_intervals.first())
        else {
            continue;
        };
        assert!(first_box.lo == 0.0, "{:?}", ray.box_intervals);
        assert!(
            first_disk.lo > 0.0,
            "{:?}: {:?}",
            ray.direction,
            ray.disk_intervals
        );
        let g = first_disk.lo / 3.0;
        let c = plane.controller_at(ray.point(g)).unwrap();
        let t0_peak = (0..40_000)
            .map(|i| 10f64.powf(-8.0 + 10.0 * i as f64 / 40_000.0))
            .map(|w| {
                let l = crate::common::member_loop(&c, &n, w);
                (l / (1.0 + l)).norm()
            })
            .fold(0.0, f64::max);
        assert!(
            t0_peak * l_zero > 1.0,
            "{:?} at {g}: {t0_peak}",
            ray.direction
        );
        let a = analyse_controller(&up, &c).unwrap();
        assert!(
            a.verdicts.cdt.is_robust() && !a.verdicts.disk.is_robust(),
            "{g}"
        );
        checked += 1;
    }
    assert!(checked >= 4, "{checked}");
}

#[test]
fn sampled_members_are_stable_inside_and_the_boundary_member_unstable_beyond() {
    let up = table2();
    let r = pd_region(&up, 12);
    for ray in &r.rays {
        for i in &ray.box_intervals {
            let Some(h) = i.hi else { continue };
            let c_in = Plane::pd(0.0).controller_at(ray.point(h * 0.995)).unwrap();
            for q in corners(&up.param_box()) {
                assert!(!closed_loop_unstable(&c_in, &q), "{q:?} under {c_in:?}");
            }
            let q = i.hi_at.unwrap().plant;
            let c_out = Plane::pd(0.0).controller_at(ray.point(h * 1.005)).unwrap();
            assert!(rightmost_root(&c_out, &q).re > 0.0, "{q:?} under {c_out:?}");
        }
    }
}

#[test]
fn the_d_partition_along_lines_of_the_pd_plane_matches_the_gain_rays() {
    let up = table2();
    // Lines through a robust IMC-PD and through an unstable PD, several directions.
    let n = up.nominal();
    let bases = [
        Controller::pd(1.0 / (0.4 * n.k()), n.tau() / (0.4 * n.k()), 0.0).unwrap(),
        Controller::pd(1.0 / (0.1 * n.k()), 0.1 / n.k(), 0.0).unwrap(),
        Controller::pd(2.0, 0.3, 0.02).unwrap(),
    ];
    let mut ends = 0;
    for base in &bases {
        for k in 0..8 {
            let phi = 0.3 + std::f64::consts::TAU * k as f64 / 8.0;
            let d = [phi.cos(), n.tau() * phi.sin()];
            let line = Line::pd_through(&up, base, d).unwrap();
            let (robust, nominal) = line.intervals().unwrap();
            // The controller at t; None past an axis, where a gain would be negative (the
            // line's algebra runs on, but no controller lies there).
            let at = |t: f64| {
                Controller::pd(base.kp() + t * d[0], base.kd() + t * d[1], base.tf_s()).ok()
            };
            for (set, intervals) in [("box", &robust), ("nominal", &nominal)] {
                for (t, at_w) in intervals
                    .iter()
                    .flat_map(|i| {
                        [
                            Some(i.lo).filter(|l| *l > 0.0).map(|l| (l, i.lo_at)),
                            i.hi.map(|h| (h, i.hi_at)),
                        ]
                    })
                    .flatten()
                {
                    if at_w.is_some_and(|b| b.omega_rad_s == 0.0) {
                        // A root through s = 0: where Kp(t) = 0.
                        assert!((base.kp() + t * d[0]).abs() < 1e-12 * base.kp().abs());
                        continue;
                    }
                    let Some(c) = at(t) else { continue };
                    let ray = gain_ray(&up, &c).unwrap();
                    let found = match set {
                        "box" => &ray.robust_intervals,
                        _ => &ray.nominal_intervals,
                    };
                    assert!(
                        has_end_near(found, 1.0, 1e-6),
                        "{set} end t = {t} on {base:?} + t {d:?}: the ray's {found:?}"
                    );
                    ends += 1;
                }
                // Inner points agree too.
                for t in inner_gains(intervals) {
                    let Some(c) = at(t) else { continue };
                    let ray = gain_ray(&up, &c).unwrap();
                    let ok = match set {
                        "box" => ray.margin().robust,
                        _ => ray.nominal_stable_at(1.0),
                    };
                    assert!(
                        ok,
                        "{set} at t = {t} on {base:?} + t {d:?}: {intervals:?}; the ray's {:?} {:?}",
                        ray.nominal_intervals, ray.robust_intervals
                    );
                }
            }
        }
    }
    assert!(ends > 10, "{ends}");
}

#[test]
fn the_pid_plane_agrees_with_the_one_controller_analysis() {
    let up = table2();
    let n = up.nominal();
    // A negative Ki is no controller: refused with its reason.
    assert!(matches!(
        region(&up, &Plane::pid(-0.2, 0.0), 16, &CancelToken::new()),
        Err(AnalysisError::Region(RegionError::NegativeKi(_)))
    ));
    for ki in [0.5 / (n.k() * n.tau() * n.tau()), 0.2] {
        let plane = Plane::pid(ki, 0.0);
        let r = region(&up, &plane, 16, &CancelToken::new()).unwrap();
        assert!(r.imc_line.is_none());
        let mut robust_points = 0;
        for ray in &r.rays {
            for g in inner_gains(&ray.nominal_intervals)
                .into_iter()
                .chain(inner_gains(&ray.box_intervals))
            {
                let c = plane.controller_at(ray.point(g)).unwrap();
                let a = analyse_controller(&up, &c).unwrap();
                assert_eq!(
                    a.verdicts.nominal_stable,
                    inside(&ray.nominal_intervals, g),
                    "Ki {ki} {:?} {g}",
                    ray.direction
                );
                assert_eq!(
                    a.verdicts.cdt.is_robust(),
                    inside(&ray.box_intervals, g),
                    "Ki {ki} {:?} {g}",
                    ray.direction
                );
                robust_points += usize::from(inside(&ray.box_intervals, g));
            }
            for i in &ray.box_intervals {
                for g in [Some(i.lo).filter(|l| *l > 0.0), i.hi]
                    .into_iter()
                    .flatten()
                {
                    // The boundary point's controller sits on its 3-D gain ray's boundary.
                    let c = plane.controller_at(ray.point(g)).unwrap();
                    let found = gain_ray(&up, &c).unwrap();
                    assert!(
                        has_end_near(&found.robust_intervals, 1.0, 1e-6),
                        "Ki {ki} {:?} at {g}: {:?}",
                        ray.direction,
                        found.robust_intervals
                    );
                }
            }
        }
        if ki > 0.0 {
            assert!(robust_points > 0, "no robust PID at Ki = {ki}");
        } else {
            assert_eq!(robust_points, 0);
        }
    }
}

#[test]
fn random_families_at_tiny_and_huge_time_scales() {
    let mut rng = rng(0x2e61_0021);
    for scale_s in [1e-6, 1.0, 1e5] {
        for _ in 0..3 {
            let up = random_family(&mut rng, scale_s);
            let r = pd_region(&up, 12);
            let search = DesignSearch::new(&up).unwrap();
            if let (Some(line), Some(cdt)) = (
                &r.imc_line,
                search.lambda_min(RobustnessTest::Cdt).lambda_s(),
            ) {
                let p = line.lambda_min_cdt.unwrap();
                assert!(rel(p[0], 1.0 / (cdt * up.nominal().k())) < 1e-6, "{up:?}");
            }
            for ray in &r.rays {
                for g in inner_gains(&ray.box_intervals) {
                    let c = Plane::pd(0.0).controller_at(ray.point(g)).unwrap();
                    let a = analyse_controller(&up, &c).unwrap();
                    assert!(a.verdicts.cdt.is_robust(), "{up:?} {:?} {g}", ray.direction);
                    assert!(inside(&ray.nominal_intervals, g));
                }
                for g in inner_gains(&ray.disk_intervals) {
                    assert!(inside(&ray.box_intervals, g));
                }
            }
        }
    }
}

#[test]
fn the_time_scale_maps_the_region_exactly() {
    let up = table2();
    let base = pd_region(&up, 16);
    for s in [1e-5, 1e4] {
        let (n, b) = (up.nominal(), up.param_box());
        let times = |iv: Interval| Interval::new(iv.lo() * s, iv.hi() * s).unwrap();
        let over = |iv: Interval| Interval::new(iv.lo() / s, iv.hi() / s).unwrap();
        let scaled = UncertainPlant::new(
            PlantParams::new(n.k() / s, n.tau() * s, n.theta() * s).unwrap(),
            ParamBox::new(over(b.k()), times(b.tau()), times(b.theta())).unwrap(),
        );
        // p'(s') = p(s s') under K -> K/s, tau, theta -> s tau, s theta, so C'(s') = C(s s'):
        // (Kp, Kd) -> (Kp, s Kd).
        let other = pd_region(&scaled, 16);
        for set in RegionSet::ALL {
            let a = base.boundary_polylines();
            let b = other.boundary_polylines();
            let pick = |v: &[robust_servo_core::analysis::BoundaryPolyline]| {
                v.iter()
                    .filter(|p| p.set == set)
                    .flat_map(|p| p.points.clone())
                    .collect::<Vec<_>>()
            };
            let (pa, pb) = (pick(&a), pick(&b));
            assert_eq!(pa.len(), pb.len(), "{set:?} at {s}");
            for (x, y) in pa.iter().zip(&pb) {
                assert!(rel(y[0], x[0]) < 1e-6, "{set:?} {x:?} {y:?} at {s}");
                assert!(rel(y[1], x[1] * s) < 1e-6, "{set:?} {x:?} {y:?} at {s}");
            }
        }
    }
}

#[test]
fn bad_planes_are_refused_and_a_cancel_stops_it() {
    let up = table2();
    let c = CancelToken::new();
    for (plane, rays) in [
        (Plane::pd(0.0), 2),
        (Plane::pd(-1.0), 16),
        (Plane::pid(f64::NAN, 0.0), 16),
        (
            Plane {
                kind: ControllerKind::Pi,
                ki: 0.0,
                tf_s: 0.1,
            },
            16,
        ),
    ] {
        assert!(region(&up, &plane, rays, &c).is_err(), "{plane:?} {rays}");
    }
    c.cancel();
    let e = region(&up, &Plane::pd(0.0), 64, &c).unwrap_err();
    assert!(e.to_string().contains("cancelled"), "{e}");
}

#[test]
fn the_polylines_join_the_rays_ends() {
    let up = table2();
    let r = pd_region(&up, 32);
    let lines = r.boundary_polylines();
    let boxes: usize = lines
        .iter()
        .filter(|l| l.set == RegionSet::Box)
        .map(|l| l.points.len())
        .sum();
    let ends: usize = r.rays.iter().map(|r| r.boundary.len()).sum();
    assert!(ends > 0);
    // Every end is on a polyline (a closed one repeats its first point).
    assert!(boxes >= ends, "{boxes} points for {ends} ends");
    for ray in &r.rays {
        for p in &ray.boundary {
            assert!(
                lines
                    .iter()
                    .any(|l| l.set == RegionSet::Box && l.points.contains(p)),
                "{p:?}"
            );
        }
    }
}
