//! `robust-servo --session S.json --family F.csv --lessons L.json` (crates/app/src/launch.rs): the
//! files checked before the window opens, and the app's first state built from them as the
//! window builds it (the binary's refusals: tests/cli/cli_app.rs).

use eframe::egui;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use robust_servo_app::RobustServoApp;
use robust_servo_app::launch::StartFiles;
use robust_servo_app::session::{Session, View};

fn temp(name: &str, text: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("robust-servo-launch-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// The window's app for `files` (the stored session `stored`), one frame run.
fn opened(files: StartFiles, stored: Option<Session>) -> Harness<'static, RobustServoApp> {
    let mut h = Harness::builder()
        .with_size(egui::vec2(1280.0, 800.0))
        .build_eframe(move |cc| files.app(cc, stored));
    h.run();
    h
}

const FAMILY: &str = "label,K,tau,theta\na,2.3,0.1,0.14\nb,2.9,0.36,0.07\nc,2.6,0.2,0.1\n";

const LESSON: &str = r#"{ "id": "mine", "title": "My lesson", "steps": [
  { "id": "a", "title": "First of mine", "section": "1", "text": "x",
    "state": { "lambda_s": 0.3, "omega_rad_s": 2, "view": "steps" } } ] }"#;

#[test]
fn a_family_file_opens_on_the_stored_session() {
    let family = temp("f.csv", FAMILY);
    let files = StartFiles::read(None, Some(&family), None).unwrap();
    let stored = Session {
        lambda_s: 0.4,
        view: View::Curves,
        ..Session::default()
    };
    let h = opened(files, Some(stored));
    let app = h.state();
    assert!(app.error.is_none(), "{:?}", app.error);
    let labels: Vec<&str> = app
        .session()
        .family
        .members()
        .iter()
        .map(|m| m.label.as_str())
        .collect();
    assert_eq!(labels, ["a", "b", "c"]);
    assert_eq!(app.derived().plant.param_box().k().hi(), 2.9);
    // The stored session's other choices stay.
    assert_eq!(
        (app.session().lambda_s, app.session().view),
        (0.4, View::Curves)
    );
    assert_eq!(
        app.status.as_deref(),
        Some(format!("Opened {}", family.display()).as_str())
    );
}

#[test]
fn a_session_file_replaces_the_stored_one_and_a_lesson_opens_on_it() {
    let saved = Session {
        lambda_s: 0.5,
        omega_rad_s: 7.0,
        ..Session::default()
    };
    let session = temp("s.json", &saved.to_json());
    // Session alone: it, not the stored one.
    let files = StartFiles::read(Some(&session), None, None).unwrap();
    let stored = Session {
        lambda_s: 0.4,
        ..Session::default()
    };
    let h = opened(files, Some(stored.clone()));
    assert_eq!(*h.state().session(), saved);
    // Session, then the lesson at its first step (its state set).
    let lesson = temp("l.json", LESSON);
    let files = StartFiles::read(Some(&session), None, Some(&lesson)).unwrap();
    let h = opened(files, Some(stored));
    let s = &h.state().session();
    assert!(h.state().error.is_none(), "{:?}", h.state().error);
    assert_eq!(s.lesson.active.as_ref().unwrap().lesson_id, "mine");
    assert_eq!((s.lambda_s, s.omega_rad_s, s.view), (0.3, 2.0, View::Steps));
    assert!(h.query_by_label("First of mine").is_some());
    // Session and family: the family replaces the session's, lambda and w are the file's.
    let family = temp("f2.csv", FAMILY);
    let files = StartFiles::read(Some(&session), Some(&family), None).unwrap();
    let h = opened(files, None);
    let s = &h.state().session();
    assert_eq!(s.family.members().len(), 3);
    assert_eq!((s.lambda_s, s.omega_rad_s), (0.5, 7.0));
}

#[test]
fn bad_files_are_refused_with_file_line_and_field() {
    let err =
        |s: Option<&std::path::Path>, f: Option<&std::path::Path>, l: Option<&std::path::Path>| {
            StartFiles::read(s, f, l).unwrap_err().to_string()
        };
    let bad_family = temp(
        "bad.csv",
        "label,K,tau,theta\na,2.5,0.2,0.1\nb,abc,0.2,0.1\n",
    );
    let e = err(None, Some(&bad_family), None);
    assert!(
        e.contains(&format!("{}: line 3: field `K`", bad_family.display())),
        "{e}"
    );
    let syntax = temp(
        "syntax.json",
        "{\n  \"lambda_s\": 0.3,\n  \"omega_rad_s\": \"fast\"\n}\n",
    );
    let e = err(Some(&syntax), None, None);
    assert!(
        e.contains(&syntax.display().to_string()) && e.contains("line 3"),
        "{e}"
    );
    let range = temp(
        "range.json",
        "{\n  \"view\": \"Curves\",\n  \"lambda_s\": -0.2\n}\n",
    );
    let e = err(Some(&range), None, None);
    assert!(
        e.contains(&format!("{}: line 3: field `lambda_s`", range.display())),
        "{e}"
    );
    // A key the session does not have is refused as the lessons' are, with its line.
    let unknown = temp(
        "unknown.json",
        "{\n  \"view\": \"Curves\",\n  \"lambda\": -5\n}\n",
    );
    let e = err(Some(&unknown), None, None);
    assert!(
        e.contains(&unknown.display().to_string())
            && e.contains("unknown field `lambda`")
            && e.contains("line 3"),
        "{e}"
    );
    let lesson = temp("bad-lesson.json", &LESSON.replace("\"view\"", "\"veiw\""));
    let e = err(None, None, Some(&lesson));
    assert!(
        e.contains(&format!("{}: line 3", lesson.display())) && e.contains("veiw"),
        "{e}"
    );
    let e = err(None, Some(std::path::Path::new("/nonexistent/f.csv")), None);
    assert!(e.contains("/nonexistent/f.csv: cannot read"), "{e}");
}
