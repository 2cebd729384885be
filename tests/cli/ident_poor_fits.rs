//! Fits that end at a bound of the fit's box or leave a residual far above the record's
//! noise, and records with no usable experiment.
//!
//! The records come from a simulation written here, independently of the library: the
//! plant K e^{-theta s}/(s (tau s + 1)) integrated by RK4 (40 steps) on each sub-interval
//! over which the delayed, held input is constant, under proportional control
//! u_k = kp (r_k - y_k).

use crate::cli_support::run_cli;
use robust_servo_core::ident::{
    IdentError, IdentifyOptions, Record, Unusable, identify, identify_with,
};
use robust_servo_core::model::PlantParams;

/// The state: position y, velocity v and, with an actuator lag, the lagged input a.
#[derive(Clone, Copy)]
struct State {
    y: f64,
    v: f64,
    a: f64,
}

/// RK4 over `len` s with the input w held, `n` steps, of y' = v, tau v' = -v + K a and,
/// with `lag_s` > 0, lag_s a' = w - a (else a = w).
fn rk4(q: &PlantParams, lag_s: f64, s: &mut State, w: f64, len: f64, n: usize) {
    if len <= 0.0 {
        return;
    }
    let h = len / n as f64;
    let f = |x: State| -> State {
        let a = if lag_s > 0.0 { x.a } else { w };
        State {
            y: x.v,
            v: (q.k() * a - x.v) / q.tau(),
            a: if lag_s > 0.0 { (w - x.a) / lag_s } else { 0.0 },
        }
    };
    let add = |x: State, d: State, c: f64| State {
        y: x.y + c * d.y,
        v: x.v + c * d.v,
        a: x.a + c * d.a,
    };
    for _ in 0..n {
        let k1 = f(*s);
        let k2 = f(add(*s, k1, 0.5 * h));
        let k3 = f(add(*s, k2, 0.5 * h));
        let k4 = f(add(*s, k3, h));
        s.y += h / 6.0 * (k1.y + 2.0 * k2.y + 2.0 * k3.y + k4.y);
        s.v += h / 6.0 * (k1.v + 2.0 * k2.v + 2.0 * k3.v + k4.v);
        s.a += h / 6.0 * (k1.a + 2.0 * k2.a + 2.0 * k3.a + k4.a);
    }
}

/// A noise-free closed-loop record at period `t`: from rest at 0, the set points `levels`
/// each held `hold_s`, u_k = kp (r_k - y_k), the plant's input through an actuator lag of
/// `lag_s` (0: none).
fn p_loop_record_lag(
    q: &PlantParams,
    kp: f64,
    t: f64,
    levels: &[f64],
    hold_s: f64,
    lag_s: f64,
) -> Record {
    let hold = (hold_s / t).round() as usize;
    let d = (q.theta() / t).floor() as isize;
    let phi = q.theta() - d as f64 * t;
    let mut x = State {
        y: 0.0,
        v: 0.0,
        a: 0.0,
    };
    let (mut ts, mut r, mut u, mut ym) = (vec![], vec![], vec![], vec![]);
    let mut k = 0usize;
    for &level in levels {
        for _ in 0..hold {
            ts.push(k as f64 * t);
            r.push(level);
            u.push(kp * (level - x.y));
            ym.push(x.y);
            let get = |i: isize| if i < 0 { 0.0 } else { u[i as usize] };
            let ki = k as isize;
            rk4(q, lag_s, &mut x, get(ki - d - 1), phi, 40);
            rk4(q, lag_s, &mut x, get(ki - d), t - phi, 40);
            k += 1;
        }
    }
    Record::new(ts, r, u, ym, "p-loop").unwrap()
}

/// [`p_loop_record_lag`] without the actuator lag.
fn p_loop_record(q: &PlantParams, kp: f64, t: f64, levels: &[f64], hold_s: f64) -> Record {
    p_loop_record_lag(q, kp, t, levels, hold_s, 0.0)
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

fn tmp(name: &str, text: &str) -> std::path::PathBuf {
    crate::cli_support::temp_file("ident-poor-fits", name, text)
}

/// The plant of the noise-free record that was fitted with theta -> 0 and tau +12 %: its
/// grid start sits at theta -> 0, from which the fit cannot leave.
fn slow_plant() -> PlantParams {
    PlantParams::new(14.47, 1.504, 0.1797).unwrap()
}

/// Its record: P gain 0.1 (unity P would be unstable with this delay), four set points
/// held 20 s each, T = 8.4 ms.
fn slow_plant_record() -> Record {
    p_loop_record(&slow_plant(), 0.1, 0.0084, &[0.25, 0.5, 0.25, 0.0], 20.0)
}

#[test]
fn noise_free_k14_47_tau1_504_theta0_1797_is_recovered() {
    let q = slow_plant();
    let id = identify(&slow_plant_record()).unwrap();
    assert_eq!(id.experiments.len(), 4);
    assert_eq!(id.used, 4);
    for e in &id.experiments {
        assert!(e.used, "{}", e.reason_text());
        assert!(
            rel(e.params.k(), q.k()) < 1e-4,
            "K {} vs {}",
            e.params.k(),
            q.k()
        );
        assert!(
            rel(e.params.tau(), q.tau()) < 1e-4,
            "tau {} vs {}",
            e.params.tau(),
            q.tau()
        );
        assert!(
            rel(e.params.theta(), q.theta()) < 1e-4,
            "theta {} vs {}",
            e.params.theta(),
            q.theta()
        );
        assert!(e.at_bound.is_empty() && e.accepted.is_empty());
    }
}

/// A delay-free plant: its best fit sits at theta's lower bound.
fn delay_free_record() -> Record {
    let q = PlantParams::new(2.6, 0.26, 0.0).unwrap();
    p_loop_record(&q, 1.0, 0.0084, &[0.25, 0.5, 0.25, 0.0], 4.0)
}

#[test]
fn a_fit_at_thetas_lower_bound_is_refused_and_accepted_by_the_option() {
    let rec = delay_free_record();
    let err = identify(&rec).unwrap_err();
    let IdentError::NoUsableExperiments { experiments, .. } = &err else {
        panic!("{err:?}");
    };
    assert_eq!(experiments.len(), 4);
    for e in experiments {
        assert!(
            e.reasons
                .iter()
                .any(|r| matches!(r, Unusable::DelayAtZero { .. })),
            "{}",
            e.reason_text()
        );
        assert!(e.params.theta() < 1e-5, "theta {}", e.params.theta());
    }
    let text = err.to_string();
    assert!(text.contains("theta at its lower bound"), "{text}");
    assert!(text.contains("no delay"), "{text}");

    let id = identify_with(&rec, &IdentifyOptions::ACCEPT_POOR_FITS).unwrap();
    assert_eq!(id.used, 4);
    for e in &id.experiments {
        assert!(e.used && e.reasons.is_empty());
        assert!(
            e.accepted
                .iter()
                .any(|r| matches!(r, Unusable::DelayAtZero { .. })),
            "{:?}",
            e.accepted
        );
        // The plant: K and tau to 0.1 %, no delay; theta's standard error is not theta's
        // vanishing `theta se(ln theta)` but a one-sided one in seconds.
        assert!(rel(e.params.k(), 2.6) < 1e-3 && rel(e.params.tau(), 0.26) < 1e-3);
        let se = e.std_error.unwrap();
        assert!(
            se.theta_s > 1e-9 && se.theta_s < 1e-3,
            "se(theta) {}",
            se.theta_s
        );
    }
}

#[test]
fn cli_marks_fits_accepted_by_the_flag() {
    let p = tmp("delay-free.csv", &delay_free_record().to_csv_string());
    let file = p.to_str().unwrap();
    let (code, out, err) = run_cli(&["identify", file]);
    assert_eq!(code, 2, "{out}");
    assert!(err.contains("theta at its lower bound"), "{err}");
    assert!(err.contains("--accept-poor-fits"), "{err}");
    let (code, out, err) = run_cli(&["identify", file, "--accept-poor-fits"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("4 used"), "{out}");
    assert_eq!(
        out.matches("accepted by --accept-poor-fits: theta at its lower bound")
            .count(),
        4,
        "{out}"
    );
    let (code, out, err) = run_cli(&["identify", file, "--accept-poor-fits", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    for e in v["experiments"].as_array().unwrap() {
        assert_eq!(e["used"], serde_json::json!(true));
        let why = e["accepted_by_flag"].as_str().unwrap();
        assert!(why.contains("theta at its lower bound"), "{why}");
    }
}

/// A record the model cannot explain to its noise: noise-free, the plant's input through
/// an actuator lag of 20 ms that the model lacks.
fn lagged_record() -> Record {
    let q = PlantParams::new(2.6, 0.26, 0.1).unwrap();
    p_loop_record_lag(&q, 1.0, 0.0084, &[0.25, 0.5, 0.25, 0.0], 4.0, 0.02)
}

#[test]
fn a_residual_far_above_the_noise_is_refused_and_accepted_by_the_option() {
    let rec = lagged_record();
    let err = identify(&rec).unwrap_err();
    let IdentError::NoUsableExperiments { experiments, .. } = &err else {
        panic!("{err:?}");
    };
    for e in experiments {
        let Some(Unusable::ResidualAboveNoise {
            rms_rev,
            limit_rev,
            noise_rev,
        }) = e
            .reasons
            .iter()
            .find(|r| matches!(r, Unusable::ResidualAboveNoise { .. }))
        else {
            panic!("{}", e.reason_text());
        };
        assert!(rms_rev > limit_rev && *limit_rev >= 3.0 * noise_rev);
        assert!((rms_rev / noise_rev - e.rms_to_noise).abs() < 1e-9 * e.rms_to_noise);
    }
    assert!(err.to_string().contains("times the noise"), "{err}");
    let id = identify_with(&rec, &IdentifyOptions::ACCEPT_POOR_FITS).unwrap();
    assert_eq!(id.used, id.experiments.len());
    assert!(id.experiments.iter().all(|e| {
        e.accepted
            .iter()
            .any(|r| matches!(r, Unusable::ResidualAboveNoise { .. }))
    }));
}

#[test]
fn the_refused_summary_counts_every_experiment_and_lists_five() {
    // 40 steps held 0.5 s: not settled (and, from the second on, not from rest).
    let levels: Vec<f64> = (0..40)
        .map(|i| if i % 2 == 0 { 0.25 } else { 0.0 })
        .collect();
    let rec = p_loop_record(
        &PlantParams::new(2.6, 0.26, 0.1).unwrap(),
        1.0,
        0.0084,
        &levels,
        0.5,
    );
    let err = identify(&rec).unwrap_err();
    let text = err.to_string();
    let IdentError::NoUsableExperiments { experiments, .. } = &err else {
        panic!("{err:?}");
    };
    let n = experiments.len();
    assert_eq!(n, 40, "{text}");
    assert!(
        text.contains("none of the 40 experiments is usable"),
        "{text}"
    );
    let listed = text
        .lines()
        .filter(|l| l.trim_start().starts_with("experiment "))
        .count();
    assert_eq!(listed, 5, "{text}");
    assert!(text.contains("and 35 more"), "{text}");
    // The counts: lines "<count>  <reasons>" between the header and the list.
    let counts: usize = text
        .lines()
        .filter_map(|l| {
            let mut w = l.split_whitespace();
            let c = w.next()?.parse::<usize>().ok()?;
            w.next().map(|_| c)
        })
        .sum();
    assert_eq!(counts, n, "{text}");

    // The CLI: the summary on stderr, every experiment in --json.
    let p = tmp("short-holds.csv", &rec.to_csv_string());
    let file = p.to_str().unwrap();
    let (code, out, err) = run_cli(&["identify", file]);
    assert_eq!(code, 2);
    assert!(out.is_empty(), "{out}");
    let listed = err
        .lines()
        .filter(|l| l.trim_start().starts_with("experiment "))
        .count();
    assert_eq!(listed, 5, "{err}");
    assert!(err.contains("--json lists every experiment"), "{err}");
    let (code, out, err) = run_cli(&["identify", file, "--json"]);
    assert_eq!(code, 2, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let ex = v["experiments"].as_array().unwrap();
    assert_eq!(ex.len(), 40);
    assert!(ex.iter().all(|e| {
        e["used"] == serde_json::json!(false)
            && e["reason"]
                .as_str()
                .is_some_and(|r| r.contains("not settled"))
    }));
    let sum: u64 = v["reason_counts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["experiments"].as_u64().unwrap())
        .sum();
    assert_eq!(sum, 40);
    assert_eq!(v["experiments_used"], serde_json::json!(0));
}
