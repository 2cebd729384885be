//! Any PD, PI or PID controller C(s) = Kp + Ki/s + Kd s/(Tf s + 1): its checks, its numerator
//! and its frequency response.
//!
//! # The controller
//! C(s) = N(s) / (s (Tf s + 1)) with N(s) = (Kp Tf + Kd) s^2 + (Kp + Ki Tf) s + Ki. The IMC-PD
//! of lambda (Eqs. 18-20) is the instance Kp = 1/(lambda K0), Kd = tau0/(lambda K0), Ki = 0,
//! Tf = 0 ([`Controller::imc_pd`]). A [`Controller`] is built only through [`Controller::new`]
//! (or the named forms), which checks:
//!
//! * every gain finite and >= 0: 0 or within 1e-100 ..= 1e100, and Tf finite and >= 0 (a
//!   negative Tf puts the controller's own pole in the right half-plane);
//! * Kp and Ki not both 0: C would then be Kd s/(Tf s + 1), whose zero at s = 0 cancels the
//!   plant's integrator, and the closed loop keeps a pole at s = 0 for every gain.
//!
//! A gain of 0 removes its term (Kd = 0: a PD is a P; Kp = 0 with Ki > 0: an integral
//! controller, which the plant's own integrator makes unstable for every Ki). A negative gain
//! is refused: the family's gains K are positive, so a negative Kp, Ki or Kd does not tune the
//! loop but reverses its action, which is the loop's own setting (direct or reverse acting),
//! not the sign of a gain.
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

use super::{ImcPd, MAX_GAIN, MIN_GAIN, UncertainPlant};
use num_complex::Complex64;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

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
        "{name} = {v} must be a finite number, 0 or within 1e-100 ..= 1e100",
        v = Shown(*.value)
    )]
    BadGain { name: &'static str, value: f64 },
    #[error(
        "{name} = {v} must be >= 0: a negative gain reverses the loop's action (direct or \
         reverse acting is a setting of the loop, not the sign of a gain)",
        v = Shown(*.value)
    )]
    NegativeGain { name: &'static str, value: f64 },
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

/// A gain `name` = `value` as a controller accepts it: 0 or within [`MIN_GAIN`] ..=
/// [`MAX_GAIN`]; a negative gain is refused with its own reason (the module docs).
pub fn check_gain(name: &'static str, value: f64) -> Result<f64, ControllerError> {
    if value == 0.0 || (MIN_GAIN..=MAX_GAIN).contains(&value) {
        // -0.0 is 0: stored as +0.0 so that its sign never shows.
        Ok(value + 0.0)
    } else if value < 0.0 && value.is_finite() {
        Err(ControllerError::NegativeGain { name, value })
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
    pub fn numerator_at(&self, w: f64) -> Complex64 {
        let [n0, n1, n2] = self.numerator();
        Complex64::new(n0 - n2 * w * w, n1 * w)
    }

    /// arg of N's leading coefficient (0 or pi) and N's roots.
    pub fn numerator_roots(&self) -> (f64, Vec<Complex64>) {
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
    fn gains_are_zero_or_positive() {
        for (kp, ki, kd, name) in [
            (-1.0, 0.0, 0.33, "Kp"),
            (1.0, -0.2, 0.0, "Ki"),
            (1.0, 0.2, -0.1, "Kd"),
            (1.0, 0.0, -1e-120, "Kd"),
        ] {
            let e = Controller::new(kp, ki, kd, 0.0).unwrap_err();
            assert_eq!(
                e,
                ControllerError::NegativeGain {
                    name,
                    value: [kp, ki, kd]
                        [["Kp", "Ki", "Kd"].iter().position(|n| *n == name).unwrap()]
                }
            );
            assert!(e.to_string().contains("must be >= 0"), "{e}");
        }
        // A zero gain removes its term; the controller keeps the others.
        let p = Controller::pd(2.0, 0.0, 0.0).unwrap();
        assert_eq!((p.kp(), p.kd(), p.kind()), (2.0, 0.0, ControllerKind::Pd));
        let i = Controller::pi(0.0, 0.2).unwrap();
        assert_eq!((i.kp(), i.ki(), i.kind()), (0.0, 0.2, ControllerKind::Pi));
        // -0 is 0, stored without its sign.
        let z = Controller::pd(1.0, -0.0, 0.0).unwrap();
        assert!(z.kd().is_sign_positive());
    }

    #[test]
    fn a_refused_number_reads_short_at_any_magnitude() {
        let e = Controller::pd(1.0, 1e300, 0.0).unwrap_err().to_string();
        assert!(e.starts_with("Kd = 1e300 must be"), "{e}");
        let e = Controller::pd(1.0, 3e-120, 0.0).unwrap_err().to_string();
        assert!(e.starts_with("Kd = 3e-120 must be"), "{e}");
        let e = Controller::pd(1.0, -3e-120, 0.0).unwrap_err().to_string();
        assert!(e.starts_with("Kd = -3e-120 must be >= 0"), "{e}");
        let e = Controller::pd(1.0, f64::NAN, 0.0).unwrap_err().to_string();
        assert!(e.starts_with("Kd = NaN must be"), "{e}");
        let e = Controller::pd(1.0, 0.5, -0.25).unwrap_err().to_string();
        assert!(e.starts_with("Tf = -0.25 s must be"), "{e}");
        assert!(e.len() < 200, "{e}");
    }
}
