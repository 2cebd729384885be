//! `analyze --controller pd|pi|pid`: the IMC-PD as a PD gives the `--lambda` numbers, the robust
//! gain margin and intervals in the JSON, `margins --controller` the lambda path's margins, and
//! bad controllers refused with the flag named.

use crate::cli_support::run_cli;
use serde_json::Value;

fn json(args: &[&str]) -> Value {
    let (code, out, err) = run_cli(args);
    assert_eq!(code, 0, "{args:?}: {err}");
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("{args:?}: {e}: {out}"))
}

#[test]
fn the_imc_pd_as_a_pd_matches_the_lambda_path() {
    let lambda = 0.265;
    let imc = json(&["analyze", "--lambda", "0.265", "--json"]);
    let k0 = imc["nominal"]["K"].as_f64().unwrap();
    let tau0 = imc["nominal"]["tau"].as_f64().unwrap();
    let kp = format!("{:e}", 1.0 / (lambda * k0));
    let kd = format!("{:e}", tau0 / (lambda * k0));
    let pd = json(&[
        "analyze",
        "--controller",
        "pd",
        "--kp",
        &kp,
        "--kd",
        &kd,
        "--json",
    ]);
    let margin = |v: &Value| v["robust_gain_margin"]["value"].as_f64().unwrap();
    assert!((margin(&imc) / margin(&pd) - 1.0).abs() < 1e-9);
    assert!((margin(&imc) - 1.35209).abs() < 2e-4, "{}", margin(&imc));
    let lambda_min = imc["lambda_min"]["cdt"].as_f64().unwrap();
    assert!((lambda / margin(&imc) / lambda_min - 1.0).abs() < 1e-6);
    for test in ["disk", "cdt"] {
        assert_eq!(imc["verdict"][test], pd["verdict"][test], "{test}");
    }
    let intervals = pd["robust_gain_intervals"].as_array().unwrap();
    assert_eq!(intervals[0][0].as_f64(), Some(0.0));
    assert!((intervals[0][1].as_f64().unwrap() / margin(&pd) - 1.0).abs() < 1e-12);
    assert_eq!(pd["controller"]["kind"], "pd");
    let w = pd["robust_gain_margin"]["omega_rad_s"].as_f64().unwrap();
    assert!((w - 13.29).abs() < 0.05, "{w}");
}

#[test]
fn a_pi_and_a_pid_are_analysed() {
    let pi = json(&[
        "analyze",
        "--controller",
        "pi",
        "--kp",
        "0.3",
        "--ki",
        "0.2",
        "--json",
    ]);
    assert_eq!(pi["controller"]["kind"], "pi");
    assert!(pi["robust_gain_intervals"].is_array());
    let (code, out, err) = run_cli(&[
        "analyze",
        "--controller",
        "pid",
        "--kp",
        "1.2",
        "--ki",
        "0.5",
        "--kd",
        "0.3",
        "--tf",
        "0.02",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("Controller PID") && out.contains("Robust gain margin"),
        "{out}"
    );
}

#[test]
fn bad_controllers_exit_2_naming_the_flag() {
    for (args, needle) in [
        (vec!["analyze", "--controller", "pd", "--kd", "0.3"], "--kp"),
        (vec!["analyze", "--controller", "pi", "--kp", "1"], "--ki"),
        (vec!["analyze", "--kp", "1"], "--controller"),
        (
            vec!["analyze", "--controller", "pd", "--kp", "nan", "--kd", "1"],
            "--kp",
        ),
        (
            vec![
                "analyze",
                "--controller",
                "pid",
                "--kp",
                "1",
                "--ki",
                "1",
                "--kd",
                "1",
                "--tf",
                "-1",
            ],
            "--tf",
        ),
        (
            vec!["analyze", "--controller", "pd", "--kp", "0", "--kd", "1"],
            "cancels the plant's integrator",
        ),
        (
            vec![
                "analyze",
                "--controller",
                "pd",
                "--kp",
                "1",
                "--kd",
                "1",
                "--ki",
                "2",
            ],
            "Ki",
        ),
        (
            vec!["analyze", "--controller", "pdx", "--kp", "1"],
            "--controller",
        ),
    ] {
        let (code, _, err) = run_cli(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}

#[test]
fn margins_of_the_imc_pd_as_a_pd_match_the_lambda_path() {
    // The lambda path takes the margins from the design search's cached frame of lambda = 1;
    // the controller path from the controller's own loop analysis and gain ray: two ways to
    // the same numbers, robust (0.265 s) and not (0.15 s).
    let nominal = json(&["analyze", "--json"])["nominal"].clone();
    let (k0, tau0) = (
        nominal["K"].as_f64().unwrap(),
        nominal["tau"].as_f64().unwrap(),
    );
    for lambda in [0.265, 0.15] {
        let l = lambda.to_string();
        let imc = json(&["margins", "--lambda", &l, "--json"]);
        let kp = format!("{:e}", 1.0 / (lambda * k0));
        let kd = format!("{:e}", tau0 / (lambda * k0));
        let pd = json(&[
            "margins",
            "--controller",
            "pd",
            "--kp",
            &kp,
            "--kd",
            &kd,
            "--json",
        ]);
        assert_eq!(pd["controller"]["kind"], "pd");
        assert!(pd.get("lambda_s").is_none() && imc["lambda_s"].as_f64() == Some(lambda));
        assert_eq!(imc["robust"], pd["robust"], "lambda {lambda}");
        assert_eq!(
            imc["nominal_stable"], pd["nominal_stable"],
            "lambda {lambda}"
        );
        for key in [
            "gain_margin",
            "phase_margin_deg",
            "delay_margin_s",
            "ms",
            "mt",
        ] {
            match (imc[key]["value"].as_f64(), pd[key]["value"].as_f64()) {
                (Some(a), Some(b)) => assert!(
                    (a - b).abs() <= 1e-4 * a.abs().max(1.0),
                    "{key} at lambda {lambda}: {a} against {b}"
                ),
                (None, None) => {}
                (a, b) => panic!("{key} at lambda {lambda}: {a:?} against {b:?}"),
            }
        }
    }
    // Text output names the controller.
    let (code, out, err) = run_cli(&[
        "margins",
        "--controller",
        "pi",
        "--kp",
        "0.3",
        "--ki",
        "0.2",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.starts_with("Worst margins over the box at PI Kp = 0.3"),
        "{out}"
    );
}
