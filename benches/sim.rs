//! Benchmarks of the simulator and the identification: a 3 s nonlinear step response (target
//! < 1 ms), the app's family band (every member's linear step at the display integration), the
//! fit of one experiment (< 5 ms) and the whole campaign (< 2 s); the servo's own lambda limit
//! at 1/4 rev (a scan and a bisection of 8 s steps) and the campaign's comparison with Table 2
//! (its two lambda_min included); identifying records of 25k, 50k and 100k rows from their
//! CSV text (target for 100k: < 2 s), time linear in the length.

use criterion::{Criterion, criterion_group, criterion_main};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use robust_servo_core::ident::{
    CalibrationReport, Record, campaign::simulate_member_record, fit_span, identify, run_campaign,
    split_experiments,
};
use robust_servo_core::model::{Family, ImcPd, PlantParams};
use robust_servo_core::seeded::SeededRng;
use robust_servo_core::sim::{
    Integration, LambdaLimitOptions, ServoParams, servo_lambda_limit,
    simulate_step_linear_plant_with, simulate_step_nonlinear,
};
use std::hint::black_box;

fn benches(c: &mut Criterion) {
    let servo = ServoParams::default();
    let ctrl = ImcPd::design(&Family::table2().nominal(), 0.265).unwrap();
    c.bench_function("nonlinear_step_3s", |b| {
        b.iter(|| {
            simulate_step_nonlinear(black_box(&servo), &ctrl, black_box(0.5), 3.0, 1).unwrap()
        })
    });
    // The app's family band: every member's linear unit step over the step view's 2.5 s at
    // the display integration.
    let family = Family::table2();
    c.bench_function("family_band_2_5s_display", |b| {
        b.iter(|| {
            for m in family.members() {
                black_box(
                    simulate_step_linear_plant_with(
                        &m.params,
                        &ctrl,
                        1.0,
                        2.5,
                        Integration::Display,
                    )
                    .unwrap(),
                );
            }
        })
    });
    let record = simulate_member_record(&servo, 0.25, 1).unwrap();
    let spans = split_experiments(&record);
    c.bench_function("fit_one_experiment", |b| {
        b.iter(|| fit_span(black_box(&record), &spans[0]).unwrap())
    });
    let mut g = c.benchmark_group("campaign");
    g.sample_size(10);
    g.bench_function("whole_campaign", |b| {
        b.iter(|| run_campaign(black_box(&servo), 1).unwrap())
    });
    let nominal = Family::table2().nominal();
    let options = LambdaLimitOptions::default();
    g.bench_function("servo_lambda_limit_quarter_rev", |b| {
        b.iter(|| servo_lambda_limit(black_box(&servo), &nominal, 0.25, &options).unwrap())
    });
    g.finish();
    let res = run_campaign(&servo, 1).unwrap();
    c.bench_function("calibration_report", |b| {
        b.iter(|| CalibrationReport::against_table2(black_box(&res)).unwrap())
    });
}

/// A closed-loop record of `rows` samples at 1 kHz as CSV text: the plant K 2.6, tau 0.25 s,
/// theta 0.1 s (100 samples) under unity P control on the measured output, set points
/// cycling through 0.25, 0.5, 0.25, 0, -0.25, -0.5, -0.25, 0 rev, each held 4 s, white
/// measurement noise of 1e-4 rev. The plant is propagated exactly over each sample (the
/// delayed input is held over whole samples): with a = e^{-T/tau},
/// `y += tau (1 - a) v + K w (T - tau (1 - a))`, `v = a v + (1 - a) K w`.
fn p_loop_csv(rows: usize) -> String {
    let q = PlantParams::new(2.6, 0.25, 0.1).unwrap();
    let t = 0.001;
    let delay = (q.theta() / t).round() as usize;
    let hold = 4000;
    let levels = [0.25, 0.5, 0.25, 0.0, -0.25, -0.5, -0.25, 0.0];
    let mut rng = SeededRng::seed_from_u64(18);
    let noise = Normal::new(0.0, 1e-4).unwrap();
    let a = (-t / q.tau()).exp();
    let b = q.tau() * (1.0 - a);
    let (mut y, mut v) = (0.0_f64, 0.0_f64);
    let mut u = Vec::with_capacity(rows);
    let mut csv = String::from("t,r,u,y\n");
    for k in 0..rows {
        let r = levels[(k / hold) % levels.len()];
        let meas = y + noise.sample(&mut rng);
        u.push(r - meas);
        csv.push_str(&format!("{:.3},{r},{:e},{:e}\n", k as f64 * t, u[k], meas));
        let w = if k >= delay { u[k - delay] } else { 0.0 };
        y += b * v + q.k() * w * (t - b);
        v = a * v + (1.0 - a) * q.k() * w;
    }
    csv
}

fn identify_benches(c: &mut Criterion) {
    let mut g = c.benchmark_group("identify_record");
    g.sample_size(10);
    for rows in [25_000, 50_000, 100_000] {
        let text = p_loop_csv(rows);
        g.bench_function(format!("{rows}_rows_csv"), |b| {
            b.iter(|| {
                let rec = Record::from_csv_str(black_box(&text), "bench").unwrap();
                identify(&rec).unwrap()
            })
        });
    }
    g.finish();
}

criterion_group!(sim_benches, benches, identify_benches);
criterion_main!(sim_benches);
