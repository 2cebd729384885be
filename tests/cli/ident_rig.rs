//! Identification of records as a rig gives them: measurement noise, a
//! 4096-count encoder, an absolute position offset, a slow sensor drift and a short first
//! rest, and records that must be reported unusable (u all zero, u negated, steps held
//! 0.5 s, a huge value).
//!
//! The records come from a simulation written here, independently of the library: the
//! plant K e^{-theta s}/(s (tau s + 1)) is integrated by RK4 on a fine grid of T/20 with the
//! delay an exact number of fine steps (theta is chosen on that grid), the input held
//! between the controller's samples (ZOH), unity P control u_k = r_k - y_k on the measured
//! output. The rig's effects are added here with a seeded RNG.

use crate::cli_support::run_cli;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use robust_servo_core::ident::{
    IdentError, IdentifyOptions, Record, Unusable, identify, identify_with, split_experiments,
};
use robust_servo_core::model::{Family, PlantParams};
use robust_servo_core::seeded::SeededRng;

const T: f64 = 0.0084;
/// Fine steps per sample period.
const FINE: usize = 20;

/// The rig's effects on the measurement.
#[derive(Clone, Copy)]
struct Rig {
    noise_rev: f64,
    /// Encoder counts per revolution (0: no quantisation).
    counts_per_rev: f64,
    /// Absolute position at the start (the set points are relative to it), rev.
    offset_rev: f64,
    /// Sensor drift, rev/s.
    drift_rev_s: f64,
    /// The rest at the start, s.
    first_rest_s: f64,
    /// How long each set point is held (unless the step says otherwise), s.
    hold_s: f64,
}

impl Rig {
    fn realistic(noise_rev: f64) -> Self {
        Self {
            noise_rev,
            counts_per_rev: 4096.0,
            offset_rev: 0.3,
            drift_rev_s: 2e-4,
            first_rest_s: 0.3,
            hold_s: 4.0,
        }
    }
}

/// A plant whose theta lies on the fine grid (an integer number of T / FINE).
fn on_grid(k: f64, tau: f64, theta: f64) -> PlantParams {
    let h = T / FINE as f64;
    PlantParams::new(k, tau, (theta / h).round() * h).unwrap()
}

/// The closed-loop record: a rest of `first_rest_s` at the offset, then the set points
/// `offset + levels[i]` each held `hold_s`.
fn rig_record(q: &PlantParams, levels: &[f64], rig: &Rig, seed: u64) -> Record {
    let steps: Vec<(f64, f64)> = levels.iter().map(|&l| (l, rig.hold_s)).collect();
    rig_record_steps(q, &steps, rig, seed)
}

/// As [`rig_record`] with a hold time per set point: `(level, hold_s)`.
fn rig_record_steps(q: &PlantParams, steps: &[(f64, f64)], rig: &Rig, seed: u64) -> Record {
    let mut rng = SeededRng::seed_from_u64(seed);
    let normal = Normal::new(0.0, rig.noise_rev.max(1e-300)).unwrap();
    let h = T / FINE as f64;
    let delay_fine = (q.theta() / h).round() as usize;
    let rest = (rig.first_rest_s / T).round() as usize;
    let mut r_seq = vec![rig.offset_rev; rest];
    for &(l, hold_s) in steps {
        let hold = (hold_s / T).round() as usize;
        r_seq.extend(std::iter::repeat_n(rig.offset_rev + l, hold));
    }
    // Plant state (true position, velocity) and the fine-grid history of the plant input.
    let (mut y, mut v) = (rig.offset_rev, 0.0_f64);
    let mut u_fine: Vec<f64> = Vec::with_capacity(r_seq.len() * FINE);
    let (mut t, mut r, mut u, mut ym) = (vec![], vec![], vec![], vec![]);
    let f = |v: f64, w: f64| (q.k() * w - v) / q.tau();
    for (k, &rk) in r_seq.iter().enumerate() {
        let tk = k as f64 * T;
        let mut meas = y + rig.drift_rev_s * tk;
        if rig.noise_rev > 0.0 {
            meas += normal.sample(&mut rng);
        }
        if rig.counts_per_rev > 0.0 {
            meas = (meas * rig.counts_per_rev).round() / rig.counts_per_rev;
        }
        let uk = rk - meas;
        t.push(tk);
        r.push(rk);
        u.push(uk);
        ym.push(meas);
        for _ in 0..FINE {
            u_fine.push(uk);
            let i = u_fine.len() - 1;
            let w = if i >= delay_fine {
                u_fine[i - delay_fine]
            } else {
                0.0
            };
            // RK4 of y' = v, v' = (K w - v) / tau with w constant over the fine step.
            let (k1y, k1v) = (v, f(v, w));
            let (k2y, k2v) = (v + 0.5 * h * k1v, f(v + 0.5 * h * k1v, w));
            let (k3y, k3v) = (v + 0.5 * h * k2v, f(v + 0.5 * h * k2v, w));
            let (k4y, k4v) = (v + h * k3v, f(v + h * k3v, w));
            y += h / 6.0 * (k1y + 2.0 * k2y + 2.0 * k3y + k4y);
            v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        }
    }
    Record::new(t, r, u, ym, "rig").unwrap()
}

/// The eight quarter-revolution experiments of Table 1 (relative to the rest).
fn quarter_levels() -> Vec<f64> {
    vec![0.25, 0.5, 0.25, 0.0, -0.25, -0.5, -0.25, 0.0]
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

fn plants() -> [PlantParams; 3] {
    [
        on_grid(2.6033, 0.2572, 0.1011),
        on_grid(2.2858, 0.0883, 0.1499),
        on_grid(2.9354, 0.3658, 0.0687),
    ]
}

#[test]
fn rig_records_identify_within_three_percent() {
    for q in plants() {
        for seed in [1, 2, 3] {
            let rec = rig_record(&q, &quarter_levels(), &Rig::realistic(0.002), seed);
            let id = identify(&rec).unwrap();
            // The first rest is no experiment: eight experiments, the first at the step.
            assert_eq!(id.experiments.len(), 8, "{q:?} seed {seed}");
            let first = &id.experiments[0];
            assert!(
                (first.from_s - 0.3).abs() < 1.5 * T,
                "first experiment at {} s",
                first.from_s
            );
            assert!((first.to_rev - first.from_rev - 0.25).abs() < 0.01);
            assert_eq!(id.used, 8, "{:?}", id.experiments[0].reasons);
            let m = id.mean;
            assert!(rel(m.k(), q.k()) < 0.03, "K {} vs {}", m.k(), q.k());
            assert!(
                rel(m.tau(), q.tau()) < 0.03,
                "tau {} vs {}",
                m.tau(),
                q.tau()
            );
            assert!(
                rel(m.theta(), q.theta()) < 0.03,
                "theta {} vs {}",
                m.theta(),
                q.theta()
            );
            // The noise estimate finds the rig's noise (plus the encoder's quantisation).
            let expect = (0.002f64.powi(2) + (1.0 / 4096.0f64).powi(2) / 12.0).sqrt();
            assert!(
                rel(id.noise.sigma_rev, expect) < 0.15,
                "noise {} vs {expect}",
                id.noise.sigma_rev
            );
        }
    }
}

#[test]
fn a_long_noisy_rest_at_the_start_is_no_experiment() {
    // A record that starts at rest with noise, y at 0 and r at 0.
    let q = on_grid(2.6033, 0.2572, 0.1011);
    let rig = Rig {
        offset_rev: 0.0,
        drift_rev_s: 0.0,
        first_rest_s: 4.0,
        counts_per_rev: 0.0,
        ..Rig::realistic(0.001)
    };
    let rec = rig_record(&q, &quarter_levels(), &rig, 11);
    let spans = split_experiments(&rec);
    assert_eq!(spans.len(), 8);
    assert!(spans[0].start > 0 && (spans[0].to_rev - 0.25).abs() < 1e-12);
    let id = identify(&rec).unwrap();
    assert_eq!(id.used, 8);
    assert!(rel(id.mean.k(), q.k()) < 0.02, "{:?}", id.mean);
    assert!(rel(id.mean.tau(), q.tau()) < 0.02, "{:?}", id.mean);
    assert!(rel(id.mean.theta(), q.theta()) < 0.02, "{:?}", id.mean);
}

#[test]
fn small_set_point_wiggles_below_the_noise_threshold_are_no_experiment() {
    // The set point moves by 1/10 of the noise: that is no set-point change.
    let q = on_grid(2.6033, 0.2572, 0.1011);
    let levels = [0.0002, 0.25, 0.2502, 0.0];
    let rec = rig_record(&q, &levels, &Rig::realistic(0.002), 4);
    let spans = split_experiments(&rec);
    assert_eq!(spans.len(), 2, "{spans:?}");
    assert!(spans.iter().all(|s| (s.to_rev - s.from_rev).abs() > 0.2));
}

#[test]
fn the_free_initial_output_removes_the_pinning_bias() {
    // Pinning each experiment's initial output to its first noisy sample biases theta by
    // about +5 % at a noise of 0.002 rev; the fit with a free initial output has no such
    // bias: the mean over seeds is within 1 % of the truth.
    let q = on_grid(2.6033, 0.2572, 0.1011);
    let rig = Rig {
        drift_rev_s: 0.0,
        ..Rig::realistic(0.002)
    };
    let seeds = 1..=6;
    let n = seeds.clone().count() as f64;
    let mut theta = 0.0;
    let mut k = 0.0;
    for seed in seeds {
        let id = identify(&rig_record(&q, &quarter_levels(), &rig, 100 + seed)).unwrap();
        theta += id.mean.theta() / n;
        k += id.mean.k() / n;
    }
    assert!(
        rel(theta, q.theta()) < 0.01,
        "theta {theta} vs {}",
        q.theta()
    );
    assert!(rel(k, q.k()) < 0.01, "K {k} vs {}", q.k());
}

#[test]
fn std_errors_cover_the_truth_and_shrink_with_the_noise() {
    let q = on_grid(2.6033, 0.2572, 0.1011);
    // Steps held 8 s, well settled: the standard errors describe the noise alone.
    let rig = |noise| Rig {
        drift_rev_s: 0.0,
        counts_per_rev: 0.0,
        hold_s: 8.0,
        ..Rig::realistic(noise)
    };
    let mut z2 = 0.0;
    let mut count = 0usize;
    let mut worst: f64 = 0.0;
    let mut se_big = Vec::new();
    for seed in 1..=6 {
        let id = identify(&rig_record(&q, &quarter_levels(), &rig(0.002), seed)).unwrap();
        for e in id.experiments.iter().filter(|e| e.used) {
            let se = e.std_error.unwrap();
            for z in [
                (e.params.k() - q.k()) / se.k,
                (e.params.tau() - q.tau()) / se.tau_s,
                (e.params.theta() - q.theta()) / se.theta_s,
            ] {
                z2 += z * z;
                count += 1;
                worst = worst.max(z.abs());
            }
            se_big.push(se);
        }
        // The mean's standard error covers the truth too.
        let m = id.mean;
        let s = id.mean_std_error;
        assert!((m.k() - q.k()).abs() < 4.0 * s.k, "{m:?} {s:?}");
        assert!((m.tau() - q.tau()).abs() < 4.0 * s.tau_s, "{m:?} {s:?}");
        assert!(
            (m.theta() - q.theta()).abs() < 4.0 * s.theta_s,
            "{m:?} {s:?}"
        );
    }
    assert!(count >= 100);
    // Truth within about 4 sigma, and the errors of the size the std errors say: the rms
    // of the z-scores near 1 (not 10 times too small or too large).
    let z_rms = (z2 / count as f64).sqrt();
    assert!(worst < 4.5, "largest |z| {worst}");
    assert!(z_rms > 0.5 && z_rms < 1.6, "rms z {z_rms}");
    // A quarter of the noise: standard errors about a quarter as large.
    let id = identify(&rig_record(&q, &quarter_levels(), &rig(0.0005), 1)).unwrap();
    let mean_se = |v: &[robust_servo_core::ident::ParamStdError]| {
        let n = v.len() as f64;
        (
            v.iter().map(|s| s.k).sum::<f64>() / n,
            v.iter().map(|s| s.theta_s).sum::<f64>() / n,
        )
    };
    let small: Vec<_> = id.experiments.iter().filter_map(|e| e.std_error).collect();
    let (kb, thb) = mean_se(&se_big);
    let (ks, ths) = mean_se(&small);
    for ratio in [kb / ks, thb / ths] {
        assert!(ratio > 3.0 && ratio < 5.5, "ratio of std errors {ratio}");
    }
}

/// A record with one column changed by `f`.
fn with_u(rec: &Record, f: impl Fn(f64) -> f64) -> Record {
    Record::new(
        rec.signals.t_s.clone(),
        rec.signals.r_rev.clone(),
        rec.signals.u.iter().map(|&v| f(v)).collect(),
        rec.signals.y_rev.clone(),
        "bad",
    )
    .unwrap()
}

fn no_usable(rec: &Record) -> String {
    match identify(rec) {
        Err(e @ IdentError::NoUsableExperiments { .. }) => e.to_string(),
        other => panic!("expected no usable experiment, got {other:?}"),
    }
}

#[test]
fn u_all_zero_is_not_identifiable() {
    let q = on_grid(2.6033, 0.2572, 0.1011);
    let rec = rig_record(&q, &quarter_levels(), &Rig::realistic(0.002), 1);
    let msg = no_usable(&with_u(&rec, |_| 0.0));
    assert!(msg.contains("not identifiable"), "{msg}");
}

#[test]
fn u_negated_is_unusable() {
    let q = on_grid(2.6033, 0.2572, 0.1011);
    let rec = rig_record(&q, &quarter_levels(), &Rig::realistic(0.002), 1);
    let msg = no_usable(&with_u(&rec, |v| -v));
    assert!(msg.contains("residual") || msg.contains("bound"), "{msg}");
}

#[test]
fn steps_held_half_a_second_are_not_settled() {
    let q = on_grid(2.6033, 0.2572, 0.1011);
    let rig = Rig {
        hold_s: 0.5,
        ..Rig::realistic(0.002)
    };
    let rec = rig_record(&q, &quarter_levels(), &rig, 1);
    let msg = no_usable(&rec);
    assert!(msg.contains("not settled"), "{msg}");
    // Every experiment is reported, none used, each with its reason.
    let spans = split_experiments(&rec);
    assert_eq!(spans.len(), 8);
    assert!(spans.iter().all(|s| !s.settled));
}

#[test]
fn one_good_experiment_among_bad_ones_is_the_mean() {
    // A step held 0.5 s (not settled), the next one therefore not from rest, the last one
    // from a settled rest: only the last is used, and it is the mean.
    let q = on_grid(2.6033, 0.2572, 0.1011);
    let rec = rig_record_steps(
        &q,
        &[(0.25, 0.5), (0.5, 4.0), (0.25, 4.0)],
        &Rig::realistic(0.001),
        3,
    );
    let id = identify(&rec).unwrap();
    assert_eq!(id.experiments.len(), 3);
    let e = &id.experiments;
    assert!(!e[0].used && e[0].reasons.contains(&Unusable::NotSettled));
    assert!(!e[1].used && e[1].reasons.contains(&Unusable::NotAtRest));
    assert!(e[2].used, "{:?}", e[2].reasons);
    assert_eq!(id.used, 1);
    assert_eq!(id.mean, e[2].params);
    assert!(rel(id.mean.k(), q.k()) < 0.03 && rel(id.mean.theta(), q.theta()) < 0.03);
    // Only the used one goes to the family.
    assert_eq!(id.family().unwrap().members().len(), 1);
}

fn tmp(name: &str, text: &str) -> std::path::PathBuf {
    crate::cli_support::temp_file("ident-rig", name, text)
}

#[test]
fn cli_reports_used_reason_std_errors_and_the_family() {
    let q = on_grid(2.6033, 0.2572, 0.1011);
    let rec = rig_record(&q, &quarter_levels(), &Rig::realistic(0.002), 2);
    let p = tmp("rig.csv", &rec.to_csv_string());
    let (code, out, err) = run_cli(&["identify", p.to_str().unwrap(), "--json"]);
    assert_eq!(code, 0, "{err}");
    assert!(!out.contains("null") && !out.contains("NaN"), "{out}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let ex = v["experiments"].as_array().unwrap();
    assert_eq!(ex.len(), 8);
    for e in ex {
        assert_eq!(e["used"], serde_json::json!(true), "{e}");
        assert!(e.get("reason").is_none());
        for name in ["K", "tau", "theta"] {
            let se = e["std_error"][name].as_f64().unwrap();
            let val = e[name].as_f64().unwrap();
            assert!(se > 0.0 && se < 0.1 * val, "{name} {val} +- {se}");
        }
    }
    let mean = &v["mean"];
    assert!(rel(mean["K"].as_f64().unwrap(), q.k()) < 0.03);
    assert!(mean["std_error"]["theta"].as_f64().unwrap() > 0.0);
    assert_eq!(mean["experiments_used"], serde_json::json!(8));

    // --family-csv: one member per used experiment, in the format --family reads.
    let (code, out, err) = run_cli(&["identify", p.to_str().unwrap(), "--family-csv"]);
    assert_eq!(code, 0, "{err}");
    let f = Family::from_csv_str(&out, "identified").unwrap();
    assert_eq!(f.members().len(), 8);
    for m in f.members() {
        assert!(rel(m.params.k(), q.k()) < 0.05, "{m:?}");
        assert!((m.amplitude_rev.unwrap() - 0.25).abs() < 0.01, "{m:?}");
    }
    let fam = tmp("family.csv", &out);
    let (code, _, err) = run_cli(&["analyze", "--family", fam.to_str().unwrap()]);
    assert_eq!(code, 0, "the family file is usable for a design: {err}");

    // The table names the verdict of each experiment.
    let (code, out, _) = run_cli(&["identify", p.to_str().unwrap()]);
    assert_eq!(code, 0);
    assert!(out.contains("8 used") && out.contains("+-"), "{out}");
}

#[test]
fn cli_bad_records_exit_2_without_nan() {
    let q = on_grid(2.6033, 0.2572, 0.1011);
    let rec = rig_record(&q, &quarter_levels(), &Rig::realistic(0.002), 1);
    let short = rig_record(
        &q,
        &quarter_levels(),
        &Rig {
            hold_s: 0.5,
            ..Rig::realistic(0.002)
        },
        1,
    );
    let mut huge = rec.clone();
    huge.signals.y_rev[100] = 1.7e308;
    let cases = [
        ("zero.csv", with_u(&rec, |_| 0.0).to_csv_string(), "usable"),
        (
            "negated.csv",
            with_u(&rec, |v| -v).to_csv_string(),
            "usable",
        ),
        ("short.csv", short.to_csv_string(), "settled"),
        ("huge.csv", huge.to_csv_string(), "out of range"),
    ];
    for (name, text, expect) in cases {
        let p = tmp(name, &text);
        for flag in ["--json", "--family-csv"] {
            let (code, out, err) = run_cli(&["identify", p.to_str().unwrap(), flag]);
            assert_eq!(code, 2, "{name} {flag}: {out}");
            if flag == "--json" && expect != "out of range" {
                // A refused record: every experiment's report on stdout.
                let v: serde_json::Value = serde_json::from_str(&out).unwrap();
                assert_eq!(v["experiments_used"], serde_json::json!(0), "{name}");
                assert_eq!(v["experiments"].as_array().unwrap().len(), 8, "{name}");
                assert!(
                    !out.contains("NaN") && !out.contains("null"),
                    "{name}: {out}"
                );
            } else {
                assert!(out.is_empty(), "{name}: {out}");
            }
            assert!(err.contains(expect), "{name}: {err}");
            assert!(
                !err.contains("NaN") && !err.contains("inf "),
                "{name}: {err}"
            );
        }
    }
}

/// Plants far from the paper's (whose numbers the fit's starting points were written in):
/// a slow low-gain one, a fast high-gain one and one without delay, each from a noise-free
/// record with encoder counts, held long enough for its own closed loop to settle.
#[test]
fn plants_far_from_the_papers_scale_identify() {
    let cases = [
        // (K, tau, theta, hold): closed-loop time constants about 1/K.
        (on_grid(0.3, 1.5, 0.3), 40.0),
        (on_grid(20.0, 0.02, 0.005), 1.0),
        (on_grid(2.6, 0.26, 0.0), 4.0),
        (on_grid(0.05, 2.0, 0.4), 200.0),
    ];
    for (q, hold_s) in cases {
        let rig = Rig {
            noise_rev: 0.0,
            counts_per_rev: 4096.0,
            offset_rev: 0.0,
            drift_rev_s: 0.0,
            first_rest_s: 0.3,
            hold_s,
        };
        let rec = rig_record(&q, &quarter_levels(), &rig, 1);
        // A plant without delay: its fits end at theta's lower bound (7 of the 8 here; one
        // finds a delay of 0.05 T in the encoder's counts), refused unless the option
        // accepts them.
        let options = if q.theta() == 0.0 {
            let at_zero = match identify(&rec) {
                Ok(id) => id.experiments,
                Err(IdentError::NoUsableExperiments { experiments, .. }) => experiments,
                Err(e) => panic!("{e}"),
            }
            .iter()
            .filter(|e| {
                e.reasons
                    .iter()
                    .any(|r| matches!(r, Unusable::DelayAtZero { .. }))
            })
            .count();
            assert!(at_zero >= 6, "{at_zero} of 8 at theta -> 0");
            IdentifyOptions::ACCEPT_POOR_FITS
        } else {
            IdentifyOptions::default()
        };
        let id = identify_with(&rec, &options).unwrap_or_else(|e| panic!("{q:?}: {e}"));
        assert_eq!(id.used, 8, "{q:?}: {:?}", id.experiments[0].reasons);
        let m = id.mean;
        assert!(rel(m.k(), q.k()) < 0.03, "{q:?}: K {}", m.k());
        assert!(rel(m.tau(), q.tau()) < 0.03, "{q:?}: tau {}", m.tau());
        assert!(
            (m.theta() - q.theta()).abs() < 0.03 * q.theta().max(T),
            "{q:?}: theta {}",
            m.theta()
        );
    }
}
