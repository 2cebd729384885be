//! The lesson panel: the open step's title, section, text and equation, its task with the
//! check's feedback ([`Derived::lesson_outcome`]), the progress, and previous / reset / next.
//! It reads the session and the derived outcome; every button is an [`Edit`].

use super::{Actions, Edit, note_rect};
use crate::derived::Derived;
use crate::session::Session;
use eframe::egui::{self, Color32, RichText};
use robust_servo_core::model::Param;

/// The panel's width, points.
pub const LESSON_PANEL_WIDTH: f32 = 330.0;
/// In presentation mode the panel takes this share of the window's width, within bounds in
/// points: the views keep room at the larger scale.
const PRESENTATION_SHARE: f32 = 0.24;
const PRESENTATION_WIDTH: (f32, f32) = (205.0, 280.0);

/// The panel's width, points, in a window `window_width_pt` wide.
pub fn panel_width(presentation: bool, window_width_pt: f32) -> f32 {
    if presentation {
        let (lo, hi) = PRESENTATION_WIDTH;
        (window_width_pt * PRESENTATION_SHARE).clamp(lo, hi)
    } else {
        LESSON_PANEL_WIDTH
    }
}

/// The colour of a solved task's feedback.
const SOLVED: Color32 = Color32::from_rgb(0x1a, 0x8a, 0x3a);

pub fn show(ui: &mut egui::Ui, session: &Session, derived: &Derived, actions: &mut Actions) {
    let Some((lesson, index, step)) = session.lesson.current() else {
        return;
    };
    let answer = session.lesson.active.as_ref().and_then(|a| a.answer);
    ui.add(egui::Label::new(RichText::new(lesson.title.as_str()).heading()).wrap());
    let n = lesson.steps.len();
    let tasks = lesson.steps.iter().filter(|s| s.task.is_some()).count();
    let solved = lesson
        .steps
        .iter()
        .filter(|s| s.task.is_some() && session.lesson.is_solved(&lesson.id, &s.id))
        .count();
    ui.label(format!(
        "Step {} of {n} · {solved} of {tasks} tasks solved",
        index + 1
    ));
    ui.add(egui::ProgressBar::new((index + 1) as f32 / n as f32).desired_height(6.0));
    ui.add_space(6.0);
    let title =
        ui.add(egui::Label::new(RichText::new(step.title.as_str()).strong().size(18.0)).wrap());
    note_rect("lesson_title", &title);
    ui.label(RichText::new(format!("Paper, section {}", step.section)).weak());
    ui.add_space(4.0);
    ui.label(step.text.as_str());
    if let Some(eq) = &step.equation {
        ui.add_space(4.0);
        egui::Frame::group(ui.style()).show(ui, |ui| {
            ui.label(RichText::new(eq.as_str()).monospace().size(15.0));
        });
    }
    if let Some(task) = &step.task {
        ui.add_space(8.0);
        ui.separator();
        ui.label(RichText::new("Task").strong());
        ui.label(task.prompt.as_str());
        if task.is_choice() {
            ui.horizontal(|ui| {
                for (p, name) in [
                    (Param::K, "K"),
                    (Param::Tau, "tau"),
                    (Param::Theta, "theta"),
                ] {
                    let r = ui.selectable_label(answer == Some(p), name);
                    note_rect(
                        match p {
                            Param::K => "lesson_answer_k",
                            Param::Tau => "lesson_answer_tau",
                            Param::Theta => "lesson_answer_theta",
                        },
                        &r,
                    );
                    if r.clicked() && answer != Some(p) {
                        actions.push(Edit::AnswerTask(p));
                    }
                }
            });
        }
        if let Some(outcome) = &derived.lesson_outcome {
            let text = RichText::new(&outcome.feedback);
            let r = if outcome.solved {
                ui.label(text.color(SOLVED).strong())
            } else {
                ui.label(text)
            };
            note_rect("lesson_feedback", &r);
        }
        if session
            .lesson
            .active
            .as_ref()
            .is_some_and(|a| a.solved_before)
            && session.lesson.is_solved(&lesson.id, &step.id)
        {
            ui.label(RichText::new("(solved before)").color(SOLVED).small());
        }
    }
    ui.add_space(8.0);
    ui.separator();
    ui.horizontal_wrapped(|ui| {
        let go = |step: usize| Edit::GoToLessonStep {
            lesson_id: lesson.id.clone(),
            step,
        };
        let prev = ui.add_enabled(index > 0, egui::Button::new("< Previous"));
        note_rect("lesson_previous", &prev);
        if prev.clicked() {
            actions.push(go(index - 1));
        }
        let reset = ui
            .button("Reset step")
            .on_hover_text("Set this step's lambda, w, view and layers again.");
        note_rect("lesson_reset", &reset);
        if reset.clicked() {
            actions.push(go(index));
        }
        let next = ui.add_enabled(index + 1 < n, egui::Button::new("Next >"));
        note_rect("lesson_next", &next);
        if next.clicked() {
            actions.push(go(index + 1));
        }
    });
    ui.add_space(4.0);
    if ui.small_button("Close the lesson").clicked() {
        actions.push(Edit::CloseLesson);
    }
    ui.add_space(8.0);
    ui.label(
        RichText::new(
            "Keys: Left / Right step lambda, Up / Down step w, Home goes back to the default, \
             Space sweeps w, Page Up / Page Down change step, H hides the design panel, \
             P presentation mode.",
        )
        .small()
        .weak(),
    );
}
