//! The servo's own lambda limit (`sim::limit`): checked against an oscillation criterion
//! written differently (zero crossings of the error with hysteresis, not the band of the
//! library), and against the physics that explains it (the small-signal loop's limit).

use robust_servo_core::model::{Family, ImcPd, MemberField, ModelError, PlantParams};
use robust_servo_core::sim::limit::{
    LambdaLimitOptions, ServoLambdaLimit, Settling, fig7_steps, linear_lambda_limit,
    servo_lambda_limit, servo_limit_table, step_settling,
};
use robust_servo_core::sim::{ServoParams, SimError, simulate_step_nonlinear};

/// The error r - y over the last `window_s` of a step of `duration_s`: its crossings of zero
/// with a hysteresis of `h` (a crossing counts when the error goes from below -h to above +h
/// or back), and its largest magnitude.
fn tail_oscillation(
    lambda_s: f64,
    amplitude_rev: f64,
    duration_s: f64,
    window_s: f64,
) -> (usize, f64) {
    let c = ImcPd::design(&Family::table2().nominal(), lambda_s).unwrap();
    let r = match simulate_step_nonlinear(&ServoParams::default(), &c, amplitude_rev, duration_s, 0)
    {
        Ok(r) => r,
        Err(_) => return (usize::MAX, f64::INFINITY),
    };
    let h = 0.01 * amplitude_rev.abs();
    let mut crossings = 0;
    let mut side = 0i8;
    let mut worst: f64 = 0.0;
    for (t, y) in r.signals.t_s.iter().zip(&r.signals.y_rev) {
        if *t < duration_s - window_s {
            continue;
        }
        let e = amplitude_rev - y;
        worst = worst.max(e.abs());
        let s = if e > h {
            1
        } else if e < -h {
            -1
        } else {
            0
        };
        if s != 0 {
            if side != 0 && s != side {
                crossings += 1;
            }
            side = s;
        }
    }
    (crossings, worst)
}

#[test]
fn at_the_limit_times_1_1_it_settles_at_0_9_it_oscillates() {
    let options = LambdaLimitOptions::default();
    let nominal = Family::table2().nominal();
    for amp in [0.25, 0.5] {
        let lim = servo_lambda_limit(&ServoParams::default(), &nominal, amp, &options).unwrap();
        let ServoLambdaLimit::Limit {
            lambda_s,
            fails_at_s,
            ..
        } = lim
        else {
            panic!("{amp} rev: no limit found: {lim:?}");
        };
        assert!(fails_at_s < lambda_s && lambda_s / fails_at_s < 1.0 + 2e-3);
        // Far below every lambda_min of the analysis: the servo's loop is not the box.
        assert!(lambda_s < 0.1, "{amp} rev: {lambda_s}");
        let (n_above, worst_above) = tail_oscillation(1.1 * lambda_s, amp, 8.0, 2.0);
        assert!(
            n_above == 0 && worst_above < 0.03 * amp,
            "{amp} rev at 1.1 x {lambda_s}: {n_above} crossings, |e| up to {worst_above}"
        );
        let (n_below, worst_below) = tail_oscillation(0.9 * lambda_s, amp, 8.0, 2.0);
        assert!(
            n_below >= 4 && worst_below > 0.02 * amp,
            "{amp} rev at 0.9 x {lambda_s}: {n_below} crossings, |e| up to {worst_below}"
        );
    }
}

/// The physics: the servo's limit is the limit of its small-signal loop (the delays of the
/// computation, the ZOH and the amplifier, the motor's own time constant), within 15 %; the
/// identified delays (breakaway, backlash, friction) do not act on a loop of high gain.
#[test]
fn the_servos_limit_is_its_small_signal_loops() {
    let servo = ServoParams::default();
    let nominal = Family::table2().nominal();
    let linear = linear_lambda_limit(&servo.small_signal_plant().unwrap(), &nominal).unwrap();
    let rows = servo_limit_table(
        &servo,
        &nominal,
        &[0.25, 0.5],
        &LambdaLimitOptions::default(),
    )
    .unwrap();
    for r in rows {
        let l = r.limit.lambda_s().expect("a limit");
        assert!(
            (l / linear - 1.0).abs() < 0.15,
            "{} rev: limit {l}, small-signal {linear}",
            r.amplitude_rev
        );
    }
}

/// The observation: from lambda = 0.265 down to 0.07 the 1/4 rev step hardly changes
/// (rise times within 0.15 s, overshoot at most 1 %), where the linear nominal loop reaches
/// 25 % overshoot.
#[test]
fn the_quarter_rev_step_hardly_answers_lambda_above_0_07() {
    let nominal = Family::table2().nominal();
    let servo = ServoParams::default();
    let mut rises = Vec::new();
    for lambda in [0.265, 0.196, 0.135, 0.1, 0.07] {
        let c = ImcPd::design(&nominal, lambda).unwrap();
        let r = simulate_step_nonlinear(&servo, &c, 0.25, 4.0, 0).unwrap();
        assert!(r.metrics.overshoot_pct <= 1.0, "{lambda}: {:?}", r.metrics);
        assert!(
            step_settling(
                &servo,
                &nominal,
                lambda,
                0.25,
                &LambdaLimitOptions::default()
            )
            .unwrap()
            .settles()
        );
        rises.push(r.metrics.rise_time_s.unwrap());
    }
    let spread = rises.iter().copied().fold(f64::NEG_INFINITY, f64::max)
        - rises.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(spread < 0.15, "rise times {rises:?}");
}

#[test]
fn bad_options_are_errors() {
    let nominal = Family::table2().nominal();
    let servo = ServoParams::default();
    for o in [
        LambdaLimitOptions {
            lambda_lo_s: 0.3,
            ..Default::default()
        },
        LambdaLimitOptions {
            window_s: 9.0,
            ..Default::default()
        },
        LambdaLimitOptions {
            grid_points: 1,
            ..Default::default()
        },
        LambdaLimitOptions {
            band_fraction: f64::NAN,
            ..Default::default()
        },
    ] {
        assert!(
            servo_lambda_limit(&servo, &nominal, 0.25, &o).is_err(),
            "{o:?}"
        );
    }
    assert!(servo_lambda_limit(&servo, &nominal, 2.0, &LambdaLimitOptions::default()).is_err());
    // Settling of a clearly stable step.
    let s = step_settling(&servo, &nominal, 0.265, 0.5, &LambdaLimitOptions::default()).unwrap();
    assert!(matches!(s, Settling::Settles { .. }), "{s:?}");
}

/// A plant outside the family's domain is no plant: the model's constructor refuses it, with
/// the parameter's name, so the simulator never receives one; an IMC-PD that cannot be designed
/// is the simulator's typed controller error.
#[test]
fn refused_plants_say_why() {
    let nominal = Family::table2().nominal();
    let e = PlantParams::new(-1.0, nominal.tau(), nominal.theta()).unwrap_err();
    assert!(
        matches!(
            e,
            ModelError::BadParameter {
                field: MemberField::K,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(e.to_string().starts_with("parameter `K` = -1"), "{e}");
    let e = PlantParams::new(nominal.k(), 0.0, nominal.theta()).unwrap_err();
    assert!(
        e.to_string().contains("`tau` = 0 must be finite and > 0"),
        "{e}"
    );
    let servo = ServoParams::default();
    let e = fig7_steps(&servo, &nominal, -1.0, 1.0).unwrap_err();
    assert!(
        matches!(e, SimError::BadController(ModelError::BadLambda(l)) if l == -1.0),
        "{e:?}"
    );
    assert_eq!(
        e.to_string(),
        "controller: lambda = -1 must be finite and > 0"
    );
}
