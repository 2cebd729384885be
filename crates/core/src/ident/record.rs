//! A recorded closed-loop experiment: CSV with the header `t,r,u,y` (seconds, set point in
//! rev, controller output, measured output in rev), uniformly sampled.
//!
//! Validation: the four columns present (any order, case-insensitive, extra columns
//! ignored), every value a finite number of magnitude at most [`MAX_ABS_VALUE`] (larger
//! ones overflow the fit's sums of squares and differences), time strictly increasing, every step within
//! [`UNIFORM_TOLERANCE`] of the mean step, at least [`MIN_SAMPLES`] samples. Errors name the
//! file, the line (1-based, the header is line 1) and the field.

use super::IdentError;
use crate::model::{CsvInputError, LineCounter, csv_reader, read_input_file, strip_bom};
use crate::sim::Signals;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Fewest samples of a record.
pub const MIN_SAMPLES: usize = 10;
/// Largest magnitude of any value (s, rev, controller units).
pub const MAX_ABS_VALUE: f64 = 1e9;
/// Largest relative deviation of a time step from the mean step.
pub const UNIFORM_TOLERANCE: f64 = 0.01;

/// A uniformly sampled record of t, r, u, y.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Record {
    /// t (s), r (rev), u (controller units), y (rev); fields `t_s`, `r_rev`, `u`, `y_rev` of
    /// the serialised form.
    #[serde(flatten)]
    pub signals: Signals,
    /// Where the record came from (for messages).
    pub source: String,
}

impl Record {
    /// Builds and validates a record from columns.
    pub fn new(
        t_s: Vec<f64>,
        r_rev: Vec<f64>,
        u: Vec<f64>,
        y_rev: Vec<f64>,
        source: &str,
    ) -> Result<Self, IdentError> {
        Self::from_signals(
            Signals {
                t_s,
                r_rev,
                u,
                y_rev,
            },
            source,
        )
    }

    /// Builds and validates a record from signals (e.g. a simulated run).
    pub fn from_signals(signals: Signals, source: &str) -> Result<Self, IdentError> {
        if !signals.columns_agree() {
            return Err(IdentError::Invalid {
                file: source.into(),
                message: "columns t, r, u, y have different lengths".into(),
            });
        }
        let n = signals.len();
        let rec = Self {
            signals,
            source: source.into(),
        };
        let s = &rec.signals;
        // Line numbers as in a CSV: data row i is on line i + 2.
        for i in 0..n {
            for (field, v) in [
                ("t", s.t_s[i]),
                ("r", s.r_rev[i]),
                ("u", s.u[i]),
                ("y", s.y_rev[i]),
            ] {
                if !v.is_finite() {
                    return Err(CsvInputError::field(
                        source,
                        i as u64 + 2,
                        field,
                        format!("{v} is not finite"),
                    )
                    .into());
                }
                if v.abs() > MAX_ABS_VALUE {
                    return Err(CsvInputError::field(
                        source,
                        i as u64 + 2,
                        field,
                        format!("{v} is out of range (|value| <= {MAX_ABS_VALUE:e})"),
                    )
                    .into());
                }
            }
        }
        rec.validate_time(&|i| i as u64 + 2)?;
        Ok(rec)
    }

    /// Parses a CSV text; `source` names it in error messages.
    pub fn from_csv_str(text: &str, source: &str) -> Result<Self, IdentError> {
        let file = source.to_string();
        let text = strip_bom(text);
        if text.trim().is_empty() {
            return Err(IdentError::Invalid {
                file,
                message: "the record is empty (expected a header t,r,u,y and samples)".into(),
            });
        }
        let mut reader = csv_reader(text);
        let headers = reader.headers().map_err(|e| csv_error(&file, &e))?.clone();
        let col = |name: &str| headers.iter().position(|h| h.eq_ignore_ascii_case(name));
        let mut idx = [0usize; 4];
        for (slot, name) in idx.iter_mut().zip(["t", "r", "u", "y"]) {
            *slot = col(name).ok_or_else(|| IdentError::MissingColumn {
                file: file.clone(),
                column: name.into(),
                found: headers.iter().collect::<Vec<_>>().join(","),
            })?;
        }
        let mut cols: [Vec<f64>; 4] = Default::default();
        // The file line of each sample (blank lines skipped), for the time checks' messages.
        let mut sample_lines = Vec::new();
        let mut lines = LineCounter::new(text);
        for record in reader.records() {
            let record = record.map_err(|e| csv_error(&file, &e))?;
            let line = lines.line_of(&record);
            if record.iter().all(|f| f.is_empty()) {
                continue;
            }
            sample_lines.push(line);
            for (c, (&i, name)) in idx.iter().zip(["t", "r", "u", "y"]).enumerate() {
                let raw = record.get(i).unwrap_or("");
                let bad = |message: String| CsvInputError::field(&file, line, name, message);
                let v: f64 = raw
                    .parse()
                    .map_err(|_| bad(format!("`{raw}` is not a number")))?;
                if !v.is_finite() {
                    return Err(bad(format!("`{raw}` is not finite")).into());
                }
                if v.abs() > MAX_ABS_VALUE {
                    return Err(bad(format!(
                        "`{raw}` is out of range (|value| <= {MAX_ABS_VALUE:e})"
                    ))
                    .into());
                }
                cols[c].push(v);
            }
        }
        let [t_s, r_rev, u, y_rev] = cols;
        let rec = Self {
            signals: Signals {
                t_s,
                r_rev,
                u,
                y_rev,
            },
            source: file,
        };
        rec.validate_time(&|i| sample_lines[i])?;
        Ok(rec)
    }

    /// Reads a CSV file.
    pub fn from_csv_path(path: &Path) -> Result<Self, IdentError> {
        let (text, file) = read_input_file(path)?;
        Self::from_csv_str(&text, &file)
    }

    /// Writes the record as CSV with the header t,r,u,y ([`Signals::write_csv`]).
    pub fn to_csv_string(&self) -> String {
        self.signals.to_csv_string()
    }

    pub fn len(&self) -> usize {
        self.signals.len()
    }

    pub fn is_empty(&self) -> bool {
        self.signals.is_empty()
    }

    /// The mean sampling period, s.
    pub fn sample_period_s(&self) -> f64 {
        let n = self.len();
        if n < 2 {
            f64::NAN
        } else {
            (self.signals.t_s[n - 1] - self.signals.t_s[0]) / (n - 1) as f64
        }
    }

    fn validate_time(&self, line: &dyn Fn(usize) -> u64) -> Result<(), IdentError> {
        let n = self.len();
        if n < MIN_SAMPLES {
            return Err(IdentError::TooShort {
                file: self.source.clone(),
                samples: n,
                min: MIN_SAMPLES,
            });
        }
        let t_s = &self.signals.t_s;
        for i in 1..n {
            if t_s[i] <= t_s[i - 1] {
                return Err(CsvInputError::field(
                    &self.source,
                    line(i),
                    "t",
                    format!(
                        "time {} does not increase (previous {})",
                        t_s[i],
                        t_s[i - 1]
                    ),
                )
                .into());
            }
        }
        let dt = self.sample_period_s();
        for i in 1..n {
            let step = t_s[i] - t_s[i - 1];
            if (step - dt).abs() > UNIFORM_TOLERANCE * dt {
                return Err(CsvInputError::field(
                    &self.source,
                    line(i),
                    "t",
                    format!(
                        "non-uniform sampling: step {step} s differs from the mean {dt} s by more than {} %",
                        UNIFORM_TOLERANCE * 100.0
                    ),
                )
                .into());
            }
        }
        Ok(())
    }
}

fn csv_error(file: &str, e: &csv::Error) -> IdentError {
    CsvInputError::from_csv(file, e).into()
}
