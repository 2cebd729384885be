//! The identification of a record from its fitted experiments: the mean of the used ones
//! (as Table 1), or the refusal of a record with none.
//!
//! The mean is the arithmetic mean of the used experiments, its standard error
//! `sqrt(sum se_i^2) / n` (the fits' errors propagated, the experiments independent) and
//! its spread the sample standard deviation of the used experiments (0 for one). A record
//! with no usable experiment is an error ([`IdentError::NoUsableExperiments`]) that holds
//! every experiment; its text is a summary ([`refusal_summary`]): the experiments counted by
//! their set of reasons ([`reason_counts`], the counts add up to the experiments) and the
//! first [`REFUSAL_LISTED`] with their reasons.

use super::experiment_fit::{ExperimentFit, Unusable};
use super::fit::ParamStdError;
use super::noise::NoiseEstimate;
use super::{IdentError, Record};
use crate::model::{Family, Member, ModelError, PlantParams};
use serde::{Deserialize, Serialize};

/// Experiments listed one by one in [`refusal_summary`].
pub const REFUSAL_LISTED: usize = 5;

/// The experiments counted by their reasons: each distinct set of reason kinds
/// ([`Unusable::kind`], joined by "; ") with its number of experiments, most frequent
/// first (ties in the order of first appearance). The counts add up to the experiments.
pub fn reason_counts(experiments: &[ExperimentFit]) -> Vec<(String, usize)> {
    let mut counts: Vec<(String, usize)> = Vec::new();
    for e in experiments {
        let key = if e.reasons.is_empty() {
            "used".to_string()
        } else {
            e.reasons
                .iter()
                .map(Unusable::kind)
                .collect::<Vec<_>>()
                .join("; ")
        };
        match counts.iter_mut().find(|(k, _)| *k == key) {
            Some((_, n)) => *n += 1,
            None => counts.push((key, 1)),
        }
    }
    // Stable: equal counts keep their order of first appearance.
    counts.sort_by_key(|c| std::cmp::Reverse(c.1));
    counts
}

/// The text of a refused record: the number of experiments, their counts by reason
/// ([`reason_counts`]) and the first [`REFUSAL_LISTED`] experiments with their reasons,
/// one per line.
pub fn refusal_summary(file: &str, experiments: &[ExperimentFit]) -> String {
    let n = experiments.len();
    let mut s = format!("{file}: none of the {n} experiments is usable\n  experiments by reason:");
    for (key, count) in reason_counts(experiments) {
        s.push_str(&format!("\n    {count:>5}  {key}"));
    }
    let listed = n.min(REFUSAL_LISTED);
    s.push_str(&format!(
        "\n  {}:",
        if listed < n {
            format!("the first {listed}")
        } else {
            "each".to_string()
        }
    ));
    for (i, e) in experiments.iter().take(listed).enumerate() {
        s.push_str(&format!(
            "\n    experiment {} ({:.4} to {:.4} rev at {:.3} s): {}",
            i + 1,
            e.from_rev,
            e.to_rev,
            e.from_s,
            e.reason_text()
        ));
    }
    if listed < n {
        s.push_str(&format!("\n  and {} more", n - listed));
    }
    s
}

/// The arithmetic mean of the parameters of the used experiments (all of them when none
/// is marked used), checked as a plant (none at all, or a mean rounded past a bound, is not).
pub fn mean_params(fits: &[ExperimentFit]) -> Result<PlantParams, ModelError> {
    let used: Vec<&ExperimentFit> = fits.iter().filter(|f| f.used).collect();
    let chosen: Vec<&ExperimentFit> = if used.is_empty() {
        fits.iter().collect()
    } else {
        used
    };
    let n = chosen.len().max(1) as f64;
    let s = chosen.iter().fold((0.0, 0.0, 0.0), |a, f| {
        (
            a.0 + f.params.k(),
            a.1 + f.params.tau(),
            a.2 + f.params.theta(),
        )
    });
    PlantParams::new(s.0 / n, s.1 / n, s.2 / n)
}

/// The identification of one record: every experiment and the mean of the used ones.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Identification {
    /// Every experiment, used or not.
    pub experiments: Vec<ExperimentFit>,
    /// Arithmetic mean of the used experiments' parameters.
    pub mean: PlantParams,
    /// Standard error of the mean, `sqrt(sum se_i^2) / n`.
    pub mean_std_error: ParamStdError,
    /// Sample standard deviation of the used experiments (0 for one).
    pub spread: ParamStdError,
    /// How many experiments enter the mean.
    pub used: usize,
    /// The record's noise estimate.
    pub noise: NoiseEstimate,
    /// Sampling period of the record, s.
    pub sample_period_s: f64,
}

impl Identification {
    /// The used experiments as a family (one member per experiment, the `--family` format
    /// with `Family::to_csv_string`); an error where a fit's parameters leave their bounds.
    pub fn family(&self) -> Result<Family, ModelError> {
        let members = self
            .experiments
            .iter()
            .enumerate()
            .filter(|(_, e)| e.used)
            .map(|(i, e)| Member {
                label: format!(
                    "exp {} {} to {} rev at {} s",
                    i + 1,
                    e.from_rev,
                    e.to_rev,
                    e.from_s
                ),
                amplitude_rev: Some((e.to_rev - e.from_rev).abs()),
                params: e.params,
            })
            .collect();
        Family::new(members)
    }
}

/// The identification from the fitted experiments; an error when none is usable.
pub fn identification_of(
    record: &Record,
    noise: &NoiseEstimate,
    experiments: Vec<ExperimentFit>,
) -> Result<Identification, IdentError> {
    let used: Vec<&ExperimentFit> = experiments.iter().filter(|e| e.used).collect();
    let n = used.len();
    if n == 0 {
        return Err(IdentError::NoUsableExperiments {
            file: record.source.clone(),
            experiments,
        });
    }
    let nf = n as f64;
    let mean = mean_params(&experiments).map_err(IdentError::Mean)?;
    let se_sum = used.iter().fold((0.0, 0.0, 0.0), |a, e| {
        let se = e.std_error.unwrap_or(ParamStdError {
            k: 0.0,
            tau_s: 0.0,
            theta_s: 0.0,
        });
        (
            a.0 + se.k * se.k,
            a.1 + se.tau_s * se.tau_s,
            a.2 + se.theta_s * se.theta_s,
        )
    });
    let mean_std_error = ParamStdError {
        k: se_sum.0.sqrt() / nf,
        tau_s: se_sum.1.sqrt() / nf,
        theta_s: se_sum.2.sqrt() / nf,
    };
    let spread = if n < 2 {
        ParamStdError {
            k: 0.0,
            tau_s: 0.0,
            theta_s: 0.0,
        }
    } else {
        let var = used.iter().fold((0.0, 0.0, 0.0), |a, e| {
            (
                a.0 + (e.params.k() - mean.k()).powi(2),
                a.1 + (e.params.tau() - mean.tau()).powi(2),
                a.2 + (e.params.theta() - mean.theta()).powi(2),
            )
        });
        ParamStdError {
            k: (var.0 / (nf - 1.0)).sqrt(),
            tau_s: (var.1 / (nf - 1.0)).sqrt(),
            theta_s: (var.2 / (nf - 1.0)).sqrt(),
        }
    };
    let finite = mean.k().is_finite()
        && mean.tau().is_finite()
        && mean.theta().is_finite()
        && mean_std_error.is_finite()
        && spread.is_finite();
    if !finite {
        return Err(IdentError::Invalid {
            file: record.source.clone(),
            message: "the mean of the experiments is not finite".into(),
        });
    }
    Ok(Identification {
        mean,
        mean_std_error,
        spread,
        used: n,
        experiments,
        noise: *noise,
        sample_period_s: record.sample_period_s(),
    })
}
