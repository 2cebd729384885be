//! The gains along a ray of the controller space, C = g C1 (g > 0), for which the whole box is
//! stable: exact, from where the value sets reach on the negative real axis.
//!
//! # Where a member has a root on the imaginary axis
//! The loop scales with g: L(jw, q; g) = g L1(jw, q). A member has a closed-loop root at jw
//! (w > 0) exactly when g L1(jw, q) = -1, i.e. L1(jw, q) = -x with x = 1/g > 0. No root passes
//! through s = 0 (L1 has a pole there: C1 has Kp or Ki, see [`super::controller`]) and none
//! comes from infinity (the quasi-polynomial is retarded), so the gains at which some member has
//! a root on the closed right half-plane's boundary are G = { 1/x : -x in the union over w > 0 of
//! V1(jw) }, V1 the value set of L1 (C1(jw) V(jw), its boundary on the 12 edge images).
//!
//! # The trace of the value sets on the negative real axis, exactly
//! With psi(w) the continuous phase of j C1(jw) ([`super::controller::LoopPhase`]), member
//! q = (K, tau, theta) crosses the negative real axis at w where
//! h(w; tau, theta) = psi(w) - atan(w tau) - w theta = -2 pi k (k an integer, the turn), at
//! x = K m(w, tau), m = |C1(jw)| / (w sqrt(1 + w^2 tau^2)). h falls with tau and theta, so at one
//! w and turn k the members that cross are those with atan(w tau) in [alpha_a, alpha_b],
//! alpha_a = max(psi + 2 pi k - w theta+, atan(w tau-)), alpha_b = min(psi + 2 pi k - w theta-,
//! atan(w tau+)) (theta then follows from h = -2 pi k), and they reach
//! x in [K- |C1|/w cos(alpha_b), K+ |C1|/w cos(alpha_a)]: one interval, in closed form. Turn k
//! exists at w iff A(w) + 2 pi k >= 0 >= B(w) + 2 pi k, with A and B the residuals h of the
//! vertices (tau-, theta-) and (tau+, theta+): its frequencies are **runs** whose ends are those
//! vertices' crossings (roots of A or B + 2 pi k, found by bisection). Along one run the interval
//! moves continuously, so the run covers [min lo, max hi] over it (an interval-valued continuous
//! map of a connected set): the extremes are taken on the run's samples (a log grid subdivided
//! wherever a phase moves by more than 0.5 rad, plus the run's exact ends) and refined by golden
//! sections. (In the (w, tau) plane no extremum of x lies inside a run's region, since
//! dm/dtau < 0: the extremes lie on its boundary, the four edge families the closed forms
//! describe.) A run alive at the lowest frequency examined continues to w -> 0, where
//! |C1|/w -> infinity: it covers every larger x. The union of the runs' intervals is the
//! trace X; G is its image under x -> 1/x.
//!
//! # Which gaps of G are robustly stable: zero exclusion
//! Between two consecutive points of G no member's root crosses the imaginary axis as g moves,
//! and at one g no root crosses as q moves through the (connected) box. So every member has the
//! nominal's number of right half-plane roots there, and each gap is robustly stable iff the
//! nominal loop is stable at one gain inside it.
//!
//! # The nominal loop's stability, exactly (any controller, with the delay)
//! Count the nominal's right half-plane roots Z(g) along the ray from g -> 0+. There the roots
//! are near the open-loop poles: -1/tau0 and -1/Tf (left), the delay's chains (at
//! Re s -> -infinity, retarded), and near s = 0:
//!
//! * Ki = 0: one root, s ~ -g K0 Kp: in the right half-plane iff Kp < 0;
//! * Ki < 0: s^2 ~ -g K0 Ki: one real root to the right;
//! * Ki > 0: s ~ -g K0 b/2 +- j sqrt(g K0 Ki), b = Kp - Ki (tau0 + theta0): two roots to the
//!   right iff b < 0. Equivalently iff h(w; tau0, theta0) < 0 as w -> 0 (h ~ w b / Ki), which
//!   is how it is decided (the sign at the lowest frequency examined, which also settles b = 0).
//!
//! As g grows, a root crosses the axis only at a crossing of the nominal curve L1(jw), at
//! g = 1/x, and its direction follows from d s/d g = 1/(g^2 L1'(s)): Re ds/dg has the sign of
//! Im dL1(jw)/dw = -x dPhi/dw, so a crossing where the phase falls moves a pair to the right and
//! one where it rises moves a pair to the left. So Z(g) = Z(0+) + 2 sum over crossings with
//! x > 1/g of (+1 falling, -1 rising), and the nominal is stable iff Z(g) = 0. (A tangent
//! crossing, the phase touching -pi - 2 pi k without passing it, adds nothing and is not seen;
//! it needs an exact coincidence of the parameters.) Above w_d, where dpsi/dw < theta0 (a bound
//! from C1's zeros), every crossing is destabilising, so the nominal's stable gains end at a
//! finite g_top when theta0 > 0, and crossings at frequencies whose loop magnitude bound is below
//! 1/g_top cannot change anything below g_top: the scan stops there. Above g_top the nominal is
//! unstable, so the box is examined for x >= 1/g_top only.
//!
//! # Ranges
//! All frequencies follow the family and the controller: the lowest is 1e-3 / T with T the
//! slowest time scale of both (tau+, theta+, tau0, Tf, |Kp/Ki|, |Kd/Kp|, 1/|z| of C1's zeros),
//! below which every phase has reached its w -> 0 form; the highest follows the loop-magnitude
//! bound K+ (|Kp| + |Ki|/w + |Kd| w/|1 + j w Tf|) / (w |1 + j w tau-|) (non-increasing in w)
//! and 1/g_top. For a delay-free box (theta+ = 0) the loop is rational and the scan ends 1e3
//! times above its fastest rate, where every phase has reached its w -> infinity form; a run
//! alive there continues to w -> infinity (x -> 0, unbounded gains), and a nominal stable
//! interval reaching it is unbounded.

use super::AnalysisError;
use super::controller::{LoopPhase, plant_free_magnitude};
use crate::model::{Controller, PlantParams, UncertainPlant};
use crate::numerics::bisection::{Midpoint, root};
use crate::numerics::grid::{log_between, log_grid};
use crate::numerics::maxima::golden_max;
use serde::Serialize;
use std::collections::BTreeMap;
use std::f64::consts::TAU;

/// Points per decade of the base grid (subdivided where a phase moves fast).
const POINTS_PER_DECADE: f64 = 200.0;
/// Largest change of a phase residual across one grid step, rad.
const MAX_PHASE_STEP: f64 = 0.5;
/// Golden-section steps refining a run's extreme.
const GOLDEN_STEPS: usize = 60;
/// The lowest frequency: LOW_FACTOR / (slowest time scale).
const LOW_FACTOR: f64 = 1e-3;
/// A delay-free scan ends this factor above the fastest rate.
const HIGH_FACTOR: f64 = 1e3;
/// Decades the nominal's scan may extend at most.
const MAX_DECADES: usize = 40;

/// Where the boundary of a gain interval comes from: the member whose loop passes through
/// -1/g at this frequency (a closed-loop root at j omega for that gain).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GainBoundary {
    pub gain: f64,
    pub omega_rad_s: f64,
    pub plant: PlantParams,
}

/// An interval (lo, hi) of gains g (C = g C1); `hi` None: unbounded.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GainInterval {
    pub lo: f64,
    pub hi: Option<f64>,
    /// The member and frequency at each end (None at g = 0 or infinity).
    pub lo_at: Option<GainBoundary>,
    pub hi_at: Option<GainBoundary>,
}

impl GainInterval {
    /// Whether g lies strictly inside.
    pub fn contains(&self, g: f64) -> bool {
        g > self.lo && self.hi.is_none_or(|h| g < h)
    }
}

/// One crossing of the nominal loop L1(jw) with the negative real axis, at -reach.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct NominalCrossing {
    pub omega_rad_s: f64,
    pub reach: f64,
    /// The phase falls there: a root pair moves right as g passes 1/reach.
    pub destabilising: bool,
}

/// A component [lo, hi] of the trace X of the value sets on the negative real axis, with the
/// members reaching its ends (hi None: it runs to infinity as w -> 0).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ReachInterval {
    pub lo: f64,
    pub hi: Option<f64>,
    pub lo_at: Option<(f64, PlantParams)>,
    pub hi_at: Option<(f64, PlantParams)>,
}

/// The robust gain margin of a controller C1: the factor its gains may be multiplied by before a
/// member of the box becomes unstable.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RobustGainMargin {
    /// The upper end of the robustly stable interval holding g = 1 (None: infinite). Where g = 1
    /// is not robustly stable: the upper end (< 1) of the highest robust interval below 1, the
    /// factor the gains must shrink by, or 0 where no smaller gain is robust either.
    pub value: Option<f64>,
    pub omega_rad_s: Option<f64>,
    pub plant: Option<PlantParams>,
    /// g = 1 lies inside a robustly stable interval.
    pub robust: bool,
}

/// The ray analysis of one controller C1.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GainRay {
    pub controller: Controller,
    /// Z(0+): the nominal's right half-plane roots as g -> 0+.
    pub small_gain_unstable_roots: usize,
    pub nominal_crossings: Vec<NominalCrossing>,
    /// The nominal plant's own stable intervals of g.
    pub nominal_intervals: Vec<GainInterval>,
    /// The trace of the box's value sets on the negative real axis (x = 1/g), ascending.
    pub reach: Vec<ReachInterval>,
    /// The box's robustly stable intervals of g, ascending.
    pub robust_intervals: Vec<GainInterval>,
    /// The frequencies examined, rad/s.
    pub omega_range_rad_s: [f64; 2],
}

/// The slowest time scale of the family and the controller, and the fastest.
fn time_scales(plant: &UncertainPlant, c: &Controller) -> (f64, f64) {
    let (n, b) = (&plant.nominal(), &plant.param_box());
    let mut all = vec![b.tau().hi(), b.tau().lo(), n.tau()];
    if b.theta().hi() > 0.0 {
        all.push(b.theta().hi());
    }
    all.extend(c.time_scales_s());
    let slow = all.iter().copied().fold(0.0, f64::max);
    let fast = all.iter().copied().fold(f64::INFINITY, f64::min);
    (slow, fast)
}

/// The frequency where a non-increasing bound `f` falls to `y` (geometric bisection).
fn bound_inverse(f: impl Fn(f64) -> f64, y: f64, from: f64) -> f64 {
    let mut hi = from;
    for _ in 0..2000 {
        if f(hi) < y || !hi.is_finite() {
            break;
        }
        hi *= 2.0;
    }
    if !hi.is_finite() {
        return f64::MAX;
    }
    let lo = from.min(hi);
    if f(lo) < y {
        return lo;
    }
    crate::numerics::bisection::boundary_of(
        lo,
        hi,
        Midpoint::Geometric,
        |a, b| b / a < 1.0 + 1e-12,
        |w| f(w) >= y,
    )
    .1
}

/// The points of `grid` subdivided (geometrically) until no residual of `residuals` moves by
/// more than [`MAX_PHASE_STEP`] per step, each point evaluated once by `eval`: (w, the point,
/// its residuals).
fn refine_points<P: Copy, const N: usize>(
    grid: &[f64],
    eval: impl Fn(f64) -> P,
    residuals: impl Fn(&P) -> [f64; N],
) -> Vec<(f64, P, [f64; N])> {
    let at = |w: f64| {
        let p = eval(w);
        (w, p, residuals(&p))
    };
    let mut out = Vec::with_capacity(grid.len());
    let mut prev = match grid.first() {
        Some(&w) => at(w),
        None => return out,
    };
    for &b in &grid[1..] {
        let next = at(b);
        let a = prev.0;
        out.push(prev);
        let change = prev
            .2
            .iter()
            .zip(&next.2)
            .map(|(x, y)| (y - x).abs())
            .fold(0.0, f64::max);
        if change > MAX_PHASE_STEP {
            let n = ((change / MAX_PHASE_STEP).ceil() as usize).min(100_000);
            out.extend(log_between(a, b, n).map(at));
        }
        prev = next;
    }
    out.push(prev);
    out
}

/// The most decades and phase turns one scan may cover: beyond, the family's and the
/// controller's time scales are too far apart for one scan (a clear error, not a huge grid).
const MAX_SPAN_DECADES: f64 = 40.0;
const MAX_PHASE_RAD: f64 = 2e5;

fn check_span(lo: f64, hi: f64, fs: &[&dyn Fn(f64) -> f64]) -> Result<(), AnalysisError> {
    let decades = (hi / lo).log10();
    if !(decades.is_finite() && decades <= MAX_SPAN_DECADES) {
        return Err(AnalysisError::BadScales { decades });
    }
    let turned = fs.iter().map(|f| (f(hi) - f(lo)).abs()).fold(0.0, f64::max);
    if turned <= MAX_PHASE_RAD {
        Ok(())
    } else {
        Err(AnalysisError::TooLarge {
            what: super::Work::PhaseRad,
            needed: turned,
            limit: MAX_PHASE_RAD,
        })
    }
}

/// A gap of gains narrower than this, relative, is a boundary point, not an interval.
const SLIVER_REL: f64 = 1e-12;

/// Z(g) from Z(0+) and the crossings.
fn unstable_roots(z0: usize, crossings: &[NominalCrossing], g: f64) -> i64 {
    RootCount::new(z0, crossings).at(g)
}

/// Z(g) for many gains: the crossings by reach, descending, with the running sum of their
/// changes of Z, so that each gain costs a binary search (a family with a long delay has tens
/// of thousands of crossings, and every gap of the gains asks once).
struct RootCount {
    z0: i64,
    /// Reaches, descending.
    reach: Vec<f64>,
    /// change[i]: the change of Z from the crossings 0..=i.
    change: Vec<i64>,
}

impl RootCount {
    fn new(z0: usize, crossings: &[NominalCrossing]) -> Self {
        let mut by_reach: Vec<&NominalCrossing> = crossings.iter().collect();
        by_reach.sort_by(|a, b| b.reach.total_cmp(&a.reach));
        let mut sum = 0;
        let change = by_reach
            .iter()
            .map(|c| {
                sum += if c.destabilising { 2 } else { -2 };
                sum
            })
            .collect();
        Self {
            z0: z0 as i64,
            reach: by_reach.iter().map(|c| c.reach).collect(),
            change,
        }
    }

    /// Z(g): Z(0+) plus the changes of the crossings with reach g > 1.
    fn at(&self, g: f64) -> i64 {
        let n = self.reach.partition_point(|&r| r * g > 1.0);
        self.z0 + n.checked_sub(1).map_or(0, |i| self.change[i])
    }
}

/// The gaps of (0, top) left by `blocked` (closed intervals of g, sorted, disjoint), kept where
/// `stable(g)` holds at an inner gain.
fn stable_gaps(
    blocked: &[(f64, f64, Option<GainBoundary>, Option<GainBoundary>)],
    top: Option<f64>,
    top_at: Option<GainBoundary>,
    stable: impl Fn(f64) -> bool,
) -> Vec<GainInterval> {
    let mut out = Vec::new();
    let mut lo = 0.0;
    let mut lo_at = None;
    let mut push = |lo: f64, hi: Option<f64>, lo_at, hi_at| {
        let inner = match hi {
            Some(h) if lo > 0.0 => (lo * h).sqrt(),
            Some(h) => h * 0.5,
            None => lo * 2.0 + 1.0,
        };
        // A gap narrower than rounding is the boundary point of two blocked sets (a point
        // box's one member reaching -1/g where the nominal's own top is): no gain there.
        if hi.is_none_or(|h| h > lo * (1.0 + SLIVER_REL)) && stable(inner) {
            out.push(GainInterval {
                lo,
                hi,
                lo_at,
                hi_at,
            });
        }
    };
    for &(a, b, a_at, b_at) in blocked {
        if top.is_some_and(|t| a >= t) {
            break;
        }
        if a > lo {
            push(lo, Some(a), lo_at, a_at);
        }
        if b > lo {
            lo = b;
            lo_at = b_at;
        }
    }
    if top.is_none_or(|t| lo < t) {
        push(lo, top, lo_at, top_at);
    }
    out
}

/// An open run of one turn k: its samples (w, lo, hi) ascending in w.
#[derive(Debug, Clone)]
struct Run {
    samples: Vec<(f64, f64, f64)>,
    from_start: bool,
}

/// The box's residual functions and the turn's interval at one frequency.
struct BoxTrace<'a> {
    plant: &'a UncertainPlant,
    c: &'a Controller,
    phase: &'a LoopPhase,
}

/// What the trace needs at one frequency, computed once: psi(w), atan(w tau-), atan(w tau+).
#[derive(Debug, Clone, Copy)]
struct TracePoint {
    w: f64,
    psi: f64,
    t_lo: f64,
    t_hi: f64,
}

impl BoxTrace<'_> {
    fn at(&self, w: f64) -> TracePoint {
        let b = &self.plant.param_box();
        TracePoint {
            w,
            psi: self.phase.psi(w),
            t_lo: (w * b.tau().lo()).atan(),
            t_hi: (w * b.tau().hi()).atan(),
        }
    }

    /// A(w): the residual of the vertex (tau-, theta-), the largest over the box.
    fn upper_at(&self, p: &TracePoint) -> f64 {
        p.psi - p.t_lo - p.w * self.plant.param_box().theta().lo()
    }

    /// B(w): the residual of the vertex (tau+, theta+), the smallest.
    fn lower_at(&self, p: &TracePoint) -> f64 {
        p.psi - p.t_hi - p.w * self.plant.param_box().theta().hi()
    }

    fn upper(&self, w: f64) -> f64 {
        self.upper_at(&self.at(w))
    }

    fn lower(&self, w: f64) -> f64 {
        self.lower_at(&self.at(w))
    }

    /// The angles [alpha_a, alpha_b] of turn k at a point, None where it does not exist.
    fn angles_at(&self, k: i64, p: &TracePoint) -> Option<(f64, f64)> {
        let b = &self.plant.param_box();
        let (w, t_lo, t_hi) = (p.w, p.t_lo, p.t_hi);
        let base = p.psi + TAU * k as f64;
        let a = (base - w * b.theta().hi()).max(t_lo);
        let bb = (base - w * b.theta().lo()).min(t_hi);
        let tol = 1e-12 * (1.0 + base.abs());
        (a <= bb + tol).then_some((a.min(bb), bb.max(a.min(bb))))
    }

    /// The angles [alpha_a, alpha_b] of turn k at w, None where it does not exist.
    fn angles(&self, k: i64, w: f64) -> Option<(f64, f64)> {
        self.angles_at(k, &self.at(w))
    }

    /// The reach interval (lo, hi) of turn k at a point.
    fn interval_at(&self, k: i64, p: &TracePoint) -> Option<(f64, f64)> {
        let (a, bb) = self.angles_at(k, p)?;
        let g = plant_free_magnitude(self.c, p.w);
        let b = &self.plant.param_box();
        Some((b.k().lo() * g * bb.cos(), b.k().hi() * g * a.cos()))
    }

    /// The reach interval (lo, hi) of turn k at w.
    fn interval(&self, k: i64, w: f64) -> Option<(f64, f64)> {
        self.interval_at(k, &self.at(w))
    }

    /// The turns k that are **full** at a point: the box's whole lag window
    /// [atan(w tau-), atan(w tau+)] crosses on them (alpha_a = atan(w tau-), alpha_b =
    /// atan(w tau+)), k in [-A'/2 pi, -B'/2 pi] with A' and B' the residuals of the vertices
    /// (tau+, theta-) and (tau-, theta+). Every full turn reaches the same interval
    /// ([`BoxTrace::full_interval_at`]), and every other turn's interval lies inside it (its
    /// angles inside the window), so a frequency with a full turn contributes that interval
    /// alone. A box whose delay spread w (theta+ - theta-) exceeds 2 pi has about
    /// w (theta+ - theta-) / 2 pi of them at once, all the same.
    fn full_turns_at(&self, p: &TracePoint) -> (f64, f64) {
        let b = &self.plant.param_box();
        let a_full = p.psi - p.t_hi - p.w * b.theta().lo();
        let b_full = p.psi - p.t_lo - p.w * b.theta().hi();
        ((-a_full / TAU).ceil(), (-b_full / TAU).floor())
    }

    /// The interval every full turn reaches at a point:
    /// [K- |C1|/w cos(atan(w tau+)), K+ |C1|/w cos(atan(w tau-))].
    fn full_interval_at(&self, p: &TracePoint) -> (f64, f64) {
        let g = plant_free_magnitude(self.c, p.w);
        let b = &self.plant.param_box();
        (b.k().lo() * g * p.t_hi.cos(), b.k().hi() * g * p.t_lo.cos())
    }

    /// The full turns' interval at w, None where no turn is full there.
    fn full_interval(&self, w: f64) -> Option<(f64, f64)> {
        let p = self.at(w);
        let (lo, hi) = self.full_turns_at(&p);
        (lo <= hi).then(|| self.full_interval_at(&p))
    }

    /// The member of a full turn reaching the full interval's upper or lower end at w.
    fn full_member(&self, w: f64, upper: bool) -> Option<PlantParams> {
        let (lo, hi) = self.full_turns_at(&self.at(w));
        (lo <= hi)
            .then(|| self.member(lo as i64, w, upper))
            .flatten()
    }

    /// The turns whose intervals make up the trace at a point: one full turn where there is
    /// one (it holds every other's interval), else every turn there (at most three: without
    /// a full turn the residuals A and B are less than 2 pi + pi/2 apart).
    fn turns_at(&self, p: &TracePoint, upper: f64, lower: f64) -> std::ops::RangeInclusive<i64> {
        let (lo, hi) = self.full_turns_at(p);
        if lo <= hi {
            return lo as i64..=lo as i64;
        }
        turns(&[upper], &[lower])
    }

    /// The member reaching the interval's upper (`upper`) or lower end of turn k at w.
    fn member(&self, k: i64, w: f64, upper: bool) -> Option<PlantParams> {
        let (a, bb) = self.angles(k, w)?;
        let b = &self.plant.param_box();
        let alpha = if upper { a } else { bb };
        let base = self.phase.psi(w) + TAU * k as f64;
        Some(b.member(
            if upper { b.k().hi() } else { b.k().lo() },
            alpha.tan() / w,
            (base - alpha) / w,
        ))
    }
}

/// The turns k whose existence interval [-A, -B] / 2 pi meets the values over a step.
fn turns(a: &[f64], b: &[f64]) -> std::ops::RangeInclusive<i64> {
    let top = a.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let bottom = b.iter().copied().fold(f64::INFINITY, f64::min);
    let lo = (-top / TAU).ceil() as i64;
    let hi = (-bottom / TAU).floor() as i64;
    lo..=hi
}

/// The ray analysis of `c1` over the box of `plant` (module docs).
pub fn gain_ray(plant: &UncertainPlant, c1: &Controller) -> Result<GainRay, AnalysisError> {
    c1.check_loop(plant)?;
    let (n, b) = (&plant.nominal(), &plant.param_box());
    let phase = LoopPhase::new(c1);
    let (slow, fast) = time_scales(plant, c1);
    let w_lo = LOW_FACTOR / slow;
    let delay_free = b.theta().hi().is_nan() || b.theta().hi() <= 0.0;
    let w_df = HIGH_FACTOR / fast;
    if !(w_lo > 0.0 && w_lo.is_finite() && w_df.is_finite()) {
        return Err(AnalysisError::BadScales {
            decades: (slow / fast).log10(),
        });
    }
    let h0 = |w: f64| phase.psi(w) - (w * n.tau()).atan() - w * n.theta();
    // Z(0+).
    let z0 = match (c1.ki(), c1.kp()) {
        (ki, _) if ki > 0.0 => {
            if h0(w_lo) > 0.0 {
                0
            } else {
                2
            }
        }
        (ki, _) if ki < 0.0 => 1,
        (_, kp) if kp < 0.0 => 1,
        _ => 0,
    };
    // The nominal's crossings, scanned until nothing above can change the stable gains.
    let nominal_bound = |w: f64| n.k() * c1.magnitude_bound(w) / (w * (w * n.tau()).hypot(1.0));
    let w_d = if n.theta() > 0.0 {
        phase.slope_below_from(n.theta()).max(w_lo)
    } else {
        w_df
    };
    let mut crossings: Vec<NominalCrossing> = Vec::new();
    let mut scanned = w_lo;
    let mut w_end = (w_d * 2.0).max(w_lo * 10.0).min(w_df.max(w_d * 2.0));
    let nominal_stable = |count: &RootCount, g: f64| count.at(g) == 0;
    let mut nominal_intervals;
    let mut decades = 0;
    loop {
        check_span(w_lo, w_end, &[&h0])?;
        crossings.extend(member_crossings(c1, &phase, n, scanned, w_end));
        scanned = w_end;
        let mut by_gain = crossings.clone();
        by_gain.sort_by(|a, b| b.reach.total_cmp(&a.reach));
        let blocked: Vec<_> = by_gain
            .iter()
            .map(|c| {
                let at = GainBoundary {
                    gain: 1.0 / c.reach,
                    omega_rad_s: c.omega_rad_s,
                    plant: *n,
                };
                (1.0 / c.reach, 1.0 / c.reach, Some(at), Some(at))
            })
            .collect();
        let count = RootCount::new(z0, &crossings);
        nominal_intervals = stable_gaps(&blocked, None, None, |g| nominal_stable(&count, g));
        let top = nominal_intervals.last().map(|i| i.hi);
        let done = match top {
            None => true,
            Some(None) => delay_free,
            Some(Some(g_top)) => nominal_bound(scanned) < 1.0 / g_top,
        };
        if done || decades >= MAX_DECADES {
            break;
        }
        decades += 1;
        w_end = scanned * 10.0;
    }
    crossings.sort_by(|a, b| a.omega_rad_s.total_cmp(&b.omega_rad_s));
    let g_top: Option<f64> = match nominal_intervals.last() {
        None => Some(0.0),
        Some(i) => i.hi,
    };
    // The nominal's own crossing at g_top bounds the box's last interval there.
    let g_top_at = nominal_intervals.last().and_then(|i| i.hi_at);
    // The box's trace on the negative real axis, for x >= 1/g_top.
    let trace = BoxTrace {
        plant,
        c: c1,
        phase: &phase,
    };
    let box_bound =
        |w: f64| b.k().hi() * c1.magnitude_bound(w) / (w * (w * b.tau().lo()).hypot(1.0));
    let w_top = match g_top {
        Some(g) if g <= 0.0 => w_lo * 10.0,
        Some(g) if !delay_free => bound_inverse(box_bound, 1.0 / g, w_lo).max(w_lo * 10.0),
        _ => w_df.max(w_lo * 10.0),
    };
    let w_top = if delay_free { w_top.max(w_df) } else { w_top };
    let upper = |w: f64| trace.upper(w);
    let lower = |w: f64| trace.lower(w);
    check_span(w_lo, w_top, &[&upper, &lower])?;
    let grid = refine_points(
        &log_grid(w_lo, w_top, POINTS_PER_DECADE),
        |w| trace.at(w),
        |p| [trace.upper_at(p), trace.lower_at(p)],
    );
    let mut open: BTreeMap<i64, Run> = BTreeMap::new();
    let mut closed: Vec<(i64, Run, bool)> = Vec::new();
    // The turns full over a whole step, traced together as one run of the full interval
    // ([`BoxTrace::full_turns_at`]): a turn one away from the full range at either end of
    // the step is traced on its own (the residuals move by less than 2 pi across a step).
    let mut full_open: Option<Run> = None;
    let mut full_closed: Vec<(Run, bool)> = Vec::new();
    let last = grid.len() - 1;
    for i in 0..last {
        let ((wa, pa, [aa, ba]), (wb, pb, [ab, bb])) = (grid[i], grid[i + 1]);
        let mut continued: Vec<i64> = Vec::new();
        let ((a_lo, a_hi), (b_lo, b_hi)) = (trace.full_turns_at(&pa), trace.full_turns_at(&pb));
        let deep = (a_lo.max(b_lo) + 1.0, a_hi.min(b_hi) - 1.0);
        let all = turns(&[aa, ab], &[ba, bb]);
        let traced: Vec<i64> = if deep.0 <= deep.1 {
            let (d_lo, d_hi) = (deep.0 as i64, deep.1 as i64);
            let run = full_open.get_or_insert_with(|| Run {
                samples: Vec::new(),
                from_start: i == 0,
            });
            for p in [pa, pb] {
                if run.samples.last().is_none_or(|s| s.0 < p.w) {
                    let (lo, hi) = trace.full_interval_at(&p);
                    run.samples.push((p.w, lo, hi));
                }
            }
            (*all.start()..d_lo).chain(d_hi + 1..=*all.end()).collect()
        } else {
            if let Some(r) = full_open.take() {
                full_closed.push((r, false));
            }
            all.collect()
        };
        for k in traced {
            let shift = TAU * k as f64;
            let mut points: Vec<TracePoint> = vec![pa, pb];
            for (fa, fb, f) in [
                (aa + shift, ab + shift, &upper as &dyn Fn(f64) -> f64),
                (ba + shift, bb + shift, &lower as &dyn Fn(f64) -> f64),
            ] {
                if (fa > 0.0 && fb <= 0.0) || (fa < 0.0 && fb >= 0.0) {
                    let w = root(|w| f(w) + shift, wa, wb, fa, Midpoint::Geometric);
                    points.push(trace.at(w));
                }
            }
            points.sort_by(|a, b| a.w.total_cmp(&b.w));
            let feasible: Vec<Option<(f64, f64)>> =
                points.iter().map(|p| trace.interval_at(k, p)).collect();
            let points: Vec<f64> = points.iter().map(|p| p.w).collect();
            let mut run = if feasible[0].is_some() {
                open.remove(&k)
            } else {
                None
            };
            if feasible[0].is_some() && run.is_none() {
                // A run feasible at the step's start that was not open: it starts at the grid's
                // first point (or at an end the previous step's bisection put exactly here).
                run = Some(Run {
                    samples: Vec::new(),
                    from_start: i == 0,
                });
            }
            for j in 0..points.len() {
                match (feasible[j], run.as_mut()) {
                    (Some((lo, hi)), Some(r)) => {
                        if r.samples.last().is_none_or(|s| s.0 < points[j]) {
                            r.samples.push((points[j], lo, hi));
                        }
                    }
                    (Some((lo, hi)), None) => {
                        run = Some(Run {
                            samples: vec![(points[j], lo, hi)],
                            from_start: false,
                        });
                    }
                    (None, _) => {}
                }
                if j + 1 < points.len() {
                    let mid = (points[j] * points[j + 1]).sqrt();
                    let connected = feasible[j].is_some()
                        && feasible[j + 1].is_some()
                        && trace.interval(k, mid).is_some();
                    if !connected && let Some(r) = run.take() {
                        closed.push((k, r, false));
                    }
                }
            }
            if let Some(r) = run {
                continued.push(k);
                open.insert(k, r);
            }
        }
        let stale: Vec<i64> = open
            .keys()
            .copied()
            .filter(|k| !continued.contains(k))
            .collect();
        for k in stale {
            if let Some(r) = open.remove(&k) {
                closed.push((k, r, false));
            }
        }
    }
    for (k, r) in std::mem::take(&mut open) {
        closed.push((k, r, true));
    }
    full_closed.extend(full_open.map(|r| (r, true)));
    let mut reach: Vec<ReachInterval> = closed
        .into_iter()
        .filter(|(_, r, _)| !r.samples.is_empty())
        .map(|(k, r, to_end)| {
            run_reach(
                &|w| trace.interval(k, w),
                &|w, upper| trace.member(k, w, upper),
                &r,
                to_end,
            )
        })
        .collect();
    reach.extend(
        full_closed
            .into_iter()
            .filter(|(r, _)| !r.samples.is_empty())
            .map(|(r, to_end)| {
                run_reach(
                    &|w| trace.full_interval(w),
                    &|w, upper| trace.full_member(w, upper),
                    &r,
                    to_end,
                )
            }),
    );
    reach.sort_by(|a, b| a.lo.total_cmp(&b.lo));
    let reach = merge_reach(reach);
    // Blocked gains: [1/hi, 1/lo] for each component, ascending in g.
    let mut blocked: Vec<(f64, f64, Option<GainBoundary>, Option<GainBoundary>)> = reach
        .iter()
        .map(|r| {
            let boundary = |x: f64, at: Option<(f64, PlantParams)>| {
                at.map(|(w, q)| GainBoundary {
                    gain: 1.0 / x,
                    omega_rad_s: w,
                    plant: q,
                })
            };
            let g_lo = r.hi.map_or(0.0, |h| 1.0 / h);
            let g_hi = if r.lo > 0.0 {
                1.0 / r.lo
            } else {
                f64::INFINITY
            };
            (
                g_lo,
                g_hi,
                r.hi.and_then(|h| boundary(h, r.hi_at)),
                boundary(r.lo, r.lo_at),
            )
        })
        .collect();
    blocked.sort_by(|a, b| a.0.total_cmp(&b.0));
    let robust_intervals = match g_top {
        Some(g) if g <= 0.0 => Vec::new(),
        _ => {
            let count = RootCount::new(z0, &crossings);
            stable_gaps(&blocked, g_top, g_top_at, |g| nominal_stable(&count, g))
        }
    };
    Ok(GainRay {
        controller: *c1,
        small_gain_unstable_roots: z0,
        nominal_crossings: crossings,
        nominal_intervals,
        reach,
        robust_intervals,
        omega_range_rad_s: [w_lo, w_top.max(scanned)],
    })
}

/// The crossings of member `q`'s loop L1(jw, q) with the negative real axis for w in
/// [`from`, `to`]: the roots of h(w; q) + 2 pi k, by bisection between the sign changes on a
/// grid fine in the phase.
pub fn member_crossings(
    c1: &Controller,
    phase: &LoopPhase,
    q: &PlantParams,
    from: f64,
    to: f64,
) -> Vec<NominalCrossing> {
    let h = |w: f64| phase.psi(w) - (w * q.tau()).atan() - w * q.theta();
    let mut out = Vec::new();
    let grid = refine_points(&log_grid(from, to, POINTS_PER_DECADE), h, |&v| [v]);
    for pair in grid.windows(2) {
        let ((wa, ha, _), (wb, hb, _)) = (pair[0], pair[1]);
        for k in turns(&[ha, hb], &[ha, hb]) {
            let shift = TAU * k as f64;
            let (fa, fb) = (ha + shift, hb + shift);
            if !((fa > 0.0 && fb <= 0.0) || (fa < 0.0 && fb >= 0.0)) {
                continue;
            }
            let w = root(|w| h(w) + shift, wa, wb, fa, Midpoint::Geometric);
            let reach = q.k() * plant_free_magnitude(c1, w) / (w * q.tau()).hypot(1.0);
            if reach > 0.0 && reach.is_finite() {
                out.push(NominalCrossing {
                    omega_rad_s: w,
                    reach,
                    destabilising: fa > fb,
                });
            }
        }
    }
    out
}

/// The component [min lo, max hi] a run covers, its extremes refined by golden sections.
/// `interval` is the run's interval at w (None off the run), `member` the member reaching its
/// upper (true) or lower end at w.
fn run_reach(
    interval: &dyn Fn(f64) -> Option<(f64, f64)>,
    member: &dyn Fn(f64, bool) -> Option<PlantParams>,
    run: &Run,
    to_end: bool,
) -> ReachInterval {
    let s = &run.samples;
    let hi_f = |w: f64| interval(w).map_or(f64::NEG_INFINITY, |v| v.1);
    let lo_f = |w: f64| interval(w).map_or(f64::NEG_INFINITY, |v| -v.0);
    let refine = |f: &dyn Fn(f64) -> f64, idx: usize| -> (f64, f64) {
        let mut best = (s[idx].0, f(s[idx].0));
        if s.len() >= 2 {
            let a = s[idx.saturating_sub(1)].0;
            let b = s[(idx + 1).min(s.len() - 1)].0;
            let g = golden_max(&f, a, b, GOLDEN_STEPS);
            if g.1 > best.1 {
                best = g;
            }
        }
        best
    };
    let arg = |key: &dyn Fn(&(f64, f64, f64)) -> f64| {
        (0..s.len())
            .max_by(|&a, &b| key(&s[a]).total_cmp(&key(&s[b])))
            .unwrap_or(0)
    };
    let (w_hi, hi) = refine(&hi_f, arg(&|x| x.2));
    let (w_lo, neg_lo) = refine(&lo_f, arg(&|x| -x.1));
    ReachInterval {
        lo: if to_end { 0.0 } else { -neg_lo },
        hi: (!run.from_start).then_some(hi),
        lo_at: (!to_end)
            .then(|| member(w_lo, false).map(|q| (w_lo, q)))
            .flatten(),
        hi_at: (!run.from_start)
            .then(|| member(w_hi, true).map(|q| (w_hi, q)))
            .flatten(),
    }
}

/// Merges overlapping components (sorted by lo).
fn merge_reach(sorted: Vec<ReachInterval>) -> Vec<ReachInterval> {
    let mut out: Vec<ReachInterval> = Vec::new();
    for r in sorted {
        match out.last_mut() {
            Some(last) if last.hi.is_none_or(|h| r.lo <= h) => {
                if last.hi.is_some() && r.hi.is_none_or(|h| h > last.hi.unwrap_or(f64::INFINITY)) {
                    last.hi = r.hi;
                    last.hi_at = r.hi_at;
                }
            }
            _ => out.push(r),
        }
    }
    out
}

impl RobustGainMargin {
    /// Why the margin is not an ordinary factor > 1 with its member: infinite (no larger gain
    /// makes a member unstable), or not robust (the value, <= 1, is the factor the gains must
    /// shrink by, 0 where no smaller gain is robust either); None where it is one.
    pub fn reason(&self) -> Option<super::margins::MarginReason> {
        use super::margins::MarginReason;
        match (self.robust, self.value) {
            (true, None) => Some(MarginReason::NoDestabilisingGain),
            (true, Some(_)) => None,
            (false, _) => Some(MarginReason::GainBelowOne),
        }
    }
}

impl GainRay {
    /// The robustly stable interval holding gain `g`, if any.
    pub fn robust_interval_at(&self, g: f64) -> Option<&GainInterval> {
        self.robust_intervals.iter().find(|i| i.contains(g))
    }

    /// Z(g): the nominal's right half-plane roots at gain `g` (not at a crossing's own gain).
    pub fn unstable_roots_at(&self, g: f64) -> i64 {
        unstable_roots(self.small_gain_unstable_roots, &self.nominal_crossings, g)
    }

    /// Whether the nominal loop is stable at gain `g`.
    pub fn nominal_stable_at(&self, g: f64) -> bool {
        unstable_roots(self.small_gain_unstable_roots, &self.nominal_crossings, g) == 0
    }

    /// The robust gain margin of C1 itself (g = 1).
    pub fn margin(&self) -> RobustGainMargin {
        let at = |b: Option<GainBoundary>| (b.map(|b| b.omega_rad_s), b.map(|b| b.plant));
        if let Some(i) = self.robust_interval_at(1.0) {
            let (w, q) = at(i.hi_at);
            return RobustGainMargin {
                value: i.hi,
                omega_rad_s: w,
                plant: q,
                robust: true,
            };
        }
        match self
            .robust_intervals
            .iter()
            .rev()
            .find(|i| i.hi.is_some_and(|h| h <= 1.0))
        {
            Some(i) => {
                let (w, q) = at(i.hi_at);
                RobustGainMargin {
                    value: i.hi,
                    omega_rad_s: w,
                    plant: q,
                    robust: false,
                }
            }
            None => RobustGainMargin {
                value: Some(0.0),
                omega_rad_s: None,
                plant: None,
                robust: false,
            },
        }
    }

    /// The robust intervals as [lo, hi] pairs (hi None: unbounded).
    pub fn interval_pairs(&self) -> Vec<(f64, Option<f64>)> {
        self.robust_intervals.iter().map(|i| (i.lo, i.hi)).collect()
    }

    /// A member whose loop passes through -x (x > 0) of the negative real axis, with the
    /// frequency; None where the trace does not hold x.
    pub fn member_reaching(&self, plant: &UncertainPlant, x: f64) -> Option<(f64, PlantParams)> {
        member_reaching(plant, &self.controller, x, self.omega_range_rad_s)
    }
}

/// A member with L1(jw, q) = -x: scans the turns over the range for a frequency whose interval
/// holds x, then solves K m(w, tau) = x on it.
pub fn member_reaching(
    plant: &UncertainPlant,
    c1: &Controller,
    x: f64,
    range: [f64; 2],
) -> Option<(f64, PlantParams)> {
    let phase = LoopPhase::new(c1);
    let trace = BoxTrace {
        plant,
        c: c1,
        phase: &phase,
    };
    let grid = refine_points(
        &log_grid(range[0], range[1], POINTS_PER_DECADE),
        |w| trace.at(w),
        |p| [trace.upper_at(p), trace.lower_at(p)],
    );
    let b = &plant.param_box();
    let mut best: Option<(f64, f64, i64)> = None;
    for &(w, p, [upper, lower]) in &grid {
        for k in trace.turns_at(&p, upper, lower) {
            if let Some((lo, hi)) = trace.interval_at(k, &p)
                && lo <= x
                && x <= hi
            {
                // Deepest inside, relative.
                let depth = (x / lo).ln().min((hi / x).ln());
                if best.is_none_or(|bst| depth > bst.1) {
                    best = Some((w, depth, k));
                }
            }
        }
    }
    let (w, _, k) = best?;
    let (a, bb) = trace.angles(k, w)?;
    let g = plant_free_magnitude(c1, w);
    // x = K g cos(alpha): K in [K-, K+], alpha in [a, bb].
    let mid_k = (b.k().lo() * b.k().hi()).sqrt();
    let cos_alpha = (x / (mid_k * g)).clamp(bb.cos(), a.cos());
    let alpha = cos_alpha.acos().clamp(a, bb);
    let k_gain = (x / (g * alpha.cos())).clamp(b.k().lo(), b.k().hi());
    let base = phase.psi(w) + TAU * k as f64;
    Some((w, b.member(k_gain, alpha.tan() / w, (base - alpha) / w)))
}
