//! Sets of gains as unions of intervals: the ends of a list of intervals, sets sampled over w
//! merged on a grid subdivided until consecutive samples overlap (so that no false gap opens
//! between samples), and a list of intervals minus the union of sampled sets, each end that a
//! set sets refined by a golden-section search over w between its sample's neighbours.

use crate::analysis::gain_ray::{GainBoundary, GainInterval};
use crate::numerics::grid::log_point;
use crate::numerics::maxima::golden_max;

/// Golden-section steps refining an end over w.
const GOLDEN_STEPS: usize = 40;
/// A gap narrower than NARROW relative is checked again at frequencies between its ends'; one
/// narrower than SLIVER relative is rounding and dropped.
const NARROW: f64 = 1e-3;
const SLIVER: f64 = 1e-9;
/// Halvings of a grid step while consecutive sampled intervals do not overlap.
const MAX_SPLITS: usize = 12;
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

/// The sets at the grid's frequencies, with steps halved while an interval of one sample meets
/// none of the next's (a moving interval would otherwise leave a false gap in the union).
pub(super) fn overlapping_samples(
    grid: &[f64],
    sets: &dyn Fn(f64) -> Vec<(f64, f64)>,
) -> Vec<Sample> {
    let overlap = |x: &[(f64, f64)], y: &[(f64, f64)]| {
        x.iter().all(|a| y.iter().any(|b| a.0 <= b.1 && b.0 <= a.1))
            && y.iter().all(|b| x.iter().any(|a| a.0 <= b.1 && b.0 <= a.1))
    };
    let mut out: Vec<Sample> = Vec::with_capacity(grid.len());
    let mut prev: Option<Sample> = None;
    for &w in grid {
        let s = (w, sets(w));
        if let Some(p) = prev.take() {
            // Halve [p, s] while the ends' sets do not overlap.
            let mut stack = vec![(p.clone(), s.clone(), 0usize)];
            out.push(p);
            let mut between: Vec<Sample> = Vec::new();
            while let Some((x, y, depth)) = stack.pop() {
                if depth >= MAX_SPLITS || overlap(&x.1, &y.1) {
                    continue;
                }
                let m = (x.0 * y.0).sqrt();
                let sm = (m, sets(m));
                between.push(sm.clone());
                stack.push((x, sm.clone(), depth + 1));
                stack.push((sm, y, depth + 1));
            }
            between.sort_by(|a, b| a.0.total_cmp(&b.0));
            out.extend(between);
        }
        prev = Some(s);
    }
    out.extend(prev);
    out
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
                if b <= p.0 || a >= hi {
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
