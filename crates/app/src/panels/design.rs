//! Design controls: the lambda slider with its lambda_min markers and snap buttons, the
//! readouts (Kc, Td, peaks and their frequencies, verdicts), the w slider, the recompute time.

use super::{Actions, Edit, label_tip, palette};
use crate::derived::Derived;
use crate::session::{Session, home_lambda_omega, key_step};
use eframe::egui::{self, Color32, RichText};
use robust_servo_core::analysis::Verdict;
use robust_servo_core::analysis::design::RobustnessTest;
use robust_servo_core::lesson::Highlight;

/// Width of the two log sliders, points; in presentation mode's narrower panel at most the
/// panel's width less this much, kept for the slider's name.
const SLIDER_WIDTH: f32 = 230.0;
const SLIDER_NAME_ROOM: f32 = 56.0;

/// The design panel.
pub fn show(ui: &mut egui::Ui, session: &Session, derived: &Derived, actions: &mut Actions) {
    match session.design.free() {
        None => ui.heading("IMC-PD design"),
        Some(f) => ui.heading(format!("Free {} design", f.kind().name().to_uppercase())),
    };
    ui.spacing_mut().slider_width = if session.options.presentation {
        SLIDER_WIDTH.min(ui.available_width() - SLIDER_NAME_ROOM)
    } else {
        SLIDER_WIDTH
    };

    // lambda slider (log scale) with the two lambda_min markers under it.
    ui.label("Filter time constant lambda (s)").on_hover_text(
        "IMC filter time constant lambda: Kc = 1 / (lambda K0), Td = tau0 (Eqs. 18-20). \
         Smaller lambda is faster and less robust.",
    );
    let mut lambda_s = session.lambda_s;
    let lambda_range = derived.lambda_slider_range_s();
    let slider = egui::Slider::new(&mut lambda_s, lambda_range.0..=lambda_range.1)
        .logarithmic(true)
        // The exact value under the pointer, not egui's rounder "smart aim" (which jumps from
        // 0.26 to 0.27 s here, over the 2 % window a lesson's task asks to land in).
        .smart_aim(false)
        .show_value(false)
        .text("lambda");
    let response = ui.add(slider);
    super::note_rect("lambda_slider", &response);
    let (home_lambda_s, home_omega_rad_s) = home_lambda_omega(&derived.plant);
    match focused_keys(ui, &response) {
        Some(SliderKey::Step(up)) => actions.push(Edit::SetLambda(key_step(
            session.lambda_s,
            up,
            crate::LAMBDA_KEY_STEP,
        ))),
        Some(SliderKey::Home) => actions.push(Edit::EnterLambda(home_lambda_s)),
        None if response.changed() && lambda_s != session.lambda_s => {
            actions.push(Edit::SetLambda(lambda_s))
        }
        None => {}
    }
    lambda_markers(ui, response.rect, session, derived, lambda_range);
    if let Some(typed) = value_field(ui, "lambda", "lambda_field", "s", session.lambda_s, 4) {
        actions.push(Edit::EnterLambda(typed));
    }

    // lambda_min of each test (None: no lambda passes it).
    ui.horizontal_wrapped(|ui| {
        let tests = [
            (
                RobustnessTest::Disk,
                "Disk",
                derived.lambda_min_disk,
                palette::T0_L,
                "Snap lambda to lambda_min of the disk test: max over w of |T0| l = 1 (Eq. 21).",
            ),
            (
                RobustnessTest::Cdt,
                "CDT",
                derived.lambda_min_cdt,
                palette::K_N,
                "Snap lambda to lambda_min of the critical direction test: max over w of \
                 k_N = 1 (Eq. 22).",
            ),
        ];
        for (test, name, found, color, hover) in tests {
            let value = found
                .lambda_s()
                .map_or("none".to_string(), |l| format!("{l:.4}"));
            let text = RichText::new(format!("{name}: {value}")).color(color);
            let snappable = found.lambda_s().is_some();
            let highlight = match test {
                RobustnessTest::Disk => Highlight::LambdaMinDisk,
                RobustnessTest::Cdt => Highlight::LambdaMinCdt,
            };
            let mut button = egui::Button::new(text);
            if session.lesson.highlights(highlight) {
                button = button.stroke(egui::Stroke::new(3.0, palette::HIGHLIGHT));
            }
            if ui
                .add_enabled(snappable, button)
                .on_hover_text(hover)
                .clicked()
            {
                actions.push(Edit::SnapLambda(test));
            }
        }
    });
    let detail = |m: robust_servo_core::analysis::LambdaMin| match (m.lambda_s(), m.omega_rad_s()) {
        (Some(l), Some(w)) => format!("{l:.4} s (w = {w:.2})"),
        (Some(0.0), None) => "0 (every lambda > 0)".to_string(),
        (Some(l), None) => format!("{l:.4} s (nominal limit)"),
        (None, _) => "none".to_string(),
    };
    let response = ui.label(
        RichText::new(format!(
            "lambda_min: disk {}, CDT {}",
            detail(derived.lambda_min_disk),
            detail(derived.lambda_min_cdt)
        ))
        .small(),
    );
    let reasons: Vec<String> = [
        ("Disk", derived.lambda_min_disk),
        ("CDT", derived.lambda_min_cdt),
    ]
    .into_iter()
    .filter_map(|(name, m)| m.reason().map(|r| format!("{name}: {r}")))
    .collect();
    if !reasons.is_empty() {
        response.on_hover_text(reasons.join("\n"));
    }
    ui.separator();

    let verdicts = derived.verdicts();
    egui::Grid::new("design_readouts")
        .num_columns(2)
        .striped(true)
        .show(ui, |ui| {
            if session.options.presentation {
                // Presentation mode: the verdicts only.
                verdict_rows(ui, verdicts, derived);
                return;
            }
            if session.design.free().is_some() {
                gain_rows(ui, derived);
            } else {
                let c = &derived.controller;
                label_tip(ui, "Kc", "Proportional gain Kc = 1 / (lambda K0) (Eq. 18).");
                ui.label(format!("{:.4}", c.kc()));
                ui.end_row();
                label_tip(
                    ui,
                    "Td (s)",
                    "Derivative time Td = tau0 (Eq. 20); Ti -> infinity (Eq. 19).",
                );
                ui.label(format!("{:.4}", c.td_s()));
                ui.end_row();
            }
            label_tip(
                ui,
                "max |T0| l",
                "Disk test (Eq. 21): robust if |T0(jw)| l(w) <= 1 for all w.",
            );
            ui.label(format!(
                "{:.4}  at w = {:.2} rad/s",
                derived.analysis.peaks.disk.value, derived.analysis.peaks.disk.omega_rad_s
            ));
            ui.end_row();
            label_tip(
                ui,
                "max k_N",
                "Critical direction test (Eq. 22): robust if k_N(w) = rho_c / |1 + L0| < 1 \
                 for all w.",
            );
            ui.label(format!(
                "{:.4}  at w = {:.2} rad/s",
                derived.analysis.peaks.cdt.value, derived.analysis.peaks.cdt.omega_rad_s
            ));
            ui.end_row();
            verdict_rows(ui, verdicts, derived);
        });
    if session.options.presentation {
        // Presentation mode: lambda and the verdicts only (w follows the Up / Down keys).
        return;
    }
    ui.separator();
    super::worst::show_margins(ui, derived);
    super::worst::show_ladder(ui, session, derived);
    ui.separator();

    ui.label("Frequency w (rad/s) of the Nyquist view")
        .on_hover_text("The frequency at which the value set V(jw) is drawn (Fig. 4).");
    let mut omega_rad_s = session.omega_rad_s;
    let omega_range = derived.omega_range_rad_s();
    let response = ui.add(
        egui::Slider::new(&mut omega_rad_s, omega_range.0..=omega_range.1)
            .logarithmic(true)
            .smart_aim(false)
            .show_value(false)
            .text("w"),
    );
    super::note_rect("omega_slider", &response);
    match focused_keys(ui, &response) {
        Some(SliderKey::Step(up)) => actions.push(Edit::SetOmega(key_step(
            session.omega_rad_s,
            up,
            crate::OMEGA_KEY_STEP,
        ))),
        Some(SliderKey::Home) => actions.push(Edit::EnterOmega(home_omega_rad_s)),
        None if response.changed() && omega_rad_s != session.omega_rad_s => {
            actions.push(Edit::SetOmega(omega_rad_s))
        }
        None => {}
    }
    if let Some(typed) = value_field(ui, "w", "omega_field", "rad/s", session.omega_rad_s, 3) {
        actions.push(Edit::EnterOmega(typed));
    }
    ui.horizontal(|ui| {
        for (label, w) in [
            ("w = 5", 5.0),
            ("disk peak", derived.analysis.peaks.disk.omega_rad_s),
            ("k_N peak", derived.analysis.peaks.cdt.omega_rad_s),
        ] {
            if ui
                .small_button(label)
                .on_hover_text("Move w there.")
                .clicked()
            {
                actions.push(Edit::SetOmega(w.clamp(omega_range.0, omega_range.1)));
            }
        }
    });
    let a = &derived.at_omega;
    egui::Grid::new("omega_readouts")
        .num_columns(2)
        .show(ui, |ui| {
            label_tip(
                ui,
                "l(w)",
                "Multiplicative uncertainty bound l(w) = max |L - L0| / |L0| (Eq. 15).",
            );
            ui.label(format!("{:.4}", a.l_mult));
            ui.end_row();
            label_tip(
                ui,
                "|T0(jw)|",
                "Nominal complementary sensitivity T0 = L0 / (1 + L0).",
            );
            ui.label(format!("{:.4}", a.t0_abs));
            ui.end_row();
            label_tip(
                ui,
                "rho_c(w)",
                "Critical perturbation radius (definition 5, Eqs. 26-33).",
            );
            ui.label(format!("{:.4}", a.cpr.rho_c));
            ui.end_row();
            label_tip(
                ui,
                "k_N(w)",
                "Nyquist robust stability margin k_N = rho_c / |1 + L0| (Eq. 22).",
            );
            ui.label(format!("{:.4}", a.cpr.k_n));
            ui.end_row();
        });
    ui.separator();
    let t = &derived.timing;
    let ms =
        t.ms.map(|ms| format!("{ms:.2} ms"))
            .unwrap_or_else(|| "n/a".into());
    ui.label(RichText::new(format!("Last recompute: {ms}")).small())
        .on_hover_text(format!("What was recomputed: {}", t.what));
}

/// The free design point's gains, rows of the readouts' grid (C = Kp + Ki/s + Kd s/(Tf s + 1)).
pub fn gain_rows(ui: &mut egui::Ui, derived: &Derived) {
    let c = derived.design_controller();
    for (name, value, tip) in [
        ("Kp", c.kp(), "Proportional gain Kp."),
        ("Ki (1/s)", c.ki(), "Integral gain Ki (the term Ki/s)."),
        (
            "Kd (s)",
            c.kd(),
            "Derivative gain Kd (the term Kd s/(Tf s + 1)).",
        ),
        ("Tf (s)", c.tf_s(), "Derivative filter time constant Tf."),
    ] {
        label_tip(ui, name, tip);
        ui.label(format!("{value:.4}"));
        ui.end_row();
    }
}

/// The verdicts' rows of the readouts' grid.
fn verdict_rows(
    ui: &mut egui::Ui,
    verdicts: robust_servo_core::analysis::Verdicts,
    derived: &Derived,
) {
    label_tip(
        ui,
        "Disk test",
        "Verdict of the multiplicative uncertainty disk (Eq. 21).",
    );
    // Why a nominal loop is unstable is the design's: lambda for the IMC-PD, else the gains.
    let imc_pd = derived.analysis.design.lambda_s().is_some();
    verdict(
        ui,
        verdicts.disk,
        derived.at_the_limit(RobustnessTest::Disk),
        imc_pd,
    );
    ui.end_row();
    label_tip(
        ui,
        "CDT",
        "Verdict of the critical direction theory (Eq. 22).",
    );
    verdict(
        ui,
        verdicts.cdt,
        derived.at_the_limit(RobustnessTest::Cdt),
        imc_pd,
    );
    ui.end_row();
}

/// A verdict row: the library's verdict, "at the limit" just above lambda_min, with the reason
/// where the nominal loop is unstable (the IMC-PD's lambda below 2 theta0/pi, or the free
/// controller's gains).
fn verdict(ui: &mut egui::Ui, verdict: Verdict, at_the_limit: bool, imc_pd: bool) {
    let (text, color) = match verdict {
        Verdict::Robust if at_the_limit => {
            ("robust (at the limit)", Color32::from_rgb(0x2c, 0xa0, 0x2c))
        }
        Verdict::Robust => ("robust", Color32::from_rgb(0x2c, 0xa0, 0x2c)),
        Verdict::NotRobust => ("not robust", Color32::from_rgb(0xd6, 0x27, 0x28)),
        Verdict::NominalUnstable => ("nominal loop unstable", Color32::from_rgb(0xd6, 0x27, 0x28)),
    };
    let response = ui.label(RichText::new(text).color(color).strong());
    if at_the_limit && verdict == Verdict::Robust {
        response.on_hover_text(
            "lambda is just above this test's lambda_min: the peak reads 1.0000 to four \
             decimals, and the strict test (peak < 1) holds.",
        );
    } else if verdict == Verdict::NominalUnstable && imc_pd {
        response.on_hover_text(
            "lambda <= 2 theta0/pi: the nominal loop L0 = e^(-theta0 s)/(lambda s) is unstable, \
             and both robustness tests assume a stable nominal loop.",
        );
    } else if verdict == Verdict::NominalUnstable {
        response.on_hover_text(
            "Under these gains the nominal plant's closed loop has a pole on or right of the \
             imaginary axis, and both robustness tests assume a stable nominal loop.",
        );
    }
}

/// A key pressed on a focused slider: a step (up or down) or `Home`.
enum SliderKey {
    Step(bool),
    Home,
}

/// The keys that a focused slider takes over from egui's own stepping (one point of rail per
/// press, which lands on unround values): arrows step to round values, `Home` to the default.
fn focused_keys(ui: &egui::Ui, response: &egui::Response) -> Option<SliderKey> {
    if !response.has_focus() {
        return None;
    }
    ui.input(|i| {
        if i.key_pressed(egui::Key::Home) {
            Some(SliderKey::Home)
        } else if i.key_pressed(egui::Key::ArrowRight) || i.key_pressed(egui::Key::ArrowUp) {
            Some(SliderKey::Step(true))
        } else if i.key_pressed(egui::Key::ArrowLeft) || i.key_pressed(egui::Key::ArrowDown) {
            Some(SliderKey::Step(false))
        } else {
            None
        }
    })
}

/// A value field beside a slider ("lambda = [0.2650] s"): shows the current value, and gives
/// the typed value on Enter or when the field loses focus. Text that is not a number stays in
/// the field with a message beside it; a number out of range is refused by the edit (the
/// message line says why) and the value is kept.
fn value_field(
    ui: &mut egui::Ui,
    name: &str,
    note: &'static str,
    unit: &str,
    current: f64,
    decimals: usize,
) -> Option<f64> {
    let id = ui.scope_id().with(("value_field", name));
    let shown = format!("{current:.decimals$}");
    let mut typed = None;
    ui.horizontal(|ui| {
        let label = ui.label(RichText::new(format!("{name} =")).strong());
        let mut text = ui
            .data_mut(|d| d.get_temp::<String>(id))
            .unwrap_or_else(|| shown.clone());
        let response = ui
            .add(
                egui::TextEdit::singleline(&mut text)
                    .desired_width(80.0)
                    .font(egui::TextStyle::Monospace),
            )
            .labelled_by(label.id)
            .on_hover_text(format!("Type {name} and press Enter."));
        super::note_rect(note, &response);
        ui.label(unit);
        if response.lost_focus() {
            match text.trim().parse::<f64>() {
                Ok(v) => {
                    ui.data_mut(|d| {
                        d.remove::<String>(id);
                    });
                    // The shown text left as it was is no new value (it is rounded).
                    if text.trim() != shown {
                        typed = Some(v);
                    }
                }
                Err(_) => ui.data_mut(|d| {
                    d.insert_temp(id, text.clone());
                }),
            }
        } else if response.changed() {
            ui.data_mut(|d| d.insert_temp(id, text.clone()));
        }
        if !response.has_focus() && text.trim().parse::<f64>().is_err() {
            ui.colored_label(ui.visuals().error_fg_color, "not a number");
        }
    });
    typed
}

/// Ticks under the lambda slider's rail at lambda_min (disk) and lambda_min (CDT).
fn lambda_markers(
    ui: &mut egui::Ui,
    slider_rect: egui::Rect,
    session: &Session,
    derived: &Derived,
    lambda_range: (f64, f64),
) {
    let (strip, _) =
        ui.allocate_exact_size(egui::vec2(slider_rect.width(), 8.0), egui::Sense::hover());
    // The rail is the slider width, inset by the handle radius (egui: height / 2.5).
    let handle_radius = ui.spacing().interact_size.y / 2.5;
    let x0 = slider_rect.left() + handle_radius;
    let x1 = slider_rect.left() + ui.spacing().slider_width - handle_radius;
    let (lo, hi) = (lambda_range.0.ln(), lambda_range.1.ln());
    let painter = ui.painter();
    for (found, color, highlight) in [
        (
            derived.lambda_min_disk,
            palette::T0_L,
            Highlight::LambdaMinDisk,
        ),
        (
            derived.lambda_min_cdt,
            palette::K_N,
            Highlight::LambdaMinCdt,
        ),
    ] {
        let Some(lambda) = found.lambda_s().filter(|l| *l > 0.0) else {
            continue;
        };
        let f = ((lambda.ln() - lo) / (hi - lo)).clamp(0.0, 1.0) as f32;
        let x = x0 + f * (x1 - x0);
        let top = egui::pos2(x, strip.top());
        let bottom = egui::pos2(x, strip.bottom());
        if session.lesson.highlights(highlight) {
            painter.line_segment([top, bottom], egui::Stroke::new(8.0, palette::HIGHLIGHT));
        }
        painter.line_segment([top, bottom], egui::Stroke::new(2.0, color));
    }
}
