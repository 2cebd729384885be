//! The step-response metrics against the set point: signals whose metrics are known in
//! closed form, and the servo's own steps at a slow design (lambda = 2 s) and a very slow one
//! (lambda = 20 s), checked against the samples themselves.

use robust_servo_core::model::{Family, ImcPd};
use robust_servo_core::sim::{ServoParams, StepMetrics, simulate_step_nonlinear, step_metrics};

/// The step view's window and noise seed (the app's `derived::STEP_DURATION_S`, `STEP_SEED`).
const STEP_DURATION_S: f64 = 2.5;
const STEP_SEED: u64 = 1;

/// t = 0, dt, ..., t_end.
fn grid(dt: f64, t_end: f64) -> Vec<f64> {
    let n = (t_end / dt).round() as usize;
    (0..=n).map(|i| i as f64 * dt).collect()
}

/// y = gain a (1 - e^{-t/T}).
fn first_order(t: &[f64], a: f64, gain: f64, time_constant_s: f64) -> Vec<f64> {
    t.iter()
        .map(|t| gain * a * (1.0 - (-t / time_constant_s).exp()))
        .collect()
}

#[test]
fn a_first_order_response_settles_at_t_ln_50() {
    // |y - a| = a e^{-t/T} = 0.02 a at t = T ln 50; 10 % and 90 % of a at T ln(10/9), T ln 10.
    let time_constant_s = 0.4;
    let t = grid(1e-3, 4.0);
    for a in [0.25, -0.5, 1.0] {
        let m = step_metrics(&t, &first_order(&t, a, 1.0, time_constant_s), a);
        let settling = m.settling_time_s.expect("settles");
        assert!(m.settled);
        assert!(
            (settling - time_constant_s * 50f64.ln()).abs() < 1e-5,
            "{a}: {settling}"
        );
        let rise = m.rise_time_s.expect("rises");
        assert!(
            (rise - time_constant_s * 9f64.ln()).abs() < 1e-5,
            "{a}: {rise}"
        );
        assert!(m.overshoot_pct == 0.0);
        assert!((m.final_fraction - 1.0).abs() < 1e-4, "{m:?}");
    }
}

#[test]
fn a_response_that_ends_short_of_the_set_point_is_not_settled() {
    // Flat at 93.5 % of the step for most of the window: settled on its own end value, but
    // 6.5 % short of the set point, outside the 2 % band.
    let t = grid(1e-3, 2.5);
    let a = 0.25;
    let y = first_order(&t, a, 0.935, 0.05);
    let m = step_metrics(&t, &y, a);
    assert_eq!(m.settling_time_s, None);
    assert!(!m.settled);
    assert_eq!(m.settling_text(), "not settled in the window");
    assert!((m.final_fraction - 0.935).abs() < 1e-9, "{m:?}");
    assert!((m.final_value_rev - 0.935 * a).abs() < 1e-9);
    assert!((m.steady_state_error_rev - 0.065 * a).abs() < 1e-9);
    // 90 % of the step is reached: y = 0.9 a at T ln(0.935 / 0.035).
    let t90 = 0.05 * (0.935f64 / 0.035).ln();
    let t10 = 0.05 * (0.935f64 / 0.835).ln();
    assert!((m.rise_time_s.unwrap() - (t90 - t10)).abs() < 1e-5);
    // 1.5 % short: inside the band, settled where |y - a| = 0.02 a.
    let y = first_order(&t, a, 0.985, 0.05);
    let m = step_metrics(&t, &y, a);
    let expected = 0.05 * (0.985f64 / 0.005).ln();
    assert!(
        m.settled && (m.settling_time_s.unwrap() - expected).abs() < 1e-5,
        "{m:?}"
    );
}

#[test]
fn a_window_that_ends_before_the_band_is_reached_is_not_settled() {
    // The first-order response of T = 0.4 s needs T ln 50 = 1.565 s: a 1.5 s window ends
    // outside the band.
    let t = grid(1e-3, 1.5);
    let m = step_metrics(&t, &first_order(&t, 0.5, 1.0, 0.4), 0.5);
    assert!(!m.settled && m.settling_time_s.is_none(), "{m:?}");
    let t = grid(1e-3, 1.6);
    let m = step_metrics(&t, &first_order(&t, 0.5, 1.0, 0.4), 0.5);
    assert!(m.settled, "{m:?}");
}

#[test]
fn overshoot_is_over_the_set_point() {
    // y = g a (1 - e^{-z w t} (cos(wd t) + z / sqrt(1 - z^2) sin(wd t))): its peak is
    // g a (1 + Mp), Mp = exp(-pi z / sqrt(1 - z^2)), so the overshoot over the set point is
    // 100 (g (1 + Mp) - 1) %.
    let (z, w) = (0.3f64, 8.0f64);
    let wd = w * (1.0 - z * z).sqrt();
    let mp = (-std::f64::consts::PI * z / (1.0 - z * z).sqrt()).exp();
    let t = grid(1e-4, 3.0);
    for (a, g) in [(0.5, 1.0), (-0.25, 1.0), (0.5, 0.9)] {
        let y: Vec<f64> = t
            .iter()
            .map(|t| {
                let e = (-z * w * t).exp();
                g * a * (1.0 - e * ((wd * t).cos() + z / (1.0 - z * z).sqrt() * (wd * t).sin()))
            })
            .collect();
        let m = step_metrics(&t, &y, a);
        let expected = 100.0 * (g * (1.0 + mp) - 1.0);
        assert!(
            (m.overshoot_pct - expected).abs() < 1e-3,
            "{a} x {g}: {} % against {expected} %",
            m.overshoot_pct
        );
        assert_eq!(m.settled, g == 1.0, "{a} x {g}: {m:?}");
    }
}

/// The servo's step at lambda (the app's window and seed).
fn servo_step(
    lambda_s: f64,
    amplitude_rev: f64,
    duration_s: f64,
) -> (Vec<f64>, Vec<f64>, StepMetrics) {
    let c = ImcPd::design(&Family::table2().nominal(), lambda_s).unwrap();
    let r = simulate_step_nonlinear(
        &ServoParams::default(),
        &c,
        amplitude_rev,
        duration_s,
        STEP_SEED,
    )
    .unwrap();
    (r.signals.t_s, r.signals.y_rev, r.metrics)
}

/// What the samples say independently: the last time |y - r| > 2 % r, whether the last
/// sample is inside the band, and the mean of the last 5 %.
fn from_samples(y: &[f64], a: f64) -> (Option<usize>, bool, f64) {
    let last_out = y.iter().rposition(|v| (v - a).abs() > 0.02 * a.abs());
    let last_inside = (y[y.len() - 1] - a).abs() <= 0.02 * a.abs();
    let tail = &y[y.len() - y.len() / 20..];
    (
        last_out,
        last_inside,
        tail.iter().sum::<f64>() / tail.len() as f64,
    )
}

#[test]
fn at_lambda_2_s_the_quarter_rev_step_is_short_and_not_settled() {
    for duration_s in [STEP_DURATION_S, 3.0] {
        let (_, y, m) = servo_step(2.0, 0.25, duration_s);
        let (_, last_inside, mean) = from_samples(&y, 0.25);
        eprintln!("lambda 2 s, {duration_s} s: {m:?}");
        assert!(!last_inside, "the window ends inside the band: {m:?}");
        assert!(!m.settled && m.settling_time_s.is_none(), "{m:?}");
        assert!((m.final_value_rev - mean).abs() < 1e-12);
        assert!((m.final_fraction - mean / 0.25).abs() < 1e-12);
        assert!(m.final_fraction < 0.98, "{m:?}");
        // Slow and without overshoot.
        assert_eq!(m.overshoot_pct, 0.0);
    }
}

#[test]
fn at_lambda_20_s_the_step_has_hardly_started() {
    let (_, y, m) = servo_step(20.0, 0.25, STEP_DURATION_S);
    let (_, _, mean) = from_samples(&y, 0.25);
    eprintln!("lambda 20 s: {m:?}");
    assert!(!m.settled && m.settling_time_s.is_none(), "{m:?}");
    assert!((m.final_fraction - mean / 0.25).abs() < 1e-12);
    assert!(m.final_fraction < 0.5, "{m:?}");
    // It never reaches 90 % of the step: no rise time.
    assert!(y.iter().all(|v| *v < 0.9 * 0.25) && m.rise_time_s.is_none());
}

#[test]
fn at_the_papers_design_the_steps_settle_at_the_set_point() {
    // lambda = 0.265 (Fig. 7): each amplitude settles within the window, where the samples
    // say it enters the band for the last time.
    for a in [0.25, 0.5, 1.0] {
        let (t, y, m) = servo_step(0.265, a, STEP_DURATION_S);
        let (last_out, last_inside, _) = from_samples(&y, a);
        assert!(last_inside, "{a}: {m:?}");
        let i = last_out.expect("starts outside the band");
        let settling = m.settling_time_s.expect("settles");
        assert!(m.settled);
        assert!(
            settling > t[i] && settling <= t[i + 1],
            "{a}: {settling} outside ({}, {}]",
            t[i],
            t[i + 1]
        );
        assert!((m.final_fraction - 1.0).abs() < 0.02, "{a}: {m:?}");
    }
}
