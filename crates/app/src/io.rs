//! The code behind the file dialogs: parsing what was opened, writing what is saved. The
//! dialogs themselves are thin wrappers, kept out of the tests (they need a desktop portal or a
//! user's click):
//!
//! * native: rfd's blocking dialogs ([`pick_open_path`], [`pick_save_path`]), which tell a
//!   cancel from a dialog that could not open ([`missing_dialog`], [`no_dialog_reason`]); where
//!   none opens, the app asks for the path in a window ([`PathPrompt`]) and does the same;
//! * browser ([`web`]): rfd's asynchronous file picker (`<input type="file">`), whose result
//!   arrives on a later frame as an [`Arrival`], and saving as a download.

use super::AppError;
use eframe::egui;
use robust_servo_core::model::Family;

/// What a file dialog opens.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileKind {
    FamilyCsv,
    SessionJson,
    RecordCsv,
    LessonJson,
}

impl FileKind {
    /// The dialog's filter: a name and the extensions.
    pub fn filter(self) -> (&'static str, &'static [&'static str]) {
        match self {
            FileKind::FamilyCsv => ("Family CSV", &["csv"]),
            FileKind::SessionJson => ("Session JSON", &["json"]),
            FileKind::RecordCsv => ("Record CSV (t,r,u,y)", &["csv"]),
            FileKind::LessonJson => ("Lesson JSON", &["json"]),
        }
    }
}

/// What an asynchronous dialog or export reports on a later frame (the browser's file picker,
/// PNG export: eframe hands the screenshot over after the frame).
#[derive(Debug, Clone, PartialEq)]
pub enum Arrival {
    /// A picked file: its name and its text, or why it could not be read.
    Opened {
        kind: FileKind,
        source: String,
        text: Result<String, AppError>,
    },
    /// An export finished: what to tell the user, or the error.
    Exported(Result<String, AppError>),
}

/// A file's bytes as text, as the CLI reads its files ([`robust_servo_core::model::decode_input_text`]:
/// UTF-8, a leading byte-order mark dropped; the error names the file and the offending byte).
pub fn text_from_bytes(bytes: Vec<u8>, source: &str) -> Result<String, AppError> {
    Ok(robust_servo_core::model::decode_input_text(bytes, source)?)
}

/// Parses a family CSV (label,K,tau,theta[,amplitude_rev]); `source` names it in errors.
pub fn parse_family_csv(text: &str, source: &str) -> Result<Family, AppError> {
    Ok(Family::from_csv_str(text, source)?)
}

/// Why no PNG was made.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PngError {
    /// The encoder refused the image; the image crate's message (its error is neither `Clone`
    /// nor `PartialEq`, which the app's errors are).
    #[error("encoding failed: {0}")]
    Encode(String),
    /// The crop holds no pixel of the screenshot.
    #[error("nothing to export")]
    NothingToExport,
    /// The screenshot requested for an export did not arrive.
    #[error("the renderer gave no screenshot")]
    NoScreenshot,
}

/// Encodes an RGBA8 image as PNG bytes.
pub fn encode_png(width: u32, height: u32, rgba: &[u8]) -> Result<Vec<u8>, PngError> {
    use image::ImageEncoder as _;
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new(&mut out)
        .write_image(rgba, width, height, image::ExtendedColorType::Rgba8)
        .map_err(|e| PngError::Encode(e.to_string()))?;
    Ok(out)
}

/// Encodes an egui screenshot as PNG, cropped to `crop` (pixels, clipped to the image) when
/// given.
pub fn color_image_png(
    image: &egui::ColorImage,
    crop: Option<egui::Rect>,
) -> Result<Vec<u8>, PngError> {
    let [w, h] = image.size;
    let (x0, y0, x1, y1) = match crop {
        Some(r) => (
            (r.min.x.max(0.0) as usize).min(w),
            (r.min.y.max(0.0) as usize).min(h),
            (r.max.x.max(0.0) as usize).min(w),
            (r.max.y.max(0.0) as usize).min(h),
        ),
        None => (0, 0, w, h),
    };
    if x1 <= x0 || y1 <= y0 {
        return Err(PngError::NothingToExport);
    }
    let mut rgba = Vec::with_capacity((x1 - x0) * (y1 - y0) * 4);
    for y in y0..y1 {
        for x in x0..x1 {
            rgba.extend_from_slice(&image.pixels[y * w + x].to_srgba_unmultiplied());
        }
    }
    encode_png((x1 - x0) as u32, (y1 - y0) as u32, &rgba)
}

/// Saves an egui screenshot as PNG, cropped to `crop` (pixels) when given.
pub fn save_color_image_png(
    image: &egui::ColorImage,
    crop: Option<egui::Rect>,
    path: &std::path::Path,
) -> Result<(), AppError> {
    let png = color_image_png(image, crop)?;
    std::fs::write(path, png).map_err(|e| cannot_write(path, &e))
}

fn cannot_write(path: &std::path::Path, e: &std::io::Error) -> AppError {
    AppError::File(format!("{}: cannot write: {e}", path.display()))
}

/// What a typed path completes where no file dialog can open: the File menu's actions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PathTask {
    Open(FileKind),
    SaveSession,
    ExportCurves,
    ExportPng,
}

impl PathTask {
    /// The File menu's name of the action (the path window's title, the error's subject).
    pub fn action(self) -> &'static str {
        match self {
            PathTask::Open(FileKind::FamilyCsv) => "Open family CSV",
            PathTask::Open(FileKind::SessionJson) => "Open session JSON",
            PathTask::Open(FileKind::RecordCsv) => "Open record CSV",
            PathTask::Open(FileKind::LessonJson) => "Open lesson",
            PathTask::SaveSession => "Save session JSON",
            PathTask::ExportCurves => "Export curves as CSV",
            PathTask::ExportPng => "Export view as PNG",
        }
    }

    /// The window's button.
    pub fn button(self) -> &'static str {
        match self {
            PathTask::Open(_) => "Open",
            PathTask::SaveSession | PathTask::ExportCurves => "Save",
            PathTask::ExportPng => "Export",
        }
    }

    /// The file name a save starts with (empty for an open).
    pub fn default_name(self) -> &'static str {
        match self {
            PathTask::Open(_) => "",
            PathTask::SaveSession => "session.json",
            PathTask::ExportCurves => "curves.csv",
            PathTask::ExportPng => "view.png",
        }
    }
}

/// The path window: the action it completes and the path typed so far (kept after a
/// failure, so that a typo is corrected rather than typed again).
#[derive(Debug, Clone, PartialEq)]
pub struct PathPrompt {
    pub task: PathTask,
    pub text: String,
}

impl PathPrompt {
    pub fn new(task: PathTask) -> Self {
        Self {
            task,
            text: task.default_name().to_string(),
        }
    }
}

/// How the native app asks for a path: the platform's dialogs (rfd), or none (the path
/// window only, with the reason given on the message line).
#[derive(Debug, Clone, PartialEq, Default)]
pub enum FileDialogs {
    #[default]
    Native,
    Unavailable(String),
}

/// A file read from a typed or picked path: its text and its name (the path), or the error
/// naming the path and why.
#[cfg(not(target_arch = "wasm32"))]
pub fn read_text_file(
    kind: FileKind,
    path: &std::path::Path,
) -> Result<(String, String), AppError> {
    match kind {
        FileKind::LessonJson => robust_servo_core::lesson::read_lesson_file(path)
            .map_err(|e| AppError::from(crate::session::SessionError::from(e))),
        _ => Ok(robust_servo_core::model::read_input_file(path)?),
    }
}

/// Writes bytes to a path; the error names the path and the system's reason.
#[cfg(not(target_arch = "wasm32"))]
pub fn write_file(path: &std::path::Path, bytes: &[u8]) -> Result<(), AppError> {
    std::fs::write(path, bytes).map_err(|e| cannot_write(path, &e))
}

/// Asks for a file to open: Ok(None) when cancelled, Err(reason) when no dialog could open.
#[cfg(not(target_arch = "wasm32"))]
pub fn pick_open_path(
    dialogs: &FileDialogs,
    kind: FileKind,
) -> Result<Option<std::path::PathBuf>, String> {
    let (name, extensions) = kind.filter();
    run_dialog(dialogs, || {
        rfd::FileDialog::new()
            .add_filter(name, extensions)
            .pick_file()
    })
}

/// Asks where to save: Ok(None) when cancelled, Err(reason) when no dialog could open.
#[cfg(not(target_arch = "wasm32"))]
pub fn pick_save_path(
    dialogs: &FileDialogs,
    name: &str,
    filter: &str,
    ext: &str,
) -> Result<Option<std::path::PathBuf>, String> {
    run_dialog(dialogs, || {
        rfd::FileDialog::new()
            .set_file_name(name)
            .add_filter(filter, &[ext])
            .save_file()
    })
}

/// Runs one of rfd's blocking dialogs and tells a cancel from a dialog that never opened.
///
/// rfd answers None for both. Before it is asked, [`missing_dialog`] refuses where neither of
/// its two ways can work on this system; after a None, the records rfd logged during the call
/// ([`dialog_log`]) tell whether its last resort, zenity, failed to run.
#[cfg(not(target_arch = "wasm32"))]
fn run_dialog(
    dialogs: &FileDialogs,
    dialog: impl FnOnce() -> Option<std::path::PathBuf>,
) -> Result<Option<std::path::PathBuf>, String> {
    if let FileDialogs::Unavailable(reason) = dialogs {
        return Err(reason.clone());
    }
    if let Some(reason) = missing_dialog(&SystemDialogEnv::current()) {
        return Err(reason);
    }
    dialog_log::start();
    let picked = dialog();
    let records = dialog_log::finish();
    match picked {
        Some(path) => Ok(Some(path)),
        None => match no_dialog_reason(&records) {
            Some(reason) => Err(reason),
            None => Ok(None),
        },
    }
}

/// What decides whether rfd can open a dialog on a Linux or BSD desktop: its xdg portal
/// needs a D-Bus session bus, its fallback the `zenity` program.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SystemDialogEnv {
    /// `PATH`.
    pub path: Option<std::ffi::OsString>,
    /// `DBUS_SESSION_BUS_ADDRESS`.
    pub bus_address: Option<std::ffi::OsString>,
    /// `XDG_RUNTIME_DIR` (where the session bus's socket `bus` lives when no address is set).
    pub runtime_dir: Option<std::ffi::OsString>,
}

impl SystemDialogEnv {
    pub fn current() -> Self {
        Self {
            path: std::env::var_os("PATH"),
            bus_address: std::env::var_os("DBUS_SESSION_BUS_ADDRESS"),
            runtime_dir: std::env::var_os("XDG_RUNTIME_DIR"),
        }
    }
}

/// Why no dialog can open here, or None where one may: on Linux and the BSDs, no session bus
/// (no address, no `$XDG_RUNTIME_DIR/bus`) for the portal and no `zenity` on the `PATH`.
/// Elsewhere (Windows, macOS) the system's own dialogs are always there.
pub fn missing_dialog(env: &SystemDialogEnv) -> Option<String> {
    if !cfg!(all(
        unix,
        not(target_os = "macos"),
        not(target_arch = "wasm32")
    )) {
        return None;
    }
    let nonempty = |v: &Option<std::ffi::OsString>| v.as_ref().filter(|v| !v.is_empty()).cloned();
    let bus = nonempty(&env.bus_address).is_some()
        || nonempty(&env.runtime_dir)
            .is_some_and(|dir| std::path::Path::new(&dir).join("bus").exists());
    let zenity = nonempty(&env.path)
        .is_some_and(|path| std::env::split_paths(&path).any(|dir| dir.join("zenity").is_file()));
    (!bus && !zenity).then(|| {
        "no D-Bus session bus for the desktop portal, and no zenity on the PATH".to_string()
    })
}

/// The reason no dialog opened, from what rfd logged during a dialog that gave no path; None
/// when it was cancelled. rfd (0.18) logs an error "Failed to ... with zenity: ERROR" when its
/// portal gave no answer and its zenity fallback could not run either; the portal's own
/// errors before it ("Failed to connect to session bus: ...") are part of the reason.
pub fn no_dialog_reason(records: &[(log::Level, String)]) -> Option<String> {
    let errors: Vec<&str> = records
        .iter()
        .filter(|(level, _)| *level == log::Level::Error)
        .map(|(_, message)| message.as_str())
        .collect();
    errors
        .iter()
        .any(|m| m.contains("with zenity"))
        .then(|| errors.join("; "))
}

/// rfd's log records while a dialog runs: the one signal it gives that its dialog never
/// opened. The app installs this logger ([`dialog_log::install`]) when it opens its window;
/// it keeps rfd's warnings and errors during a dialog and drops every other record (as no
/// logger did before it).
#[cfg(not(target_arch = "wasm32"))]
pub mod dialog_log {
    use std::sync::Mutex;

    /// The records of the dialog running now (Some while one runs).
    static RECORDS: Mutex<Option<Vec<(log::Level, String)>>> = Mutex::new(None);

    struct DialogLog;

    impl log::Log for DialogLog {
        fn enabled(&self, metadata: &log::Metadata<'_>) -> bool {
            metadata.level() <= log::Level::Warn && metadata.target().starts_with("rfd")
        }

        fn log(&self, record: &log::Record<'_>) {
            if !self.enabled(record.metadata()) {
                return;
            }
            if let Ok(mut records) = RECORDS.lock()
                && let Some(records) = records.as_mut()
            {
                records.push((record.level(), record.args().to_string()));
            }
        }

        fn flush(&self) {}
    }

    /// Installs the logger; false where the process already has another one (then only
    /// [`super::missing_dialog`] tells that no dialog can open).
    pub fn install() -> bool {
        static LOGGER: DialogLog = DialogLog;
        let installed = log::set_logger(&LOGGER).is_ok();
        if installed {
            log::set_max_level(log::LevelFilter::Warn);
        }
        installed
    }

    /// A dialog starts: records are kept from now.
    pub(super) fn start() {
        if let Ok(mut records) = RECORDS.lock() {
            *records = Some(Vec::new());
        }
    }

    /// The dialog ended: what rfd logged during it.
    pub(super) fn finish() -> Vec<(log::Level, String)> {
        RECORDS
            .lock()
            .ok()
            .and_then(|mut records| records.take())
            .unwrap_or_default()
    }
}

/// The browser's side of the dialogs.
#[cfg(target_arch = "wasm32")]
pub mod web {
    use super::{AppError, Arrival, FileKind, text_from_bytes};
    use wasm_bindgen::JsCast;

    /// Opens the browser's file picker (rfd's `<input type="file">`; straight away while the
    /// click that asked for it still counts as user activation, else behind rfd's small
    /// "choose a file" overlay). `done` gets the file on a later frame; nothing when cancelled.
    pub fn pick_text_file(kind: FileKind, done: impl FnOnce(Arrival) + 'static) {
        let (name, extensions) = kind.filter();
        let dialog = rfd::AsyncFileDialog::new()
            .set_title(name)
            .add_filter(name, extensions);
        wasm_bindgen_futures::spawn_local(async move {
            let Some(handle) = dialog.pick_file().await else {
                return;
            };
            let source = handle.file_name();
            let text = text_from_bytes(handle.read().await, &source);
            done(Arrival::Opened { kind, source, text });
        });
    }

    /// Saves `bytes` as the download `name` (the browser's own save: its downloads folder, or
    /// a dialog where the user asked for one).
    ///
    /// Written here rather than with rfd: rfd's web save shows an overlay with a link that
    /// must be clicked a second time, where a download needs no dialog at all.
    pub fn download(name: &str, mime: &str, bytes: &[u8]) -> Result<(), AppError> {
        let fail = |what: &str| AppError::File(format!("cannot download {name}: {what}"));
        let window = web_sys::window().ok_or_else(|| fail("no window"))?;
        let document = window.document().ok_or_else(|| fail("no document"))?;
        let parts = js_sys::Array::of1(&js_sys::Uint8Array::from(bytes).into());
        let options = web_sys::BlobPropertyBag::new();
        options.set_type(mime);
        let blob = web_sys::Blob::new_with_u8_array_sequence_and_options(&parts, &options)
            .map_err(|_| fail("the browser refused the data"))?;
        let url =
            web_sys::Url::create_object_url_with_blob(&blob).map_err(|_| fail("no object URL"))?;
        let anchor = document
            .create_element("a")
            .map_err(|_| fail("no link element"))?
            .dyn_into::<web_sys::HtmlAnchorElement>()
            .map_err(|_| fail("no link element"))?;
        anchor.set_href(&url);
        anchor.set_download(name);
        anchor.click();
        // The download has started from the URL; it can go once this task ends.
        let revoke = wasm_bindgen::closure::Closure::once_into_js(move || {
            let _ = web_sys::Url::revoke_object_url(&url);
        });
        let _ = window
            .set_timeout_with_callback_and_timeout_and_arguments_0(revoke.unchecked_ref(), 10_000);
        Ok(())
    }
}
