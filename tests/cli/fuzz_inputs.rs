//! Bad input at scale: generated inputs thrown at every parser and at the analysis through
//! the CLI, in-process. A case fails on a panic, on a NaN, inf or stray null in an output
//! that came back `Ok`, or on a hang (a watchdog ends the run when one case takes longer
//! than `CASE_LIMIT`).
//!
//! The inputs: family CSVs (random text, near-valid files with extreme numbers, blank lines,
//! a byte-order mark, missing or extra fields), records (t,r,u,y CSV), session JSON (the
//! app's save file, with the gui feature), share-link fragments, and numeric CLI flags of
//! `curves`, `valueset`, `simulate`, `analyze` and `conservatism` (NaN, inf, 0, 1e308, 5e-324, tiny
//! intervals, sizes past their bounds).
//!
//! Sizes: `FUZZ_CASES` (default 10000, spread over the targets below) and `FUZZ_SEED` (a u64,
//! default 0: the same cases on every run). CI runs the default within a minute; the long
//! run is `FUZZ_CASES=100000 cargo test --release --test core fuzz_inputs -- --nocapture`.

use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};
use robust_servo::cli::{Cli, run};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// Longest time one case may take before the watchdog ends the run (debug build, a loaded
/// 2-core machine): generous, a hang is minutes or forever.
const CASE_LIMIT: Duration = Duration::from_secs(60);

fn total_cases() -> u32 {
    std::env::var("FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(10_000)
}

fn seed() -> u64 {
    std::env::var("FUZZ_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0)
}

/// How many cases came back Ok (and were checked) and how many as errors: printed per
/// target, so that a generator that only makes errors shows.
static OKS: AtomicUsize = AtomicUsize::new(0);
static ERRS: AtomicUsize = AtomicUsize::new(0);
static VALID_FAMILIES: AtomicUsize = AtomicUsize::new(0);

fn count(ok: bool) {
    if ok { &OKS } else { &ERRS }.fetch_add(1, Ordering::Relaxed);
}

/// The case now running and since when, for the watchdog.
static CURRENT: Mutex<Option<(Instant, String)>> = Mutex::new(None);

fn start_watchdog() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        std::thread::spawn(|| {
            loop {
                std::thread::sleep(Duration::from_millis(500));
                let hung = CURRENT
                    .lock()
                    .ok()
                    .and_then(|c| c.as_ref().map(|(t, s)| (t.elapsed(), s.clone())))
                    .filter(|(e, _)| *e > CASE_LIMIT);
                if let Some((e, case)) = hung {
                    eprintln!("HANG: a case ran for {e:?} (> {CASE_LIMIT:?}): {case}");
                    std::process::exit(3);
                }
            }
        });
    });
}

/// Runs `f` as one watched case.
fn watched<T>(case: impl FnOnce() -> String, f: impl FnOnce() -> T) -> T {
    if let Ok(mut c) = CURRENT.lock() {
        *c = Some((Instant::now(), case()));
    }
    let r = f();
    if let Ok(mut c) = CURRENT.lock() {
        *c = None;
    }
    r
}

/// A runner with a fixed seed, no persistence files, `share` of the total cases.
fn runner(share: f64) -> TestRunner {
    start_watchdog();
    let cases = ((f64::from(total_cases()) * share).round() as u32).max(1);
    let mut bytes = [0u8; 32];
    bytes[..8].copy_from_slice(&seed().to_le_bytes());
    TestRunner::new_with_rng(
        Config {
            cases,
            failure_persistence: None,
            max_shrink_iters: 256,
            ..Config::default()
        },
        TestRng::from_seed(RngAlgorithm::ChaCha, &bytes),
    )
}

fn check(cases: u32, what: &str, result: Result<(), impl std::fmt::Display>) {
    if let Err(e) = result {
        panic!("{what}: {e}");
    }
    eprintln!(
        "{what}: {cases} cases passed (so far in this process: {} Ok outputs checked, {} errors)",
        OKS.load(Ordering::Relaxed),
        ERRS.load(Ordering::Relaxed)
    );
}

// ---------------------------------------------------------------------------------------
// Generators.

/// A number as a user might type it: ordinary, extreme, not finite, or not a number.
fn number_text() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => (0.001f64..10.0).prop_map(|v| format!("{v}")),
        1 => (-10.0f64..0.0).prop_map(|v| format!("{v}")),
        2 => prop::sample::select(vec![
            "NaN", "nan", "inf", "-inf", "+inf", "infinity", "0", "-0", "0.0", "1e308",
            "-1e308", "1.7e308", "1e309", "1e-300", "5e-324", "-5e-324", "1e-9", "1e160",
            "2.2250738585072014e-308", "1", "-1", "", " ", "abc", "0x10", "1,5", "1e", "--1",
            "3.0.0", "\u{00a0}1",
        ])
        .prop_map(String::from),
        1 => any::<f64>().prop_map(|v| format!("{v}")),
        1 => (-330i32..310).prop_map(|e| format!("1e{e}")),
    ]
}

/// A positive number of a plausible size for a plant parameter, or an extreme one.
fn param_text() -> impl Strategy<Value = String> {
    prop_oneof![
        6 => (0.01f64..5.0).prop_map(|v| format!("{v:.4}")),
        2 => number_text(),
    ]
}

fn label() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => "[a-z0-9/ ]{0,6}",
        1 => Just("\"quoted, label\"".to_string()),
        1 => Just("\"unterminated".to_string()),
        1 => "[^\n]{0,8}",
    ]
}

/// A family CSV: near valid (header variants, members with any numbers, blank lines, a
/// BOM, short or long rows), or random text.
fn family_csv() -> impl Strategy<Value = String> {
    let header = prop::sample::select(vec![
        "label,K,tau,theta",
        "label,K,tau,theta,amplitude_rev",
        "theta,tau,K,label",
        "LABEL,k,TAU,Theta",
        "label,K,tau",
        "label,K,tau,theta,theta",
        "",
    ]);
    let row = (
        label(),
        param_text(),
        param_text(),
        param_text(),
        prop::option::of(number_text()),
        0u8..10,
    )
        .prop_map(|(l, k, tau, theta, amp, shape)| match (shape, amp) {
            (0, _) => format!("{l},{k},{tau}"),
            (1, _) => format!("{l},{k},{tau},{theta},1,2,3"),
            (2, _) => String::new(),
            (_, Some(a)) => format!("{l},{k},{tau},{theta},{a}"),
            (_, None) => format!("{l},{k},{tau},{theta}"),
        });
    let near_valid = (
        any::<bool>(),
        header,
        prop::collection::vec(row, 0..7),
        prop::sample::select(vec!["\n", "\r\n"]),
        any::<bool>(),
    )
        .prop_map(|(bom, h, rows, nl, trailing)| {
            let mut s = String::new();
            if bom {
                s.push('\u{feff}');
            }
            s.push_str(h);
            for r in rows {
                s.push_str(nl);
                s.push_str(&r);
            }
            if trailing {
                s.push_str(nl);
            }
            s
        });
    // Valid files with plausible members, one field perhaps extreme (a family a user could
    // really give): most of them reach the analysis.
    let extreme = prop::sample::select(vec![
        "1e-300", "1e308", "1e160", "1e-9", "0", "5e-324", "1e-12", "1e6", "1e-4", "100",
    ]);
    let clean = (
        prop::collection::vec((0.5f64..5.0, 0.01f64..1.0, 0.0f64..0.3), 1..6),
        prop::option::of((0usize..6, 0usize..3, extreme)),
        any::<bool>(),
        any::<bool>(),
    )
        .prop_map(|(members, poke, bom, blank)| {
            let mut s = String::from(if bom {
                "\u{feff}label,K,tau,theta\n"
            } else {
                "label,K,tau,theta\n"
            });
            for (i, (k, tau, theta)) in members.iter().enumerate() {
                let mut f = [
                    format!("{k:.4}"),
                    format!("{tau:.4}"),
                    format!("{theta:.4}"),
                ];
                if let Some((row, col, v)) = poke.filter(|p| p.0 == i) {
                    let _ = row;
                    f[col] = v.to_string();
                }
                if blank && i == 0 {
                    s.push('\n');
                }
                s.push_str(&format!("m{i},{},{},{}\n", f[0], f[1], f[2]));
            }
            s
        });
    prop_oneof![
        5 => clean,
        4 => near_valid,
        1 => "[ -~\n]{0,120}",
        1 => any::<String>().prop_map(|s| s.chars().take(120).collect()),
    ]
}

/// A record CSV t,r,u,y: near valid (regular time, any values), or random text.
fn record_csv() -> impl Strategy<Value = String> {
    let header = prop::sample::select(vec!["t,r,u,y", "y,u,r,t", "t,r,u", "T,R,U,Y", ""]);
    let value = prop_oneof![
        6 => (-2.0f64..2.0).prop_map(|v| format!("{v:.5}")),
        1 => number_text(),
    ];
    let near_valid = (
        any::<bool>(),
        header,
        prop::sample::select(vec![0.0084, 0.01, 1e-300, 0.0, -0.01, 1e300]),
        prop::collection::vec((value.clone(), value.clone(), value, 0u8..20), 0..40),
    )
        .prop_map(|(bom, h, dt, rows)| {
            let mut s = String::new();
            if bom {
                s.push('\u{feff}');
            }
            s.push_str(h);
            for (i, (r, u, y, shape)) in rows.into_iter().enumerate() {
                s.push('\n');
                let t = i as f64 * dt;
                match shape {
                    0 => {}
                    1 => s.push_str(&format!("{t},{r},{u}")),
                    2 => s.push_str(&format!("{r},{t},{u},{y}")),
                    _ => s.push_str(&format!("{t},{r},{u},{y}")),
                }
            }
            s
        });
    prop_oneof![
        8 => near_valid,
        1 => "[ -~\n]{0,120}",
    ]
}

// ---------------------------------------------------------------------------------------
// Checks of outputs.

/// Keys whose null means "none" (an optional edge, a time never reached), not a number.
const NULL_KEYS: &[&str] = &[
    "farthest_edge",
    "edge",
    "param_value",
    "rise_time_s",
    "settling_time_s",
];

/// Objects of `analyze --json` (and `conservatism --json`, `servo-limit --json`'s
/// `lambda_min_s`) whose values may be null by contract: `lambda_min` where no
/// lambda passes (then `lambda_min_reason` says why, checked in [`check_output`]), its
/// frequency where no peak sets it, and the reason where a peak does.
const NULL_OBJECTS: &[&str] = &[
    ".lambda_min",
    ".lambda_min_s",
    ".lambda_min_omega",
    ".lambda_min_reason",
];

/// The path of a null outside [`NULL_KEYS`] (serde_json writes a NaN or inf as null).
fn stray_null(v: &serde_json::Value, path: &str) -> Option<String> {
    match v {
        serde_json::Value::Null => Some(path.to_string()),
        serde_json::Value::Array(a) => a
            .iter()
            .enumerate()
            .find_map(|(i, x)| stray_null(x, &format!("{path}[{i}]"))),
        serde_json::Value::Object(m) => m.iter().find_map(|(k, x)| {
            // An object that gives its reason (a margin that is infinite or undefined) may
            // hold nulls beside it.
            let explained = m.get("reason").is_some_and(|r| r.is_string());
            if x.is_null()
                && (explained || NULL_KEYS.contains(&k.as_str()) || NULL_OBJECTS.contains(&path))
            {
                None
            } else {
                stray_null(x, &format!("{path}.{k}"))
            }
        }),
        _ => None,
    }
}

/// A token of the output that is a non-finite number.
fn non_finite_token(text: &str) -> Option<String> {
    // "Ti -> inf" is the analysis report's integral time of the IMC-PD (Eq. 19), not a number.
    let text = text.replace("Ti -> inf", "Ti");
    text.split(|c: char| c.is_whitespace() || ",;=()[]{}:\"".contains(c))
        .find(|t| {
            let l = t.to_ascii_lowercase();
            let l = l.trim_start_matches(['+', '-']);
            l == "nan" || l == "inf" || l == "infinity"
        })
        .map(str::to_string)
}

/// An output that came back Ok: no NaN, inf or stray null.
fn check_output(args: &[String], out: &[u8]) -> Result<(), TestCaseError> {
    let text = std::str::from_utf8(out)
        .map_err(|e| TestCaseError::fail(format!("{args:?}: output not UTF-8: {e}")))?;
    if let Some(t) = non_finite_token(text) {
        return Err(TestCaseError::fail(format!(
            "{args:?}: `{t}` in the output at exit 0"
        )));
    }
    let trimmed = text.trim_start();
    if trimmed.starts_with('{') || trimmed.starts_with('[') {
        let v: serde_json::Value = serde_json::from_str(text)
            .map_err(|e| TestCaseError::fail(format!("{args:?}: bad JSON: {e}")))?;
        for (key, test) in ["lambda_min", "lambda_min_s"]
            .iter()
            .flat_map(|k| ["disk", "cdt", "weight", "sampled"].map(|t| (k, t)))
        {
            if v.pointer(&format!("/{key}/{test}"))
                .is_some_and(|x| x.is_null())
                && !v
                    .pointer(&format!("/lambda_min_reason/{test}"))
                    .is_some_and(|x| x.is_string())
            {
                return Err(TestCaseError::fail(format!(
                    "{args:?}: {key}.{test} null without a reason"
                )));
            }
        }
        if let Some(p) = stray_null(&v, "") {
            return Err(TestCaseError::fail(format!(
                "{args:?}: null at `{p}` in the output at exit 0"
            )));
        }
    }
    Ok(())
}

/// Runs the CLI in-process; clap's own refusals and our errors are fine, a panic fails
/// (proptest catches it), an Ok output is checked.
fn run_cli(args: Vec<String>) -> Result<(), TestCaseError> {
    let argv = std::iter::once("robust-servo".to_string()).chain(args.iter().cloned());
    let Ok(cli) = <Cli as clap::Parser>::try_parse_from(argv) else {
        return Ok(());
    };
    let Some(cmd) = cli.command else {
        return Ok(());
    };
    let mut out = Vec::new();
    let r = watched(|| format!("{args:?}"), || run(cmd, &mut out));
    count(r.is_ok());
    match r {
        Ok(()) => check_output(&args, &out),
        Err(e) => {
            let msg = e.to_string();
            if msg.trim().is_empty() {
                return Err(TestCaseError::fail(format!(
                    "{args:?}: empty error message"
                )));
            }
            Ok(())
        }
    }
}

// ---------------------------------------------------------------------------------------
// Targets.

#[test]
fn family_csv_parser_and_analysis() {
    use robust_servo_core::model::Family;
    let mut r = runner(0.25);
    let dir = std::env::temp_dir().join(format!("robust_servo_fuzz_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("family.csv");
    let res = r.run(
        &(family_csv(), 0u8..11, param_text(), param_text()),
        |(text, pick, lambda, omega)| {
            let parsed = watched(|| text.clone(), || Family::from_csv_str(&text, "fuzz.csv"));
            // What the reader gives is a valid family (Family is only built valid).
            let Ok(_) = parsed else { return Ok(()) };
            VALID_FAMILIES.fetch_add(1, Ordering::Relaxed);
            // A valid family: through the CLI's analysis commands, by file like a user.
            std::fs::write(&file, &text).unwrap();
            let fam = file.to_str().unwrap().to_string();
            let lambda = lambda.trim().to_string();
            let omega = omega.trim().to_string();
            let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
            let args = match pick {
                0..=2 => s(&[
                    "curves", "--family", &fam, "--lambda", &lambda, "--omega", &omega,
                ]),
                3..=5 => s(&[
                    "valueset", "--family", &fam, "--lambda", &lambda, "--omega", &omega,
                    "--points", "8", "--json",
                ]),
                6 => s(&[
                    "simulate",
                    "--family",
                    &fam,
                    "--lambda",
                    &lambda,
                    "--step",
                    "0.5",
                    "--model",
                    "linear",
                    "--duration",
                    "1",
                    "--format",
                    "json",
                ]),
                // `analyze` on generated families: the analysis's own failures this generator
                // found (a member with tau = 1e160 gave `max |T0| l = -inf`, one with K = 5e-324
                // `inf`) are errors now (the family's frequency range, Kc finite).
                7 => s(&["analyze", "--family", &fam, "--lambda", &lambda, "--json"]),
                8 => s(&["analyze", "--family", &fam, "--lambda", &lambda]),
                9 => s(&[
                    "conservatism",
                    "--family",
                    &fam,
                    "--samples",
                    "10",
                    "--json",
                ]),
                _ => s(&[
                    "curves", "--family", &fam, "--lambda", &lambda, "--omega", "1,10",
                ]),
            };
            run_cli(args)
        },
    );
    let _ = std::fs::remove_dir_all(&dir);
    check(r.config().cases, "family CSVs", res);
    eprintln!(
        "  valid families: {}",
        VALID_FAMILIES.load(Ordering::Relaxed)
    );
}

#[test]
fn record_parser() {
    use robust_servo_core::ident::Record;
    let mut r = runner(0.2);
    let res = r.run(&record_csv(), |text| {
        let parsed = watched(|| text.clone(), || Record::from_csv_str(&text, "fuzz.csv"));
        if let Ok(rec) = parsed {
            let all = rec
                .signals
                .t_s
                .iter()
                .chain(&rec.signals.r_rev)
                .chain(&rec.signals.u)
                .chain(&rec.signals.y_rev);
            prop_assert!(all.into_iter().all(|v| v.is_finite()), "{text:?}");
            prop_assert!(rec.sample_period_s().is_finite() && rec.sample_period_s() > 0.0);
        }
        Ok(())
    });
    check(r.config().cases, "records", res);
}

#[test]
fn cli_numeric_flags() {
    let mut r = runner(0.3);
    let count = prop::sample::select(vec![
        "0",
        "1",
        "2",
        "8",
        "64",
        "100001",
        "10000000",
        "18446744073709551615",
        "-1",
        "1e3",
        "",
    ]);
    let duration = prop_oneof![
        3 => prop::sample::select(vec![
            "0.5", "1", "2", "1e-300", "5e-324", "0.0084", "0", "-1", "NaN", "inf", "1e308",
            "3600.0001", "3601",
        ])
        .prop_map(String::from),
        1 => (0.001f64..2.0).prop_map(|v| format!("{v}")),
    ];
    let args = prop_oneof![
        3 => (number_text(), prop::collection::vec(number_text(), 1..4), any::<bool>())
            .prop_map(|(l, ws, csv)| {
                let mut a = vec!["curves".into(), "--lambda".into(), l, "--omega".into(), ws.join(",")];
                if !csv {
                    a.extend(["--format".into(), "json".into()]);
                }
                a
            }),
        2 => (number_text(), number_text(), number_text(), count.clone())
            .prop_map(|(l, lo, hi, n)| {
                // N past its bound is refused before anything is allocated; a valid N is kept
                // small here (the debug build computes each point).
                let n = if n.parse::<u64>().is_ok_and(|v| v > 64 && v <= 100_000) { "64" } else { n };
                vec!["curves".into(), "--lambda".into(), l, "--omega-range".into(), format!("{lo},{hi},{n}")]
            }),
        1 => (number_text(), number_text()).prop_map(|(l, lo)| {
            // Tiny intervals: MAX just above MIN.
            let hi = lo.parse::<f64>().map(|v| format!("{}", v * (1.0 + 1e-15))).unwrap_or(lo.clone());
            vec!["curves".into(), "--lambda".into(), l, "--omega-range".into(), format!("{lo},{hi},3")]
        }),
        3 => (number_text(), number_text(), count)
            .prop_map(|(l, w, p)| {
                let p = if p == "64" { "16" } else { p };
                vec!["valueset".into(), "--lambda".into(), l, "--omega".into(), w, "--points".into(), p.into(), "--json".into()]
            }),
        3 => (number_text(), number_text(), duration, any::<bool>(), any::<bool>())
            .prop_map(|(l, step, d, linear, json)| {
                let mut a = vec!["simulate".into(), "--lambda".into(), l, "--step".into(), step, "--duration".into(), d];
                a.extend(["--model".into(), if linear { "linear" } else { "nonlinear" }.into()]);
                if json {
                    a.extend(["--format".into(), "json".into()]);
                }
                a
            }),
        // `analyze --lambda 5e-324` gave `controller.Kc` null at exit 0: now refused (lambda
        // outside the family's range).
        1 => (number_text(), any::<bool>())
            .prop_map(|(l, json)| {
                let mut a = vec!["analyze".to_string(), "--lambda".into(), l];
                if json {
                    a.push("--json".into());
                }
                a
            }),
    ];
    let res = r.run(&args, run_cli);
    check(r.config().cases, "CLI flags", res);
}

#[cfg(feature = "gui")]
#[test]
fn session_json_and_share_fragments() {
    use robust_servo_app::session::Session;
    use robust_servo_app::share;
    let mut r = runner(0.25);
    let default_json = Session::default().to_json();
    // Mutations of a real session file: a number replaced, a cut, or random text.
    let session_text = prop_oneof![
        4 => (0usize..400, number_text()).prop_map({
            let base = default_json.clone();
            move |(at, n)| {
                // Replace the n-th number literal (cyclic) by the generated text.
                let spans: Vec<(usize, usize)> = {
                    let b = base.as_bytes();
                    let mut v = Vec::new();
                    let mut i = 0;
                    while i < b.len() {
                        if b[i].is_ascii_digit() || (b[i] == b'-' && i + 1 < b.len() && b[i + 1].is_ascii_digit()) {
                            let s = i;
                            while i < b.len() && (b[i].is_ascii_alphanumeric() || b".-+".contains(&b[i])) {
                                i += 1;
                            }
                            v.push((s, i));
                        } else {
                            i += 1;
                        }
                    }
                    v
                };
                if spans.is_empty() {
                    return base.clone();
                }
                let (s, e) = spans[at % spans.len()];
                format!("{}{}{}", &base[..s], n, &base[e..])
            }
        }),
        1 => (0usize..4000).prop_map({
            let base = default_json.clone();
            move |cut| base.chars().take(cut).collect()
        }),
        1 => "[ -~\n]{0,120}",
    ];
    let fragment = prop_oneof![
        3 => (number_text(), number_text(), prop::sample::select(vec!["overview", "nyquist", "curves", "steps", "family", "NYQUIST", "", "x"]))
            .prop_map(|(l, w, v)| format!("#lambda={l}&w={w}&view={v}")),
        2 => family_csv().prop_map(|csv| {
            // A family as the link carries it: its members' JSON, base64url.
            let fam = robust_servo_core::model::Family::from_csv_str(&csv, "x")
                .map(|f| serde_json::to_string(&f.members()).unwrap_or_default())
                .unwrap_or(csv);
            format!("lambda=0.3&family={}", share::base64url_encode(fam.as_bytes()))
        }),
        1 => "[#a-z=&%0-9.eE+_-]{0,80}",
        1 => "[ -~]{0,200}",
    ];
    let res = r.run(&(session_text, fragment), |(json, frag)| {
        let s = watched(|| json.clone(), || Session::from_json(&json, "fuzz.json"));
        if let Ok(s) = s {
            prop_assert!(
                s.lambda_s.is_finite() && s.omega_rad_s.is_finite(),
                "{json}"
            );
            // The family is valid by construction; its box and nominal are finite.
            prop_assert!(family_is_finite(&s.family), "{json}");
        }
        let d = watched(|| frag.clone(), || share::decode_fragment(&frag));
        if let Ok(Some(st)) = d {
            prop_assert!(st.lambda_s.is_finite() && st.lambda_s > 0.0, "{frag}");
            prop_assert!(st.omega_rad_s.is_finite() && st.omega_rad_s > 0.0, "{frag}");
            prop_assert!(family_is_finite(&st.family), "{frag}");
            // What decodes encodes back to exactly the same state (serde_json's
            // `float_roundtrip`: its default parser was an ulp off, found here with
            // K = 2.1697581109148405e-225).
            let again = share::decode(&share::encode(&st)).map_err(TestCaseError::fail)?;
            prop_assert_eq!(again, st);
        }
        Ok(())
    });
    check(r.config().cases, "session JSON and share links", res);
}

/// The nominal and every bound of the box finite, K within its bounds, tau > 0 and theta >= 0
/// on every member: what a valid family promises its users.
fn family_is_finite(f: &robust_servo_core::model::Family) -> bool {
    let n = f.nominal();
    let b = f.param_box();
    let finite = [
        n.k(),
        n.tau(),
        n.theta(),
        b.k().lo(),
        b.k().hi(),
        b.tau().lo(),
        b.tau().hi(),
        b.theta().lo(),
        b.theta().hi(),
    ]
    .iter()
    .all(|v| v.is_finite());
    finite
        && !f.members().is_empty()
        && f.members().iter().all(|m| {
            m.params.k() >= robust_servo_core::model::MIN_GAIN
                && m.params.k() <= robust_servo_core::model::MAX_GAIN
                && m.params.tau() > 0.0
                && m.params.theta() >= 0.0
        })
}
