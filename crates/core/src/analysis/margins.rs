//! Margins of the whole family at one lambda, exact from the value sets: the worst over the
//! box of the gain margin, the phase margin, the delay margin, Ms = max |S| and Mt = max |T|,
//! each with the frequency and the plant that attain it.
//!
//! All from V(jw; lambda) = V(jw; 1) / lambda, the design search's cached value sets in the
//! frame of lambda = 1 (so a new lambda costs one pass over them):
//!
//! * Gain margin: GM = lambda / x_0, where x_0 is the largest first-crossover reach over the
//!   box ([`crate::analysis::stability_limit`]): the factor by which the loop gain may grow
//!   before the critical member's Nyquist curve passes through -1. GM > 1 exactly when every
//!   member is stable (lambda > lambda_min CDT = x_0). Infinite (null) for a delay-free box.
//! * Ms = max_w 1/dist(-1, V(jw)) = max_w lambda / dist(-lambda, V(jw; 1)): the distance from
//!   a point outside a compact set is attained on its boundary, which lies on the 12 edge
//!   images.
//! * Mt = max over V(jw) of |z / (1 + z)| = |u| / |u + lambda| in the frame of lambda = 1, on
//!   the boundary (maximum modulus), each edge image's maximum in closed form
//!   ([`crate::analysis::geometry::Shape::max_distance_ratio`]).
//! * Phase margin: each point z of V(jw) with |z| = 1 belongs to a member with a gain
//!   crossover at w, whose phase margin is pi plus its unwrapped phase there (negative for a
//!   member that is unstable, never wrapped). The worst member's lies on an edge: on the
//!   surface |L| = 1 the phase falls with tau and theta, so its minimum is at theta+ and at
//!   the largest tau the surface allows, on an edge of the box; the edge images' intersections
//!   with the unit circle give PM(w) in closed form, the worst PM = min over w.
//! * Delay margin: a member's is min over its gain crossovers of PM / w_gc, so the family's is
//!   min over w of PM(w) / w.
//!
//! The bounds they obey, whatever the family: Ms >= 1 (|S| -> 1 as w -> infinity), Mt >= 1
//! (|T(0)| = 1 for this integrating loop), and |Ms - Mt| <= 1 (S + T = 1). Where the nominal
//! loop is unstable nothing is reported (null, with the reason); where a member of the box is
//! unstable, Ms and Mt are unbounded and the delay margin undefined (null, with the reason),
//! and the phase margin is <= 0.
//!
//! Each extremum over w is taken on the search's grid, extended below and above while it sits
//! at an end (the grid is built for the smallest lambda; a large lambda moves the peaks of
//! |S| and |T| down in frequency), and refined by golden sections, as the peaks are; the plant
//! attaining it comes from the edge and the point's position on it, inside the box.
//! Assumptions: those of the module [`crate::analysis`]; the margins are those of the
//! loop broken at the plant input (L = p c), the usual ones.

use super::design::DesignSearch;
use super::geometry::Modulus;
use super::poles::gain_crossover_rad_s;
use super::{AnalysisError, Shape, ValueSet};
use crate::model::{ImcPd, PlantParams};
use crate::numerics::maxima::{extend_while_at_ends, refine_maxima_with};
use num_complex::Complex64;
use serde::Serialize;
use std::f64::consts::{FRAC_PI_2, PI};

/// Local extrema refined per margin, and golden-section steps each (the bracket of two grid
/// steps shrinks to 1e-6 of w, which moves a smooth extremum's value by about 1e-12).
const REFINED: usize = 2;
const GOLDEN_STEPS: usize = 30;

/// One margin of the family: its value (None: infinite, e.g. no member has a phase crossover),
/// the frequency and the member that attain it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FamilyMargin {
    pub value: Option<f64>,
    pub omega_rad_s: Option<f64>,
    pub plant: Option<PlantParams>,
    /// Why the value is null, or what it means where it is not an ordinary margin (a member
    /// of the box already unstable, a limit at w -> 0 or infinity); None for an ordinary
    /// margin (and then absent from the JSON).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<MarginReason>,
}

/// Why a margin is null, or what a value that is not an ordinary margin means. Serialised as
/// its sentence (the JSON's `reason`); its first word says what the value is ("infinite",
/// "unbounded", "none", "<= 0", "<= 1", or the limit it is).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, thiserror::Error)]
pub enum MarginReason {
    #[error("the nominal loop is unstable under this design: no margin of the family is defined")]
    NominalUnstable,
    #[error("the family's nominal plant is not a valid plant: no margin is defined")]
    InvalidNominal,
    #[error("infinite: no larger gain makes a member of the box unstable")]
    NoDestabilisingGain,
    #[error(
        "<= 1: a member is unstable or on the stability boundary; the value is the factor the \
         gains must shrink by to be robust (0: no smaller gain is)"
    )]
    GainBelowOne,
    #[error(
        "unbounded: a member of the box has a closed-loop pole on or right of the imaginary axis \
         (gain margin <= 1); the frequency and plant are where its loop passes through -1"
    )]
    MemberUnstable,
    #[error("<= 0: a member of the box is unstable or on the stability boundary")]
    NegativePhaseMargin,
    #[error("none: a member of the box is already unstable or on the stability boundary")]
    NoDelayMargin,
    #[error("infinite: no member of the box has a gain crossover")]
    NoGainCrossover,
    #[error("the w -> 0 limit: |T(0)| = 1 for every member (integrating loop)")]
    MtAtZero,
    #[error("the w -> infinity limit: |S| -> 1 for every member")]
    MsAtInfinity,
}

/// What the value of a margin with this reason is, in a word.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MarginKind {
    /// A number (possibly a limit or a bound: the reason says which).
    Value,
    Infinite,
    Unbounded,
    /// Not defined.
    Undefined,
}

impl MarginReason {
    /// What a null value with this reason stands for.
    pub fn null_kind(self) -> MarginKind {
        match self {
            Self::NoDestabilisingGain | Self::NoGainCrossover => MarginKind::Infinite,
            Self::MemberUnstable => MarginKind::Unbounded,
            _ => MarginKind::Undefined,
        }
    }
}

impl Serialize for MarginReason {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

/// A margin's maximum this close to its limit 1, relative, is the limit
/// ([`FamilyMargin::at_least_its_limit`]).
const LIMIT_REL: f64 = 1e-12;

impl FamilyMargin {
    /// `self` where its value is above 1 by more than [`LIMIT_REL`] (or infinite), else 1 as the limit `reason`
    /// ([`MarginReason::MsAtInfinity`], [`MarginReason::MtAtZero`]): a maximum over the frequencies of |S| or |T| of
    /// a loop whose members are all stable is never below its limit at w -> infinity (|S| -> 1,
    /// the loop strictly proper) or w -> 0 (|T(0)| = 1, the loop integrating), which no grid
    /// reaches.
    pub(super) fn at_least_its_limit(self, reason: MarginReason) -> Self {
        match self.value {
            // A maximum within rounding of the limit (|T| -> 1 from below computes as 1 + 1 ulp
            // at low frequency) is the limit.
            Some(v) if v < 1.0 + LIMIT_REL => Self {
                value: Some(1.0),
                omega_rad_s: None,
                plant: None,
                reason: Some(reason),
            },
            _ => self,
        }
    }

    pub(super) fn null(reason: MarginReason) -> Self {
        Self {
            value: None,
            omega_rad_s: None,
            plant: None,
            reason: Some(reason),
        }
    }
}

/// The worst margins over the box under one design.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FamilyMargins {
    /// The nominal loop is stable; without it no margin is given.
    pub nominal_stable: bool,
    /// Every member of the box is stable: the gain margin is > 1 (for the IMC-PD: lambda >
    /// lambda_min CDT).
    pub robust: bool,
    /// The robust gain margin along the design's ray (g C, g > 0).
    pub gain_margin: FamilyMargin,
    pub phase_margin_deg: FamilyMargin,
    pub delay_margin_s: FamilyMargin,
    pub ms: FamilyMargin,
    pub mt: FamilyMargin,
}

/// The lambda-free part of the gain margin: where V(jw; 1) reaches farthest out on the
/// negative real axis, and the member there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NegativeReach {
    pub omega_rad_s: f64,
    /// x = max_w x(w).
    pub reach: f64,
    pub plant: Option<PlantParams>,
}

impl NegativeReach {
    /// The box's critical member ([`crate::analysis::stability_limit`]): the member whose first
    /// phase crossover reaches farthest out on the negative real axis; None without any phase
    /// crossover (a delay-free box).
    pub fn of(search: &DesignSearch) -> Option<Self> {
        let c = search.critical_member()?;
        Some(Self {
            omega_rad_s: c.omega_rad_s,
            reach: c.reach_s,
            plant: Some(c.plant),
        })
    }
}

/// The 8 vertices of the box.
fn vertices(plant: &crate::model::UncertainPlant) -> Vec<PlantParams> {
    plant.param_box().vertices().to_vec()
}

fn unit(search: &DesignSearch) -> Result<ImcPd, AnalysisError> {
    Ok(ImcPd::design(&search.plant().nominal(), 1.0)?)
}

/// One quantity at one frequency (frame of lambda = 1) and the edge and fraction attaining it.
pub(super) type Attained = (f64, Option<(usize, f64)>);

/// max |S| over V(jw): lambda / dist(-lambda, V(jw; 1)), infinite where -lambda is in V.
pub(super) fn ms_at(vs: &ValueSet, lambda_s: f64, maybe_inside: bool) -> Attained {
    ms_toward(vs, Complex64::new(-lambda_s, 0.0), maybe_inside)
}

/// max |S| over V(jw) in a frame whose critical point is `critical` (the loop is
/// z / (-critical) there): |critical| / dist(critical, V), infinite where `critical` is in V.
pub(super) fn ms_toward(vs: &ValueSet, critical: Complex64, maybe_inside: bool) -> Attained {
    ms_toward_above(vs, critical, maybe_inside, f64::NEG_INFINITY)
}

/// [`ms_toward`] where only a value >= `at_least` matters: an edge whose distance bound shows
/// it cannot give |S| >= `at_least` is not evaluated. The value is [`ms_toward`]'s wherever
/// that is >= `at_least`; elsewhere it is some value below `at_least` (a lower bound of the
/// exact one).
pub(super) fn ms_toward_above(
    vs: &ValueSet,
    critical: Complex64,
    maybe_inside: bool,
    at_least: f64,
) -> Attained {
    let lambda_s = critical.modulus();
    // |S| = |critical| / d >= at_least needs d <= |critical| / at_least.
    let reach = if at_least > 0.0 {
        lambda_s / at_least
    } else {
        f64::INFINITY
    };
    if maybe_inside && vs.contains(critical) {
        return (f64::INFINITY, None);
    }
    // The edges in the order of a lower bound of their distance (an arc's from its whole
    // circle), the exact distance only while that bound can beat the best so far; then the
    // first edge attaining the minimum, as a plain scan over the edges finds it.
    let mut order: Vec<(f64, usize)> = vs
        .edges
        .iter()
        .enumerate()
        .map(|(i, e)| (distance_floor(&e.shape, critical), i))
        .collect();
    order.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut exact: Vec<(usize, f64)> = Vec::with_capacity(order.len());
    let mut least = f64::INFINITY;
    for (floor, i) in order {
        if floor > least || floor > reach {
            break;
        }
        let d = vs.edges[i].shape.distance_to(critical);
        least = least.min(d);
        exact.push((i, d));
    }
    let best = exact
        .iter()
        .filter(|(_, d)| *d == least && least < f64::INFINITY)
        .min_by_key(|(i, _)| *i)
        .map_or((f64::INFINITY, None), |&(i, d)| (d, Some(i)));
    let at = best
        .1
        .map(|i| (i, vs.edges[i].shape.nearest_fraction(critical)));
    let ms = if best.0 > 0.0 {
        lambda_s / best.0
    } else {
        f64::INFINITY
    };
    (ms, at)
}

/// max |T| over V(jw): max over the edge images of |u| / |u + lambda| (frame of lambda = 1),
/// in closed form ([`Shape::max_distance_ratio`]).
pub(super) fn mt_at(vs: &ValueSet, lambda_s: f64, maybe_inside: bool) -> Attained {
    mt_toward(vs, Complex64::new(-lambda_s, 0.0), maybe_inside)
}

/// max |T| over V(jw) in a frame whose critical point is `critical`: max over the edge images
/// of |u| / |u - critical|.
pub(super) fn mt_toward(vs: &ValueSet, critical: Complex64, maybe_inside: bool) -> Attained {
    mt_toward_above(vs, critical, maybe_inside, f64::NEG_INFINITY)
}

/// [`mt_toward`] where only a value >= `at_least` matters: an edge whose ratio bound is below
/// `at_least` is not evaluated. The value is [`mt_toward`]'s wherever that is >= `at_least`;
/// elsewhere it is some value below `at_least` (a lower bound of the exact one).
pub(super) fn mt_toward_above(
    vs: &ValueSet,
    critical: Complex64,
    maybe_inside: bool,
    at_least: f64,
) -> Attained {
    if maybe_inside && vs.contains(critical) {
        return (f64::INFINITY, None);
    }
    // The edges in the order of an upper bound of their ratio (max |u| over min |u - q|), the
    // exact ratio only while that bound can beat the best so far; then the first edge attaining
    // the maximum, as a plain scan over the edges finds it.
    let mut order: Vec<(f64, usize)> = vs
        .edges
        .iter()
        .enumerate()
        .map(|(i, e)| (ratio_ceiling(&e.shape, critical), i))
        .collect();
    order.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut exact: Vec<(usize, f64, f64)> = Vec::with_capacity(order.len());
    let mut most = 0.0;
    for (ceiling, i) in order {
        if ceiling < most || ceiling < at_least {
            break;
        }
        let (m, s) = vs.edges[i]
            .shape
            .max_distance_ratio(Complex64::new(0.0, 0.0), critical);
        if m > most {
            most = m;
        }
        exact.push((i, m, s));
    }
    exact
        .iter()
        .filter(|(_, m, _)| *m == most && most > 0.0)
        .min_by_key(|(i, _, _)| *i)
        .map_or((0.0, None), |&(i, m, s)| (m, Some((i, s))))
}

/// A lower bound of the distance from `z` to a primitive, cheaper than the distance: a
/// segment's own, an arc's circle's, each less a slack relative to the lengths involved, so
/// that rounding never lifts it above the computed distance.
fn distance_floor(shape: &Shape, z: Complex64) -> f64 {
    match *shape {
        Shape::Segment { .. } => shape.distance_to(z) * (1.0 - 1e-9),
        Shape::Arc { center, radius, .. } => {
            let v = (z - center).modulus();
            ((v - radius).abs() * (1.0 - 1e-9) - 1e-12 * (v + radius)).max(0.0)
        }
    }
}

/// An upper bound of max |u| / |u - q| over a primitive: its largest |u| (a segment's ends; an
/// arc's circle: |centre| + radius) over a lower bound of its distance from q
/// ([`distance_floor`]), with a relative slack; for an arc, also the ratio's maximum over its
/// whole circle ([`ratio_over_circle`]), the smaller of the two.
fn ratio_ceiling(shape: &Shape, q: Complex64) -> f64 {
    let top = match *shape {
        Shape::Segment { a, b } => a.modulus().max(b.modulus()),
        Shape::Arc { center, radius, .. } => center.modulus() + radius,
    };
    let floor = distance_floor(shape, q);
    let ceiling = if floor > 0.0 {
        top * (1.0 + 1e-9) / floor
    } else {
        f64::INFINITY
    };
    match *shape {
        Shape::Arc {
            center,
            radius,
            sweep_rad,
            ..
        } => {
            let circle = ceiling.min(ratio_over_circle(center, radius, q));
            if sweep_rad.abs() <= PI {
                // An arc of at most half a turn lies in the disk on its chord as diameter
                // (its points are no farther from the chord's midpoint than its ends).
                let (a, b) = (shape.point_at(0.0), shape.point_at(1.0));
                let (mid, half) = (0.5 * (a + b), 0.5 * (b - a).modulus() * (1.0 + 1e-9));
                let d = (mid - q).modulus();
                if d > half * (1.0 + 1e-6) {
                    return circle.min(mt_over_disk(mid, half, q, d) * (1.0 + 1e-8));
                }
            }
            circle
        }
        Shape::Segment { .. } => ceiling,
    }
}

/// An upper bound of max |u| / |u - q| over the circle |u - c| = r, from its image: u / (u - q)
/// = 1 + q / (u - q), and u -> 1 / (u - q) maps the circle onto the circle of centre
/// conj(c - q) / (d^2 - r^2) and radius r / |d^2 - r^2| (d = |c - q|), so the ratio's largest
/// value is |1 + q conj(c - q) / (d^2 - r^2)| + |q| r / |d^2 - r^2|. Infinite where q lies on
/// the circle or so near it that rounding could matter; a relative slack covers the rest.
fn ratio_over_circle(c: Complex64, r: f64, q: Complex64) -> f64 {
    let v = c - q;
    let d2 = v.norm_sqr();
    let den = d2 - r * r;
    if den.is_nan() || den.abs() <= 1e-6 * (d2 + r * r) {
        return f64::INFINITY;
    }
    let centre = 1.0 + q * v.conj() / den;
    (centre.modulus() + q.modulus() * r / den.abs()) * (1.0 + 1e-8)
}

/// The smallest phase margin, rad, of a member with a gain crossover at w (+inf: none here):
/// pi plus the member's unwrapped phase -pi/2 - atan(w tau) + atan(w tau0) - w theta, so an
/// unstable member's crossover below -pi gives a negative margin instead of a wrapped one.
fn pm_at(vs: &ValueSet, lambda_s: f64, maybe_inside: bool) -> Attained {
    if maybe_inside && vs.contains(Complex64::new(-lambda_s, 0.0)) {
        return (0.0, None);
    }
    let w = vs.omega_rad_s;
    let tau0 = vs.nominal().tau();
    let mut best = (f64::INFINITY, None);
    for (i, e) in vs.edges.iter().enumerate() {
        for s in unit_circle_fractions(&e.shape, lambda_s) {
            let q = vs.edge_params(i, s);
            let pm = PI + unwrapped_phase(&q, tau0, w);
            if pm < best.0 {
                best = (pm, Some((i, s)));
            }
        }
    }
    best
}

/// The continuous phase of L(jw, q) under the IMC-PD with Td = `tau0`, rad.
pub(crate) fn unwrapped_phase(q: &PlantParams, tau0: f64, omega_rad_s: f64) -> f64 {
    let w = omega_rad_s;
    -FRAC_PI_2 - (w * q.tau()).atan() + (w * tau0).atan() - w * q.theta()
}

/// What the frame's disk (centre L0, radius |L0| l, which holds V) says cheaply: whether -lambda
/// may lie in V, upper bounds of Ms and Mt, and whether V may meet |u| = lambda.
#[derive(Debug, Clone, Copy)]
pub(super) struct DiskBounds {
    pub(super) maybe_inside: bool,
    pub(super) ms: f64,
    pub(super) mt: f64,
    pub(super) maybe_crossover: bool,
}

fn disk_bounds(l0: Complex64, l_mult: f64, lambda_s: f64) -> DiskBounds {
    disk_bounds_toward(l0, l_mult, Complex64::new(-lambda_s, 0.0))
}

/// [`disk_bounds`] in a frame whose critical point is `critical` (the unit circle of the loop
/// is |u| = |critical| there).
pub(super) fn disk_bounds_toward(l0: Complex64, l_mult: f64, critical: Complex64) -> DiskBounds {
    // A little slack: the bounds only decide what to skip.
    let lambda_s = critical.modulus();
    let r = l0.modulus() * l_mult * (1.0 + 1e-9) + 1e-300;
    let d = (l0 - critical).modulus();
    let c = l0.modulus();
    let maybe_inside = d <= r;
    DiskBounds {
        maybe_inside,
        ms: if maybe_inside {
            f64::INFINITY
        } else {
            lambda_s / (d - r)
        },
        mt: if maybe_inside {
            f64::INFINITY
        } else {
            mt_over_disk(l0, r, critical, d).min((c + r) / (d - r))
        },
        maybe_crossover: c - r <= lambda_s && lambda_s <= c + r,
    }
}

/// max |u| / |u - q| over the disk |u - l0| <= r that does not hold q (d = |l0 - q| > r),
/// exactly: u / (u - q) = 1 + q / (u - q), and u -> 1 / (u - q) maps the disk onto the disk of
/// centre conj(l0 - q) / (d^2 - r^2) and radius r / (d^2 - r^2), so the image of the whole map
/// is the disk of centre 1 + q conj(l0 - q) / (d^2 - r^2) and radius |q| r / (d^2 - r^2), whose
/// largest modulus is |centre| + radius (with a relative slack: a bound only decides what to
/// skip).
fn mt_over_disk(l0: Complex64, r: f64, q: Complex64, d: f64) -> f64 {
    let den = (d - r) * (d + r);
    let centre = 1.0 + q * (l0 - q).conj() / den;
    (centre.modulus() + q.modulus() * r / den) * (1.0 + 1e-9)
}

/// Where a primitive of V(jw; 1) meets |u| = lambda (the unit circle of the loop at lambda):
/// its intersections, and for an arc lying on that circle (a theta-edge of that radius) its
/// point nearest to -lambda.
pub(super) fn unit_circle_fractions(shape: &Shape, lambda_s: f64) -> Vec<f64> {
    unit_circle_fractions_toward(shape, Complex64::new(-lambda_s, 0.0))
}

/// [`unit_circle_fractions`] in a frame whose critical point is `critical`: the circle
/// |u| = |critical|, and for an arc on it the point nearest to `critical`.
pub(super) fn unit_circle_fractions_toward(shape: &Shape, critical: Complex64) -> Vec<f64> {
    let lambda_s = critical.modulus();
    if let Shape::Arc { center, radius, .. } = *shape
        && center.modulus() <= 1e-12 * radius
        && (radius - lambda_s).abs() <= 1e-12 * lambda_s
    {
        return vec![shape.nearest_fraction(critical)];
    }
    shape.intersect_circle(Complex64::new(0.0, 0.0), lambda_s)
}

/// The worst margins of the family at `lambda_s`; `reach`: [`NegativeReach::of`] the same
/// search (lambda-free: computed once per family).
///
/// Where the nominal loop is unstable every margin is null with the reason. Where a member of
/// the box is unstable (lambda <= lambda_min CDT, gain margin <= 1), Ms and Mt are unbounded
/// and the delay margin is null, each with the reason, and the phase margin is the worst
/// member's, <= 0. Otherwise Ms >= 1 (its w -> infinity limit) and Mt >= 1 (its w -> 0 limit),
/// searched over the grid extended below and above while the maximum sits at an end, and each
/// evaluated at the other's frequency as well, so |Ms - Mt| <= 1 holds as it must
/// (S + T = 1 at every point of V).
pub fn family_margins(
    search: &DesignSearch,
    reach: Option<&NegativeReach>,
    lambda_s: f64,
) -> Result<FamilyMargins, AnalysisError> {
    let lambda_s = search.check_lambda(lambda_s)?;
    let plant = search.plant();
    let nominal_stable = super::nominal_stable(&plant.nominal(), lambda_s);
    if !nominal_stable {
        let null = FamilyMargin::null(MarginReason::NominalUnstable);
        return Ok(FamilyMargins {
            nominal_stable,
            robust: false,
            gain_margin: null,
            phase_margin_deg: null,
            delay_margin_s: null,
            ms: null,
            mt: null,
        });
    }
    let robust = search.verdicts(lambda_s).cdt.is_robust();
    // Where a member is unstable: the one whose loop passes through -1 at lambda.
    let event = if robust {
        None
    } else {
        search.event_at(lambda_s)
    };
    let gain_margin = match reach {
        Some(r) if r.reach > 0.0 => FamilyMargin {
            value: Some(lambda_s / r.reach),
            omega_rad_s: Some(r.omega_rad_s),
            plant: r.plant,
            reason: (!robust).then_some(MarginReason::GainBelowOne),
        },
        _ => FamilyMargin::null(MarginReason::NoDestabilisingGain),
    };
    let unit = unit(search)?;
    let frames = search.cache().frames();
    let grid = &search.cache().grid.omega_rad_s;
    let mut order: Vec<usize> = (0..grid.len()).collect();
    order.sort_by(|&a, &b| grid[a].total_cmp(&grid[b]));
    let bounds: Vec<DiskBounds> = order
        .iter()
        .map(|&i| disk_bounds(frames[i].value_set.l0, frames[i].l_mult, lambda_s))
        .collect();
    let vs_of = |k: usize| &frames[order[k]].value_set;
    let at_w = |w: f64| ValueSet::new(plant, &unit, w);
    let finite = |v: f64| v.is_finite().then_some(v);
    let (ms, mt) = if robust {
        // A maximum over w: exact values only where the disk's bound can beat the best so far
        // (the others cannot be the maximum and count as -inf), extended below and above the
        // grid while the maximum sits at an end, then refined by golden sections.
        let maximum = |bound: fn(&DiskBounds) -> f64,
                       exact: fn(&ValueSet, f64, bool) -> Attained|
         -> (f64, f64) {
            let mut by_bound: Vec<usize> = (0..order.len()).collect();
            by_bound.sort_by(|&a, &b| bound(&bounds[b]).total_cmp(&bound(&bounds[a])));
            let mut values = vec![f64::NEG_INFINITY; order.len()];
            let mut best = f64::NEG_INFINITY;
            for k in by_bound {
                if bound(&bounds[k]) < best {
                    break;
                }
                let v = exact(vs_of(k), lambda_s, bounds[k].maybe_inside).0;
                values[k] = v;
                best = best.max(v);
            }
            let mut samples: Vec<(f64, f64)> = order
                .iter()
                .zip(&values)
                .map(|(&i, &v)| (grid[i], v))
                .collect();
            let value = |w: f64| exact(&at_w(w), lambda_s, true).0;
            extend_while_at_ends(&mut samples, &value);
            refine_maxima_with(&samples, value, REFINED, GOLDEN_STEPS)
        };
        let (w_ms, ms_value) = maximum(|b| b.ms, ms_at);
        let (w_mt, mt_value) = maximum(|b| b.mt, mt_at);
        // Each at the other's frequency too (|S| >= |T| - 1 at the same point of V).
        let ms_there = ms_at(&at_w(w_mt), lambda_s, true).0;
        let mt_there = mt_at(&at_w(w_ms), lambda_s, true).0;
        let (w_ms, ms_value) = if ms_there > ms_value {
            (w_mt, ms_there)
        } else {
            (w_ms, ms_value)
        };
        let (w_mt, mt_value) = if mt_there > mt_value {
            (w_ms, mt_there)
        } else {
            (w_mt, mt_value)
        };
        let attained = |w: f64, v: f64, exact: fn(&ValueSet, f64, bool) -> Attained| {
            let vs = at_w(w);
            FamilyMargin {
                value: finite(v),
                omega_rad_s: Some(w),
                plant: exact(&vs, lambda_s, true)
                    .1
                    .map(|(i, s)| vs.edge_params(i, s)),
                reason: None,
            }
        };
        (
            attained(w_ms, ms_value, ms_at).at_least_its_limit(MarginReason::MsAtInfinity),
            attained(w_mt, mt_value, mt_at).at_least_its_limit(MarginReason::MtAtZero),
        )
    } else {
        let at = event.or(search.critical_member());
        let unbounded = FamilyMargin {
            value: None,
            omega_rad_s: at.map(|c| c.omega_rad_s),
            plant: at.map(|c| c.plant),
            reason: Some(MarginReason::MemberUnstable),
        };
        (unbounded, unbounded)
    };
    // Minima of PM and PM / w, over the frequencies where V may meet the unit circle (+inf
    // elsewhere): the negated values' maxima.
    let pm_values: Vec<Attained> = (0..order.len())
        .map(
            |k| match bounds[k].maybe_crossover || bounds[k].maybe_inside {
                true => pm_at(vs_of(k), lambda_s, bounds[k].maybe_inside),
                false => (f64::INFINITY, None),
            },
        )
        .collect();
    let any_crossover = pm_values.iter().any(|v| v.0.is_finite());
    let minimum = |per_w: fn(f64, f64) -> f64| {
        let samples: Vec<(f64, f64)> = order
            .iter()
            .zip(&pm_values)
            .map(|(&i, v)| (grid[i], -per_w(v.0, grid[i])))
            .collect();
        let at = |w: f64| pm_at(&at_w(w), lambda_s, true);
        let (w, v) = refine_maxima_with(&samples, |w| -per_w(at(w).0, w), REFINED, GOLDEN_STEPS);
        let vs = at_w(w);
        let q = pm_at(&vs, lambda_s, true)
            .1
            .map(|(i, s)| vs.edge_params(i, s));
        (w, -v, q)
    };
    // The vertices' own gain crossovers, exact (a thin box, one member, meets the unit circle
    // only there).
    let controller = ImcPd::design(&plant.nominal(), lambda_s)?;
    let vertices: Vec<(f64, f64, PlantParams)> = vertices(plant)
        .into_iter()
        .filter_map(|q| {
            let w = gain_crossover_rad_s(&q, &controller)?;
            Some((w, PI + unwrapped_phase(&q, plant.nominal().tau(), w), q))
        })
        .collect();
    let none = FamilyMargin::null(MarginReason::NoGainCrossover);
    let (mut pm, mut dm) = if any_crossover {
        let (w_pm, pm, q_pm) = minimum(|pm, _| pm);
        let (w_dm, dm, q_dm) = minimum(|pm, w| pm / w);
        (
            FamilyMargin {
                value: finite(pm.to_degrees()),
                omega_rad_s: Some(w_pm),
                plant: q_pm,
                reason: None,
            },
            FamilyMargin {
                value: finite(dm),
                omega_rad_s: Some(w_dm),
                plant: q_dm,
                reason: None,
            },
        )
    } else {
        (none, none)
    };
    for &(w, pm_rad, q) in &vertices {
        let deg = pm_rad.to_degrees();
        if pm.value.is_none_or(|v| deg < v) {
            pm = FamilyMargin {
                value: Some(deg),
                omega_rad_s: Some(w),
                plant: Some(q),
                reason: None,
            };
        }
        if dm.value.is_none_or(|v| pm_rad / w < v) {
            dm = FamilyMargin {
                value: Some(pm_rad / w),
                omega_rad_s: Some(w),
                plant: Some(q),
                reason: None,
            };
        }
    }
    if !robust {
        // A member with L(jw) = -1 has a phase margin of 0 at that w: the worst is <= 0.
        if let Some(e) = event
            && pm.value.is_none_or(|v| v > 0.0)
        {
            pm = FamilyMargin {
                value: Some(0.0),
                omega_rad_s: Some(e.omega_rad_s),
                plant: Some(e.plant),
                reason: None,
            };
        }
        pm.reason = Some(MarginReason::NegativePhaseMargin);
        dm = FamilyMargin::null(MarginReason::NoDelayMargin);
    }
    Ok(FamilyMargins {
        nominal_stable,
        robust,
        gain_margin,
        phase_margin_deg: pm,
        delay_margin_s: dm,
        ms,
        mt,
    })
}
