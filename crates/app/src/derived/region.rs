//! The region of robust controllers in the design's plane: what a region is computed for
//! ([`RegionKey`]: the family's box, the plane, its rays), its state while its job runs, and
//! how a job's result enters [`Derived`] (only for the key still current).

use super::Derived;
use crate::error::AppError;
use crate::session::Design;
use robust_servo_core::analysis::region::RegionRunner;
use robust_servo_core::analysis::{BoundaryPolyline, Plane, Region};
use robust_servo_core::cancel::CancelToken;
use robust_servo_core::model::UncertainPlant;

/// Rays of the region in the PD and PI planes, and in the PID plane at Ki = 0 (a scaling
/// plane: each ray is one gain ray).
pub const REGION_RAYS: usize = 512;
/// Rays of the region in the PID plane at Ki != 0, where each ray is a line of the
/// D-partition (scanned over w, many times a gain ray's cost).
pub const REGION_RAYS_PID: usize = 128;

/// What a region is computed for: the family's box and the plane (with its rays).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RegionKey {
    pub plant: UncertainPlant,
    pub plane: Plane,
    pub rays: usize,
}

impl RegionKey {
    /// A runner of this region's work ([`RegionRunner`]), or why it is refused.
    pub fn runner(&self) -> Result<RegionRunner, AppError> {
        Ok(RegionRunner::new(&self.plant, &self.plane, self.rays)?)
    }

    /// The region computed at once (blocking: the `render` command and tests).
    pub fn compute(&self) -> Result<Region, AppError> {
        Ok(robust_servo_core::analysis::region(
            &self.plant,
            &self.plane,
            self.rays,
            &CancelToken::new(),
        )?)
    }
}

/// The region of a plane: computing (its progress), computed, or failed.
#[derive(Debug, Clone)]
pub enum RegionState {
    /// Its job runs; progress in [0, 1].
    Computing {
        progress: f64,
    },
    /// The region and the boundary polylines of its three sets (the library's).
    Ready {
        region: std::sync::Arc<Region>,
        outlines: Vec<BoundaryPolyline>,
    },
    Failed(AppError),
}

/// The region of robust controllers in one plane and what it belongs to.
#[derive(Debug, Clone)]
pub struct PlaneRegion {
    pub key: RegionKey,
    pub state: RegionState,
    /// Which region this is, counted from 1 ([`Derived`]'s count when it entered; 0 while
    /// computing).
    pub generation: u64,
}

/// The plane a design lives in: the IMC-PD's and a free PD's is the PD plane (Kp, Kd) at its
/// Tf, a PI's the (Kp, Ki) plane, a PID's (Kp, Kd) at its Ki and Tf.
pub fn design_plane(design: &Design) -> Plane {
    match design {
        Design::ImcPd => Plane::pd(0.0),
        Design::Free(f) => f.plane(),
    }
}

/// How many rays a plane's region has ([`REGION_RAYS`], [`REGION_RAYS_PID`]).
pub fn region_rays(plane: &Plane) -> usize {
    if plane.scales_from_origin() {
        REGION_RAYS
    } else {
        REGION_RAYS_PID
    }
}

impl Derived {
    /// The region the current family and design's plane ask for.
    pub fn region_key(&self) -> RegionKey {
        let plane = design_plane(&self.design);
        RegionKey {
            plant: self.plant,
            plane,
            rays: region_rays(&plane),
        }
    }

    /// The region of the current plane, once computed.
    pub fn current_region(&self) -> Option<(&Region, &[BoundaryPolyline], u64)> {
        let r = self.region.as_ref()?;
        match &r.state {
            RegionState::Ready { region, outlines } if r.key == self.region_key() => {
                Some((region, outlines, r.generation))
            }
            _ => None,
        }
    }

    /// The region's state for the current plane (None: not started for it).
    pub fn region_state(&self) -> Option<&RegionState> {
        self.region
            .as_ref()
            .filter(|r| r.key == self.region_key())
            .map(|r| &r.state)
    }

    /// The key of a region to compute: the current one where none was started for it.
    pub fn region_needed(&self) -> Option<RegionKey> {
        let key = self.region_key();
        match &self.region {
            Some(r) if r.key == key => None,
            _ => Some(key),
        }
    }

    /// Marks the region of `key` as computing (its job started), at `progress`.
    pub fn region_progress(&mut self, key: RegionKey, progress: f64) {
        if key != self.region_key() {
            return;
        }
        self.region = Some(PlaneRegion {
            key,
            state: RegionState::Computing { progress },
            generation: 0,
        });
    }

    /// Takes the region computed for `key` (a job's result) when `key` is still the current
    /// family's and plane's; returns whether it was taken.
    pub fn apply_region(&mut self, key: RegionKey, result: Result<Region, AppError>) -> bool {
        if key != self.region_key() {
            return false;
        }
        let state = match result {
            Ok(region) => {
                let outlines = region.boundary_polylines();
                RegionState::Ready {
                    region: std::sync::Arc::new(region),
                    outlines,
                }
            }
            Err(e) => RegionState::Failed(e),
        };
        self.region_generation += 1;
        self.region = Some(PlaneRegion {
            key,
            state,
            generation: self.region_generation,
        });
        true
    }

    /// Computes the current plane's region at once, blocking (the `render` command and the
    /// tests that draw it; the app uses a job).
    pub fn compute_region_now(&mut self) {
        let key = self.region_key();
        let result = key.compute();
        self.apply_region(key, result);
    }
}
