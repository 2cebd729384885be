//! Identification (Section 2.1.3, Eqs. 2-5; Fig. 2): open a record CSV (t,r,u,y) and fit it
//! by Levenberg-Marquardt, or run the simulated campaign (Tables 1 and 2 analogue) with a
//! progress bar; the fit against the record; use the result as the family.

use super::{Actions, Edit, Effect, note_rect};
use crate::jobs::IdentState;
use crate::session::View;
use eframe::egui;
use egui_plot::{Legend, Line, Plot, PlotPoints};
use robust_servo_core::analysis::design::RobustnessTest;
use robust_servo_core::ident::calibration::CalibrationReport;

/// The identification section.
pub fn show(ui: &mut egui::Ui, ident: &IdentState, actions: &mut Actions) {
    ui.strong("Identification").on_hover_text(
        "Closed loop under unity P control; each set-point change is one experiment; the model \
         output (Eq. 3) is fitted to the record by Levenberg-Marquardt (Eqs. 4-5).",
    );
    ui.horizontal_wrapped(|ui| {
        let open = ui
            .button("Open record CSV...")
            .on_hover_text("Columns t,r,u,y (s, rev, controller units, rev).");
        note_rect("open_record", &open);
        if open.clicked() {
            actions.push(Effect::PickRecordCsv);
        }
        let idle = !ident.busy();
        let identify = ui
            .add_enabled(
                idle && ident.record.is_some(),
                egui::Button::new("Identify record"),
            )
            .on_hover_text("Fit K, tau, theta to each experiment of the record (Eq. 5).");
        note_rect("identify_record", &identify);
        if identify.clicked() {
            actions.push(Effect::RunIdentification);
        }
        let campaign = ui
            .add_enabled(idle, egui::Button::new("Run simulated campaign"))
            .on_hover_text(
                "Simulate the servo's identification experiments at 8 amplitudes and fit each \
                 (the paper's Tables 1 and 2).",
            );
        note_rect("run_campaign", &campaign);
        if campaign.clicked() {
            actions.push(Effect::RunCampaign);
        }
    });
    if let Some(r) = &ident.record {
        ui.label(format!(
            "Record: {} ({} samples, T = {:.4} s)",
            r.source,
            r.signals.t_s.len(),
            r.sample_period_s()
        ));
    }
    if let Some(job) = &ident.job {
        ui.horizontal(|ui| {
            let bar = match job.progress {
                Some(p) => egui::ProgressBar::new(p as f32).show_percentage(),
                None => egui::ProgressBar::new(0.0).animate(true),
            };
            let text = if job.cancelling {
                format!("{}: cancelling...", job.label)
            } else {
                job.label.to_string()
            };
            let r = ui.add(bar.desired_width(220.0).text(text));
            note_rect("job_progress", &r);
            let cancel = ui.add_enabled(!job.cancelling, egui::Button::new("cancel").small());
            note_rect("cancel_job", &cancel);
            if cancel.clicked() {
                actions.push(Effect::CancelJob);
            }
        });
    }
    if let Some(e) = &ident.error {
        ui.colored_label(ui.visuals().error_fg_color, e.to_string());
    }
    if let Some(id) = &ident.identification {
        let m = &id.mean;
        let se = &id.mean_std_error;
        ui.horizontal_wrapped(|ui| {
            ui.label(format!(
                "Record fit: {} experiments, {} used; mean K = {:.4} \u{b1} {:.4}, \
                 tau = {:.4} \u{b1} {:.4} s, theta = {:.4} \u{b1} {:.4} s",
                id.experiments.len(),
                id.used,
                m.k(),
                se.k,
                m.tau(),
                se.tau_s,
                m.theta(),
                se.theta_s
            ))
            .on_hover_text(format!(
                "Noise estimate {:.2e} rev (MAD of second differences); a set-point change \
                 above {:.2e} rev is an experiment. \u{b1}: standard error of the mean.",
                id.noise.sigma_rev, id.noise.threshold_rev
            ));
            if ui
                .add_enabled(!ident.busy(), egui::Button::new("Add to family"))
                .clicked()
            {
                actions.push(Edit::AddIdentifiedMember);
            }
        });
        experiments_table(ui, id);
    }
    if let Some(c) = &ident.campaign {
        ui.horizontal_wrapped(|ui| {
            ui.label(format!(
                "Campaign: {} members, nominal K = {:.4}, tau = {:.4} s, theta = {:.4} s",
                c.members.len(),
                c.nominal.k(),
                c.nominal.tau(),
                c.nominal.theta()
            ));
            let use_family = ui
                .add_enabled(!ident.busy(), egui::Button::new("Use as family"))
                .on_hover_text("Replace the family by the campaign's members.");
            note_rect("use_campaign", &use_family);
            if use_family.clicked() {
                actions.push(Edit::UseCampaignFamily);
            }
            // The chain of the paper in one click: the campaign's family, lambda_min of the
            // disk test (the paper's design rule), its step responses.
            let design = ui
                .add_enabled(!ident.busy(), egui::Button::new("Design on it"))
                .on_hover_text(
                    "Use the campaign's family, set lambda to its lambda_min (disk test) and show \
                     the servo's steps.",
                );
            note_rect("design_on_campaign", &design);
            if design.clicked() {
                actions.push(Edit::UseCampaignFamily);
                actions.push(Edit::SnapLambda(RobustnessTest::Disk));
                actions.push(Edit::SetView(View::Steps));
            }
        });
        match &ident.calibration {
            Some(Ok(report)) => calibration_table(ui, report),
            Some(Err(e)) => {
                ui.label(format!("Not comparable with Table 2: {e}"));
            }
            None => {}
        }
    }
    // Fit against the record (Fig. 2): the loaded record, else the campaign's first member.
    let shown = match (&ident.record, &ident.identification, &ident.campaign) {
        (Some(r), Some(id), _) => Some((r, &id.experiments)),
        (_, _, Some(c)) => c
            .members
            .first()
            .map(|m| (&m.record, &m.identification.experiments)),
        (Some(r), None, None) => Some((r, &EMPTY)),
        _ => None,
    };
    if let Some((record, fits)) = shown {
        let measured: Vec<[f64; 2]> = record
            .signals
            .t_s
            .iter()
            .zip(&record.signals.y_rev)
            .map(|(t, y)| [*t, *y])
            .collect();
        let setpoint: Vec<[f64; 2]> = record
            .signals
            .t_s
            .iter()
            .zip(&record.signals.r_rev)
            .map(|(t, y)| [*t, *y])
            .collect();
        let models: Vec<Vec<[f64; 2]>> = fits
            .iter()
            .map(|f| {
                f.t_s
                    .iter()
                    .zip(&f.y_model)
                    .map(|(t, y)| [*t, *y])
                    .collect()
            })
            .collect();
        Plot::new("fit_vs_record")
            .legend(Legend::default())
            .x_axis_label("t (s)")
            .y_axis_label("y (rev)")
            .allow_scroll(false)
            .show(ui, |plot_ui| {
                plot_ui.line(
                    Line::new("set point", PlotPoints::from(setpoint)).color(egui::Color32::GRAY),
                );
                plot_ui.line(
                    Line::new(
                        format!("record {}", record.source),
                        PlotPoints::from(measured),
                    )
                    .color(egui::Color32::from_rgb(0x1f, 0x77, 0xb4))
                    .width(1.5),
                );
                for m in models {
                    plot_ui.line(
                        Line::new("model (Eq. 3)", PlotPoints::from(m))
                            .color(egui::Color32::from_rgb(0xd6, 0x27, 0x28)),
                    );
                }
            });
    }
}

static EMPTY: Vec<robust_servo_core::ident::ExperimentFit> = Vec::new();

/// The experiments of a record fit: parameters with their standard errors, the residual
/// against the noise, and whether each enters the mean (or why not).
fn experiments_table(ui: &mut egui::Ui, id: &robust_servo_core::ident::Identification) {
    egui::CollapsingHeader::new(format!(
        "Experiments ({} of {} used)",
        id.used,
        id.experiments.len()
    ))
    .id_salt("ident_experiments")
    .show(ui, |ui| {
        egui::Grid::new("ident_experiments_grid")
            .striped(true)
            .show(ui, |ui| {
                for h in [
                    "#",
                    "from",
                    "to",
                    "t (s)",
                    "K",
                    "tau (s)",
                    "theta (s)",
                    "rms/noise",
                    "y0 from",
                    "used",
                ] {
                    ui.strong(h);
                }
                ui.end_row();
                let pm = |v: f64, se: Option<f64>| match se {
                    Some(se) => format!("{v:.4} \u{b1} {se:.4}"),
                    None => format!("{v:.4} \u{b1} ?"),
                };
                for (i, e) in id.experiments.iter().enumerate() {
                    let se = e.std_error;
                    ui.label(format!("{}", i + 1));
                    ui.label(format!("{:.4}", e.from_rev));
                    ui.label(format!("{:.4}", e.to_rev));
                    ui.label(format!("{:.2}", e.from_s));
                    ui.label(pm(e.params.k(), se.map(|s| s.k)));
                    ui.label(pm(e.params.tau(), se.map(|s| s.tau_s)));
                    ui.label(pm(e.params.theta(), se.map(|s| s.theta_s)));
                    ui.label(format!("{:.1}", e.rms_to_noise));
                    ui.label(e.initial_output.as_str()).on_hover_text(
                        "Where the model's initial output comes from: rest_mean (the mean of \
                         the settled rest before the step), first_sample (a record without \
                         measurable noise), fitted (a free parameter: no rest before the step).",
                    );
                    if e.used && !e.accepted.is_empty() {
                        let waived: Vec<String> =
                            e.accepted.iter().map(|u| u.to_string()).collect();
                        ui.label("yes (accepted)").on_hover_text(format!(
                            "{}; used although: {}",
                            e.termination,
                            waived.join("; ")
                        ));
                    } else if e.used {
                        ui.label("yes").on_hover_text(&e.termination);
                    } else {
                        ui.colored_label(ui.visuals().warn_fg_color, "no")
                            .on_hover_text(e.reason_text());
                    }
                    ui.end_row();
                }
            });
        for (i, e) in id.experiments.iter().enumerate().filter(|(_, e)| !e.used) {
            ui.small(format!("#{} not used: {}", i + 1, e.reason_text()));
        }
    });
}

/// The campaign's family beside Table 2: per member the simulated K, tau, theta and their
/// relative differences, the RMS and box-width ratios, and lambda_min of both families.
fn calibration_table(ui: &mut egui::Ui, r: &CalibrationReport) {
    let pct = |x: f64| format!("{:+.1} %", 100.0 * x);
    egui::CollapsingHeader::new("Beside Table 2 (simulated - paper)")
        .default_open(true)
        .show(ui, |ui| {
            egui::Grid::new("calibration_table")
                .num_columns(7)
                .striped(true)
                .show(ui, |ui| {
                    for h in [
                        "member",
                        "K",
                        "tau (s)",
                        "theta (s)",
                        "dK",
                        "dtau",
                        "dtheta",
                    ] {
                        ui.strong(h);
                    }
                    ui.end_row();
                    for row in &r.rows {
                        ui.label(&row.label);
                        for v in row.simulated.as_array() {
                            ui.label(format!("{v:.4}"));
                        }
                        for d in row.rel_diff.as_array() {
                            ui.label(pct(d));
                        }
                        ui.end_row();
                    }
                    // Summary rows under the difference columns: (name, figures, decimals).
                    for (name, figures, decimals) in [
                        ("RMS", r.rms_rel_error, 1),
                        ("box width / paper's", r.box_width_ratio, 0),
                    ] {
                        ui.strong(name);
                        for _ in 0..3 {
                            ui.label("");
                        }
                        for d in figures.as_array() {
                            ui.label(format!("{:.*} %", decimals, 100.0 * d));
                        }
                        ui.end_row();
                    }
                });
            let lm = |x: Option<f64>| x.map_or("none".to_string(), |v| format!("{v:.4} s"));
            let rel = |a: Option<f64>, b: Option<f64>| match (a, b) {
                (Some(a), Some(b)) => format!(" ({})", pct(a / b - 1.0)),
                _ => String::new(),
            };
            let (s, p) = (&r.simulated_lambda_min, &r.reference_lambda_min);
            let text = format!(
                "lambda_min disk {}{} (paper {}), CDT {}{} (paper {})",
                lm(s.disk_s),
                rel(s.disk_s, p.disk_s),
                lm(p.disk_s),
                lm(s.cdt_s),
                rel(s.cdt_s, p.cdt_s),
                lm(p.cdt_s)
            );
            let label = ui.label(text);
            note_rect("calibration_lambda_min", &label);
        });
}
