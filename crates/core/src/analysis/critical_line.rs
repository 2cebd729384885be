//! Where a vertex's loop crosses the critical half-line: the frequencies at which k_N of a thin
//! box jumps, found exactly for both engines of the one analysis ([`super::design`] and
//! [`super::controller_analysis`]); see [`critical_line_events`].

use crate::model::{Controller, PlantParams, UncertainPlant};
use crate::numerics::bisection::{Midpoint, root};
use crate::numerics::grid::log_grid;
use num_complex::Complex64;
use std::f64::consts::{FRAC_PI_2, PI, TAU};

/// The most phase a scan step of [`critical_line_events`] may turn, rad.
const EVENT_PHASE_STEP: f64 = 0.5;
/// The most points [`critical_line_events`] evaluates, every vertex at each (the scan runs
/// upwards, so a cap only cuts off its top).
const MAX_EVENT_SCAN: usize = 50_000;
/// A scan bracket of [`critical_line_events`] is solved where its ends' ratio reaches this
/// fraction of the largest ratio at any bracket's end: across one bracket (a step of the
/// family's grid at most, turning the phase by [`EVENT_PHASE_STEP`] at most) the ratio is
/// smooth and changes by a few percent, far less than this factor.
const EVENT_SOLVE_FRACTION: f64 = 0.5;

/// For a box with one parameter uncertain at most, the frequencies in `range` where the loop
/// of one of the box's vertices, L(jw, q) = C(jw) p(jw, q), lies on the critical half-line
/// from L0 toward -1, each with the ratio z = (L(jw, q) - L0) / (-1 - L0) there (real and
/// > 0): (w, |L(jw, q) - L0| / |1 + L0|, q).
///
/// Such a value set is a curve (an arc of a circle for theta or tau alone, a radial segment
/// for K alone) from one vertex's image to the other's, and k_N(w) > 0 only in windows where
/// the half-line meets it. As w moves, the meeting point slides along the curve until it leaves
/// it over an end, where k_N jumps back down: where the nominal is a member (L0 on the curve)
/// each window runs from the line's tangency at L0 (k_N = 0) to a vertex on the half-line,
/// where k_N is largest, L(jw, q) in V at distance |L(jw, q) - L0| from L0 along d_c. Those
/// windows are about (theta+ - theta0) / (2 theta0) wide, relative (for theta alone; for tau
/// alone, its relative spread likewise), and the widest maximum lies in the narrowest of
/// them, at the gain crossover: far narrower than any grid for a thin box. The ratio is frame
/// free (collinearity survives the scaling of the unit frame), so both engines take these
/// frequencies and values from here.
///
/// The roots of arg z are bracketed on the family's log grid density ([`crate::numerics::grid::log_grid`]), each step
/// subdivided until arg z turns by [`EVENT_PHASE_STEP`] at most and the delay's phase
/// w theta+ by as little, so that a root (arg z through 0) is told from a wrap (through pi);
/// then bisected. At most [`MAX_EVENT_SCAN`] points; only brackets whose ratio can
/// matter ([`EVENT_SOLVE_FRACTION`]) are solved. A window that ends at a tangency away from L0
/// (a nominal outside the curve) is left to the grid.
pub(crate) fn critical_line_events(
    plant: &UncertainPlant,
    c: &Controller,
    range: [f64; 2],
) -> Vec<(f64, f64, PlantParams)> {
    let (n, b) = (&plant.nominal(), &plant.param_box());
    let uncertain = [b.k(), b.tau(), b.theta()]
        .iter()
        .filter(|i| i.lo() < i.hi())
        .count();
    let [lo, hi] = range;
    if uncertain > 1 || !(lo > 0.0 && hi > lo && hi.is_finite()) {
        return Vec::new();
    }
    let mut vertices: Vec<PlantParams> = Vec::new();
    for q in b.vertices() {
        if q != *n && !vertices.contains(&q) {
            vertices.push(q);
        }
    }
    let theta_max = b.theta().hi().max(n.theta());
    let base = log_grid(lo, hi, super::frequency::POINTS_PER_DECADE);
    let wrap = |x: f64| (x + PI).rem_euclid(TAU) - PI;
    // z and arg z of every vertex at w, the controller and the nominal evaluated once (a box
    // with one parameter uncertain has two distinct vertices at most).
    type Ratios = [(Complex64, f64); 2];
    let ratios = |w: f64| -> Ratios {
        let cw = c.freq_response(w);
        let l0 = cw * n.freq_response(w);
        let mut out = [(Complex64::new(0.0, 0.0), 0.0); 2];
        for (o, q) in out.iter_mut().zip(&vertices) {
            let z = (cw * q.freq_response(w) - l0) / (-1.0 - l0);
            *o = (z, z.arg());
        }
        out
    };
    let m = vertices.len().min(2);
    // Sign changes of arg z through 0 (not through pi): (vertex, a, b, arg z at a, the larger
    // |z| at the ends).
    let mut brackets: Vec<(usize, f64, f64, f64, f64)> = Vec::new();
    let mut evaluated = 1;
    let (mut wa, mut za) = (base[0], ratios(base[0]));
    'scan: for &wb in &base[1..] {
        let zb = ratios(wb);
        let turn = (0..m)
            .map(|i| wrap(zb[i].1 - za[i].1).abs())
            .fold(theta_max * (wb - wa), f64::max);
        let steps = ((turn / EVENT_PHASE_STEP).ceil() as usize).clamp(1, MAX_EVENT_SCAN);
        let from = wa;
        for j in 1..=steps {
            if evaluated >= MAX_EVENT_SCAN {
                break 'scan;
            }
            let (w, zw) = if j == steps {
                (wb, zb)
            } else {
                let w = from * (wb / from).powf(j as f64 / steps as f64);
                (w, ratios(w))
            };
            evaluated += 1;
            for i in 0..m {
                let ((z1, h1), (z2, h2)) = (za[i], zw[i]);
                let through_zero = (h1 < 0.0) != (h2 < 0.0) && h1.abs().max(h2.abs()) < FRAC_PI_2;
                if through_zero && z1.is_finite() && z2.is_finite() {
                    brackets.push((i, wa, w, h1, z1.norm().max(z2.norm())));
                }
            }
            (wa, za) = (w, zw);
        }
    }
    let top = brackets.iter().map(|x| x.4).fold(0.0, f64::max);
    let mut out = Vec::new();
    for &(i, a, b, ha, size) in &brackets {
        if size < EVENT_SOLVE_FRACTION * top {
            continue;
        }
        let w = root(|w| ratios(w)[i].1, a, b, ha, Midpoint::Geometric);
        let zw = ratios(w)[i].0;
        if zw.re > 0.0 && zw.is_finite() {
            out.push((w, zw.norm(), vertices[i]));
        }
    }
    out.sort_by(|x, y| x.0.total_cmp(&y.0));
    out
}
