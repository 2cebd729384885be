//! The simulator under any PD, PI or PID: the IMC-PD written as a PD runs as the IMC-PD on the
//! rig, the continuous reference against a sampled loop on an exact zero-order-hold plant
//! written here, integral action against the final-value theorem under a constant load, and
//! the anti-windup's clamping property under saturation.

use robust_servo_core::model::{Controller, Family, ImcPd, PlantParams};
use robust_servo_core::sim::{
    Integration, SampledController, ServoParams, run_sampled_loop, simulate_step_linear,
    simulate_step_linear_controller, simulate_step_nonlinear, simulate_step_nonlinear_controller,
};

/// The sampled loop of `controller` on the member K e^{-theta s}/(s (tau s + 1)) with the
/// input `u_k + load` held over [kT, (k+1)T) (exact ZOH discretisation of the lag and the
/// integrator), theta = n T applied as n samples of delay, and the input clipped to
/// +-`input_limit`. Returns y_k, u_k and the controller's integral after each sample.
fn zoh_loop(
    plant: &PlantParams,
    mut controller: SampledController,
    amplitude: f64,
    period_s: f64,
    samples: usize,
    load: f64,
    input_limit: f64,
) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let n_delay = (plant.theta() / period_s).round() as usize;
    assert!(
        (n_delay as f64 * period_s - plant.theta()).abs() < 1e-12,
        "theta must be a whole number of periods"
    );
    let decay = (-period_s / plant.tau()).exp();
    let (mut y, mut v) = (0.0_f64, 0.0_f64);
    let (mut ys, mut us, mut is) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..samples {
        let u = controller.update(amplitude, y, period_s);
        ys.push(y);
        us.push(u);
        is.push(controller.integral().unwrap_or(0.0));
        let applied = if k >= n_delay { us[k - n_delay] } else { 0.0 };
        let input = (applied.clamp(-input_limit, input_limit) + load) * plant.k();
        // v' = (input - v)/tau, y' = v, input constant over the period.
        let y1 = y + input * period_s + (v - input) * plant.tau() * (1.0 - decay);
        v = input + (v - input) * decay;
        y = y1;
    }
    (ys, us, is)
}

#[test]
fn the_imc_pd_written_as_a_pd_runs_as_the_imc_pd_on_the_rig() {
    // Kp = Kc, Kd = Kc Td, no Tf: the rig gives it its filter a |Kd/Kp| = a Td, the IMC-PD's.
    // The two forms Kc (e + D) and Kp e + D' differ by rounding only.
    let servo = ServoParams::default();
    let nominal = Family::table2().nominal();
    let mut worst: f64 = 0.0;
    for lambda in [0.12, 0.196, 0.265, 0.5, 1.3] {
        let imc = ImcPd::design(&nominal, lambda).unwrap();
        let pd = Controller::pd(imc.kc(), imc.kc() * imc.td_s(), 0.0).unwrap();
        for amplitude in [0.125, -0.5, 1.0] {
            let a = simulate_step_nonlinear(&servo, &imc, amplitude, 2.5, 3).unwrap();
            let b = simulate_step_nonlinear_controller(&servo, &pd, amplitude, 2.5, 3).unwrap();
            assert_eq!(a.signals.t_s, b.signals.t_s);
            for (x, y) in a
                .signals
                .y_rev
                .iter()
                .zip(&b.signals.y_rev)
                .chain(a.signals.u.iter().zip(&b.signals.u))
            {
                worst = worst.max((x - y).abs());
            }
            assert_eq!(a.metrics.settled, b.metrics.settled, "lambda {lambda}");
        }
    }
    assert!(worst <= 1e-9, "largest difference {worst:e}");
    // With noise, through the sampled loop itself.
    let noisy = ServoParams {
        noise_std_rev: 1e-3,
        ..servo
    };
    let imc = ImcPd::design(&nominal, 0.265).unwrap();
    let pd = Controller::pd(imc.kc(), imc.kc() * imc.td_s(), 0.0).unwrap();
    let r = vec![0.5; 300];
    let a = run_sampled_loop(
        &noisy,
        SampledController::imc_pd(&imc, noisy.derivative_filter_ratio),
        &r,
        0.0,
        9,
    )
    .unwrap();
    let b = run_sampled_loop(&noisy, SampledController::rig(&pd, &noisy), &r, 0.0, 9).unwrap();
    let d =
        a.u.iter()
            .zip(&b.u)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
    assert!(d <= 1e-9, "{d:e}");
}

#[test]
fn the_continuous_pd_on_the_nominal_is_the_exact_nominal_loop() {
    // Kp + Kd s with Kd/Kp = tau0 cancels the nominal's lag: the loop is e^{-theta0 s}/(lambda s),
    // solved exactly by the method of steps (simulate_step_linear); here by RK4 on the
    // plant's states.
    let nominal = Family::table2().nominal();
    for lambda in [0.196, 0.265, 0.6] {
        let imc = ImcPd::design(&nominal, lambda).unwrap();
        let pd = Controller::pd(imc.kc(), imc.kc() * imc.td_s(), 0.0).unwrap();
        let exact = simulate_step_linear(&nominal, &imc, 1.0, 3.0).unwrap();
        let rk4 = simulate_step_linear_controller(&nominal, &pd, 1.0, 3.0, Integration::Accurate)
            .unwrap();
        let d = exact
            .signals
            .y_rev
            .iter()
            .zip(&rk4.signals.y_rev)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(d < 1e-7, "lambda {lambda}: {d:e}");
    }
}

#[test]
fn the_continuous_reference_agrees_with_a_finely_sampled_loop() {
    // The continuous loop (RK4 on the plant's and the controller's states, exact delay) against
    // the rig's discretisation (backward Euler) on an exact ZOH plant at T = 1/4000 s: they
    // differ by O(T) (the hold's half-period lag, the backward differences).
    let period_s = 2.5e-4;
    let controllers = [
        Controller::pd(1.45, 0.53, 0.0).unwrap(),
        Controller::pd(1.2, 0.3, 0.03).unwrap(),
        Controller::pi(0.5, 0.2).unwrap(),
        Controller::pid(1.0, 0.3, 0.3, 0.02).unwrap(),
    ];
    let plants = [
        PlantParams::new(2.6, 0.37, 0.1).unwrap(),
        PlantParams::new(2.3, 0.2, 0.05).unwrap(),
        PlantParams::new(2.9, 0.6, 0.0).unwrap(),
    ];
    let mut largest: f64 = 0.0;
    for q in &plants {
        for c in &controllers {
            let duration = 4.0;
            let cont = simulate_step_linear_controller(q, c, 1.0, duration, Integration::Accurate)
                .unwrap();
            let samples = (duration / period_s).round() as usize + 2;
            let sampled = SampledController::pid(c, c.tf_s(), f64::INFINITY);
            let (ys, _, _) = zoh_loop(q, sampled, 1.0, period_s, samples, 0.0, f64::INFINITY);
            for (t, y) in cont.signals.t_s.iter().zip(&cont.signals.y_rev) {
                let p = t / period_s;
                let i = p.floor() as usize;
                let s = p - i as f64;
                let y_ref = ys[i] * (1.0 - s) + ys[i + 1] * s;
                let d = (y - y_ref).abs();
                largest = largest.max(d);
                assert!(d < 3e-3, "{q:?} {c:?} at t = {t}: {y} against {y_ref}");
            }
        }
    }
    eprintln!("continuous against sampled (T = {period_s} s): largest difference {largest:e}");
}

#[test]
fn a_pi_removes_a_constant_load_where_the_pd_keeps_its_offset() {
    // At rest under a constant load d at the plant's input: y' = 0 needs u = -d. The PD's
    // u = Kp e leaves e = -d/Kp; the PI's integral takes -d, and e -> 0.
    let q = PlantParams::new(2.6, 0.37, 0.1).unwrap();
    let (period_s, load, a) = (0.005, 0.2, 0.5);
    let samples = (60.0 / period_s) as usize;
    let kp = 0.5;
    let pd = Controller::pd(kp, kp * q.tau(), 0.0).unwrap();
    let (y_pd, _, _) = zoh_loop(
        &q,
        SampledController::pid(&pd, 0.0, f64::INFINITY),
        a,
        period_s,
        samples,
        load,
        f64::INFINITY,
    );
    let y_end = *y_pd.last().unwrap();
    assert!(
        (y_end - (a + load / kp)).abs() < 1e-6,
        "PD: {y_end} against {}",
        a + load / kp
    );
    let pi = Controller::pi(kp, 0.2).unwrap();
    let (y_pi, _, i_pi) = zoh_loop(
        &q,
        SampledController::pid(&pi, 0.0, f64::INFINITY),
        a,
        period_s,
        samples,
        load,
        f64::INFINITY,
    );
    let y_end = *y_pi.last().unwrap();
    assert!((y_end - a).abs() < 1e-6, "PI: {y_end} against {a}");
    assert!(
        (i_pi.last().unwrap() + load).abs() < 1e-6,
        "{:?}",
        i_pi.last()
    );
}

#[test]
fn the_anti_windup_holds_the_integral_while_saturated() {
    // Conditional integration: at a sample whose output is saturated the integral never moves
    // further in the output's direction. Without it the integral winds up and the overshoot
    // grows.
    let q = PlantParams::new(2.6, 0.37, 0.1).unwrap();
    let (period_s, a, limit) = (0.005, 1.0, 0.3);
    let samples = (40.0 / period_s) as usize;
    let pi = Controller::pi(0.6, 0.3).unwrap();
    let run = |output_limit: f64| {
        zoh_loop(
            &q,
            SampledController::pid(&pi, 0.0, output_limit),
            a,
            period_s,
            samples,
            0.0,
            limit,
        )
    };
    let winds_up = |u: &[f64], i: &[f64]| {
        (1..u.len()).any(|k| u[k].abs() > limit && (i[k] - i[k - 1]) * u[k] > 0.0)
    };
    let (y_aw, u_aw, i_aw) = run(limit);
    assert!(
        !winds_up(&u_aw, &i_aw),
        "the clamped integral moved outwards"
    );
    assert!(
        u_aw.iter().any(|u| u.abs() > limit),
        "the step never saturates: the test checks nothing"
    );
    let (y_free, u_free, i_free) = run(f64::INFINITY);
    assert!(winds_up(&u_free, &i_free));
    let peak = |y: &[f64]| y.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let (os_aw, os_free) = (peak(&y_aw) - a, peak(&y_free) - a);
    assert!(os_aw < os_free, "overshoot {os_aw} with, {os_free} without");
    // Both settle at the set point (integral action).
    assert!((y_aw.last().unwrap() - a).abs() < 1e-3);
    // On the rig the limit is the drive's saturation.
    let servo = ServoParams::default();
    let rig = SampledController::rig(&pi, &servo);
    let SampledController::Pid { output_limit, .. } = rig else {
        panic!("{rig:?}")
    };
    assert!((output_limit - (12.0 + 0.7256 - 2.375) / 9.895).abs() < 1e-12);
}
