//! One ray's nominal and box intervals.
//!
//! # Rays where the loop scales (PD, PI): zero exclusion along the ray
//! On the PD and PI planes the controller at g d is g C1 with C1 the controller at d, so the
//! loop is L = g C1 p: the ray is a gain ray ([`crate::analysis::gain_ray`]), and its robustly stable
//! gains follow exactly from where the value sets C1(jw) V(jw) reach on the negative real axis
//! (a member has a root at jw iff -1/g lies in its loop's value, and the gaps of that set of
//! gains are robustly stable iff the nominal loop is stable at one gain inside). The box's
//! boundary along the ray is therefore the gain ray's, within its own precision, and the ray
//! through a controller C crosses the boundary at g = the robust gain margin of C.
//!
//! Where it does not (the PID plane at Ki != 0), the ray is a line of controllers
//! ([`super::line`]).

use super::line::{Line, base_unstable_roots};
use super::plane::{Gains, Plane, unit};
use super::{MAX_RAYS, MIN_RAYS, RegionError};
use crate::analysis::AnalysisError;
use crate::analysis::gain_ray::{GainInterval, gain_ray};
use crate::model::{Controller, ControllerKind, UncertainPlant};
use crate::numerics::budget::WorkBudget;

/// A ray's controllers C(t) = C_B + t D, and what its disk test needs.
#[derive(Debug, Clone)]
pub(super) struct RayCore {
    pub(super) direction: [f64; 2],
    pub(super) base: Gains,
    pub(super) dir: Gains,
    pub(super) box_intervals: Vec<GainInterval>,
    pub(super) nominal_intervals: Vec<GainInterval>,
    /// Frequencies the disk test is also evaluated at (the nominal's crossings).
    pub(super) extra_omega_rad_s: Vec<f64>,
    /// The lowest frequency and the highest that can matter to the disk test.
    pub(super) omega_range_rad_s: [f64; 2],
}

/// The nominal's and the box's intervals along one ray.
/// The inputs checked, then the rays' directions and, where the plane has it, the IMC-PD
/// line's last (the flag says so).
pub(super) fn checked_directions(
    plant: &UncertainPlant,
    plane: &Plane,
    rays: usize,
) -> Result<(Vec<[f64; 2]>, bool), AnalysisError> {
    plane.check()?;
    if !(MIN_RAYS..=MAX_RAYS).contains(&rays) {
        return Err(RegionError::BadRays(rays).into());
    }
    let mut directions: Vec<[f64; 2]> =
        (0..rays).map(|i| plane.direction(plant, i, rays)).collect();
    let imc = plane.scales_from_origin() && plane.kind != ControllerKind::Pi && plane.tf_s == 0.0;
    if imc {
        directions.push(unit([1.0, plant.nominal().tau()]));
    }
    Ok((directions, imc))
}

/// The PID plane's rays share their base Ki/s: its unstable root count, once for all rays
/// (None on the planes that scale from the origin).
pub(super) fn base_roots_of(
    plant: &UncertainPlant,
    plane: &Plane,
) -> Result<Option<i64>, AnalysisError> {
    Ok(if plane.scales_from_origin() {
        None
    } else {
        Some(base_unstable_roots(
            plant,
            &Controller::pid(0.0, plane.ki, 0.0, 0.0)?,
        )?)
    })
}

pub(super) fn ray_intervals(
    plant: &UncertainPlant,
    plane: &Plane,
    direction: [f64; 2],
    base_roots: Option<i64>,
    budget: &WorkBudget,
) -> Result<RayCore, AnalysisError> {
    let dir = plane.gains_of(direction);
    if plane.scales_from_origin() {
        // The rays' directions ([`Plane::direction`]) avoid the PD plane's Kd axis, where
        // Kp = Ki = 0 is no controller: every direction here is one.
        let c1 = plane.controller_at(direction)?;
        let ray = gain_ray(plant, &c1)?;
        let extra = ray
            .nominal_crossings
            .iter()
            .map(|c| c.omega_rad_s)
            .collect();
        Ok(RayCore {
            direction,
            base: Gains {
                kp: 0.0,
                ki: 0.0,
                kd: 0.0,
            },
            dir,
            box_intervals: ray.robust_intervals,
            nominal_intervals: ray.nominal_intervals,
            extra_omega_rad_s: extra,
            omega_range_rad_s: ray.omega_range_rad_s,
        })
    } else {
        // Only the PID plane at Ki != 0 does not scale.
        let base = Controller::pid(0.0, plane.ki, 0.0, 0.0)?;
        let roots = match base_roots {
            Some(z) => z,
            None => base_unstable_roots(plant, &base)?,
        };
        let line = Line::with_base_roots(plant, base, dir, plane.tf_s, roots)?;
        let core = line.analyse(budget)?;
        Ok(RayCore {
            direction,
            base: line.base,
            dir,
            box_intervals: core.0,
            nominal_intervals: core.1,
            extra_omega_rad_s: core.2,
            omega_range_rad_s: core.3,
        })
    }
}
