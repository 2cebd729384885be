//! The planes of gains and the directions of their rays.
//!
//! * PD: points (Kp, Kd) of C = Kp + Kd s/(Tf s + 1);
//! * PI: points (Kp, Ki) of C = Kp + Ki/s;
//! * PID: points (Kp, Kd) of C = Kp + Ki/s + Kd s/(Tf s + 1) at a fixed Ki.
//!
//! Every ray starts at the plane's origin: the point g d (g > 0) of ray d is the controller
//! [`Plane::controller_at`]. A controller's gains are >= 0, so the plane is its first quadrant.
//! The N directions are spread evenly in angle over it, in the plane scaled by
//! [`Plane::axis_scale`] (Kd in units of tau0, Ki in units of 1/(tau0 + theta0)), from the Kp
//! axis (angle 0: a P controller, or the PID plane's PI) to the other axis (pi/2) where its
//! points are controllers: angles (pi/2) i/(N - 1). On the PD plane (and the PID plane at
//! Ki = 0) the Kd axis is not: the controller refuses Kp = Ki = 0 (the closed loop keeps a pole
//! at s = 0, which makes that axis a boundary of every region), and the angles are
//! (pi/2) i/N. [`RegionRay::direction`] is the ray's unit vector in the plane's own axes.
//!

use super::RegionError;
use crate::model::{Controller, ControllerError, ControllerKind, UncertainPlant};
use num_complex::Complex64;
use serde::{Deserialize, Serialize};
use std::f64::consts::FRAC_PI_2;

/// A plane of controllers: the kind of its points (PD: (Kp, Kd); PI: (Kp, Ki); PID: (Kp, Kd)
/// at the fixed `ki`), and the derivative filter Tf (s) of its points.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Plane {
    pub kind: ControllerKind,
    /// The PID plane's fixed Ki (1/s); 0 on the PD and PI planes.
    pub ki: f64,
    pub tf_s: f64,
}

impl Plane {
    pub fn pd(tf_s: f64) -> Self {
        Self {
            kind: ControllerKind::Pd,
            ki: 0.0,
            tf_s,
        }
    }
    pub fn pi() -> Self {
        Self {
            kind: ControllerKind::Pi,
            ki: 0.0,
            tf_s: 0.0,
        }
    }
    pub fn pid(ki: f64, tf_s: f64) -> Self {
        Self {
            kind: ControllerKind::Pid,
            ki,
            tf_s,
        }
    }

    /// The names of the axes: ["Kp", "Kd"] or ["Kp", "Ki"].
    pub fn axes(&self) -> [&'static str; 2] {
        match self.kind {
            ControllerKind::Pi => ["Kp", "Ki"],
            _ => ["Kp", "Kd"],
        }
    }

    /// Checks Ki and Tf.
    pub fn check(&self) -> Result<(), RegionError> {
        if !(self.tf_s.is_finite() && (0.0..=1e100).contains(&self.tf_s)) {
            return Err(RegionError::BadFilter(self.tf_s));
        }
        match self.kind {
            ControllerKind::Pi if self.tf_s != 0.0 => {
                Err(RegionError::FilterWithoutDerivative(self.tf_s))
            }
            ControllerKind::Pid => match crate::model::controller::check_gain("Ki", self.ki) {
                Ok(_) => Ok(()),
                Err(ControllerError::NegativeGain { value, .. }) => {
                    Err(RegionError::NegativeKi(value))
                }
                Err(_) => Err(RegionError::BadKi(self.ki)),
            },
            _ => Ok(()),
        }
    }

    /// The controller at `point` of the plane.
    pub fn controller_at(&self, point: [f64; 2]) -> Result<Controller, ControllerError> {
        let [a, b] = point;
        match self.kind {
            ControllerKind::Pd => Controller::pd(a, b, self.tf_s),
            ControllerKind::Pi => Controller::pi(a, b),
            ControllerKind::Pid => Controller::pid(a, self.ki, b, self.tf_s),
        }
    }

    /// Whether the controller at g d is g times the controller at d (PD, PI, PID with Ki = 0).
    pub fn scales_from_origin(&self) -> bool {
        !(self.kind == ControllerKind::Pid && self.ki != 0.0)
    }

    /// The scales of the axes the rays' angles are spread in: [1, tau0] on a (Kp, Kd) plane,
    /// [1, 1/(tau0 + theta0)] on the PI plane.
    pub fn axis_scale(&self, plant: &UncertainPlant) -> [f64; 2] {
        let n = &plant.nominal();
        match self.kind {
            ControllerKind::Pi => [1.0, 1.0 / (n.tau() + n.theta())],
            _ => [1.0, n.tau()],
        }
    }

    /// Whether the plane's second axis (Kp = 0) holds controllers: the PI plane's Ki axis and
    /// the PID plane's Kd axis at Ki != 0; not the PD plane's Kd axis (Kp = Ki = 0).
    pub fn second_axis_is_controllers(&self) -> bool {
        self.kind == ControllerKind::Pi || (self.kind == ControllerKind::Pid && self.ki != 0.0)
    }

    /// The unit direction (in the plane's axes) of ray `i` of `rays` (module docs).
    pub fn direction(&self, plant: &UncertainPlant, i: usize, rays: usize) -> [f64; 2] {
        let steps = if self.second_axis_is_controllers() {
            rays.saturating_sub(1)
        } else {
            rays
        };
        if i == 0 {
            return [1.0, 0.0];
        }
        if i == steps {
            return [0.0, 1.0];
        }
        let phi = FRAC_PI_2 * i as f64 / steps.max(1) as f64;
        let [sx, sy] = self.axis_scale(plant);
        unit([sx * phi.cos(), sy * phi.sin()])
    }

    /// The plane a controller of kind `kind` is a point of: the PD plane at its Tf, the PI
    /// plane, or the PID plane at its Ki and Tf.
    pub fn of(kind: ControllerKind, c: &Controller) -> Self {
        match kind {
            ControllerKind::Pd => Self::pd(c.tf_s()),
            ControllerKind::Pi => Self::pi(),
            ControllerKind::Pid => Self::pid(c.ki(), c.tf_s()),
        }
    }

    /// The kind of the plane's controllers.
    pub fn controller_kind(&self) -> ControllerKind {
        self.kind
    }

    /// The point of the plane of a controller: (Kp, Kd), or (Kp, Ki) on the PI plane (its
    /// other terms are left out: on the plane of [`Plane::of`] it is the inverse of
    /// [`Plane::controller_at`]).
    pub fn point_of(&self, c: &Controller) -> [f64; 2] {
        match self.kind {
            ControllerKind::Pi => [c.kp(), c.ki()],
            _ => [c.kp(), c.kd()],
        }
    }

    /// The coefficients (Kp, Ki, Kd) of the point `p` of the plane, without the fixed Ki.
    pub(super) fn gains_of(&self, p: [f64; 2]) -> Gains {
        match self.kind {
            ControllerKind::Pi => Gains {
                kp: p[0],
                ki: p[1],
                kd: 0.0,
            },
            _ => Gains {
                kp: p[0],
                ki: 0.0,
                kd: p[1],
            },
        }
    }
}

pub(super) fn unit(v: [f64; 2]) -> [f64; 2] {
    let n = v[0].hypot(v[1]);
    [v[0] / n, v[1] / n]
}

/// Kp, Ki, Kd of a controller or a direction (Tf is the plane's).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Gains {
    pub(super) kp: f64,
    pub(super) ki: f64,
    pub(super) kd: f64,
}

impl Gains {
    pub(super) fn at(&self, tf_s: f64, w: f64) -> Complex64 {
        let jw = Complex64::new(0.0, w);
        self.kp + self.ki / jw + self.kd * jw / (1.0 + jw * tf_s)
    }

    /// An upper bound of |C(jw)|.
    pub(super) fn bound(&self, tf_s: f64, w: f64) -> f64 {
        self.kp.abs() + self.ki.abs() / w + self.kd.abs() * w / (w * tf_s).hypot(1.0)
    }
}
