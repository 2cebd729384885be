//! Heavy work off the UI frame: identification of a record, the simulated campaign and the
//! servo's own lambda limit, one job at a time.
//!
//! On native targets a worker thread runs the job, reports progress over a channel and wakes
//! the frame loop (the context's repaint) with each report; everything a job gives is
//! computed there, the campaign's comparison with Table 2 included, so the frame only stores
//! it. On wasm32 (no threads) the job advances inside the frame loop by slices of work
//! ([`CampaignRunner::step`]: one simulation or one fit; [`IdentifyRunner::step`]: one
//! experiment's fit; [`ServoLimitRunner::step`]: one step simulation), as many per frame as
//! fit in [`WEB_JOB_BUDGET_MS`] (at least one), so the page never freezes and the progress
//! bar moves. Either way the app polls [`IdentState::poll`] once per frame.
//!
//! Cancel sets the job's [`CancelToken`]; the work checks it between its units (and inside a
//! fit at every model evaluation), ends with "cancelled", and the job is gone once its
//! thread has ended: [`IdentState::busy`] stays true until then. Nothing the app held
//! changes.
//!
//! The servo's lambda limit belongs to the family it was computed for: its job carries that
//! family and its result enters [`Derived`] only while the family is still the current one
//! ([`Derived::apply_servo_limit`]); a family change while it runs discards it.
//!
//! The region of robust controllers in the design's plane has a job slot of its own
//! ([`RegionJobs`], beside the one above: it never waits for an identification, nor blocks
//! one). [`drive_region`] keeps it in step with [`Derived`] once per frame: while the plane
//! view is shown and the family's region for the design's plane ([`Derived::region_key`]) is
//! neither computed nor computing, it starts one; a job whose key is no longer the current one
//! (a family change, another plane) is cancelled and its result dropped; the design point
//! moving inside its plane changes no key. The work is the library's
//! [`robust_servo_core::analysis::region::RegionRunner`]: natively [`REGION_BATCH`] rays per
//! step on a worker thread (the rays of a step in parallel), on wasm32 one ray per slice for
//! [`WEB_JOB_BUDGET_MS`] per frame. Its progress enters [`Derived`] with each report.

use super::AppError;
use super::derived::{Derived, RegionKey, ServoLimit};
use eframe::egui;
use robust_servo_core::cancel::CancelToken;
use robust_servo_core::ident::IdentError;
#[cfg(target_arch = "wasm32")]
use robust_servo_core::ident::IdentifyRunner;
use robust_servo_core::ident::calibration::{CalibrationError, CalibrationReport};
use robust_servo_core::ident::{CampaignResult, CampaignRunner, Identification, Record};
use robust_servo_core::model::{Family, PlantParams};
use robust_servo_core::sim::ServoParams;
use robust_servo_core::sim::limit::{
    FIG7_AMPLITUDES_REV, LambdaLimitError, LambdaLimitOptions, ServoLimitRunner,
    linear_lambda_limit,
};

/// The app identifies a record as the campaign does ([`robust_servo_core::ident::campaign::CAMPAIGN_OPTIONS`]):
/// the app's records come from the servo (simulated or real), where the linear model's
/// residual is always far above the sensor's quantisation, so such fits are used and marked
/// as accepted in the experiments' table; fits that end on a bound stay refused.
pub const APP_IDENTIFY_OPTIONS: robust_servo_core::ident::IdentifyOptions =
    robust_servo_core::ident::campaign::CAMPAIGN_OPTIONS;

/// Seed of the simulated campaign (reproducible).
pub const CAMPAIGN_SEED: u64 = 2002;
/// The web build's time for job slices per frame, ms: with the app's own frame (its UI, about
/// 3 to 6 ms in the browser here) and the browser's painting inside 16 ms. One slice is a
/// fraction of a millisecond natively, about 1 to 3 ms in the browser.
pub const WEB_JOB_BUDGET_MS: f64 = 4.0;
/// A worker reports its progress at most this often, ms (each report wakes the frame loop).
#[cfg(not(target_arch = "wasm32"))]
const PROGRESS_INTERVAL_MS: u128 = 15;
/// While a native job runs the frame loop also wakes this often on its own (a worker that
/// ended without a report is noticed).
#[cfg(not(target_arch = "wasm32"))]
const BUSY_POLL: std::time::Duration = std::time::Duration::from_millis(100);

/// Why a job was cancelled: the user's Cancel, or a family change under the servo limit.
pub const CANCELLED: &str = "cancelled";
pub const DISCARDED_FAMILY_CHANGED: &str = "discarded (the family changed)";

/// The labels of the jobs (the progress bar's text, the message line's "... cancelled").
pub const IDENTIFY_LABEL: &str = "Identifying the record";
pub const CAMPAIGN_LABEL: &str = "Simulated campaign";
pub const SERVO_LIMIT_LABEL: &str = "Servo's lambda limit";

/// A finished campaign and its comparison with Table 2.
pub type CampaignOutput = (CampaignResult, Result<CalibrationReport, CalibrationError>);

/// A finished job's result.
#[derive(Debug, Clone)]
pub enum JobOutput {
    Identified(Result<Identification, AppError>),
    Campaign(Result<Box<CampaignOutput>, AppError>),
    /// The servo's lambda limit of `family` (the family it was computed for).
    ServoLimit {
        family: Family,
        result: Result<ServoLimit, AppError>,
    },
    /// Stopped by its cancel before it ended.
    Cancelled,
}

/// What a job that ended leaves for the app to apply ([`IdentState::poll`]); identification
/// and campaign results are already stored in the [`IdentState`].
#[derive(Debug, Clone)]
pub enum Finished {
    /// An identification or a campaign ended (its result, or its error, stored).
    Stored { label: &'static str, ok: bool },
    /// The servo's lambda limit of `family`, for [`Derived::apply_servo_limit`].
    ServoLimit {
        family: Family,
        result: Result<ServoLimit, AppError>,
    },
    /// The job stopped at its cancel; nothing changed. `reason` says why it was cancelled.
    Cancelled {
        label: &'static str,
        reason: &'static str,
    },
}

/// What kind of job runs.
#[derive(Debug, Clone, PartialEq)]
pub enum JobKind {
    Identify,
    Campaign,
    /// The servo's lambda limit of this family.
    ServoLimit(Family),
}

#[cfg(not(target_arch = "wasm32"))]
enum JobMsg {
    Progress {
        progress: f64,
        detail: Option<String>,
    },
    Done(JobOutput),
}

/// A running job.
pub struct Job {
    pub label: &'static str,
    pub kind: JobKind,
    /// In [0, 1]; None when the job cannot tell.
    pub progress: Option<f64>,
    /// What the job does now, beside its progress ("amplitude 2 of 3 (0.5 rev)").
    pub detail: Option<String>,
    /// Cancel was asked; the job ends as soon as its work sees it.
    pub cancelling: bool,
    /// Why it was cancelled, for the message line.
    cancel_reason: &'static str,
    cancel: CancelToken,
    #[cfg(not(target_arch = "wasm32"))]
    rx: std::sync::mpsc::Receiver<JobMsg>,
    #[cfg(not(target_arch = "wasm32"))]
    thread: Option<std::thread::JoinHandle<()>>,
    #[cfg(target_arch = "wasm32")]
    work: WasmWork,
}

impl Job {
    /// Whether the job's worker thread still runs (always false on wasm32, where the job's
    /// work runs inside the frames).
    pub fn thread_running(&self) -> bool {
        #[cfg(not(target_arch = "wasm32"))]
        return self.thread.as_ref().is_some_and(|t| !t.is_finished());
        #[cfg(target_arch = "wasm32")]
        return false;
    }
}

#[cfg(target_arch = "wasm32")]
enum WasmWork {
    Campaign(Box<CampaignRunner>),
    Identify(Box<IdentifyRunner>),
    ServoLimit(Box<ServoLimitWork>),
}

/// The servo limit's work: the table's runner and what ends it.
struct ServoLimitWork {
    runner: ServoLimitRunner,
    nominal: PlantParams,
    family: Family,
}

impl ServoLimitWork {
    fn new(family: Family, cancel: CancelToken) -> Self {
        let nominal = family.nominal();
        let runner = ServoLimitRunner::new(
            ServoParams::default(),
            nominal,
            &FIG7_AMPLITUDES_REV,
            LambdaLimitOptions::default(),
        )
        .with_cancel(cancel);
        Self {
            runner,
            nominal,
            family,
        }
    }

    /// Which amplitude is searched, for the progress line.
    fn detail(&self) -> String {
        let (i, n) = self.runner.amplitude();
        match FIG7_AMPLITUDES_REV.get(i) {
            Some(a) => format!("amplitude {} of {n} ({a} rev)", i + 1),
            None => format!("amplitude {n} of {n}"),
        }
    }

    /// The output once the runner is done.
    fn output(&mut self) -> Option<JobOutput> {
        let rows = self.runner.take_result()?;
        let result = match rows {
            Err(LambdaLimitError::Cancelled) => return Some(JobOutput::Cancelled),
            Err(e) => Err(limit_error(e)),
            Ok(rows) => {
                linear_lambda_limit(&ServoParams::default().small_signal_plant(), &self.nominal)
                    .map_err(AppError::from)
                    .map(|small_signal_limit_s| ServoLimit {
                        rows,
                        small_signal_limit_s,
                    })
            }
        };
        Some(JobOutput::ServoLimit {
            family: self.family.clone(),
            result,
        })
    }
}

/// A lambda-limit error as the app's (the options are the library's defaults, so only a
/// simulation failure can reach the user).
fn limit_error(e: LambdaLimitError) -> AppError {
    match e {
        LambdaLimitError::Sim(e) => AppError::Sim(e),
        LambdaLimitError::BadOptions(_) => {
            AppError::Unavailable("the lambda limit's default options are invalid")
        }
        LambdaLimitError::Cancelled => AppError::Unavailable("cancelled"),
    }
}

/// The identification side of the app: the last record, results, the running job.
#[derive(Default)]
pub struct IdentState {
    pub record: Option<Record>,
    pub identification: Option<Identification>,
    pub campaign: Option<CampaignResult>,
    /// The campaign's family beside Table 2, computed with the campaign on its worker.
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

    /// Whether a job runs (also while a cancelled one has not ended yet).
    pub fn busy(&self) -> bool {
        self.job.is_some()
    }

    /// Starts identifying the loaded record; `waker` is repainted with each report.
    pub fn start_identification(&mut self, waker: Option<egui::Context>) -> Result<(), AppError> {
        if self.busy() {
            return Err(AppError::Unavailable("a job is already running"));
        }
        let record = self
            .record
            .clone()
            .ok_or(AppError::Unavailable("open a record CSV first"))?;
        self.error = None;
        let cancel = CancelToken::new();
        #[cfg(not(target_arch = "wasm32"))]
        {
            let stop = cancel.clone();
            self.spawn(
                IDENTIFY_LABEL,
                JobKind::Identify,
                cancel,
                waker,
                move |report| {
                    let out = robust_servo_core::ident::identify_with_progress(
                        &record,
                        &APP_IDENTIFY_OPTIONS,
                        &stop,
                        |done, total| report(done as f64 / total.max(1) as f64, None),
                    );
                    match out {
                        Err(IdentError::Cancelled) => JobOutput::Cancelled,
                        out => JobOutput::Identified(out.map_err(AppError::from)),
                    }
                },
            )
        }
        #[cfg(target_arch = "wasm32")]
        {
            let _ = waker;
            let runner = IdentifyRunner::with_options(record, APP_IDENTIFY_OPTIONS)
                .with_cancel(cancel.clone());
            self.job = Some(Job::wasm(
                IDENTIFY_LABEL,
                JobKind::Identify,
                cancel,
                WasmWork::Identify(Box::new(runner)),
            ));
            Ok(())
        }
    }

    /// Starts the simulated identification campaign (Tables 1 and 2 analogue).
    pub fn start_campaign(&mut self, waker: Option<egui::Context>) -> Result<(), AppError> {
        if self.busy() {
            return Err(AppError::Unavailable("a job is already running"));
        }
        self.error = None;
        let cancel = CancelToken::new();
        let runner =
            CampaignRunner::new(ServoParams::default(), CAMPAIGN_SEED).with_cancel(cancel.clone());
        #[cfg(not(target_arch = "wasm32"))]
        {
            let mut runner = runner;
            self.spawn(
                CAMPAIGN_LABEL,
                JobKind::Campaign,
                cancel,
                waker,
                move |report| {
                    while !runner.is_done() {
                        let p = runner.step();
                        report(p, None);
                    }
                    campaign_output(&runner)
                },
            )
        }
        #[cfg(target_arch = "wasm32")]
        {
            let _ = waker;
            self.job = Some(Job::wasm(
                CAMPAIGN_LABEL,
                JobKind::Campaign,
                cancel,
                WasmWork::Campaign(Box::new(runner)),
            ));
            Ok(())
        }
    }

    /// Starts finding the servo's own lambda limit for `family` (the current one).
    pub fn start_servo_limit(
        &mut self,
        family: Family,
        waker: Option<egui::Context>,
    ) -> Result<(), AppError> {
        if self.busy() {
            return Err(AppError::Unavailable("a job is already running"));
        }
        let cancel = CancelToken::new();
        let work = ServoLimitWork::new(family.clone(), cancel.clone());
        let detail = work.detail();
        let kind = JobKind::ServoLimit(family);
        #[cfg(not(target_arch = "wasm32"))]
        self.spawn(SERVO_LIMIT_LABEL, kind, cancel, waker, move |report| {
            let mut work = work;
            while !work.runner.is_done() {
                work.runner.step();
                report(work.runner.progress(), Some(work.detail()));
            }
            work.output().unwrap_or(JobOutput::Cancelled)
        })?;
        #[cfg(target_arch = "wasm32")]
        {
            let _ = waker;
            self.job = Some(Job::wasm(
                SERVO_LIMIT_LABEL,
                kind,
                cancel,
                WasmWork::ServoLimit(Box::new(work)),
            ));
        }
        if let Some(job) = self.job.as_mut() {
            job.detail = Some(detail);
        }
        Ok(())
    }

    /// Runs `work` on a worker thread as the job; `work` reports its progress through the
    /// function it is given (at most every [`PROGRESS_INTERVAL_MS`], each report waking
    /// `waker`) and returns the output.
    #[cfg(not(target_arch = "wasm32"))]
    fn spawn(
        &mut self,
        label: &'static str,
        kind: JobKind,
        cancel: CancelToken,
        waker: Option<egui::Context>,
        work: impl FnOnce(&(dyn Fn(f64, Option<String>) + Sync)) -> JobOutput + Send + 'static,
    ) -> Result<(), AppError> {
        let (tx, rx) = std::sync::mpsc::channel();
        let thread = std::thread::Builder::new()
            .name(label.to_string())
            .spawn(move || {
                let last = std::sync::Mutex::new(None::<std::time::Instant>);
                let progress_tx = std::sync::Mutex::new(tx.clone());
                let report = |progress: f64, detail: Option<String>| {
                    let mut last = last.lock().unwrap_or_else(|e| e.into_inner());
                    if last.is_some_and(|t| t.elapsed().as_millis() < PROGRESS_INTERVAL_MS) {
                        return;
                    }
                    *last = Some(std::time::Instant::now());
                    let tx = progress_tx.lock().unwrap_or_else(|e| e.into_inner());
                    let _ = tx.send(JobMsg::Progress { progress, detail });
                    if let Some(ctx) = &waker {
                        ctx.request_repaint();
                    }
                };
                let out = work(&report);
                let _ = tx.send(JobMsg::Done(out));
                if let Some(ctx) = &waker {
                    ctx.request_repaint();
                }
            })
            .map_err(|e| AppError::Worker(e.to_string()))?;
        self.job = Some(Job {
            label,
            kind,
            progress: Some(0.0),
            detail: None,
            cancelling: false,
            cancel_reason: CANCELLED,
            cancel,
            rx,
            thread: Some(thread),
        });
        Ok(())
    }

    /// Asks the running job to stop; it ends (and [`Self::busy`] turns false) once its work
    /// has seen the request, with "cancelled" and nothing changed.
    pub fn cancel(&mut self) {
        self.cancel_because(CANCELLED);
    }

    /// Cancels the running job for `reason` (the message line says it once the job ended).
    pub fn cancel_because(&mut self, reason: &'static str) {
        if let Some(job) = self.job.as_mut() {
            job.cancel.cancel();
            job.cancelling = true;
            job.cancel_reason = reason;
        }
    }

    /// The family the running servo-limit job computes for, if one runs.
    pub fn servo_limit_family(&self) -> Option<&Family> {
        match &self.job.as_ref()?.kind {
            JobKind::ServoLimit(f) => Some(f),
            _ => None,
        }
    }

    /// Collects progress and results; returns what an ended job leaves for the app. Asks
    /// `ctx` for the frames a running job needs (the web's slices run in frames).
    pub fn poll(&mut self, ctx: &egui::Context) -> Option<Finished> {
        let job = self.job.as_mut()?;
        #[cfg(not(target_arch = "wasm32"))]
        let finished = {
            let mut out = None;
            loop {
                match job.rx.try_recv() {
                    Ok(JobMsg::Progress { progress, detail }) => {
                        job.progress = Some(progress);
                        if detail.is_some() {
                            job.detail = detail;
                        }
                    }
                    Ok(JobMsg::Done(o)) => {
                        out = Some(o);
                        break;
                    }
                    Err(std::sync::mpsc::TryRecvError::Empty) => break,
                    Err(std::sync::mpsc::TryRecvError::Disconnected) => {
                        out = Some(match job.kind {
                            JobKind::ServoLimit(ref family) => JobOutput::ServoLimit {
                                family: family.clone(),
                                result: Err(AppError::Worker("the worker stopped".into())),
                            },
                            _ => JobOutput::Campaign(Err(AppError::Worker(
                                "the worker stopped".into(),
                            ))),
                        });
                        break;
                    }
                }
            }
            if out.is_some() {
                // The worker sent its last message: its thread ends now.
                if let Some(t) = job.thread.take() {
                    let _ = t.join();
                }
            } else {
                ctx.request_repaint_after(BUSY_POLL);
            }
            out
        };
        #[cfg(target_arch = "wasm32")]
        let finished = {
            let out = step_wasm(job);
            if out.is_none() {
                ctx.request_repaint();
            }
            out
        };
        let out = finished?;
        let (label, reason) = (job.label, job.cancel_reason);
        self.job = None;
        Some(match out {
            JobOutput::Cancelled => Finished::Cancelled { label, reason },
            JobOutput::Identified(Ok(id)) => {
                self.identification = Some(id);
                Finished::Stored { label, ok: true }
            }
            JobOutput::Campaign(Ok(c)) => {
                let (campaign, report) = *c;
                self.calibration = Some(report);
                self.campaign = Some(campaign);
                Finished::Stored { label, ok: true }
            }
            JobOutput::Identified(Err(e)) | JobOutput::Campaign(Err(e)) => {
                self.error = Some(e);
                Finished::Stored { label, ok: false }
            }
            JobOutput::ServoLimit { family, result } => Finished::ServoLimit { family, result },
        })
    }
}

#[cfg(target_arch = "wasm32")]
impl Job {
    fn wasm(label: &'static str, kind: JobKind, cancel: CancelToken, work: WasmWork) -> Self {
        Self {
            label,
            kind,
            progress: Some(0.0),
            detail: None,
            cancelling: false,
            cancel_reason: CANCELLED,
            cancel,
            work,
        }
    }
}

/// What a finished campaign gives: its result and the comparison with Table 2 (computed
/// here, off the frame natively).
fn campaign_output(runner: &CampaignRunner) -> JobOutput {
    match (runner.result(), runner.error()) {
        (Some(r), _) => {
            let report = CalibrationReport::against_table2(r);
            JobOutput::Campaign(Ok(Box::new((r.clone(), report))))
        }
        (None, Some(IdentError::Cancelled)) => JobOutput::Cancelled,
        (None, Some(e)) => JobOutput::Campaign(Err(AppError::from(e.clone()))),
        (None, None) => JobOutput::Campaign(Err(AppError::Worker(
            "the campaign ended without a result".into(),
        ))),
    }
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
        // The comparison with Table 2 (two lambda_min searches) gets a frame of its own.
        WasmWork::Campaign(runner) if runner.is_done() => Some(campaign_output(runner)),
        WasmWork::Campaign(runner) => {
            run_for(WEB_JOB_BUDGET_MS, || {
                *progress = Some(runner.step());
                runner.is_done()
            });
            None
        }
        WasmWork::Identify(runner) => {
            run_for(WEB_JOB_BUDGET_MS, || {
                *progress = Some(runner.step());
                runner.is_done()
            });
            match runner.take_result()? {
                Err(IdentError::Cancelled) => Some(JobOutput::Cancelled),
                out => Some(JobOutput::Identified(out.map_err(AppError::from))),
            }
        }
        WasmWork::ServoLimit(work) => {
            run_for(WEB_JOB_BUDGET_MS, || {
                work.runner.step();
                work.runner.is_done()
            });
            *progress = Some(work.runner.progress());
            job.detail = Some(work.detail());
            work.output()
        }
    }
}

/// Parses a record CSV (columns t,r,u,y); `source` names it in errors.
pub fn parse_record_csv(text: &str, source: &str) -> Result<Record, IdentError> {
    Record::from_csv_str(text, source)
}

/// Applies what an ended job left: the servo limit into `derived` when it belongs to its
/// family; returns the message line's text.
pub fn apply_finished(finished: Finished, derived: &mut Derived) -> String {
    match finished {
        Finished::Cancelled { label, reason } => format!("{label}: {reason}"),
        Finished::Stored { label, ok: true } => format!("{label}: done"),
        Finished::Stored { label, ok: false } => {
            format!("{label}: failed (the identification panel says why)")
        }
        Finished::ServoLimit { family, result } => {
            if derived.apply_servo_limit(&family, result) {
                format!("{SERVO_LIMIT_LABEL}: done")
            } else {
                format!("{SERVO_LIMIT_LABEL}: {DISCARDED_FAMILY_CHANGED}")
            }
        }
    }
}

/// Rays per step of the region's work on a worker thread (in parallel inside a step).
#[cfg(not(target_arch = "wasm32"))]
pub const REGION_BATCH: usize = 16;
/// The region job's label (the plane's progress line).
pub const REGION_LABEL: &str = "Region of robust controllers";

/// What a region job reports.
#[cfg(not(target_arch = "wasm32"))]
enum RegionMsg {
    Progress(f64),
    Done(Result<robust_servo_core::analysis::Region, AppError>),
}

/// A running region job: the region of `key`.
pub struct RegionJob {
    pub key: RegionKey,
    pub progress: f64,
    cancel: CancelToken,
    #[cfg(not(target_arch = "wasm32"))]
    rx: std::sync::mpsc::Receiver<RegionMsg>,
    #[cfg(not(target_arch = "wasm32"))]
    thread: Option<std::thread::JoinHandle<()>>,
    #[cfg(target_arch = "wasm32")]
    runner: Option<Box<robust_servo_core::analysis::region::RegionRunner>>,
}

/// What a region job gave when it ended: the region of its key, or why not.
pub struct RegionDone {
    pub key: RegionKey,
    pub result: Result<robust_servo_core::analysis::Region, AppError>,
}

/// The region's job slot (at most one job; a new one cancels the old).
#[derive(Default)]
pub struct RegionJobs {
    pub job: Option<RegionJob>,
}

impl RegionJobs {
    /// Whether a region job runs.
    pub fn busy(&self) -> bool {
        self.job.is_some()
    }

    /// The running job's key.
    pub fn key(&self) -> Option<&RegionKey> {
        self.job.as_ref().map(|j| &j.key)
    }

    /// Cancels the running job; its result, if any comes, is dropped (natively its thread
    /// ends by itself at its next check of the cancel, within one ray).
    pub fn cancel(&mut self) {
        if let Some(job) = self.job.take() {
            job.cancel.cancel();
        }
    }

    /// Starts computing the region of `key` (a running job is cancelled first); `waker` is
    /// repainted when it ends.
    pub fn start(&mut self, key: RegionKey, waker: Option<egui::Context>) -> Result<(), AppError> {
        self.cancel();
        let runner = key.runner()?;
        let cancel = CancelToken::new();
        #[cfg(not(target_arch = "wasm32"))]
        {
            let (tx, rx) = std::sync::mpsc::channel();
            let stop = cancel.clone();
            let thread = std::thread::Builder::new()
                .name(REGION_LABEL.to_string())
                .spawn(move || {
                    let mut runner = runner;
                    let mut last = std::time::Instant::now();
                    while !runner.step(REGION_BATCH, &stop) {
                        if last.elapsed().as_millis() >= PROGRESS_INTERVAL_MS {
                            last = std::time::Instant::now();
                            // No repaint asked: the frame loop wakes every BUSY_POLL while
                            // the job runs, which is often enough for a progress line.
                            if tx.send(RegionMsg::Progress(runner.progress())).is_err() {
                                return;
                            }
                        }
                    }
                    let result = match runner.finish() {
                        Some(r) => r.map_err(AppError::from),
                        None => Err(AppError::Worker("the region ended unfinished".into())),
                    };
                    let _ = tx.send(RegionMsg::Done(result));
                    if let Some(ctx) = &waker {
                        ctx.request_repaint();
                    }
                })
                .map_err(|e| AppError::Worker(e.to_string()))?;
            self.job = Some(RegionJob {
                key,
                progress: 0.0,
                cancel,
                rx,
                thread: Some(thread),
            });
        }
        #[cfg(target_arch = "wasm32")]
        {
            let _ = waker;
            self.job = Some(RegionJob {
                key,
                progress: 0.0,
                cancel,
                runner: Some(Box::new(runner)),
            });
        }
        Ok(())
    }

    /// Advances the job (wasm32: its slices of this frame) and collects its reports: its
    /// progress while it runs, its result once it ended. Asks `ctx` for the frames it needs.
    pub fn poll(&mut self, ctx: &egui::Context) -> Option<RegionDone> {
        let job = self.job.as_mut()?;
        #[cfg(not(target_arch = "wasm32"))]
        let result = {
            let mut out = None;
            loop {
                match job.rx.try_recv() {
                    Ok(RegionMsg::Progress(p)) => job.progress = p,
                    Ok(RegionMsg::Done(r)) => {
                        out = Some(r);
                        break;
                    }
                    Err(std::sync::mpsc::TryRecvError::Empty) => break,
                    Err(std::sync::mpsc::TryRecvError::Disconnected) => {
                        out = Some(Err(AppError::Worker("the region's worker stopped".into())));
                        break;
                    }
                }
            }
            match out {
                Some(r) => {
                    if let Some(t) = job.thread.take() {
                        let _ = t.join();
                    }
                    Some(r)
                }
                None => {
                    ctx.request_repaint_after(BUSY_POLL);
                    None
                }
            }
        };
        #[cfg(target_arch = "wasm32")]
        let result = {
            let runner = job.runner.as_mut()?;
            let cancel = job.cancel.clone();
            run_for(WEB_JOB_BUDGET_MS, || runner.step(1, &cancel));
            job.progress = runner.progress();
            if runner.is_done() {
                let runner = job.runner.take()?;
                Some(match runner.finish() {
                    Some(r) => r.map_err(AppError::from),
                    None => Err(AppError::Worker("the region ended unfinished".into())),
                })
            } else {
                ctx.request_repaint();
                None
            }
        };
        let result = result?;
        let key = self.job.take()?.key;
        Some(RegionDone { key, result })
    }
}

/// Keeps the region's job in step with `derived` (module docs): cancels a job whose key is not
/// the current one, starts one where `shown` (the plane view is drawn) and the current region
/// is neither computed nor computing, and brings its progress and result into `derived`.
/// Returns the message line's text where it has one (a failed start, a failed region).
pub fn drive_region(
    jobs: &mut RegionJobs,
    derived: &mut Derived,
    shown: bool,
    ctx: &egui::Context,
) -> Option<String> {
    let key = derived.region_key();
    if jobs.key().is_some_and(|k| *k != key) {
        jobs.cancel();
    }
    let mut message = None;
    if shown && !jobs.busy() && derived.region_needed() == Some(key) {
        match jobs.start(key, Some(ctx.clone())) {
            Ok(()) => derived.region_progress(key, 0.0),
            Err(e) => {
                message = Some(format!("{REGION_LABEL}: {e}"));
                derived.apply_region(key, Err(e));
            }
        }
    }
    match jobs.poll(ctx) {
        Some(RegionDone { key, result }) => {
            if let Err(e) = &result
                && *e != AppError::Analysis(robust_servo_core::analysis::AnalysisError::Cancelled)
            {
                message = Some(format!("{REGION_LABEL}: {e}"));
            }
            derived.apply_region(key, result);
        }
        None => {
            if let Some(job) = &jobs.job {
                derived.region_progress(job.key, job.progress);
            }
        }
    }
    message
}
