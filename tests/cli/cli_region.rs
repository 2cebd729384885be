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

/// A family of the fuzz reproducers, written where the binary can read it.
fn fuzz_family(name: &str, text: &str) -> String {
    crate::cli_support::temp_file("cli_region", name, text)
        .to_string_lossy()
        .into_owned()
}

/// `analyze`'s JSON for the PID (Kp, Kd) at `point` (gains >= 0), Ki and Tf over `family`.
fn pid_analysis(family: &str, point: [f64; 2], ki: &str, tf: &str) -> Value {
    assert!(point[0] >= 0.0 && point[1] >= 0.0, "{point:?}");
    json(&[
        "analyze",
        "--family",
        family,
        "--controller",
        "pid",
        "--kp",
        &format!("{:e}", point[0]),
        "--kd",
        &format!("{:e}", point[1]),
        "--ki",
        ki,
        "--tf",
        tf,
        "--json",
    ])
}

/// Whether `analyze` says the PID (Kp, Kd) at `point`, Ki and Tf over `family` is robust (CDT).
fn pid_robust(family: &str, point: [f64; 2], ki: &str, tf: &str) -> bool {
    pid_analysis(family, point, ki, tf)["verdict"]["cdt"] == "robust"
}

/// Eight members with K and theta equal, tau from 3.89e-4 to 3.98e-3 s: the box is a segment
/// in tau, its value sets curves, and along the rays of the PID plane the line of controllers
/// meets them at points moving with w. Every ray's box interval is narrower than the
/// nominal's, `analyze` agrees at each end (robust just inside, not just outside) and finds the
/// gains between the nominal's start and the box's nominally stable but not robust. On the ray
/// (0.99999953, 0.00096965) `analyze` puts the box's interval at [554.05, 198170]: at g = 510
/// (the reproducer's point) the nominal is stable and the tau = 3.98e-3 member has a pole at
/// +0.297 + j42.9.
#[test]
fn a_box_thin_in_two_parameters_bounds_the_pid_planes_rays() {
    let family = fuzz_family("region_pid_contra.csv", CONTRA);
    let (ki, tf) = ("131765.761165546", "1.7523518869941077e-05");
    let r = json(&[
        "region",
        "--family",
        &family,
        "--controller",
        "pid",
        "--ki",
        ki,
        "--tf",
        tf,
        "--rays",
        "8",
        "--json",
    ]);
    let mut ends = 0;
    for ray in r["rays"].as_array().unwrap() {
        let d = [
            ray["direction"][0].as_f64().unwrap(),
            ray["direction"][1].as_f64().unwrap(),
        ];
        assert!(d[0] >= 0.0 && d[1] >= 0.0, "{d:?}");
        let boxed = ray["box_intervals"].as_array().unwrap();
        let nominal = ray["nominal_intervals"].as_array().unwrap();
        assert_eq!(boxed.is_empty(), nominal.is_empty(), "{d:?}");
        for (b, n) in boxed.iter().zip(nominal) {
            let (lo, hi) = (b[0].as_f64().unwrap(), b[1].as_f64().unwrap());
            let n_lo = n[0].as_f64().unwrap();
            assert!(lo > n_lo * 1.2, "{d:?}: {b:?} vs the nominal's {n:?}");
            for (g, want) in [
                (lo * 0.999, false),
                (lo * 1.001, true),
                (hi * 0.999, true),
                (hi * 1.001, false),
            ] {
                assert_eq!(
                    pid_robust(&family, [g * d[0], g * d[1]], ki, tf),
                    want,
                    "{d:?} at {g}"
                );
            }
            let g = (n_lo * lo).sqrt();
            let a = pid_analysis(&family, [g * d[0], g * d[1]], ki, tf);
            assert_eq!(a["nominal_stable"], true, "{d:?} at {g}");
            assert_eq!(a["verdict"]["cdt"], "not_robust", "{d:?} at {g}");
            ends += 2;
        }
    }
    // Seven rays with a robust interval; the Kd axis (Kp = 0 at Ki > 0) has none.
    assert_eq!(ends, 14, "seven rays with a robust interval");
    let d = [0.99999953, 0.00096965];
    for (g, want) in [
        (510.0, false),
        (554.05 * 0.999, false),
        (554.05 * 1.001, true),
        (198170.0 * 0.999, true),
        (198170.0 * 1.001, false),
    ] {
        assert_eq!(
            pid_robust(&family, [g * d[0], g * d[1]], ki, tf),
            want,
            "{d:?} at {g}"
        );
    }
    assert_eq!(
        pid_analysis(&family, [509.99976, 0.49452], ki, tf)["nominal_stable"],
        true
    );
}

/// The paper's family on the PID plane at Ki = 2 finishes with 5, 6, 7, 9 and 11 rays, and
/// each axis ray's intervals (Kd = 0, Kp = 0) hold at their points by `analyze`.
#[test]
fn the_pid_planes_axis_rays_finish_with_analyzes_answer() {
    for rays in ["5", "6", "7", "9", "11"] {
        let r = json(&[
            "region",
            "--controller",
            "pid",
            "--ki",
            "2",
            "--rays",
            rays,
            "--json",
        ]);
        let mut axis = 0;
        for ray in r["rays"].as_array().unwrap() {
            let d = [
                ray["direction"][0].as_f64().unwrap(),
                ray["direction"][1].as_f64().unwrap(),
            ];
            if d[0] != 0.0 && d[1] != 0.0 {
                continue;
            }
            axis += 1;
            for b in ray["box_intervals"].as_array().unwrap() {
                let lo = b[0].as_f64().unwrap();
                let g = match b[1].as_f64() {
                    Some(hi) if lo > 0.0 => (lo * hi).sqrt(),
                    Some(hi) => 0.5 * hi,
                    None => 2.0 * lo + 1.0,
                };
                let a = json(&[
                    "analyze",
                    "--controller",
                    "pid",
                    "--kp",
                    &format!("{:e}", g * d[0]),
                    "--kd",
                    &format!("{:e}", g * d[1]),
                    "--ki",
                    "2",
                    "--json",
                ]);
                assert_eq!(a["verdict"]["cdt"], "robust", "{rays} rays, {d:?} at {g}");
            }
        }
        assert!(axis >= 1, "{rays} rays");
    }
}

/// A delay-free point family on the PID plane: handled (as `analyze --controller pid` handles
/// it), the box's intervals the nominal's; and a PD plane whose rays the analysis cannot scan
/// is refused with a message that names what is too large, the phase, and does not contradict
/// itself.
#[test]
fn fuzz_families_get_an_answer_or_a_clear_refusal() {
    let theta0 = fuzz_family("region_pid_theta0.csv", THETA0);
    let r = json(&[
        "region",
        "--family",
        &theta0,
        "--controller",
        "pid",
        "--ki",
        "1.3305974819154467e-05",
        "--rays",
        "4",
        "--json",
    ]);
    let mut robust = 0;
    for ray in r["rays"].as_array().unwrap() {
        assert_eq!(ray["box_intervals"], ray["nominal_intervals"]);
        robust += ray["box_intervals"].as_array().unwrap().len();
    }
    assert!(robust > 0);
    let wide = fuzz_family("region_8decades.csv", DECADES8);
    let (code, _, err) = run_cli(&[
        "region",
        "--family",
        &wide,
        "--controller",
        "pd",
        "--rays",
        "64",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("the scan of the loop's phase") && err.contains("(at most 2.000e5)"),
        "{err}"
    );
    assert!(!err.contains("decades"), "{err}");
}

const CONTRA: &str = "label,K,tau,theta\nm0,0.014084833385668237,0.0003886824868075592,0.0002519037404288065\nm1,0.014084833385668237,0.0004224665197318691,0.0002519037404288065\nm2,0.014084833385668237,0.0034119782420470295,0.0002519037404288065\nm3,0.014084833385668237,0.0017362303496514285,0.0002519037404288065\nm4,0.014084833385668237,0.0039770731349316685,0.0002519037404288065\nm5,0.014084833385668237,0.0024044305728849803,0.0002519037404288065\nm6,0.014084833385668237,0.0030917676334829293,0.0002519037404288065\nm7,0.014084833385668237,0.0032949011338273275,0.0002519037404288065\n";
const THETA0: &str = "label,K,tau,theta\nm0,0.010990513822511119,2626.897156631383,0.0\n";
const DECADES8: &str = "label,K,tau,theta\nm0,23.104697126117493,0.0026942523284914054,12.139847281646128\nm1,21.592701737773453,0.002599605622387644,13.97338462789946\nm2,21.77013137848421,0.0028597350143579774,13.870004310560716\nm3,20.797759212921342,0.0029371975346960885,12.32795112369857\nm4,22.36038951045798,0.0028275222917238333,18.175051626317956\nm5,22.64003497825576,0.0025160602578471257,20.117295224836262\nm6,22.405386663925377,0.002571954164117715,16.86916006736562\nm7,23.464219732211664,0.0025210179232417404,18.242231229848123\n";
