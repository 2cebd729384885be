//! The `simulate` subcommand, run as a binary.

use crate::cli_support::run_cli as run;

#[test]
fn simulate_nonlinear_csv() {
    let (code, out, err) = run(&["simulate", "--lambda", "0.265", "--step", "0.5"]);
    assert_eq!(code, 0, "{err}");
    let mut lines = out.lines();
    assert_eq!(lines.next(), Some("t,r,u,y"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    // 3 s at T = 0.0084 s.
    assert_eq!(rows.len(), (3.0_f64 / 0.0084).floor() as usize + 1);
    assert!(rows.iter().all(|r| r.len() == 4 && r[1] == 0.5));
    let y_end = rows.last().unwrap()[3];
    assert!((y_end - 0.5).abs() < 0.05, "final y {y_end}");
}

#[test]
fn simulate_linear_json_is_the_nominal_loop() {
    let (code, out, err) = run(&[
        "simulate",
        "--lambda",
        "0.3",
        "--step",
        "-0.25",
        "--model",
        "linear",
        "--duration",
        "2",
        "--format",
        "json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let t = v["t"].as_array().unwrap();
    let y = v["y"].as_array().unwrap();
    assert_eq!(t.len(), y.len());
    // y = A (t - theta0)/lambda on (theta0, 2 theta0], theta0 = 0.1011 (Table 2's nominal).
    for (t, y) in t.iter().zip(y) {
        let (t, y) = (t.as_f64().unwrap(), y.as_f64().unwrap());
        if t > 0.1011 && t <= 0.2022 {
            assert!(
                (y - (-0.25) * (t - 0.10110) / 0.3).abs() < 1e-6,
                "t {t}: {y}"
            );
        }
    }
    // L = e^(-theta0 s) / (lambda s) with theta0 / lambda = 0.337 < 1/e: the delayed integrator
    // does not oscillate, so a step has no overshoot, and after 2 s (over 6 lambda) it has
    // settled on the set point.
    let m = &v["metrics"];
    assert!(m["overshoot_pct"].as_f64().unwrap().abs() < 1e-6, "{m}");
    assert!(
        (m["final_fraction"].as_f64().unwrap() - 1.0).abs() < 1e-2,
        "{m}"
    );
    assert_eq!(m["settled"], serde_json::Value::Bool(true), "{m}");
    let settling = m["settling_time_s"].as_f64().unwrap();
    assert!(settling > 0.1011 && settling < 2.0, "{m}");
    // Normalised: y / y_final, so ending at 1.
    let norm = v["normalised"].as_array().unwrap();
    assert_eq!(norm.len(), t.len());
    assert!((norm.last().unwrap().as_f64().unwrap() - 1.0).abs() < 1e-2);
}

#[test]
fn simulate_errors_exit_2_without_panic() {
    for args in [
        vec!["simulate", "--lambda", "-1", "--step", "0.5"],
        vec!["simulate", "--lambda", "0.265", "--step", "3"],
        vec!["simulate", "--lambda", "0.265", "--step", "0"],
        vec![
            "simulate",
            "--lambda",
            "0.265",
            "--step",
            "0.5",
            "--duration",
            "-2",
        ],
        vec![
            "simulate",
            "--lambda",
            "0.265",
            "--step",
            "0.5",
            "--family",
            "/nonexistent.csv",
        ],
        vec![
            "simulate", "--lambda", "0.265", "--step", "0.5", "--model", "quantum",
        ],
    ] {
        let (code, out, err) = run(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(out.is_empty(), "{args:?}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(!err.trim().is_empty());
    }
    let (_, _, err) = run(&["simulate", "--lambda", "0.265", "--step", "3"]);
    assert!(err.contains("--step") && err.lines().count() == 1, "{err}");
}

/// `simulate --model linear` for families with tiny delays: bounded work (no allocation in
/// proportion to duration/theta), and the settled step of the delay-free loop
/// y = A (1 - e^{-t/lambda}), not a ramp.
#[test]
fn simulate_linear_with_tiny_delays_settles() {
    let dir = std::env::temp_dir().join(format!("robust_servo_tiny_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for theta in ["1e-9", "1e-300"] {
        let file = dir.join(format!("fam_{theta}.csv"));
        std::fs::write(&file, format!("label,K,tau,theta\na,2.6,0.25,{theta}\n")).unwrap();
        let (code, out, err) = run(&[
            "simulate",
            "--family",
            file.to_str().unwrap(),
            "--lambda",
            "0.265",
            "--step",
            "0.5",
            "--model",
            "linear",
            "--duration",
            "3600",
            "--format",
            "json",
        ]);
        assert_eq!(code, 0, "{theta}: {err}");
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        let t = v["t"].as_array().unwrap();
        let y = v["y"].as_array().unwrap();
        assert_eq!(t.len(), (3600.0_f64 / 0.0084 + 1e-9).floor() as usize + 1);
        for (t, y) in t.iter().zip(y).step_by(97) {
            let (t, y) = (t.as_f64().unwrap(), y.as_f64().unwrap());
            let exact = 0.5 * (1.0 - (-t / 0.265).exp());
            assert!((y - exact).abs() < 1e-7, "{theta}, t {t}: {y} vs {exact}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn sizes_past_their_bounds_are_errors_naming_the_flag() {
    for (args, flag) in [
        (
            vec![
                "valueset",
                "--lambda",
                "0.3",
                "--omega",
                "1",
                "--points",
                "18446744073709551615",
                "--json",
            ],
            "--points",
        ),
        (
            vec![
                "valueset", "--lambda", "0.3", "--omega", "1", "--points", "10001", "--json",
            ],
            "--points",
        ),
        (
            vec![
                "curves",
                "--lambda",
                "0.3",
                "--omega-range",
                "1,10,10000000",
            ],
            "--omega-range",
        ),
        (
            vec!["curves", "--lambda", "2", "--omega", "5e-324"],
            "--omega",
        ),
        (
            vec![
                "simulate",
                "--lambda",
                "0.3",
                "--step",
                "0.5",
                "--duration",
                "3601",
            ],
            "--duration",
        ),
    ] {
        let (code, out, err) = run(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(out.is_empty(), "{args:?}: {out}");
        assert!(
            err.contains(flag) && !err.contains("panicked"),
            "{args:?}: {err}"
        );
    }
    // Within the bounds the same commands work.
    let (code, out, err) = run(&["curves", "--lambda", "0.3", "--omega-range", "1,10,3"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(out.lines().count(), 4);
}

/// `servo-limit`: the servo's own lambda limit per amplitude, far below both lambda_min of
/// Table 2 (which it prints beside it), as JSON and as a table; bad steps exit 2.
#[test]
fn servo_limit_json_and_table() {
    let (code, out, err) = run(&["servo-limit", "--json", "--step", "0.25", "--step", "-0.5"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let disk = v["lambda_min_s"]["disk"].as_f64().unwrap();
    let cdt = v["lambda_min_s"]["cdt"].as_f64().unwrap();
    assert!(
        (disk - 0.2635).abs() < 2e-3 && (cdt - 0.196).abs() < 2e-3,
        "{v}"
    );
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    for r in rows {
        assert_eq!(r["outcome"], "limit", "{r}");
        let l = r["lambda_limit_s"].as_f64().unwrap();
        assert!(l > 0.005 && l < cdt, "{r}");
        assert!(r["fails_at_s"].as_f64().unwrap() < l);
    }
    assert!(v["small_signal_limit_s"].as_f64().unwrap() > 0.0);
    let (code, out, err) = run(&["servo-limit"]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("lambda_limit_s") && out.contains("lambda_min disk"),
        "{out}"
    );
    let (code, _, err) = run(&["servo-limit", "--step", "3"]);
    assert_eq!(code, 2, "{err}");
}

#[test]
fn simulate_json_metrics_are_against_the_set_point() {
    // lambda = 2 s: the 1/4 rev step ends about 6.5 % short in the 3 s window, outside the
    // 2 % band: not settled, whatever its own end value; the JSON says so.
    let (code, out, err) = run(&[
        "simulate", "--lambda", "2", "--step", "0.25", "--format", "json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let m = &v["metrics"];
    let y: Vec<f64> = v["y"]
        .as_array()
        .unwrap()
        .iter()
        .map(|y| y.as_f64().unwrap())
        .collect();
    let tail = &y[y.len() - y.len() / 20..];
    let mean = tail.iter().sum::<f64>() / tail.len() as f64;
    assert_eq!(m["settled"], serde_json::Value::Bool(false), "{m}");
    assert!(m["settling_time_s"].is_null(), "{m}");
    let fraction = m["final_fraction"].as_f64().unwrap();
    assert!((fraction - mean / 0.25).abs() < 1e-12, "{m}");
    assert!(fraction < 0.95 && fraction > 0.9, "{m}");
    // At the paper's design it settles, inside the window.
    let (code, out, err) = run(&[
        "simulate", "--lambda", "0.265", "--step", "0.25", "--format", "json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["metrics"]["settled"], serde_json::Value::Bool(true));
    let t = v["metrics"]["settling_time_s"].as_f64().unwrap();
    assert!(t > 0.0 && t < 3.0, "{t}");
}
