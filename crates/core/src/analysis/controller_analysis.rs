//! The robust analysis of one fixed controller C (any PD, PI or PID, [`super::controller`]) over
//! the box: the same tests as for the IMC-PD, for C.
//!
//! * At one frequency the loop's value set is C(jw) V(jw), a rotation and scaling of the plant's
//!   exact set, so its boundary is still on the 12 edge images; the disk (l(w) is the plant's,
//!   since C cancels in |L - L0| / |L0|; T0 = L0/(1 + L0) with L0 = C p0), the critical line,
//!   rho_c and k_N (Eqs. 21, 22, 33) are read on it as for the IMC-PD ([`super::FrequencyAnalysis`]).
//! * Nominal stability and the CDT verdict are exact, from the gain ray through C
//!   ([`super::gain_ray`]: g = 1 on the ray g C): the nominal loop is stable iff its root count
//!   Z(1) is 0, and the box is robustly stable (zero exclusion, Eq. 22's theorem with exact value
//!   sets) iff g = 1 lies in one of the ray's robustly stable intervals. The robust gain margin
//!   is that interval's upper end. For the IMC-PD of lambda, the ray through it is the IMC line
//!   (g = lambda / lambda'), so lambda_min (CDT) = lambda / margin.
//! * The peaks max_w |T0| l and max_w k_N are searched by the IMC engine's rule
//!   ([`super::design`], [`super::frequency`]), so that on an IMC-PD both engines examine the
//!   same frequencies and give the same numbers: the family's grid, continued above to where
//!   every member's |L| is below 0.01 ([`tail_rad_s`], above which both quantities are below
//!   0.0203; w_hi(lambda) for the IMC-PD) and below to 1e-2 / T_c where the controller's
//!   slowest time scale T_c is slower than the family's, and with an integral term to below
//!   every member's gain crossover ([`peak_range_rad_s`]); then below a decade at a time while
//!   the maximum sits on the lowest point, and where the curve still rises when it is flat to
//!   1e-12 (or after [`super::design::MAX_LOW_DECADES`]) the peak is its w -> 0 limit in closed form
//!   ([`low_frequency_limit`]), reported at w = 0. The best local maxima are refined by Brent's
//!   search (golden sections with parabolic steps, to the bracket 40 golden sections leave),
//!   with the frequencies of the nominal's crossings and of the ray's boundary members added,
//!   and k_N is evaluated at the vertices' crossings of the negative real axis too
//!   ([`vertex_crossovers`]) and, for a box with one parameter uncertain, where a vertex's loop
//!   lies on the critical line ([`critical_line_events`], the ends of k_N's windows); where the CDT fails with a stable nominal, a member whose loop
//!   passes through -1 is found on the trace and its frequency added too (-1 lies in V and in
//!   the disk there, so both peaks are >= 1). The disk test's verdict is its peak < 1 (and,
//!   since the disk holds V, never robust where the CDT is not).
//! * The worst member: at the k_N peak (or a given w), the box point at the critical
//!   perturbation point (Eq. 33); where the box is not robust, among that one, the member through
//!   -1 and the members at the ends of the trace's component holding 1, the one whose rightmost
//!   closed-loop pole lies farthest right (Newton on the characteristic quasi-polynomial,
//!   checked by the argument principle); on a tie (poles within 1e-9 of their size) a member
//!   of the trace, as the lambda path names the box's critical member below lambda_min, unless
//!   it is the critical perturbation's member itself (one member reached both ways), which is
//!   then reported at the k_N peak. A member of the trace is reported at its own crossing of
//!   the negative real axis on the wrong side of -1 nearest its pole
//!   ([`super::worst::crossing_near_pole`]), the nominal as [`WorstKind::Nominal`]; where none
//!   of these is unstable to rounding the box's vertices and members beside -1 are searched
//!   ([`super::worst::unstable_member`]). Members on an edge are named by it
//!   ([`EdgeId::of_member`]), as the lambda path names them, vertices alike.
//! * The margins of the box: the gain margin is the robust gain margin; Ms = max 1/dist(-1, V),
//!   Mt = max |z/(1 + z)| over V, the phase margin min over the members' gain crossovers of
//!   pi + Phi (the edge images' intersections with the unit circle, Phi the continuous phase of
//!   [`super::controller`]), the delay margin min PM/w: as in [`super::margins`], on the grid and
//!   refined. Ms and Mt are at least 1, their limits at w -> infinity (the loop is strictly
//!   proper) and w -> 0 (|T(0)| = 1: Kp and Ki are not both 0, so the loop integrates), which a
//!   maximum below 1 on the grid reports with that reason, as the lambda path does.
//!
//! * Where they are read: on one geometric lattice of frequencies, the family's grid
//!   ([`DesignSearch::family_grid`]) continued at its density over the controller's range. At
//!   each, C(jw) V(jw) = r V1(jw) with V1 the value set under the unit IMC-PD
//!   c1(s) = (1 + tau0 s)/K0 and r = C(jw)/c1(jw), a complex number: the loop reaches -1 where
//!   the unit frame's reaches -1/r. So every quantity is read in the unit frame with the
//!   critical point moved there (as [`super::curves`] does for lambda, r = 1/lambda):
//!   |T0| = |L1| / |L1 + 1/r|, k_N and l(w) unchanged (ratios), rho_c scaled by |r|,
//!   Ms = |1/r| / dist(-1/r, V1), Mt = max over V1 of |u| / |u + 1/r|, and the unit circle is
//!   |u| = 1/|r|. The unit frames depend on the family only: [`analyse_controller_in`] and
//!   [`ControllerAnalysis::margins_in`] read them from the design search's cache (value sets and
//!   l(w) built once per family), [`analyse_controller`] builds them. Where the disk (centre L1,
//!   radius |L1| l, holding V1) shows that a frequency cannot hold the maximum of Ms or Mt found
//!   so far, or that V1 misses the unit circle, it is not evaluated exactly, as for the lambda
//!   path ([`super::margins`]); the frequencies where the maximum is likely (the nominal's
//!   largest |S| or |T|, the k_N peak) are evaluated first, and at each frequency only the edges
//!   whose own bound reaches the best so far. The margins' refinements (Brent's search, as for
//!   the peaks) are evaluated in the loop's own frame; the peaks' searches off the lattice in the
//!   unit frame, as on it (the frame the IMC engine reads there, its l(w) bit for bit).
//!
//! Assumptions: the loop is strictly proper ([`Controller::check_loop`]) and the box connected.

use super::controller::{LoopPhase, gain_crossovers_rad_s, loop_magnitude, phase_residual};
use super::critical_line::critical_line_events;
use super::curves::{
    CurveCache, CurvePoint, UnitFrame, controller_curves, critical_reach, unit_controller,
};
use super::design::{DesignSearch, Peak, Peaks, extend_below_until_flat};
use super::frequency::{LOW_FACTOR, TAIL_FACTOR};
use super::gain_ray::{GainRay, RobustGainMargin, gain_ray, member_crossings, member_reaching};
use super::geometry::Modulus;
use super::margins::{
    DiskBounds, FamilyMargin, FamilyMargins, MarginReason, disk_bounds_toward, ms_toward,
    ms_toward_above, mt_toward, mt_toward_above, unit_circle_fractions_toward,
};
use super::poles::RightmostPole;
use super::worst::{cpr_member, crossing_near_pole, member_pole, unstable_member};
use super::{
    AnalysisError, CRITICAL_POINT, EdgeId, FrequencyAnalysis, ValueSet, Verdict, Verdicts,
    WorstKind, WorstMember,
};
use crate::model::{Controller, ImcPd, PlantParams, UncertainPlant};
use crate::numerics::maxima::{
    GOLDEN_ITERATIONS, REFINED_CANDIDATES, extend_while_at_ends, refine_maxima_brent,
};
use num_complex::Complex64;
use serde::Serialize;
use std::borrow::Cow;
use std::f64::consts::{PI, TAU};

/// Points per decade of the lattice where no family grid defines it.
const POINTS_PER_DECADE: f64 = 200.0;
/// The weakest member's |L| at the lower end of the margins' range, at least
/// ([`below_crossovers_rad_s`]).
const LOW_END_MAGNITUDE: f64 = 4.0;
/// Points per decade of the scan for a vertex's gain crossovers, 12 % apart in w (a PID's
/// lead can lift |L| back over 1; two crossings closer than a step are not seen here, the
/// lattice's value sets still see them where the box is not thin).
const CROSSOVER_SCAN_PER_DECADE: f64 = 20.0;
/// How far |r| = |C/c1| may be from 1, either way, for a sample to be read in the unit frame
/// ([`Sample::readable`]).
const MAX_FRAME_SCALE: f64 = 1e40;
/// The most lattice points one search reads.
const MAX_POINTS: i64 = 1_000_000;
/// Local extrema refined per margin and golden-section steps each, as for the lambda path's
/// margins ([`super::margins`]).
const MARGIN_REFINED: usize = 2;
const MARGIN_GOLDEN_STEPS: usize = 30;
/// Rightmost poles closer than this, relative to the pole's size, are taken as one (the worst
/// member's choice between a CPR member and a member reaching the negative real axis).
const POLE_TIE_REL: f64 = 1e-9;

/// The analysis of one controller over the box.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ControllerAnalysis {
    pub controller: Controller,
    pub verdicts: Verdicts,
    pub peaks: Peaks,
    pub robust_gain_margin: RobustGainMargin,
    pub ray: GainRay,
    /// A member whose loop passes through -1 (frequency, member), where the CDT fails with a
    /// stable nominal.
    pub event: Option<(f64, PlantParams)>,
    /// The frequencies the peaks were searched over, rad/s (both searches together, as
    /// [`Peaks::omega_range_rad_s`]).
    pub omega_range_rad_s: [f64; 2],
    /// The frequencies the margins and the vertices' gain crossovers are read over, rad/s
    /// ([`margin_range_rad_s`]).
    #[serde(skip)]
    pub margin_range_rad_s: [f64; 2],
}

/// The sup over w of K+ |C_d(jw)| / |1 + j w tau-|, C_d = Kp + Kd jw / (1 + jw Tf) the
/// controller without its integral term, so that every member's loop has
/// |L(jw, q)| <= K+ |Ki| / w^2 + G / w. With x = w^2, |C_d|^2 = (P + Q x) / (1 + a x)
/// (P = Kp^2, Q = (Kp Tf + Kd)^2, a = Tf^2) and |1 + jw tau-|^2 = 1 + b x (b = tau-^2), so
/// G^2 / K+^2 = sup f, f(x) = (P + Q x) / ((1 + a x)(1 + b x)). Without a filter (a = 0) f is
/// monotone, sup f = max(P, Q / b); with one, f(0) = P, f(oo) = 0, and f' = 0 where
/// a b Q x^2 + 2 a b P x + P (a + b) - Q = 0, whose one positive root exists where
/// Q > P (a + b). For the IMC-PD (Kp = 1/(lambda K0), Kd = Kp tau0, Tf = 0) G is
/// M / lambda, M = (K+ / K0) max(1, tau0 / tau-) the loop-gain bound of [`super::frequency`].
pub fn loop_gain_bound(plant: &UncertainPlant, c: &Controller) -> f64 {
    let (kp, kd, tf) = (c.kp(), c.kd(), c.tf_s());
    let tau = plant.param_box().tau().lo();
    let k_hi = plant.param_box().k().hi();
    if tf == 0.0 {
        return k_hi * kp.abs().max(kd.abs() / tau);
    }
    let (p, q) = (kp * kp, (kp * tf + kd) * (kp * tf + kd));
    let (a, b) = (tf * tf, tau * tau);
    let f = |x: f64| (p + q * x) / ((1.0 + a * x) * (1.0 + b * x));
    let mut sup = p;
    let excess = q - p * (a + b);
    if excess > 0.0 {
        // The positive root, without cancellation: x = excess / (a b P + sqrt((a b P)^2 +
        // a b Q excess)).
        let abp = a * b * p;
        let x = excess / (abp + (abp * abp + a * b * q * excess).sqrt());
        if x.is_finite() {
            sup = sup.max(f(x));
        }
    }
    k_hi * sup.sqrt()
}

/// The upper end of the controller's frequencies: where the bound
/// K+ |Ki| / w^2 + G / w of every member's |L| ([`loop_gain_bound`]) falls to
/// 1 / [`TAIL_FACTOR`], w = TAIL (G + sqrt(G^2 + 4 K+ |Ki| / TAIL)) / 2; TAIL G without an
/// integral term, the IMC's w_hi = TAIL M / lambda for the IMC-PD. Above it both test
/// quantities are below 0.0203 ([`super::frequency`]).
pub fn tail_rad_s(plant: &UncertainPlant, c: &Controller) -> f64 {
    let g = loop_gain_bound(plant, c);
    let w = if c.ki() == 0.0 {
        TAIL_FACTOR * g
    } else {
        let integral = 4.0 * plant.param_box().k().hi() * c.ki().abs() / TAIL_FACTOR;
        0.5 * TAIL_FACTOR * (g + g.hypot(integral.sqrt()))
    };
    w.min(f64::MAX / 4.0)
}

/// The slowest time scale of `c` ([`Controller::time_scales_s`]), 0 where it has none.
fn controller_time_scale_s(c: &Controller) -> f64 {
    c.time_scales_s().into_iter().fold(0.0, f64::max)
}

/// Below the time scales every member's |L| falls as a power of w (1/w, 1/w^2 with Ki), and
/// at every w |L| grows with K and falls with tau, so where the weakest member (K-, tau+) has
/// |L| >= [`LOW_END_MAGNITUDE`] no member has a gain crossover lower: from `lo` down, halving,
/// until it does (a slow loop's crossovers, a small gain's, lie above).
fn below_crossovers_rad_s(plant: &UncertainPlant, c: &Controller, lo: f64) -> f64 {
    let (n, b) = (&plant.nominal(), &plant.param_box());
    let weakest = b.member(b.k().lo(), b.tau().hi(), n.theta());
    let mut lo = lo;
    while loop_magnitude(c, &weakest, lo) < LOW_END_MAGNITUDE && lo > 1e-290 {
        lo /= 2.0;
    }
    lo
}

/// The frequency range of the peaks for `c` on `plant` before a search extends it below (as
/// [`DesignSearch::peaks`] does), with `grid` the family's grid ends
/// ([`DesignSearch::family_grid`]):
/// * from the grid's lower end, or [`LOW_FACTOR`] / T_c where the controller's slowest time
///   scale T_c is slower than the family's; with an integral term (whose loops fall as 1/w^2
///   and may turn again below the family's time scales), down to below every member's gain
///   crossover ([`below_crossovers_rad_s`]);
/// * to the grid's upper end, or [`tail_rad_s`] where that is higher.
///
/// For the IMC-PD of lambda (T_c = tau0, no integral term, [`tail_rad_s`] = TAIL M / lambda)
/// this is the IMC engine's range at lambda: the grid, continued above to w_hi(lambda)
/// ([`super::frequency::omega_range_rad_s`]). Without a grid (a family whose scales are too
/// far apart for one), [`LOW_FACTOR`] / T (T the slowest time scale of the family and the
/// controller) to [`tail_rad_s`].
fn peak_range_on(grid: Option<[f64; 2]>, plant: &UncertainPlant, c: &Controller) -> [f64; 2] {
    let (n, b) = (&plant.nominal(), &plant.param_box());
    let controller_lo = LOW_FACTOR / controller_time_scale_s(c);
    let tail = tail_rad_s(plant, c);
    let [mut lo, hi] = match grid {
        Some([g_lo, g_hi]) => [g_lo.min(controller_lo), g_hi.max(tail)],
        None => {
            let family = b.tau().hi().max(n.tau()).max(b.theta().hi());
            [(LOW_FACTOR / family).min(controller_lo), tail]
        }
    };
    if c.ki() != 0.0 || grid.is_none() {
        lo = below_crossovers_rad_s(plant, c, lo);
    }
    [lo, hi.max(lo * 10.0)]
}

/// The frequency range of the peaks for `c` on `plant` before their search extends it below
/// (see [`peak_range_on`]).
pub fn peak_range_rad_s(plant: &UncertainPlant, c: &Controller) -> [f64; 2] {
    let grid = DesignSearch::family_grid(plant)
        .ok()
        .and_then(|g| Some([*g.omega_rad_s.first()?, *g.omega_rad_s.last()?]));
    peak_range_on(grid, plant, c)
}

/// The frequency range of the margins and of the vertices' gain crossovers: the peaks' range
/// before their search extends it ([`peak_range_on`]), continued down to below every
/// member's gain crossover ([`below_crossovers_rad_s`]) so that a slow loop's crossovers lie
/// in it. (The margins' searches extend it themselves where a maximum sits at an end.)
fn margin_range_rad_s(plant: &UncertainPlant, c: &Controller, peaks: [f64; 2]) -> [f64; 2] {
    let (n, b) = (&plant.nominal(), &plant.param_box());
    let slow = [
        b.tau().hi(),
        n.tau(),
        b.theta().hi(),
        controller_time_scale_s(c),
    ]
    .into_iter()
    .fold(0.0, f64::max);
    let lo = below_crossovers_rad_s(plant, c, LOW_FACTOR / slow);
    [lo.min(peaks[0]), peaks[1]]
}

/// The w -> 0 limit of the test's quantity under `c`, where it is known in closed form.
///
/// * Disk: |T0| -> 1 (the loop integrates: the plant does, and C(0) != 0 since Kp and Ki are
///   not both 0) and l(w) -> l(0) = max |K/K0 - 1| (L / L0 -> K / K0), as
///   [`DesignSearch::l_zero`].
/// * CDT, a PD (Ki = 0), C = Kp (1 + Td s) / (1 + Tf s) with Td - Tf = Kd / Kp =: D: the loop
///   expands as L(jw, q) = K Kp [1 / (jw) - (theta + tau - D)] + O(w), so with
///   lambda_e = 1 / (Kp K0), k = K / K0, a = theta + tau - D, the frame lambda_e w L is
///   -j k - w k a + O(w^2), the IMC-PD's of [`DesignSearch::low_frequency_limit`] with tau0
///   replaced by D and lambda by lambda_e: a vertical strip, the members of gain k at height
///   -k with real parts -w k [a-, a+]. The critical line from -j - w a0 to the critical point
///   -lambda_e w passes at fraction t through -j (1 - t) - w (a0 + t (lambda_e - a0)), in the
///   strip iff 1 - t >= K- / K0 and (1 - t) a- <= a0 + t (lambda_e - a0) <= (1 - t) a+. k_N is
///   the largest such t: the smallest of 1 - K-/K0, (a+ - a0) / (lambda_e + a+ - a0) where
///   lambda_e + a+ - a0 > 0 (the line leaves on the left) and (a0 - a-) / (a0 - a- - lambda_e)
///   where lambda_e < a0 - a- (on the right; below 1, so binding, only for Kp < 0). D cancels in every difference
///   a+- - a0, so the limit depends on Kp and the box alone; for the IMC-PD it is the IMC
///   engine's.
/// * CDT with an integral term: s^2 L / (K Ki) = 1 + s (Ti - theta - tau) + O(s^2),
///   Ti = Kp / Ki, so the frame (w^2 / (Ki K0)) L is -k (1 + j w (Ti - a) + O(w^2)), a = theta +
///   tau: a horizontal strip of angular width w (a+ - a-) about the negative real axis, the
///   critical point at -w^2 / (Ki K0), O(w^2). The critical line from the nominal toward it
///   keeps the nominal's angle w (Ti - a0) to O(w^3), strictly inside the strip's angles where
///   a- < a0 < a+, and meets the members of that angle at radius (1 - t)(1 + O(w^2)): k_N ->
///   1 - K-/K0. Where a- = a+ (theta and tau fixed) the value set is a radial segment that the
///   line meets only at the nominal: 0. With the nominal on the strip's edge (a0 = a- < a+ or
///   a0 = a+ > a-) the third-order terms decide: no closed form (None; the search follows the
///   curve to where it is flat instead).
pub fn low_frequency_limit(plant: &UncertainPlant, c: &Controller, cdt: bool) -> Option<f64> {
    let (n, b) = (&plant.nominal(), &plant.param_box());
    let gain_spread = 1.0 - b.k().lo() / n.k();
    if !cdt {
        return Some((b.k().hi() / n.k() - 1.0).abs().max(gain_spread.abs()));
    }
    // a+ - a0 and a0 - a-, from the box's own differences (exact for a thin box).
    let above = (b.theta().hi() - n.theta()) + (b.tau().hi() - n.tau());
    let below = (n.theta() - b.theta().lo()) + (n.tau() - b.tau().lo());
    if c.ki() == 0.0 {
        let lambda = 1.0 / (c.kp() * n.k());
        let mut t = gain_spread;
        if lambda + above > 0.0 {
            t = t.min(above / (lambda + above));
        }
        if lambda < below {
            t = t.min(below / (below - lambda));
        }
        return Some(t.max(0.0));
    }
    match (above > 0.0, below > 0.0) {
        (true, true) => Some(gain_spread.max(0.0)),
        (false, false) => Some(0.0),
        _ => None,
    }
}

/// The frequencies the peaks and the margins are read at: the geometric lattice
/// w_k = e^(a + k d) of the family's grid ([`DesignSearch::family_grid`]), continued beyond its
/// ends at the same density. Where the design search's cache of that grid is given, its frames
/// (the value sets in the frame of the unit IMC-PD c1(s) = (1 + tau0 s)/K0, and l(w)) are read
/// from it instead of being built again.
struct Lattice<'a> {
    plant: &'a UncertainPlant,
    unit: ImcPd,
    ln_lo: f64,
    step: f64,
    cache: Option<&'a CurveCache>,
    /// The family grid's own frequencies where no cache is given (so that a frame built here is
    /// the one the cache holds, bit for bit).
    grid: Vec<f64>,
    /// The family grid's ends (its indices are 0..len), None where no grid defines the lattice.
    ends: Option<[f64; 2]>,
    len: i64,
}

/// (ln w_0, d) of a grid that is one geometric lattice, ascending.
fn geometric(w: &[f64]) -> Option<(f64, f64)> {
    let n = w.len();
    if n < 2 {
        return None;
    }
    let a = w[0].ln();
    let step = (w[n - 1].ln() - a) / (n - 1) as f64;
    let on_lattice = w
        .iter()
        .enumerate()
        .all(|(i, &x)| ((x.ln() - a) / step - i as f64).abs() < 1e-6);
    (step > 0.0 && step.is_finite() && on_lattice).then_some((a, step))
}

/// One frequency of the lattice (or an extra one): the frame of the unit IMC-PD there, the
/// controller's critical point in it, -c1(jw)/C(jw) (the loop is C p = r c1 p with
/// r = C/c1, so L = -1 where the frame's loop is -1/r), and |r|, which scales lengths back to
/// the loop's frame. |T0|, l(w), k_N, Ms and Mt are ratios, unchanged by the scaling: each is
/// read in the frame with the critical point moved (module [`super::curves`] does the same for
/// lambda, r = 1/lambda).
struct Sample<'a> {
    frame: Cow<'a, UnitFrame>,
    critical: Complex64,
    scale: f64,
}

impl Sample<'_> {
    fn omega_rad_s(&self) -> f64 {
        self.frame.value_set.omega_rad_s
    }

    /// The frame can be read: C(jw) != 0 and |r| within [`MAX_FRAME_SCALE`] of 1 either way
    /// (else the loop frame's own analysis is taken). Far from 1 (a tiny or huge gain, at
    /// frequencies far below the family's grid) the frame's lengths and the critical point are
    /// so far apart in magnitude that products of their squares overflow, while the loop's own
    /// frame keeps |L| near 1 there.
    fn readable(&self) -> bool {
        readable(self.critical, self.scale)
    }
}

/// A frame whose critical point is `critical` and whose scale is `scale` can be read
/// ([`Sample::readable`]).
fn readable(critical: Complex64, scale: f64) -> bool {
    critical.is_finite() && scale > 1.0 / MAX_FRAME_SCALE && scale < MAX_FRAME_SCALE
}

impl<'a> Lattice<'a> {
    fn new(
        plant: &'a UncertainPlant,
        cache: Option<&'a CurveCache>,
    ) -> Result<Self, AnalysisError> {
        let unit = unit_controller(plant)?;
        let cached = cache.and_then(|c| geometric(&c.grid.omega_rad_s).map(|g| (g, c)));
        let (ln_lo, step, cache, grid) = match cached {
            Some(((a, d), c)) => (a, d, Some(c), Vec::new()),
            None => match DesignSearch::family_grid(plant)
                .ok()
                .and_then(|g| geometric(&g.omega_rad_s).map(|l| (l, g.omega_rad_s)))
            {
                Some(((a, d), g)) => (a, d, None, g),
                None => (
                    0.0,
                    std::f64::consts::LN_10 / POINTS_PER_DECADE,
                    None,
                    Vec::new(),
                ),
            },
        };
        let own = cache.map_or(&grid[..], |c| &c.grid.omega_rad_s[..]);
        let ends = match (own.first(), own.last()) {
            (Some(&a), Some(&b)) => Some([a, b]),
            _ => None,
        };
        Ok(Self {
            plant,
            unit,
            ln_lo,
            step,
            cache,
            len: own.len() as i64,
            grid,
            ends,
        })
    }

    fn cached(&self, k: i64) -> Option<&'a UnitFrame> {
        let c = self.cache?;
        usize::try_from(k).ok().and_then(|k| c.frames().get(k))
    }

    /// Refuses a range whose lattice (with the family's grid) has more than [`MAX_POINTS`]
    /// points: the peaks and margins would read only part of it.
    fn check_points(&self, [lo, hi]: [f64; 2]) -> Result<(), AnalysisError> {
        let index = |w: f64| (w.ln() - self.ln_lo) / self.step;
        let (a, b) = (index(lo).min(0.0), index(hi).max(self.len as f64));
        let needed = b - a + 1.0;
        if needed.is_finite() && needed <= MAX_POINTS as f64 {
            Ok(())
        } else {
            Err(AnalysisError::TooLarge {
                what: super::Work::LatticePoints,
                needed,
                limit: MAX_POINTS as f64,
            })
        }
    }

    /// The indices covering [lo, hi] (one step beyond each end at most).
    fn indices(&self, [lo, hi]: [f64; 2]) -> std::ops::RangeInclusive<i64> {
        let index = |w: f64| (w.ln() - self.ln_lo) / self.step;
        let a = index(lo).floor().clamp(-1e15, 1e15) as i64;
        let b = (index(hi).ceil().clamp(-1e15, 1e15) as i64).clamp(a + 1, a + MAX_POINTS);
        a..=b
    }

    /// The indices of the peaks' samples over [lo, hi] ([`peak_range_on`]), and `hi` itself
    /// where it lies above the family's grid: the grid's own points (0..len) and the lattice
    /// below them down to `lo` and above them to the last point below `hi`, as the IMC engine
    /// samples its grid continued to w_hi(lambda). A bound within 1e-6 of a step of a lattice
    /// point is taken as that point (the rounding of lo and hi). At most [`MAX_POINTS`].
    fn peak_indices(&self, [lo, hi]: [f64; 2]) -> (std::ops::RangeInclusive<i64>, Option<f64>) {
        let index = |w: f64| ((w.ln() - self.ln_lo) / self.step).clamp(-1e15, 1e15);
        let mut a = (index(lo) + 1e-6).floor() as i64;
        let (mut b, mut top) = match self.ends {
            Some([_, g_hi]) if hi <= g_hi * (1.0 + 1e-12) => (self.len - 1, None),
            Some(_) => ((index(hi) - 1e-6).ceil() as i64 - 1, Some(hi)),
            None => ((index(hi) - 1e-6).ceil() as i64, None),
        };
        if self.ends.is_some() {
            a = a.min(0);
            b = b.max(self.len - 1);
        }
        if b > a + MAX_POINTS {
            b = a + MAX_POINTS;
            top = None;
        }
        (a..=b.max(a + 1), top)
    }

    fn with_frame(&self, c: &Controller, frame: Cow<'a, UnitFrame>) -> Sample<'a> {
        let w = frame.value_set.omega_rad_s;
        let r = c.freq_response(w) / self.unit.freq_response(w);
        Sample {
            frame,
            critical: -1.0 / r,
            scale: r.modulus(),
        }
    }

    fn sample(&self, c: &Controller, k: i64) -> Sample<'a> {
        let frame = match self.cached(k) {
            Some(f) => Cow::Borrowed(f),
            None => {
                let w = usize::try_from(k)
                    .ok()
                    .and_then(|i| self.grid.get(i).copied())
                    .unwrap_or_else(|| (self.ln_lo + k as f64 * self.step).exp());
                Cow::Owned(UnitFrame::new(self.plant, &self.unit, w))
            }
        };
        self.with_frame(c, frame)
    }

    fn fresh(&self, c: &Controller, w: f64) -> Sample<'a> {
        self.with_frame(c, Cow::Owned(UnitFrame::new(self.plant, &self.unit, w)))
    }

    /// k_N at `w` off the lattice: the unit frame's value set toward the controller's
    /// critical point (the value set the IMC engine reads there; no l(w) needed), or the loop
    /// frame's where the unit frame cannot be read.
    fn k_n_at(&self, c: &Controller, w: f64) -> f64 {
        let r = c.freq_response(w) / self.unit.freq_response(w);
        let critical = -1.0 / r;
        if readable(critical, r.modulus()) {
            critical_reach(&ValueSet::new(self.plant, &self.unit, w), critical).1
        } else {
            critical_reach(&ValueSet::with_controller(self.plant, c, w), CRITICAL_POINT).1
        }
    }

    /// |T0| l at `w` off the lattice: the unit frame's (l(w) and |L1| / |L1 - critical|, as
    /// [`UnitFrame::toward`] reads them), or the loop frame's where it cannot be read.
    fn disk_at(&self, c: &Controller, w: f64) -> f64 {
        let r = c.freq_response(w) / self.unit.freq_response(w);
        let critical = -1.0 / r;
        let (l0, l, critical) = if readable(critical, r.modulus()) {
            let f = UnitFrame::new(self.plant, &self.unit, w);
            (f.value_set.l0, f.l_mult, critical)
        } else {
            let vs = ValueSet::with_controller(self.plant, c, w);
            (vs.l0, vs.uncertainty_bound().l_mult, CRITICAL_POINT)
        };
        l0.modulus() / (l0 - critical).modulus().max(1e-300) * l
    }

    /// The curves' point of a sample.
    fn point(&self, c: &Controller, s: &Sample) -> CurvePoint {
        if s.readable() {
            s.frame.toward(s.critical, s.scale)
        } else {
            CurvePoint::of_loop(&FrequencyAnalysis::with_controller(
                self.plant,
                c,
                s.omega_rad_s(),
            ))
        }
    }
}

/// Both closures, on two threads where there are (rayon; one after the other in the browser).
fn join<A: Send, B: Send>(a: impl FnOnce() -> A + Send, b: impl FnOnce() -> B + Send) -> (A, B) {
    #[cfg(not(target_arch = "wasm32"))]
    {
        rayon::join(a, b)
    }
    #[cfg(target_arch = "wasm32")]
    {
        (a(), b())
    }
}

/// `f` over `items` in order, spread over the threads there are (chunks of 64).
fn par_map<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> R + Sync + Send) -> Vec<R> {
    par_map_chunks(items, 64, f)
}

/// [`par_map`] in chunks of `min_len` items at least.
fn par_map_chunks<T: Sync, R: Send>(
    items: &[T],
    min_len: usize,
    f: impl Fn(&T) -> R + Sync + Send,
) -> Vec<R> {
    #[cfg(not(target_arch = "wasm32"))]
    {
        use rayon::prelude::*;
        items.par_iter().with_min_len(min_len).map(f).collect()
    }
    // One thread in the browser: in order, whatever the chunks.
    #[cfg(target_arch = "wasm32")]
    {
        let _ = min_len;
        items.iter().map(f).collect()
    }
}

/// The analysis of `c` over the box of `plant` (module docs).
pub fn analyse_controller(
    plant: &UncertainPlant,
    c: &Controller,
) -> Result<ControllerAnalysis, AnalysisError> {
    Ok(analyse_on(&Lattice::new(plant, None)?, c, false)?.0)
}

/// [`analyse_controller`] on the family of `search`, reading its cached frames (value sets
/// and l(w)) wherever the analysis' frequencies are its grid's, with the curves under `c` on
/// that grid (what [`controller_curves`] gives): everything a change of the controller needs,
/// without rebuilding what depends on the family only.
pub fn analyse_controller_in(
    search: &DesignSearch,
    c: &Controller,
) -> Result<(ControllerAnalysis, Vec<CurvePoint>), AnalysisError> {
    let lattice = Lattice::new(search.plant(), Some(search.cache()))?;
    let (analysis, curves) = analyse_on(&lattice, c, true)?;
    let curves = match lattice.cache {
        Some(_) => curves,
        None => controller_curves(search.plant(), c, &search.cache().grid),
    };
    Ok((analysis, curves))
}

/// [`analyse_controller`] on the family of `search`, reading its cached frames; with `curves`,
/// the curves under `c` on the cache's grid as well (None where the lattice could not read
/// the cache).
pub(crate) fn analyse_controller_cached(
    search: &DesignSearch,
    c: &Controller,
    curves: bool,
) -> Result<(ControllerAnalysis, Option<Vec<CurvePoint>>), AnalysisError> {
    let lattice = Lattice::new(search.plant(), Some(search.cache()))?;
    let (analysis, points) = analyse_on(&lattice, c, curves)?;
    let points = (curves && lattice.cache.is_some()).then_some(points);
    Ok((analysis, points))
}

/// The analysis on `lattice`; with `curves`, the curves on its cache's grid too.
fn analyse_on(
    lattice: &Lattice,
    c: &Controller,
    curves: bool,
) -> Result<(ControllerAnalysis, Vec<CurvePoint>), AnalysisError> {
    let plant = lattice.plant;
    // The lattice over the peaks' range, and over the cache's grid for the curves: read while
    // the gain ray is computed (it needs neither).
    let range = peak_range_on(lattice.ends, plant, c);
    let margin_range = margin_range_rad_s(plant, c, range);
    lattice.check_points([margin_range[0].min(range[0]), range[1]])?;
    let (in_range, top) = lattice.peak_indices(range);
    let n_cached = match (curves, lattice.cache) {
        (true, Some(cache)) => cache.grid.len() as i64,
        _ => 0,
    };
    let mut ks: Vec<i64> = (0..n_cached).chain(in_range.clone()).collect();
    ks.sort_unstable();
    ks.dedup();
    let (ray, (points, (crossovers, events))) = join(
        || gain_ray(plant, c),
        || {
            join(
                || par_map(&ks, |&k| lattice.point(c, &lattice.sample(c, k))),
                || {
                    (
                        vertex_crossovers(plant, c, range),
                        critical_line_events(plant, c, range),
                    )
                },
            )
        },
    );
    let ray = ray?;
    let margin = ray.margin();
    let nominal_stable = ray.nominal_stable_at(1.0);
    let event = if nominal_stable && !margin.robust {
        member_reaching(plant, c, 1.0, ray.omega_range_rad_s)
    } else {
        None
    };
    let mut extra: Vec<f64> = ray
        .nominal_crossings
        .iter()
        .map(|x| x.omega_rad_s)
        .collect();
    for r in &ray.reach {
        extra.extend(r.lo_at.map(|a| a.0));
        extra.extend(r.hi_at.map(|a| a.0));
    }
    extra.extend(event.map(|e| e.0));
    extra.retain(|w| w.is_finite() && *w > 0.0);
    let mut curve_points = Vec::with_capacity(n_cached as usize);
    let mut values: Vec<(f64, f64, f64)> = Vec::with_capacity(ks.len() + 1);
    for (&k, p) in ks.iter().zip(points) {
        if k < n_cached {
            curve_points.push(p);
        }
        if in_range.contains(&k) {
            values.push((p.omega_rad_s, p.t0_l, p.k_n));
        }
    }
    let fresh = |w: f64| {
        let p = lattice.point(c, &lattice.fresh(c, w));
        (p.omega_rad_s, p.t0_l, p.k_n)
    };
    values.extend(top.map(fresh));
    let extra: Vec<(f64, f64, f64)> = extra.into_iter().map(fresh).collect();
    // Off the lattice as on it: the unit frame the IMC engine reads there (its l(w) bit for
    // bit), toward the controller's critical point.
    let disk_at = |w: f64| lattice.disk_at(c, w);
    let cdt_at = |w: f64| lattice.k_n_at(c, w);
    let peak = |pick: fn(&(f64, f64, f64)) -> f64, f: &(dyn Fn(f64) -> f64 + Sync), cdt: bool| {
        let mut samples: Vec<(f64, f64)> = values.iter().map(|v| (v.0, pick(v))).collect();
        // Below while the maximum sits on the first point, a decade at a time, until the curve
        // is flat to rounding (its w -> 0 limit) or MAX_LOW_DECADES are added: the IMC
        // engine's search ([`DesignSearch::peaks`]), so that both examine the same range.
        let low_limit = extend_below_until_flat(&mut samples, &f);
        let range_rad_s = [samples[0].0, samples[samples.len() - 1].0];
        let mut best = refine_maxima_brent(&samples, f, REFINED_CANDIDATES, GOLDEN_ITERATIONS);
        // Isolated frequencies, after the refinement (as the IMC engine takes its crossovers:
        // the same local maxima are refined): the ray's and the event's, and for the CDT the
        // vertices' crossings and the frequencies where a vertex lies on the critical line
        // (k_N there is at least the vertex's ratio, the vertex being in V).
        let isolated = extra.iter().map(|v| (v.0, pick(v)));
        let crossings = crossovers.iter().filter(|_| cdt).map(|&w| (w, f(w)));
        let mut member = None;
        for (w, v) in isolated.chain(crossings) {
            if v > best.1 {
                best = (w, v);
            }
        }
        for &(w, v, q) in events.iter().filter(|_| cdt) {
            let read = f(w);
            if v.max(read) > best.1 {
                best = (w, v.max(read));
                member = (v > read).then_some(q);
            }
        }
        // Still rising at the lowest frequency: the w -> 0 limit in closed form, reported at
        // w = 0, where it is the supremum (else the search's lowest point stands).
        if low_limit
            && let Some(limit) = low_frequency_limit(plant, c, cdt)
            && limit >= best.1
        {
            best = (0.0, limit);
            member = None;
        }
        if let Some((w, q)) = event {
            let read = f(w);
            if read.max(1.0) > best.1 {
                best = (w, read.max(1.0));
                member = (1.0 > read).then_some(q);
            }
        }
        Peak {
            value: best.1,
            omega_rad_s: best.0,
            range_rad_s,
            member,
        }
    };
    let (disk_peak, cdt_peak) = join(
        || peak(|v| v.1, &disk_at, false),
        || peak(|v| v.2, &cdt_at, true),
    );
    let peaks = Peaks {
        disk: disk_peak,
        cdt: cdt_peak,
    };
    let cdt = if !nominal_stable {
        Verdict::NominalUnstable
    } else if margin.robust {
        Verdict::Robust
    } else {
        Verdict::NotRobust
    };
    let disk = match cdt {
        Verdict::NominalUnstable => Verdict::NominalUnstable,
        Verdict::Robust if peaks.disk.value < 1.0 => Verdict::Robust,
        _ => Verdict::NotRobust,
    };
    let omega_range_rad_s = peaks.omega_range_rad_s();
    let analysis = ControllerAnalysis {
        controller: *c,
        verdicts: Verdicts {
            nominal_stable,
            disk,
            cdt,
        },
        peaks,
        robust_gain_margin: margin,
        ray,
        event,
        omega_range_rad_s,
        margin_range_rad_s: margin_range,
    };
    Ok((analysis, curve_points))
}

/// Crossovers taken per member by [`vertex_crossovers`], as
/// [`super::frequency::box_crossovers`] takes 3 turns of the phase.
const CROSSOVERS_PER_VERTEX: usize = 3;

/// For a box with one parameter uncertain at most, the first [`CROSSOVERS_PER_VERTEX`]
/// crossings of the negative real axis in `range` by the loops of its vertices and of the
/// nominal under `c` ([`member_crossings`]): where such a thin value set (a curve) lines up
/// with the critical point, k_N is a spike narrower than any lattice, at such a crossing; the
/// CDT is evaluated there too, as the IMC engine does at [`super::frequency::box_crossovers`].
/// (A box with two or more parameters uncertain gives none: its value set has an interior and
/// k_N no such spike, and the scans would cost a drag about 1 ms.)
fn vertex_crossovers(plant: &UncertainPlant, c: &Controller, range: [f64; 2]) -> Vec<f64> {
    let (n, b) = (&plant.nominal(), &plant.param_box());
    let uncertain = [b.k(), b.tau(), b.theta()]
        .iter()
        .filter(|i| i.lo() < i.hi())
        .count();
    if uncertain > 1 {
        // A value set with an interior: the lattice sees k_N's peak.
        return Vec::new();
    }
    let mut members = vec![*n];
    members.extend(b.vertices());
    let phase = LoopPhase::new(c);
    // The phase falls by w theta beside the controller's and the lags' bounded phases: the
    // first turns lie below 2 (pi + 2 pi turns) / theta, as for the IMC-PD's
    // [`super::frequency::phase_crossovers`] (a delay-free member's, if any, anywhere).
    let turns = CROSSOVERS_PER_VERTEX as f64;
    let mut out: Vec<f64> = members
        .iter()
        .flat_map(|q| {
            let top = match q.theta() > 0.0 {
                true => range[1].min(2.0 * (PI + TAU * turns) / q.theta()),
                false => range[1],
            };
            member_crossings(c, &phase, q, range[0], top.max(range[0]))
                .into_iter()
                .take(CROSSOVERS_PER_VERTEX)
                .map(|x| x.omega_rad_s)
        })
        .collect();
    out.sort_by(f64::total_cmp);
    out.dedup();
    out
}

impl ControllerAnalysis {
    /// The worst member at `omega_rad_s` if given, else at the k_N peak (module docs).
    pub fn worst_member(
        &self,
        plant: &UncertainPlant,
        omega_rad_s: Option<f64>,
    ) -> Result<WorstMember, AnalysisError> {
        let c = &self.controller;
        let w = match omega_rad_s {
            Some(w) if w.is_finite() && w > 0.0 => w,
            Some(w) => return Err(AnalysisError::BadOmega(w)),
            // At the w -> 0 limit: the lowest frequency examined (as the IMC engine).
            None if self.peaks.cdt.omega_rad_s > 0.0 => self.peaks.cdt.omega_rad_s,
            None => self.peaks.cdt.range_rad_s[0],
        };
        let at = FrequencyAnalysis::with_controller(plant, c, w);
        let (edge, q) = match self.peaks.cdt.member.filter(|_| omega_rad_s.is_none()) {
            // The member an isolated frequency gave the peak (the value set, read at that
            // frequency again, misses it to rounding).
            Some(q) => EdgeId::of_member(&plant.param_box(), &q),
            None => cpr_member(&at.value_set, &at.cpr),
        };
        let peak_k_n = match self.peaks.cdt.member.filter(|_| omega_rad_s.is_none()) {
            Some(_) => self.peaks.cdt.value,
            None => at.cpr.k_n,
        };
        let range = self.ray.omega_range_rad_s;
        // The critical perturbation's member first, then (where the box is not robust) the
        // other candidates; their poles on the threads there are, compared in this order.
        let mut candidates: Vec<(f64, PlantParams)> = vec![(w, q)];
        if omega_rad_s.is_none() && !self.verdicts.cdt.is_robust() {
            candidates.extend(self.event);
            if let Some(r) = self
                .ray
                .reach
                .iter()
                .find(|r| r.lo <= 1.0 && r.hi.is_none_or(|h| h >= 1.0))
            {
                candidates.extend(r.lo_at);
                candidates.extend(r.hi_at);
            }
            if !self.verdicts.nominal_stable {
                candidates.push((w, plant.nominal()));
            }
        }
        // The trace's members lie on a face of the box to rounding: on an edge, they are moved
        // onto it and named by it, as the lambda path names its members.
        let candidates: Vec<(f64, PlantParams, Option<EdgeId>)> = std::iter::once((w, q, edge))
            .chain(candidates[1..].iter().map(|&(wc, qc)| {
                let (edge, qc) = EdgeId::of_member(&plant.param_box(), &qc);
                (wc, qc, edge)
            }))
            .collect();
        let mut poles = par_map_chunks(&candidates, 1, |&(wc, qc, _)| {
            member_pole(c, &qc, range, wc)
        })
        .into_iter();
        let first = poles.next().expect("the critical perturbation's member");
        let mut best = (w, q, edge, WorstKind::CriticalPerturbation, first);
        let mut farthest: Option<(f64, PlantParams, Option<EdgeId>, RightmostPole)> = None;
        for (&(wc, qc, edge), pole) in candidates[1..].iter().zip(poles) {
            if farthest.is_none_or(|f| pole.pole.re > f.3.pole.re) {
                farthest = Some((wc, qc, edge, pole));
            }
        }
        // The member reaching out on the negative real axis is the worst (as the lambda path's
        // box critical member below lambda_min) unless the CPR member's pole lies clearly
        // further right: the two are often one member (a vertex), whose poles then agree only
        // to rounding.
        let cpr_re = best.4.pole.re - POLE_TIE_REL * best.4.pole.norm();
        if let Some((wc, qc, edge, pole)) = farthest
            && pole.pole.re >= cpr_re
            && (qc != q || !best.4.pole.re.is_finite())
        {
            best = (wc, qc, edge, WorstKind::NegativeAxisReach, pole);
        }
        let (mut w_worst, q, edge, mut kind, pole) = best;
        let not_robust = omega_rad_s.is_none() && !self.verdicts.cdt.is_robust();
        if kind == WorstKind::NegativeAxisReach {
            if q == plant.nominal() {
                kind = WorstKind::Nominal;
            }
            // Reported where its own loop passes the critical point on the wrong side, not at
            // the frequency the trace's end was reached at (a gain other than 1).
            if let Some(wc) = crossing_near_pole(c, &q, range, &pole) {
                w_worst = wc;
            }
        }
        let destabilising = WorstMember::new(w, q, edge, kind, 0.0, pole.pole, true).destabilising;
        if not_robust
            && !destabilising
            && let Some(m) = unstable_member(plant, c, range)
            && m.rightmost_pole.re > pole.pole.re
        {
            return Ok(m);
        }
        let k_n = if w_worst == w {
            peak_k_n
        } else {
            FrequencyAnalysis::with_controller(plant, c, w_worst)
                .cpr
                .k_n
        };
        Ok(WorstMember::new(
            w_worst,
            q,
            edge,
            kind,
            k_n,
            pole.pole,
            pole.verified,
        ))
    }

    /// The worst margins of the box under the controller (module docs).
    pub fn margins(&self, plant: &UncertainPlant) -> FamilyMargins {
        match Lattice::new(plant, None) {
            Ok(lattice) => self.margins_on(&lattice),
            Err(_) => self.margins_on_unreadable(),
        }
    }

    /// [`ControllerAnalysis::margins`] on the family of `search`, reading its cached frames.
    pub fn margins_in(&self, search: &DesignSearch) -> FamilyMargins {
        match Lattice::new(search.plant(), Some(search.cache())) {
            Ok(lattice) => self.margins_on(&lattice),
            Err(_) => self.margins_on_unreadable(),
        }
    }

    fn margins_on_unreadable(&self) -> FamilyMargins {
        let n = FamilyMargin {
            value: None,
            omega_rad_s: None,
            plant: None,
            reason: Some(MarginReason::InvalidNominal),
        };
        FamilyMargins {
            nominal_stable: self.verdicts.nominal_stable,
            robust: self.verdicts.cdt.is_robust(),
            gain_margin: n,
            phase_margin_deg: n,
            delay_margin_s: n,
            ms: n,
            mt: n,
        }
    }

    fn margins_on(&self, lattice: &Lattice) -> FamilyMargins {
        let plant = lattice.plant;
        let c = &self.controller;
        let null = FamilyMargin::null;
        let nominal_stable = self.verdicts.nominal_stable;
        let robust = self.verdicts.cdt.is_robust();
        if !nominal_stable {
            let n = null(MarginReason::NominalUnstable);
            return FamilyMargins {
                nominal_stable,
                robust,
                gain_margin: n,
                phase_margin_deg: n,
                delay_margin_s: n,
                ms: n,
                mt: n,
            };
        }
        let m = &self.robust_gain_margin;
        let gain_margin = FamilyMargin {
            value: m.value,
            omega_rad_s: m.omega_rad_s,
            plant: m.plant,
            reason: m.reason(),
        };
        // The lattice over the range, each frame with the disk's cheap bounds: a frequency
        // whose bound cannot beat the best value so far, or whose disk (which holds V) misses
        // the unit circle, is not evaluated exactly (as for the lambda path's margins).
        let samples: Vec<Sample> = lattice
            .indices(self.margin_range_rad_s)
            .map(|k| lattice.sample(c, k))
            .collect();
        let grid: Vec<f64> = samples.iter().map(Sample::omega_rad_s).collect();
        let bounds: Vec<Option<DiskBounds>> = samples
            .iter()
            .map(|s| {
                s.readable()
                    .then(|| disk_bounds_toward(s.frame.value_set.l0, s.frame.l_mult, s.critical))
            })
            .collect();
        let vs_at = |w: f64| ValueSet::with_controller(plant, c, w);
        let phase = LoopPhase::new(c);
        // The smallest phase margin of a member with a gain crossover at the value set's
        // frequency, in a frame whose critical point is `critical`.
        let pm_toward = |vs: &ValueSet, critical: Complex64| -> (f64, Option<PlantParams>) {
            let w = vs.omega_rad_s;
            let mut best = (f64::INFINITY, None);
            for (i, e) in vs.edges.iter().enumerate() {
                for s in unit_circle_fractions_toward(&e.shape, critical) {
                    let q = vs.edge_params(i, s);
                    let pm = phase_residual(&phase, &q, w);
                    if pm < best.0 {
                        best = (pm, Some(q));
                    }
                }
            }
            best
        };
        let pm_at = |vs: &ValueSet| pm_toward(vs, CRITICAL_POINT);
        let margin_of =
            |w: f64, value: f64, q: Option<PlantParams>, finite_only: bool| FamilyMargin {
                value: (value.is_finite() || !finite_only).then_some(value),
                omega_rad_s: Some(w),
                plant: q,
                reason: None,
            };
        type Exact = fn(&ValueSet, Complex64, bool) -> super::margins::Attained;
        type ExactAbove = fn(&ValueSet, Complex64, bool, f64) -> super::margins::Attained;
        // The exact value at sample k where it is >= `floor` (below `floor` elsewhere).
        let exact_at = |k: usize, exact: ExactAbove, floor: f64| match &bounds[k] {
            Some(b) => {
                exact(
                    &samples[k].frame.value_set,
                    samples[k].critical,
                    b.maybe_inside,
                    floor,
                )
                .0
            }
            None => exact(&vs_at(grid[k]), CRITICAL_POINT, true, floor).0,
        };
        // The nominal member's |S| or |T| at a readable sample (where the maximum over V is
        // likely high).
        type Nominal = fn(&Sample) -> f64;
        let maximum =
            |bound: fn(&DiskBounds) -> f64, nominal: Nominal, exact: Exact, above: ExactAbove| {
                let bound_of = |k: usize| bounds[k].as_ref().map_or(f64::INFINITY, bound);
                let mut by_bound: Vec<usize> = (0..samples.len()).collect();
                by_bound.sort_by(|&a, &b| bound_of(b).total_cmp(&bound_of(a)));
                let mut values = vec![f64::NEG_INFINITY; samples.len()];
                let mut evaluated = vec![false; samples.len()];
                let mut best = f64::NEG_INFINITY;
                // First where the maximum is likely (the sample of the largest nominal value
                // and the one at the k_N peak, where V comes nearest to -1 along the critical
                // line), so that the best so far is high before the bounds are read: the disk's
                // bounds exceed the exact values severalfold across the band about the peak,
                // and each edge whose own bound is below the best is skipped. Any sample's
                // exact value is a lower bound of the grid's maximum, so the order changes no
                // value that can be the maximum.
                let nominal_top = (0..samples.len())
                    .filter(|&k| bounds[k].is_some())
                    .max_by(|&a, &b| nominal(&samples[a]).total_cmp(&nominal(&samples[b])));
                let at_peak = grid
                    .iter()
                    .position(|&w| w >= self.peaks.cdt.omega_rad_s)
                    .or(grid.len().checked_sub(1));
                for k in nominal_top.into_iter().chain(at_peak) {
                    if !evaluated[k] && bound_of(k) >= best {
                        values[k] = exact_at(k, above, best);
                        evaluated[k] = true;
                        best = best.max(values[k]);
                    }
                }
                for k in by_bound {
                    if bound_of(k) < best {
                        break;
                    }
                    if evaluated[k] {
                        continue;
                    }
                    // Only a value >= the best so far can be the maximum: the exact value of
                    // every sample that reaches it (the grid's maximum among them).
                    values[k] = exact_at(k, above, best);
                    evaluated[k] = true;
                    best = best.max(values[k]);
                }
                let mut points: Vec<(f64, f64)> = grid.iter().copied().zip(values).collect();
                let value = |w: f64| exact(&vs_at(w), CRITICAL_POINT, true).0;
                extend_while_at_ends(&mut points, &value);
                refine_maxima_brent(&points, value, MARGIN_REFINED, MARGIN_GOLDEN_STEPS)
            };
        let ms_mt = || {
            let member = |w: f64, f: Exact| {
                let vs = vs_at(w);
                f(&vs, CRITICAL_POINT, true)
                    .1
                    .map(|(i, s)| vs.edge_params(i, s))
            };
            let at =
                |bound: fn(&DiskBounds) -> f64, nominal: Nominal, f: Exact, above: ExactAbove| {
                    let (w, v) = maximum(bound, nominal, f, above);
                    margin_of(w, v, member(w, f), true)
                };
            // The nominal loop's |S| and |T| in a sample's frame: |critical| / |l0 - critical|
            // and |l0| / |l0 - critical|.
            let s_nominal: Nominal =
                |s| s.critical.modulus() / (s.frame.value_set.l0 - s.critical).modulus();
            let t_nominal: Nominal =
                |s| s.frame.value_set.l0.modulus() / (s.frame.value_set.l0 - s.critical).modulus();
            let (ms, mt) = join(
                || at(|b| b.ms, s_nominal, ms_toward, ms_toward_above),
                || at(|b| b.mt, t_nominal, mt_toward, mt_toward_above),
            );
            (
                ms.at_least_its_limit(MarginReason::MsAtInfinity),
                mt.at_least_its_limit(MarginReason::MtAtZero),
            )
        };
        let pm_dm = || {
            // PM at each sample, +inf where the disk misses the unit circle (so does V).
            let pm_values: Vec<f64> = (0..samples.len())
                .map(|k| match &bounds[k] {
                    Some(b) if !b.maybe_crossover => f64::INFINITY,
                    Some(_) => pm_toward(&samples[k].frame.value_set, samples[k].critical).0,
                    None => pm_at(&vs_at(grid[k])).0,
                })
                .collect();
            let minimum = |per_w: fn(f64, f64) -> f64| {
                let points: Vec<(f64, f64)> = grid
                    .iter()
                    .zip(&pm_values)
                    .map(|(&w, &pm)| (w, -per_w(pm, w)))
                    .collect();
                refine_maxima_brent(
                    &points,
                    |w| -per_w(pm_at(&vs_at(w)).0, w),
                    MARGIN_REFINED,
                    MARGIN_GOLDEN_STEPS,
                )
            };
            join(|| minimum(|pm, _| pm), || minimum(|pm, w| pm / w))
        };
        let (ms_mt, ((w_pm, neg_pm), (w_dm, neg_dm))) = join(|| robust.then(ms_mt), pm_dm);
        let (ms, mt) = if let Some(both) = ms_mt {
            both
        } else {
            let unbounded = FamilyMargin {
                value: None,
                omega_rad_s: self.event.map(|e| e.0),
                plant: self.event.map(|e| e.1),
                reason: Some(MarginReason::MemberUnstable),
            };
            (unbounded, unbounded)
        };
        let none = null(MarginReason::NoGainCrossover);
        let (mut pm, mut dm) = if neg_pm.is_finite() {
            (
                margin_of(w_pm, (-neg_pm).to_degrees(), pm_at(&vs_at(w_pm)).1, true),
                margin_of(w_dm, -neg_dm, pm_at(&vs_at(w_dm)).1, true),
            )
        } else {
            (none, none)
        };
        // The vertices' own gain crossovers, exact: a thin box (one member, or a segment)
        // meets the unit circle only at isolated frequencies, which no lattice lands on (as
        // the lambda path does). |L| does not depend on theta: one scan per (K, tau).
        let (b, range) = (&plant.param_box(), self.margin_range_rad_s);
        for k in b.k().bounds() {
            for tau in b.tau().bounds() {
                let magnitude_of = b.member(k, tau, b.theta().lo());
                for w in gain_crossovers_rad_s(c, &magnitude_of, range, CROSSOVER_SCAN_PER_DECADE) {
                    for theta in b.theta().bounds() {
                        let q = b.member(k, tau, theta);
                        let pm_rad = phase_residual(&phase, &q, w);
                        if pm.value.is_none_or(|v| pm_rad.to_degrees() < v) {
                            pm = margin_of(w, pm_rad.to_degrees(), Some(q), true);
                        }
                        if dm.value.is_none_or(|v| pm_rad / w < v) {
                            dm = margin_of(w, pm_rad / w, Some(q), true);
                        }
                    }
                }
            }
        }
        if !robust {
            pm.reason = Some(MarginReason::NegativePhaseMargin);
            if pm.value.is_none_or(|v| v > 0.0)
                && let Some((w, q)) = self.event
            {
                pm.value = Some(0.0);
                pm.omega_rad_s = Some(w);
                pm.plant = Some(q);
            }
            dm = null(MarginReason::NoDelayMargin);
        }
        FamilyMargins {
            nominal_stable,
            robust,
            gain_margin,
            phase_margin_deg: pm,
            delay_margin_s: dm,
            ms,
            mt,
        }
    }
}
