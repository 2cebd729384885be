//! Bisection, the one search every part of the program uses for a boundary on a line: a
//! frequency where a phase crosses a level, the gain crossover, the weight that covers l(w),
//! the point of a segment where a reach equals lambda, the servo's own lambda limit.
//!
//! [`boundary`] halves a bracket [inside, outside] of a predicate until the two ends are
//! neighbouring floats (or as close as the caller's tolerance asks), on an arithmetic or a
//! geometric midpoint (the latter for positive quantities spanning decades). [`root`] is the
//! sign-change form for a continuous function. Both only assume that the predicate (the
//! sign) holds at one end and not at the other; where it is not monotone between them they
//! still return a point where it changes.

/// How the midpoint of a bracket is taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Midpoint {
    /// (a + b) / 2.
    Arithmetic,
    /// sqrt(a b), for positive ends (frequencies, gains, time constants over decades).
    Geometric,
}

impl Midpoint {
    /// The midpoint of `a` and `b`.
    pub fn of(self, a: f64, b: f64) -> f64 {
        match self {
            Midpoint::Arithmetic => 0.5 * (a + b),
            Midpoint::Geometric => (a * b).sqrt(),
        }
    }
}

/// The most halvings: 2100 would take a double through its whole exponent range; a bracket of
/// finite floats closes to neighbours within about 64 arithmetic or 11 + 53 geometric ones.
const MAX_HALVINGS: usize = 2100;

/// Halves [`inside`, `outside`] (in either order on the line) while `holds` is true at
/// `inside` and false at `outside`, until the ends are adjacent floats or `close(inside,
/// outside)` says they are near enough. Returns the final (inside, outside). `holds` may fail;
/// the error is passed on.
pub fn boundary<E>(
    mut inside: f64,
    mut outside: f64,
    midpoint: Midpoint,
    close: impl Fn(f64, f64) -> bool,
    mut holds: impl FnMut(f64) -> Result<bool, E>,
) -> Result<(f64, f64), E> {
    for _ in 0..MAX_HALVINGS {
        if close(inside, outside) {
            break;
        }
        let m = midpoint.of(inside, outside);
        let (lo, hi) = (inside.min(outside), inside.max(outside));
        if !(m > lo && m < hi) {
            break;
        }
        if holds(m)? {
            inside = m;
        } else {
            outside = m;
        }
    }
    Ok((inside, outside))
}

/// [`boundary`] with a predicate that cannot fail.
pub fn boundary_of(
    inside: f64,
    outside: f64,
    midpoint: Midpoint,
    close: impl Fn(f64, f64) -> bool,
    mut holds: impl FnMut(f64) -> bool,
) -> (f64, f64) {
    let never: Result<_, std::convert::Infallible> =
        boundary(inside, outside, midpoint, close, |x| Ok(holds(x)));
    match never {
        Ok(ends) => ends,
        Err(e) => match e {},
    }
}

/// Never close: bisect to adjacent floats.
pub fn to_machine_precision(_: f64, _: f64) -> bool {
    false
}

/// A root of `f` between `a` and `b`, where f(a) and f(b) differ in sign (f(a) = `fa` given),
/// to machine precision: the end of the final bracket where |f| is smaller, or a midpoint
/// where f is exactly 0.
pub fn root(f: impl Fn(f64) -> f64, a: f64, b: f64, fa: f64, midpoint: Midpoint) -> f64 {
    let negative_at_a = fa < 0.0;
    let exact = std::cell::Cell::new(None);
    let (x, y) = boundary_of(
        a,
        b,
        midpoint,
        |_, _| exact.get().is_some(),
        |m| {
            let fm = f(m);
            if fm == 0.0 {
                exact.set(Some(m));
            }
            (fm < 0.0) == negative_at_a
        },
    );
    if let Some(m) = exact.get() {
        return m;
    }
    if f(x).abs() <= f(y).abs() { x } else { y }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_root_to_adjacent_floats_both_ways() {
        // sqrt 2 as the root of x^2 - 2, from either end.
        for (a, b) in [(1.0, 2.0), (2.0, 1.0)] {
            for m in [Midpoint::Arithmetic, Midpoint::Geometric] {
                let f = |x: f64| x * x - 2.0;
                let r = root(f, a, b, f(a), m);
                assert!(
                    (r - std::f64::consts::SQRT_2).abs() <= 2.0 * f64::EPSILON,
                    "{r}"
                );
            }
        }
        // An exact zero at a midpoint is returned as it is.
        assert_eq!(root(|x| x - 1.5, 1.0, 2.0, -0.5, Midpoint::Arithmetic), 1.5);
    }

    #[test]
    fn a_boundary_over_many_decades_and_a_tolerance() {
        // x > 1e-7 over [1e-12, 1e12], geometric: the ends close to a relative 1e-9.
        let (inside, outside) = boundary_of(
            1e12,
            1e-12,
            Midpoint::Geometric,
            |a, b| (a / b - 1.0).abs() < 1e-9,
            |x| x > 1e-7,
        );
        assert!(inside > 1e-7 && outside <= 1e-7 && inside / outside - 1.0 < 1e-9);
        // To machine precision: adjacent floats.
        let (i, o) = boundary_of(0.0, 1.0, Midpoint::Arithmetic, to_machine_precision, |x| {
            x < 0.3
        });
        assert!(i < 0.3 && o >= 0.3 && o - i <= f64::EPSILON);
    }

    #[test]
    fn an_error_of_the_predicate_is_passed_on() {
        let r: Result<_, &str> = boundary(
            0.0,
            1.0,
            Midpoint::Arithmetic,
            |_, _| false,
            |x| {
                if x > 0.6 { Err("stop") } else { Ok(true) }
            },
        );
        assert_eq!(r, Err("stop"));
    }
}
