//! Session edits: every change of the [`Session`] goes through [`RobustServoApp::edit`], which
//! builds the next session, checks it whole and brings [`crate::derived::Derived`] up to
//! date; a session that does not validate or compute is refused and the state kept.

use super::panels::Edit;
use super::session::{
    ActiveLesson, Design, Session, SessionError, ViewOptions, display_lambda_range_s,
    display_omega_range_rad_s, solved_key,
};
use super::{AppError, RobustServoApp, io};
use robust_servo_core::lesson::{LessonId, StepState};
use robust_servo_core::model::Family;

/// A snap to lambda_min lands this fraction above it (far inside
/// [`crate::derived::AT_THE_LIMIT_REL`], far above lambda_min's own accuracy).
pub const SNAP_NUDGE: f64 = 1e-6;

impl RobustServoApp {
    /// Applies a session edit. An edit that places lambda (a lesson step, a link, a session,
    /// a typed value, a reset) also fits the lambda slider's range to it; the slider and the
    /// keys never change the range.
    pub fn edit(&mut self, edit: Edit) -> Result<(), AppError> {
        let places_lambda = matches!(
            edit,
            Edit::EnterLambda(_)
                | Edit::ApplyLink(_)
                | Edit::OpenSessionJson { .. }
                | Edit::ResetSession
                | Edit::GoToLessonStep { .. }
                | Edit::OpenLessonJson { .. }
        );
        self.edit_session(edit)?;
        if places_lambda {
            self.derived.fit_lambda_range(self.session.lambda_s);
        }
        Ok(())
    }

    fn edit_session(&mut self, edit: Edit) -> Result<(), AppError> {
        let mut next = self.session.clone();
        // The lambda slider, its keys, its field and its snaps move the design point onto
        // the IMC-PD line.
        if matches!(
            edit,
            Edit::SetLambda(_) | Edit::EnterLambda(_) | Edit::SnapLambda(_)
        ) {
            next.design = Design::ImcPd;
        }
        match edit {
            Edit::SetDesign(design) => next.design = design,
            Edit::SetLambda(l) => {
                let (lo, hi) = self.derived.lambda_slider_range_s();
                next.lambda_s = l.clamp(lo, hi);
            }
            Edit::SetOmega(w) => {
                let (lo, hi) = self.derived.omega_range_rad_s();
                next.omega_rad_s = w.clamp(lo, hi);
            }
            Edit::EnterLambda(l) => {
                let [lo, hi] =
                    robust_servo_core::analysis::frequency::lambda_range_s(&self.derived.plant);
                if !(l.is_finite() && (lo..=hi).contains(&l)) {
                    return Err(SessionError::LambdaOutOfRange {
                        lambda_s: l,
                        lo,
                        hi,
                    }
                    .into());
                }
                next.lambda_s = l;
            }
            Edit::EnterOmega(w) => {
                let (lo, hi) = self.derived.omega_range_rad_s();
                if !(w.is_finite() && (lo..=hi).contains(&w)) {
                    return Err(SessionError::OmegaOutOfRange {
                        omega_rad_s: w,
                        lo,
                        hi,
                    }
                    .into());
                }
                next.omega_rad_s = w;
            }
            Edit::SnapLambda(test) => {
                let lambda_min_s = self
                    .derived
                    .lambda_min(test)
                    .lambda_s()
                    .ok_or(AppError::Unavailable("no lambda passes this test"))?;
                // The verdict is strict (robust iff lambda > lambda_min): the snap lands a
                // relative SNAP_NUDGE above, on the robust side, where the readout says "at
                // the limit". lambda_min = 0 (every lambda passes) has no limit to snap to.
                if lambda_min_s <= 0.0 {
                    return Err(AppError::Unavailable(
                        "every lambda passes this test: there is no limit to snap to",
                    ));
                }
                let (lo, hi) = self.derived.lambda_slider_range_s();
                next.lambda_s = (lambda_min_s * (1.0 + SNAP_NUDGE)).clamp(lo, hi);
            }
            Edit::SetFamily(family) => set_family(&mut next, family),
            Edit::SetView(v) => next.view = v,
            Edit::SetTheme(t) => next.theme = t,
            Edit::SetOptions(o) => next.options = o,
            Edit::SetNyquistBox(b) => next.nyquist_box = b,
            Edit::ApplyLink(state) => {
                // One change: the lesson step (if any), the family (its ranges), then the
                // link's lambda, w, view.
                if let Some((lesson_id, step)) = &state.lesson {
                    go_to_step(&mut next, lesson_id, *step)?;
                }
                place(&mut next, state.family, state.lambda_s, state.omega_rad_s);
                next.design = state.design;
                next.view = state.view;
            }
            Edit::OpenFamilyCsv { text, source } => {
                next.family = io::parse_family_csv(&text, &source)?;
                self.try_session(next)?;
                self.status = Some(format!("Opened {source}"));
                return Ok(());
            }
            Edit::OpenSessionJson { text, source } => {
                let session = Session::from_json(&text, &source)?;
                self.try_session(session)?;
                self.status = Some(format!("Opened {source}"));
                return Ok(());
            }
            Edit::ResetSession => next = Session::default(),
            Edit::GoToLessonStep { lesson_id, step } => go_to_step(&mut next, &lesson_id, step)?,
            Edit::OpenLessonJson { text, source } => {
                let lesson = robust_servo_core::lesson::Lesson::from_json(&text, &source)
                    .map_err(SessionError::from)?;
                let id = lesson.id.clone();
                if robust_servo_core::lesson::builtin(&id).is_some() {
                    return Err(SessionError::LessonIdTaken {
                        source_name: source,
                        id,
                    }
                    .into());
                }
                next.lesson.custom = Some(lesson);
                go_to_step(&mut next, &id, 0)?;
                self.try_session(next)?;
                self.status = Some(format!("Opened the lesson {source}"));
                return Ok(());
            }
            Edit::AnswerTask(param) => {
                if let Some(a) = next.lesson.active.as_mut() {
                    a.answer = Some(param);
                }
            }
            Edit::CloseLesson => next.lesson.active = None,
            Edit::UseCampaignFamily => {
                let campaign = self
                    .ident
                    .campaign
                    .as_ref()
                    .ok_or(AppError::Unavailable("no campaign result yet"))?;
                next.family = campaign.family.clone();
            }
            Edit::AddIdentifiedMember => {
                let id = self
                    .ident
                    .identification
                    .as_ref()
                    .ok_or(AppError::Unavailable("no identification result yet"))?;
                let label = self
                    .ident
                    .record
                    .as_ref()
                    .map(|r| r.source.clone())
                    .unwrap_or_else(|| "identified".into());
                next.family = next.family.clone().edited(|members| {
                    members.push(robust_servo_core::model::Member {
                        label,
                        amplitude_rev: None,
                        params: id.mean,
                    })
                })?;
            }
        }
        self.try_session(next)
    }

    /// Opens a lesson file's text: applied only when valid.
    pub fn open_lesson_json(&mut self, text: &str, source: &str) -> Result<(), AppError> {
        self.edit(Edit::OpenLessonJson {
            text: text.to_string(),
            source: source.to_string(),
        })
    }

    /// Opens a family CSV's text (what the dialog read): applied only when valid.
    pub fn open_family_csv(&mut self, text: &str, source: &str) -> Result<(), AppError> {
        self.edit(Edit::OpenFamilyCsv {
            text: text.to_string(),
            source: source.to_string(),
        })
    }

    /// Opens a session JSON's text: applied only when valid.
    pub fn open_session_json(&mut self, text: &str, source: &str) -> Result<(), AppError> {
        self.edit(Edit::OpenSessionJson {
            text: text.to_string(),
            source: source.to_string(),
        })
    }

    /// Replaces the session after checking that it computes; on error the state is kept.
    fn try_session(&mut self, next: Session) -> Result<(), AppError> {
        if next == self.session {
            return Ok(());
        }
        next.validate()?;
        let before = std::mem::replace(&mut self.session, next);
        match self.derived.update(&self.session) {
            Ok(recomputed) => {
                self.recomputes += u64::from(recomputed);
                self.session_generation += 1;
                self.note_solved_task();
                Ok(())
            }
            Err(e) => {
                self.session = before;
                // The old session computed before; bring the results back to it.
                let _ = self.derived.update(&self.session);
                Err(e)
            }
        }
    }
}

impl RobustServoApp {
    /// Records the open step's task as solved when its check passes (progress persists); not
    /// while a sweep of w plays.
    pub(super) fn note_solved_task(&mut self) {
        if self.sweep.is_some() {
            return;
        }
        let Some(outcome) = self.derived.lesson_outcome.as_ref() else {
            return;
        };
        if !outcome.solved {
            return;
        }
        let Some((lesson, _, step)) = self.session.lesson.current() else {
            return;
        };
        let key = solved_key(&lesson.id, &step.id);
        if !self.session.lesson.solved.contains(&key) {
            self.session.lesson.solved.push(key);
        }
    }
}

/// Sets a lesson step's state (its family, lambda, w, view, layers over the default layers,
/// step amplitudes; the Nyquist view fitted again) and makes it the open step.
fn go_to_step(next: &mut Session, lesson_id: &LessonId, step: usize) -> Result<(), SessionError> {
    let lesson = next
        .lesson
        .lesson(lesson_id)
        .ok_or_else(|| SessionError::UnknownLesson(lesson_id.clone()))?;
    let Some(s) = lesson.steps.get(step) else {
        return Err(SessionError::NoSuchStep {
            lesson: lesson_id.clone(),
            step: step + 1,
            steps: lesson.steps.len(),
        });
    };
    let state = s.state.clone();
    place(next, state.family()?, state.lambda_s, state.omega_rad_s);
    next.design = Design::ImcPd;
    next.view = state.view;
    next.options = options_of(&state, next.options.presentation);
    next.nyquist_box = None;
    next.lesson.active = Some(ActiveLesson::open(&next.lesson, lesson_id, step));
    Ok(())
}

/// A family with a given lambda and w (a link's, a lesson step's), each moved into the new
/// family's range.
fn place(next: &mut Session, family: Family, lambda_s: f64, omega_rad_s: f64) {
    set_family(next, family);
    let plant = next.family.uncertain_plant();
    let (lo, hi) = display_lambda_range_s(&plant, &[lambda_s]);
    next.lambda_s = lambda_s.clamp(lo, hi);
    let (lo, hi) = display_omega_range_rad_s(&plant);
    next.omega_rad_s = omega_rad_s.clamp(lo, hi);
}

/// The view options a step sets: its layers over the defaults.
fn options_of(state: &StepState, presentation: bool) -> ViewOptions {
    let d = ViewOptions::default();
    let l = &state.layers;
    ViewOptions {
        show_ribbon: l.ribbon.unwrap_or(d.show_ribbon),
        show_members: l.members.unwrap_or(d.show_members),
        show_disk: l.disk.unwrap_or(d.show_disk),
        show_nominal_curve: l.nominal_curve.unwrap_or(d.show_nominal_curve),
        show_worst_curve: l.worst_curve.unwrap_or(d.show_worst_curve),
        show_l_curve: l.l_curve.unwrap_or(d.show_l_curve),
        show_t0_curve: l.t0_curve.unwrap_or(d.show_t0_curve),
        normalised_steps: l.normalised_steps.unwrap_or(d.normalised_steps),
        show_linear_band: l.linear_band.unwrap_or(d.show_linear_band),
        step_amplitudes_rev: state
            .step_amplitudes_rev
            .clone()
            .unwrap_or(d.step_amplitudes_rev),
        presentation,
    }
}

/// A new family, with w and lambda moved into its ranges (a family with a 1 ms delay has its
/// views two decades higher in w).
fn set_family(next: &mut Session, family: Family) {
    let plant = family.uncertain_plant();
    let (lo, hi) = display_omega_range_rad_s(&plant);
    next.omega_rad_s = next.omega_rad_s.clamp(lo, hi);
    let (lo, hi) = display_lambda_range_s(&plant, &[]);
    if !(lo..=hi).contains(&next.lambda_s) {
        next.lambda_s = (lo * hi).sqrt();
    }
    next.family = family;
}
