//! The linear references against independent solutions of their delay equations, and the
//! step-response metrics on signals with known metrics.

use robust_servo::model::{Family, ImcPd, PlantParams};
use robust_servo::sim::{simulate_step_linear, simulate_step_linear_plant, step_metrics};

/// lambda y'(t) = A - y(t - theta) for t > theta, y = 0 before: Heun with a delay buffer on a
/// grid of theta / m (delayed values on grid points).
fn delay_ode_reference(lambda: f64, theta: f64, a: f64, t_end: f64, m: usize) -> (f64, Vec<f64>) {
    let h = theta / m as f64;
    let n = (t_end / h).ceil() as usize + 2;
    let mut y = vec![0.0; n + 1];
    let past = |y: &Vec<f64>, i: isize| if i < 0 { 0.0 } else { y[i as usize] };
    for i in 0..n {
        let t = i as f64 * h;
        // r(t - theta) is A once t > theta.
        let r0 = if t >= theta { a } else { 0.0 };
        let r1 = if t + h >= theta { a } else { 0.0 };
        let f0 = (r0 - past(&y, i as isize - m as isize)) / lambda;
        let f1 = (r1 - past(&y, i as isize + 1 - m as isize)) / lambda;
        y[i + 1] = y[i] + 0.5 * h * (f0 + f1);
    }
    (h, y)
}

fn interp(h: f64, y: &[f64], t: f64) -> f64 {
    let p = t / h;
    let i = p.floor() as usize;
    let s = p - i as f64;
    y[i] * (1.0 - s) + y[i + 1] * s
}

#[test]
fn nominal_loop_matches_independent_delay_ode_solution() {
    let nominal = Family::table2().nominal();
    for &(lambda, amp) in &[(0.265, 0.25), (0.196, 1.0), (0.5, -0.5), (0.1, 0.125)] {
        let c = ImcPd::design(&nominal, lambda).unwrap();
        let resp = simulate_step_linear(&nominal, &c, amp, 5.0).unwrap();
        let (h, yref) = delay_ode_reference(lambda, nominal.theta, amp, 5.0, 4000);
        let mut worst: f64 = 0.0;
        for (t, y) in resp.t_s.iter().zip(&resp.y_rev) {
            worst = worst.max((y - interp(h, &yref, *t)).abs());
        }
        assert!(
            worst < 1e-3 * amp.abs(),
            "lambda {lambda}: max error {worst}"
        );
    }
}

#[test]
fn nominal_loop_first_pieces_are_exact() {
    // y = 0 up to theta, then A (t - theta)/lambda up to 2 theta, then
    // A [(t - theta)/lambda - (t - 2 theta)^2 / (2 lambda^2)] up to 3 theta.
    let nominal = PlantParams::new(2.6, 0.25, 0.1);
    let lambda = 0.3;
    let c = ImcPd::design(&nominal, lambda).unwrap();
    let resp = simulate_step_linear(&nominal, &c, 0.5, 1.0).unwrap();
    for (t, y) in resp.t_s.iter().zip(&resp.y_rev) {
        let t = *t;
        let exact = if t <= 0.1 {
            0.0
        } else if t <= 0.2 {
            0.5 * (t - 0.1) / lambda
        } else if t <= 0.3 {
            0.5 * ((t - 0.1) / lambda - (t - 0.2).powi(2) / (2.0 * lambda * lambda))
        } else {
            continue;
        };
        assert!((y - exact).abs() < 1e-12, "t = {t}: {y} vs {exact}");
    }
    assert_eq!(resp.t_s.len(), (1.0_f64 / 0.0084).floor() as usize + 1);
}

/// tau v' + v = K Kc [(r - y) + Td (r' - v)](t - theta) by Euler with a delay buffer; the
/// Dirac impulse of r' at t = theta as a velocity jump.
fn plant_loop_reference(
    q: &PlantParams,
    c: &ImcPd,
    a: f64,
    t_end: f64,
    m: usize,
) -> (f64, Vec<f64>) {
    let h = q.theta / m as f64;
    let n = (t_end / h).ceil() as usize + 2;
    let g = q.k * c.kc;
    let (mut y, mut v) = (vec![0.0; n + 1], 0.0);
    let mut w = vec![0.0; n + 1];
    for i in 0..n {
        if i == m {
            v += g * c.td_s * a / q.tau;
        }
        w[i] = a - y[i] - c.td_s * v;
        let wd = if i >= m { w[i - m] } else { 0.0 };
        let dv = (g * wd - v) / q.tau;
        y[i + 1] = y[i] + h * v + 0.5 * h * h * dv;
        v += h * dv;
    }
    (h, y)
}

#[test]
fn family_member_loop_matches_independent_solution() {
    let fam = Family::table2();
    let nominal = fam.nominal();
    let c = ImcPd::design(&nominal, 0.265).unwrap();
    for m in [&fam.members[0], &fam.members[7], &fam.members[3]] {
        let resp = simulate_step_linear_plant(&m.params, &c, 0.25, 4.0).unwrap();
        let (h, yref) = plant_loop_reference(&m.params, &c, 0.25, 4.0, 20000);
        let worst = resp
            .t_s
            .iter()
            .zip(&resp.y_rev)
            .map(|(t, y)| (y - interp(h, &yref, *t)).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-3 * 0.25, "{}: max error {worst}", m.label);
    }
}

#[test]
fn member_loop_of_the_nominal_is_the_nominal_loop() {
    let nominal = Family::table2().nominal();
    let c = ImcPd::design(&nominal, 0.265).unwrap();
    let a = simulate_step_linear(&nominal, &c, 1.0, 3.0).unwrap();
    let b = simulate_step_linear_plant(&nominal, &c, 1.0, 3.0).unwrap();
    let worst = a
        .y_rev
        .iter()
        .zip(&b.y_rev)
        .map(|(p, q)| (p - q).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-3, "{worst}");
}

#[test]
fn metrics_of_a_first_order_response() {
    let t: Vec<f64> = (0..20001).map(|i| i as f64 * 1e-3).collect();
    let y: Vec<f64> = t.iter().map(|t| 2.0 * (1.0 - (-t).exp())).collect();
    let m = step_metrics(&t, &y, 2.0);
    assert!((m.rise_time_s.unwrap() - 9f64.ln()).abs() < 2e-3);
    assert!((m.settling_time_s.unwrap() - 50f64.ln()).abs() < 2e-3);
    assert!(m.overshoot_pct < 1e-6);
    assert!(m.steady_state_error_rev.abs() < 1e-6);
}

#[test]
fn metrics_of_an_overshooting_response() {
    // y = 1 - e^{-t} cos(3 t) (zeta small): peak value from the samples.
    let t: Vec<f64> = (0..30001).map(|i| i as f64 * 1e-3).collect();
    let y: Vec<f64> = t
        .iter()
        .map(|t| -0.5 * (1.0 - (-t).exp() * (3.0 * t).cos()))
        .collect();
    let m = step_metrics(&t, &y, -0.5);
    let peak = y.iter().cloned().fold(f64::INFINITY, f64::min);
    let expected = 100.0 * (peak / m.final_value_rev - 1.0);
    assert!((m.overshoot_pct - expected).abs() < 1e-9 && m.overshoot_pct > 10.0);
    let r = simulate_step_linear(
        &PlantParams::new(2.6, 0.25, 0.1),
        &ImcPd::design(&PlantParams::new(2.6, 0.25, 0.1), 0.265).unwrap(),
        0.5,
        6.0,
    )
    .unwrap();
    let norm = r.normalised();
    assert!((norm.last().unwrap() - 1.0).abs() < 1e-6);
}
