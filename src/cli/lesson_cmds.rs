//! `robust-servo lessons`: the steps of a lesson (the built-in one, or a teacher's file), so
//! that a script can check a lesson file before a class and list what each step sets.

use super::{CliError, write_out};
use crate::cli::report::to_json_text;
use robust_servo_core::lesson::{Lesson, Step, builtin};
use serde::Serialize;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The options of `lessons`.
#[derive(Debug, Clone, clap::Args)]
pub struct LessonsArgs {
    /// A lesson file (JSON, schema in README.md); default: the built-in lesson of the paper.
    #[arg(long, value_name = "FILE.json")]
    pub lessons: Option<PathBuf>,
    /// Print JSON instead of a readable list.
    #[arg(long)]
    pub json: bool,
}

/// The built-in lesson's id.
pub const BUILTIN_LESSON_ID: &str = robust_servo_core::lesson::PAPER_LESSON_ID;

/// The lesson of a `--lessons` file, or the built-in lesson.
pub fn load_lesson(path: Option<&Path>) -> Result<Lesson, CliError> {
    match path {
        None => builtin(BUILTIN_LESSON_ID)
            .cloned()
            .ok_or(CliError::NoBuiltInLesson),
        Some(p) => Ok(Lesson::from_path(p)?),
    }
}

#[derive(Serialize)]
struct LessonsReport<'a> {
    id: &'a str,
    title: &'a str,
    steps: Vec<StepReport<'a>>,
}

#[derive(Serialize)]
struct StepReport<'a> {
    /// 1-based, as in the share link's `step=`.
    number: usize,
    #[serde(flatten)]
    step: &'a Step,
}

pub fn lessons(args: &LessonsArgs, out: &mut dyn Write) -> Result<(), CliError> {
    let lesson = load_lesson(args.lessons.as_deref())?;
    if args.json {
        let report = LessonsReport {
            id: &lesson.id,
            title: &lesson.title,
            steps: lesson
                .steps
                .iter()
                .enumerate()
                .map(|(i, step)| StepReport {
                    number: i + 1,
                    step,
                })
                .collect(),
        };
        return write_out(out, &to_json_text(&report));
    }
    let mut text = format!(
        "{} ({}): {} steps\n",
        lesson.title,
        lesson.id,
        lesson.steps.len()
    );
    for (i, s) in lesson.steps.iter().enumerate() {
        let task = s
            .task
            .as_ref()
            .map(|t| format!(", task: {}", t.prompt))
            .unwrap_or_default();
        text.push_str(&format!(
            "{:>2}. {} [{}] (section {}): lambda {} s, w {} rad/s, view {}{task}\n",
            i + 1,
            s.title,
            s.id,
            s.section,
            s.state.lambda_s,
            s.state.omega_rad_s,
            s.state.view.name(),
        ));
    }
    write_out(out, &text)
}
