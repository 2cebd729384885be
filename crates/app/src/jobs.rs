//! Heavy work off the UI frame: identification of a record, the simulated campaign and the
//! servo's own lambda limit, one job at a time ([`IdentState`]), and the region of robust
//! controllers in the design's plane ([`RegionJobs`]).
//!
//! Each kind of job is written once, as resumable work: a small wrapper of the library's
//! runner ([`CampaignRunner`]: one simulation or one fit per step; [`IdentifyRunner`]: one
//! experiment's fit; [`ServoLimitRunner`]: one step simulation; [`RegionRunner`]: one ray)
//! behind the private `Work` trait, whose `step` does one slice and returns the progress,
//! `is_done` says when the slices are over, `detail` says what it does now ("amplitude 2 of 3
//! (0.5 rev)") and `finish` gives the job's output. Everything a job gives is computed by its
//! work, the campaign's comparison with Table 2 included (in its `finish`), so the frame only
//! stores it.
//!
//! One driver, the private `Task`, decides where the work runs (`Task::spawn`, `Task::poll`):
//! * natively, on a worker thread that steps it to its end and then finishes it. A step there
//!   may do a batch of units in parallel where the work has them ([`REGION_BATCH`] rays of
//!   the region, as many experiments' fits as the machine has threads). The worker reports
//!   its progress over a channel at most every `PROGRESS_INTERVAL_MS` and its output when it
//!   ended, waking the frame loop (the context's repaint) with each report (a region job's
//!   progress wakes nothing: the frame loop's own `BUSY_POLL` while a job runs is often
//!   enough for the plane's progress line, and notices a worker that ended without a report);
//! * on wasm32 (no threads), inside the frame loop: each frame runs steps of one unit for
//!   [`WEB_JOB_BUDGET_MS`] (at least one) and asks for the next frame, so the page never
//!   freezes and the progress bar moves; the `finish` gets a frame of its own (the
//!   campaign's comparison with Table 2 is two lambda_min searches).
//!
//! The app polls [`IdentState::poll`] and [`drive_region`] once per frame.
//!
//! Cancel sets the job's [`CancelToken`]; the work checks it between its units (and inside a
//! fit at every model evaluation), ends with "cancelled", and the job is gone once its
//! work has ended: [`IdentState::busy`] stays true until then. Nothing the app held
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
//! moving inside its plane changes no key. Its progress enters [`Derived`] with each poll.

use super::AppError;
use super::derived::{Derived, RegionKey, ServoLimit};
use eframe::egui;
use robust_servo_core::analysis::region::RegionRunner;
use robust_servo_core::cancel::CancelToken;
use robust_servo_core::ident::calibration::{CalibrationError, CalibrationReport};
use robust_servo_core::ident::{
    CampaignResult, CampaignRunner, IdentError, Identification, IdentifyRunner, Record,
};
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
/// Rays per step of the region's work on a worker thread (in parallel inside a step).
pub const REGION_BATCH: usize = 16;

/// Why a job was cancelled: the user's Cancel, or a family change under the servo limit.
pub const CANCELLED: &str = "cancelled";
pub const DISCARDED_FAMILY_CHANGED: &str = "discarded (the family changed)";

/// The labels of the jobs (the progress bar's text, the message line's "... cancelled").
pub const IDENTIFY_LABEL: &str = "Identifying the record";
pub const CAMPAIGN_LABEL: &str = "Simulated campaign";
pub const SERVO_LIMIT_LABEL: &str = "Servo's lambda limit";
/// The region job's label (the plane's progress line, its worker thread's name).
pub const REGION_LABEL: &str = "Region of robust controllers";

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

// The work of each kind of job, written once; `Task` below runs it.

/// How much one step of a job's work does where the work has several units to do at once.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Slice {
    /// A batch of units, in parallel inside the step (a worker thread).
    Batch,
    /// One unit (a slice of a frame).
    One,
}

/// A job's work, resumable: stepped until it is done, then finished once.
trait Work {
    /// What the job gives.
    type Output;

    /// Does one slice of the work (nothing once done); returns the progress in [0, 1].
    fn step(&mut self, slice: Slice) -> f64;

    /// Whether the slices are over (done, failed or cancelled): [`Work::finish`] comes next.
    fn is_done(&self) -> bool;

    /// What the work does now, for the progress line.
    fn detail(&self) -> Option<String> {
        None
    }

    /// The job's output, once done: its result, its error, or that it was cancelled.
    fn finish(self: Box<Self>) -> Self::Output;
}

/// Identifying a record: one experiment's fit per step, or natively a batch of them (one per
/// thread of the machine) in parallel.
struct IdentifyWork {
    runner: IdentifyRunner,
    batch: usize,
}

impl IdentifyWork {
    fn new(record: Record, cancel: CancelToken) -> Self {
        Self {
            runner: IdentifyRunner::with_options(record, APP_IDENTIFY_OPTIONS).with_cancel(cancel),
            batch: std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get),
        }
    }
}

impl Work for IdentifyWork {
    type Output = JobOutput;

    fn step(&mut self, slice: Slice) -> f64 {
        match slice {
            Slice::Batch => self.runner.step_batch(self.batch),
            Slice::One => self.runner.step(),
        }
    }

    fn is_done(&self) -> bool {
        self.runner.is_done()
    }

    fn finish(mut self: Box<Self>) -> JobOutput {
        match self.runner.take_result() {
            Some(Err(IdentError::Cancelled)) => JobOutput::Cancelled,
            Some(out) => JobOutput::Identified(out.map_err(AppError::from)),
            None => JobOutput::Identified(Err(AppError::Worker(
                "the identification ended without a result".into(),
            ))),
        }
    }
}

/// The simulated campaign: one simulation or one fit per step; its finish compares the
/// campaign with Table 2 (two lambda_min searches).
struct CampaignWork {
    runner: CampaignRunner,
}

impl Work for CampaignWork {
    type Output = JobOutput;

    fn step(&mut self, _: Slice) -> f64 {
        self.runner.step()
    }

    fn is_done(&self) -> bool {
        self.runner.is_done()
    }

    fn finish(self: Box<Self>) -> JobOutput {
        match (self.runner.result(), self.runner.error()) {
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
}

/// The servo limit's work: the table's runner (one step simulation per step) and the family
/// its result belongs to.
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
}

impl Work for ServoLimitWork {
    type Output = JobOutput;

    fn step(&mut self, _: Slice) -> f64 {
        self.runner.step();
        self.runner.progress()
    }

    fn is_done(&self) -> bool {
        self.runner.is_done()
    }

    /// Which amplitude is searched.
    fn detail(&self) -> Option<String> {
        let (i, n) = self.runner.amplitude();
        Some(match FIG7_AMPLITUDES_REV.get(i) {
            Some(a) => format!("amplitude {} of {n} ({a} rev)", i + 1),
            None => format!("amplitude {n} of {n}"),
        })
    }

    /// The rows with the small-signal limit beside them, for the family computed for.
    fn finish(mut self: Box<Self>) -> JobOutput {
        let result = match self.runner.take_result() {
            None | Some(Err(LambdaLimitError::Cancelled)) => return JobOutput::Cancelled,
            Some(Err(e)) => Err(limit_error(e)),
            Some(Ok(rows)) => ServoParams::default()
                .small_signal_plant()
                .map_err(AppError::from)
                .and_then(|q| linear_lambda_limit(&q, &self.nominal).map_err(AppError::from))
                .map(|small_signal_limit_s| ServoLimit {
                    rows,
                    small_signal_limit_s,
                }),
        };
        JobOutput::ServoLimit {
            family: self.family,
            result,
        }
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

/// The region of a key: one ray per step, or natively [`REGION_BATCH`] rays in parallel (the
/// lattice's points likewise, by chunks).
struct RegionWork {
    runner: RegionRunner,
    cancel: CancelToken,
}

impl Work for RegionWork {
    type Output = Result<robust_servo_core::analysis::Region, AppError>;

    fn step(&mut self, slice: Slice) -> f64 {
        let units = match slice {
            Slice::Batch => REGION_BATCH,
            Slice::One => 1,
        };
        self.runner.step(units, &self.cancel);
        self.runner.progress()
    }

    fn is_done(&self) -> bool {
        self.runner.is_done()
    }

    fn finish(self: Box<Self>) -> Self::Output {
        match self.runner.finish() {
            Some(r) => r.map_err(AppError::from),
            None => Err(AppError::Worker("the region ended unfinished".into())),
        }
    }
}

// Where the work runs: the one place that tells the native build from the browser's.

/// The steps of this target: batches on the native worker thread, single units in the
/// browser's frames.
const SLICE: Slice = if cfg!(target_arch = "wasm32") {
    Slice::One
} else {
    Slice::Batch
};

/// When a native worker wakes the frame loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Wake {
    /// With each progress report and when it ended.
    EachReport,
    /// Only when it ended (the frame loop's busy poll shows the progress).
    AtEnd,
}

/// What a native worker sends.
#[cfg(not(target_arch = "wasm32"))]
enum TaskMsg<O> {
    Progress {
        progress: f64,
        detail: Option<String>,
    },
    Done(O),
}

/// A job's work where it runs (module docs): natively on its worker thread, on wasm32 in the
/// frames that poll it. It holds what the work last reported.
struct Task<O> {
    /// In [0, 1].
    progress: f64,
    /// What the work does now ([`Work::detail`]), once it said.
    detail: Option<String>,
    #[cfg(not(target_arch = "wasm32"))]
    rx: std::sync::mpsc::Receiver<TaskMsg<O>>,
    #[cfg(not(target_arch = "wasm32"))]
    thread: Option<std::thread::JoinHandle<()>>,
    /// The work, until its finish.
    #[cfg(target_arch = "wasm32")]
    work: Option<Box<dyn Work<Output = O>>>,
}

impl<O: Send + 'static> Task<O> {
    /// Starts `work`: natively on a thread named `name`, which wakes `waker` as `wake` says;
    /// on wasm32 its first slices run in the next poll.
    fn spawn<W>(
        name: &'static str,
        work: W,
        waker: Option<egui::Context>,
        wake: Wake,
    ) -> Result<Self, AppError>
    where
        W: Work<Output = O> + Send + 'static,
    {
        let detail = work.detail();
        #[cfg(not(target_arch = "wasm32"))]
        {
            let (tx, rx) = std::sync::mpsc::channel();
            let thread = std::thread::Builder::new()
                .name(name.to_string())
                .spawn(move || work_on_thread(Box::new(work), &tx, waker.as_ref(), wake))
                .map_err(|e| AppError::Worker(e.to_string()))?;
            Ok(Self {
                progress: 0.0,
                detail,
                rx,
                thread: Some(thread),
            })
        }
        #[cfg(target_arch = "wasm32")]
        {
            let _ = (name, waker, wake);
            Ok(Self {
                progress: 0.0,
                detail,
                work: Some(Box::new(work)),
            })
        }
    }

    /// Once per frame: the work's reports (natively; the worker's thread joined once it
    /// ended) or this frame's slices (wasm32); the output once the work ended, or an error
    /// where the worker stopped without one. Asks `ctx` for the frames a running job needs.
    fn poll(&mut self, ctx: &egui::Context) -> Option<Result<O, AppError>> {
        #[cfg(not(target_arch = "wasm32"))]
        {
            use std::sync::mpsc::TryRecvError;
            let out = loop {
                match self.rx.try_recv() {
                    Ok(TaskMsg::Progress { progress, detail }) => {
                        self.progress = progress;
                        if detail.is_some() {
                            self.detail = detail;
                        }
                    }
                    Ok(TaskMsg::Done(out)) => break Ok(out),
                    Err(TryRecvError::Empty) => {
                        ctx.request_repaint_after(BUSY_POLL);
                        return None;
                    }
                    Err(TryRecvError::Disconnected) => {
                        break Err(AppError::Worker("the worker stopped".into()));
                    }
                }
            };
            // The worker sent its last message: its thread ends now.
            if let Some(t) = self.thread.take() {
                let _ = t.join();
            }
            Some(out)
        }
        #[cfg(target_arch = "wasm32")]
        {
            let work = self.work.as_mut()?;
            if work.is_done() {
                return self.work.take().map(|w| Ok(w.finish()));
            }
            let mut progress = self.progress;
            run_for(WEB_JOB_BUDGET_MS, || {
                progress = work.step(SLICE);
                work.is_done()
            });
            self.progress = progress;
            if let Some(detail) = work.detail() {
                self.detail = Some(detail);
            }
            ctx.request_repaint();
            None
        }
    }

    /// Whether the work's worker thread still runs (always false on wasm32, where the work
    /// runs inside the frames).
    fn thread_running(&self) -> bool {
        #[cfg(not(target_arch = "wasm32"))]
        return self.thread.as_ref().is_some_and(|t| !t.is_finished());
        #[cfg(target_arch = "wasm32")]
        return false;
    }
}

/// A native worker's loop: steps `work` to its end, reporting its progress at most every
/// [`PROGRESS_INTERVAL_MS`], then sends its output; wakes `waker` as `wake` says. Stops early
/// where nobody listens any more (the job was dropped).
#[cfg(not(target_arch = "wasm32"))]
fn work_on_thread<W: Work + ?Sized>(
    mut work: Box<W>,
    tx: &std::sync::mpsc::Sender<TaskMsg<W::Output>>,
    waker: Option<&egui::Context>,
    wake: Wake,
) {
    let mut last = None::<std::time::Instant>;
    while !work.is_done() {
        let progress = work.step(SLICE);
        if work.is_done() || last.is_some_and(|t| t.elapsed().as_millis() < PROGRESS_INTERVAL_MS) {
            continue;
        }
        last = Some(std::time::Instant::now());
        let detail = work.detail();
        if tx.send(TaskMsg::Progress { progress, detail }).is_err() {
            return;
        }
        if wake == Wake::EachReport
            && let Some(ctx) = waker
        {
            ctx.request_repaint();
        }
    }
    let _ = tx.send(TaskMsg::Done(work.finish()));
    if let Some(ctx) = waker {
        ctx.request_repaint();
    }
}

/// Runs `step`, which returns true once the work is done, until it is done or `budget_ms` is
/// spent, and at least once (so that a slow machine still makes progress): the browser
/// build's share of a job per frame.
pub fn run_for(budget_ms: f64, mut step: impl FnMut() -> bool) {
    let start = web_time::Instant::now();
    while !step() && start.elapsed().as_secs_f64() * 1e3 < budget_ms {}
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
    task: Task<JobOutput>,
}

impl Job {
    /// Whether the job's worker thread still runs (always false on wasm32, where the job's
    /// work runs inside the frames).
    pub fn thread_running(&self) -> bool {
        self.task.thread_running()
    }
}

/// The identification side of the app: the last record, results, the running job.
#[derive(Default)]
pub struct IdentState {
    pub record: Option<Record>,
    pub identification: Option<Identification>,
    pub campaign: Option<CampaignResult>,
    /// The campaign's family beside Table 2, computed with the campaign by its work.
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

    /// Refuses a second job.
    fn check_idle(&self) -> Result<(), AppError> {
        if self.busy() {
            return Err(AppError::Unavailable("a job is already running"));
        }
        Ok(())
    }

    /// Starts identifying the loaded record; `waker` is repainted with each report.
    pub fn start_identification(&mut self, waker: Option<egui::Context>) -> Result<(), AppError> {
        self.check_idle()?;
        let record = self
            .record
            .clone()
            .ok_or(AppError::Unavailable("open a record CSV first"))?;
        self.error = None;
        let cancel = CancelToken::new();
        let work = IdentifyWork::new(record, cancel.clone());
        self.start(IDENTIFY_LABEL, JobKind::Identify, cancel, work, waker)
    }

    /// Starts the simulated identification campaign (Tables 1 and 2 analogue).
    pub fn start_campaign(&mut self, waker: Option<egui::Context>) -> Result<(), AppError> {
        self.check_idle()?;
        self.error = None;
        let cancel = CancelToken::new();
        let runner =
            CampaignRunner::new(ServoParams::default(), CAMPAIGN_SEED).with_cancel(cancel.clone());
        let work = CampaignWork { runner };
        self.start(CAMPAIGN_LABEL, JobKind::Campaign, cancel, work, waker)
    }

    /// Starts finding the servo's own lambda limit for `family` (the current one).
    pub fn start_servo_limit(
        &mut self,
        family: Family,
        waker: Option<egui::Context>,
    ) -> Result<(), AppError> {
        self.check_idle()?;
        let cancel = CancelToken::new();
        let work = ServoLimitWork::new(family.clone(), cancel.clone());
        let kind = JobKind::ServoLimit(family);
        self.start(SERVO_LIMIT_LABEL, kind, cancel, work, waker)
    }

    /// Starts `work` as the job (its task wakes `waker` with each report).
    fn start(
        &mut self,
        label: &'static str,
        kind: JobKind,
        cancel: CancelToken,
        work: impl Work<Output = JobOutput> + Send + 'static,
        waker: Option<egui::Context>,
    ) -> Result<(), AppError> {
        let task = Task::spawn(label, work, waker, Wake::EachReport)?;
        self.job = Some(Job {
            label,
            kind,
            progress: Some(task.progress),
            detail: task.detail.clone(),
            cancelling: false,
            cancel_reason: CANCELLED,
            cancel,
            task,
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
        let ended = job.task.poll(ctx);
        job.progress = Some(job.task.progress);
        job.detail.clone_from(&job.task.detail);
        let out = match ended? {
            Ok(out) => out,
            // The worker stopped without an output: its kind's error.
            Err(e) => match &job.kind {
                JobKind::Identify => JobOutput::Identified(Err(e)),
                JobKind::Campaign => JobOutput::Campaign(Err(e)),
                JobKind::ServoLimit(family) => JobOutput::ServoLimit {
                    family: family.clone(),
                    result: Err(e),
                },
            },
        };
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

/// A running region job: the region of `key`.
pub struct RegionJob {
    pub key: RegionKey,
    pub progress: f64,
    cancel: CancelToken,
    task: Task<Result<robust_servo_core::analysis::Region, AppError>>,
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
        let work = RegionWork {
            runner,
            cancel: cancel.clone(),
        };
        let task = Task::spawn(REGION_LABEL, work, waker, Wake::AtEnd)?;
        self.job = Some(RegionJob {
            key,
            progress: task.progress,
            cancel,
            task,
        });
        Ok(())
    }

    /// Advances the job (wasm32: its slices of this frame) and collects its reports: its
    /// progress while it runs, its result once it ended. Asks `ctx` for the frames it needs.
    pub fn poll(&mut self, ctx: &egui::Context) -> Option<RegionDone> {
        let job = self.job.as_mut()?;
        let ended = job.task.poll(ctx);
        job.progress = job.task.progress;
        let result = ended?.and_then(|region| region);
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
