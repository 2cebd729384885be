//! The app's frames drawn without a window: a [`RenderRequest`] (a session, a view, a size,
//! optionally a lesson step) in, PNG bytes out. The frame is the window's (egui and our wgpu
//! renderers, [`crate::render::offscreen`]) on an offscreen device; the controller plane is
//! drawn with its region computed first (the window's job, run to its end).

use crate::RobustServoApp;
use crate::error::AppError;
use crate::io::PngError;
use crate::panels::Edit;
use crate::render::offscreen::{Offscreen, OffscreenError};
use crate::session::{Session, SessionError, View};
use robust_servo_core::lesson::LessonId;

/// What to draw.
#[derive(Debug, Clone)]
pub struct RenderRequest {
    /// The session drawn (checked whole before anything is drawn).
    pub session: Session,
    /// A lesson step opened first, with its state, highlights and the lesson panel.
    pub lesson_step: Option<LessonStep>,
    /// One view alone, or None for the whole app (beside its design panel).
    pub view: Option<View>,
    pub width_px: u32,
    pub height_px: u32,
}

/// A lesson step to open: its id or 1-based number, in a lesson file or the built-in lesson.
#[derive(Debug, Clone)]
pub struct LessonStep {
    pub step: String,
    /// The lesson file's text and its name for messages (None: the built-in lesson).
    pub file: Option<LessonFile>,
}

/// A lesson file as read.
#[derive(Debug, Clone)]
pub struct LessonFile {
    pub text: String,
    pub name: String,
}

/// A frame drawn.
#[derive(Debug, Clone)]
pub struct Rendered {
    /// The frame as a PNG file.
    pub png: Vec<u8>,
    pub width_px: u32,
    pub height_px: u32,
    /// The adapter that drew it, e.g. "llvmpipe (Vulkan)".
    pub adapter: String,
}

/// Why no frame was drawn.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HeadlessError {
    /// The session is refused.
    #[error(transparent)]
    Session(#[from] SessionError),
    /// The app refused an edit (opening the lesson file or its step).
    #[error(transparent)]
    App(#[from] AppError),
    /// The PNG encoder refused the frame.
    #[error("PNG export: {0}")]
    Png(#[from] PngError),
    /// The offscreen device or its frame.
    #[error(transparent)]
    Render(#[from] OffscreenError),
    #[error("{file}: the lesson was not opened")]
    LessonNotOpened { file: String },
    #[error("the lesson '{0}' is missing")]
    NoLesson(LessonId),
    #[error("lesson '{lesson}' has no step '{step}' (ids: {ids}; or 1 to {steps})")]
    NoStep {
        lesson: LessonId,
        step: String,
        /// The lesson's step ids, comma separated.
        ids: String,
        steps: usize,
    },
}

/// Draws `req`: the session checked, the device made, the lesson step opened, the region
/// computed where the controller plane is drawn, the frame rendered and encoded.
pub fn render(req: &RenderRequest) -> Result<Rendered, HeadlessError> {
    req.session.validate()?;
    let offscreen = Offscreen::new()?;
    let mut app = RobustServoApp::with_session(req.session.clone(), true);
    if let Some(step) = &req.lesson_step {
        open_step(&mut app, step)?;
    }
    if req.view == Some(View::Plane) || (req.view.is_none() && app.session.view == View::Plane) {
        // The app computes the region in a job; a frame written once is drawn with it.
        app.derived.compute_region_now();
    }
    let frame = offscreen.render_app(&mut app, req.view, req.width_px, req.height_px)?;
    let png = crate::io::encode_png(frame.width, frame.height, &frame.rgba)?;
    Ok(Rendered {
        png,
        width_px: frame.width,
        height_px: frame.height,
        adapter: offscreen.adapter_name(),
    })
}

/// Opens a lesson's step in the app (a teacher's file is opened as the app opens it: checked,
/// kept in the session).
fn open_step(app: &mut RobustServoApp, step: &LessonStep) -> Result<(), HeadlessError> {
    let lesson_id = match &step.file {
        None => LessonId::paper(),
        Some(file) => {
            app.open_lesson_json(&file.text, &file.name)?;
            app.session
                .lesson
                .custom
                .as_ref()
                .map(|l| l.id.clone())
                .ok_or_else(|| HeadlessError::LessonNotOpened {
                    file: file.name.clone(),
                })?
        }
    };
    let lesson = app
        .session
        .lesson
        .lesson(&lesson_id)
        .ok_or_else(|| HeadlessError::NoLesson(lesson_id.clone()))?;
    let index = lesson
        .find_step(&step.step)
        .ok_or_else(|| HeadlessError::NoStep {
            lesson: lesson.id.clone(),
            step: step.step.clone(),
            ids: lesson
                .steps
                .iter()
                .map(|s| s.id.as_str())
                .collect::<Vec<_>>()
                .join(", "),
            steps: lesson.steps.len(),
        })?;
    app.edit(Edit::GoToLessonStep {
        lesson_id,
        step: index,
    })?;
    Ok(())
}
