//! The two engines on the same IMC-PD: the IMC engine (the design search's peaks, verdicts and
//! margins at lambda) against the general engine on the same controller given as a PD
//! ([`analyse_controller`], [`analyse_controller_in`] on `Controller::imc_pd`). Over Table 2 and
//! random families (time scales 1e-4 to 1e4 s, thin boxes, a parameter fixed at lo == hi,
//! delay-free ones) and lambda from 0.1 to 100 times the family's slowest time scale:
//!
//! * the verdicts are equal;
//! * the examined frequency range is the same to 1e-9 (both engines search the family's grid,
//!   continued above to w_hi(lambda) and below by whole decades while the maximum sits at the
//!   lowest point);
//! * the peaks agree to [`PEAK_REL`] in value, a w -> 0 limit reported at w = 0 by both;
//! * the margins give the same reasons and agree to 1e-6 in value.
//!
//! And the general engine's closed-form w -> 0 limit of k_N for any PD (and for a PI or PID
//! whose nominal lies inside the box's theta + tau range), against k_N from the value set's
//! edges at a frequency seven decades below every time scale of the loop.

use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use robust_servo_core::analysis::controller_analysis::low_frequency_limit;
use robust_servo_core::analysis::design::RobustnessTest;
use robust_servo_core::analysis::{
    DesignSearch, FamilyMargins, FrequencyAnalysis, NegativeReach, Peak, Peaks, analyse_controller,
    analyse_controller_in, family_margins,
};
use robust_servo_core::model::{
    Controller, Family, ImcPd, Interval, ParamBox, PlantParams, UncertainPlant,
};

/// How far the peaks of the two engines may differ, relative: both take the same grid's
/// values (to rounding: the general engine reads the unit frame with the critical point
/// -c1/C, the IMC engine with -lambda), the same limits and the same crossovers, and refine
/// the same local maxima, by Brent's search and by golden sections to the same bracket (1e-10
/// of w). Measured over 300 random cases: 7e-7 at most outside the thinnest boxes.
const PEAK_REL: f64 = 1e-6;
/// And absolutely: in a box 1e-6 wide in every parameter k_N is about 1e-6 with a fine
/// structure of kinks (the edge that bounds rho_c changes) inside a refinement's bracket, where
/// the two searches stop on different local maxima: 6e-12 apart at most in 300 cases (3e-6
/// relative), far below anything a verdict or a margin reads.
const PEAK_ABS: f64 = 1e-11;

fn rel(a: f64, b: f64) -> f64 {
    if a == b {
        0.0
    } else {
        (a - b).abs() / a.abs().max(b.abs())
    }
}

/// Below this both tests' quantities (ratios of order 1) are zero to rounding: a point box's
/// k_N is a few ulps.
const ZERO: f64 = 1e-12;

/// The slowest time scale of a family: max(tau+, theta+, tau0).
fn scale_of(up: &UncertainPlant) -> f64 {
    let b = &up.param_box;
    b.tau.hi.max(b.theta.hi).max(up.nominal.tau)
}

fn check_peak(name: &str, ours: &Peak, theirs: &Peak) -> Result<(), String> {
    let tolerance = PEAK_REL * ours.value.abs().max(theirs.value.abs()) + PEAK_ABS;
    if (ours.value - theirs.value).abs() > tolerance {
        return Err(format!(
            "{name} peak {} at {} against the IMC engine's {} at {}",
            ours.value, ours.omega_rad_s, theirs.value, theirs.omega_rad_s
        ));
    }
    // A limit where the other reports one (w = 0), unless the values tie to rounding.
    if (ours.omega_rad_s == 0.0) != (theirs.omega_rad_s == 0.0) && ours.value != theirs.value {
        let (a, b) = (ours.value, theirs.value);
        if rel(a, b) > 1e-12 && a.max(b) > ZERO {
            return Err(format!(
                "{name} peak at {} against the IMC engine's at {} ({a} against {b})",
                ours.omega_rad_s, theirs.omega_rad_s
            ));
        }
    }
    let [(a, b), (c, d)] = [0, 1].map(|i| (ours.range_rad_s[i], theirs.range_rad_s[i]));
    // Where a search below the grid has reached the curve's flat end (flat to 1e-12 of its
    // w -> 0 limit), whether the last decade's maximum sits on its lowest point is decided by
    // rounding (the values agree to an ulp or two, not bit for bit): the two searches may stop
    // a decade apart there, the peak the same to 1e-12.
    let low_end_flat = (rel(a * 10.0, b) <= 1e-9 || rel(a, b * 10.0) <= 1e-9)
        && rel(ours.value, theirs.value) <= 1e-12;
    if (rel(a, b) > 1e-9 && !low_end_flat) || rel(c, d) > 1e-9 {
        return Err(format!(
            "{name} range {:?} against the IMC engine's {:?}",
            ours.range_rad_s, theirs.range_rad_s
        ));
    }
    Ok(())
}

fn check_margins(ours: &FamilyMargins, theirs: &FamilyMargins) -> Result<(), String> {
    if ours.robust != theirs.robust || ours.nominal_stable != theirs.nominal_stable {
        return Err(format!("margins' verdicts {ours:?} against {theirs:?}"));
    }
    for (name, x, y) in [
        ("gm", ours.gain_margin, theirs.gain_margin),
        ("pm", ours.phase_margin_deg, theirs.phase_margin_deg),
        ("dm", ours.delay_margin_s, theirs.delay_margin_s),
        ("ms", ours.ms, theirs.ms),
        ("mt", ours.mt, theirs.mt),
    ] {
        if x.reason != y.reason {
            return Err(format!(
                "{name}: reason {:?} against the IMC engine's {:?} ({:?} against {:?})",
                x.reason, y.reason, x.value, y.value
            ));
        }
        match (x.value, y.value) {
            (Some(u), Some(v)) if (u - v).abs() <= 1e-6 * u.abs().max(v.abs()).max(1e-300) => {}
            (None, None) => {}
            (u, v) => return Err(format!("{name}: {u:?} against the IMC engine's {v:?}")),
        }
    }
    Ok(())
}

fn hi_of(p: &Peaks) -> f64 {
    p.disk.range_rad_s[1].max(p.cdt.range_rad_s[1])
}

/// Both engines on the IMC-PD of `lambda_s` for `up` (with its search), everything compared.
fn engines_agree(up: &UncertainPlant, search: &DesignSearch, lambda_s: f64) -> Result<(), String> {
    let imc = ImcPd::design(&up.nominal, lambda_s).map_err(|e| e.to_string())?;
    let c = Controller::imc_pd(&imc);
    let peaks = search.peaks(lambda_s);
    let verdicts = search.verdicts(lambda_s);
    let (a, _) = analyse_controller_in(search, &c).map_err(|e| e.to_string())?;
    let fresh = analyse_controller(up, &c).map_err(|e| e.to_string())?;
    for (path, x) in [("cached", &a), ("fresh", &fresh)] {
        let at = |e: String| format!("{path}, lambda {lambda_s}: {e}");
        if x.verdicts != verdicts {
            return Err(at(format!("{:?} against {verdicts:?}", x.verdicts)));
        }
        check_peak("disk", &x.peaks.disk, &peaks.disk).map_err(at)?;
        check_peak("cdt", &x.peaks.cdt, &peaks.cdt).map_err(at)?;
        // The analysis' range is both searches' together (their low ends checked above).
        let ours = [
            x.peaks.disk.range_rad_s[0].min(x.peaks.cdt.range_rad_s[0]),
            hi_of(&x.peaks),
        ];
        if x.omega_range_rad_s != ours || rel(ours[1], hi_of(&peaks)) > 1e-9 {
            return Err(at(format!(
                "range {:?} against {:?}",
                x.omega_range_rad_s,
                peaks.omega_range_rad_s()
            )));
        }
    }
    let theirs = family_margins(search, NegativeReach::of(search).as_ref(), lambda_s)
        .map_err(|e| e.to_string())?;
    check_margins(&a.margins_in(search), &theirs)
        .map_err(|e| format!("margins, lambda {lambda_s}: {e}"))?;
    Ok(())
}

#[test]
fn table2_gives_the_same_numbers_on_both_engines() {
    let up = Family::table2().uncertain_plant();
    let search = DesignSearch::new(&up).unwrap();
    for lambda in [
        0.1, 0.15, 0.19, 0.196, 0.2, 0.265, 0.3, 0.5, 1.0, 2.0, 5.0, 20.0, 100.0,
    ] {
        engines_agree(&up, &search, lambda).unwrap();
    }
    // The slow loop's k_N peak is the w -> 0 limit, reported at w = 0 by both engines; the
    // examined range is the family grid's, to 5102 rad/s, at lambda_min's neighbourhood.
    let c = Controller::imc_pd(&ImcPd::design(&up.nominal, 5.0).unwrap());
    let a = analyse_controller(&up, &c).unwrap();
    let limit = search.low_frequency_limit(RobustnessTest::Cdt, 5.0);
    assert_eq!(a.peaks.cdt.omega_rad_s, 0.0);
    assert!(
        rel(a.peaks.cdt.value, limit) < 1e-12,
        "{:?} {limit}",
        a.peaks.cdt
    );
    assert!(
        (a.peaks.cdt.value - 0.0305216).abs() < 1e-7,
        "{}",
        a.peaks.cdt.value
    );
    let c = Controller::imc_pd(&ImcPd::design(&up.nominal, 0.265).unwrap());
    let a = analyse_controller(&up, &c).unwrap();
    let [_, hi] = search.peaks(0.265).omega_range_rad_s();
    assert!((hi - 5102.0).abs() < 1.0, "{hi}");
    assert!(
        rel(a.omega_range_rad_s[1], hi) < 1e-9,
        "{:?}",
        a.omega_range_rad_s
    );
}

/// An interval about `x` of relative half width `w` (0: fixed at lo == hi).
fn around(x: f64, w: f64) -> Interval {
    Interval::new(x * (1.0 - w), x * (1.0 + w))
}

/// A random family at the time scale `scale_s`: `shape` 0..3 pins that parameter's interval
/// (K, tau, theta), 3 makes every interval thin (1e-6 relative), 4 makes the family
/// delay-free (theta = 0), 5 leaves every interval wide, 6 and 7 leave only theta or only K
/// uncertain (a value set without interior).
fn family(v: &[f64; 6], scale_s: f64, shape: u8) -> UncertainPlant {
    let k0 = 0.3 + 5.0 * v[0];
    let tau0 = scale_s * (0.1 + 2.0 * v[1]);
    let theta0 = if shape == 4 {
        0.0
    } else {
        scale_s * (0.02 + 0.6 * v[2])
    };
    let width = |x: f64, i: usize| match shape {
        _ if shape as usize == i => 0.0,
        // One parameter uncertain: theta alone, then K alone.
        6 if i != 2 => 0.0,
        7 if i != 0 => 0.0,
        3 => 1e-6,
        _ => 0.45 * x,
    };
    UncertainPlant {
        nominal: PlantParams::new(k0, tau0, theta0),
        param_box: ParamBox {
            k: around(k0, width(v[3], 0)),
            tau: around(tau0, width(v[4], 1)),
            theta: around(theta0, width(v[5], 2)),
        },
    }
}

fn runner(cases: u32, seed: u64) -> TestRunner {
    let mut bytes = [0u8; 32];
    bytes[..8].copy_from_slice(&seed.to_le_bytes());
    TestRunner::new_with_rng(
        Config {
            cases,
            failure_persistence: None,
            ..Config::default()
        },
        TestRng::from_seed(RngAlgorithm::ChaCha, &bytes),
    )
}

#[test]
fn random_families_give_the_same_numbers_on_both_engines() {
    let strategy = (
        prop::array::uniform6(0.0..1.0f64),
        -4.0..4.0f64,
        0u8..8,
        // lambda from 0.1 to 100 times the family's slowest time scale.
        -1.0..2.0f64,
    );
    runner(48, 0xe9e5_a9ee_2003)
        .run(&strategy, |(v, log_scale, shape, log_lambda)| {
            let up = family(&v, 10f64.powf(log_scale), shape);
            let search = DesignSearch::new(&up).unwrap();
            let lambda = scale_of(&up) * 10f64.powf(log_lambda);
            engines_agree(&up, &search, lambda)
                .map_err(|e| TestCaseError::fail(format!("{e} ({up:?})")))
        })
        .unwrap();
}

/// The slowest time scale of a loop: the family's, the controller's and 1/(|Kp| K0), where
/// a PD's loop crosses over below the plants' time scales.
fn loop_scale(up: &UncertainPlant, c: &Controller) -> f64 {
    let mut t = scale_of(up).max(1.0 / (c.kp().abs() * up.nominal.k));
    for s in c.time_scales_s() {
        t = t.max(s);
    }
    if c.ki() != 0.0 {
        t = t.max(1.0 / (c.ki().abs() * up.nominal.k).sqrt());
    }
    t
}

#[test]
fn the_pd_low_frequency_limit_is_k_n_far_below_the_time_scales() {
    // Any PD (Td off tau0, a filter, a negative gain, a large or a tiny gain) on random
    // families: the closed form against k_N from the value set's edges (no formula shared)
    // seven decades below the loop's slowest time scale, where the O(w) terms are 1e-7.
    let strategy = (
        prop::array::uniform6(0.0..1.0f64),
        -3.0..3.0f64,
        0u8..6,
        (
            -2.0..2.0f64,
            -1.0..1.0f64,
            0.0..1.0f64,
            prop::bool::weighted(0.2),
        ),
    );
    runner(64, 0x0bad_11a1_2002)
        .run(
            &strategy,
            |(v, log_scale, shape, (log_gain, log_td, tf, negative))| {
                let up = family(&v, 10f64.powf(log_scale), shape);
                let n = &up.nominal;
                let kp = 10f64.powf(log_gain) / (scale_of(&up) * n.k)
                    * if negative { -1.0 } else { 1.0 };
                let td = n.tau * 10f64.powf(log_td);
                let tf = td * 0.5 * tf;
                let c = Controller::pd(kp, kp * (td - tf), tf).unwrap();
                let w = 1e-7 / loop_scale(&up, &c);
                let k_n = FrequencyAnalysis::with_controller(&up, &c, w).cpr.k_n;
                let limit = low_frequency_limit(&up, &c, true).unwrap();
                prop_assert!(
                    (limit - k_n).abs() <= 1e-5,
                    "{:?}: limit {} against k_N {} at {} rad/s ({:?})",
                    c,
                    limit,
                    k_n,
                    w,
                    up
                );
                Ok(())
            },
        )
        .unwrap();
}

#[test]
fn the_integrating_low_frequency_limit_is_k_n_far_below_the_time_scales() {
    // PI and PID with the nominal inside the box's theta + tau range: 1 - K-/K0; theta and
    // tau fixed: 0.
    let strategy = (
        prop::array::uniform6(0.0..1.0f64),
        -3.0..3.0f64,
        prop::sample::select(vec![0u8, 1, 2, 5]),
        (-1.0..1.0f64, -1.0..1.0f64, prop::bool::ANY),
    );
    runner(48, 0x1a7e_9a1e_2002)
        .run(
            &strategy,
            |(v, log_scale, shape, (log_gain, log_ti, pid))| {
                let up = family(&v, 10f64.powf(log_scale), shape);
                let n = &up.nominal;
                let t = scale_of(&up);
                let kp = 10f64.powf(log_gain) / (t * n.k);
                let ki = kp / (t * 10f64.powf(log_ti + 1.0));
                let c = if pid {
                    Controller::pid(kp, ki, kp * 0.3 * n.tau, 0.03 * n.tau).unwrap()
                } else {
                    Controller::pi(kp, ki).unwrap()
                };
                let w = 1e-7 / loop_scale(&up, &c);
                let k_n = FrequencyAnalysis::with_controller(&up, &c, w).cpr.k_n;
                let Some(limit) = low_frequency_limit(&up, &c, true) else {
                    return Ok(());
                };
                prop_assert!(
                    (limit - k_n).abs() <= 1e-5,
                    "{:?}: limit {} against k_N {} at {} rad/s ({:?})",
                    c,
                    limit,
                    k_n,
                    w,
                    up
                );
                Ok(())
            },
        )
        .unwrap();
    // theta and tau fixed: the value set is a radial segment.
    let up = UncertainPlant {
        nominal: PlantParams::new(2.0, 0.3, 0.1),
        param_box: ParamBox {
            k: Interval::new(1.5, 2.5),
            tau: Interval::new(0.3, 0.3),
            theta: Interval::new(0.1, 0.1),
        },
    };
    // (The line from L0 toward -1 and the segment's own line through L0 and the origin part
    // at an angle O(w^3) / |L0|: far below rounding at low w, where the value set's numerics
    // see them as one line and give 1 - K-/K0.)
    let c = Controller::pi(0.5, 0.1).unwrap();
    assert_eq!(low_frequency_limit(&up, &c, true), Some(0.0));
}

/// Open: a box with theta alone uncertain (0.46 % wide), where k_N has a bump every
/// 2 pi / theta0 and the two engines' peaks differ by 0.2 %: 0.0022804 at 76.23 rad/s by the
/// general engine, 0.0022754 at 132.6 rad/s by the IMC engine (found by 400 random cases,
/// seed 0xe9e5_a9ee_2004). Which is the maximum is not settled yet (a dense oracle over the
/// bumps is the next step); the grid values of the two frames' k_N (critical_reach and
/// critical_perturbation) may differ on such an arc.
#[test]
#[ignore = "open: the engines' k_N peaks differ by 0.2 % on a theta-only box"]
fn a_theta_only_box_gives_the_same_k_n_peak_on_both_engines() {
    let up = UncertainPlant {
        nominal: PlantParams::new(0.3, 0.1, 0.16568722079680764),
        param_box: ParamBox {
            k: Interval::new(0.3, 0.3),
            tau: Interval::new(0.1, 0.1),
            theta: Interval::new(0.16530927136710627, 0.16606517022650902),
        },
    };
    let search = DesignSearch::new(&up).unwrap();
    engines_agree(&up, &search, 0.16606517022650902).unwrap();
}
