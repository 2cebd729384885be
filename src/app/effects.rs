//! Effects: what the user asks for beyond the session. File dialogs and what they read, saves,
//! the PNG export, the share link on the clipboard, the jobs (identification, campaign, the
//! servo's lambda limit) and the message line. None edits the session itself; an opened file
//! becomes an edit ([`RobustServoApp::edit`]).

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
            Effect::SaveSessionJson => {
                let text = self.session.to_json();
                self.save_with_dialog("session.json", "Session JSON", "json", text.into_bytes())
            }
            Effect::ExportCurvesCsv => {
                let text = self.derived.curves_csv();
                self.save_with_dialog("curves.csv", "CSV", "csv", text.into_bytes())
            }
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
        }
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

    #[cfg(not(target_arch = "wasm32"))]
    fn pick_and_open(&mut self, kind: io::FileKind) -> Result<(), AppError> {
        let Some((text, source)) = io::pick_text_file(kind)? else {
            return Ok(());
        };
        self.open_text(kind, text, source)
    }

    /// Opens what a dialog read, by its kind (native dialog or the browser's picker).
    fn open_text(
        &mut self,
        kind: io::FileKind,
        text: String,
        source: String,
    ) -> Result<(), AppError> {
        match kind {
            io::FileKind::FamilyCsv => self.edit(Edit::OpenFamilyCsv { text, source }),
            io::FileKind::SessionJson => self.edit(Edit::OpenSessionJson { text, source }),
            io::FileKind::RecordCsv => self.open_record_csv(&text, &source),
            io::FileKind::LessonJson => self.edit(Edit::OpenLessonJson { text, source }),
        }
    }

    /// The browser's picker answers on a later frame, through [`Self::receive_arrivals`].
    #[cfg(target_arch = "wasm32")]
    fn pick_and_open(&mut self, kind: io::FileKind) -> Result<(), AppError> {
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
                result.map(|message| self.status = Some(message))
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

    #[cfg(not(target_arch = "wasm32"))]
    fn save_with_dialog(
        &mut self,
        name: &str,
        filter: &str,
        ext: &str,
        bytes: Vec<u8>,
    ) -> Result<(), AppError> {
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
    ) -> Result<(), AppError> {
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

    /// Asks eframe for a screenshot of the next frame; its callback crops it to the view,
    /// writes the PNG (native: to the chosen path; browser: as the download view.png) and
    /// reports through [`Self::receive_arrivals`].
    fn request_png_export(&mut self) -> Result<(), AppError> {
        let ctx = self
            .ctx
            .clone()
            .ok_or(AppError::Unavailable("the app has not drawn a frame yet"))?;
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
                let _ = tx.send(io::Arrival::Exported(result));
                repaint.request_repaint();
            }),
        ));
        self.status = Some("Exporting the view as PNG...".into());
        self.png_export_pending = Some(0);
        Ok(())
    }
}
