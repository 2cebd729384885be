//! The files the app opens with from the command line: `robust-servo --session S.json
//! --family F.csv --lessons L.json` (any of them). They are read and checked before the
//! window opens ([`StartFiles::read`]: a bad file is refused with its file, line and field),
//! then make the app's first state ([`StartFiles::app`]).
//!
//! Precedence: `--session` replaces the session the app would restore; `--family` then
//! replaces that session's family (lambda and w moved into the family's range, as File > Open
//! family CSV does); `--lessons` then opens the lesson at its first step, which sets the
//! step's state. `--family` and `--lessons` together are refused by the command line (every
//! lesson step sets its own family).

use super::io::{self, FileKind};
use super::session::Session;
use super::{AppError, RobustServoApp};
use std::path::Path;

/// The command line's files, read and checked: the session, and the family's and the
/// lesson's text with their file names.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StartFiles {
    pub session: Option<Session>,
    pub family: Option<(String, String)>,
    pub lesson: Option<(String, String)>,
}

impl StartFiles {
    /// Reads and checks the files: each alone (the error names the file, and the line and
    /// field where the parser found it), then together (the state they make, on the session
    /// file or the default session, must compute).
    pub fn read(
        session: Option<&Path>,
        family: Option<&Path>,
        lessons: Option<&Path>,
    ) -> Result<Self, AppError> {
        let session = session
            .map(|path| -> Result<Session, AppError> {
                let (text, source) = io::read_text_file(FileKind::SessionJson, path)?;
                let session = Session::from_json(&text, &source)?;
                super::derived::Derived::new(&session).map_err(|e| e.in_file(&source))?;
                Ok(session)
            })
            .transpose()?;
        let family = family
            .map(|path| io::read_text_file(FileKind::FamilyCsv, path))
            .transpose()?;
        let lesson = lessons
            .map(|path| io::read_text_file(FileKind::LessonJson, path))
            .transpose()?;
        let files = Self {
            session,
            family,
            lesson,
        };
        let mut app = RobustServoApp::with_session(files.base_session(None), false);
        files.apply(&mut app)?;
        Ok(files)
    }

    /// The session the app starts from: the file's, else the stored one, else the default.
    pub fn base_session(&self, stored: Option<Session>) -> Session {
        self.session.clone().or(stored).unwrap_or_default()
    }

    /// Opens the family, then the lesson, in `app` (each as its File menu action does).
    pub fn apply(&self, app: &mut RobustServoApp) -> Result<(), AppError> {
        if let Some((text, source)) = &self.family {
            app.open_family_csv(text, source)?;
        }
        if let Some((text, source)) = &self.lesson {
            app.open_lesson_json(text, source)?;
        }
        Ok(())
    }

    /// The app of the window (or of a test's harness): [`Self::base_session`] with `stored`,
    /// then [`Self::apply`]. The files were checked on their own session or the default one;
    /// where a stored session refuses them all the same, the error is on the message line
    /// and the stored session is kept.
    pub fn app(&self, cc: &eframe::CreationContext<'_>, stored: Option<Session>) -> RobustServoApp {
        let mut app = RobustServoApp::with_creation_context(cc, self.base_session(stored));
        if let Err(e) = self.apply(&mut app) {
            app.error = Some(e);
        }
        app
    }
}
