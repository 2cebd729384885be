//! The app's frame while lambda is dragged (and while the design point is dragged in the
//! controller plane, and while a lesson is stepped through), measured
//! headless: the same loop for the native
//! benchmark (`cargo bench --bench app`) and for the browser's test page
//! (`window.__robustServoBench`, crates/app/src/web/telemetry.rs; `scripts/bench-web.sh`), so that both
//! report the same thing. A measuring harness beside the app, which never calls it.
//!
//! Each frame: the recompute a new lambda invalidates ([`RobustServoApp::apply`]), the whole
//! app's UI in an `egui::Context` of 1280 x 800 points, and egui's tessellation. The fill's GPU
//! work is not in it (the paint callback is only recorded), nor the browser's painting.

use crate::RobustServoApp;
use crate::panels::Edit;
use eframe::egui;
use web_time::Instant;

/// Milliseconds per frame for each part, one entry per frame.
#[derive(Debug, Clone, Default)]
pub struct DragTimings {
    pub recompute_ms: Vec<f64>,
    pub ui_ms: Vec<f64>,
    pub tessellation_ms: Vec<f64>,
    pub frame_ms: Vec<f64>,
}

/// Mean, median and worst of a series, ms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Summary {
    pub mean: f64,
    pub median: f64,
    pub worst: f64,
}

impl Summary {
    pub fn of(values: &[f64]) -> Self {
        if values.is_empty() {
            return Self {
                mean: f64::NAN,
                median: f64::NAN,
                worst: f64::NAN,
            };
        }
        let mut sorted = values.to_vec();
        sorted.sort_by(f64::total_cmp);
        Self {
            mean: values.iter().sum::<f64>() / values.len() as f64,
            median: sorted[sorted.len() / 2],
            worst: sorted[sorted.len() - 1],
        }
    }
}

/// lambda of frame `i` of `frames`: from 0.15 s to 0.6 s and back, log-spaced (each value new).
pub fn drag_lambda_s(i: usize, frames: usize) -> f64 {
    let f = i as f64 / (frames.max(2) - 1) as f64;
    let f = if f < 0.5 { 2.0 * f } else { 2.0 - 2.0 * f };
    0.15 * (0.6f64 / 0.15).powf(f) * (1.0 + 1e-6 * i as f64)
}

/// Runs `frames` frames of a lambda drag on `app` (after 5 warm-up frames: fonts, layout
/// caches) and returns their timings.
pub fn drag_frames(app: &mut RobustServoApp, frames: usize) -> DragTimings {
    timed_frames(app, frames, |i| Edit::SetLambda(drag_lambda_s(i, frames)))
}

/// The design point of frame `i` of `frames` of a drag in the PD plane: Kp = 1/(lambda K0)
/// with lambda as in [`drag_lambda_s`] (0.15 .. 0.6 .. 0.15 s, across lambda_min), Kd = Td Kp
/// with Td swinging from 0.7 tau0 to 1.3 tau0 and back along the way (off the IMC line).
pub fn drag_plane_point(
    plant: &robust_servo_core::model::UncertainPlant,
    i: usize,
    frames: usize,
) -> crate::session::FreeController {
    let n = &plant.nominal();
    let kp = 1.0 / (drag_lambda_s(i, frames) * n.k());
    let f = i as f64 / (frames.max(2) - 1) as f64;
    let td_s = n.tau() * (1.0 + 0.3 * (std::f64::consts::TAU * f).sin());
    crate::session::FreeController::new(
        robust_servo_core::model::ControllerKind::Pd,
        kp,
        0.0,
        td_s * kp,
        0.0,
    )
    .expect("a PD with Kp > 0")
}

/// Runs `frames` frames of a drag of the design point in the controller plane (the plane view
/// shown; each frame one [`drag_plane_point`]: the controller analysis, curves, worst member
/// and margins recomputed, the plane drawn) after 5 warm-up frames. The drag starts once the
/// plane's region is there, as a user's does: the region is a job of its own, once per family
/// and plane (its worker would share the cores with the frames it is not part of).
pub fn plane_drag_frames(app: &mut RobustServoApp, frames: usize) -> DragTimings {
    app.apply(Edit::SetView(robust_servo_core::lesson::View::Plane));
    wait_for_region(app);
    let plant = app.session.family.uncertain_plant();
    timed_frames(app, frames, |i| {
        Edit::SetDesign(crate::session::Design::Free(drag_plane_point(
            &plant, i, frames,
        )))
    })
}

/// Frames of the current view until its region job (the plane view's) has ended, at most
/// 60 s: a drag timed after it times the drag alone.
pub fn wait_for_region(app: &mut RobustServoApp) {
    let ctx = egui::Context::default();
    let start = Instant::now();
    loop {
        let mut out = ctx.run_ui(Default::default(), |ui| app.show(ui));
        out.textures_delta.clear();
        if (app.derived.current_region().is_some() && !app.region_jobs.busy())
            || start.elapsed().as_secs() >= 60
        {
            break;
        }
        // Natively the job's worker thread runs it; in the browser each frame runs a slice.
        #[cfg(not(target_arch = "wasm32"))]
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
}

/// Runs `frames` frames that each go to the next step of the built-in lesson (cycling), as a
/// class does with Next: the step's state (its lambda, w, view, layers) recomputed and drawn
/// with the lesson panel.
pub fn lesson_step_frames(app: &mut RobustServoApp, frames: usize) -> DragTimings {
    let steps = robust_servo_core::lesson::builtin(robust_servo_core::lesson::PAPER_LESSON_ID)
        .map_or(1, |l| l.steps.len());
    timed_frames(app, frames, |i| Edit::GoToLessonStep {
        lesson_id: robust_servo_core::lesson::LessonId::paper(),
        step: i % steps,
    })
}

/// `frames` frames, each applying `edit_of(i)` first.
fn timed_frames(
    app: &mut RobustServoApp,
    frames: usize,
    edit_of: impl Fn(usize) -> Edit,
) -> DragTimings {
    let ctx = egui::Context::default();
    let input = || egui::RawInput {
        screen_rect: Some(egui::Rect::from_min_size(
            egui::Pos2::ZERO,
            egui::vec2(1280.0, 800.0),
        )),
        ..Default::default()
    };
    for _ in 0..5 {
        let mut out = ctx.run_ui(input(), |ui| app.show(ui));
        out.textures_delta.clear();
        let _ = ctx.tessellate(out.shapes, out.pixels_per_point);
    }
    let ms = |a: Instant, b: Instant| (b - a).as_secs_f64() * 1e3;
    let mut t = DragTimings::default();
    for i in 0..frames {
        let t0 = Instant::now();
        app.apply(edit_of(i));
        let t1 = Instant::now();
        let mut out = ctx.run_ui(input(), |ui| app.show(ui));
        out.textures_delta.clear();
        let t2 = Instant::now();
        let prims = ctx.tessellate(out.shapes, out.pixels_per_point);
        let t3 = Instant::now();
        std::hint::black_box(prims);
        t.recompute_ms.push(ms(t0, t1));
        t.ui_ms.push(ms(t1, t2));
        t.tessellation_ms.push(ms(t2, t3));
        t.frame_ms.push(ms(t0, t3));
    }
    t
}

/// What a family change costs (ms), in its parts: the lambda-free value-set cache and
/// grid of the design search, each lambda_min search, and the whole recompute of the results.
#[derive(Debug, Clone, Copy)]
pub struct FamilyTimings {
    pub search_build_ms: f64,
    pub lambda_min_disk_ms: f64,
    pub lambda_min_cdt_ms: f64,
    pub derived_ms: f64,
}

/// Times a family change of the default session (Table 2), `repeats` times; the fastest of each.
pub fn family_change(repeats: usize) -> FamilyTimings {
    use robust_servo_core::analysis::DesignSearch;
    use robust_servo_core::analysis::design::RobustnessTest;
    let session = crate::session::Session::default();
    let plant = session.family.uncertain_plant();
    let ms = |t: Instant| t.elapsed().as_secs_f64() * 1e3;
    let mut best = FamilyTimings {
        search_build_ms: f64::INFINITY,
        lambda_min_disk_ms: f64::INFINITY,
        lambda_min_cdt_ms: f64::INFINITY,
        derived_ms: f64::INFINITY,
    };
    for _ in 0..repeats.max(1) {
        let t = Instant::now();
        let Ok(search) = DesignSearch::new(&plant) else {
            break;
        };
        best.search_build_ms = best.search_build_ms.min(ms(t));
        let t = Instant::now();
        std::hint::black_box(search.lambda_min(RobustnessTest::Disk));
        best.lambda_min_disk_ms = best.lambda_min_disk_ms.min(ms(t));
        let t = Instant::now();
        std::hint::black_box(search.lambda_min(RobustnessTest::Cdt));
        best.lambda_min_cdt_ms = best.lambda_min_cdt_ms.min(ms(t));
        let t = Instant::now();
        let derived = crate::derived::Derived::new(&session);
        best.derived_ms = best.derived_ms.min(ms(t));
        drop(std::hint::black_box(derived));
    }
    best
}
