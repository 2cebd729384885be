//! The IMC-PD line.
//!
//! On the PD plane with Tf = 0 the IMC-PD of lambda is the point (1, tau0)/(lambda K0): a ray
//! of the plane with g proportional to 1/lambda. Its robust gains (0, g*) give
//! lambda_min (CDT) = 1/(g* K0 u1), u = the ray's unit direction, and likewise for the disk.
//!

use super::RegionRay;
use super::plane::unit;
use crate::analysis::gain_ray::GainInterval;
use crate::model::{PlantParams, UncertainPlant};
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

/// The round lambdas of the IMC-PD line's ticks: 1, 2 and 5 times powers of ten.
const TICK_MANTISSAS: [f64; 3] = [1.0, 2.0, 5.0];

impl ImcLine {
    /// The IMC-PD line of `plant`'s nominal: its ticks at the 1-2-5 lambdas within
    /// `range_s` (s) and its points at the lambda_min given (a lambda that is not finite and
    /// > 0 has no point).
    pub fn new(
        plant: &UncertainPlant,
        range_s: [f64; 2],
        lambda_min_cdt_s: Option<f64>,
        lambda_min_disk_s: Option<f64>,
    ) -> Self {
        let point = |lambda_s: f64| Self::point_at(&plant.nominal(), lambda_s);
        let [lo, hi] = range_s;
        let mut ticks = Vec::new();
        if lo.is_finite() && hi.is_finite() && lo > 0.0 {
            let mut decade = 10f64.powi(lo.log10().floor() as i32);
            while decade <= hi {
                for m in TICK_MANTISSAS {
                    let lambda_s = m * decade;
                    if (lo..=hi).contains(&lambda_s)
                        && let Some(p) = point(lambda_s)
                    {
                        ticks.push((lambda_s, p));
                    }
                }
                decade *= 10.0;
            }
        }
        let cdt = lambda_min_cdt_s.filter(|l| point(*l).is_some());
        let disk = lambda_min_disk_s.filter(|l| point(*l).is_some());
        Self {
            direction: unit([1.0, plant.nominal().tau()]),
            ticks,
            lambda_min_cdt: cdt.and_then(point),
            lambda_min_disk: disk.and_then(point),
            lambda_min_cdt_s: cdt,
            lambda_min_disk_s: disk,
        }
    }

    /// The point (Kc, Kc tau0) of the IMC-PD of `lambda_s` designed on `nominal`, Kc =
    /// 1/(lambda K0) (None where lambda is not finite and > 0 or Kc overflows).
    pub fn point_at(nominal: &PlantParams, lambda_s: f64) -> Option<[f64; 2]> {
        let c = crate::model::ImcPd::design(nominal, lambda_s).ok()?;
        Some([c.kc(), c.kc() * c.td_s()])
    }
}

/// The IMC-PD line from its ray: g = 1/(lambda K0 u1), ticks from a quarter of lambda_min
/// (CDT; tau0 + theta0 where there is none) to twenty times it.
pub(super) fn imc_line(plant: &UncertainPlant, ray: &RegionRay) -> ImcLine {
    let n = &plant.nominal();
    let u = ray.direction;
    let lambda_of = |g: f64| 1.0 / (g * n.k() * u[0]);
    let first_top =
        |intervals: &[GainInterval]| intervals.first().filter(|i| i.lo == 0.0).and_then(|i| i.hi);
    let cdt = first_top(&ray.box_intervals).map(lambda_of);
    let disk = first_top(&ray.disk_intervals).map(lambda_of);
    let reference = cdt.unwrap_or(n.tau() + n.theta());
    ImcLine::new(plant, [reference / 4.0, reference * 20.0], cdt, disk)
}
