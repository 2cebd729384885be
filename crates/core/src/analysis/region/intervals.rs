//! Sets of gains as unions of intervals: the ends of a list of intervals, sets sampled over w
//! merged on a grid whose steps are bridged where their ends' intervals pair up and subdivided
//! where they do not (so that no false gap opens between samples, points moving with w
//! included), and a list of intervals minus the union of sampled sets, each end that a
//! set sets refined by a golden-section search over w between its sample's neighbours.

use super::RegionError;
use crate::analysis::AnalysisError;
use crate::analysis::gain_ray::{GainBoundary, GainInterval};
use crate::numerics::budget::WorkBudget;
use crate::numerics::grid::log_point;
use crate::numerics::maxima::golden_max;

/// Golden-section steps refining an end over w.
const GOLDEN_STEPS: usize = 40;
/// A gap narrower than NARROW relative is checked again at frequencies between its ends'; one
/// narrower than SLIVER relative is rounding and dropped.
const NARROW: f64 = 1e-3;
const SLIVER: f64 = 1e-9;
/// Halvings of a grid step while its ends' intervals do not pair up.
const MAX_SPLITS: usize = 12;
/// Intervals at the two ends of a step this close, relative, are one interval moving.
const NEAR: f64 = 0.01;
/// The finite ends (g > 0) of a list of intervals, ascending.
pub(super) fn interval_ends(intervals: &[GainInterval]) -> Vec<f64> {
    let mut out = Vec::new();
    for i in intervals {
        if i.lo > 0.0 {
            out.push(i.lo);
        }
        if let Some(h) = i.hi {
            out.push(h);
        }
    }
    out
}

/// A sample of a set of gains at one frequency.
pub(super) type Sample = (f64, Vec<(f64, f64)>);

/// The sets at the grid's frequencies, each step between two samples bridged: the sets are
/// finite unions of closed intervals (points included) moving continuously with w, so where
/// the two ends of a step hold as many intervals and each (in order) meets or nears its
/// partner (within [`NEAR`] relative), each pair's hull is covered over the step and is added
/// as a sample at the step's middle; elsewhere (an interval born or ending inside, or moving
/// fast) the step is halved, at most [`MAX_SPLITS`] deep, and at the last depth only pairs that
/// meet or near are bridged. Every evaluation is charged to `budget`.
pub(super) fn overlapping_samples(
    grid: &[f64],
    sets: &dyn Fn(f64) -> Vec<(f64, f64)>,
    budget: &WorkBudget,
) -> Result<Vec<Sample>, AnalysisError> {
    charge(budget, grid.len())?;
    let mut out: Vec<Sample> = Vec::with_capacity(2 * grid.len());
    let mut prev: Option<Sample> = None;
    for &w in grid {
        let s = (w, sets(w));
        if let Some(p) = prev.take() {
            let mut stack = vec![(p.clone(), s.clone(), 0usize)];
            out.push(p);
            let mut between: Vec<Sample> = Vec::new();
            while let Some((x, y, depth)) = stack.pop() {
                let m = (x.0 * y.0).sqrt();
                if let Some(hulls) = bridge(&x.1, &y.1, depth >= MAX_SPLITS) {
                    if !hulls.is_empty() {
                        between.push((m, hulls));
                    }
                    continue;
                }
                charge(budget, 1)?;
                let sm = (m, sets(m));
                between.push(sm.clone());
                if let Some(hulls) = monotone(&x.1, &sm.1, &y.1) {
                    // Each interval moves monotonically across the step (far, but in one
                    // sweep): the pairs' hulls are covered.
                    between.push((m, hulls));
                    continue;
                }
                stack.push((x, sm.clone(), depth + 1));
                stack.push((sm, y, depth + 1));
            }
            between.sort_by(|a, b| a.0.total_cmp(&b.0));
            out.extend(between);
        }
        prev = Some(s);
    }
    out.extend(prev);
    Ok(out)
}

/// Whether intervals x and y meet or lie within [`NEAR`] of each other, relative.
fn near(x: (f64, f64), y: (f64, f64)) -> bool {
    let gap = (x.0.max(y.0) - x.1.min(y.1)).max(0.0);
    gap <= NEAR * x.1.abs().max(y.1.abs())
}

/// Where the two ends and the middle of a step hold as many intervals and each middle one lies
/// within the hull of its partners at the ends (to [`NEAR`]), the hulls: each interval sweeps
/// its hull monotonically (a point moving fast along the line as the line turns nearly
/// parallel to an edge of U).
fn monotone(x: &[(f64, f64)], m: &[(f64, f64)], y: &[(f64, f64)]) -> Option<Vec<(f64, f64)>> {
    if x.len() != y.len() || x.len() != m.len() {
        return None;
    }
    let mut out = Vec::with_capacity(x.len());
    for ((a, c), b) in x.iter().zip(m).zip(y) {
        let (lo, hi) = (a.0.min(b.0), a.1.max(b.1));
        let slack = NEAR * hi.abs();
        if !(c.0 >= lo - slack && c.1 <= hi + slack) {
            return None;
        }
        out.push((lo, hi));
    }
    Some(out)
}

/// The hulls of the partners of a step (module docs), or None where the step must be halved;
/// `last`: at the last depth, the hulls of the pairs that meet or near (each interval of x with
/// the first of y it nears).
fn bridge(x: &[(f64, f64)], y: &[(f64, f64)], last: bool) -> Option<Vec<(f64, f64)>> {
    let hull = |a: (f64, f64), b: (f64, f64)| (a.0.min(b.0), a.1.max(b.1));
    if x.len() == y.len() && x.iter().zip(y).all(|(a, b)| near(*a, *b)) {
        return Some(x.iter().zip(y).map(|(a, b)| hull(*a, *b)).collect());
    }
    last.then(|| {
        x.iter()
            .filter_map(|a| y.iter().find(|b| near(*a, **b)).map(|b| hull(*a, *b)))
            .collect()
    })
}

/// `keep` minus the union of the sampled sets, each end that a set sets refined by a
/// golden-section search over w between the sample's neighbours.
pub(super) fn subtract(
    keep: &[GainInterval],
    samples: &[Sample],
    sets: &dyn Fn(f64) -> Vec<(f64, f64)>,
    boundary: &dyn Fn(f64, f64) -> GainBoundary,
) -> Vec<GainInterval> {
    // (lo, hi, lo from sample i, hi from sample i)
    type Piece = (f64, Option<f64>, Option<usize>, Option<usize>, GainInterval);
    let mut pieces: Vec<Piece> = keep.iter().map(|i| (i.lo, i.hi, None, None, *i)).collect();
    for (idx, (_, set)) in samples.iter().enumerate() {
        for &(a, b) in set {
            let mut next = Vec::with_capacity(pieces.len() + 1);
            for p in pieces.drain(..) {
                let hi = p.1.unwrap_or(f64::INFINITY);
                // A set reaching no more than a sliver into the piece touches its end: the
                // end stays (a root through s = 0 where Kp or Ki vanishes is also the limit of
                // the sets at w -> 0, to rounding).
                if b <= p.0 * (1.0 + SLIVER) || p.1.is_some_and(|h| a >= h * (1.0 - SLIVER)) {
                    next.push(p);
                    continue;
                }
                if a > p.0 {
                    next.push((p.0, Some(a), p.2, Some(idx), p.4));
                }
                if b < hi {
                    next.push((b, p.1, Some(idx), p.3, p.4));
                }
            }
            pieces = next;
        }
    }
    let neighbours = |i: usize| {
        (
            samples[i.saturating_sub(1)].0,
            samples[(i + 1).min(samples.len() - 1)].0,
        )
    };
    let mut out = Vec::new();
    for (lo, hi, lo_i, hi_i, orig) in pieces {
        let mut interval = GainInterval {
            lo,
            hi,
            lo_at: orig.lo_at.filter(|_| lo_i.is_none()),
            hi_at: orig.hi_at.filter(|_| hi_i.is_none()),
        };
        if let Some(i) = lo_i {
            // The highest end b < hi of a set near sample i.
            let cap = hi.unwrap_or(f64::INFINITY);
            let f = |w: f64| {
                sets(w)
                    .into_iter()
                    .map(|s| s.1)
                    .filter(|&b| b < cap)
                    .fold(f64::NEG_INFINITY, f64::max)
            };
            let (a, b) = neighbours(i);
            let (w, v) = golden(&f, a, b, samples[i].0, true);
            let v = v.max(lo);
            interval.lo = v;
            interval.lo_at = Some(boundary(v, w));
        }
        if let Some(i) = hi_i {
            let floor = interval.lo;
            let f = |w: f64| {
                sets(w)
                    .into_iter()
                    .map(|s| s.0)
                    .filter(|&a| a > floor)
                    .fold(f64::INFINITY, f64::min)
            };
            let (a, b) = neighbours(i);
            let (w, v) = golden(&f, a, b, samples[i].0, false);
            let v = v.min(hi.unwrap_or(f64::INFINITY));
            interval.hi = Some(v);
            interval.hi_at = Some(boundary(v, w));
        }
        if let Some(h) = interval.hi
            && h - interval.lo <= NARROW * h
        {
            // A narrow gap between two ends refined from different samples: kept only where
            // its midpoint lies in no sampled frequency's set between the ends' frequencies.
            if h - interval.lo <= SLIVER * h {
                continue;
            }
            let m = 0.5 * (interval.lo + h);
            let ws: Vec<f64> = [interval.lo_at, interval.hi_at]
                .iter()
                .flatten()
                .map(|b| b.omega_rad_s)
                .chain(lo_i.into_iter().chain(hi_i).flat_map(|i| {
                    let (a, b) = neighbours(i);
                    [a, b]
                }))
                .filter(|w| *w > 0.0)
                .collect();
            let (w_a, w_b) = ws
                .iter()
                .fold((f64::INFINITY, 0.0f64), |(a, b), &w| (a.min(w), b.max(w)));
            let covered = w_a <= w_b
                && (0..=32).any(|k| {
                    let w = log_point(w_a, w_b, k, 32);
                    sets(w).iter().any(|s| s.0 <= m && m <= s.1)
                });
            if covered {
                continue;
            }
        }
        if interval.hi.is_none_or(|h| h > interval.lo) {
            out.push(interval);
        }
    }
    out.sort_by(|a, b| a.lo.total_cmp(&b.lo));
    out
}

/// Golden-section search for the maximum (or minimum) of `f` over [lo, hi] in log w, never
/// worse than the value at `start`: (w, value).
fn golden(f: &dyn Fn(f64) -> f64, lo: f64, hi: f64, start: f64, maximise: bool) -> (f64, f64) {
    let s = if maximise { 1.0 } else { -1.0 };
    let start = start.ln().exp();
    let mut best = (start, s * f(start));
    if lo < hi {
        let (w, v) = golden_max(&|w: f64| s * f(w), lo, hi, GOLDEN_STEPS);
        if v > best.1 {
            best = (w, v);
        }
    }
    (best.0, s * best.1)
}

/// `units` frequency points charged to the region's budget, refused past it.
pub(super) fn charge(budget: &WorkBudget, units: usize) -> Result<(), AnalysisError> {
    budget.charge(units).map_err(|e| {
        RegionError::TooManyPoints {
            points: e.used,
            max: e.max,
        }
        .into()
    })
}
