//! The app's integration tests (feature `gui`), one binary: eframe, wgpu and egui_kittest are
//! linked once for all of them (tests/core/ holds the core crate's, tests/cli/ the CLI's).
//!
//! * [`interaction`]: the app driven through egui_kittest (sliders, menus, files, jobs, links);
//! * [`snapshots`]: whole frames rendered by wgpu (lavapipe), compared with tests/snapshots/;
//! * [`fill_coverage`]: the value-set shader's pixels against an exact membership oracle;
//! * [`layout`]: presentation mode on 1280 x 800 and 1024 x 768 projectors, every lesson step;
//! * [`lessons`]: lesson mode (steps, tasks, links, keys) and a snapshot per built-in step;
//! * [`sliders`]: the lambda and w controls under pointer and key events;
//! * [`plane`]: the controller plane's design point dragged, the lambda slider, hover readouts;
//! * [`steps`]: the step view (the worst member's step, the band, metrics against the set
//!   point, keys off the curves) and the margins' colour key;
//! * [`io`]: the code behind the dialogs, and the path window where none opens;
//!   [`launch`]: the files of `--session`, `--family`, `--lessons`; [`render_cmd`]:
//!   `robust-servo render`.

#[path = "../common/cli.rs"]
mod cli_support;
#[path = "../common/mod.rs"]
mod common;
#[path = "../common/cpu_time.rs"]
mod cpu_time;

mod fill_coverage;
mod interaction;
mod io;
mod launch;
mod layout;
mod lessons;
mod plane;
mod render_cmd;
mod sliders;
mod snapshots;
mod steps;

/// egui_kittest harnesses of the whole app at 1280 x 800 points (the native window's size).
mod harness {
    use eframe::egui;
    use egui_kittest::Harness;
    use robust_servo_app::RobustServoApp;
    use robust_servo_app::session::Session;

    /// The app for `session`, one frame run; no GPU (the fill's paint callback is recorded).
    pub fn app(session: Session) -> Harness<'static, RobustServoApp> {
        let mut h = Harness::builder()
            .with_size(egui::vec2(1280.0, 800.0))
            .build_eframe(move |cc| RobustServoApp::with_creation_context(cc, session));
        h.run();
        h
    }

    /// The same rendered by wgpu (the value-set fill included), for snapshots.
    pub fn app_wgpu(session: Session) -> Harness<'static, RobustServoApp> {
        let mut h = Harness::builder()
            .with_size(egui::vec2(1280.0, 800.0))
            .wgpu()
            .build_eframe(move |cc| RobustServoApp::with_creation_context(cc, session));
        h.run();
        h
    }
}
