//! `worst`, `margins` and `conservatism` as scripts use them: the documented keys,
//! the library's numbers, and clear errors.

use crate::cli_support;
use robust_servo_core::analysis::design::{DesignSearch, RobustnessTest};
use robust_servo_core::model::Family;

fn json(args: &[&str]) -> serde_json::Value {
    let (code, out, err) = cli_support::run_cli(args);
    assert_eq!(code, 0, "{args:?}: {err}");
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("{args:?}: {e}\n{out}"))
}

fn keys(v: &serde_json::Value) -> Vec<&str> {
    let mut k: Vec<&str> = v.as_object().unwrap().keys().map(|s| s.as_str()).collect();
    k.sort();
    k
}

#[test]
fn worst_reports_the_vertex_that_breaks_the_loop_below_lambda_min() {
    let up = Family::table2().uncertain_plant();
    let cdt = DesignSearch::new(&up)
        .unwrap()
        .lambda_min(RobustnessTest::Cdt);
    let v = json(&["worst", "--lambda", "0.15", "--json"]);
    for k in [
        "lambda_s",
        "omega_rad_s",
        "plant",
        "k_n",
        "destabilising",
        "rightmost_pole",
    ] {
        assert!(v.get(k).is_some(), "{k} missing: {v}");
    }
    assert_eq!(keys(&v["plant"]), ["K", "tau", "theta"]);
    assert_eq!(keys(&v["rightmost_pole"]), ["im", "re"]);
    assert_eq!(v["destabilising"], true);
    assert!(v["rightmost_pole"]["re"].as_f64().unwrap() > 0.0);
    assert!(v["k_n"].as_f64().unwrap() > 1.0);
    // At the paper's lambda the worst member is stable, and at a given w it is that w's.
    let v = json(&["worst", "--lambda", "0.265", "--omega", "5", "--json"]);
    assert_eq!(v["omega_rad_s"], 5.0);
    assert_eq!(v["destabilising"], false);
    assert!(v["rightmost_pole"]["re"].as_f64().unwrap() < 0.0);
    // The text form says so.
    let (code, text, _) = cli_support::run_cli(&[
        "worst",
        "--lambda",
        &format!("{}", cdt.lambda_s().unwrap() * 0.9),
    ]);
    assert_eq!(code, 0);
    assert!(text.contains("UNSTABLE"), "{text}");
}

#[test]
fn margins_have_value_omega_and_plant_and_infinite_ones_are_null() {
    let v = json(&["margins", "--lambda", "0.265", "--json"]);
    for k in [
        "gain_margin",
        "phase_margin_deg",
        "delay_margin_s",
        "ms",
        "mt",
    ] {
        assert_eq!(keys(&v[k]), ["omega_rad_s", "plant", "value"], "{k}: {v}");
    }
    let gm = v["gain_margin"]["value"].as_f64().unwrap();
    assert!((gm - 1.352).abs() < 5e-4, "{gm}");
    assert!((v["ms"]["value"].as_f64().unwrap() - 3.97).abs() < 5e-3);
    // Below lambda_min: -1 lies in a value set, Ms is infinite: null.
    let v = json(&["margins", "--lambda", "0.15", "--json"]);
    assert!(
        v["ms"]["value"].is_null() && v["mt"]["value"].is_null(),
        "{v}"
    );
    // A delay-free family has no phase crossover: no gain margin.
    let path = cli_support::temp_file(
        "cli_worst",
        "free.csv",
        "label,K,tau,theta\na,2.3,0.1,0\nb,2.9,0.36,0\n",
    );
    let v = json(&[
        "margins",
        "--family",
        path.to_str().unwrap(),
        "--lambda",
        "0.05",
        "--json",
    ]);
    assert!(v["gain_margin"]["value"].is_null(), "{v}");
    assert!(v["phase_margin_deg"]["value"].as_f64().unwrap() > 0.0);
}

#[test]
fn conservatism_states_its_samples_and_seed_and_orders_the_ladder() {
    let v = json(&["conservatism", "--samples", "50", "--seed", "3", "--json"]);
    assert_eq!(keys(&v["lambda_min"]), ["cdt", "disk", "sampled", "weight"]);
    assert_eq!(v["sampled_members"], 58);
    assert_eq!(
        (v["samples"].as_u64(), v["seed"].as_u64()),
        (Some(50), Some(3))
    );
    let l = |k: &str| v["lambda_min"][k].as_f64().unwrap();
    assert!(l("sampled") <= l("cdt") && l("cdt") < l("disk") && l("disk") <= l("weight"));
    assert_eq!(v["weight"]["num"].as_array().unwrap().len(), 2);
    assert_eq!(v["weight"]["den"].as_array().unwrap().len(), 2);
    assert_eq!(v["weight"]["verified"], true);
}

#[test]
fn bad_values_name_their_flag() {
    for (args, needle) in [
        (vec!["worst", "--lambda", "0"], "--lambda"),
        (vec!["worst", "--omega", "-3"], "--omega"),
        (vec!["margins", "--lambda", "nan"], "--lambda"),
        (vec!["conservatism", "--samples", "x"], "--samples"),
        (vec!["conservatism", "--samples", "100001"], "--samples"),
        (vec!["worst", "--lambda", "1e9"], "lambda"),
    ] {
        let (code, _, err) = cli_support::run_cli(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(
            err.contains(needle) && !err.contains("panicked"),
            "{args:?}: {err}"
        );
    }
}

#[test]
fn at_lambda_min_the_worst_pole_is_at_the_limit() {
    // At lambda_min (CDT) the box's critical member has a pole on the imaginary axis (the
    // design search's lambda_min, computed here on its own): the text says so rather than
    // "stable" beside k_N = 1.0000. A little off it, the sides are named.
    let search = DesignSearch::new(&Family::table2().uncertain_plant()).unwrap();
    let m = search.lambda_min(RobustnessTest::Cdt).lambda_s().unwrap();
    let line = |lambda: f64| {
        let (code, text, err) = cli_support::run_cli(&["worst", "--lambda", &lambda.to_string()]);
        assert_eq!(code, 0, "{err}");
        text.lines().last().unwrap().to_string()
    };
    let at = line(m);
    assert!(at.contains("-> at the limit"), "{at}");
    assert!(line(m * 1.01).ends_with("-> stable"), "{}", line(m * 1.01));
    assert!(
        line(m * 0.99).ends_with("-> UNSTABLE"),
        "{}",
        line(m * 0.99)
    );
}

/// A family CSV of `rows` (K, tau, theta) in this test's temporary folder.
fn family_file(name: &str, rows: &[(f64, f64, f64)]) -> String {
    let mut text = String::from("label,K,tau,theta\n");
    for (i, (k, tau, theta)) in rows.iter().enumerate() {
        text.push_str(&format!("m{i},{k},{tau},{theta}\n"));
    }
    cli_support::temp_file("cli_worst", name, &text)
        .to_str()
        .unwrap()
        .to_string()
}

#[test]
fn lambda_min_is_a_lambda_the_cli_accepts() {
    // A 1e-4 s delay beside a 2967 s lag: lambda_min (6.9e-5 s) lies far below 1e-6 times
    // the lag.
    let rows: Vec<_> = [
        0.0026883325963811397,
        0.0025852633256898357,
        0.002774617558464142,
    ]
    .iter()
    .map(|&k| (k, 2967.021376364459, 0.00010357941464817505))
    .collect();
    let f = family_file("lambda_min.csv", &rows);
    let v = json(&["analyze", "--family", &f, "--json"]);
    for test in ["disk", "cdt"] {
        let l = v["lambda_min"][test].as_f64().unwrap();
        let at = json(&[
            "analyze",
            "--family",
            &f,
            "--lambda",
            &l.to_string(),
            "--json",
        ]);
        assert_eq!(at["controller"]["lambda"].as_f64(), Some(l), "{test}");
    }
}

#[test]
fn every_finite_gain_margin_names_its_member_or_a_reason() {
    // A one-member box under a slow PI: the margin's end is the nominal's own crossing.
    let f = family_file(
        "one.csv",
        &[(28.745423479271885, 7.015679356903424, 8.985765566032507)],
    );
    let m = json(&[
        "margins",
        "--family",
        &f,
        "--controller",
        "pi",
        "--kp",
        "0.00012436739954923634",
        "--ki",
        "2.6682730187660474e-07",
        "--json",
    ]);
    let g = &m["gain_margin"];
    assert!(g["value"].as_f64().is_some_and(f64::is_finite), "{g}");
    assert!(
        g["omega_rad_s"].as_f64().is_some() && g["plant"].is_object(),
        "{g}"
    );
    // Not robust with no robust gain below 1: the value 0 comes with its reason.
    let taus = [
        0.0003886824868075592,
        0.0039770731349316685,
        0.0024044305728849803,
    ];
    let rows: Vec<_> = taus
        .iter()
        .map(|&t| (0.014084833385668237, t, 0.0002519037404288065))
        .collect();
    let f = family_file("tau_only.csv", &rows);
    let a = json(&[
        "analyze",
        "--family",
        &f,
        "--controller",
        "pid",
        "--kp",
        "509.99976",
        "--kd",
        "0.49452",
        "--ki",
        "131765.761165546",
        "--tf",
        "1.7523518869941077e-05",
        "--json",
    ]);
    let g = &a["robust_gain_margin"];
    if g["omega_rad_s"].is_null() {
        assert!(g["reason"].is_string(), "{g}");
    }
    // A point box: one interval, no zero-width one beside it.
    let f = family_file("point.csv", &[(1.0, 0.1, 0.1)]);
    let a = json(&[
        "analyze",
        "--family",
        &f,
        "--controller",
        "pd",
        "--kp",
        "1",
        "--kd",
        "0.1",
        "--json",
    ]);
    for i in a["robust_gain_intervals"].as_array().unwrap() {
        let (lo, hi) = (i[0].as_f64().unwrap(), i[1].as_f64());
        assert!(hi.is_none_or(|h| h > lo * (1.0 + 1e-12)), "{a}");
    }
}

#[test]
fn worst_below_the_nominal_limit_is_unstable() {
    let v = json(&["worst", "--lambda", "0.05", "--json"]);
    assert_eq!(v["destabilising"], true, "{v}");
    assert!(v["rightmost_pole"]["re"].as_f64().unwrap() > 0.0, "{v}");
}
