//! The readable reports' number formats and the text forms of the core's results that the
//! subcommands (and the example `calibrate_servo`) print.

use robust_servo_core::analysis::design::LambdaMin;
use robust_servo_core::ident::CalibrationReport;

/// `x` with 4 decimals, or with 4 significant decimals in scientific form below 0.01 (a
/// family with small delays has lambda_min of a few ms).
pub fn format_4(x: f64) -> String {
    if x != 0.0 && x.abs() < 0.01 {
        format!("{x:.4e}")
    } else {
        format!("{x:.4}")
    }
}

/// lambda_min in one line: `0.2635 s (peak at w = 7.778 rad/s)`, or the reason there is none.
pub fn lambda_min_text(m: &LambdaMin) -> String {
    match *m {
        LambdaMin::Frequency {
            lambda_s,
            omega_rad_s,
        } => format!(
            "{} s (peak at w = {omega_rad_s:.3} rad/s)",
            format_4(lambda_s)
        ),
        LambdaMin::NominalLimit { lambda_s: 0.0 } => "0: robust for every lambda > 0".into(),
        LambdaMin::NominalLimit { lambda_s } => format!(
            "{} s (the nominal stability limit 2 theta0/pi)",
            format_4(lambda_s)
        ),
        LambdaMin::NoLambda { .. } => format!("none: {}", m.reason().unwrap_or_default()),
    }
}

/// The calibration report as a plain-text table: each member beside Table 2's, the RMS
/// errors, the box widths and both lambda_min.
pub fn calibration_table(report: &CalibrationReport) -> String {
    let mut s = format!(
        "{:>8} | {:>7} {:>7} {:>6} | {:>7} {:>7} {:>6} | {:>7} {:>7} {:>7}\n",
        "member", "K", "tau_s", "thet_s", "K T2", "tau T2", "th T2", "dK %", "dtau %", "dth %"
    );
    for r in &report.rows {
        s.push_str(&format!(
            "{:>8} | {:7.4} {:7.4} {:6.4} | {:7.4} {:7.4} {:6.4} | {:7.1} {:7.1} {:7.1}\n",
            r.label,
            r.simulated.k,
            r.simulated.tau,
            r.simulated.theta,
            r.reference.k,
            r.reference.tau,
            r.reference.theta,
            100.0 * r.rel_diff.k,
            100.0 * r.rel_diff.tau,
            100.0 * r.rel_diff.theta
        ));
    }
    let e = &report.rms_rel_error;
    let w = &report.box_width_ratio;
    s.push_str(&format!(
        "RMS relative error: K {:.1} %, tau {:.1} %, theta {:.1} %\n\
         box width simulated / paper: K {:.0} %, tau {:.0} %, theta {:.0} %\n",
        100.0 * e.k,
        100.0 * e.tau,
        100.0 * e.theta,
        100.0 * w.k,
        100.0 * w.tau,
        100.0 * w.theta
    ));
    let f = |v: Option<f64>| v.map_or("none".to_string(), |v| format!("{v:.4}"));
    s.push_str(&format!(
        "lambda_min disk {} s (paper family {}), CDT {} s (paper family {})\n",
        f(report.simulated_lambda_min.disk_s),
        f(report.reference_lambda_min.disk_s),
        f(report.simulated_lambda_min.cdt_s),
        f(report.reference_lambda_min.cdt_s)
    ));
    s
}
