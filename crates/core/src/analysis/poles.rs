//! Closed-loop poles of one member q = (K, tau, theta) under the IMC-PD c(s) = Kc (1 + Td s):
//! the roots of 1 + L(s, q) = 0, L = Kc K (1 + Td s) e^{-theta s} / (s (tau s + 1)) (Eqs. 1,
//! 18-20), that is of the quasi-polynomial
//!
//! f(s) = tau s^2 + s + Kc K (1 + Td s) e^{-theta s}
//!
//! (lambda K0 s (tau s + 1) + K (1 + tau0 s) e^{-theta s} divided by lambda K0). It is of
//! retarded type (the delay multiplies a lower degree than s^2), so only finitely many roots
//! lie to the right of any vertical line, and they are bounded in modulus there.
//!
//! * theta = 0: a quadratic, solved in closed form.
//! * theta > 0: Newton's method from starting points on the imaginary axis (the member's phase
//!   crossovers and gain crossover, and a frequency the caller knows, e.g. where its Nyquist
//!   curve crosses the critical point) and on the real axis. The rightmost root found is then
//!   checked by the argument principle ([`zeros_right_of`]): no zero may lie to its right.
//!
//! Assumptions: K, tau > 0, theta >= 0, Kc > 0, Td >= 0 (what the model accepts).

use crate::model::{ImcPd, PlantParams};
use num_complex::Complex64;

/// Newton iterations per start.
const NEWTON_ITERATIONS: usize = 100;
/// Subdivisions of one step of the argument's path at most (2^depth).
const MAX_ARG_DEPTH: u32 = 40;

/// The characteristic quasi-polynomial of one member's loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Characteristic {
    pub tau_s: f64,
    /// Kc K.
    pub gain: f64,
    pub td_s: f64,
    pub theta_s: f64,
}

impl Characteristic {
    pub fn new(q: &PlantParams, c: &ImcPd) -> Self {
        Self {
            tau_s: q.tau,
            gain: c.kc * q.k,
            td_s: c.td_s,
            theta_s: q.theta,
        }
    }

    /// f(s) and f'(s).
    pub fn eval(&self, s: Complex64) -> (Complex64, Complex64) {
        let e = (-self.theta_s * s).exp();
        let lead = (1.0 + self.td_s * s) * e;
        let f = self.tau_s * s * s + s + self.gain * lead;
        let df = 2.0 * self.tau_s * s
            + 1.0
            + self.gain * e * (self.td_s - self.theta_s * (1.0 + self.td_s * s));
        (f, df)
    }

    /// A radius beyond which f has no zero with Re s >= sigma: there tau |s|^2 exceeds
    /// |s| + Kc K e^{-theta sigma} (1 + Td |s|).
    fn zero_free_radius(&self, sigma: f64) -> f64 {
        let e = self.gain * (-self.theta_s * sigma).exp();
        let b = 1.0 + e * self.td_s;
        (b + (b * b + 4.0 * self.tau_s * e).sqrt()) / (2.0 * self.tau_s)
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

/// The rightmost root of the member's characteristic function; `omega_hint_rad_s`: a
/// frequency where a root is expected near the imaginary axis.
pub fn rightmost_pole(q: &PlantParams, c: &ImcPd, omega_hint_rad_s: Option<f64>) -> RightmostPole {
    let ch = Characteristic::new(q, c);
    if ch.theta_s == 0.0 {
        // tau s^2 + (1 + Kc K Td) s + Kc K = 0.
        let (a, b, k) = (ch.tau_s, 1.0 + ch.gain * ch.td_s, ch.gain);
        let disc = Complex64::new(b * b - 4.0 * a * k, 0.0).sqrt();
        let r1 = (-b + disc) / (2.0 * a);
        let r2 = (-b - disc) / (2.0 * a);
        let pole = if r1.re >= r2.re { r1 } else { r2 };
        return RightmostPole {
            pole: Complex64::new(pole.re, pole.im.abs()),
            verified: true,
        };
    }
    let mut starts: Vec<Complex64> = crate::analysis::frequency::phase_crossovers(q, c.td_s)
        .into_iter()
        .map(|w| Complex64::new(0.0, w))
        .collect();
    if let Some(w) = omega_hint_rad_s.filter(|w| w.is_finite() && *w > 0.0) {
        starts.push(Complex64::new(0.0, w));
    }
    if let Some(w) = gain_crossover(&ch) {
        starts.push(Complex64::new(0.0, w));
    }
    starts.extend([0.0, -1.0 / ch.tau_s].map(|x| Complex64::new(x, 0.0)));
    let mut best = best_root(&ch, &starts);
    for _ in 0..2 {
        let Some(p) = best else { break };
        let delta = 1e-7 * (1.0 + p.norm());
        match zeros_right_of(&ch, p.re + delta) {
            Some(0) => {
                return RightmostPole {
                    pole: Complex64::new(p.re, p.im.abs()),
                    verified: true,
                };
            }
            _ => {
                // Something lies further right: start from a grid over the zero-free radius.
                let sigma = p.re + delta;
                let r = ch.zero_free_radius(sigma) + sigma.abs();
                let more: Vec<Complex64> = (0..=64)
                    .flat_map(|i| {
                        let w = r * i as f64 / 64.0;
                        [0.25, 0.5, 1.0]
                            .map(|f| Complex64::new(sigma + f * r.min(1.0 / ch.theta_s), w))
                    })
                    .collect();
                if let Some(q) = best_root(&ch, &more)
                    && q.re > p.re
                {
                    best = Some(q);
                }
            }
        }
    }
    let pole = best.unwrap_or(Complex64::new(f64::NAN, f64::NAN));
    RightmostPole {
        pole: Complex64::new(pole.re, pole.im.abs()),
        verified: false,
    }
}

/// The rightmost of the roots Newton's method converges to from `starts`.
fn best_root(ch: &Characteristic, starts: &[Complex64]) -> Option<Complex64> {
    starts
        .iter()
        .filter_map(|&s0| newton(ch, s0))
        .max_by(|a, b| a.re.total_cmp(&b.re))
}

/// Newton's method from `s0`; the root if it converged (|f| tiny relative to its terms).
fn newton(ch: &Characteristic, mut s: Complex64) -> Option<Complex64> {
    for _ in 0..NEWTON_ITERATIONS {
        let (f, df) = ch.eval(s);
        if df.norm() == 0.0 || !f.is_finite() {
            return None;
        }
        let step = f / df;
        s -= step;
        if step.norm() <= 1e-14 * (1.0 + s.norm()) {
            break;
        }
    }
    let (f, _) = ch.eval(s);
    let scale = ch.tau_s * s.norm_sqr()
        + s.norm()
        + ch.gain * (1.0 + ch.td_s * s.norm()) * (-ch.theta_s * s.re).exp();
    (s.is_finite() && f.norm() <= 1e-9 * scale.max(1e-300)).then_some(s)
}

/// The member's gain crossover under the controller: the frequency where |L(jw, q)| = 1.
pub fn gain_crossover_rad_s(q: &PlantParams, c: &ImcPd) -> Option<f64> {
    gain_crossover(&Characteristic::new(q, c))
}

/// The frequency where |L(jw)| = 1 (|L| decreases in w for this loop), if it lies in a range
/// bisection can reach.
fn gain_crossover(ch: &Characteristic) -> Option<f64> {
    let mag = |w: f64| {
        let s = Complex64::new(0.0, w);
        (ch.gain * (1.0 + ch.td_s * s) / (s * (ch.tau_s * s + 1.0))).norm()
    };
    let (lo, hi) = (1e-12, 1e12);
    if !(mag(lo) > 1.0 && mag(hi) < 1.0) {
        return None;
    }
    let (lo, hi) = crate::bisection::boundary_of(
        lo,
        hi,
        crate::bisection::Midpoint::Geometric,
        |lo, hi| hi / lo < 1.0 + 1e-14,
        |w| mag(w) > 1.0,
    );
    Some((lo * hi).sqrt())
}

/// The number of zeros of f with Re s > `sigma`, by the argument principle on the boundary of
/// {Re s > sigma, |s - sigma| < R} with R beyond [`Characteristic::zero_free_radius`]; None
/// when the winding number does not come out an integer (a zero on the line itself).
pub fn zeros_right_of(ch: &Characteristic, sigma: f64) -> Option<usize> {
    let r = 2.0 * (ch.zero_free_radius(sigma) + sigma.abs()) + 1.0;
    let point = |t: f64| -> Complex64 {
        // t in [0, 1]: down the line from sigma + jR to sigma - jR; t in [1, 2]: the arc
        // from -pi/2 to pi/2 about sigma.
        if t <= 1.0 {
            Complex64::new(sigma, r * (1.0 - 2.0 * t))
        } else {
            let phi = -std::f64::consts::FRAC_PI_2 + (t - 1.0) * std::f64::consts::PI;
            Complex64::new(sigma, 0.0) + Complex64::from_polar(r, phi)
        }
    };
    let f = |t: f64| ch.eval(point(t)).0;
    // Steps fine enough for the delay's rotation e^{-j theta w} (2 pi per 2 pi/theta of w).
    let n = ((2.0 * r * ch.theta_s).ceil() as usize * 8).clamp(256, 2_000_000);
    let mut total = 0.0;
    let mut t0 = 0.0;
    let mut f0 = f(0.0);
    for i in 1..=2 * n {
        let t1 = i as f64 / n as f64;
        let f1 = f(t1);
        total += arg_change(&f, t0, f0, t1, f1, 0)?;
        t0 = t1;
        f0 = f1;
    }
    let turns = total / std::f64::consts::TAU;
    let rounded = turns.round();
    ((turns - rounded).abs() < 0.2 && rounded >= 0.0).then_some(rounded as usize)
}

/// The change of arg f from t0 to t1, subdividing until each piece turns by less than pi/4.
pub(crate) fn arg_change(
    f: &impl Fn(f64) -> Complex64,
    t0: f64,
    f0: Complex64,
    t1: f64,
    f1: Complex64,
    depth: u32,
) -> Option<f64> {
    if f0.norm() == 0.0 || f1.norm() == 0.0 || !f0.is_finite() || !f1.is_finite() {
        return None;
    }
    let d = (f1 / f0).arg();
    if d.abs() < std::f64::consts::FRAC_PI_4 {
        return Some(d);
    }
    if depth >= MAX_ARG_DEPTH {
        return None;
    }
    let tm = 0.5 * (t0 + t1);
    let fm = f(tm);
    Some(arg_change(f, t0, f0, tm, fm, depth + 1)? + arg_change(f, tm, fm, t1, f1, depth + 1)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_delay_free_member_has_the_quadratics_roots() {
        let q = PlantParams::new(2.6, 0.25, 0.0);
        let c = ImcPd::design(&q, 0.2).unwrap();
        // tau0 = tau: L = Kc K / s, one pole at -Kc K (the other cancels at -1/tau).
        let p = rightmost_pole(&q, &c, None);
        assert!(p.verified);
        assert!(
            (p.pole.re + 1.0 / 0.25).abs() < 1e-9 || (p.pole.re + c.kc * q.k).abs() < 1e-9,
            "{p:?}"
        );
    }

    #[test]
    fn the_argument_principle_counts_a_known_pair() {
        // A delay-free case with complex poles: tau s^2 + s + k = 0, roots -1/(2 tau) +- j...
        let ch = Characteristic {
            tau_s: 1.0,
            gain: 4.0,
            td_s: 0.0,
            theta_s: 0.0,
        };
        assert_eq!(zeros_right_of(&ch, -0.6), Some(2));
        assert_eq!(zeros_right_of(&ch, -0.4), Some(0));
    }
}
