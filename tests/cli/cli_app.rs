//! `robust-servo --session S.json --family F.csv --lessons L.json`: the app's files, refused
//! by the binary before any window opens (exit code 2, the file, line and field on stderr).
//! Good files open the window, so they are tested through the function that builds the
//! app's first state (tests/app/launch.rs); here every run has a bad file or flag and must
//! stop before the window.

use crate::cli_support::{run_cli, temp_file};

fn refused(args: &[&str], needles: &[&str]) {
    let (code, out, err) = run_cli(args);
    assert_eq!(code, 2, "{args:?}: {err}");
    assert!(out.is_empty(), "{out}");
    for needle in needles {
        assert!(err.contains(needle), "{args:?}: `{err}` lacks `{needle}`");
    }
    assert!(
        !err.contains("panicked") && !err.contains("cannot open the app window"),
        "{args:?}: {err}"
    );
}

#[test]
fn bad_app_files_stop_before_the_window() {
    let family = temp_file(
        "cli-app",
        "bad.csv",
        "label,K,tau,theta\na,2.5,0.2,0.1\nb,abc,0.2,0.1\n",
    );
    let f = family.to_str().unwrap();
    refused(
        &["--family", f],
        &[&format!("error: {f}: line 3: field `K`")],
    );

    let session = temp_file(
        "cli-app",
        "bad.json",
        "{\n  \"theme\": \"Dark\",\n  \"omega_rad_s\": -4\n}\n",
    );
    let s = session.to_str().unwrap();
    refused(
        &["--session", s],
        &[&format!("error: {s}: line 3: field `omega_rad_s`")],
    );

    let lesson = temp_file(
        "cli-app",
        "bad-lesson.json",
        "{ \"id\": \"mine\", \"title\": \"Mine\", \"steps\": [\n  { \"id\": \"a\", \"title\": \"A\", \
         \"section\": \"1\", \"text\": \"x\",\n    \"state\": { \"lambda_s\": 0.3, \"omega_rad_s\": \
         2, \"veiw\": \"steps\" } } ] }\n",
    );
    let l = lesson.to_str().unwrap();
    refused(&["--lessons", l], &[&format!("error: {l}: line 3"), "veiw"]);
    // A good session with a bad lesson: the bad one is named.
    let good = temp_file("cli-app", "good.json", "{ \"lambda_s\": 0.3 }\n");
    refused(
        &["--session", good.to_str().unwrap(), "--lessons", l],
        &[l, "veiw"],
    );
    refused(
        &["--family", "/nonexistent/f.csv"],
        &["/nonexistent/f.csv: cannot read"],
    );
}

#[test]
fn app_flags_that_do_not_combine_are_usage_errors() {
    let family = temp_file("cli-app", "f.csv", "label,K,tau,theta\na,2.3,0.1,0.14\n");
    let f = family.to_str().unwrap();
    // Every lesson step sets its own family.
    refused(
        &["--family", f, "--lessons", "l.json"],
        &["--family", "cannot be used with", "--lessons"],
    );
    // The app's flags are not a subcommand's: `--family` before `analyze` is refused rather
    // than ignored.
    refused(&["--family", f, "analyze"], &["analyze"]);
}
