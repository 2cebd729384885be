//! Snapshot tests of the whole app and of each view at fixed states, rendered by egui_kittest's
//! wgpu renderer (lavapipe on a machine without a GPU). The PNGs live in tests/snapshots/;
//! `UPDATE_SNAPSHOTS=1` rewrites them (review every one by eye before committing).

use eframe::egui;
use egui_kittest::Harness;
use robust_servo::app::RobustServoApp;
use robust_servo::app::state::{Session, ThemeChoice, View};

fn harness(session: Session) -> Harness<'static, RobustServoApp> {
    let mut h = Harness::builder()
        .with_size(egui::vec2(1280.0, 800.0))
        .wgpu()
        .build_eframe(move |cc| RobustServoApp::with_creation_context(cc, session));
    h.run();
    mask_timing(&mut h);
    h
}

/// The recompute time is wall-clock time: masked out of every snapshot. The mask has a fixed
/// width, wider than any "Last recompute: ... ms" label, so that its own size does not
/// depend on how long the text happens to be.
fn mask_timing(h: &mut Harness<'static, RobustServoApp>) {
    use egui_kittest::kittest::Queryable as _;
    let rect = h.get_by_label_contains("Last recompute").rect();
    let fixed = egui::Rect::from_min_size(rect.min, egui::vec2(240.0, rect.height()));
    h.mask(fixed.expand(2.0));
}

fn session(lambda_s: f64, omega_rad_s: f64, view: View) -> Session {
    Session {
        lambda_s,
        omega_rad_s,
        view,
        ..Session::default()
    }
}

#[test]
fn app_paper_defaults() {
    let mut h = harness(session(0.265, 5.0, View::Overview));
    assert!(h.state().error.is_none());
    h.snapshot("app_paper_defaults");
}

#[test]
fn app_below_lambda_min_cdt() {
    let mut h = harness(session(0.18, 13.0, View::Overview));
    let d = &h.state().derived;
    assert!(
        d.peaks.cdt.value > 1.0,
        "lambda 0.18 is below lambda_min (CDT)"
    );
    h.snapshot("app_below_lambda_min_cdt");
}

#[test]
fn app_dark_theme() {
    let mut s = session(0.265, 5.0, View::Overview);
    s.theme = ThemeChoice::Dark;
    let mut h = harness(s);
    h.snapshot("app_dark_theme");
}

#[test]
fn nyquist_paper_defaults() {
    let mut h = harness(session(0.265, 5.0, View::Nyquist));
    h.snapshot("nyquist_paper_defaults");
}

#[test]
fn nyquist_wrapped_value_set() {
    let mut h = harness(session(0.265, 120.0, View::Nyquist));
    h.snapshot("nyquist_wrapped_w120");
}

#[test]
fn nyquist_wrapped_value_set_zoomed() {
    // Zoomed on the origin: the set wraps around it, leaving a hole.
    let mut s = session(0.265, 120.0, View::Nyquist);
    s.nyquist_box = Some(robust_servo::app::state::NyquistBox {
        center_re: 0.0,
        center_im: 0.0,
        units_per_point: 0.13 / 360.0,
    });
    let mut h = harness(s);
    h.snapshot("nyquist_wrapped_w120_zoomed");
}

#[test]
fn nyquist_ribbon() {
    let mut s = session(0.265, 5.0, View::Nyquist);
    s.options.show_ribbon = true;
    let mut h = harness(s);
    h.snapshot("nyquist_ribbon");
}

#[test]
fn curves_paper_defaults() {
    let mut h = harness(session(0.265, 5.0, View::Curves));
    h.snapshot("curves_paper_defaults");
}

#[test]
fn steps_paper_defaults() {
    let mut h = harness(session(0.265, 5.0, View::Steps));
    h.snapshot("steps_paper_defaults");
}

#[test]
fn family_table() {
    let mut h = harness(session(0.265, 5.0, View::Family));
    h.snapshot("family_table");
}

#[test]
fn family_after_campaign() {
    // The simulated campaign (worker thread) to its end, then the fit against the record.
    let mut h = harness(session(0.265, 5.0, View::Family));
    h.state_mut()
        .apply(robust_servo::app::panels::Action::RunCampaign);
    let start = std::time::Instant::now();
    while h.state().ident.busy() {
        assert!(
            start.elapsed().as_secs() < 300,
            "the campaign should end within 5 minutes"
        );
        std::thread::sleep(std::time::Duration::from_millis(50));
        h.step();
    }
    h.run();
    mask_timing(&mut h);
    let app = h.state();
    assert!(app.ident.error.is_none(), "{:?}", app.ident.error);
    let c = app.ident.campaign.as_ref().expect("a campaign result");
    assert_eq!(c.members.len(), 8);
    eprintln!("campaign took {:.1} s", start.elapsed().as_secs_f64());
    h.snapshot("family_after_campaign");
}
