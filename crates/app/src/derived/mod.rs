//! The derived results: everything the library computes from the [`Session`], for the panels
//! and renderers to read. Never serialised; recomputed only where an input changed:
//!
//! | input changed | recomputed |
//! | --- | --- |
//! | family | plant, [`DesignSearch`] (its lambda-free [`robust_servo_core::analysis::CurveCache`]), lambda_min by both tests, the IMC-PD line, the conservatism ladder, then everything below |
//! | lambda | the design's analysis ([`robust_servo_core::analysis::analyse_with_curves`]), curves (from the cached CurveCache), peaks, the worst member and its L(jw), the family's margins, nominal Nyquist curve, ribbon (while shown), step responses (the family band while shown, the worst member's, both views' y ranges), then w |
//! | design (a free point of the controller plane) | the design's analysis ([`robust_servo_core::analysis::analyse_with_curves`]: verdicts, peaks, the robust gain margin, read on the family's cached value sets and l(w)), its curves on the family's grid, the worst member and its L(jw), the margins, nominal Nyquist curve, ribbon (while shown), the step responses under that controller (the servo as the rig runs it, the nominal, the family band while shown and the worst member under the continuous controller, both views' y ranges), then w; the family's cache is read, never rebuilt |
//! | step amplitudes, band option | step responses |
//! | normalised view | nothing (both views are computed with the step responses) |
//! | ribbon option | ribbon |
//! | w | the [`FrequencyAnalysis`] at w, its value set's bounding box, edge polylines, member points |
//! | lesson step, its answer, lambda, design, w | the open step's task check ([`robust_servo_core::lesson::Task::check`]) |
//! | family, the design's plane (PD, PI, or PID at its Ki; Tf) | the region of robust controllers in that plane ([`PlaneRegion`]): a job ([`crate::jobs::RegionJobs`]) started while the plane view is shown, whose result enters through [`Derived::apply_region`] for its key; never the design point within the plane |
//! | (on request) | the servo's own lambda limit (a job, [`crate::jobs`], whose result enters through [`Derived::apply_servo_limit`] for its family), kept until the family changes |
//!
//! Derived keeps no copy of lambda or w for the panels to read: they read the session. The
//! inputs its results belong to are the controller's lambda and the analysis' w (and a private
//! copy of the family, the design and the step options, to see what changed).
//!
//! The session's design is turned into the core's [`CoreDesign`] in one place
//! ([`core_design`]); every result below the family comes from the one analysis of it
//! ([`Analysis`]), which decides how to compute it. Derived never asks which design it is,
//! except for the step responses (the IMC-PD's digital form on the servo, or the rig's form of a
//! free controller: [`StepDesign::of`]).
//!
//! By concern: this file holds [`Derived`] and its recompute; `region.rs` the region of the
//! design's plane and its job's results; `steps.rs` the step responses and both views of the
//! step plot; `valueset.rs` a value set with its box of the Nyquist plane.

mod region;
mod steps;
mod valueset;

pub use region::{
    PlaneRegion, REGION_RAYS, REGION_RAYS_PID, RegionKey, RegionState, design_plane, region_rays,
};
pub use steps::{NonlinearStep, STEP_DURATION_S, STEP_SEED, StepsData, StepsState};
use steps::{StepDesign, steps_for};
pub use valueset::{BoxedValueSet, value_set_bbox};

use crate::error::AppError;
use crate::session::{Design, Session, display_lambda_range_s, display_omega_range_rad_s};
use num_complex::Complex64;
use robust_servo_core::analysis::Design as CoreDesign;
use robust_servo_core::analysis::ImcLine;
use robust_servo_core::analysis::design::{LambdaMin, RobustnessTest};
use robust_servo_core::analysis::{
    Analysis, Conservatism, Curves, DesignSearch, FamilyMargins, FrequencyAnalysis,
    RobustGainMargin, Verdicts, WorstMember, analyse_with_curves, conservatism, gain_ray,
};
use robust_servo_core::lesson::{LessonId, TaskFacts, TaskOutcome, task_omega_rad_s};
use robust_servo_core::model::{Controller, Family, ImcPd, PlantParams, UncertainPlant};
use robust_servo_core::sim::limit::ServoLimitRow;

/// Frequencies of the ribbon of value sets along the nominal Nyquist curve, for the paper's
/// family (rad/s; times [`robust_servo_core::analysis::frequency::display_scale`] for others).
pub const RIBBON_OMEGA_RAD_S: (f64, f64, usize) = (1.0, 40.0, 28);
/// Seed of the conservatism ladder's sampled members (reproducible).
pub const CONSERVATISM_SEED: u64 = 1;
/// Points per edge polyline drawn by egui's painter.
const EDGE_POLYLINE_POINTS: usize = 96;
/// A lambda within this fraction above a test's lambda_min reads "at the limit".
pub const AT_THE_LIMIT_REL: f64 = 1e-3;

/// The lambda slider's range for a family: its display range widened to both lambda_min and
/// to `lambda_s`.
fn lambda_range_for(
    plant: &UncertainPlant,
    lambda_min: [LambdaMin; 2],
    lambda_s: f64,
) -> (f64, f64) {
    let mut extra: Vec<f64> = lambda_min.iter().filter_map(|m| m.lambda_s()).collect();
    extra.push(lambda_s);
    display_lambda_range_s(plant, &extra)
}

/// How long the last recompute took and what it covered.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RecomputeTiming {
    /// What the last change recomputed (each input names its own part).
    pub what: String,
    /// Milliseconds (None where no clock is available, e.g. wasm32 without a timer crate).
    pub ms: Option<f64>,
}

/// A wall clock for the recompute time, native and web (`std::time::Instant` panics on wasm32).
struct Stopwatch {
    // web_time::Instant is std's on native and performance.now() in the browser.
    start: web_time::Instant,
}

impl Stopwatch {
    fn start() -> Self {
        Self {
            start: web_time::Instant::now(),
        }
    }
    fn elapsed_ms(&self) -> Option<f64> {
        Some(self.start.elapsed().as_secs_f64() * 1e3)
    }
}

/// Everything computed from the session.
pub struct Derived {
    // The inputs these results belong to (lambda: the controller's, w: at_omega's).
    family: Family,
    design: Design,
    step_amplitudes_rev: robust_servo_core::sim::StepAmplitudes,
    /// The family band of linear responses is computed only while it is shown.
    band_shown: bool,
    /// The ribbon of value sets is computed only while shown (28 value sets per lambda change).
    ribbon_shown: bool,
    // family
    pub plant: UncertainPlant,
    pub search: DesignSearch,
    /// lambda_min by each test (exact and lambda-free: about 1 ms in the browser, so a family
    /// change computes both at once).
    pub lambda_min_disk: LambdaMin,
    pub lambda_min_cdt: LambdaMin,
    /// The lambda slider's range, s: the family's display range widened to both lambda_min
    /// and to a lambda that an input placed outside it (a lesson step, a link, a session, a
    /// typed value). It never follows the slider itself: a drag past an end stays at the end.
    lambda_range_s: (f64, f64),
    /// The IMC-PD line in the controller plane (the family's display range of lambda).
    pub imc_line: ImcLine,
    /// lambda_min by each description of the uncertainty (or why it failed).
    pub conservatism: Result<Conservatism, AppError>,
    // lambda, design
    /// The IMC-PD of the session's lambda (the lambda slider's design; the design itself unless
    /// a free point is chosen).
    pub controller: ImcPd,
    /// The one analysis of the design over the box: verdicts, peaks, the robust gain margin.
    pub analysis: Analysis,
    /// The curves over w (under a free controller `lambda_s` is NaN: they are not lambda's).
    pub curves: Curves,
    /// The worst member (at the k_N peak; where the box is not robust, one that is unstable).
    pub worst: Option<WorstMember>,
    /// The worst margins over the box.
    pub margins: Option<FamilyMargins>,
    /// The worst member's L(jw) on the curve grid.
    pub worst_curve: Vec<Complex64>,
    /// The worst member's L(jw) at the current w.
    pub worst_point: Option<Complex64>,
    /// L0(jw) on the curve grid.
    pub nominal_curve: Vec<Complex64>,
    /// Each member's L(jw) at the current w (points in the Nyquist view).
    pub member_points: Vec<(String, Complex64)>,
    /// The ribbon of value sets along the nominal Nyquist curve (empty while not shown).
    pub ribbon: Vec<BoxedValueSet>,
    pub steps: StepsState,
    // omega
    pub at_omega: FrequencyAnalysis,
    /// The bounding box of the value set at w ([`value_set_bbox`]).
    pub at_omega_bbox: (Complex64, Complex64),
    /// A display polyline per edge image of the value set at w.
    pub edge_polylines: Vec<Vec<Complex64>>,
    /// The servo's own lambda limit at 1/4, 1/2 and 1 rev, computed on request by a job
    /// ([`crate::jobs`]; about 11 ms per amplitude in a release build, 150 ms in a debug
    /// one) and kept until the family changes; None until a result for this family came.
    pub servo_limit: Option<Result<ServoLimit, AppError>>,
    // family, the design's plane
    /// The region of robust controllers in the design's plane (None until a job was started
    /// for the current family: the plane view starts one).
    pub region: Option<PlaneRegion>,
    /// Counts the regions that entered (a renderer's cache key).
    region_generation: u64,
    // lesson
    /// The open step's task checked at the current state (None: no task open).
    pub lesson_outcome: Option<TaskOutcome>,
    /// What the outcome belongs to (lesson, step, answer, lambda, w).
    lesson_key: Option<LessonKey>,
    pub timing: RecomputeTiming,
}

/// The servo's own limit (the nonlinear servo under the IMC-PD designed on the family's
/// nominal: [`robust_servo_core::sim::limit`]) and, for comparison, the linear limit of its small-signal
/// plant.
#[derive(Debug, Clone, PartialEq)]
pub struct ServoLimit {
    pub rows: Vec<ServoLimitRow>,
    pub small_signal_limit_s: f64,
}

/// The inputs of a task's check.
#[derive(Debug, Clone, PartialEq)]
struct LessonKey {
    lesson_id: LessonId,
    step: usize,
    answer: Option<robust_servo_core::model::Param>,
    lambda_s: f64,
    design: Design,
    omega_rad_s: f64,
}

impl Derived {
    /// Computes everything for a session (its family must be valid).
    pub fn new(session: &Session) -> Result<Self, AppError> {
        let clock = Stopwatch::start();
        let plant = session.family.uncertain_plant();
        let search = DesignSearch::new(&plant)?;
        let lambda_min_disk = search.lambda_min(RobustnessTest::Disk);
        let lambda_min_cdt = search.lambda_min(RobustnessTest::Cdt);
        let lambda_range_s =
            lambda_range_for(&plant, [lambda_min_disk, lambda_min_cdt], session.lambda_s);
        let conservatism = conservatism(
            &search,
            &session.family,
            robust_servo_core::analysis::conservatism::DEFAULT_SAMPLES,
            CONSERVATISM_SEED,
        )
        .map_err(AppError::from);
        let controller = ImcPd::design(&plant.nominal(), session.lambda_s)?;
        let (lo, hi) = display_lambda_range_s(&plant, &[]);
        let imc_line = ImcLine::new(
            &plant,
            [lo, hi],
            lambda_min_cdt.lambda_s(),
            lambda_min_disk.lambda_s(),
        );
        let design = core_design(&search, session.lambda_s, &session.design)?;
        let (analysis, curves) = analyse_with_curves(&search, &design)?;
        let at_omega = design.at(&plant, session.omega_rad_s);
        let mut derived = Self {
            family: session.family.clone(),
            design: session.design,
            imc_line,
            analysis,
            step_amplitudes_rev: session.options.step_amplitudes_rev.clone(),
            band_shown: band_shown(session),
            ribbon_shown: session.options.show_ribbon,
            curves,
            plant,
            search,
            lambda_min_disk,
            lambda_min_cdt,
            lambda_range_s,
            conservatism,
            worst: None,
            margins: None,
            worst_curve: Vec::new(),
            worst_point: None,
            controller,
            nominal_curve: Vec::new(),
            member_points: Vec::new(),
            ribbon: Vec::new(),
            steps: StepsState::NotAvailable(String::new()),
            at_omega_bbox: value_set_bbox(&at_omega.value_set),
            edge_polylines: Vec::new(),
            at_omega,
            servo_limit: None,
            region: None,
            region_generation: 0,
            lesson_outcome: None,
            lesson_key: None,
            timing: RecomputeTiming::default(),
        };
        derived.recompute_lambda(session);
        derived.refresh_lesson(session);
        derived.timing = RecomputeTiming {
            what: "family (value-set cache, lambda_min, conservatism) + lambda + w".to_string(),
            ms: clock.elapsed_ms(),
        };
        Ok(derived)
    }

    /// Brings the results up to date with the session, recomputing only what changed.
    /// Returns true when anything was recomputed.
    pub fn update(&mut self, session: &Session) -> Result<bool, AppError> {
        if session.family != self.family {
            // The regions' count goes on (a renderer's cache key stays unique).
            let regions = self.region_generation;
            *self = Self::new(session)?;
            self.region_generation = regions;
            return Ok(true);
        }
        let clock = Stopwatch::start();
        let (lo, hi) = self.lambda_range_s;
        if !(lo..=hi).contains(&session.lambda_s) {
            self.fit_lambda_range(session.lambda_s);
        }
        // Each input invalidates its own results: lambda everything below the family's cache,
        // the step amplitudes and the band option the step responses, the ribbon option the
        // ribbon, w the value set at w.
        let what =
            if session.lambda_s != self.controller.lambda_s() || session.design != self.design {
                let controller = ImcPd::design(&self.plant.nominal(), session.lambda_s)?;
                let design = core_design(&self.search, session.lambda_s, &session.design)?;
                let (analysis, curves) = analyse_with_curves(&self.search, &design)?;
                self.controller = controller;
                self.design = session.design;
                self.analysis = analysis;
                self.curves = curves;
                self.recompute_lambda(session);
                self.refresh_lesson(session);
                match session.design {
                    Design::ImcPd => {
                        "lambda (curves, peaks, worst member, margins, L0 curve, ribbon, steps) + w"
                    }
                    Design::Free(_) => {
                        "design point (controller analysis, curves, worst member, margins, L0 \
                     curve, ribbon, steps) + w"
                    }
                }
                .to_string()
            } else {
                let mut parts = Vec::new();
                if session.options.step_amplitudes_rev != self.step_amplitudes_rev
                    || band_shown(session) != self.band_shown
                {
                    self.recompute_steps(session);
                    parts.push("steps");
                }
                if session.options.show_ribbon != self.ribbon_shown {
                    self.recompute_ribbon(session);
                    parts.push("ribbon");
                }
                if session.omega_rad_s != self.at_omega.omega_rad_s {
                    self.recompute_omega(session.omega_rad_s);
                    parts.push("w (value set, disk, CPR)");
                }
                if self.refresh_lesson(session) {
                    parts.push("lesson task");
                }
                if parts.is_empty() {
                    return Ok(false);
                }
                parts.join(" + ")
            };
        self.timing = RecomputeTiming {
            what,
            ms: clock.elapsed_ms(),
        };
        Ok(true)
    }

    /// The design-dependent part below the curves and peaks, then the w part.
    fn recompute_lambda(&mut self, session: &Session) {
        self.worst = self.analysis.worst_member(&self.search, None).ok();
        self.margins = self.analysis.margins(&self.search).ok();
        let grid = &self.search.cache().grid.omega_rad_s;
        self.worst_curve = match &self.worst {
            Some(w) => grid.iter().map(|&om| self.loop_at(&w.plant, om)).collect(),
            None => Vec::new(),
        };
        self.nominal_curve = grid
            .iter()
            .map(|&w| self.loop_at(&self.plant.nominal(), w))
            .collect();
        self.recompute_ribbon(session);
        self.recompute_steps(session);
        self.recompute_omega(session.omega_rad_s);
    }

    /// The ribbon of value sets, only while it is shown (empty otherwise); its frequencies move
    /// with the family's display range like the w slider's.
    fn recompute_ribbon(&mut self, session: &Session) {
        self.ribbon_shown = session.options.show_ribbon;
        let (w0, w1, n) = RIBBON_OMEGA_RAD_S;
        let scale = robust_servo_core::analysis::frequency::display_scale(&self.plant);
        self.ribbon = match session.options.show_ribbon {
            true => robust_servo_core::analysis::OmegaGrid::log_space(w0 * scale, w1 * scale, n)
                .map(|g| g.omega_rad_s)
                .unwrap_or_default()
                .into_iter()
                .map(|w| BoxedValueSet::new(self.analysis.design.value_set(&self.plant, w)))
                .collect(),
            false => Vec::new(),
        };
    }

    /// The step responses at the current controller and amplitudes (the band while shown).
    fn recompute_steps(&mut self, session: &Session) {
        self.step_amplitudes_rev = session.options.step_amplitudes_rev.clone();
        self.band_shown = band_shown(session);
        let design = StepDesign::of(&self.analysis.design);
        self.steps = steps_for(session, &self.plant, design, self.worst.as_ref());
    }

    /// The loop of member `q` under the design at `omega_rad_s`.
    fn loop_at(&self, q: &PlantParams, omega_rad_s: f64) -> Complex64 {
        self.analysis.design.loop_response(q, omega_rad_s)
    }

    fn recompute_omega(&mut self, omega_rad_s: f64) {
        self.at_omega = self.analysis.design.at(&self.plant, omega_rad_s);
        self.at_omega_bbox = value_set_bbox(&self.at_omega.value_set);
        self.edge_polylines = self
            .at_omega
            .value_set
            .edges
            .iter()
            .map(|e| e.shape.polyline(EDGE_POLYLINE_POINTS))
            .collect();
        self.member_points = self
            .family
            .members()
            .iter()
            .map(|m| (m.label.clone(), self.loop_at(&m.params, omega_rad_s)))
            .collect();
        self.worst_point = self
            .worst
            .as_ref()
            .map(|w| self.loop_at(&w.plant, omega_rad_s));
    }

    /// Checks the open step's task when its inputs changed; true when it was checked again.
    fn refresh_lesson(&mut self, session: &Session) -> bool {
        let current = session.lesson.current();
        let key = current.and_then(|(lesson, step, s)| {
            s.task.as_ref().map(|_| LessonKey {
                lesson_id: lesson.id.clone(),
                step,
                answer: session.lesson.active.as_ref().and_then(|a| a.answer),
                lambda_s: self.controller.lambda_s(),
                design: self.design,
                omega_rad_s: self.at_omega.omega_rad_s,
            })
        });
        if key == self.lesson_key {
            return false;
        }
        self.lesson_outcome = current.and_then(|(_, _, s)| s.task.as_ref()).map(|task| {
            // A cpr_edge task asks about its own w: the analysis there (the one at the
            // current w when they coincide).
            let at_task = task_omega_rad_s(task).map(|w| {
                if w == self.at_omega.omega_rad_s {
                    self.at_omega.clone()
                } else {
                    self.analysis.design.at(&self.plant, w)
                }
            });
            let facts = TaskFacts::from_results(
                &self.family,
                self.controller.lambda_s(),
                self.at_omega.omega_rad_s,
                self.lambda_min_disk.lambda_s(),
                self.lambda_min_cdt.lambda_s(),
                &self.analysis.verdicts,
                &self.analysis.peaks,
                at_task.as_ref(),
                key.as_ref().and_then(|k| k.answer),
                self.design_controller().kp(),
            );
            task.check(&facts)
        });
        self.lesson_key = key;
        true
    }

    /// Takes the servo's own lambda limit computed for `family` (a job's result:
    /// [`crate::jobs`]) when `family` is still this one's; returns whether it was taken
    /// (a result for another family is dropped).
    pub fn apply_servo_limit(
        &mut self,
        family: &Family,
        result: Result<ServoLimit, AppError>,
    ) -> bool {
        if *family != self.family {
            return false;
        }
        self.servo_limit = Some(result);
        true
    }

    /// The family these results belong to.
    pub fn family(&self) -> &Family {
        &self.family
    }

    /// The nearest edge image to z (index, exact distance in Nyquist units: the library's).
    pub fn nearest_edge(&self, z: Complex64) -> Option<(usize, f64)> {
        self.at_omega.value_set.nearest_edge(z)
    }

    /// The lambda slider's range, s (see the field: fixed while the slider moves).
    pub fn lambda_slider_range_s(&self) -> (f64, f64) {
        self.lambda_range_s
    }

    /// Sets the lambda slider's range for a lambda placed by an input: the family's range
    /// with both lambda_min, widened to `lambda_s` where it lies outside.
    pub fn fit_lambda_range(&mut self, lambda_s: f64) {
        self.lambda_range_s = lambda_range_for(
            &self.plant,
            [self.lambda_min_disk, self.lambda_min_cdt],
            lambda_s,
        );
    }

    /// Whether lambda lies on the robust side of a test's lambda_min, within
    /// [`AT_THE_LIMIT_REL`] of it (a snap lands there).
    pub fn at_the_limit(&self, test: RobustnessTest) -> bool {
        let Some(lambda_s) = self.analysis.design.lambda_s() else {
            return false;
        };
        self.lambda_min(test)
            .lambda_s()
            .is_some_and(|m| m > 0.0 && lambda_s > m && lambda_s <= m * (1.0 + AT_THE_LIMIT_REL))
    }

    /// lambda_min of a test.
    pub fn lambda_min(&self, test: RobustnessTest) -> LambdaMin {
        match test {
            RobustnessTest::Disk => self.lambda_min_disk,
            RobustnessTest::Cdt => self.lambda_min_cdt,
        }
    }

    /// The w slider's and curve view's range, rad/s.
    pub fn omega_range_rad_s(&self) -> (f64, f64) {
        display_omega_range_rad_s(&self.plant)
    }

    /// The controller the views analyse: the free point's, else the IMC-PD of lambda.
    pub fn design_controller(&self) -> Controller {
        self.analysis.controller
    }

    /// The robust gain margin along the ray through a controller of the plane (the hover
    /// readout: its margin, frequency and the member on the boundary), from the library's
    /// gain ray.
    pub fn ray_margin(&self, c: &Controller) -> Result<RobustGainMargin, AppError> {
        c.check_loop(&self.plant)
            .map_err(crate::session::SessionError::from)?;
        Ok(gain_ray(&self.plant, c)?.margin())
    }

    /// Both verdicts at the current design, decided by the library's one analysis.
    pub fn verdicts(&self) -> Verdicts {
        self.analysis.verdicts
    }

    /// The curves as CSV (the columns of the `curves` command).
    pub fn curves_csv(&self) -> String {
        // The CLI's writer (the csv crate's): the same columns and numbers as `curves --csv`.
        self.curves.to_csv_string()
    }
}

/// The core's design of the session's: the IMC-PD of lambda, or the free point's controller
/// (checked for the family's loops). The one place the app turns its design into the
/// library's.
pub fn core_design(
    search: &DesignSearch,
    lambda_s: f64,
    design: &Design,
) -> Result<CoreDesign, AppError> {
    match design {
        Design::ImcPd => Ok(CoreDesign::imc_pd(search, lambda_s)?),
        Design::Free(f) => {
            let controller = f.controller();
            controller
                .check_loop(search.plant())
                .map_err(crate::session::SessionError::from)?;
            Ok(CoreDesign::Free(controller))
        }
    }
}

/// The band of the members' linear responses is drawn (in either view).
fn band_shown(session: &Session) -> bool {
    session.options.show_linear_band
}

/// What the Nyquist view's hover readout says about a point.
#[derive(Debug, Clone, PartialEq)]
pub struct HoverInfo {
    /// z in V(jw) by the exact membership test.
    pub inside: bool,
    /// The label of the nearest edge image when it is within the pick distance.
    pub near_edge: Option<String>,
}

impl Derived {
    /// The hover readout at z; edges within `pick_distance` (Nyquist units) are named.
    pub fn hover_info(&self, z: Complex64, pick_distance: f64) -> HoverInfo {
        let near_edge = self
            .nearest_edge(z)
            .filter(|&(_, d)| d <= pick_distance)
            .and_then(|(i, _)| self.at_omega.value_set.edges.get(i))
            .map(|e| e.id.label());
        HoverInfo {
            inside: self.at_omega.value_set.contains(z),
            near_edge,
        }
    }
}
