//! Step-response metrics (Fig. 7) and the normalised response.
//!
//! For a response y(t) to a set-point step of amplitude A from y = 0:
//! * final value y_f: the mean of y over the last 5 % of the record (at least one sample);
//! * steady-state error: A - y_f (friction and backlash leave one on the servo);
//! * overshoot: 100 max(0, max_t s y(t) - s y_f) / |y_f| with s = sgn(y_f), in %;
//! * rise time: first time y crosses 90 % of y_f minus the first time it crosses 10 %
//!   (linear interpolation between samples), None if it never does;
//! * settling time: the last time y is outside the band y_f +- 2 % |y_f|, None when the
//!   response is still outside the band at the end of the record;
//! * normalised response (Fig. 7): y / y_f.

use serde::{Deserialize, Serialize};

/// Relative half-width of the settling band.
pub const SETTLING_BAND: f64 = 0.02;

/// Metrics of one step response.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct StepMetrics {
    /// Overshoot over the final value, %.
    pub overshoot_pct: f64,
    /// 10-90 % rise time, s.
    pub rise_time_s: Option<f64>,
    /// 2 % settling time, s.
    pub settling_time_s: Option<f64>,
    /// Set point minus final value, rev.
    pub steady_state_error_rev: f64,
    /// Final (steady-state) value, rev.
    pub final_value_rev: f64,
}

fn crossing(t_s: &[f64], y: &[f64], level: f64, sign: f64) -> Option<f64> {
    for i in 0..y.len() {
        if sign * y[i] >= sign * level {
            if i == 0 {
                return Some(t_s[0]);
            }
            let (y0, y1) = (y[i - 1], y[i]);
            let frac = if y1 != y0 {
                (level - y0) / (y1 - y0)
            } else {
                0.0
            };
            return Some(t_s[i - 1] + frac.clamp(0.0, 1.0) * (t_s[i] - t_s[i - 1]));
        }
    }
    None
}

/// Computes the metrics of a response to a step of `amplitude_rev` from 0.
pub fn step_metrics(t_s: &[f64], y_rev: &[f64], amplitude_rev: f64) -> StepMetrics {
    let n = y_rev.len().min(t_s.len());
    if n == 0 {
        return StepMetrics::default();
    }
    let (t_s, y) = (&t_s[..n], &y_rev[..n]);
    let tail = (n / 20).max(1);
    let final_value = y[n - tail..].iter().sum::<f64>() / tail as f64;
    let mut m = StepMetrics {
        overshoot_pct: 0.0,
        rise_time_s: None,
        settling_time_s: None,
        steady_state_error_rev: amplitude_rev - final_value,
        final_value_rev: final_value,
    };
    if final_value == 0.0 || !final_value.is_finite() {
        return m;
    }
    let s = final_value.signum();
    let peak = y.iter().fold(f64::NEG_INFINITY, |a, &v| a.max(s * v));
    m.overshoot_pct = (100.0 * (peak - s * final_value) / final_value.abs()).max(0.0);
    let t10 = crossing(t_s, y, 0.1 * final_value, s);
    let t90 = crossing(t_s, y, 0.9 * final_value, s);
    if let (Some(a), Some(b)) = (t10, t90) {
        m.rise_time_s = Some(b - a);
    }
    let band = SETTLING_BAND * final_value.abs();
    match y.iter().rposition(|&v| (v - final_value).abs() > band) {
        None => m.settling_time_s = Some(t_s[0]),
        Some(i) if i + 1 < n => m.settling_time_s = Some(t_s[i + 1]),
        Some(_) => m.settling_time_s = None,
    }
    m
}

/// y / y_f (Fig. 7); all zeros when the final value is zero or not finite.
pub fn normalise(y_rev: &[f64], final_value_rev: f64) -> Vec<f64> {
    if final_value_rev == 0.0 || !final_value_rev.is_finite() {
        return vec![0.0; y_rev.len()];
    }
    y_rev.iter().map(|v| v / final_value_rev).collect()
}
