//! The code behind the file dialogs of both builds (crates/app/src/io.rs), without the dialogs: what
//! a picked file's bytes become, how a screenshot is cropped and encoded for PNG export, and
//! how the app applies what an asynchronous dialog (the browser's picker) or export reports
//! on a later frame. The browser's picker and downloads themselves are driven in headless
//! chromium by tests/web/browser.test.mjs.

use eframe::egui;
use robust_servo_app::io::{self, Arrival, FileKind};
use robust_servo_app::session::Session;
use robust_servo_app::{AppError, RobustServoApp};

#[test]
fn text_from_bytes_drops_a_bom_and_names_the_bad_byte() {
    assert_eq!(
        io::text_from_bytes(b"label,K\n".to_vec(), "a.csv").unwrap(),
        "label,K\n"
    );
    // A spreadsheet's UTF-8 byte-order mark.
    let mut bom = vec![0xEF, 0xBB, 0xBF];
    bom.extend_from_slice(b"label,K\n");
    assert_eq!(io::text_from_bytes(bom, "a.csv").unwrap(), "label,K\n");
    // A Latin-1 'e acute' at offset 7 of "label,K\xe9".
    let err = io::text_from_bytes(b"label,K\xe9\n".to_vec(), "latin1.csv")
        .unwrap_err()
        .to_string();
    assert!(err.contains("latin1.csv"), "{err}");
    assert!(err.contains("offset 7"), "{err}");
}

#[test]
fn a_family_csv_saved_with_a_bom_opens() {
    let mut bytes = vec![0xEF, 0xBB, 0xBF];
    bytes.extend_from_slice(b"label,K,tau,theta\na,2.3,0.1,0.14\nb,2.9,0.36,0.07\n");
    let text = io::text_from_bytes(bytes, "bom.csv").unwrap();
    let family = io::parse_family_csv(&text, "bom.csv").unwrap();
    assert_eq!(family.members().len(), 2);
    assert_eq!(family.members()[0].label, "a");
}

/// A 10 x 6 image whose pixel (x, y) is (10 x, 20 y, 7, 255).
fn pattern() -> egui::ColorImage {
    let (w, h) = (10usize, 6usize);
    let pixels = (0..h)
        .flat_map(|y| {
            (0..w).map(move |x| {
                egui::Color32::from_rgba_unmultiplied(10 * x as u8, 20 * y as u8, 7, 255)
            })
        })
        .collect();
    egui::ColorImage::new([w, h], pixels)
}

fn decode(png: &[u8]) -> image::RgbaImage {
    image::load_from_memory_with_format(png, image::ImageFormat::Png)
        .expect("a valid PNG")
        .to_rgba8()
}

#[test]
fn png_export_crops_to_the_view_and_keeps_the_pixels() {
    let img = pattern();
    let crop = egui::Rect::from_min_max(egui::pos2(2.0, 1.0), egui::pos2(7.0, 5.0));
    let out = decode(&io::color_image_png(&img, Some(crop)).unwrap());
    assert_eq!(out.dimensions(), (5, 4));
    for (x, y, p) in out.enumerate_pixels() {
        let (sx, sy) = (x + 2, y + 1);
        assert_eq!(
            p.0,
            [10 * sx as u8, 20 * sy as u8, 7, 255],
            "pixel ({x}, {y})"
        );
    }
    // No crop: the whole image; a crop past the edges is clipped to the image.
    assert_eq!(
        decode(&io::color_image_png(&img, None).unwrap()).dimensions(),
        (10, 6)
    );
    let past = egui::Rect::from_min_max(egui::pos2(-5.0, 3.0), egui::pos2(50.0, 50.0));
    assert_eq!(
        decode(&io::color_image_png(&img, Some(past)).unwrap()).dimensions(),
        (10, 3)
    );
    // Nothing left to export.
    let outside = egui::Rect::from_min_max(egui::pos2(20.0, 20.0), egui::pos2(30.0, 30.0));
    assert_eq!(
        io::color_image_png(&img, Some(outside)),
        Err(io::PngError::NothingToExport)
    );
}

#[test]
fn arrivals_are_applied_like_the_native_dialogs() {
    let mut app = RobustServoApp::with_session(Session::default(), false);
    let before = app.session().clone();

    // A file the picker could not read as text: an error naming it, the state kept.
    app.receive(Arrival::Opened {
        kind: FileKind::FamilyCsv,
        source: "latin1.csv".into(),
        text: io::text_from_bytes(b"label,K\xe9\n".to_vec(), "latin1.csv"),
    });
    let err = app.error.take().expect("an error is shown").to_string();
    assert!(err.contains("latin1.csv"), "{err}");
    assert_eq!(*app.session(), before);

    // A malformed family: the parser's error with file and line, the state kept.
    app.receive(Arrival::Opened {
        kind: FileKind::FamilyCsv,
        source: "bad.csv".into(),
        text: Ok("label,K,tau,theta\na,2.5,0.2,0.1\nb,abc,0.2,0.1\n".into()),
    });
    let err = app.error.take().expect("an error is shown").to_string();
    assert!(err.contains("bad.csv") && err.contains("line 3"), "{err}");
    assert_eq!(*app.session(), before);

    // A good family and a good session are applied.
    app.receive(Arrival::Opened {
        kind: FileKind::FamilyCsv,
        source: "good.csv".into(),
        text: Ok("label,K,tau,theta\na,2.3,0.1,0.14\nb,2.9,0.36,0.07\n".into()),
    });
    assert!(app.error.is_none(), "{:?}", app.error);
    assert_eq!(app.session().family.members().len(), 2);
    assert_eq!(app.derived().plant.param_box().k().hi(), 2.9);
    assert_eq!(app.status.as_deref(), Some("Opened good.csv"));

    let saved = Session {
        lambda_s: 0.4,
        ..Session::default()
    };
    app.receive(Arrival::Opened {
        kind: FileKind::SessionJson,
        source: "session.json".into(),
        text: Ok(saved.to_json()),
    });
    assert!(app.error.is_none(), "{:?}", app.error);
    assert_eq!(*app.session(), saved);
    assert_eq!(app.derived().controller.lambda_s(), 0.4);

    // A record for the identification (12 samples of a step).
    let mut record = String::from("t,r,u,y\n");
    for k in 0..12 {
        let t = k as f64 * 0.0084;
        record.push_str(&format!(
            "{t},1,{},{}\n",
            1.0 - 0.05 * k as f64,
            0.05 * k as f64
        ));
    }
    app.receive(Arrival::Opened {
        kind: FileKind::RecordCsv,
        source: "rec.csv".into(),
        text: Ok(record),
    });
    assert!(app.error.is_none(), "{:?}", app.error);
    assert!(app.ident.record.is_some());

    // Exports report their outcome.
    app.receive(Arrival::Exported(Ok("Downloaded view.png".into())));
    assert_eq!(app.status.as_deref(), Some("Downloaded view.png"));
    app.receive(Arrival::Exported(Err(AppError::Png(
        io::PngError::NothingToExport,
    ))));
    assert_eq!(
        app.error.as_ref().map(ToString::to_string).as_deref(),
        Some("PNG export: nothing to export")
    );
    assert_eq!(*app.session(), saved, "an export changes nothing");
}

/// A session file whose free design's controller the core refuses (read through its checking
/// constructor) is refused whole, the error naming the file, the line and the field, and
/// the state kept; the same file with a good controller opens as that controller.
#[test]
fn a_session_with_a_refused_controller_is_refused_at_its_field() {
    use robust_servo_app::session::{Design, FreeController};
    use robust_servo_core::model::ControllerKind;
    let mut app = RobustServoApp::with_session(Session::default(), false);
    let before = app.session().clone();
    let good = Session {
        design: Design::Free(FreeController::new(ControllerKind::Pd, 1.2, 0.0, 0.3, 0.0).unwrap()),
        ..Session::default()
    }
    .to_json();
    let line = good.lines().position(|l| l.contains("\"design\"")).unwrap() + 1;
    for (from, to, why) in [
        ("\"kp\": 1.2", "\"kp\": 0.0", "Kp and Ki are both 0"),
        (
            "\"ki_per_s\": 0.0",
            "\"ki_per_s\": 0.5",
            "a pd controller has no integral term",
        ),
        ("\"tf_s\": 0.0", "\"tf_s\": -0.1", "Tf = -0.1 s must be"),
    ] {
        assert!(good.contains(from), "{from} in {good}");
        app.receive(Arrival::Opened {
            kind: FileKind::SessionJson,
            source: "bad.json".into(),
            text: Ok(good.replace(from, to)),
        });
        let err = app.error.take().expect("an error is shown").to_string();
        assert!(
            err.starts_with(&format!("bad.json: line {line}: field `design`: "))
                && err.contains(why)
                && !err.contains("--"),
            "{to}: {err}"
        );
        assert_eq!(*app.session(), before);
    }
    app.receive(Arrival::Opened {
        kind: FileKind::SessionJson,
        source: "good.json".into(),
        text: Ok(good),
    });
    assert!(app.error.is_none(), "{:?}", app.error);
    let Design::Free(free) = app.session().design else {
        panic!("{:?}", app.session().design);
    };
    assert_eq!(free.controller().kp(), 1.2);
    assert_eq!(app.derived().design_controller(), free.controller());
}

// File actions where no dialog can open: the reason on the message line, the path window,
// and the same action completed with a typed path.

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use robust_servo_app::io::{FileDialogs, SystemDialogEnv};

/// A directory of this test process's own, emptied.
fn temp_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("robust-servo-io-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn no_dialog_is_found_without_a_session_bus_and_without_zenity() {
    if !cfg!(target_os = "linux") {
        return;
    }
    let dir = temp_dir("env");
    let bin = dir.join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    let runtime = dir.join("run");
    std::fs::create_dir_all(&runtime).unwrap();
    let os = |p: &std::path::Path| Some(p.as_os_str().to_owned());
    // Neither: no address, no bus socket in the runtime dir, no zenity on the PATH.
    let none = SystemDialogEnv {
        path: os(&bin),
        bus_address: None,
        runtime_dir: os(&runtime),
    };
    let reason = io::missing_dialog(&none).expect("no dialog");
    assert!(
        reason.contains("D-Bus") && reason.contains("zenity"),
        "{reason}"
    );
    // An empty address counts as none.
    let empty = SystemDialogEnv {
        bus_address: Some("".into()),
        ..none.clone()
    };
    assert!(io::missing_dialog(&empty).is_some());
    // A session bus by its address, or its socket in the runtime dir: the portal may answer.
    let address = SystemDialogEnv {
        bus_address: Some("unix:path=/run/user/1000/bus".into()),
        ..none.clone()
    };
    assert_eq!(io::missing_dialog(&address), None);
    std::fs::write(runtime.join("bus"), b"").unwrap();
    assert_eq!(io::missing_dialog(&none), None);
    std::fs::remove_file(runtime.join("bus")).unwrap();
    // zenity on the PATH (second entry): rfd's fallback.
    std::fs::write(bin.join("zenity"), b"#!/bin/sh\n").unwrap();
    let path = std::env::join_paths([dir.join("empty"), bin.clone()]).unwrap();
    let zenity = SystemDialogEnv {
        path: Some(path),
        ..none.clone()
    };
    assert_eq!(io::missing_dialog(&zenity), None);
}

#[test]
fn rfds_records_tell_a_dialog_that_never_opened_from_a_cancel() {
    use log::Level::{Error, Warn};
    // rfd 0.18's records (src/backend/xdg_desktop_portal.rs, portal/libdbus.rs) when the
    // portal is not reachable and zenity is not installed.
    let failed = [
        (
            Error,
            "Failed to connect to session bus: Failed to connect to socket /x/bus".to_string(),
        ),
        (Warn, "Using zenity fallback".to_string()),
        (
            Error,
            "Failed to pick file with zenity: No such file or directory (os error 2)".to_string(),
        ),
    ];
    let reason = io::no_dialog_reason(&failed).expect("no dialog");
    assert!(
        reason.contains("session bus") && reason.contains("No such file or directory"),
        "{reason}"
    );
    // The portal failed but zenity ran (the user cancelled it): a cancel.
    assert_eq!(io::no_dialog_reason(&failed[..2]), None);
    // The portal answered "cancelled": nothing was logged.
    assert_eq!(io::no_dialog_reason(&[]), None);
}

/// The real rfd in a child process whose environment has no session bus and no zenity: the
/// dialog cannot open, and the app's check says so (instead of a silent cancel).
#[test]
fn a_real_rfd_dialog_without_portal_or_zenity_reports_why() {
    if !cfg!(target_os = "linux") {
        return;
    }
    let out = std::process::Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "io::rfd_probe_child",
            "--ignored",
            "--nocapture",
            "--test-threads=1",
        ])
        .env("PATH", "/nonexistent-robust-servo")
        .env(
            "DBUS_SESSION_BUS_ADDRESS",
            "unix:path=/nonexistent-robust-servo/bus",
        )
        .env("ROBUST_SERVO_RFD_PROBE", "1")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let line = stdout
        .lines()
        .find_map(|l| l.find("PROBE ").map(|at| &l[at..]))
        .unwrap_or_else(|| panic!("no probe line in {stdout}"));
    assert!(line.starts_with("PROBE no dialog: "), "{line}");
    assert!(line.contains("zenity"), "{line}");
}

/// Run by [`a_real_rfd_dialog_without_portal_or_zenity_reports_why`] in its child process.
#[test]
#[ignore = "run in a child process by a_real_rfd_dialog_without_portal_or_zenity_reports_why"]
fn rfd_probe_child() {
    assert_eq!(
        std::env::var("ROBUST_SERVO_RFD_PROBE").as_deref(),
        Ok("1"),
        "only for the parent test's environment"
    );
    assert!(
        io::dialog_log::install(),
        "the test process has no other logger"
    );
    match io::pick_open_path(&FileDialogs::Native, FileKind::FamilyCsv) {
        Ok(picked) => println!("PROBE picked or cancelled: {picked:?}"),
        Err(reason) => println!("PROBE no dialog: {reason}"),
    }
}

fn harness_sized(w: f32, h: f32) -> Harness<'static, RobustServoApp> {
    let mut h = Harness::builder()
        .with_size(egui::vec2(w, h))
        .build_eframe(|cc| RobustServoApp::with_creation_context(cc, Session::default()));
    h.state_mut().file_dialogs = FileDialogs::Unavailable("no portal in this test".into());
    h.run();
    h
}

/// Clicks File, then the item.
fn file_menu(h: &mut Harness<'static, RobustServoApp>, item: &str) {
    h.get_by_label("File").click();
    h.run();
    h.get_by_label(item).click();
    h.run();
}

/// The path window's field: the text input that shows the typed path.
fn path_field<'h>(h: &'h Harness<'static, RobustServoApp>) -> Option<egui_kittest::Node<'h>> {
    let text = h.state().path_prompt.as_ref()?.text.clone();
    h.query_all_by_role(egui::accesskit::Role::TextInput)
        .find(|n| n.value().as_deref() == Some(text.as_str()))
}

/// Replaces the path field's text by typing, as a person does: click, select all, type.
fn type_path(h: &mut Harness<'static, RobustServoApp>, path: &str) {
    path_field(h).expect("the path field").click();
    h.run();
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    path_field(h).expect("the path field").type_text(path);
    h.run();
    assert_eq!(
        h.state().path_prompt.as_ref().map(|p| p.text.as_str()),
        Some(path),
        "typed"
    );
}

fn message(app: &RobustServoApp) -> String {
    app.error
        .as_ref()
        .map(ToString::to_string)
        .unwrap_or_default()
}

#[test]
fn open_family_without_a_dialog_asks_for_the_path_and_reports_each_failure() {
    let dir = temp_dir("open");
    for (w, hgt) in [(1280.0, 800.0), (1024.0, 768.0)] {
        let mut h = harness_sized(w, hgt);
        let before = h.state().session().clone();
        file_menu(&mut h, "Open family CSV...");
        let e = message(h.state());
        assert!(
            e.contains("Open family CSV: no file dialog could open (no portal in this test)"),
            "{e}"
        );
        // The message line shows it, and the path window is open, inside the screen.
        assert!(
            h.query_by_label_contains("no file dialog could open")
                .is_some()
        );
        let field = path_field(&h).expect("the path field").rect();
        let screen = egui::Rect::from_min_size(egui::Pos2::ZERO, egui::vec2(w, hgt));
        assert!(screen.contains_rect(field), "{field:?} at {w}x{hgt}");
        assert!(h.query_by_label("Open").is_some());

        // A file that is not there: the path and the system's reason; the window keeps it.
        let missing = dir.join("missing.csv");
        type_path(&mut h, missing.to_str().unwrap());
        h.get_by_label("Open").click();
        h.run();
        let e = message(h.state());
        assert!(
            e.contains(&format!("{}: cannot read", missing.display()))
                && e.contains("No such file"),
            "{e}"
        );
        assert_eq!(
            h.state().path_prompt.as_ref().map(|p| p.text.as_str()),
            Some(missing.to_str().unwrap()),
            "the typed path stays"
        );
        assert_eq!(*h.state().session(), before);

        // A malformed family: file, line and field; the session kept.
        let bad = dir.join("bad.csv");
        std::fs::write(&bad, "label,K,tau,theta\na,2.5,0.2,0.1\nb,abc,0.2,0.1\n").unwrap();
        type_path(&mut h, bad.to_str().unwrap());
        h.key_press(egui::Key::Enter);
        h.run();
        let e = message(h.state());
        assert!(
            e.contains(&format!("{}: line 3", bad.display())) && e.contains('K'),
            "{e}"
        );
        assert_eq!(*h.state().session(), before);
        assert!(h.state().path_prompt.is_some());

        // A good one opens, and the window closes.
        let good = dir.join("good.csv");
        std::fs::write(
            &good,
            "label,K,tau,theta\na,2.3,0.1,0.14\nb,2.9,0.36,0.07\n",
        )
        .unwrap();
        type_path(&mut h, good.to_str().unwrap());
        h.get_by_label("Open").click();
        h.run();
        let app = h.state();
        assert!(app.error.is_none(), "{:?}", app.error);
        assert_eq!(app.session().family.members().len(), 2);
        assert_eq!(app.derived().plant.param_box().k().hi(), 2.9);
        assert_eq!(
            app.status.as_deref(),
            Some(format!("Opened {}", good.display()).as_str())
        );
        assert!(app.path_prompt.is_none());
        assert!(h.query_by_label("Cancel").is_none(), "the window is closed");
    }
}

#[test]
fn save_and_cancel_without_a_dialog() {
    let dir = temp_dir("save");
    let mut h = harness_sized(1280.0, 800.0);
    file_menu(&mut h, "Save session JSON...");
    assert!(message(h.state()).starts_with("Save session JSON: no file dialog could open"));
    // The field starts with the default name.
    assert_eq!(
        h.state().path_prompt.as_ref().map(|p| p.text.as_str()),
        Some("session.json")
    );
    // A folder that does not exist: refused with the path and the reason.
    let nowhere = dir.join("no-such-dir").join("s.json");
    type_path(&mut h, nowhere.to_str().unwrap());
    h.get_by_label("Save").click();
    h.run();
    let e = message(h.state());
    assert!(
        e.contains(&format!("{}: cannot write", nowhere.display())) && e.contains("No such file"),
        "{e}"
    );
    assert!(h.state().path_prompt.is_some());
    // A directory is not a file.
    type_path(&mut h, dir.to_str().unwrap());
    h.get_by_label("Save").click();
    h.run();
    assert!(message(h.state()).contains(&format!("{}: cannot write", dir.display())));
    // An empty path says so.
    type_path(&mut h, "  ");
    h.get_by_label("Save").click();
    h.run();
    assert!(
        message(h.state()).contains("the path is empty"),
        "{}",
        message(h.state())
    );
    // A good path: the session's JSON, which opens back to the same session.
    let good = dir.join("s.json");
    type_path(&mut h, good.to_str().unwrap());
    h.get_by_label("Save").click();
    h.run();
    assert!(h.state().path_prompt.is_none());
    assert_eq!(
        h.state().status.as_deref(),
        Some(format!("Saved {}", good.display()).as_str())
    );
    let text = std::fs::read_to_string(&good).unwrap();
    assert_eq!(
        Session::from_json(&text, "s.json").unwrap(),
        *h.state().session()
    );
    // Export curves: the same window, its own name; Cancel closes it and writes nothing.
    file_menu(&mut h, "Export curves as CSV...");
    assert_eq!(
        h.state().path_prompt.as_ref().map(|p| p.text.as_str()),
        Some("curves.csv")
    );
    h.get_by_label("Cancel").click();
    h.run();
    assert!(h.state().path_prompt.is_none());
    assert!(h.query_by_label("Save").is_none());
}

#[test]
fn export_png_without_a_dialog_writes_the_typed_path() {
    let dir = temp_dir("png");
    let mut h = Harness::builder()
        .with_size(egui::vec2(1280.0, 800.0))
        .wgpu()
        .build_eframe(|cc| RobustServoApp::with_creation_context(cc, Session::default()));
    h.state_mut().file_dialogs = FileDialogs::Unavailable("no portal in this test".into());
    h.run();
    file_menu(&mut h, "Export view as PNG...");
    assert!(message(h.state()).starts_with("Export view as PNG: no file dialog could open"));
    // Refused: a folder that does not exist; the error names the file, the window stays.
    let nowhere = dir.join("no-such-dir").join("view.png");
    type_path(&mut h, nowhere.to_str().unwrap());
    h.get_by_label("Export").click();
    for _ in 0..4 {
        h.step();
    }
    let e = message(h.state());
    assert!(
        e.contains(&format!("{}: cannot write", nowhere.display())),
        "{e}"
    );
    assert!(h.state().path_prompt.is_some());
    // Written: a PNG of the view's size, and the window closes.
    let good = dir.join("view.png");
    type_path(&mut h, good.to_str().unwrap());
    h.get_by_label("Export").click();
    for _ in 0..4 {
        h.step();
    }
    assert!(h.state().error.is_none(), "{}", message(h.state()));
    assert_eq!(
        h.state().status.as_deref(),
        Some(format!("Saved {}", good.display()).as_str())
    );
    assert!(h.state().path_prompt.is_none());
    let png = decode(&std::fs::read(&good).unwrap());
    assert!(
        png.width() > 500 && png.height() > 500,
        "{:?}",
        png.dimensions()
    );
}
