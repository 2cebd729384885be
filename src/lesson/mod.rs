//! Lessons: a guided path through the paper, as data a teacher can write.
//!
//! A lesson is a JSON file (schema in README.md, "Lessons"): an id, a title and steps. Each
//! step has an id, a title, the paper's section, a short text with at most one equation, the
//! state it sets (lambda, w, the view, the layers shown, the step amplitudes and a family if
//! it is not Table 2), what it highlights on the real views, and optionally a task with its
//! check. The built-in lesson ([`builtin_lessons`], `assets/lessons/paper.json`) follows the
//! paper from the rig (Section 2.1) to what happens below lambda_min (CDT).
//!
//! This module is the library's part: the schema, whose types refuse what a lesson may not
//! hold as serde reads them (so that an error carries serde_json's line and column), and the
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
use serde::de::value::MapAccessDeserializer;
use serde::de::{self, DeserializeOwned, Deserializer, IntoDeserializer, Visitor};
use serde::{Deserialize, Serialize, Serializer};
use std::fmt;
use std::marker::PhantomData;
use std::sync::OnceLock;

/// The id of the built-in lesson of the paper (`assets/lessons/paper.json`).
pub const PAPER_LESSON_ID: &str = "paper";

/// The shipped lessons' sources (file name, text).
const BUILTIN_SOURCES: &[(&str, &str)] = &[(
    "assets/lessons/paper.json",
    include_str!("../../assets/lessons/paper.json"),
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

/// The JSON shape of a value read by [`read_checked`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Shape {
    Str,
    Map,
}

/// Reads a value of a lesson in two stages: first its raw form `Raw` (what the JSON schema
/// allows), a string or an object (`shape`), then `check`, which refuses what a lesson may
/// not hold with a message that names the field. The check runs inside serde_json's visit of
/// the value, so serde_json gives its error the position of the value's last character: a
/// string's closing quote, an object's `}`. (`#[serde(try_from)]` checks after the visit,
/// where serde_json gives the position of whatever follows the value: the next line when the
/// value ends its object.) `expecting` is serde's "invalid type" wording ("a task (an
/// object)").
fn read_checked<'de, D, Raw, T, F>(
    d: D,
    shape: Shape,
    expecting: &'static str,
    check: F,
) -> Result<T, D::Error>
where
    D: Deserializer<'de>,
    Raw: DeserializeOwned,
    F: FnOnce(Raw) -> Result<T, String>,
{
    struct CheckedVisitor<Raw, F> {
        expecting: &'static str,
        check: F,
        raw: PhantomData<Raw>,
    }
    impl<'de, Raw, T, F> Visitor<'de> for CheckedVisitor<Raw, F>
    where
        Raw: DeserializeOwned,
        F: FnOnce(Raw) -> Result<T, String>,
    {
        type Value = T;
        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            f.write_str(self.expecting)
        }
        fn visit_str<E: de::Error>(self, v: &str) -> Result<T, E> {
            let raw = Raw::deserialize(v.into_deserializer())?;
            (self.check)(raw).map_err(E::custom)
        }
        fn visit_map<A: de::MapAccess<'de>>(self, map: A) -> Result<T, A::Error> {
            let raw = Raw::deserialize(MapAccessDeserializer::new(map))?;
            (self.check)(raw).map_err(de::Error::custom)
        }
    }
    let visitor = CheckedVisitor {
        expecting,
        check,
        raw: PhantomData,
    };
    match shape {
        Shape::Str => d.deserialize_str(visitor),
        Shape::Map => d.deserialize_map(visitor),
    }
}

/// What one string field of a lesson allows: the field's name in errors and the check.
pub trait TextRule {
    /// The field, as errors name it ("step title").
    const FIELD: &'static str;
    /// Why `value` is refused; None when it is fine.
    fn refuse(value: &str) -> Option<String>;
}

/// A string of a lesson that its rule `R` allows; built only valid ([`Text::new`], and serde
/// through the same check).
pub struct Text<R> {
    text: String,
    rule: PhantomData<R>,
}

/// The rules of a lesson's strings (see [`Text`]).
pub mod rules {
    use super::*;

    /// A teacher's lesson id: an id ([`valid_id`]) that is not reserved
    /// ([`RESERVED_LESSON_IDS`]).
    pub enum LessonId {}
    /// A built-in lesson's id: an id, reserved ones allowed.
    pub(super) enum BuiltinLessonId {}
    pub enum StepId {}
    /// At most [`MAX_TITLE_CHARS`].
    pub enum LessonTitle {}
    /// At most [`MAX_TITLE_CHARS`].
    pub enum StepTitle {}
    /// At most [`MAX_SECTION_CHARS`].
    pub enum Section {}
    /// At most [`MAX_TEXT_CHARS`].
    pub enum StepText {}
    /// One line of at most [`MAX_EQUATION_CHARS`].
    pub enum Equation {}
    /// At most [`MAX_PROMPT_CHARS`].
    pub enum Prompt {}

    impl TextRule for LessonId {
        const FIELD: &'static str = "lesson id";
        fn refuse(value: &str) -> Option<String> {
            BuiltinLessonId::refuse(value).or_else(|| {
                RESERVED_LESSON_IDS.contains(&value).then(|| {
                    format!(
                        "'{value}' is the id of a built-in lesson (reserved: {}); choose another",
                        RESERVED_LESSON_IDS.join(", ")
                    )
                })
            })
        }
    }
    impl TextRule for BuiltinLessonId {
        const FIELD: &'static str = "lesson id";
        fn refuse(value: &str) -> Option<String> {
            id_refused(value)
        }
    }
    impl TextRule for StepId {
        const FIELD: &'static str = "step id";
        fn refuse(value: &str) -> Option<String> {
            id_refused(value)
        }
    }
    impl TextRule for LessonTitle {
        const FIELD: &'static str = "lesson title";
        fn refuse(value: &str) -> Option<String> {
            text_limit(value, MAX_TITLE_CHARS)
        }
    }
    impl TextRule for StepTitle {
        const FIELD: &'static str = "step title";
        fn refuse(value: &str) -> Option<String> {
            text_limit(value, MAX_TITLE_CHARS)
        }
    }
    impl TextRule for Section {
        const FIELD: &'static str = "step section";
        fn refuse(value: &str) -> Option<String> {
            text_limit(value, MAX_SECTION_CHARS)
        }
    }
    impl TextRule for StepText {
        const FIELD: &'static str = "step text";
        fn refuse(value: &str) -> Option<String> {
            text_limit(value, MAX_TEXT_CHARS)
        }
    }
    impl TextRule for Equation {
        const FIELD: &'static str = "step equation";
        fn refuse(value: &str) -> Option<String> {
            text_limit(value, MAX_EQUATION_CHARS).or_else(|| {
                value
                    .contains('\n')
                    .then(|| "one line, one equation".into())
            })
        }
    }
    impl TextRule for Prompt {
        const FIELD: &'static str = "task prompt";
        fn refuse(value: &str) -> Option<String> {
            text_limit(value, MAX_PROMPT_CHARS)
        }
    }

    /// Why an id is refused: ids are 1 to 40 of a-z, 0-9, '_' or '-'.
    fn id_refused(value: &str) -> Option<String> {
        (!valid_id(value)).then(|| format!("'{value}' must be 1 to 40 of a-z, 0-9, '_' or '-'"))
    }
}

/// A teacher's lesson id (the share link's `lesson=`).
pub type LessonId = Text<rules::LessonId>;
pub type StepId = Text<rules::StepId>;
pub type LessonTitle = Text<rules::LessonTitle>;
pub type StepTitle = Text<rules::StepTitle>;
pub type Section = Text<rules::Section>;
pub type StepText = Text<rules::StepText>;
pub type Equation = Text<rules::Equation>;
pub type Prompt = Text<rules::Prompt>;

/// Why a string is not a [`Text`] of its rule: the field and the reason.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{field}: {reason}")]
pub struct TextError {
    pub field: &'static str,
    pub reason: String,
}

impl<R: TextRule> Text<R> {
    /// `text`, checked by `R`.
    pub fn new(text: impl Into<String>) -> Result<Self, TextError> {
        let text = text.into();
        match R::refuse(&text) {
            Some(reason) => Err(TextError {
                field: R::FIELD,
                reason,
            }),
            None => Ok(Self {
                text,
                rule: PhantomData,
            }),
        }
    }
}

impl<R> Text<R> {
    pub fn as_str(&self) -> &str {
        &self.text
    }
}

impl<R> std::ops::Deref for Text<R> {
    type Target = str;
    fn deref(&self) -> &str {
        &self.text
    }
}

impl<R> AsRef<str> for Text<R> {
    fn as_ref(&self) -> &str {
        &self.text
    }
}

impl<R> fmt::Display for Text<R> {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str(&self.text)
    }
}

impl<R> fmt::Debug for Text<R> {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        fmt::Debug::fmt(&self.text, f)
    }
}

impl<R> Clone for Text<R> {
    fn clone(&self) -> Self {
        Self {
            text: self.text.clone(),
            rule: PhantomData,
        }
    }
}

impl<R> PartialEq for Text<R> {
    fn eq(&self, other: &Self) -> bool {
        self.text == other.text
    }
}

impl<R> Eq for Text<R> {}

impl<R> PartialEq<str> for Text<R> {
    fn eq(&self, other: &str) -> bool {
        self.text == other
    }
}

impl<R> PartialEq<&str> for Text<R> {
    fn eq(&self, other: &&str) -> bool {
        self.text == *other
    }
}

impl<R> PartialEq<Text<R>> for str {
    fn eq(&self, other: &Text<R>) -> bool {
        self == other.text
    }
}

impl<R> PartialEq<Text<R>> for String {
    fn eq(&self, other: &Text<R>) -> bool {
        *self == other.text
    }
}

impl<R> Serialize for Text<R> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.text)
    }
}

impl<'de, R: TextRule> Deserialize<'de> for Text<R> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        read_checked(d, Shape::Str, "a string", |raw: String| {
            Self::new(raw).map_err(|e| e.to_string())
        })
    }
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

/// The state a step sets: lambda within the family's range
/// ([`crate::analysis::frequency::lambda_range_s`]), w > 0, a family (if any) that is valid
/// and within [`MAX_FAMILY_MEMBERS`] and [`MAX_LABEL_CHARS`]. A refused value's error is at
/// the state's closing `}` and names the field.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StepState {
    pub lambda_s: f64,
    pub omega_rad_s: f64,
    pub view: View,
    pub layers: Layers,
    /// Step amplitudes, rev (None: the app's default).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub step_amplitudes_rev: Option<StepAmplitudes>,
    /// The family's members (None: Table 2), in the session file's member format.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub family: Option<Vec<Member>>,
}

/// A [`StepState`] as written, before its values are checked.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawStepState {
    lambda_s: f64,
    omega_rad_s: f64,
    #[serde(default)]
    view: View,
    #[serde(default)]
    layers: Layers,
    #[serde(default)]
    step_amplitudes_rev: Option<StepAmplitudes>,
    #[serde(default)]
    family: Option<Vec<Member>>,
}

impl StepState {
    fn from_raw(raw: RawStepState) -> Result<Self, String> {
        let state = StepState {
            lambda_s: raw.lambda_s,
            omega_rad_s: raw.omega_rad_s,
            view: raw.view,
            layers: raw.layers,
            step_amplitudes_rev: raw.step_amplitudes_rev,
            family: raw.family,
        };
        match state.check_values() {
            Ok(()) => Ok(state),
            Err((field, why)) => Err(format!("state.{field}: {why}")),
        }
    }
}

impl<'de> Deserialize<'de> for StepState {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        read_checked(d, Shape::Map, "a step's state (an object)", Self::from_raw)
    }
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

/// A task: what the student reads, and what is checked. Its kind's fields and values (a
/// tolerance in (0, 1], a w > 0) are checked as it is read; a refused one's error is at the
/// task's closing `}`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Task {
    pub prompt: Prompt,
    #[serde(flatten)]
    pub kind: TaskKind,
}

/// A task as written: serde cannot refuse unknown fields of a flattened enum, so the task is
/// read flat and its fields checked against its kind.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTask {
    prompt: Prompt,
    kind: String,
    test: Option<LessonTest>,
    curve: Option<PeakCurve>,
    tolerance: Option<f64>,
    omega_rad_s: Option<f64>,
}

impl Task {
    fn from_raw(raw: RawTask) -> Result<Self, String> {
        // Each kind's fields; every other optional field must be absent.
        let needs: &[&str] = match raw.kind.as_str() {
            "lambda_limit" => &["test", "tolerance"],
            "omega_peak" => &["curve", "tolerance"],
            "cpr_edge" => &["omega_rad_s"],
            "largest_spread" => &[],
            other => {
                return Err(format!(
                    "task kind: unknown kind `{other}`, expected one of `lambda_limit`, \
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
        match kind {
            TaskKind::LambdaLimit { tolerance, .. } | TaskKind::OmegaPeak { tolerance, .. }
                if !(tolerance.is_finite() && tolerance > 0.0 && tolerance <= 1.0) =>
            {
                Err(format!("task.tolerance: {tolerance} is not in (0, 1]"))
            }
            TaskKind::CprEdge { omega_rad_s }
                if !(omega_rad_s.is_finite() && omega_rad_s > 0.0) =>
            {
                Err(format!("task.omega_rad_s: {omega_rad_s} is not > 0"))
            }
            _ => Ok(Task {
                prompt: raw.prompt,
                kind,
            }),
        }
    }
}

impl<'de> Deserialize<'de> for Task {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        read_checked(d, Shape::Map, "a task (an object)", Self::from_raw)
    }
}

/// One step of a lesson.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Step {
    pub id: StepId,
    pub title: StepTitle,
    /// The paper's section (e.g. "2.2.2.1").
    pub section: Section,
    pub text: StepText,
    /// At most one equation, in plain text.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub equation: Option<Equation>,
    pub state: StepState,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub highlight: Vec<Highlight>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub task: Option<Task>,
}

/// A lesson's steps: 1 to [`MAX_STEPS`], with distinct ids. Read step by step, so that a step
/// past the limit or with an id taken before is refused at its own closing `}` (an empty list
/// at its `]`).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(transparent)]
pub struct Steps(Vec<Step>);

impl std::ops::Deref for Steps {
    type Target = [Step];
    fn deref(&self) -> &[Step] {
        &self.0
    }
}

impl<'a> IntoIterator for &'a Steps {
    type Item = &'a Step;
    type IntoIter = std::slice::Iter<'a, Step>;
    fn into_iter(self) -> Self::IntoIter {
        self.0.iter()
    }
}

impl<'de> Deserialize<'de> for Steps {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct StepsVisitor;
        impl<'de> Visitor<'de> for StepsVisitor {
            type Value = Steps;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a list of steps")
            }
            fn visit_seq<A: de::SeqAccess<'de>>(self, mut seq: A) -> Result<Steps, A::Error> {
                let mut steps: Vec<Step> = Vec::new();
                while let Some(step) = seq.next_element_seed(NextStep { before: &steps })? {
                    steps.push(step);
                }
                if steps.is_empty() {
                    return Err(de::Error::custom(format!(
                        "lesson steps: 0 steps; a lesson has 1 to {MAX_STEPS} steps"
                    )));
                }
                Ok(Steps(steps))
            }
        }
        d.deserialize_seq(StepsVisitor)
    }
}

/// The next step of a list, checked against the steps before it (their number and ids).
struct NextStep<'a> {
    before: &'a [Step],
}

impl<'de> de::DeserializeSeed<'de> for NextStep<'_> {
    type Value = Step;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Step, D::Error> {
        let before = self.before;
        read_checked(d, Shape::Map, "a step (an object)", |step: Step| {
            let n = before.len() + 1;
            if n > MAX_STEPS {
                return Err(format!(
                    "lesson steps: {n} steps or more; a lesson has 1 to {MAX_STEPS} steps"
                ));
            }
            match before.iter().position(|s| s.id == step.id) {
                Some(first) => Err(format!(
                    "step {n} id: '{}' appears twice (step {} has it)",
                    step.id,
                    first + 1
                )),
                None => Ok(step),
            }
        })
    }
}

/// A lesson: an id (the share link's `lesson=`), a title and its steps. Read through serde
/// (a teacher's file, a saved session), its id may not be a built-in lesson's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Lesson {
    pub id: LessonId,
    pub title: LessonTitle,
    pub steps: Steps,
}

/// A built-in lesson as written: a [`Lesson`] whose id may be reserved.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BuiltinLesson {
    id: Text<rules::BuiltinLessonId>,
    title: LessonTitle,
    steps: Steps,
}

/// The lessons shipped in the binary (and the .wasm).
pub fn builtin_lessons() -> &'static [Lesson] {
    static LESSONS: OnceLock<Vec<Lesson>> = OnceLock::new();
    LESSONS.get_or_init(|| {
        BUILTIN_SOURCES
            .iter()
            .map(|(name, text)| {
                // A shipped lesson that does not load is a programming error, caught by the
                // tests (tests/core/lessons.rs loads every one).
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
        let raw: BuiltinLesson =
            serde_json::from_str(text).map_err(|e| LessonError::from_json(e, source_name))?;
        Ok(Lesson {
            id: Text {
                text: raw.id.text,
                rule: PhantomData,
            },
            title: raw.title,
            steps: raw.steps,
        })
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
    fn check_values(&self) -> Result<(), (&'static str, String)> {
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
    fn ids_are_checked() {
        assert!(valid_id("paper"));
        assert!(valid_id("k_n-peak2"));
        assert!(!valid_id(""));
        assert!(!valid_id("Paper"));
        assert!(!valid_id("a b"));
    }
}
