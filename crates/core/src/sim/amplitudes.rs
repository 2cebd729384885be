//! The step amplitudes of a step-response view or of a lesson step (Fig. 7 steps 1/4, 1/2 and
//! 1 rev): 1 to [`StepAmplitudes::MAX`] values, each finite within (0, 1] rev (the servo's
//! operating space is one revolution wide). Built only valid: [`StepAmplitudes::new`], and
//! serde reads it through the same check, each value as it is read, so that serde_json places a
//! refusal at the value at fault (a list's length at its closing bracket).

use serde::de::{self, Deserializer, SeqAccess, Visitor};
use serde::{Deserialize, Serialize};

/// 1 to [`StepAmplitudes::MAX`] step amplitudes, each in (0, 1] rev, in the order given.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(into = "Vec<f64>")]
pub struct StepAmplitudes(Vec<f64>);

/// Why a list of amplitudes is not [`StepAmplitudes`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("step amplitudes: 1 to {max} values in (0, 1] rev, not {given}", max = StepAmplitudes::MAX)]
pub struct StepAmplitudesError {
    /// The list as given, in words ("5 values", "1.5").
    pub given: String,
}

impl StepAmplitudes {
    /// Most amplitudes (the step view's colours and key).
    pub const MAX: usize = 4;

    /// `values`, checked.
    pub fn new(values: Vec<f64>) -> Result<Self, StepAmplitudesError> {
        if values.is_empty() || values.len() > Self::MAX {
            return Err(StepAmplitudesError {
                given: format!("{} values", values.len()),
            });
        }
        for &a in &values {
            Self::check_one(a)?;
        }
        Ok(Self(values))
    }

    /// One amplitude: finite, in (0, 1] rev.
    fn check_one(a: f64) -> Result<(), StepAmplitudesError> {
        if a.is_finite() && a > 0.0 && a <= 1.0 {
            Ok(())
        } else {
            Err(StepAmplitudesError {
                given: a.to_string(),
            })
        }
    }

    /// The amplitudes of Fig. 7: 1/4, 1/2 and 1 rev.
    pub fn fig7() -> Self {
        Self(super::limit::FIG7_AMPLITUDES_REV.to_vec())
    }

    /// The largest amplitude, rev.
    pub fn largest(&self) -> f64 {
        self.0.iter().copied().fold(0.0, f64::max)
    }
}

impl std::ops::Deref for StepAmplitudes {
    type Target = [f64];

    fn deref(&self) -> &[f64] {
        &self.0
    }
}

impl<'de> Deserialize<'de> for StepAmplitudes {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Amplitudes;
        impl<'de> Visitor<'de> for Amplitudes {
            type Value = StepAmplitudes;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                write!(
                    f,
                    "a list of 1 to {} step amplitudes in (0, 1] rev",
                    StepAmplitudes::MAX
                )
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<StepAmplitudes, A::Error> {
                let mut values = Vec::new();
                while let Some(Amplitude(a)) = seq.next_element()? {
                    values.push(a);
                    if values.len() > StepAmplitudes::MAX {
                        return Err(de::Error::custom(StepAmplitudesError {
                            given: format!("more than {} values", StepAmplitudes::MAX),
                        }));
                    }
                }
                StepAmplitudes::new(values).map_err(de::Error::custom)
            }
        }
        d.deserialize_seq(Amplitudes)
    }
}

/// One amplitude, checked inside serde's visit of the number, where serde_json's position
/// is the number's own (a check after the visit gets the next token's).
struct Amplitude(f64);

impl<'de> Deserialize<'de> for Amplitude {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Number;
        impl Visitor<'_> for Number {
            type Value = Amplitude;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a step amplitude in (0, 1] rev")
            }
            fn visit_f64<E: de::Error>(self, a: f64) -> Result<Amplitude, E> {
                StepAmplitudes::check_one(a).map_err(E::custom)?;
                Ok(Amplitude(a))
            }
            fn visit_u64<E: de::Error>(self, a: u64) -> Result<Amplitude, E> {
                self.visit_f64(a as f64)
            }
            fn visit_i64<E: de::Error>(self, a: i64) -> Result<Amplitude, E> {
                self.visit_f64(a as f64)
            }
        }
        d.deserialize_f64(Number)
    }
}

impl TryFrom<Vec<f64>> for StepAmplitudes {
    type Error = StepAmplitudesError;

    fn try_from(values: Vec<f64>) -> Result<Self, StepAmplitudesError> {
        Self::new(values)
    }
}

impl From<StepAmplitudes> for Vec<f64> {
    fn from(a: StepAmplitudes) -> Vec<f64> {
        a.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_one_to_four_amplitudes_in_the_operating_space() {
        assert_eq!(&*StepAmplitudes::fig7(), &[0.25, 0.5, 1.0]);
        assert!(StepAmplitudes::new(vec![1.0]).is_ok());
        assert!(StepAmplitudes::new(vec![0.1, 0.2, 0.3, 0.4]).is_ok());
        for bad in [
            vec![],
            vec![0.1, 0.2, 0.3, 0.4, 0.5],
            vec![0.0],
            vec![1.0 + 1e-12],
            vec![0.5, f64::NAN],
            vec![-0.25],
        ] {
            assert!(StepAmplitudes::new(bad.clone()).is_err(), "{bad:?}");
        }
        let e = serde_json::from_str::<StepAmplitudes>("[0.5, 2]").unwrap_err();
        assert!(e.to_string().contains("(0, 1] rev, not 2"), "{e}");
        // Each refusal at the value at fault: the bad amplitude's line, the list's end.
        let e = serde_json::from_str::<StepAmplitudes>("[\n 0.5,\n 2,\n 0.25\n]").unwrap_err();
        assert_eq!(e.line(), 3, "{e}");
        let e = serde_json::from_str::<StepAmplitudes>("[\n]").unwrap_err();
        assert!(
            e.to_string().contains("not 0 values") && e.line() == 2,
            "{e}"
        );
        let e =
            serde_json::from_str::<StepAmplitudes>("[0.1, 0.2, 0.3, 0.4,\n 0.5, 0.6]").unwrap_err();
        assert!(
            e.to_string().contains("not more than 4 values") && e.line() == 2,
            "{e}"
        );
        let a: StepAmplitudes = serde_json::from_str("[0.5, 1]").unwrap();
        assert_eq!(serde_json::to_string(&a).unwrap(), "[0.5,1.0]");
        assert_eq!(a.largest(), 1.0);
    }
}
