//! The sampled signals of a closed loop: t, r, u, y. One type for a simulated run
//! ([`super::run_sampled_loop`]), a step response ([`super::StepResponse`]) and a recorded
//! experiment ([`crate::ident::Record`]), and one CSV writer for all of them.

use serde::{Deserialize, Serialize};
use std::io;

/// The CSV header of [`Signals::write_csv`] (the record format `identify` reads).
pub const CSV_HEADER: [&str; 4] = ["t", "r", "u", "y"];

/// t, r, u, y sampled at the same instants (the four vectors have one length).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Signals {
    /// Sampling instants, s.
    pub t_s: Vec<f64>,
    /// Set point, rev.
    pub r_rev: Vec<f64>,
    /// Controller output (plant input), controller units (volts / `drive_gain_v_per_unit`).
    pub u: Vec<f64>,
    /// Output (disk position), rev.
    pub y_rev: Vec<f64>,
}

impl Signals {
    /// Empty signals with room for `n` samples.
    pub fn with_capacity(n: usize) -> Self {
        Self {
            t_s: Vec::with_capacity(n),
            r_rev: Vec::with_capacity(n),
            u: Vec::with_capacity(n),
            y_rev: Vec::with_capacity(n),
        }
    }

    /// Appends one sample.
    pub fn push(&mut self, t_s: f64, r_rev: f64, u: f64, y_rev: f64) {
        self.t_s.push(t_s);
        self.r_rev.push(r_rev);
        self.u.push(u);
        self.y_rev.push(y_rev);
    }

    /// Samples (the length of `t_s`).
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// Whether the four columns have one length.
    pub fn columns_agree(&self) -> bool {
        let n = self.t_s.len();
        self.r_rev.len() == n && self.u.len() == n && self.y_rev.len() == n
    }

    /// Writes CSV with the header `t,r,u,y` and one row per sample (up to the shortest
    /// column), every number in Rust's shortest round-trip form, through the csv crate's
    /// writer.
    pub fn write_csv<W: io::Write>(&self, out: W) -> Result<(), csv::Error> {
        let mut w = csv::Writer::from_writer(out);
        w.write_record(CSV_HEADER)?;
        let mut row = crate::csv_out::FloatRow::default();
        let samples = self
            .t_s
            .iter()
            .zip(&self.r_rev)
            .zip(&self.u)
            .zip(&self.y_rev);
        for (((t, r), u), y) in samples {
            row.write(&mut w, &[*t, *r, *u, *y])?;
        }
        w.flush()?;
        Ok(())
    }

    /// [`Signals::write_csv`] into a string.
    pub fn to_csv_string(&self) -> String {
        crate::csv_out::to_string(|buf| self.write_csv(buf))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn signals() -> Signals {
        let mut s = Signals::with_capacity(2);
        s.push(0.0, 0.5, 1.25, 0.0);
        s.push(0.0084, 0.5, 1.0, 1e-3);
        s
    }

    #[test]
    fn record_and_step_response_keep_their_flat_serialised_form() {
        let rec = crate::ident::Record {
            signals: signals(),
            source: "x".into(),
        };
        let v = serde_json::to_value(&rec).unwrap();
        let keys: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
        assert_eq!(keys.len(), 5, "{keys:?}");
        for k in ["t_s", "r_rev", "u", "y_rev", "source"] {
            assert!(v.get(k).is_some(), "{k} missing in {v}");
        }
        assert_eq!(v["u"][0].as_f64(), Some(1.25));
        let back: crate::ident::Record = serde_json::from_value(v).unwrap();
        assert_eq!(back, rec);
        let resp = super::super::StepResponse {
            signals: signals(),
            metrics: Default::default(),
        };
        let v = serde_json::to_value(&resp).unwrap();
        assert!(
            v.get("y_rev").is_some() && v.get("metrics").is_some() && v.get("signals").is_none()
        );
        let back: super::super::StepResponse = serde_json::from_value(v).unwrap();
        assert_eq!(back, resp);
    }

    #[test]
    fn columns_agree_and_len() {
        let mut s = signals();
        assert!(s.columns_agree() && s.len() == 2 && !s.is_empty());
        s.u.pop();
        assert!(!s.columns_agree());
        assert!(Signals::default().is_empty());
    }
}
