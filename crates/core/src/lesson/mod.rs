//! Lessons: a guided path through the paper, as data a teacher can write.
//!
//! A lesson is a JSON file (schema in README.md, "Lessons"): an id, a title and steps. Each
//! step has an id, a title, the paper's section, a short text with at most one equation, the
//! state it sets (lambda, w, the view, the layers shown, the step amplitudes and a family if
//! it is not Table 2), what it highlights on the real views, and optionally a task with its
//! check. The built-in lesson ([`builtin_lessons`], `assets/lessons/paper.json`) follows the
//! paper from the rig (Section 2.1) to what happens below lambda_min (CDT).
//!
//! This module is the library's part; it draws nothing:
//! * `schema`: the lesson file's types, which refuse what a lesson may not hold as serde
//!   reads them, so that an error carries serde_json's line and column where the refused
//!   value ends (`checked`: how; `text`: the ids and texts within their limits);
//! * `tasks`: the tasks' checks ([`Task::check`]) against plain facts ([`TaskFacts`]) that
//!   the caller takes from the analysis (the app from its derived results);
//! * here: the stated limits, the built-in lessons, and reading a teacher's file.
//!
//! Tasks:
//! * `lambda_limit`: lambda within `tolerance` (relative) above lambda_min of a test, with the
//!   test holding (the disk test |T0| l < 1, Eq. 21; or CDT k_N < 1, Eq. 22);
//! * `omega_peak`: w within `tolerance` of the frequency where k_N or |T0| l peaks at the
//!   current lambda;
//! * `cpr_edge`: which kind of edge (K, tau or theta) attains the critical perturbation radius
//!   rho_c at a given w (the Appendix);
//! * `largest_spread`: which parameter varies most over the family, relative to its nominal
//!   ((max - min) / nominal, Eqs. 6 and 11);
//! * `robust_kp`: a design point of the controller plane, robust by CDT, whose Kp exceeds
//!   `ratio` times the largest robust Kp of the IMC-PD line (Kc = 1/(lambda_min K0) at
//!   lambda_min of CDT, Eq. 18): the line Td = tau0 is one ray of the plane, and the box's
//!   robust region reaches further along others.

mod checked;
mod schema;
mod tasks;
mod text;

pub use schema::{
    Highlight, Layers, Lesson, LessonTest, PeakCurve, Step, StepState, Steps, Task, TaskKind, View,
};
pub use tasks::{TaskFacts, TaskOutcome, cpr_edge_kind, largest_spread, task_omega_rad_s};
pub use text::{
    Equation, LessonId, LessonTitle, Prompt, Section, StepId, StepText, StepTitle, Text, TextError,
    TextRule, rules,
};

use std::sync::OnceLock;

/// The id of the built-in lesson of the paper (`assets/lessons/paper.json`).
pub const PAPER_LESSON_ID: &str = "paper";

/// The shipped lessons' sources (file name, text).
const BUILTIN_SOURCES: &[(&str, &str)] = &[(
    "assets/lessons/paper.json",
    include_str!("../../../../assets/lessons/paper.json"),
)];

// The stated limits of a lesson file (README.md, "Lessons in the app"): every string of a
// lesson is drawn in the lesson panel and listed by the CLI, and each character costs the
// text layout memory, so a file past them is refused with the limit and its actual size
// rather than opened. They leave ample room for a class's lesson: the built-in one uses a
// tenth of each or less.

/// Largest lesson file accepted, bytes (1 MiB).
pub const MAX_FILE_BYTES: usize = 1 << 20;
/// Longest lesson title and step title, characters.
pub const MAX_TITLE_CHARS: usize = 120;
/// Longest step section (e.g. "2.2.2.1, Fig. 5"), characters.
pub const MAX_SECTION_CHARS: usize = 40;
/// Longest step text accepted, characters ("a few sentences").
pub const MAX_TEXT_CHARS: usize = 1200;
/// Longest step equation, characters (one line).
pub const MAX_EQUATION_CHARS: usize = 200;
/// Longest task prompt, characters.
pub const MAX_PROMPT_CHARS: usize = 400;
/// Most steps in a lesson.
pub const MAX_STEPS: usize = 100;
/// Most members of a step's family.
pub const MAX_FAMILY_MEMBERS: usize = 1000;
/// Longest label of a member of a step's family, characters.
pub const MAX_LABEL_CHARS: usize = 60;

/// The ids of the built-in lessons, which a teacher's lesson may not take (a link's
/// `lesson=paper` must always mean the built-in one).
pub const RESERVED_LESSON_IDS: &[&str] = &[PAPER_LESSON_ID];

/// Why a lesson file is refused (the current lesson is kept).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LessonError {
    /// The file cannot be read or is not UTF-8 text.
    #[error(transparent)]
    Read(#[from] crate::model::CsvInputError),
    /// The file is larger than [`MAX_FILE_BYTES`].
    #[error(
        "{source_name}: the file is {bytes} bytes; a lesson file is at most {max} bytes (1 MiB)",
        max = MAX_FILE_BYTES
    )]
    TooLarge { source_name: String, bytes: u64 },
    /// The text is not JSON (or ends early).
    #[error("{source_name}: line {line}, column {column}: {message}")]
    Syntax {
        source_name: String,
        line: usize,
        column: usize,
        message: String,
    },
    /// It is JSON, but a field is not in the schema or a value is refused. `line` and
    /// `column` are serde_json's: for an unknown field, its name's closing quote; for a value
    /// this module refuses, the value's last character (a string's closing quote, an object's
    /// `}`; for an empty list of steps, its `]`). The message names the field.
    #[error("{source_name}: line {line}, column {column}: {message}")]
    Invalid {
        source_name: String,
        line: usize,
        column: usize,
        message: String,
    },
}

impl LessonError {
    fn from_json(e: serde_json::Error, source_name: &str) -> Self {
        let (source_name, line, column) = (source_name.to_string(), e.line(), e.column());
        let message = strip_position(&e.to_string());
        match e.classify() {
            serde_json::error::Category::Data => LessonError::Invalid {
                source_name,
                line,
                column,
                message,
            },
            _ => LessonError::Syntax {
                source_name,
                line,
                column,
                message,
            },
        }
    }
}

/// The lessons shipped in the binary (and the .wasm).
pub fn builtin_lessons() -> &'static [Lesson] {
    static LESSONS: OnceLock<Vec<Lesson>> = OnceLock::new();
    LESSONS.get_or_init(|| {
        BUILTIN_SOURCES
            .iter()
            .map(|(name, text)| {
                // A shipped lesson that does not load is a programming error, caught by the
                // tests (tests/cli/lessons.rs loads every one).
                Lesson::parse_builtin(text, name).unwrap_or_else(|e| panic!("{e}"))
            })
            .collect()
    })
}

/// A built-in lesson by id.
pub fn builtin(id: &str) -> Option<&'static Lesson> {
    builtin_lessons().iter().find(|l| l.id == id)
}

/// Reads a teacher's lesson file as text (UTF-8, a byte-order mark dropped), refusing one
/// larger than [`MAX_FILE_BYTES`] before reading it; returns the text and the file's name.
pub fn read_lesson_file(path: &std::path::Path) -> Result<(String, String), LessonError> {
    let source_name = path.display().to_string();
    if let Ok(meta) = std::fs::metadata(path)
        && meta.len() > MAX_FILE_BYTES as u64
    {
        return Err(LessonError::TooLarge {
            source_name,
            bytes: meta.len(),
        });
    }
    Ok(crate::model::read_input_file(path)?)
}

impl Lesson {
    /// Reads and checks a teacher's lesson file's text; `source_name` names it in errors.
    /// Past a stated limit (`MAX_*`), or with a built-in id ([`RESERVED_LESSON_IDS`]), it is
    /// refused.
    pub fn from_json(text: &str, source_name: &str) -> Result<Self, LessonError> {
        if text.len() > MAX_FILE_BYTES {
            return Err(LessonError::TooLarge {
                source_name: source_name.to_string(),
                bytes: text.len() as u64,
            });
        }
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        serde_json::from_str(text).map_err(|e| LessonError::from_json(e, source_name))
    }

    /// Reads and checks a teacher's lesson file ([`read_lesson_file`], [`Lesson::from_json`]).
    pub fn from_path(path: &std::path::Path) -> Result<Self, LessonError> {
        let (text, name) = read_lesson_file(path)?;
        Self::from_json(&text, &name)
    }

    /// Reads a shipped lesson, whose id may be reserved.
    fn parse_builtin(text: &str, source_name: &str) -> Result<Self, LessonError> {
        let raw: schema::BuiltinLesson =
            serde_json::from_str(text).map_err(|e| LessonError::from_json(e, source_name))?;
        Ok(raw.into())
    }

    /// The step with an id, or the 1-based step number (as written in links and the CLI).
    pub fn find_step(&self, id_or_number: &str) -> Option<usize> {
        if let Some(i) = self.steps.iter().position(|s| s.id == id_or_number) {
            return Some(i);
        }
        let n: usize = id_or_number.parse().ok()?;
        (1..=self.steps.len()).contains(&n).then(|| n - 1)
    }
}

/// serde_json's message without its own " at line L column C" (the error carries them).
fn strip_position(message: &str) -> String {
    match message.rfind(" at line ") {
        Some(i) => message[..i].to_string(),
        None => message.to_string(),
    }
}
