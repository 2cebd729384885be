//! The calibrated servo against the paper: the campaign's family against Table 2,
//! its lambda_min against the paper's, member by member within the tolerances the
//! calibration reaches (examples/calibrate_servo.rs, README "Calibration"). The references are
//! the paper's numbers, written here from the paper, not the program's earlier output.
//!
//! `cargo test --release --test core sim_calibration -- --ignored --nocapture` prints the
//! table (parameter overrides as JSON in SERVO_JSON).

use robust_servo_core::analysis::DesignSearch;
use robust_servo_core::analysis::design::RobustnessTest;
use robust_servo_core::ident::{CalibrationReport, run_campaign};
use robust_servo_core::model::{Family, PlantParams};
use robust_servo_core::sim::ServoParams;
use robust_servo_core::sim::limit::linear_lambda_limit;

/// Table 2 of the paper: amplitude (rev), K, tau (s), theta (s).
const TABLE2: [(f64, f64, f64, f64); 8] = [
    (0.125, 2.2858, 0.0883, 0.1499),
    (0.25, 2.2669, 0.1453, 0.1411),
    (0.375, 2.3935, 0.2019, 0.1192),
    (0.5, 2.5229, 0.2516, 0.1045),
    (0.625, 2.7573, 0.3062, 0.0825),
    (0.75, 2.8144, 0.3523, 0.0693),
    (0.875, 2.8499, 0.3461, 0.0736),
    (1.0, 2.9354, 0.3658, 0.0687),
];
/// The paper's lambda_min (Section 3; the exact computation on Table 2 gives 0.2635 and 0.1960).
const PAPER_LAMBDA_MIN_DISK_S: f64 = 0.2635;
const PAPER_LAMBDA_MIN_CDT_S: f64 = 0.1960;

/// What the calibration reaches (README "Calibration"), with a little room: the largest
/// |relative difference| of one member, per parameter (reached: 3.9 %, 7.7 %, 9.9 %) ...
const MEMBER_TOL: [f64; 3] = [0.05, 0.10, 0.12];
/// ... the RMS relative error per parameter: the goal, 5 % (reached: 2.6 %, 3.6 %,
/// 4.2 %) ...
const RMS_TOL: [f64; 3] = [0.05, 0.05, 0.05];
/// ... the box width ratio simulated / paper per parameter: the goal, within 25 % (reached:
/// 0.77, 1.00, 1.21) ...
const WIDTH_RANGE: [(f64, f64); 3] = [(0.75, 1.25), (0.75, 1.25), (0.75, 1.25)];
/// ... and lambda_min relative to the paper's: the goal, 5 % (reached: disk -3.5 %, CDT 0.0 %).
const LAMBDA_DISK_TOL: f64 = 0.05;
const LAMBDA_CDT_TOL: f64 = 0.05;

fn params(p: &PlantParams) -> [f64; 3] {
    [p.k(), p.tau(), p.theta()]
}

#[test]
fn table2_is_the_papers() {
    let t2 = Family::table2();
    assert_eq!(t2.members().len(), TABLE2.len());
    for (m, &(a, k, tau, theta)) in t2.members().iter().zip(&TABLE2) {
        assert_eq!(m.amplitude_rev, Some(a));
        assert_eq!(params(&m.params), [k, tau, theta]);
    }
}

#[test]
fn the_campaign_gives_table2_within_the_calibrated_tolerances() {
    let servo = ServoParams::default();
    assert_eq!(servo.noise_std_rev, 0.0, "the calibration is noise-free");
    let res = run_campaign(&servo, 1).expect("campaign");
    let other_seed = run_campaign(&servo, 7).expect("campaign");
    assert_eq!(
        res.family, other_seed.family,
        "the seed must not matter without noise"
    );
    assert_eq!(res.members.len(), 8);
    let mut sq = [0.0; 3];
    for (m, &(a, k, tau, theta)) in res.members.iter().zip(&TABLE2) {
        assert!((m.amplitude_rev - a).abs() < 1e-12);
        let paper = [k, tau, theta];
        for (i, (got, want)) in params(&m.params).iter().zip(paper).enumerate() {
            let d = got / want - 1.0;
            sq[i] += d * d / 8.0;
            assert!(
                d.abs() <= MEMBER_TOL[i],
                "{} rev, parameter {i}: {got:.4} against Table 2's {want} ({:+.1} %)",
                m.label,
                100.0 * d
            );
        }
    }
    let rms = sq.map(f64::sqrt);
    for (e, tol) in rms.iter().zip(RMS_TOL) {
        assert!(*e <= tol, "RMS relative errors {rms:?}");
    }
    // The box widths against Table 2's ranges.
    for (i, &(lo, hi)) in WIDTH_RANGE.iter().enumerate() {
        let sim: Vec<f64> = res.members.iter().map(|m| params(&m.params)[i]).collect();
        let paper: Vec<f64> = TABLE2.iter().map(|r| [r.1, r.2, r.3][i]).collect();
        let width = |x: &[f64]| {
            x.iter().copied().fold(f64::NEG_INFINITY, f64::max)
                - x.iter().copied().fold(f64::INFINITY, f64::min)
        };
        let ratio = width(&sim) / width(&paper);
        assert!(
            (lo..=hi).contains(&ratio),
            "parameter {i}: box width ratio {ratio:.3}"
        );
    }
    // The library's report says the same.
    let report = CalibrationReport::against_table2(&res).unwrap();
    for (lib, here) in report.rms_rel_error.as_array().iter().zip(rms) {
        assert!((lib - here).abs() < 1e-12, "{lib} against {here}");
    }
    // The trends of Table 2: K and tau grow, theta shrinks from the smallest two amplitudes to
    // the largest two.
    let m = &res.members;
    let mean =
        |a: usize, b: usize, i: usize| 0.5 * (params(&m[a].params)[i] + params(&m[b].params)[i]);
    assert!(mean(6, 7, 0) > 1.1 * mean(0, 1, 0), "K");
    assert!(mean(6, 7, 1) > 2.0 * mean(0, 1, 1), "tau");
    assert!(mean(6, 7, 2) < 0.6 * mean(0, 1, 2), "theta");
}

#[test]
fn the_simulated_familys_lambda_min_is_near_the_papers() {
    let res = run_campaign(&ServoParams::default(), 1).expect("campaign");
    let plant = res.family.uncertain_plant();
    let search = DesignSearch::new(&plant).unwrap();
    let disk = search.lambda_min(RobustnessTest::Disk).lambda_s().unwrap();
    let cdt = search.lambda_min(RobustnessTest::Cdt).lambda_s().unwrap();
    assert!(
        (disk / PAPER_LAMBDA_MIN_DISK_S - 1.0).abs() <= LAMBDA_DISK_TOL,
        "disk {disk}"
    );
    assert!(
        (cdt / PAPER_LAMBDA_MIN_CDT_S - 1.0).abs() <= LAMBDA_CDT_TOL,
        "CDT {cdt}"
    );
    // The CDT's lambda_min by another road (reference/README.md): the largest of the box
    // vertices' own stability limits, no value set involved.
    let b = plant.param_box();
    let mut worst: f64 = 0.0;
    for k in [b.k().lo(), b.k().hi()] {
        for tau in [b.tau().lo(), b.tau().hi()] {
            for theta in [b.theta().lo(), b.theta().hi()] {
                let q = PlantParams::new(k, tau, theta).unwrap();
                worst = worst.max(linear_lambda_limit(&q, &plant.nominal()).unwrap());
            }
        }
    }
    assert!(
        (worst - cdt).abs() < 2e-3,
        "vertices' limit {worst}, CDT {cdt}"
    );
}

#[test]
#[ignore = "report, run by hand"]
fn calibration_report() {
    let servo: ServoParams = match std::env::var("SERVO_JSON") {
        Ok(s) => serde_json::from_str(&s).expect("SERVO_JSON"),
        Err(_) => ServoParams::default(),
    };
    let res = run_campaign(&servo, 1).expect("campaign");
    let report = CalibrationReport::against_table2(&res).expect("report");
    println!("{}", serde_json::to_string_pretty(&report).expect("report"));
    println!("small-signal plant: {:?}", servo.small_signal_plant());
}
