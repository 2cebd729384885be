//! Lessons: a guided path through the paper, as data a teacher can write.
//!
//! A lesson is a JSON file (schema in README.md, "Lessons"): an id, a title and steps. Each
//! step has an id, a title, the paper's section, a short text with at most one equation, the
//! state it sets (lambda, w, the view, the layers shown, the step amplitudes and a family if
//! it is not Table 2), what it highlights on the real views, and optionally a task with its
//! check. The built-in lesson ([`builtin_lessons`], `assets/lessons/paper.json`) follows the
//! paper from the rig (Section 2.1) to what happens below lambda_min (CDT).
//!
//! This module is the library's part: parsing with the error's line, validation, and the
//! tasks' checks ([`Task::check`]) against plain facts ([`TaskFacts`]) that the caller takes
//! from the analysis (the app from its derived results). It draws nothing.
//!
//! Tasks:
//! * `lambda_limit`: lambda within `tolerance` (relative) above lambda_min of a test, with the
//!   test holding (the disk test |T0| l < 1, Eq. 21; or CDT k_N < 1, Eq. 22);
//! * `omega_peak`: w within `tolerance` of the frequency where k_N or |T0| l peaks at the
//!   current lambda;
//! * `cpr_edge`: which kind of edge (K, tau or theta) attains the critical perturbation radius
//!   rho_c at a given w (the Appendix);
//! * `largest_spread`: which parameter varies most over the family, relative to its nominal
//!   ((max - min) / nominal, Eqs. 6 and 11).

use crate::analysis::design::RobustnessTest;
use crate::analysis::{
    AnalysisError, DesignSearch, FrequencyAnalysis, Param, Peaks, Verdict, Verdicts,
};
use crate::model::{Family, ImcPd, Member, ModelError};
use crate::sim::StepAmplitudes;
use serde::{Deserialize, Serialize};
use std::sync::OnceLock;

/// The id of the built-in lesson of the paper (`assets/lessons/paper.json`).
pub const PAPER_LESSON_ID: &str = "paper";

/// The shipped lessons' sources (file name, text).
const BUILTIN_SOURCES: &[(&str, &str)] = &[(
    "assets/lessons/paper.json",
    include_str!("../../../assets/lessons/paper.json"),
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
    /// The JSON does not parse or does not follow the schema.
    #[error("{source_name}: line {line}, column {column}: {message}")]
    Syntax {
        source_name: String,
        line: usize,
        column: usize,
        message: String,
    },
    /// It parses, but a value is not allowed.
    #[error("{source_name}: line {line}: {where_}: {message}")]
    Invalid {
        source_name: String,
        line: usize,
        /// `lesson` or `step 'id'` and the field.
        where_: String,
        message: String,
    },
}

/// The app's central view, and the one a lesson step shows. Written in snake_case
/// (`"nyquist"`, as lesson files and links name it); the capitalised names that session files
/// hold (`"Nyquist"`) are read too.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum View {
    /// Nyquist plane, curves and step responses together.
    #[default]
    #[serde(alias = "Overview")]
    Overview,
    #[serde(alias = "Nyquist")]
    Nyquist,
    #[serde(alias = "Curves")]
    Curves,
    #[serde(alias = "Steps")]
    Steps,
    #[serde(alias = "Family")]
    Family,
}

/// Which layers a step shows; a layer left out keeps the app's default.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Layers {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ribbon: Option<bool>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub members: Option<bool>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub disk: Option<bool>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nominal_curve: Option<bool>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub worst_curve: Option<bool>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub l_curve: Option<bool>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub t0_curve: Option<bool>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub normalised_steps: Option<bool>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub linear_band: Option<bool>,
}

/// The state a step sets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StepState {
    pub lambda_s: f64,
    pub omega_rad_s: f64,
    #[serde(default)]
    pub view: View,
    #[serde(default)]
    pub layers: Layers,
    /// Step amplitudes, rev (None: the app's default).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step_amplitudes_rev: Option<StepAmplitudes>,
    /// The family's members (None: Table 2), in the session file's member format.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub family: Option<Vec<Member>>,
}

impl View {
    pub const ALL: [View; 5] = [
        View::Overview,
        View::Nyquist,
        View::Curves,
        View::Steps,
        View::Family,
    ];

    /// The view's name in lesson files and links.
    pub fn name(self) -> &'static str {
        match self {
            View::Overview => "overview",
            View::Nyquist => "nyquist",
            View::Curves => "curves",
            View::Steps => "steps",
            View::Family => "family",
        }
    }

    /// The view's title on its tab.
    pub fn label(self) -> &'static str {
        match self {
            View::Overview => "Overview",
            View::Nyquist => "Nyquist plane",
            View::Curves => "Curves over w",
            View::Steps => "Step responses",
            View::Family => "Family & identification",
        }
    }
}

impl StepState {
    /// The family the step sets (Table 2 when it names none); an error where its members do
    /// not make a valid family (a lesson that was read is checked for this).
    pub fn family(&self) -> Result<Family, ModelError> {
        match &self.family {
            Some(members) => Family::new(members.clone()),
            None => Ok(Family::table2()),
        }
    }
}

/// Something a step points at on the views.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Highlight {
    /// The value set's edges where K varies (segments), tau varies, theta varies (arcs).
    KEdges,
    TauEdges,
    ThetaEdges,
    /// The multiplicative uncertainty disk at w.
    Disk,
    /// The critical line from L0 to -1 and the CPR point.
    CriticalLine,
    Cpr,
    /// The nominal L0(jw) and the members' points at w.
    Nominal,
    Members,
    /// The worst member of the box (its point, curve and step response).
    WorstMember,
    /// Curves over w.
    T0LCurve,
    KNCurve,
    LMultCurve,
    /// The k_N peak on the curves.
    KNPeak,
    /// lambda_min of each test (the design panel's rows and the ladder).
    LambdaMinDisk,
    LambdaMinCdt,
    /// The servo's nonlinear step responses.
    ServoSteps,
}

/// The two robustness tests, as a lesson names them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LessonTest {
    Disk,
    Cdt,
}

/// A curve with a peak over w.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PeakCurve {
    KN,
    T0L,
}

/// What a task asks (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum TaskKind {
    LambdaLimit { test: LessonTest, tolerance: f64 },
    OmegaPeak { curve: PeakCurve, tolerance: f64 },
    CprEdge { omega_rad_s: f64 },
    LargestSpread,
}

/// A task: what the student reads, and what is checked.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawTask")]
pub struct Task {
    pub prompt: String,
    #[serde(flatten)]
    pub kind: TaskKind,
}

/// A task as written: serde cannot refuse unknown fields of a flattened enum, so the task is
/// read flat and its fields checked against its kind here.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTask {
    prompt: String,
    kind: String,
    test: Option<LessonTest>,
    curve: Option<PeakCurve>,
    tolerance: Option<f64>,
    omega_rad_s: Option<f64>,
}

impl TryFrom<RawTask> for Task {
    type Error = String;
    fn try_from(raw: RawTask) -> Result<Self, String> {
        // Each kind's fields; every other optional field must be absent.
        let needs: &[&str] = match raw.kind.as_str() {
            "lambda_limit" => &["test", "tolerance"],
            "omega_peak" => &["curve", "tolerance"],
            "cpr_edge" => &["omega_rad_s"],
            "largest_spread" => &[],
            other => {
                return Err(format!(
                    "unknown task kind `{other}`, expected one of `lambda_limit`, \
                     `omega_peak`, `cpr_edge`, `largest_spread`"
                ));
            }
        };
        let present = [
            ("test", raw.test.is_some()),
            ("curve", raw.curve.is_some()),
            ("tolerance", raw.tolerance.is_some()),
            ("omega_rad_s", raw.omega_rad_s.is_some()),
        ];
        for name in needs {
            if !present.iter().any(|(n, p)| n == name && *p) {
                return Err(format!("task kind `{}` needs the field `{name}`", raw.kind));
            }
        }
        for (name, p) in present {
            if p && !needs.contains(&name) {
                return Err(format!("task kind `{}` has no field `{name}`", raw.kind));
            }
        }
        let kind = match (raw.test, raw.curve, raw.tolerance, raw.omega_rad_s) {
            (Some(test), None, Some(tolerance), None) => TaskKind::LambdaLimit { test, tolerance },
            (None, Some(curve), Some(tolerance), None) => TaskKind::OmegaPeak { curve, tolerance },
            (None, None, None, Some(omega_rad_s)) => TaskKind::CprEdge { omega_rad_s },
            (None, None, None, None) => TaskKind::LargestSpread,
            // The checks above leave only the four shapes.
            _ => return Err(format!("task kind `{}`: fields do not match", raw.kind)),
        };
        Ok(Task {
            prompt: raw.prompt,
            kind,
        })
    }
}

/// One step of a lesson.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Step {
    pub id: String,
    pub title: String,
    /// The paper's section (e.g. "2.2.2.1").
    pub section: String,
    pub text: String,
    /// At most one equation, in plain text.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub equation: Option<String>,
    pub state: StepState,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub highlight: Vec<Highlight>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub task: Option<Task>,
}

/// A lesson: an id (the share link's `lesson=`), a title and its steps.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Lesson {
    pub id: String,
    pub title: String,
    pub steps: Vec<Step>,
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
                Lesson::parse(text, name, Origin::Builtin).unwrap_or_else(|e| panic!("{e}"))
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

/// Whether a lesson is one of the shipped ones (which may take a reserved id).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Origin {
    Builtin,
    Teacher,
}

impl Lesson {
    /// Reads and checks a teacher's lesson file's text; `source_name` names it in errors.
    /// Past a stated limit (`MAX_*`), or with a built-in id ([`RESERVED_LESSON_IDS`]), it is
    /// refused.
    pub fn from_json(text: &str, source_name: &str) -> Result<Self, LessonError> {
        Self::parse(text, source_name, Origin::Teacher)
    }

    /// Reads and checks a teacher's lesson file ([`read_lesson_file`], [`Lesson::from_json`]).
    pub fn from_path(path: &std::path::Path) -> Result<Self, LessonError> {
        let (text, name) = read_lesson_file(path)?;
        Self::from_json(&text, &name)
    }

    fn parse(text: &str, source_name: &str, origin: Origin) -> Result<Self, LessonError> {
        if text.len() > MAX_FILE_BYTES {
            return Err(LessonError::TooLarge {
                source_name: source_name.to_string(),
                bytes: text.len() as u64,
            });
        }
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let lesson: Lesson = serde_json::from_str(text).map_err(|e| LessonError::Syntax {
            source_name: source_name.to_string(),
            line: e.line(),
            column: e.column(),
            message: strip_position(&e.to_string()),
        })?;
        lesson.validate(text, source_name, origin)?;
        Ok(lesson)
    }

    /// Checks a teacher's lesson that did not come from a file's text (a restored session's);
    /// errors name line 1.
    pub fn check(&self, source_name: &str) -> Result<(), LessonError> {
        self.validate("", source_name, Origin::Teacher)
    }

    /// The step with an id, or the 1-based step number (as written in links and the CLI).
    pub fn find_step(&self, id_or_number: &str) -> Option<usize> {
        if let Some(i) = self.steps.iter().position(|s| s.id == id_or_number) {
            return Some(i);
        }
        let n: usize = id_or_number.parse().ok()?;
        (1..=self.steps.len()).contains(&n).then(|| n - 1)
    }

    /// Checks the values serde cannot (`text`: the file, to give each error its line).
    fn validate(&self, text: &str, source_name: &str, origin: Origin) -> Result<(), LessonError> {
        let err = |line: usize, where_: String, message: String| LessonError::Invalid {
            source_name: source_name.to_string(),
            line,
            where_,
            message,
        };
        let id_line = line_of(text, "\"id\"", 0);
        if !valid_id(&self.id) {
            return Err(err(
                id_line,
                "lesson id".into(),
                format!("'{}' must be 1 to 40 of a-z, 0-9, '_' or '-'", self.id),
            ));
        }
        if origin == Origin::Teacher && RESERVED_LESSON_IDS.contains(&self.id.as_str()) {
            return Err(err(
                id_line,
                "lesson id".into(),
                format!(
                    "'{}' is the id of a built-in lesson (reserved: {}); choose another",
                    self.id,
                    RESERVED_LESSON_IDS.join(", ")
                ),
            ));
        }
        if let Some(message) = text_limit(&self.title, MAX_TITLE_CHARS) {
            return Err(err(
                line_of(text, "\"title\"", 0),
                "lesson title".into(),
                message,
            ));
        }
        if self.steps.is_empty() || self.steps.len() > MAX_STEPS {
            return Err(err(
                line_of(text, "\"steps\"", 0),
                "lesson steps".into(),
                format!(
                    "{} steps; a lesson has 1 to {MAX_STEPS} steps",
                    self.steps.len()
                ),
            ));
        }
        let mut search_from = line_of(text, "\"steps\"", 0).saturating_sub(1);
        for (i, step) in self.steps.iter().enumerate() {
            // Each step's line: its id's, searched from the previous step on.
            let line = line_of(text, &format!("\"{}\"", step.id), search_from);
            search_from = line;
            let at = |field: &str| format!("step {} '{}' {field}", i + 1, step.id);
            if !valid_id(&step.id) {
                return Err(err(
                    line,
                    at("id"),
                    "must be 1 to 40 of a-z, 0-9, '_' or '-'".into(),
                ));
            }
            if self.steps[..i].iter().any(|s| s.id == step.id) {
                return Err(err(line, at("id"), "appears twice".into()));
            }
            let fields = [
                ("title", Some(&step.title), MAX_TITLE_CHARS),
                ("section", Some(&step.section), MAX_SECTION_CHARS),
                ("text", Some(&step.text), MAX_TEXT_CHARS),
                ("equation", step.equation.as_ref(), MAX_EQUATION_CHARS),
                (
                    "task.prompt",
                    step.task.as_ref().map(|t| &t.prompt),
                    MAX_PROMPT_CHARS,
                ),
            ];
            for (field, value, max) in fields {
                if let Some(message) = value.and_then(|v| text_limit(v, max)) {
                    return Err(err(line, at(field), message));
                }
            }
            if step.equation.as_ref().is_some_and(|e| e.contains('\n')) {
                return Err(err(line, at("equation"), "one line, one equation".into()));
            }
            step.state
                .check()
                .map_err(|(field, message)| err(line, at(&format!("state.{field}")), message))?;
            if let Some(task) = &step.task {
                task.check_values()
                    .map_err(|(field, message)| err(line, at(&format!("task.{field}")), message))?;
            }
        }
        Ok(())
    }
}

/// Why a required string of a lesson is refused: empty (blank), or longer than `max`
/// characters (the message gives the limit and the actual length); None when it is fine.
fn text_limit(value: &str, max: usize) -> Option<String> {
    if value.trim().is_empty() {
        return Some("is empty".into());
    }
    let chars = value.chars().count();
    (chars > max).then(|| format!("is {chars} characters long; at most {max} are allowed"))
}

impl StepState {
    /// The values a session would refuse: (field, message).
    fn check(&self) -> Result<(), (&'static str, String)> {
        if let Some(members) = &self.family {
            if members.len() > MAX_FAMILY_MEMBERS {
                return Err((
                    "family",
                    format!(
                        "{} members; a step's family has at most {MAX_FAMILY_MEMBERS}",
                        members.len()
                    ),
                ));
            }
            if let Some((i, chars)) = members
                .iter()
                .map(|m| m.label.chars().count())
                .enumerate()
                .find(|&(_, chars)| chars > MAX_LABEL_CHARS)
            {
                return Err((
                    "family",
                    format!(
                        "member {}: the label is {chars} characters long; at most \
                         {MAX_LABEL_CHARS} are allowed",
                        i + 1
                    ),
                ));
            }
        }
        let family = self.family().map_err(|e| ("family", e.to_string()))?;
        let plant = family.uncertain_plant();
        let [lo, hi] = crate::analysis::frequency::lambda_range_s(&plant);
        if !(self.lambda_s.is_finite() && self.lambda_s >= lo && self.lambda_s <= hi) {
            return Err((
                "lambda_s",
                format!("{} is outside {lo:.3e} .. {hi:.3e} s", self.lambda_s),
            ));
        }
        if !(self.omega_rad_s.is_finite() && self.omega_rad_s > 0.0) {
            return Err(("omega_rad_s", format!("{} is not > 0", self.omega_rad_s)));
        }
        Ok(())
    }
}

impl Task {
    fn check_values(&self) -> Result<(), (&'static str, String)> {
        if self.prompt.trim().is_empty() {
            return Err(("prompt", "is empty".into()));
        }
        match self.kind {
            TaskKind::LambdaLimit { tolerance, .. } | TaskKind::OmegaPeak { tolerance, .. } => {
                if !(tolerance.is_finite() && tolerance > 0.0 && tolerance <= 1.0) {
                    return Err(("tolerance", format!("{tolerance} is not in (0, 1]")));
                }
            }
            TaskKind::CprEdge { omega_rad_s } => {
                if !(omega_rad_s.is_finite() && omega_rad_s > 0.0) {
                    return Err(("omega_rad_s", format!("{omega_rad_s} is not > 0")));
                }
            }
            TaskKind::LargestSpread => {}
        }
        Ok(())
    }

    /// Whether the task asks the student to choose a parameter (K, tau or theta).
    pub fn is_choice(&self) -> bool {
        matches!(
            self.kind,
            TaskKind::CprEdge { .. } | TaskKind::LargestSpread
        )
    }

    /// The task's check against the facts at the current state.
    pub fn check(&self, facts: &TaskFacts) -> TaskOutcome {
        match self.kind {
            TaskKind::LambdaLimit { test, tolerance } => check_lambda(facts, test, tolerance),
            TaskKind::OmegaPeak { curve, tolerance } => check_peak(facts, curve, tolerance),
            TaskKind::CprEdge { omega_rad_s } => match facts.cpr_edge {
                None => TaskOutcome::not_yet(format!(
                    "at w = {omega_rad_s} rad/s no edge attains rho_c (the value set meets the \
                     critical line only at L0)"
                )),
                Some(edge) => check_choice(
                    facts.answer,
                    edge,
                    &format!(
                        "the {}-edge gives rho_c at w = {omega_rad_s} rad/s",
                        edge.name()
                    ),
                    "look at which edge the critical line leaves the value set through",
                ),
            },
            TaskKind::LargestSpread => check_choice(
                facts.answer,
                facts.largest_spread,
                &format!(
                    "{} varies most over the family ({:.0} % of its nominal)",
                    facts.largest_spread.name(),
                    facts.largest_spread_percent
                ),
                "compare (max - min) / nominal of each column of the family's table",
            ),
        }
    }
}

/// What a task's check reads: plain numbers from the analysis at the current state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskFacts {
    pub lambda_s: f64,
    pub omega_rad_s: f64,
    /// lambda_min of each test (None: no lambda passes).
    pub lambda_min_disk_s: Option<f64>,
    pub lambda_min_cdt_s: Option<f64>,
    /// Whether each test holds at lambda, and its peak (max |T0| l, max k_N) and where.
    pub disk_holds: bool,
    pub cdt_holds: bool,
    pub peak_t0l: f64,
    pub peak_t0l_omega_rad_s: f64,
    pub peak_k_n: f64,
    pub peak_k_n_omega_rad_s: f64,
    /// The kind of edge attaining rho_c at the task's w (cpr_edge tasks).
    pub cpr_edge: Option<Param>,
    /// The parameter with the largest relative spread over the family, and that spread, %.
    pub largest_spread: Param,
    pub largest_spread_percent: f64,
    /// The student's choice (choice tasks).
    pub answer: Option<Param>,
}

impl TaskFacts {
    /// The facts from results already computed: lambda_min of both tests, the verdicts and
    /// peaks at lambda, the analysis at the task's w (a `cpr_edge` task; None otherwise).
    #[allow(clippy::too_many_arguments)]
    pub fn from_results(
        family: &Family,
        lambda_s: f64,
        omega_rad_s: f64,
        lambda_min_disk_s: Option<f64>,
        lambda_min_cdt_s: Option<f64>,
        verdicts: &Verdicts,
        peaks: &Peaks,
        at_task_omega: Option<&FrequencyAnalysis>,
        answer: Option<Param>,
    ) -> Self {
        let (largest_spread, largest_spread_percent) = largest_spread(family);
        Self {
            lambda_s,
            omega_rad_s,
            lambda_min_disk_s,
            lambda_min_cdt_s,
            disk_holds: verdicts.disk == Verdict::Robust,
            cdt_holds: verdicts.cdt == Verdict::Robust,
            peak_t0l: peaks.disk.value,
            peak_t0l_omega_rad_s: peaks.disk.omega_rad_s,
            peak_k_n: peaks.cdt.value,
            peak_k_n_omega_rad_s: peaks.cdt.omega_rad_s,
            cpr_edge: at_task_omega.and_then(cpr_edge_kind),
            largest_spread,
            largest_spread_percent,
            answer,
        }
    }

    /// The facts computed from scratch for a task at (lambda, w) (the CLI, tests).
    pub fn compute(
        search: &DesignSearch,
        family: &Family,
        task: &Task,
        lambda_s: f64,
        omega_rad_s: f64,
        answer: Option<Param>,
    ) -> Result<Self, AnalysisError> {
        let plant = search.plant();
        let controller = ImcPd::design(&plant.nominal, lambda_s)?;
        let peaks = search.peaks(lambda_s);
        let verdicts = search.verdicts(lambda_s);
        let at_task = match task.kind {
            TaskKind::CprEdge { omega_rad_s } => {
                Some(FrequencyAnalysis::new(plant, &controller, omega_rad_s))
            }
            _ => None,
        };
        Ok(Self::from_results(
            family,
            lambda_s,
            omega_rad_s,
            search.lambda_min(RobustnessTest::Disk).lambda_s(),
            search.lambda_min(RobustnessTest::Cdt).lambda_s(),
            &verdicts,
            &peaks,
            at_task.as_ref(),
            answer,
        ))
    }
}

/// The task's w of a `cpr_edge` task.
pub fn task_omega_rad_s(task: &Task) -> Option<f64> {
    match task.kind {
        TaskKind::CprEdge { omega_rad_s } => Some(omega_rad_s),
        _ => None,
    }
}

/// The kind of edge (its varying parameter) that attains rho_c.
pub fn cpr_edge_kind(analysis: &FrequencyAnalysis) -> Option<Param> {
    analysis
        .cpr
        .edge
        .and_then(|i| analysis.value_set.edges.get(i))
        .map(|e| e.id.varying)
}

/// A task's verdict and what to tell the student.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TaskOutcome {
    pub solved: bool,
    pub feedback: String,
}

impl TaskOutcome {
    fn solved(feedback: String) -> Self {
        Self {
            solved: true,
            feedback,
        }
    }
    fn not_yet(feedback: String) -> Self {
        Self {
            solved: false,
            feedback,
        }
    }
}

/// The parameter of the family with the largest (max - min) / nominal, and that ratio in %.
pub fn largest_spread(family: &Family) -> (Param, f64) {
    let plant = family.uncertain_plant();
    let (b, n) = (&plant.param_box, &plant.nominal);
    let spread = |lo: f64, hi: f64, nominal: f64| {
        if nominal > 0.0 {
            (hi - lo) / nominal
        } else {
            0.0
        }
    };
    let candidates = [
        (Param::K, spread(b.k.lo, b.k.hi, n.k)),
        (Param::Tau, spread(b.tau.lo, b.tau.hi, n.tau)),
        (Param::Theta, spread(b.theta.lo, b.theta.hi, n.theta)),
    ];
    let (p, s) = candidates
        .into_iter()
        .fold((Param::K, f64::NEG_INFINITY), |best, c| {
            if c.1 > best.1 { c } else { best }
        });
    (p, s * 100.0)
}

fn check_lambda(facts: &TaskFacts, test: LessonTest, tolerance: f64) -> TaskOutcome {
    let (name, lambda_min, holds, peak, what) = match test {
        LessonTest::Disk => (
            "disk",
            facts.lambda_min_disk_s,
            facts.disk_holds,
            facts.peak_t0l,
            "|T0| l",
        ),
        LessonTest::Cdt => (
            "CDT",
            facts.lambda_min_cdt_s,
            facts.cdt_holds,
            facts.peak_k_n,
            "k_N",
        ),
    };
    let lambda = facts.lambda_s;
    let Some(lambda_min) = lambda_min else {
        return TaskOutcome::not_yet(format!("no lambda passes the {name} test for this family"));
    };
    if !holds {
        return TaskOutcome::not_yet(format!(
            "At lambda = {lambda:.4} s the {name} test fails (max {what} = {peak:.3}): make \
             lambda larger."
        ));
    }
    let above_percent = (lambda / lambda_min - 1.0) * 100.0;
    if lambda > lambda_min * (1.0 + tolerance) {
        return TaskOutcome::not_yet(format!(
            "The {name} test holds at lambda = {lambda:.4} s (max {what} = {peak:.3}), with room \
             to spare: come down until it just holds (within {:.0} %).",
            tolerance * 100.0
        ));
    }
    TaskOutcome::solved(format!(
        "Solved: the {name} test just holds (max {what} = {peak:.3}). lambda_min ({name}) = \
         {lambda_min:.4} s; you are {above_percent:.1} % above it."
    ))
}

fn check_peak(facts: &TaskFacts, curve: PeakCurve, tolerance: f64) -> TaskOutcome {
    let (name, peak, at) = match curve {
        PeakCurve::KN => ("k_N", facts.peak_k_n, facts.peak_k_n_omega_rad_s),
        PeakCurve::T0L => ("|T0| l", facts.peak_t0l, facts.peak_t0l_omega_rad_s),
    };
    let w = facts.omega_rad_s;
    if at.is_nan() || at <= 0.0 {
        return TaskOutcome::not_yet(format!(
            "{name} has no peak inside the frequency range at this lambda (it rises toward w -> 0)"
        ));
    }
    if (w - at).abs() <= tolerance * at {
        TaskOutcome::solved(format!(
            "Solved: {name} peaks at w = {at:.3} rad/s ({name} = {peak:.3}); you are at \
             {w:.3} rad/s."
        ))
    } else {
        let direction = if w < at { "higher" } else { "lower" };
        TaskOutcome::not_yet(format!(
            "Not yet: {name} peaks at a {direction} frequency than w = {w:.3} rad/s (within {:.0} \
             % counts).",
            tolerance * 100.0
        ))
    }
}

fn check_choice(answer: Option<Param>, right: Param, why: &str, hint: &str) -> TaskOutcome {
    match answer {
        None => TaskOutcome::not_yet("Choose K, tau or theta.".into()),
        Some(a) if a == right => TaskOutcome::solved(format!("Solved: {why}.")),
        Some(a) => TaskOutcome::not_yet(format!("Not {}: {hint}.", a.name())),
    }
}

/// Lesson and step ids: 1 to 40 of a-z, 0-9, '_' or '-'.
fn valid_id(id: &str) -> bool {
    (1..=40).contains(&id.len())
        && id
            .bytes()
            .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'_' || b == b'-')
}

/// The 1-based line of the first `needle` at or after line `from_line` (1-based; 0 = the
/// start), or `from_line.max(1)` when it is not found.
fn line_of(text: &str, needle: &str, from_line: usize) -> usize {
    let start_line = from_line.max(1);
    let offset: usize = text
        .split_inclusive('\n')
        .take(start_line - 1)
        .map(str::len)
        .sum();
    match text[offset..].find(needle) {
        Some(pos) => start_line + text[offset..offset + pos].matches('\n').count(),
        None => start_line,
    }
}

/// serde_json's message without its own " at line L column C" (the error carries them).
fn strip_position(message: &str) -> String {
    match message.rfind(" at line ") {
        Some(i) => message[..i].to_string(),
        None => message.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_of_counts_from_a_line() {
        let text = "a\n\"x\"\nb\n\"x\"\n";
        assert_eq!(line_of(text, "\"x\"", 0), 2);
        assert_eq!(line_of(text, "\"x\"", 3), 4);
        assert_eq!(line_of(text, "\"y\"", 3), 3);
    }

    #[test]
    fn ids_are_checked() {
        assert!(valid_id("paper"));
        assert!(valid_id("k_n-peak2"));
        assert!(!valid_id(""));
        assert!(!valid_id("Paper"));
        assert!(!valid_id("a b"));
    }
}
