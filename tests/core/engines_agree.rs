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

use crate::common::seeded_runner;
use num_complex::Complex64;
use proptest::prelude::*;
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
    let b = &up.param_box();
    b.tau().hi().max(b.theta().hi()).max(up.nominal().tau())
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
    let imc = ImcPd::design(&up.nominal(), lambda_s).map_err(|e| e.to_string())?;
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
    let c = Controller::imc_pd(&ImcPd::design(&up.nominal(), 5.0).unwrap());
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
    let c = Controller::imc_pd(&ImcPd::design(&up.nominal(), 0.265).unwrap());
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
    Interval::new(x * (1.0 - w), x * (1.0 + w)).unwrap()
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
    UncertainPlant::new(
        PlantParams::new(k0, tau0, theta0).unwrap(),
        ParamBox::new(
            around(k0, width(v[3], 0)),
            around(tau0, width(v[4], 1)),
            around(theta0, width(v[5], 2)),
        )
        .unwrap(),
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
    seeded_runner(48, 0xe9e5_a9ee_2003)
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
    let mut t = scale_of(up).max(1.0 / (c.kp().abs() * up.nominal().k()));
    for s in c.time_scales_s() {
        t = t.max(s);
    }
    if c.ki() != 0.0 {
        t = t.max(1.0 / (c.ki().abs() * up.nominal().k()).sqrt());
    }
    t
}

#[test]
fn the_pd_low_frequency_limit_is_k_n_far_below_the_time_scales() {
    // Any PD (Td off tau0, a filter, a large or a tiny gain) on random
    // families: the closed form against k_N from the value set's edges (no formula shared)
    // seven decades below the loop's slowest time scale, where the O(w) terms are 1e-7.
    let strategy = (
        prop::array::uniform6(0.0..1.0f64),
        -3.0..3.0f64,
        0u8..6,
        (-2.0..2.0f64, -1.0..1.0f64, 0.0..1.0f64),
    );
    seeded_runner(64, 0x0bad_11a1_2002)
        .run(
            &strategy,
            |(v, log_scale, shape, (log_gain, log_td, tf))| {
                let up = family(&v, 10f64.powf(log_scale), shape);
                let n = &up.nominal();
                let kp = 10f64.powf(log_gain) / (scale_of(&up) * n.k());
                let td = n.tau() * 10f64.powf(log_td);
                let tf = td * 0.5 * tf;
                let c = Controller::pd(kp, kp * (td - tf), tf).unwrap();
                let limit = low_frequency_limit(&up, &c, true).unwrap();
                limit_is_k_n_far_below(&up, &c, limit)
            },
        )
        .unwrap();
}

/// `limit` is k_N of the value set seven decades below the loop's slowest time scale (1e-5).
fn limit_is_k_n_far_below(
    up: &UncertainPlant,
    c: &Controller,
    limit: f64,
) -> Result<(), TestCaseError> {
    let w = 1e-7 / loop_scale(up, c);
    let k_n = FrequencyAnalysis::with_controller(up, c, w).cpr.k_n;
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
    seeded_runner(48, 0x1a7e_9a1e_2002)
        .run(
            &strategy,
            |(v, log_scale, shape, (log_gain, log_ti, pid))| {
                let up = family(&v, 10f64.powf(log_scale), shape);
                let n = &up.nominal();
                let t = scale_of(&up);
                let kp = 10f64.powf(log_gain) / (t * n.k());
                let ki = kp / (t * 10f64.powf(log_ti + 1.0));
                let c = if pid {
                    Controller::pid(kp, ki, kp * 0.3 * n.tau(), 0.03 * n.tau()).unwrap()
                } else {
                    Controller::pi(kp, ki).unwrap()
                };
                match low_frequency_limit(&up, &c, true) {
                    Some(limit) => limit_is_k_n_far_below(&up, &c, limit),
                    None => Ok(()),
                }
            },
        )
        .unwrap();
    // theta and tau fixed: the value set is a radial segment.
    let up = UncertainPlant::new(
        PlantParams::new(2.0, 0.3, 0.1).unwrap(),
        ParamBox::new(
            Interval::new(1.5, 2.5).unwrap(),
            Interval::new(0.3, 0.3).unwrap(),
            Interval::new(0.1, 0.1).unwrap(),
        )
        .unwrap(),
    );
    // (The line from L0 toward -1 and the segment's own line through L0 and the origin part
    // at an angle O(w^3) / |L0|: far below rounding at low w, where the value set's numerics
    // see them as one line and give 1 - K-/K0.)
    let c = Controller::pi(0.5, 0.1).unwrap();
    assert_eq!(low_frequency_limit(&up, &c, true), Some(0.0));
}

/// The thin theta-only box at lambda = theta+, where k_N is a train of windows about
/// (theta+ - theta0) / (2 theta0) wide (relative), each ending in a jump where a vertex lies on
/// the critical line. The oracle finds the supremum at the left end of the window at
/// 6.7118565 rad/s, the narrowest (4e-4 relative, a third of the grid's step), at
/// 0.00513972: both engines now report it (before, neither grid nor refinement saw that window,
/// and they kept 0.0022804 at 76.23 and 0.0022754 at 132.6 rad/s, windows their brackets
/// happened to hold).
#[test]
fn a_theta_only_box_gives_the_same_k_n_peak_on_both_engines() {
    let up = UncertainPlant::new(
        PlantParams::new(0.3, 0.1, 0.16568722079680764).unwrap(),
        ParamBox::new(
            Interval::new(0.3, 0.3).unwrap(),
            Interval::new(0.1, 0.1).unwrap(),
            Interval::new(0.16530927136710627, 0.16606517022650902).unwrap(),
        )
        .unwrap(),
    );
    let lambda = 0.16606517022650902;
    let search = DesignSearch::new(&up).unwrap();
    engines_agree(&up, &search, lambda).unwrap();
    let imc = search.peaks(lambda).cdt;
    let (w, sup) = oracle_sup(&up, lambda, imc.range_rad_s, Thin::Theta);
    assert!((w - 6.7118565).abs() < 1e-6, "{w}");
    assert!((sup - 0.00513972).abs() < 1e-8, "{sup}");
    let general = analyse_controller(
        &up,
        &Controller::imc_pd(&ImcPd::design(&up.nominal(), lambda).unwrap()),
    )
    .unwrap()
    .peaks
    .cdt;
    for p in [imc, general] {
        assert!(
            rel(p.value, sup) < ORACLE_REL,
            "{p:?} against the oracle's {sup} at {w}"
        );
        assert!((p.omega_rad_s / w - 1.0).abs() < 1e-9, "{p:?} against {w}");
    }
}

/// Which parameter alone is uncertain in [`oracle_k_n`].
#[derive(Debug, Clone, Copy)]
enum Thin {
    Theta,
    Tau,
}

/// k_N of the IMC-PD of `lambda` at `w` on a box with theta alone or tau alone uncertain, by
/// elementary geometry (no code of the value sets). Every member's loop lies on one circle
/// through L0 = C p0: theta alone, L = L0 e^{-jw (theta - theta0)} on |L| = |L0| (centre 0);
/// tau alone, L = A / (1 + j w tau) with A = K0 e^{-jw theta0} C / (jw), on the circle of
/// centre A/2 and radius |A|/2 (the image of the line 1 + jx). The half-line L0 + t d_c,
/// d_c = (-1 - L0)/|1 + L0|, meets that circle at t = 0 and at t* = -2 Re(conj(L0 - centre) d_c)
/// only, so rho_c = t* where t* > 0 and the member there lies in the box, else 0.
fn oracle_k_n(up: &UncertainPlant, lambda: f64, w: f64, thin: Thin) -> f64 {
    let n = &up.nominal();
    let jw = Complex64::new(0.0, w);
    let c = Complex64::new(1.0, w * n.tau()) / (lambda * n.k());
    let a = n.k() * Complex64::from_polar(1.0, -w * n.theta()) * c / jw;
    let l0 = a / (1.0 + jw * n.tau());
    let centre = match thin {
        Thin::Theta => Complex64::new(0.0, 0.0),
        Thin::Tau => a / 2.0,
    };
    let distance = (1.0 + l0).norm();
    let d = (-1.0 - l0) / distance;
    let t = -2.0 * ((l0 - centre).conj() * d).re;
    if t.is_nan() || t <= 0.0 {
        return 0.0;
    }
    let p = l0 + d * t;
    let inside = match thin {
        Thin::Theta => {
            // p = L0 e^{j delta}, delta = -w (theta - theta0) mod 2 pi: the smallest theta of
            // that class at or above theta-.
            let (lo, hi) = (up.param_box().theta().lo(), up.param_box().theta().hi());
            let theta = n.theta() - (p / l0).arg() / w;
            let period = std::f64::consts::TAU / w;
            let theta = theta - ((theta - lo) / period).floor() * period;
            theta >= lo && theta <= hi
        }
        Thin::Tau => {
            // A / p = 1 + j w tau.
            let tau = (a / p).im / w;
            tau >= up.param_box().tau().lo() && tau <= up.param_box().tau().hi()
        }
    };
    if inside { t / distance } else { 0.0 }
}

/// The oracle's relative step in w: its windows are at least ten steps wide in the cases here.
const ORACLE_STEP: f64 = 1e-5;
/// How far the engines' k_N peaks may lie from the oracle's supremum, relative. The engines
/// take the window's end where a vertex lies on the critical line, the oracle bisects its
/// membership test there; k_N rises steeply at that end (by its whole value across the
/// window), so the rounding of either geometry near the jump (about 1e-13 of w) moves the value
/// by up to a few 1e-8: 2.4e-8 at most in 200 random cases, the engines always at or above the
/// oracle.
const ORACLE_REL: f64 = 1e-7;

/// The supremum of [`oracle_k_n`] over `range`, (w, value): k_N on a log grid of relative step
/// [`ORACLE_STEP`], and at each end of every window where it is positive, bisected to adjacent
/// floats (the supremum is attained at a window's end, where k_N jumps from its largest value
/// to 0).
fn oracle_sup(up: &UncertainPlant, lambda: f64, range: [f64; 2], thin: Thin) -> (f64, f64) {
    let k = |w: f64| oracle_k_n(up, lambda, w, thin);
    let [lo, hi] = range;
    let steps = ((hi / lo).ln() / ORACLE_STEP).ceil() as usize;
    let at = |i: usize| lo * (hi / lo).powf(i as f64 / steps as f64);
    // The end of a window between `inside` (k > 0) and `outside` (k = 0), at the inside.
    let edge = |mut inside: f64, mut outside: f64| {
        loop {
            let m = 0.5 * (inside + outside);
            if m == inside || m == outside {
                return (inside, k(inside));
            }
            if k(m) > 0.0 {
                inside = m;
            } else {
                outside = m;
            }
        }
    };
    let mut best = (lo, k(lo));
    let (mut w_prev, mut k_prev) = best;
    for i in 1..=steps {
        let w = at(i);
        let kw = k(w);
        let mut candidates = vec![(w, kw)];
        if kw > 0.0 && k_prev == 0.0 {
            candidates.push(edge(w, w_prev));
        } else if kw == 0.0 && k_prev > 0.0 {
            candidates.push(edge(w_prev, w));
        }
        for c in candidates {
            if c.1 > best.1 {
                best = c;
            }
        }
        (w_prev, k_prev) = (w, kw);
    }
    best
}

#[test]
fn thin_theta_only_and_tau_only_boxes_give_the_oracles_k_n_peak_on_both_engines() {
    // One parameter uncertain, from 1e-3 to 1e-2 of its nominal either side (the oracle's
    // windows at least ten of its steps wide), at time scales 1e-4 to 1e4 s, lambda from the
    // nominal limit's 1.05 to 20 times the slowest time scale.
    let strategy = (
        prop::array::uniform4(0.0..1.0f64),
        -4.0..4.0f64,
        prop::bool::ANY,
        (-3.0..-2.0f64, -3.0..-2.0f64),
        0.0..1.0f64,
    );
    seeded_runner(32, 0x7419_0a1c_2002)
        .run(
            &strategy,
            |(v, log_scale, theta_only, (log_below, log_above), lambda_at)| {
                let s = 10f64.powf(log_scale);
                let nominal = PlantParams::new(0.3 + 5.0 * v[0], s * (0.1 + 2.0 * v[1]), s * (0.02 + 0.6 * v[2])).unwrap();
                let spread = |x: f64| Interval::new(x * (1.0 - 10f64.powf(log_below)), x * (1.0 + 10f64.powf(log_above))).unwrap();
                let fixed = |x: f64| Interval::new(x, x).unwrap();
                let (thin, tau, theta) = if theta_only {
                    (Thin::Theta, fixed(nominal.tau()), spread(nominal.theta()))
                } else {
                    (Thin::Tau, spread(nominal.tau()), fixed(nominal.theta()))
                };
                let up = UncertainPlant::new(nominal, ParamBox::new(fixed(nominal.k()), tau, theta).unwrap());
                let floor = 2.0 * nominal.theta() / std::f64::consts::PI * 1.05;
                let lambda = floor * (20.0 * scale_of(&up) / floor).powf(lambda_at);
                let search = DesignSearch::new(&up).unwrap();
                let imc = search.peaks(lambda).cdt;
                let c = Controller::imc_pd(&ImcPd::design(&nominal, lambda).unwrap());
                let general = analyse_controller(&up, &c).unwrap().peaks.cdt;
                let (w, sup) = oracle_sup(&up, lambda, imc.range_rad_s, thin);
                for (name, p) in [("IMC", imc), ("general", general)] {
                    prop_assert!(
                        rel(p.value, sup) < ORACLE_REL,
                        "{name} engine: {p:?} against the oracle's {sup} at {w} (lambda {lambda}, {up:?})"
                    );
                }
                Ok(())
            },
        )
        .unwrap();
}
