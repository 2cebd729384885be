//! Rays where the loop does not scale (PID at a fixed Ki): the D-partition along a line.
//!
//! At fixed Ki != 0 the gains do not scale. At w > 0 a member p(., q) has a closed-loop root at
//! jw iff C(jw) = -1/p(jw, q); with C = Ki/(jw) + Kp + Kd jw/(1 + jw Tf) the left side is a
//! real-linear, invertible map of (Kp, Kd) (Im fixes Kd, Re then Kp), so the controllers with
//! such a root form the image of the inverted value set {-1/p(jw, q)} - Ki/(jw): the
//! D-partition of the box. Along the ray C = C_B + t D (C_B = Ki/s, D = d1 + d2 s/(Tf s + 1))
//! that reads u(t) = -C_B(jw) - t D(jw) in U(jw) = {1/p(jw, q) : q in the box}, with
//! 1/p(jw, q) = jw (1 + jw tau) e^{jw theta} / K. U(jw)'s boundary lies on the images of the
//! box's 12 edges (the inversion maps V's boundary onto U's), and each is elementary: a K edge
//! is a segment on a ray from 0 (u ~ 1/K), a tau edge a segment (u is affine in tau), a theta
//! edge an arc about 0 of radius w sqrt(1 + w^2 tau^2)/K. So the line's intersections with
//! them are closed forms (a 2 x 2 system; half a chord either side of the foot of the
//! perpendicular from 0), each taken to within rounding of an edge's end (the line passes
//! through a vertex at that vertex's crossing frequency), and membership is exact: u lies in U
//! iff some alpha = atan(w tau) in [atan(w tau-), atan(w tau+)] has cos alpha in
//! [w/(K+ |u|), w/(K- |u|)] and alpha - 2 pi k in [arg u - pi/2 - w theta+,
//! arg u - pi/2 - w theta-] for an integer k. The set of t with a root at jw is then a union of intervals
//! between consecutive intersections, exact at each w. Over w those intervals move
//! continuously; the union is taken on a grid subdivided until consecutive intervals overlap
//! (so that no false gap opens between samples), and each end of the union is refined by a
//! golden-section search over w between its grid neighbours. Zero exclusion then applies as on
//! a gain ray: between the gains where some member has a root on the imaginary axis, every
//! member has as many right half-plane roots as the nominal (none comes from infinity: the
//! loop is strictly proper). A real root passes through s = 0 only where Delta(0) = K Ki(t)
//! vanishes (K Kp(t) on a line without Ki), for every member at the same t: there the
//! nominal's count changes by one and its stable gains end.
//!
//! The nominal's stable gains along the line: the nominal has a root at jw where
//! Im((1/p0 + C_B) conj D) = 0 with t = -Re((1/p0 + C_B) conj D)/|D|^2 > 0 (roots found by
//! bisection on a grid fine in every phase). The count Z(t) of right half-plane roots starts at
//! the base C_B's count (from the gain ray of Ki/s) and changes by 2 at each crossing, up where
//! Re ds/dt > 0 with ds/dt = -D p0 / (dL/ds), dL/ds = -j dL(jw)/dw.
//!
//! The scan's ends. A member crossing at w has u = -C_B - t D with |u| = |1/p(jw)| between
//! u_min(w) = w sqrt(1 + (w tau-)^2) / K+ and u_max(w) = w sqrt(1 + (w tau+)^2) / K- (the
//! nominal's own for the nominal), so t >= (u_min - |C_B|+) / |D|+ (the floor from above) and
//! t >= (|C_B|- - u_max) / |D|+ (the floor from below), with the triangle bounds |C_B|+,
//! |D|+ = |Kp| + |Ki| / w + |Kd| w / |1 + jw Tf| and |C_B|- = |Ki| / w - |Kp| - |Kd| w /
//! |1 + jw Tf|. Divided by w, the first's numerator grows with w and its denominator falls;
//! times w, the second's numerator falls and its denominator grows. So where the floor from
//! above exceeds a gain T at a frequency it does at every higher one, and the floor from below
//! at every lower one: a scan of [w1, w2] with the first past T at w2 and the second at w1 has
//! found every crossing at gains <= T, the rest proven to lie above T. The nominal is scanned
//! from 1e-3 / T_s (T_s the slowest time scale of the family and the controllers) up to
//! 1e3 / T_f (T_f the fastest) or a delay phase w theta+ of 100 rad, whichever is lower, then
//! a decade down and up to where the floor from above passes the target (or a decade), until
//! both floors pass it: the target is the top of the nominal's stable gains found so far, or,
//! where none is found, four times the largest t of a crossing that moves a pair left (only
//! there can a stable gap open; the right-moving crossings at high w, whose t grows with w,
//! would otherwise keep the scan going to its phase limit) (assumption: no stable interval of
//! the nominal starts above that bound; as t -> infinity with theta0 > 0 each new crossing lies
//! at high w, where ds/dt ~ 1/(t theta0) moves a pair to the right). The box is scanned over
//! the frequencies where its floors allow a crossing at a gain <= the top of the nominal's
//! stable gains (none above: they are the box's bound), its top the least frequency (to within
//! 5 %) where the floor from above passes it. The floor from below needs Ki in the base; on a
//! line without it (a PD base, [`Line::pd_through`]) the low end is where the pointwise bound
//! | |C_B| - |1/p| | / |D| passes the target, or the scan's cap of decades.
//!

use super::intervals::{Sample, charge, overlapping_samples, subtract};
use super::plane::Gains;
use super::{LATTICE_PER_DECADE, RegionError};
use crate::analysis::AnalysisError;
use crate::analysis::gain_ray::{GainBoundary, GainInterval, gain_ray};
use crate::model::{Controller, PlantParams, UncertainPlant};
use crate::numerics::bisection::{Midpoint, root};
use crate::numerics::budget::WorkBudget;
use crate::numerics::grid::{intervals, log_between, log_point};
use num_complex::Complex64;
use std::f64::consts::{FRAC_PI_2, PI, TAU};

/// The lowest frequency: LOW_FACTOR / (slowest time scale).
const LOW_FACTOR: f64 = 1e-3;
/// The first scan's highest frequency: at most HIGH_FACTOR / (fastest time scale).
const HIGH_FACTOR: f64 = 1e3;
/// Decades a line's scan may extend each way.
const MAX_DECADES: usize = 30;
/// Largest phase change across one grid step of a line's scan, rad.
const MAX_PHASE_STEP: f64 = 0.5;
/// The most delay phase w theta+ a line's scan covers, rad.
const MAX_PHASE_RAD: f64 = 2e5;
/// The most delay phase w theta+ of a line's first scan of the nominal, rad: its top is
/// HIGH_FACTOR / (fastest time scale) or this, whichever is lower, and the scan goes on up only
/// as far as the stop rule asks.
const FIRST_PHASE_RAD: f64 = 100.0;
/// A stop frequency is searched to within this factor (it is the end of a scan: any frequency
/// past the least where the bound exceeds the gain is as exact, and one this close is cheap).
const STOP_FACTOR: f64 = 1.05;
/// The nominal's right half-plane roots under the base controller `base` of a line (from its
/// gain ray at g = 1).
pub(super) fn base_unstable_roots(
    plant: &UncertainPlant,
    base: &Controller,
) -> Result<i64, AnalysisError> {
    base.check_loop(plant)?;
    Ok(gain_ray(plant, base)?.unstable_roots_at(1.0))
}

/// A line of controllers C(t) = C_B + t D with a base controller C_B (module docs: the
/// D-partition along a line). Public so that the D-partition can be checked against the gain
/// rays on the PD plane ([`Line::pd_through`]).
pub struct Line<'a> {
    plant: &'a UncertainPlant,
    pub(super) base: Gains,
    dir: Gains,
    tf_s: f64,
    /// Z at t = 0: the base's right half-plane roots.
    base_unstable_roots: i64,
    slow_s: f64,
    fast_s: f64,
}

/// A nominal crossing of a line: (w, t, the change of Z: +2 or -2 for a pair at +-jw, +1 or -1
/// for a real root through s = 0).
type LineCrossing = (f64, f64, i64);

/// (box intervals, nominal intervals, nominal crossing frequencies, frequency range).
type LineResult = (Vec<GainInterval>, Vec<GainInterval>, Vec<f64>, [f64; 2]);

impl<'a> Line<'a> {
    fn new(
        plant: &'a UncertainPlant,
        base: Controller,
        dir: Gains,
        tf_s: f64,
    ) -> Result<Self, AnalysisError> {
        let roots = base_unstable_roots(plant, &base)?;
        Self::with_base_roots(plant, base, dir, tf_s, roots)
    }

    /// [`Line::new`] with the base's right half-plane root count Z(0) given
    /// ([`base_unstable_roots`]: the same for every line of a plane through one base).
    pub(super) fn with_base_roots(
        plant: &'a UncertainPlant,
        base: Controller,
        dir: Gains,
        tf_s: f64,
        base_unstable_roots: i64,
    ) -> Result<Self, AnalysisError> {
        base.check_loop(plant)?;
        if dir.kd != 0.0 && tf_s == 0.0 {
            // The line's controllers have the direction's derivative term (of either sign
            // along the line: the check reads only whether there is one).
            Controller::pd(1.0, dir.kd.abs(), 0.0)?.check_loop(plant)?;
        }
        let (n, b) = (&plant.nominal(), &plant.param_box());
        let mut scales = vec![b.tau().hi(), b.tau().lo(), n.tau(), tf_s];
        if b.theta().hi() > 0.0 {
            scales.push(b.theta().hi());
        }
        scales.extend(base.time_scales_s());
        for (x, y) in [
            (dir.kd, dir.kp),
            (dir.kp, base.ki()),
            (base.kd(), dir.kp),
            (dir.kd, base.kp()),
        ] {
            if x != 0.0 && y != 0.0 {
                scales.push((x / y).abs());
            }
        }
        scales.retain(|t| t.is_finite() && *t > 0.0);
        let slow_s = scales.iter().copied().fold(0.0, f64::max);
        let fast_s = scales.iter().copied().fold(f64::INFINITY, f64::min);
        Ok(Self {
            plant,
            base: Gains {
                kp: base.kp(),
                ki: base.ki(),
                kd: base.kd(),
            },
            dir,
            tf_s,
            base_unstable_roots,
            slow_s,
            fast_s,
        })
    }

    /// The line through the PD controller `base` in the direction (dkp, dkd): used by the tests
    /// to check the D-partition against the gain rays on the PD plane.
    pub fn pd_through(
        plant: &'a UncertainPlant,
        base: &Controller,
        direction: [f64; 2],
    ) -> Result<Self, AnalysisError> {
        Self::new(
            plant,
            *base,
            Gains {
                kp: direction[0],
                ki: 0.0,
                kd: direction[1],
            },
            base.tf_s(),
        )
    }

    /// The box's robustly stable gains t along the line and the nominal's.
    pub fn intervals(&self) -> Result<(Vec<GainInterval>, Vec<GainInterval>), AnalysisError> {
        let (r, n, _, _) = self.analyse(&WorkBudget::new(super::MAX_REGION_POINTS))?;
        Ok((r, n))
    }

    fn args(&self, w: f64) -> [f64; 2] {
        [self.cb(w).arg(), self.cd(w).arg()]
    }

    fn cb(&self, w: f64) -> Complex64 {
        self.base.at(self.tf_s, w)
    }
    fn cd(&self, w: f64) -> Complex64 {
        self.dir.at(self.tf_s, w)
    }

    /// Im and Re of (1/p + C_B) conj D for member `q`: it crosses where Im = 0, at
    /// t = -Re/|D|^2.
    fn residual(&self, q: &PlantParams, w: f64) -> (f64, f64) {
        let z = (inverse_plant(q, w) + self.cb(w)) * self.cd(w).conj();
        (z.im, -z.re / self.cd(w).norm_sqr())
    }

    /// A lower bound of t at any crossing at w of a member of `set`, from above: there
    /// u = -C_B - t D has |u| >= u_min, so t >= (u_min - |C_B|+) / |D|+ (|C_B|+, |D|+: the
    /// bounds of [`Gains::bound`]). Divided by w, its numerator grows with w (u_min / w =
    /// sqrt(1 + (w tau-)^2) / K+; |C_B|+ / w falls) and its denominator falls, so where it
    /// exceeds a t > 0 at w it exceeds t at every higher frequency.
    fn floor_above(&self, set: &ReachSet, w: f64) -> f64 {
        let u_min = w * (w * set.tau[0]).hypot(1.0) / set.k[1];
        (u_min - self.base.bound(self.tf_s, w)) / self.dir.bound(self.tf_s, w)
    }

    /// A lower bound of t at any crossing at w of a member of `set`, from below: |u| <= u_max,
    /// so t >= (|C_B|- - u_max) / |D|+ with |C_B|- = |Ki| / w - |Kp| - |Kd| w / |1 + jw Tf|.
    /// Times w, its numerator falls with w and its denominator grows, so where it exceeds a
    /// t > 0 at w it exceeds t at every lower frequency. Only a base with Ki gives it (None
    /// otherwise: its |C_B|- is negative at every w).
    fn floor_below(&self, set: &ReachSet, w: f64) -> Option<f64> {
        if self.base.ki == 0.0 {
            return None;
        }
        let u_max = w * (w * set.tau[1]).hypot(1.0) / set.k[0];
        let g = &self.base;
        let cb_min = g.ki.abs() / w - g.kp.abs() - g.kd.abs() * w / (w * self.tf_s).hypot(1.0);
        Some((cb_min - u_max) / self.dir.bound(self.tf_s, w))
    }

    /// Whether no member of `set` crosses at a frequency <= w with a gain <= t: `floor_below`
    /// exceeds t at w; on a line without Ki (its base a PD, [`Line::pd_through`]) the pointwise
    /// bound (| |C_B| - u | / |D| at w alone: no proof for lower frequencies, the scan's cap
    /// MAX_DECADES then ends it).
    fn settled_below(&self, set: &ReachSet, w: f64, t: f64) -> bool {
        match self.floor_below(set, w) {
            Some(f) => f > t,
            None => {
                let cb = self.cb(w).norm();
                let u_min = w * (w * set.tau[0]).hypot(1.0) / set.k[1];
                let u_max = w * (w * set.tau[1]).hypot(1.0) / set.k[0];
                (cb - u_max).max(u_min - cb) / self.cd(w).norm() > t
            }
        }
    }

    /// The least frequency in [from, cap] (to within STOP_FACTOR) at and above which no member
    /// of `set` crosses with a gain <= t (`floor_above` > t there, and so at every higher
    /// frequency); None where not even at cap.
    fn stop_above(&self, set: &ReachSet, from: f64, cap: f64, t: f64) -> Option<f64> {
        let past = |w: f64| self.floor_above(set, w) > t;
        if past(from) {
            return Some(from);
        }
        let (mut a, mut b) = (from, from);
        while !past(b) {
            if b >= cap {
                return None;
            }
            a = b;
            b = (b * 2.0).min(cap);
        }
        while b > a * STOP_FACTOR {
            let m = (a * b).sqrt();
            if past(m) {
                b = m;
            } else {
                a = m;
            }
        }
        Some(b)
    }

    /// The crossings of member `q` with w in [lo, hi] (the nominal's count for Z), each grid
    /// point charged to `budget`.
    fn member_crossings(
        &self,
        q: &PlantParams,
        lo: f64,
        hi: f64,
        budget: &WorkBudget,
    ) -> Result<Vec<LineCrossing>, AnalysisError> {
        let smooth = |w: f64| w * q.theta() + (w * q.tau()).atan();
        let grid = phase_grid(lo, hi, &smooth, &|w| self.args(w), budget)?;
        Ok(self.crossings_on(q, &grid))
    }

    /// The crossings of member `q` between the points of `grid` (fine in its phase), by
    /// bisection where the residual changes sign.
    fn crossings_on(&self, q: &PlantParams, grid: &[f64]) -> Vec<LineCrossing> {
        let f = |w: f64| self.residual(q, w).0;
        let mut out = Vec::new();
        let mut prev = (grid[0], f(grid[0]));
        for &w in &grid[1..] {
            let v = f(w);
            if (prev.1 > 0.0 && v <= 0.0) || (prev.1 < 0.0 && v >= 0.0) {
                let wc = root(f, prev.0, w, prev.1, Midpoint::Geometric);
                let t = self.residual(q, wc).1;
                if t > 0.0 && t.is_finite() {
                    out.push((wc, t, 2 * self.direction_of(wc, t)));
                }
            }
            prev = (w, v);
        }
        out
    }

    /// The nominal's crossings with w in [lo, hi].
    fn nominal_crossings(
        &self,
        lo: f64,
        hi: f64,
        budget: &WorkBudget,
    ) -> Result<Vec<LineCrossing>, AnalysisError> {
        self.member_crossings(&self.plant.nominal(), lo, hi, budget)
    }

    /// Where a real root passes through s = 0: Delta(0) = K Ki(t), or K Kp(t) where Ki is 0 all
    /// along the line; Z grows by 1 where that coefficient turns negative, falls where positive.
    fn zero_crossing(&self) -> Option<LineCrossing> {
        let (c0, dc) = if self.base.ki != 0.0 || self.dir.ki != 0.0 {
            (self.base.ki, self.dir.ki)
        } else {
            (self.base.kp, self.dir.kp)
        };
        let t = -c0 / dc;
        (dc != 0.0 && t > 0.0 && t.is_finite()).then_some((0.0, t, if dc < 0.0 { 1 } else { -1 }))
    }

    /// +1 where the nominal's root pair at j wc moves right as t grows, -1 where left.
    fn direction_of(&self, wc: f64, t: f64) -> i64 {
        let n = &self.plant.nominal();
        let l = |w: f64| (self.cb(w) + t * self.cd(w)) * n.freq_response(w);
        let h = 1e-6 * wc;
        let dl_dw = (l(wc + h) - l(wc - h)) / (2.0 * h);
        let dl_ds = Complex64::new(0.0, -1.0) * dl_dw;
        let ds_dt = -self.cd(wc) * n.freq_response(wc) / dl_ds;
        if ds_dt.re > 0.0 { 1 } else { -1 }
    }

    /// The box's and the nominal's intervals along the line (module docs), every frequency
    /// point examined charged to `budget`.
    pub(super) fn analyse(&self, budget: &WorkBudget) -> Result<LineResult, AnalysisError> {
        let (n, b) = (&self.plant.nominal(), &self.plant.param_box());
        let delay_free = b.theta().hi().is_nan() || b.theta().hi() <= 0.0;
        // Past w theta+ = MAX_PHASE_RAD no scan goes (beyond, the family's and the
        // controller's time scales are too far apart for one scan).
        let phase_top = if delay_free {
            f64::INFINITY
        } else {
            MAX_PHASE_RAD / b.theta().hi()
        };
        let mut lo = LOW_FACTOR / self.slow_s;
        let first_top = if delay_free {
            f64::INFINITY
        } else {
            FIRST_PHASE_RAD / b.theta().hi()
        };
        let mut hi = (HIGH_FACTOR / self.fast_s).min(first_top);
        if !(lo > 0.0 && hi.is_finite() && lo < hi) {
            return Err(RegionError::LineScales {
                slow_s: self.slow_s,
                fast_s: self.fast_s,
                max_phase_rad: MAX_PHASE_RAD,
            }
            .into());
        }
        let nominal_set = ReachSet {
            k: [n.k(), n.k()],
            tau: [n.tau(), n.tau()],
        };
        let box_set = ReachSet {
            k: [b.k().lo(), b.k().hi()],
            tau: [b.tau().lo(), b.tau().hi()],
        };
        let mut crossings = self.nominal_crossings(lo, hi, budget)?;
        crossings.extend(self.zero_crossing());
        let mut nominal;
        let mut decades = 0;
        loop {
            crossings.sort_by(|a, b| a.1.total_cmp(&b.1));
            nominal = self.nominal_gaps(&crossings);
            // A delay-free loop is rational: below 1e-3 / T and above 1e3 / T' every phase has
            // its limiting form and no crossing lies there (as on a gain ray).
            if delay_free {
                break;
            }
            // The gain below which every crossing must be found: the top of the stable gaps,
            // or, where there is none, four times the largest gain of a left-moving crossing
            // (none: no gain).
            let top = nominal.last().map(|i| i.hi);
            let target = match top {
                None if crossings.is_empty() => None,
                None => Some(
                    4.0 * crossings
                        .iter()
                        .filter(|c| c.2 < 0)
                        .map(|c| c.1)
                        .fold(0.0, f64::max),
                ),
                Some(None) => None,
                Some(Some(t)) => Some(t),
            };
            // Every crossing at a gain <= target lies within [lo, hi] (the floors' monotony:
            // none below lo, none above hi).
            let (low_done, high_done) = match target {
                Some(t) => (
                    self.settled_below(&nominal_set, lo, t),
                    self.floor_above(&nominal_set, hi) > t,
                ),
                None => (false, false),
            };
            if low_done && high_done {
                break;
            }
            if decades >= MAX_DECADES {
                // The scan's cap (on a line without Ki the lower bound of `beyond` at low w is
                // a constant, |Kp(0)| / |dKp|, and may stay below t): the crossings found.
                break;
            }
            decades += 1;
            if !low_done {
                crossings.extend(self.nominal_crossings(lo / 10.0, lo, budget)?);
                lo /= 10.0;
            }
            if !high_done {
                // Up to where the floor passes the target (the crossings found there may
                // raise it: the loop checks again), else a decade.
                let next = target
                    .and_then(|t| self.stop_above(&nominal_set, hi, phase_top, t))
                    .unwrap_or(hi * 10.0)
                    .min(phase_top);
                if next > hi {
                    crossings.extend(self.nominal_crossings(hi, next, budget)?);
                    hi = next;
                }
            }
        }
        let t_top = match nominal.last() {
            None => 0.0,
            Some(i) => i.hi.unwrap_or(f64::INFINITY),
        };
        let extra: Vec<f64> = crossings.iter().map(|c| c.0).filter(|w| *w > 0.0).collect();
        if nominal.is_empty() {
            return Ok((Vec::new(), nominal, extra, [lo, hi]));
        }
        // The box: only frequencies where a member can cross below t_top.
        let mut w_lo = lo;
        let mut w_hi = hi;
        if t_top.is_finite() {
            // Below, on a line without Ki, the pointwise bound tends to a constant
            // (|Kp(0)| / |dKp|): the scan goes MAX_DECADES down at most, 200 points a decade.
            for _ in 0..MAX_DECADES {
                if self.settled_below(&box_set, w_lo, t_top) {
                    break;
                }
                w_lo /= 10.0;
            }
            // Above: from the least frequency where the floor passes t_top (every member's
            // crossing beyond it is at a gain above t_top).
            let cap = phase_top.min(hi * 10f64.powi(MAX_DECADES as i32));
            w_hi = match self.stop_above(&box_set, w_lo, cap, t_top) {
                // A decade at least, so that the grid has steps.
                Some(w) => w.max(w_lo * 10.0),
                None => {
                    return Err(RegionError::LineUnsettled {
                        max_decades: MAX_DECADES,
                        max_phase_rad: MAX_PHASE_RAD,
                    }
                    .into());
                }
            };
        }
        let a = |w: f64| -self.cb(w);
        let bb = |w: f64| -self.cd(w);
        let sets = |w: f64| line_hits(self.plant, w, a(w), bb(w));
        let smooth = |w: f64| w * b.theta().hi() + (w * b.tau().hi()).atan();
        let mut grid = phase_grid(w_lo, w_hi, &smooth, &|w| self.args(w), budget)?;
        // The vertices' crossings: where a component of the set of gains with a root on the
        // axis is born or dies on a thin box (a point moving with w), its end is a vertex's.
        // The grid is fine in every member's phase (the delay's turns the fastest at theta+,
        // atan(w tau) moving by at most half a grid step's log w).
        charge(budget, grid.len())?;
        let at_vertices: Vec<f64> = vertices(self.plant)
            .iter()
            .flat_map(|q| self.crossings_on(q, &grid))
            .map(|c| c.0)
            .collect();
        grid.extend(
            extra
                .iter()
                .chain(&at_vertices)
                .copied()
                .filter(|w| *w >= w_lo && *w <= w_hi),
        );
        grid.sort_by(f64::total_cmp);
        grid.dedup();
        let mut samples = overlapping_samples(&grid, &sets, budget)?;
        if delay_free && !t_top.is_finite() {
            // A rational loop's sets keep moving as a power of w beyond both ends of the
            // scan, where every phase has its limiting form (as on a gain ray).
            extend_to_limits(&mut samples);
        }
        let box_intervals = subtract(&nominal, &samples, &sets, &|t, w| GainBoundary {
            gain: t,
            omega_rad_s: w,
            plant: self.plant.nominal(),
        });
        Ok((box_intervals, nominal, extra, [w_lo, w_hi]))
    }

    /// The nominal's stable gaps between its crossings (sorted by t).
    fn nominal_gaps(&self, crossings: &[LineCrossing]) -> Vec<GainInterval> {
        let n = self.plant.nominal();
        let mut z = self.base_unstable_roots;
        let mut out = Vec::new();
        let mut lo = (0.0, None);
        for c in crossings {
            let at = Some(GainBoundary {
                gain: c.1,
                omega_rad_s: c.0,
                plant: n,
            });
            if z == 0 && c.1 > lo.0 {
                out.push(GainInterval {
                    lo: lo.0,
                    hi: Some(c.1),
                    lo_at: lo.1,
                    hi_at: at,
                });
            }
            z += c.2;
            lo = (c.1, at);
        }
        if z == 0 {
            out.push(GainInterval {
                lo: lo.0,
                hi: None,
                lo_at: lo.1,
                hi_at: None,
            });
        }
        out
    }
}

/// Ranges of K and tau ([lo, hi]) whose members' |1/p(jw)| = w sqrt(1 + (w tau)^2) / K the
/// floors of a line bound: the box's, or the nominal's (a point).
struct ReachSet {
    k: [f64; 2],
    tau: [f64; 2],
}

/// The box's vertices (repeated where an interval is a point).
fn vertices(plant: &UncertainPlant) -> Vec<PlantParams> {
    let mut out = plant.param_box().vertices().to_vec();
    out.sort_by(|a, b| {
        (a.k(), a.tau(), a.theta())
            .partial_cmp(&(b.k(), b.tau(), b.theta()))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    out.dedup();
    out
}

/// 1/p0(jw) = jw (1 + jw tau) e^{jw theta} / K.
fn inverse_plant(q: &PlantParams, w: f64) -> Complex64 {
    let jw = Complex64::new(0.0, w);
    jw * (1.0 + jw * q.tau()) * Complex64::from_polar(1.0, w * q.theta()) / q.k()
}

/// A log grid from `lo` to `hi`, subdivided where the continuous phase `smooth` or one of the
/// principal arguments `args` (compared modulo 2 pi) moves by more than MAX_PHASE_STEP; its
/// points are charged to `budget` before they are made.
fn phase_grid(
    lo: f64,
    hi: f64,
    smooth: &dyn Fn(f64) -> f64,
    args: &dyn Fn(f64) -> [f64; 2],
    budget: &WorkBudget,
) -> Result<Vec<f64>, AnalysisError> {
    let n = intervals(lo, hi, LATTICE_PER_DECADE, 200_000);
    charge(budget, n + 1)?;
    let base: Vec<f64> = (0..=n).map(|i| log_point(lo, hi, i, n)).collect();
    let mut out = Vec::with_capacity(base.len());
    for pair in base.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        out.push(a);
        let wrapped = |d: f64| (d + PI).rem_euclid(TAU) - PI;
        let (xa, xb) = (args(a), args(b));
        let change = (smooth(b) - smooth(a))
            .abs()
            .max(wrapped(xb[0] - xa[0]).abs())
            .max(wrapped(xb[1] - xa[1]).abs());
        if change > MAX_PHASE_STEP && change.is_finite() {
            let m = ((change / MAX_PHASE_STEP).ceil() as usize).min(100_000);
            charge(budget, m)?;
            out.extend(log_between(a, b, m));
        }
    }
    out.push(hi);
    Ok(out)
}

/// On a rational loop, past the ends of the scan: where the last two samples at an end hold as
/// many intervals, an end moving as at least w^(1/2) towards infinity (or as w^(-1/2) towards
/// 0) is taken on to its limit (the sets follow powers of w there).
fn extend_to_limits(samples: &mut [Sample]) {
    let len = samples.len();
    if len < 2 {
        return;
    }
    for (outer, inner) in [(len - 1, len - 2), (0, 1)] {
        let (wo, wi) = (samples[outer].0, samples[inner].0);
        let (so, si) = (samples[outer].1.clone(), samples[inner].1.clone());
        if so.len() != si.len() || !(wo > 0.0 && wi > 0.0 && wo != wi) {
            continue;
        }
        let steps = (wo / wi).ln().abs();
        let fast = |x: f64, y: f64| (x / y).ln() / steps;
        for (o, i) in samples[outer].1.iter_mut().zip(&si) {
            if o.1 > 0.0 && i.1 > 0.0 && fast(o.1, i.1) >= 0.5 {
                o.1 = f64::INFINITY;
            }
            if o.0 > 0.0 && i.0 > 0.0 && fast(o.0, i.0) <= -0.5 {
                o.0 = 0.0;
            }
        }
    }
}

/// How far past an edge's end its hit is still taken, relative to the size of the points
/// (|u| or |A|, whichever is larger): where the line passes through a vertex of U (at a
/// vertex's crossing frequency, a grid point), each edge meeting there is hit at its end, and
/// rounding can put the hit just outside every one of them (by a few ulps of the points' size,
/// a large multiple of the edge's length on a thin box).
const HIT_SLACK: f64 = 1e-12;

/// An edge of U(jw) = {1/p(jw, q)}: a segment or an arc about 0 (counterclockwise).
enum UEdge {
    Segment(Complex64, Complex64),
    Arc { radius: f64, start: f64, sweep: f64 },
}

fn u_edges(plant: &UncertainPlant, w: f64) -> Vec<UEdge> {
    let b = &plant.param_box();
    let mut out = Vec::with_capacity(12);
    let jw = Complex64::new(0.0, w);
    let v = |tau: f64, theta: f64| jw * (1.0 + jw * tau) * Complex64::from_polar(1.0, w * theta);
    for tau in b.tau().bounds() {
        for theta in b.theta().bounds() {
            let x = v(tau, theta);
            out.push(UEdge::Segment(x / b.k().hi(), x / b.k().lo()));
        }
    }
    for k in b.k().bounds() {
        for theta in b.theta().bounds() {
            out.push(UEdge::Segment(
                v(b.tau().lo(), theta) / k,
                v(b.tau().hi(), theta) / k,
            ));
        }
        for tau in b.tau().bounds() {
            let x = v(tau, b.theta().lo()) / k;
            out.push(UEdge::Arc {
                radius: x.norm(),
                start: x.arg(),
                sweep: w * b.theta().width(),
            });
        }
    }
    out
}

fn cross(x: Complex64, y: Complex64) -> f64 {
    x.re * y.im - x.im * y.re
}

/// Whether u lies in U(jw) (module docs: the closed-form membership).
fn in_u_set(plant: &UncertainPlant, w: f64, u: Complex64) -> bool {
    let b = &plant.param_box();
    let r = u.norm();
    if !(r > 0.0 && r.is_finite()) {
        return false;
    }
    let phi = u.arg() - FRAC_PI_2;
    let c_lo = w / (b.k().hi() * r);
    if c_lo > 1.0 {
        return false;
    }
    let c_hi = (w / (b.k().lo() * r)).min(1.0);
    let lo = (w * b.tau().lo()).atan().max(c_hi.acos());
    let hi = (w * b.tau().hi()).atan().min(c_lo.acos());
    if lo > hi {
        return false;
    }
    let k_lo = ((lo - phi + w * b.theta().lo()) / TAU).ceil();
    let k_hi = ((hi - phi + w * b.theta().hi()) / TAU).floor();
    k_lo <= k_hi
}

/// The gains t > 0 with A + t B in U(jw): intervals between the line's intersections with the
/// edges, kept where their midpoint lies in U.
fn line_hits(plant: &UncertainPlant, w: f64, a: Complex64, b: Complex64) -> Vec<(f64, f64)> {
    let mut ts: Vec<f64> = vec![0.0];
    for e in u_edges(plant, w) {
        match e {
            UEdge::Segment(p, q) => {
                let e = q - p;
                let den = cross(b, e);
                if den != 0.0 {
                    let t = cross(p - a, e) / den;
                    let s = cross(p - a, b) / den;
                    let past = (-s).max(s - 1.0).max(0.0) * e.norm();
                    if past <= HIT_SLACK * p.norm().max(a.norm()) && t > 0.0 {
                        ts.push(t);
                    }
                }
            }
            UEdge::Arc {
                radius,
                start,
                sweep,
            } => {
                // From the foot of the perpendicular from 0, t_m, half a chord each way (no
                // cancellation where the line passes close to 0 on a small circle, as at
                // w -> 0 where Kp or Ki vanishes).
                let qa = b.norm_sqr();
                if qa > 0.0 {
                    let t_m = -(a * b.conj()).re / qa;
                    let d = (a + t_m * b).norm();
                    if d <= radius {
                        let half = ((radius - d) * (radius + d)).sqrt() / qa.sqrt();
                        for t in [t_m - half, t_m + half] {
                            if t > 0.0 {
                                let rel = ((a + t * b).arg() - start).rem_euclid(TAU);
                                // The angle past the arc's nearer end (0 on the arc).
                                let past = if sweep >= TAU || rel <= sweep {
                                    0.0
                                } else {
                                    (rel - sweep).min(TAU - rel)
                                };
                                if past * radius <= HIT_SLACK * radius.max(a.norm()) {
                                    ts.push(t);
                                }
                            }
                        }
                    }
                }
            }
        }
    }
    ts.sort_by(f64::total_cmp);
    ts.dedup();
    // Each hit of an edge lies in U (the edges are members): a point of the set even where U
    // has no interior there (a box thin in two parameters is a curve, and the line meets it
    // at points).
    let mut out: Vec<(f64, f64)> = Vec::new();
    let mut add = |lo: f64, hi: f64| match out.last_mut() {
        Some(last) if last.1 >= lo => last.1 = last.1.max(hi),
        _ => out.push((lo, hi)),
    };
    for (i, pair) in ts.windows(2).enumerate() {
        let (lo, hi) = (pair[0], pair[1]);
        if i > 0 {
            add(lo, lo);
        }
        if hi > lo && in_u_set(plant, w, a + 0.5 * (lo + hi) * b) {
            add(lo, hi);
        }
    }
    if ts.len() > 1 {
        let last = ts[ts.len() - 1];
        add(last, last);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn membership_agrees_with_the_members() {
        let plant = crate::model::Family::table2().uncertain_plant();
        let b = plant.param_box();
        for w in [0.3, 3.0, 30.0] {
            for (fk, ft, fh) in [(0.2, 0.5, 0.7), (0.9, 0.1, 0.3), (0.5, 0.5, 0.5)] {
                let q = PlantParams::new(
                    b.k().lo() + fk * b.k().width(),
                    b.tau().lo() + ft * b.tau().width(),
                    b.theta().lo() + fh * b.theta().width(),
                )
                .unwrap();
                let u = inverse_plant(&q, w);
                assert!(in_u_set(&plant, w, u), "{q:?} at {w}");
                // Past the largest |1/p| of the box, w sqrt(1 + (w tau+)^2) / K-: outside
                // whatever the phase (a fixed factor such as 3 can still land on a member at
                // high w, where tau spreads |1/p| by a factor of about 4).
                let largest = w * (1.0 + (w * b.tau().hi()).powi(2)).sqrt() / b.k().lo();
                let past = u * (1.01 * largest / u.norm());
                assert!(
                    !in_u_set(&plant, w, past),
                    "{past} beyond the box's 1/p at {w}"
                );
            }
        }
    }
}
