//! The `identify` and `campaign` subcommands, run as a binary.

use crate::cli_support::run_cli as run;

fn tmp(name: &str, text: &str) -> std::path::PathBuf {
    crate::cli_support::temp_file("ident-cli", name, text)
}

/// A closed-loop record of K/(s (tau s + 1)) e^{-theta s} under unity P, theta = 12 T
/// exactly so the test's own simulation is a plain per-sample closed form.
fn record_csv(k: f64, tau: f64) -> String {
    let t = 0.0084;
    let d = 12;
    let a = (-t / tau).exp();
    let (mut y, mut v) = (0.0, 0.0);
    let mut u: Vec<f64> = Vec::new();
    let mut s = String::from("t,r,u,y\n");
    let mut k_idx = 0;
    for level in [0.25, 0.5, 0.25] {
        for _ in 0..800 {
            let uk = level - y;
            u.push(uk);
            s.push_str(&format!("{},{},{},{}\n", k_idx as f64 * t, level, uk, y));
            let w = if k_idx >= d { u[k_idx - d] } else { 0.0 };
            y += tau * (1.0 - a) * v + k * w * (t - tau * (1.0 - a));
            v = a * v + (1.0 - a) * k * w;
            k_idx += 1;
        }
    }
    s
}

#[test]
fn identify_json_recovers_the_plant() {
    let p = tmp("rec.csv", &record_csv(2.5, 0.3));
    let (code, out, err) = run(&["identify", p.to_str().unwrap(), "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let ex = v["experiments"].as_array().unwrap();
    assert_eq!(ex.len(), 3);
    for e in ex {
        // Within 0.5 % (the steady state before each step is only approximate).
        assert!((e["K"].as_f64().unwrap() / 2.5 - 1.0).abs() < 5e-3, "{e}");
        assert!((e["tau"].as_f64().unwrap() / 0.3 - 1.0).abs() < 5e-3, "{e}");
        let theta = e["theta"].as_f64().unwrap();
        assert!((theta / (12.0 * 0.0084) - 1.0).abs() < 5e-3, "{e}");
        assert!(e["rms"].as_f64().unwrap() < 1e-5);
        assert!(e["termination"].as_str().unwrap().len() > 3);
        assert!(e["from"].is_number() && e["to"].is_number());
    }
    assert!((v["mean"]["K"].as_f64().unwrap() - 2.5).abs() < 2.5e-3);
    // The readable table.
    let (code, out, _) = run(&["identify", p.to_str().unwrap()]);
    assert_eq!(code, 0);
    assert!(
        out.contains("mean") && out.contains("3 experiments"),
        "{out}"
    );
}

#[test]
fn identify_errors_exit_2_with_the_line() {
    let bad = tmp("bad.csv", "t,r,u,y\n0,0,0,0\n0.01,0,x,0\n");
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec!["identify".into(), bad.to_str().unwrap().into()],
            "line 3",
        ),
        (
            vec![
                "identify".into(),
                tmp("empty.csv", "").to_str().unwrap().into(),
            ],
            "empty",
        ),
        (
            vec![
                "identify".into(),
                tmp("cols.csv", "a,b\n1,2\n").to_str().unwrap().into(),
            ],
            "column",
        ),
        (
            vec!["identify".into(), "/nonexistent/rec.csv".into()],
            "cannot read",
        ),
    ];
    for (args, needle) in cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let (code, out, err) = run(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(out.is_empty());
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}

#[test]
fn campaign_json_and_csv() {
    let (code, out, err) = run(&["campaign", "--json", "--seed", "3"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let members = v["members"].as_array().unwrap();
    assert_eq!(members.len(), 8);
    for m in members {
        for key in ["amplitude_rev", "K", "tau", "theta"] {
            assert!(m[key].as_f64().unwrap() > 0.0, "{m}");
        }
        assert!(m["experiments"].as_u64().unwrap() >= 4);
    }
    let k_box = v["box"]["K"].as_array().unwrap();
    assert!(k_box[0].as_f64().unwrap() <= v["nominal"]["K"].as_f64().unwrap());
    // --csv is a family file that --family reads.
    let (code, csv, err) = run(&["campaign", "--csv", "--seed", "3"]);
    assert_eq!(code, 0, "{err}");
    assert!(csv.starts_with("label,amplitude_rev,K,tau,theta"));
    let fam = tmp("fam.csv", &csv);
    let (code, out, err) = run(&[
        "simulate",
        "--lambda",
        "0.4",
        "--step",
        "0.25",
        "--model",
        "linear",
        "--family",
        fam.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.starts_with("t,r,u,y"));
    let (code, _, err) = run(&["campaign", "--json", "--csv"]);
    assert_eq!(code, 2, "{err}");
}

/// `campaign --compare`: the family beside Table 2, as a table and as JSON.
#[test]
fn campaign_compare() {
    let (code, out, err) = run(&["campaign", "--compare"]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("RMS relative error") && out.contains("1/8 rev"),
        "{out}"
    );
    let (code, out, err) = run(&["campaign", "--compare", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 8);
    // The reference is Table 2 (its first row, from the paper).
    assert_eq!(rows[0]["reference"]["K"].as_f64(), Some(2.2858));
    let d = rows[0]["rel_diff"]["K"].as_f64().unwrap();
    let k = rows[0]["simulated"]["K"].as_f64().unwrap();
    assert!((d - (k / 2.2858 - 1.0)).abs() < 1e-12);
    let disk = v["reference_lambda_min"]["disk_s"].as_f64().unwrap();
    assert!((disk - 0.2635).abs() < 2e-3);
    let (code, _, err) = run(&["campaign", "--compare", "--csv"]);
    assert_eq!(code, 2, "{err}");
}
