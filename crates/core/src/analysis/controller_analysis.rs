//! The robust analysis of one fixed controller C (any PD, PI or PID, [`super::controller`]) over
//! the box: the same tests as for the IMC-PD, for C.
//!
//! * At one frequency the loop's value set is C(jw) V(jw), a rotation and scaling of the plant's
//!   exact set, so its boundary is still on the 12 edge images; the disk (l(w) is the plant's,
//!   since C cancels in |L - L0| / |L0|; T0 = L0/(1 + L0) with L0 = C p0), the critical line,
//!   rho_c and k_N (Eqs. 21, 22, 33) are read on it as for the IMC-PD ([`super::LoopAnalysis`]).
//! * Nominal stability and the CDT verdict are exact, from the gain ray through C
//!   ([`super::gain_ray`]: g = 1 on the ray g C): the nominal loop is stable iff its root count
//!   Z(1) is 0, and the box is robustly stable (zero exclusion, Eq. 22's theorem with exact value
//!   sets) iff g = 1 lies in one of the ray's robustly stable intervals. The robust gain margin
//!   is that interval's upper end. For the IMC-PD of lambda, the ray through it is the IMC line
//!   (g = lambda / lambda'), so lambda_min (CDT) = lambda / margin.
//! * The peaks max_w |T0| l and max_w k_N are taken on a log grid over the family's and the
//!   controller's frequencies (the lowest 1e-2 / T, T the slowest time scale; the highest where
//!   the loop-magnitude bound of every member falls to 0.01, above which both quantities are
//!   below 0.0203, as in [`super::frequency`]), refined by Brent's search (golden sections with
//!   parabolic steps, to the bracket 40 golden sections leave), with the frequencies
//!   of the nominal's crossings and of the ray's boundary members added; where the CDT fails
//!   with a stable nominal, a member whose loop passes through -1 is found on the trace and its
//!   frequency added too (-1 lies in V and in the disk there, so both peaks are >= 1). The disk
//!   test's verdict is its peak < 1 (and, since the disk holds V, never robust where the CDT is
//!   not).
//! * The worst member: at the k_N peak (or a given w), the box point at the critical
//!   perturbation point (Eq. 33); where the box is not robust, among that one, the member through
//!   -1 and the members at the ends of the trace's component holding 1, the one whose rightmost
//!   closed-loop pole lies farthest right (Newton on the characteristic quasi-polynomial,
//!   checked by the argument principle); on a tie (poles within 1e-9 of their size, often one
//!   member reached both ways) a member of the trace, as the lambda path names the box's
//!   critical member below lambda_min. Members on an edge are named by it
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
//!   whose own bound reaches the best so far. The refinements (Brent's search, as for the peaks)
//!   are evaluated in the loop's own frame.
//!
//! Assumptions: the loop is strictly proper ([`Controller::check_loop`]) and the box connected.

use super::controller::{LoopPhase, gain_crossovers_rad_s, loop_magnitude, phase_residual};
use super::curves::{
    CurveCache, CurvePoint, UnitFrame, controller_curves, critical_reach, unit_controller,
};
use super::design::{DesignSearch, Peak, Peaks};
use super::gain_ray::{GainRay, RobustGainMargin, gain_ray, member_crossings, member_reaching};
use super::geometry::Modulus;
use super::margins::{
    DiskBounds, FamilyMargin, MS_AT_INFINITY, MT_AT_ZERO, disk_bounds_toward, ms_toward,
    ms_toward_above, mt_toward, mt_toward_above, unit_circle_fractions_toward,
};
use super::poles::{RightmostPole, rightmost_pole};
use super::worst::cpr_member;
use super::{
    AnalysisError, CRITICAL_POINT, EdgeId, LoopAnalysis, ValueSet, Verdict, WorstKind, WorstMember,
};
use crate::model::{Controller, ImcPd, PlantParams, UncertainPlant};
use crate::numerics::maxima::{
    GOLDEN_ITERATIONS, REFINED_CANDIDATES, extend_while_at_ends, refine_maxima_brent,
};
use num_complex::Complex64;
use serde::Serialize;
use std::borrow::Cow;

/// Points per decade of the lattice where no family grid defines it.
const POINTS_PER_DECADE: f64 = 200.0;
/// Where every member's |L| is below this, neither test can reach 1 (see the module docs).
const TAIL_MAGNITUDE: f64 = 0.01;
/// The weakest member's |L| at the lower end of the range, at least ([`peak_range_rad_s`]).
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

/// Both verdicts and the nominal's stability under C.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct ControllerVerdicts {
    pub nominal_stable: bool,
    pub disk: Verdict,
    pub cdt: Verdict,
}

/// The analysis of one controller over the box.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ControllerAnalysis {
    pub controller: Controller,
    pub verdicts: ControllerVerdicts,
    pub peaks: Peaks,
    pub robust_gain_margin: RobustGainMargin,
    pub ray: GainRay,
    /// A member whose loop passes through -1 (frequency, member), where the CDT fails with a
    /// stable nominal.
    pub event: Option<(f64, PlantParams)>,
    /// The frequencies the peaks were searched over, rad/s.
    pub omega_range_rad_s: [f64; 2],
}

/// The frequency range of the peaks and the margins for `c` on `plant`: from two decades
/// below the slowest time scale of the plants and the controller, or lower, to where every
/// member's |L| is below [`TAIL_MAGNITUDE`]. Below the time scales every member's |L| falls as
/// a power of w (1/w, 1/w^2 with Ki), and at every w |L| grows with K and falls with tau, so
/// where the weakest member (K-, tau+) has |L| >= [`LOW_END_MAGNITUDE`] no member has a gain
/// crossover lower: the lower end goes down until it does, so that a slow loop's crossovers
/// (a small gain) lie in the range.
pub fn peak_range_rad_s(plant: &UncertainPlant, c: &Controller) -> [f64; 2] {
    let (n, b) = (&plant.nominal, &plant.param_box);
    let slow = [b.tau.hi, n.tau, b.theta.hi]
        .into_iter()
        .chain(c.time_scales_s())
        .fold(0.0, f64::max);
    let mut lo = 1e-2 / slow;
    let weakest = PlantParams::new(b.k.lo, b.tau.hi, n.theta);
    while loop_magnitude(c, &weakest, lo) < LOW_END_MAGNITUDE && lo > 1e-290 {
        lo /= 2.0;
    }
    let bound = |w: f64| b.k.hi * c.magnitude_bound(w) / (w * (w * b.tau.lo).hypot(1.0));
    let mut hi = lo * 10.0;
    while bound(hi) >= TAIL_MAGNITUDE && hi < f64::MAX / 4.0 {
        hi *= 2.0;
    }
    [lo, hi]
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
        self.critical.is_finite()
            && self.scale > 1.0 / MAX_FRAME_SCALE
            && self.scale < MAX_FRAME_SCALE
    }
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
        Ok(Self {
            plant,
            unit,
            ln_lo,
            step,
            cache,
            grid,
        })
    }

    fn cached(&self, k: i64) -> Option<&'a UnitFrame> {
        let c = self.cache?;
        usize::try_from(k).ok().and_then(|k| c.frames().get(k))
    }

    /// The indices covering [lo, hi] (one step beyond each end at most).
    fn indices(&self, [lo, hi]: [f64; 2]) -> std::ops::RangeInclusive<i64> {
        let index = |w: f64| (w.ln() - self.ln_lo) / self.step;
        let a = index(lo).floor().clamp(-1e15, 1e15) as i64;
        let b = (index(hi).ceil().clamp(-1e15, 1e15) as i64).clamp(a + 1, a + MAX_POINTS);
        a..=b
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

    /// The curves' point of a sample.
    fn point(&self, c: &Controller, s: &Sample) -> CurvePoint {
        if s.readable() {
            s.frame.toward(s.critical, s.scale)
        } else {
            CurvePoint::of_loop(&LoopAnalysis::new(self.plant, c, s.omega_rad_s()))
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

/// The analysis on `lattice`; with `curves`, the curves on its cache's grid too.
fn analyse_on(
    lattice: &Lattice,
    c: &Controller,
    curves: bool,
) -> Result<(ControllerAnalysis, Vec<CurvePoint>), AnalysisError> {
    let plant = lattice.plant;
    // The lattice over the peaks' range, and over the cache's grid for the curves: read while
    // the gain ray is computed (it needs neither).
    let range = peak_range_rad_s(plant, c);
    let in_range = lattice.indices(range);
    let n_cached = match (curves, lattice.cache) {
        (true, Some(cache)) => cache.grid.len() as i64,
        _ => 0,
    };
    let mut ks: Vec<i64> = (0..n_cached).chain(in_range.clone()).collect();
    ks.sort_unstable();
    ks.dedup();
    let (ray, points) = join(
        || gain_ray(plant, c),
        || par_map(&ks, |&k| lattice.point(c, &lattice.sample(c, k))),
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
    let mut values: Vec<(f64, f64, f64)> = Vec::with_capacity(ks.len() + extra.len());
    for (&k, p) in ks.iter().zip(points) {
        if k < n_cached {
            curve_points.push(p);
        }
        if in_range.contains(&k) {
            values.push((p.omega_rad_s, p.t0_l, p.k_n));
        }
    }
    for &w in &extra {
        let p = lattice.point(c, &lattice.fresh(c, w));
        values.push((p.omega_rad_s, p.t0_l, p.k_n));
    }
    values.sort_by(|a, b| a.0.total_cmp(&b.0));
    values.dedup_by(|a, b| a.0 == b.0);
    let disk_at = |w: f64| {
        let vs = ValueSet::with_controller(plant, c, w);
        let l0 = vs.l0;
        vs.uncertainty_bound().l_mult * l0.modulus() / (1.0 + l0).modulus().max(1e-300)
    };
    let cdt_at = |w: f64| critical_reach(&ValueSet::with_controller(plant, c, w), CRITICAL_POINT).1;
    let peak = |pick: fn(&(f64, f64, f64)) -> f64, f: &(dyn Fn(f64) -> f64 + Sync)| {
        let mut samples: Vec<(f64, f64)> = values.iter().map(|v| (v.0, pick(v))).collect();
        // A curve still rising at an end (toward its w -> 0 limit: |T0| -> 1, l -> l(0)).
        extend_while_at_ends(&mut samples, &f);
        let mut best = refine_maxima_brent(&samples, f, REFINED_CANDIDATES, GOLDEN_ITERATIONS);
        if let Some((w, _)) = event {
            let v = f(w).max(1.0);
            if v > best.1 {
                best = (w, v);
            }
        }
        let first = samples.first().map_or(range[0], |s| s.0.min(range[0]));
        let last = samples.last().map_or(range[1], |s| s.0.max(range[1]));
        Peak {
            value: best.1,
            omega_rad_s: best.0,
            range_rad_s: [first, last],
        }
    };
    let (disk_peak, cdt_peak) = join(|| peak(|v| v.1, &disk_at), || peak(|v| v.2, &cdt_at));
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
    let analysis = ControllerAnalysis {
        controller: *c,
        verdicts: ControllerVerdicts {
            nominal_stable,
            disk,
            cdt,
        },
        peaks,
        robust_gain_margin: margin,
        ray,
        event,
        omega_range_rad_s: range,
    };
    Ok((analysis, curve_points))
}

/// The rightmost pole of member `q` under `c`, with its own crossings as Newton's starts.
pub fn member_pole(c: &Controller, q: &PlantParams, range: [f64; 2], hint: f64) -> RightmostPole {
    let phase = LoopPhase::new(c);
    let mut hints: Vec<f64> = member_crossings(c, &phase, q, range[0], range[1])
        .into_iter()
        .map(|x| x.omega_rad_s)
        .collect();
    hints.push(hint);
    rightmost_pole(c, q, &hints)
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
            None => self.peaks.cdt.omega_rad_s.max(self.omega_range_rad_s[0]),
        };
        let at = LoopAnalysis::new(plant, c, w);
        let (edge, q) = cpr_member(&at.value_set, &at.cpr);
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
                candidates.push((w, plant.nominal));
            }
        }
        // The trace's members lie on a face of the box to rounding: on an edge, they are moved
        // onto it and named by it, as the lambda path names its members.
        let candidates: Vec<(f64, PlantParams, Option<EdgeId>)> = std::iter::once((w, q, edge))
            .chain(candidates[1..].iter().map(|&(wc, qc)| {
                let (edge, qc) = EdgeId::of_member(&plant.param_box, &qc);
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
        {
            best = (wc, qc, edge, WorstKind::NegativeAxisReach, pole);
        }
        let (w_worst, q, edge, kind, pole) = best;
        let k_n = if w_worst == w {
            at.cpr.k_n
        } else {
            LoopAnalysis::new(plant, c, w_worst).cpr.k_n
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
    pub fn margins(&self, plant: &UncertainPlant) -> ControllerMargins {
        match Lattice::new(plant, None) {
            Ok(lattice) => self.margins_on(&lattice),
            Err(_) => self.margins_on_unreadable(),
        }
    }

    /// [`ControllerAnalysis::margins`] on the family of `search`, reading its cached frames.
    pub fn margins_in(&self, search: &DesignSearch) -> ControllerMargins {
        match Lattice::new(search.plant(), Some(search.cache())) {
            Ok(lattice) => self.margins_on(&lattice),
            Err(_) => self.margins_on_unreadable(),
        }
    }

    fn margins_on_unreadable(&self) -> ControllerMargins {
        let n = FamilyMargin {
            value: None,
            omega_rad_s: None,
            plant: None,
            reason: Some("the family's nominal plant is not a valid plant: no margin is defined"),
        };
        ControllerMargins {
            nominal_stable: self.verdicts.nominal_stable,
            robust: self.verdicts.cdt.is_robust(),
            gain_margin: n,
            phase_margin_deg: n,
            delay_margin_s: n,
            ms: n,
            mt: n,
        }
    }

    fn margins_on(&self, lattice: &Lattice) -> ControllerMargins {
        let plant = lattice.plant;
        let c = &self.controller;
        let null = |reason: &'static str| FamilyMargin {
            value: None,
            omega_rad_s: None,
            plant: None,
            reason: Some(reason),
        };
        let nominal_stable = self.verdicts.nominal_stable;
        let robust = self.verdicts.cdt.is_robust();
        if !nominal_stable {
            let n = null(
                "the nominal loop is unstable under this controller: no margin of the family is defined",
            );
            return ControllerMargins {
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
            reason: match (m.robust, m.value) {
                (true, None) => Some("infinite: no gain above makes a member unstable"),
                (true, _) => None,
                (false, _) => Some(
                    "<= 1: a member is unstable or on the stability boundary; the value is the \
                     factor the gains must shrink by to be robust (0: no smaller gain is)",
                ),
            },
        };
        // The lattice over the range, each frame with the disk's cheap bounds: a frequency
        // whose bound cannot beat the best value so far, or whose disk (which holds V) misses
        // the unit circle, is not evaluated exactly (as for the lambda path's margins).
        let samples: Vec<Sample> = lattice
            .indices(self.omega_range_rad_s)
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
                ms.at_least_its_limit(MS_AT_INFINITY),
                mt.at_least_its_limit(MT_AT_ZERO),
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
                reason: Some(
                    "unbounded: a member of the box has a closed-loop pole on or right of the \
                     imaginary axis",
                ),
            };
            (unbounded, unbounded)
        };
        let none = null("infinite: no member of the box has a gain crossover");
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
        let (b, range) = (&plant.param_box, self.omega_range_rad_s);
        for k in b.k.bounds() {
            for tau in b.tau.bounds() {
                let magnitude_of = PlantParams::new(k, tau, b.theta.lo);
                for w in gain_crossovers_rad_s(c, &magnitude_of, range, CROSSOVER_SCAN_PER_DECADE) {
                    for theta in b.theta.bounds() {
                        let q = PlantParams::new(k, tau, theta);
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
            pm.reason = Some("<= 0: a member of the box is unstable or on the stability boundary");
            if pm.value.is_none_or(|v| v > 0.0)
                && let Some((w, q)) = self.event
            {
                pm.value = Some(0.0);
                pm.omega_rad_s = Some(w);
                pm.plant = Some(q);
            }
            dm = null("none: a member of the box is already unstable or on the stability boundary");
        }
        ControllerMargins {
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

/// The worst margins over the box under one controller.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ControllerMargins {
    pub nominal_stable: bool,
    pub robust: bool,
    /// The robust gain margin ([`RobustGainMargin`]).
    pub gain_margin: FamilyMargin,
    pub phase_margin_deg: FamilyMargin,
    pub delay_margin_s: FamilyMargin,
    pub ms: FamilyMargin,
    pub mt: FamilyMargin,
}
