//! The region of robust controllers in a plane of gains: for each of N rays of the plane, the
//! gains at which the nominal plant alone, the whole box (exact, CDT: zero exclusion) and the
//! disk test (conservative) give a stable loop.
//!
//! # The planes
//! * PD: points (Kp, Kd) of C = Kp + Kd s/(Tf s + 1);
//! * PI: points (Kp, Ki) of C = Kp + Ki/s;
//! * PID: points (Kp, Kd) of C = Kp + Ki/s + Kd s/(Tf s + 1) at a fixed Ki.
//!
//! Every ray starts at the plane's origin: the point g d (g > 0) of ray d is the controller
//! [`Plane::controller_at`]. The N directions are spread evenly in angle in the plane scaled by
//! [`Plane::axis_scale`] (Kd in units of tau0, Ki in units of 1/(tau0 + theta0)), at angles
//! -pi/2 + 2 pi (i + 1/2)/N: no ray lies on an axis, so every ray's controller exists (the
//! controller refuses Kp = Ki = 0: on the PD plane's Kd axis the closed loop keeps a pole at
//! s = 0, which makes that axis a boundary of every region). [`RegionRay::direction`] is the
//! ray's unit vector in the plane's own axes.
//!
//! # Rays where the loop scales (PD, PI): zero exclusion along the ray
//! On the PD and PI planes the controller at g d is g C1 with C1 the controller at d, so the
//! loop is L = g C1 p: the ray is a gain ray ([`super::gain_ray`]), and its robustly stable
//! gains follow exactly from where the value sets C1(jw) V(jw) reach on the negative real axis
//! (a member has a root at jw iff -1/g lies in its loop's value, and the gaps of that set of
//! gains are robustly stable iff the nominal loop is stable at one gain inside). The box's
//! boundary along the ray is therefore the gain ray's, within its own precision, and the ray
//! through a controller C crosses the boundary at g = the robust gain margin of C.
//!
//! # Rays where it does not (PID at a fixed Ki): the D-partition along a line
//! At fixed Ki != 0 the gains do not scale. At w > 0 a member p(., q) has a closed-loop root at
//! jw iff C(jw) = -1/p(jw, q); with C = Ki/(jw) + Kp + Kd jw/(1 + jw Tf) the left side is a
//! real-linear, invertible map of (Kp, Kd) (Im fixes Kd, Re then Kp), so the controllers with
//! such a root form the image of the inverted value set {-1/p(jw, q)} - Ki/(jw): the
//! D-partition of the box. Along the ray C = C_B + t D (C_B = Ki/s, D = d1 + d2 s/(Tf s + 1))
//! that reads u(t) = -C_B(jw) - t D(jw) in U(jw) = {1/p(jw, q) : q in the box}, with
//! 1/p(jw, q) = jw (1 + jw tau) e^{jw theta} / K. U(jw)'s boundary lies on the images of the
//! box's 12 edges (the inversion maps V's boundary onto U's), and each is elementary: a K edge
//! is a segment on a ray from 0 (u ~ 1/K), a tau edge a segment (u is affine in tau), a theta
//! edge an arc about 0 of radius w sqrt(1 + w^2 tau^2)/K. So the line's intersections with
//! them are closed forms (a 2 x 2 system, a quadratic), and membership is exact: u lies in U
//! iff some alpha = atan(w tau) in [atan(w tau-), atan(w tau+)] has cos alpha in
//! [w/(K+ |u|), w/(K- |u|)] and alpha - 2 pi k in [arg u - pi/2 - w theta+,
//! arg u - pi/2 - w theta-] for an integer k. The set of t with a root at jw is then a union of intervals
//! between consecutive intersections, exact at each w. Over w those intervals move
//! continuously; the union is taken on a grid subdivided until consecutive intervals overlap
//! (so that no false gap opens between samples), and each end of the union is refined by a
//! golden-section search over w between its grid neighbours. Zero exclusion then applies as on
//! a gain ray: between the gains where some member has a root on the imaginary axis, every
//! member has as many right half-plane roots as the nominal (none comes from infinity: the
//! loop is strictly proper). A real root passes through s = 0 only where Delta(0) = K Ki(t)
//! vanishes (K Kp(t) on a line without Ki), for every member at the same t: there the
//! nominal's count changes by one and its stable gains end.
//!
//! The nominal's stable gains along the line: the nominal has a root at jw where
//! Im((1/p0 + C_B) conj D) = 0 with t = -Re((1/p0 + C_B) conj D)/|D|^2 > 0 (roots found by
//! bisection on a grid fine in every phase). The count Z(t) of right half-plane roots starts at
//! the base C_B's count (from the gain ray of Ki/s) and changes by 2 at each crossing, up where
//! Re ds/dt > 0 with ds/dt = -D p0 / (dL/ds), dL/ds = -j dL(jw)/dw. Frequencies are scanned,
//! a decade at a time both ways from 1e-3 / T to 1e3 / T' (T, T' the slowest and fastest time
//! scales of the family and the controllers), until a lower bound of t at every crossing
//! beyond, (| |1/p| - |C_B| |) / |D| over the box, exceeds the top of the nominal's stable gains
//! found so far, or, where none is found, four times the largest t of a crossing that moves a
//! pair left (only there can a stable gap open; the right-moving crossings at high w, whose t
//! grows with w, would otherwise keep the scan going to its phase limit) (assumption: no
//! stable interval of the nominal starts above that bound; as t -> infinity with theta0 > 0
//! each new crossing lies at high w, where ds/dt ~ 1/(t theta0) moves a pair to the right).
//!
//! # The disk test along a ray, exact at each w
//! With L0 = (C_B + t D) p0 = alpha + t beta (alpha = 0 on a scaling ray) and l(w) the plant's
//! relative uncertainty (independent of C: C cancels in |L - L0|/|L0|), the test fails at w iff
//! |L0| l > |1 + L0|, i.e. iff
//! (l^2 - 1)|beta|^2 t^2 + 2 t (l^2 Re(alpha conj beta) - Re((1 + alpha) conj beta)) +
//! l^2 |alpha|^2 - |1 + alpha|^2 > 0,
//! a quadratic inequality in t: on a scaling ray with l < 1 it fails exactly between the roots
//! t = (-Re beta -+ sqrt(Re(beta)^2 - |beta|^2 (1 - l^2))) / (|beta|^2 (1 - l^2)), which exist
//! where Re beta < 0 and cos^2 arg beta >= 1 - l^2. The disk's robust gains are the box's
//! robust gains (the disk holds V, so the disk test never passes where zero exclusion fails)
//! minus the union over w of those failing sets, on a lattice of frequencies shared by all the
//! rays (l computed once per lattice point, exactly) plus each ray's nominal crossings (where
//! the failing set opens first for a thin box), each end refined by a golden-section search
//! with l computed exactly. Frequencies follow the family and the controller: from 1e-3 / T up
//! to where (|alpha| + t_max |beta|) (1 + l_cap) < 1 (there |L0| l < 1 - |L0| <= |1 + L0|),
//! with t_max the largest finite robust gain of the ray and l_cap = K+/K0 |1 + jw tau0| /
//! |1 + jw tau-| + 1 >= l.
//!
//! Below the lattice, on a scaling ray, the failing sets keep going: far below every time scale
//! beta ~ -K0 Ki1 / w^2 (with Ki, nearly real and negative) or K0 Kp1 / (jw) (without), and
//! l -> l(0), so the failing set at w is the one at the lattice's lowest frequency w_lo
//! scaled by (w / w_lo)^2 (or w / w_lo), to O(w T). Its ends move continuously to 0 as w -> 0,
//! so the union of the sets below w_lo covers every gain between 0 and the top of the set at
//! w_lo: where that set is not empty, the disk test fails for every smaller gain too. On a PI
//! ray the nominal's phase margin tends to 0 with the gain, so where l(0) > 0 |T0| l grows
//! without bound and the disk region keeps away from the origin; without Ki the set at low
//! frequency is empty unless l(0) is near 1.
//!
//! # The IMC-PD line
//! On the PD plane with Tf = 0 the IMC-PD of lambda is the point (1, tau0)/(lambda K0): a ray
//! of the plane with g proportional to 1/lambda. Its robust gains (0, g*) give
//! lambda_min (CDT) = 1/(g* K0 u1), u = the ray's unit direction, and likewise for the disk.
//!
//! Assumptions: the box is connected and its nominal lies in it; the loop is strictly proper
//! ([`Controller::check_loop`]); on the PID plane, the stop rule above.

use super::gain_ray::{GainBoundary, GainInterval, gain_ray};
use super::{AnalysisError, ValueSet};
use crate::cancel::CancelToken;
use crate::model::{Controller, ControllerError, PlantParams, UncertainPlant};
use crate::numerics::bisection::{Midpoint, root};
use crate::numerics::grid::{intervals, log_between, log_point};
use crate::numerics::maxima::golden_max;
use num_complex::Complex64;
use serde::{Deserialize, Serialize};
use std::f64::consts::{FRAC_PI_2, PI, TAU};

mod runner;
pub use runner::RegionRunner;

/// The fewest and most rays a region may have.
pub const MIN_RAYS: usize = 4;
pub const MAX_RAYS: usize = 16_384;
/// Points per decade of the frequency lattice.
const LATTICE_PER_DECADE: f64 = 200.0;
/// Golden-section steps refining an end over w.
const GOLDEN_STEPS: usize = 40;
/// The lowest frequency: LOW_FACTOR / (slowest time scale).
const LOW_FACTOR: f64 = 1e-3;
/// The initial highest frequency of a line's scan: HIGH_FACTOR / (fastest time scale).
const HIGH_FACTOR: f64 = 1e3;
/// Decades a line's scan may extend each way.
const MAX_DECADES: usize = 30;
/// Largest phase change across one grid step of a line's scan, rad.
const MAX_PHASE_STEP: f64 = 0.5;
/// The most delay phase w theta+ a line's scan covers, rad.
const MAX_PHASE_RAD: f64 = 2e5;
/// A gap narrower than NARROW relative is checked again at frequencies between its ends'; one
/// narrower than SLIVER relative is rounding and dropped.
const NARROW: f64 = 1e-3;
const SLIVER: f64 = 1e-9;
/// Halvings of a grid step while consecutive sampled intervals do not overlap.
const MAX_SPLITS: usize = 12;

/// Why a region is refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RegionError {
    #[error("rays = {0} must be within {MIN_RAYS} ..= {MAX_RAYS}")]
    BadRays(usize),
    #[error("Ki = {0} must be a finite number, 0 or within 1e-100 ..= 1e100 in magnitude")]
    BadKi(f64),
    #[error("Tf = {0} s must be finite, >= 0 and at most 1e100")]
    BadFilter(f64),
    #[error("the PI plane has no derivative term: Tf = {0} s must be 0")]
    FilterWithoutDerivative(f64),
}

/// Which plane of gains.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum PlaneKind {
    /// (Kp, Kd).
    Pd,
    /// (Kp, Ki).
    Pi,
    /// (Kp, Kd) at a fixed Ki (1/s).
    Pid { ki: f64 },
}

/// A plane of controllers: its kind and the derivative filter Tf (s) of its points.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Plane {
    pub kind: PlaneKind,
    pub tf_s: f64,
}

impl Plane {
    pub fn pd(tf_s: f64) -> Self {
        Self {
            kind: PlaneKind::Pd,
            tf_s,
        }
    }
    pub fn pi() -> Self {
        Self {
            kind: PlaneKind::Pi,
            tf_s: 0.0,
        }
    }
    pub fn pid(ki: f64, tf_s: f64) -> Self {
        Self {
            kind: PlaneKind::Pid { ki },
            tf_s,
        }
    }

    /// The names of the axes: ["Kp", "Kd"] or ["Kp", "Ki"].
    pub fn axes(&self) -> [&'static str; 2] {
        match self.kind {
            PlaneKind::Pi => ["Kp", "Ki"],
            _ => ["Kp", "Kd"],
        }
    }

    /// Checks Ki and Tf.
    pub fn check(&self) -> Result<(), RegionError> {
        if !(self.tf_s.is_finite() && (0.0..=1e100).contains(&self.tf_s)) {
            return Err(RegionError::BadFilter(self.tf_s));
        }
        match self.kind {
            PlaneKind::Pi if self.tf_s != 0.0 => {
                Err(RegionError::FilterWithoutDerivative(self.tf_s))
            }
            PlaneKind::Pid { ki }
                if !(ki.is_finite() && (ki == 0.0 || (1e-100..=1e100).contains(&ki.abs()))) =>
            {
                Err(RegionError::BadKi(ki))
            }
            _ => Ok(()),
        }
    }

    /// The controller at `point` of the plane.
    pub fn controller_at(&self, point: [f64; 2]) -> Result<Controller, ControllerError> {
        let [a, b] = point;
        match self.kind {
            PlaneKind::Pd => Controller::pd(a, b, self.tf_s),
            PlaneKind::Pi => Controller::pi(a, b),
            PlaneKind::Pid { ki } => Controller::pid(a, ki, b, self.tf_s),
        }
    }

    /// Whether the controller at g d is g times the controller at d (PD, PI, PID with Ki = 0).
    pub fn scales_from_origin(&self) -> bool {
        !matches!(self.kind, PlaneKind::Pid { ki } if ki != 0.0)
    }

    /// The scales of the axes the rays' angles are spread in: [1, tau0] on a (Kp, Kd) plane,
    /// [1, 1/(tau0 + theta0)] on the PI plane.
    pub fn axis_scale(&self, plant: &UncertainPlant) -> [f64; 2] {
        let n = &plant.nominal;
        match self.kind {
            PlaneKind::Pi => [1.0, 1.0 / (n.tau + n.theta)],
            _ => [1.0, n.tau],
        }
    }

    /// The unit direction (in the plane's axes) of ray `i` of `rays` (module docs).
    pub fn direction(&self, plant: &UncertainPlant, i: usize, rays: usize) -> [f64; 2] {
        let phi = -FRAC_PI_2 + TAU * (i as f64 + 0.5) / rays as f64;
        let [sx, sy] = self.axis_scale(plant);
        unit([sx * phi.cos(), sy * phi.sin()])
    }

    /// The coefficients (Kp, Ki, Kd) of the point `p` of the plane, without the fixed Ki.
    fn gains_of(&self, p: [f64; 2]) -> Gains {
        match self.kind {
            PlaneKind::Pi => Gains {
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

fn unit(v: [f64; 2]) -> [f64; 2] {
    let n = v[0].hypot(v[1]);
    [v[0] / n, v[1] / n]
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
    /// end of the next ray (in angle) while both rays have as many ends; a polyline ends where
    /// the number changes, and closes where it never does.
    pub fn boundary_polylines(&self) -> Vec<BoundaryPolyline> {
        let mut out = Vec::new();
        for set in RegionSet::ALL {
            let ends = self.ends(set);
            let n = ends.len();
            if n == 0 {
                continue;
            }
            let start = (0..n).find(|&i| ends[i].len() != ends[(i + n - 1) % n].len());
            let closed = start.is_none();
            let start = start.unwrap_or(0);
            let mut open: Vec<Vec<[f64; 2]>> = Vec::new();
            for step in 0..n {
                let e = &ends[(start + step) % n];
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
            for mut points in open {
                if closed && let Some(&first) = points.first() {
                    points.push(first);
                }
                out.push(BoundaryPolyline { set, points });
            }
        }
        out
    }
}

/// The finite ends (g > 0) of a list of intervals, ascending.
fn interval_ends(intervals: &[GainInterval]) -> Vec<f64> {
    let mut out = Vec::new();
    for i in intervals {
        if i.lo > 0.0 {
            out.push(i.lo);
        }
        if let Some(h) = i.hi {
            out.push(h);
        }
    }
    out
}

/// Kp, Ki, Kd of a controller or a direction (Tf is the plane's).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Gains {
    kp: f64,
    ki: f64,
    kd: f64,
}

impl Gains {
    fn at(&self, tf_s: f64, w: f64) -> Complex64 {
        let jw = Complex64::new(0.0, w);
        self.kp + self.ki / jw + self.kd * jw / (1.0 + jw * tf_s)
    }

    /// An upper bound of |C(jw)|.
    fn bound(&self, tf_s: f64, w: f64) -> f64 {
        self.kp.abs() + self.ki.abs() / w + self.kd.abs() * w / (w * tf_s).hypot(1.0)
    }
}

/// A ray's controllers C(t) = C_B + t D, and what its disk test needs.
#[derive(Debug, Clone)]
struct RayCore {
    direction: [f64; 2],
    base: Gains,
    dir: Gains,
    box_intervals: Vec<GainInterval>,
    nominal_intervals: Vec<GainInterval>,
    /// Frequencies the disk test is also evaluated at (the nominal's crossings).
    extra_omega_rad_s: Vec<f64>,
    /// The lowest frequency and the highest that can matter to the disk test.
    omega_range_rad_s: [f64; 2],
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

/// The IMC-PD line from its ray: g = 1/(lambda K0 u1).
fn imc_line(plant: &UncertainPlant, ray: &RegionRay) -> ImcLine {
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

/// The nominal's and the box's intervals along one ray.
/// The inputs checked, then the rays' directions and, where the plane has it, the IMC-PD
/// line's last (the flag says so).
fn checked_directions(
    plant: &UncertainPlant,
    plane: &Plane,
    rays: usize,
) -> Result<(Vec<[f64; 2]>, bool), AnalysisError> {
    plane.check()?;
    if !(MIN_RAYS..=MAX_RAYS).contains(&rays) {
        return Err(RegionError::BadRays(rays).into());
    }
    plant.nominal.validate()?;
    let mut directions: Vec<[f64; 2]> =
        (0..rays).map(|i| plane.direction(plant, i, rays)).collect();
    let imc = plane.scales_from_origin() && plane.kind != PlaneKind::Pi && plane.tf_s == 0.0;
    if imc {
        directions.push(unit([1.0, plant.nominal.tau]));
    }
    Ok((directions, imc))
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

/// The PID plane's rays share their base Ki/s: its unstable root count, once for all rays
/// (None on the planes that scale from the origin).
fn base_roots_of(plant: &UncertainPlant, plane: &Plane) -> Result<Option<i64>, AnalysisError> {
    Ok(match plane.kind {
        PlaneKind::Pid { ki } if !plane.scales_from_origin() => Some(base_unstable_roots(
            plant,
            &Controller::pid(0.0, ki, 0.0, 0.0)?,
        )?),
        _ => None,
    })
}

/// `base_roots`: on the PID plane, Z(0) under its base Ki/s (computed once for all its rays;
/// None: computed here).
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

fn ray_intervals(
    plant: &UncertainPlant,
    plane: &Plane,
    direction: [f64; 2],
    base_roots: Option<i64>,
) -> Result<RayCore, AnalysisError> {
    let dir = plane.gains_of(direction);
    if plane.scales_from_origin() {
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
        let PlaneKind::Pid { ki } = plane.kind else {
            unreachable!("only the PID plane at Ki != 0 does not scale")
        };
        let base = Controller::pid(0.0, ki, 0.0, 0.0)?;
        let roots = match base_roots {
            Some(z) => z,
            None => base_unstable_roots(plant, &base)?,
        };
        let line = Line::with_base_roots(plant, base, dir, plane.tf_s, roots)?;
        let core = line.analyse()?;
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

/// The nominal's right half-plane roots under the base controller `base` of a line (from its
/// gain ray at g = 1).
fn base_unstable_roots(plant: &UncertainPlant, base: &Controller) -> Result<i64, AnalysisError> {
    base.check_loop(plant)?;
    Ok(gain_ray(plant, base)?.unstable_roots_at(1.0))
}

/// A line of controllers C(t) = C_B + t D with a base controller C_B (module docs: the
/// D-partition along a line). Public so that the D-partition can be checked against the gain
/// rays on the PD plane ([`Line::pd_through`]).
pub struct Line<'a> {
    plant: &'a UncertainPlant,
    base: Gains,
    dir: Gains,
    tf_s: f64,
    /// Z at t = 0: the base's right half-plane roots.
    base_unstable_roots: i64,
    slow_s: f64,
    fast_s: f64,
}

/// A nominal crossing of a line: (w, t, the change of Z: +2 or -2 for a pair at +-jw, +1 or -1
/// for a real root through s = 0).
type LineCrossing = (f64, f64, i64);

/// (box intervals, nominal intervals, nominal crossing frequencies, frequency range).
type LineResult = (Vec<GainInterval>, Vec<GainInterval>, Vec<f64>, [f64; 2]);

impl<'a> Line<'a> {
    fn new(
        plant: &'a UncertainPlant,
        base: Controller,
        dir: Gains,
        tf_s: f64,
    ) -> Result<Self, AnalysisError> {
        let roots = base_unstable_roots(plant, &base)?;
        Self::with_base_roots(plant, base, dir, tf_s, roots)
    }

    /// [`Line::new`] with the base's right half-plane root count Z(0) given
    /// ([`base_unstable_roots`]: the same for every line of a plane through one base).
    fn with_base_roots(
        plant: &'a UncertainPlant,
        base: Controller,
        dir: Gains,
        tf_s: f64,
        base_unstable_roots: i64,
    ) -> Result<Self, AnalysisError> {
        base.check_loop(plant)?;
        if dir.kd != 0.0 && tf_s == 0.0 {
            // The line's controllers have the direction's derivative term.
            Controller::pd(1.0, dir.kd, 0.0)?.check_loop(plant)?;
        }
        let (n, b) = (&plant.nominal, &plant.param_box);
        let mut scales = vec![b.tau.hi, b.tau.lo, n.tau, tf_s];
        if b.theta.hi > 0.0 {
            scales.push(b.theta.hi);
        }
        scales.extend(base.time_scales_s());
        for (x, y) in [
            (dir.kd, dir.kp),
            (dir.kp, base.ki()),
            (base.kd(), dir.kp),
            (dir.kd, base.kp()),
        ] {
            if x != 0.0 && y != 0.0 {
                scales.push((x / y).abs());
            }
        }
        scales.retain(|t| t.is_finite() && *t > 0.0);
        let slow_s = scales.iter().copied().fold(0.0, f64::max);
        let fast_s = scales.iter().copied().fold(f64::INFINITY, f64::min);
        Ok(Self {
            plant,
            base: Gains {
                kp: base.kp(),
                ki: base.ki(),
                kd: base.kd(),
            },
            dir,
            tf_s,
            base_unstable_roots,
            slow_s,
            fast_s,
        })
    }

    /// The line through the PD controller `base` in the direction (dkp, dkd): used by the tests
    /// to check the D-partition against the gain rays on the PD plane.
    pub fn pd_through(
        plant: &'a UncertainPlant,
        base: &Controller,
        direction: [f64; 2],
    ) -> Result<Self, AnalysisError> {
        Self::new(
            plant,
            *base,
            Gains {
                kp: direction[0],
                ki: 0.0,
                kd: direction[1],
            },
            base.tf_s(),
        )
    }

    /// The box's robustly stable gains t along the line and the nominal's.
    pub fn intervals(&self) -> Result<(Vec<GainInterval>, Vec<GainInterval>), AnalysisError> {
        let (r, n, _, _) = self.analyse()?;
        Ok((r, n))
    }

    fn args(&self, w: f64) -> [f64; 2] {
        [self.cb(w).arg(), self.cd(w).arg()]
    }

    fn cb(&self, w: f64) -> Complex64 {
        self.base.at(self.tf_s, w)
    }
    fn cd(&self, w: f64) -> Complex64 {
        self.dir.at(self.tf_s, w)
    }

    /// Im and Re of (1/p0 + C_B) conj D: the nominal crosses where Im = 0, at t = -Re/|D|^2.
    fn nominal_residual(&self, w: f64) -> (f64, f64) {
        let n = &self.plant.nominal;
        let z = (inverse_plant(n, w) + self.cb(w)) * self.cd(w).conj();
        (z.im, -z.re / self.cd(w).norm_sqr())
    }

    /// A lower bound of t at any crossing of a member at w.
    fn box_gain_bound(&self, w: f64) -> f64 {
        let b = &self.plant.param_box;
        let u_min = w * (w * b.tau.lo).hypot(1.0) / b.k.hi;
        let u_max = w * (w * b.tau.hi).hypot(1.0) / b.k.lo;
        let cb = self.cb(w).norm();
        (cb - u_max).max(u_min - cb).max(0.0) / self.dir.bound(self.tf_s, w)
    }

    /// Whether a scan up to `w` stays within [`MAX_PHASE_RAD`] of delay phase (beyond, the
    /// family's and the controller's time scales are too far apart for one scan).
    fn phase_allows(&self, w: f64) -> bool {
        w * self.plant.param_box.theta.hi <= MAX_PHASE_RAD
    }

    /// The nominal's crossings with w in [lo, hi].
    fn nominal_crossings(&self, lo: f64, hi: f64) -> Vec<LineCrossing> {
        let n = &self.plant.nominal;
        let smooth = |w: f64| w * n.theta + (w * n.tau).atan();
        let grid = phase_grid(lo, hi, &smooth, &|w| self.args(w));
        let f = |w: f64| self.nominal_residual(w).0;
        let mut out = Vec::new();
        let mut prev = (grid[0], f(grid[0]));
        for &w in &grid[1..] {
            let v = f(w);
            if (prev.1 > 0.0 && v <= 0.0) || (prev.1 < 0.0 && v >= 0.0) {
                let wc = root(f, prev.0, w, prev.1, Midpoint::Geometric);
                let t = self.nominal_residual(wc).1;
                if t > 0.0 && t.is_finite() {
                    out.push((wc, t, 2 * self.direction_of(wc, t)));
                }
            }
            prev = (w, v);
        }
        out
    }

    /// Where a real root passes through s = 0: Delta(0) = K Ki(t), or K Kp(t) where Ki is 0 all
    /// along the line; Z grows by 1 where that coefficient turns negative, falls where positive.
    fn zero_crossing(&self) -> Option<LineCrossing> {
        let (c0, dc) = if self.base.ki != 0.0 || self.dir.ki != 0.0 {
            (self.base.ki, self.dir.ki)
        } else {
            (self.base.kp, self.dir.kp)
        };
        let t = -c0 / dc;
        (dc != 0.0 && t > 0.0 && t.is_finite()).then_some((0.0, t, if dc < 0.0 { 1 } else { -1 }))
    }

    /// +1 where the nominal's root pair at j wc moves right as t grows, -1 where left.
    fn direction_of(&self, wc: f64, t: f64) -> i64 {
        let n = &self.plant.nominal;
        let l = |w: f64| (self.cb(w) + t * self.cd(w)) * n.freq_response(w);
        let h = 1e-6 * wc;
        let dl_dw = (l(wc + h) - l(wc - h)) / (2.0 * h);
        let dl_ds = Complex64::new(0.0, -1.0) * dl_dw;
        let ds_dt = -self.cd(wc) * n.freq_response(wc) / dl_ds;
        if ds_dt.re > 0.0 { 1 } else { -1 }
    }

    fn analyse(&self) -> Result<LineResult, AnalysisError> {
        let mut lo = LOW_FACTOR / self.slow_s;
        let mut hi = HIGH_FACTOR / self.fast_s;
        if !(lo > 0.0 && hi.is_finite() && lo < hi) {
            return Err(AnalysisError::BadScales {
                decades: (self.slow_s / self.fast_s).log10(),
            });
        }
        let nominal_gain_bound = |w: f64| {
            let n = &self.plant.nominal;
            let u = inverse_plant(n, w).norm();
            (self.cb(w).norm() - u).abs() / self.dir.bound(self.tf_s, w)
        };
        let mut crossings = self.nominal_crossings(lo, hi);
        crossings.extend(self.zero_crossing());
        let mut nominal;
        let mut decades = 0;
        loop {
            crossings.sort_by(|a, b| a.1.total_cmp(&b.1));
            nominal = self.nominal_gaps(&crossings);
            let beyond = nominal_gain_bound(lo).min(nominal_gain_bound(hi));
            let top = nominal.last().map(|i| i.hi);
            let settled = match top {
                // No stable gap: one can open only where a crossing moves a pair left, and
                // every crossing below `beyond` has been found (the right-moving ones at high
                // w, t growing with w, need no longer scan).
                None => {
                    let left_top = crossings
                        .iter()
                        .filter(|c| c.2 < 0)
                        .map(|c| c.1)
                        .fold(0.0, f64::max);
                    !crossings.is_empty() && beyond > 4.0 * left_top
                }
                Some(None) => false,
                Some(Some(t)) => beyond > t,
            };
            if settled || decades >= MAX_DECADES {
                break;
            }
            decades += 1;
            crossings.extend(self.nominal_crossings(lo / 10.0, lo));
            lo /= 10.0;
            if self.phase_allows(hi * 10.0) {
                crossings.extend(self.nominal_crossings(hi, hi * 10.0));
                hi *= 10.0;
            }
        }
        let t_top = match nominal.last() {
            None => 0.0,
            Some(i) => i.hi.unwrap_or(f64::INFINITY),
        };
        let extra: Vec<f64> = crossings.iter().map(|c| c.0).collect();
        if nominal.is_empty() {
            return Ok((Vec::new(), nominal, extra, [lo, hi]));
        }
        // The box: only frequencies where a member can cross below t_top.
        let mut w_lo = lo;
        let mut w_hi = hi;
        if t_top.is_finite() {
            for _ in 0..MAX_DECADES {
                if self.box_gain_bound(w_lo) > t_top {
                    break;
                }
                w_lo /= 10.0;
            }
            for _ in 0..MAX_DECADES {
                if self.box_gain_bound(w_hi) > t_top || !self.phase_allows(w_hi * 10.0) {
                    break;
                }
                w_hi *= 10.0;
            }
        }
        let b = &self.plant.param_box;
        let a = |w: f64| -self.cb(w);
        let bb = |w: f64| -self.cd(w);
        let sets = |w: f64| line_hits(self.plant, w, a(w), bb(w));
        let smooth = |w: f64| w * b.theta.hi + (w * b.tau.hi).atan();
        let mut grid = phase_grid(w_lo, w_hi, &smooth, &|w| self.args(w));
        grid.extend(extra.iter().copied());
        grid.sort_by(f64::total_cmp);
        grid.dedup();
        let samples = overlapping_samples(&grid, &sets);
        let box_intervals = subtract(&nominal, &samples, &sets, &|t, w| GainBoundary {
            gain: t,
            omega_rad_s: w,
            plant: self.plant.nominal,
        });
        Ok((box_intervals, nominal, extra, [w_lo, w_hi]))
    }

    /// The nominal's stable gaps between its crossings (sorted by t).
    fn nominal_gaps(&self, crossings: &[LineCrossing]) -> Vec<GainInterval> {
        let n = self.plant.nominal;
        let mut z = self.base_unstable_roots;
        let mut out = Vec::new();
        let mut lo = (0.0, None);
        for c in crossings {
            let at = Some(GainBoundary {
                gain: c.1,
                omega_rad_s: c.0,
                plant: n,
            });
            if z == 0 && c.1 > lo.0 {
                out.push(GainInterval {
                    lo: lo.0,
                    hi: Some(c.1),
                    lo_at: lo.1,
                    hi_at: at,
                });
            }
            z += c.2;
            lo = (c.1, at);
        }
        if z == 0 {
            out.push(GainInterval {
                lo: lo.0,
                hi: None,
                lo_at: lo.1,
                hi_at: None,
            });
        }
        out
    }
}

/// 1/p0(jw) = jw (1 + jw tau) e^{jw theta} / K.
fn inverse_plant(q: &PlantParams, w: f64) -> Complex64 {
    let jw = Complex64::new(0.0, w);
    jw * (1.0 + jw * q.tau) * Complex64::from_polar(1.0, w * q.theta) / q.k
}

/// A log grid from `lo` to `hi`, subdivided where the continuous phase `smooth` or one of the
/// principal arguments `args` (compared modulo 2 pi) moves by more than MAX_PHASE_STEP.
fn phase_grid(
    lo: f64,
    hi: f64,
    smooth: &dyn Fn(f64) -> f64,
    args: &dyn Fn(f64) -> [f64; 2],
) -> Vec<f64> {
    let n = intervals(lo, hi, LATTICE_PER_DECADE, 200_000);
    let base: Vec<f64> = (0..=n).map(|i| log_point(lo, hi, i, n)).collect();
    let mut out = Vec::with_capacity(base.len());
    for pair in base.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        out.push(a);
        let wrapped = |d: f64| (d + PI).rem_euclid(TAU) - PI;
        let (xa, xb) = (args(a), args(b));
        let change = (smooth(b) - smooth(a))
            .abs()
            .max(wrapped(xb[0] - xa[0]).abs())
            .max(wrapped(xb[1] - xa[1]).abs());
        if change > MAX_PHASE_STEP && change.is_finite() {
            let m = ((change / MAX_PHASE_STEP).ceil() as usize).min(100_000);
            out.extend(log_between(a, b, m));
        }
    }
    out.push(hi);
    out
}

/// An edge of U(jw) = {1/p(jw, q)}: a segment or an arc about 0 (counterclockwise).
enum UEdge {
    Segment(Complex64, Complex64),
    Arc { radius: f64, start: f64, sweep: f64 },
}

fn u_edges(plant: &UncertainPlant, w: f64) -> Vec<UEdge> {
    let b = &plant.param_box;
    let mut out = Vec::with_capacity(12);
    let jw = Complex64::new(0.0, w);
    let v = |tau: f64, theta: f64| jw * (1.0 + jw * tau) * Complex64::from_polar(1.0, w * theta);
    for tau in b.tau.bounds() {
        for theta in b.theta.bounds() {
            let x = v(tau, theta);
            out.push(UEdge::Segment(x / b.k.hi, x / b.k.lo));
        }
    }
    for k in b.k.bounds() {
        for theta in b.theta.bounds() {
            out.push(UEdge::Segment(
                v(b.tau.lo, theta) / k,
                v(b.tau.hi, theta) / k,
            ));
        }
        for tau in b.tau.bounds() {
            let x = v(tau, b.theta.lo) / k;
            out.push(UEdge::Arc {
                radius: x.norm(),
                start: x.arg(),
                sweep: w * b.theta.width(),
            });
        }
    }
    out
}

fn cross(x: Complex64, y: Complex64) -> f64 {
    x.re * y.im - x.im * y.re
}

/// Whether u lies in U(jw) (module docs: the closed-form membership).
fn in_u_set(plant: &UncertainPlant, w: f64, u: Complex64) -> bool {
    let b = &plant.param_box;
    let r = u.norm();
    if !(r > 0.0 && r.is_finite()) {
        return false;
    }
    let phi = u.arg() - FRAC_PI_2;
    let c_lo = w / (b.k.hi * r);
    if c_lo > 1.0 {
        return false;
    }
    let c_hi = (w / (b.k.lo * r)).min(1.0);
    let lo = (w * b.tau.lo).atan().max(c_hi.acos());
    let hi = (w * b.tau.hi).atan().min(c_lo.acos());
    if lo > hi {
        return false;
    }
    let k_lo = ((lo - phi + w * b.theta.lo) / TAU).ceil();
    let k_hi = ((hi - phi + w * b.theta.hi) / TAU).floor();
    k_lo <= k_hi
}

/// The gains t > 0 with A + t B in U(jw): intervals between the line's intersections with the
/// edges, kept where their midpoint lies in U.
fn line_hits(plant: &UncertainPlant, w: f64, a: Complex64, b: Complex64) -> Vec<(f64, f64)> {
    let mut ts: Vec<f64> = vec![0.0];
    for e in u_edges(plant, w) {
        match e {
            UEdge::Segment(p, q) => {
                let e = q - p;
                let den = cross(b, e);
                if den != 0.0 {
                    let t = cross(p - a, e) / den;
                    let s = cross(p - a, b) / den;
                    if (0.0..=1.0).contains(&s) && t > 0.0 {
                        ts.push(t);
                    }
                }
            }
            UEdge::Arc {
                radius,
                start,
                sweep,
            } => {
                let qa = b.norm_sqr();
                let qb = 2.0 * (a * b.conj()).re;
                let qc = a.norm_sqr() - radius * radius;
                let disc = qb * qb - 4.0 * qa * qc;
                if qa > 0.0 && disc >= 0.0 {
                    let s = -0.5 * (qb + qb.signum() * disc.sqrt());
                    for t in [s / qa, if s != 0.0 { qc / s } else { 0.0 }] {
                        if t > 0.0 {
                            let rel = ((a + t * b).arg() - start).rem_euclid(TAU);
                            if sweep >= TAU || rel <= sweep || TAU - rel < 1e-12 {
                                ts.push(t);
                            }
                        }
                    }
                }
            }
        }
    }
    ts.sort_by(f64::total_cmp);
    ts.dedup();
    let mut out: Vec<(f64, f64)> = Vec::new();
    for pair in ts.windows(2) {
        let (lo, hi) = (pair[0], pair[1]);
        if hi > lo && in_u_set(plant, w, a + 0.5 * (lo + hi) * b) {
            match out.last_mut() {
                Some(last) if last.1 == lo => last.1 = hi,
                _ => out.push((lo, hi)),
            }
        }
    }
    out
}

/// A sample of a set of gains at one frequency.
type Sample = (f64, Vec<(f64, f64)>);

/// The sets at the grid's frequencies, with steps halved while an interval of one sample meets
/// none of the next's (a moving interval would otherwise leave a false gap in the union).
fn overlapping_samples(grid: &[f64], sets: &dyn Fn(f64) -> Vec<(f64, f64)>) -> Vec<Sample> {
    let overlap = |x: &[(f64, f64)], y: &[(f64, f64)]| {
        x.iter().all(|a| y.iter().any(|b| a.0 <= b.1 && b.0 <= a.1))
            && y.iter().all(|b| x.iter().any(|a| a.0 <= b.1 && b.0 <= a.1))
    };
    let mut out: Vec<Sample> = Vec::with_capacity(grid.len());
    let mut prev: Option<Sample> = None;
    for &w in grid {
        let s = (w, sets(w));
        if let Some(p) = prev.take() {
            // Halve [p, s] while the ends' sets do not overlap.
            let mut stack = vec![(p.clone(), s.clone(), 0usize)];
            out.push(p);
            let mut between: Vec<Sample> = Vec::new();
            while let Some((x, y, depth)) = stack.pop() {
                if depth >= MAX_SPLITS || overlap(&x.1, &y.1) {
                    continue;
                }
                let m = (x.0 * y.0).sqrt();
                let sm = (m, sets(m));
                between.push(sm.clone());
                stack.push((x, sm.clone(), depth + 1));
                stack.push((sm, y, depth + 1));
            }
            between.sort_by(|a, b| a.0.total_cmp(&b.0));
            out.extend(between);
        }
        prev = Some(s);
    }
    out.extend(prev);
    out
}

/// `keep` minus the union of the sampled sets, each end that a set sets refined by a
/// golden-section search over w between the sample's neighbours.
fn subtract(
    keep: &[GainInterval],
    samples: &[Sample],
    sets: &dyn Fn(f64) -> Vec<(f64, f64)>,
    boundary: &dyn Fn(f64, f64) -> GainBoundary,
) -> Vec<GainInterval> {
    // (lo, hi, lo from sample i, hi from sample i)
    type Piece = (f64, Option<f64>, Option<usize>, Option<usize>, GainInterval);
    let mut pieces: Vec<Piece> = keep.iter().map(|i| (i.lo, i.hi, None, None, *i)).collect();
    for (idx, (_, set)) in samples.iter().enumerate() {
        for &(a, b) in set {
            let mut next = Vec::with_capacity(pieces.len() + 1);
            for p in pieces.drain(..) {
                let hi = p.1.unwrap_or(f64::INFINITY);
                if b <= p.0 || a >= hi {
                    next.push(p);
                    continue;
                }
                if a > p.0 {
                    next.push((p.0, Some(a), p.2, Some(idx), p.4));
                }
                if b < hi {
                    next.push((b, p.1, Some(idx), p.3, p.4));
                }
            }
            pieces = next;
        }
    }
    let neighbours = |i: usize| {
        (
            samples[i.saturating_sub(1)].0,
            samples[(i + 1).min(samples.len() - 1)].0,
        )
    };
    let mut out = Vec::new();
    for (lo, hi, lo_i, hi_i, orig) in pieces {
        let mut interval = GainInterval {
            lo,
            hi,
            lo_at: orig.lo_at.filter(|_| lo_i.is_none()),
            hi_at: orig.hi_at.filter(|_| hi_i.is_none()),
        };
        if let Some(i) = lo_i {
            // The highest end b < hi of a set near sample i.
            let cap = hi.unwrap_or(f64::INFINITY);
            let f = |w: f64| {
                sets(w)
                    .into_iter()
                    .map(|s| s.1)
                    .filter(|&b| b < cap)
                    .fold(f64::NEG_INFINITY, f64::max)
            };
            let (a, b) = neighbours(i);
            let (w, v) = golden(&f, a, b, samples[i].0, true);
            let v = v.max(lo);
            interval.lo = v;
            interval.lo_at = Some(boundary(v, w));
        }
        if let Some(i) = hi_i {
            let floor = interval.lo;
            let f = |w: f64| {
                sets(w)
                    .into_iter()
                    .map(|s| s.0)
                    .filter(|&a| a > floor)
                    .fold(f64::INFINITY, f64::min)
            };
            let (a, b) = neighbours(i);
            let (w, v) = golden(&f, a, b, samples[i].0, false);
            let v = v.min(hi.unwrap_or(f64::INFINITY));
            interval.hi = Some(v);
            interval.hi_at = Some(boundary(v, w));
        }
        if let Some(h) = interval.hi
            && h - interval.lo <= NARROW * h
        {
            // A narrow gap between two ends refined from different samples: kept only where
            // its midpoint lies in no sampled frequency's set between the ends' frequencies.
            if h - interval.lo <= SLIVER * h {
                continue;
            }
            let m = 0.5 * (interval.lo + h);
            let ws: Vec<f64> = [interval.lo_at, interval.hi_at]
                .iter()
                .flatten()
                .map(|b| b.omega_rad_s)
                .chain(lo_i.into_iter().chain(hi_i).flat_map(|i| {
                    let (a, b) = neighbours(i);
                    [a, b]
                }))
                .filter(|w| *w > 0.0)
                .collect();
            let (w_a, w_b) = ws
                .iter()
                .fold((f64::INFINITY, 0.0f64), |(a, b), &w| (a.min(w), b.max(w)));
            let covered = w_a <= w_b
                && (0..=32).any(|k| {
                    let w = w_a * (w_b / w_a).powf(k as f64 / 32.0);
                    sets(w).iter().any(|s| s.0 <= m && m <= s.1)
                });
            if covered {
                continue;
            }
        }
        if interval.hi.is_none_or(|h| h > interval.lo) {
            out.push(interval);
        }
    }
    out.sort_by(|a, b| a.lo.total_cmp(&b.lo));
    out
}

/// Golden-section search for the maximum (or minimum) of `f` over [lo, hi] in log w, never
/// worse than the value at `start`: (w, value).
fn golden(f: &dyn Fn(f64) -> f64, lo: f64, hi: f64, start: f64, maximise: bool) -> (f64, f64) {
    let s = if maximise { 1.0 } else { -1.0 };
    let start = start.ln().exp();
    let mut best = (start, s * f(start));
    if lo < hi {
        let (w, v) = golden_max(&|w: f64| s * f(w), lo, hi, GOLDEN_STEPS);
        if v > best.1 {
            best = (w, v);
        }
    }
    (best.0, s * best.1)
}

/// The plant's l(w) at the points of a lattice w_k = 10^(k / LATTICE_PER_DECADE) / T shared by
/// every ray, T = tau0.
struct Lattice {
    unit_rad_s: f64,
    k_lo: i64,
    k_hi: i64,
    l: Vec<f64>,
}

impl Lattice {
    fn new(plant: &UncertainPlant, cores: &[RayCore]) -> Result<Self, AnalysisError> {
        let unit_rad_s = 1.0 / plant.nominal.tau;
        let index = |w: f64| (w / unit_rad_s).log10() * LATTICE_PER_DECADE;
        let mut k_lo = i64::MAX;
        let mut k_hi = i64::MIN;
        for c in cores.iter().filter(|c| !c.box_intervals.is_empty()) {
            k_lo = k_lo.min(index(c.omega_range_rad_s[0]).floor() as i64);
            k_hi = k_hi.max(index(c.omega_range_rad_s[1]).ceil() as i64);
        }
        if k_lo > k_hi {
            k_lo = 0;
            k_hi = -1;
        }
        if k_hi - k_lo > (60.0 * LATTICE_PER_DECADE) as i64 {
            return Err(AnalysisError::BadScales {
                decades: (k_hi - k_lo) as f64 / LATTICE_PER_DECADE,
            });
        }
        Ok(Self {
            unit_rad_s,
            k_lo,
            k_hi,
            l: Vec::new(),
        })
    }

    fn omega(&self, k: i64) -> f64 {
        self.unit_rad_s * 10f64.powf(k as f64 / LATTICE_PER_DECADE)
    }

    fn fill(mut self, plant: &UncertainPlant, cancel: &CancelToken) -> Result<Self, AnalysisError> {
        let ks: Vec<i64> = (self.k_lo..=self.k_hi).collect();
        let chunks: Vec<&[i64]> = ks.chunks(256).collect();
        let parts = map_all(&chunks, |chunk| {
            cancel.check()?;
            Ok(chunk
                .iter()
                .map(|&k| plant_l(plant, self.omega(k)))
                .collect::<Vec<f64>>())
        })?;
        self.l = parts.concat();
        Ok(self)
    }

    /// The lattice points (w, l) within [lo, hi].
    fn within(&self, lo: f64, hi: f64) -> impl Iterator<Item = (f64, f64)> + '_ {
        (self.k_lo..=self.k_hi)
            .map(|k| (k, self.omega(k)))
            .filter(move |&(_, w)| w >= lo && w <= hi)
            .map(|(k, w)| (w, self.l[(k - self.k_lo) as usize]))
    }
}

/// The plant's l(w), exactly ([`ValueSet::uncertainty_bound`]; C cancels).
fn plant_l(plant: &UncertainPlant, w: f64) -> f64 {
    let unit = Controller::pi(1.0, 0.0).expect("Kp = 1 is a controller");
    ValueSet::with_controller(plant, &unit, w)
        .uncertainty_bound()
        .l_mult
}

/// The gains t > 0 where a t^2 + b t + c > 0.
fn positive_set(a: f64, b: f64, c: f64) -> Vec<(f64, f64)> {
    let inf = f64::INFINITY;
    let clip = |lo: f64, hi: f64| -> Option<(f64, f64)> {
        let lo = lo.max(0.0);
        (hi > lo).then_some((lo, hi))
    };
    if a == 0.0 {
        return if b > 0.0 {
            clip(-c / b, inf).into_iter().collect()
        } else if b < 0.0 {
            clip(0.0, -c / b).into_iter().collect()
        } else if c > 0.0 {
            vec![(0.0, inf)]
        } else {
            Vec::new()
        };
    }
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return if a > 0.0 {
            vec![(0.0, inf)]
        } else {
            Vec::new()
        };
    }
    let q = -0.5 * (b + b.signum() * disc.sqrt());
    let (r1, r2) = {
        let x = q / a;
        let y = if q != 0.0 { c / q } else { x };
        (x.min(y), x.max(y))
    };
    if a > 0.0 {
        clip(0.0, r1).into_iter().chain(clip(r2, inf)).collect()
    } else {
        clip(r1, r2).into_iter().collect()
    }
}

/// The frequencies that can matter to the disk test along a ray: from the ray's lowest up to
/// where (|alpha| + t_max |beta|) (1 + l_cap) < 1 (module docs).
fn disk_range(plant: &UncertainPlant, tf: f64, core: &RayCore) -> [f64; 2] {
    let (n, b) = (&plant.nominal, &plant.param_box);
    let t_max = core
        .box_intervals
        .iter()
        .map(|i| i.hi.unwrap_or(i.lo))
        .fold(0.0, f64::max);
    let l_cap = |w: f64| b.k.hi / n.k * (w * n.tau).hypot(1.0) / (w * b.tau.lo).hypot(1.0) + 1.0;
    let reach = |w: f64| {
        let p0 = n.freq_response(w).norm();
        (core.base.bound(tf, w) + t_max * core.dir.bound(tf, w)) * p0 * (1.0 + l_cap(w))
    };
    let lo = core.omega_range_rad_s[0];
    let mut hi = core.omega_range_rad_s[1].max(lo * 10.0);
    for _ in 0..200 {
        if reach(hi) < 1.0 {
            break;
        }
        hi *= 2.0;
    }
    [lo, hi]
}

/// The gains where the disk test fails at w with l = l(w) (module docs).
fn disk_failing(
    plant: &UncertainPlant,
    core: &RayCore,
    tf_s: f64,
    w: f64,
    l: f64,
) -> Vec<(f64, f64)> {
    let p0 = plant.nominal.freq_response(w);
    let alpha = core.base.at(tf_s, w) * p0;
    let beta = core.dir.at(tf_s, w) * p0;
    let l2 = l * l;
    let one = 1.0 + alpha;
    let a = (l2 - 1.0) * beta.norm_sqr();
    let b = 2.0 * (l2 * (alpha * beta.conj()).re - (one * beta.conj()).re);
    let c = l2 * alpha.norm_sqr() - one.norm_sqr();
    positive_set(a, b, c)
}

/// The disk test's robust gains along a ray (module docs).
fn disk_intervals(
    plant: &UncertainPlant,
    plane: &Plane,
    core: &RayCore,
    lattice: &Lattice,
) -> Vec<GainInterval> {
    if core.box_intervals.is_empty() {
        return Vec::new();
    }
    let n = &plant.nominal;
    let tf = plane.tf_s;
    let [lo, hi] = core.omega_range_rad_s;
    let mut grid: Vec<(f64, f64)> = lattice.within(lo, hi).collect();
    grid.extend(
        core.extra_omega_rad_s
            .iter()
            .filter(|w| **w > 0.0 && w.is_finite())
            .map(|&w| (w, plant_l(plant, w))),
    );
    grid.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut samples: Vec<Sample> = grid
        .iter()
        .map(|&(w, l)| (w, disk_failing(plant, core, tf, w, l)))
        .collect();
    if samples.is_empty() {
        return core.box_intervals.clone();
    }
    // Below the lattice on a scaling ray: the failing set at the lowest frequency reaches
    // down to 0 (module docs).
    if plane.scales_from_origin()
        && let Some(lowest) = samples[0].1.iter_mut().min_by(|x, y| x.0.total_cmp(&y.0))
    {
        lowest.0 = 0.0;
    }
    let sets = |w: f64| disk_failing(plant, core, tf, w, plant_l(plant, w));
    subtract(&core.box_intervals, &samples, &sets, &|t, w| GainBoundary {
        gain: t,
        omega_rad_s: w,
        plant: *n,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_positive_set_of_a_quadratic() {
        // -(t - 1)(t - 3) > 0 on (1, 3).
        assert_eq!(positive_set(-1.0, 4.0, -3.0), vec![(1.0, 3.0)]);
        // (t - 1)(t - 3) > 0 on (0, 1) and (3, inf).
        assert_eq!(
            positive_set(1.0, -4.0, 3.0),
            vec![(0.0, 1.0), (3.0, f64::INFINITY)]
        );
        assert!(positive_set(-1.0, 0.0, -1.0).is_empty());
        assert_eq!(positive_set(0.0, 2.0, -2.0), vec![(1.0, f64::INFINITY)]);
    }

    #[test]
    fn membership_agrees_with_the_members() {
        let plant = crate::model::Family::table2().uncertain_plant();
        let b = plant.param_box;
        for w in [0.3, 3.0, 30.0] {
            for (fk, ft, fh) in [(0.2, 0.5, 0.7), (0.9, 0.1, 0.3), (0.5, 0.5, 0.5)] {
                let q = PlantParams::new(
                    b.k.lo + fk * b.k.width(),
                    b.tau.lo + ft * b.tau.width(),
                    b.theta.lo + fh * b.theta.width(),
                );
                let u = inverse_plant(&q, w);
                assert!(in_u_set(&plant, w, u), "{q:?} at {w}");
                // Past the largest |1/p| of the box, w sqrt(1 + (w tau+)^2) / K-: outside
                // whatever the phase (a fixed factor such as 3 can still land on a member at
                // high w, where tau spreads |1/p| by a factor of about 4).
                let largest = w * (1.0 + (w * b.tau.hi).powi(2)).sqrt() / b.k.lo;
                let past = u * (1.01 * largest / u.norm());
                assert!(
                    !in_u_set(&plant, w, past),
                    "{past} beyond the box's 1/p at {w}"
                );
            }
        }
    }
}
