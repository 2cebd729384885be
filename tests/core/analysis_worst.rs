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
