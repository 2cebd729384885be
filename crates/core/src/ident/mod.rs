//! Closed-loop identification (Section 2.1.3, Eqs. 2-5) and the identification campaign.
//!
//! [`identify`] splits a record into experiments (Section 2.1.2: each set-point change is
//! one experiment, held until steady state), fits each one, judges each fit and reports
//! the arithmetic mean of the usable ones (as Table 1). One concern a module:
//! * [`record`]: the CSV record `t,r,u,y` and its validation;
//! * [`noise`]: the record's measurement noise, estimated from the record;
//! * [`split`]: the record cut into experiments, each with its rest before the step;
//! * [`zoh`]: the exact model output of the plant under the ZOH, with a fractional delay;
//! * [`fit`]: the Levenberg-Marquardt fit of K, tau, theta (and the initial output) to one
//!   experiment, its starts and its standard errors;
//! * [`experiment_fit`]: one experiment fitted and judged (the reasons it is not used);
//! * [`mean`]: the mean of the used experiments, or the refusal of the record;
//! * [`runner`]: the whole identification, at once or a few fits per step;
//! * [`campaign`]: the paper's procedure on the simulated servo (Tables 1 and 2), in
//!   parallel ([`run_campaign`]) or in slices for a GUI frame loop ([`CampaignRunner`]);
//!   [`calibration`]: the campaign's members against Table 2.
//!
//! # Cancellation
//! [`identify_cancellable`], [`IdentifyRunner::with_cancel`] and
//! [`CampaignRunner::with_cancel`] stop at a [`CancelToken`](crate::cancel::CancelToken): it is checked before each
//! experiment's fit and, inside a fit, before each start and at every model evaluation
//! ([`fit::fit_samples_cancellable`]), so the work ends within one model evaluation (or, in
//! the campaign, one amplitude's simulation) with [`IdentError::Cancelled`].

pub mod calibration;
pub mod campaign;
pub mod experiment_fit;
pub mod fit;
pub mod mean;
pub mod noise;
pub mod record;
pub mod runner;
pub mod split;
pub mod zoh;

pub use calibration::{
    CalibrationError, CalibrationReport, CalibrationRow, LambdaMins, PerParameter,
};
pub use campaign::{
    CampaignMember, CampaignResult, CampaignRunner, campaign_amplitudes_rev, run_campaign,
    setpoint_levels,
};
pub use experiment_fit::{
    ExperimentFit, IdentifyOptions, InitialOutput, MAX_REL_STD_ERROR, RMS_NOISE_FACTOR,
    RMS_RESOLUTION_FRACTION, RMS_STEP_FRACTION, Unusable, fit_span, fit_span_cancellable,
    fit_span_with,
};
pub use fit::{ParamStdError, fit_samples};
pub use mean::{
    Identification, REFUSAL_LISTED, identification_of, mean_params, reason_counts, refusal_summary,
};
pub use noise::{MIN_THRESHOLD_REV, NoiseEstimate, THRESHOLD_SIGMAS, estimate_noise};
pub use record::Record;
pub use runner::{
    IdentifyRunner, identify, identify_cancellable, identify_with, identify_with_progress,
};
pub use split::{
    ExperimentSpan, MIN_EXPERIMENT_SAMPLES, MIN_REST_SAMPLES, REST_BAND_SIGMAS, REST_MAX_FRACTION,
    SETTLED_STEP_FRACTION, split_experiments, split_experiments_with,
};
pub use zoh::model_output;

pub(crate) use split::experiment_spans;

use crate::cancel::Cancelled;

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
    #[error(
        "{file}: no experiment to fit (no set-point change above the noise threshold \
         {threshold_rev:.3e} rev followed by at least {min} samples)",
        min = MIN_EXPERIMENT_SAMPLES
    )]
    NoExperiments { file: String, threshold_rev: f64 },
    /// Every experiment refused: the text is a summary (see [`refusal_summary`]), the
    /// experiments are all here.
    #[error("{}", refusal_summary(.file, .experiments))]
    NoUsableExperiments {
        file: String,
        experiments: Vec<ExperimentFit>,
    },
    #[error("simulation: {0}")]
    Sim(#[from] crate::sim::SimError),
    /// The identified parameters do not make a valid family (a parameter out of its bound).
    #[error("the identified members do not make a family: {0}")]
    Family(#[from] crate::model::ModelError),
    /// The mean of the used experiments' parameters is not a plant (a mean rounded past a
    /// bound).
    #[error("the mean of the used experiments is not a plant: {0}")]
    Mean(crate::model::ModelError),
    /// Stopped by its [`CancelToken`](crate::cancel::CancelToken) before it ended.
    #[error("cancelled")]
    Cancelled,
}

impl From<Cancelled> for IdentError {
    fn from(_: Cancelled) -> Self {
        IdentError::Cancelled
    }
}
