//! One experiment fitted ([`super::fit`]) and the fit judged: whether it enters the mean,
//! and why not ([`Unusable`]).
//!
//! # Initial output
//! Each experiment's initial output ([`InitialOutput`], reported as `initial_output`):
//! * `first_sample` where the record's noise is below one quantisation step
//!   ([`NoiseEstimate::below_quantum`](super::NoiseEstimate::below_quantum): a simulation
//!   without noise, as the campaign's);
//! * else `rest_mean` where the previous hold settled and ends in a rest (the experiment's
//!   [`ExperimentSpan::rest`], see [`super::split`]): its mean anchors the model
//!   (`rest_samples` of them);
//! * else `fitted` (the record starts with the step, the previous hold is short or not
//!   settled): a free parameter of the fit. See `fit`'s "Initial state".
//!
//! # Quality of each fit
//! Every experiment is fitted ([`fit`]) and used in the mean unless one of the
//! [`Unusable`] reasons applies:
//! * the solver did not report convergence;
//! * a parameter on a face of the fit's box ([`fit::FitBounds`]): K or tau on either, theta
//!   on its upper one ([`Unusable::AtBound`]) or on its lower one, theta -> 0
//!   ([`Unusable::DelayAtZero`]). A point on a face is no minimum of the residual: the box,
//!   not the record, sets the value, and the standard error of a parameter there (theta
//!   `se(ln theta)`, which vanishes with theta) describes no measurement;
//! * no standard error (`J^T J` singular: the input does not excite the plant), or a
//!   standard error above half of K or tau ([`MAX_REL_STD_ERROR`]), or above
//!   `max(theta / 2, T)` for theta;
//! * the output had not settled before the next change, or had not settled before the
//!   step (the experiment did not start at rest; "settled" as [`super::split`] says);
//! * the residual rms above `max(3 sigma, 0.05 |step|)`: three times the noise, or 5 % of
//!   the step for the model mismatch of a real (nonlinear) servo
//!   ([`Unusable::ResidualTooLarge`]);
//! * else the residual rms above `max(3 sigma, 1e-5 |step|)`
//!   ([`Unusable::ResidualAboveNoise`]): far above the noise, so the model does not explain
//!   the record (a right model leaves the noise, rms about sigma; `1e-5 |step|` is the
//!   resolution of a fit to a record without measurable noise, where sigma is rounding).
//!
//! The face and the noise reasons are the **poor fits** ([`Unusable::is_poor_fit`]): the
//! [`IdentifyOptions`] that waive them (the CLI's `--accept-poor-fits` waives both) let
//! such an experiment into the mean, the waived reasons listed in
//! [`ExperimentFit::accepted`] and reported as accepted by that option.

use super::fit::{self, AtBound, ParamStdError};
use super::split::ExperimentSpan;
use super::{IdentError, Record};
use crate::cancel::CancelToken;
use crate::model::{Param, PlantParams};
use serde::{Deserialize, Serialize};

/// Residual rms limit: this many noise standard deviations ...
pub const RMS_NOISE_FACTOR: f64 = 3.0;
/// ... or this share of the step, whichever is larger.
pub const RMS_STEP_FRACTION: f64 = 0.05;
/// Residual rms far above the noise: above `RMS_NOISE_FACTOR sigma` and this share of the
/// step (the resolution of a fit to a record without measurable noise).
pub const RMS_RESOLUTION_FRACTION: f64 = 1e-5;
/// Largest relative standard error of K and tau in a used experiment.
pub const MAX_REL_STD_ERROR: f64 = 0.5;

/// Why an experiment is left out of the mean.
#[derive(Debug, thiserror::Error, Clone, PartialEq, Serialize, Deserialize)]
pub enum Unusable {
    #[error("the fit failed (no finite residuals)")]
    FitFailed,
    #[error("not converged ({termination})")]
    NotConverged { termination: String },
    #[error(
        "{param} at its {} bound {bound:.4e}: the fit's box, not the record, sets its value \
         and standard error",
        side(.upper)
    )]
    AtBound {
        param: Param,
        bound: f64,
        upper: bool,
    },
    #[error(
        "theta at its lower bound {bound_s:.1e} s: the fit found no delay (a delay traded for \
         tau, or a plant without a measurable one); theta and its standard error are not \
         measured"
    )]
    DelayAtZero { bound_s: f64 },
    #[error("not identifiable from this input (J^T J singular)")]
    NotIdentifiable,
    #[error("{param} poorly determined (std error {std_error:.3e} against {value:.3e})")]
    PoorlyDetermined {
        param: Param,
        value: f64,
        std_error: f64,
    },
    #[error("the output had not settled before the next set-point change")]
    NotSettled,
    #[error("did not start at rest (the output had not settled before the step)")]
    NotAtRest,
    #[error(
        "residual rms {rms_rev:.3e} rev above the limit {limit_rev:.3e} rev (noise {noise_rev:.3e} rev)"
    )]
    ResidualTooLarge {
        rms_rev: f64,
        limit_rev: f64,
        noise_rev: f64,
    },
    #[error(
        "residual rms {rms_rev:.3e} rev is {:.3e} times the noise {noise_rev:.3e} rev, above \
         the limit {limit_rev:.3e} rev: the model does not explain the record to its noise",
        .rms_rev / .noise_rev
    )]
    ResidualAboveNoise {
        rms_rev: f64,
        limit_rev: f64,
        noise_rev: f64,
    },
}

impl Unusable {
    /// Whether the reason is a poor fit ([`IdentifyOptions`] can waive it): a parameter on a
    /// face of the fit's box (theta -> 0 included) or a residual far above the record's noise.
    pub fn is_poor_fit(&self) -> bool {
        self.is_at_bound() || matches!(self, Self::ResidualAboveNoise { .. })
    }

    /// Whether the reason is a parameter on a face of the fit's box (theta -> 0 included).
    pub fn is_at_bound(&self) -> bool {
        matches!(self, Self::AtBound { .. } | Self::DelayAtZero { .. })
    }

    /// The reason without its numbers, for counting experiments by reason.
    pub fn kind(&self) -> String {
        match self {
            Self::FitFailed => "the fit failed".into(),
            Self::NotConverged { .. } => "not converged".into(),
            Self::AtBound { param, upper, .. } => format!("{param} at its {} bound", side(upper)),
            Self::DelayAtZero { .. } => "theta at its lower bound (no delay)".into(),
            Self::NotIdentifiable => "not identifiable".into(),
            Self::PoorlyDetermined { param, .. } => format!("{param} poorly determined"),
            Self::NotSettled => "not settled".into(),
            Self::NotAtRest => "did not start at rest".into(),
            Self::ResidualTooLarge { .. } => "residual above the limit".into(),
            Self::ResidualAboveNoise { .. } => "residual far above the noise".into(),
        }
    }
}

/// Options of the identification: which poor fits ([`Unusable::is_poor_fit`]) are used
/// anyway. Each such fit lists the waived reasons in [`ExperimentFit::accepted`]. The
/// default refuses them all.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct IdentifyOptions {
    /// Use fits that end on a face of the fit's box (theta -> 0 included).
    pub accept_at_bound: bool,
    /// Use fits whose residual is far above the record's noise (a model mismatch the user
    /// expects, e.g. of a nonlinear servo; the campaign's, see [`campaign`]).
    pub accept_above_noise: bool,
}

impl IdentifyOptions {
    /// Every poor fit used (the CLI's `--accept-poor-fits`).
    pub const ACCEPT_POOR_FITS: Self = Self {
        accept_at_bound: true,
        accept_above_noise: true,
    };

    /// Whether `reason` is waived.
    pub fn waives(&self, reason: &Unusable) -> bool {
        if reason.is_at_bound() {
            self.accept_at_bound
        } else {
            self.accept_above_noise && matches!(reason, Unusable::ResidualAboveNoise { .. })
        }
    }
}

fn side(upper: &bool) -> &'static str {
    if *upper { "upper" } else { "lower" }
}

/// Fits one experiment span of a record and judges the fit (see the module docs), poor fits
/// refused ([`IdentifyOptions::default`]). A failed fit is an experiment that is not used,
/// not an error.
pub fn fit_span(record: &Record, span: &ExperimentSpan) -> Result<ExperimentFit, IdentError> {
    fit_span_with(record, span, &IdentifyOptions::default())
}

/// [`fit_span`] with options: the poor-fit reasons the options waive are moved to
/// [`ExperimentFit::accepted`] and do not keep the experiment out of the mean.
pub fn fit_span_with(
    record: &Record,
    span: &ExperimentSpan,
    options: &IdentifyOptions,
) -> Result<ExperimentFit, IdentError> {
    fit_span_cancellable(record, span, options, &CancelToken::new())
}

/// [`fit_span_with`] that stops once `cancel` is cancelled ([`IdentError::Cancelled`]; the
/// fit itself checks it at every model evaluation, [`fit::fit_samples_cancellable`]).
pub fn fit_span_cancellable(
    record: &Record,
    span: &ExperimentSpan,
    options: &IdentifyOptions,
    cancel: &CancelToken,
) -> Result<ExperimentFit, IdentError> {
    cancel.check()?;
    let sample_period_s = record.sample_period_s();
    let (s, e) = (span.start, span.end);
    if !(s < e && e <= record.len()) {
        return Err(IdentError::Invalid {
            file: record.source.clone(),
            message: format!("experiment span {s}..{e} outside the record"),
        });
    }
    let u = &record.signals.u[s..e];
    let y = &record.signals.y_rev[s..e];
    let sigma = span.noise.sigma_rev;
    let step = span.to_rev - span.from_rev;
    // The initial output (see `fit`'s "Initial state"): a record whose noise is below one
    // quantisation step pins it to the first sample, from rest (no input history); else
    // the rest's mean anchors the model run over the recorded input before the step (as
    // long as the experiment, at least the rest), or, without a rest, it is fitted.
    let (initial_output, anchor, rest_samples) = match span.rest {
        _ if span.noise.below_quantum() => (
            InitialOutput::FirstSample,
            Some(fit::Anchor {
                value: y[0],
                samples: 0,
            }),
            0,
        ),
        Some((value, n)) if n <= s => (
            InitialOutput::RestMean,
            Some(fit::Anchor { value, samples: n }),
            n,
        ),
        _ => (InitialOutput::Fitted, None, 0),
    };
    let u_before = if initial_output == InitialOutput::FirstSample {
        &record.signals.u[s..s]
    } else {
        &record.signals.u[s.saturating_sub((e - s).max(rest_samples))..s]
    };
    let mut reasons = Vec::new();
    let raw = fit::fit_samples_cancellable(u_before, u, y, sample_period_s, anchor, cancel);
    cancel.check()?;
    let (params, offset_rev, std_error, rms_rev, termination, converged, at_bound, evals, y_model) =
        match raw {
            Some(r) => (
                r.params,
                r.offset_rev,
                r.std_error,
                r.rms_rev,
                r.termination,
                r.converged,
                r.at_bound,
                r.evaluations,
                r.y_model,
            ),
            None => {
                reasons.push(Unusable::FitFailed);
                let (k, tau, theta) = fit::STARTS[0];
                let mean = y.iter().sum::<f64>() / y.len() as f64;
                let rms =
                    (y.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / y.len() as f64).sqrt();
                (
                    PlantParams::new(k, tau, theta).expect("the first start is a plant"),
                    anchor.map_or(y[0], |a| a.value),
                    None,
                    if rms.is_finite() { rms } else { 0.0 },
                    "failed".to_string(),
                    false,
                    Vec::new(),
                    0,
                    vec![y[0]; y.len()],
                )
            }
        };
    if !converged && !reasons.contains(&Unusable::FitFailed) {
        reasons.push(Unusable::NotConverged {
            termination: termination.clone(),
        });
    }
    for b in &at_bound {
        reasons.push(if b.param == Param::Theta && !b.upper {
            Unusable::DelayAtZero { bound_s: b.bound }
        } else {
            Unusable::AtBound {
                param: b.param,
                bound: b.bound,
                upper: b.upper,
            }
        });
    }
    match &std_error {
        None => {
            if !reasons.contains(&Unusable::FitFailed) {
                reasons.push(Unusable::NotIdentifiable);
            }
        }
        Some(se) => {
            for (name, value, err, limit) in [
                (Param::K, params.k(), se.k, MAX_REL_STD_ERROR * params.k()),
                (
                    Param::Tau,
                    params.tau(),
                    se.tau_s,
                    MAX_REL_STD_ERROR * params.tau(),
                ),
                (
                    Param::Theta,
                    params.theta(),
                    se.theta_s,
                    (0.5 * params.theta()).max(sample_period_s),
                ),
            ] {
                if err > limit {
                    reasons.push(Unusable::PoorlyDetermined {
                        param: name,
                        value,
                        std_error: err,
                    });
                }
            }
        }
    }
    if !span.settled {
        reasons.push(Unusable::NotSettled);
    }
    if !span.started_at_rest {
        reasons.push(Unusable::NotAtRest);
    }
    let limit_rev = (RMS_NOISE_FACTOR * sigma).max(RMS_STEP_FRACTION * step.abs());
    let noise_limit_rev = (RMS_NOISE_FACTOR * sigma).max(RMS_RESOLUTION_FRACTION * step.abs());
    if rms_rev > limit_rev {
        reasons.push(Unusable::ResidualTooLarge {
            rms_rev,
            limit_rev,
            noise_rev: sigma,
        });
    } else if rms_rev > noise_limit_rev {
        reasons.push(Unusable::ResidualAboveNoise {
            rms_rev,
            limit_rev: noise_limit_rev,
            noise_rev: sigma,
        });
    }
    let finite = params.k().is_finite()
        && params.tau().is_finite()
        && params.theta().is_finite()
        && offset_rev.is_finite()
        && rms_rev.is_finite()
        && y_model.iter().all(|v| v.is_finite());
    if !finite && !reasons.contains(&Unusable::FitFailed) {
        reasons.push(Unusable::FitFailed);
    }
    let (accepted, reasons): (Vec<_>, Vec<_>) =
        reasons.into_iter().partition(|r| options.waives(r));
    Ok(ExperimentFit {
        from_rev: span.from_rev,
        to_rev: span.to_rev,
        from_s: record.signals.t_s[s],
        to_s: record.signals.t_s[e - 1],
        params,
        offset_rev,
        initial_output,
        rest_samples,
        std_error,
        rms_rev,
        rms_to_noise: rms_rev / sigma,
        termination,
        converged,
        at_bound,
        settled: span.settled,
        started_at_rest: span.started_at_rest,
        used: reasons.is_empty(),
        reasons,
        accepted,
        evaluations: evals,
        t_s: record.signals.t_s[s..e].to_vec(),
        y_model,
    })
}

/// Where the model's initial output y_0 of an experiment comes from (see `ident`'s
/// "Initial output").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InitialOutput {
    /// The mean of the settled rest before the step, held fixed.
    RestMean,
    /// The experiment's first sample, held fixed (no rest before the step in a record
    /// without measurable noise).
    FirstSample,
    /// A free parameter of the fit (no rest before the step in a noisy record).
    Fitted,
}

impl InitialOutput {
    /// The JSON spelling.
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::RestMean => "rest_mean",
            Self::FirstSample => "first_sample",
            Self::Fitted => "fitted",
        }
    }
}

/// The result of fitting one experiment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExperimentFit {
    /// Set point before the step, rev (the first segment of a record: its first output).
    pub from_rev: f64,
    /// Set point of the experiment, rev.
    pub to_rev: f64,
    /// Start and end time of the experiment in the record, s.
    pub from_s: f64,
    pub to_s: f64,
    /// The fitted plant.
    pub params: PlantParams,
    /// The model's initial output y_0, rev.
    pub offset_rev: f64,
    /// Where `offset_rev` comes from.
    pub initial_output: InitialOutput,
    /// The samples of the rest averaged into `offset_rev` (0 unless `RestMean`).
    pub rest_samples: usize,
    /// Standard errors of the parameters (None where `J^T J` is singular).
    pub std_error: Option<ParamStdError>,
    /// RMS of the residuals, rev.
    pub rms_rev: f64,
    /// `rms_rev` over the record's noise estimate.
    pub rms_to_noise: f64,
    /// The solver's termination (Debug form of the crate's `TerminationReason`).
    pub termination: String,
    /// Whether the solver reported a successful termination.
    pub converged: bool,
    /// Parameters that ended on a face of the fit's box.
    pub at_bound: Vec<AtBound>,
    /// Whether the output had settled before the next set-point change.
    pub settled: bool,
    /// Whether the experiment started at rest (the previous segment settled).
    pub started_at_rest: bool,
    /// Whether the experiment enters the mean (no `reasons`).
    pub used: bool,
    /// Why the experiment is not used (empty when used).
    pub reasons: Vec<Unusable>,
    /// Poor-fit reasons waived by the [`IdentifyOptions`]: the experiment is used in
    /// spite of them.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub accepted: Vec<Unusable>,
    /// Residual evaluations spent.
    pub evaluations: usize,
    /// Times and model output of the fitted model over the experiment ("fit vs record").
    pub t_s: Vec<f64>,
    pub y_model: Vec<f64>,
}

impl ExperimentFit {
    /// The reasons as one line ("" when used).
    pub fn reason_text(&self) -> String {
        join_reasons(&self.reasons)
    }

    /// The waived poor-fit reasons as one line ("" when none).
    pub fn accepted_text(&self) -> String {
        join_reasons(&self.accepted)
    }
}

fn join_reasons(reasons: &[Unusable]) -> String {
    reasons
        .iter()
        .map(|r| r.to_string())
        .collect::<Vec<_>>()
        .join("; ")
}
