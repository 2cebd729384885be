//! The menu bar: File (open, save, export, share link, reset), Lesson, the views, the theme,
//! presentation mode, and the message line (the last error, or the last status); and the path
//! window, where a File action asks for its path when no file dialog can open.

use super::RobustServoApp;
use super::io::PathPrompt;
use super::panels::{Actions, Edit, Effect, note_rect};
use super::session::{ThemeChoice, View};
use eframe::egui;

/// The menu bar in `ui`; what the user picks goes to `actions`.
pub fn show(ui: &mut egui::Ui, app: &RobustServoApp, actions: &mut Actions) {
    ui.horizontal_wrapped(|ui| {
        let file = ui.menu_button("File", |ui| {
            let item = |ui: &mut egui::Ui, label: &str, name: &'static str| {
                let r = ui.button(label);
                note_rect(name, &r);
                r.clicked()
            };
            if item(ui, "Open family CSV...", "menu_open_family") {
                actions.push(Effect::PickFamilyCsv);
            }
            if item(ui, "Open session JSON...", "menu_open_session") {
                actions.push(Effect::PickSessionJson);
            }
            if item(ui, "Save session JSON...", "menu_save_session") {
                actions.push(Effect::SaveSessionJson);
            }
            if item(ui, "Open lesson...", "menu_open_lesson") {
                actions.push(Effect::PickLessonJson);
            }
            ui.separator();
            if item(ui, "Export view as PNG...", "menu_export_png") {
                actions.push(Effect::ExportViewPng);
            }
            if item(ui, "Export curves as CSV...", "menu_export_curves") {
                actions.push(Effect::ExportCurvesCsv);
            }
            // A share link needs the page's address, which only the browser shell gives.
            if app.platform.share_base_url.is_some()
                && item(ui, "Copy share link", "menu_copy_link")
            {
                actions.push(Effect::CopyShareLink);
            }
            ui.separator();
            if item(ui, "Reset session", "menu_reset") {
                actions.push(Edit::ResetSession);
            }
        });
        note_rect("menu_file", &file.response);
        let lesson = ui.menu_button("Lesson", |ui| {
            lesson_menu(ui, app, actions);
        });
        note_rect("menu_lesson", &lesson.response);
        ui.separator();
        for v in View::ALL {
            if ui
                .selectable_label(app.session.view == v, v.label())
                .clicked()
                && app.session.view != v
            {
                actions.push(Edit::SetView(v));
            }
        }
        ui.separator();
        // Each toggles between itself and the light theme.
        for (choice, label, tip) in [
            (ThemeChoice::Dark, "Dark", "Light or dark theme."),
            (
                ThemeChoice::Projector,
                "Projector",
                "A light theme for a projector: pure white, black text.",
            ),
        ] {
            let on = app.session.theme == choice;
            if ui.selectable_label(on, label).on_hover_text(tip).clicked() {
                actions.push(Edit::SetTheme(if on { ThemeChoice::Light } else { choice }));
            }
        }
        let presentation = app.session.options.presentation;
        let r = ui.selectable_label(presentation, "Present").on_hover_text(
            "Presentation mode (P): a larger UI, thicker lines, bigger markers. \
                 H hides the design panel.",
        );
        note_rect("menu_presentation", &r);
        if r.clicked() {
            let mut options = app.session.options.clone();
            options.presentation = !presentation;
            actions.push(Edit::SetOptions(options));
        }
        if let Some(e) = &app.error {
            ui.separator();
            ui.colored_label(ui.visuals().error_fg_color, format!("Error: {e}"));
            if ui.small_button("dismiss").clicked() {
                actions.push(Effect::DismissError);
            }
        } else if let Some(s) = &app.status {
            ui.separator();
            ui.label(s);
        }
    });
}

/// The Lesson menu: the built-in lessons and their steps, a teacher's file, close.
fn lesson_menu(ui: &mut egui::Ui, app: &RobustServoApp, actions: &mut Actions) {
    let active = app.session.lesson.active.as_ref();
    let mut lessons: Vec<&robust_servo_core::lesson::Lesson> =
        robust_servo_core::lesson::builtin_lessons()
            .iter()
            .collect();
    if let Some(custom) = &app.session.lesson.custom {
        lessons.push(custom);
    }
    for (i, lesson) in lessons.into_iter().enumerate() {
        if i > 0 {
            ui.separator();
        }
        let start = ui.button(format!("Start: {}", lesson.title));
        if i == 0 {
            note_rect("menu_lesson_start", &start);
        }
        if start.clicked() {
            actions.push(Edit::GoToLessonStep {
                lesson_id: lesson.id.clone(),
                step: 0,
            });
        }
        ui.menu_button("Go to step", |ui| {
            for (k, step) in lesson.steps.iter().enumerate() {
                let current = active.is_some_and(|a| a.lesson_id == lesson.id && a.step == k);
                if ui
                    .selectable_label(current, format!("{}. {}", k + 1, step.title))
                    .clicked()
                {
                    actions.push(Edit::GoToLessonStep {
                        lesson_id: lesson.id.clone(),
                        step: k,
                    });
                }
            }
        });
    }
    ui.separator();
    if ui.button("Open lesson file...").clicked() {
        actions.push(Effect::PickLessonJson);
    }
    if active.is_some() && ui.button("Close the lesson").clicked() {
        actions.push(Edit::CloseLesson);
    }
}

/// The path window, shown where no file dialog could open: the File action's name, a path
/// field, and its button (or Enter in the field) that completes the action with the path
/// typed; Cancel closes it. The path typed stays in the field after a failure.
pub fn path_window(ctx: &egui::Context, prompt: &mut PathPrompt, actions: &mut Actions) {
    let task = prompt.task;
    egui::Window::new(task.action())
        .id(egui::Id::unique("path_window"))
        .collapsible(false)
        .resizable(false)
        .anchor(egui::Align2::CENTER_TOP, [0.0, 60.0])
        .show(ctx, |ui| {
            ui.label("No file dialog could open here. Type the file's path:");
            if let Ok(dir) = std::env::current_dir() {
                ui.label(
                    egui::RichText::new(format!("A relative path starts in {}", dir.display()))
                        .small()
                        .weak(),
                );
            }
            let field = ui.add(
                egui::TextEdit::singleline(&mut prompt.text)
                    .desired_width(420.0)
                    .hint_text("/path/to/file"),
            );
            note_rect("path_field", &field);
            let entered = field.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
            ui.horizontal(|ui| {
                let submit = ui.button(task.button());
                note_rect("path_submit", &submit);
                if submit.clicked() || entered {
                    actions.push(Effect::SubmitPath {
                        task,
                        path: prompt.text.clone(),
                    });
                }
                if ui.button("Cancel").clicked() {
                    actions.push(Effect::ClosePathPrompt);
                }
            });
        });
}
