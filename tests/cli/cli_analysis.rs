//! The analysis CLI as scripts use it: run the binary, parse its output, check the errors.

use std::process::{Command, Output};

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_robust-servo"))
        .args(args)
        .output()
        .expect("the binary runs")
}

fn stdout(o: &Output) -> String {
    assert!(
        o.status.success(),
        "failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout.clone()).unwrap()
}

/// A user error: exit code 2, one clear line naming `needle`, no panic.
fn user_error(args: &[&str], needle: &str) {
    let o = run(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    assert!(err.contains(needle), "{args:?}: `{err}` lacks `{needle}`");
    assert!(
        !err.contains("panicked") && !err.contains("backtrace"),
        "{err}"
    );
}

fn temp_csv(name: &str, text: &str) -> std::path::PathBuf {
    crate::cli_support::temp_file("cli", name, text)
}

#[test]
fn analyze_json_has_the_contract_keys_and_the_paper_values() {
    let v: serde_json::Value = serde_json::from_str(&stdout(&run(&["analyze", "--json"]))).unwrap();
    let f = |p: &str| {
        v.pointer(p)
            .and_then(|x| x.as_f64())
            .unwrap_or_else(|| panic!("missing {p}"))
    };
    assert!((f("/nominal/K") - 2.6033).abs() < 5e-5);
    assert!((f("/nominal/tau") - 0.2572).abs() < 5e-5);
    assert!((f("/nominal/theta") - 0.1011).abs() < 5e-5);
    assert_eq!(f("/box/K/0"), 2.2669);
    assert_eq!(f("/box/theta/1"), 0.1499);
    assert_eq!(f("/controller/lambda"), 0.265);
    assert!((f("/controller/Kc") - 1.4495).abs() < 1e-4);
    assert!((f("/controller/Td") - 0.2572).abs() < 5e-5);
    assert!((f("/lambda_min/disk") - 0.2635).abs() < 1e-3);
    assert!((f("/lambda_min/cdt") - 0.1960).abs() < 1e-3);
    assert!(f("/peaks/disk/value") < 1.0 && f("/peaks/disk/omega") > 1.0);
    assert!(f("/peaks/cdt/value") < 1.0 && f("/peaks/cdt/omega") > 1.0);
}

#[test]
fn analyze_report_is_readable() {
    let text = stdout(&run(&["analyze", "--lambda", "0.18"]));
    assert!(text.contains("K0 = 2.6033"), "{text}");
    assert!(
        text.contains("NOT robust"),
        "lambda 0.18 is below both lambda_min: {text}"
    );
}

#[test]
fn curves_csv_header_rows_and_order() {
    let text = stdout(&run(&["curves", "--lambda", "0.265", "--omega", "13,1,5"]));
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("omega,l,T0,T0_l,rho_c,kN"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 3);
    assert_eq!(
        rows.iter().map(|r| r[0]).collect::<Vec<_>>(),
        vec![13.0, 1.0, 5.0]
    );
    for r in &rows {
        assert_eq!(r.len(), 6);
        assert!((r[3] - r[1] * r[2]).abs() < 1e-12, "T0_l = T0 l");
        assert!(r[5] <= r[3] + 1e-12, "kN <= T0 l");
    }
}

#[test]
fn curves_range_json() {
    let text = stdout(&run(&[
        "curves",
        "--lambda",
        "0.2",
        "--omega-range",
        "0.1,100,7",
        "--format",
        "json",
    ]));
    let v: Vec<serde_json::Value> = serde_json::from_str(&text).unwrap();
    assert_eq!(v.len(), 7);
    let w: Vec<f64> = v.iter().map(|p| p["omega"].as_f64().unwrap()).collect();
    assert!((w[0] - 0.1).abs() < 1e-12 && (w[6] - 100.0).abs() < 1e-9);
    assert!((w[1] / w[0] - 10f64.powf(0.5)).abs() < 1e-9, "log spaced");
    for p in &v {
        for k in ["omega", "l", "T0", "T0_l", "rho_c", "kN"] {
            assert!(p[k].is_f64(), "{k}");
        }
    }
}

#[test]
fn valueset_json() {
    let text = stdout(&run(&[
        "valueset", "--lambda", "0.265", "--omega", "5", "--points", "16", "--json",
    ]));
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let edges = v["edges"].as_array().unwrap();
    assert_eq!(edges.len(), 12);
    let kinds: Vec<&str> = edges.iter().map(|e| e["kind"].as_str().unwrap()).collect();
    for (k, n) in [
        ("segment_on_ray", 4),
        ("arc_about_origin", 4),
        ("tau_arc", 4),
    ] {
        assert_eq!(kinds.iter().filter(|x| **x == k).count(), n, "{k}");
    }
    assert_eq!(edges[0]["polyline"].as_array().unwrap().len(), 16);
    assert!(v["rho_c"].as_f64().unwrap() > 0.0);
    assert!(v["kN"].as_f64().unwrap() < 1.0);
    assert!(v["cpr"]["edge"].is_string());
    assert_eq!(v["critical_line"]["to"][0].as_f64(), Some(-1.0));
    assert!(v["disk"]["radius"].as_f64().unwrap() >= v["rho_c"].as_f64().unwrap());
    assert_eq!(v["wrapped"], serde_json::Value::Bool(false));
    let high: serde_json::Value = serde_json::from_str(&stdout(&run(&[
        "valueset", "--lambda", "0.265", "--omega", "150", "--json",
    ])))
    .unwrap();
    assert_eq!(high["wrapped"], serde_json::Value::Bool(true));
}

#[test]
fn family_file_is_used() {
    let path = temp_csv("two.csv", "label,K,tau,theta\na,2,0.1,0.1\nb,3,0.3,0.05\n");
    let v: serde_json::Value = serde_json::from_str(&stdout(&run(&[
        "analyze",
        "--json",
        "--family",
        path.to_str().unwrap(),
    ])))
    .unwrap();
    assert_eq!(v["nominal"]["K"].as_f64(), Some(2.5));
    assert_eq!(v["box"]["tau"][1].as_f64(), Some(0.3));
}

#[test]
fn errors_are_one_line_with_exit_code_2() {
    user_error(
        &["analyze", "--family", "/nonexistent/fam.csv"],
        "/nonexistent/fam.csv",
    );
    let bad = temp_csv("bad.csv", "label,K,tau,theta\na,2,0.1,0.1\nb,3,x,0.05\n");
    let bad = bad.to_str().unwrap();
    user_error(&["analyze", "--family", bad], "line 3: field `tau`");
    let neg = temp_csv("neg.csv", "label,K,tau,theta\na,-2,0.1,0.1\n");
    user_error(
        &[
            "curves",
            "--lambda",
            "1",
            "--omega",
            "1",
            "--family",
            neg.to_str().unwrap(),
        ],
        "field `K`",
    );
    let nan = temp_csv("nan.csv", "label,K,tau,theta\na,2,NaN,0.1\n");
    user_error(
        &["analyze", "--family", nan.to_str().unwrap()],
        "field `tau`",
    );
    let cols = temp_csv("cols.csv", "label,K,tau\na,2,0.1\n");
    user_error(&["analyze", "--family", cols.to_str().unwrap()], "theta");
    let ragged = temp_csv("ragged.csv", "label,K,tau,theta\na,2,0.1\n");
    user_error(&["analyze", "--family", ragged.to_str().unwrap()], "line 2");
    let empty = temp_csv("empty.csv", "label,K,tau,theta\n");
    user_error(
        &["analyze", "--family", empty.to_str().unwrap()],
        "no members",
    );
    user_error(&["analyze", "--lambda", "0"], "--lambda");
    user_error(&["analyze", "--lambda", "-1"], "--lambda");
    user_error(&["curves", "--lambda", "0.2", "--omega", "1,-5"], "omega");
    user_error(&["curves", "--lambda", "0.2", "--omega", "0"], "omega");
    user_error(
        &["curves", "--lambda", "0.2", "--omega-range", "10,1,5"],
        "MIN must be below MAX",
    );
    user_error(
        &["curves", "--lambda", "0.2", "--omega-range", "1,10,0"],
        "N must be >= 1",
    );
    user_error(
        &["curves", "--lambda", "0.2", "--omega-range", "1,10"],
        "three",
    );
    user_error(
        &["valueset", "--lambda", "0.2", "--omega", "-3", "--json"],
        "--omega",
    );
    user_error(
        &["valueset", "--lambda", "inf", "--omega", "3", "--json"],
        "--lambda",
    );
}

fn analyze_json(args: &[&str]) -> serde_json::Value {
    let mut all = vec!["analyze", "--json"];
    all.extend_from_slice(args);
    let out = run(&all);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_str(&stdout(&out)).unwrap()
}

#[test]
fn analyze_reports_an_unstable_nominal_loop_instead_of_robust() {
    // The first case: one member, lambda 0.05 < 2 theta0/pi = 0.0637.
    let one = temp_csv("one.csv", "label,K,tau,theta\none,2.6,0.25,0.1\n");
    let one = one.to_str().unwrap();
    let v = analyze_json(&["--family", one, "--lambda", "0.05"]);
    assert_eq!(v["nominal_stable"], false);
    assert_eq!(v["robust"]["disk"], false);
    assert_eq!(v["robust"]["cdt"], false);
    assert_eq!(v["verdict"]["cdt"], "nominal_unstable");
    let text = stdout(&run(&["analyze", "--family", one, "--lambda", "0.05"]));
    assert!(text.contains("nominal loop unstable"), "{text}");
    assert!(!text.contains("-> robust"), "{text}");
    let v = analyze_json(&["--family", one, "--lambda", "0.07"]);
    assert_eq!(v["nominal_stable"], true);
    assert_eq!(v["robust"]["disk"], true);
    assert_eq!(v["robust"]["cdt"], true);
}

#[test]
fn analyze_reports_its_frequency_range_and_the_delay_free_case() {
    let v = analyze_json(&[]);
    let range = v["omega_range_rad_s"].as_array().unwrap();
    let (lo, hi) = (range[0].as_f64().unwrap(), range[1].as_f64().unwrap());
    let w = v["peaks"]["cdt"]["omega"].as_f64().unwrap();
    assert!(lo < w && w < hi && lo > 0.0, "{lo} {w} {hi}");
    // theta = 0 is accepted; the CDT holds for every lambda > 0.
    let free = temp_csv(
        "free.csv",
        "label,K,tau,theta\na,2.3,0.09,0\nb,2.6,0.25,0\nc,2.9,0.37,0\n",
    );
    let free = free.to_str().unwrap();
    let v = analyze_json(&["--family", free, "--lambda", "0.01"]);
    assert_eq!(v["lambda_min"]["cdt"], 0.0);
    assert!(
        v["lambda_min_reason"]["cdt"]
            .as_str()
            .unwrap()
            .contains("every lambda > 0")
    );
    assert_eq!(v["robust"]["cdt"], true);
    let text = stdout(&run(&["analyze", "--family", free, "--lambda", "0.01"]));
    assert!(text.contains("robust for every lambda > 0"), "{text}");
}

#[test]
fn analyze_says_when_no_lambda_passes() {
    let csv = "label,K,tau,theta\n".to_string()
        + &(0..7)
            .map(|i| format!("m{i},1,0.25,0.1\n"))
            .collect::<String>()
        + "big,10,0.25,0.1\n";
    let path = temp_csv("spread.csv", &csv);
    let v = analyze_json(&["--family", path.to_str().unwrap()]);
    assert!(v["lambda_min"]["disk"].is_null(), "{v}");
    assert!(
        v["lambda_min_reason"]["disk"]
            .as_str()
            .unwrap()
            .contains("no lambda passes")
    );
    assert!(v["lambda_min"]["cdt"].as_f64().unwrap() > 0.0);
    let text = stdout(&run(&["analyze", "--family", path.to_str().unwrap()]));
    assert!(text.contains("lambda_min = none"), "{text}");
}

#[test]
fn analyze_refuses_a_lambda_outside_the_family_range() {
    let out = run(&["analyze", "--lambda", "5e-324"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("outside the range"), "{err}");
}

#[test]
fn valueset_without_json_is_a_readable_summary_of_the_same_numbers() {
    let v: serde_json::Value = serde_json::from_str(&stdout(&run(&[
        "valueset", "--lambda", "0.265", "--omega", "5", "--json",
    ])))
    .unwrap();
    let text = stdout(&run(&["valueset", "--lambda", "0.265", "--omega", "5"]));
    for (key, label) in [("kN", "k_N = "), ("rho_c", "rho_c = "), ("l", "l(w) = ")] {
        let want = format!("{label}{:.4}", v[key].as_f64().unwrap());
        assert!(text.contains(&want), "{want} in {text}");
    }
    assert!(
        text.contains("12 edge images") && !text.contains("polyline"),
        "{text}"
    );
    let wrapped = stdout(&run(&["valueset", "--lambda", "0.265", "--omega", "150"]));
    assert!(wrapped.contains("wrapped around the origin"), "{wrapped}");
}
