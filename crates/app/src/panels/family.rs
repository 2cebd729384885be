//! The family and identification view: the members table (editable, add / remove rows), the
//! nominal (Eq. 6) and the box (Eqs. 10-11) derived live, opening a family CSV; an invalid
//! table is shown as an error and not applied.

use super::{Actions, Edit, Effect, label_tip};
use crate::AppError;
use crate::derived::Derived;
use crate::session::Session;
use eframe::egui;
use robust_servo_core::model::{Family, Member, MemberField, PlantParams};

/// The text of one editable row.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RowText {
    pub label: String,
    pub amplitude_rev: String,
    pub k: String,
    pub tau: String,
    pub theta: String,
}

/// The table's edit buffers (UI state, not persisted: the session holds the applied family).
#[derive(Debug, Clone, Default)]
pub struct FamilyEditor {
    pub rows: Vec<RowText>,
    /// The family the buffers were loaded from (reloaded when the session's changes).
    loaded_from: Option<Family>,
    /// Why the current buffers are not applied.
    pub error: Option<AppError>,
}

impl FamilyEditor {
    /// Reloads the buffers when the applied family changed elsewhere (file, session).
    pub fn sync(&mut self, family: &Family) {
        if self.loaded_from.as_ref() != Some(family) {
            self.rows = family
                .members()
                .iter()
                .map(|m| RowText {
                    label: m.label.clone(),
                    amplitude_rev: m.amplitude_rev.map(|a| a.to_string()).unwrap_or_default(),
                    k: m.params.k().to_string(),
                    tau: m.params.tau().to_string(),
                    theta: m.params.theta().to_string(),
                })
                .collect();
            self.loaded_from = Some(family.clone());
            self.error = None;
        }
    }

    /// The family the buffers describe, or the first problem found.
    pub fn to_family(&self) -> Result<Family, AppError> {
        if self.rows.is_empty() {
            return Err(AppError::Unavailable(
                "the family needs at least one member",
            ));
        }
        let mut members = Vec::with_capacity(self.rows.len());
        for (i, r) in self.rows.iter().enumerate() {
            let row = i + 1;
            // Each number within its field's bound (the model's).
            let num = |field: MemberField, text: &str| -> Result<f64, AppError> {
                let bad = |expected| AppError::BadField {
                    field: format!("row {row}: {}", field.name()),
                    text: text.to_string(),
                    expected,
                };
                let v: f64 = text.trim().parse().map_err(|_| bad("a number"))?;
                if field.admits(v) {
                    Ok(v)
                } else {
                    Err(bad(field.bound()))
                }
            };
            let params = PlantParams::new(
                num(MemberField::K, &r.k)?,
                num(MemberField::Tau, &r.tau)?,
                num(MemberField::Theta, &r.theta)?,
            )?;
            let amplitude_rev = if r.amplitude_rev.trim().is_empty() {
                None
            } else {
                Some(num(MemberField::AmplitudeRev, &r.amplitude_rev)?)
            };
            members.push(Member {
                label: r.label.clone(),
                amplitude_rev,
                params,
            });
        }
        Ok(Family::new(members)?)
    }
}

/// The family view.
pub fn show(
    ui: &mut egui::Ui,
    session: &Session,
    derived: &Derived,
    editor: &mut FamilyEditor,
    actions: &mut Actions,
) {
    editor.sync(&session.family);
    ui.horizontal(|ui| {
        ui.strong("Family of plants").on_hover_text(
            "The identified members p(s, q) = K e^(-theta s) / (s (tau s + 1)) (Eq. 1, Table 2); \
             the nominal is their mean (Eq. 6), the box their [min, max] (Eqs. 10-11).",
        );
        if ui
            .button("Open family CSV...")
            .on_hover_text("Columns label,K,tau,theta[,amplitude_rev].")
            .clicked()
        {
            actions.push(Effect::PickFamilyCsv);
        }
        if ui
            .button("Table 2")
            .on_hover_text("Restore the paper's eight members.")
            .clicked()
        {
            actions.push(Edit::SetFamily(Family::table2()));
        }
    });
    let mut edited = false;
    let mut remove = None;
    // In presentation mode both ways: the table is wider than the room the side panels leave.
    let table = egui::ScrollArea::new([session.options.presentation, true])
        .max_height(ui.available_height() * 0.6)
        .show(ui, |ui| {
            egui::Grid::new("family_table")
                .num_columns(6)
                .min_col_width(56.0)
                .striped(true)
                .show(ui, |ui| {
                    let headers = [
                        ui.strong("label").id,
                        ui.strong("amplitude (rev)").id,
                        ui.strong("K")
                            .on_hover_text("Gain K, rev/(V s) (Eq. 1).")
                            .id,
                        ui.strong("tau (s)")
                            .on_hover_text("Time constant tau, s (Eq. 1).")
                            .id,
                        ui.strong("theta (s)")
                            .on_hover_text("Dead time theta, s (Eq. 1).")
                            .id,
                    ];
                    ui.label("");
                    ui.end_row();
                    for (i, row) in editor.rows.iter_mut().enumerate() {
                        for ((text, width), header) in [
                            (&mut row.label, 64.0),
                            (&mut row.amplitude_rev, 60.0),
                            (&mut row.k, 60.0),
                            (&mut row.tau, 60.0),
                            (&mut row.theta, 60.0),
                        ]
                        .into_iter()
                        .zip(headers)
                        {
                            edited |= ui
                                .add(egui::TextEdit::singleline(text).desired_width(width))
                                .labelled_by(header)
                                .changed();
                        }
                        if ui.small_button("remove").clicked() {
                            remove = Some(i);
                        }
                        ui.end_row();
                    }
                });
        });
    super::note_area(ui.ctx(), "family_table_hscroll", table.inner_rect);
    if let Some(i) = remove {
        editor.rows.remove(i);
        edited = true;
    }
    if ui.button("Add member").clicked() {
        let last = editor.rows.last().cloned().unwrap_or_default();
        editor.rows.push(RowText {
            label: format!("member {}", editor.rows.len() + 1),
            ..last
        });
        edited = true;
    }
    if edited {
        match editor.to_family() {
            Ok(family) => {
                editor.error = None;
                if family != session.family {
                    editor.loaded_from = Some(family.clone());
                    actions.push(Edit::SetFamily(family));
                }
            }
            Err(e) => editor.error = Some(e),
        }
    }
    if let Some(e) = &editor.error {
        ui.colored_label(ui.visuals().error_fg_color, format!("Not applied: {e}"));
    }
    ui.separator();
    let p = &derived.plant;
    let derived_grid = egui::ScrollArea::horizontal()
        .id_salt("family_derived_scroll")
        .show(ui, |ui| family_derived(ui, p));
    super::note_area(ui.ctx(), "family_derived_hscroll", derived_grid.inner_rect);
}

/// The nominal plant and the box of the family.
fn family_derived(ui: &mut egui::Ui, p: &robust_servo_core::model::UncertainPlant) {
    egui::Grid::new("family_derived")
        .num_columns(4)
        .show(ui, |ui| {
            ui.label("");
            ui.strong("K");
            ui.strong("tau (s)");
            ui.strong("theta (s)");
            ui.end_row();
            label_tip(
                ui,
                "nominal (mean)",
                "The nominal plant p0: the mean of the members (Eq. 6).",
            );
            ui.label(format!("{:.4}", p.nominal().k()));
            ui.label(format!("{:.4}", p.nominal().tau()));
            ui.label(format!("{:.4}", p.nominal().theta()));
            ui.end_row();
            label_tip(
                ui,
                "box Q",
                "The uncertainty box: [min, max] of each parameter (Eqs. 10-11).",
            );
            let q = &p.param_box();
            ui.label(format!("[{:.4}, {:.4}]", q.k().lo(), q.k().hi()));
            ui.label(format!("[{:.4}, {:.4}]", q.tau().lo(), q.tau().hi()));
            ui.label(format!("[{:.4}, {:.4}]", q.theta().lo(), q.theta().hi()));
            ui.end_row();
        });
}
