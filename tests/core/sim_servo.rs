//! Physical checks of the nonlinear servo model.

use robust_servo_core::model::{Family, ImcPd};
use robust_servo_core::sim::{
    Contact, SampledController, ServoModel, ServoParams, ServoState, run_sampled_loop,
    simulate_step_nonlinear,
};

/// Independent exact simulation of K/(s (tau s + 1)) under unity P with a ZOH and a delay of
/// `delay` whole samples, closed form per sample.
fn linear_p_loop(k: f64, tau: f64, delay: usize, t: f64, setpoints: &[f64]) -> Vec<f64> {
    let a = (-t / tau).exp();
    let (mut y, mut v) = (0.0, 0.0);
    let mut us = Vec::new();
    let mut ys = Vec::new();
    for &r in setpoints {
        ys.push(y);
        us.push(r - y);
        let i = us.len() - 1;
        let w = if i >= delay { us[i - delay] } else { 0.0 };
        y += tau * (1.0 - a) * v + k * w * (t - tau * (1.0 - a));
        v = a * v + (1.0 - a) * k * w;
    }
    ys
}

#[test]
fn without_friction_backlash_and_dead_zone_it_is_the_linear_plant() {
    let servo = ServoParams {
        drive_lag_s: 0.0,
        sensor_resolution_rev: 0.0,
        substeps_per_sample: 64,
        ..ServoParams::default()
    }
    .linearised();
    let q = servo.small_signal_plant().unwrap();
    let r = vec![0.25; 400];
    let tr = run_sampled_loop(&servo, SampledController::unity_proportional(), &r, 0.0, 0).unwrap();
    let yref = linear_p_loop(
        q.k(),
        q.tau(),
        servo.computation_delay_samples as usize,
        servo.sample_period_s,
        &r,
    );
    let worst = tr
        .y_rev
        .iter()
        .zip(&yref)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-3 * 0.25 * 4.0, "max deviation {worst} rev");
    // And the response is a real step response, not a trivial agreement at zero.
    assert!(tr.y_rev.iter().cloned().fold(0.0, f64::max) > 0.2);
}

/// The mechanics alone: no dead zone, no compensation, uniform friction.
fn mech_servo() -> ServoParams {
    ServoParams {
        friction_variation_fraction: 0.0,
        dead_zone_v: 0.0,
        dead_zone_compensation_v: 0.0,
        ..ServoParams::default()
    }
}

fn constant_drive(
    servo: &ServoParams,
    u: f64,
    seconds: f64,
    state: &mut ServoState,
) -> Vec<ServoState> {
    let model = ServoModel::new(servo);
    let n = (seconds / servo.sample_period_s) as usize;
    let mut out = Vec::new();
    for _ in 0..n {
        model.period(state, u);
        out.push(*state);
    }
    out
}

/// The controller output that produces `torque` at stall through the compensated drive.
fn u_for_torque(servo: &ServoParams, torque: f64) -> f64 {
    let v = torque * servo.armature_resistance_ohm / servo.torque_constant_n_m_per_a;
    v / servo.drive_gain_v_per_unit
}

#[test]
fn stiction_holds_the_disk_below_breakaway() {
    let servo = mech_servo();
    let mut s = ServoState::at_rest(0.0);
    let u = u_for_torque(&servo, 0.8 * servo.static_friction_n_m);
    let states = constant_drive(&servo, u, 2.0, &mut s);
    let last = states.last().unwrap();
    assert_eq!(last.disk_speed_rad_s, 0.0, "stuck means exactly zero speed");
    assert!(
        last.disk_rev().abs() < 1e-4,
        "disk moved {} rev",
        last.disk_rev()
    );
    // The motor has closed the backlash and pushes on the disk.
    assert_eq!(last.contact, Contact::Positive);
    // Above breakaway it moves.
    let mut s = ServoState::at_rest(0.0);
    let u = u_for_torque(&servo, 1.3 * servo.static_friction_n_m);
    let states = constant_drive(&servo, u, 2.0, &mut s);
    assert!(states.last().unwrap().disk_rev() > 0.01);
}

#[test]
fn the_start_threshold_is_dead_zone_plus_breakaway() {
    // The default servo with its dead zone but without the compensation, at 0 rev (where the
    // friction's position factor is 1): a constant amplifier input 2 % below the threshold
    // leaves the disk at rest, 2 % above it starts the disk.
    let servo = ServoParams {
        dead_zone_compensation_v: 0.0,
        ..ServoParams::default()
    };
    let v = servo.start_threshold_v();
    let by_hand = servo.dead_zone_v
        + servo.static_friction_n_m * servo.armature_resistance_ohm
            / servo.torque_constant_n_m_per_a;
    assert!((v - by_hand).abs() < 1e-12);
    // Section 2.1.1: "a threshold of around 15 % of the nominal value (12 V)".
    assert!((v / 12.0 - 0.15).abs() < 0.02, "threshold {v} V");
    for (factor, moves) in [(0.98, false), (1.02, true)] {
        let mut s = ServoState::at_rest(0.0);
        let u = factor * v / servo.drive_gain_v_per_unit;
        let states = constant_drive(&servo, u, 3.0, &mut s);
        // Stuck means exactly zero speed (Karnopp); a disk that broke away keeps moving.
        let last = states.last().unwrap();
        assert_eq!(last.disk_speed_rad_s > 0.0, moves, "{factor} x threshold");
        if !moves {
            assert!(last.disk_rev().abs() < 1e-4, "{factor} x threshold");
        }
    }
}

#[test]
fn stick_slip_does_not_chatter() {
    // A stopped disk under a torque between Coulomb and breakaway levels stays stuck:
    // the speed is exactly zero in every period, no sign flipping.
    let servo = mech_servo();
    let mut s = ServoState::at_rest(0.0);
    let torque = 0.5 * (servo.static_friction_n_m + servo.coulomb_friction_n_m);
    let states = constant_drive(&servo, u_for_torque(&servo, torque), 1.0, &mut s);
    let flips = states
        .windows(2)
        .filter(|w| w[0].disk_speed_rad_s * w[1].disk_speed_rad_s < 0.0)
        .count();
    assert_eq!(flips, 0);
    assert!(
        states[states.len() / 2..]
            .iter()
            .all(|s| s.disk_speed_rad_s == 0.0)
    );
}

#[test]
fn backlash_gives_two_degrees_of_lost_motion_on_reversal() {
    let servo = mech_servo();
    let model = ServoModel::new(&servo);
    let mut s = ServoState::at_rest(0.0);
    // Slow forward motion, then a slow reversal.
    let u = u_for_torque(&servo, 1.2 * servo.static_friction_n_m);
    for _ in 0..200 {
        model.period(&mut s, u);
    }
    for _ in 0..100 {
        model.period(&mut s, 0.0);
    }
    let disk_at_reversal = s.disk_angle_rad;
    let motor_at_reversal = s.motor_angle_rad;
    let mut motor_when_disk_moves = None;
    for _ in 0..2000 {
        model.period(&mut s, -u);
        if s.disk_angle_rad < disk_at_reversal - 1e-9 {
            motor_when_disk_moves = Some(s.motor_angle_rad);
            break;
        }
    }
    let lost = motor_at_reversal - motor_when_disk_moves.expect("the disk reverses");
    let expected = servo.backlash_rad;
    // The motor travels the whole dead band (within one period of motion) first.
    assert!(
        (lost - expected).abs() < 0.15 * expected,
        "lost motion {} deg, expected {} deg",
        lost.to_degrees(),
        expected.to_degrees()
    );
    assert!((expected.to_degrees() - 2.0).abs() < 1e-9);
}

#[test]
fn deterministic_for_a_seed_and_noise_changes_with_it() {
    let servo = ServoParams {
        noise_std_rev: 1e-3,
        ..ServoParams::default()
    };
    let c = ImcPd::design(&Family::table2().nominal(), 0.265).unwrap();
    let a = simulate_step_nonlinear(&servo, &c, 0.5, 2.0, 11).unwrap();
    let b = simulate_step_nonlinear(&servo, &c, 0.5, 2.0, 11).unwrap();
    let d = simulate_step_nonlinear(&servo, &c, 0.5, 2.0, 12).unwrap();
    assert_eq!(a, b);
    assert_ne!(a.signals.y_rev, d.signals.y_rev);
}

#[test]
fn dead_zone_compensation_reduces_the_steady_state_error() {
    let c = ImcPd::design(&Family::table2().nominal(), 0.265).unwrap();
    let on = ServoParams::default();
    let off = ServoParams {
        dead_zone_compensation_v: 0.0,
        ..on
    };
    let e_on = simulate_step_nonlinear(&on, &c, 0.125, 6.0, 0)
        .unwrap()
        .metrics
        .steady_state_error_rev
        .abs();
    let e_off = simulate_step_nonlinear(&off, &c, 0.125, 6.0, 0)
        .unwrap()
        .metrics
        .steady_state_error_rev
        .abs();
    assert!(
        e_off > 2.0 * e_on,
        "error with compensation {e_on}, without {e_off}"
    );
}

#[test]
fn step_response_reaches_the_set_point_with_a_small_error() {
    let c = ImcPd::design(&Family::table2().nominal(), 0.265).unwrap();
    for amp in [0.25, 0.5, 1.0, -0.5] {
        let r = simulate_step_nonlinear(&ServoParams::default(), &c, amp, 4.0, 0).unwrap();
        assert!(
            r.metrics.steady_state_error_rev.abs() < 0.05 * amp.abs(),
            "{amp}: {:?}",
            r.metrics
        );
        assert!(r.signals.y_rev.iter().all(|y| y.abs() <= 1.0));
        let n = r.normalised();
        assert!((n.last().unwrap() - 1.0).abs() < 0.02);
        assert_eq!(r.signals.t_s.len(), r.signals.u.len());
    }
}

#[test]
fn bad_parameters_are_errors_not_panics() {
    let c = ImcPd::design(&Family::table2().nominal(), 0.265).unwrap();
    let bad = ServoParams {
        disk_inertia_kg_m2: -1.0,
        ..ServoParams::default()
    };
    assert!(simulate_step_nonlinear(&bad, &c, 0.5, 1.0, 0).is_err());
    assert!(simulate_step_nonlinear(&ServoParams::default(), &c, 2.0, 1.0, 0).is_err());
    assert!(simulate_step_nonlinear(&ServoParams::default(), &c, 0.5, f64::NAN, 0).is_err());
    let p: ServoParams = serde_json::from_str(r#"{"backlash_rad": 0.01}"#).unwrap();
    assert_eq!(p.backlash_rad, 0.01);
    assert_eq!(
        p.disk_inertia_kg_m2,
        ServoParams::default().disk_inertia_kg_m2
    );
}

/// Fig. 7: with lambda = 0.265 (the paper's design on Table 2's nominal) the servo's step
/// responses of 1/4, 1/2 and 1 rev show no overshoot: at most 0.5 % over the final value,
/// computed here from the samples (not from the library's metrics), and they settle; the
/// library's overshoot (over the set point) agrees with the samples.
#[test]
fn fig7_no_overshoot_at_lambda_0_265() {
    let c = ImcPd::design(&Family::table2().nominal(), 0.265).unwrap();
    for amp in [0.25, 0.5, 1.0] {
        let r = simulate_step_nonlinear(&ServoParams::default(), &c, amp, 4.0, 0).unwrap();
        let tail = &r.signals.y_rev[r.signals.y_rev.len() * 95 / 100..];
        let final_value = tail.iter().sum::<f64>() / tail.len() as f64;
        let peak = r
            .signals
            .y_rev
            .iter()
            .cloned()
            .fold(f64::NEG_INFINITY, f64::max);
        let overshoot_pct = 100.0 * (peak - final_value).max(0.0) / final_value;
        eprintln!("{amp} rev: overshoot {overshoot_pct:.3} %, final {final_value:.5}");
        assert!(
            overshoot_pct <= 0.5,
            "{amp} rev: overshoot {overshoot_pct} %"
        );
        assert!(
            (final_value - amp).abs() < 0.02 * amp,
            "{amp} rev: final {final_value}"
        );
        // Small steady-state errors (the friction holds the disk within 0.5 % of the set
        // point; the sensor's step is 0.0005 rev).
        assert!(
            (final_value - amp).abs() < 0.005 * amp,
            "{amp} rev: final {final_value}"
        );
        // The library measures overshoot over the set point: computed here from the peak, it
        // is no larger than the one over the (slightly short) final value.
        let over_set_point_pct = 100.0 * (peak - amp).max(0.0) / amp;
        assert!(
            (r.metrics.overshoot_pct - over_set_point_pct).abs() < 1e-9,
            "{amp} rev: the metric says {} %, the samples {over_set_point_pct} %",
            r.metrics.overshoot_pct
        );
        assert!(over_set_point_pct <= overshoot_pct + 1e-12);
    }
}
