//! The fuzz target: random families (ordinary boxes, thin ones with one parameter uncertain, a
//! theta-only spread, point boxes of one member, delay-free ones, time scales 1e-4 to 1e4 s)
//! under random PD, PI, PID controllers and IMC-PDs, each analysed by the one analysis and its
//! answers held against each other and against the closed-loop poles of the box's vertices:
//!
//! * the nominal loop's verdict is the sign of the nominal's rightmost pole;
//! * a robust CDT verdict is g = 1 inside a robust gain interval and a gain margin > 1; the disk
//!   test (sufficient) never says robust where the CDT does not;
//! * where the CDT says robust its peak is < 1 and every vertex is stable; where it does not
//!   (the nominal stable) its peak is >= 1 and `worst` returns a member whose rightmost pole is
//!   on or right of the imaginary axis, checked again from its parameters here; where the
//!   nominal is unstable, `worst` returns an unstable member too;
//! * the robust gain intervals are ascending, disjoint and of positive width;
//! * every finite margin comes with its w and plant, or with a reason;
//! * an IMC-PD's lambda_min is a lambda the design accepts, and lambda above it is robust;
//! * on every tenth case, the plane through the controller: a point inside each ray's box
//!   interval is robust by the analysis at that point.
//!
//! A refusal (a family, controller or plane whose loop the analysis cannot decide within its
//! budget) is an answer too, named by its error and printed (`refused: ...` on stderr); at most
//! [`MAX_REFUSED`] of the cases may end in one.
//!
//! Cases and seed come from `ROBUST_SERVO_FUZZ_CASES` (default 1000, CI's run) and
//! `ROBUST_SERVO_FUZZ_SEED` (default [`SEED`]); README's "Tests" section gives the longer run.

use crate::common::seeded_runner_shrinking;
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;
use robust_servo_core::analysis::poles::rightmost_pole;
use robust_servo_core::analysis::region::{Plane, region};
use robust_servo_core::analysis::{Analysis, Design, DesignSearch, analyse};
use robust_servo_core::cancel::CancelToken;
use robust_servo_core::model::{Controller, ControllerKind, Family, Member, PlantParams};

/// CI's seed.
const SEED: u64 = 0x5EED_F022;
/// The share of cases that may end in a typed refusal.
const MAX_REFUSED: f64 = 0.02;

fn env_or<T: std::str::FromStr>(name: &str, default: T) -> T {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// The shapes of box the fuzz draws.
#[derive(Debug, Clone, Copy)]
enum BoxShape {
    Ordinary,
    /// One parameter uncertain, 1e-6 .. 1e-2 relative.
    Thin(usize),
    ThetaOnly,
    Point,
    DelayFree,
}

fn box_shape() -> impl Strategy<Value = BoxShape> {
    prop_oneof![
        4 => Just(BoxShape::Ordinary),
        2 => (0usize..3).prop_map(BoxShape::Thin),
        1 => Just(BoxShape::ThetaOnly),
        1 => Just(BoxShape::Point),
        1 => Just(BoxShape::DelayFree),
    ]
}

/// A family: its nominal's time scale 10^-4 .. 10^4 s, K 10^-3 .. 10^3 over it, members drawn
/// in the shape's box (its corners among them, so that the box is what was drawn).
fn family() -> impl Strategy<Value = Family> {
    (
        box_shape(),
        -4.0f64..4.0,
        -3.0f64..3.0,
        -1.0f64..1.0,
        0.0f64..1.0,
        proptest::collection::vec((0.0f64..1.0, 0.0f64..1.0, 0.0f64..1.0), 0..6),
        (0.0f64..0.6, 0.0f64..0.9, 0.0f64..0.9),
        -6.0f64..-2.0,
    )
        .prop_map(
            |(shape, scale, k_exp, tau_exp, theta_share, inner, spread, thin_exp)| {
                let s = 10f64.powf(scale);
                let k0 = 10f64.powf(k_exp) / s;
                let tau0 = s * 10f64.powf(tau_exp);
                let theta0 = match shape {
                    BoxShape::DelayFree => 0.0,
                    _ => s * (0.05 + theta_share),
                };
                // Relative half-widths of K, tau, theta.
                let thin = 10f64.powf(thin_exp);
                let w = match shape {
                    BoxShape::Ordinary | BoxShape::DelayFree => [spread.0, spread.1, spread.2],
                    BoxShape::Thin(i) => {
                        let mut w = [0.0; 3];
                        w[i] = thin;
                        w
                    }
                    BoxShape::ThetaOnly => [0.0, 0.0, spread.2],
                    BoxShape::Point => [0.0; 3],
                };
                let at = |u: [f64; 3]| {
                    let p = |c: f64, w: f64, u: f64| c * (1.0 - w + 2.0 * w * u);
                    PlantParams::new(
                        p(k0, w[0], u[0]),
                        p(tau0, w[1], u[1]),
                        p(theta0, w[2], u[2]),
                    )
                    .unwrap()
                };
                let mut params = Vec::new();
                match shape {
                    BoxShape::Point => params.push(at([0.5; 3])),
                    _ => {
                        params.push(at([0.0; 3]));
                        params.push(at([1.0; 3]));
                        params.extend(inner.iter().map(|&(a, b, c)| at([a, b, c])));
                    }
                }
                let members = params
                    .into_iter()
                    .enumerate()
                    .map(|(i, params)| Member {
                        label: format!("m{i}"),
                        amplitude_rev: None,
                        params,
                    })
                    .collect();
                Family::new(members).expect("the fuzz draws valid members")
            },
        )
}

/// What is designed: a PD, PI or PID scaled to the family (its crossover near 1/(tau0 +
/// theta0), give or take a decade), or the IMC-PD at a lambda around the nominal's limit.
#[derive(Debug, Clone, Copy)]
enum Draw {
    Free {
        kind: ControllerKind,
        gain_exp: f64,
        td_exp: f64,
        ti_exp: f64,
        filter: Option<f64>,
    },
    Imc {
        lambda_exp: f64,
    },
}

fn draw() -> impl Strategy<Value = Draw> {
    prop_oneof![
        4 => (
            prop_oneof![
                Just(ControllerKind::Pd),
                Just(ControllerKind::Pi),
                Just(ControllerKind::Pid)
            ],
            -1.5f64..1.0,
            -1.0f64..1.0,
            -0.5f64..2.0,
            proptest::option::of(-2.0f64..-0.3),
        )
            .prop_map(|(kind, gain_exp, td_exp, ti_exp, filter)| Draw::Free {
                kind,
                gain_exp,
                td_exp,
                ti_exp,
                filter
            }),
        1 => (-1.0f64..1.5).prop_map(|lambda_exp| Draw::Imc { lambda_exp }),
    ]
}

fn design_of(search: &DesignSearch, draw: Draw) -> Design {
    let n = search.plant().nominal();
    let scale = n.tau() + n.theta();
    match draw {
        Draw::Free {
            kind,
            gain_exp,
            td_exp,
            ti_exp,
            filter,
        } => {
            let kp = 10f64.powf(gain_exp) / (n.k() * scale);
            let kd = match kind {
                ControllerKind::Pi => 0.0,
                _ => kp * n.tau() * 10f64.powf(td_exp),
            };
            let ki = match kind {
                ControllerKind::Pd => 0.0,
                _ => kp / (scale * 10f64.powf(ti_exp)),
            };
            let tf_s = match (kind, filter) {
                (ControllerKind::Pi, _) | (_, None) => 0.0,
                (_, Some(e)) => kd / kp * 10f64.powf(e),
            };
            let c =
                Controller::of_kind(kind, kp, ki, kd, tf_s).expect("the fuzz draws valid gains");
            Design::free(search, c).expect("a retarded loop (tau > 0)")
        }
        Draw::Imc { lambda_exp } => {
            let lambda_s =
                2.0 * n.theta().max(1e-3 * n.tau()) / std::f64::consts::PI * 10f64.powf(lambda_exp);
            Design::imc_pd(search, lambda_s).expect("lambda within the accepted range")
        }
    }
}

/// A pole's real part against the imaginary axis, to the precision Newton gives it: relative
/// to the pole's size and the loop's time scale.
fn re_tolerance(search: &DesignSearch, pole_im: f64) -> f64 {
    let n = search.plant().nominal();
    1e-7 * (pole_im.abs() + 1.0 / (n.tau() + n.theta()))
}

fn check(search: &DesignSearch, a: &Analysis) -> Result<(), TestCaseError> {
    let c = a.controller;
    let v = a.verdicts;
    let n = search.plant().nominal();
    // The nominal loop: its verdict is its rightmost pole's side.
    let p0 = rightmost_pole(&c, &n, &[]);
    if p0.verified && p0.pole.re.abs() > re_tolerance(search, p0.pole.im) {
        prop_assert_eq!(
            v.nominal_stable,
            p0.pole.re < 0.0,
            "nominal pole {:?}",
            p0.pole
        );
    }
    // Intervals ascending, disjoint, each of positive width.
    let iv = &a.robust_gain_intervals;
    for (lo, hi) in iv {
        prop_assert!(*lo >= 0.0, "interval ({lo}, {hi:?})");
        if let Some(hi) = hi {
            prop_assert!(hi > lo, "a zero-width interval ({lo}, {hi})");
        }
    }
    for pair in iv.windows(2) {
        prop_assert!(pair[0].1.is_some_and(|h| h <= pair[1].0), "{iv:?}");
    }
    let one_inside = iv
        .iter()
        .any(|(lo, hi)| *lo < 1.0 && hi.is_none_or(|h| h > 1.0));
    // One verdict, three readings of it.
    if v.nominal_stable {
        prop_assert_eq!(v.cdt.is_robust(), one_inside, "intervals {:?}", iv);
        prop_assert_eq!(v.cdt.is_robust(), a.robust_gain_margin.robust);
        if let Some(g) = a.robust_gain_margin.value {
            prop_assert_eq!(v.cdt.is_robust(), g > 1.0, "gain margin {}", g);
        }
    } else {
        prop_assert!(!v.cdt.is_robust() && !v.disk.is_robust());
    }
    prop_assert!(
        !v.disk.is_robust() || v.cdt.is_robust(),
        "disk robust, CDT not"
    );
    // The peaks say what the verdict says.
    if v.cdt.is_robust() {
        prop_assert!(
            a.peaks.cdt.value < 1.0,
            "robust, k_N peak {}",
            a.peaks.cdt.value
        );
    } else if v.nominal_stable {
        prop_assert!(
            a.peaks.cdt.value >= 1.0,
            "not robust, k_N peak {} at {}",
            a.peaks.cdt.value,
            a.peaks.cdt.omega_rad_s
        );
    }
    // The vertices: one unstable makes the box not robust.
    for q in search.plant().param_box().vertices() {
        let p = rightmost_pole(&c, &q, &[]);
        if p.verified && p.pole.re > re_tolerance(search, p.pole.im) {
            prop_assert!(
                !v.cdt.is_robust(),
                "vertex {q:?} has a pole at {:?}",
                p.pole
            );
        }
    }
    // The worst member: unstable wherever the box is not robust, checked from its parameters.
    let w = a
        .worst_member(search, None)
        .map_err(|e| TestCaseError::fail(format!("worst: {e}")))?;
    if !v.cdt.is_robust() {
        prop_assert!(w.destabilising, "not robust, worst {w:?}");
        let p = rightmost_pole(&c, &w.plant, &[w.omega_rad_s]);
        prop_assert!(
            p.pole.re >= -re_tolerance(search, p.pole.im),
            "worst member {:?}: its pole {:?}",
            w.plant,
            p.pole
        );
    } else {
        prop_assert!(!w.destabilising, "robust, worst {w:?}");
    }
    // Margins: a value with its place, or a reason.
    let m = a
        .margins(search)
        .map_err(|e| TestCaseError::fail(format!("margins: {e}")))?;
    for (name, fm) in [
        ("GM", &m.gain_margin),
        ("PM", &m.phase_margin_deg),
        ("DM", &m.delay_margin_s),
        ("Ms", &m.ms),
        ("Mt", &m.mt),
    ] {
        if fm.value.is_some() {
            prop_assert!(
                (fm.omega_rad_s.is_some() && fm.plant.is_some()) || fm.reason.is_some(),
                "{name} {fm:?}"
            );
        }
    }
    // An IMC-PD's lambda_min is a lambda the design takes, and the verdict its side.
    if let (Some(lambda_s), Some(mins)) = (a.design.lambda_s(), a.lambda_min)
        && let Some(l) = mins.cdt.lambda_s().filter(|l| *l > 0.0)
    {
        let above = l * (1.0 + 1e-6);
        prop_assert!(
            Design::imc_pd(search, above).is_ok(),
            "lambda_min {l} s is not an accepted lambda"
        );
        if v.nominal_stable && (lambda_s / l - 1.0).abs() > 1e-6 {
            prop_assert_eq!(v.cdt.is_robust(), lambda_s > l);
        }
    }
    Ok(())
}

/// The plane through the controller: a point inside each ray's box interval is robust.
/// A region refused within its budget is a typed refusal (counted), never a wrong answer.
fn check_region(
    search: &DesignSearch,
    a: &Analysis,
    rays: usize,
    refused: &std::cell::Cell<u32>,
) -> Result<(), TestCaseError> {
    let c = a.controller;
    let plane = Plane::of(c.kind(), &c);
    let r = match region(search.plant(), &plane, rays, &CancelToken::new()) {
        Ok(r) => r,
        Err(e) => {
            refused.set(refused.get() + 1);
            eprintln!("refused: region {plane:?}, {rays} rays: {e}");
            return Ok(());
        }
    };
    for ray in &r.rays {
        for iv in &ray.box_intervals {
            let g = match iv.hi {
                Some(hi) => (iv.lo.max(hi * 1e-3) * hi).sqrt(),
                None => iv.lo.max(1e-3) * 2.0,
            };
            let Ok(inner) = plane.controller_at(ray.point(g)) else {
                continue;
            };
            let Ok(design) = Design::free(search, inner) else {
                continue;
            };
            let at = analyse(search, &design)
                .map_err(|e| TestCaseError::fail(format!("analyse at {g} on {ray:?}: {e}")))?;
            prop_assert!(
                at.verdicts.cdt.is_robust(),
                "g = {g} inside {iv:?} on the ray {:?}: not robust",
                ray.direction
            );
        }
    }
    Ok(())
}

#[test]
fn the_answers_hold_each_other_up() {
    let cases: u32 = env_or("ROBUST_SERVO_FUZZ_CASES", 1000);
    let seed: u64 = env_or("ROBUST_SERVO_FUZZ_SEED", SEED);
    let refused = std::cell::Cell::new(0u32);
    let mut runner = seeded_runner_shrinking(cases, seed, 64);
    let strategy = (family(), draw(), 0usize..10, 4usize..13);
    let result = runner.run(&strategy, |(f, d, nth, rays)| {
        let up = f.uncertain_plant();
        let search = match DesignSearch::new(&up) {
            Ok(s) => s,
            Err(e) => {
                refused.set(refused.get() + 1);
                eprintln!("refused: {e}");
                return Ok(());
            }
        };
        let design = design_of(&search, d);
        let a = match analyse(&search, &design) {
            Ok(a) => a,
            Err(e) => {
                refused.set(refused.get() + 1);
                eprintln!("refused: {e}");
                return Ok(());
            }
        };
        check(&search, &a)?;
        if nth == 0 && design.lambda_s().is_none() {
            check_region(&search, &a, rays, &refused)?;
        }
        Ok(())
    });
    if let Err(e) = result {
        panic!("seed {seed:#x}, {cases} cases: {e}");
    }
    let share = f64::from(refused.get()) / f64::from(cases.max(1));
    assert!(
        share <= MAX_REFUSED,
        "{} of {cases} cases refused",
        refused.get()
    );
}
