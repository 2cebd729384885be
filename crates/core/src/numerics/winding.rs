//! The change of the argument of a continuous complex curve, and its winding number about 0.

use num_complex::Complex64;
use std::f64::consts::{FRAC_PI_4, TAU};

/// Subdivisions of one step of a curve at most (2^depth).
const MAX_DEPTH: u32 = 40;
/// Evaluations of the curve one winding number may spend at most (a few seconds): past it
/// the winding is unknown (None), never a search without end. A curve that turns by more
/// than pi/4 between most of 2^24 points is one no caller can read (a characteristic
/// quasi-polynomial on a contour 1e10 delay-radians long).
pub const MAX_EVALUATIONS: usize = 1 << 24;

/// The change of arg f from t0 to t1 (f0 = f(t0), f1 = f(t1)), each piece subdivided until it
/// turns by less than pi/4, at most [`MAX_DEPTH`] halvings deep, each evaluation counted in
/// `spent`; None where f is 0 or not finite at a point, or the subdivision or the evaluations
/// ([`MAX_EVALUATIONS`]) run out.
fn arg_change(
    f: &impl Fn(f64) -> Complex64,
    (t0, f0): (f64, Complex64),
    (t1, f1): (f64, Complex64),
    depth: u32,
    spent: &mut usize,
) -> Option<f64> {
    if f0.norm() == 0.0 || f1.norm() == 0.0 || !f0.is_finite() || !f1.is_finite() {
        return None;
    }
    let d = (f1 / f0).arg();
    if d.abs() < FRAC_PI_4 {
        return Some(d);
    }
    if depth >= MAX_DEPTH || *spent >= MAX_EVALUATIONS {
        return None;
    }
    *spent += 1;
    let tm = 0.5 * (t0 + t1);
    let fm = f(tm);
    Some(
        arg_change(f, (t0, f0), (tm, fm), depth + 1, spent)?
            + arg_change(f, (tm, fm), (t1, f1), depth + 1, spent)?,
    )
}

/// The turns of the closed curve f(t), t from 0 to `end`, about 0: the change of its argument
/// over `steps` equal steps (each subdivided by [`arg_change`], all of them within
/// [`MAX_EVALUATIONS`] evaluations) divided by 2 pi, when that is within 0.2 of a non-negative
/// integer; None otherwise.
pub fn winding_number(f: impl Fn(f64) -> Complex64, end: f64, steps: usize) -> Option<usize> {
    if steps > MAX_EVALUATIONS {
        return None;
    }
    let mut spent = steps;
    let mut total = 0.0;
    let (mut t0, mut f0) = (0.0, f(0.0));
    for i in 1..=steps {
        let t1 = end * i as f64 / steps as f64;
        let f1 = f(t1);
        total += arg_change(&f, (t0, f0), (t1, f1), 0, &mut spent)?;
        (t0, f0) = (t1, f1);
    }
    let turns = total / TAU;
    let rounded = turns.round();
    ((turns - rounded).abs() < 0.2 && rounded >= 0.0).then_some(rounded as usize)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_circle_winds_as_often_as_it_turns() {
        let circle = |k: f64| move |t: f64| Complex64::from_polar(1.0, k * TAU * t);
        assert_eq!(winding_number(circle(3.0), 1.0, 4), Some(3));
        assert_eq!(winding_number(circle(-1.0), 1.0, 16), None);
        // A curve about a point away from 0 does not wind about it.
        let off = |t: f64| Complex64::new(3.0, 0.0) + Complex64::from_polar(1.0, TAU * t);
        assert_eq!(winding_number(off, 1.0, 16), Some(0));
    }
}
