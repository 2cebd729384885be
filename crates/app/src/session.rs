//! The persistent state: the [`Session`], everything the user chose and nothing derived.
//!
//! It is the one serialised struct (eframe persistence natively, the browser's local storage,
//! Save session's JSON files, the share link's subset [`crate::share::ShareState`]).
//! [`Session::validate`] checks it whole before it replaces anything: a session that does not
//! validate never reaches [`crate::derived::Derived`].

use robust_servo_core::analysis::Plane;
use robust_servo_core::lesson::{Highlight, Lesson, LessonError, LessonId, Step};
use robust_servo_core::model::{
    Controller, ControllerError, ControllerKind, Family, ModelError, Param, UncertainPlant,
};
use robust_servo_core::sim::{StepAmplitudes, StepAmplitudesError};
use serde::{Deserialize, Serialize};

/// Why a session is refused (a file, a link or an edit); the current state is kept.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SessionError {
    #[error(transparent)]
    Family(#[from] ModelError),
    #[error("lambda = {lambda_s} s is outside {lo:.3e} .. {hi:.3e} s (this family's range)")]
    LambdaOutOfRange { lambda_s: f64, lo: f64, hi: f64 },
    #[error("w = {omega_rad_s} rad/s is outside {lo} .. {hi} rad/s (this family's range)")]
    OmegaOutOfRange { omega_rad_s: f64, lo: f64, hi: f64 },
    #[error(transparent)]
    StepAmplitudes(#[from] StepAmplitudesError),
    #[error("the design's controller is refused: {0}")]
    Controller(#[from] ControllerError),
    #[error("the Nyquist view box is not finite")]
    NyquistBox,
    #[error("{file}: not a session file: {message}")]
    NotASession { file: String, message: String },
    #[error("the lesson '{0}' is not available (only built-in lessons and the last opened file)")]
    UnknownLesson(LessonId),
    #[error("lesson '{lesson}' has {steps} steps, not a step {step}")]
    NoSuchStep {
        lesson: LessonId,
        step: usize,
        steps: usize,
    },
    #[error(transparent)]
    Lesson(#[from] LessonError),
    #[error("{source_name}: the lesson id '{id}' is a built-in lesson's; give the file another id")]
    LessonIdTaken { source_name: String, id: LessonId },
    #[error("{file}: {error}")]
    InFile {
        file: String,
        error: Box<SessionError>,
    },
    /// A value refused in a session file, at the line of its field.
    #[error("{file}: line {line}: field `{field}`: {error}")]
    InField {
        file: String,
        line: usize,
        /// Its keys from the top, joined by dots (`options.step_amplitudes_rev`).
        field: String,
        error: Box<SessionError>,
    },
}

impl SessionError {
    /// The session file's field that a validation error is about: its keys from the top.
    fn field(&self) -> Option<&'static [&'static str]> {
        Some(match self {
            SessionError::Family(_) => &["family"],
            SessionError::LambdaOutOfRange { .. } => &["lambda_s"],
            SessionError::OmegaOutOfRange { .. } => &["omega_rad_s"],
            SessionError::StepAmplitudes(_) => &["options", "step_amplitudes_rev"],
            SessionError::Controller(_) => &["design"],
            SessionError::NyquistBox => &["nyquist_box"],
            SessionError::UnknownLesson(_) => &["lesson", "active", "lesson_id"],
            SessionError::NoSuchStep { .. } => &["lesson", "active", "step"],
            SessionError::Lesson(_) => &["lesson", "custom"],
            _ => return None,
        })
    }
}

/// A session file's error `e` at the line and field of `text` it is about, or in the file.
fn in_file(text: &str, source: &str, e: SessionError) -> SessionError {
    let file = source.to_string();
    match e
        .field()
        .and_then(|path| line_of_field(text, path).map(|line| (path.join("."), line)))
    {
        Some((field, line)) => SessionError::InField {
            file,
            line,
            field,
            error: Box::new(e),
        },
        None => SessionError::InFile {
            file,
            error: Box::new(e),
        },
    }
}

/// The 1-based line of `text` (JSON) where serde_json reads the key at `path` (object keys
/// from the top level down), or None when there is no such key. The parser finds it, so a key
/// of the same name elsewhere (a lesson step's own `lambda_s`) or inside a string is never
/// taken for it: the walk descends along `path`, skips every other value unread, and stops
/// with a marker error right after the last key, which serde_json tags with its position.
fn line_of_field(text: &str, path: &[&str]) -> Option<usize> {
    use serde::de::{self, DeserializeSeed, Deserializer, IgnoredAny, MapAccess, Visitor};
    const FOUND: &str = "the field is here";
    struct Walk<'p>(&'p [&'p str]);
    impl<'de> DeserializeSeed<'de> for Walk<'_> {
        type Value = ();
        fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
            d.deserialize_any(self)
        }
    }
    impl<'de> Visitor<'de> for Walk<'_> {
        type Value = ();
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("an object")
        }
        // Any other value on the path is a mismatch: serde's "invalid type" error, not FOUND.
        fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<(), A::Error> {
            let Some((first, rest)) = self.0.split_first() else {
                return Ok(());
            };
            while let Some(key) = map.next_key::<std::borrow::Cow<'de, str>>()? {
                if key == *first {
                    if rest.is_empty() {
                        return Err(de::Error::custom(FOUND));
                    }
                    return map.next_value_seed(Walk(rest));
                }
                map.next_value::<IgnoredAny>()?;
            }
            Ok(())
        }
    }
    let mut de = serde_json::Deserializer::from_str(text);
    match Walk(path).deserialize(&mut de) {
        Err(e) if e.to_string().starts_with(FOUND) => Some(e.line()),
        _ => None,
    }
}

/// lambda slider range for the paper's family, seconds (log scale); other families get it
/// divided by [`robust_servo_core::analysis::frequency::display_scale`] ([`display_lambda_range_s`]).
pub const LAMBDA_RANGE_S: (f64, f64) = (0.05, 2.0);
/// w slider and curve-view range for the paper's family, rad/s (log scale); other families
/// get it times [`robust_servo_core::analysis::frequency::display_scale`] ([`display_omega_range_rad_s`]).
pub const OMEGA_RANGE_RAD_S: (f64, f64) = (0.1, 300.0);

/// The lambda slider's range for a family (s), widened to include `extra` values (the
/// lambda_min of both tests, the current lambda) within a factor of 2.
pub fn display_lambda_range_s(plant: &UncertainPlant, extra: &[f64]) -> (f64, f64) {
    let f = robust_servo_core::analysis::frequency::display_scale(plant);
    let (mut lo, mut hi) = (LAMBDA_RANGE_S.0 / f, LAMBDA_RANGE_S.1 / f);
    for &x in extra.iter().filter(|x| x.is_finite() && **x > 0.0) {
        lo = lo.min(x / 2.0);
        hi = hi.max(x * 2.0);
    }
    (lo, hi)
}

/// The lambda and w that `Home` returns to for a family: the paper's design (lambda = 0.265 s,
/// w = 5 rad/s) moved with the family's display scale like the ranges, so that it sits at the
/// same place on each slider.
pub fn home_lambda_omega(plant: &UncertainPlant) -> (f64, f64) {
    let f = robust_servo_core::analysis::frequency::display_scale(plant);
    (PAPER_LAMBDA_S / f, PAPER_OMEGA_RAD_S * f)
}

/// One keyboard step of a log-scale value: `value` times (`up`) or divided by `ratio`,
/// rounded to a round value, always strictly beyond `value` in the step's direction. The
/// quantum is 0.005, 0.01 or 0.02 of the value's decade for mantissas in [1, 2), [2, 5) and
/// [5, 10): 0.265 -> 0.269 -> 0.273 for a 1.5 % step, 0.1 -> 0.1015. It is at most 0.5 % of
/// the value, so a step lies within a quarter of a per cent of `ratio` either way, and a
/// 1.5 % step never jumps over a 2 % window (a lesson's "within 2 % of the limit").
pub fn key_step(value: f64, up: bool, ratio: f64) -> f64 {
    let target = if up { value * ratio } else { value / ratio };
    if !(target.is_finite() && target > 0.0) {
        return value;
    }
    let exponent = target.log10().floor() as i32;
    let mantissa = target / 10f64.powi(exponent);
    // The quantum is q 10^(exponent - 3), q in {5, 10, 20}: 0.2 % to 0.5 % of the value.
    let q = if mantissa < 2.0 {
        5.0
    } else if mantissa < 5.0 {
        10.0
    } else {
        20.0
    };
    // n q 10^e as the nearest double to that decimal (integer over an exact power of ten).
    let decimal = |n: f64| {
        let e = exponent - 3;
        if e >= 0 {
            n * q * 10f64.powi(e)
        } else {
            n * q / 10f64.powi(-e)
        }
    };
    let k = (target / decimal(1.0)).round();
    let rounded = decimal(k);
    // A step of more than 0.5 % never rounds back to `value`; a smaller one could: then the
    // next quantum in the step's direction.
    match up {
        true if rounded <= value => decimal(k + 1.0),
        false if rounded >= value => decimal(k - 1.0),
        _ => rounded,
    }
}

/// The w slider's and the curve view's range for a family, rad/s.
pub fn display_omega_range_rad_s(plant: &UncertainPlant) -> (f64, f64) {
    let f = robust_servo_core::analysis::frequency::display_scale(plant);
    (OMEGA_RANGE_RAD_S.0 * f, OMEGA_RANGE_RAD_S.1 * f)
}
/// The paper's design, lambda = 0.265 s.
pub const PAPER_LAMBDA_S: f64 = 0.265;
/// The w at which the Nyquist view opens for the paper's family, rad/s.
pub const PAPER_OMEGA_RAD_S: f64 = 5.0;

/// Which view fills the central area (the library's, which lessons name too).
pub use robust_servo_core::lesson::View;

/// Light or dark theme, or the projector's: light, pure white and black, stronger colours.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum ThemeChoice {
    #[default]
    Light,
    Dark,
    Projector,
}

/// The lesson open in the app.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActiveLesson {
    pub lesson_id: LessonId,
    /// 0-based (links and the panel show it 1-based).
    pub step: usize,
    /// The student's choice in a choice task (K, tau or theta).
    #[serde(default)]
    pub answer: Option<Param>,
    /// The step's task was already solved when the step was opened (the panel says "solved
    /// before"; a first solve does not).
    #[serde(default)]
    pub solved_before: bool,
}

impl ActiveLesson {
    /// Step `step` of a lesson, opened now, with what `progress` says was solved.
    pub fn open(progress: &LessonProgress, lesson_id: &LessonId, step: usize) -> Self {
        let solved_before = progress
            .lesson(lesson_id)
            .and_then(|l| l.steps.get(step))
            .is_some_and(|s| progress.is_solved(lesson_id, &s.id));
        Self {
            lesson_id: lesson_id.clone(),
            step,
            answer: None,
            solved_before,
        }
    }
}

/// Where the user is in the lessons and what they solved: persisted with the session.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct LessonProgress {
    pub active: Option<ActiveLesson>,
    /// A teacher's lesson opened from a file, kept so that a restored session finds it again.
    pub custom: Option<Lesson>,
    /// The solved tasks, as "lesson/step".
    pub solved: Vec<String>,
}

impl LessonProgress {
    /// A lesson by id: the opened file's, else a built-in one.
    pub fn lesson(&self, id: &str) -> Option<&Lesson> {
        match &self.custom {
            Some(l) if l.id == id => Some(l),
            _ => robust_servo_core::lesson::builtin(id),
        }
    }

    /// The open lesson, its step index and the step.
    pub fn current(&self) -> Option<(&Lesson, usize, &Step)> {
        let a = self.active.as_ref()?;
        let lesson = self.lesson(&a.lesson_id)?;
        lesson.steps.get(a.step).map(|s| (lesson, a.step, s))
    }

    /// Whether the open step highlights `h`.
    pub fn highlights(&self, h: Highlight) -> bool {
        self.current()
            .is_some_and(|(_, _, s)| s.highlight.contains(&h))
    }

    /// Whether a step's task was solved.
    pub fn is_solved(&self, lesson_id: &str, step_id: &str) -> bool {
        self.solved
            .iter()
            .any(|k| *k == solved_key(lesson_id, step_id))
    }

    fn validate(&self) -> Result<(), SessionError> {
        if let Some(a) = &self.active {
            let lesson = self
                .lesson(&a.lesson_id)
                .ok_or_else(|| SessionError::UnknownLesson(a.lesson_id.clone()))?;
            if a.step >= lesson.steps.len() {
                return Err(SessionError::NoSuchStep {
                    lesson: a.lesson_id.clone(),
                    step: a.step + 1,
                    steps: lesson.steps.len(),
                });
            }
        }
        Ok(())
    }
}

/// The key of a solved task.
pub fn solved_key(lesson_id: &str, step_id: &str) -> String {
    format!("{lesson_id}/{step_id}")
}

/// A rectangle of the Nyquist plane chosen by pan / zoom (None in the session: fit automatically).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NyquistBox {
    pub center_re: f64,
    pub center_im: f64,
    /// Nyquist units per screen point.
    pub units_per_point: f64,
}

/// What the views show.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ViewOptions {
    pub show_ribbon: bool,
    pub show_members: bool,
    pub show_disk: bool,
    pub show_nominal_curve: bool,
    /// The worst member's Nyquist curve (its point at w is always marked).
    pub show_worst_curve: bool,
    pub show_l_curve: bool,
    pub show_t0_curve: bool,
    pub normalised_steps: bool,
    pub show_linear_band: bool,
    /// Step amplitudes, revolutions.
    pub step_amplitudes_rev: StepAmplitudes,
    /// Presentation mode: a larger UI scale, thicker lines, bigger markers (a projector).
    pub presentation: bool,
}

impl Default for ViewOptions {
    fn default() -> Self {
        Self {
            show_ribbon: false,
            show_members: true,
            show_disk: true,
            show_nominal_curve: true,
            show_worst_curve: false,
            show_l_curve: false,
            show_t0_curve: false,
            normalised_steps: false,
            show_linear_band: true,
            step_amplitudes_rev: StepAmplitudes::fig7(),
            presentation: false,
        }
    }
}

/// The controller every view analyses: the IMC-PD of the session's lambda (the default; the
/// lambda slider sets it), or a free design point of the controller plane.
///
/// In a session file: `"design": {"mode": "imc_pd"}` or `"design": {"mode": "free",
/// "controller": "pd", "kp": 1.45, "kd_s": 0.36}` (a term left out is 0).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "mode", rename_all = "snake_case", from = "DesignFields")]
pub enum Design {
    /// Kc = 1/(lambda K0), Td = tau0 (Eqs. 18-20), at the session's lambda.
    #[default]
    ImcPd,
    /// C = Kp + Ki/s + Kd s/(Tf s + 1), the gains as chosen.
    Free(FreeController),
}

/// [`Design`] as a file holds it: the IMC-PD as a struct variant, so that a key beside its
/// `mode` is refused as every other unknown key is (serde ignores extra keys of a unit
/// variant).
#[derive(Deserialize)]
#[serde(tag = "mode", rename_all = "snake_case", deny_unknown_fields)]
enum DesignFields {
    ImcPd {},
    Free(FreeController),
}

impl From<DesignFields> for Design {
    fn from(d: DesignFields) -> Self {
        match d {
            DesignFields::ImcPd {} => Design::ImcPd,
            DesignFields::Free(f) => Design::Free(f),
        }
    }
}

/// A free PD, PI or PID design point: the core's checked controller C(s) = Kp + Ki/s +
/// Kd s/(Tf s + 1) and the kind of plane it is a point of (a PID at Ki = 0 is a point of the
/// PID plane). Built only by its checking constructors, serde's included: a session file or a
/// link never holds a controller the core refuses.
///
/// Its JSON: `{"controller": "pd", "kp": 1.45, "kd_s": 0.36}` (`ki_per_s`, `kd_s`, `tf_s`
/// left out are 0).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "FreeControllerFields", into = "FreeControllerFields")]
pub struct FreeController {
    kind: ControllerKind,
    controller: Controller,
}

/// A free design point's JSON before it is checked (the session file's field names).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct FreeControllerFields {
    /// Which plane it lives in: `pd` (Kp, Kd), `pi` (Kp, Ki) or `pid` ((Kp, Kd) at its Ki).
    controller: ControllerKind,
    /// Proportional gain Kp, V/rev.
    kp: f64,
    /// Integral gain Ki, V/(rev s).
    #[serde(default)]
    ki_per_s: f64,
    /// Derivative gain Kd, V s/rev.
    #[serde(default)]
    kd_s: f64,
    /// Derivative filter time constant Tf, s.
    #[serde(default)]
    tf_s: f64,
}

impl TryFrom<FreeControllerFields> for FreeController {
    type Error = ControllerError;
    fn try_from(f: FreeControllerFields) -> Result<Self, ControllerError> {
        Self::new(f.controller, f.kp, f.ki_per_s, f.kd_s, f.tf_s)
    }
}

impl From<FreeController> for FreeControllerFields {
    fn from(f: FreeController) -> Self {
        let c = f.controller;
        Self {
            controller: f.kind,
            kp: c.kp(),
            ki_per_s: c.ki(),
            kd_s: c.kd(),
            tf_s: c.tf_s(),
        }
    }
}

impl FreeController {
    /// The design point of kind `kind` with these gains, checked
    /// ([`Controller::of_kind`]: a term the kind lacks must be 0).
    pub fn new(
        kind: ControllerKind,
        kp: f64,
        ki_per_s: f64,
        kd_s: f64,
        tf_s: f64,
    ) -> Result<Self, ControllerError> {
        Ok(Self {
            kind,
            controller: Controller::of_kind(kind, kp, ki_per_s, kd_s, tf_s)?,
        })
    }

    /// The design point at `point` of `plane` ([`Plane::controller_at`]).
    pub fn at(plane: &Plane, point: [f64; 2]) -> Result<Self, ControllerError> {
        Ok(Self {
            kind: plane.controller_kind(),
            controller: plane.controller_at(point)?,
        })
    }

    /// A controller as the design point of its own kind's plane.
    pub fn of(c: &Controller) -> Self {
        Self {
            kind: c.kind(),
            controller: *c,
        }
    }

    /// The design point of `c` in the plane of kind `kind` through it ([`Plane::of`]): the
    /// gains that plane lacks dropped.
    pub fn onto(kind: ControllerKind, c: &Controller) -> Result<Self, ControllerError> {
        let plane = Plane::of(kind, c);
        Self::at(&plane, plane.point_of(c))
    }

    /// Which plane it lives in.
    pub fn kind(&self) -> ControllerKind {
        self.kind
    }

    /// The checked controller.
    pub fn controller(&self) -> Controller {
        self.controller
    }

    /// The plane it is a point of.
    pub fn plane(&self) -> Plane {
        Plane::of(self.kind, &self.controller)
    }

    /// Its coordinates in its plane.
    pub fn point(&self) -> [f64; 2] {
        self.plane().point_of(&self.controller)
    }
}

/// Why the design of a session file is refused, where it is its controller (serde reads the
/// design through [`FreeController`]'s checking constructor, so the whole file fails to
/// parse; the design read alone says why).
fn design_refusal(text: &str) -> Option<ControllerError> {
    let value: serde_json::Value = serde_json::from_str(text).ok()?;
    let mut design = value.get("design")?.as_object()?.clone();
    if design.remove("mode")?.as_str()? != "free" {
        return None;
    }
    let fields: FreeControllerFields =
        serde_json::from_value(serde_json::Value::Object(design)).ok()?;
    FreeController::try_from(fields).err()
}

impl Design {
    /// The free design point, if any.
    pub fn free(&self) -> Option<&FreeController> {
        match self {
            Design::ImcPd => None,
            Design::Free(f) => Some(f),
        }
    }
}

/// Everything the user chose: the only persistent state. Read only whole and checked
/// ([`Session::from_json`]): a key it does not know (a typo, `lambda` for `lambda_s`) is
/// refused with its line, as lessons refuse theirs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Session {
    pub family: Family,
    pub lambda_s: f64,
    /// The controller the views analyse (the IMC-PD of `lambda_s` unless a free point).
    pub design: Design,
    pub omega_rad_s: f64,
    pub view: View,
    pub theme: ThemeChoice,
    pub options: ViewOptions,
    pub nyquist_box: Option<NyquistBox>,
    /// The lesson open, and the tasks solved.
    pub lesson: LessonProgress,
}

impl Default for Session {
    fn default() -> Self {
        Self {
            family: Family::table2(),
            lambda_s: PAPER_LAMBDA_S,
            design: Design::ImcPd,
            omega_rad_s: PAPER_OMEGA_RAD_S,
            view: View::Overview,
            theme: ThemeChoice::Light,
            options: ViewOptions::default(),
            nyquist_box: None,
            lesson: LessonProgress::default(),
        }
    }
}

impl Session {
    /// The session as pretty JSON (the file format of Save session).
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
    }

    /// Reads a session JSON file; checks it fully before it replaces anything.
    pub fn from_json(text: &str, source: &str) -> Result<Self, SessionError> {
        let session: Session =
            serde_json::from_str(text).map_err(|e| match design_refusal(text) {
                Some(refused) => in_file(text, source, SessionError::Controller(refused)),
                None => SessionError::NotASession {
                    file: source.to_string(),
                    message: e.to_string(),
                },
            })?;
        session.validate().map_err(|e| in_file(text, source, e))?;
        Ok(session)
    }

    /// lambda and w in range for the family, a free design's controller checked for it (a
    /// family is valid by construction).
    pub fn validate(&self) -> Result<(), SessionError> {
        let in_range = |v: f64, (lo, hi): (f64, f64)| v.is_finite() && v >= lo && v <= hi;
        // lambda: what the analysis accepts for this family; w: the family's w range.
        let plant = self.family.uncertain_plant();
        let [l_lo, l_hi] = robust_servo_core::analysis::frequency::lambda_range_s(&plant);
        if !in_range(self.lambda_s, (l_lo, l_hi)) {
            return Err(SessionError::LambdaOutOfRange {
                lambda_s: self.lambda_s,
                lo: l_lo,
                hi: l_hi,
            });
        }
        let (w_lo, w_hi) = display_omega_range_rad_s(&plant);
        if !in_range(self.omega_rad_s, (w_lo, w_hi)) {
            return Err(SessionError::OmegaOutOfRange {
                omega_rad_s: self.omega_rad_s,
                lo: w_lo,
                hi: w_hi,
            });
        }
        if let Design::Free(f) = &self.design {
            f.controller().check_loop(&plant)?;
        }
        if let Some(b) = self.nyquist_box
            && !(b.center_re.is_finite() && b.center_im.is_finite() && b.units_per_point > 0.0)
        {
            return Err(SessionError::NyquistBox);
        }
        self.lesson.validate()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_free_design_round_trips_and_old_files_load_as_the_imc_pd() {
        let session = Session {
            design: Design::Free(
                FreeController::new(ControllerKind::Pid, 1.2, 0.3, 0.25, 0.01).unwrap(),
            ),
            view: View::Plane,
            ..Session::default()
        };
        let text = session.to_json();
        assert!(text.contains("\"mode\": \"free\""), "{text}");
        assert_eq!(Session::from_json(&text, "s.json").unwrap(), session);
        // A file without the design is the IMC-PD of its lambda.
        let old = Session::default()
            .to_json()
            .replace("  \"design\": {\n    \"mode\": \"imc_pd\"\n  },\n", "");
        assert!(!old.contains("design"), "{old}");
        assert_eq!(
            Session::from_json(&old, "old.json").unwrap().design,
            Design::ImcPd
        );
    }

    #[test]
    fn the_field_line_is_the_parsers_not_the_first_match_in_the_text() {
        let text = "{\n  \"note\": \"\\\"lambda_s\\\": 1\",\n  \"lesson\": {\"state\": {\"lambda_s\": 1}},\n  \"lambda_s\": 2,\n  \"options\": {\n    \"x\": [{\"step\": 1}],\n    \"step\": 3\n  }\n}";
        assert_eq!(line_of_field(text, &["lambda_s"]), Some(4), "{text}");
        assert_eq!(
            line_of_field(text, &["lesson", "state", "lambda_s"]),
            Some(3)
        );
        assert_eq!(line_of_field(text, &["options", "step"]), Some(7));
        assert_eq!(line_of_field(text, &["options", "missing"]), None);
        assert_eq!(line_of_field(text, &["note", "lambda_s"]), None);
        assert_eq!(line_of_field("not json", &["lambda_s"]), None);
    }

    #[test]
    fn a_nested_field_is_named_by_its_path() {
        let mut session = Session::default();
        session.lesson.active = Some(ActiveLesson {
            lesson_id: LessonId::new("no-such-lesson").unwrap(),
            step: 0,
            answer: None,
            solved_before: false,
        });
        let text = session.to_json();
        let line = text
            .lines()
            .position(|l| l.contains("\"lesson_id\""))
            .unwrap()
            + 1;
        let e = Session::from_json(&text, "s.json").unwrap_err().to_string();
        assert!(
            e.starts_with(&format!(
                "s.json: line {line}: field `lesson.active.lesson_id`"
            )),
            "{e}"
        );
    }

    #[test]
    fn an_open_lesson_id_is_checked_as_the_file_is_read() {
        let mut session = Session::default();
        session.lesson.active = Some(ActiveLesson {
            lesson_id: LessonId::paper(),
            step: 0,
            answer: None,
            solved_before: false,
        });
        let text = session.to_json().replace("\"paper\"", "\"No!\"");
        let e = Session::from_json(&text, "s.json").unwrap_err().to_string();
        assert!(
            e.starts_with("s.json: ") && e.contains("lesson id: 'No!' must be 1 to 40"),
            "{e}"
        );
    }

    #[test]
    fn a_bad_design_is_refused_at_its_line_and_field() {
        let good = Session {
            design: Design::Free(
                FreeController::new(ControllerKind::Pd, 1.0, 0.0, 0.3, 0.0).unwrap(),
            ),
            ..Session::default()
        }
        .to_json();
        let line = good.lines().position(|l| l.contains("\"design\"")).unwrap() + 1;
        for (from, to, why) in [
            ("\"kp\": 1.0", "\"kp\": 0.0", "Kp and Ki are both 0"),
            ("\"kd_s\": 0.3", "\"kd_s\": 1e300", "Kd = 1e300 must be"),
            ("\"ki_per_s\": 0.0", "\"ki_per_s\": 2.0", "no integral term"),
            ("\"tf_s\": 0.0", "\"tf_s\": -1.0", "Tf = -1"),
        ] {
            assert!(good.contains(from), "{from} in {good}");
            let bad = good.replace(from, to);
            let e = Session::from_json(&bad, "bad.json")
                .unwrap_err()
                .to_string();
            assert!(
                e.contains(&format!("bad.json: line {line}: field `design`")) && e.contains(why),
                "{to}: {e}"
            );
        }
        // Not a design at all: serde's message with its position.
        let bad = good.replace("\"controller\": \"pd\"", "\"controller\": \"lead\"");
        let e = Session::from_json(&bad, "bad.json")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("not a session file") && e.contains("line"),
            "{e}"
        );
        let bad = good.replace("\"kp\": 1.0", "\"kp\": 1.0, \"gain\": 2");
        assert!(Session::from_json(&bad, "bad.json").is_err());
    }

    #[test]
    fn unknown_keys_are_refused_at_every_level() {
        let refused = |text: &str, key: &str| {
            let e = Session::from_json(text, "s.json").unwrap_err().to_string();
            assert!(
                e.starts_with("s.json: not a session file")
                    && e.contains(&format!("unknown field `{key}`"))
                    && e.contains("line"),
                "{text}: {e}"
            );
        };
        refused("{\"lambda\": -5}", "lambda");
        refused("{\"unknown_key\": 1}", "unknown_key");
        let good = Session::default().to_json();
        assert!(Session::from_json(&good, "s.json").is_ok());
        for (from, to, key) in [
            (
                "\"presentation\": false",
                "\"presentation\": false, \"zoom\": 2",
                "zoom",
            ),
            (
                "\"mode\": \"imc_pd\"",
                "\"mode\": \"imc_pd\", \"lambda\": 1",
                "lambda",
            ),
            ("\"solved\": []", "\"solved\": [], \"score\": 3", "score"),
        ] {
            assert!(good.contains(from), "{from} in {good}");
            refused(&good.replace(from, to), key);
        }
    }
}
