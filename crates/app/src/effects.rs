//! Effects: what the user asks for beyond the session. File dialogs and what they read, saves,
//! the PNG export, the share link on the clipboard, the jobs (identification, campaign, the
//! servo's lambda limit) and the message line. None edits the session itself; an opened file
//! becomes an edit ([`RobustServoApp::edit`]).

use super::io::{FileKind, PathTask};
use super::panels::{Edit, Effect};
use super::{AppError, RobustServoApp, io, jobs, share};
use eframe::egui;

impl RobustServoApp {
    /// Runs an effect. Those that need the frame's context (the screenshot, the clipboard) use
    /// the last frame's; before the first frame they report that nothing is shown yet.
    pub fn effect(&mut self, effect: Effect) -> Result<(), AppError> {
        match effect {
            Effect::PickFamilyCsv => self.pick_and_open(io::FileKind::FamilyCsv),
            Effect::PickSessionJson => self.pick_and_open(io::FileKind::SessionJson),
            Effect::PickRecordCsv => self.pick_and_open(io::FileKind::RecordCsv),
            Effect::PickLessonJson => self.pick_and_open(io::FileKind::LessonJson),
            Effect::SaveSessionJson => self.save_with_dialog(PathTask::SaveSession),
            Effect::ExportCurvesCsv => self.save_with_dialog(PathTask::ExportCurves),
            Effect::ExportViewPng => self.request_png_export(),
            Effect::CopyShareLink => self.copy_share_link(),
            Effect::OpenRecordCsv { text, source } => self.open_record_csv(&text, &source),
            Effect::RunIdentification => {
                let started = self.ident.start_identification(self.ctx.clone());
                self.job_started(started)
            }
            Effect::RunCampaign => {
                let started = self.ident.start_campaign(self.ctx.clone());
                self.job_started(started)
            }
            Effect::FindServoLimit => {
                let family = self.derived.family().clone();
                let started = self.ident.start_servo_limit(family, self.ctx.clone());
                self.job_started(started)
            }
            Effect::CancelJob => {
                self.ident.cancel();
                Ok(())
            }
            Effect::DismissError => {
                self.error = None;
                Ok(())
            }
            Effect::SubmitPath { task, path } => self.submit_path(task, &path),
            Effect::ClosePathPrompt => {
                self.path_prompt = None;
                Ok(())
            }
        }
    }

    /// What a save writes: its bytes, and the dialog's filter name and extension.
    fn save_bytes(&self, task: PathTask) -> (Vec<u8>, &'static str, &'static str) {
        match task {
            PathTask::ExportCurves => (self.derived.curves_csv().into_bytes(), "CSV", "csv"),
            _ => (self.session.to_json().into_bytes(), "Session JSON", "json"),
        }
    }

    /// Where no dialog could open: the path window for `task`, and the error that says so.
    #[cfg(not(target_arch = "wasm32"))]
    fn no_dialog(&mut self, task: PathTask, reason: String) -> AppError {
        if self.path_prompt.as_ref().is_none_or(|p| p.task != task) {
            self.path_prompt = Some(io::PathPrompt::new(task));
        }
        AppError::NoDialog {
            action: task.action(),
            reason,
        }
    }

    /// Completes a File action with the path typed in the path window. The window closes when
    /// it succeeds; after a failure (reported with the path and the reason) it stays open
    /// with the path as typed.
    fn submit_path(&mut self, task: PathTask, path: &str) -> Result<(), AppError> {
        let path = path.trim();
        if path.is_empty() {
            return Err(AppError::File(format!(
                "{}: the path is empty; type one",
                task.action()
            )));
        }
        self.complete_with_path(task, std::path::Path::new(path))
    }

    #[cfg(not(target_arch = "wasm32"))]
    fn complete_with_path(
        &mut self,
        task: PathTask,
        path: &std::path::Path,
    ) -> Result<(), AppError> {
        match task {
            PathTask::Open(kind) => {
                let (text, source) = io::read_text_file(kind, path)?;
                self.open_text(kind, text, source)?;
            }
            PathTask::SaveSession | PathTask::ExportCurves => {
                let (bytes, _, _) = self.save_bytes(task);
                io::write_file(path, &bytes)?;
                self.status = Some(format!("Saved {}", path.display()));
            }
            // The window closes when the PNG is written (Self::receive).
            PathTask::ExportPng => return self.start_png_export(path.to_path_buf()),
        }
        if self.path_prompt.as_ref().is_some_and(|p| p.task == task) {
            self.path_prompt = None;
        }
        // The message line now says what was done, not an earlier try's error.
        self.error = None;
        Ok(())
    }

    /// The browser has its own picker and downloads; no path is typed there.
    #[cfg(target_arch = "wasm32")]
    fn complete_with_path(
        &mut self,
        _task: PathTask,
        _path: &std::path::Path,
    ) -> Result<(), AppError> {
        Err(AppError::Unavailable(
            "the browser opens and saves files itself",
        ))
    }

    /// A job that started runs from the next frame on (the web's slices run in frames).
    fn job_started(&mut self, started: Result<(), AppError>) -> Result<(), AppError> {
        started?;
        self.status = None;
        if let Some(ctx) = &self.ctx {
            ctx.request_repaint();
        }
        Ok(())
    }

    /// Once per frame: the running job's progress and, when it ended, what it gives (the
    /// servo's lambda limit enters Derived only for the family it was computed for; a
    /// family change while it runs cancels it). The message line says how it ended.
    pub(super) fn poll_jobs(&mut self, ctx: &egui::Context) {
        if self
            .ident
            .servo_limit_family()
            .is_some_and(|f| f != self.derived.family())
        {
            self.ident.cancel_because(jobs::DISCARDED_FAMILY_CHANGED);
        }
        if let Some(finished) = self.ident.poll(ctx) {
            self.status = Some(jobs::apply_finished(finished, &mut self.derived));
        }
        let shown = self.session.view == crate::session::View::Plane;
        if let Some(message) =
            jobs::drive_region(&mut self.region_jobs, &mut self.derived, shown, ctx)
        {
            self.status = Some(message);
        }
    }

    /// Opens a record CSV's text (t,r,u,y); on error the state is kept.
    pub fn open_record_csv(&mut self, text: &str, source: &str) -> Result<(), AppError> {
        if self.ident.busy() {
            return Err(AppError::Unavailable("a job is running: cancel it first"));
        }
        let record = jobs::parse_record_csv(text, source)?;
        self.ident.record = Some(record);
        self.ident.identification = None;
        self.status = Some(format!("Opened {source}"));
        Ok(())
    }

    /// The dialog's file, read and opened; where no dialog opens, the path window.
    #[cfg(not(target_arch = "wasm32"))]
    fn pick_and_open(&mut self, kind: FileKind) -> Result<(), AppError> {
        match io::pick_open_path(&self.file_dialogs, kind) {
            Ok(Some(path)) => {
                let (text, source) = io::read_text_file(kind, &path)?;
                self.open_text(kind, text, source)
            }
            Ok(None) => Ok(()),
            Err(reason) => Err(self.no_dialog(PathTask::Open(kind), reason)),
        }
    }

    /// Opens what a dialog read, by its kind (native dialog or the browser's picker).
    fn open_text(&mut self, kind: FileKind, text: String, source: String) -> Result<(), AppError> {
        match kind {
            FileKind::FamilyCsv => self.edit(Edit::OpenFamilyCsv { text, source }),
            FileKind::SessionJson => self.edit(Edit::OpenSessionJson { text, source }),
            FileKind::RecordCsv => self.open_record_csv(&text, &source),
            FileKind::LessonJson => self.edit(Edit::OpenLessonJson { text, source }),
        }
    }

    /// The browser's picker answers on a later frame, through [`Self::receive_arrivals`].
    #[cfg(target_arch = "wasm32")]
    fn pick_and_open(&mut self, kind: FileKind) -> Result<(), AppError> {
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
                text.and_then(|text| self.open_text(kind, text, source))
            }
            io::Arrival::Exported(result) => {
                self.png_export_pending = None;
                // A typed path's window closes once its PNG is written (else it stays, with
                // the path, for another try).
                if result.is_ok()
                    && self
                        .path_prompt
                        .as_ref()
                        .is_some_and(|p| p.task == PathTask::ExportPng)
                {
                    self.path_prompt = None;
                }
                result.map(|message| {
                    self.error = None;
                    self.status = Some(message);
                })
            }
        };
        if let Err(e) = result {
            self.error = Some(e);
        }
    }

    pub(super) fn receive_arrivals(&mut self) {
        while let Ok(arrival) = self.arrivals_rx.try_recv() {
            self.receive(arrival);
        }
    }

    /// Asks where to save and writes; where no dialog opens, the path window.
    #[cfg(not(target_arch = "wasm32"))]
    fn save_with_dialog(&mut self, task: PathTask) -> Result<(), AppError> {
        let (bytes, filter, ext) = self.save_bytes(task);
        match io::pick_save_path(&self.file_dialogs, task.default_name(), filter, ext) {
            Ok(Some(path)) => {
                io::write_file(&path, &bytes)?;
                self.status = Some(format!("Saved {}", path.display()));
                Ok(())
            }
            Ok(None) => Ok(()),
            Err(reason) => Err(self.no_dialog(task, reason)),
        }
    }

    /// In the browser: a download.
    #[cfg(target_arch = "wasm32")]
    fn save_with_dialog(&mut self, task: PathTask) -> Result<(), AppError> {
        let (bytes, _, ext) = self.save_bytes(task);
        let name = task.default_name();
        let mime = match ext {
            "json" => "application/json",
            "csv" => "text/csv",
            _ => "application/octet-stream",
        };
        io::web::download(name, mime, &bytes)?;
        self.status = Some(format!("Downloaded {name}"));
        Ok(())
    }

    /// The link that restores the current state (family, lambda, w, view) in the shell's
    /// page, where the shell gave its address.
    pub fn share_link(&self) -> Option<String> {
        let base = self.platform.share_base_url.as_deref()?;
        let fragment = share::encode(&share::ShareState::from_session(&self.session));
        Some(format!("{base}#{fragment}"))
    }

    /// Puts the share link on the clipboard.
    fn copy_share_link(&mut self) -> Result<(), AppError> {
        let link = self.share_link().ok_or(AppError::Unavailable(
            "share links need the page's address (the browser build)",
        ))?;
        let ctx = self
            .ctx
            .as_ref()
            .ok_or(AppError::Unavailable("the app has not drawn a frame yet"))?;
        ctx.copy_text(link);
        self.status = Some("Share link copied to the clipboard".into());
        Ok(())
    }

    /// Native: asks where to save the PNG (the path window where no dialog opens), then
    /// [`Self::start_png_export`].
    #[cfg(not(target_arch = "wasm32"))]
    fn request_png_export(&mut self) -> Result<(), AppError> {
        if self.ctx.is_none() {
            return Err(AppError::Unavailable("the app has not drawn a frame yet"));
        }
        match io::pick_save_path(&self.file_dialogs, "view.png", "PNG", "png") {
            Ok(Some(path)) => self.start_png_export(path),
            Ok(None) => Ok(()),
            Err(reason) => Err(self.no_dialog(PathTask::ExportPng, reason)),
        }
    }

    /// Browser: the PNG becomes the download view.png.
    #[cfg(target_arch = "wasm32")]
    fn request_png_export(&mut self) -> Result<(), AppError> {
        self.start_png_export(std::path::PathBuf::from("view.png"))
    }

    /// Asks eframe for a screenshot of the next frame; its callback crops it to the view,
    /// writes the PNG (native: to `path`; browser: as the download view.png) and reports
    /// through [`Self::receive_arrivals`].
    fn start_png_export(&mut self, path: std::path::PathBuf) -> Result<(), AppError> {
        let ctx = self
            .ctx
            .clone()
            .ok_or(AppError::Unavailable("the app has not drawn a frame yet"))?;
        let crop = self.view_rect.map(|r| r * ctx.pixels_per_point());
        let tx = self.arrivals_tx.clone();
        let repaint = ctx.clone();
        let target = path.display().to_string();
        ctx.send_viewport_cmd(egui::ViewportCommand::Screenshot(
            egui::ScreenshotCallback::new(move |image| {
                #[cfg(not(target_arch = "wasm32"))]
                let result = io::save_color_image_png(&image, crop, &path)
                    .map(|()| format!("Saved {}", path.display()));
                #[cfg(target_arch = "wasm32")]
                let result = io::color_image_png(&image, crop)
                    .map_err(AppError::from)
                    .and_then(|png| io::web::download("view.png", "image/png", &png))
                    .map(|()| "Downloaded view.png".to_string());
                let _ = tx.send(io::Arrival::Exported(
                    result.map_err(|e| png_error_for(&path, e)),
                ));
                repaint.request_repaint();
            }),
        ));
        self.status = Some(format!("Exporting the view as PNG to {target}..."));
        self.png_export_pending = Some((0, target));
        Ok(())
    }
}

/// A PNG export's error, naming its file where the error itself does not.
fn png_error_for(path: &std::path::Path, e: AppError) -> AppError {
    match e {
        AppError::Png(error) => AppError::PngFile {
            file: path.display().to_string(),
            error,
        },
        other => other,
    }
}
