//! The lambda and w controls under a user's hands (egui_kittest pointer and key events): a drag
//! held past either end stays inside the range the slider shows, a click lands where the
//! pointer is whatever happened before, typed values, round key steps, `Home`, and the snaps to
//! lambda_min landing on the robust side.

use eframe::egui;
use eframe::egui::Key;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use robust_servo_app::RobustServoApp;
use robust_servo_app::panels::Edit;
use robust_servo_app::session::{PAPER_LAMBDA_S, Session, key_step};
use robust_servo_app::share::ShareState;
use robust_servo_core::analysis::Verdict;
use robust_servo_core::analysis::design::RobustnessTest;

use crate::harness::app as harness;

fn slider_rect(h: &Harness<'static, RobustServoApp>, label: &str) -> egui::Rect {
    h.get_by_role_and_label(egui::accesskit::Role::Slider, label)
        .rect()
}

/// Presses at `from`, moves to `to` in steps, holds there for `hold_frames` frames (the
/// pointer still pressed), releases. Returns lambda after each held frame.
fn drag_and_hold(
    h: &mut Harness<'static, RobustServoApp>,
    from: egui::Pos2,
    to: egui::Pos2,
    hold_frames: usize,
) -> Vec<f64> {
    h.drag_at(from);
    h.step();
    for i in 1..=10 {
        h.hover_at(from + (to - from) * (i as f32 / 10.0));
        h.step();
    }
    let mut seen = Vec::with_capacity(hold_frames);
    for _ in 0..hold_frames {
        // A held pointer sends no events; egui still runs frames (animation, repaint).
        h.hover_at(to);
        h.step();
        seen.push(h.state().session().lambda_s);
    }
    h.drop_at(to);
    h.run();
    seen
}

#[test]
fn lambda_held_past_either_end_stays_at_that_end() {
    let mut h = harness(Session::default());
    let range = h.state().derived().lambda_slider_range_s();
    assert!(
        (range.0 - 0.05).abs() < 1e-12 && (range.1 - 2.0).abs() < 1e-12,
        "the paper's family shows 0.05 .. 2 s, got {range:?}"
    );
    let rect = slider_rect(&h, "lambda");
    let y = rect.center().y;
    let start = egui::pos2(rect.left() + 0.5 * rect.width(), y);

    // Past the right end by half a slider, held for 120 frames (two seconds at 60 Hz).
    let right = egui::pos2(rect.right() + 0.5 * rect.width(), y);
    let held = drag_and_hold(&mut h, start, right, 120);
    assert!(
        held.iter().all(|&l| l == range.1),
        "held past the right end, lambda must stay at {} s: {:?}",
        range.1,
        &held[..5]
    );
    assert_eq!(h.state().derived().lambda_slider_range_s(), range);

    // Past the left end, from the right end.
    let start = egui::pos2(rect.right() - 2.0, y);
    let left = egui::pos2(rect.left() - 0.5 * rect.width(), y);
    let held = drag_and_hold(&mut h, start, left, 120);
    assert!(
        held.iter().all(|&l| l == range.0),
        "held past the left end, lambda must stay at {} s: {:?}",
        range.0,
        &held[..5]
    );
    assert_eq!(h.state().derived().lambda_slider_range_s(), range);
    // The step plot's scale follows a lambda inside the range (no 1e21 labels).
    assert!(h.state().error.is_none(), "{:?}", h.state().error);
}

#[test]
fn two_clicks_at_one_spot_give_one_value() {
    let mut h = harness(Session::default());
    let rect = slider_rect(&h, "lambda");
    let spot = egui::pos2(rect.left() + 0.3 * rect.width(), rect.center().y);
    let click = |h: &mut Harness<'static, RobustServoApp>, at: egui::Pos2| {
        h.drag_at(at);
        h.step();
        h.drop_at(at);
        h.run();
        h.state().session().lambda_s
    };
    let first = click(&mut h, spot);
    // Elsewhere, including a drag run past the right end in between.
    let _ = drag_and_hold(
        &mut h,
        egui::pos2(rect.left() + 0.6 * rect.width(), rect.center().y),
        egui::pos2(rect.right() + 100.0, rect.center().y),
        30,
    );
    let _ = click(
        &mut h,
        egui::pos2(rect.left() + 0.9 * rect.width(), rect.center().y),
    );
    let second = click(&mut h, spot);
    assert_eq!(first, second, "the same spot, the same lambda");
    // And the spot means the same place on the displayed log scale.
    let (lo, hi) = h.state().derived().lambda_slider_range_s();
    assert!(
        first > lo && first < (lo * hi).sqrt(),
        "30 % along: {first}"
    );
}

#[test]
fn a_link_outside_the_range_widens_it_once_and_never_during_a_drag() {
    let mut h = harness(Session::default());
    let base = h.state().derived().lambda_slider_range_s();
    let state = ShareState {
        lambda_s: 5.0,
        ..ShareState::default()
    };
    h.state_mut().apply(Edit::ApplyLink(state));
    h.run();
    assert_eq!(h.state().session().lambda_s, 5.0, "the link's lambda");
    let widened = h.state().derived().lambda_slider_range_s();
    assert!(widened.1 >= 5.0 && widened.0 == base.0, "{widened:?}");

    // A drag past the right end stays at the widened end, which does not move.
    let rect = slider_rect(&h, "lambda");
    let held = drag_and_hold(
        &mut h,
        egui::pos2(rect.left() + 0.5 * rect.width(), rect.center().y),
        egui::pos2(rect.right() + 200.0, rect.center().y),
        60,
    );
    assert!(held.iter().all(|&l| l == widened.1), "{:?}", &held[..3]);
    assert_eq!(h.state().derived().lambda_slider_range_s(), widened);

    // The next placement inside the family's range gives the family's range back.
    h.state_mut().apply(Edit::ResetSession);
    h.run();
    assert_eq!(h.state().derived().lambda_slider_range_s(), base);
}

/// Clicks into a value field, selects its text, types `text` and presses Enter.
fn type_into(h: &mut Harness<'static, RobustServoApp>, field: &str, text: &str) {
    let node = h.get_by_label(field);
    node.click();
    h.run();
    h.key_press_modifiers(egui::Modifiers::COMMAND, Key::A);
    h.run();
    h.get_by_label(field).type_text(text);
    h.run();
    h.key_press(Key::Enter);
    h.run();
}

#[test]
fn lambda_and_w_can_be_typed() {
    let mut h = harness(Session::default());
    type_into(&mut h, "lambda =", "0.3");
    assert_eq!(h.state().session().lambda_s, 0.3);
    assert!(h.state().error.is_none(), "{:?}", h.state().error);
    type_into(&mut h, "w =", "12.5");
    assert_eq!(h.state().session().omega_rad_s, 12.5);

    // Beyond the slider's range but within the family's: accepted, the slider widens.
    type_into(&mut h, "lambda =", "7");
    assert_eq!(h.state().session().lambda_s, 7.0);
    assert!(h.state().derived().lambda_slider_range_s().1 >= 7.0);

    // Beyond the family's range: refused with the range, the value kept.
    type_into(&mut h, "lambda =", "1e9");
    assert_eq!(h.state().session().lambda_s, 7.0);
    let error = h.state().error.as_ref().map(|e| e.to_string());
    assert!(
        error
            .as_deref()
            .is_some_and(|e| e.contains("lambda = 1000000000 s is outside")),
        "{error:?}"
    );
    type_into(&mut h, "w =", "-3");
    assert_eq!(h.state().session().omega_rad_s, 12.5);
    assert!(
        h.state()
            .error
            .as_ref()
            .is_some_and(|e| e.to_string().contains("w = -3 rad/s is outside")),
    );

    // Not a number: the field says so, nothing changes.
    type_into(&mut h, "lambda =", "fast");
    assert_eq!(h.state().session().lambda_s, 7.0);
    assert!(h.query_by_label("not a number").is_some());
}

/// Whether `x` reads as a round decimal: at most three significant digits, or four whose last
/// is a 5 (checked through its shortest decimal representation, so 0.27000000000000002 is not).
fn is_round(x: f64) -> bool {
    let digits: String = format!("{x:e}")
        .split('e')
        .next()
        .unwrap()
        .chars()
        .filter(|c| c.is_ascii_digit())
        .collect();
    let digits = digits.trim_end_matches('0');
    digits.len() <= 3 || (digits.len() == 4 && digits.ends_with('5'))
}

#[test]
fn key_steps_land_on_round_values_and_home_returns_to_the_default() {
    let mut h = harness(Session::default());
    // No widget focused: the app's keys.
    h.key_press(Key::ArrowRight);
    h.run();
    let after_right = h.state().session().lambda_s;
    assert!(
        is_round(after_right) && after_right > PAPER_LAMBDA_S,
        "{after_right}"
    );
    assert!(
        after_right / PAPER_LAMBDA_S < 1.02,
        "about a 1.5 % step: {after_right}"
    );
    for _ in 0..5 {
        h.key_press(Key::ArrowLeft);
        h.run();
    }
    let l = h.state().session().lambda_s;
    assert!(is_round(l) && l < PAPER_LAMBDA_S, "{l}");
    h.key_press(Key::ArrowUp);
    h.run();
    let w = h.state().session().omega_rad_s;
    assert!(is_round(w) && w > 5.0, "{w}");
    h.key_press(Key::Home);
    h.run();
    assert_eq!(h.state().session().lambda_s, PAPER_LAMBDA_S);
    assert_eq!(h.state().session().omega_rad_s, 5.0);

    // The focused slider: its arrows step to round values too, Home to the default.
    let rect = slider_rect(&h, "lambda");
    h.drag_at(rect.center());
    h.step();
    h.drop_at(rect.center());
    h.run();
    let clicked = h.state().session().lambda_s;
    h.key_press(Key::ArrowRight);
    h.run();
    let stepped = h.state().session().lambda_s;
    assert!(
        is_round(stepped) && stepped > clicked,
        "{clicked} -> {stepped}"
    );
    h.key_press(Key::Home);
    h.run();
    assert_eq!(h.state().session().lambda_s, PAPER_LAMBDA_S);
}

#[test]
fn key_step_is_monotone_round_and_about_its_ratio() {
    // Over nine decades and both directions, for the app's two ratios: within a quarter of a
    // per cent of the ratio (the quantum is at most 0.5 % of the value).
    for ratio in [
        robust_servo_app::LAMBDA_KEY_STEP,
        robust_servo_app::OMEGA_KEY_STEP,
    ] {
        let mut x = 1.234_567e-4;
        while x < 1e5 {
            for up in [true, false] {
                let y = key_step(x, up, ratio);
                assert!(is_round(y), "{x} -> {y}");
                let r = if up { y / x } else { x / y };
                assert!(
                    r > ratio / 1.0026 && r < ratio * 1.0026,
                    "{x} -> {y} (ratio {ratio})"
                );
            }
            x *= 1.37;
        }
    }
    // Worked by hand: 0.265 * 1.015 = 0.26898 -> 0.269; 0.1 * 1.015 -> 0.1015; 1 / 1.015 =
    // 0.98522 -> 0.986 (quantum 0.02 of the decade 0.1 .. 1); a step below the quantum still
    // moves one quantum.
    assert_eq!(key_step(0.265, true, 1.015), 0.269);
    assert_eq!(key_step(0.1, true, 1.015), 0.1015);
    assert_eq!(key_step(1.0, false, 1.015), 0.986);
    assert_eq!(key_step(0.269, true, 1.0001), 0.27);
    assert_eq!(key_step(0.269, false, 1.0001), 0.268);
}

#[test]
fn every_snap_lands_on_the_robust_side_at_the_limit() {
    let mut h = harness(Session::default());
    for (button, test, reference) in [
        ("CDT: ", RobustnessTest::Cdt, 0.19599),
        ("Disk: ", RobustnessTest::Disk, 0.2635),
    ] {
        h.get_by_label_contains(button).click();
        h.run();
        let app = h.state();
        let lambda_min = app.derived().lambda_min(test).lambda_s().unwrap();
        let lambda = app.session().lambda_s;
        assert!(
            lambda > lambda_min && lambda / lambda_min - 1.0 < 1e-5,
            "{lambda} just above {lambda_min}"
        );
        assert!(
            (lambda - reference).abs() < 2e-4,
            "{lambda} vs the paper's {reference}"
        );
        let verdicts = app.derived().verdicts();
        let verdict = match test {
            RobustnessTest::Disk => verdicts.disk,
            RobustnessTest::Cdt => verdicts.cdt,
        };
        assert_eq!(verdict, Verdict::Robust);
        // The peak this test bounds reads 1 to four decimals, and is below 1.
        let peak = match test {
            RobustnessTest::Disk => app.derived().analysis.peaks.disk.value,
            RobustnessTest::Cdt => app.derived().analysis.peaks.cdt.value,
        };
        assert!(peak < 1.0 && peak > 1.0 - 1e-4, "peak {peak}");
        assert!(
            h.query_by_label("robust (at the limit)").is_some(),
            "the readout says at the limit"
        );
        assert!(h.query_by_label("not robust").is_none() || test == RobustnessTest::Cdt);
    }
    // Moving off the limit by a key step: no longer "at the limit".
    h.key_press(Key::ArrowRight);
    h.run();
    assert!(h.query_by_label("robust (at the limit)").is_none());
}
