//! One design, one analysis: the IMC-PD given as `--lambda L` and as `--controller pd --kp
//! 1/(L K0) --kd tau0/(L K0)` prints the same numbers (1e-9 relative) in every field of
//! `analyze`, `margins` and `worst` that is not the design's description, and the same curves
//! row by row, at lambdas 0.1 .. 100 s on Table 2 and on families of other scales, a thin one
//! and a delay-free one. The `--lambda` report holds every field the `--controller` one has.

use crate::cli_support::{imc_as_pd_args, run_cli, temp_file};
use serde_json::Value;

/// Relative agreement of two numbers of the same field.
const REL: f64 = 1e-9;
/// Relative agreement of where a maximum is attained (its frequency, the member there): a
/// smooth maximum's value is known to rounding, its place only to about the square root of
/// that (the value changes to second order), so the lambda that 1/(Kp K0) gives back, an ulp
/// off, may move it by 1e-8.
const AT_MAX_REL: f64 = 1e-6;

fn json(args: &[String]) -> Value {
    let (code, out, err) = run_cli(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(code, 0, "{args:?}: {err}");
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("{args:?}: {e}: {out}"))
}

/// Table 2 with its times scaled by `t` and its gains by `k`, as a family CSV.
fn scaled_table2(t: f64, k: f64) -> String {
    let rows = [
        (2.2858, 0.0883, 0.1499),
        (2.2669, 0.1453, 0.1411),
        (2.3935, 0.2019, 0.1192),
        (2.5229, 0.2516, 0.1045),
        (2.7573, 0.3062, 0.0825),
        (2.8144, 0.3523, 0.0693),
        (2.8499, 0.3461, 0.0736),
        (2.9354, 0.3658, 0.0687),
    ];
    let mut csv = String::from("label,K,tau,theta\n");
    for (i, (kk, tau, theta)) in rows.into_iter().enumerate() {
        csv.push_str(&format!("m{i},{},{},{}\n", kk * k, tau * t, theta * t));
    }
    csv
}

/// Every leaf of `v` with its JSON pointer, but those under the top-level keys `skip`.
fn leaves<'a>(v: &'a Value, at: String, skip: &[&str], out: &mut Vec<(String, &'a Value)>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                if at.is_empty() && skip.contains(&k.as_str()) {
                    continue;
                }
                leaves(x, format!("{at}/{k}"), skip, out);
            }
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                leaves(x, format!("{at}/{i}"), skip, out);
            }
        }
        _ => out.push((at, v)),
    }
}

/// Every field of `pd` (but the design's description) equals `imc`'s at the same pointer.
fn assert_same(what: &str, imc: &Value, pd: &Value) {
    let mut fields = Vec::new();
    leaves(pd, String::new(), &["controller", "lambda_s"], &mut fields);
    assert!(fields.len() > 5, "{what}: {pd}");
    for (pointer, b) in fields {
        let a = imc
            .pointer(&pointer)
            .unwrap_or_else(|| panic!("{what}: {pointer} missing from the --lambda report"));
        let at_max = pointer.contains("omega") || pointer.contains("/plant/");
        let rel = if at_max { AT_MAX_REL } else { REL };
        match (a.as_f64(), b.as_f64()) {
            (Some(x), Some(y)) => assert!(
                x == y || (x - y).abs() <= rel * x.abs().max(y.abs()),
                "{what}: {pointer} = {x} (--lambda) against {y} (--controller pd)"
            ),
            _ => assert_eq!(a, b, "{what}: {pointer}"),
        }
    }
}

#[test]
fn the_imc_pd_as_a_pd_prints_the_lambda_numbers_in_every_field() {
    let families = [
        ("table2", None),
        ("fast", Some(scaled_table2(1e-3, 1e3))),
        ("slow", Some(scaled_table2(30.0, 1e-2))),
        (
            "thin",
            Some("label,K,tau,theta\na,2.5,0.25,0.1\nb,2.5000001,0.25,0.1000001\n".to_string()),
        ),
        (
            "delay-free",
            Some("label,K,tau,theta\na,2.3,0.1,0\nb,2.9,0.36,0\n".to_string()),
        ),
    ];
    for (name, csv) in &families {
        let mut family: Vec<String> = Vec::new();
        if let Some(csv) = csv {
            let path = temp_file("one-design", &format!("{name}.csv"), csv);
            family = vec!["--family".into(), path.display().to_string()];
        }
        let with = |args: &[&str], design: &[String]| -> Vec<String> {
            let mut v: Vec<String> = args.iter().map(|s| s.to_string()).collect();
            v.extend(design.iter().cloned());
            v.extend(family.iter().cloned());
            v
        };
        let nominal = json(&with(&["analyze", "--json"], &[]))["nominal"].clone();
        let (k0, tau0) = (
            nominal["K"].as_f64().unwrap(),
            nominal["tau"].as_f64().unwrap(),
        );
        for lambda in [0.1, 0.3, 1.0, 10.0, 100.0] {
            let imc = vec!["--lambda".to_string(), lambda.to_string()];
            let pd = imc_as_pd_args(k0, tau0, lambda);
            for cmd in [
                &["analyze", "--json"][..],
                &["margins", "--json"],
                &["worst", "--json"],
                &[
                    "curves",
                    "--omega-range",
                    "0.001,1000,61",
                    "--format",
                    "json",
                ],
            ] {
                let what = format!("{cmd:?} on {name} at lambda {lambda}");
                let a = json(&with(cmd, &imc));
                let b = json(&with(cmd, &pd));
                assert_same(&what, &a, &b);
                if cmd[0] == "analyze" {
                    // The PD's report is the --lambda one without the IMC-PD's own keys.
                    for key in ["lambda_min", "nominal_stability_limit"] {
                        assert!(
                            a.get(key).is_some() && b.get(key).is_none(),
                            "{what}: {key}"
                        );
                    }
                    assert_eq!(b["controller"]["kind"], "pd", "{what}");
                }
            }
        }
    }
}

/// The robust gain margin of the IMC-PD is lambda / lambda_min (CDT) on every family: the gain
/// ray along the IMC line, and lambda_min the smallest robust knob.
#[test]
fn the_imc_pds_gain_margin_is_lambda_over_lambda_min() {
    let csv = scaled_table2(1e-3, 1e3);
    let path = temp_file("one-design", "margin.csv", &csv);
    for family in [None, Some(path.display().to_string())] {
        for lambda in [0.1, 0.2635, 2.0] {
            let mut args: Vec<String> = ["analyze", "--json", "--lambda"]
                .iter()
                .map(|s| s.to_string())
                .collect();
            args.push(lambda.to_string());
            if let Some(f) = &family {
                args.extend(["--family".to_string(), f.clone()]);
            }
            let a = json(&args);
            let margin = a["robust_gain_margin"]["value"].as_f64().unwrap();
            let lambda_min = a["lambda_min"]["cdt"].as_f64().unwrap();
            assert!(
                (lambda / margin / lambda_min - 1.0).abs() < 1e-12,
                "{family:?} at {lambda}: {margin} {lambda_min}"
            );
            let robust = a["robust"]["cdt"].as_bool().unwrap();
            assert_eq!(robust, margin > 1.0, "{family:?} at {lambda}");
            assert_eq!(a["robust_gain_intervals"][0][1].as_f64(), Some(margin));
        }
    }
}
