//! The worst case of the family, in the design panel: the worst member and its closed-loop
//! pole, the margins that hold for every plant of the box with the usual rules of thumb, and
//! the conservatism ladder (lambda_min by each description of the uncertainty) against the
//! current lambda. Everything is read from [`Derived`] (`worst`, `margins`, `conservatism`).

use super::{label_tip, palette};
use crate::derived::Derived;
use crate::session::Session;
use eframe::egui::{self, Color32, RichText};
use robust_servo_core::analysis::{FamilyMargin, LambdaMin, MarginKind, MarginReason};

/// Readout colours: a rule of thumb met, or not, or a value on the stability boundary.
const GOOD: Color32 = Color32::from_rgb(0x2c, 0xa0, 0x2c);
const POOR: Color32 = Color32::from_rgb(0xd6, 0x27, 0x28);
const AT_LIMIT: Color32 = Color32::from_rgb(0xd6, 0x8a, 0x00);

/// Whether `v` printed with `digits` decimals reads as 0 ("0.000" or "-0.000").
fn reads_as_zero(v: f64, digits: usize) -> bool {
    v.abs() < 0.5 * 10f64.powi(-(digits as i32))
}

/// The worst member and the family's margins.
pub fn show_margins(ui: &mut egui::Ui, derived: &Derived) {
    ui.label(RichText::new("Worst case over the box").strong())
        .on_hover_text(
            "Exact from the value sets: the worst of each margin over every plant of the box \
             (not only the table's members), with the plant that attains it.",
        );
    egui::Grid::new("worst_readouts")
        .num_columns(2)
        .striped(true)
        .show(ui, |ui| {
            if let Some(w) = &derived.worst {
                let q = &w.plant;
                label_tip(
                    ui,
                    "worst member",
                    "The box point whose L(jw) is the critical perturbation point at the k_N \
                     peak; below lambda_min (CDT), a member whose loop is unstable (where the \
                     box reaches farthest out on the negative real axis).",
                );
                ui.label(format!("K {:.3}, tau {:.3}, theta {:.3}", q.k(), q.tau(), q.theta()))
                    .on_hover_text(format!("at w = {:.3} rad/s, k_N = {:.4}", w.omega_rad_s, w.k_n));
                ui.end_row();
                label_tip(
                    ui,
                    "its pole",
                    "The rightmost root of lambda K0 s (tau s + 1) + K (1 + tau0 s) e^(-theta s) = 0 \
                     (Newton from the crossing frequency, checked by the argument principle).",
                );
                let p = w.rightmost_pole;
                let text = format!("{:.3} +- j{:.3}", p.re, p.im);
                // A pole whose real part reads 0 at the shown precision is on the boundary
                // as far as the reader can tell: said so, in neither colour of a verdict.
                let (state, color) = if w.destabilising {
                    ("unstable", POOR)
                } else if reads_as_zero(p.re, 3) {
                    ("at the limit", AT_LIMIT)
                } else {
                    ("stable", GOOD)
                };
                ui.label(RichText::new(format!("{text} ({state})")).color(color));
                ui.end_row();
            }
            if let Some(m) = &derived.margins {
                margin_row(
                    ui,
                    "GM",
                    &m.gain_margin,
                    3,
                    Some(1.0),
                    |v| v >= GM_MIN,
                    "Gain margin of the worst plant: 1 / |L| at its phase crossover, the factor \
                     by which the gain may grow. Rule of thumb: GM > 2.",
                );
                margin_row(
                    ui,
                    "PM (deg)",
                    &m.phase_margin_deg,
                    2,
                    Some(0.0),
                    |v| v >= PM_MIN_DEG,
                    "Phase margin of the worst plant: 180 deg + arg L at its gain crossover. \
                     Rule of thumb: PM > 45 deg.",
                );
                margin_row(
                    ui,
                    "DM (s)",
                    &m.delay_margin_s,
                    4,
                    Some(0.0),
                    |v| v > 0.0,
                    "Delay margin: the extra delay every plant of the box tolerates, min over \
                     gain crossovers of PM / w_gc.",
                );
                margin_row(
                    ui,
                    "Ms",
                    &m.ms,
                    3,
                    None,
                    |v| v <= MS_MAX,
                    "Peak sensitivity max |S| = max over w of 1 / dist(-1, V(jw)): the worst \
                     amplification of disturbances. Rule of thumb: Ms < 2.",
                );
                margin_row(
                    ui,
                    "Mt",
                    &m.mt,
                    3,
                    None,
                    |v| v <= MT_MAX,
                    "Peak complementary sensitivity max |T| = max over w and V(jw) of \
                     |L / (1 + L)|. Rule of thumb: Mt < 1.5.",
                );
            }
        });
    if derived.margins.is_some() {
        margin_key(ui);
    }
}

/// The key of the margins' colours: which rule of thumb each value is held to.
fn margin_key(ui: &mut egui::Ui) {
    ui.horizontal_wrapped(|ui| {
        ui.spacing_mut().item_spacing.x = 4.0;
        ui.label(RichText::new("green").color(GOOD).small());
        ui.label(RichText::new("meets its rule of thumb,").small());
        ui.label(RichText::new("red").color(POOR).small());
        ui.label(RichText::new("does not:").small());
        ui.label(RichText::new(margin_rules()).small());
    });
}

/// The rules of thumb the margins are coloured by.
const GM_MIN: f64 = 2.0;
const PM_MIN_DEG: f64 = 45.0;
const MS_MAX: f64 = 2.0;
const MT_MAX: f64 = 1.5;

/// The rules in words, as the margins' rows apply them: "GM >= 2, PM >= 45 deg, DM > 0,
/// Ms <= 2, Mt <= 1.5".
pub fn margin_rules() -> String {
    format!("GM >= {GM_MIN}, PM >= {PM_MIN_DEG} deg, DM > 0, Ms <= {MS_MAX}, Mt <= {MT_MAX}")
}

/// One margin: its value coloured by the rule of thumb, the frequency and plant on hover.
/// `boundary` is the value at which a member is on the stability boundary (GM 1, PM and DM
/// 0): a value that reads as it at the shown precision is "at the limit", never green.
fn margin_row(
    ui: &mut egui::Ui,
    name: &str,
    m: &FamilyMargin,
    digits: usize,
    boundary: Option<f64>,
    good: impl Fn(f64) -> bool,
    tip: &str,
) {
    // None is an infinite or undefined margin (its reason says which): good for GM (no phase
    // crossover), bad for the others (a member unstable, the nominal loop unstable).
    let infinite_good = good(f64::INFINITY);
    label_tip(ui, name, tip);
    let text = match m.value {
        // A phase "margin" of a member already unstable is no margin: said so (the phase at
        // its crossover is on hover).
        Some(_) if m.reason == Some(MarginReason::NegativePhaseMargin) => {
            RichText::new("unstable").color(POOR)
        }
        Some(v) if boundary.is_some_and(|b| reads_as_zero(v - b, digits)) => {
            RichText::new(format!("{v:.digits$} (at the limit)")).color(AT_LIMIT)
        }
        Some(v) => RichText::new(format!("{v:.digits$}")).color(if good(v) { GOOD } else { POOR }),
        None => {
            let word = match m.reason.map(MarginReason::null_kind) {
                Some(MarginKind::Unbounded) => "unbounded",
                Some(MarginKind::Infinite) | None => "infinite",
                Some(_) => "none",
            };
            let ok = word == "infinite" && infinite_good;
            RichText::new(word).color(if ok { GOOD } else { POOR })
        }
    };
    let response = ui.label(text);
    let at = match (m.omega_rad_s, m.plant) {
        (Some(w), Some(q)) => Some(format!(
            "at w = {w:.3} rad/s, plant K {:.4}, tau {:.4}, theta {:.4}",
            q.k(),
            q.tau(),
            q.theta()
        )),
        _ => None,
    };
    let crossover_phase = match (m.reason, m.value) {
        (Some(MarginReason::NegativePhaseMargin), Some(v)) => Some(format!(
            "180 deg + arg L at the member's gain crossover: {v:.2} deg"
        )),
        _ => None,
    };
    let hover: Vec<String> = m
        .reason
        .map(|r| r.to_string())
        .into_iter()
        .chain(crossover_phase)
        .chain(at)
        .collect();
    if !hover.is_empty() {
        response.on_hover_text(hover.join("\n"));
    }
    ui.end_row();
}

/// The conservatism ladder: a log lambda axis with each description's lambda_min and the
/// current lambda.
pub fn show_ladder(ui: &mut egui::Ui, session: &Session, derived: &Derived) {
    let Ok(c) = &derived.conservatism else {
        return;
    };
    let rungs: [(&str, LambdaMin, Color32, String); 4] = [
        (
            "sampled",
            c.lambda_min_sampled,
            palette::member(super::is_dark(session)),
            format!(
                "{} random members + the family's (seed {})",
                c.samples, c.seed
            ),
        ),
        (
            "CDT",
            c.lambda_min_cdt,
            palette::K_N,
            "exact value sets".to_string(),
        ),
        (
            "disk",
            c.lambda_min_disk,
            palette::T0_L,
            "the paper's l(w)".to_string(),
        ),
        (
            "weight",
            c.lambda_min_weight,
            palette::L_MULT,
            format!(
                "first-order w_I(s) = ({:.4} s + {:.4}) / ({:.4} s + 1) over l(w)",
                c.weight.num[0], c.weight.num[1], c.weight.den[0]
            ),
        ),
    ];
    ui.label(RichText::new("What each description costs (lambda_min)").strong())
        .on_hover_text(
            "lambda_min of the same family described four ways: a sampled family (optimistic), \
             the exact value sets (CDT), the paper's disk and a rational weight covering it \
             (as an H-infinity design needs). The line is the current lambda.",
        );
    let values: Vec<f64> = rungs
        .iter()
        .filter_map(|r| r.1.lambda_s())
        .filter(|l| *l > 0.0)
        .chain([session.lambda_s])
        .collect();
    let lo = values.iter().cloned().fold(f64::INFINITY, f64::min) / 1.5;
    let hi = values.iter().cloned().fold(0.0, f64::max) * 1.5;
    let (rect, response) =
        ui.allocate_exact_size(egui::vec2(ui.available_width(), 58.0), egui::Sense::hover());
    let painter = ui.painter_at(rect);
    let visuals = ui.visuals();
    painter.rect_filled(rect, 2.0, visuals.extreme_bg_color);
    let x_of = |l: f64| {
        let f = ((l.ln() - lo.ln()) / (hi.ln() - lo.ln())).clamp(0.0, 1.0) as f32;
        rect.left() + 6.0 + f * (rect.width() - 12.0)
    };
    let axis_y = rect.bottom() - 12.0;
    painter.line_segment(
        [
            egui::pos2(rect.left() + 6.0, axis_y),
            egui::pos2(rect.right() - 6.0, axis_y),
        ],
        egui::Stroke::new(1.0, visuals.weak_text_color()),
    );
    let mut tip = Vec::new();
    for (i, (name, m, color, what)) in rungs.iter().enumerate() {
        let value = m.lambda_s();
        tip.push(format!(
            "{name}: {} s ({what})",
            value.map_or("none".to_string(), |l| format!("{l:.4}"))
        ));
        let Some(l) = value.filter(|l| *l > 0.0) else {
            continue;
        };
        let x = x_of(l);
        painter.line_segment(
            [egui::pos2(x, axis_y - 6.0), egui::pos2(x, axis_y + 4.0)],
            egui::Stroke::new(2.5, *color),
        );
        // Labels alternate between two rows so that close rungs stay legible.
        let y = rect.top() + 4.0 + 12.0 * (i % 2) as f32;
        painter.text(
            egui::pos2(x, y),
            egui::Align2::CENTER_TOP,
            format!("{name} {l:.3}"),
            egui::FontId::proportional(10.0),
            *color,
        );
    }
    let x = x_of(session.lambda_s);
    painter.line_segment(
        [
            egui::pos2(x, rect.top() + 30.0),
            egui::pos2(x, axis_y + 6.0),
        ],
        egui::Stroke::new(1.5, visuals.text_color()),
    );
    response.on_hover_text(tip.join("\n"));
}
