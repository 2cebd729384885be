//! The design search: the peaks of both tests at one lambda, and the smallest robust lambda by
//! each test (Section 3).
//!
//! * Disk test (Eq. 21): robust iff max_w |T0(jw; lambda)| l(w) < 1.
//! * Critical direction theory (Eq. 22): robust iff max_w k_N(w; lambda) < 1.
//!
//! Both assume a stable nominal loop, lambda > 2 theta0 / pi; the verdicts are decided in
//! [`crate::analysis::verdict`].
//!
//! # Peaks at one lambda
//! On the family's grid ([`crate::analysis::frequency`]: its range follows 1/theta0, 1/lambda
//! and the loop-gain bound), extended above to w_hi(lambda) where lambda is smaller than the
//! grid was built for, and extended below a decade at a time while the maximum sits on the
//! first point (up to [`MAX_LOW_DECADES`]; if the curve still rises there, the peak is its
//! w -> 0 limit, l(0) for the disk test and for the CDT the k_N of the limiting strip
//! ([`DesignSearch::low_frequency_limit`]), reported at w = 0). The
//! best local maxima are refined by a golden-section search between their grid neighbours
//! (the curves are continuous but, for k_N, not smooth). The CDT is also evaluated exactly at
//! the phase crossovers of the box's vertices, where a thin value set gives k_N a spike that no
//! grid catches, and, for a box with one parameter uncertain, at the frequencies where a
//! vertex's loop lies on the critical line
//! ([`crate::analysis::critical_line::critical_line_events`]): such a value set is a
//! curve, k_N is positive only in windows narrower than the grid (about
//! (theta+ - theta0) / (2 theta0) wide, relative, for theta alone) and largest at their ends,
//! where a vertex leaves the critical half-line. Both tests are evaluated at the **event** of
//! lambda where there is one
//! ([`crate::analysis::stability_limit`]): a member whose loop passes through -1 at a known
//! frequency. -1 then lies in V and in the disk there, so both quantities are >= 1 at it, and
//! a peak is >= 1 exactly where the verdict ([`crate::analysis::verdict`]) fails.
//!
//! # lambda_min without a search over lambda
//! The loop scales exactly as L(jw, q; lambda) = L(jw, q; 1) / lambda, so each test's set of
//! failing lambda at one w is known in closed form from lambda-free quantities, and lambda_min
//! is a maximum over w alone (the disk test) or over the box alone (the CDT):
//!
//! * **CDT.** The CDT is exact (zero exclusion: the box is connected), so it fails at lambda iff
//!   some member is unstable. Every phase crossover of this loop is a downward crossing, so a
//!   member is stable iff lambda exceeds its first-crossover reach x_0(q), and
//!   lambda_min,CDT = max(2 theta0/pi, max over the box of x_0), attained at K+, theta+ and one
//!   tau ([`crate::analysis::stability_limit`], with the proof): a maximum over one parameter,
//!   exact for thin boxes and at any scale. x_0 = 0 for every member when theta+ = 0 (no
//!   member has a phase crossover): a delay-free family is robust for every lambda > 0.
//! * **Disk.** With s = sin(w theta0), |T0|^{-2} = 1 - 2 lambda w s + lambda^2 w^2, so
//!   |T0| l >= 1 iff w^2 lambda^2 - 2 w s lambda + 1 - l(w)^2 <= 0: the test fails at w exactly
//!   for lambda in [lambda_1(w), lambda_2(w)], lambda_{1,2} = (s -+ sqrt(s^2 + l^2 - 1)) / w
//!   (where s^2 + l^2 >= 1). lambda_min,disk = max(2 theta0/pi, sup_w lambda_2(w)). As w -> 0,
//!   lambda_2 -> infinity iff l(0) = max |K/K0 - 1| >= 1: then no lambda passes. Since
//!   lambda_2 <= (1 + l) / w <= (2 + M) / w, frequencies above (2 + M) / lambda_min cannot
//!   matter. Where l is small the band is open only in windows of half width asin(l) / theta0
//!   about the nominal's crossovers (pi/2 + 2 pi k) / theta0, narrower than any grid for a
//!   thin box: those windows are sampled too, and so is the CDT's critical frequency, where the
//!   disk (which holds V) fails as well, so that lambda_min,disk >= lambda_min,CDT always.
//!
//! The disk's maximum over w is taken on the grid (extended where the bounds above say it must
//! be) and the windows, refined by golden sections. Where the maximum is at most the nominal
//! limit, lambda_min is the nominal limit: the test holds as soon as the nominal loop is stable.

use super::AnalysisError;
use super::critical_line::critical_line_events;
use super::critical_perturbation;
use super::curves::{CurveCache, Curves, OmegaGrid, UnitFrame, unit_controller};
use super::frequency::{
    box_crossovers, lambda_range_s, log_points_above, log_points_below, loop_gain_bound,
    omega_range_rad_s, points_for,
};
use super::stability_limit::{self, Crossover};
use super::valueset::ValueSet;
use crate::model::{Controller, ImcPd, UncertainPlant, nominal_stability_limit};
use crate::numerics::maxima::{REFINED_CANDIDATES, argmax, refine_maxima, refine_maxima_with};
use num_complex::Complex64;
use serde::Serialize;
use std::f64::consts::{FRAC_PI_2, TAU};
use std::sync::OnceLock;

/// A maximum over frequency.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Peak {
    pub value: f64,
    /// Where it is attained; 0 where the peak is the w -> 0 limit of a rising curve.
    #[serde(rename = "omega")]
    pub omega_rad_s: f64,
    /// The frequency range the search covered, rad/s.
    #[serde(skip)]
    pub range_rad_s: [f64; 2],
    /// The member attaining the peak where an isolated frequency set it above the value set's
    /// own reading there (a thin box's vertex on the critical line, a member through -1); None
    /// where the critical perturbation's member does.
    #[serde(skip)]
    pub member: Option<crate::model::PlantParams>,
}

/// max_w |T0| l and max_w k_N at one lambda.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Peaks {
    pub disk: Peak,
    pub cdt: Peak,
}

impl Peaks {
    /// The frequency range both searches covered together, rad/s.
    pub fn omega_range_rad_s(&self) -> [f64; 2] {
        [
            self.disk.range_rad_s[0].min(self.cdt.range_rad_s[0]),
            self.disk.range_rad_s[1].max(self.cdt.range_rad_s[1]),
        ]
    }
}

/// Why no lambda passes a test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "cause", rename_all = "snake_case")]
pub enum NoLambdaReason {
    /// As w -> 0, |T0| l tends to l(0) = max |K/K0 - 1| >= 1 for every lambda.
    GainSpread { l_zero: f64 },
    /// The test still fails at the lowest frequency examined.
    FailsAtLowFrequency { omega_rad_s: f64 },
}

/// The smallest robust lambda of one test: the test holds for every lambda above it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum LambdaMin {
    /// The test's peak reaches 1 at `omega_rad_s` for lambda = `lambda_s`, and stays below 1
    /// for every larger lambda.
    Frequency { lambda_s: f64, omega_rad_s: f64 },
    /// The test holds as soon as the nominal loop is stable: lambda_s = 2 theta0 / pi, 0 for a
    /// delay-free nominal (robust for every lambda > 0).
    NominalLimit { lambda_s: f64 },
    /// No lambda passes.
    NoLambda { reason: NoLambdaReason },
}

impl LambdaMin {
    /// lambda_min in seconds; None where no lambda passes.
    pub fn lambda_s(&self) -> Option<f64> {
        match *self {
            LambdaMin::Frequency { lambda_s, .. } | LambdaMin::NominalLimit { lambda_s } => {
                Some(lambda_s)
            }
            LambdaMin::NoLambda { .. } => None,
        }
    }

    /// The frequency of the peak that sets it, where one does.
    pub fn omega_rad_s(&self) -> Option<f64> {
        match *self {
            LambdaMin::Frequency { omega_rad_s, .. } => Some(omega_rad_s),
            _ => None,
        }
    }

    /// Why it is not set by a peak, in words (None where it is).
    pub fn reason(&self) -> Option<String> {
        match *self {
            LambdaMin::Frequency { .. } => None,
            LambdaMin::NominalLimit { lambda_s: 0.0 } => {
                Some("robust for every lambda > 0 (the nominal loop is delay-free)".into())
            }
            LambdaMin::NominalLimit { .. } => {
                Some("robust as soon as the nominal loop is stable (lambda > 2 theta0/pi)".into())
            }
            LambdaMin::NoLambda {
                reason: NoLambdaReason::GainSpread { l_zero },
            } => Some(format!(
                "no lambda passes: as w -> 0, |T0| l tends to l(0) = max |K/K0 - 1| = {l_zero:.4} \
                 >= 1 for every lambda (the box's gain spread alone exceeds the disk)"
            )),
            LambdaMin::NoLambda {
                reason: NoLambdaReason::FailsAtLowFrequency { omega_rad_s },
            } => Some(format!(
                "no lambda passes: the test still fails at w = {omega_rad_s:.3e} rad/s, the \
                 lowest frequency examined"
            )),
        }
    }
}

/// Which robustness test.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RobustnessTest {
    Disk,
    Cdt,
}

/// The search machinery for one plant: a cached grid of lambda-free value sets, and the
/// value sets at the box's phase crossovers.
#[derive(Debug, Clone)]
pub struct DesignSearch {
    plant: UncertainPlant,
    unit: ImcPd,
    cache: CurveCache,
    /// The cache's grid indices in ascending frequency.
    order: Vec<usize>,
    /// The loop-gain bound M of [`crate::analysis::frequency`].
    gain_bound: f64,
    /// Frames at the phase crossovers of the box's vertices.
    crossovers: Vec<UnitFrame>,
    /// lambda_min of each test, computed on first use: the app, the margins, the worst member
    /// and the conservatism ladder all ask for it.
    lambda_min_disk: OnceLock<DiskLimit>,
    lambda_min_cdt: OnceLock<LambdaMin>,
    /// The box's critical member ([`stability_limit::critical_member`]), on first use.
    critical: OnceLock<Option<Crossover>>,
}

/// The disk test's lambda_min and the failing band [lambda_1(w), lambda_2(w)] at each
/// frequency its search evaluated (those where the band is not empty), ascending in w.
#[derive(Debug, Clone)]
struct DiskLimit {
    lambda_min: LambdaMin,
    bands: Vec<(f64, f64, f64)>,
}

/// Golden-section iterations of the lambda_min searches: l(w) is a maximum over the edges, so
/// lambda_2(w) can peak at a kink, where the value converges only as fast as the bracket
/// (0.618^60 of two grid steps: 1e-14 of w). Computed once per family.
const LIMIT_GOLDEN_ITERATIONS: usize = 60;
/// Samples across each window of the disk test about a nominal phase crossover.
const WINDOW_SAMPLES: usize = 48;
/// Decades a peak search extends below the grid at most.
pub const MAX_LOW_DECADES: usize = 12;
/// The grid of a delay-free family is built for lambda down to this fraction of min(tau-, tau0).
const DELAY_FREE_LAMBDA_FLOOR: f64 = 1e-2;
/// The most decades of frequency a family may need (time scales and gains too far apart
/// beyond it: a clear error instead of a huge grid).
pub const MAX_DECADES: f64 = 40.0;

impl DesignSearch {
    /// The family's grid ([`crate::analysis::frequency`]): from w_lo to w_hi at the smallest
    /// lambda the design needs (the nominal stability limit, or for a delay-free family
    /// 1e-2 min(tau-, tau0)).
    pub fn new(plant: &UncertainPlant) -> Result<Self, AnalysisError> {
        Self::with_grid(plant, Self::family_grid(plant)?)
    }

    /// The grid [`DesignSearch::new`] uses.
    pub fn family_grid(plant: &UncertainPlant) -> Result<OmegaGrid, AnalysisError> {
        let n = &plant.nominal();
        let floor = if n.theta() > 0.0 {
            nominal_stability_limit(n)
        } else {
            DELAY_FREE_LAMBDA_FLOOR * plant.param_box().tau().lo().min(n.tau())
        };
        let [lo, hi] = omega_range_rad_s(plant, floor);
        let decades = (hi / lo).log10();
        if !(lo > 0.0 && hi.is_finite() && decades <= MAX_DECADES) {
            return Err(AnalysisError::BadScales { decades });
        }
        OmegaGrid::log_space(lo, hi, points_for(lo, hi))
    }

    pub fn with_grid(plant: &UncertainPlant, grid: OmegaGrid) -> Result<Self, AnalysisError> {
        let unit = unit_controller(plant)?;
        let cache = CurveCache::new(plant, grid)?;
        let mut order: Vec<usize> = (0..cache.grid.len()).collect();
        order.sort_by(|&a, &b| cache.grid.omega_rad_s[a].total_cmp(&cache.grid.omega_rad_s[b]));
        let crossovers = box_crossovers(plant)
            .into_iter()
            .map(|w| UnitFrame::new(plant, &unit, w))
            .collect();
        Ok(Self {
            plant: *plant,
            unit,
            cache,
            order,
            gain_bound: loop_gain_bound(plant),
            crossovers,
            lambda_min_disk: OnceLock::new(),
            lambda_min_cdt: OnceLock::new(),
            critical: OnceLock::new(),
        })
    }

    pub fn cache(&self) -> &CurveCache {
        &self.cache
    }

    /// The plant (nominal and box) the search was built for.
    pub fn plant(&self) -> &UncertainPlant {
        &self.plant
    }

    /// `lambda_s` if it is finite and within [`crate::analysis::frequency::lambda_range_s`].
    pub fn check_lambda(&self, lambda_s: f64) -> Result<f64, AnalysisError> {
        let [lo, hi] = lambda_range_s(&self.plant);
        if lambda_s.is_finite() && lambda_s >= lo && lambda_s <= hi {
            Ok(lambda_s)
        } else {
            Err(AnalysisError::LambdaOutOfRange { lambda_s, lo, hi })
        }
    }

    /// `omega_rad_s` if it lies within [`crate::analysis::frequency::omega_limits_rad_s`] at
    /// `lambda_s`.
    pub fn check_omega(&self, lambda_s: f64, omega_rad_s: f64) -> Result<f64, AnalysisError> {
        super::frequency::check_omega(&self.plant, lambda_s, omega_rad_s)
    }

    fn frame(&self, omega_rad_s: f64) -> UnitFrame {
        UnitFrame::new(&self.plant, &self.unit, omega_rad_s)
    }

    fn value_at(&self, test: RobustnessTest, lambda_s: f64, omega_rad_s: f64) -> f64 {
        match test {
            RobustnessTest::Disk => self.frame(omega_rad_s).disk_only(lambda_s),
            // k_N alone: no need for l(w) here.
            // k_N alone: no need for l(w) here.
            RobustnessTest::Cdt => {
                let vs = ValueSet::new(&self.plant, &self.unit, omega_rad_s);
                critical_perturbation(&vs, Complex64::new(-lambda_s, 0.0))
                    .1
                    .k_n
            }
        }
    }

    /// The lowest and highest grid frequencies.
    fn grid_ends(&self) -> (f64, f64) {
        let w = &self.cache.grid.omega_rad_s;
        (
            w[*self.order.first().unwrap_or(&0)],
            w[*self.order.last().unwrap_or(&0)],
        )
    }

    /// max over w of the test's quantity at `lambda_s` (see the module docs).
    pub fn peak(&self, test: RobustnessTest, lambda_s: f64) -> Peak {
        let values: Vec<f64> = match test {
            RobustnessTest::Disk => self.cache.disk_values(lambda_s).collect(),
            RobustnessTest::Cdt => self.cache.k_n_values(lambda_s).collect(),
        };
        self.peak_of_grid_values(test, lambda_s, &values, self.event_omega(lambda_s))
    }

    /// The frequency of the event at `lambda_s` ([`DesignSearch::event_at`]), found once for
    /// both peaks.
    fn event_omega(&self, lambda_s: f64) -> Option<f64> {
        self.event_at(lambda_s).map(|e| e.omega_rad_s)
    }

    /// Both peaks from curves already computed on this search's grid (e.g. by
    /// `self.cache().curves(lambda)`), so that the grid is not evaluated a second time; only
    /// the extensions and refinements are added. Curves on another grid are recomputed.
    pub fn peaks_of(&self, curves: &Curves) -> Peaks {
        let same_grid = curves.points.len() == self.cache.grid.len()
            && curves
                .points
                .iter()
                .zip(&self.cache.grid.omega_rad_s)
                .all(|(p, &w)| p.omega_rad_s == w);
        if !same_grid {
            return self.peaks(curves.lambda_s);
        }
        let disk: Vec<f64> = curves.points.iter().map(|p| p.t0_l).collect();
        let cdt: Vec<f64> = curves.points.iter().map(|p| p.k_n).collect();
        let event = self.event_omega(curves.lambda_s);
        Peaks {
            disk: self.peak_of_grid_values(RobustnessTest::Disk, curves.lambda_s, &disk, event),
            cdt: self.peak_of_grid_values(RobustnessTest::Cdt, curves.lambda_s, &cdt, event),
        }
    }

    /// The peak from the test's values on the grid: extended, refined, and for the CDT the
    /// crossovers added; `event_omega`: the frequency of the event at lambda, if any.
    fn peak_of_grid_values(
        &self,
        test: RobustnessTest,
        lambda_s: f64,
        values: &[f64],
        event_omega: Option<f64>,
    ) -> Peak {
        let mut samples: Vec<(f64, f64)> = self
            .order
            .iter()
            .map(|&i| (self.cache.grid.omega_rad_s[i], values[i]))
            .collect();
        let (lo, hi) = self.grid_ends();
        let value = |w: f64| self.value_at(test, lambda_s, w);
        // Above the grid, up to w_hi(lambda).
        let [_, w_hi] = omega_range_rad_s(&self.plant, lambda_s);
        if w_hi > hi * (1.0 + 1e-12) {
            samples.extend(log_points_above(hi, w_hi).map(|w| (w, value(w))));
        }
        // Below the grid while the maximum sits on the first point.
        let low_limit = extend_below_until_flat(&mut samples, &value);
        let range_rad_s = [samples[0].0.min(lo), samples[samples.len() - 1].0.max(hi)];
        let mut best = refine_maxima(&samples, value);
        let mut member = None;
        if low_limit {
            let limit = self.low_frequency_limit(test, lambda_s);
            if limit >= best.1 {
                best = (0.0, limit);
            }
        }
        if test == RobustnessTest::Cdt {
            for f in &self.crossovers {
                let v = f.at(lambda_s).k_n;
                if v > best.1 {
                    best = (f.value_set.omega_rad_s, v);
                }
            }
            // A thin box's k_N windows end where a vertex lies on the critical line, narrower
            // than any grid ([`critical_line_events`]): k_N there is at least the vertex's ratio.
            let c = ImcPd::design(&self.plant.nominal(), lambda_s).map(|d| Controller::imc_pd(&d));
            let range = [lo, samples[samples.len() - 1].0.max(hi)];
            for (w, v, q) in c.map_or(Vec::new(), |c| critical_line_events(&self.plant, &c, range))
            {
                let read = value(w);
                if v.max(read) > best.1 {
                    best = (w, v.max(read));
                    member = (v > read).then_some(q);
                }
            }
        }
        // The event at lambda: a member with L(jw) = -1, so -1 lies in V(jw) and in the disk,
        // and both quantities are >= 1 there (the point on the critical line at the critical
        // point's distance belongs to V). For the disk test alone, a frequency of its failing
        // band. These are the frequencies lambda_min comes from, so a peak below lambda_min
        // is always >= 1, however thin the box.
        let failing = event_omega.or_else(|| match test {
            RobustnessTest::Disk => self.disk_failing_frequency(lambda_s),
            RobustnessTest::Cdt => None,
        });
        if let Some(w) = failing {
            let v = value(w).max(1.0);
            if v > best.1 {
                best = (w, v);
                member = None;
            }
        }
        Peak {
            value: best.1,
            omega_rad_s: best.0,
            range_rad_s,
            member,
        }
    }

    /// l(0) = max |K/K0 - 1|, the box's gain spread: the w -> 0 limit of l(w) (L / L0 -> K / K0)
    /// and of |T0| l (|T0| -> 1).
    pub fn l_zero(&self) -> f64 {
        let (n, b) = (&self.plant.nominal(), &self.plant.param_box());
        (b.k().hi() / n.k() - 1.0)
            .abs()
            .max((1.0 - b.k().lo() / n.k()).abs())
    }

    /// The w -> 0 limit of the test's quantity at `lambda_s`: l(0) for the disk test
    /// ([`Self::l_zero`]); for the CDT the k_N of the limit below.
    ///
    /// As w -> 0, lambda w L(jw, q) = -j K/K0 - w (K/K0) (theta + tau - tau0) + O(w^2): in that
    /// frame the value set is a vertical strip, the members of gain K = (1 - t) K0 at height
    /// -(1 - t) with real parts -w (1 - t) [A, B] (A = theta+ + tau+ - tau0, B = theta- + tau- -
    /// tau0), and the critical line runs from lambda w L0 = -j - w theta0 to the critical point
    /// -lambda w, through -w (theta0 + t (lambda - theta0)) at height -(1 - t). k_N is the
    /// largest t for which that point lies in the strip: the smaller of 1 - K-/K0 (the top of
    /// the strip) and (A - theta0) / (lambda - theta0 + A), where the line leaves the strip on
    /// the left (for lambda > theta0, when it leans toward -1; the right side, B, would bind
    /// only beyond t = 1). Only where the line is nearly vertical (lambda about theta0, or wide
    /// theta and tau intervals) is it the gain spread 1 - K-/K0; a box with theta and tau at
    /// their nominal tops (A = theta0) gives 0.
    pub fn low_frequency_limit(&self, test: RobustnessTest, lambda_s: f64) -> f64 {
        let (n, b) = (&self.plant.nominal(), &self.plant.param_box());
        match test {
            RobustnessTest::Disk => self.l_zero(),
            RobustnessTest::Cdt => {
                let a = b.theta().hi() + b.tau().hi() - n.tau();
                let leaves = (a - n.theta()) / (lambda_s - n.theta() + a);
                (1.0 - b.k().lo() / n.k()).min(leaves).max(0.0)
            }
        }
    }

    /// Both verdicts at `lambda_s` ([`crate::analysis::verdict`]: from lambda_min of each test).
    pub fn verdicts(&self, lambda_s: f64) -> super::Verdicts {
        super::Verdicts::of(
            &self.plant.nominal(),
            lambda_s,
            &self.lambda_min(RobustnessTest::Disk),
            &self.lambda_min(RobustnessTest::Cdt),
        )
    }

    /// Both peaks at one lambda.
    pub fn peaks(&self, lambda_s: f64) -> Peaks {
        let disk: Vec<f64> = self.cache.disk_values(lambda_s).collect();
        let cdt: Vec<f64> = self.cache.k_n_values(lambda_s).collect();
        let event = self.event_omega(lambda_s);
        Peaks {
            disk: self.peak_of_grid_values(RobustnessTest::Disk, lambda_s, &disk, event),
            cdt: self.peak_of_grid_values(RobustnessTest::Cdt, lambda_s, &cdt, event),
        }
    }

    /// The smallest lambda above which the test holds (see the module docs).
    pub fn lambda_min(&self, test: RobustnessTest) -> LambdaMin {
        match test {
            RobustnessTest::Disk => self.disk_limit().lambda_min,
            RobustnessTest::Cdt => *self.lambda_min_cdt.get_or_init(|| self.search_cdt()),
        }
    }

    fn disk_limit(&self) -> &DiskLimit {
        self.lambda_min_disk.get_or_init(|| self.search_disk())
    }

    /// The member of the box with the largest first-crossover reach, whose reach is
    /// lambda_min (CDT) where that is above the nominal limit ([`stability_limit`]); None for
    /// a delay-free box.
    pub fn critical_member(&self) -> Option<Crossover> {
        *self
            .critical
            .get_or_init(|| stability_limit::critical_member(&self.plant))
    }

    /// The event at `lambda_s` ([`stability_limit::event_at`]): a member with a closed-loop
    /// pole on the imaginary axis, where one exists (lambda between the nominal limit and
    /// lambda_min (CDT)).
    pub fn event_at(&self, lambda_s: f64) -> Option<Crossover> {
        stability_limit::event_at(&self.plant, &self.critical_member()?, lambda_s)
    }

    /// A frequency where the disk test fails at `lambda_s`, from the failing bands its
    /// lambda_min search evaluated (the one where lambda_s lies deepest inside the band).
    fn disk_failing_frequency(&self, lambda_s: f64) -> Option<f64> {
        self.disk_limit()
            .bands
            .iter()
            .filter(|b| b.1 <= lambda_s && lambda_s <= b.2)
            .max_by(|a, b| {
                let depth = |x: &(f64, f64, f64)| (lambda_s - x.1).min(x.2 - lambda_s) / x.2;
                depth(a).total_cmp(&depth(b))
            })
            .map(|b| b.0)
    }

    /// lambda_2(w) of the disk test from l(w): the largest lambda failing at w (0 if none).
    pub(crate) fn disk_fail_max(&self, omega_rad_s: f64, l_mult: f64) -> f64 {
        self.disk_band(omega_rad_s, l_mult).map_or(0.0, |b| b.1)
    }

    /// The disk test's failing band [lambda_1(w), lambda_2(w)] at w from l(w), None where no
    /// lambda fails there.
    fn disk_band(&self, omega_rad_s: f64, l_mult: f64) -> Option<(f64, f64)> {
        let (s, c) = (omega_rad_s * self.plant.nominal().theta()).sin_cos();
        // s^2 + l^2 - 1 = l^2 - c^2, factored: near the nominal's crossovers c is tiny and
        // 1 - s^2 would be lost to rounding, where a thin box's l is 1e-9.
        let c = c.abs();
        let disc = (l_mult - c) * (l_mult + c);
        if disc.is_nan() || disc < 0.0 {
            return None;
        }
        let root = disc.sqrt();
        let hi = (s + root) / omega_rad_s;
        // lambda_1 lambda_2 = (1 - l^2) / w^2: no cancellation in the smaller root.
        let lo = ((1.0 - l_mult * l_mult) / (omega_rad_s * omega_rad_s) / hi).max(0.0);
        (hi > 0.0).then_some((lo.min(hi), hi))
    }

    fn search_disk(&self) -> DiskLimit {
        let l_zero = self.l_zero();
        if l_zero >= 1.0 {
            return DiskLimit {
                lambda_min: LambdaMin::NoLambda {
                    reason: NoLambdaReason::GainSpread { l_zero },
                },
                bands: Vec::new(),
            };
        }
        let bands = std::cell::RefCell::new(Vec::new());
        let band_at = |w: f64, l: f64| {
            let band = self.disk_band(w, l);
            if let Some((lo, hi)) = band {
                bands.borrow_mut().push((w, lo, hi));
            }
            band.map_or(0.0, |b| b.1)
        };
        let f = |w: f64| band_at(w, self.frame(w).l_mult);
        let frames = self.cache.frames();
        let mut samples: Vec<(f64, f64)> = self
            .order
            .iter()
            .map(|&i| {
                let fr = &frames[i];
                let w = fr.value_set.omega_rad_s;
                (w, band_at(w, fr.l_mult))
            })
            .collect();
        // Where l(w) is small the band is open only in narrow windows about the nominal's
        // phase crossovers w_k = (pi/2 + 2 pi k) / theta0 (sin(w theta0)^2 >= 1 - l^2, half
        // width asin(l) / theta0), narrower than the grid for a thin box; and it is open at
        // the critical member's crossover, where -lambda_min (CDT) lies in V and so in the
        // disk. Both are sampled.
        let theta0 = self.plant.nominal().theta();
        if theta0 > 0.0 {
            for k in 0..3 {
                let wk = (FRAC_PI_2 + TAU * k as f64) / theta0;
                let l = self.frame(wk).l_mult.min(1.0);
                let half = (l.asin() * 1.05 / theta0).min(0.5 * wk);
                for i in 0..=WINDOW_SAMPLES {
                    let w = wk - half + 2.0 * half * i as f64 / WINDOW_SAMPLES as f64;
                    samples.push((w, f(w)));
                }
            }
        }
        let critical = self.critical_member();
        if let Some(c) = critical {
            samples.push((c.omega_rad_s, f(c.omega_rad_s)));
        }
        samples.sort_by(|a, b| a.0.total_cmp(&b.0));
        let limit = nominal_stability_limit(&self.plant.nominal());
        // Above: lambda_2 <= (2 + M) / w.
        self.extend_above(&mut samples, 2.0 + self.gain_bound, limit, &f);
        // Below: while the first point still fails.
        let mut decades = 0;
        while samples[0].1 > 0.0 && argmax(&samples) == 0 {
            if decades == MAX_LOW_DECADES {
                return DiskLimit {
                    lambda_min: LambdaMin::NoLambda {
                        reason: NoLambdaReason::FailsAtLowFrequency {
                            omega_rad_s: samples[0].0,
                        },
                    },
                    bands: bands.into_inner(),
                };
            }
            prepend_decade(&mut samples, &f);
            decades += 1;
        }
        let (mut w, mut lambda) =
            refine_maxima_with(&samples, f, REFINED_CANDIDATES, LIMIT_GOLDEN_ITERATIONS);
        // The disk holds V, so the disk test fails wherever the exact test does:
        // lambda_min (disk) >= lambda_min (CDT), attained at the critical member's crossover
        // at the latest (lambda_2 there is >= its reach, to rounding).
        if let Some(c) = critical
            && c.reach_s > lambda
        {
            (w, lambda) = (c.omega_rad_s, c.reach_s);
        }
        let mut bands = bands.into_inner();
        bands.sort_by(|a, b| a.0.total_cmp(&b.0));
        DiskLimit {
            lambda_min: lambda_min_of(lambda, w, limit),
            bands,
        }
    }

    /// lambda_min (CDT): the critical member's reach ([`stability_limit`]), exact for any box.
    fn search_cdt(&self) -> LambdaMin {
        let limit = nominal_stability_limit(&self.plant.nominal());
        match self.critical_member() {
            Some(c) => lambda_min_of(c.reach_s, c.omega_rad_s, limit),
            // No member has a phase crossover: every member is stable for every lambda.
            None => LambdaMin::NominalLimit { lambda_s: limit },
        }
    }

    /// Extends `samples` above the grid until no frequency above can give a value of at least
    /// the current maximum (or `floor`): the values are bounded by `bound / w`.
    fn extend_above(
        &self,
        samples: &mut Vec<(f64, f64)>,
        bound: f64,
        floor: f64,
        f: &impl Fn(f64) -> f64,
    ) {
        for _ in 0..(MAX_DECADES as usize) {
            let target = samples[argmax(samples)].1.max(floor);
            let top = samples[samples.len() - 1].0;
            if target.is_nan() || target <= 0.0 || bound / target <= top {
                return;
            }
            let end = (bound / target).min(top * 10.0);
            samples.extend(log_points_above(top, end).map(|w| (w, f(w))));
        }
    }
}

/// lambda_min from the largest failing lambda over w and the nominal limit (a failing lambda
/// equal to the limit to rounding, as the nominal's own crossover gives, is the limit).
fn lambda_min_of(fail_max: f64, omega_rad_s: f64, limit: f64) -> LambdaMin {
    if fail_max > limit * (1.0 + 1e-12) {
        LambdaMin::Frequency {
            lambda_s: fail_max,
            omega_rad_s,
        }
    } else {
        LambdaMin::NominalLimit { lambda_s: limit }
    }
}

/// Extends `samples` (ascending in w) below, a decade at a time ([`prepend_decade`]), while
/// their maximum sits on the first point, until the curve is flat to rounding there (it has
/// reached its w -> 0 limit) or [`MAX_LOW_DECADES`] were added; returns whether the maximum is
/// still the first point then (the peak is the curve's w -> 0 limit). Both engines' peak
/// searches extend this way, so that they examine the same range.
pub(crate) fn extend_below_until_flat(
    samples: &mut Vec<(f64, f64)>,
    f: &impl Fn(f64) -> f64,
) -> bool {
    let mut decades = 0;
    while argmax(samples) == 0 {
        if decades == MAX_LOW_DECADES {
            return true;
        }
        let first_value = prepend_decade(samples, f);
        decades += 1;
        if samples[argmax(samples)].1 <= first_value * (1.0 + 1e-12) {
            return argmax(samples) == 0;
        }
    }
    false
}

/// Prepends a decade of samples of `f` below the lowest one (at the grid density); returns
/// the value of the former lowest sample.
pub(crate) fn prepend_decade(samples: &mut Vec<(f64, f64)>, f: &impl Fn(f64) -> f64) -> f64 {
    let (first, first_value) = samples[0];
    let below: Vec<(f64, f64)> = log_points_below(first, first * 0.1)
        .map(|w| (w, f(w)))
        .collect();
    samples.splice(0..0, below);
    first_value
}
