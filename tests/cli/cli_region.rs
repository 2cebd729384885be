//! `region --controller pd|pi|pid`: the JSON's rays against `analyze --controller` at their
//! points and the IMC-PD line against `analyze`'s lambda_min, the CSV's polylines against the
//! JSON's boundary points, and bad planes refused with the flag named.

use crate::cli_support::run_cli;
use serde_json::Value;

fn json(args: &[&str]) -> Value {
    let (code, out, err) = run_cli(args);
    assert_eq!(code, 0, "{args:?}: {err}");
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("{args:?}: {e}: {out}"))
}

fn rel(a: f64, b: f64) -> f64 {
    (a / b - 1.0).abs()
}

#[test]
fn the_imc_line_crosses_at_analyzes_lambda_min() {
    let r = json(&["region", "--controller", "pd", "--rays", "16", "--json"]);
    let a = json(&["analyze", "--json"]);
    let k0 = a["nominal"]["K"].as_f64().unwrap();
    let line = &r["imc_line"];
    for test in ["cdt", "disk"] {
        let lambda_min = a["lambda_min"][test].as_f64().unwrap();
        let at = &line[format!("lambda_min_{test}")];
        assert!(
            rel(at["lambda_s"].as_f64().unwrap(), lambda_min) < 1e-6,
            "{test}"
        );
        let kc = at["point"][0].as_f64().unwrap();
        assert!(rel(kc, 1.0 / (lambda_min * k0)) < 1e-6, "{test}: {kc}");
    }
    assert!(!line["ticks"].as_array().unwrap().is_empty());
    assert_eq!(r["plane"]["axes"][1], "Kd");
    assert_eq!(r["rays"].as_array().unwrap().len(), 16);
}

#[test]
fn a_rays_boundary_is_where_analyze_finds_its_margin() {
    let r = json(&["region", "--controller", "pi", "--rays", "8", "--json"]);
    let mut checked = 0;
    for ray in r["rays"].as_array().unwrap() {
        let d = [
            ray["direction"][0].as_f64().unwrap(),
            ray["direction"][1].as_f64().unwrap(),
        ];
        for iv in ray["box_intervals"].as_array().unwrap() {
            let (lo, Some(hi)) = (iv[0].as_f64().unwrap(), iv[1].as_f64()) else {
                continue;
            };
            let g = if lo > 0.0 { (lo * hi).sqrt() } else { 0.5 * hi };
            let kp = format!("{:e}", g * d[0]);
            let ki = format!("{:e}", g * d[1]);
            let a = json(&[
                "analyze",
                "--controller",
                "pi",
                "--kp",
                &kp,
                "--ki",
                &ki,
                "--json",
            ]);
            assert_eq!(a["verdict"]["cdt"], "robust", "{kp} {ki}");
            let m = a["robust_gain_margin"]["value"].as_f64().unwrap();
            assert!(rel(g * m, hi) < 1e-6, "{kp} {ki}: {} vs {hi}", g * m);
            checked += 1;
        }
    }
    assert!(checked > 0);
}

#[test]
fn the_csv_holds_the_json_boundary_points() {
    let args = [
        "region",
        "--controller",
        "pd",
        "--tf",
        "0.01",
        "--rays",
        "12",
    ];
    let r = json(&[&args[..], &["--json"]].concat());
    let (code, csv, err) = run_cli(&[&args[..], &["--csv"]].concat());
    assert_eq!(code, 0, "{err}");
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("set,polyline,Kp,Kd"));
    let rows: Vec<(String, f64, f64)> = lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (
                f[0].to_string(),
                f[2].parse().unwrap(),
                f[3].parse().unwrap(),
            )
        })
        .collect();
    assert!(
        r["imc_line"].is_null(),
        "Tf > 0: the IMC-PD is not in this plane"
    );
    let mut n = 0;
    for ray in r["rays"].as_array().unwrap() {
        for p in ray["boundary"].as_array().unwrap() {
            let (x, y) = (p[0].as_f64().unwrap(), p[1].as_f64().unwrap());
            assert!(
                rows.iter()
                    .any(|(s, a, b)| s == "box" && *a == x && *b == y),
                "({x}, {y}) not in the CSV"
            );
            n += 1;
        }
    }
    assert!(n > 0);
}

#[test]
fn the_pid_plane_at_a_fixed_ki() {
    let r = json(&[
        "region",
        "--controller",
        "pid",
        "--ki",
        "2",
        "--rays",
        "8",
        "--json",
    ]);
    assert_eq!(r["plane"]["Ki"].as_f64(), Some(2.0));
    let robust = r["rays"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|ray| !ray["box_intervals"].as_array().unwrap().is_empty())
        .count();
    assert!(robust > 0);
}

#[test]
fn bad_planes_name_their_flag() {
    for (args, flag) in [
        (vec!["region", "--controller", "pid"], "--ki"),
        (vec!["region", "--controller", "pd", "--ki", "1"], "--ki"),
        (vec!["region", "--controller", "pi", "--tf", "0.1"], "--tf"),
        (
            vec!["region", "--controller", "pd", "--rays", "2"],
            "--rays",
        ),
        (
            vec!["region", "--controller", "pd", "--rays", "x"],
            "--rays",
        ),
        (vec!["region", "--controller", "pd", "--tf", "-1"], "--tf"),
        (vec!["region", "--controller", "pid", "--ki", "nan"], "--ki"),
        (vec!["region", "--controller", "pid", "--ki", "inf"], "--ki"),
    ] {
        let (code, out, err) = run_cli(&args);
        assert_eq!(code, 2, "{args:?}: {out} {err}");
        assert!(err.contains(flag), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
    }
    // An unknown plane: clap's own usage error, which lists the planes.
    let (code, _, err) = run_cli(&["region", "--controller", "p"]);
    assert_eq!(code, 2);
    assert!(err.contains("--controller") && err.contains("pid"), "{err}");
}
