//! The region of robust controllers in a plane of gains: for each of N rays of the plane, the
//! gains at which the nominal plant alone, the whole box (exact, CDT: zero exclusion) and the
//! disk test (conservative) give a stable loop.
//!
//! * [`plane`]: the planes and the directions of their rays;
//! * [`ray`]: each ray's nominal and box intervals (a gain ray where the loop scales, the
//!   D-partition along a line where it does not: [`line`]);
//! * [`intervals`]: unions of sampled sets of gains, and a list of intervals minus them;
//! * [`disk`]: the disk test along a ray;
//! * [`imc`]: the IMC-PD line.
//!
//! Assumptions: the box is connected and its nominal lies in it; the loop is strictly proper
//! ([`crate::model::Controller::check_loop`]); on the PID plane, the stop rule of [`line`].

mod disk;
mod imc;
mod intervals;
mod line;
mod plane;
mod ray;
mod runner;

pub use imc::ImcLine;
pub use line::Line;
pub use plane::Plane;
pub use runner::RegionRunner;

use super::AnalysisError;
use super::gain_ray::GainInterval;
use crate::cancel::CancelToken;
use crate::model::UncertainPlant;
use disk::{Lattice, disk_intervals, disk_range, plant_l};
use imc::imc_line;
use intervals::interval_ends;
use ray::{RayCore, base_roots_of, checked_directions, ray_intervals};
use serde::Serialize;

/// The fewest and most rays a region may have.
pub const MIN_RAYS: usize = 4;
pub const MAX_RAYS: usize = 16_384;
/// Points per decade of the frequency lattice.
const LATTICE_PER_DECADE: f64 = 200.0;
/// Why a region is refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RegionError {
    #[error("rays = {0} must be within {MIN_RAYS} ..= {MAX_RAYS}")]
    BadRays(usize),
    #[error("Ki = {0} must be a finite number, 0 or within 1e-100 ..= 1e100")]
    BadKi(f64),
    #[error(
        "Ki = {0} must be >= 0: a negative gain reverses the loop's action (direct or reverse \
         acting is a setting of the loop, not the sign of a gain)"
    )]
    NegativeKi(f64),
    #[error("Tf = {0} s must be finite, >= 0 and at most 1e100")]
    BadFilter(f64),
    #[error("the PI plane has no derivative term: Tf = {0} s must be 0")]
    FilterWithoutDerivative(f64),
}

/// One ray of the region: its direction and the gains g (the point g * direction) of each set.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RegionRay {
    /// A unit vector in the plane's axes.
    pub direction: [f64; 2],
    /// The box's robustly stable gains (exact, CDT), ascending.
    pub box_intervals: Vec<GainInterval>,
    /// The nominal plant's stable gains.
    pub nominal_intervals: Vec<GainInterval>,
    /// The disk test's robust gains (a subset of the box's). Their ends' `plant` is the
    /// nominal (the disk is centred on its loop), at the frequency where |T0| l reaches 1.
    pub disk_intervals: Vec<GainInterval>,
    /// The points of the plane where the box's robustly stable set begins or ends on this ray.
    pub boundary: Vec<[f64; 2]>,
}

impl RegionRay {
    /// The point at gain g.
    pub fn point(&self, g: f64) -> [f64; 2] {
        [g * self.direction[0], g * self.direction[1]]
    }
}

/// The region of one plane over the box.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Region {
    pub plane: Plane,
    pub rays: Vec<RegionRay>,
    pub imc_line: Option<ImcLine>,
}

/// Which set a boundary polyline bounds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum RegionSet {
    Nominal,
    Box,
    Disk,
}

impl RegionSet {
    pub const ALL: [RegionSet; 3] = [RegionSet::Nominal, RegionSet::Box, RegionSet::Disk];
    pub fn name(self) -> &'static str {
        match self {
            RegionSet::Nominal => "nominal",
            RegionSet::Box => "box",
            RegionSet::Disk => "disk",
        }
    }
}

/// A boundary polyline of one set: the interval ends of consecutive rays joined.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BoundaryPolyline {
    pub set: RegionSet,
    pub points: Vec<[f64; 2]>,
}

impl Region {
    /// The finite interval ends (g > 0) of one set along each ray.
    fn ends(&self, set: RegionSet) -> Vec<Vec<[f64; 2]>> {
        self.rays
            .iter()
            .map(|r| {
                let intervals = match set {
                    RegionSet::Nominal => &r.nominal_intervals,
                    RegionSet::Box => &r.box_intervals,
                    RegionSet::Disk => &r.disk_intervals,
                };
                interval_ends(intervals)
                    .into_iter()
                    .map(|g| r.point(g))
                    .collect()
            })
            .collect()
    }

    /// The boundaries of the three sets as polylines: the k-th end of a ray joined to the k-th
    /// end of the next ray (in angle, from the Kp axis to the other) while both rays have as
    /// many ends; a polyline ends where the number changes.
    pub fn boundary_polylines(&self) -> Vec<BoundaryPolyline> {
        let mut out = Vec::new();
        for set in RegionSet::ALL {
            let mut open: Vec<Vec<[f64; 2]>> = Vec::new();
            for e in &self.ends(set) {
                if e.len() != open.len() {
                    out.extend(
                        open.drain(..)
                            .map(|points| BoundaryPolyline { set, points }),
                    );
                    open = e.iter().map(|p| vec![*p]).collect();
                } else {
                    for (line, p) in open.iter_mut().zip(e) {
                        line.push(*p);
                    }
                }
            }
            out.extend(
                open.into_iter()
                    .map(|points| BoundaryPolyline { set, points }),
            );
        }
        out
    }
}

/// A ray's nominal and box intervals and the frequencies its disk test needs; `base_roots`: on
/// the PID plane, Z(0) under its base Ki/s (computed once for all its rays; None: computed
/// here).
fn ray_core(
    plant: &UncertainPlant,
    plane: &Plane,
    direction: [f64; 2],
    base_roots: Option<i64>,
) -> Result<RayCore, AnalysisError> {
    let mut core = ray_intervals(plant, plane, direction, base_roots)?;
    core.omega_range_rad_s = disk_range(plant, plane.tf_s, &core);
    Ok(core)
}

/// A ray's result from its core and the filled lattice: the disk test's intervals and the
/// box's boundary points.
fn finish_ray(
    plant: &UncertainPlant,
    plane: &Plane,
    core: &RayCore,
    lattice: &Lattice,
) -> RegionRay {
    let boundary = interval_ends(&core.box_intervals)
        .into_iter()
        .map(|g| [g * core.direction[0], g * core.direction[1]])
        .collect();
    RegionRay {
        direction: core.direction,
        box_intervals: core.box_intervals.clone(),
        nominal_intervals: core.nominal_intervals.clone(),
        disk_intervals: disk_intervals(plant, plane, core, lattice),
        boundary,
    }
}

/// Runs `f` on each item, in parallel off wasm32, stopping at the first error.
fn map_all<T: Sync, R: Send>(
    items: &[T],
    f: impl Fn(&T) -> Result<R, AnalysisError> + Sync + Send,
) -> Result<Vec<R>, AnalysisError> {
    #[cfg(not(target_arch = "wasm32"))]
    {
        use rayon::prelude::*;
        items.par_iter().map(f).collect()
    }
    #[cfg(target_arch = "wasm32")]
    {
        items.iter().map(f).collect()
    }
}

/// The region of `plane` over the box of `plant` with `rays` rays (module docs); `cancel` is
/// checked before each ray and each stage.
pub fn region(
    plant: &UncertainPlant,
    plane: &Plane,
    rays: usize,
    cancel: &CancelToken,
) -> Result<Region, AnalysisError> {
    let (directions, imc) = checked_directions(plant, plane, rays)?;
    let base_roots = base_roots_of(plant, plane)?;
    let cores = map_all(&directions, |d| {
        cancel.check()?;
        ray_core(plant, plane, *d, base_roots)
    })?;
    cancel.check()?;
    let lattice = Lattice::new(plant, &cores)?;
    let lattice = lattice.fill(plant, cancel)?;
    let mut done = map_all(&cores, |core| {
        cancel.check()?;
        Ok(finish_ray(plant, plane, core, &lattice))
    })?;
    let imc_line = if imc {
        done.pop().map(|r| imc_line(plant, &r))
    } else {
        None
    };
    Ok(Region {
        plane: *plane,
        rays: done,
        imc_line,
    })
}
