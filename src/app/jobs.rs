//! Heavy work off the UI frame: identification of a record and the simulated campaign.
//!
//! On native targets a worker thread runs the job and reports progress over a channel; on
//! wasm32 (no threads) the job advances inside the frame loop by slices of work
//! ([`CampaignRunner::step`]: one simulation or one fit; [`IdentifyRunner::step`]: one
//! experiment's fit), as many per frame as fit in [`WEB_JOB_BUDGET_MS`] (at least one), so the
//! page never freezes and the progress bar moves. Either way the
//! app polls [`IdentState::poll`] once per frame and repaints while a job runs.

use super::AppError;
use crate::ident::IdentError;
#[cfg(target_arch = "wasm32")]
use crate::ident::IdentifyRunner;
use crate::ident::calibration::{CalibrationError, CalibrationReport};
#[cfg(not(target_arch = "wasm32"))]
use crate::ident::identify_with;
use crate::ident::{CampaignResult, CampaignRunner, Identification, Record};
use crate::sim::ServoParams;

/// The app identifies a record as the campaign does ([`crate::ident::campaign::CAMPAIGN_OPTIONS`]):
/// the app's records come from the servo (simulated or real), where the linear model's
/// residual is always far above the sensor's quantisation, so such fits are used and marked
/// as accepted in the experiments' table; fits that end on a bound stay refused.
pub const APP_IDENTIFY_OPTIONS: crate::ident::IdentifyOptions =
    crate::ident::campaign::CAMPAIGN_OPTIONS;

/// Seed of the simulated campaign (reproducible).
pub const CAMPAIGN_SEED: u64 = 2002;
/// The web build's time for job slices per frame, ms: with the app's own frame (its UI, about
/// 3 to 6 ms in the browser here) and the browser's painting inside 16 ms. One slice is a
/// fraction of a millisecond natively, about 1 to 3 ms in the browser.
pub const WEB_JOB_BUDGET_MS: f64 = 4.0;

/// A finished job's result.
#[derive(Debug, Clone)]
pub enum JobOutput {
    Identified(Result<Identification, AppError>),
    Campaign(Result<CampaignResult, AppError>),
}

#[cfg(not(target_arch = "wasm32"))]
enum JobMsg {
    Progress(f64),
    Done(JobOutput),
}

/// A running job.
pub struct Job {
    pub label: &'static str,
    /// In [0, 1]; None when the job cannot tell (a single record's fits).
    pub progress: Option<f64>,
    #[cfg(not(target_arch = "wasm32"))]
    rx: std::sync::mpsc::Receiver<JobMsg>,
    #[cfg(not(target_arch = "wasm32"))]
    cancel: std::sync::Arc<std::sync::atomic::AtomicBool>,
    #[cfg(target_arch = "wasm32")]
    work: WasmWork,
}

#[cfg(target_arch = "wasm32")]
enum WasmWork {
    Campaign(Box<CampaignRunner>),
    Identify(Box<IdentifyRunner>),
}

/// The identification side of the app: the last record, results, the running job.
#[derive(Default)]
pub struct IdentState {
    pub record: Option<Record>,
    pub identification: Option<Identification>,
    pub campaign: Option<CampaignResult>,
    /// The campaign's family beside Table 2 (issue 13), computed when the campaign ends.
    pub calibration: Option<Result<CalibrationReport, CalibrationError>>,
    pub job: Option<Job>,
    /// The last job's error.
    pub error: Option<AppError>,
}

impl IdentState {
    /// The running job's progress in [0, 1], if it runs and can tell.
    pub fn progress(&self) -> Option<f64> {
        self.job.as_ref().and_then(|j| j.progress)
    }

    /// Whether a job runs.
    pub fn busy(&self) -> bool {
        self.job.is_some()
    }

    /// Starts identifying the loaded record.
    pub fn start_identification(&mut self) -> Result<(), AppError> {
        if self.busy() {
            return Err(AppError::Unavailable("a job is already running"));
        }
        let record = self
            .record
            .clone()
            .ok_or(AppError::Unavailable("open a record CSV first"))?;
        self.error = None;
        #[cfg(not(target_arch = "wasm32"))]
        {
            let (tx, rx) = std::sync::mpsc::channel();
            let cancel = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
            std::thread::Builder::new()
                .name("identify".into())
                .spawn(move || {
                    let out = identify_with(&record, &APP_IDENTIFY_OPTIONS).map_err(AppError::from);
                    let _ = tx.send(JobMsg::Done(JobOutput::Identified(out)));
                })
                .map_err(|e| AppError::Worker(e.to_string()))?;
            self.job = Some(Job {
                label: "Identifying the record",
                progress: None,
                rx,
                cancel,
            });
        }
        #[cfg(target_arch = "wasm32")]
        {
            self.job = Some(Job {
                label: "Identifying the record",
                progress: Some(0.0),
                work: WasmWork::Identify(Box::new(IdentifyRunner::with_options(
                    record,
                    APP_IDENTIFY_OPTIONS,
                ))),
            });
        }
        Ok(())
    }

    /// Starts the simulated identification campaign (Tables 1 and 2 analogue).
    pub fn start_campaign(&mut self) -> Result<(), AppError> {
        if self.busy() {
            return Err(AppError::Unavailable("a job is already running"));
        }
        self.error = None;
        let runner = CampaignRunner::new(ServoParams::default(), CAMPAIGN_SEED);
        #[cfg(not(target_arch = "wasm32"))]
        {
            use std::sync::atomic::Ordering;
            let (tx, rx) = std::sync::mpsc::channel();
            let cancel = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
            let stop = cancel.clone();
            let mut runner = runner;
            std::thread::Builder::new()
                .name("campaign".into())
                .spawn(move || {
                    while !runner.is_done() {
                        if stop.load(Ordering::Relaxed) {
                            return;
                        }
                        let p = runner.step();
                        if tx.send(JobMsg::Progress(p)).is_err() {
                            return;
                        }
                    }
                    let _ = tx.send(JobMsg::Done(campaign_output(&runner)));
                })
                .map_err(|e| AppError::Worker(e.to_string()))?;
            self.job = Some(Job {
                label: "Simulated campaign",
                progress: Some(0.0),
                rx,
                cancel,
            });
        }
        #[cfg(target_arch = "wasm32")]
        {
            self.job = Some(Job {
                label: "Simulated campaign",
                progress: Some(0.0),
                work: WasmWork::Campaign(Box::new(runner)),
            });
        }
        Ok(())
    }

    /// Stops the running job (its partial work is dropped).
    pub fn cancel(&mut self) {
        #[cfg(not(target_arch = "wasm32"))]
        if let Some(job) = &self.job {
            job.cancel.store(true, std::sync::atomic::Ordering::Relaxed);
        }
        self.job = None;
    }

    /// Collects progress and results; returns true while a job runs (repaint then).
    pub fn poll(&mut self) -> bool {
        let Some(job) = self.job.as_mut() else {
            return false;
        };
        #[cfg(not(target_arch = "wasm32"))]
        let finished = loop {
            match job.rx.try_recv() {
                Ok(JobMsg::Progress(p)) => job.progress = Some(p),
                Ok(JobMsg::Done(out)) => break Some(out),
                Err(std::sync::mpsc::TryRecvError::Empty) => break None,
                Err(std::sync::mpsc::TryRecvError::Disconnected) => {
                    break Some(JobOutput::Campaign(Err(AppError::Worker(
                        "the worker stopped".into(),
                    ))));
                }
            }
        };
        #[cfg(target_arch = "wasm32")]
        let finished = step_wasm(job);
        if let Some(out) = finished {
            self.job = None;
            match out {
                JobOutput::Identified(Ok(id)) => self.identification = Some(id),
                JobOutput::Campaign(Ok(c)) => {
                    self.calibration = Some(CalibrationReport::against_table2(&c));
                    self.campaign = Some(c);
                }
                JobOutput::Identified(Err(e)) | JobOutput::Campaign(Err(e)) => self.error = Some(e),
            }
            return false;
        }
        true
    }
}

/// What a finished campaign gives.
fn campaign_output(runner: &CampaignRunner) -> JobOutput {
    JobOutput::Campaign(match (runner.result(), runner.error()) {
        (Some(r), _) => Ok(r.clone()),
        (None, Some(e)) => Err(AppError::from(e.clone())),
        (None, None) => Err(AppError::Worker(
            "the campaign ended without a result".into(),
        )),
    })
}

/// Runs `step`, which returns true once the work is done, until it is done or `budget_ms` is
/// spent, and at least once (so that a slow machine still makes progress): the browser
/// build's share of a job per frame.
pub fn run_for(budget_ms: f64, mut step: impl FnMut() -> bool) {
    let start = web_time::Instant::now();
    while !step() && start.elapsed().as_secs_f64() * 1e3 < budget_ms {}
}

/// One frame's share of work on the web: job slices for [`WEB_JOB_BUDGET_MS`].
#[cfg(target_arch = "wasm32")]
fn step_wasm(job: &mut Job) -> Option<JobOutput> {
    let progress = &mut job.progress;
    match &mut job.work {
        WasmWork::Campaign(runner) => {
            run_for(WEB_JOB_BUDGET_MS, || {
                *progress = Some(runner.step());
                runner.is_done()
            });
            runner.is_done().then(|| campaign_output(runner))
        }
        WasmWork::Identify(runner) => {
            run_for(WEB_JOB_BUDGET_MS, || {
                *progress = Some(runner.step());
                runner.is_done()
            });
            let out = runner.take_result()?;
            Some(JobOutput::Identified(out.map_err(AppError::from)))
        }
    }
}

/// Parses a record CSV (columns t,r,u,y); `source` names it in errors.
pub fn parse_record_csv(text: &str, source: &str) -> Result<Record, IdentError> {
    Record::from_csv_str(text, source)
}
