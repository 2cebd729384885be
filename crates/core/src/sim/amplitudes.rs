//! The step amplitudes of a step-response view or of a lesson step (Fig. 7 steps 1/4, 1/2 and
//! 1 rev): 1 to [`StepAmplitudes::MAX`] values, each finite within (0, 1] rev (the servo's
//! operating space is one revolution wide). Built only valid: [`StepAmplitudes::new`], and
//! serde reads it through the same check.

use serde::{Deserialize, Serialize};

/// 1 to [`StepAmplitudes::MAX`] step amplitudes, each in (0, 1] rev, in the order given.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "Vec<f64>", into = "Vec<f64>")]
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
        if let Some(bad) = values
            .iter()
            .find(|a| !(a.is_finite() && **a > 0.0 && **a <= 1.0))
        {
            return Err(StepAmplitudesError {
                given: bad.to_string(),
            });
        }
        Ok(Self(values))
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
        let a: StepAmplitudes = serde_json::from_str("[0.5, 1]").unwrap();
        assert_eq!(serde_json::to_string(&a).unwrap(), "[0.5,1.0]");
        assert_eq!(a.largest(), 1.0);
    }
}
