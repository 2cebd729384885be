//! The campaign on the simulated servo reproduces the trends of Table 2, and the
//! incremental runner gives the parallel campaign's result.

use robust_servo_core::ident::{CampaignRunner, run_campaign, setpoint_levels};
use robust_servo_core::model::Family;
use robust_servo_core::sim::ServoParams;

/// Spearman-free trend measure: the fraction of ordered pairs (i < j) with x_i < x_j.
fn increasing_fraction(x: &[f64]) -> f64 {
    let mut up = 0;
    let mut all = 0;
    for i in 0..x.len() {
        for j in i + 1..x.len() {
            all += 1;
            if x[j] > x[i] {
                up += 1;
            }
        }
    }
    up as f64 / all as f64
}

#[test]
fn campaign_reproduces_table2_trends() {
    let res = run_campaign(&ServoParams::default(), 0).unwrap();
    assert_eq!(res.members.len(), 8);
    let k: Vec<f64> = res.members.iter().map(|m| m.params.k()).collect();
    let tau: Vec<f64> = res.members.iter().map(|m| m.params.tau()).collect();
    let theta: Vec<f64> = res.members.iter().map(|m| m.params.theta()).collect();
    // K and tau grow, theta shrinks with the amplitude (Table 2): most ordered pairs of
    // members follow the trend, and the largest amplitude differs from the smallest two in
    // the paper's direction.
    assert!(increasing_fraction(&k) > 0.8, "K {k:?}");
    assert!(increasing_fraction(&tau) > 0.9, "tau {tau:?}");
    assert!(increasing_fraction(&theta) < 0.15, "theta {theta:?}");
    assert!(k[7] > k[0] && k[7] > k[1], "K {k:?}");
    assert!(tau[7] > tau[0] && tau[7] > tau[1], "tau {tau:?}");
    assert!(
        theta[7] < theta[0] && theta[7] < theta[1],
        "theta {theta:?}"
    );
    // By a clear margin, as in Table 2 (there: tau x4.1, theta x0.46 from 1/8 to 1 rev,
    // K of the upper four amplitudes 0.27 above the lower four).
    let half_mean = |x: &[f64], upper: bool| {
        let h = if upper { &x[4..] } else { &x[..4] };
        h.iter().sum::<f64>() / 4.0
    };
    assert!(tau[7] > 2.5 * tau[0], "tau {tau:?}");
    assert!(theta[0] > 1.8 * theta[7], "theta {theta:?}");
    assert!(half_mean(&k, true) > half_mean(&k, false) + 0.08, "K {k:?}");
    assert!(
        half_mean(&tau, true) > 1.3 * half_mean(&tau, false),
        "tau {tau:?}"
    );
    assert!(
        half_mean(&theta, true) < 0.8 * half_mean(&theta, false),
        "theta {theta:?}"
    );
    // Values of Table 2's size (within a factor of 2 of its range).
    let t2 = Family::table2().param_box();
    let b = res.param_box;
    assert!(
        b.k().lo() > 0.5 * t2.k().lo() && b.k().hi() < 2.0 * t2.k().hi(),
        "{b:?}"
    );
    assert!(
        b.tau().lo() > 0.5 * t2.tau().lo() && b.tau().hi() < 2.0 * t2.tau().hi(),
        "{b:?}"
    );
    assert!(
        b.theta().lo() > 0.5 * t2.theta().lo() && b.theta().hi() < 2.0 * t2.theta().hi(),
        "{b:?}"
    );
    // and a spread of Table 2's size (at least half of its range).
    assert!(
        b.tau().hi() - b.tau().lo() > 0.5 * (t2.tau().hi() - t2.tau().lo()),
        "{b:?}"
    );
    assert!(
        b.theta().hi() - b.theta().lo() > 0.5 * (t2.theta().hi() - t2.theta().lo()),
        "{b:?}"
    );
    // Every experiment was fitted and the nominal is the members' mean.
    for m in &res.members {
        assert!(m.identification.experiments.len() >= 4);
        assert!(
            m.identification
                .experiments
                .iter()
                .all(|e| e.rms_rev.is_finite())
        );
    }
    let mean_k = k.iter().sum::<f64>() / 8.0;
    assert!((res.nominal.k() - mean_k).abs() < 1e-12);
    // The family round-trips through the CSV that --family reads.
    let f = Family::from_csv_str(&res.family.to_csv_string(), "campaign").unwrap();
    assert_eq!(f.members().len(), 8);
}

#[test]
fn runner_matches_parallel_campaign() {
    let servo = ServoParams::default();
    let par = run_campaign(&servo, 5).unwrap();
    let mut runner = CampaignRunner::new(servo, 5);
    let mut last = 0.0;
    let mut steps = 0;
    while !runner.is_done() {
        let p = runner.step();
        assert!(p >= last && p <= 1.0);
        last = p;
        steps += 1;
        assert!(steps < 10_000);
    }
    assert_eq!(last, 1.0);
    assert!(steps > 8, "the work is sliced: {steps} steps");
    let inc = runner.result().unwrap();
    assert_eq!(inc.family, par.family);
}

#[test]
fn setpoint_sequences_cover_the_operating_space_both_ways() {
    // 1/4 rev is Table 1's schedule, in its order: the (from, to) pairs of its rows.
    let text = include_str!("../table1_quarter_rev.csv");
    let table1: Vec<(f64, f64)> = text
        .lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let f: Vec<f64> = l.split(',').map(|x| x.trim().parse().unwrap()).collect();
            (f[0], f[1])
        })
        .collect();
    let quarter = setpoint_levels(0.25);
    let pairs: Vec<(f64, f64)> = quarter.windows(2).map(|w| (w[0], w[1])).collect();
    assert_eq!(pairs, table1);
    for (a, reach) in [
        (0.125, 0.5),
        (0.375, 0.375),
        (0.5, 0.5),
        (0.625, 0.3125),
        (0.75, 0.375),
        (0.875, 0.4375),
        (1.0, 0.5),
        (0.3, 0.45),
    ] {
        let l = setpoint_levels(a);
        assert!(l.len() > 4, "{a}: at least four experiments");
        let (lo, hi) = l
            .iter()
            .fold((f64::MAX, f64::MIN), |(lo, hi), &x| (lo.min(x), hi.max(x)));
        assert!(
            (hi - reach).abs() < 1e-9 && (lo + reach).abs() < 1e-9,
            "{a}: {l:?}"
        );
        assert!(l.windows(2).all(|w| ((w[1] - w[0]).abs() - a).abs() < 1e-9));
        let ups = l.windows(2).filter(|w| w[1] > w[0]).count();
        assert_eq!(2 * ups, l.len() - 1, "{a}: as many steps up as down");
        assert!(
            (l[0] - l[l.len() - 1]).abs() < 1e-9,
            "{a}: ends where it began"
        );
    }
    // Past the operating space, or not a step: nothing to do.
    assert_eq!(setpoint_levels(1.5).len(), 1);
    assert_eq!(setpoint_levels(0.0).len(), 1);
}

#[test]
fn table1_mean_is_table2_quarter_row() {
    // Averaging as in the paper: the mean of Table 1's eight experiments is Table 2's row.
    let text = include_str!("../table1_quarter_rev.csv");
    let mut rows = 0;
    let mut s = [0.0; 3];
    for line in text.lines().skip(1).filter(|l| !l.trim().is_empty()) {
        let f: Vec<f64> = line
            .split(',')
            .skip(2)
            .map(|x| x.trim().parse().unwrap())
            .collect();
        for i in 0..3 {
            s[i] += f[i];
        }
        rows += 1;
    }
    assert_eq!(rows, 8);
    let q = Family::table2().members()[1].params;
    assert!((s[0] / 8.0 - q.k()).abs() < 6e-4, "{}", s[0] / 8.0);
    assert!((s[1] / 8.0 - q.tau()).abs() < 6e-4, "{}", s[1] / 8.0);
    assert!((s[2] / 8.0 - q.theta()).abs() < 6e-4, "{}", s[2] / 8.0);
}

#[test]
fn invalid_servo_is_an_error() {
    let bad = ServoParams {
        sample_period_s: 0.0,
        ..ServoParams::default()
    };
    assert!(run_campaign(&bad, 0).is_err());
    let mut r = CampaignRunner::new(bad, 0);
    r.step();
    assert!(r.is_done() && r.result().is_none() && r.error().is_some());
}
