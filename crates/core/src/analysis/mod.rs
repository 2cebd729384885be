//! Robust stability analysis of the IMC-PD loop over the uncertainty box, two ways.
//!
//! * Multiplicative uncertainty disk (Section 2.2.2.1, Eqs. 13, 15, 21): l(w) is the
//!   largest relative distance |L - L0| / |L0| over the value set; the disk has centre
//!   L0(jw) and radius |L0(jw)| l(w); robust stability if |T0(jw)| l(w) <= 1 for all w.
//! * Critical direction theory (Section 2.2.2.2, Eq. 22, Appendix): the critical line runs
//!   from L0(jw) to -1 with direction d_c = -(1 + L0)/|1 + L0|; the critical perturbation
//!   radius rho_c(w) = max { alpha >= 0 : L0 + alpha d_c in V(jw) } (definition 5) and the
//!   Nyquist margin k_N(w) = rho_c / |1 + L0| must stay below 1 for all w.
//!
//! Eq. (33) as extracted reads min |-1 - p_I|; it means the intersection nearest the critical
//! point, and rho_c is its distance from L0. Because every edge image lies in V and V's
//! boundary lies on the edge images, that is the largest alpha among the intersections of the
//! half-line with the 12 edge images, which is how it is computed here (also past -1, where
//! k_N > 1, and across the hole of a wrapped value set).
//!
//! Assumptions: the nominal loop is stable (lambda > 2 theta0 / pi; [`verdict`] says "nominal
//! loop unstable" otherwise) and the value set is connected (the box is). Which frequencies are
//! examined follows the family ([`frequency`]), never a range fixed in rad/s. Where 1 + L0 = 0 exactly, d_c points from L0 to the origin and
//! k_N is reported as a huge finite number, never NaN.

pub mod conservatism;
pub mod controller;
pub mod controller_analysis;
pub mod critical_line;
pub mod curves;
pub mod design;
pub mod design_analysis;
pub mod frequency;
pub mod gain_ray;
pub mod geometry;
pub mod margins;
pub mod poles;
pub mod region;
pub mod stability_limit;
pub mod valueset;
pub mod verdict;
pub mod worst;

pub use conservatism::{Conservatism, RationalWeight, conservatism, member_lambda_limit};
pub use controller_analysis::{ControllerAnalysis, analyse_controller, analyse_controller_in};
pub use curves::{CurveCache, CurvePoint, Curves, OmegaGrid};
pub use design::{DesignSearch, LambdaMin, NoLambdaReason, Peak, Peaks};
pub use design_analysis::{Analysis, Design, LambdaMins, analyse, analyse_with_curves};
pub use gain_ray::{GainInterval, GainRay, RobustGainMargin, gain_ray};
pub use geometry::Shape;
pub use margins::{
    FamilyMargin, FamilyMargins, MarginKind, MarginReason, NegativeReach, family_margins,
};
pub use region::{
    BoundaryPolyline, ImcLine, Plane, Region, RegionError, RegionRay, RegionSet, region,
};
pub use stability_limit::Crossover;
pub use valueset::{EdgeId, EdgeImage, PrimitiveKind, ValueSet};
pub use verdict::{Verdict, Verdicts, nominal_stable};
pub use worst::{WorstKind, WorstMember, worst_at_peak, worst_member};

use crate::model::{Controller, ControllerError, ImcPd, UncertainPlant, complementary_sensitivity};
use geometry::Modulus;
use num_complex::Complex64;
use serde::Serialize;

/// The critical point of the Nyquist plane.
pub const CRITICAL_POINT: Complex64 = Complex64::new(-1.0, 0.0);

/// Smallest |1 + L0| used as a divisor.
const MIN_RETURN_DIFFERENCE: f64 = 1e-300;

/// The multiplicative uncertainty disk at one frequency.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Disk {
    pub center: Complex64,
    pub radius: f64,
}

/// The critical line from L0 towards -1 and what lies on it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CriticalLine {
    pub from: Complex64,
    pub to: Complex64,
    /// The unit critical direction d_c = -(1 + L0)/|1 + L0|.
    pub d_c: Complex64,
    /// |1 + L0|, the distance from L0 to the critical point.
    pub distance_to_critical: f64,
}

impl CriticalLine {
    /// The critical line from `l0` to the critical point `critical`.
    pub fn new(l0: Complex64, critical: Complex64) -> Self {
        let v = critical - l0;
        let distance_to_critical = v.modulus();
        let d_c = if distance_to_critical > 0.0 {
            v / distance_to_critical
        } else if l0.modulus() > 0.0 {
            -l0 / l0.modulus()
        } else {
            Complex64::new(-1.0, 0.0)
        };
        Self {
            from: l0,
            to: critical,
            d_c,
            distance_to_critical,
        }
    }
}

/// The critical perturbation radius and where it is attained.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Cpr {
    pub rho_c: f64,
    /// L0 + rho_c d_c.
    pub point: Complex64,
    /// Index into the value set's edges of the edge attaining it (None: V meets the line
    /// only at L0, e.g. a degenerate box).
    pub edge: Option<usize>,
    /// The value of the edge's varying parameter at the point.
    pub param_value: Option<f64>,
    /// k_N = rho_c / |1 + L0| (Eq. 22).
    pub k_n: f64,
}

/// rho_c and k_N of a value set for the critical point `critical` (-1 in the loop frame;
/// -lambda in the frame of lambda = 1, see [`CurveCache`]).
pub fn critical_perturbation(vs: &ValueSet, critical: Complex64) -> (CriticalLine, Cpr) {
    let line = CriticalLine::new(vs.l0, critical);
    let hit = vs.farthest_along(vs.l0, line.d_c);
    let k_n = (hit.alpha / line.distance_to_critical.max(MIN_RETURN_DIFFERENCE)).min(f64::MAX);
    (
        line,
        Cpr {
            rho_c: hit.alpha,
            point: hit.point,
            edge: hit.edge,
            param_value: hit.param_value,
            k_n,
        },
    )
}

/// Everything about one frequency under one controller (the IMC-PD of a lambda or any PD, PI,
/// PID): the value set C(jw) V(jw), l(w), the disk (T0 the nominal loop's), the critical line,
/// rho_c and k_N. The data the Nyquist view draws and `valueset` reports.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrequencyAnalysis {
    pub omega_rad_s: f64,
    pub value_set: ValueSet,
    /// l(w), dimensionless (the plant's: C cancels in |L - L0| / |L0|).
    pub l_mult: f64,
    /// The point of V farthest from L0, which sets l(w), and its edge.
    pub l_point: Complex64,
    pub l_edge: Option<usize>,
    /// |T0(jw)|.
    pub t0_abs: f64,
    pub disk: Disk,
    pub critical_line: CriticalLine,
    pub cpr: Cpr,
}

impl FrequencyAnalysis {
    /// The analysis at one frequency of the IMC-PD `controller`'s loops with the box.
    pub fn new(plant: &UncertainPlant, controller: &ImcPd, omega_rad_s: f64) -> Self {
        Self::of(ValueSet::new(plant, controller, omega_rad_s))
    }

    /// The analysis at one frequency of the loop `controller` makes with the box.
    pub fn with_controller(
        plant: &UncertainPlant,
        controller: &Controller,
        omega_rad_s: f64,
    ) -> Self {
        Self::of(ValueSet::with_controller(plant, controller, omega_rad_s))
    }

    /// The analysis of one value set (its frame's critical point is -1).
    pub fn of(value_set: ValueSet) -> Self {
        let bound = value_set.uncertainty_bound();
        let (critical_line, cpr) = critical_perturbation(&value_set, CRITICAL_POINT);
        let l0 = value_set.l0;
        Self {
            omega_rad_s: value_set.omega_rad_s,
            l_mult: bound.l_mult,
            l_point: bound.point,
            l_edge: bound.edge,
            t0_abs: complementary_sensitivity(l0).modulus(),
            disk: Disk {
                center: l0,
                radius: bound.radius,
            },
            critical_line,
            cpr,
            value_set,
        }
    }
}

/// Errors of the analysis inputs.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum AnalysisError {
    #[error("omega = {0} rad/s must be finite and > 0")]
    BadOmega(f64),
    #[error(
        "omega = {omega_rad_s:.4e} rad/s is outside the frequencies this family is analysed at for \
         lambda = {lambda_s} s, [{lo:.3e}, {hi:.3e}] rad/s (from 1e-6 times the range its \
         curves cover up to where w times its slowest time constant reaches 1e9)"
    )]
    OmegaOutOfRange {
        omega_rad_s: f64,
        lambda_s: f64,
        lo: f64,
        hi: f64,
    },
    #[error("frequency range: min {min} must be > 0 and below max {max}")]
    BadRange { min: f64, max: f64 },
    #[error("frequency grid needs at least 1 point, got {0}")]
    BadCount(usize),
    #[error(
        "the family's time constants and gains are too far apart: its frequency range would span \
         {decades:.0} decades (at most {max:.0})",
        max = design::MAX_DECADES
    )]
    BadScales { decades: f64 },
    #[error(
        "lambda = {lambda_s} s is outside the range this family supports, [{lo:.3e}, {hi:.3e}] s \
         (from 1e-6 times its slowest time constant max(tau+, theta+, tau0), or the nominal \
         stability limit 2 theta0/pi where that is lower but above 1e-9 times it, to 1e6 times \
         that time constant)"
    )]
    LambdaOutOfRange { lambda_s: f64, lo: f64, hi: f64 },
    #[error(
        "a member's stability limit under the IMC-PD exceeds the largest number (f64::MAX s): \
         the family's gains and time constants are too far apart (K+/K0 = {ratio:e})"
    )]
    GainRatioOverflow { ratio: f64 },
    #[error(
        "{what} would need {needed:.3e} (at most {limit:.3e}): the family's time scales and the \
         design's are too far apart for one analysis"
    )]
    TooLarge { what: Work, needed: f64, limit: f64 },
    #[error(transparent)]
    Model(#[from] crate::model::ModelError),
    #[error(transparent)]
    Controller(#[from] ControllerError),
    #[error(transparent)]
    Region(#[from] RegionError),
    #[error("cancelled")]
    Cancelled,
}

/// A search's budget that an input can exceed ([`AnalysisError::TooLarge`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Work {
    /// The loop phase a scan of the negative real axis turns through, rad (its grid has a
    /// point per 0.5 rad).
    PhaseRad,
    /// The points of the frequency lattice the peaks and the margins are read on.
    LatticePoints,
}

impl std::fmt::Display for Work {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Work::PhaseRad => "the scan of the loop's phase over its frequencies (rad)",
            Work::LatticePoints => "the frequency lattice of the peaks and margins (points)",
        })
    }
}

impl From<crate::cancel::Cancelled> for AnalysisError {
    fn from(_: crate::cancel::Cancelled) -> Self {
        AnalysisError::Cancelled
    }
}
