//! Closed-loop poles of one member q = (K, tau, theta) under any controller C ([`Controller`]):
//! the roots of 1 + L(s, q) = 0, that is of the characteristic quasi-polynomial
//!
//! Delta(s) = D(s) + K e^{-theta s} M(s),
//!
//! D(s) = s^2 (tau s + 1)(Tf s + 1), M = N (C's numerator) where C has an integral term, and
//! D(s) = s (tau s + 1)(Tf s + 1), M(s) = Kp (Tf s + 1) + Kd s (one s cancelled) where it has
//! none ([`crate::model::controller`]'s module docs). The IMC-PD (Eqs. 18-20) is the instance Kp = Kc,
//! Kd = Kc Td, Ki = Tf = 0 ([`Controller::imc_pd`]): Delta(s) = tau s^2 + s + Kc K (1 + Td s)
//! e^{-theta s}. Delta is of retarded type for tau > 0 (the delay multiplies a lower degree than
//! D's), so only finitely many roots lie to the right of any vertical line, and they are
//! bounded in modulus there ([`Characteristic::zero_free_radius`]).
//!
//! * theta = 0 and Delta of degree 1 or 2: solved in closed form.
//! * Otherwise Newton's method ([`crate::numerics::newton`]) from the caller's frequencies on
//!   the imaginary axis (where the loop crosses the negative real axis, its gain crossover, a
//!   frequency where its Nyquist curve meets the critical point: [`imc_pd_hints`] for the
//!   IMC-PD) and from the real axis. The rightmost root found is checked by the argument
//!   principle ([`zeros_right_of`]): no zero may lie to its right. Where one does (or no start
//!   converged), Newton again from a grid near the imaginary axis over the zero-free radius,
//!   then from grids right of the best root so far, at most [`RIGHT_GRID_ROUNDS`] times; the
//!   pole is reported unverified if the count never confirms it.
//!
//! Assumptions: K, tau > 0, theta >= 0 (what the model accepts); C checked by
//! [`Controller::new`].

use super::frequency::phase_crossovers;
use crate::model::{Controller, ImcPd, PlantParams};
use crate::numerics::bisection::{Midpoint, boundary_of};
use crate::numerics::newton::complex_root;
use crate::numerics::winding::winding_number;
use num_complex::Complex64;
use std::f64::consts::{FRAC_PI_2, PI};

/// Rounds of Newton from a grid right of the best root so far, at most.
pub const RIGHT_GRID_ROUNDS: usize = 3;
/// Rows (frequencies) of the grid near the imaginary axis.
const AXIS_ROWS: usize = 48;
/// Rows of a grid right of a root.
const RIGHT_ROWS: usize = 96;

/// The characteristic quasi-polynomial Delta(s) = D(s) + K e^{-theta s} M(s) of one member's
/// loop (module docs), D and M as coefficients in ascending powers.
#[derive(Debug, Clone, PartialEq)]
pub struct Characteristic {
    d: Vec<f64>,
    m: Vec<f64>,
    k: f64,
    theta_s: f64,
}

/// p(s) and p'(s) of the polynomial with coefficients `c` (ascending powers).
fn poly(c: &[f64], s: Complex64) -> (Complex64, Complex64) {
    let mut p = Complex64::new(0.0, 0.0);
    let mut dp = Complex64::new(0.0, 0.0);
    for &a in c.iter().rev() {
        dp = dp * s + p;
        p = p * s + a;
    }
    (p, dp)
}

fn poly_mul(a: &[f64], b: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; a.len() + b.len() - 1];
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            out[i + j] += x * y;
        }
    }
    out
}

impl Characteristic {
    pub fn new(c: &Controller, q: &PlantParams) -> Self {
        let lag = poly_mul(&[1.0, q.tau()], &[1.0, c.tf_s()]);
        let (d, m) = if c.ki() != 0.0 {
            let [n0, n1, n2] = c.numerator();
            (poly_mul(&[0.0, 0.0, 1.0], &lag), vec![n0, n1, n2])
        } else {
            (
                poly_mul(&[0.0, 1.0], &lag),
                vec![c.kp(), c.kp() * c.tf_s() + c.kd()],
            )
        };
        // Tf = 0 leaves a zero leading coefficient: dropped, so that the zero-free radius
        // (which bounds by the leading term) is finite.
        let mut d = d;
        while d.len() > 1 && d.last() == Some(&0.0) {
            d.pop();
        }
        Self {
            d,
            m,
            k: q.k(),
            theta_s: q.theta(),
        }
    }

    /// Delta(s) and Delta'(s).
    pub fn eval(&self, s: Complex64) -> (Complex64, Complex64) {
        let (d, dd) = poly(&self.d, s);
        let (m, dm) = poly(&self.m, s);
        let e = self.k * (-self.theta_s * s).exp();
        (d + e * m, dd + e * (dm - self.theta_s * m))
    }

    /// Delta(s) alone (the same value as [`Characteristic::eval`]'s, without the derivative).
    pub fn value(&self, s: Complex64) -> Complex64 {
        let p = |c: &[f64]| {
            c.iter()
                .rev()
                .fold(Complex64::new(0.0, 0.0), |p, &a| p * s + a)
        };
        p(&self.d) + self.k * (-self.theta_s * s).exp() * p(&self.m)
    }

    /// A size of the terms of Delta at s, for a relative residual.
    fn scale(&self, s: Complex64) -> f64 {
        let r = s.norm();
        let sum = |c: &[f64]| c.iter().rev().fold(0.0, |acc, a| acc * r + a.abs());
        sum(&self.d) + self.k * (-self.theta_s * s.re).exp() * sum(&self.m)
    }

    /// A radius beyond which Delta has no zero with Re s >= sigma: there |e^{-theta s}| <=
    /// e^{-theta sigma}, and the leading term of D exceeds the rest of D and the delay term.
    /// lead r^n minus the other terms' bound has one positive root (one change of sign), beyond
    /// which the bound holds: the radius is grown by 1.5 from 1 until it does (at most 4000
    /// times), then brought down by bisection to within 1e-3 of that root.
    pub fn zero_free_radius(&self, sigma: f64) -> f64 {
        let n = self.d.len() - 1;
        let lead = self.d[n].abs();
        let e = self.k * (-self.theta_s * sigma).exp();
        let rest = |r: f64| {
            let mut t = 0.0;
            for (i, a) in self.d.iter().enumerate().take(n) {
                t += a.abs() * r.powi(i as i32);
            }
            for (i, a) in self.m.iter().enumerate() {
                t += e * a.abs() * r.powi(i as i32);
            }
            t
        };
        let holds = |r: f64| lead * r.powi(n as i32) > rest(r);
        let mut r: f64 = 1.0;
        let mut grown = 0;
        while !holds(r) && grown < 4000 {
            r *= 1.5;
            grown += 1;
        }
        if grown == 0 || !holds(r) {
            return r;
        }
        boundary_of(
            r,
            r / 1.5,
            Midpoint::Geometric,
            |a, b| a / b < 1.0 + 1e-3,
            holds,
        )
        .0
    }

    /// The roots of a delay-free Delta of degree 1 or 2 (a polynomial then), in closed form;
    /// None where Delta has a delay or a higher degree.
    fn delay_free_roots(&self) -> Option<Vec<Complex64>> {
        if self.theta_s != 0.0 {
            return None;
        }
        let mut p = vec![0.0; self.d.len().max(self.m.len())];
        for (i, a) in self.d.iter().enumerate() {
            p[i] += a;
        }
        for (i, a) in self.m.iter().enumerate() {
            p[i] += self.k * a;
        }
        while p.len() > 1 && p.last() == Some(&0.0) {
            p.pop();
        }
        match p[..] {
            [c, b] => Some(vec![Complex64::new(-c / b, 0.0)]),
            [c, b, a] => {
                let disc = Complex64::new(b * b - 4.0 * a * c, 0.0).sqrt();
                Some(vec![(-b + disc) / (2.0 * a), (-b - disc) / (2.0 * a)])
            }
            _ => None,
        }
    }

    /// Newton from `s0`; the root if it converged (residual tiny relative to the terms).
    fn newton(&self, s0: Complex64) -> Option<Complex64> {
        complex_root(|s| self.eval(s), |s| self.scale(s), s0)
    }

    /// The rightmost of the roots Newton's method converges to from `starts`.
    fn best_root(&self, starts: &[Complex64]) -> Option<Complex64> {
        starts
            .iter()
            .filter_map(|&s0| self.newton(s0))
            .max_by(|a, b| a.re.total_cmp(&b.re))
    }
}

/// The rightmost closed-loop pole and whether the argument principle confirmed that no pole
/// lies further right.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RightmostPole {
    /// The pole (of a complex pair, the one with Im >= 0).
    pub pole: Complex64,
    pub verified: bool,
}

impl RightmostPole {
    fn of(pole: Complex64, verified: bool) -> Self {
        Self {
            pole: Complex64::new(pole.re, pole.im.abs()),
            verified,
        }
    }
}

/// The number of zeros of Delta with Re s > `sigma`, by the argument principle on the boundary
/// of {Re s > sigma, |s - sigma| < R} with R beyond [`Characteristic::zero_free_radius`]; None
/// when the winding number does not come out an integer (a zero on the line itself).
pub fn zeros_right_of(ch: &Characteristic, sigma: f64) -> Option<usize> {
    let r = 2.0 * (ch.zero_free_radius(sigma) + sigma.abs()) + 1.0;
    let point = |t: f64| -> Complex64 {
        // t in [0, 1]: down the line from sigma + jR to sigma - jR; t in [1, 2]: the arc
        // from -pi/2 to pi/2 about sigma.
        if t <= 1.0 {
            Complex64::new(sigma, r * (1.0 - 2.0 * t))
        } else {
            let phi = -FRAC_PI_2 + (t - 1.0) * PI;
            Complex64::new(sigma, 0.0) + Complex64::from_polar(r, phi)
        }
    };
    // Steps fine enough for the delay's rotation e^{-j theta w} (2 pi per 2 pi/theta of w), in
    // floating point before the cast: a huge or infinite radius must not overflow.
    let n = ((2.0 * r * ch.theta_s).ceil() * 8.0).clamp(256.0, 2_000_000.0) as usize;
    winding_number(|t| ch.value(point(t)), 2.0, 2 * n)
}

/// The rightmost closed-loop pole of member `q` under `c` (module docs); `omega_hints_rad_s`:
/// frequencies where a root is expected near the imaginary axis.
pub fn rightmost_pole(c: &Controller, q: &PlantParams, omega_hints_rad_s: &[f64]) -> RightmostPole {
    let ch = Characteristic::new(c, q);
    if let Some(roots) = ch.delay_free_roots() {
        let pole = roots
            .into_iter()
            .max_by(|a, b| a.re.total_cmp(&b.re))
            .unwrap_or(Complex64::new(f64::NAN, f64::NAN));
        return RightmostPole::of(pole, true);
    }
    let mut starts: Vec<Complex64> = omega_hints_rad_s
        .iter()
        .filter(|w| w.is_finite() && **w > 0.0)
        .map(|&w| Complex64::new(0.0, w))
        .collect();
    starts.extend([0.0, -1.0 / q.tau(), 1e-3].map(|x| Complex64::new(x, 0.0)));
    let mut found = ch.best_root(&starts);
    let right_of = |p: Complex64| p.re + 1e-7 * (1.0 + p.norm());
    if let Some(p) = found
        && zeros_right_of(&ch, right_of(p)) == Some(0)
    {
        return RightmostPole::of(p, true);
    }
    // A zero lies further right, or no start converged: a grid near the imaginary axis over
    // the zero-free radius.
    let r = ch.zero_free_radius(0.0);
    let axis: Vec<Complex64> = (1..=AXIS_ROWS)
        .flat_map(|i| {
            let w = r * i as f64 / AXIS_ROWS as f64;
            [Complex64::new(0.0, w), Complex64::new(0.1 * r, w)]
        })
        .collect();
    let mut checked = found;
    match (found, ch.best_root(&axis)) {
        (Some(p), Some(g)) if g.re > p.re => found = Some(g),
        (None, g) => found = g,
        _ => {}
    }
    for _ in 0..RIGHT_GRID_ROUNDS {
        let Some(p) = found else { break };
        let sigma = right_of(p);
        if checked != found && zeros_right_of(&ch, sigma) == Some(0) {
            return RightmostPole::of(p, true);
        }
        checked = found;
        let r = ch.zero_free_radius(sigma) + sigma.abs();
        let more: Vec<Complex64> = (0..=RIGHT_ROWS)
            .flat_map(|i| {
                let w = r * i as f64 / RIGHT_ROWS as f64;
                [0.1, 0.3, 0.6, 1.0].map(|f| Complex64::new(sigma + f * r, w))
            })
            .collect();
        match ch.best_root(&more) {
            Some(g) if g.re > p.re => found = Some(g),
            _ => break,
        }
    }
    if let Some(p) = found
        && checked != found
        && zeros_right_of(&ch, right_of(p)) == Some(0)
    {
        return RightmostPole::of(p, true);
    }
    RightmostPole::of(found.unwrap_or(Complex64::new(f64::NAN, f64::NAN)), false)
}

/// Where the IMC-PD loop of member `q` has roots near the imaginary axis: its phase crossovers
/// ([`phase_crossovers`]), `omega_hint_rad_s` (e.g. where its Nyquist curve meets the critical
/// point) and its gain crossover ([`gain_crossover_rad_s`]), in that order.
pub fn imc_pd_hints(q: &PlantParams, c: &ImcPd, omega_hint_rad_s: Option<f64>) -> Vec<f64> {
    let mut hints = phase_crossovers(q, c.td_s());
    hints.extend(omega_hint_rad_s);
    hints.extend(gain_crossover_rad_s(q, c));
    hints
}

/// The member's gain crossover under the IMC-PD: the frequency where |L(jw, q)| = 1 (|L|
/// decreases in w for this loop), if it lies in [1e-12, 1e12] rad/s.
pub fn gain_crossover_rad_s(q: &PlantParams, c: &ImcPd) -> Option<f64> {
    let gain = c.kc() * q.k();
    let mag = |w: f64| {
        let s = Complex64::new(0.0, w);
        (gain * (1.0 + c.td_s() * s) / (s * (q.tau() * s + 1.0))).norm()
    };
    let (lo, hi) = (1e-12, 1e12);
    if !(mag(lo) > 1.0 && mag(hi) < 1.0) {
        return None;
    }
    let (lo, hi) = boundary_of(
        lo,
        hi,
        Midpoint::Geometric,
        |lo, hi| hi / lo < 1.0 + 1e-14,
        |w| mag(w) > 1.0,
    );
    Some((lo * hi).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_delay_free_member_has_the_quadratics_roots() {
        let q = PlantParams::new(2.6, 0.25, 0.0).unwrap();
        let c = ImcPd::design(&q, 0.2).unwrap();
        // tau0 = tau: L = Kc K / s, one pole at -Kc K (the other cancels at -1/tau).
        let p = rightmost_pole(&Controller::imc_pd(&c), &q, &imc_pd_hints(&q, &c, None));
        assert!(p.verified);
        assert!(
            (p.pole.re + 1.0 / 0.25).abs() < 1e-9 || (p.pole.re + c.kc() * q.k()).abs() < 1e-9,
            "{p:?}"
        );
    }

    #[test]
    fn the_argument_principle_counts_a_known_pair() {
        // A delay-free case with complex poles: tau s^2 + s + k = 0, roots -1/(2 tau) +- j...
        let c = Controller::pd(4.0, 0.0, 0.0).unwrap();
        let ch = Characteristic::new(&c, &PlantParams::new(1.0, 1.0, 0.0).unwrap());
        assert_eq!(zeros_right_of(&ch, -0.6), Some(2));
        assert_eq!(zeros_right_of(&ch, -0.4), Some(0));
    }
}
