//! [`RegionRunner`]: the region of [`super::region`] computed in slices, for a caller that
//! shows its progress or shares a thread with other work (the app's job: a worker thread
//! natively, slices of each frame in the browser).
//!
//! The work is the same as [`super::region`]'s, in the same three stages: each ray's nominal
//! and box intervals, the plant's l(w) on the frequency lattice every ray shares, then each
//! ray's disk intervals. [`RegionRunner::step`] runs at most a given number of units (one
//! ray, or 256 lattice points), in parallel off wasm32. Every ray's sets depend on
//! its direction and on the lattice's points within its own frequencies only (the lattice is
//! the same absolute grid w_k = 10^(k / 200) / tau0 however it is filled), so the result equals
//! [`super::region`]'s exactly (tested).

use super::{
    AnalysisError, Lattice, MAX_REGION_POINTS, Plane, RayCore, Region, RegionRay, base_roots_of,
    checked_directions, finish_ray, imc_line, map_all, plant_l, ray_core,
};
use crate::cancel::CancelToken;
use crate::model::UncertainPlant;
use crate::numerics::budget::WorkBudget;

/// Lattice points per unit of work.
const LATTICE_CHUNK: usize = 256;

/// The region computed a few units at a time ([`RegionRunner::step`]).
pub struct RegionRunner {
    plant: UncertainPlant,
    plane: Plane,
    /// The rays' directions, then the IMC-PD line's where the plane has it.
    directions: Vec<[f64; 2]>,
    imc: bool,
    /// The PID plane's base root count, shared by its rays.
    base_roots: Option<i64>,
    /// The frequency points the rays' lines may examine together ([`super::MAX_REGION_POINTS`]).
    budget: WorkBudget,
    cores: Vec<RayCore>,
    /// Created once every core is done; filled LATTICE_CHUNK points per unit.
    lattice: Option<Lattice>,
    done: Vec<RegionRay>,
    failed: Option<AnalysisError>,
}

impl RegionRunner {
    /// A runner for the region of `plane` over the box of `plant` with `rays` rays; the
    /// refusals of [`super::region`] come here.
    pub fn new(plant: &UncertainPlant, plane: &Plane, rays: usize) -> Result<Self, AnalysisError> {
        let (directions, imc) = checked_directions(plant, plane, rays)?;
        Ok(Self {
            plant: *plant,
            plane: *plane,
            directions,
            imc,
            base_roots: base_roots_of(plant, plane)?,
            budget: WorkBudget::new(MAX_REGION_POINTS),
            cores: Vec::new(),
            lattice: None,
            done: Vec::new(),
            failed: None,
        })
    }

    /// Lattice units: the lattice's points in chunks (0 before the lattice exists).
    fn lattice_units(&self) -> usize {
        self.lattice.as_ref().map_or(0, |l| {
            let n = (l.k_hi - l.k_lo + 1).max(0) as usize;
            n.div_ceil(LATTICE_CHUNK)
        })
    }

    fn lattice_filled(&self) -> bool {
        self.lattice.as_ref().is_some_and(|l| {
            let n = (l.k_hi - l.k_lo + 1).max(0) as usize;
            l.l.len() == n
        })
    }

    /// Whether the work is over (done, or failed).
    pub fn is_done(&self) -> bool {
        self.failed.is_some() || self.done.len() == self.directions.len()
    }

    /// The share of the work done, in [0, 1] (each ray's core and disk count as one unit
    /// each, the lattice as a quarter of the rays).
    pub fn progress(&self) -> f64 {
        if self.is_done() {
            return 1.0;
        }
        let n = self.directions.len() as f64;
        let lattice_share = 0.25 * n;
        let lattice_done = match (&self.lattice, self.lattice_units()) {
            (None, _) => 0.0,
            (Some(_), 0) => 1.0,
            (Some(l), _) => {
                let total = (l.k_hi - l.k_lo + 1).max(1) as f64;
                l.l.len() as f64 / total
            }
        };
        (self.cores.len() as f64 + lattice_done * lattice_share + self.done.len() as f64)
            / (2.0 * n + lattice_share)
    }

    /// Runs at most `units` units of work (at least one), checking `cancel` before each batch;
    /// returns whether the work is over. An error ends the work ([`Self::finish`] returns it).
    pub fn step(&mut self, units: usize, cancel: &CancelToken) -> bool {
        if self.is_done() {
            return true;
        }
        if let Err(e) = self.try_step(units.max(1), cancel) {
            self.failed = Some(e);
        }
        self.is_done()
    }

    fn try_step(&mut self, units: usize, cancel: &CancelToken) -> Result<(), AnalysisError> {
        cancel.check()?;
        let (plant, plane, base_roots) = (&self.plant, &self.plane, self.base_roots);
        let budget = &self.budget;
        let n = self.directions.len();
        if self.cores.len() < n {
            let end = (self.cores.len() + units).min(n);
            let batch = &self.directions[self.cores.len()..end];
            let cores = map_all(batch, |d| {
                cancel.check()?;
                ray_core(plant, plane, *d, base_roots, budget)
            })?;
            self.cores.extend(cores);
            return Ok(());
        }
        if self.lattice.is_none() {
            self.lattice = Some(Lattice::new(plant, &self.cores)?);
            return Ok(());
        }
        if !self.lattice_filled() {
            let lattice = self.lattice.as_ref().expect("created above");
            let from = lattice.k_lo + lattice.l.len() as i64;
            let to = (from + (units * LATTICE_CHUNK) as i64 - 1).min(lattice.k_hi);
            let ks: Vec<i64> = (from..=to).collect();
            let chunks: Vec<&[i64]> = ks.chunks(LATTICE_CHUNK).collect();
            let parts = map_all(&chunks, |chunk| {
                cancel.check()?;
                Ok(chunk
                    .iter()
                    .map(|&k| plant_l(plant, lattice.omega(k)))
                    .collect::<Vec<f64>>())
            })?;
            let lattice = self.lattice.as_mut().expect("created above");
            lattice.l.extend(parts.concat());
            return Ok(());
        }
        let lattice = self.lattice.as_ref().expect("filled above");
        let end = (self.done.len() + units).min(n);
        let batch = &self.cores[self.done.len()..end];
        let rays = map_all(batch, |core| {
            cancel.check()?;
            Ok(finish_ray(plant, plane, core, lattice))
        })?;
        self.done.extend(rays);
        Ok(())
    }

    /// The region once the work is over (None before), or the error that ended it
    /// ([`AnalysisError::Cancelled`] after a cancel).
    pub fn finish(self) -> Option<Result<Region, AnalysisError>> {
        if let Some(e) = self.failed {
            return Some(Err(e));
        }
        if !self.is_done() {
            return None;
        }
        let mut rays = self.done;
        let imc_line = if self.imc {
            rays.pop().map(|r| imc_line(&self.plant, &r))
        } else {
            None
        };
        Some(Ok(Region {
            plane: self.plane,
            rays,
            imc_line,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Family;

    /// Runs to the end in slices of `units`.
    fn sliced(plant: &UncertainPlant, plane: &Plane, rays: usize, units: usize) -> Region {
        let mut runner = RegionRunner::new(plant, plane, rays).unwrap();
        let cancel = CancelToken::new();
        let mut last = 0.0;
        while !runner.step(units, &cancel) {
            let p = runner.progress();
            assert!(p >= last && p < 1.0, "progress {p} after {last}");
            last = p;
        }
        assert_eq!(runner.progress(), 1.0);
        runner.finish().unwrap().unwrap()
    }

    #[test]
    fn the_sliced_region_is_the_region() {
        let plant = Family::table2().uncertain_plant();
        let cancel = CancelToken::new();
        // The scaling planes (the PID plane's rays take the same path, ray_core, at about
        // 0.1 s a ray: left to tests/core's region oracle).
        for (plane, rays) in [(Plane::pd(0.0), 24), (Plane::pi(), 16)] {
            let whole = super::super::region(&plant, &plane, rays, &cancel).unwrap();
            for units in [1, 5] {
                assert_eq!(
                    sliced(&plant, &plane, rays, units),
                    whole,
                    "{plane:?} in slices of {units}"
                );
            }
        }
    }

    #[test]
    fn a_cancel_ends_the_work_with_cancelled() {
        let plant = Family::table2().uncertain_plant();
        let mut runner = RegionRunner::new(&plant, &Plane::pd(0.0), 64).unwrap();
        let cancel = CancelToken::new();
        assert!(!runner.step(2, &cancel));
        cancel.cancel();
        assert!(runner.step(2, &cancel));
        assert!(matches!(
            runner.finish(),
            Some(Err(AnalysisError::Cancelled))
        ));
    }

    #[test]
    fn bad_inputs_are_refused_as_the_region_refuses_them() {
        let plant = Family::table2().uncertain_plant();
        for (plane, rays) in [(Plane::pd(0.0), 2), (Plane::pd(-1.0), 16)] {
            let want = super::super::region(&plant, &plane, rays, &CancelToken::new()).err();
            assert_eq!(RegionRunner::new(&plant, &plane, rays).err(), want);
        }
    }
}
