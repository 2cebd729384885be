//! The linear references against independent solutions of their delay equations, and the
//! step-response metrics on signals with known metrics.

use robust_servo_core::model::{Family, ImcPd, PlantParams};
use robust_servo_core::sim::{simulate_step_linear, simulate_step_linear_plant, step_metrics};

/// lambda y'(t) = A - y(t - theta) for t > theta, y = 0 before: Heun with a delay buffer on a
/// grid of theta / m (delayed values on grid points).
fn delay_ode_reference(lambda: f64, theta: f64, a: f64, t_end: f64, m: usize) -> (f64, Vec<f64>) {
    let h = theta / m as f64;
    let n = (t_end / h).ceil() as usize + 2;
    let mut y = vec![0.0; n + 1];
    let past = |y: &Vec<f64>, i: isize| if i < 0 { 0.0 } else { y[i as usize] };
    for i in 0..n {
        // r(t - theta) is A on the whole step [t_i, t_i+1] once t_i >= theta = m h (by index:
        // the jump of y' falls on a grid point, not inside a trapezoid).
        let r0 = if i >= m { a } else { 0.0 };
        let r1 = r0;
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
        let (h, yref) = delay_ode_reference(lambda, nominal.theta(), amp, 5.0, 4000);
        let mut worst: f64 = 0.0;
        for (t, y) in resp.signals.t_s.iter().zip(&resp.signals.y_rev) {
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
    let nominal = PlantParams::new(2.6, 0.25, 0.1).unwrap();
    let lambda = 0.3;
    let c = ImcPd::design(&nominal, lambda).unwrap();
    let resp = simulate_step_linear(&nominal, &c, 0.5, 1.0).unwrap();
    for (t, y) in resp.signals.t_s.iter().zip(&resp.signals.y_rev) {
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
    assert_eq!(
        resp.signals.t_s.len(),
        (1.0_f64 / 0.0084).floor() as usize + 1
    );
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
    let h = q.theta() / m as f64;
    let n = (t_end / h).ceil() as usize + 2;
    let g = q.k() * c.kc();
    let (mut y, mut v) = (vec![0.0; n + 1], 0.0);
    let mut w = vec![0.0; n + 1];
    for i in 0..n {
        if i == m {
            v += g * c.td_s() * a / q.tau();
        }
        w[i] = a - y[i] - c.td_s() * v;
        let wd = if i >= m { w[i - m] } else { 0.0 };
        let dv = (g * wd - v) / q.tau();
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
    for m in [&fam.members()[0], &fam.members()[7], &fam.members()[3]] {
        let resp = simulate_step_linear_plant(&m.params, &c, 0.25, 4.0).unwrap();
        // Euler's error is first order with the jumps on grid points: Richardson's
        // extrapolation 2 y(h/2) - y(h) of two grids is second order.
        let (_, coarse) = plant_loop_reference(&m.params, &c, 0.25, 4.0, 10000);
        let (h, fine) = plant_loop_reference(&m.params, &c, 0.25, 4.0, 20000);
        let yref: Vec<f64> = (0..coarse.len().min(fine.len().div_ceil(2)))
            .map(|i| 2.0 * fine[2 * i] - coarse[i])
            .collect();
        let worst = worst_error(&resp.signals.t_s, &resp.signals.y_rev, 2.0 * h, &yref);
        eprintln!("{}: max error {worst:.2e}", m.label);
        assert!(worst < 1e-6 * 0.25, "{}: max error {worst}", m.label);
    }
}

#[test]
fn member_loop_of_the_nominal_is_the_nominal_loop() {
    let nominal = Family::table2().nominal();
    let c = ImcPd::design(&nominal, 0.265).unwrap();
    let a = simulate_step_linear(&nominal, &c, 1.0, 3.0).unwrap();
    let b = simulate_step_linear_plant(&nominal, &c, 1.0, 3.0).unwrap();
    let worst = max_abs_diff(&a.signals.y_rev, &b.signals.y_rev);
    eprintln!("the nominal as a member: max difference {worst:.2e}");
    assert!(worst < 1e-7, "{worst}");
}

/// The largest distance of a response from the delay-free closed form of its plant.
fn error_from_delay_free(
    resp: &robust_servo_core::sim::StepResponse,
    q: &PlantParams,
    c: &ImcPd,
    amplitude_rev: f64,
) -> f64 {
    let s = &resp.signals;
    s.t_s
        .iter()
        .zip(&s.y_rev)
        .map(|(t, y)| (y - delay_free_member(q, c, amplitude_rev, *t)).abs())
        .fold(0.0, f64::max)
}

/// The largest |a_i - b_i| over the common samples.
fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (p - q).abs())
        .fold(0.0, f64::max)
}

#[test]
fn metrics_of_a_first_order_response() {
    let t: Vec<f64> = (0..20001).map(|i| i as f64 * 1e-3).collect();
    let y: Vec<f64> = t.iter().map(|t| 2.0 * (1.0 - (-t).exp())).collect();
    let m = step_metrics(&t, &y, 2.0);
    assert!((m.rise_time_s.unwrap() - 9f64.ln()).abs() < 2e-3);
    assert!((m.settling_time_s.unwrap() - 50f64.ln()).abs() < 2e-3 && m.settled);
    assert!((m.final_fraction - 1.0).abs() < 1e-6);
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
    // Over the set point -0.5 (the most negative sample is the peak of a negative step).
    let peak = y.iter().cloned().fold(f64::INFINITY, f64::min);
    let expected = 100.0 * (peak / -0.5 - 1.0);
    assert!((m.overshoot_pct - expected).abs() < 1e-9 && m.overshoot_pct > 10.0);
    let r = simulate_step_linear(
        &PlantParams::new(2.6, 0.25, 0.1).unwrap(),
        &ImcPd::design(&PlantParams::new(2.6, 0.25, 0.1).unwrap(), 0.265).unwrap(),
        0.5,
        6.0,
    )
    .unwrap();
    let norm = r.normalised();
    assert!((norm.last().unwrap() - 1.0).abs() < 1e-6);
}

/// The IMC-PD of Eqs. 18-20 (a delay-free nominal included).
fn imc(nominal: &PlantParams, lambda: f64) -> ImcPd {
    let c = ImcPd::design(nominal, lambda).unwrap();
    assert_eq!(c.kc(), 1.0 / (lambda * nominal.k()));
    assert_eq!(c.td_s(), nominal.tau());
    c
}

/// y = A (1 - e^{-t/lambda}): the delay-free nominal loop lambda y' = A - y.
fn delay_free_nominal(lambda: f64, a: f64, t: f64) -> f64 {
    a * (1.0 - (-t / lambda).exp())
}

#[test]
fn nominal_loop_of_zero_and_tiny_delays_is_the_delay_free_exponential() {
    // theta = 0 exactly; 1e-300 and 1e-9 differ from it by O(theta/lambda) only.
    for (theta, tol) in [(0.0, 1e-13), (1e-300, 1e-13), (1e-9, 1e-7)] {
        let nominal = PlantParams::new(2.6, 0.25, theta).unwrap();
        for &(lambda, amp) in &[(0.265, 1.0), (0.05, -0.25)] {
            let resp = simulate_step_linear(&nominal, &imc(&nominal, lambda), amp, 3.0).unwrap();
            assert_eq!(
                resp.signals.t_s.len(),
                (3.0_f64 / 0.0084).floor() as usize + 1
            );
            for (t, y) in resp.signals.t_s.iter().zip(&resp.signals.y_rev) {
                let exact = delay_free_nominal(lambda, amp, *t);
                assert!(
                    (y - exact).abs() <= tol * amp.abs(),
                    "theta {theta}, lambda {lambda}, t {t}: {y} vs {exact}"
                );
            }
            // Settled, not a ramp, and monotone like the exponential.
            let last = *resp.signals.y_rev.last().unwrap();
            assert!(
                (last - amp).abs() < 1e-4 * amp.abs(),
                "theta {theta}: {last}"
            );
            assert!(
                resp.signals
                    .y_rev
                    .windows(2)
                    .all(|w| (w[1] - w[0]) * amp >= 0.0)
            );
        }
    }
}

#[test]
fn nominal_loop_past_the_piece_limit_matches_the_delay_ode() {
    use robust_servo_core::sim::loops::{MAX_STEP_PIECES, nominal_loop_pieces};
    // duration / theta above the piece limit: the dominant-mode expansion takes over at
    // 2000 theta. theta/lambda = 0.0038 (real root), 0.38 (just past 1/e, complex pair) and
    // 1.565 (near the stability limit pi/2: an oscillation still of 0.5 % at 2000 theta).
    for &(theta, lambda, t_end, m) in &[
        (1e-3, 0.265, 5.0, 20),
        (2e-3, 2e-3 / 0.38, 6.0, 40),
        (1e-2, 1e-2 / 1.565, 30.0, 100),
    ] {
        assert_eq!(nominal_loop_pieces(theta, t_end), MAX_STEP_PIECES);
        let nominal = PlantParams::new(2.6, 0.25, theta).unwrap();
        let resp = simulate_step_linear(&nominal, &imc(&nominal, lambda), 0.5, t_end).unwrap();
        // Heun at h and h/2, Richardson-extrapolated (its error is O(h^2)).
        let (h, coarse) = delay_ode_reference(lambda, theta, 0.5, t_end, m);
        let (h2, fine) = delay_ode_reference(lambda, theta, 0.5, t_end, 2 * m);
        let reference = |t: f64| (4.0 * interp(h2, &fine, t) - interp(h, &coarse, t)) / 3.0;
        let mut worst: f64 = 0.0;
        let mut worst_after: f64 = 0.0;
        let mut swing: f64 = 0.0;
        for (t, y) in resp.signals.t_s.iter().zip(&resp.signals.y_rev) {
            let e = (y - reference(*t)).abs();
            worst = worst.max(e);
            if *t > 2000.0 * theta + theta {
                worst_after = worst_after.max(e);
                swing = swing.max((y - 0.5).abs());
            }
        }
        eprintln!(
            "theta {theta}, lambda {lambda}: max error {worst:.2e}, past the pieces {worst_after:.2e} (|y - A| up to {swing:.2e})"
        );
        assert!(worst < 2e-5, "theta {theta}: max error {worst}");
    }
}

#[test]
fn nominal_loop_of_the_paper_over_a_long_run() {
    use robust_servo_core::sim::loops::{MAX_STEP_PIECES, nominal_loop_pieces};
    let nominal = Family::table2().nominal();
    let c = ImcPd::design(&nominal, 0.265).unwrap();
    assert_eq!(nominal_loop_pieces(nominal.theta(), 3.0), 32);
    assert_eq!(
        nominal_loop_pieces(nominal.theta(), 3600.0),
        MAX_STEP_PIECES
    );
    let long = simulate_step_linear(&nominal, &c, 1.0, 600.0).unwrap();
    let short = simulate_step_linear(&nominal, &c, 1.0, 5.0).unwrap();
    // The first 5 s are the same pieces; the end is settled at A.
    for (a, b) in long.signals.y_rev.iter().zip(&short.signals.y_rev) {
        assert!((a - b).abs() < 1e-15, "{a} vs {b}");
    }
    assert!((long.signals.y_rev.last().unwrap() - 1.0).abs() < 1e-12);
}

#[test]
fn pieces_and_steps_stay_bounded_for_any_delay() {
    use robust_servo_core::sim::loops::{
        MAX_HISTORY_SEGMENTS, MAX_RK_STEPS, MAX_STEP_PIECES, nominal_loop_pieces, plant_loop_plan,
    };
    for theta in [0.0, 1e-300, 5e-324, 1e-9, 1e-3, 0.1011, 10.0, 1e6] {
        assert!(nominal_loop_pieces(theta, 3600.0) <= MAX_STEP_PIECES);
        let p =
            plant_loop_plan(&PlantParams::new(2.6, 0.25, theta).unwrap(), 3600.0, 0.0084).unwrap();
        assert!(p.history_segments <= MAX_HISTORY_SEGMENTS, "{theta}: {p:?}");
        assert!(p.steps <= MAX_RK_STEPS, "{theta}: {p:?}");
        assert!(
            p.step_s <= 0.0084 / robust_servo_core::sim::loops::ACCURATE_STEPS_PER_SAMPLE
                || theta > 3.0,
            "{theta}: {p:?}"
        );
    }
    assert_eq!(nominal_loop_pieces(0.0, 3.0), 0);
    assert_eq!(nominal_loop_pieces(1e-9, 3.0), MAX_STEP_PIECES);
    // A stiff plant over a long run needs too many steps: a clear error, no allocation.
    let stiff = PlantParams::new(2.6, 1e-9, 0.1).unwrap();
    assert!(plant_loop_plan(&stiff, 3600.0, 0.0084).is_err());
    let c = imc(&stiff, 0.265);
    let e = simulate_step_linear_plant(&stiff, &c, 1.0, 3600.0).unwrap_err();
    // The core says what is too large in its own terms; the CLI names the flag.
    let e = e.to_string();
    assert!(e.contains("duration") && !e.contains("--"), "{e}");
}

/// The delay-free member loop: T(s) = g (1 + Td s)/(tau s^2 + (1 + g Td) s + g), g = K Kc;
/// the step response from its partial fractions (distinct roots p1, p2).
fn delay_free_member(q: &PlantParams, c: &ImcPd, a: f64, t: f64) -> f64 {
    use num_complex::Complex64 as C;
    let g = q.k() * c.kc();
    let (aa, bb, cc) = (q.tau(), 1.0 + g * c.td_s(), g);
    let disc = C::new(bb * bb - 4.0 * aa * cc, 0.0).sqrt();
    let p1 = (-bb + disc) / (2.0 * aa);
    let p2 = (-bb - disc) / (2.0 * aa);
    let res = |p: C, other: C| a * g * (1.0 + c.td_s() * p) / (p * aa * (p - other));
    let y = a + res(p1, p2) * (p1 * t).exp() + res(p2, p1) * (p2 * t).exp();
    y.re
}

#[test]
fn member_loop_of_zero_and_tiny_delays_is_the_delay_free_second_order_loop() {
    let fam = Family::table2();
    let nominal = fam.nominal();
    let c = ImcPd::design(&nominal, 0.265).unwrap();
    for member in [&fam.members()[0], &fam.members()[7]] {
        for (theta, tol) in [(0.0, 1e-8), (1e-300, 1e-8), (1e-9, 1e-7)] {
            let q = PlantParams::new(member.params.k(), member.params.tau(), theta).unwrap();
            let resp = simulate_step_linear_plant(&q, &c, 0.25, 4.0).unwrap();
            let worst = error_from_delay_free(&resp, &q, &c, 0.25);
            eprintln!("{} theta {theta:e}: max error {worst:.2e}", member.label);
            assert!(
                worst < tol * 0.25,
                "{} theta {theta}: {worst}",
                member.label
            );
            assert!((resp.signals.y_rev.last().unwrap() - 0.25).abs() < 1e-4);
        }
    }
}

#[test]
fn member_loop_of_a_small_delay_matches_the_independent_solution() {
    let fam = Family::table2();
    let c = ImcPd::design(&fam.nominal(), 0.265).unwrap();
    let m = &fam.members()[3];
    for theta in [1e-3, 5e-5] {
        let q = PlantParams::new(m.params.k(), m.params.tau(), theta).unwrap();
        let resp = simulate_step_linear_plant(&q, &c, 0.25, 4.0).unwrap();
        let steps = if theta > 1e-4 { 400 } else { 20 };
        let (h, yref) = plant_loop_reference(&q, &c, 0.25, 4.0, steps);
        let worst = worst_error(&resp.signals.t_s, &resp.signals.y_rev, h, &yref);
        eprintln!("theta {theta}: max error {worst:.2e} (reference step {h:.1e})");
        assert!(worst < 2e-4 * 0.25, "theta {theta}: max error {worst}");
    }
}

/// The largest difference between a response (t, y) and a reference sampled every `h` seconds.
fn worst_error(t_s: &[f64], y_rev: &[f64], h: f64, yref: &[f64]) -> f64 {
    t_s.iter()
        .zip(y_rev)
        .map(|(t, y)| (y - interp(h, yref, *t)).abs())
        .fold(0.0, f64::max)
}

/// The display integration (one RK4 step per sample instead of four) stays within 5e-6 of the
/// step of the accurate one (1.6e-6 measured) on the same samples (far under a pixel of a 1000-pixel plot):
/// Table 2's members at a robust lambda and below lambda_min (where members oscillate or
/// grow: relative to the largest output, 1e-5 for those that grow), and members with no or
/// tiny delays, checked too against the delay-free closed form.
#[test]
fn the_display_integration_is_within_half_a_pixel_of_the_accurate_one() {
    use robust_servo_core::sim::{Integration, simulate_step_linear_plant_with};
    let fam = Family::table2();
    let nominal = fam.nominal();
    for lambda in [0.265, 0.17, 0.07] {
        let c = ImcPd::design(&nominal, lambda).unwrap();
        let mut plants: Vec<PlantParams> = fam.members().iter().map(|m| m.params).collect();
        plants.push(PlantParams::new(2.6, 0.25, 0.0).unwrap());
        plants.push(PlantParams::new(2.6, 0.25, 1e-3).unwrap());
        for q in plants {
            let fine = simulate_step_linear_plant(&q, &c, 1.0, 2.5).unwrap();
            let coarse =
                simulate_step_linear_plant_with(&q, &c, 1.0, 2.5, Integration::Display).unwrap();
            assert_eq!(fine.signals.t_s, coarse.signals.t_s);
            let scale = fine
                .signals
                .y_rev
                .iter()
                .fold(1.0_f64, |m, y| m.max(y.abs()));
            let worst = max_abs_diff(&fine.signals.y_rev, &coarse.signals.y_rev);
            // A member that grows without bound (below lambda_min) accumulates phase error.
            let tol = if scale > 2.0 { 1e-5 } else { 5e-6 };
            assert!(
                worst <= tol * scale,
                "lambda {lambda}, {q:?}: {worst:e} of {scale}"
            );
            if q.theta() == 0.0 {
                let exact = error_from_delay_free(&coarse, &q, &c, 1.0);
                assert!(
                    exact <= 5e-6,
                    "lambda {lambda}: {exact:e} from the closed form"
                );
            }
        }
    }
}

/// RK4 keeps a high order through the jumps of the delayed input (at theta and 2 theta): on
/// every member of Table 2, at a robust lambda and below lambda_min, the distance to a 64
/// times finer grid falls more than 20 times over two halvings of the step (above second
/// order's 16; 40 to 80 measured; a step that took the delayed input's value past a jump
/// leaves an O(h) error: 4 times, or plateaus) and never grows, and the display grid of one
/// step per sample is within 2e-6 of the largest output of it (1.2e-6 for a member that
/// oscillates with a growing amplitude below lambda_min).
#[test]
fn the_member_loop_converges_at_high_order_through_the_delayed_jumps() {
    use robust_servo_core::model::Controller;
    use robust_servo_core::sim::loops::controller_loop_step;
    let fam = Family::table2();
    let mut controllers: Vec<(String, Controller)> = [0.265, 0.17]
        .iter()
        .map(|&l| {
            let c = Controller::imc_pd(&ImcPd::design(&fam.nominal(), l).unwrap());
            (format!("lambda {l}"), c)
        })
        .collect();
    // The filtered derivative and the integral: u jumps at t = 0 (delayed: at theta).
    controllers.push(("PI".into(), Controller::pi(0.5, 0.2).unwrap()));
    controllers.push(("PID".into(), Controller::pid(1.0, 0.3, 0.3, 0.02).unwrap()));
    for (lambda, c) in &controllers {
        for m in fam.members() {
            let run = |sps: f64| controller_loop_step(&m.params, c, 1.0, 2.5, 0.0084, sps);
            let (_, y_ref, _) = run(64.0).unwrap();
            let scale = y_ref.iter().fold(1.0_f64, |a, y| a.max(y.abs()));
            let err: Vec<f64> = [1.0, 2.0, 4.0]
                .iter()
                .map(|&sps| max_abs_diff(&run(sps).unwrap().1, &y_ref) / scale)
                .collect();
            eprintln!("{lambda}, {}: {err:?}", m.label);
            assert!(err[0] < 2e-6, "{lambda}, {}: {err:?}", m.label);
            assert!(
                (err[2] < err[0] / 20.0 && err[1] < err[0] && err[2] < err[1]) || err[0] < 1e-11,
                "{lambda}, {}: {err:?}",
                m.label
            );
        }
    }
}
