//! The lesson file's schema: the lesson, its steps, the state each step sets, what it
//! highlights and its task. What a lesson may not hold is refused as serde reads it, with
//! serde_json's position of the refused value's end (see `checked`): the strings by their
//! types ([`super::text`]), the number of steps and their distinct ids by [`Steps`], a step's
//! lambda (within the family's range, [`crate::analysis::frequency::lambda_range_s`]), w and
//! family by [`StepState`], a task's fields and values by [`Task`].

use super::checked::{Shape, read_checked};
use super::text::{
    Equation, LessonId, LessonTitle, Prompt, Section, StepId, StepText, StepTitle, Text, rules,
};
use super::{MAX_FAMILY_MEMBERS, MAX_LABEL_CHARS, MAX_STEPS};
use crate::model::{Family, Member, ModelError, PlantParams};
use crate::sim::StepAmplitudes;
use serde::de::{self, Deserializer, Visitor};
use serde::{Deserialize, Serialize};
use std::fmt;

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
    /// The controller plane: the design point among the robustly stable gains.
    Plane,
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
    family: Option<Vec<RawMember>>,
}

/// A family member as written (the session file's member format), before its parameters are
/// checked: a refused one is the state's error, named `state.family`.
#[derive(Deserialize)]
struct RawMember {
    label: String,
    #[serde(default)]
    amplitude_rev: Option<f64>,
    #[serde(rename = "K")]
    k: f64,
    tau: f64,
    theta: f64,
}

impl RawMember {
    fn checked(self) -> Result<Member, ModelError> {
        Ok(Member {
            label: self.label,
            amplitude_rev: self.amplitude_rev,
            params: PlantParams::new(self.k, self.tau, self.theta)?,
        })
    }
}

impl StepState {
    fn from_raw(raw: RawStepState) -> Result<Self, String> {
        let family = raw
            .family
            .map(|members| members.into_iter().map(RawMember::checked).collect())
            .transpose()
            .map_err(|e: ModelError| format!("state.family: {e}"))?;
        let state = StepState {
            lambda_s: raw.lambda_s,
            omega_rad_s: raw.omega_rad_s,
            view: raw.view,
            layers: raw.layers,
            step_amplitudes_rev: raw.step_amplitudes_rev,
            family,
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
    pub const ALL: [View; 6] = [
        View::Overview,
        View::Nyquist,
        View::Curves,
        View::Steps,
        View::Family,
        View::Plane,
    ];

    /// The view's name in lesson files and links.
    pub fn name(self) -> &'static str {
        match self {
            View::Overview => "overview",
            View::Nyquist => "nyquist",
            View::Curves => "curves",
            View::Steps => "steps",
            View::Family => "family",
            View::Plane => "plane",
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
            View::Plane => "Plane",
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
    RobustKp { ratio: f64 },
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
    ratio: Option<f64>,
}

impl Task {
    fn from_raw(raw: RawTask) -> Result<Self, String> {
        // Each kind's fields; every other optional field must be absent.
        let needs: &[&str] = match raw.kind.as_str() {
            "lambda_limit" => &["test", "tolerance"],
            "omega_peak" => &["curve", "tolerance"],
            "cpr_edge" => &["omega_rad_s"],
            "largest_spread" => &[],
            "robust_kp" => &["ratio"],
            other => {
                return Err(format!(
                    "task kind: unknown kind `{other}`, expected one of `lambda_limit`, \
                     `omega_peak`, `cpr_edge`, `largest_spread`, `robust_kp`"
                ));
            }
        };
        let present = [
            ("test", raw.test.is_some()),
            ("curve", raw.curve.is_some()),
            ("tolerance", raw.tolerance.is_some()),
            ("omega_rad_s", raw.omega_rad_s.is_some()),
            ("ratio", raw.ratio.is_some()),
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
        let fields = (
            raw.test,
            raw.curve,
            raw.tolerance,
            raw.omega_rad_s,
            raw.ratio,
        );
        let kind = match fields {
            (Some(test), None, Some(tolerance), None, None) => {
                TaskKind::LambdaLimit { test, tolerance }
            }
            (None, Some(curve), Some(tolerance), None, None) => {
                TaskKind::OmegaPeak { curve, tolerance }
            }
            (None, None, None, Some(omega_rad_s), None) => TaskKind::CprEdge { omega_rad_s },
            (None, None, None, None, Some(ratio)) => TaskKind::RobustKp { ratio },
            (None, None, None, None, None) => TaskKind::LargestSpread,
            // The checks above leave only the five shapes.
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
            TaskKind::RobustKp { ratio }
                if !(ratio.is_finite() && (1.0..=100.0).contains(&ratio)) =>
            {
                Err(format!("task.ratio: {ratio} is not in [1, 100]"))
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
/// (a teacher's file, a saved session), its id may not be a built-in lesson's
/// ([`rules::TeacherLessonId`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Lesson {
    #[serde(deserialize_with = "teacher_lesson_id")]
    pub id: LessonId,
    pub title: LessonTitle,
    pub steps: Steps,
}

/// A teacher's lesson id, refused at its closing quote when it is reserved.
fn teacher_lesson_id<'de, D: Deserializer<'de>>(d: D) -> Result<LessonId, D::Error> {
    Text::<rules::TeacherLessonId>::deserialize(d).map(Text::into_lesson_id)
}

/// A built-in lesson as written: a [`Lesson`] whose id may be reserved.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct BuiltinLesson {
    id: LessonId,
    title: LessonTitle,
    steps: Steps,
}

impl From<BuiltinLesson> for Lesson {
    fn from(raw: BuiltinLesson) -> Self {
        Lesson {
            id: raw.id,
            title: raw.title,
            steps: raw.steps,
        }
    }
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
