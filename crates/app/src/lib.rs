//! The app crate of Robust Servo Lab: the egui app, our wgpu renderers and the browser shell.
//!
//! It owns everything a person sees and touches; it computes no maths of its own. The numbers
//! come from [`robust_servo_core`] as plain data, and this crate may depend on that crate and on
//! the GUI crates (eframe, egui, egui_plot, wgpu, rfd), never on the command-line interface
//! (clap, the `robust-servo` binary's `cli`).
//!
//! Data flows one way: inputs (panels' [`panels::Action`]s, files, links) -> [`session::Session`]
//! (edited only by [`RobustServoApp::edit`], checked whole) -> [`derived::Derived`] (the
//! library's results, recomputed only where an input changed) -> panels and renderers, which
//! read them and emit new actions.
//!
//! * [`session`]: the persisted state (serde), its validation.
//! * [`derived`]: the results, with per-input invalidation; [`step_view`]: what the step
//!   plot's two views draw (their y ranges, a diverging response cut at the edge).
//! * [`panels`]: one file per view; panels read Session and Derived and emit actions.
//! * [`render`]: our wgpu renderers (the exact value-set fill, the controller plane's region)
//!   and their input types, drawn
//!   through egui_wgpu paint callbacks; [`render::offscreen`] renders frames headless.
//! * [`edits`] (session edits), [`effects`] (dialogs, exports, clipboard, jobs), [`menu`].
//! * [`platform`]: what the shell hands in (the page's address for share links, a widget
//!   rectangle sink for tests). The app never imports the browser shell (`web`).
//! * [`io`]: the code behind the file dialogs (parse, save), testable without dialogs, and
//!   the path window's action where no dialog opens; `launch`: the files of the command
//!   line (`--session`, `--family`, `--lessons`), checked before the window opens;
//!   [`jobs`]: identification, the campaign, the servo's lambda limit and the controller
//!   plane's region off the frame;
//!   [`error`]: [`AppError`].
//! * [`frame_bench`]: the app's frame measured headless (benches/app.rs and the browser's
//!   test page); `web` (wasm32): the browser shell, the canvas, persistence, links, telemetry.
//!
//! Native and wasm32: threads, rfd's blocking dialogs and `std::time::Instant` are only used
//! off wasm32. In the browser, files are opened with rfd's asynchronous picker and saved as
//! downloads ([`io::web`]); what they read arrives on a later frame ([`io::Arrival`]).

pub mod derived;
pub mod edits;
pub mod effects;
pub mod error;
pub mod frame_bench;
#[cfg(not(target_arch = "wasm32"))]
pub mod headless;
pub mod io;
pub mod jobs;
#[cfg(not(target_arch = "wasm32"))]
pub mod launch;
pub mod menu;
pub mod panels;
pub mod platform;
pub mod render;
pub mod session;
pub mod share;
pub mod step_view;
#[cfg(target_arch = "wasm32")]
pub mod web;

use derived::Derived;
use eframe::egui;
pub use error::AppError;
use panels::family::FamilyEditor;
use panels::nyquist::FillMode;
use panels::{Action, Actions, Edit};
use platform::Platform;
use session::{Session, ThemeChoice, View};

/// The storage key of the session (eframe persistence; the browser's local storage).
pub const SESSION_KEY: &str = "robust_servo_session";
/// The id of the Nyquist view's uniform buffer in the fill renderer.
const NYQUIST_FILL_BUFFER: u64 = 1;
/// How many frames a PNG export waits for its screenshot before it reports a failure.
const PNG_EXPORT_MAX_FRAMES: u32 = 120;
/// Width of the design panel, points (layout for 1280 x 800).
const DESIGN_PANEL_WIDTH: f32 = 300.0;
/// The UI scale of presentation mode (a projector seen from the back of a room).
pub const PRESENTATION_ZOOM: f32 = 1.35;
/// The smallest text of presentation mode, physical pixels: egui's small style is raised to
/// this (divided by the zoom), the other styles are larger already.
pub const PRESENTATION_MIN_TEXT_PX: f32 = 14.0;
/// The width of the design panel in presentation mode (lambda slider and verdicts only), as
/// a share of the window's width, within bounds in points.
const PRESENTATION_DESIGN_SHARE: f32 = 0.22;
const PRESENTATION_DESIGN_WIDTH: (f32, f32) = (190.0, 240.0);
/// The Overview of presentation mode: the plane's share of the width, in a column beside the
/// curves and the steps (which need the room of their axes' ticks).
const OVERVIEW_NYQUIST_SHARE: f32 = 0.47;
/// Below this width (points) the family view stacks the identification under the table.
const FAMILY_SIDE_BY_SIDE_MIN_WIDTH: f32 = 900.0;
/// One arrow key press multiplies or divides lambda by about this (1.5 %: it never jumps
/// over a lesson's 2 % window), and w by its own (5 %), landing on a round value
/// ([`session::key_step`]).
pub const LAMBDA_KEY_STEP: f64 = 1.015;
pub const OMEGA_KEY_STEP: f64 = 1.05;
/// A sweep of w (the Space key) lasts this long, s, over the w range less this factor at
/// each end.
pub const SWEEP_DURATION_S: f64 = 8.0;
const SWEEP_INSET: f64 = 3.0;

/// The projector's theme: egui's light theme on pure white with black text and heavier
/// widget outlines, which survive a washed-out projector.
pub fn projector_visuals() -> egui::Visuals {
    let mut v = egui::Visuals::light();
    v.override_text_color = Some(egui::Color32::BLACK);
    v.panel_fill = egui::Color32::WHITE;
    v.window_fill = egui::Color32::WHITE;
    v.extreme_bg_color = egui::Color32::WHITE;
    v.faint_bg_color = egui::Color32::from_gray(235);
    for w in [
        &mut v.widgets.noninteractive,
        &mut v.widgets.inactive,
        &mut v.widgets.hovered,
        &mut v.widgets.active,
    ] {
        w.bg_stroke = egui::Stroke::new(w.bg_stroke.width.max(1.5), egui::Color32::BLACK);
        w.fg_stroke.color = egui::Color32::BLACK;
    }
    v
}

/// A sweep of w (the Space key): when it started (input time, s), the w it puts back when it
/// stops, and the family and lesson step it sweeps (a new step or family ends it, keeping the
/// new w).
#[derive(Debug, Clone, PartialEq)]
struct Sweep {
    started_s: f64,
    omega_before_rad_s: f64,
    family: robust_servo_core::model::Family,
    step: Option<(robust_servo_core::lesson::LessonId, usize)>,
}

impl Sweep {
    fn start(started_s: f64, session: &Session) -> Self {
        Self {
            started_s,
            omega_before_rad_s: session.omega_rad_s,
            family: session.family.clone(),
            step: Self::step_of(session),
        }
    }

    fn step_of(session: &Session) -> Option<(robust_servo_core::lesson::LessonId, usize)> {
        session
            .lesson
            .active
            .as_ref()
            .map(|a| (a.lesson_id.clone(), a.step))
    }

    /// Whether the session still shows what the sweep started on.
    fn sweeps(&self, session: &Session) -> bool {
        self.family == session.family && self.step == Self::step_of(session)
    }
}

/// The app: the session, what derives from it, and the UI-only state.
pub struct RobustServoApp {
    /// What the user chose; [`RobustServoApp::edit`] is its one writer.
    session: Session,
    /// What the library computed from it, brought up to date by each edit and by the jobs'
    /// results.
    derived: Derived,
    /// What the shell handed in.
    pub platform: Platform,
    family_editor: FamilyEditor,
    /// The wgpu fill renderer is installed.
    gpu_fill: bool,
    /// The last error (bad file, invalid family), shown until dismissed; state is kept.
    pub error: Option<AppError>,
    /// The last informational message (file saved, ...).
    pub status: Option<String>,
    /// Where the current view was drawn (for PNG export), points.
    view_rect: Option<egui::Rect>,
    /// Identification: the record, results and the running job (not persisted).
    pub ident: jobs::IdentState,
    /// The region of robust controllers in the design's plane, computed off the frame.
    pub region_jobs: jobs::RegionJobs,
    /// How many times the results were recomputed (the web page reports each one's time).
    recomputes: u64,
    /// Counts the session's changes: a shell that persists the session compares it instead of
    /// serialising the session every frame.
    session_generation: u64,
    /// What asynchronous dialogs and exports report (browser file picker, PNG export),
    /// applied at the start of a frame; `arrivals_tx` is handed to them.
    arrivals_tx: std::sync::mpsc::Sender<io::Arrival>,
    arrivals_rx: std::sync::mpsc::Receiver<io::Arrival>,
    /// The context of the last frame, for effects that need it (screenshot, clipboard) and
    /// for asynchronous reports to ask for a repaint.
    ctx: Option<egui::Context>,
    /// A PNG export waits for its screenshot (for this many frames so far, and the file it
    /// writes): frames keep coming until it arrives (the GPU read-back completes on a later
    /// frame's submit, in the browser), at most [`PNG_EXPORT_MAX_FRAMES`].
    png_export_pending: Option<(u32, String)>,
    /// How file actions ask for a path (native): rfd's dialogs, or the path window only.
    pub file_dialogs: io::FileDialogs,
    /// The path window, open where no file dialog could (its action and the typed path).
    pub path_prompt: Option<io::PathPrompt>,
    /// The sweep of w playing (the Space key).
    sweep: Option<Sweep>,
    /// The design panel is hidden (the H key; presentation).
    design_panel_hidden: bool,
}

impl RobustServoApp {
    /// The eframe constructor: restores the persisted session and installs the renderers.
    /// (Native: eframe's storage; the browser shell reads local storage itself.)
    #[cfg(not(target_arch = "wasm32"))]
    pub fn new(cc: &eframe::CreationContext<'_>) -> Self {
        let stored: Option<Session> = cc.storage.and_then(|s| eframe::get_value(s, SESSION_KEY));
        Self::with_creation_context(cc, stored.unwrap_or_default())
    }

    /// The eframe constructor with a given session (tests, the render command, the browser).
    pub fn with_creation_context(cc: &eframe::CreationContext<'_>, session: Session) -> Self {
        let gpu_fill = if let Some(rs) = cc.wgpu_render_state.as_ref() {
            let mut renderer = rs.renderer.write();
            render::install(
                &rs.device,
                rs.target_format,
                &mut renderer.callback_resources,
            );
            true
        } else {
            false
        };
        let mut app = Self::with_session(session, gpu_fill);
        app.ctx = Some(cc.egui_ctx.clone());
        app.apply_theme(&cc.egui_ctx);
        app
    }

    /// An app for a session (falls back to the default session, with an error, when the
    /// session cannot be computed). `gpu_fill`: the fill renderer is installed.
    pub fn with_session(session: Session, gpu_fill: bool) -> Self {
        let computed = session
            .validate()
            .map_err(AppError::from)
            .and_then(|_| Derived::new(&session));
        let (session, derived, error) = match computed {
            Ok(d) => (session, d, None),
            Err(e) => {
                let fallback = Session::default();
                let d = Derived::new(&fallback).unwrap_or_else(|e| {
                    // Table 2 always computes; this is a programming error.
                    panic!("the default session must compute: {e}")
                });
                (
                    fallback,
                    d,
                    Some(AppError::File(format!(
                        "The saved session was not restored: {e}"
                    ))),
                )
            }
        };
        let (arrivals_tx, arrivals_rx) = std::sync::mpsc::channel();
        Self {
            session,
            derived,
            platform: Platform::default(),
            family_editor: FamilyEditor::default(),
            gpu_fill,
            error,
            status: None,
            view_rect: None,
            ident: jobs::IdentState::default(),
            region_jobs: jobs::RegionJobs::default(),
            recomputes: 0,
            session_generation: 0,
            arrivals_tx,
            arrivals_rx,
            ctx: None,
            png_export_pending: None,
            file_dialogs: io::FileDialogs::default(),
            path_prompt: None,
            sweep: None,
            design_panel_hidden: false,
        }
    }

    /// The theme (the projector's is egui's light theme with stronger contrast), the UI scale
    /// and the smallest text size of presentation mode. Returns whether the scale changed:
    /// egui applies a new zoom from the next pass on.
    fn apply_theme(&self, ctx: &egui::Context) -> bool {
        let theme = match self.session.theme {
            ThemeChoice::Light | ThemeChoice::Projector => egui::Theme::Light,
            ThemeChoice::Dark => egui::Theme::Dark,
        };
        if ctx.theme() != theme {
            ctx.set_theme(theme);
        }
        if theme == egui::Theme::Light {
            let visuals = match self.session.theme {
                ThemeChoice::Projector => projector_visuals(),
                _ => egui::Visuals::light(),
            };
            if ctx.style_of(egui::Theme::Light).visuals != visuals {
                ctx.set_visuals_of(egui::Theme::Light, visuals);
            }
        }
        let zoom = if self.session.options.presentation {
            PRESENTATION_ZOOM
        } else {
            1.0
        };
        let small_pt = if self.session.options.presentation {
            PRESENTATION_MIN_TEXT_PX / PRESENTATION_ZOOM
        } else {
            egui::Style::default()
                .text_styles
                .get(&egui::TextStyle::Small)
                .map_or(9.0, |f| f.size)
        };
        let small_now = ctx
            .global_style()
            .text_styles
            .get(&egui::TextStyle::Small)
            .map(|f| f.size);
        // Presentation mode: scroll bars beside the content, never over a widget at its edge.
        let scroll = if self.session.options.presentation {
            egui::style::ScrollStyle::solid()
        } else {
            egui::Style::default().spacing.scroll
        };
        if small_now != Some(small_pt) || ctx.global_style().spacing.scroll != scroll {
            ctx.all_styles_mut(|style| {
                if let Some(f) = style.text_styles.get_mut(&egui::TextStyle::Small) {
                    f.size = small_pt;
                }
                style.spacing.scroll = scroll;
            });
        }
        if ctx.zoom_factor() != zoom {
            ctx.set_zoom_factor(zoom);
            return true;
        }
        false
    }

    /// The design panel's width, points: narrower in presentation mode, where it shows only
    /// the lambda slider and the verdicts.
    fn design_panel_width(&self, window_width_pt: f32) -> f32 {
        if self.session.options.presentation {
            let (lo, hi) = PRESENTATION_DESIGN_WIDTH;
            (window_width_pt * PRESENTATION_DESIGN_SHARE).clamp(lo, hi)
        } else {
            DESIGN_PANEL_WIDTH
        }
    }

    /// The keys of classroom use (when no widget has the keyboard): Left / Right step lambda,
    /// Up / Down step w (to round values), Home returns both to the default, Space plays a
    /// sweep of w (or stops it), Page Up / Down change the lesson step, H hides the design
    /// panel, P toggles presentation mode.
    fn keyboard(&mut self, ctx: &egui::Context, actions: &mut Actions) {
        if ctx.memory(|m| m.focused().is_some()) || ctx.egui_wants_keyboard_input() {
            return;
        }
        let pressed = |k: egui::Key| ctx.input(|i| i.key_pressed(k));
        let s = &self.session;
        let step = session::key_step;
        if pressed(egui::Key::ArrowRight) {
            actions.push(Edit::SetLambda(step(s.lambda_s, true, LAMBDA_KEY_STEP)));
        }
        if pressed(egui::Key::ArrowLeft) {
            actions.push(Edit::SetLambda(step(s.lambda_s, false, LAMBDA_KEY_STEP)));
        }
        if pressed(egui::Key::ArrowUp) {
            actions.push(Edit::SetOmega(step(s.omega_rad_s, true, OMEGA_KEY_STEP)));
        }
        if pressed(egui::Key::ArrowDown) {
            actions.push(Edit::SetOmega(step(s.omega_rad_s, false, OMEGA_KEY_STEP)));
        }
        if pressed(egui::Key::Home) {
            let (lambda_s, omega_rad_s) = session::home_lambda_omega(&self.derived.plant);
            actions.push(Edit::EnterLambda(lambda_s));
            actions.push(Edit::EnterOmega(omega_rad_s));
        }
        if let Some((lesson, index, _)) = s.lesson.current() {
            let go = |step: usize| Edit::GoToLessonStep {
                lesson_id: lesson.id.clone(),
                step,
            };
            if pressed(egui::Key::PageDown) && index + 1 < lesson.steps.len() {
                actions.push(go(index + 1));
            }
            if pressed(egui::Key::PageUp) && index > 0 {
                actions.push(go(index - 1));
            }
        }
        if pressed(egui::Key::H) {
            self.design_panel_hidden = !self.design_panel_hidden;
        }
        if pressed(egui::Key::P) {
            let mut options = s.options.clone();
            options.presentation = !options.presentation;
            actions.push(Edit::SetOptions(options));
        }
        if pressed(egui::Key::Space) {
            if self.sweep.is_some() {
                self.stop_sweep(actions);
            } else {
                self.sweep = Some(Sweep::start(ctx.input(|i| i.time), &self.session));
            }
        }
    }

    /// A running sweep sets w along a log range of the family's w range, then stops. While it
    /// plays, no lesson task is marked solved (its w is the sweep's, not the student's).
    fn advance_sweep(&mut self, ctx: &egui::Context, actions: &mut Actions) {
        let Some(sweep) = &self.sweep else {
            return;
        };
        if !sweep.sweeps(&self.session) {
            // Another step or family was opened: its own w stays.
            self.sweep = None;
            self.note_solved_task();
            return;
        }
        let f = ((ctx.input(|i| i.time) - sweep.started_s) / SWEEP_DURATION_S).clamp(0.0, 1.0);
        if f >= 1.0 {
            self.stop_sweep(actions);
            return;
        }
        let (lo, hi) = self.derived.omega_range_rad_s();
        // The sweep covers the range's middle decades, where the value set moves.
        let (a, b) = (lo * SWEEP_INSET, hi / SWEEP_INSET);
        actions.push(Edit::SetOmega(a * (b / a).powf(f)));
        ctx.request_repaint();
    }

    /// Ends the sweep and puts w back where it was before it.
    fn stop_sweep(&mut self, actions: &mut Actions) {
        if let Some(sweep) = self.sweep.take() {
            actions.push(Edit::SetOmega(sweep.omega_before_rad_s));
        }
    }

    /// The session (written only through [`RobustServoApp::edit`]).
    pub fn session(&self) -> &Session {
        &self.session
    }

    /// The results computed from the session.
    pub fn derived(&self) -> &Derived {
        &self.derived
    }

    /// Offers the servo's lambda limit computed for `family`, as its job delivers it: taken
    /// where `family` is still the session's ([`Derived::apply_servo_limit`]).
    pub fn offer_servo_limit(
        &mut self,
        family: &robust_servo_core::model::Family,
        result: Result<derived::ServoLimit, AppError>,
    ) -> bool {
        self.derived.apply_servo_limit(family, result)
    }

    /// Whether a sweep of w is playing.
    pub fn sweep_playing(&self) -> bool {
        self.sweep.is_some()
    }

    /// Whether the design panel is hidden (the H key).
    pub fn design_panel_hidden(&self) -> bool {
        self.design_panel_hidden
    }

    /// How many times the results were recomputed since the app started.
    pub fn recompute_count(&self) -> u64 {
        self.recomputes
    }

    /// Changes whenever the session changes (a counter, from 0).
    pub fn session_generation(&self) -> u64 {
        self.session_generation
    }

    /// Applies one user action: a session edit or an effect. An error is shown on the message
    /// line, and the state is kept.
    pub fn apply(&mut self, action: impl Into<Action>) {
        let result = match action.into() {
            Action::Edit(edit) => self.edit(edit),
            Action::Effect(effect) => self.effect(effect),
        };
        if let Err(e) = result {
            self.error = Some(e);
        }
    }

    fn fill_mode(&self) -> FillMode {
        if self.gpu_fill {
            FillMode::Gpu(NYQUIST_FILL_BUFFER)
        } else {
            FillMode::None
        }
    }

    /// The whole app in `ui` (menu bar, design panel, the chosen view): the frame loop.
    pub fn show(&mut self, ui: &mut egui::Ui) {
        self.apply_theme(ui.ctx());
        if self.ctx.is_none() {
            self.ctx = Some(ui.ctx().clone());
        }
        self.receive_arrivals();
        if let Some((frames, target)) = self.png_export_pending.as_mut() {
            *frames += 1;
            if *frames > PNG_EXPORT_MAX_FRAMES {
                let target = std::mem::take(target);
                self.png_export_pending = None;
                self.status = None;
                self.error = Some(AppError::PngFile {
                    file: target,
                    error: io::PngError::NoScreenshot,
                });
            } else {
                ui.ctx().request_repaint();
            }
        }
        self.poll_jobs(ui.ctx());
        let mut actions = Actions::default();
        let ctx = ui.ctx().clone();
        // The sweep's w first: a key's (or a panel's) edit after it in this frame wins (Space
        // puts w back, Page Down opens the next step with its own w).
        self.advance_sweep(&ctx, &mut actions);
        self.keyboard(&ctx, &mut actions);
        egui::Panel::top("menu_bar").show(ui, |ui| {
            menu::show(ui, self, &mut actions);
        });
        let window_width_pt = ui.max_rect().width();
        if !self.design_panel_hidden {
            egui::Panel::left("design_panel")
                .exact_size(self.design_panel_width(window_width_pt))
                .resizable(false)
                .show(ui, |ui| {
                    let out = egui::ScrollArea::vertical().show(ui, |ui| {
                        panels::design::show(ui, &self.session, &self.derived, &mut actions);
                    });
                    panels::note_area(ui.ctx(), "design_scroll", out.inner_rect);
                });
        }
        if self.session.lesson.current().is_some() {
            let width =
                panels::lesson::panel_width(self.session.options.presentation, window_width_pt);
            egui::Panel::right("lesson_panel")
                .exact_size(width)
                .resizable(false)
                .show(ui, |ui| {
                    let out = egui::ScrollArea::vertical().show(ui, |ui| {
                        panels::lesson::show(ui, &self.session, &self.derived, &mut actions);
                    });
                    panels::note_area(ui.ctx(), "lesson_scroll", out.inner_rect);
                });
        }
        egui::CentralPanel::default().show(ui, |ui| {
            self.view_rect = Some(ui.max_rect());
            self.show_view_contents(ui, self.session.view, &mut actions);
        });
        if let Some(prompt) = self.path_prompt.as_mut() {
            menu::path_window(ui.ctx(), prompt, &mut actions);
        }
        for a in actions.0 {
            self.apply(a);
        }
        // A change of scale (the P key) is laid out again in this frame, not the next.
        if self.apply_theme(&ctx) {
            ctx.request_discard("presentation scale changed");
        }
    }

    /// One view alone, filling `ui` (the `render` command's single views).
    pub fn show_single_view(&mut self, ui: &mut egui::Ui, view: View) {
        self.apply_theme(ui.ctx());
        let mut actions = Actions::default();
        egui::CentralPanel::default().show(ui, |ui| {
            self.show_view_contents(ui, view, &mut actions);
        });
        for a in actions.0 {
            self.apply(a);
        }
    }

    fn show_view_contents(&mut self, ui: &mut egui::Ui, view: View, actions: &mut Actions) {
        let fill = self.fill_mode();
        let (session, derived) = (&self.session, &self.derived);
        let job = self.ident.job.as_ref();
        match view {
            View::Overview => {
                let r = ui.available_rect_before_wrap();
                let gap = 8.0;
                let tiles = session.options.presentation;
                let (nyquist, top, bottom) = if tiles {
                    // Presentation: the plane in a column beside the curves and the steps.
                    let left_w = (r.width() * OVERVIEW_NYQUIST_SHARE).floor();
                    let nyquist = egui::Rect::from_min_size(r.min, egui::vec2(left_w, r.height()));
                    let right_x = nyquist.max.x + gap;
                    let half = ((r.height() - gap) * 0.5).floor();
                    let top = egui::Rect::from_min_max(
                        egui::pos2(right_x, r.min.y),
                        egui::pos2(r.max.x, r.min.y + half),
                    );
                    let bottom =
                        egui::Rect::from_min_max(egui::pos2(right_x, top.max.y + gap), r.max);
                    (nyquist, top, bottom)
                } else {
                    let left_w = (r.width() * 0.52).floor();
                    let left = egui::Rect::from_min_size(r.min, egui::vec2(left_w, r.height()));
                    let right_x = r.min.x + left_w + gap;
                    let right_w = r.max.x - right_x;
                    let top = egui::Rect::from_min_size(
                        egui::pos2(right_x, r.min.y),
                        egui::vec2(right_w, r.height() * 0.5 - gap / 2.0),
                    );
                    let bottom =
                        egui::Rect::from_min_max(egui::pos2(right_x, top.max.y + gap), r.max);
                    (left, top, bottom)
                };
                let mut child = ui.new_child(
                    egui::UiBuilder::new()
                        .max_rect(nyquist)
                        .id_salt("ov_nyquist"),
                );
                let mut child_curves =
                    ui.new_child(egui::UiBuilder::new().max_rect(top).id_salt("ov_curves"));
                let mut child_steps =
                    ui.new_child(egui::UiBuilder::new().max_rect(bottom).id_salt("ov_steps"));
                if tiles {
                    panels::nyquist::show_tile(&mut child, session, derived, fill, actions);
                    panels::curves::show_tile(&mut child_curves, session, derived, actions);
                    panels::steps::show_tile(&mut child_steps, session, derived);
                } else {
                    panels::nyquist::show(&mut child, session, derived, fill, actions);
                    panels::curves::show(&mut child_curves, session, derived, actions);
                    panels::steps::show(&mut child_steps, session, derived, job, actions);
                }
                ui.advance_cursor_after_rect(r);
            }
            View::Nyquist => panels::nyquist::show(ui, session, derived, fill, actions),
            View::Curves => panels::curves::show(ui, session, derived, actions),
            View::Steps => panels::steps::show(ui, session, derived, job, actions),
            View::Plane => panels::plane::show(ui, session, derived, self.gpu_fill, actions),
            View::Family => {
                let r = ui.available_rect_before_wrap();
                let gap = 12.0;
                // Side by side where wide; narrow: the identification under the table.
                let side_by_side = r.width() >= FAMILY_SIDE_BY_SIDE_MIN_WIDTH;
                let table = if side_by_side {
                    egui::Rect::from_min_size(
                        r.min,
                        egui::vec2((r.width() * 0.5).floor(), r.height()),
                    )
                } else {
                    egui::Rect::from_min_size(
                        r.min,
                        egui::vec2(r.width(), (r.height() * 0.62).floor()),
                    )
                };
                let mut child = ui.new_child(
                    egui::UiBuilder::new()
                        .max_rect(table)
                        .id_salt("family_table_side"),
                );
                panels::family::show(
                    &mut child,
                    session,
                    derived,
                    &mut self.family_editor,
                    actions,
                );
                if side_by_side {
                    let right =
                        egui::Rect::from_min_max(egui::pos2(table.max.x + gap, r.min.y), r.max);
                    let mut child = ui.new_child(
                        egui::UiBuilder::new()
                            .max_rect(right)
                            .id_salt("family_ident_side"),
                    );
                    panels::ident::show(&mut child, &self.ident, actions);
                } else {
                    // In what the table left.
                    let used = child.min_rect();
                    let below =
                        egui::Rect::from_min_max(egui::pos2(r.min.x, used.max.y + gap), r.max);
                    let mut child = ui.new_child(
                        egui::UiBuilder::new()
                            .max_rect(below)
                            .id_salt("family_ident_side"),
                    );
                    let out = egui::ScrollArea::vertical()
                        .id_salt("family_ident_scroll")
                        .show(&mut child, |ui| {
                            panels::ident::show(ui, &self.ident, actions);
                        });
                    panels::note_area(ui.ctx(), "family_ident_scroll", out.inner_rect);
                }
                ui.advance_cursor_after_rect(r);
            }
        }
    }
}

impl eframe::App for RobustServoApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.show(ui);
    }

    #[cfg(not(target_arch = "wasm32"))]
    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        eframe::set_value(storage, SESSION_KEY, &self.session);
    }
}

/// Opens the native window (eframe with the wgpu renderer) with the command line's files
/// ([`launch::StartFiles`], checked before).
#[cfg(not(target_arch = "wasm32"))]
pub fn run_native(files: launch::StartFiles) -> Result<(), AppError> {
    // rfd's records tell a file dialog that could not open from a cancelled one.
    io::dialog_log::install();
    let options = eframe::NativeOptions {
        renderer: eframe::Renderer::Wgpu,
        viewport: egui::ViewportBuilder::default()
            .with_inner_size([1280.0, 800.0])
            .with_min_inner_size([900.0, 600.0])
            .with_title("Robust Servo Lab"),
        ..Default::default()
    };
    eframe::run_native(
        "Robust Servo Lab",
        options,
        Box::new(move |cc| {
            let stored: Option<Session> =
                cc.storage.and_then(|s| eframe::get_value(s, SESSION_KEY));
            Ok(Box::new(files.app(cc, stored)))
        }),
    )
    .map_err(|e| AppError::File(format!("cannot open the app window: {e}")))
}
