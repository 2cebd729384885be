//! Step-response metrics (Fig. 7) and the normalised response.
//!
//! For a response y(t) to a set-point step of amplitude r from y = 0, every metric is
//! measured against the set point r:
//! * final value y_f: the mean of y over the last 5 % of the record (at least one sample),
//!   also as the fraction y_f / r of the step;
//! * steady-state error: r - y_f (friction and backlash leave one on the servo);
//! * overshoot: 100 max(0, max_t s y(t) - |r|) / |r| with s = sgn(r), in % of the step;
//! * rise time: first time y crosses 90 % of r minus the first time it crosses 10 %
//!   (linear interpolation between samples), None if it never does;
//! * settling time: the time y enters the band r +- 2 % |r| for the last time (interpolated
//!   between samples); the response is settled only when it then stays in the band to the
//!   end of the window, i.e. its last sample is inside. Otherwise it is "not settled in the
//!   window" (None), however close its end value is to its own mean;
//! * normalised response (Fig. 7): y / y_f.

use serde::{Deserialize, Serialize};

/// Relative half-width of the settling band (a fraction of the set point).
pub const SETTLING_BAND: f64 = 0.02;

/// Metrics of one step response, against its set point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct StepMetrics {
    /// Overshoot over the set point, % of the step.
    pub overshoot_pct: f64,
    /// 10-90 % (of the set point) rise time, s; None if y never reaches 90 % of the step.
    pub rise_time_s: Option<f64>,
    /// 2 % settling time, s: when y enters r +- 2 % |r| for the last time; None when the
    /// response does not settle within the window.
    pub settling_time_s: Option<f64>,
    /// Whether y settles within 2 % of the set point inside the window (the settling time is
    /// then Some).
    #[serde(default)]
    pub settled: bool,
    /// Set point minus final value, rev.
    pub steady_state_error_rev: f64,
    /// Final value (mean of the window's last 5 %), rev.
    pub final_value_rev: f64,
    /// Final value as a fraction of the step (1 at the set point).
    #[serde(default)]
    pub final_fraction: f64,
}

impl StepMetrics {
    /// The settling time in words: "1.234 s", or "not settled in the window".
    pub fn settling_text(&self) -> String {
        match self.settling_time_s {
            Some(t) => format!("{t:.3} s"),
            None => "not settled in the window".to_string(),
        }
    }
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

/// The time where the deviation |y - r| falls to `band` between sample i (outside the band)
/// and sample i + 1 (inside), by linear interpolation of the deviation.
fn band_entry(t_s: &[f64], y: &[f64], i: usize, amplitude: f64, band: f64) -> f64 {
    let (d0, d1) = ((y[i] - amplitude).abs(), (y[i + 1] - amplitude).abs());
    let frac = (d0 - band) / (d0 - d1);
    let frac = if frac.is_finite() {
        frac.clamp(0.0, 1.0)
    } else {
        1.0
    };
    t_s[i] + frac * (t_s[i + 1] - t_s[i])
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
        settled: false,
        steady_state_error_rev: amplitude_rev - final_value,
        final_value_rev: final_value,
        final_fraction: 0.0,
    };
    if amplitude_rev == 0.0 || !amplitude_rev.is_finite() {
        return m;
    }
    m.final_fraction = final_value / amplitude_rev;
    let s = amplitude_rev.signum();
    let size = amplitude_rev.abs();
    let peak = y.iter().fold(f64::NEG_INFINITY, |a, &v| a.max(s * v));
    m.overshoot_pct = (100.0 * (peak - size) / size).max(0.0);
    let t10 = crossing(t_s, y, 0.1 * amplitude_rev, s);
    let t90 = crossing(t_s, y, 0.9 * amplitude_rev, s);
    if let (Some(a), Some(b)) = (t10, t90) {
        m.rise_time_s = Some(b - a);
    }
    let band = SETTLING_BAND * size;
    // Not-finite samples count as outside the band (the comparison is false for NaN).
    let inside = |v: f64| (v - amplitude_rev).abs() <= band;
    m.settling_time_s = match y.iter().rposition(|&v| !inside(v)) {
        None => Some(t_s[0]),
        Some(i) if i + 1 < n => Some(band_entry(t_s, y, i, amplitude_rev, band)),
        Some(_) => None,
    };
    m.settled = m.settling_time_s.is_some();
    m
}

/// y / y_f (Fig. 7); all zeros when the final value is zero or not finite.
pub fn normalise(y_rev: &[f64], final_value_rev: f64) -> Vec<f64> {
    if final_value_rev == 0.0 || !final_value_rev.is_finite() {
        return vec![0.0; y_rev.len()];
    }
    y_rev.iter().map(|v| v / final_value_rev).collect()
}
