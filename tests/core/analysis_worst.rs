//! The worst member and the family's margins against references written without
//! value sets: members sampled densely over the box, each one's loop evaluated on its own fine
//! frequency grid, and closed-loop poles found by a root search of our own.

use num_complex::Complex64;
use robust_servo_core::analysis::design::{DesignSearch, RobustnessTest};
use robust_servo_core::analysis::{NegativeReach, WorstKind, family_margins, worst_member};
use robust_servo_core::model::{Family, ImcPd, Param, PlantParams, UncertainPlant};

/// The margins of one member from its loop on a log grid of `n` points over [lo, hi]:
/// (GM, PM deg, DM s, Ms, Mt); GM/PM/DM are +inf without a crossover.
fn member_margins(q: &PlantParams, c: &ImcPd, lo: f64, hi: f64, n: usize) -> [f64; 5] {
    let l = |w: f64| q.freq_response(w) * c.freq_response(w);
    let (mut gm, mut pm, mut dm, mut ms, mut mt) =
        (f64::INFINITY, f64::INFINITY, f64::INFINITY, 0.0f64, 0.0f64);
    let ws: Vec<f64> = (0..n)
        .map(|i| lo * (hi / lo).powf(i as f64 / (n - 1) as f64))
        .collect();
    let mut prev: Option<(f64, Complex64)> = None;
    for &w in &ws {
        let z = l(w);
        ms = ms.max(1.0 / (1.0 + z).norm());
        mt = mt.max((z / (1.0 + z)).norm());
        if let Some((w0, z0)) = prev {
            // Phase crossover: Im changes sign with Re < 0 (bisection on Im).
            if z0.im.signum() != z.im.signum() && (z0.re < 0.0 || z.re < 0.0) {
                let (mut a, mut b) = (w0, w);
                for _ in 0..60 {
                    let m = 0.5 * (a + b);
                    if l(m).im.signum() == l(a).im.signum() {
                        a = m
                    } else {
                        b = m
                    }
                }
                let zc = l(0.5 * (a + b));
                if zc.re < 0.0 {
                    gm = gm.min(1.0 / zc.norm());
                }
            }
            // Gain crossover: |L| passes 1 (bisection on |L|).
            if (z0.norm() - 1.0).signum() != (z.norm() - 1.0).signum() {
                let (mut a, mut b) = (w0, w);
                for _ in 0..60 {
                    let m = 0.5 * (a + b);
                    if (l(m).norm() - 1.0).signum() == (l(a).norm() - 1.0).signum() {
                        a = m
                    } else {
                        b = m
                    }
                }
                let wc = 0.5 * (a + b);
                let p = std::f64::consts::PI - l(wc).arg().abs();
                pm = pm.min(p.to_degrees());
                dm = dm.min(p / wc);
            }
        }
        prev = Some((w, z));
    }
    [gm, pm, dm, ms, mt]
}

/// The worst of each margin over an n^3 grid of the box (vertices and edges included).
fn sampled_family_margins(up: &UncertainPlant, lambda: f64, n: usize) -> [f64; 5] {
    let c = ImcPd::design(&up.nominal(), lambda).unwrap();
    let b = &up.param_box();
    let at = |iv: robust_servo_core::model::Interval, i: usize| {
        iv.lo() + (iv.hi() - iv.lo()) * i as f64 / (n - 1) as f64
    };
    let mut worst = [f64::INFINITY, f64::INFINITY, f64::INFINITY, 0.0, 0.0];
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                let q = PlantParams::new(at(b.k(), i), at(b.tau(), j), at(b.theta(), k)).unwrap();
                let m = member_margins(&q, &c, 0.01, 2000.0, 6000);
                for x in 0..3 {
                    worst[x] = worst[x].min(m[x]);
                }
                for x in 3..5 {
                    worst[x] = worst[x].max(m[x]);
                }
            }
        }
    }
    worst
}

#[test]
fn table_2s_family_margins_are_never_more_optimistic_than_dense_sampling() {
    let up = Family::table2().uncertain_plant();
    let search = DesignSearch::new(&up).unwrap();
    let reach = NegativeReach::of(&search);
    let lambda = 0.265;
    let ours = family_margins(&search, reach.as_ref(), lambda).unwrap();
    let sampled = sampled_family_margins(&up, lambda, 9);
    let v = |m: robust_servo_core::analysis::FamilyMargin| m.value.unwrap();
    let (gm, pm, dm, ms, mt) = (
        v(ours.gain_margin),
        v(ours.phase_margin_deg),
        v(ours.delay_margin_s),
        v(ours.ms),
        v(ours.mt),
    );
    eprintln!("ours: GM {gm} PM {pm} DM {dm} Ms {ms} Mt {mt}; sampled 9^3: {sampled:?}");
    // Never more optimistic than sampling by more than 0.1 % (smaller is worse for GM, PM,
    // DM; larger for Ms, Mt).
    assert!(gm <= sampled[0] * 1.001, "GM {gm} vs {}", sampled[0]);
    assert!(pm <= sampled[1] * 1.001, "PM {pm} vs {}", sampled[1]);
    assert!(dm <= sampled[2] * 1.001, "DM {dm} vs {}", sampled[2]);
    assert!(ms >= sampled[3] / 1.001, "Ms {ms} vs {}", sampled[3]);
    assert!(mt >= sampled[4] / 1.001, "Mt {mt} vs {}", sampled[4]);
    // And the figures from 21^3 members, as rounded there: GM 1.352, PM 49.75 deg,
    // DM 0.1126 s, Ms 3.97, Mt 3.01 (the worst plants lie on edges, which the sampling has).
    let near = |x: f64, quoted: f64, half_unit: f64| (x - quoted).abs() <= half_unit;
    assert!(near(gm, 1.352, 5e-4), "GM {gm}");
    assert!(near(pm, 49.75, 5e-3), "PM {pm}");
    assert!(near(dm, 0.1126, 5e-5), "DM {dm}");
    assert!(near(ms, 3.97, 5e-3), "Ms {ms}");
    assert!(near(mt, 3.01, 5e-3), "Mt {mt}");
    // The gain margin is lambda / lambda_min (CDT): the same reach on the negative real axis.
    let cdt = search.lambda_min(RobustnessTest::Cdt).lambda_s().unwrap();
    assert!(
        (gm - lambda / cdt).abs() < 1e-12,
        "{gm} vs {}",
        lambda / cdt
    );
    // Each attaining plant lies in the box and reproduces its margin.
    for (name, m, which) in [
        ("Ms", ours.ms, 3),
        ("Mt", ours.mt, 4),
        ("PM", ours.phase_margin_deg, 1),
        ("DM", ours.delay_margin_s, 2),
    ] {
        let q = m.plant.expect("a plant");
        let b = &up.param_box();
        assert!(
            b.k().contains(q.k()) && b.tau().contains(q.tau()) && b.theta().contains(q.theta()),
            "{name}: {q:?}"
        );
        let c = ImcPd::design(&up.nominal(), lambda).unwrap();
        let own = member_margins(&q, &c, 0.01, 2000.0, 20000)[which];
        let value = m.value.unwrap();
        assert!(
            (own - value).abs() <= 2e-3 * value,
            "{name}: the member's own {own} vs {value}"
        );
    }
}

#[test]
fn at_lambda_min_cdt_the_worst_vertex_has_a_pole_on_the_imaginary_axis() {
    let up = Family::table2().uncertain_plant();
    let search = DesignSearch::new(&up).unwrap();
    let lm = search.lambda_min(RobustnessTest::Cdt);
    let (lambda, w) = (lm.lambda_s().unwrap(), lm.omega_rad_s().unwrap());
    assert!(
        (lambda - 0.19599).abs() < 1e-5 && (w - 13.29).abs() < 0.01,
        "{lambda} at {w}"
    );
    // Just below lambda_min: a destabilising member, the vertex (K+, tau-, theta+).
    let worst = worst_member(&search, lambda * (1.0 - 1e-9), None).unwrap();
    let b = &up.param_box();
    eprintln!("{worst:?}");
    assert_eq!(worst.kind, WorstKind::NegativeAxisReach);
    assert_eq!(
        (worst.plant.k(), worst.plant.tau(), worst.plant.theta()),
        (b.k().hi(), b.tau().lo(), b.theta().hi())
    );
    assert!((worst.omega_rad_s - w).abs() < 1e-9);
    assert!(worst.pole_verified);
    // Its pole sits on the imaginary axis at the crossing frequency (to the slice below).
    assert!(
        worst.rightmost_pole.re.abs() < 1e-6,
        "{:?}",
        worst.rightmost_pole
    );
    assert!(
        (worst.rightmost_pole.im - w).abs() < 1e-4,
        "{:?}",
        worst.rightmost_pole
    );
}

/// The rightmost root of lambda K0 s (tau s + 1) + K (1 + tau0 s) e^{-theta s} by a search of
/// our own: |f| on a grid of the rectangle, local minima polished by a secant iteration.
fn rightmost_root_by_scan(q: &PlantParams, up: &UncertainPlant, lambda: f64) -> Complex64 {
    let n = &up.nominal();
    let f = |s: Complex64| {
        lambda * n.k() * s * (q.tau() * s + 1.0)
            + q.k() * (1.0 + n.tau() * s) * (-q.theta() * s).exp()
    };
    let (re_lo, re_hi, im_hi, steps) = (-30.0, 30.0, 60.0, 240);
    let grid = |i: usize, j: usize| {
        Complex64::new(
            re_lo + (re_hi - re_lo) * i as f64 / steps as f64,
            im_hi * j as f64 / steps as f64,
        )
    };
    let mut best = Complex64::new(f64::NEG_INFINITY, 0.0);
    for i in 1..steps {
        for j in 1..steps {
            let v = f(grid(i, j)).norm();
            let neighbours = [(i - 1, j), (i + 1, j), (i, j - 1), (i, j + 1)];
            if neighbours.iter().all(|&(a, b)| f(grid(a, b)).norm() > v) {
                // Secant polish.
                let (mut s0, mut s1) = (grid(i, j), grid(i, j) + Complex64::new(1e-3, 1e-3));
                for _ in 0..100 {
                    let (f0, f1) = (f(s0), f(s1));
                    if f1 == f0 {
                        break;
                    }
                    let s2 = s1 - f1 * (s1 - s0) / (f1 - f0);
                    s0 = s1;
                    s1 = s2;
                    if (s1 - s0).norm() < 1e-13 {
                        break;
                    }
                }
                if f(s1).norm() < 1e-8 && s1.re > best.re && s1.im >= -1e-9 {
                    best = s1;
                }
            }
        }
    }
    best
}

#[test]
fn below_lambda_min_the_worst_member_is_unstable_and_its_pole_is_the_rightmost() {
    let up = Family::table2().uncertain_plant();
    let search = DesignSearch::new(&up).unwrap();
    for lambda in [0.12, 0.15, 0.18] {
        let worst = worst_member(&search, lambda, None).unwrap();
        assert!(worst.destabilising, "{lambda}: {worst:?}");
        assert!(worst.pole_verified && worst.rightmost_pole.re > 0.0);
        let scan = rightmost_root_by_scan(&worst.plant, &up, lambda);
        assert!(
            (scan - worst.rightmost_pole).norm() < 1e-6 * (1.0 + scan.norm()),
            "{lambda}: scan {scan} vs {}",
            worst.rightmost_pole
        );
    }
    // Above lambda_min: the worst member at the k_N peak is stable, its CPR point is its loop.
    let lambda = 0.265;
    let worst = worst_member(&search, lambda, None).unwrap();
    assert_eq!(worst.kind, WorstKind::CriticalPerturbation);
    assert!(
        !worst.destabilising && worst.pole_verified && worst.rightmost_pole.re < 0.0,
        "{worst:?}"
    );
    let peak = search.peak(RobustnessTest::Cdt, lambda);
    assert!((worst.k_n - peak.value).abs() < 1e-9 && worst.omega_rad_s == peak.omega_rad_s);
    let scan = rightmost_root_by_scan(&worst.plant, &up, lambda);
    assert!(
        (scan - worst.rightmost_pole).norm() < 1e-6 * (1.0 + scan.norm()),
        "scan {scan} vs {}",
        worst.rightmost_pole
    );
    let c = ImcPd::design(&up.nominal(), lambda).unwrap();
    let at = robust_servo_core::analysis::FrequencyAnalysis::new(&up, &c, worst.omega_rad_s);
    let l = worst.plant.freq_response(worst.omega_rad_s) * c.freq_response(worst.omega_rad_s);
    assert!(
        (l - at.cpr.point).norm() < 1e-9 * l.norm(),
        "{l} vs {}",
        at.cpr.point
    );
}

#[test]
fn a_one_member_family_has_that_members_margins_and_a_delay_free_one_no_gain_margin() {
    // One member: the box is a point, so the family's margins are the member's own.
    let one = Family::from_csv_str("label,K,tau,theta\na,2.6,0.25,0.1\n", "one.csv").unwrap();
    let up = one.uncertain_plant();
    let search = DesignSearch::new(&up).unwrap();
    let lambda = 0.2;
    let m = family_margins(&search, NegativeReach::of(&search).as_ref(), lambda).unwrap();
    let c = ImcPd::design(&up.nominal(), lambda).unwrap();
    let own = member_margins(&up.nominal(), &c, 0.01, 5000.0, 40000);
    let got = [
        m.gain_margin,
        m.phase_margin_deg,
        m.delay_margin_s,
        m.ms,
        m.mt,
    ]
    .map(|x| x.value.unwrap());
    for (i, name) in ["GM", "PM", "DM", "Ms", "Mt"].iter().enumerate() {
        assert!(
            (got[i] - own[i]).abs() <= 1e-4 * own[i],
            "{name}: {} vs {}",
            got[i],
            own[i]
        );
    }
    // tau0 = tau, no spread: L = e^{-theta s}/(lambda s), GM = pi lambda / (2 theta) exactly.
    assert!(
        (got[0] - std::f64::consts::PI * lambda / 0.2).abs() < 1e-9,
        "GM {}",
        got[0]
    );

    // Without delay no member has a phase crossover: no gain margin, every pole stable.
    let free =
        Family::from_csv_str("label,K,tau,theta\na,2.3,0.1,0\nb,2.9,0.36,0\n", "free.csv").unwrap();
    let up = free.uncertain_plant();
    let search = DesignSearch::new(&up).unwrap();
    let m = family_margins(&search, NegativeReach::of(&search).as_ref(), 0.05).unwrap();
    assert_eq!(m.gain_margin.value, None);
    let pm = m.phase_margin_deg.value.unwrap();
    let sampled = sampled_family_margins(&up, 0.05, 9);
    assert!(
        pm <= sampled[1] * 1.001 && pm > 0.0,
        "PM {pm} vs {}",
        sampled[1]
    );
    let worst = worst_member(&search, 0.05, None).unwrap();
    assert!(
        !worst.destabilising && worst.rightmost_pole.re < 0.0,
        "{worst:?}"
    );

    // A small delay (theta / 100, lambda_min CDT 0.00312 s): the margins move with the
    // family's frequencies, and below lambda_min Ms is infinite (-1 in a value set).
    let small = Family::table2()
        .edited(|ms| {
            ms.iter_mut().for_each(|m| {
                m.params = m
                    .params
                    .with(Param::Theta, m.params.theta() / 100.0)
                    .unwrap()
            })
        })
        .unwrap();
    let up = small.uncertain_plant();
    let search = DesignSearch::new(&up).unwrap();
    let below = family_margins(&search, NegativeReach::of(&search).as_ref(), 0.00265).unwrap();
    assert_eq!((below.ms.value, below.mt.value), (None, None));
    assert!(below.gain_margin.value.unwrap() < 1.0);
    let lambda = 0.005;
    let m = family_margins(&search, NegativeReach::of(&search).as_ref(), lambda).unwrap();
    let c = ImcPd::design(&up.nominal(), lambda).unwrap();
    let q = m.ms.plant.unwrap();
    let own = member_margins(&q, &c, 1.0, 200_000.0, 40000)[3];
    assert!(
        (own - m.ms.value.unwrap()).abs() <= 1e-3 * own,
        "Ms {own} vs {:?}",
        m.ms
    );
}

#[test]
fn a_member_is_named_by_the_edge_it_lies_on_and_a_vertex_by_its_k_edge() {
    use robust_servo_core::analysis::EdgeId;
    use robust_servo_core::analysis::valueset::Bound;
    use robust_servo_core::model::{Interval, Param, ParamBox};
    let b = ParamBox::new(
        Interval::new(2.0, 3.0).unwrap(),
        Interval::new(0.1, 0.4).unwrap(),
        Interval::new(0.07, 0.15).unwrap(),
    )
    .unwrap();
    let edge = |varying, fixed| Some(EdgeId { varying, fixed });
    // Interior of a tau-edge: named by it, unchanged.
    let q = PlantParams::new(3.0, 0.25, 0.15).unwrap();
    assert_eq!(
        EdgeId::of_member(&b, &q),
        (
            edge(
                Param::Tau,
                [(Param::K, Bound::Hi), (Param::Theta, Bound::Hi)]
            ),
            q
        )
    );
    // A vertex reached to rounding (theta 2.7e-16 inside, as a search lands there): its
    // K-edge, the member put on the vertex exactly.
    let near = PlantParams::new(3.0, 0.1, 0.15 - 2.7e-16).unwrap();
    let (id, on) = EdgeId::of_member(&b, &near);
    assert_eq!(
        id,
        edge(
            Param::K,
            [(Param::Tau, Bound::Lo), (Param::Theta, Bound::Hi)]
        )
    );
    assert_eq!(on, PlantParams::new(3.0, 0.1, 0.15).unwrap());
    // 1e-6 of the width inside is not rounding: a theta-edge member.
    let inside = PlantParams::new(3.0, 0.1, 0.15 - 0.08e-6).unwrap();
    assert_eq!(
        EdgeId::of_member(&b, &inside),
        (
            edge(
                Param::Theta,
                [(Param::K, Bound::Hi), (Param::Tau, Bound::Lo)]
            ),
            inside
        )
    );
    // On a face, or inside: no edge.
    for q in [
        PlantParams::new(3.0, 0.2, 0.1).unwrap(),
        PlantParams::new(2.5, 0.2, 0.1).unwrap(),
    ] {
        assert_eq!(EdgeId::of_member(&b, &q), (None, q));
    }
    // Zero theta width: theta sits at both bounds, named by theta-.
    let thin = ParamBox::new(b.k(), b.tau(), Interval::new(0.1, 0.1).unwrap()).unwrap();
    let q = PlantParams::new(2.5, 0.4, 0.1).unwrap();
    assert_eq!(
        EdgeId::of_member(&thin, &q).0,
        edge(
            Param::K,
            [(Param::Tau, Bound::Hi), (Param::Theta, Bound::Lo)]
        )
    );
    // A point box has no edges.
    let point = ParamBox::new(
        Interval::new(2.0, 2.0).unwrap(),
        Interval::new(0.1, 0.1).unwrap(),
        Interval::new(0.1, 0.1).unwrap(),
    )
    .unwrap();
    let q = PlantParams::new(2.0, 0.1, 0.1).unwrap();
    assert_eq!(EdgeId::of_member(&point, &q), (None, q));
}

/// The right half-plane roots of member `q`'s closed loop under `c`, by the argument principle
/// (a winding count, independent of the Newton search the worst member's pole comes from).
fn unstable_roots(c: &robust_servo_core::model::Controller, q: &PlantParams) -> Option<usize> {
    use robust_servo_core::analysis::poles::{Characteristic, zeros_right_of};
    zeros_right_of(&Characteristic::new(c, q), 0.0)
}

/// One design on one box, checked whole: where the analysis says not robust, the worst member
/// is unstable by the winding count and the CDT peak reaches 1 (or the nominal is unstable);
/// where robust, both peaks are below 1; no robust gain interval is a point; every finite
/// margin has its frequency and member or a reason.
fn check_design(
    search: &DesignSearch,
    design: &robust_servo_core::analysis::Design,
    at: &str,
) -> Result<(), String> {
    use robust_servo_core::analysis::{Verdict, analyse};
    let a = analyse(search, design).map_err(|e| format!("{at}: {e}"))?;
    let c = design.controller();
    let w = a
        .worst_member(search, None)
        .map_err(|e| format!("{at}: {e}"))?;
    match a.verdicts.cdt {
        Verdict::Robust => {
            if a.peaks.cdt.value >= 1.0 {
                return Err(format!("{at}: robust, k_N peak {:?}", a.peaks.cdt));
            }
        }
        verdict => {
            let roots = unstable_roots(&c, &w.plant);
            if !(w.destabilising && roots.is_some_and(|n| n > 0)) {
                return Err(format!("{at}: {verdict:?}, worst {w:?}, count {roots:?}"));
            }
            if verdict == Verdict::NotRobust && a.peaks.cdt.value < 1.0 {
                return Err(format!("{at}: not robust, k_N peak {:?}", a.peaks.cdt));
            }
        }
    }
    for &(lo, hi) in &a.robust_gain_intervals {
        if hi.is_some_and(|h| h <= lo * (1.0 + 1e-12)) {
            return Err(format!("{at}: sliver {:?}", a.robust_gain_intervals));
        }
    }
    let g = &a.robust_gain_margin;
    if g.value.is_some_and(f64::is_finite)
        && (g.omega_rad_s.is_none() || g.plant.is_none())
        && g.reason().is_none()
    {
        return Err(format!("{at}: gain margin {g:?}"));
    }
    let m = a.margins(search).map_err(|e| format!("{at}: {e}"))?;
    for (name, f) in [
        ("gm", m.gain_margin),
        ("pm", m.phase_margin_deg),
        ("dm", m.delay_margin_s),
        ("ms", m.ms),
        ("mt", m.mt),
    ] {
        if f.value.is_some_and(f64::is_finite)
            && (f.omega_rad_s.is_none() || f.plant.is_none())
            && f.reason.is_none()
        {
            return Err(format!("{at}: {name} {f:?}"));
        }
    }
    Ok(())
}

#[test]
fn not_robust_means_an_unstable_worst_member_and_a_peak_past_one_on_random_boxes() {
    use proptest::prelude::*;
    use robust_servo_core::analysis::Design;
    use robust_servo_core::model::{Controller, Interval, ParamBox};
    // Boxes: thin (one parameter spread), a point, theta alone, or all three, at scales 1e-4
    // to 1e4 s; designs: the IMC-PD at a lambda about the family's limits, or a PD, PI or PID
    // scaled to the nominal's gain crossover.
    let strategy = (
        -4.0f64..4.0,
        -1.5f64..1.5,
        0usize..4,
        0.0f64..0.8,
        0usize..4,
        -1.0f64..1.0,
        0.0f64..1.0,
    );
    seeded_runner_cases(24, 30)
        .run(&strategy, |(scale, lag, shape, spread, kind, gain, ti)| {
            let theta0 = 10f64.powf(scale);
            let tau0 = theta0 * 10f64.powf(lag);
            let k0 = 2.0;
            let around = |x: f64, s: f64| Interval::new(x * (1.0 - s), x * (1.0 + s)).unwrap();
            let fixed = |x: f64| Interval::new(x, x).unwrap();
            let param_box = match shape {
                0 => ParamBox::new(fixed(k0), fixed(tau0), fixed(theta0)).unwrap(),
                1 => ParamBox::new(fixed(k0), fixed(tau0), around(theta0, spread)).unwrap(),
                2 => ParamBox::new(fixed(k0), around(tau0, spread), fixed(theta0)).unwrap(),
                _ => ParamBox::new(
                    around(k0, spread * 0.5),
                    around(tau0, spread),
                    around(theta0, spread),
                )
                .unwrap(),
            };
            let up = UncertainPlant::new(PlantParams::new(k0, tau0, theta0).unwrap(), param_box);
            let search = DesignSearch::new(&up).unwrap();
            // About the gain crossover of the delay: Kp K0 / w = 1 at w ~ 1 / theta0.
            let kp = 10f64.powf(gain) / (k0 * theta0 * 2.0);
            let ti_s = theta0 * 10f64.powf(ti * 2.0);
            let design = match kind {
                0 => Design::imc_pd(&search, theta0 * 10f64.powf(gain)),
                1 => Design::free(&search, Controller::pd(kp, kp * tau0, 0.0).unwrap()),
                2 => Design::free(&search, Controller::pi(kp, kp / ti_s).unwrap()),
                _ => Design::free(
                    &search,
                    Controller::pid(kp, kp / ti_s, kp * tau0, 0.1 * tau0).unwrap(),
                ),
            };
            let Ok(design) = design else {
                return Ok(());
            };
            let at = format!("{up:?} {design:?}");
            check_design(&search, &design, &at).map_err(TestCaseError::fail)
        })
        .unwrap();
}

fn seeded_runner_cases(cases: u32, seed: u64) -> proptest::test_runner::TestRunner {
    crate::common::seeded_runner(cases, seed)
}

/// The families of the reproducers below, as their CSV files hold them.
fn family_of(rows: &[(f64, f64, f64)]) -> UncertainPlant {
    use robust_servo_core::model::Member;
    let members = rows
        .iter()
        .enumerate()
        .map(|(i, &(k, tau, theta))| Member {
            label: format!("m{i}"),
            amplitude_rev: None,
            params: PlantParams::new(k, tau, theta).unwrap(),
        })
        .collect();
    Family::new(members).unwrap().uncertain_plant()
}

#[test]
fn below_the_nominal_limit_and_on_thin_boxes_the_worst_member_is_unstable() {
    use robust_servo_core::analysis::{Design, WorstKind, analyse};
    use robust_servo_core::model::Controller;
    // Table 2 at lambda = 0.05 s < 2 theta0/pi: the nominal loop itself is unstable.
    let up = Family::table2().uncertain_plant();
    let search = DesignSearch::new(&up).unwrap();
    let design = Design::imc_pd(&search, 0.05).unwrap();
    check_design(&search, &design, "table 2 at 0.05").unwrap();
    // A tau-only box under a PID whose k_N peak (1.2555 at 42.95 rad/s) is a vertex on the
    // critical line: the worst member is that vertex there, and it is unstable.
    let taus = [
        0.0003886824868075592,
        0.0004224665197318691,
        0.0034119782420470295,
        0.0017362303496514285,
        0.0039770731349316685,
        0.0024044305728849803,
        0.0030917676334829293,
        0.0032949011338273275,
    ];
    let rows: Vec<_> = taus
        .iter()
        .map(|&t| (0.014084833385668237, t, 0.0002519037404288065))
        .collect();
    let up = family_of(&rows);
    let search = DesignSearch::new(&up).unwrap();
    let c = Controller::pid(509.99976, 131765.761165546, 0.49452, 1.7523518869941077e-05).unwrap();
    let design = Design::free(&search, c).unwrap();
    check_design(&search, &design, "tau-only PID").unwrap();
    let a = analyse(&search, &design).unwrap();
    let w = a.worst_member(&search, None).unwrap();
    assert!(
        (w.omega_rad_s / a.peaks.cdt.omega_rad_s - 1.0).abs() < 1e-9,
        "{w:?}"
    );
    assert!(
        (w.k_n - a.peaks.cdt.value).abs() < 1e-9 && w.k_n > 1.0,
        "{w:?}"
    );
    assert_eq!(w.kind, WorstKind::CriticalPerturbation);
    assert_eq!(w.plant.tau(), 0.0039770731349316685);
    // A theta-only box under a PID (50 of 125 grid members unstable).
    let thetas = [
        0.21966785947176853,
        0.09602724805270521,
        0.24990337742967314,
        0.0645933173168031,
        0.1644151980071672,
        0.2570118577383443,
        0.3121806771958893,
        0.05729402395580832,
    ];
    let rows: Vec<_> = thetas
        .iter()
        .map(|&t| (0.004441065732870514, 0.0028141819381879785, t))
        .collect();
    let up = family_of(&rows);
    let search = DesignSearch::new(&up).unwrap();
    let c = Controller::pid(
        101.74762403895318,
        521.7937085052575,
        0.368918894399993,
        0.0006752673973247459,
    )
    .unwrap();
    check_design(
        &search,
        &Design::free(&search, c).unwrap(),
        "theta-only PID",
    )
    .unwrap();
    // Below its nominal limit, the same family's IMC-PD: unstable, the nominal or a member
    // further right.
    let design = Design::imc_pd(&search, 0.05).unwrap();
    check_design(&search, &design, "theta-only at 0.05").unwrap();
}

#[test]
fn a_long_delay_beside_a_fast_lag_is_analysed_whole() {
    use robust_servo_core::analysis::{Design, analyse};
    use robust_servo_core::model::Controller;
    // theta ~ 35 .. 52 s, tau ~ 4e-4 s: the trace turns through ~1e4 full turns at once.
    let up = family_of(&[
        (
            0.0027223588973681865,
            0.0004339860641827759,
            34.924125699290286,
        ),
        (
            0.0019807234999885404,
            0.0006202575914330404,
            35.41766634709236,
        ),
        (
            0.0025457586084153545,
            0.0024840292563733037,
            46.37376302909152,
        ),
        (
            0.0024822097353387022,
            0.0016839776488343596,
            51.80291824133293,
        ),
        (
            0.002611371599933155,
            0.0022206440177421076,
            39.71440446250457,
        ),
        (
            0.0023982528833036746,
            0.0004898916769133112,
            45.899395443322426,
        ),
        (
            0.0014750429301004604,
            0.002088217233820189,
            40.61097308389107,
        ),
        (
            0.0025042563459586713,
            0.00040227485360861407,
            42.54075910169139,
        ),
    ]);
    let search = DesignSearch::new(&up).unwrap();
    let c = Controller::pd(366.16788248364156, 344012.74732184724, 0.0).unwrap();
    let design = Design::free(&search, c).unwrap();
    let a = analyse(&search, &design).unwrap();
    // The nominal is unstable under it: its own closed loop by the winding count.
    assert!(!a.verdicts.nominal_stable);
    assert!(unstable_roots(&c, &up.nominal()).is_some_and(|n| n > 0));
    check_design(&search, &design, "margins_slow PD").unwrap();
}
