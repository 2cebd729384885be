//! Identifying a record: its experiments ([`super::split`]), each fitted and judged
//! ([`super::experiment_fit`]), then the mean ([`super::mean`]); at once (the experiments
//! fitted in parallel on native), or a few fits per step ([`IdentifyRunner`]: one for a
//! frame loop, a batch in parallel for a worker thread that reports its progress). Both give
//! the same result and stop at a [`CancelToken`].

use super::experiment_fit::{ExperimentFit, IdentifyOptions, fit_span_cancellable};
use super::mean::{Identification, identification_of};
use super::noise::{NoiseEstimate, estimate_noise};
use super::split::{ExperimentSpan, experiment_spans};
use super::{IdentError, Record};
use crate::cancel::CancelToken;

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

/// [`identify`] in slices of work, one experiment's fit per [`IdentifyRunner::step`] (the
/// browser build, without threads, spreads a record's fits over frames with it), or a batch
/// of fits in parallel per [`IdentifyRunner::step_batch`] (the app's worker thread). Gives the
/// same result as [`identify`].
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
        self.step_batch(1)
    }

    /// Fits the next `fits` experiments (at least one; fewer where fewer are left), in
    /// parallel on native; returns the progress in [0, 1]. An error of one of them ends the
    /// work with that error (the first in the record's order).
    pub fn step_batch(&mut self, fits: usize) -> f64 {
        if !self.finished {
            let from = self.fits.len();
            let to = (from + fits.max(1)).min(self.spans.len());
            match self.fit_spans(from, to) {
                Ok(batch) => {
                    self.fits.extend(batch);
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

    /// The fits of the spans `from..to`, in order (one on this thread; several in parallel on
    /// native).
    fn fit_spans(&self, from: usize, to: usize) -> Result<Vec<ExperimentFit>, IdentError> {
        let fit =
            |s: &ExperimentSpan| fit_span_cancellable(&self.record, s, &self.options, &self.cancel);
        let spans = &self.spans[from..to];
        #[cfg(not(target_arch = "wasm32"))]
        if spans.len() > 1 {
            use rayon::prelude::*;
            let fits: Vec<_> = spans.par_iter().map(fit).collect();
            return fits.into_iter().collect();
        }
        spans.iter().map(fit).collect()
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
