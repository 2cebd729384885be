//! Sizes and limits of what a user brings: a lesson file's stated limits (README.md, "Lessons
//! in the app") and its reserved id; the subcommands that analyse a family refuse what
//! `analyze` refuses, with the same message; extreme gains print no inf, NaN or unexplained
//! null; and reading a family is linear in its members.

use crate::cli_support::{run_cli, temp_file};
use robust_servo_core::lesson::{Lesson, LessonError, builtin};
use robust_servo_core::model::{Family, Param};

/// A lesson with its id and title, and steps with their title, section and text (each step on
/// two lines, the first of them line 5).
fn lesson_json(id: &str, title: &str, steps: &[(&str, &str, &str)]) -> String {
    let steps: Vec<String> = (1..)
        .zip(steps)
        .map(|(i, &(step_title, section, text))| {
            format!(
                "    {{\"id\": \"s{i}\", \"title\": {}, \"section\": {}, \"text\": {},\n      \
                 \"state\": {{\"lambda_s\": 0.3, \"omega_rad_s\": 2}}}}",
                serde_json::to_string(step_title).unwrap(),
                serde_json::to_string(section).unwrap(),
                serde_json::to_string(text).unwrap(),
            )
        })
        .collect();
    format!(
        "{{\n  \"id\": {},\n  \"title\": {},\n  \"steps\": [\n{}\n  ]\n}}\n",
        serde_json::to_string(id).unwrap(),
        serde_json::to_string(title).unwrap(),
        steps.join(",\n")
    )
}

const FINE: (&str, &str, &str) = ("A step", "2.1", "A few sentences.");

#[test]
fn a_lesson_within_the_stated_limits_loads() {
    // The limits of README.md, each reached exactly: a 1 MiB file, 120-character titles, a
    // 40-character section, a 1200-character text, 100 steps.
    let title = "t".repeat(120);
    let step = (title.as_str(), &"s".repeat(40)[..], &"x".repeat(1200)[..]);
    let text = lesson_json("mine", &title, &[step; 100]);
    let lesson = Lesson::from_json(&text, "mine.json").unwrap();
    assert_eq!(lesson.steps.len(), 100);
    let padded = format!("{text}{}", " ".repeat((1 << 20) - text.len()));
    assert_eq!(padded.len(), 1_048_576);
    assert!(Lesson::from_json(&padded, "mine.json").is_ok());
    let over = format!("{padded} ");
    let e = Lesson::from_json(&over, "mine.json")
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("mine.json: ") && e.contains("1048577 bytes") && e.contains("1048576"),
        "{e}"
    );
}

/// A lesson whose title is 10 MB is refused, in the library and by `lessons --lessons`, with
/// the file, the limit and the actual size, before it is parsed or drawn.
#[test]
fn a_10_mb_lesson_title_is_refused_with_the_limit() {
    let title = "x".repeat(10_000_000);
    let text = lesson_json("mine", &title, &[FINE]);
    let e = Lesson::from_json(&text, "big.json").unwrap_err();
    assert!(
        matches!(e, LessonError::TooLarge { bytes, .. } if bytes == text.len() as u64),
        "{e:?}"
    );
    let path = temp_file("limits", "big.json", &text);
    let (code, out, err) = run_cli(&["lessons", "--lessons", path.to_str().unwrap()]);
    assert_eq!(code, 2, "{out}");
    assert!(
        err.contains("big.json")
            && err.contains(&format!("{} bytes", text.len()))
            && err.contains("at most 1048576 bytes")
            && !err.contains("panicked"),
        "{err}"
    );
    // A title over its own limit in a small file: the field, the limit and the length.
    let e = Lesson::from_json(&lesson_json("mine", &"x".repeat(121), &[FINE]), "t.json")
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("t.json: line 3, column 134: lesson title: ")
            && e.contains("121 characters")
            && e.contains("at most 120"),
        "{e}"
    );
}

#[test]
fn each_step_field_over_its_limit_names_its_line_and_field() {
    let long = |n: usize| "y".repeat(n);
    for (field, step, len, max) in [
        ("title", (&long(121)[..], "2.1", "Text."), 121, 120),
        ("section", ("T", &long(41)[..], "Text."), 41, 40),
        ("text", ("T", "2.1", &long(1201)[..]), 1201, 1200),
    ] {
        // Step 3's field (line 9): the first two are fine.
        let text = lesson_json("mine", "L", &[FINE, FINE, step]);
        let e = Lesson::from_json(&text, "f.json").unwrap_err().to_string();
        assert!(
            e.starts_with("f.json: line 9, column ")
                && e.contains(&format!(": step {field}: "))
                && e.contains(&format!("{len} characters"))
                && e.contains(&format!("at most {max}")),
            "{field}: {e}"
        );
    }
    let e = Lesson::from_json(&lesson_json("mine", "L", &[FINE; 101]), "f.json")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("lesson steps") && e.contains("101 steps") && e.contains("1 to 100"),
        "{e}"
    );
}

/// The built-in lesson's id is reserved: a teacher's file taking it is refused by the library
/// (every reader: the CLI, `render --lesson`, the app) and by `lessons --lessons`; the
/// built-in lesson itself still loads under it.
#[test]
fn the_reserved_id_paper_is_refused_in_a_teachers_file() {
    let text = lesson_json("paper", "Mine", &[FINE]);
    let e = Lesson::from_json(&text, "mine.json")
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("mine.json: line 2, column 15: lesson id: ") && e.contains("'paper'"),
        "{e}"
    );
    let path = temp_file("limits", "paper-id.json", &text);
    let (code, _, err) = run_cli(&["lessons", "--lessons", path.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("paper-id.json") && err.contains("'paper'"),
        "{err}"
    );
    assert_eq!(builtin("paper").map(|l| l.id.as_str()), Some("paper"));
    assert!(Lesson::from_json(&lesson_json("paper2", "Mine", &[FINE]), "m.json").is_ok());
}

/// Reading a family is linear in its members: 200k members take at most twice 4 x 50k's CPU
/// time on this thread (quadratic would be 16 x). CPU time, not wall time: the other test
/// binaries and the browser beside it on 2 cores stretch the wall clock, not the work.
#[test]
fn reading_a_family_is_linear_in_its_members() {
    let csv = |n: usize| {
        let mut s = String::from("label,K,tau,theta\n");
        for i in 0..n {
            s.push_str(&format!("m{i},{},0.25,0.12\n", 2.0 + (i % 7) as f64 * 0.1));
        }
        s
    };
    let time = |n: usize| {
        let text = csv(n);
        let (dt, f) =
            crate::cpu_time::on_this_thread(|| Family::from_csv_str(&text, "f.csv").unwrap());
        assert_eq!(f.members().len(), n);
        dt.as_secs_f64()
    };
    let small = (0..3).map(|_| time(50_000)).fold(f64::INFINITY, f64::min);
    let large = (0..3).map(|_| time(200_000)).fold(f64::INFINITY, f64::min);
    assert!(
        large < 8.0 * small,
        "50k members: {small:.3} s, 200k: {large:.3} s (ratio {:.1})",
        large / small
    );
    // The line of a bad field late in a big file is still exact.
    let mut text = csv(100_000);
    text.push_str("\n\nlast,x,0.25,0.12\n");
    let e = Family::from_csv_str(&text, "f.csv")
        .unwrap_err()
        .to_string();
    assert!(e.contains("line 100004") && e.contains("`K`"), "{e}");
}

/// Table 2 with every gain multiplied by `scale` (the analysis depends on K/K0 only, so every
/// lambda_min is Table 2's).
fn table2_gain_scaled(scale: f64) -> String {
    Family::table2()
        .edited(|ms| {
            for m in ms {
                m.params = m.params.with(Param::K, m.params.k() * scale).unwrap();
            }
        })
        .unwrap()
        .to_csv_string()
}

/// What `analyze` refuses, `servo-limit`, `conservatism`, `curves` and `valueset` refuse with
/// the same message: a family whose scales are too far apart (a tau of 1e-25 s beside one of
/// 1e25 s), a gain out of range (1e307) and, for the commands with a lambda, a lambda outside
/// the family's range.
#[test]
fn servo_limit_conservatism_curves_refuse_what_analyze_refuses() {
    let far = temp_file(
        "limits",
        "far.csv",
        "label,K,tau,theta\na,1,1e-25,0\nb,1,1e25,0\n",
    );
    let huge = temp_file(
        "limits",
        "huge.csv",
        "label,K,tau,theta\na,1e307,0.25,0.1\nb,1.2e307,0.3,0.12\n",
    );
    for (path, needle) in [(&far, "too far apart"), (&huge, "line 2: field `K`")] {
        let f = path.to_str().unwrap();
        let (code, _, refusal) = run_cli(&["analyze", "--family", f]);
        assert_eq!(code, 2, "{refusal}");
        assert!(refusal.contains(needle), "{refusal}");
        for args in [
            vec!["servo-limit", "--family", f],
            vec!["conservatism", "--family", f],
            vec!["curves", "--lambda", "0.3", "--omega", "1", "--family", f],
            vec!["valueset", "--lambda", "0.3", "--omega", "1", "--family", f],
        ] {
            let (code, out, err) = run_cli(&args);
            assert_eq!((code, out.as_str()), (2, ""), "{args:?}");
            assert_eq!(err, refusal, "{args:?}");
        }
    }
    // lambda = 1e9 s is beyond 1e6 times Table 2's slowest time constant (0.3658 s).
    let (code, _, refusal) = run_cli(&["analyze", "--lambda", "1e9"]);
    assert_eq!(code, 2);
    assert!(refusal.contains("outside the range"), "{refusal}");
    for args in [
        vec!["curves", "--lambda", "1e9", "--omega", "1"],
        vec!["valueset", "--lambda", "1e9", "--omega", "1"],
    ] {
        let (code, _, err) = run_cli(&args);
        assert_eq!((code, &err), (2, &refusal), "{args:?}");
    }
}

/// Every `null` of a JSON output sits beside its reason: `lambda_min.X` null only with
/// `lambda_min_reason.X` set, and a row's nulls only where its `outcome` says there is no
/// such value. Returns the paths of the nulls found without one.
fn unexplained_nulls(v: &serde_json::Value) -> Vec<String> {
    let mut bad = Vec::new();
    for (ladder, reasons) in [
        ("lambda_min", "lambda_min_reason"),
        ("lambda_min_s", "lambda_min_reason"),
    ] {
        if let Some(m) = v.get(ladder).and_then(|m| m.as_object()) {
            for (k, x) in m {
                if x.is_null() && !v[reasons][k].is_string() {
                    bad.push(format!("{ladder}.{k}"));
                }
            }
        }
    }
    if let Some(rows) = v.get("rows").and_then(|r| r.as_array()) {
        for (i, r) in rows.iter().enumerate() {
            let allowed: &[&str] = match r["outcome"].as_str() {
                Some("limit") => &[],
                Some("fails_at_top") => &["lambda_limit_s"],
                Some("below_scan") => &["lambda_limit_s", "fails_at_s", "failure"],
                _ => &[],
            };
            for (k, x) in r.as_object().unwrap() {
                if x.is_null() && !allowed.contains(&k.as_str()) {
                    bad.push(format!("rows[{i}].{k}"));
                }
            }
        }
    }
    // Any other null is a number that was not finite.
    let keys = [
        "lambda_min",
        "lambda_min_s",
        "lambda_min_reason",
        "rows",
        "lambda_min_omega",
    ];
    let mut rest = v.clone();
    if let Some(o) = rest.as_object_mut() {
        o.retain(|k, _| !keys.contains(&k.as_str()));
    }
    if let Some(p) = robust_servo::cli::report::first_null(&rest, "", &[]) {
        bad.push(p);
    }
    bad
}

/// Gains at both ends of the accepted range (1e-100 and 1e100 times Table 2's): the outputs
/// of `analyze`, `conservatism`, `servo-limit` and `curves` hold no inf, NaN or unexplained
/// null, and are Table 2's own numbers (the loop depends on K/K0 only).
#[test]
fn extreme_gains_print_no_inf_nan_or_null_without_a_reason() {
    let json = |args: &[&str]| -> serde_json::Value {
        let (code, out, err) = run_cli(args);
        assert_eq!(code, 0, "{args:?}: {err}");
        let lower = out.to_lowercase();
        assert!(
            !lower.contains("inf") && !lower.contains("nan"),
            "{args:?}: {out}"
        );
        serde_json::from_str(&out).unwrap()
    };
    let reference = json(&["conservatism", "--json"]);
    let close = |a: &serde_json::Value, b: &serde_json::Value| {
        let (a, b) = (a.as_f64().unwrap(), b.as_f64().unwrap());
        (a - b).abs() <= 1e-9 * b.abs()
    };
    // Just inside the range: the largest member at 0.9999e100, the smallest at 1.0001e-100.
    for scale in [0.9999e100 / 2.9354, 1.0001e-100 / 2.2669] {
        let path = temp_file(
            "limits",
            &format!("scaled-{scale:e}.csv"),
            &table2_gain_scaled(scale),
        );
        let f = path.to_str().unwrap();
        let analyze = json(&["analyze", "--json", "--family", f]);
        let ladder = json(&["conservatism", "--json", "--family", f]);
        let servo = json(&["servo-limit", "--json", "--step", "0.25", "--family", f]);
        let curves = json(&[
            "curves",
            "--lambda",
            "0.3",
            "--omega-range",
            "0.01,1000,50",
            "--format",
            "json",
            "--family",
            f,
        ]);
        for v in [&analyze, &ladder, &servo, &curves] {
            assert_eq!(unexplained_nulls(v), Vec::<String>::new(), "{scale:e}: {v}");
        }
        for k in ["cdt", "disk", "weight", "sampled"] {
            assert!(
                close(&ladder["lambda_min"][k], &reference["lambda_min"][k]),
                "{scale:e} {k}: {} against Table 2's {}",
                ladder["lambda_min"][k],
                reference["lambda_min"][k]
            );
        }
        for k in ["disk", "cdt"] {
            assert!(
                close(&analyze["lambda_min"][k], &reference["lambda_min"][k]),
                "{scale:e} {k}"
            );
            assert!(
                close(&servo["lambda_min_s"][k], &reference["lambda_min"][k]),
                "{scale:e} {k}"
            );
        }
        // The servo's small-signal plant under a controller designed for gains 1e100 off: its
        // limit is K_servo/K0 times Table 2's shape, a finite number, never 0 or inf.
        let limit = servo["small_signal_limit_s"].as_f64().unwrap();
        assert!(limit > 0.0 && limit.is_finite(), "{limit}");
    }
}
