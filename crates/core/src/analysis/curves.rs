//! Robustness curves over a frequency grid: l(w), |T0(jw)|, |T0| l (Eq. 21), rho_c and k_N
//! (Eq. 22).
//!
//! The IMC-PD loop scales exactly with lambda: c(s) = (1 + tau0 s) / (lambda K0), so
//! L(jw, q; lambda) = L(jw, q; 1) / lambda. The value sets are therefore built once, in the
//! frame of lambda = 1, and only the critical point moves with lambda: scaling the plane by
//! lambda maps -1 to -lambda, so rho_c(lambda) = rho_c,1(-lambda) / lambda and
//! k_N = rho_c,1 / |lambda + L0,1|, |T0| = |L0,1| / |lambda + L0,1|. l(w) does not depend on
//! lambda at all. A [`CurveCache`] holds that lambda-free part for one grid.

use super::geometry::Modulus;
use super::valueset::ValueSet;
use super::{AnalysisError, FrequencyAnalysis, critical_perturbation};
use crate::model::{Controller, ImcPd, UncertainPlant};
use num_complex::Complex64;
use serde::Serialize;
use std::io;

/// A validated frequency grid, rad/s, in the order given.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OmegaGrid {
    pub omega_rad_s: Vec<f64>,
}

impl OmegaGrid {
    /// A list of frequencies, each finite and > 0.
    pub fn list(omega_rad_s: Vec<f64>) -> Result<Self, AnalysisError> {
        if omega_rad_s.is_empty() {
            return Err(AnalysisError::BadCount(0));
        }
        if let Some(&w) = omega_rad_s.iter().find(|w| !(w.is_finite() && **w > 0.0)) {
            return Err(AnalysisError::BadOmega(w));
        }
        Ok(Self { omega_rad_s })
    }

    /// `points` frequencies log-spaced from `min` to `max` inclusive (one point: `min`).
    pub fn log_space(min: f64, max: f64, points: usize) -> Result<Self, AnalysisError> {
        if !(min.is_finite() && max.is_finite() && min > 0.0 && min < max) {
            return Err(AnalysisError::BadRange { min, max });
        }
        if points < 1 {
            return Err(AnalysisError::BadCount(points));
        }
        let (a, b) = (min.ln(), max.ln());
        let omega_rad_s = (0..points)
            .map(|i| {
                if points == 1 {
                    min
                } else {
                    (a + (b - a) * i as f64 / (points - 1) as f64).exp()
                }
            })
            .collect();
        Ok(Self { omega_rad_s })
    }

    pub fn len(&self) -> usize {
        self.omega_rad_s.len()
    }
    pub fn is_empty(&self) -> bool {
        self.omega_rad_s.is_empty()
    }
}

/// The robustness quantities at one frequency and one lambda.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CurvePoint {
    #[serde(rename = "omega")]
    pub omega_rad_s: f64,
    #[serde(rename = "l")]
    pub l_mult: f64,
    /// |T0(jw)|.
    #[serde(rename = "T0")]
    pub t0_abs: f64,
    /// |T0(jw)| l(w), the disk test's quantity (Eq. 21).
    #[serde(rename = "T0_l")]
    pub t0_l: f64,
    pub rho_c: f64,
    #[serde(rename = "kN")]
    pub k_n: f64,
}

impl CurvePoint {
    /// The curves' quantities of one frequency's analysis under any controller
    /// ([`FrequencyAnalysis`]): |T0| l is the disk test's quantity, k_N the critical direction's.
    pub fn of_loop(at: &FrequencyAnalysis) -> Self {
        Self {
            omega_rad_s: at.omega_rad_s,
            l_mult: at.l_mult,
            t0_abs: at.t0_abs,
            t0_l: at.t0_abs * at.l_mult,
            rho_c: at.cpr.rho_c,
            k_n: at.cpr.k_n,
        }
    }
}

/// The curves under any controller `c` on `grid`, one point per frequency (the value set
/// C(jw) V(jw) at each: no lambda scaling applies, so nothing is cached).
pub fn controller_curves(
    plant: &UncertainPlant,
    c: &Controller,
    grid: &OmegaGrid,
) -> Vec<CurvePoint> {
    grid.omega_rad_s
        .iter()
        .map(|&w| CurvePoint::of_loop(&FrequencyAnalysis::with_controller(plant, c, w)))
        .collect()
}

/// The curves at one lambda, one point per grid frequency.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Curves {
    pub lambda_s: f64,
    pub points: Vec<CurvePoint>,
}

/// The CSV header of [`Curves::write_csv`] (the JSON keys of a [`CurvePoint`]).
pub const CSV_HEADER: [&str; 6] = ["omega", "l", "T0", "T0_l", "rho_c", "kN"];

impl Curves {
    /// Writes CSV with the header `omega,l,T0,T0_l,rho_c,kN` and one row per frequency,
    /// numbers in Rust's shortest round-trip form, through the csv crate's writer (the
    /// `curves` command's output and the app's curve export).
    pub fn write_csv<W: io::Write>(&self, out: W) -> Result<(), csv::Error> {
        let mut w = csv::Writer::from_writer(out);
        w.write_record(CSV_HEADER)?;
        let mut row = crate::csv_out::FloatRow::default();
        for p in &self.points {
            row.write(
                &mut w,
                &[p.omega_rad_s, p.l_mult, p.t0_abs, p.t0_l, p.rho_c, p.k_n],
            )?;
        }
        w.flush()?;
        Ok(())
    }

    /// [`Curves::write_csv`] into a string.
    pub fn to_csv_string(&self) -> String {
        crate::csv_out::to_string(|buf| self.write_csv(buf))
    }
}

/// The lambda-independent part of the curves on one grid: value sets at lambda = 1 and l(w).
#[derive(Debug, Clone)]
pub struct CurveCache {
    pub grid: OmegaGrid,
    frames: Vec<UnitFrame>,
}

/// One frequency of the cache: the value set in the frame of lambda = 1 and l(w).
#[derive(Debug, Clone)]
pub(crate) struct UnitFrame {
    pub(crate) value_set: ValueSet,
    pub(crate) l_mult: f64,
}

impl UnitFrame {
    pub(crate) fn new(plant: &UncertainPlant, unit: &ImcPd, omega_rad_s: f64) -> Self {
        let value_set = ValueSet::new(plant, unit, omega_rad_s);
        let l_mult = value_set.uncertainty_bound().l_mult;
        Self { value_set, l_mult }
    }

    pub(crate) fn at(&self, lambda_s: f64) -> CurvePoint {
        let l0 = self.value_set.l0;
        let critical = Complex64::new(-lambda_s, 0.0);
        let (line, cpr) = critical_perturbation(&self.value_set, critical);
        let t0_abs = l0.modulus() / line.distance_to_critical.max(1e-300);
        CurvePoint {
            omega_rad_s: self.value_set.omega_rad_s,
            l_mult: self.l_mult,
            t0_abs,
            t0_l: t0_abs * self.l_mult,
            rho_c: cpr.rho_c / lambda_s,
            k_n: cpr.k_n,
        }
    }

    /// The curves' point under a loop r L1 (L1 the frame's loop, r any nonzero complex
    /// factor): its critical point in this frame is `critical` = -1/r, and `scale` = |r| scales
    /// rho_c back to the loop's own frame (|T0|, l and k_N are ratios, unchanged by the scaling).
    pub(crate) fn toward(&self, critical: Complex64, scale: f64) -> CurvePoint {
        let l0 = self.value_set.l0;
        let (rho_c, k_n, distance) = critical_reach(&self.value_set, critical);
        let t0_abs = l0.modulus() / distance.max(1e-300);
        CurvePoint {
            omega_rad_s: self.value_set.omega_rad_s,
            l_mult: self.l_mult,
            t0_abs,
            t0_l: t0_abs * self.l_mult,
            rho_c: rho_c * scale,
            k_n,
        }
    }

    pub(crate) fn disk_only(&self, lambda_s: f64) -> f64 {
        let l0 = self.value_set.l0;
        self.l_mult * l0.modulus() / (l0 + lambda_s).modulus().max(1e-300)
    }
}

/// rho_c, k_N and |L0 - critical| of a value set for the critical point `critical`, the
/// numbers of [`critical_perturbation`] without the edge and the point attaining rho_c: rho_c
/// is the largest intersection of the critical half-line with the edge images, and an edge is
/// intersected only where its bound (the largest projection of its points on the half-line: a
/// segment's ends, an arc's circle) can beat the largest found so far.
pub(crate) fn critical_reach(vs: &ValueSet, critical: Complex64) -> (f64, f64, f64) {
    use super::geometry::Shape;
    let line = super::CriticalLine::new(vs.l0, critical);
    let (from, dir) = (vs.l0, line.d_c);
    let along = |z: Complex64| {
        let v = z - from;
        (v.re * dir.re + v.im * dir.im, v.re.abs() + v.im.abs())
    };
    // The signed distance of a point from the half-line's line.
    let across = |z: Complex64| {
        let v = z - from;
        v.im * dir.re - v.re * dir.im
    };
    // The edges' bounds on the stack (a value set has 12 edges).
    let mut order = [(0.0, 0usize); EDGES_ON_STACK];
    let mut spill: Vec<(f64, usize)> = Vec::new();
    let mut count = 0;
    let bounds = vs.edges.iter().enumerate().filter_map(|(i, e)| {
        let (top, size, missed) = match e.shape {
            Shape::Segment { a, b } => {
                let ((pa, sa), (pb, sb)) = (along(a), along(b));
                let (xa, xb) = (across(a), across(b));
                // Both ends strictly on one side of the line: no intersection.
                let missed = xa * xb > 0.0 && xa.abs().min(xb.abs()) > 1e-6 * (sa + sb);
                (pa.max(pb), sa + sb, missed)
            }
            Shape::Arc { center, radius, .. } => {
                let (pc, sc) = along(center);
                // The line passes farther from the centre than the radius: no intersection.
                let missed = across(center).abs() > radius + 1e-6 * (sc + radius);
                (pc + radius, sc + radius, missed)
            }
        };
        (!missed).then_some((top + 1e-6 * (top.abs() + size), i))
    });
    for b in bounds {
        if count < EDGES_ON_STACK {
            order[count] = b;
        } else {
            spill.push(b);
        }
        count += 1;
    }
    let mut all: Vec<(f64, usize)>;
    let order: &mut [(f64, usize)] = if spill.is_empty() {
        &mut order[..count]
    } else {
        all = order.to_vec();
        all.append(&mut spill);
        &mut all
    };
    order.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut rho = 0.0;
    for &(top, i) in order.iter() {
        if top < rho {
            break;
        }
        // Only intersections beyond the largest so far can raise it.
        rho = vs.edges[i].shape.ray_reach_beyond(from, dir, rho);
    }
    let distance = line.distance_to_critical;
    let k_n = (rho / distance.max(super::MIN_RETURN_DIFFERENCE)).min(f64::MAX);
    (rho, k_n, distance)
}

/// Edges whose bounds [`critical_reach`] sorts on the stack (a value set has 12).
const EDGES_ON_STACK: usize = 12;

/// The unit-lambda controller of the cache's frame.
pub(crate) fn unit_controller(plant: &UncertainPlant) -> Result<ImcPd, AnalysisError> {
    Ok(ImcPd::design(&plant.nominal(), 1.0)?)
}

impl CurveCache {
    /// Builds the value sets and l(w) on the grid (independent of lambda).
    pub fn new(plant: &UncertainPlant, grid: OmegaGrid) -> Result<Self, AnalysisError> {
        let unit = unit_controller(plant)?;
        let frames = grid
            .omega_rad_s
            .iter()
            .map(|&w| UnitFrame::new(plant, &unit, w))
            .collect();
        Ok(Self { grid, frames })
    }

    /// All curves at `lambda_s` (> 0).
    pub fn curves(&self, lambda_s: f64) -> Curves {
        Curves {
            lambda_s,
            points: self.frames.iter().map(|f| f.at(lambda_s)).collect(),
        }
    }

    /// |T0| l at every grid point (the cheap part, for the disk search).
    pub fn disk_values(&self, lambda_s: f64) -> impl Iterator<Item = f64> + '_ {
        self.frames.iter().map(move |f| f.disk_only(lambda_s))
    }

    /// k_N at every grid point.
    pub fn k_n_values(&self, lambda_s: f64) -> impl Iterator<Item = f64> + '_ {
        self.frames.iter().map(move |f| f.at(lambda_s).k_n)
    }

    /// The cached frames, one per grid point.
    pub(crate) fn frames(&self) -> &[UnitFrame] {
        &self.frames
    }
}
