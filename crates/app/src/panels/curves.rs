//! Curves over w (Fig. 5): |T0| l (disk test, Eq. 21) and k_N (critical direction, Eq. 22)
//! with the unity line; l(w) and |T0| on request; the current w as a cursor; a click sets w.
//! egui_plot has no log axis: the x coordinate is log10(w) with a formatter that prints w.

use super::{Actions, Edit, Fit, palette};
use crate::derived::Derived;
use crate::session::Session;
use eframe::egui::{self, Stroke};
use egui_plot::{Corner, HLine, Legend, Line, Plot, PlotPoints, VLine};
use robust_servo_core::lesson::Highlight;

/// The curves view in `ui`'s available rect.
pub fn show(ui: &mut egui::Ui, session: &Session, derived: &Derived, actions: &mut Actions) {
    show_fit(ui, session, derived, actions, Fit::Full);
}

/// The curves as a tile of the Overview in presentation mode: the caption with the legend,
/// and the plot, without the curve switches.
pub fn show_tile(ui: &mut egui::Ui, session: &Session, derived: &Derived, actions: &mut Actions) {
    show_fit(ui, session, derived, actions, Fit::Tile);
}

/// The curves' names and colours, for the legend (drawn by the plot, or in presentation mode
/// beside the caption, where it covers no curve).
/// A tile names the curves only (the unity line and the w cursor speak for themselves).
fn legend_entries(session: &Session, fit: Fit) -> Vec<(&'static str, egui::Color32)> {
    let mut v = vec![
        ("|T0| l (disk)", palette::T0_L),
        ("k_N (CDT)", palette::K_N),
    ];
    if session.options.show_l_curve {
        v.push(("l(w)", palette::L_MULT));
    }
    if session.options.show_t0_curve {
        v.push(("|T0|", palette::T0));
    }
    if fit == Fit::Tile {
        return v;
    }
    if session.lesson.highlights(Highlight::KNPeak) {
        v.push(("k_N peak (dot)", palette::K_N));
    }
    v.push(("unity (dashed)", palette::T0));
    v.push(("w (cursor)", palette::CPR));
    v
}

fn show_fit(
    ui: &mut egui::Ui,
    session: &Session,
    derived: &Derived,
    actions: &mut Actions,
    fit: Fit,
) {
    let presentation = session.options.presentation;
    ui.horizontal_wrapped(|ui| {
        let hover = "Disk test: robust iff |T0(jw)| l(w) <= 1 for all w (Eq. 21). Critical \
                     direction test: robust iff k_N(w) < 1 for all w (Eq. 22). Click to set w.";
        if fit == Fit::Tile {
            // The caption is the legend: the curves' names in their colours.
            for (name, color) in legend_entries(session, fit) {
                ui.label(egui::RichText::new(name).color(color).strong())
                    .on_hover_text(hover);
            }
            return;
        }
        let title = match session.design.free() {
            None => format!("Robustness over w at lambda = {:.4} s", session.lambda_s),
            Some(f) => format!("Robustness over w under {:.4}", f.controller()),
        };
        ui.strong(title).on_hover_text(hover);
        if presentation {
            for (name, color) in legend_entries(session, fit) {
                ui.label(egui::RichText::new(name).color(color).strong());
            }
        }
        let mut opts = session.options.clone();
        let mut changed = ui
            .checkbox(&mut opts.show_l_curve, "l(w)")
            .on_hover_text("Multiplicative uncertainty bound l(w) (Eq. 15).")
            .changed();
        changed |= ui
            .checkbox(&mut opts.show_t0_curve, "|T0|")
            .on_hover_text("Nominal complementary sensitivity |T0(jw)|.")
            .changed();
        if changed {
            actions.push(Edit::SetOptions(opts));
        }
    });

    // The family's range (the paper's 0.1 .. 300 rad/s, moved by whole decades with 1/theta0).
    let (w_lo, w_hi) = derived.omega_range_rad_s();
    let pts = || {
        derived
            .curves
            .points
            .iter()
            .filter(move |p| p.omega_rad_s >= w_lo && p.omega_rad_s <= w_hi)
    };
    let series = |f: fn(&robust_servo_core::analysis::CurvePoint) -> f64| -> Vec<[f64; 2]> {
        pts().map(|p| [p.omega_rad_s.log10(), f(p)]).collect()
    };
    let t0_l = series(|p| p.t0_l);
    let k_n = series(|p| p.k_n);
    let l_mult = session.options.show_l_curve.then(|| series(|p| p.l_mult));
    let t0 = session.options.show_t0_curve.then(|| series(|p| p.t0_abs));
    let cursor_x = session.omega_rad_s.log10();

    let mut plot = Plot::new("curves_over_omega").id(egui::Id::unique(CURVES_PLOT_ID));
    if !presentation {
        // Top left: at low w the curves are low (|T0| l, k_N and l about 0.13) or at 1 (|T0|,
        // the unity line), under the room the y range keeps up to 1.2; top right is where
        // l(w) climbs out of the plot at high w.
        plot = plot.legend(Legend::default().position(Corner::LeftTop));
    }
    if fit == Fit::Full {
        plot = plot.x_axis_label("w (rad/s)").y_axis_label("|T0| l,  k_N");
    }
    let plot = plot
        .x_axis_formatter(|mark, _range| {
            if (mark.value - mark.value.round()).abs() < 1e-9 {
                format_omega(10f64.powf(mark.value.round()))
            } else {
                String::new()
            }
        })
        .label_formatter(|hover| {
            let (name, p) = match hover {
                egui_plot::HoverPosition::NearDataPoint {
                    plot_name,
                    position,
                    ..
                } => (*plot_name, *position),
                egui_plot::HoverPosition::Elsewhere { position } => ("", *position),
            };
            Some(format!(
                "{name}\nw = {:.3} rad/s\n{:.4}",
                10f64.powf(p.x),
                p.y
            ))
        })
        .include_y(0.0)
        .include_y(1.2)
        .include_x(w_lo.log10())
        .include_x(w_hi.log10())
        .allow_zoom(false)
        .allow_drag(false)
        .allow_scroll(false)
        .allow_boxed_zoom(false)
        .allow_double_click_reset(false);
    let ls = super::line_scale(session);
    let hl = |h: Highlight| session.lesson.highlights(h);
    let (hl_t0l, hl_kn, hl_l, hl_peak) = (
        hl(Highlight::T0LCurve),
        hl(Highlight::KNCurve),
        hl(Highlight::LMultCurve),
        hl(Highlight::KNPeak),
    );
    let peak = [
        derived.analysis.peaks.cdt.omega_rad_s.log10(),
        derived.analysis.peaks.cdt.value,
    ];
    let response = plot.show(ui, move |plot_ui| {
        plot_ui.hline(
            HLine::new("unity", 1.0)
                .stroke(Stroke::new(1.0, palette::T0))
                .style(egui_plot::LineStyle::dashed_loose()),
        );
        plot_ui.vline(VLine::new("w", cursor_x).stroke(Stroke::new(1.0 * ls, palette::CPR)));
        // A lesson's highlighted curve: a halo under it, and twice the width.
        for (on, pts) in [(hl_t0l, &t0_l), (hl_kn, &k_n)] {
            if on {
                super::halo_line(plot_ui, pts, session);
            }
        }
        let width = |on: bool| if on { 4.0 * ls } else { 2.0 * ls };
        plot_ui.line(
            Line::new("|T0| l (disk)", PlotPoints::from(t0_l))
                .color(palette::T0_L)
                .width(width(hl_t0l)),
        );
        plot_ui.line(
            Line::new("k_N (CDT)", PlotPoints::from(k_n))
                .color(palette::K_N)
                .width(width(hl_kn)),
        );
        if hl_peak && peak[0].is_finite() {
            plot_ui.points(
                egui_plot::Points::new("", vec![peak])
                    .radius(8.0 * ls)
                    .color(palette::HIGHLIGHT),
            );
            plot_ui.points(
                egui_plot::Points::new("k_N peak", vec![peak])
                    .radius(3.5 * ls)
                    .color(palette::K_N),
            );
        }
        if let Some(l) = l_mult {
            plot_ui.line(
                Line::new("l(w)", PlotPoints::from(l))
                    .color(palette::L_MULT)
                    .width(width(hl_l) / 2.0),
            );
        }
        if let Some(t) = t0 {
            plot_ui.line(Line::new("|T0|", PlotPoints::from(t)).color(palette::T0));
        }
        if plot_ui.response().clicked() {
            plot_ui.pointer_coordinate()
        } else {
            None
        }
    });
    super::note_rect("curves_plot", &response.response);
    if let Some(p) = response.inner {
        let w = 10f64.powf(p.x).clamp(w_lo, w_hi);
        if w.is_finite() {
            actions.push(Edit::SetOmega(w));
        }
    }
}

/// The curve plot's egui id (its memory holds the transform from plot to screen).
pub const CURVES_PLOT_ID: &str = "curves_over_omega_plot";

/// A decade label: 0.1, 1, 10, 100.
fn format_omega(w: f64) -> String {
    if w >= 1.0 {
        format!("{w:.0}")
    } else {
        let s = format!("{w:.4}");
        s.trim_end_matches('0').to_string()
    }
}
