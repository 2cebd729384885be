//! `--controller pd|pi|pid`: on `analyze` the IMC-PD as a PD gives the `--lambda` numbers, the
//! robust gain margin and intervals in the JSON; `margins`, `simulate` (both models), `curves`,
//! `valueset` and `worst` give the lambda path's numbers for the IMC-PD as a PD (one table of
//! runs each, [`imc_as_pd_runs`]); `simulate` reports the derivative filter it ran with; bad
//! controllers are refused with the flag named.

use crate::cli_support::{imc_as_pd_args, run_cli, temp_file};
use serde_json::Value;

/// [`json`] of the command on `family` (None: Table 2).
fn json_in(family: Option<&str>, args: &[&str]) -> Value {
    let mut args = args.to_vec();
    args.extend(family.iter().flat_map(|f| ["--family", f]));
    json(&args)
}

fn json(args: &[&str]) -> Value {
    let (code, out, err) = run_cli(args);
    assert_eq!(code, 0, "{args:?}: {err}");
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("{args:?}: {e}: {out}"))
}

/// A command's report for the IMC-PD of a lambda (`--lambda`) and for it written as a PD
/// ([`imc_as_pd_args`]), on one family.
struct ImcAsPd {
    /// The run, for messages: the command, the family and lambda.
    at: String,
    lambda: f64,
    /// `analyze --json` of the family (its nominal, box and lambda_min).
    family: Value,
    imc: Value,
    pd: Value,
}

/// The runs of `args` (a command and its arguments but the design), one per row (family, None:
/// Table 2; lambda) of `table`, with what every report shares checked: the `--lambda` report
/// names lambda at the JSON pointer `lambda_at`, the PD's names no lambda there and its
/// `controller.kind` is `pd` (None: the report names no design, as the curves' array).
fn imc_as_pd_runs(
    args: &[&str],
    lambda_at: Option<&str>,
    table: &[(Option<&str>, f64)],
) -> Vec<ImcAsPd> {
    table
        .iter()
        .map(|&(family, lambda)| {
            let at = format!("{args:?} on {family:?} at lambda {lambda}");
            let analyze = json_in(family, &["analyze", "--json"]);
            let nominal = &analyze["nominal"];
            let pd_args = imc_as_pd_args(
                nominal["K"].as_f64().unwrap(),
                nominal["tau"].as_f64().unwrap(),
                lambda,
            );
            let l = lambda.to_string();
            let mut a = args.to_vec();
            a.extend(["--lambda", l.as_str()]);
            let mut b = args.to_vec();
            b.extend(pd_args.iter().map(String::as_str));
            let (imc, pd) = (json_in(family, &a), json_in(family, &b));
            if let Some(pointer) = lambda_at {
                let named = imc.pointer(pointer).and_then(Value::as_f64);
                assert_eq!(named, Some(lambda), "{at}: {pointer}");
                assert!(pd.pointer(pointer).is_none(), "{at}: {pointer} in {pd}");
                assert_eq!(pd["controller"]["kind"], "pd", "{at}");
            }
            ImcAsPd {
                at,
                lambda,
                family: analyze,
                imc,
                pd,
            }
        })
        .collect()
}

#[test]
fn the_imc_pd_as_a_pd_matches_the_lambda_path() {
    let runs = imc_as_pd_runs(
        &["analyze", "--json"],
        Some("/controller/lambda"),
        &[(None, 0.265)],
    );
    for ImcAsPd {
        lambda, imc, pd, ..
    } in &runs
    {
        let margin = |v: &Value| v["robust_gain_margin"]["value"].as_f64().unwrap();
        assert!((margin(imc) / margin(pd) - 1.0).abs() < 1e-9);
        assert!((margin(imc) - 1.35209).abs() < 2e-4, "{}", margin(imc));
        let lambda_min = imc["lambda_min"]["cdt"].as_f64().unwrap();
        assert!((lambda / margin(imc) / lambda_min - 1.0).abs() < 1e-6);
        for test in ["disk", "cdt"] {
            assert_eq!(imc["verdict"][test], pd["verdict"][test], "{test}");
        }
        let intervals = pd["robust_gain_intervals"].as_array().unwrap();
        assert_eq!(intervals[0][0].as_f64(), Some(0.0));
        assert!((intervals[0][1].as_f64().unwrap() / margin(pd) - 1.0).abs() < 1e-12);
        let w = pd["robust_gain_margin"]["omega_rad_s"].as_f64().unwrap();
        assert!((w - 13.29).abs() < 0.05, "{w}");
    }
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
    let runs = imc_as_pd_runs(
        &["margins", "--json"],
        Some("/lambda_s"),
        &[(None, 0.265), (None, 0.15)],
    );
    for ImcAsPd {
        lambda, imc, pd, ..
    } in &runs
    {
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

/// The numbers of a JSON array.
fn numbers(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap_or_else(|| panic!("not an array: {v}"))
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn largest_difference(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn simulate_of_the_imc_pd_as_a_pd_gives_the_lambda_numbers() {
    for (model, tol) in [("nonlinear", 1e-9), ("linear", 1e-7)] {
        let runs = imc_as_pd_runs(
            &[
                "simulate", "--step", "0.5", "--model", model, "--format", "json",
            ],
            Some("/controller/lambda"),
            &[(None, 0.265), (None, 0.15)],
        );
        for ImcAsPd {
            lambda, imc, pd, ..
        } in &runs
        {
            assert_eq!(numbers(&imc["t"]), numbers(&pd["t"]));
            for key in ["y", "u", "normalised"] {
                let d = largest_difference(&numbers(&imc[key]), &numbers(&pd[key]));
                // The linear u holds Kd y', whose RK4 error is larger than y's.
                let tol = if key == "u" && model == "linear" {
                    20.0 * tol
                } else {
                    tol
                };
                assert!(d <= tol, "{model} {key} at lambda {lambda}: {d:e}");
            }
            let m = |v: &Value, k: &str| v["metrics"][k].as_f64();
            for k in ["overshoot_pct", "final_value_rev"] {
                let (x, y) = (m(imc, k).unwrap(), m(pd, k).unwrap());
                assert!((x - y).abs() <= 100.0 * tol, "{model} {k}: {x} against {y}");
            }
            assert_eq!(imc["metrics"]["settled"], pd["metrics"]["settled"]);
        }
    }
}

#[test]
fn simulate_reports_the_derivative_filter_the_controller_ran_with() {
    let servo = robust_servo_core::sim::ServoParams::default();
    let sim = |extra: &[&str]| {
        let mut args = vec![
            "simulate",
            "--step",
            "0.5",
            "--duration",
            "1",
            "--format",
            "json",
        ];
        args.extend_from_slice(extra);
        json(&args)
    };
    let tf = |v: &Value| v["tf_s"].as_f64().unwrap_or_else(|| panic!("no tf_s: {v}"));
    let pd = ["--controller", "pd", "--kp", "1.6", "--kd", "0.33"];
    // Given: the value of --tf, on both models.
    for model in ["nonlinear", "linear"] {
        let mut args = pd.to_vec();
        args.extend(["--tf", "0.02", "--model", model]);
        let v = sim(&args);
        assert_eq!(tf(&v), 0.02, "{model}");
        assert_eq!(v["controller"]["Tf"].as_f64(), Some(0.02), "{model}");
    }
    // Not given: on the servo the rig's filter, ratio |Kd/Kp|, at least a sampling period
    // here; the response is the one with that --tf given.
    let rig = sim(&pd);
    let default = tf(&rig);
    assert_eq!(
        default,
        servo.derivative_filter_ratio * (0.33f64 / 1.6).abs()
    );
    assert!(
        default > 0.0 && default >= servo.sample_period_s,
        "{default}"
    );
    assert_eq!(rig["controller"]["Tf"].as_f64(), Some(0.0));
    let mut args = pd.to_vec();
    let given = format!("{default:e}");
    args.extend(["--tf", given.as_str()]);
    let explicit = sim(&args);
    assert_eq!(tf(&explicit), default);
    for key in ["y", "u"] {
        assert_eq!(numbers(&rig[key]), numbers(&explicit[key]), "{key}");
    }
    // The continuous controller has none unless given; a PI has no derivative to filter.
    let mut args = pd.to_vec();
    args.extend(["--model", "linear"]);
    assert_eq!(tf(&sim(&args)), 0.0);
    assert_eq!(
        tf(&sim(&["--controller", "pi", "--kp", "0.5", "--ki", "0.2"])),
        0.0
    );
    // The IMC-PD: the digital one's ratio Td on the servo, none in T0.
    let imc = sim(&["--lambda", "0.265"]);
    let td = imc["controller"]["Td"].as_f64().unwrap();
    assert_eq!(tf(&imc), servo.derivative_filter_ratio * td);
    assert_eq!(tf(&sim(&["--lambda", "0.265", "--model", "linear"])), 0.0);
}

#[test]
fn simulate_runs_a_pi_and_a_pid_and_refuses_bad_controllers() {
    let pi = json(&[
        "simulate",
        "--controller",
        "pi",
        "--kp",
        "0.5",
        "--ki",
        "0.2",
        "--step",
        "0.5",
        "--model",
        "linear",
        "--duration",
        "30",
        "--format",
        "json",
    ]);
    assert_eq!(pi["controller"]["kind"], "pi");
    let y = numbers(&pi["y"]);
    assert!((y.last().unwrap() - 0.5).abs() < 1e-3, "{:?}", y.last());
    let (code, out, err) = run_cli(&[
        "simulate",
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
        "--step",
        "0.25",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.starts_with("t,r,u,y"), "{out}");
    for (args, needle) in [
        (
            vec![
                "simulate",
                "--controller",
                "pd",
                "--kp",
                "1",
                "--step",
                "0.5",
            ],
            "--kd",
        ),
        (
            vec![
                "simulate",
                "--lambda",
                "0.3",
                "--controller",
                "pd",
                "--kp",
                "1",
                "--kd",
                "0.3",
                "--step",
                "0.5",
            ],
            "--controller",
        ),
        (vec!["simulate", "--step", "0.5"], "--lambda"),
        (
            vec![
                "simulate",
                "--controller",
                "pd",
                "--kp",
                "1e4",
                "--kd",
                "0.3",
                "--step",
                "0.5",
                "--model",
                "linear",
                "--duration",
                "60",
            ],
            "--controller pd",
        ),
        (
            vec![
                "simulate",
                "--controller",
                "pd",
                "--kp",
                "-1e4",
                "--kd",
                "0.3",
                "--step",
                "0.5",
            ],
            "-10000 must be >= 0",
        ),
        (
            vec!["curves", "--controller", "pi", "--kp", "1", "--omega", "1"],
            "--ki",
        ),
        (vec!["valueset", "--kd", "1", "--omega", "1"], "--lambda"),
        (
            vec!["worst", "--controller", "pd", "--kp", "0", "--kd", "1"],
            "cancels the plant's integrator",
        ),
    ] {
        let (code, _, err) = run_cli(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}

/// The relative difference of two JSON numbers, or 0 where both are equal non-numbers.
fn rel(a: &Value, b: &Value) -> f64 {
    match (a.as_f64(), b.as_f64()) {
        (Some(x), Some(y)) => (x - y).abs() / x.abs().max(1e-12),
        _ => {
            assert_eq!(a, b);
            0.0
        }
    }
}

#[test]
fn curves_and_valueset_of_the_imc_pd_as_a_pd_give_the_lambda_numbers() {
    let runs = imc_as_pd_runs(
        &["curves", "--omega", "0.5,5,13.3,40", "--format", "json"],
        None,
        &[(None, 0.265)],
    );
    let (imc, free) = (
        runs[0].imc.as_array().unwrap(),
        runs[0].pd.as_array().unwrap(),
    );
    assert_eq!(imc.len(), 4);
    for (p, q) in imc.iter().zip(free) {
        for key in ["omega", "l", "T0", "T0_l", "rho_c", "kN"] {
            assert!(
                rel(&p[key], &q[key]) < 1e-9,
                "{key}: {} against {}",
                p[key],
                q[key]
            );
        }
    }
    let nominal = &runs[0].family["nominal"];
    let pd_args = imc_as_pd_args(
        nominal["K"].as_f64().unwrap(),
        nominal["tau"].as_f64().unwrap(),
        0.265,
    );
    let pd: Vec<&str> = pd_args.iter().map(String::as_str).collect();
    // CSV: the same columns.
    let mut c = vec!["curves", "--omega", "1,2"];
    c.extend(&pd);
    let (code, out, err) = run_cli(&c);
    assert_eq!(code, 0, "{err}");
    assert!(out.starts_with("omega,l,T0,T0_l,rho_c,kN\n"), "{out}");

    let runs = imc_as_pd_runs(
        &["valueset", "--omega", "5", "--json", "--points", "8"],
        Some("/lambda"),
        &[(None, 0.265)],
    );
    let (imc, free) = (&runs[0].imc, &runs[0].pd);
    for key in ["T0", "l", "rho_c", "kN"] {
        assert!(rel(&imc[key], &free[key]) < 1e-9, "{key}");
    }
    for part in ["re", "im"] {
        assert!(rel(&imc["L0"][part], &free["L0"][part]) < 1e-9);
    }
    assert_eq!(imc["cpr"]["edge"], free["cpr"]["edge"]);
    assert_eq!(imc["edges"].as_array().unwrap().len(), 12);
    let mut b = vec!["valueset", "--omega", "5"];
    b.extend(&pd);
    let (code, out, err) = run_cli(&b);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.starts_with("Value set V(jw) at w = 5 rad/s, PD Kp = "),
        "{out}"
    );
}

/// Table 2 with every theta set to theta0: a box of zero theta width (theta- = theta+).
fn fixed_theta_family() -> std::path::PathBuf {
    let table2 = include_str!("../../assets/table2_family.csv");
    let mut text = String::new();
    for (i, line) in table2.lines().enumerate() {
        let (head, _theta) = line.rsplit_once(',').unwrap();
        text.push_str(head);
        text.push_str(if i == 0 { ",theta\n" } else { ",0.1011\n" });
    }
    temp_file("cli-controller", "fixed_theta.csv", &text)
}

/// Whether `q` sits on the box edge `label` names (`K-edge (tau-, theta+)`): the two fixed
/// parameters at those bounds of `box_` (exactly: a member on an edge is put on it), the
/// varying one within its interval.
fn on_edge(label: &str, q: &Value, box_: &Value) -> bool {
    let (varying, fixed) = label.split_once("-edge (").unwrap();
    let fixed = fixed.trim_end_matches(')');
    let at_bounds = fixed.split(", ").all(|f| {
        let (name, sign) = f.split_at(f.len() - 1);
        let [lo, hi] = [0, 1].map(|i| box_[name][i].as_f64().unwrap());
        q[name].as_f64() == Some(if sign == "-" { lo } else { hi })
    });
    let v = q[varying].as_f64().unwrap();
    let [lo, hi] = [0, 1].map(|i| box_[varying][i].as_f64().unwrap());
    at_bounds && lo <= v && v <= hi
}

#[test]
fn worst_of_the_imc_pd_as_a_pd_gives_the_lambda_member() {
    // On both sides of lambda_min (CDT), for Table 2 (0.19599 s) and for a box of zero theta
    // width: the member, its edge, kind, frequency, k_N and whether it is unstable.
    let fixed = fixed_theta_family();
    let fixed = fixed.to_str().unwrap();
    let mut table: Vec<(Option<&str>, f64)> = [0.1, 0.15, 0.19, 0.2, 0.265, 0.4]
        .map(|l| (None, l))
        .to_vec();
    table.extend([0.1, 0.14, 0.16, 0.265].map(|l| (Some(fixed), l)));
    let runs = imc_as_pd_runs(&["worst", "--json"], Some("/lambda_s"), &table);
    for family in [None, Some(fixed)] {
        // Each family's lambdas lie on both sides of its lambda_min.
        let sides: Vec<std::cmp::Ordering> = runs
            .iter()
            .zip(&table)
            .filter(|(_, row)| row.0 == family)
            .map(|(r, _)| {
                r.lambda
                    .total_cmp(&r.family["lambda_min"]["cdt"].as_f64().unwrap())
            })
            .collect();
        assert!(
            sides.contains(&std::cmp::Ordering::Less)
                && sides.contains(&std::cmp::Ordering::Greater),
            "{family:?}"
        );
    }
    for ImcAsPd {
        at,
        lambda,
        family,
        imc,
        pd,
    } in &runs
    {
        let lambda_min = family["lambda_min"]["cdt"].as_f64().unwrap();
        assert_eq!(imc["destabilising"], pd["destabilising"], "{at}");
        assert_eq!(imc["destabilising"], *lambda < lambda_min, "{at}");
        assert_eq!(imc["kind"], pd["kind"], "{at}");
        let kind = if *lambda < lambda_min {
            "negative_axis_reach"
        } else {
            "critical_perturbation"
        };
        assert_eq!(imc["kind"], kind, "{at}");
        // The same edge, and one the member lies on.
        assert_eq!(imc["edge"], pd["edge"], "{at}");
        let edge = imc["edge"]
            .as_str()
            .unwrap_or_else(|| panic!("{at}: no edge"));
        assert!(on_edge(edge, &imc["plant"], &family["box"]), "{at}: {imc}");
        assert!(on_edge(edge, &pd["plant"], &family["box"]), "{at}: {pd}");
        for key in ["K", "tau", "theta"] {
            let d = rel(&imc["plant"][key], &pd["plant"][key]);
            assert!(d < 1e-6, "{at} {key}: {d:e}");
        }
        for key in ["omega_rad_s", "k_n"] {
            let d = rel(&imc[key], &pd[key]);
            assert!(d < 1e-6, "{at} {key}: {d:e}");
        }
        let d = rel(&imc["rightmost_pole"]["re"], &pd["rightmost_pole"]["re"]);
        assert!(d < 1e-3, "{at} pole: {d:e}");
    }
    let (code, out, err) = run_cli(&["worst", "--controller", "pi", "--kp", "0.3", "--ki", "0.2"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.starts_with("Worst member under PI Kp = 0.3"), "{out}");
}
