//! The region is exact for the box on every plane: along each ray, the one analysis of the
//! controller at a point (`analyse(Design::free(C))`, its CDT verdict: zero exclusion over the
//! exact value sets through the gain ray of C) says robust at points inside each of the ray's
//! box intervals and not robust just past each finite end. Over random families of every
//! scale (time constants 1e-4 to 1e4 s, gains 1e-2 to 1e2), thin boxes (one or two parameters
//! fixed), point boxes and delay-free ones, on the PD, PI and PID planes, rays on the axes
//! among them (the first axis on every plane; the second where it holds controllers: the PI
//! plane's Ki axis, the PID plane's Kd axis). Every point checked is a controller (gains >= 0:
//! the rays span the first quadrant).

use crate::common::seeded_runner;
use proptest::prelude::*;
use robust_servo_core::analysis::{
    AnalysisError, Design, DesignSearch, GainInterval, Plane, RegionError, RegionRay, analyse,
    region,
};
use robust_servo_core::cancel::CancelToken;
use robust_servo_core::model::{ControllerKind, Interval, ParamBox, PlantParams, UncertainPlant};

/// How far inside an interval's end (relative) a point is checked robust, and how far past it
/// not robust: both engines refine their ends far below this (golden sections over w to a
/// bracket of 1e-8 of a grid step), so a point this close is on the right side of the true end.
const INSIDE_REL: f64 = 1e-4;
const PAST_REL: f64 = 1e-4;

/// Whether the one analysis says the controller at `point` of `plane` is robust (CDT), None
/// where the analysis refuses it (too far from the family's scales). Every point of a ray at
/// g > 0 is a controller (its gains >= 0).
fn robust_at(search: &DesignSearch, plane: &Plane, point: [f64; 2]) -> Option<bool> {
    let c = plane
        .controller_at(point)
        .unwrap_or_else(|e| panic!("{point:?} of {plane:?} is no controller: {e}"));
    let design = Design::free(search, c).ok()?;
    match analyse(search, &design) {
        Ok(a) => Some(a.verdicts.cdt.is_robust()),
        Err(_) => None,
    }
}

/// Every check of one ray: (gain, expected robust).
fn checks(ray: &RegionRay) -> Vec<(f64, bool)> {
    let mut out = Vec::new();
    let ivs: &[GainInterval] = &ray.box_intervals;
    for (i, iv) in ivs.iter().enumerate() {
        if iv.hi.is_some_and(|h| h - iv.lo < 4.0 * INSIDE_REL * h) {
            // A sliver (a point box's gain ray can leave one of rounding width beside a
            // crossing): no point lies far enough inside it to check.
            continue;
        }
        match iv.hi {
            Some(hi) => {
                if iv.lo > 0.0 {
                    out.push(((iv.lo * hi).sqrt(), true));
                    out.push((iv.lo * (1.0 + INSIDE_REL), true));
                } else {
                    out.push((hi * 0.5, true));
                }
                out.push((hi * (1.0 - INSIDE_REL), true));
                // Just past the end, before the next interval.
                let next = ivs.get(i + 1).map_or(f64::INFINITY, |n| n.lo);
                if next > hi * (1.0 + PAST_REL) {
                    out.push((hi * (1.0 + PAST_REL), false));
                }
            }
            None if iv.lo > 0.0 => {
                out.push((iv.lo * (1.0 + INSIDE_REL), true));
                out.push((iv.lo * 10.0, true));
                out.push((iv.lo * 1e3, true));
            }
            None => {
                // The whole ray: gains spread over its scale (a gain near 0 is no controller).
                for g in [1e-3, 1.0, 1e3] {
                    out.push((g, true));
                }
            }
        }
        if iv.lo > 0.0 {
            let prev = if i == 0 {
                0.0
            } else {
                ivs[i - 1].hi.unwrap_or(0.0)
            };
            if prev < iv.lo * (1.0 - PAST_REL) {
                out.push((iv.lo * (1.0 - PAST_REL), false));
            }
        }
    }
    if ivs.is_empty() {
        // No robust gain: none at a few gains spread over the ray's scale either.
        for g in [1e-3, 1.0, 1e3] {
            out.push((g, false));
        }
    }
    out
}

#[derive(Debug, Clone, Copy)]
enum BoxShape {
    Full,
    /// K and theta fixed (only tau uncertain), as the fuzz family region_pid_contra.
    TauOnly,
    /// One parameter fixed.
    KFixed,
    Point,
    DelayFree,
}

fn family(scale_s: f64, k0: f64, spread: f64, shape: BoxShape, f: [f64; 3]) -> UncertainPlant {
    let tau0 = scale_s * (0.2 + 2.0 * f[0]);
    let theta0 = match shape {
        BoxShape::DelayFree => 0.0,
        _ => scale_s * (0.02 + 0.5 * f[1]),
    };
    let around = |x: f64, s: f64| Interval::new(x * (1.0 - s), x * (1.0 + s)).unwrap();
    let point = |x: f64| Interval::new(x, x).unwrap();
    let (k, tau, theta) = match shape {
        BoxShape::Full => (
            around(k0, spread),
            around(tau0, spread * f[2]),
            around(theta0, spread),
        ),
        BoxShape::TauOnly => (point(k0), around(tau0, spread), point(theta0)),
        BoxShape::KFixed => (point(k0), around(tau0, spread), around(theta0, spread)),
        BoxShape::Point => (point(k0), point(tau0), point(theta0)),
        BoxShape::DelayFree => (around(k0, spread), around(tau0, spread), point(0.0)),
    };
    UncertainPlant::new(
        PlantParams::new(k0, tau0, theta0).unwrap(),
        ParamBox::new(k, tau, theta).unwrap(),
    )
}

fn shape_of(i: u8) -> BoxShape {
    match i % 5 {
        0 => BoxShape::Full,
        1 => BoxShape::TauOnly,
        2 => BoxShape::KFixed,
        3 => BoxShape::Point,
        _ => BoxShape::DelayFree,
    }
}

/// The plane: PD (Tf 0 or a tenth of tau0), PI, or PID at a Ki of the family's scale.
fn plane_of(i: u8, plant: &UncertainPlant, ki_factor: f64) -> Plane {
    let n = &plant.nominal();
    match i % 4 {
        0 => Plane::pd(0.0),
        1 => Plane::pd(0.1 * n.tau()),
        2 => Plane::pi(),
        _ => Plane::pid(
            ki_factor / (n.k() * (n.tau() + n.theta()).powi(2)),
            if ki_factor > 0.3 { 0.05 * n.tau() } else { 0.0 },
        ),
    }
}

#[test]
fn every_rays_box_intervals_agree_with_the_analysis_at_their_points() {
    let mut runner = seeded_runner(20, 0x5e9_0030);
    let strategy = (
        -4.0f64..4.0,
        -2.0f64..2.0,
        0.01f64..0.4,
        0u8..5,
        0u8..4,
        4usize..=11,
        [0.0f64..1.0, 0.0f64..1.0, 0.0f64..1.0],
        0.01f64..1.0,
    );
    let checked = std::cell::Cell::new(0usize);
    let on_axes = std::cell::Cell::new(0usize);
    runner
        .run(
            &strategy,
            |(scale, k, spread, shape, plane, rays, f, ki)| {
                let plant = family(10f64.powf(scale), 10f64.powf(k), spread, shape_of(shape), f);
                let plane = plane_of(plane, &plant, ki);
                let search = DesignSearch::new(&plant).expect("a valid family");
                let r = match region(&plant, &plane, rays, &CancelToken::new()) {
                    Ok(r) => r,
                    // A clear refusal of the work's size is an answer; no other error is.
                    Err(AnalysisError::Region(RegionError::TooManyPoints { .. })) => {
                        return Ok(());
                    }
                    Err(e) => panic!("{plane:?} with {rays} rays over {plant:?}: {e}"),
                };
                for ray in &r.rays {
                    if ray.direction.contains(&0.0) {
                        on_axes.set(on_axes.get() + 1);
                    }
                    for (g, want) in checks(ray) {
                        let point = ray.point(g);
                        if let Some(got) = robust_at(&search, &plane, point) {
                            checked.set(checked.get() + 1);
                            prop_assert_eq!(
                                got,
                                want,
                                "{:?}, ray {:?} with box intervals {:?}: at g = {} the analysis \
                                 says robust = {}; {:?}",
                                plane,
                                ray.direction,
                                ray.box_intervals
                                    .iter()
                                    .map(|i| (i.lo, i.hi))
                                    .collect::<Vec<_>>(),
                                g,
                                got,
                                plant
                            );
                        }
                    }
                }
                Ok(())
            },
        )
        .unwrap();
    // The checks ran: points on many rays, rays on the axes among them.
    let (checked, on_axes) = (checked.get(), on_axes.get());
    assert!(checked > 200, "{checked} points checked");
    assert!(on_axes > 5, "{on_axes} rays on an axis");
}

/// On the paper's family the PID plane's rays on the axes (Kd = 0 and Kp = 0) have the truth
/// of the analysis too, and the rays of every count finish.
#[test]
fn the_paper_pid_planes_axis_rays_are_exact() {
    let plant = robust_servo_core::model::Family::table2().uncertain_plant();
    let search = DesignSearch::new(&plant).expect("Table 2");
    let plane = Plane::pid(2.0, 0.0);
    for rays in [5, 6, 7, 9, 11] {
        let r = region(&plant, &plane, rays, &CancelToken::new()).expect("the paper's plane");
        let axis: Vec<&RegionRay> = r
            .rays
            .iter()
            .filter(|ray| ray.direction.contains(&0.0))
            .collect();
        assert!(!axis.is_empty(), "{rays} rays put one on an axis");
        for ray in axis {
            for (g, want) in checks(ray) {
                assert_eq!(
                    robust_at(&search, &plane, ray.point(g)),
                    Some(want),
                    "{rays} rays, ray {:?} at g = {g}: {:?}",
                    ray.direction,
                    ray.box_intervals
                );
            }
        }
    }
    assert_eq!(plane.controller_kind(), ControllerKind::Pid);
}

/// An ordinary 1 s-scale family (K = 1, tau 0.477 .. 1.523 s, theta = 0.804 s) whose PID plane
/// at Ki = 0.307 with a filter Tf = 0.023 s was refused by the work budget at 12 rays: its
/// planes with filters from 1e-3 to 1 times tau0 and without, at 12 and 64 rays, are computed,
/// and every ray's box intervals have the analysis's truth inside and just past each end.
#[test]
fn an_ordinary_familys_pid_planes_are_computed_and_exact() {
    let theta = 0.8040398799402115;
    let plant = UncertainPlant::new(
        PlantParams::new(1.0, 1.0, theta).unwrap(),
        ParamBox::new(
            Interval::new(1.0, 1.0).unwrap(),
            Interval::new(0.4767650951376865, 1.5232349048623135).unwrap(),
            Interval::new(theta, theta).unwrap(),
        )
        .unwrap(),
    );
    let search = DesignSearch::new(&plant).expect("a valid family");
    let tau0 = plant.nominal().tau();
    let ki = 0.3072612071327111;
    let mut robust_rays = 0;
    for tf in [0.0, 1e-3 * tau0, 0.023094707893250323, 0.1 * tau0, tau0] {
        let plane = Plane::pid(ki, tf);
        for rays in [12, 64] {
            let r = region(&plant, &plane, rays, &CancelToken::new())
                .unwrap_or_else(|e| panic!("{plane:?} with {rays} rays: {e}"));
            assert_eq!(r.rays.len(), rays);
            for ray in &r.rays {
                robust_rays += usize::from(!ray.box_intervals.is_empty());
                for (g, want) in checks(ray) {
                    assert_eq!(
                        robust_at(&search, &plane, ray.point(g)),
                        Some(want),
                        "{plane:?}, {rays} rays, ray {:?} at g = {g}: box intervals {:?}",
                        ray.direction,
                        ray.box_intervals
                            .iter()
                            .map(|i| (i.lo, i.hi))
                            .collect::<Vec<_>>()
                    );
                }
            }
        }
    }
    // The planes hold robust controllers: the checks ran on intervals, not only on empty rays.
    assert!(robust_rays > 100, "{robust_rays} rays with robust gains");
}
