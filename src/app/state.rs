//! The app's state: the persistent [`Session`] (what the user chose) and the [`Derived`]
//! results (what the library computes from it).
//!
//! Only [`Session`] is serialised (eframe persistence, the browser's local storage, session
//! JSON files). [`Derived`] is
//! recomputed by calling library functions, and only the part its changed inputs invalidate:
//!
//! | input changed | recomputed |
//! | --- | --- |
//! | family | plant, [`DesignSearch`] (its lambda-free [`crate::analysis::CurveCache`]), lambda_min by both tests (in deferred mode over the next frames, [`Derived::advance_lambda_min`]), then everything below |
//! | lambda | controller, curves (from the cached CurveCache), peaks, nominal Nyquist curve, ribbon (while shown), step responses (the family band while shown), then below |
//! | omega | the [`FrequencyAnalysis`] at w and its fill parameters |

use crate::analysis::design::{LambdaMin, LambdaMinSearch, RobustnessTest};
use crate::analysis::{Curves, DesignSearch, FrequencyAnalysis, Peaks, ValueSet, Verdicts};
/// The renderer's input type (re-exported for the panels and tests that built it from here).
pub use crate::app::render::valueset_fill::FillParams;
use crate::model::{Family, ImcPd, UncertainPlant, loop_response};
use crate::sim::{
    ServoParams, StepResponse, simulate_step_linear, simulate_step_linear_plant,
    simulate_step_nonlinear,
};
use num_complex::Complex64;
use serde::{Deserialize, Serialize};

/// lambda slider range for the paper's family, seconds (log scale); other families get it
/// divided by [`crate::analysis::frequency::display_scale`] ([`lambda_range_s`]).
pub const LAMBDA_RANGE_S: (f64, f64) = (0.05, 2.0);
/// w slider and curve-view range for the paper's family, rad/s (log scale); other families
/// get it times [`crate::analysis::frequency::display_scale`] ([`omega_range_rad_s`]).
pub const OMEGA_RANGE_RAD_S: (f64, f64) = (0.1, 300.0);

/// The lambda slider's range for a family (s), widened to include `extra` values (the
/// lambda_min of both tests, the current lambda) within a factor of 2.
pub fn lambda_range_s(plant: &UncertainPlant, extra: &[f64]) -> (f64, f64) {
    let f = crate::analysis::frequency::display_scale(plant);
    let (mut lo, mut hi) = (LAMBDA_RANGE_S.0 / f, LAMBDA_RANGE_S.1 / f);
    for &x in extra.iter().filter(|x| x.is_finite() && **x > 0.0) {
        lo = lo.min(x / 2.0);
        hi = hi.max(x * 2.0);
    }
    (lo, hi)
}

/// The w slider's and the curve view's range for a family, rad/s.
pub fn omega_range_rad_s(plant: &UncertainPlant) -> (f64, f64) {
    let f = crate::analysis::frequency::display_scale(plant);
    (OMEGA_RANGE_RAD_S.0 * f, OMEGA_RANGE_RAD_S.1 * f)
}
/// The paper's design, lambda = 0.265 s.
pub const PAPER_LAMBDA_S: f64 = 0.265;
/// Frequencies of the ribbon of value sets along the nominal Nyquist curve.
pub const RIBBON_OMEGA_RAD_S: (f64, f64, usize) = (1.0, 40.0, 28);
/// Points per edge polyline drawn by egui's painter.
const EDGE_POLYLINE_POINTS: usize = 96;

/// Which view fills the central area.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum View {
    /// Nyquist plane, curves and step responses together.
    #[default]
    Overview,
    Nyquist,
    Curves,
    Steps,
    Family,
}

impl View {
    pub const ALL: [View; 5] = [
        View::Overview,
        View::Nyquist,
        View::Curves,
        View::Steps,
        View::Family,
    ];
    pub fn label(self) -> &'static str {
        match self {
            View::Overview => "Overview",
            View::Nyquist => "Nyquist plane",
            View::Curves => "Curves over w",
            View::Steps => "Step responses",
            View::Family => "Family & identification",
        }
    }
}

/// Light or dark theme.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum ThemeChoice {
    #[default]
    Light,
    Dark,
}

/// A rectangle of the Nyquist plane chosen by pan / zoom (None in the session: fit automatically).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct NyquistBox {
    pub center_re: f64,
    pub center_im: f64,
    /// Nyquist units per screen point.
    pub units_per_point: f64,
}

/// What the views show.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ViewOptions {
    pub show_ribbon: bool,
    pub show_members: bool,
    pub show_disk: bool,
    pub show_nominal_curve: bool,
    pub show_l_curve: bool,
    pub show_t0_curve: bool,
    pub normalised_steps: bool,
    pub show_linear_band: bool,
    /// Step amplitudes, revolutions.
    pub step_amplitudes_rev: Vec<f64>,
}

impl Default for ViewOptions {
    fn default() -> Self {
        Self {
            show_ribbon: false,
            show_members: true,
            show_disk: true,
            show_nominal_curve: true,
            show_l_curve: false,
            show_t0_curve: false,
            normalised_steps: false,
            show_linear_band: true,
            step_amplitudes_rev: vec![0.25, 0.5, 1.0],
        }
    }
}

/// Everything the user chose: the only persistent state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Session {
    pub family: Family,
    pub lambda_s: f64,
    pub omega_rad_s: f64,
    pub view: View,
    pub theme: ThemeChoice,
    pub options: ViewOptions,
    pub nyquist_box: Option<NyquistBox>,
}

impl Default for Session {
    fn default() -> Self {
        Self {
            family: Family::table2(),
            lambda_s: PAPER_LAMBDA_S,
            omega_rad_s: 5.0,
            view: View::Overview,
            theme: ThemeChoice::Light,
            options: ViewOptions::default(),
            nyquist_box: None,
        }
    }
}

impl Session {
    /// The session as pretty JSON (the file format of Save session).
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
    }

    /// Reads a session JSON file; checks it fully before it replaces anything.
    pub fn from_json(text: &str, source: &str) -> Result<Self, String> {
        let session: Session =
            serde_json::from_str(text).map_err(|e| format!("{source}: not a session file: {e}"))?;
        session.validate().map_err(|e| format!("{source}: {e}"))?;
        Ok(session)
    }

    /// lambda and w in range, a valid family.
    pub fn validate(&self) -> Result<(), String> {
        self.family.validate().map_err(|e| e.to_string())?;
        let in_range = |v: f64, (lo, hi): (f64, f64)| v.is_finite() && v >= lo && v <= hi;
        // lambda: what the analysis accepts for this family; w: the family's w range.
        let plant = self.family.uncertain_plant();
        let [l_lo, l_hi] = crate::analysis::frequency::lambda_range_s(&plant);
        if !in_range(self.lambda_s, (l_lo, l_hi)) {
            return Err(format!(
                "lambda = {} s is outside {l_lo:.3e} .. {l_hi:.3e} s (this family's range)",
                self.lambda_s
            ));
        }
        let w_range = omega_range_rad_s(&plant);
        if !in_range(self.omega_rad_s, w_range) {
            return Err(format!(
                "w = {} rad/s is outside {} .. {} rad/s (this family's range)",
                self.omega_rad_s, w_range.0, w_range.1
            ));
        }
        let amps = &self.options.step_amplitudes_rev;
        if amps.is_empty()
            || amps.len() > 4
            || amps
                .iter()
                .any(|a| !(a.is_finite() && *a > 0.0 && *a <= 1.0))
        {
            return Err("step amplitudes: 1 to 4 values in (0, 1] rev".into());
        }
        if let Some(b) = self.nyquist_box
            && !(b.center_re.is_finite() && b.center_im.is_finite() && b.units_per_point > 0.0)
        {
            return Err("the Nyquist view box is not finite".into());
        }
        Ok(())
    }
}

/// Simulated duration of the step responses, s.
pub const STEP_DURATION_S: f64 = 2.5;
/// Seed of the nonlinear servo's sensor noise (fixed: the views are reproducible).
pub const STEP_SEED: u64 = 1;

/// One nonlinear step response or why it failed.
#[derive(Debug, Clone)]
pub struct NonlinearStep {
    pub amplitude_rev: f64,
    pub response: Result<StepResponse, String>,
}

/// The step responses at the current design.
#[derive(Debug, Clone)]
pub struct StepsData {
    pub nonlinear: Vec<NonlinearStep>,
    /// The linear nominal loop's response to a unit step (rev), or its error.
    pub linear_nominal: Result<StepResponse, String>,
    /// The family members' linear responses to a unit step: t and the pointwise min / max.
    pub band_t_s: Vec<f64>,
    pub band_lo: Vec<f64>,
    pub band_hi: Vec<f64>,
}

/// The step-response panel's data: what the simulator gave, or why there is none.
#[derive(Debug, Clone)]
pub enum StepsState {
    /// Nothing to show (with the reason).
    NotAvailable(String),
    Ready(Box<StepsData>),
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
    // The inputs these results belong to.
    family: Family,
    pub lambda_s: f64,
    pub omega_rad_s: f64,
    step_amplitudes_rev: Vec<f64>,
    /// The family band of linear responses is computed only while it is shown.
    band_shown: bool,
    /// The ribbon of value sets likewise (28 value sets per lambda change).
    ribbon_shown: bool,
    // family
    pub plant: UncertainPlant,
    pub search: DesignSearch,
    /// lambda_min by each test; None while its search is still running (deferred mode).
    pub lambda_min_disk: Option<LambdaMin>,
    pub lambda_min_cdt: Option<LambdaMin>,
    /// The searches still running (deferred mode, [`Derived::advance_lambda_min`]).
    pending_searches: Vec<LambdaMinSearch>,
    /// Deferred mode: a family change leaves both lambda_min searches to
    /// [`Derived::advance_lambda_min`] (the browser build, which has no threads, runs them a
    /// few milliseconds per frame); otherwise they are computed at once.
    defer_lambda_min: bool,
    // lambda
    pub controller: ImcPd,
    pub curves: Curves,
    pub peaks: Peaks,
    /// L0(jw) on the curve grid.
    pub nominal_curve: Vec<Complex64>,
    /// Each member's L(jw) at the current w (points in the Nyquist view).
    pub member_points: Vec<(String, Complex64)>,
    pub ribbon: Vec<FillParams>,
    pub steps: StepsState,
    // omega
    pub at_omega: FrequencyAnalysis,
    pub at_omega_fill: FillParams,
    /// A display polyline per edge image of the value set at w.
    pub edge_polylines: Vec<Vec<Complex64>>,
    pub timing: RecomputeTiming,
}

impl Derived {
    /// Computes everything for a session (its family must be valid).
    pub fn new(session: &Session) -> Result<Self, String> {
        Self::build(session, false)
    }

    fn build(session: &Session, defer_lambda_min: bool) -> Result<Self, String> {
        let clock = Stopwatch::start();
        let plant = session.family.uncertain_plant();
        let search = DesignSearch::new(&plant).map_err(|e| e.to_string())?;
        let (lambda_min_disk, lambda_min_cdt, pending_searches) = if defer_lambda_min {
            (
                None,
                None,
                vec![
                    LambdaMinSearch::new(RobustnessTest::Disk),
                    LambdaMinSearch::new(RobustnessTest::Cdt),
                ],
            )
        } else {
            (
                Some(search.lambda_min(RobustnessTest::Disk)),
                Some(search.lambda_min(RobustnessTest::Cdt)),
                Vec::new(),
            )
        };
        let controller =
            ImcPd::design(&plant.nominal, session.lambda_s).map_err(|e| e.to_string())?;
        let at_omega = FrequencyAnalysis::new(&plant, &controller, session.omega_rad_s);
        let curves = search.cache().curves(session.lambda_s);
        let peaks = search.peaks_of(&curves);
        let mut derived = Self {
            family: session.family.clone(),
            lambda_s: session.lambda_s,
            omega_rad_s: session.omega_rad_s,
            step_amplitudes_rev: session.options.step_amplitudes_rev.clone(),
            band_shown: band_shown(session),
            ribbon_shown: session.options.show_ribbon,
            curves,
            peaks,
            plant,
            search,
            lambda_min_disk,
            lambda_min_cdt,
            pending_searches,
            defer_lambda_min,
            controller,
            nominal_curve: Vec::new(),
            member_points: Vec::new(),
            ribbon: Vec::new(),
            steps: StepsState::NotAvailable(String::new()),
            at_omega_fill: FillParams::new(&at_omega.value_set),
            edge_polylines: Vec::new(),
            at_omega,
            timing: RecomputeTiming::default(),
        };
        derived.recompute_lambda(session);
        derived.timing = RecomputeTiming {
            what: if defer_lambda_min {
                "family (value-set cache; lambda_min follows) + lambda + w".to_string()
            } else {
                "family (value-set cache, lambda_min) + lambda + w".to_string()
            },
            ms: clock.elapsed_ms(),
        };
        Ok(derived)
    }

    /// Deferred mode on or off for the next family changes (the browser build: both lambda_min on the frames after a family change).
    pub fn set_defer_lambda_min(&mut self, on: bool) {
        self.defer_lambda_min = on;
    }

    /// Whether lambda_min searches are still running (deferred mode).
    pub fn lambda_min_pending(&self) -> bool {
        !self.pending_searches.is_empty()
    }

    /// Advances the running lambda_min searches by whole peak evaluations until `budget_ms`
    /// is spent (at least one evaluation); returns true while some are still running.
    pub fn advance_lambda_min(&mut self, budget_ms: f64) -> bool {
        super::jobs::run_for(budget_ms, || {
            let Some(search) = self.pending_searches.first_mut() else {
                return true;
            };
            if let Some(found) = search.step(&self.search) {
                match search.test() {
                    RobustnessTest::Disk => self.lambda_min_disk = Some(found),
                    RobustnessTest::Cdt => self.lambda_min_cdt = Some(found),
                }
                self.pending_searches.remove(0);
            }
            self.pending_searches.is_empty()
        });
        self.lambda_min_pending()
    }

    /// Brings the results up to date with the session, recomputing only what changed.
    /// Returns true when anything was recomputed.
    pub fn update(&mut self, session: &Session) -> Result<bool, String> {
        if session.family != self.family {
            *self = Self::build(session, self.defer_lambda_min)?;
            return Ok(true);
        }
        let clock = Stopwatch::start();
        // Each input invalidates its own results: lambda everything below the family's cache,
        // the step amplitudes and the band option the step responses, the ribbon option the
        // ribbon, w the value set at w.
        let what = if session.lambda_s != self.lambda_s {
            self.controller =
                ImcPd::design(&self.plant.nominal, session.lambda_s).map_err(|e| e.to_string())?;
            self.lambda_s = session.lambda_s;
            self.curves = self.search.cache().curves(session.lambda_s);
            self.peaks = self.search.peaks_of(&self.curves);
            self.recompute_lambda(session);
            "lambda (curves, peaks, L0 curve, ribbon, steps) + w".to_string()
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
            if session.omega_rad_s != self.omega_rad_s {
                self.recompute_omega(session.omega_rad_s);
                parts.push("w (value set, disk, CPR)");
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

    /// The lambda-dependent part below the curves and peaks, then the w part.
    fn recompute_lambda(&mut self, session: &Session) {
        let c = self.controller;
        self.nominal_curve = self
            .search
            .cache()
            .grid
            .omega_rad_s
            .iter()
            .map(|&w| loop_response(&self.plant.nominal, &c, w))
            .collect();
        self.recompute_ribbon(session);
        self.recompute_steps(session);
        self.recompute_omega(session.omega_rad_s);
    }

    /// The ribbon of value sets, only while it is shown (empty otherwise); its frequencies move
    /// with the family's display range like the w slider's.
    fn recompute_ribbon(&mut self, session: &Session) {
        let c = self.controller;
        self.ribbon_shown = session.options.show_ribbon;
        let (w0, w1, n) = RIBBON_OMEGA_RAD_S;
        let scale = crate::analysis::frequency::display_scale(&self.plant);
        self.ribbon = match session.options.show_ribbon {
            true => crate::analysis::OmegaGrid::log_space(w0 * scale, w1 * scale, n)
                .map(|g| g.omega_rad_s)
                .unwrap_or_default()
                .into_iter()
                .map(|w| FillParams::new(&ValueSet::new(&self.plant, &c, w)))
                .collect(),
            false => Vec::new(),
        };
    }

    /// The step responses at the current controller and amplitudes (the band while shown).
    fn recompute_steps(&mut self, session: &Session) {
        self.step_amplitudes_rev = session.options.step_amplitudes_rev.clone();
        self.band_shown = band_shown(session);
        self.steps = steps_for(session, &self.plant, &self.controller);
    }

    fn recompute_omega(&mut self, omega_rad_s: f64) {
        let c = self.controller;
        self.omega_rad_s = omega_rad_s;
        self.at_omega = FrequencyAnalysis::new(&self.plant, &c, omega_rad_s);
        self.at_omega_fill = FillParams::new(&self.at_omega.value_set);
        self.edge_polylines = self
            .at_omega
            .value_set
            .edges
            .iter()
            .map(|e| e.shape.polyline(EDGE_POLYLINE_POINTS))
            .collect();
        self.member_points = self
            .family
            .members
            .iter()
            .map(|m| (m.label.clone(), loop_response(&m.params, &c, omega_rad_s)))
            .collect();
    }

    /// The family these results belong to.
    pub fn family(&self) -> &Family {
        &self.family
    }

    /// The nearest edge image to z (index, exact distance in Nyquist units: the library's).
    pub fn nearest_edge(&self, z: Complex64) -> Option<(usize, f64)> {
        self.at_omega.value_set.nearest_edge(z)
    }

    /// The lambda slider's range: the family's, widened to both lambda_min and lambda.
    pub fn lambda_slider_range_s(&self) -> (f64, f64) {
        let mut extra = vec![self.lambda_s];
        extra.extend(
            [self.lambda_min_disk, self.lambda_min_cdt]
                .iter()
                .filter_map(|m| m.and_then(|m| m.lambda_s())),
        );
        lambda_range_s(&self.plant, &extra)
    }

    /// The w slider's and curve view's range, rad/s.
    pub fn omega_range_rad_s(&self) -> (f64, f64) {
        omega_range_rad_s(&self.plant)
    }

    /// Both verdicts at the current lambda, decided by the library
    /// ([`crate::analysis::verdict`]: robust iff the nominal loop is stable and the peak < 1).
    pub fn verdicts(&self) -> Verdicts {
        Verdicts::of(&self.plant.nominal, self.lambda_s, &self.peaks)
    }

    /// The curves as CSV (the columns of the `curves` command).
    pub fn curves_csv(&self) -> String {
        let mut out = String::from("omega,l,T0,T0_l,rho_c,kN\n");
        for p in &self.curves.points {
            out.push_str(&format!(
                "{},{},{},{},{},{}\n",
                p.omega_rad_s, p.l_mult, p.t0_abs, p.t0_l, p.rho_c, p.k_n
            ));
        }
        out
    }
}

/// The band of the members' linear responses is drawn (normalised view, band on).
fn band_shown(session: &Session) -> bool {
    session.options.show_linear_band && session.options.normalised_steps
}

/// The step responses at the current design: the nonlinear servo for each amplitude, the
/// linear nominal loop and the band of the members' linear loops (src/sim).
fn steps_for(session: &Session, plant: &UncertainPlant, controller: &ImcPd) -> StepsState {
    let servo = ServoParams::default();
    let nonlinear = session
        .options
        .step_amplitudes_rev
        .iter()
        .map(|&a| NonlinearStep {
            amplitude_rev: a,
            response: simulate_step_nonlinear(&servo, controller, a, STEP_DURATION_S, STEP_SEED)
                .map_err(|e| e.to_string()),
        })
        .collect();
    let linear_nominal = simulate_step_linear(&plant.nominal, controller, 1.0, STEP_DURATION_S)
        .map_err(|e| e.to_string());
    // The members' linear responses cost most of a lambda change: only while the band shows.
    let members = if band_shown(session) {
        session.family.members.as_slice()
    } else {
        &[]
    };
    let responses: Vec<_> = members
        .iter()
        .filter_map(|m| {
            simulate_step_linear_plant(&m.params, controller, 1.0, STEP_DURATION_S).ok()
        })
        .collect();
    let band = crate::sim::ResponseBand::of(&responses);
    StepsState::Ready(Box::new(StepsData {
        nonlinear,
        linear_nominal,
        band_t_s: band.t_s,
        band_lo: band.lo_rev,
        band_hi: band.hi_rev,
    }))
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
