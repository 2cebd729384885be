//! The IMC-PD line.
//!
//! On the PD plane with Tf = 0 the IMC-PD of lambda is the point (1, tau0)/(lambda K0): a ray
//! of the plane with g proportional to 1/lambda. Its robust gains (0, g*) give
//! lambda_min (CDT) = 1/(g* K0 u1), u = the ray's unit direction, and likewise for the disk.
//!

use super::RegionRay;
use crate::analysis::gain_ray::GainInterval;
use crate::model::UncertainPlant;
use serde::Serialize;

/// The IMC-PD line of the PD plane (Tf = 0): its lambda ticks and both lambda_min on it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ImcLine {
    /// Its unit direction, (1, tau0) normalised.
    pub direction: [f64; 2],
    /// (lambda in s, the point (Kc, Kc tau0)).
    pub ticks: Vec<(f64, [f64; 2])>,
    /// Where the line leaves the box's robust region: Kc = 1/(lambda_min,CDT K0).
    pub lambda_min_cdt: Option<[f64; 2]>,
    /// Where it leaves the disk test's.
    pub lambda_min_disk: Option<[f64; 2]>,
    pub lambda_min_cdt_s: Option<f64>,
    pub lambda_min_disk_s: Option<f64>,
}

/// The IMC-PD line from its ray: g = 1/(lambda K0 u1).
pub(super) fn imc_line(plant: &UncertainPlant, ray: &RegionRay) -> ImcLine {
    let n = &plant.nominal;
    let u = ray.direction;
    let lambda_of = |g: f64| 1.0 / (g * n.k * u[0]);
    let first_top =
        |intervals: &[GainInterval]| intervals.first().filter(|i| i.lo == 0.0).and_then(|i| i.hi);
    let cdt = first_top(&ray.box_intervals);
    let disk = first_top(&ray.disk_intervals);
    let point = |lambda: f64| {
        let kc = 1.0 / (lambda * n.k);
        [kc, kc * n.tau]
    };
    let reference = cdt.map_or(n.tau + n.theta, lambda_of);
    let mut ticks = Vec::new();
    let lo = reference / 4.0;
    let hi = reference * 20.0;
    let mut decade = 10f64.powf(lo.log10().floor());
    while decade <= hi {
        for m in [1.0, 2.0, 5.0] {
            let lambda = m * decade;
            if (lo..=hi).contains(&lambda) {
                ticks.push((lambda, point(lambda)));
            }
        }
        decade *= 10.0;
    }
    ImcLine {
        direction: u,
        ticks,
        lambda_min_cdt: cdt.map(|g| ray.point(g)),
        lambda_min_disk: disk.map(|g| ray.point(g)),
        lambda_min_cdt_s: cdt.map(lambda_of),
        lambda_min_disk_s: disk.map(lambda_of),
    }
}
