//! Step responses (Fig. 7): the nonlinear servo under the design (the IMC-PD at the current
//! lambda, or a free design point of the controller plane) for the chosen amplitudes, raw or
//! normalised, with the linear nominal response and the band of the family members' linear
//! responses and the worst member's (cut where it leaves the plot, marked "diverges");
//! overshoot, settling and final value against the set point. The key sits above the plot,
//! off the curves.

use super::{Actions, Edit, Effect, Fit, palette};
use crate::AppError;
use crate::derived::{Derived, STEP_DURATION_S, StepsData, StepsState};
use crate::jobs::{Job, JobKind};
use crate::session::{Session, SessionError};
use eframe::egui::{self, Color32, Stroke};
use egui_plot::{FilledArea, Line, LineStyle, Plot, PlotPoint, PlotPoints, Points, Text};
use robust_servo_core::lesson::Highlight;
use robust_servo_core::sim::StepAmplitudes;
use robust_servo_core::sim::limit::ServoLambdaLimit;

/// Colours of the amplitudes, in order.
const AMPLITUDE_COLORS: [Color32; 4] = [
    Color32::from_rgb(0x1f, 0x77, 0xb4),
    Color32::from_rgb(0x2c, 0xa0, 0x2c),
    Color32::from_rgb(0xd6, 0x27, 0x28),
    Color32::from_rgb(0x94, 0x67, 0xbd),
];

/// The step responses' data, or (drawn in `ui`) why there is none.
fn ready_or_why<'a>(ui: &mut egui::Ui, derived: &'a Derived) -> Option<&'a StepsData> {
    match &derived.steps {
        StepsState::NotAvailable(why) => {
            ui.strong("Step responses");
            ui.label(why);
            None
        }
        StepsState::Ready(data) => Some(data),
    }
}

/// The step responses as a tile of the Overview in presentation mode: the caption and the
/// plot (the readouts and switches are in the step view).
pub fn show_tile(ui: &mut egui::Ui, session: &Session, derived: &Derived) {
    let Some(data) = ready_or_why(ui, derived) else {
        return;
    };
    // The caption is the legend: each amplitude in its colour (servo solid, linear dashed).
    ui.horizontal_wrapped(|ui| {
        ui.strong("Steps:").on_hover_text(
            "The servo's responses (solid) and the linear loop's (dashed), at each amplitude.",
        );
        for (i, s) in data.nonlinear.iter().enumerate() {
            let color = AMPLITUDE_COLORS[i % AMPLITUDE_COLORS.len()];
            ui.label(
                egui::RichText::new(format!("{} rev", s.amplitude_rev))
                    .color(color)
                    .strong(),
            );
        }
    });
    plot(ui, session, data, Fit::Tile);
}

/// The step-response view.
/// `job`: the running job, if any (the servo limit's progress and Cancel are shown here).
pub fn show(
    ui: &mut egui::Ui,
    session: &Session,
    derived: &Derived,
    job: Option<&Job>,
    actions: &mut Actions,
) {
    let Some(data) = ready_or_why(ui, derived) else {
        return;
    };
    ui.horizontal_wrapped(|ui| {
        let (title, tip) = match session.design.free() {
            None => (
                format!("Step responses at lambda = {:.4} s", session.lambda_s),
                "The simulated nonlinear servo (dead zone, friction, backlash; Section 2.1.1) \
                 under the digital IMC-PD, and the linear loops (Section 4, Fig. 7).",
            ),
            Some(f) => (
                format!("Step responses under {:.4}", f.controller()),
                "The simulated nonlinear servo (dead zone, friction, backlash; Section 2.1.1) \
                 under the design point as the rig runs it (backward Euler, its derivative \
                 filter, anti-windup at the drive's saturation), and the linear loops under \
                 the continuous controller.",
            ),
        };
        let r = ui.strong(title).on_hover_text(tip);
        super::note_rect("steps_title", &r);
        let mut opts = session.options.clone();
        let mut changed = ui
            .checkbox(&mut opts.normalised_steps, "normalised")
            .on_hover_text("Output divided by its final value (Fig. 7).")
            .changed();
        changed |= ui
            .checkbox(&mut opts.show_linear_band, "linear family band")
            .on_hover_text("Min / max over the family members of the linear loop's response.")
            .changed();
        // The amplitudes as text; applied when valid, on Enter or when the field loses focus.
        let id = ui.scope_id().with("step_amplitudes_text");
        let current = format_amplitudes(&opts.step_amplitudes_rev);
        let mut text = ui
            .data_mut(|d| d.get_temp::<String>(id))
            .unwrap_or_else(|| current.clone());
        let label = ui.label("amplitudes (rev)");
        let response = ui
            .add(egui::TextEdit::singleline(&mut text).desired_width(110.0))
            .labelled_by(label.id)
            .on_hover_text("Step amplitudes in rev, comma separated (1 to 4 values, 0 < a <= 1).");
        if response.lost_focus() {
            match parse_amplitudes(&text) {
                Ok(a) => {
                    opts.step_amplitudes_rev = a;
                    changed = true;
                    ui.data_mut(|d| d.remove::<String>(id));
                }
                Err(_) => {
                    ui.data_mut(|d| d.insert_temp(id, text.clone()));
                }
            }
        } else if response.changed() {
            ui.data_mut(|d| d.insert_temp(id, text.clone()));
        }
        if let Err(e) = parse_amplitudes(&text) {
            ui.colored_label(ui.visuals().error_fg_color, e.to_string());
        }
        if changed {
            actions.push(Edit::SetOptions(opts));
        }
    });
    if ui.available_height() >= METRICS_OPEN_MIN_HEIGHT {
        metrics_table(ui, data, derived);
    } else {
        // A short panel (the Overview's): the table folded, so that the plot keeps its room.
        egui::CollapsingHeader::new("Step metrics")
            .id_salt("step_metrics_folded")
            .default_open(false)
            .show(ui, |ui| metrics_table(ui, data, derived));
    }

    servo_limit(ui, derived, job, actions);
    plot(ui, session, data, Fit::Full);
}

/// The responses' plot, filling the rest of `ui`; in the full view its key above it (off
/// the curves) and its axis titles.
fn plot(ui: &mut egui::Ui, session: &Session, data: &StepsData, fit: Fit) {
    let normalised = session.options.normalised_steps;
    let view = if normalised {
        &data.normalised_view
    } else {
        &data.raw_view
    };
    let show_band = session.options.show_linear_band && !view.bands.is_empty();
    let worst_name = if normalised {
        "worst member (linear)".to_string()
    } else {
        format!("worst member (linear, {} rev)", data.worst_amplitude_rev)
    };
    let ls = super::line_scale(session);
    let hl_servo = session.lesson.highlights(Highlight::ServoSteps);
    let hl_worst = session.lesson.highlights(Highlight::WorstMember);
    // The key, above the plot: it never covers a curve (a tile's caption is its key).
    if fit == Fit::Full {
        let key = ui.horizontal_wrapped(|ui| {
            for (i, s) in data.nonlinear.iter().enumerate() {
                if s.response.is_ok() {
                    let color = AMPLITUDE_COLORS[i % AMPLITUDE_COLORS.len()];
                    key_entry(
                        ui,
                        Swatch::Line(color),
                        &format!("servo {} rev", s.amplitude_rev),
                    );
                }
            }
            if data.linear_nominal.is_ok() {
                let (swatch, text) = if normalised {
                    (Swatch::Dashed(palette::T0), "linear nominal")
                } else {
                    let c = ui.visuals().text_color();
                    (Swatch::Dashed(c), "linear nominal (dashed, per amplitude)")
                };
                key_entry(ui, swatch, text);
            }
            let worst_text = match (&data.worst, view.worst_diverges_at) {
                (Some(Ok(_)), Some(at)) if view.worst_leaves_plot => {
                    format!(
                        "{worst_name}: diverges, leaves the plot at t = {:.2} s",
                        at[0]
                    )
                }
                (Some(Ok(_)), Some(_)) => {
                    format!("{worst_name}: diverges (grows through the window)")
                }
                (Some(Ok(_)), None) => worst_name.clone(),
                (Some(Err(e)), _) => format!("worst member (linear): {e}"),
                (None, _) => "no worst member at this design".to_string(),
            };
            let r = key_entry(ui, Swatch::Line(palette::WORST), &worst_text);
            super::note_rect("steps_key_worst", &r);
            if show_band {
                key_entry(
                    ui,
                    Swatch::Fill(palette::T0.gamma_multiply(0.35)),
                    "family band (linear)",
                );
            }
        });
        super::note_rect("steps_key", &key.response);
    }

    let mut plot = Plot::new("step_responses").id(egui::Id::unique(STEP_PLOT_ID));
    if fit == Fit::Full {
        plot = plot.x_axis_label("t (s)").y_axis_label(if normalised {
            "y / y_final"
        } else {
            "y (rev)"
        });
    }
    let plot = plot
        // The views' y ranges carry their own headroom: a diverging response is cut at the
        // plot's edge.
        .set_margin_fraction(egui::vec2(0.05, 0.0))
        .include_y(view.y_min)
        .include_y(view.y_max)
        .allow_scroll(false);
    let error_color = ui.visuals().error_fg_color;
    let response = plot.show(ui, |plot_ui| {
        if show_band {
            for b in &view.bands {
                plot_ui.add(
                    FilledArea::new("family (linear)", &data.band_t_s, &b.lo, &b.hi)
                        .fill_color(palette::T0.gamma_multiply(0.35)),
                );
            }
        }
        for (i, s) in data.nonlinear.iter().enumerate() {
            let Ok(r) = &s.response else { continue };
            let color = AMPLITUDE_COLORS[i % AMPLITUDE_COLORS.len()];
            let y = if normalised {
                r.normalised()
            } else {
                r.signals.y_rev.clone()
            };
            let pts: Vec<[f64; 2]> = r
                .signals
                .t_s
                .iter()
                .zip(&y)
                .map(|(t, y)| [*t, *y])
                .collect();
            if hl_servo {
                super::halo_line(plot_ui, &pts, session);
            }
            plot_ui.line(
                Line::new(
                    format!("servo {} rev", s.amplitude_rev),
                    PlotPoints::from(pts),
                )
                .color(color)
                .width(if hl_servo { 3.0 * ls } else { 1.8 * ls }),
            );
            if !normalised && let Ok(lin) = &data.linear_nominal {
                let pts: Vec<[f64; 2]> = lin
                    .signals
                    .t_s
                    .iter()
                    .zip(&lin.signals.y_rev)
                    .map(|(t, y)| [*t, *y * s.amplitude_rev])
                    .collect();
                plot_ui.line(
                    Line::new(
                        format!("linear {} rev", s.amplitude_rev),
                        PlotPoints::from(pts),
                    )
                    .color(color)
                    .style(LineStyle::dashed_dense())
                    .stroke(Stroke::new(1.0, color)),
                );
            }
        }
        if !view.worst.is_empty() {
            if hl_worst {
                super::halo_line(plot_ui, &view.worst, session);
            }
            plot_ui.line(
                Line::new(worst_name.clone(), PlotPoints::from(view.worst.clone()))
                    .color(palette::WORST)
                    .width(if hl_worst { 3.2 * ls } else { 1.6 * ls }),
            );
        }
        if let Some(at) = view.worst_diverges_at {
            // The marker where the diverging response leaves the plot (or ends), its word
            // written inwards, 8 points clear of the dot.
            let t_mid = 0.5 * STEP_DURATION_S;
            let clear_t = 8.0 / plot_ui.transform().dpos_dvalue_x().abs().max(1e-9);
            let (h, text_t) = if at[0] > t_mid {
                (egui::Align::Max, at[0] - clear_t)
            } else {
                (egui::Align::Min, at[0] + clear_t)
            };
            let v = if at[1] >= view.y_max {
                egui::Align::Min
            } else if at[1] <= view.y_min {
                egui::Align::Max
            } else {
                egui::Align::Center
            };
            plot_ui.points(
                Points::new("", vec![at])
                    .radius(4.0 * ls)
                    .color(palette::WORST),
            );
            plot_ui.text(
                Text::new(
                    "",
                    PlotPoint::new(text_t, at[1]),
                    egui::RichText::new("diverges")
                        .color(error_color)
                        .size(14.0)
                        .strong(),
                )
                .anchor(egui::Align2([h, v])),
            );
        }
        if normalised && let Ok(lin) = &data.linear_nominal {
            let pts: Vec<[f64; 2]> = lin
                .signals
                .t_s
                .iter()
                .zip(&lin.signals.y_rev)
                .map(|(t, y)| [*t, *y])
                .collect();
            plot_ui.line(
                Line::new("linear nominal", PlotPoints::from(pts))
                    .color(palette::T0)
                    .style(LineStyle::dashed_dense()),
            );
        }
    });
    super::note_rect("steps_plot", &response.response);
}

/// The step plot's egui id (its memory holds the transform from plot to screen).
pub const STEP_PLOT_ID: &str = "step_responses_plot";

/// How a key entry shows its curve.
enum Swatch {
    Line(Color32),
    Dashed(Color32),
    Fill(Color32),
}

/// One entry of a plot's key: its swatch, then its text, laid out as one piece (a wrapped row
/// moves it whole to the next line), read by screen readers as its text.
fn key_entry(ui: &mut egui::Ui, swatch: Swatch, text: &str) -> egui::Response {
    let galley = egui::WidgetText::from(egui::RichText::new(text).small()).into_galley(
        ui,
        Some(egui::TextWrapMode::Extend),
        f32::INFINITY,
        egui::TextStyle::Small,
    );
    let swatch_size = egui::vec2(22.0, galley.size().y.max(10.0));
    let gap = 4.0;
    let size = egui::vec2(swatch_size.x + gap + galley.size().x, swatch_size.y);
    let (rect, response) = ui.allocate_exact_size(size, egui::Sense::hover());
    response.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Label, ui.is_enabled(), text));
    let painter = ui.painter();
    let sw = egui::Rect::from_min_size(rect.min, swatch_size);
    let y = sw.center().y;
    match swatch {
        Swatch::Line(c) => {
            painter.line_segment(
                [egui::pos2(sw.left(), y), egui::pos2(sw.right(), y)],
                Stroke::new(2.0, c),
            );
        }
        Swatch::Dashed(c) => {
            for k in 0..3 {
                let x = sw.left() + 8.0 * k as f32;
                painter.line_segment(
                    [egui::pos2(x, y), egui::pos2(x + 5.0, y)],
                    Stroke::new(1.5, c),
                );
            }
        }
        Swatch::Fill(c) => {
            painter.rect_filled(sw.shrink2(egui::vec2(0.0, 2.0)), 1.0, c);
        }
    }
    let text_pos = egui::pos2(sw.right() + gap, rect.top());
    painter.galley(text_pos, galley, ui.visuals().text_color());
    response
}

/// One cell of the metrics table: its text, red where it reports a failure.
struct Cell {
    text: String,
    error: bool,
}

impl Cell {
    fn plain(text: impl Into<String>) -> Self {
        Self {
            text: text.into(),
            error: false,
        }
    }

    fn error(text: impl Into<String>) -> Self {
        Self {
            text: text.into(),
            error: true,
        }
    }
}

/// The metrics table's header: each column's title and what it measures.
const METRIC_COLUMNS: [(&str, &str); 4] = [
    ("amplitude", "The step's set point, rev."),
    ("overshoot", "Overshoot over the set point, % of the step."),
    (
        "settling (2 %)",
        "When y enters the band set point +- 2 % of the step for the last time, s; 'not \
         settled in the window' where the window ends outside that band.",
    ),
    (
        "final value (% of step)",
        "The mean of the window's last 5 %, in rev and as a fraction of the step.",
    ),
];

/// Below this width (points) the metrics are laid out as wrapped rows rather than a grid (a
/// projector's narrow central panel): no cell is cut.
const METRICS_GRID_MIN_WIDTH: f32 = 560.0;

/// Below this height (points) of the step panel its metrics table starts folded.
const METRICS_OPEN_MIN_HEIGHT: f32 = 450.0;

/// The rows of the metrics table: each servo amplitude, the worst member's and the linear
/// nominal's unit steps.
fn metric_rows(data: &StepsData, derived: &Derived) -> Vec<[Cell; 4]> {
    let measured = |m: &robust_servo_core::sim::StepMetrics, last: String| {
        [
            Cell::plain(format!("{:.2} %", m.overshoot_pct)),
            Cell::plain(m.settling_text()),
            Cell::plain(last),
        ]
    };
    let unit_final = |m: &robust_servo_core::sim::StepMetrics| {
        format!("{:.1} % (unit step)", 100.0 * m.final_fraction)
    };
    let mut rows = Vec::new();
    for s in &data.nonlinear {
        let name = Cell::plain(format!("{} rev", s.amplitude_rev));
        let [a, b, c] = match &s.response {
            Ok(r) => measured(
                &r.metrics,
                format!(
                    "{:.4} rev, {:.1} %",
                    r.metrics.final_value_rev,
                    100.0 * r.metrics.final_fraction
                ),
            ),
            Err(e) => [Cell::error(e.to_string()), Cell::plain(""), Cell::plain("")],
        };
        rows.push([name, a, b, c]);
    }
    if let Some(Ok(r)) = &data.worst {
        // The worst member's unit step: its metrics, or that it diverges.
        let diverges = derived.worst.as_ref().is_some_and(|w| w.destabilising);
        let name = Cell::plain("worst member (linear)");
        let [a, b, c] = if diverges {
            [
                Cell::error("diverges"),
                Cell::plain(""),
                Cell::plain("(unit step)"),
            ]
        } else {
            measured(&r.metrics, unit_final(&r.metrics))
        };
        rows.push([name, a, b, c]);
    }
    if let Ok(r) = &data.linear_nominal {
        let [a, b, c] = measured(&r.metrics, unit_final(&r.metrics));
        rows.push([Cell::plain("linear nominal"), a, b, c]);
    }
    rows
}

/// The step metrics: a grid where there is room, else one wrapped row per response (its
/// cells move whole to the next line).
fn metrics_table(ui: &mut egui::Ui, data: &StepsData, derived: &Derived) {
    let rows = metric_rows(data, derived);
    let error_color = ui.visuals().error_fg_color;
    let cell = |ui: &mut egui::Ui, c: &Cell| {
        if c.error {
            ui.colored_label(error_color, &c.text);
        } else {
            ui.label(&c.text);
        }
    };
    if ui.available_width() >= METRICS_GRID_MIN_WIDTH {
        egui::Grid::new("step_metrics")
            .num_columns(METRIC_COLUMNS.len())
            .striped(true)
            .show(ui, |ui| {
                for (title, tip) in METRIC_COLUMNS {
                    ui.strong(title).on_hover_text(tip);
                }
                ui.end_row();
                for row in &rows {
                    for c in row {
                        cell(ui, c);
                    }
                    ui.end_row();
                }
            });
    } else {
        for row in &rows {
            ui.horizontal_wrapped(|ui| {
                ui.strong(&row[0].text);
                for (c, (title, tip)) in row[1..].iter().zip(&METRIC_COLUMNS[1..]) {
                    if c.text.is_empty() {
                        continue;
                    }
                    ui.weak(*title).on_hover_text(*tip);
                    cell(ui, c);
                }
            });
        }
    }
}

/// "0.25, 0.5, 1".
fn format_amplitudes(a: &[f64]) -> String {
    a.iter()
        .map(|v| v.to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

/// Parses 1 to 4 comma-separated amplitudes in (0, 1] rev ([`StepAmplitudes::new`] checks
/// them; a part that is not a number is named).
pub fn parse_amplitudes(text: &str) -> Result<StepAmplitudes, AppError> {
    let values = text
        .split(',')
        .map(|p| {
            let p = p.trim();
            p.parse::<f64>().map_err(|_| AppError::BadField {
                field: "amplitude".into(),
                text: p.to_string(),
                expected: "a number",
            })
        })
        .collect::<Result<Vec<f64>, AppError>>()?;
    Ok(StepAmplitudes::new(values).map_err(SessionError::from)?)
}

/// The servo's own lambda limit beside both lambda_min of the family: the box's guarantee
/// against one real loop. Computed on request.
fn servo_limit(ui: &mut egui::Ui, derived: &Derived, job: Option<&Job>, actions: &mut Actions) {
    let lambda_min = |m: robust_servo_core::analysis::LambdaMin| {
        m.lambda_s()
            .map_or("none".to_string(), |l| format!("{l:.4} s"))
    };
    ui.horizontal_wrapped(|ui| {
        ui.label("Servo's own lambda limit (settles above it):")
            .on_hover_text(
                "The smallest lambda at which the nonlinear servo's step still settles without \
                 sustained oscillation (crates/core/src/sim/limit.rs), beside the family's lambda_min: the \
                 box guarantees every plant in it, the servo is one loop.",
            );
        let finding = job.filter(|j| matches!(j.kind, JobKind::ServoLimit(_)));
        match (&derived.servo_limit, finding) {
            (None, Some(job)) => {
                let text = match (&job.detail, job.cancelling) {
                    (_, true) => "cancelling...".to_string(),
                    (Some(d), false) => d.clone(),
                    (None, false) => "finding...".to_string(),
                };
                let bar = egui::ProgressBar::new(job.progress.unwrap_or(0.0) as f32)
                    .desired_width(260.0)
                    .text(text);
                let r = ui.add(bar);
                super::note_rect("servo_limit_progress", &r);
                let cancel = ui.add_enabled(!job.cancelling, egui::Button::new("Cancel"));
                super::note_rect("cancel_servo_limit", &cancel);
                if cancel.clicked() {
                    actions.push(Effect::CancelJob);
                }
            }
            (None, None) => {
                let r = ui.add_enabled(job.is_none(), egui::Button::new("Find"));
                let r = match job {
                    Some(j) => {
                        r.on_disabled_hover_text(format!("{} runs: wait or cancel it", j.label))
                    }
                    None => r.on_hover_text(
                        "Runs in the background (about 100 step simulations); a family change \
                         discards it.",
                    ),
                };
                super::note_rect("find_servo_limit", &r);
                if r.clicked() {
                    actions.push(Effect::FindServoLimit);
                }
            }
            (Some(Err(e)), _) => {
                ui.colored_label(ui.visuals().error_fg_color, e.to_string());
            }
            (Some(Ok(limit)), _) => {
                let parts: Vec<String> = limit
                    .rows
                    .iter()
                    .map(|row| {
                        let value = match row.limit {
                            ServoLambdaLimit::Limit { lambda_s, .. } => format!("{lambda_s:.4} s"),
                            ServoLambdaLimit::BelowScan { lowest_s } => {
                                format!("below {lowest_s} s")
                            }
                            ServoLambdaLimit::FailsAtTop { lambda_s, .. } => {
                                format!("fails already at {lambda_s} s")
                            }
                        };
                        format!("{} rev {value}", row.amplitude_rev)
                    })
                    .collect();
                let r = ui.strong(parts.join(" · "));
                super::note_rect("servo_limit", &r);
                r.on_hover_text(
                    "At 1 rev the sensor's range (+-1 rev) clips the overshoot: the loop rests \
                     against the end of the range, and the measured step looks settled.",
                );
            }
        }
    });
    ui.label(
        egui::RichText::new(format!(
            "family's lambda_min: disk {}, CDT {}{}",
            lambda_min(derived.lambda_min_disk),
            lambda_min(derived.lambda_min_cdt),
            match &derived.servo_limit {
                Some(Ok(l)) => format!(
                    "; the servo's small-signal plant alone: {:.4} s",
                    l.small_signal_limit_s
                ),
                _ => String::new(),
            }
        ))
        .small(),
    );
}
