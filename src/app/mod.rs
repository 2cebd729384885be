//! The interactive app (feature `gui`): one lambda slider drives every view in real time.
//!
//! * [`state`]: the persistent [`state::Session`] (serde) and the [`state::Derived`] results,
//!   recomputed through the library only where their inputs changed.
//! * [`panels`]: one file per view; panels read Session and Derived and emit
//!   [`panels::Action`]s, applied here between frames.
//! * [`render`]: our wgpu renderers (the exact value-set fill), drawn through egui_wgpu paint
//!   callbacks; [`render::offscreen`] renders frames headless (the `render` command, tests).
//! * [`io`]: the code behind the file dialogs (parse, save), testable without dialogs.
//!
//! Native and wasm32: threads, rfd's blocking dialogs and `std::time::Instant` are only used
//! off wasm32. In the browser, files are opened with rfd's asynchronous picker and saved as
//! downloads ([`io::web`]); what they read arrives on a later frame ([`io::Arrival`]).

pub mod bench;
pub mod io;
pub mod jobs;
pub mod panels;
pub mod render;
pub mod share;
pub mod state;

use eframe::egui;
use panels::family::FamilyEditor;
use panels::nyquist::FillMode;
use panels::{Action, note_rect};
use state::{Derived, Session, ThemeChoice, View};

/// The storage key of the session (eframe persistence; the browser's local storage).
pub const SESSION_KEY: &str = "robust_servo_session";
/// The id of the Nyquist view's uniform buffer in the fill renderer.
const NYQUIST_FILL_BUFFER: u64 = 1;
/// How many frames a PNG export waits for its screenshot before it reports a failure.
const PNG_EXPORT_MAX_FRAMES: u32 = 120;
/// Width of the design panel, points (layout for 1280 x 800).
const DESIGN_PANEL_WIDTH: f32 = 300.0;

/// The app: the session, what derives from it, and the UI-only state.
pub struct RobustServoApp {
    pub session: Session,
    pub derived: Derived,
    family_editor: FamilyEditor,
    /// The wgpu fill renderer is installed.
    gpu_fill: bool,
    /// The last error (bad file, invalid family), shown until dismissed; state is kept.
    pub error: Option<String>,
    /// The last informational message (file saved, ...).
    pub status: Option<String>,
    /// Where the current view was drawn (for PNG export), points.
    view_rect: Option<egui::Rect>,
    /// Identification: the record, results and the running job (not persisted).
    pub ident: jobs::IdentState,
    /// How many times the results were recomputed (the web page reports each one's time).
    recomputes: u64,
    /// What asynchronous dialogs and exports report (browser file picker, PNG export),
    /// applied at the start of a frame; `arrivals_tx` is handed to them.
    arrivals_tx: std::sync::mpsc::Sender<io::Arrival>,
    arrivals_rx: std::sync::mpsc::Receiver<io::Arrival>,
    /// The context, for those reports to ask for a repaint (set by the first frame).
    ctx: Option<egui::Context>,
    /// A PNG export waits for its screenshot (for this many frames so far): frames keep coming
    /// until it arrives (the GPU read-back completes on a later frame's submit, in the
    /// browser), at most [`PNG_EXPORT_MAX_FRAMES`].
    png_export_pending: Option<u32>,
}

impl RobustServoApp {
    /// The eframe constructor: restores the persisted session and installs the renderers.
    /// (Native: eframe's storage; the browser build reads local storage itself, src/web.rs.)
    #[cfg(not(target_arch = "wasm32"))]
    pub fn new(cc: &eframe::CreationContext<'_>) -> Self {
        let stored: Option<Session> = cc.storage.and_then(|s| eframe::get_value(s, SESSION_KEY));
        Self::with_creation_context(cc, stored.unwrap_or_default())
    }

    /// The eframe constructor with a given session (tests, the render command).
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
        let app = Self::with_session(session, gpu_fill);
        app.apply_theme(&cc.egui_ctx);
        app
    }

    /// An app for a session (falls back to the default session, with an error, when the
    /// session cannot be computed). `gpu_fill`: the fill renderer is installed.
    pub fn with_session(session: Session, gpu_fill: bool) -> Self {
        let (session, derived, error) =
            match session.validate().and_then(|_| Derived::new(&session)) {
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
                        Some(format!("The saved session was not restored: {e}")),
                    )
                }
            };
        let (arrivals_tx, arrivals_rx) = std::sync::mpsc::channel();
        Self {
            session,
            derived,
            family_editor: FamilyEditor::default(),
            gpu_fill,
            error,
            status: None,
            view_rect: None,
            ident: jobs::IdentState::default(),
            recomputes: 0,
            arrivals_tx,
            arrivals_rx,
            ctx: None,
            png_export_pending: None,
        }
    }

    fn apply_theme(&self, ctx: &egui::Context) {
        let theme = match self.session.theme {
            ThemeChoice::Light => egui::Theme::Light,
            ThemeChoice::Dark => egui::Theme::Dark,
        };
        if ctx.theme() != theme {
            ctx.set_theme(theme);
        }
    }

    /// Replaces the session after checking that it computes; on error the state is kept.
    fn try_session(&mut self, next: Session) -> Result<(), String> {
        next.validate()?;
        let before = std::mem::replace(&mut self.session, next);
        match self.derived.update(&self.session) {
            Ok(recomputed) => {
                self.recomputes += u64::from(recomputed);
                Ok(())
            }
            Err(e) => {
                self.session = before;
                // The old session computed before; bring the results back to it.
                let _ = self.derived.update(&self.session);
                Err(e)
            }
        }
    }

    /// Family changes leave both lambda_min searches to the next frames, a few milliseconds
    /// each ([`jobs::WEB_JOB_BUDGET_MS`]), instead of computing them at once: the browser build
    /// (no threads) turns it on so that a family change never blocks a frame for long.
    pub fn set_deferred_lambda_min(&mut self, on: bool) {
        self.derived.set_defer_lambda_min(on);
    }

    /// How many times the results were recomputed since the app started.
    pub fn recompute_count(&self) -> u64 {
        self.recomputes
    }

    /// Applies one user action.
    pub fn apply(&mut self, action: Action) {
        let mut next = self.session.clone();
        let result = match action {
            Action::SetLambda(l) => {
                let (lo, hi) = self.derived.lambda_slider_range_s();
                next.lambda_s = l.clamp(lo, hi);
                self.try_session(next)
            }
            Action::SetOmega(w) => {
                let (lo, hi) = self.derived.omega_range_rad_s();
                next.omega_rad_s = w.clamp(lo, hi);
                self.try_session(next)
            }
            Action::SnapLambda(test) => {
                let found = match test {
                    crate::analysis::design::RobustnessTest::Disk => self.derived.lambda_min_disk,
                    crate::analysis::design::RobustnessTest::Cdt => self.derived.lambda_min_cdt,
                };
                match found.map(|f| f.lambda_s()) {
                    Some(Some(lambda_s)) => {
                        let (lo, hi) = self.derived.lambda_slider_range_s();
                        next.lambda_s = lambda_s.clamp(lo, hi);
                        self.try_session(next)
                    }
                    Some(None) => Err("no lambda passes this test".into()),
                    None => Err("lambda_min is still being computed".into()),
                }
            }
            Action::SetFamily(family) => {
                // w and lambda follow the new family's ranges (a family with a 1 ms delay
                // has its views two decades higher in w).
                let plant = family.uncertain_plant();
                let (lo, hi) = state::omega_range_rad_s(&plant);
                next.omega_rad_s = next.omega_rad_s.clamp(lo, hi);
                let (lo, hi) = state::lambda_range_s(&plant, &[]);
                if !(lo..=hi).contains(&next.lambda_s) {
                    next.lambda_s = (lo * hi).sqrt();
                }
                next.family = family;
                self.try_session(next)
            }
            Action::SetView(v) => {
                next.view = v;
                self.try_session(next)
            }
            Action::SetTheme(t) => {
                next.theme = t;
                self.try_session(next)
            }
            Action::SetOptions(o) => {
                next.options = o;
                self.try_session(next)
            }
            Action::SetNyquistBox(b) => {
                next.nyquist_box = b;
                self.try_session(next)
            }
            Action::OpenFamilyCsv { text, source } => self.open_family_csv(&text, &source),
            Action::OpenSessionJson { text, source } => self.open_session_json(&text, &source),
            Action::ResetSession => self.try_session(Session::default()),
            Action::DismissError => {
                self.error = None;
                Ok(())
            }
            Action::OpenRecordCsv { text, source } => self.open_record_csv(&text, &source),
            Action::PickRecordCsv => self.pick_and_open(io::FileKind::RecordCsv),
            Action::RunIdentification => self.ident.start_identification(),
            Action::RunCampaign => self.ident.start_campaign(),
            Action::CancelJob => {
                self.ident.cancel();
                Ok(())
            }
            Action::UseCampaignFamily => match &self.ident.campaign {
                Some(c) => {
                    next.family = c.family.clone();
                    self.try_session(next)
                }
                None => Err("no campaign result yet".into()),
            },
            Action::AddIdentifiedMember => match &self.ident.identification {
                Some(id) => {
                    let label = self
                        .ident
                        .record
                        .as_ref()
                        .map(|r| r.source.clone())
                        .unwrap_or_else(|| "identified".into());
                    next.family.members.push(crate::model::Member {
                        label,
                        amplitude_rev: None,
                        params: id.mean,
                    });
                    self.try_session(next)
                }
                None => Err("no identification result yet".into()),
            },
            Action::PickFamilyCsv => self.pick_and_open(io::FileKind::FamilyCsv),
            Action::PickSessionJson => self.pick_and_open(io::FileKind::SessionJson),
            Action::SaveSessionJson => {
                let text = self.session.to_json();
                self.save_with_dialog("session.json", "Session JSON", "json", text.into_bytes())
            }
            Action::ExportCurvesCsv => {
                let text = self.derived.curves_csv();
                self.save_with_dialog("curves.csv", "CSV", "csv", text.into_bytes())
            }
            Action::ExportViewPng | Action::CopyShareLink => {
                Err("internal: handled with the frame's context".into())
            }
        };
        if let Err(e) = result {
            self.error = Some(e);
        }
    }

    /// Opens a family CSV's text (what the dialog read): applied only when valid.
    pub fn open_family_csv(&mut self, text: &str, source: &str) -> Result<(), String> {
        let family = io::parse_family_csv(text, source)?;
        let mut next = self.session.clone();
        next.family = family;
        self.try_session(next)?;
        self.status = Some(format!("Opened {source}"));
        Ok(())
    }

    /// Opens a record CSV's text (t,r,u,y); on error the state is kept.
    pub fn open_record_csv(&mut self, text: &str, source: &str) -> Result<(), String> {
        if self.ident.busy() {
            return Err("a job is running: cancel it first".into());
        }
        let record = jobs::parse_record_csv(text, source)?;
        self.ident.record = Some(record);
        self.ident.identification = None;
        self.status = Some(format!("Opened {source}"));
        Ok(())
    }

    /// Opens a session JSON's text: applied only when valid.
    pub fn open_session_json(&mut self, text: &str, source: &str) -> Result<(), String> {
        let session = Session::from_json(text, source)?;
        self.try_session(session)?;
        self.status = Some(format!("Opened {source}"));
        Ok(())
    }

    #[cfg(not(target_arch = "wasm32"))]
    fn pick_and_open(&mut self, kind: io::FileKind) -> Result<(), String> {
        let Some((text, source)) = io::pick_text_file(kind)? else {
            return Ok(());
        };
        self.open_text(kind, &text, &source)
    }

    /// Opens what a dialog read, by its kind (native dialog or the browser's picker).
    fn open_text(&mut self, kind: io::FileKind, text: &str, source: &str) -> Result<(), String> {
        match kind {
            io::FileKind::FamilyCsv => self.open_family_csv(text, source),
            io::FileKind::SessionJson => self.open_session_json(text, source),
            io::FileKind::RecordCsv => self.open_record_csv(text, source),
        }
    }

    /// The browser's picker answers on a later frame, through [`Self::receive_arrivals`].
    #[cfg(target_arch = "wasm32")]
    fn pick_and_open(&mut self, kind: io::FileKind) -> Result<(), String> {
        let tx = self.arrivals_tx.clone();
        let ctx = self.ctx.clone();
        io::web::pick_text_file(kind, move |arrival| {
            let _ = tx.send(arrival);
            if let Some(ctx) = ctx {
                ctx.request_repaint();
            }
        });
        Ok(())
    }

    /// A file or export result that arrived since the last frame (see [`io::Arrival`]).
    pub fn receive(&mut self, arrival: io::Arrival) {
        let result = match arrival {
            io::Arrival::Opened { kind, source, text } => {
                text.and_then(|text| self.open_text(kind, &text, &source))
            }
            io::Arrival::Exported(result) => {
                self.png_export_pending = None;
                result.map(|message| self.status = Some(message))
            }
        };
        if let Err(e) = result {
            self.error = Some(e);
        }
    }

    fn receive_arrivals(&mut self) {
        while let Ok(arrival) = self.arrivals_rx.try_recv() {
            self.receive(arrival);
        }
    }

    #[cfg(not(target_arch = "wasm32"))]
    fn save_with_dialog(
        &mut self,
        name: &str,
        filter: &str,
        ext: &str,
        bytes: Vec<u8>,
    ) -> Result<(), String> {
        if let Some(path) = io::save_bytes_with_dialog(name, filter, ext, &bytes)? {
            self.status = Some(format!("Saved {path}"));
        }
        Ok(())
    }

    /// In the browser: a download.
    #[cfg(target_arch = "wasm32")]
    fn save_with_dialog(
        &mut self,
        name: &str,
        _filter: &str,
        ext: &str,
        bytes: Vec<u8>,
    ) -> Result<(), String> {
        let mime = match ext {
            "json" => "application/json",
            "csv" => "text/csv",
            _ => "application/octet-stream",
        };
        io::web::download(name, mime, &bytes)?;
        self.status = Some(format!("Downloaded {name}"));
        Ok(())
    }

    fn fill_mode(&self) -> FillMode {
        if self.gpu_fill {
            FillMode::Gpu(NYQUIST_FILL_BUFFER)
        } else {
            FillMode::None
        }
    }

    /// The whole app in `ui` (menu bar, design panel, the chosen view).
    pub fn show(&mut self, ui: &mut egui::Ui) {
        self.apply_theme(ui.ctx());
        if self.ctx.is_none() {
            self.ctx = Some(ui.ctx().clone());
        }
        self.receive_arrivals();
        if self.derived.lambda_min_pending() {
            self.derived.advance_lambda_min(jobs::WEB_JOB_BUDGET_MS);
            ui.ctx().request_repaint();
        }
        if let Some(frames) = self.png_export_pending.as_mut() {
            *frames += 1;
            if *frames > PNG_EXPORT_MAX_FRAMES {
                self.png_export_pending = None;
                self.status = None;
                self.error = Some("PNG export: the renderer gave no screenshot".into());
            } else {
                ui.ctx().request_repaint();
            }
        }
        if self.ident.poll() {
            ui.ctx().request_repaint();
        }
        let mut actions = Vec::new();
        egui::Panel::top("menu_bar").show(ui, |ui| {
            self.menu_bar(ui, &mut actions);
        });
        egui::Panel::left("design_panel")
            .exact_size(DESIGN_PANEL_WIDTH)
            .resizable(false)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| {
                    panels::design::show(ui, &self.session, &self.derived, &mut actions);
                });
            });
        egui::CentralPanel::default().show(ui, |ui| {
            self.view_rect = Some(ui.max_rect());
            self.show_view_contents(ui, self.session.view, &mut actions);
        });
        for a in actions {
            self.handle(ui.ctx(), a);
        }
    }

    /// One view alone, filling `ui` (the `render` command's single views).
    pub fn show_single_view(&mut self, ui: &mut egui::Ui, view: View) {
        self.apply_theme(ui.ctx());
        let mut actions = Vec::new();
        egui::CentralPanel::default().show(ui, |ui| {
            self.show_view_contents(ui, view, &mut actions);
        });
        for a in actions {
            self.handle(ui.ctx(), a);
        }
    }

    fn show_view_contents(&mut self, ui: &mut egui::Ui, view: View, actions: &mut Vec<Action>) {
        let fill = self.fill_mode();
        let (session, derived) = (&self.session, &self.derived);
        match view {
            View::Overview => {
                let r = ui.available_rect_before_wrap();
                let gap = 8.0;
                let left_w = (r.width() * 0.52).floor();
                let left = egui::Rect::from_min_size(r.min, egui::vec2(left_w, r.height()));
                let right_x = r.min.x + left_w + gap;
                let right_w = r.max.x - right_x;
                let top = egui::Rect::from_min_size(
                    egui::pos2(right_x, r.min.y),
                    egui::vec2(right_w, r.height() * 0.5 - gap / 2.0),
                );
                let bottom = egui::Rect::from_min_max(egui::pos2(right_x, top.max.y + gap), r.max);
                let mut child =
                    ui.new_child(egui::UiBuilder::new().max_rect(left).id_salt("ov_nyquist"));
                panels::nyquist::show(&mut child, session, derived, fill, actions);
                let mut child =
                    ui.new_child(egui::UiBuilder::new().max_rect(top).id_salt("ov_curves"));
                panels::curves::show(&mut child, session, derived, actions);
                let mut child =
                    ui.new_child(egui::UiBuilder::new().max_rect(bottom).id_salt("ov_steps"));
                panels::steps::show(&mut child, session, derived, actions);
                ui.advance_cursor_after_rect(r);
            }
            View::Nyquist => panels::nyquist::show(ui, session, derived, fill, actions),
            View::Curves => panels::curves::show(ui, session, derived, actions),
            View::Steps => panels::steps::show(ui, session, derived, actions),
            View::Family => {
                let r = ui.available_rect_before_wrap();
                let gap = 12.0;
                let left = egui::Rect::from_min_size(
                    r.min,
                    egui::vec2((r.width() * 0.5).floor(), r.height()),
                );
                let right = egui::Rect::from_min_max(egui::pos2(left.max.x + gap, r.min.y), r.max);
                let mut child = ui.new_child(
                    egui::UiBuilder::new()
                        .max_rect(left)
                        .id_salt("family_table_side"),
                );
                panels::family::show(
                    &mut child,
                    session,
                    derived,
                    &mut self.family_editor,
                    actions,
                );
                let mut child = ui.new_child(
                    egui::UiBuilder::new()
                        .max_rect(right)
                        .id_salt("family_ident_side"),
                );
                panels::ident::show(&mut child, &self.ident, actions);
                ui.advance_cursor_after_rect(r);
            }
        }
    }

    fn menu_bar(&self, ui: &mut egui::Ui, actions: &mut Vec<Action>) {
        ui.horizontal_wrapped(|ui| {
            let file = ui.menu_button("File", |ui| {
                let item = |ui: &mut egui::Ui, label: &str, name: &'static str| {
                    let r = ui.button(label);
                    note_rect(name, &r);
                    r.clicked()
                };
                if item(ui, "Open family CSV...", "menu_open_family") {
                    actions.push(Action::PickFamilyCsv);
                }
                if item(ui, "Open session JSON...", "menu_open_session") {
                    actions.push(Action::PickSessionJson);
                }
                if item(ui, "Save session JSON...", "menu_save_session") {
                    actions.push(Action::SaveSessionJson);
                }
                ui.separator();
                if item(ui, "Export view as PNG...", "menu_export_png") {
                    actions.push(Action::ExportViewPng);
                }
                if item(ui, "Export curves as CSV...", "menu_export_curves") {
                    actions.push(Action::ExportCurvesCsv);
                }
                // A share link needs the page's address: the browser build only.
                #[cfg(target_arch = "wasm32")]
                if item(ui, "Copy share link", "menu_copy_link") {
                    actions.push(Action::CopyShareLink);
                }
                ui.separator();
                if item(ui, "Reset session", "menu_reset") {
                    actions.push(Action::ResetSession);
                }
            });
            note_rect("menu_file", &file.response);
            ui.separator();
            for v in View::ALL {
                if ui
                    .selectable_label(self.session.view == v, v.label())
                    .clicked()
                    && self.session.view != v
                {
                    actions.push(Action::SetView(v));
                }
            }
            ui.separator();
            let dark = self.session.theme == ThemeChoice::Dark;
            if ui
                .selectable_label(dark, "Dark")
                .on_hover_text("Light or dark theme.")
                .clicked()
            {
                actions.push(Action::SetTheme(if dark {
                    ThemeChoice::Light
                } else {
                    ThemeChoice::Dark
                }));
            }
            if let Some(e) = &self.error {
                ui.separator();
                ui.colored_label(ui.visuals().error_fg_color, format!("Error: {e}"));
                if ui.small_button("dismiss").clicked() {
                    actions.push(Action::DismissError);
                }
            } else if let Some(s) = &self.status {
                ui.separator();
                ui.label(s);
            }
        });
    }

    /// Applies an action that may need the context (PNG export asks eframe for a screenshot,
    /// the share link goes to the clipboard).
    fn handle(&mut self, ctx: &egui::Context, action: Action) {
        let result = match action {
            Action::ExportViewPng => self.request_png_export(ctx),
            Action::CopyShareLink => self.copy_share_link(ctx),
            other => {
                self.apply(other);
                return;
            }
        };
        if let Err(e) = result {
            self.error = Some(e);
        }
    }

    /// Puts the link of the current state (family, lambda, w, view) on the clipboard.
    fn copy_share_link(&mut self, ctx: &egui::Context) -> Result<(), String> {
        #[cfg(target_arch = "wasm32")]
        {
            let link = crate::web::share_link(&self.session)
                .ok_or("the page's address is not available")?;
            ctx.copy_text(link);
            self.status = Some("Share link copied to the clipboard".into());
            Ok(())
        }
        #[cfg(not(target_arch = "wasm32"))]
        {
            let _ = ctx;
            Err("share links belong to the browser build (the page's address)".into())
        }
    }

    /// Asks eframe for a screenshot of the next frame; its callback crops it to the view,
    /// writes the PNG (native: to the chosen path; browser: as the download view.png) and
    /// reports through [`Self::receive_arrivals`].
    fn request_png_export(&mut self, ctx: &egui::Context) -> Result<(), String> {
        #[cfg(not(target_arch = "wasm32"))]
        let Some(path) = io::pick_save_path("view.png", "PNG", "png") else {
            return Ok(());
        };
        let crop = self.view_rect.map(|r| r * ctx.pixels_per_point());
        let tx = self.arrivals_tx.clone();
        let repaint = ctx.clone();
        ctx.send_viewport_cmd(egui::ViewportCommand::Screenshot(
            egui::ScreenshotCallback::new(move |image| {
                #[cfg(not(target_arch = "wasm32"))]
                let result = io::save_color_image_png(&image, crop, &path)
                    .map(|()| format!("Saved {}", path.display()));
                #[cfg(target_arch = "wasm32")]
                let result = io::color_image_png(&image, crop)
                    .and_then(|png| io::web::download("view.png", "image/png", &png))
                    .map(|()| "Downloaded view.png".to_string());
                let _ = tx.send(io::Arrival::Exported(
                    result.map_err(|e| format!("PNG export: {e}")),
                ));
                repaint.request_repaint();
            }),
        ));
        self.status = Some("Exporting the view as PNG...".into());
        self.png_export_pending = Some(0);
        Ok(())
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

/// Opens the native window (eframe with the wgpu renderer).
#[cfg(not(target_arch = "wasm32"))]
pub fn run_native() -> Result<(), String> {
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
        Box::new(|cc| Ok(Box::new(RobustServoApp::new(cc)))),
    )
    .map_err(|e| format!("cannot open the app window: {e}"))
}
