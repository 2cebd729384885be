//! The app's one error type: what went wrong with a user's file, link, edit or export.
//!
//! Every fallible app function returns [`AppError`]. The app shows it on the message line and
//! keeps the state it had ([`crate::RobustServoApp::error`]); nothing is lost. Library
//! errors are wrapped as they are ([`ModelError`], [`IdentError`], ...), so the message names
//! the file, line and field where the library found the problem.

use crate::io::PngError;
use crate::session::SessionError;
use robust_servo_core::analysis::AnalysisError;
use robust_servo_core::ident::IdentError;
use robust_servo_core::model::{CsvInputError, ModelError};
use robust_servo_core::sim::SimError;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AppError {
    #[error(transparent)]
    Session(#[from] SessionError),
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error(transparent)]
    Analysis(#[from] AnalysisError),
    #[error(transparent)]
    Ident(#[from] IdentError),
    #[error(transparent)]
    Sim(#[from] SimError),
    /// A file that is not text (the file and the offending byte named).
    #[error(transparent)]
    Input(#[from] CsvInputError),
    /// A library error found in a named file (the library's own message lacks the file).
    #[error("{file}: {error}")]
    InFile { file: String, error: Box<AppError> },
    /// A share link that does not decode (the fragment's key or value named).
    #[error("{0}")]
    Link(String),
    /// Reading or writing a file, or a dialog of the platform.
    #[error("{0}")]
    File(String),
    /// A PNG export that produced nothing.
    #[error("PNG export: {0}")]
    Png(#[from] PngError),
    /// A PNG export to a file that produced nothing.
    #[error("PNG export: {file}: {error}")]
    PngFile { file: String, error: PngError },
    /// No file dialog could open (no desktop portal, no zenity): the app shows a path field
    /// for the action instead.
    #[error("{action}: no file dialog could open ({reason}); type the path in the window")]
    NoDialog {
        action: &'static str,
        reason: String,
    },
    /// A form field of a panel that does not parse (the field and its text named).
    #[error("{field} `{text}` is not {expected}")]
    BadField {
        field: String,
        text: String,
        expected: &'static str,
    },
    /// An action that needs something not there yet or not here (a record, a campaign, the
    /// page's address): the sentence says what.
    #[error("{0}")]
    Unavailable(&'static str),
    /// A background job could not start.
    #[error("cannot start the worker: {0}")]
    Worker(String),
}

impl AppError {
    /// This error, found in `file`.
    pub fn in_file(self, file: &str) -> Self {
        AppError::InFile {
            file: file.to_string(),
            error: Box::new(self),
        }
    }
}
