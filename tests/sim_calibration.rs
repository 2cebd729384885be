//! Calibration report: runs the paper's campaign on the default servo and prints the
//! family next to Table 2 (`cargo test --release --test sim_calibration -- --ignored
//! --nocapture`). Parameter overrides can be given as JSON in SERVO_JSON.

use robust_servo::ident::run_campaign;
use robust_servo::model::Family;
use robust_servo::sim::ServoParams;

#[test]
#[ignore = "report, run by hand"]
fn calibration_report() {
    let servo: ServoParams = match std::env::var("SERVO_JSON") {
        Ok(s) => serde_json::from_str(&s).expect("SERVO_JSON"),
        Err(_) => ServoParams::default(),
    };
    println!("small-signal plant: {:?}", servo.small_signal_plant());
    let t0 = std::time::Instant::now();
    let res = run_campaign(&servo, 1).expect("campaign");
    println!("campaign: {:.3} s", t0.elapsed().as_secs_f64());
    let t2 = Family::table2();
    println!("amp     K      tau     theta   | Table2 K  tau  theta | n  max rms");
    for (m, t) in res.members.iter().zip(&t2.members) {
        let rms = m
            .identification
            .experiments
            .iter()
            .map(|e| e.rms_rev)
            .fold(0.0, f64::max);
        println!(
            "{:5.3} {:6.4} {:6.4} {:6.4} | {:6.4} {:6.4} {:6.4} | {} {:.4}",
            m.amplitude_rev,
            m.params.k,
            m.params.tau,
            m.params.theta,
            t.params.k,
            t.params.tau,
            t.params.theta,
            m.identification.experiments.len(),
            rms
        );
    }
    println!("nominal {:?}", res.nominal);
    for m in res.members.iter().take(2) {
        for e in &m.identification.experiments {
            println!(
                "  {} -> {}: K {:.4} tau {:.4} theta {:.4} rms {:.5} {}",
                e.from_rev,
                e.to_rev,
                e.params.k,
                e.params.tau,
                e.params.theta,
                e.rms_rev,
                e.termination
            );
        }
    }
}
