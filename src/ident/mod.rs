//! Closed-loop identification (Section 2.1.3, Eqs. 2-5) and the identification campaign.
//!
//! * [`record`]: the CSV record `t,r,u,y` and its validation.
//! * [`fit`]: the exact ZOH model output with a fractional delay and the
//!   Levenberg-Marquardt fit of K, tau, theta to one experiment.
//! * [`campaign`]: the paper's procedure on the simulated servo (Tables 1 and 2), in
//!   parallel ([`run_campaign`]) or in slices for a GUI frame loop ([`CampaignRunner`]).
//!
//! [`identify`] splits a record at each set-point change into experiments (Section 2.1.2:
//! each set-point change is one experiment, held until steady state), fits each one and
//! reports their arithmetic mean (as Table 1).

pub mod campaign;
pub mod fit;
pub mod record;

pub use campaign::{
    CampaignMember, CampaignResult, CampaignRunner, campaign_amplitudes_rev, run_campaign,
    setpoint_levels,
};
pub use fit::{ExperimentFit, fit_samples, model_output};
pub use record::Record;

use crate::model::PlantParams;
use serde::{Deserialize, Serialize};

/// Fewest samples of one experiment; shorter segments are skipped.
pub const MIN_EXPERIMENT_SAMPLES: usize = 20;

/// Errors of the identification.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum IdentError {
    /// Reading the file, the CSV syntax, a bad field (as for families).
    #[error(transparent)]
    Input(#[from] crate::model::CsvInputError),
    #[error("{file}: the header lacks the column `{column}` (found `{found}`, expected t,r,u,y)")]
    MissingColumn {
        file: String,
        column: String,
        found: String,
    },
    #[error("{file}: {samples} samples, at least {min} needed")]
    TooShort {
        file: String,
        samples: usize,
        min: usize,
    },
    #[error("{file}: {message}")]
    Invalid { file: String, message: String },
    #[error("{file}: no experiment to fit (no set-point change followed by at least {min} samples)", min = MIN_EXPERIMENT_SAMPLES)]
    NoExperiments { file: String },
    #[error("{file}: the fit of the experiment from {from_s} s failed")]
    FitFailed { file: String, from_s: f64 },
    #[error("simulation: {0}")]
    Sim(#[from] crate::sim::SimError),
}

/// One experiment of a record: samples [start, end) after a set-point change.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ExperimentSpan {
    pub start: usize,
    pub end: usize,
    pub from_rev: f64,
    pub to_rev: f64,
}

/// The identification of one record: every experiment and their mean (Table 1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Identification {
    pub experiments: Vec<ExperimentFit>,
    /// Arithmetic mean of the experiments' parameters.
    pub mean: PlantParams,
    /// Sampling period of the record, s.
    pub sample_period_s: f64,
}

/// Splits a record at each set-point change. A segment is an experiment when its set point
/// differs from the previous one (the first segment: from the initial output) by more than
/// 1e-9 rev and it has at least [`MIN_EXPERIMENT_SAMPLES`] samples.
pub fn split_experiments(record: &Record) -> Vec<ExperimentSpan> {
    let n = record.len();
    let mut spans = Vec::new();
    let mut start = 0;
    let mut from = record.y_rev.first().copied().unwrap_or(0.0);
    for i in 1..=n {
        if i == n || record.r_rev[i] != record.r_rev[i - 1] {
            let to = record.r_rev[start];
            if (to - from).abs() > 1e-9 && i - start >= MIN_EXPERIMENT_SAMPLES {
                spans.push(ExperimentSpan {
                    start,
                    end: i,
                    from_rev: from,
                    to_rev: to,
                });
            }
            from = to;
            start = i;
        }
    }
    spans
}

/// Fits one experiment span of a record.
pub fn fit_span(record: &Record, span: &ExperimentSpan) -> Result<ExperimentFit, IdentError> {
    let t_s = record.sample_period_s();
    let u = &record.u[span.start..span.end];
    let y = &record.y_rev[span.start..span.end];
    let raw = fit_samples(u, y, t_s).ok_or_else(|| IdentError::FitFailed {
        file: record.source.clone(),
        from_s: record.t_s[span.start],
    })?;
    let mut y_model = Vec::with_capacity(u.len());
    model_output(&raw.params, u, y[0], t_s, &mut y_model);
    Ok(ExperimentFit {
        from_rev: span.from_rev,
        to_rev: span.to_rev,
        from_s: record.t_s[span.start],
        to_s: record.t_s[span.end - 1],
        params: raw.params,
        rms_rev: raw.rms_rev,
        termination: raw.termination,
        converged: raw.converged,
        evaluations: raw.evaluations,
        t_s: record.t_s[span.start..span.end].to_vec(),
        y_model,
    })
}

/// The arithmetic mean of the fitted parameters.
pub fn mean_params(fits: &[ExperimentFit]) -> PlantParams {
    let n = fits.len().max(1) as f64;
    let s = fits.iter().fold((0.0, 0.0, 0.0), |a, f| {
        (a.0 + f.params.k, a.1 + f.params.tau, a.2 + f.params.theta)
    });
    PlantParams::new(s.0 / n, s.1 / n, s.2 / n)
}

/// Identifies a record: splits it into experiments, fits each (in parallel on native) and
/// averages them.
pub fn identify(record: &Record) -> Result<Identification, IdentError> {
    let spans = experiment_spans(record)?;
    #[cfg(not(target_arch = "wasm32"))]
    let fits: Result<Vec<_>, _> = {
        use rayon::prelude::*;
        spans.par_iter().map(|s| fit_span(record, s)).collect()
    };
    #[cfg(target_arch = "wasm32")]
    let fits: Result<Vec<_>, _> = spans.iter().map(|s| fit_span(record, s)).collect();
    Ok(identification_of(record, fits?))
}

/// The experiments of a record, or the error that it has none.
fn experiment_spans(record: &Record) -> Result<Vec<ExperimentSpan>, IdentError> {
    let spans = split_experiments(record);
    if spans.is_empty() {
        return Err(IdentError::NoExperiments {
            file: record.source.clone(),
        });
    }
    Ok(spans)
}

fn identification_of(record: &Record, experiments: Vec<ExperimentFit>) -> Identification {
    Identification {
        mean: mean_params(&experiments),
        experiments,
        sample_period_s: record.sample_period_s(),
    }
}

/// [`identify`] in slices of work, one experiment's fit per [`IdentifyRunner::step`]: the
/// browser build (no threads) spreads a record's fits over frames with it. Gives the same
/// result as [`identify`].
pub struct IdentifyRunner {
    record: Record,
    spans: Vec<ExperimentSpan>,
    fits: Vec<ExperimentFit>,
    outcome: Option<Result<Identification, IdentError>>,
    finished: bool,
}

impl IdentifyRunner {
    pub fn new(record: Record) -> Self {
        let (spans, outcome) = match experiment_spans(&record) {
            Ok(spans) => (spans, None),
            Err(e) => (Vec::new(), Some(Err(e))),
        };
        Self {
            record,
            spans,
            fits: Vec::new(),
            finished: outcome.is_some(),
            outcome,
        }
    }

    /// Fits the next experiment; returns the progress in [0, 1].
    pub fn step(&mut self) -> f64 {
        if !self.finished {
            let span = self.spans[self.fits.len()];
            match fit_span(&self.record, &span) {
                Ok(fit) => {
                    self.fits.push(fit);
                    if self.fits.len() == self.spans.len() {
                        let fits = std::mem::take(&mut self.fits);
                        self.outcome = Some(Ok(identification_of(&self.record, fits)));
                    }
                }
                Err(e) => self.outcome = Some(Err(e)),
            }
            self.finished = self.outcome.is_some();
        }
        self.progress()
    }

    /// The share of the experiments fitted (1 once done, also after an error).
    pub fn progress(&self) -> f64 {
        if self.finished {
            1.0
        } else {
            self.fits.len() as f64 / self.spans.len() as f64
        }
    }

    pub fn is_done(&self) -> bool {
        self.finished
    }

    /// The result, once done (taken: None afterwards).
    pub fn take_result(&mut self) -> Option<Result<Identification, IdentError>> {
        self.outcome.take()
    }
}
