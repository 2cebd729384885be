//! The calibration of the default servo against Table 2, repeatable:
//!
//! ```text
//! cargo run --release --no-default-features --example calibrate_servo            # calibrate
//! cargo run --release --no-default-features --example calibrate_servo -- --eval '{}'
//! cargo run --release --no-default-features --example calibrate_servo -- --eval '{"drive_gain_v_per_unit": 10}'
//! ```
//!
//! # Procedure
//! The paper's campaign ([`robust_servo_core::ident::run_campaign`], seed [`CAMPAIGN_SEED`]; the
//! default servo is noise-free, so the seed does not change the result) runs on a servo whose
//! free parameters ([`FREE`]) are moved by a Nelder-Mead simplex in the parameters' logarithms
//! (bounded: a point outside its bounds, or a servo `validate` rejects, costs [`REJECTED`]).
//! The simplex starts from `ServoParams::default()` (or `--start JSON`) with steps of 10 %, is
//! restarted [`RESTARTS`] times from its best point (a fresh simplex: Nelder-Mead can stall on
//! the campaign's non-smooth cost), and is deterministic: no random numbers. The fitted values
//! are then rounded to 4 significant digits and the rounded servo is evaluated again: that is
//! the table printed last, and what `ServoParams::default()` holds.
//!
//! # Cost
//! With d the relative differences of the 24 identified numbers from Table 2
//! ([`robust_servo_core::ident::CalibrationReport`]), r the box width ratios (simulated / paper),
//! l the lambda_min ratios (disk and CDT, simulated family / Table 2) and os the overshoots
//! (%) of the IMC-PD steps of 1/4, 1/2 and 1 rev at lambda = 0.265 designed on Table 2's
//! nominal (Fig. 7):
//!
//! ```text
//! J = mean_i (W_K d_K,i^2 + d_tau,i^2 + d_theta,i^2)
//!   + W_BOX sum_p (r_p - 1)^2 + W_LAMBDA sum_t (l_t - 1)^2 + W_OS sum max(0, os - 0.4)^2
//!   + W_THRESHOLD (v_start / 1.8 V - 1)^2
//! ```
//! W_K = 4 (K varies by 29 % over Table 2, tau by 300 %: K's relative errors need the weight
//! to count), W_BOX = 0.02, W_LAMBDA = 0.2, W_OS = 0.05: the box and lambda_min terms only
//! break ties between member fits of similar quality; the member fits are the calibration.
//! W_THRESHOLD = 0.1 holds the start threshold v_start = dead zone + R Fs / Kt
//! ([`ServoParams::start_threshold_v`]) near the paper's "around 15 % of 12 V" (a 10 %
//! distance costs 0.001): without it the Stribeck calibration moves dead zone and breakaway
//! together to 2.24 V (19 %), fitting Table 2 no better than with the paper's 1.8 V.
//! Fitted values, the table and the goals reached are printed, then the same figures over 20
//! copies of the result with each free parameter moved by a seeded factor within +-0.5 %
//! (`--perturb N` for any servo): the campaign's figures are not smooth in the parameters.
//! `--robust N` calibrates on the mean cost of the servo and N such copies (the same
//! factors at every point, so the cost stays deterministic), N + 1 times slower.

use rand::{Rng, SeedableRng};
use robust_servo_core::ident::{CalibrationReport, run_campaign};
use robust_servo_core::model::{Family, ImcPd};
use robust_servo_core::seeded::SeededRng;
use robust_servo_core::sim::limit::{
    FIG7_AMPLITUDES_REV, LambdaLimitOptions, fig7_steps, linear_lambda_limit, servo_limit_table,
};
use robust_servo_core::sim::{
    ServoParams, simulate_step_linear, simulate_step_linear_plant, simulate_step_nonlinear,
};
use serde_json::Value;

/// The campaign's noise seed (the default servo is noise-free: the seed does not matter).
const CAMPAIGN_SEED: u64 = 1;
/// Restarts of the simplex from its best point.
const RESTARTS: usize = 8;
/// The initial simplex's steps (in the logarithms) of the successive runs.
const RESTART_STEPS: [f64; 3] = [0.1, 0.2, 0.04];
/// Cost evaluations per simplex run.
const EVALS_PER_RUN: usize = 600;
/// The cost of a point outside its bounds or of a servo `validate` rejects.
const REJECTED: f64 = 1e9;
/// Significant digits of the calibrated values.
const DIGITS: i32 = 4;
/// Seed of the random stage.
const CALIBRATION_SEED: u64 = 13;
/// The relative size of the perturbations of `--perturb` and `--robust` (0.5 %).
const PERTURB_REL: f64 = 0.005;
/// Perturbed copies studied after a calibration.
const PERTURB_REPORT_COPIES: usize = 20;
/// Random points tried before the simplex (`--random N` to change).
const RANDOM_POINTS: usize = 300;
/// The random stage samples each parameter within this factor of the start.
const SPREAD: f64 = 1.25;
const W_K: f64 = 4.0;
const W_BOX: f64 = 0.02;
const W_LAMBDA: f64 = 0.2;
const W_OS: f64 = 0.05;
/// The weight of the start threshold's distance from the paper's "around 15 % of 12 V".
const W_THRESHOLD: f64 = 0.1;
/// The paper's start threshold (Section 2.1.1: about 15 % of the 12 V supply), V.
const PAPER_THRESHOLD_V: f64 = 0.15 * 12.0;
/// Fig. 7's lambda, s.
const FIG7_LAMBDA_S: f64 = 0.265;
/// Simulated time of each Fig. 7 step, s.
const FIG7_DURATION_S: f64 = 4.0;

/// The fitted parameters and their bounds. Held at their physical values: the motor
/// constants, the +-12 V supply, the amplifier's 10 A current limit, the paper's 2 degrees of
/// backlash, the sampling and the computation delay and the sensor. (Freed, the backlash and
/// the current limit move by 0.5 % and 1.3 % and the cost by 1 %: they are not what is
/// missing.)
const FREE: [(&str, f64, f64); 11] = [
    ("drive_gain_v_per_unit", 3.0, 30.0),
    ("dead_zone_v", 0.3, 3.0),
    ("dead_zone_compensation_v", 0.3, 5.0),
    ("drive_lag_s", 0.001, 0.1),
    ("disk_inertia_kg_m2", 0.005, 0.5),
    ("static_friction_n_m", 0.01, 1.0),
    ("coulomb_friction_n_m", 0.01, 1.0),
    ("stribeck_velocity_rad_s", 0.01, 20.0),
    ("viscous_friction_n_m_s_per_rad", 1e-4, 1.0),
    ("viscous_friction_exponent", 0.05, 1.0),
    ("friction_variation_fraction", 0.01, 0.6),
];

fn with_overrides(base: &ServoParams, overrides: &serde_json::Map<String, Value>) -> ServoParams {
    let mut v = serde_json::to_value(base).expect("ServoParams serialises");
    for (k, x) in overrides {
        assert!(v.get(k).is_some(), "unknown servo parameter {k}");
        v[k] = x.clone();
    }
    serde_json::from_value(v).expect("servo parameters")
}

fn get(servo: &ServoParams, name: &str) -> f64 {
    serde_json::to_value(servo).expect("serialises")[name]
        .as_f64()
        .expect("a number")
}

fn set(servo: &ServoParams, names: &[&str], x: &[f64]) -> ServoParams {
    let mut m = serde_json::Map::new();
    for (n, v) in names.iter().zip(x) {
        m.insert((*n).to_string(), Value::from(*v));
    }
    with_overrides(servo, &m)
}

/// Everything the cost and the printout need for one servo.
struct Evaluation {
    report: CalibrationReport,
    overshoot_pct: [f64; 3],
    steady_state_error_rev: [f64; 3],
    cost: f64,
}

fn evaluate(servo: &ServoParams) -> Option<Evaluation> {
    servo.validate().ok()?;
    let res = run_campaign(servo, CAMPAIGN_SEED).ok()?;
    let report = CalibrationReport::against_table2(&res).ok()?;
    let steps = fig7_steps(
        servo,
        &Family::table2().nominal(),
        FIG7_LAMBDA_S,
        FIG7_DURATION_S,
    )
    .ok()?;
    let overshoot_pct = std::array::from_fn(|i| steps[i].metrics.overshoot_pct);
    let steady_state_error_rev = std::array::from_fn(|i| steps[i].metrics.steady_state_error_rev);
    let n = report.rows.len() as f64;
    let members: f64 = report
        .rows
        .iter()
        .map(|r| {
            let d = r.rel_diff;
            W_K * d.k * d.k + d.tau * d.tau + d.theta * d.theta
        })
        .sum::<f64>()
        / n;
    let boxes: f64 = report
        .box_width_ratio
        .as_array()
        .iter()
        .map(|r| (r - 1.0).powi(2))
        .sum();
    let (ld, lc) = report.lambda_min_rel_diff();
    let lambdas = ld.unwrap_or(1.0).powi(2) + lc.unwrap_or(1.0).powi(2);
    let os: f64 = overshoot_pct
        .iter()
        .map(|o| (o - 0.4).max(0.0).powi(2))
        .sum();
    let threshold = (servo.start_threshold_v() / PAPER_THRESHOLD_V - 1.0).powi(2);
    let cost = members + W_BOX * boxes + W_LAMBDA * lambdas + W_OS * os + W_THRESHOLD * threshold;
    Some(Evaluation {
        report,
        overshoot_pct,
        steady_state_error_rev,
        cost,
    })
}

/// `n` seeded sets of relative perturbations in [-rel, rel], one factor per free parameter.
fn perturbations(n: usize, count: usize, rel: f64) -> Vec<Vec<f64>> {
    let mut rng = SeededRng::seed_from_u64(CALIBRATION_SEED + 1);
    (0..n)
        .map(|_| {
            (0..count)
                .map(|_| 1.0 + rng.random_range(-rel..rel))
                .collect()
        })
        .collect()
}

/// The cost at z (the logarithms of the free parameters): the servo's own cost, or with
/// `robust` perturbation sets the mean over it and its perturbed copies (the same sets at
/// every z, so that the cost stays deterministic).
fn cost_at(
    base: &ServoParams,
    names: &[&str],
    bounds: &[(f64, f64)],
    robust: &[Vec<f64>],
    z: &[f64],
) -> f64 {
    let x: Vec<f64> = z.iter().map(|v| v.exp()).collect();
    if x.iter()
        .zip(bounds)
        .any(|(v, (lo, hi))| !(v >= lo && v <= hi))
    {
        return REJECTED;
    }
    let one = |x: &[f64]| evaluate(&set(base, names, x)).map_or(REJECTED, |e| e.cost);
    let mut total = one(&x);
    for factors in robust {
        let xp: Vec<f64> = x.iter().zip(factors).map(|(v, f)| v * f).collect();
        total += one(&xp);
    }
    total / (1 + robust.len()) as f64
}

/// One perturbed copy's figures: RMS errors, box width ratios, lambda_min relative
/// differences (disk, CDT), and whether every goal is met.
type PerturbedFigures = ([f64; 3], [f64; 3], [f64; 2], bool);

/// `--perturb N`: the figures of N copies of `base` with each free parameter moved by a
/// seeded factor within +-0.5 %: their median and range, and how many meet every goal.
fn print_perturbation_study(base: &ServoParams, names: &[&str], n: usize) {
    let x: Vec<f64> = names.iter().map(|nm| get(base, nm)).collect();
    let mut rows: Vec<PerturbedFigures> = Vec::new();
    for factors in perturbations(n, names.len(), PERTURB_REL) {
        let xp: Vec<f64> = x.iter().zip(&factors).map(|(v, f)| v * f).collect();
        let Some(e) = evaluate(&set(base, names, &xp)) else {
            println!("a perturbed servo is rejected");
            continue;
        };
        let (ld, lc) = e.report.lambda_min_rel_diff();
        let lambdas = [ld.unwrap_or(f64::NAN), lc.unwrap_or(f64::NAN)];
        rows.push((
            e.report.rms_rel_error.as_array(),
            e.report.box_width_ratio.as_array(),
            lambdas,
            e.report.goals_met().iter().all(|g| *g),
        ));
    }
    let summary = |label: &str, v: Vec<f64>, scale: f64| {
        let mut v: Vec<f64> = v.into_iter().map(|x| x * scale).collect();
        v.sort_by(f64::total_cmp);
        if let (Some(lo), Some(hi)) = (v.first(), v.last()) {
            println!(
                "  {label}: median {:.1}, range {lo:.1} .. {hi:.1}",
                v[v.len() / 2]
            );
        }
    };
    println!(
        "== {} copies, each free parameter within +-{} %",
        rows.len(),
        100.0 * PERTURB_REL
    );
    for (i, p) in ["K", "tau", "theta"].iter().enumerate() {
        summary(
            &format!("RMS {p} %"),
            rows.iter().map(|r| r.0[i]).collect(),
            100.0,
        );
    }
    for (i, p) in ["K", "tau", "theta"].iter().enumerate() {
        summary(
            &format!("box width {p} / paper's %"),
            rows.iter().map(|r| r.1[i]).collect(),
            100.0,
        );
    }
    for (i, t) in ["disk", "CDT"].iter().enumerate() {
        summary(
            &format!("lambda_min {t} vs paper %"),
            rows.iter().map(|r| r.2[i]).collect(),
            100.0,
        );
    }
    println!(
        "  every goal met: {} of {}",
        rows.iter().filter(|r| r.3).count(),
        rows.len()
    );
}

/// Nelder-Mead (standard coefficients 1, 2, 0.5, 0.5) from z0 with relative steps `step`.
fn nelder_mead(f: &dyn Fn(&[f64]) -> f64, z0: &[f64], step: f64, evals: usize) -> (Vec<f64>, f64) {
    let n = z0.len();
    let mut pts: Vec<Vec<f64>> = vec![z0.to_vec()];
    for i in 0..n {
        let mut p = z0.to_vec();
        p[i] += step;
        pts.push(p);
    }
    let mut vals: Vec<f64> = pts.iter().map(|p| f(p)).collect();
    let mut used = n + 1;
    while used < evals {
        let mut idx: Vec<usize> = (0..=n).collect();
        idx.sort_by(|&a, &b| vals[a].total_cmp(&vals[b]));
        pts = idx.iter().map(|&i| pts[i].clone()).collect();
        vals = idx.iter().map(|&i| vals[i]).collect();
        let centroid: Vec<f64> = (0..n)
            .map(|j| pts[..n].iter().map(|p| p[j]).sum::<f64>() / n as f64)
            .collect();
        let along = |t: f64| -> Vec<f64> {
            (0..n)
                .map(|j| centroid[j] + t * (pts[n][j] - centroid[j]))
                .collect()
        };
        let xr = along(-1.0);
        let fr = f(&xr);
        used += 1;
        if fr < vals[0] {
            let xe = along(-2.0);
            let fe = f(&xe);
            used += 1;
            if fe < fr {
                pts[n] = xe;
                vals[n] = fe;
            } else {
                pts[n] = xr;
                vals[n] = fr;
            }
        } else if fr < vals[n - 1] {
            pts[n] = xr;
            vals[n] = fr;
        } else {
            let (xc, fc) = if fr < vals[n] {
                let xc = along(-0.5);
                let fc = f(&xc);
                (xc, fc)
            } else {
                let xc = along(0.5);
                let fc = f(&xc);
                (xc, fc)
            };
            used += 1;
            if fc < vals[n].min(fr) {
                pts[n] = xc;
                vals[n] = fc;
            } else {
                for i in 1..=n {
                    pts[i] = (0..n)
                        .map(|j| pts[0][j] + 0.5 * (pts[i][j] - pts[0][j]))
                        .collect();
                    vals[i] = f(&pts[i]);
                }
                used += n;
            }
        }
    }
    let best = (0..=n)
        .min_by(|&a, &b| vals[a].total_cmp(&vals[b]))
        .unwrap_or(0);
    (pts[best].clone(), vals[best])
}

fn round_sig(v: f64, digits: i32) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    let e = v.abs().log10().floor() as i32;
    let scale = 10f64.powi(digits - 1 - e);
    (v * scale).round() / scale
}

fn print_evaluation(servo: &ServoParams, e: &Evaluation) {
    print!("{}", robust_servo::cli::text::calibration_table(&e.report));
    let [rms, widths, lambdas] = e.report.goals_met();
    println!(
        "goals: RMS <= 5 % {}, box widths within 25 % {}, lambda_min within 5 % {}",
        ok(rms),
        ok(widths),
        ok(lambdas)
    );
    for (i, a) in FIG7_AMPLITUDES_REV.iter().enumerate() {
        println!(
            "Fig. 7, lambda = {FIG7_LAMBDA_S} s, {a} rev: overshoot {:.2} %, steady-state error {:+.5} rev",
            e.overshoot_pct[i], e.steady_state_error_rev[i]
        );
    }
    println!("small-signal plant: {:?}", servo.small_signal_plant());
    println!(
        "start threshold {:.3} V ({:.1} % of 12 V), compensation {:.3} V",
        servo.start_threshold_v(),
        100.0 * servo.start_threshold_v() / 12.0,
        servo.dead_zone_compensation_v
    );
    println!("cost {:.6}", e.cost);
}

/// The 1/4 rev step over lambda: the servo, its small-signal plant and the nominal loop, and
/// the servo's own lambda limit (`sim::limit`).
fn print_lambda_study(servo: &ServoParams) {
    let nominal = Family::table2().nominal();
    let ss = match servo.small_signal_plant() {
        Ok(ss) => ss,
        Err(e) => {
            println!("small-signal plant: {e}");
            return;
        }
    };
    println!("1/4 rev step, IMC-PD on Table 2's nominal: overshoot % / 10-90 % rise s");
    println!("  lambda_s   servo           small-signal    nominal T0");
    for lambda in [0.265, 0.196, 0.135, 0.1, 0.07, 0.04, 0.025] {
        let Ok(c) = ImcPd::design(&nominal, lambda) else {
            continue;
        };
        let cell = |r: Result<robust_servo_core::sim::StepResponse, _>| match r {
            Ok(r) => format!(
                "{:6.2} / {:5.3}",
                r.metrics.overshoot_pct,
                r.metrics.rise_time_s.unwrap_or(f64::NAN)
            ),
            Err(_) => "diverges".to_string(),
        };
        println!(
            "  {lambda:7.3}   {}   {}   {}",
            cell(simulate_step_nonlinear(servo, &c, 0.25, 6.0, 0)),
            cell(simulate_step_linear_plant(&ss, &c, 0.25, 6.0)),
            cell(simulate_step_linear(&nominal, &c, 0.25, 6.0))
        );
    }
    let options = LambdaLimitOptions::default();
    match servo_limit_table(servo, &nominal, &[0.125, 0.25, 0.5, 1.0], &options) {
        Ok(rows) => {
            for r in rows {
                println!("servo lambda limit, {} rev: {:?}", r.amplitude_rev, r.limit);
            }
        }
        Err(e) => println!("servo lambda limit: {e}"),
    }
    if let Ok(l) = linear_lambda_limit(&ss, &nominal) {
        println!("small-signal plant's linear limit: {l:.4} s");
    }
}

fn ok(b: bool) -> &'static str {
    if b { "met" } else { "NOT met" }
}

fn parse_json_object(s: &str) -> serde_json::Map<String, Value> {
    match serde_json::from_str::<Value>(s) {
        Ok(Value::Object(m)) => m,
        _ => {
            eprintln!("expected a JSON object of servo parameters, got {s}");
            std::process::exit(2);
        }
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut base = ServoParams::default();
    let mut eval_only = false;
    let mut free: Vec<(&str, f64, f64)> = FREE.to_vec();
    let mut random_points = RANDOM_POINTS;
    let mut sensitivity = false;
    let mut perturb = 0usize;
    let mut robust = 0usize;
    let mut runs = RESTARTS + 1;
    let mut i = 0;
    while i < args.len() {
        match args[i].as_str() {
            "--eval" | "--start" => {
                let Some(j) = args.get(i + 1) else {
                    eprintln!("{} needs a JSON object", args[i]);
                    std::process::exit(2);
                };
                base = with_overrides(&base, &parse_json_object(j));
                eval_only |= args[i] == "--eval";
                i += 2;
            }
            "--only" => {
                // A comma-separated subset of the free parameters.
                let Some(list) = args.get(i + 1) else {
                    eprintln!("--only needs a list");
                    std::process::exit(2);
                };
                let names: Vec<&str> = list.split(',').collect();
                free.retain(|(n, _, _)| names.contains(n));
                i += 2;
            }
            "--runs" => {
                runs = match args.get(i + 1).map(|v| v.parse()) {
                    Some(Ok(n)) => n,
                    _ => {
                        eprintln!("--runs needs a count");
                        std::process::exit(2);
                    }
                };
                i += 2;
            }
            "--sensitivity" => {
                sensitivity = true;
                i += 1;
            }
            "--perturb" | "--robust" => {
                let n = match args.get(i + 1).map(|v| v.parse()) {
                    Some(Ok(n)) => n,
                    _ => {
                        eprintln!("{} needs a count", args[i]);
                        std::process::exit(2);
                    }
                };
                if args[i] == "--perturb" {
                    perturb = n;
                } else {
                    robust = n;
                }
                i += 2;
            }
            "--random" => {
                random_points = match args.get(i + 1).map(|v| v.parse()) {
                    Some(Ok(n)) => n,
                    _ => {
                        eprintln!("--random needs a count");
                        std::process::exit(2);
                    }
                };
                i += 2;
            }
            other => {
                eprintln!("unknown argument {other}");
                std::process::exit(2);
            }
        }
    }
    let t0 = std::time::Instant::now();
    let Some(start) = evaluate(&base) else {
        eprintln!("the starting servo is rejected");
        std::process::exit(1);
    };
    println!("== start");
    print_evaluation(&base, &start);
    if sensitivity {
        // Each free parameter by a factor 0.8 and 1.25: the members' relative differences.
        for (name, _, _) in &free {
            for factor in [0.8, 1.25] {
                let v = get(&base, name) * factor;
                let servo = set(&base, &[name], &[v]);
                match evaluate(&servo) {
                    Some(e) => {
                        let d: Vec<String> = e
                            .report
                            .rows
                            .iter()
                            .map(|r| {
                                format!(
                                    "{:+.0}/{:+.0}/{:+.0}",
                                    100.0 * r.rel_diff.k,
                                    100.0 * r.rel_diff.tau,
                                    100.0 * r.rel_diff.theta
                                )
                            })
                            .collect();
                        println!("{name} x{factor}: cost {:.4} | {}", e.cost, d.join(" "));
                    }
                    None => println!("{name} x{factor}: rejected"),
                }
            }
        }
        return;
    }
    let names: Vec<&str> = free.iter().map(|f| f.0).collect();
    if perturb > 0 {
        print_perturbation_study(&base, &names, perturb);
        return;
    }
    if eval_only {
        print_lambda_study(&base);
        return;
    }
    let bounds: Vec<(f64, f64)> = free.iter().map(|f| (f.1, f.2)).collect();
    let robust_sets = perturbations(robust, names.len(), PERTURB_REL);
    let f = |z: &[f64]| cost_at(&base, &names, &bounds, &robust_sets, z);
    let mut z: Vec<f64> = names.iter().map(|n| get(&base, n).ln()).collect();
    let mut best = f(&z);
    // Random stage: points log-uniform within a factor SPREAD of the start (clamped to the
    // bounds), seeded; the best one starts the simplex.
    let mut rng = SeededRng::seed_from_u64(CALIBRATION_SEED);
    let z_start = z.clone();
    for _ in 0..random_points {
        let zr: Vec<f64> = z_start
            .iter()
            .zip(&bounds)
            .map(|(v, (lo, hi))| {
                let u: f64 = rng.random_range(-1.0..1.0);
                (v + u * SPREAD.ln()).clamp(lo.ln(), hi.ln())
            })
            .collect();
        let c = f(&zr);
        if c < best {
            best = c;
            z = zr;
        }
    }
    println!(
        "random stage ({random_points} points): cost {best:.6} ({:.0} s)",
        t0.elapsed().as_secs_f64()
    );
    for run in 0..runs {
        let step = RESTART_STEPS[run % RESTART_STEPS.len()];
        let (zn, c) = nelder_mead(&f, &z, step, EVALS_PER_RUN);
        if c < best {
            z = zn;
            best = c;
        }
        let best_json: serde_json::Map<String, Value> = names
            .iter()
            .zip(&z)
            .map(|(n, v)| ((*n).to_string(), Value::from(v.exp())))
            .collect();
        println!(
            "run {run}: cost {best:.6} ({:.0} s) {}",
            t0.elapsed().as_secs_f64(),
            Value::Object(best_json)
        );
    }
    let x: Vec<f64> = z.iter().map(|v| round_sig(v.exp(), DIGITS)).collect();
    let servo = set(&base, &names, &x);
    println!("== calibrated (rounded to {DIGITS} digits)");
    let mut json = serde_json::Map::new();
    for (n, v) in names.iter().zip(&x) {
        println!("{n}: {v}");
        json.insert((*n).to_string(), Value::from(*v));
    }
    println!("{}", Value::Object(json));
    match evaluate(&servo) {
        Some(e) => {
            print_evaluation(&servo, &e);
            print_lambda_study(&servo);
            print_perturbation_study(&servo, &names, PERTURB_REPORT_COPIES);
        }
        None => println!("the rounded servo is rejected"),
    }
}
