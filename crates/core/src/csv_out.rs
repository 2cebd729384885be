//! The CSV the program writes (curves, t,r,u,y signals, families) goes through the csv
//! crate's writer; numbers are written in Rust's shortest round-trip form (`{}` of an f64:
//! no exponent, and parsing the text gives back the same f64), as the CLI always wrote them.

use std::fmt::Write as _;
use std::io;

/// Writes rows of numbers, reusing one text buffer for the fields.
#[derive(Debug, Default)]
pub(crate) struct FloatRow {
    text: String,
}

impl FloatRow {
    /// Writes `values` as one record.
    pub(crate) fn write<W: io::Write>(
        &mut self,
        w: &mut csv::Writer<W>,
        values: &[f64],
    ) -> Result<(), csv::Error> {
        for v in values {
            self.field(w, *v)?;
        }
        w.write_record(None::<&[u8]>)
    }

    /// Writes one number as the next field of the current record.
    pub(crate) fn field<W: io::Write>(
        &mut self,
        w: &mut csv::Writer<W>,
        v: f64,
    ) -> Result<(), csv::Error> {
        self.text.clear();
        // Formatting into a String cannot fail.
        let _ = write!(self.text, "{v}");
        w.write_field(self.text.as_bytes())
    }
}

/// The text a CSV writer function writes into memory (which cannot fail; every field is
/// UTF-8).
pub(crate) fn to_string(write: impl FnOnce(&mut Vec<u8>) -> Result<(), csv::Error>) -> String {
    let mut buf = Vec::new();
    let _ = write(&mut buf);
    String::from_utf8(buf).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use crate::analysis::{CurvePoint, Curves};
    use crate::model::{Family, Member, PlantParams};
    use crate::sim::Signals;

    /// Numbers whose text is long, tiny, huge, negative zero or not a short decimal.
    const AWKWARD: [f64; 10] = [
        0.30000000000000004,
        5e-324,
        2.2250738585072014e-308,
        1.7976931348623157e308,
        -0.0,
        1e21,
        -123456789.12345679,
        std::f64::consts::PI,
        0.0084,
        1.0,
    ];

    /// Every record of `text` as numbers, read back with the csv crate's reader.
    fn read_back(text: &str) -> (Vec<String>, Vec<Vec<f64>>) {
        let mut r = csv::Reader::from_reader(text.as_bytes());
        let header = r.headers().unwrap().iter().map(String::from).collect();
        let rows = r
            .records()
            .map(|rec| rec.unwrap().iter().map(|f| f.parse().unwrap()).collect())
            .collect();
        (header, rows)
    }

    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    #[test]
    fn signals_csv_round_trips_every_float_exactly() {
        let mut s = Signals::default();
        for (i, &v) in AWKWARD.iter().enumerate() {
            s.push(i as f64 * 0.0084, v, -v, AWKWARD[(i + 3) % AWKWARD.len()]);
        }
        let text = s.to_csv_string();
        let (header, rows) = read_back(&text);
        assert_eq!(header, ["t", "r", "u", "y"]);
        assert_eq!(rows.len(), s.len());
        let col = |c: usize| rows.iter().map(|r| r[c]).collect::<Vec<_>>();
        assert_eq!(bits(&col(0)), bits(&s.t_s));
        assert_eq!(bits(&col(1)), bits(&s.r_rev));
        assert_eq!(bits(&col(2)), bits(&s.u));
        assert_eq!(bits(&col(3)), bits(&s.y_rev));
        // The form the CLI always printed: `{}` of each number, no quotes, `\n` endings.
        let mut small = Signals::default();
        small.push(0.0, 0.5, 1.25, 0.0);
        small.push(0.0084, 0.5, -3.0e-7, 1e-3);
        assert_eq!(
            small.to_csv_string(),
            "t,r,u,y\n0,0.5,1.25,0\n0.0084,0.5,-0.0000003,0.001\n"
        );
        // A record (values within the reader's 1e9) comes back from its own reader unchanged.
        let mut rec = Signals::default();
        for i in 0..20 {
            let v = AWKWARD[i % AWKWARD.len()];
            let v = if v.abs() > 1e9 { 1.0 / 3.0 } else { v };
            rec.push(i as f64 * 0.0084, v, -v, v * 0.1);
        }
        let rec = crate::ident::Record {
            signals: rec,
            source: "x".into(),
        };
        let back = crate::ident::Record::from_csv_str(&rec.to_csv_string(), "x").unwrap();
        assert_eq!(bits(&back.signals.u), bits(&rec.signals.u));
        assert_eq!(back, rec);
    }

    #[test]
    fn curves_csv_round_trips_every_float_exactly() {
        let curves = Curves {
            lambda_s: 0.265,
            points: AWKWARD
                .iter()
                .enumerate()
                .map(|(i, &v)| CurvePoint {
                    omega_rad_s: (i + 1) as f64,
                    l_mult: v,
                    t0_abs: v * 0.5,
                    t0_l: -v,
                    rho_c: v / 3.0,
                    k_n: AWKWARD[(i + 1) % AWKWARD.len()],
                })
                .collect(),
        };
        let (header, rows) = read_back(&curves.to_csv_string());
        assert_eq!(header, ["omega", "l", "T0", "T0_l", "rho_c", "kN"]);
        assert_eq!(rows.len(), curves.points.len());
        for (row, p) in rows.iter().zip(&curves.points) {
            let want = [p.omega_rad_s, p.l_mult, p.t0_abs, p.t0_l, p.rho_c, p.k_n];
            assert_eq!(bits(row), bits(&want));
        }
    }

    #[test]
    fn family_csv_round_trips_labels_and_floats_through_the_family_reader() {
        // (The family reader trims every field, so a label's outer spaces are not kept.)
        let labels = [
            "plain",
            "a, b",
            "say \"hi\"",
            "two\nlines",
            "tab\tinside",
            "é ü",
        ];
        const AMPLITUDES: [f64; 6] = [0.30000000000000004, 5e-324, 1.0 / 3.0, 0.125, 1.0, 0.5];
        let family = Family::new(
            labels
                .iter()
                .enumerate()
                .map(|(i, l)| Member {
                    label: l.to_string(),
                    amplitude_rev: (i % 2 == 0).then_some(AMPLITUDES[i]),
                    params: PlantParams::new(
                        2.0 + AWKWARD[i].abs().min(1.0),
                        0.1 + i as f64 * 0.1,
                        0.1,
                    )
                    .unwrap(),
                })
                .collect(),
        )
        .unwrap();
        let text = family.to_csv_string();
        assert!(text.starts_with("label,amplitude_rev,K,tau,theta\nplain,0.30000000000000004,"));
        let back = Family::from_csv_str(&text, "x").unwrap();
        assert_eq!(back, family);
        for (a, b) in back.members().iter().zip(family.members()) {
            assert_eq!(a.params.k().to_bits(), b.params.k().to_bits());
        }
    }
}
