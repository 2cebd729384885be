//! Test telemetry of the page, only when it is opened with `?telemetry` in its query (the
//! browser tests, `scripts/bench-web.sh`); a page opened by a user publishes nothing.
//!
//! After each frame, `window.__robustServo` holds `{ ready, frame, backend, kc, lambda, omega,
//! view, members, lambdaMinDisk, lambdaMinCdt (null where no lambda passes), worst { K, tau,
//! theta, omega, destabilising, poleRe, poleIm }, margins { gm, pmDeg, dmS, ms, mt } (null:
//! infinite), ladder { sampled, cdt, disk, weight } (lambda_min), lesson { id, step (1-based),
//! steps, stepId, title, outcome { solved, feedback } (null: no task), solved (the solved
//! tasks, "lesson/step") } (null: no lesson open), presentation, calibration { rmsK, rmsTau,
//! rmsTheta, lambdaMinDisk, lambdaMinCdt } (the campaign beside Table 2, null before one ran),
//! servoLimit [{ amplitude, lambda }] (null until found), share, notice,
//! error, status, jobProgress, jobError, recordSamples, identified { experiments, K, tau,
//! theta }, campaignMembers, rects, design, region, plane, uiMs, frameMs, recomputeMs }` (the
//! controller plane's: [`Telemetry::publish_plane`]), where `error` and `status`
//! are the app's message line, `rects` the CSS-pixel rectangles (relative to the canvas) of the
//! widgets the app noted ([`crate::platform::note_rect`]: the lambda slider, the File
//! menu and its items, the identification buttons), `uiMs` the CPU time of the app's last `ui`
//! call, `frameMs` eframe's measure of the whole previous frame (logic, tessellation,
//! painting) and `recomputeMs` the last recompute of the results. The same per frame, for the
//! last [`FRAME_LOG_LEN`] frames, as `[frame, frameMs, uiMs, recomputeMs, jobProgress or -1]`,
//! is returned by `window.__robustServoFrameLog()`. `window.__robustServoBench(frames)`
//! measures the app's frame headless in the page, as the native benchmark does
//! ([`crate::frame_bench`]).

use super::link;
use crate::RobustServoApp;
use crate::platform::RectSink;
use crate::session::Session;
use crate::share;
use eframe::egui;
use std::cell::RefCell;
use std::collections::VecDeque;
use std::rc::Rc;
use wasm_bindgen::prelude::*;

/// How many frames `window.__robustServoFrameLog()` keeps.
pub const FRAME_LOG_LEN: usize = 1000;

/// Whether the page's query asks for telemetry (`?telemetry`, alone or among other keys).
pub fn requested(query: &str) -> bool {
    query
        .trim_start_matches('?')
        .split('&')
        .any(|kv| kv == "telemetry" || kv.starts_with("telemetry="))
}

/// CPU times of a frame, ms.
pub struct FrameTimes {
    /// The app's `ui` call this frame.
    pub ui_ms: f64,
    /// eframe's measure of the whole previous frame (logic, tessellation, painting).
    pub previous_frame_ms: Option<f64>,
    /// The recompute of the results this frame, if there was one.
    pub recompute_ms: Option<f64>,
}

/// This frame's `ui` and recompute times and the job's progress, completed with eframe's
/// total next frame.
#[derive(Clone, Copy)]
struct PendingFrame {
    frame: u64,
    ui_ms: f64,
    recompute_ms: f64,
    /// The running job's progress after this frame, -1 without one.
    job_progress: f64,
}

/// The telemetry of one page.
pub struct Telemetry {
    backend: String,
    rects: RectSink,
    /// The last frames: (frame number, eframe's time of the whole frame, the app's `ui` time,
    /// the recompute time in ms; the job's progress or -1), at most [`FRAME_LOG_LEN`]. Shared
    /// with `window.__robustServoFrameLog`.
    frame_log: Rc<RefCell<VecDeque<[f64; 5]>>>,
    /// The previous frame's numbers, waiting for eframe's total (known one frame later).
    pending: Option<PendingFrame>,
    frame_ms_last: f64,
    recompute_ms_last: f64,
}

impl Telemetry {
    /// Installs the rectangle sink in the app's context and the page's functions.
    pub fn install(ctx: &egui::Context, backend: String) -> Self {
        let frame_log = Rc::new(RefCell::new(VecDeque::new()));
        if let Some(window) = web_sys::window() {
            install_frame_log(&window, frame_log.clone());
            install_bench(&window);
        }
        Self {
            backend,
            rects: RectSink::install(ctx),
            frame_log,
            pending: None,
            frame_ms_last: 0.0,
            recompute_ms_last: 0.0,
        }
    }

    /// After the app's frame `frame`: logs its times and publishes `window.__robustServo`.
    pub fn end_frame(
        &mut self,
        ctx: &egui::Context,
        app: &RobustServoApp,
        frame: u64,
        times: FrameTimes,
        notice: Option<&str>,
    ) {
        if let (Some(ms), Some(p)) = (times.previous_frame_ms, self.pending.take()) {
            let mut log = self.frame_log.borrow_mut();
            log.push_back([p.frame as f64, ms, p.ui_ms, p.recompute_ms, p.job_progress]);
            if log.len() > FRAME_LOG_LEN {
                log.pop_front();
            }
        }
        self.pending = Some(PendingFrame {
            frame,
            ui_ms: times.ui_ms,
            recompute_ms: times.recompute_ms.unwrap_or(0.0),
            job_progress: app.ident.progress().unwrap_or(-1.0),
        });
        if let Some(ms) = times.previous_frame_ms {
            self.frame_ms_last = ms;
        }
        if let Some(ms) = times.recompute_ms {
            self.recompute_ms_last = ms;
        }
        if let Some(window) = web_sys::window() {
            self.publish(&window, ctx, app, frame, times.ui_ms, notice);
        }
    }

    fn publish(
        &self,
        window: &web_sys::Window,
        ctx: &egui::Context,
        app: &RobustServoApp,
        frame: u64,
        ui_ms: f64,
        notice: Option<&str>,
    ) {
        let session = &app.session;
        let hooks = js_sys::Object::new();
        let zoom = ctx.zoom_factor();
        set(&hooks, "ready", frame >= 2);
        set(&hooks, "frame", frame as f64);
        set(&hooks, "backend", &self.backend);
        set(&hooks, "share", link::own_fragment());
        set(&hooks, "uiMs", ui_ms);
        set(&hooks, "frameMs", self.frame_ms_last);
        set(&hooks, "recomputeMs", self.recompute_ms_last);
        set(
            &hooks,
            "notice",
            notice.map_or(JsValue::NULL, JsValue::from_str),
        );
        let rects = js_sys::Object::new();
        let mut plane_rect = None;
        // The next frame notes what it draws (a closed menu's items are gone).
        for (name, r) in self.rects.take() {
            if name == "plane_plot" {
                plane_rect = Some(r);
            }
            let o = js_sys::Object::new();
            set(&o, "x", f64::from(r.min.x * zoom));
            set(&o, "y", f64::from(r.min.y * zoom));
            set(&o, "width", f64::from(r.width() * zoom));
            set(&o, "height", f64::from(r.height() * zoom));
            set(&rects, name, o);
        }
        set(&hooks, "rects", rects);
        self.publish_plane(&hooks, app, plane_rect, zoom);
        set(&hooks, "kc", app.derived.controller.kc());
        let text = |t: Option<String>| t.map_or(JsValue::NULL, |t| JsValue::from_str(&t));
        set(
            &hooks,
            "error",
            text(app.error.as_ref().map(|e| e.to_string())),
        );
        set(&hooks, "status", text(app.status.clone()));
        set(&hooks, "members", session.family.members().len() as f64);
        let lambda_min = |m: robust_servo_core::analysis::design::LambdaMin| {
            m.lambda_s().map_or(JsValue::NULL, JsValue::from_f64)
        };
        set(
            &hooks,
            "lambdaMinDisk",
            lambda_min(app.derived.lambda_min_disk),
        );
        set(
            &hooks,
            "lambdaMinCdt",
            lambda_min(app.derived.lambda_min_cdt),
        );
        // The worst case of the box at lambda.
        let d = &app.derived;
        set(
            &hooks,
            "worst",
            d.worst.as_ref().map_or(JsValue::NULL, |w| {
                let o = js_sys::Object::new();
                set(&o, "K", w.plant.k());
                set(&o, "tau", w.plant.tau());
                set(&o, "theta", w.plant.theta());
                set(&o, "omega", w.omega_rad_s);
                set(&o, "destabilising", w.destabilising);
                set(&o, "poleRe", w.rightmost_pole.re);
                set(&o, "poleIm", w.rightmost_pole.im);
                o.into()
            }),
        );
        let value = |m: &robust_servo_core::analysis::FamilyMargin| {
            m.value.map_or(JsValue::NULL, JsValue::from_f64)
        };
        set(
            &hooks,
            "margins",
            d.margins.as_ref().map_or(JsValue::NULL, |m| {
                let o = js_sys::Object::new();
                set(&o, "gm", value(&m.gain_margin));
                set(&o, "pmDeg", value(&m.phase_margin_deg));
                set(&o, "dmS", value(&m.delay_margin_s));
                set(&o, "ms", value(&m.ms));
                set(&o, "mt", value(&m.mt));
                o.into()
            }),
        );
        set(
            &hooks,
            "ladder",
            d.conservatism.as_ref().map_or(JsValue::NULL, |c| {
                let o = js_sys::Object::new();
                for (k, m) in [
                    ("sampled", c.lambda_min_sampled),
                    ("cdt", c.lambda_min_cdt),
                    ("disk", c.lambda_min_disk),
                    ("weight", c.lambda_min_weight),
                ] {
                    set(&o, k, lambda_min(m));
                }
                o.into()
            }),
        );
        // The identification side: the running job's progress, the results so far.
        let ident = &app.ident;
        let count = |n: Option<usize>| n.map_or(JsValue::NULL, |n| JsValue::from_f64(n as f64));
        set(
            &hooks,
            "jobProgress",
            ident.progress().map_or(JsValue::NULL, JsValue::from_f64),
        );
        set(
            &hooks,
            "jobError",
            text(ident.error.as_ref().map(|e| e.to_string())),
        );
        set(
            &hooks,
            "recordSamples",
            count(ident.record.as_ref().map(|r| r.len())),
        );
        set(
            &hooks,
            "identified",
            ident.identification.as_ref().map_or(JsValue::NULL, |id| {
                let o = js_sys::Object::new();
                set(&o, "experiments", id.experiments.len() as f64);
                set(&o, "K", id.mean.k());
                set(&o, "tau", id.mean.tau());
                set(&o, "theta", id.mean.theta());
                o.into()
            }),
        );
        set(
            &hooks,
            "campaignMembers",
            count(ident.campaign.as_ref().map(|c| c.members.len())),
        );
        // The open lesson step: id, 1-based step, its id and title, the task's
        // check, and the solved tasks.
        set(
            &hooks,
            "lesson",
            session
                .lesson
                .current()
                .map_or(JsValue::NULL, |(lesson, index, step)| {
                    let o = js_sys::Object::new();
                    set(&o, "id", JsValue::from_str(&lesson.id));
                    set(&o, "step", (index + 1) as f64);
                    set(&o, "steps", lesson.steps.len() as f64);
                    set(&o, "stepId", JsValue::from_str(&step.id));
                    set(&o, "title", JsValue::from_str(&step.title));
                    set(
                        &o,
                        "outcome",
                        d.lesson_outcome.as_ref().map_or(JsValue::NULL, |t| {
                            let r = js_sys::Object::new();
                            set(&r, "solved", t.solved);
                            set(&r, "feedback", JsValue::from_str(&t.feedback));
                            r.into()
                        }),
                    );
                    let solved = js_sys::Array::new();
                    for k in &session.lesson.solved {
                        solved.push(&JsValue::from_str(k));
                    }
                    set(&o, "solved", solved);
                    o.into()
                }),
        );
        set(&hooks, "presentation", session.options.presentation);
        // The campaign beside Table 2, and the servo's own limit once found.
        set(
            &hooks,
            "calibration",
            match &app.ident.calibration {
                Some(Ok(r)) => {
                    let o = js_sys::Object::new();
                    set(&o, "rmsK", r.rms_rel_error.k);
                    set(&o, "rmsTau", r.rms_rel_error.tau);
                    set(&o, "rmsTheta", r.rms_rel_error.theta);
                    let opt = |x: Option<f64>| x.map_or(JsValue::NULL, JsValue::from_f64);
                    set(&o, "lambdaMinDisk", opt(r.simulated_lambda_min.disk_s));
                    set(&o, "lambdaMinCdt", opt(r.simulated_lambda_min.cdt_s));
                    o.into()
                }
                _ => JsValue::NULL,
            },
        );
        set(
            &hooks,
            "servoLimit",
            match &d.servo_limit {
                Some(Ok(l)) => {
                    let a = js_sys::Array::new();
                    for row in &l.rows {
                        let o = js_sys::Object::new();
                        set(&o, "amplitude", row.amplitude_rev);
                        set(
                            &o,
                            "lambda",
                            row.limit
                                .lambda_s()
                                .map_or(JsValue::NULL, JsValue::from_f64),
                        );
                        a.push(&o);
                    }
                    a.into()
                }
                _ => JsValue::NULL,
            },
        );
        set(&hooks, "lambda", session.lambda_s);
        set(&hooks, "omega", session.omega_rad_s);
        set(
            &hooks,
            "view",
            JsValue::from_str(&share::view_name(session.view)),
        );
        set(window, "__robustServo", hooks);
    }
}

impl Telemetry {
    /// The controller plane: `design` [x, y] (the design point in the plane's axes), `region`
    /// { state ("computing", "ready", "failed"), progress, rays, generation, colors (the
    /// fills' RGB: nominal, box, disk) } (null: not started), and, where the plane was drawn,
    /// `plane` { plot { x, y, width, height } (CSS pixels), xRange, yRange, point { x, y } (the
    /// design point on the canvas) }.
    fn publish_plane(
        &self,
        hooks: &js_sys::Object,
        app: &RobustServoApp,
        plane_rect: Option<egui::Rect>,
        zoom: f32,
    ) {
        use crate::derived::RegionState;
        use crate::panels::plane::{PlaneFrame, design_point};
        let (session, d) = (&app.session, &app.derived);
        let pair = |v: [f64; 2]| {
            let a = js_sys::Array::new();
            a.push(&JsValue::from_f64(v[0]));
            a.push(&JsValue::from_f64(v[1]));
            a
        };
        let p = design_point(session, d);
        set(hooks, "design", pair(p));
        let region = match d.region_state() {
            None => JsValue::NULL,
            Some(state) => {
                let o = js_sys::Object::new();
                match state {
                    RegionState::Computing { progress } => {
                        set(&o, "state", "computing");
                        set(&o, "progress", *progress);
                    }
                    RegionState::Ready { region, .. } => {
                        set(&o, "state", "ready");
                        set(&o, "progress", 1.0);
                        set(&o, "rays", region.rays.len() as f64);
                    }
                    RegionState::Failed(e) => {
                        set(&o, "state", "failed");
                        set(&o, "error", JsValue::from_str(&e.to_string()));
                    }
                }
                set(
                    &o,
                    "generation",
                    d.region.as_ref().map_or(0.0, |r| r.generation as f64),
                );
                let colors = js_sys::Array::new();
                let dark = crate::panels::is_dark(session);
                for c in crate::panels::palette::region(dark) {
                    let rgb = js_sys::Array::new();
                    for v in [c.r(), c.g(), c.b()] {
                        rgb.push(&JsValue::from_f64(f64::from(v)));
                    }
                    colors.push(&rgb);
                }
                set(&o, "colors", colors);
                o.into()
            }
        };
        set(hooks, "region", region);
        let plane = match plane_rect {
            None => JsValue::NULL,
            Some(rect) => {
                let f = PlaneFrame::new(session, d, rect);
                let o = js_sys::Object::new();
                let plot = js_sys::Object::new();
                set(&plot, "x", f64::from(f.plot.min.x * zoom));
                set(&plot, "y", f64::from(f.plot.min.y * zoom));
                set(&plot, "width", f64::from(f.plot.width() * zoom));
                set(&plot, "height", f64::from(f.plot.height() * zoom));
                set(&o, "plot", plot);
                set(&o, "xRange", pair(f.x_range));
                set(&o, "yRange", pair(f.y_range));
                let at = f.to_screen(f.clamp(p));
                let point = js_sys::Object::new();
                set(&point, "x", f64::from(at.x * zoom));
                set(&point, "y", f64::from(at.y * zoom));
                set(&o, "point", point);
                o.into()
            }
        };
        set(hooks, "plane", plane);
    }
}

/// `obj[key] = value` on a plain JS object (which takes any key: the result is not checked).
fn set(obj: &js_sys::Object, key: &str, value: impl Into<JsValue>) {
    let _ = js_sys::Reflect::set(obj, &JsValue::from_str(key), &value.into());
}

/// `window.__robustServoFrameLog()`: the last frames' times, built only when asked for.
fn install_frame_log(window: &web_sys::Window, frame_log: Rc<RefCell<VecDeque<[f64; 5]>>>) {
    let get = Closure::<dyn Fn() -> JsValue>::new(move || {
        let log = js_sys::Array::new();
        for row in frame_log.borrow().iter() {
            let r = js_sys::Array::new();
            for v in row {
                r.push(&JsValue::from_f64(*v));
            }
            log.push(&r);
        }
        log.into()
    });
    set(window, "__robustServoFrameLog", get.as_ref().clone());
    // Lives as long as the page.
    get.forget();
}

/// `window.__robustServoBench(frames)`: the app's frame while lambda is dragged, measured in
/// this browser exactly as `cargo bench --bench app` measures it natively
/// ([`crate::frame_bench`]: a headless app of its own, nothing painted), for
/// `scripts/bench-web.sh`. Returns `{ frames, recompute, ui, tessellation, frame }`, each
/// `{ mean, median, worst }` in ms, and `familyChange` (the fastest of 5, ms, of the parts of a
/// family change: `searchBuild`, `lambdaMinDisk`, `lambdaMinCdt`, and the whole `derived`).
fn install_bench(window: &web_sys::Window) {
    use crate::frame_bench::{Summary, drag_frames, family_change};
    let bench = Closure::<dyn Fn(u32) -> JsValue>::new(|frames: u32| {
        let mut app = RobustServoApp::with_session(Session::default(), true);
        let t = drag_frames(&mut app, frames.clamp(1, 10_000) as usize);
        let out = js_sys::Object::new();
        set(&out, "frames", t.frame_ms.len() as f64);
        for (name, v) in [
            ("recompute", &t.recompute_ms),
            ("ui", &t.ui_ms),
            ("tessellation", &t.tessellation_ms),
            ("frame", &t.frame_ms),
        ] {
            let s = Summary::of(v);
            let o = js_sys::Object::new();
            set(&o, "mean", s.mean);
            set(&o, "median", s.median);
            set(&o, "worst", s.worst);
            set(&out, name, o);
        }
        let f = family_change(5);
        let family = js_sys::Object::new();
        set(&family, "searchBuild", f.search_build_ms);
        set(&family, "lambdaMinDisk", f.lambda_min_disk_ms);
        set(&family, "lambdaMinCdt", f.lambda_min_cdt_ms);
        set(&family, "derived", f.derived_ms);
        set(&out, "familyChange", family);
        out.into()
    });
    set(window, "__robustServoBench", bench.as_ref().clone());
    bench.forget();
}
