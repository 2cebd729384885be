//! Any PD, PI or PID controller C(s) = Kp + Ki/s + Kd s/(Tf s + 1), and what the analysis needs
//! of it: its frequency response, the continuous phase of the loop it makes with a member, and
//! the member's closed-loop poles.
//!
//! # The controller
//! C(s) = N(s) / (s (Tf s + 1)) with N(s) = (Kp Tf + Kd) s^2 + (Kp + Ki Tf) s + Ki. The IMC-PD
//! of lambda (Eqs. 18-20) is the instance Kp = 1/(lambda K0), Kd = tau0/(lambda K0), Ki = 0,
//! Tf = 0 ([`Controller::imc_pd`]). A [`Controller`] is built only through [`Controller::new`]
//! (or the named forms), which checks:
//!
//! * every gain finite, 0 or within 1e-100 ..= 1e100 in magnitude, and Tf finite and >= 0 (a
//!   negative Tf puts the controller's own pole in the right half-plane);
//! * Kp and Ki not both 0: C would then be Kd s/(Tf s + 1), whose zero at s = 0 cancels the
//!   plant's integrator, and the closed loop keeps a pole at s = 0 for every gain.
//!
//! Signs are free (a negative gain is a controller too; the analysis finds it unstable).
//!
//! # The loop, proper and retarded
//! With a member p = K e^{-theta s}/(s (tau s + 1)) the loop is L = K N(s) e^{-theta s} /
//! (s^2 (tau s + 1)(Tf s + 1)) (with Ki = 0 one s cancels against N's root at 0). Its
//! characteristic quasi-polynomial is
//!
//! Delta(s) = s^2 (tau s + 1)(Tf s + 1) + K e^{-theta s} N(s)  (Ki != 0), or, divided by s,
//! Delta(s) = s (tau s + 1)(Tf s + 1) + K e^{-theta s} (Kp (Tf s + 1) + Kd s)  (Ki = 0).
//!
//! The delay term's degree is below the other's exactly when tau > 0 (Tf = 0 with Kd != 0 makes
//! C improper, but tau s + 1 keeps the loop strictly proper). A member with tau = 0 and Kd != 0,
//! Tf = 0 would make the loop biproper and the quasi-polynomial neutral (if K Kd >= 1, infinitely
//! many roots to the right): [`Controller::check_loop`] refuses that with its reason. The model
//! only accepts tau > 0, so a family read by the program never hits it; the check keeps the
//! assumption written down where the analysis relies on it. For a retarded quasi-polynomial only
//! finitely many roots lie right of any vertical line, roots cannot come from infinity into the
//! right half-plane as a parameter moves, and as the loop gain tends to 0 the delay's root
//! chains go to Re s = -infinity.
//!
//! # The continuous phase
//! j C(jw) = N(jw) / (w (1 + j w Tf)), so psi(w) = arg N(jw) - atan(w Tf), with arg N(jw) the sum
//! over N's roots z of arg(jw - z), each continuous in w unless z lies on the imaginary axis
//! (then L passes through 0 at |z| and its phase jumps by pi there: a crossing of the negative
//! real axis at x = 0, which no finite gain reaches). psi is fixed to the principal value of
//! arg(j C) at low frequency. The loop of member q then has the continuous phase
//! Phi(w, q) = psi(w) - pi - atan(w tau) - w theta, and |L| = K |N(jw)| / (w^2 |1 + j w Tf|
//! |1 + j w tau|).

use super::poles::{RightmostPole, arg_change};
use crate::model::{ImcPd, MAX_GAIN, MIN_GAIN, PlantParams, UncertainPlant};
use num_complex::Complex64;
use serde::{Deserialize, Serialize};
use std::f64::consts::{FRAC_PI_2, PI, TAU};

/// Which terms a controller has.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ControllerKind {
    /// Kp + Kd s/(Tf s + 1).
    Pd,
    /// Kp + Ki/s.
    Pi,
    /// Kp + Ki/s + Kd s/(Tf s + 1).
    Pid,
}

impl ControllerKind {
    pub fn name(self) -> &'static str {
        match self {
            ControllerKind::Pd => "pd",
            ControllerKind::Pi => "pi",
            ControllerKind::Pid => "pid",
        }
    }
}

/// Why a controller (or a loop it makes) is refused.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum ControllerError {
    #[error(
        "{name} = {v} must be a finite number, 0 or within 1e-100 ..= 1e100 in magnitude",
        v = Shown(*.value)
    )]
    BadGain { name: &'static str, value: f64 },
    #[error(
        "Tf = {v} s must be finite, >= 0 and at most 1e100 (a negative derivative filter time \
         constant puts the controller's pole in the right half-plane)",
        v = Shown(*.0)
    )]
    BadFilter(f64),
    #[error(
        "Kp and Ki are both 0: the controller's zero at s = 0 cancels the plant's integrator, so \
         the closed loop keeps a pole at s = 0 for every gain"
    )]
    CancelsIntegrator,
    #[error(
        "a {kind} controller has no {term} term: {name} = {v} must be 0",
        v = Shown(*.value)
    )]
    WrongKind {
        kind: &'static str,
        term: &'static str,
        name: &'static str,
        value: f64,
    },
    #[error(
        "the loop is not strictly proper: Kd = {v} with Tf = 0 and a member with tau = {tau_s} s \
         makes L biproper and the characteristic quasi-polynomial neutral (|L| -> K Kd as w -> \
         infinity); give a derivative filter Tf > 0",
        v = Shown(*.kd)
    )]
    NeutralLoop { kd: f64, tau_s: f64 },
    #[error("the gain factor g = {v} must be finite and > 0", v = Shown(*.0))]
    BadFactor(f64),
}

/// A number as an error message shows it: as written for everyday magnitudes, in exponent
/// form beyond them (1e300, not its 301 digits).
struct Shown(f64);

impl std::fmt::Display for Shown {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        let a = self.0.abs();
        if a == 0.0 || !a.is_finite() || (1e-4..1e7).contains(&a) {
            write!(f, "{}", self.0)
        } else {
            write!(f, "{:e}", self.0)
        }
    }
}

/// C(s) = Kp + Ki/s + Kd s/(Tf s + 1), checked (see the module docs). Its JSON is
/// `{"Kp": .., "Ki": .., "Kd": .., "Tf": ..}`, read back through [`Controller::new`] (a term
/// left out is 0).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "ControllerFields")]
pub struct Controller {
    #[serde(rename = "Kp")]
    kp: f64,
    #[serde(rename = "Ki")]
    ki: f64,
    #[serde(rename = "Kd")]
    kd: f64,
    #[serde(rename = "Tf")]
    tf_s: f64,
}

/// A gain `name` = `value` as a controller accepts it: finite, 0 or within
/// [`MIN_GAIN`] ..= [`MAX_GAIN`] in magnitude.
pub fn check_gain(name: &'static str, value: f64) -> Result<f64, ControllerError> {
    let a = value.abs();
    if value.is_finite() && (a == 0.0 || (MIN_GAIN..=MAX_GAIN).contains(&a)) {
        Ok(value)
    } else {
        Err(ControllerError::BadGain { name, value })
    }
}

/// A derivative filter time constant Tf as a controller accepts it: finite, >= 0 and at
/// most [`MAX_GAIN`] s.
pub fn check_filter(tf_s: f64) -> Result<f64, ControllerError> {
    if tf_s.is_finite() && (0.0..=MAX_GAIN).contains(&tf_s) {
        Ok(tf_s)
    } else {
        Err(ControllerError::BadFilter(tf_s))
    }
}

impl Controller {
    /// Kp + Ki/s + Kd s/(Tf s + 1), checked.
    pub fn new(kp: f64, ki: f64, kd: f64, tf_s: f64) -> Result<Self, ControllerError> {
        let kp = check_gain("Kp", kp)?;
        let ki = check_gain("Ki", ki)?;
        let kd = check_gain("Kd", kd)?;
        let tf_s = check_filter(tf_s)?;
        if kp == 0.0 && ki == 0.0 {
            return Err(ControllerError::CancelsIntegrator);
        }
        Ok(Self {
            kp,
            ki,
            kd,
            tf_s: if kd == 0.0 { 0.0 } else { tf_s },
        })
    }

    /// Kp + Kd s/(Tf s + 1).
    pub fn pd(kp: f64, kd: f64, tf_s: f64) -> Result<Self, ControllerError> {
        Self::new(kp, 0.0, kd, tf_s)
    }

    /// Kp + Ki/s.
    pub fn pi(kp: f64, ki: f64) -> Result<Self, ControllerError> {
        Self::new(kp, ki, 0.0, 0.0)
    }

    /// Kp + Ki/s + Kd s/(Tf s + 1).
    pub fn pid(kp: f64, ki: f64, kd: f64, tf_s: f64) -> Result<Self, ControllerError> {
        Self::new(kp, ki, kd, tf_s)
    }

    /// A controller of the given kind: a term the kind lacks must be 0 (the error names it).
    pub fn of_kind(
        kind: ControllerKind,
        kp: f64,
        ki: f64,
        kd: f64,
        tf_s: f64,
    ) -> Result<Self, ControllerError> {
        let wrong = |term, name, value| ControllerError::WrongKind {
            kind: kind.name(),
            term,
            name,
            value,
        };
        match kind {
            ControllerKind::Pd if ki != 0.0 => Err(wrong("integral", "Ki", ki)),
            ControllerKind::Pi if kd != 0.0 => Err(wrong("derivative", "Kd", kd)),
            ControllerKind::Pi if tf_s != 0.0 => Err(wrong("derivative filter", "Tf", tf_s)),
            _ => Self::new(kp, ki, kd, tf_s),
        }
    }

    /// The IMC-PD of Eqs. (18-20) as a PD: Kp = Kc, Kd = Kc Td, Tf = 0.
    pub fn imc_pd(c: &ImcPd) -> Self {
        Self {
            kp: c.kc,
            ki: 0.0,
            kd: c.kc * c.td_s,
            tf_s: 0.0,
        }
    }

    pub fn kp(&self) -> f64 {
        self.kp
    }
    pub fn ki(&self) -> f64 {
        self.ki
    }
    pub fn kd(&self) -> f64 {
        self.kd
    }
    pub fn tf_s(&self) -> f64 {
        self.tf_s
    }

    /// The terms it has: PD without Ki, PI without Kd, PID with both.
    pub fn kind(&self) -> ControllerKind {
        match (self.ki != 0.0, self.kd != 0.0) {
            (false, _) => ControllerKind::Pd,
            (true, false) => ControllerKind::Pi,
            (true, true) => ControllerKind::Pid,
        }
    }

    /// g C: every gain times `g` (> 0), Tf kept.
    pub fn scaled(&self, g: f64) -> Result<Self, ControllerError> {
        if !(g.is_finite() && g > 0.0) {
            return Err(ControllerError::BadFactor(g));
        }
        Self::new(self.kp * g, self.ki * g, self.kd * g, self.tf_s)
    }

    /// C(jw).
    pub fn freq_response(&self, omega_rad_s: f64) -> Complex64 {
        let jw = Complex64::new(0.0, omega_rad_s);
        self.kp + self.ki / jw + self.kd * jw / (1.0 + jw * self.tf_s)
    }

    /// The coefficients [n0, n1, n2] of N(s) = C(s) s (Tf s + 1).
    pub fn numerator(&self) -> [f64; 3] {
        [
            self.ki,
            self.kp + self.ki * self.tf_s,
            self.kp * self.tf_s + self.kd,
        ]
    }

    /// N(jw).
    fn numerator_at(&self, w: f64) -> Complex64 {
        let [n0, n1, n2] = self.numerator();
        Complex64::new(n0 - n2 * w * w, n1 * w)
    }

    /// arg of N's leading coefficient (0 or pi) and N's roots.
    fn numerator_roots(&self) -> (f64, Vec<Complex64>) {
        let [n0, n1, n2] = self.numerator();
        let sign = |v: f64| if v < 0.0 { PI } else { 0.0 };
        if n2 != 0.0 {
            let disc = n1 * n1 - 4.0 * n2 * n0;
            let roots = if disc >= 0.0 {
                let q = -0.5 * (n1 + n1.signum() * disc.sqrt());
                if q != 0.0 {
                    vec![Complex64::new(q / n2, 0.0), Complex64::new(n0 / q, 0.0)]
                } else {
                    vec![Complex64::new(0.0, 0.0); 2]
                }
            } else {
                let re = -n1 / (2.0 * n2);
                let im = (-disc).sqrt() / (2.0 * n2.abs());
                vec![Complex64::new(re, im), Complex64::new(re, -im)]
            };
            (sign(n2), roots)
        } else if n1 != 0.0 {
            (sign(n1), vec![Complex64::new(-n0 / n1, 0.0)])
        } else {
            (sign(n0), Vec::new())
        }
    }

    /// Refuses a loop that would not be strictly proper (see the module docs).
    pub fn check_loop(&self, plant: &UncertainPlant) -> Result<(), ControllerError> {
        let tau_lo = plant.param_box.tau.lo.min(plant.nominal.tau);
        if self.kd != 0.0 && self.tf_s == 0.0 && (tau_lo.is_nan() || tau_lo <= 0.0) {
            return Err(ControllerError::NeutralLoop {
                kd: self.kd,
                tau_s: tau_lo,
            });
        }
        Ok(())
    }

    /// The controller's slowest and fastest time scales (s): Tf, |Kp/Ki|, |Kd/Kp| and 1/|z|
    /// of N's nonzero roots z; empty where there are none.
    pub fn time_scales_s(&self) -> Vec<f64> {
        let mut out = Vec::new();
        if self.tf_s > 0.0 {
            out.push(self.tf_s);
        }
        if self.ki != 0.0 && self.kp != 0.0 {
            out.push((self.kp / self.ki).abs());
        }
        if self.kp != 0.0 && self.kd != 0.0 {
            out.push((self.kd / self.kp).abs());
        }
        for z in self.numerator_roots().1 {
            if z.norm() > 0.0 {
                out.push(1.0 / z.norm());
            }
        }
        out.retain(|t| t.is_finite() && *t > 0.0);
        out
    }

    /// An upper bound of |C(jw)| that does not increase with w once divided by w:
    /// (|Kp| + |Ki|/w + |Kd| w / |1 + j w Tf|).
    pub fn magnitude_bound(&self, omega_rad_s: f64) -> f64 {
        let w = omega_rad_s;
        self.kp.abs() + self.ki.abs() / w + self.kd.abs() * w / (w * self.tf_s).hypot(1.0)
    }
}

/// The continuous phase psi(w) of j C(jw) (module docs), from N's roots.
#[derive(Debug, Clone)]
pub struct LoopPhase {
    /// arg of N's leading coefficient (0 or pi), plus the 2 pi offset that makes psi the
    /// principal value at low frequency.
    offset: f64,
    roots: Vec<Complex64>,
    tf_s: f64,
}

/// arg(jw - z), continuous in w for Re z != 0.
fn root_arg(z: Complex64, w: f64) -> f64 {
    let (x, y) = (-z.re, w - z.im);
    if x > 0.0 {
        (y / x).atan()
    } else if x < 0.0 {
        PI - (y / -x).atan()
    } else if y > 0.0 {
        FRAC_PI_2
    } else if y < 0.0 {
        -FRAC_PI_2
    } else {
        0.0
    }
}

impl LoopPhase {
    pub fn new(c: &Controller) -> Self {
        let (lead, roots) = c.numerator_roots();
        let mut phase = Self {
            offset: lead,
            roots,
            tf_s: c.tf_s,
        };
        // Fix the 2 pi offset at a frequency below every time scale of the controller.
        let slow = c
            .time_scales_s()
            .into_iter()
            .fold(1e-300_f64, f64::max)
            .max(1e-300);
        let w_ref = 1e-6 / slow;
        let w_ref = if w_ref.is_finite() { w_ref } else { 1e-6 };
        let principal = (c.numerator_at(w_ref) / Complex64::new(1.0, w_ref * c.tf_s)).arg();
        let raw = phase.psi(w_ref);
        phase.offset -= TAU * ((raw - principal) / TAU).round();
        phase
    }

    /// psi(w) = arg N(jw) - atan(w Tf), continuous in w.
    pub fn psi(&self, omega_rad_s: f64) -> f64 {
        let w = omega_rad_s;
        self.offset + self.roots.iter().map(|&z| root_arg(z, w)).sum::<f64>()
            - (w * self.tf_s).atan()
    }

    /// dpsi/dw.
    pub fn psi_slope(&self, omega_rad_s: f64) -> f64 {
        let w = omega_rad_s;
        let mut d = -self.tf_s / (1.0 + (w * self.tf_s).powi(2));
        for z in &self.roots {
            let den = z.re * z.re + (w - z.im).powi(2);
            if den > 0.0 {
                d += -z.re / den;
            }
        }
        d
    }

    /// A frequency above which dpsi/dw < `slope` > 0 for every w: each root adds at most
    /// |Re z| / (w - |z|)^2 beyond |z|.
    pub fn slope_below_from(&self, slope: f64) -> f64 {
        let n = self.roots.len().max(1) as f64;
        self.roots
            .iter()
            .map(|z| z.norm() + (n * z.re.abs() / slope).sqrt() * 1.0001)
            .fold(0.0, f64::max)
    }

    /// N's roots (the controller's zeros, and 0 for a controller without Ki).
    pub fn roots(&self) -> &[Complex64] {
        &self.roots
    }
}

/// The loop's continuous phase h(w; q) + pi = psi(w) - atan(w tau) - w theta: a member's loop
/// crosses the negative real axis where h = -2 pi k, k an integer.
pub fn phase_residual(phase: &LoopPhase, q: &PlantParams, omega_rad_s: f64) -> f64 {
    let w = omega_rad_s;
    phase.psi(w) - (w * q.tau).atan() - w * q.theta
}

/// |L(jw, q)| = K |N(jw)| / (w^2 |1 + j w Tf| |1 + j w tau|).
pub fn loop_magnitude(c: &Controller, q: &PlantParams, omega_rad_s: f64) -> f64 {
    q.k * plant_free_magnitude(c, omega_rad_s) / (omega_rad_s * q.tau).hypot(1.0)
}

/// The frequencies in [`lo`, `hi`] where member `q`'s |L(jw, q)| crosses 1 (its gain
/// crossovers), ascending: the sign changes of |L| - 1 on a geometric scan of `per_decade`
/// points a decade, each a root to machine precision ([`crate::bisection::root`]). |L| need
/// not fall monotonically (a PID's lead may lift it again), so every change the scan sees
/// counts; two crossings closer than the scan's step are missed.
pub fn gain_crossovers_rad_s(
    c: &Controller,
    q: &PlantParams,
    [lo, hi]: [f64; 2],
    per_decade: f64,
) -> Vec<f64> {
    let excess = |w: f64| loop_magnitude(c, q, w) - 1.0;
    let grid = super::gain_ray::log_grid(lo, hi, per_decade);
    let mut out = Vec::new();
    let mut prev = (grid[0], excess(grid[0]));
    for &w in &grid[1..] {
        let v = excess(w);
        if (prev.1 > 0.0) != (v > 0.0) {
            let m = crate::bisection::Midpoint::Geometric;
            out.push(crate::bisection::root(excess, prev.0, w, prev.1, m));
        }
        prev = (w, v);
    }
    out
}

/// |G(jw)| = |C(jw)| / w = |N(jw)| / (w^2 |1 + j w Tf|).
pub fn plant_free_magnitude(c: &Controller, omega_rad_s: f64) -> f64 {
    let w = omega_rad_s;
    c.numerator_at(w).norm() / (w * w * (w * c.tf_s).hypot(1.0))
}

/// L(jw, q) = C(jw) p(jw, q).
pub fn loop_response(c: &Controller, q: &PlantParams, omega_rad_s: f64) -> Complex64 {
    c.freq_response(omega_rad_s) * q.freq_response(omega_rad_s)
}

/// The characteristic quasi-polynomial Delta(s) = D(s) + K e^{-theta s} M(s) of one member's
/// loop (module docs), D and M as coefficients in ascending powers.
#[derive(Debug, Clone, PartialEq)]
pub struct Characteristic {
    d: Vec<f64>,
    m: Vec<f64>,
    k: f64,
    theta_s: f64,
}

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
        let lag = poly_mul(&[1.0, q.tau], &[1.0, c.tf_s]);
        let (d, m) = if c.ki != 0.0 {
            let [n0, n1, n2] = c.numerator();
            (poly_mul(&[0.0, 0.0, 1.0], &lag), vec![n0, n1, n2])
        } else {
            (
                poly_mul(&[0.0, 1.0], &lag),
                vec![c.kp, c.kp * c.tf_s + c.kd],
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
            k: q.k,
            theta_s: q.theta,
        }
    }

    /// Delta(s) and Delta'(s).
    pub fn eval(&self, s: Complex64) -> (Complex64, Complex64) {
        let (d, dd) = poly(&self.d, s);
        let (m, dm) = poly(&self.m, s);
        let e = self.k * (-self.theta_s * s).exp();
        (d + e * m, dd + e * (dm - self.theta_s * m))
    }

    /// A size of the terms of Delta at s, for a relative residual.
    fn scale(&self, s: Complex64) -> f64 {
        let r = s.norm();
        let sum = |c: &[f64]| c.iter().rev().fold(0.0, |acc, a| acc * r + a.abs());
        sum(&self.d) + self.k * (-self.theta_s * s.re).exp() * sum(&self.m)
    }

    /// A radius beyond which Delta has no zero with Re s >= sigma: there the leading term of D
    /// exceeds the rest of D and the delay term.
    pub fn zero_free_radius(&self, sigma: f64) -> f64 {
        let n = self.d.len() - 1;
        let lead = self.d[n].abs();
        let e = self.k * (-self.theta_s * sigma.min(0.0)).exp().max(1.0);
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
        let mut r: f64 = 1.0;
        for _ in 0..4000 {
            if lead * r.powi(n as i32) > rest(r) {
                return r;
            }
            r *= 1.5;
        }
        r
    }
}

/// Newton from `s0`; the root if it converged (residual tiny relative to the terms).
fn newton(ch: &Characteristic, mut s: Complex64) -> Option<Complex64> {
    for _ in 0..100 {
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
    (s.is_finite() && f.norm() <= 1e-9 * ch.scale(s).max(1e-300)).then_some(s)
}

/// The number of zeros of Delta with Re s > sigma (argument principle on a half-disc beyond
/// the zero-free radius); None where the count does not come out an integer.
pub fn zeros_right_of(ch: &Characteristic, sigma: f64) -> Option<usize> {
    let r = 2.0 * (ch.zero_free_radius(sigma) + sigma.abs()) + 1.0;
    let point = |t: f64| -> Complex64 {
        if t <= 1.0 {
            Complex64::new(sigma, r * (1.0 - 2.0 * t))
        } else {
            let phi = -FRAC_PI_2 + (t - 1.0) * PI;
            Complex64::new(sigma, 0.0) + Complex64::from_polar(r, phi)
        }
    };
    let f = |t: f64| ch.eval(point(t)).0;
    // In floating point before the cast: a huge or infinite radius must not overflow.
    let n = ((2.0 * r * ch.theta_s).ceil() * 8.0).clamp(256.0, 2_000_000.0) as usize;
    let mut total = 0.0;
    let (mut t0, mut f0) = (0.0, f(0.0));
    for i in 1..=2 * n {
        let t1 = i as f64 / n as f64;
        let f1 = f(t1);
        total += arg_change(&f, t0, f0, t1, f1, 0)?;
        (t0, f0) = (t1, f1);
    }
    let turns = total / TAU;
    let rounded = turns.round();
    ((turns - rounded).abs() < 0.2 && rounded >= 0.0).then_some(rounded as usize)
}

/// The rightmost closed-loop pole of member `q` under `c`; `omega_hints_rad_s`: frequencies
/// where a root is expected near the imaginary axis (the loop's crossings of the negative
/// real axis). Newton from the hints, the real axis and a grid, checked by the argument
/// principle.
pub fn rightmost_pole(c: &Controller, q: &PlantParams, omega_hints_rad_s: &[f64]) -> RightmostPole {
    let ch = Characteristic::new(c, q);
    let mut starts: Vec<Complex64> = omega_hints_rad_s
        .iter()
        .filter(|w| w.is_finite() && **w > 0.0)
        .map(|&w| Complex64::new(0.0, w))
        .collect();
    starts.extend([0.0, -1.0 / q.tau, 1e-3].map(|x| Complex64::new(x, 0.0)));
    let r = ch.zero_free_radius(0.0);
    for i in 1..=48 {
        let w = r * i as f64 / 48.0;
        starts.push(Complex64::new(0.0, w));
        starts.push(Complex64::new(0.1 * r, w));
    }
    let best = |starts: &[Complex64]| {
        starts
            .iter()
            .filter_map(|&s0| newton(&ch, s0))
            .max_by(|a, b| a.re.total_cmp(&b.re))
    };
    let mut found = best(&starts);
    for _ in 0..3 {
        let Some(p) = found else { break };
        let sigma = p.re + 1e-7 * (1.0 + p.norm());
        if zeros_right_of(&ch, sigma) == Some(0) {
            return RightmostPole {
                pole: Complex64::new(p.re, p.im.abs()),
                verified: true,
            };
        }
        let r = ch.zero_free_radius(sigma) + sigma.abs();
        let more: Vec<Complex64> = (0..=96)
            .flat_map(|i| {
                let w = r * i as f64 / 96.0;
                [0.1, 0.3, 0.6, 1.0].map(|f| Complex64::new(sigma + f * r, w))
            })
            .collect();
        match best(&more) {
            Some(q) if q.re > p.re => found = Some(q),
            _ => break,
        }
    }
    let pole = found.unwrap_or(Complex64::new(f64::NAN, f64::NAN));
    RightmostPole {
        pole: Complex64::new(pole.re, pole.im.abs()),
        verified: false,
    }
}

/// A controller's JSON before it is checked.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ControllerFields {
    #[serde(rename = "Kp")]
    kp: f64,
    #[serde(rename = "Ki", default)]
    ki: f64,
    #[serde(rename = "Kd", default)]
    kd: f64,
    #[serde(rename = "Tf", default)]
    tf_s: f64,
}

impl TryFrom<ControllerFields> for Controller {
    type Error = ControllerError;
    fn try_from(f: ControllerFields) -> Result<Self, ControllerError> {
        Controller::new(f.kp, f.ki, f.kd, f.tf_s)
    }
}

/// Its kind and gains: `PD Kp = 1.4496, Ki = 0 1/s, Kd = 0.3728 s, Tf = 0 s`, each number
/// with the formatter's precision where one is given (`{:.4}`), else as Rust writes it.
impl std::fmt::Display for Controller {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        let kind = self.kind().name().to_uppercase();
        let [kp, ki, kd, tf] = [self.kp, self.ki, self.kd, self.tf_s];
        match f.precision() {
            Some(p) => write!(
                f,
                "{kind} Kp = {kp:.p$}, Ki = {ki:.p$} 1/s, Kd = {kd:.p$} s, Tf = {tf:.p$} s"
            ),
            None => write!(
                f,
                "{kind} Kp = {kp}, Ki = {ki} 1/s, Kd = {kd} s, Tf = {tf} s"
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_phase_is_continuous_and_matches_the_response() {
        for c in [
            Controller::pd(1.4, 0.37, 0.0).unwrap(),
            Controller::pi(2.0, 3.0).unwrap(),
            Controller::pid(1.0, 0.4, 0.3, 0.01).unwrap(),
            Controller::pid(-1.0, 0.4, -0.3, 0.02).unwrap(),
            Controller::pid(0.01, 4.0, 1.0, 0.0).unwrap(),
        ] {
            let phase = LoopPhase::new(&c);
            let mut prev = phase.psi(1e-4);
            for i in 1..4000 {
                let w = 1e-4 * 10f64.powf(i as f64 / 500.0);
                let psi = phase.psi(w);
                let jc = Complex64::new(0.0, 1.0) * c.freq_response(w);
                let d = (psi - jc.arg()).rem_euclid(TAU);
                assert!(d.min(TAU - d) < 1e-9, "{c:?} at {w}: {psi} vs {}", jc.arg());
                // A lightly damped zero turns the phase by up to pi quickly; a 2 pi jump is a
                // wrapping error.
                assert!((psi - prev).abs() < 3.0, "{c:?} jumps at {w}");
                prev = psi;
            }
        }
    }

    #[test]
    fn a_controller_is_checked() {
        assert_eq!(
            Controller::pd(0.0, 1.0, 0.0),
            Err(ControllerError::CancelsIntegrator)
        );
        assert!(matches!(
            Controller::pd(1.0, f64::NAN, 0.0),
            Err(ControllerError::BadGain { name: "Kd", .. })
        ));
        assert!(matches!(
            Controller::pd(1.0, 1.0, -0.1),
            Err(ControllerError::BadFilter(_))
        ));
        assert!(matches!(
            Controller::of_kind(ControllerKind::Pd, 1.0, 1.0, 0.0, 0.0),
            Err(ControllerError::WrongKind { name: "Ki", .. })
        ));
    }

    #[test]
    fn a_refused_number_reads_short_at_any_magnitude() {
        let e = Controller::pd(1.0, 1e300, 0.0).unwrap_err().to_string();
        assert!(e.starts_with("Kd = 1e300 must be"), "{e}");
        let e = Controller::pd(1.0, -3e-120, 0.0).unwrap_err().to_string();
        assert!(e.starts_with("Kd = -3e-120 must be"), "{e}");
        let e = Controller::pd(1.0, f64::NAN, 0.0).unwrap_err().to_string();
        assert!(e.starts_with("Kd = NaN must be"), "{e}");
        let e = Controller::pd(1.0, 0.5, -0.25).unwrap_err().to_string();
        assert!(e.starts_with("Tf = -0.25 s must be"), "{e}");
        assert!(e.len() < 200, "{e}");
    }
}
