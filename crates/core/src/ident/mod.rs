//! Closed-loop identification (Section 2.1.3, Eqs. 2-5) and the identification campaign.
//!
//! * [`record`]: the CSV record `t,r,u,y` and its validation.
//! * [`fit`]: the exact ZOH model output with a fractional delay and the
//!   Levenberg-Marquardt fit of K, tau, theta (and the initial output) to one experiment,
//!   with standard errors from the Jacobian at the solution.
//! * [`campaign`]: the paper's procedure on the simulated servo (Tables 1 and 2), in
//!   parallel ([`run_campaign`]) or in slices for a GUI frame loop ([`CampaignRunner`]).
//!
//! [`identify`] splits a record into experiments (Section 2.1.2: each set-point change is
//! one experiment, held until steady state), fits each one, judges each fit and reports
//! the arithmetic mean of the usable ones (as Table 1).
//!
//! # Noise estimate
//! The measurement noise sigma is estimated from the record itself ([`estimate_noise`]):
//! from the second differences `d_k = y_{k+1} - 2 y_k + y_{k-1}` of the output, whose
//! noise part has the standard deviation `sqrt(6) sigma` for white noise, by the median
//! absolute deviation: `sigma = 1.4826 MAD(d) / sqrt(6)`. The MAD ignores the minority of
//! samples in transients, and at T = 8.4 ms a servo's curvature contributes only
//! `y'' T^2` (about 2e-4 rev for a 1/4 rev step) to `d_k` anyway. A quantised output that
//! rests exactly (MAD = 0) gets the quantisation noise `q / sqrt(12)` instead, with q the
//! smallest nonzero step of y in the record; the estimate is never below 1e-12 rev.
//!
//! # Experiments
//! The record is cut into segments of constant set point: a new segment begins at the
//! first sample whose set point differs from the segment's first by more than the
//! threshold `max(THRESHOLD_SIGMAS sigma, 1e-9 rev)` ([`THRESHOLD_SIGMAS`] = 10). A
//! segment is an **experiment** when its set point differs from the previous segment's (for
//! the first segment: from the first recorded output) by more than the threshold and it
//! has at least [`MIN_EXPERIMENT_SAMPLES`] samples. A rest at the start of a record (set
//! point equal to the output, up to noise, at any absolute offset) is therefore no
//! experiment.
//!
//! # Initial output
//! Each experiment's initial output ([`InitialOutput`], reported as `initial_output`):
//! * `first_sample` where the record's noise is below one quantisation step
//!   ([`NoiseEstimate::below_quantum`]: a simulation without noise, as the campaign's);
//! * else `rest_mean` where the previous hold settled and ends in a rest: the samples, back
//!   from its end, within `REST_BAND_SIGMAS sigma` (3) of its final value (the median of its
//!   last [`MIN_REST_SAMPLES`]), in at most its last half, at least [`MIN_REST_SAMPLES`] (8);
//!   their mean anchors the model (`rest_samples` of them);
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
//!   standard error above half of K or tau, or above `max(theta / 2, T)` for theta;
//! * the output had not settled before the next change, or had not settled before the
//!   step (the experiment did not start at rest). Settled: over the segment's last quarter
//!   (at least 8 samples) the least-squares line through y moves by at most
//!   `0.05 |step| + 4 sigma sqrt(12 / n)` (n samples in the window; the second term is 4
//!   standard errors of that movement under white noise of sigma);
//! * the residual rms above `max(3 sigma, 0.05 |step|)`: three times the noise, or 5 % of
//!   the step for the model mismatch of a real (nonlinear) servo
//!   ([`Unusable::ResidualTooLarge`]);
//! * else the residual rms above `max(3 sigma, 1e-5 |step|)` ([`Unusable::ResidualAboveNoise`]):
//!   far above the noise, so the model does not explain the record (a right model leaves
//!   the noise, rms about sigma; `1e-5 |step|` is the resolution of a fit to a record without
//!   measurable noise, where sigma is rounding).
//!
//! The face and the noise reasons are the **poor fits** ([`Unusable::is_poor_fit`]): the
//! [`IdentifyOptions`] that waive them (the CLI's `--accept-poor-fits` waives both) let
//! such an experiment into the mean, the waived reasons listed in
//! [`ExperimentFit::accepted`] and reported as accepted by that option.
//! The mean is the arithmetic mean of the used experiments, its standard error
//! `sqrt(sum se_i^2) / n` (the fits' errors propagated, the experiments independent) and
//! its spread the sample standard deviation of the used experiments (0 for one). A record
//! with no usable experiment is an error ([`IdentError::NoUsableExperiments`]) that holds
//! every experiment; its text is a summary ([`refusal_summary`]): the experiments counted by
//! their set of reasons ([`reason_counts`], the counts add up to the experiments) and the
//! first [`REFUSAL_LISTED`] with their reasons.
//!
//! # Cancellation
//! [`identify_cancellable`], [`IdentifyRunner::with_cancel`] and
//! [`CampaignRunner::with_cancel`] stop at a [`CancelToken`]: it is checked before each
//! experiment's fit and, inside a fit, before each start and at every model evaluation
//! ([`fit::fit_samples_cancellable`]), so the work ends within one model evaluation (or, in
//! the campaign, one amplitude's simulation) with [`IdentError::Cancelled`].

pub mod calibration;
pub mod campaign;
pub mod fit;
pub mod record;

pub use calibration::{
    CalibrationError, CalibrationReport, CalibrationRow, LambdaMins, PerParameter,
};
pub use campaign::{
    CampaignMember, CampaignResult, CampaignRunner, campaign_amplitudes_rev, run_campaign,
    setpoint_levels,
};
pub use fit::{ExperimentFit, InitialOutput, ParamStdError, fit_samples, model_output};
pub use record::Record;

use crate::cancel::{CancelToken, Cancelled};
use crate::model::{Family, Member, ModelError, PlantParams};
use serde::{Deserialize, Serialize};

/// Fewest samples of one experiment; shorter segments are skipped.
pub const MIN_EXPERIMENT_SAMPLES: usize = 20;
/// A set-point change is an experiment above this many noise standard deviations.
pub const THRESHOLD_SIGMAS: f64 = 10.0;
/// Smallest set-point change threshold, rev (noise-free records).
pub const MIN_THRESHOLD_REV: f64 = 1e-9;
/// Residual rms limit: this many noise standard deviations ...
pub const RMS_NOISE_FACTOR: f64 = 3.0;
/// ... or this share of the step, whichever is larger.
pub const RMS_STEP_FRACTION: f64 = 0.05;
/// Residual rms far above the noise: above `RMS_NOISE_FACTOR sigma` and this share of the
/// step (the resolution of a fit to a record without measurable noise).
pub const RMS_RESOLUTION_FRACTION: f64 = 1e-5;
/// Settled: the final quarter moves by at most this share of the step (plus noise).
pub const SETTLED_STEP_FRACTION: f64 = 0.05;
/// Largest relative standard error of K and tau in a used experiment.
pub const MAX_REL_STD_ERROR: f64 = 0.5;
/// Fewest samples of a rest whose mean is an experiment's initial output.
pub const MIN_REST_SAMPLES: usize = 8;
/// The rest: the samples, back from the end of the previous hold, within this many noise
/// standard deviations of its final value ...
pub const REST_BAND_SIGMAS: f64 = 3.0;
/// ... in at most this share of the hold (its last part).
pub const REST_MAX_FRACTION: f64 = 0.5;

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
    /// Stopped by its [`CancelToken`] before it ended.
    #[error("cancelled")]
    Cancelled,
}

impl From<Cancelled> for IdentError {
    fn from(_: Cancelled) -> Self {
        IdentError::Cancelled
    }
}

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
        param: String,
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
        param: String,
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

/// The record's measurement noise and the set-point threshold derived from it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct NoiseEstimate {
    /// Standard deviation of the measurement noise, rev.
    pub sigma_rev: f64,
    /// Smallest nonzero step of y in the record, rev (the quantum of a quantised output).
    pub quantum_rev: f64,
    /// Smallest set-point change that makes an experiment, rev.
    pub threshold_rev: f64,
}

impl NoiseEstimate {
    /// Whether the noise is below one quantisation step (`sigma <= q`): the samples of a
    /// rest are then exact to one count, and a rest's first sample is its output.
    pub fn below_quantum(&self) -> bool {
        self.sigma_rev <= self.quantum_rev
    }
}

/// Estimates the noise of a record's output (see the module docs).
pub fn estimate_noise(record: &Record) -> NoiseEstimate {
    let y = &record.signals.y_rev;
    let mut d2: Vec<f64> = y
        .windows(3)
        .map(|w| w[2] - 2.0 * w[1] + w[0])
        .filter(|v| v.is_finite())
        .collect();
    let sigma_mad = match median(&mut d2) {
        Some(med) => {
            let mut dev: Vec<f64> = d2.iter().map(|v| (v - med).abs()).collect();
            median(&mut dev).unwrap_or(0.0) * 1.4826 / 6f64.sqrt()
        }
        None => 0.0,
    };
    let quantum_rev = y
        .windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .filter(|d| *d > 0.0 && d.is_finite())
        .fold(f64::INFINITY, f64::min);
    let quantum_rev = if quantum_rev.is_finite() {
        quantum_rev
    } else {
        0.0
    };
    let sigma_rev = sigma_mad.max(quantum_rev / 12f64.sqrt()).max(1e-12);
    NoiseEstimate {
        sigma_rev,
        quantum_rev,
        threshold_rev: (THRESHOLD_SIGMAS * sigma_rev).max(MIN_THRESHOLD_REV),
    }
}

fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

/// One experiment of a record: samples [start, end) after a set-point change.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ExperimentSpan {
    pub start: usize,
    pub end: usize,
    pub from_rev: f64,
    pub to_rev: f64,
    /// The output settled before the next change.
    pub settled: bool,
    /// The output had settled before the step (the first segment of a record: assumed).
    pub started_at_rest: bool,
    /// The mean of the rest before the step, rev, and its number of samples (None: no
    /// previous hold, not settled, or fewer than [`MIN_REST_SAMPLES`] samples in the band).
    pub rest: Option<(f64, usize)>,
    /// The record's noise estimate.
    pub noise: NoiseEstimate,
}

/// Whether `y` has settled at its end: the least-squares line through its last quarter (at
/// least 8 samples) moves by at most `SETTLED_STEP_FRACTION scale + 4 sigma sqrt(12 / n)`.
fn settled(y: &[f64], sigma_rev: f64, scale_rev: f64) -> bool {
    let n = (y.len() / 4).max(8).min(y.len());
    if n < 3 {
        return false;
    }
    let w = &y[y.len() - n..];
    let nf = n as f64;
    let xm = (nf - 1.0) / 2.0;
    let ym = w.iter().sum::<f64>() / nf;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (i, v) in w.iter().enumerate() {
        let dx = i as f64 - xm;
        sxy += dx * (v - ym);
        sxx += dx * dx;
    }
    let movement = (sxy / sxx * (nf - 1.0)).abs();
    movement <= SETTLED_STEP_FRACTION * scale_rev.abs() + 4.0 * sigma_rev * (12.0 / nf).sqrt()
}

/// The mean of the rest at the end of a hold `y` (see the module docs): the samples back
/// from its end within `REST_BAND_SIGMAS sigma` of its final value (the median of its last
/// [`MIN_REST_SAMPLES`]), in at most its last [`REST_MAX_FRACTION`]; None when fewer than
/// [`MIN_REST_SAMPLES`].
fn rest_mean(y: &[f64], sigma_rev: f64) -> Option<(f64, usize)> {
    if y.len() < MIN_REST_SAMPLES {
        return None;
    }
    let len = ((y.len() as f64 * REST_MAX_FRACTION) as usize).clamp(MIN_REST_SAMPLES, y.len());
    let window = &y[y.len() - len..];
    let mut last = window[len - MIN_REST_SAMPLES..].to_vec();
    let reference = median(&mut last)?;
    let band = REST_BAND_SIGMAS * sigma_rev;
    let n = window
        .iter()
        .rev()
        .take_while(|v| (*v - reference).abs() <= band)
        .count();
    if n < MIN_REST_SAMPLES {
        return None;
    }
    let mean = window[len - n..].iter().sum::<f64>() / n as f64;
    mean.is_finite().then_some((mean, n))
}

/// Splits a record into experiments with its own noise estimate (see the module docs).
pub fn split_experiments(record: &Record) -> Vec<ExperimentSpan> {
    split_experiments_with(record, &estimate_noise(record))
}

/// Splits a record into experiments with the given noise estimate.
pub fn split_experiments_with(record: &Record, noise: &NoiseEstimate) -> Vec<ExperimentSpan> {
    let n = record.len();
    let thr = noise.threshold_rev;
    // Segments of constant set point (within the threshold).
    let mut segments = Vec::new();
    let mut start = 0;
    for i in 1..=n {
        if i == n || (record.signals.r_rev[i] - record.signals.r_rev[start]).abs() > thr {
            segments.push((start, i));
            start = i;
        }
    }
    let mut spans = Vec::new();
    let mut from = record.signals.y_rev.first().copied().unwrap_or(0.0);
    let mut prev: Option<(usize, usize)> = None;
    for &(s, e) in &segments {
        let to = record.signals.r_rev[s];
        let step = to - from;
        if step.abs() > thr && e - s >= MIN_EXPERIMENT_SAMPLES {
            let started_at_rest = match prev {
                None => true,
                Some((ps, pe)) => settled(&record.signals.y_rev[ps..pe], noise.sigma_rev, step),
            };
            let rest = match prev {
                Some((ps, pe)) if started_at_rest => {
                    rest_mean(&record.signals.y_rev[ps..pe], noise.sigma_rev)
                }
                _ => None,
            };
            spans.push(ExperimentSpan {
                start: s,
                end: e,
                from_rev: from,
                to_rev: to,
                settled: settled(&record.signals.y_rev[s..e], noise.sigma_rev, step),
                started_at_rest,
                rest,
                noise: *noise,
            });
        }
        from = to;
        prev = Some((s, e));
    }
    spans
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
                    PlantParams::new(k, tau, theta),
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
        reasons.push(if b.param == "theta" && !b.upper {
            Unusable::DelayAtZero { bound_s: b.bound }
        } else {
            Unusable::AtBound {
                param: b.param.clone(),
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
                ("K", params.k, se.k, MAX_REL_STD_ERROR * params.k),
                ("tau", params.tau, se.tau_s, MAX_REL_STD_ERROR * params.tau),
                (
                    "theta",
                    params.theta,
                    se.theta_s,
                    (0.5 * params.theta).max(sample_period_s),
                ),
            ] {
                if err > limit {
                    reasons.push(Unusable::PoorlyDetermined {
                        param: name.into(),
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
    let finite = params.k.is_finite()
        && params.tau.is_finite()
        && params.theta.is_finite()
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

/// The arithmetic mean of the parameters of the used experiments (all of them when none
/// is marked used).
pub fn mean_params(fits: &[ExperimentFit]) -> PlantParams {
    let used: Vec<&ExperimentFit> = fits.iter().filter(|f| f.used).collect();
    let chosen: Vec<&ExperimentFit> = if used.is_empty() {
        fits.iter().collect()
    } else {
        used
    };
    let n = chosen.len().max(1) as f64;
    let s = chosen.iter().fold((0.0, 0.0, 0.0), |a, f| {
        (a.0 + f.params.k, a.1 + f.params.tau, a.2 + f.params.theta)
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

/// Identifies a record: splits it into experiments, fits each (in parallel on native),
/// judges them and averages the used ones; poor fits refused.
pub fn identify(record: &Record) -> Result<Identification, IdentError> {
    identify_with(record, &IdentifyOptions::default())
}

/// [`identify`] with options.
pub fn identify_with(
    record: &Record,
    options: &IdentifyOptions,
) -> Result<Identification, IdentError> {
    identify_cancellable(record, options, &CancelToken::new())
}

/// [`identify_with`] that stops once `cancel` is cancelled: every fit checks it
/// ([`fit_span_cancellable`]), and the result is then [`IdentError::Cancelled`].
pub fn identify_cancellable(
    record: &Record,
    options: &IdentifyOptions,
    cancel: &CancelToken,
) -> Result<Identification, IdentError> {
    identify_with_progress(record, options, cancel, |_, _| {})
}

/// [`identify_cancellable`] that reports each finished fit: `fitted(done, total)` with the
/// number of experiments fitted so far and their total (called from the fits' threads).
pub fn identify_with_progress(
    record: &Record,
    options: &IdentifyOptions,
    cancel: &CancelToken,
    fitted: impl Fn(usize, usize) + Sync,
) -> Result<Identification, IdentError> {
    let (noise, spans) = experiment_spans(record)?;
    let done = std::sync::atomic::AtomicUsize::new(0);
    let fit = |s: &ExperimentSpan| {
        let f = fit_span_cancellable(record, s, options, cancel)?;
        let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        fitted(n, spans.len());
        Ok::<_, IdentError>(f)
    };
    #[cfg(not(target_arch = "wasm32"))]
    let fits: Result<Vec<_>, _> = {
        use rayon::prelude::*;
        spans.par_iter().map(fit).collect()
    };
    #[cfg(target_arch = "wasm32")]
    let fits: Result<Vec<_>, _> = spans.iter().map(fit).collect();
    let fits = fits?;
    cancel.check()?;
    identification_of(record, &noise, fits)
}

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

/// The noise estimate and the experiments of a record, or the error that it has none.
pub(crate) fn experiment_spans(
    record: &Record,
) -> Result<(NoiseEstimate, Vec<ExperimentSpan>), IdentError> {
    let noise = estimate_noise(record);
    let spans = split_experiments_with(record, &noise);
    if spans.is_empty() {
        return Err(IdentError::NoExperiments {
            file: record.source.clone(),
            threshold_rev: noise.threshold_rev,
        });
    }
    Ok((noise, spans))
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
    let mean = mean_params(&experiments);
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
                a.0 + (e.params.k - mean.k).powi(2),
                a.1 + (e.params.tau - mean.tau).powi(2),
                a.2 + (e.params.theta - mean.theta).powi(2),
            )
        });
        ParamStdError {
            k: (var.0 / (nf - 1.0)).sqrt(),
            tau_s: (var.1 / (nf - 1.0)).sqrt(),
            theta_s: (var.2 / (nf - 1.0)).sqrt(),
        }
    };
    let finite = mean.k.is_finite()
        && mean.tau.is_finite()
        && mean.theta.is_finite()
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

/// [`identify`] in slices of work, one experiment's fit per [`IdentifyRunner::step`]: the
/// browser build (no threads) spreads a record's fits over frames with it. Gives the same
/// result as [`identify`].
pub struct IdentifyRunner {
    record: Record,
    options: IdentifyOptions,
    cancel: CancelToken,
    noise: Option<NoiseEstimate>,
    spans: Vec<ExperimentSpan>,
    fits: Vec<ExperimentFit>,
    outcome: Option<Result<Identification, IdentError>>,
    finished: bool,
}

impl IdentifyRunner {
    /// The runner of [`identify`] (poor fits refused).
    pub fn new(record: Record) -> Self {
        Self::with_options(record, IdentifyOptions::default())
    }

    /// The runner of [`identify_with`].
    pub fn with_options(record: Record, options: IdentifyOptions) -> Self {
        let (noise, spans, outcome) = match experiment_spans(&record) {
            Ok((noise, spans)) => (Some(noise), spans, None),
            Err(e) => (None, Vec::new(), Some(Err(e))),
        };
        Self {
            record,
            options,
            cancel: CancelToken::new(),
            noise,
            spans,
            fits: Vec::new(),
            finished: outcome.is_some(),
            outcome,
        }
    }

    /// The runner stops at `cancel`: the step after the request (or the fit it interrupts)
    /// ends it with [`IdentError::Cancelled`].
    pub fn with_cancel(mut self, cancel: CancelToken) -> Self {
        self.cancel = cancel;
        self
    }

    /// Fits the next experiment; returns the progress in [0, 1].
    pub fn step(&mut self) -> f64 {
        if !self.finished {
            let span = self.spans[self.fits.len()];
            match fit_span_cancellable(&self.record, &span, &self.options, &self.cancel) {
                Ok(fit) => {
                    self.fits.push(fit);
                    if self.fits.len() == self.spans.len() {
                        let fits = std::mem::take(&mut self.fits);
                        let noise = self.noise.unwrap_or_else(|| estimate_noise(&self.record));
                        self.outcome = Some(identification_of(&self.record, &noise, fits));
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::seeded::SeededRng;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    /// A record of steps (no plant: y is a smoothed copy of r plus white noise).
    fn noisy_steps(sigma: f64, seed: u64) -> Record {
        let mut rng = SeededRng::seed_from_u64(seed);
        let normal = Normal::new(0.0, sigma).unwrap();
        let n = 2000;
        let t: Vec<f64> = (0..n).map(|i| i as f64 * 0.01).collect();
        let r: Vec<f64> = (0..n)
            .map(|i| if (i / 500) % 2 == 1 { 0.3 } else { 0.0 })
            .collect();
        let mut y = Vec::with_capacity(n);
        let mut s = 0.0;
        for &ri in &r {
            s += 0.05 * (ri - s);
            y.push(s + normal.sample(&mut rng));
        }
        Record::new(t, r, vec![0.0; n], y, "steps").unwrap()
    }

    #[test]
    fn the_noise_estimate_finds_white_noise_under_steps() {
        for sigma in [1e-4, 2e-3, 1e-2] {
            let est = estimate_noise(&noisy_steps(sigma, 3));
            assert!(
                (est.sigma_rev / sigma - 1.0).abs() < 0.1,
                "{} vs {sigma}",
                est.sigma_rev
            );
            assert!((est.threshold_rev - THRESHOLD_SIGMAS * est.sigma_rev).abs() < 1e-15);
        }
    }

    #[test]
    fn a_quantised_resting_output_gets_the_quantisation_noise() {
        let n = 100;
        let q = 1.0 / 4096.0;
        let y: Vec<f64> = (0..n).map(|i| if i < 50 { 0.0 } else { q }).collect();
        let rec = Record::new(
            (0..n).map(|i| i as f64 * 0.01).collect(),
            vec![0.0; n],
            vec![0.0; n],
            y,
            "q",
        )
        .unwrap();
        let est = estimate_noise(&rec);
        assert!((est.quantum_rev - q).abs() < 1e-15);
        assert!((est.sigma_rev - q / 12f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn settled_sees_a_ramp_and_not_the_noise() {
        let mut rng = SeededRng::seed_from_u64(1);
        let normal = Normal::new(0.0, 0.002).unwrap();
        let flat: Vec<f64> = (0..400).map(|_| 0.25 + normal.sample(&mut rng)).collect();
        assert!(settled(&flat, 0.002, 0.25));
        // Still moving by 10 % of the step over the last quarter.
        let ramp: Vec<f64> = flat
            .iter()
            .enumerate()
            .map(|(i, v)| v + 0.025 * i as f64 / 100.0)
            .collect();
        assert!(!settled(&ramp, 0.002, 0.25));
    }

    #[test]
    fn the_first_segment_counts_from_the_first_output() {
        // The record starts with the set point away from the output: an experiment.
        let n = 100;
        let rec = Record::new(
            (0..n).map(|i| i as f64 * 0.01).collect(),
            vec![0.25; n],
            vec![0.0; n],
            vec![0.0; n],
            "first",
        )
        .unwrap();
        let spans = split_experiments(&rec);
        assert_eq!(spans.len(), 1);
        assert_eq!((spans[0].from_rev, spans[0].to_rev), (0.0, 0.25));
        assert!(spans[0].started_at_rest);
    }
}
