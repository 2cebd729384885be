//! Recovery of K, tau, theta from synthetic closed-loop records of the linear plant
//! K e^{-theta s}/(s (tau s + 1)) under unity P control with a ZOH and an exact delay.
//!
//! The records are generated here by an independent simulation (RK4 with many small steps
//! on the sub-intervals where the delayed, held input is constant), not by the code
//! under test.

use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use robust_servo_core::cancel::CancelToken;
use robust_servo_core::ident::{IdentifyRunner, Record, identify, identify_with_progress};
use robust_servo_core::model::PlantParams;
use robust_servo_core::seeded::SeededRng;

const T: f64 = 0.0084;

/// RK4 of y' = v, tau v' = -v + K w over `len` s with the input w held, `n` steps.
fn rk4(q: &PlantParams, y: &mut f64, v: &mut f64, w: f64, len: f64, n: usize) {
    if len <= 0.0 {
        return;
    }
    let h = len / n as f64;
    let f = |v: f64| (q.k() * w - v) / q.tau();
    for _ in 0..n {
        let (k1y, k1v) = (*v, f(*v));
        let (k2y, k2v) = (*v + 0.5 * h * k1v, f(*v + 0.5 * h * k1v));
        let (k3y, k3v) = (*v + 0.5 * h * k2v, f(*v + 0.5 * h * k2v));
        let (k4y, k4v) = (*v + h * k3v, f(*v + h * k3v));
        *y += h / 6.0 * (k1y + 2.0 * k2y + 2.0 * k3y + k4y);
        *v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
    }
}

/// A closed-loop record: set points `levels[1..]` each held `hold_s`, from rest at
/// `levels[0]`, unity P control u_k = r_k - y_k on the (noisy) measurement.
fn synthetic_record(
    q: &PlantParams,
    levels: &[f64],
    hold_s: f64,
    noise_std: f64,
    seed: u64,
) -> Record {
    let hold = (hold_s / T).round() as usize;
    let mut rng = SeededRng::seed_from_u64(seed);
    let normal = Normal::new(0.0, noise_std.max(1e-300)).unwrap();
    let (mut y, mut v) = (levels[0], 0.0);
    let (mut t, mut r, mut u, mut ym) = (vec![], vec![], vec![], vec![]);
    // The delayed input on [kT, (k+1)T): u_{k-d-1} for phi seconds, then u_{k-d}.
    let d = (q.theta() / T).floor() as isize;
    let phi = q.theta() - d as f64 * T;
    let mut k = 0usize;
    for &level in &levels[1..] {
        for _ in 0..hold {
            let noise = if noise_std > 0.0 {
                normal.sample(&mut rng)
            } else {
                0.0
            };
            let meas = y + noise;
            t.push(k as f64 * T);
            r.push(level);
            u.push(level - meas);
            ym.push(meas);
            let get = |i: isize| if i < 0 { 0.0 } else { u[i as usize] };
            let ki = k as isize;
            rk4(q, &mut y, &mut v, get(ki - d - 1), phi, 40);
            rk4(q, &mut y, &mut v, get(ki - d), T - phi, 40);
            k += 1;
        }
    }
    Record::new(t, r, u, ym, "synthetic").unwrap()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

fn quarter_levels() -> Vec<f64> {
    vec![0.0, 0.25, 0.5, 0.25, 0.0, -0.25, -0.5, -0.25, 0.0]
}

fn check_recovery(q: PlantParams, noise: f64, tol: f64, check_each: bool) {
    let rec = synthetic_record(&q, &quarter_levels(), 6.0, noise, 7);
    let id = identify(&rec).unwrap();
    assert_eq!(
        id.experiments.len(),
        8,
        "one experiment per set-point change"
    );
    if check_each {
        for e in &id.experiments {
            assert!(
                rel(e.params.k(), q.k()) < tol,
                "K {} vs {}",
                e.params.k(),
                q.k()
            );
            assert!(
                rel(e.params.tau(), q.tau()) < tol,
                "tau {} vs {}",
                e.params.tau(),
                q.tau()
            );
            assert!(
                rel(e.params.theta(), q.theta()) < tol,
                "theta {} vs {}",
                e.params.theta(),
                q.theta()
            );
        }
    }
    let m = id.mean;
    assert!(rel(m.k(), q.k()) < tol, "mean K {} vs {}", m.k(), q.k());
    assert!(
        rel(m.tau(), q.tau()) < tol,
        "mean tau {} vs {}",
        m.tau(),
        q.tau()
    );
    assert!(
        rel(m.theta(), q.theta()) < tol,
        "mean theta {} vs {}",
        m.theta(),
        q.theta()
    );
}

#[test]
fn recovers_nominal_plant_noise_free_within_half_percent() {
    check_recovery(
        PlantParams::new(2.6033, 0.2572, 0.1011).unwrap(),
        0.0,
        0.005,
        true,
    );
}

#[test]
fn recovers_small_amplitude_member_noise_free() {
    // Table 2's 1/8 rev member: sub-sample delay 0.1499 = 17.845 T.
    check_recovery(
        PlantParams::new(2.2858, 0.0883, 0.1499).unwrap(),
        0.0,
        0.005,
        true,
    );
}

#[test]
fn recovers_large_amplitude_member_noise_free() {
    check_recovery(
        PlantParams::new(2.9354, 0.3658, 0.0687).unwrap(),
        0.0,
        0.005,
        true,
    );
}

#[test]
fn recovers_sub_sample_delay() {
    // theta = 2.5 T: only a fractional-delay model gets this within 0.5 %.
    check_recovery(
        PlantParams::new(2.4, 0.2, 2.5 * T).unwrap(),
        0.0,
        0.005,
        true,
    );
}

#[test]
fn recovers_with_measurement_noise_within_three_percent() {
    // 1 mrev of noise on a quarter-revolution step (0.4 %), fed back through the loop.
    check_recovery(
        PlantParams::new(2.6033, 0.2572, 0.1011).unwrap(),
        1e-3,
        0.03,
        false,
    );
    check_recovery(
        PlantParams::new(2.2858, 0.0883, 0.1499).unwrap(),
        1e-3,
        0.03,
        false,
    );
}

#[test]
fn reports_residual_and_termination() {
    let q = PlantParams::new(2.6, 0.25, 0.1).unwrap();
    let rec = synthetic_record(&q, &[0.0, 0.25], 3.0, 0.0, 1);
    let id = identify(&rec).unwrap();
    let e = &id.experiments[0];
    assert!(e.rms_rev < 1e-5, "noise-free residual {}", e.rms_rev);
    assert!(e.converged, "termination {}", e.termination);
    assert_eq!(e.y_model.len(), e.t_s.len());
    assert!((e.from_rev - 0.0).abs() < 1e-12 && (e.to_rev - 0.25).abs() < 1e-12);
    // The plotted model output follows the record.
    let last = *e.y_model.last().unwrap();
    assert!((last - rec.signals.y_rev[rec.len() - 1]).abs() < 1e-4);
}

#[test]
fn the_stepped_runner_gives_what_identify_gives() {
    // The browser build identifies through IdentifyRunner, one experiment per step.
    let q = PlantParams::new(2.6, 0.25, 0.1).unwrap();
    let rec = synthetic_record(&q, &quarter_levels(), 3.0, 0.002, 5);
    let whole = identify(&rec).unwrap();
    assert!(whole.experiments.len() >= 3);
    let mut runner = IdentifyRunner::new(rec.clone());
    let mut progress = vec![runner.progress()];
    while !runner.is_done() {
        progress.push(runner.step());
    }
    // One fit per step, the progress rising to 1.
    assert_eq!(progress.len(), whole.experiments.len() + 1);
    assert!(progress.windows(2).all(|w| w[1] > w[0]), "{progress:?}");
    assert_eq!(*progress.last().unwrap(), 1.0);
    assert_eq!(runner.take_result(), Some(Ok(whole)));
    assert_eq!(runner.take_result(), None);
    assert!(runner.is_done());

    // A record without experiments: the same error, at once.
    let flat = synthetic_record(&q, &[0.0, 0.0], 3.0, 0.0, 1);
    let mut runner = IdentifyRunner::new(flat.clone());
    assert!(runner.is_done());
    assert_eq!(
        runner.take_result(),
        Some(Err(identify(&flat).unwrap_err()))
    );
}

#[test]
fn the_runner_in_batches_gives_what_the_parallel_identification_gives() {
    // The app's worker steps an IdentifyRunner a batch of fits at a time (in parallel), the
    // browser one fit at a time; identify_with_progress fits all of them in parallel. On a
    // record of the simulated servo, identified with the campaign's options as the app does.
    let servo = robust_servo_core::sim::ServoParams::default();
    let record =
        robust_servo_core::ident::campaign::simulate_member_record(&servo, 0.25, 1).unwrap();
    let options = robust_servo_core::ident::campaign::CAMPAIGN_OPTIONS;
    let calls = std::sync::atomic::AtomicUsize::new(0);
    let whole = identify_with_progress(&record, &options, &CancelToken::new(), |_, _| {
        calls.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    })
    .unwrap();
    let n = whole.experiments.len();
    assert!(n >= 3, "{n} experiments");
    assert_eq!(calls.into_inner(), n, "one report per fit");
    for batch in [1, 2, n, n + 5] {
        let mut runner = IdentifyRunner::with_options(record.clone(), options);
        let mut progress = vec![runner.progress()];
        while !runner.is_done() {
            progress.push(runner.step_batch(batch));
        }
        assert_eq!(progress.len(), n.div_ceil(batch) + 1, "batch {batch}");
        assert!(progress.windows(2).all(|w| w[1] > w[0]), "{progress:?}");
        assert_eq!(
            runner.take_result(),
            Some(Ok(whole.clone())),
            "batch {batch}"
        );
    }
    // A batch stops at its cancel like a single fit.
    let token = CancelToken::new();
    let mut runner = IdentifyRunner::with_options(record, options).with_cancel(token.clone());
    token.cancel();
    runner.step_batch(n);
    assert!(runner.is_done());
    assert_eq!(
        runner.take_result(),
        Some(Err(robust_servo_core::ident::IdentError::Cancelled))
    );
}
