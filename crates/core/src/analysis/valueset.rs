//! Exact Nyquist value sets of the uncertainty box and their 12 edge images.
//!
//! At one frequency w the uncertain loop is L(jw, q) = K e^{-j w theta} G(jw) / (1 + j w tau)
//! with G(jw) = c(jw) / (jw). Fu's result (Appendix, Eqs. 23-25) says the boundary of the
//! value set V(jw) = { L(jw, q) : q in Q } lies on the images of the 12 edges of the box, and
//! for this family every edge image is exact and simple:
//!
//! * a K-edge (tau, theta fixed) is a segment on a ray from the origin: L is linear in K (Eq. 24);
//! * a theta-edge (K, tau fixed) is an arc of a circle centred at the origin: e^{-j w theta}
//!   is a pure rotation, by w (theta+ - theta-) in all, which exceeds 2 pi at high w
//!   (the value set then wraps around the origin);
//! * a tau-edge (K, theta fixed) is an arc of a circle through the origin (Eq. 25):
//!   1 / (1 + j x) = (1 + e^{-2 j atan x}) / 2, so with h = K e^{-j w theta} G,
//!   L = h/2 + |h|/2 e^{j (arg h - 2 atan(w tau))}, an arc of angle 2 (atan w tau+ - atan w tau-) < pi.
//!
//! In polar form V(jw) is the union over tau of annular sectors: |L| in K |G/(1+jw tau)|,
//! arg L in arg(G/(1+jw tau)) - w [theta-, theta+]. [`ValueSet::contains`] is that exact
//! membership test. Nothing here samples an edge, except [`EdgeImage::polyline`] for drawing.

use crate::model::{ImcPd, Param, PlantParams, UncertainPlant};
use num_complex::Complex64;
use serde::Serialize;
use std::f64::consts::TAU;

/// Which end of an interval.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Bound {
    Lo,
    Hi,
}

impl Bound {
    pub const BOTH: [Bound; 2] = [Bound::Lo, Bound::Hi];
    fn pick(self, lo: f64, hi: f64) -> f64 {
        match self {
            Bound::Lo => lo,
            Bound::Hi => hi,
        }
    }
}

/// An edge of the box: the parameter that varies and the bounds the two others sit at.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub struct EdgeId {
    pub varying: Param,
    pub fixed: [(Param, Bound); 2],
}

impl EdgeId {
    /// A short label such as `K-edge (tau hi, theta lo)`.
    pub fn label(&self) -> String {
        let b = |b: Bound| if b == Bound::Lo { "-" } else { "+" };
        format!(
            "{}-edge ({}{}, {}{})",
            self.varying.name(),
            self.fixed[0].0.name(),
            b(self.fixed[0].1),
            self.fixed[1].0.name(),
            b(self.fixed[1].1)
        )
    }
}

/// The kind of exact primitive an edge maps to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PrimitiveKind {
    /// K-edge: a segment on a ray from the origin.
    SegmentOnRay,
    /// theta-edge: an arc of a circle centred at the origin.
    ArcAboutOrigin,
    /// tau-edge: an arc of the circle with centre h/2 and radius |h|/2.
    TauArc,
}

/// An exact planar primitive.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "shape", rename_all = "snake_case")]
pub enum Shape {
    /// The points a + s (b - a), s in [0, 1].
    Segment { a: Complex64, b: Complex64 },
    /// The points centre + radius e^{j (start_rad + s sweep_rad)}, s in [0, 1]; the sweep
    /// may exceed 2 pi in magnitude (a wrapped theta-arc).
    Arc {
        center: Complex64,
        radius: f64,
        start_rad: f64,
        sweep_rad: f64,
    },
}

/// Relative tolerance of the geometric predicates (a few ulps of the values involved).
const REL_EPS: f64 = 1e-12;

impl Shape {
    /// The point at fraction s in [0, 1] of the primitive.
    pub fn point_at(&self, s: f64) -> Complex64 {
        match *self {
            Shape::Segment { a, b } => a + (b - a) * s,
            Shape::Arc {
                center,
                radius,
                start_rad,
                sweep_rad,
            } => center + Complex64::from_polar(radius, start_rad + s * sweep_rad),
        }
    }

    /// The fraction s in [0, 1] at which an arc passes through angle `phi` (about its centre),
    /// if it does.
    fn arc_fraction(start_rad: f64, sweep_rad: f64, phi: f64) -> Option<f64> {
        if sweep_rad.abs() >= TAU {
            // A wrapped arc passes through every angle; the first pass is reported.
            let d = ((phi - start_rad) * sweep_rad.signum()).rem_euclid(TAU);
            return Some(d / sweep_rad.abs());
        }
        let d = ((phi - start_rad) * sweep_rad.signum()).rem_euclid(TAU);
        let tol = REL_EPS * TAU;
        if sweep_rad == 0.0 {
            return (d <= tol || d >= TAU - tol).then_some(0.0);
        }
        if d <= sweep_rad.abs() + tol {
            Some((d / sweep_rad.abs()).min(1.0))
        } else if d >= TAU - tol {
            Some(0.0)
        } else {
            None
        }
    }

    /// The point of the primitive farthest from `p`: (distance, fraction s).
    pub fn farthest_from(&self, p: Complex64) -> (f64, f64) {
        match *self {
            Shape::Segment { a, b } => {
                let (da, db) = ((a - p).norm(), (b - p).norm());
                if da >= db { (da, 0.0) } else { (db, 1.0) }
            }
            Shape::Arc {
                center,
                start_rad,
                sweep_rad,
                ..
            } => {
                let mut best = {
                    let d0 = (self.point_at(0.0) - p).norm();
                    let d1 = (self.point_at(1.0) - p).norm();
                    if d0 >= d1 { (d0, 0.0) } else { (d1, 1.0) }
                };
                let away = center - p;
                // The farthest point of the whole circle lies opposite p, seen from the centre.
                let phi = if away.norm() > 0.0 {
                    away.arg()
                } else {
                    start_rad
                };
                if let Some(s) = Self::arc_fraction(start_rad, sweep_rad, phi) {
                    // The distance of the arc's own point at s: where the opposite point was
                    // accepted within the angle tolerance of an end of a very short arc, the
                    // whole circle's farthest point would overstate it.
                    let d = (self.point_at(s) - p).norm();
                    if d > best.0 {
                        best = (d, s);
                    }
                }
                best
            }
        }
    }

    /// Every intersection of the half-line `origin + alpha dir` (alpha >= 0, |dir| = 1) with the
    /// primitive, as (alpha, s). Where the half-line runs along a segment, the farthest common
    /// point is reported (that is all rho_c needs).
    pub fn intersect_ray(&self, origin: Complex64, dir: Complex64) -> Vec<(f64, f64)> {
        let cross = |u: Complex64, v: Complex64| u.re * v.im - u.im * v.re;
        let dot = |u: Complex64, v: Complex64| u.re * v.re + u.im * v.im;
        let mut out = Vec::new();
        match *self {
            Shape::Segment { a, b } => {
                let e = b - a;
                let scale = a.norm().max(b.norm()).max(origin.norm()).max(1e-300);
                let den = cross(dir, e);
                if den.abs() > REL_EPS * e.norm() {
                    // origin + alpha dir = a + s e (Eqs. 26-28, without slopes).
                    let ao = a - origin;
                    let alpha = cross(ao, e) / den;
                    let s = cross(ao, dir) / den;
                    let tol = 1e-10;
                    if alpha >= -REL_EPS * scale && (-tol..=1.0 + tol).contains(&s) {
                        out.push((alpha.max(0.0), s.clamp(0.0, 1.0)));
                    }
                } else if cross(a - origin, dir).abs() <= REL_EPS * scale
                    && cross(b - origin, dir).abs() <= REL_EPS * scale
                {
                    // Collinear (or a degenerate point on the line): the farthest end ahead.
                    let (alpha_a, alpha_b) = (dot(a - origin, dir), dot(b - origin, dir));
                    let (alpha, s) = if alpha_a >= alpha_b {
                        (alpha_a, 0.0)
                    } else {
                        (alpha_b, 1.0)
                    };
                    if alpha >= -REL_EPS * scale {
                        out.push((alpha.max(0.0), s));
                    }
                }
            }
            Shape::Arc {
                center,
                radius,
                start_rad,
                sweep_rad: 0.0,
            } => {
                // The image of a parameter interval of zero width is one point: intersected as
                // the degenerate segment it is. (As a circle, a line through its one point is
                // near tangent to it, and the root's rounding, amplified, gave rho_c ~ 1e-12
                // for a point box where it is 0.)
                let p = center + Complex64::from_polar(radius, start_rad);
                return Shape::Segment { a: p, b: p }.intersect_ray(origin, dir);
            }
            Shape::Arc {
                center,
                radius,
                start_rad,
                sweep_rad,
            } => {
                // |origin + alpha dir - centre|^2 = r^2 (Eqs. 29-32, in parametric form).
                let oc = origin - center;
                let half_b = dot(dir, oc);
                let c = oc.norm_sqr() - radius * radius;
                let disc = half_b * half_b - c;
                let scale = (oc.norm() + radius).max(1e-300);
                if disc < -REL_EPS * scale * scale {
                    return out;
                }
                let root = disc.max(0.0).sqrt();
                for alpha in [-half_b - root, -half_b + root] {
                    if alpha < -REL_EPS * scale {
                        continue;
                    }
                    let alpha = alpha.max(0.0);
                    let phi = (origin + dir * alpha - center).arg();
                    if radius == 0.0 {
                        out.push((alpha, 0.0));
                    } else if let Some(s) = Self::arc_fraction(start_rad, sweep_rad, phi) {
                        out.push((alpha, s));
                    }
                }
            }
        }
        out
    }

    /// The exact distance from `z` to the primitive (a segment: the clamped projection; an arc:
    /// the radial distance where z's angle about the centre lies on the arc, else the nearer
    /// end).
    pub fn distance_to(&self, z: Complex64) -> f64 {
        match *self {
            Shape::Segment { a, b } => {
                let ab = b - a;
                let t = if ab.norm_sqr() > 0.0 {
                    (((z - a) * ab.conj()).re / ab.norm_sqr()).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                (a + ab * t - z).norm()
            }
            Shape::Arc {
                center,
                radius,
                start_rad,
                sweep_rad,
            } => {
                let v = z - center;
                let on_arc =
                    v.norm() > 0.0 && Self::arc_fraction(start_rad, sweep_rad, v.arg()).is_some();
                if on_arc || radius == 0.0 {
                    (v.norm() - radius).abs()
                } else {
                    (self.point_at(0.0) - z)
                        .norm()
                        .min((self.point_at(1.0) - z).norm())
                }
            }
        }
    }

    /// The fraction s in [0, 1] of the point of the primitive nearest to `z` (exact, as
    /// [`Shape::distance_to`]).
    pub fn nearest_fraction(&self, z: Complex64) -> f64 {
        match *self {
            Shape::Segment { a, b } => {
                let ab = b - a;
                if ab.norm_sqr() > 0.0 {
                    (((z - a) * ab.conj()).re / ab.norm_sqr()).clamp(0.0, 1.0)
                } else {
                    0.0
                }
            }
            Shape::Arc {
                center,
                start_rad,
                sweep_rad,
                ..
            } => {
                let v = z - center;
                let on_arc = (v.norm() > 0.0)
                    .then(|| Self::arc_fraction(start_rad, sweep_rad, v.arg()))
                    .flatten();
                on_arc.unwrap_or_else(|| {
                    let (d0, d1) = (
                        (self.point_at(0.0) - z).norm(),
                        (self.point_at(1.0) - z).norm(),
                    );
                    if d0 <= d1 { 0.0 } else { 1.0 }
                })
            }
        }
    }

    /// The fractions s at which the primitive meets the circle |z - `center`| = `radius`
    /// (closed form: a quadratic for a segment, two circles for an arc). Coincident circles
    /// give none (the caller treats an arc on the circle itself).
    pub fn intersect_circle(&self, center: Complex64, radius: f64) -> Vec<f64> {
        let mut out = Vec::new();
        match *self {
            Shape::Segment { a, b } => {
                // |a - c + s e|^2 = r^2.
                let e = b - a;
                let ac = a - center;
                let (qa, half_qb, qc) = (
                    e.norm_sqr(),
                    (ac * e.conj()).re,
                    ac.norm_sqr() - radius * radius,
                );
                if qa == 0.0 {
                    return out;
                }
                let disc = half_qb * half_qb - qa * qc;
                if disc < 0.0 {
                    return out;
                }
                let root = disc.sqrt();
                let tol = 1e-12;
                for t in [(-half_qb - root) / qa, (-half_qb + root) / qa] {
                    if (-tol..=1.0 + tol).contains(&t) {
                        out.push(t.clamp(0.0, 1.0));
                    }
                }
            }
            Shape::Arc {
                center: c2,
                radius: r2,
                start_rad,
                sweep_rad,
            } => {
                let d = (center - c2).norm();
                if d == 0.0 || r2 == 0.0 || d > radius + r2 || d < (radius - r2).abs() {
                    return out;
                }
                // The angle about c2 between the centre line and the intersections.
                let cos_delta =
                    ((r2 * r2 + d * d - radius * radius) / (2.0 * r2 * d)).clamp(-1.0, 1.0);
                let (base, delta) = ((center - c2).arg(), cos_delta.acos());
                for phi in [base - delta, base + delta] {
                    if let Some(s) = Self::arc_fraction(start_rad, sweep_rad, phi) {
                        out.push(s);
                    }
                    if delta == 0.0 {
                        break;
                    }
                }
            }
        }
        out
    }

    /// The largest ratio |z - p| / |z - q| over the primitive and the fraction s attaining it
    /// (+inf where the primitive passes through q). Closed form, evaluated at the candidate
    /// points only, so nothing cancels however close the points or however large the values:
    /// * a segment a + t e: |u|^2 / |u + d|^2 with u = z - p, d = p - q is a ratio of two
    ///   quadratics in t; its stationary points solve
    ///   |e|^2 Re(d e*) t^2 + |e|^2 (|a'+d|^2 - |a'|^2) t + (n1 |a'+d|^2 - |a'|^2 d1) = 0
    ///   (a' = a - p, n1 = Re(a' e*), d1 = Re((a' + d) e*));
    /// * an arc c + r e^{j phi}: (A + B cos(phi - alpha)) / (C + D cos(phi - beta)), whose
    ///   stationary points solve A D sin(phi - beta) - B C sin(phi - alpha) + B D sin(alpha -
    ///   beta) = 0, one sinusoid in phi.
    ///
    /// The ends are candidates too.
    pub fn max_distance_ratio(&self, p: Complex64, q: Complex64) -> (f64, f64) {
        let ratio = |s: f64| {
            let z = self.point_at(s);
            let den = (z - q).norm();
            if den > 0.0 {
                (z - p).norm() / den
            } else {
                f64::INFINITY
            }
        };
        let mut candidates: Vec<f64> = vec![0.0, 1.0];
        match *self {
            Shape::Segment { a, b } => {
                let e = b - a;
                let big_e = e.norm_sqr();
                if big_e > 0.0 {
                    let a1 = a - p;
                    let d = p - q;
                    let n0 = a1.norm_sqr();
                    let n1 = (a1 * e.conj()).re;
                    let d0 = (a1 + d).norm_sqr();
                    let d1 = ((a1 + d) * e.conj()).re;
                    let qa = big_e * (d1 - n1);
                    let qb = big_e * (d0 - n0);
                    let qc = n1 * d0 - n0 * d1;
                    candidates.extend(quadratic_roots(qa, qb, qc));
                }
            }
            Shape::Arc {
                center,
                radius,
                start_rad,
                sweep_rad,
            } => {
                let c1 = center - p;
                let c2 = center - q;
                let (big_a, big_b, alpha) = (
                    c1.norm_sqr() + radius * radius,
                    2.0 * radius * c1.norm(),
                    c1.arg(),
                );
                let (big_c, big_d, beta) = (
                    c2.norm_sqr() + radius * radius,
                    2.0 * radius * c2.norm(),
                    c2.arg(),
                );
                // P sin phi + Q cos phi + R = 0.
                let cp = -big_b * big_c * alpha.cos() + big_a * big_d * beta.cos();
                let cq = big_b * big_c * alpha.sin() - big_a * big_d * beta.sin();
                let cr = big_b * big_d * (alpha - beta).sin();
                let rho = cp.hypot(cq);
                if rho > 0.0 && (cr / rho).abs() <= 1.0 {
                    let psi = cq.atan2(cp);
                    let base = (-cr / rho).asin();
                    // (A wrapped arc passes every angle on each turn; each pass is the same
                    // point of the plane, so the first is enough.)
                    for phi in [base - psi, std::f64::consts::PI - base - psi] {
                        if let Some(s) = Self::arc_fraction(start_rad, sweep_rad, phi) {
                            candidates.push(s);
                        }
                    }
                }
            }
        }
        let mut best = (f64::NEG_INFINITY, 0.0);
        for s in candidates {
            let s = s.clamp(0.0, 1.0);
            let r = ratio(s);
            if r > best.0 || r.is_nan() {
                best = (r, s);
            }
        }
        best
    }

    /// A polyline of `points` >= 2 points along the primitive, for drawing only.
    pub fn polyline(&self, points: usize) -> Vec<Complex64> {
        let n = points.max(2);
        (0..n)
            .map(|i| self.point_at(i as f64 / (n - 1) as f64))
            .collect()
    }
}

/// The real roots of a t^2 + b t + c = 0 (a linear or constant equation where a = 0), in the
/// stable form that avoids cancellation.
fn quadratic_roots(a: f64, b: f64, c: f64) -> Vec<f64> {
    if a == 0.0 {
        return if b != 0.0 { vec![-c / b] } else { Vec::new() };
    }
    let disc = b * b - 4.0 * a * c;
    if disc.is_nan() || disc < 0.0 {
        return Vec::new();
    }
    let q = -0.5 * (b + b.signum() * disc.sqrt());
    let mut out = Vec::with_capacity(2);
    if q != 0.0 {
        out.push(q / a);
        out.push(c / q);
    } else {
        out.push(0.0);
    }
    out
}

/// The exact image of one edge of the box at one frequency.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EdgeImage {
    pub id: EdgeId,
    pub kind: PrimitiveKind,
    pub shape: Shape,
    /// The varying parameter's values at s = 0 and s = 1.
    pub param_range: [f64; 2],
}

impl EdgeImage {
    /// The varying parameter's value at fraction s of the primitive (exact: tau-arcs are
    /// parameterised by the angle 2 atan(w tau), not by tau).
    pub fn param_at(&self, s: f64, omega_rad_s: f64) -> f64 {
        let [lo, hi] = self.param_range;
        match self.kind {
            PrimitiveKind::TauArc => {
                let (a0, a1) = ((omega_rad_s * lo).atan(), (omega_rad_s * hi).atan());
                (a0 + s * (a1 - a0)).tan() / omega_rad_s
            }
            _ => lo + s * (hi - lo),
        }
    }
}

/// The value set of the loop at one frequency: the nominal point and the 12 edge images.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ValueSet {
    pub omega_rad_s: f64,
    /// The nominal loop L0(jw).
    pub l0: Complex64,
    pub edges: Vec<EdgeImage>,
    /// G(jw) = c(jw)/(jw) and the box, kept for the exact membership test.
    #[serde(skip)]
    g: Complex64,
    #[serde(skip)]
    plant: UncertainPlant,
}

impl ValueSet {
    /// Whether an edge's image winds a full turn or more (a theta-edge at high w): the set
    /// covers an annulus sector all around.
    pub fn wraps(&self) -> bool {
        self.edges
            .iter()
            .any(|e| matches!(e.shape, Shape::Arc { sweep_rad, .. } if sweep_rad.abs() >= TAU))
    }

    /// The value set of L(jw, q) = p(jw, q) c(jw) over the box.
    pub fn new(plant: &UncertainPlant, controller: &ImcPd, omega_rad_s: f64) -> Self {
        let g = controller.freq_response(omega_rad_s) / Complex64::new(0.0, omega_rad_s);
        Self::from_g(plant, g, omega_rad_s)
    }

    /// The value set of L(jw, q) = p(jw, q) C(jw) over the box, for any controller: the
    /// edge images are those of the plant's set scaled and rotated by C(jw).
    pub fn with_controller(
        plant: &UncertainPlant,
        controller: &crate::analysis::controller::Controller,
        omega_rad_s: f64,
    ) -> Self {
        let g = controller.freq_response(omega_rad_s) / Complex64::new(0.0, omega_rad_s);
        Self::from_g(plant, g, omega_rad_s)
    }

    fn from_g(plant: &UncertainPlant, g: Complex64, w: f64) -> Self {
        let q = &plant.param_box;
        let n = &plant.nominal;
        let jw = Complex64::new(0.0, w);
        let l0 = n.k * Complex64::from_polar(1.0, -w * n.theta) * g / (1.0 + jw * n.tau);
        let mut edges = Vec::with_capacity(12);
        // K-edges: segments on rays.
        for bt in Bound::BOTH {
            for bth in Bound::BOTH {
                let tau = bt.pick(q.tau.lo, q.tau.hi);
                let theta = bth.pick(q.theta.lo, q.theta.hi);
                let unit = Complex64::from_polar(1.0, -w * theta) * g / (1.0 + jw * tau);
                edges.push(EdgeImage {
                    id: EdgeId {
                        varying: Param::K,
                        fixed: [(Param::Tau, bt), (Param::Theta, bth)],
                    },
                    kind: PrimitiveKind::SegmentOnRay,
                    shape: Shape::Segment {
                        a: unit * q.k.lo,
                        b: unit * q.k.hi,
                    },
                    param_range: q.k.bounds(),
                });
            }
        }
        // theta-edges: arcs about the origin, clockwise as theta grows.
        for bk in Bound::BOTH {
            for bt in Bound::BOTH {
                let k = bk.pick(q.k.lo, q.k.hi);
                let tau = bt.pick(q.tau.lo, q.tau.hi);
                let base = k * g / (1.0 + jw * tau);
                edges.push(EdgeImage {
                    id: EdgeId {
                        varying: Param::Theta,
                        fixed: [(Param::K, bk), (Param::Tau, bt)],
                    },
                    kind: PrimitiveKind::ArcAboutOrigin,
                    shape: Shape::Arc {
                        center: Complex64::new(0.0, 0.0),
                        radius: base.norm(),
                        start_rad: base.arg() - w * q.theta.lo,
                        sweep_rad: -w * q.theta.width(),
                    },
                    param_range: q.theta.bounds(),
                });
            }
        }
        // tau-edges: arcs of the circle through the origin with centre h/2.
        for bk in Bound::BOTH {
            for bth in Bound::BOTH {
                let k = bk.pick(q.k.lo, q.k.hi);
                let theta = bth.pick(q.theta.lo, q.theta.hi);
                let h = k * Complex64::from_polar(1.0, -w * theta) * g;
                let (a_lo, a_hi) = ((w * q.tau.lo).atan(), (w * q.tau.hi).atan());
                edges.push(EdgeImage {
                    id: EdgeId {
                        varying: Param::Tau,
                        fixed: [(Param::K, bk), (Param::Theta, bth)],
                    },
                    kind: PrimitiveKind::TauArc,
                    shape: Shape::Arc {
                        center: h * 0.5,
                        radius: h.norm() * 0.5,
                        start_rad: h.arg() - 2.0 * a_lo,
                        sweep_rad: -2.0 * (a_hi - a_lo),
                    },
                    param_range: q.tau.bounds(),
                });
            }
        }
        Self {
            omega_rad_s: w,
            l0,
            edges,
            g,
            plant: *plant,
        }
    }

    /// G(jw) = c(jw) / (jw), the factor of L(jw, q) = K e^{-j w theta} G / (1 + j w tau) that
    /// does not depend on q (the exact membership test and the GPU fill work in z / G).
    pub fn loop_factor(&self) -> Complex64 {
        self.g
    }

    /// The nominal plant of the family this value set belongs to.
    pub fn nominal(&self) -> &PlantParams {
        &self.plant.nominal
    }

    /// The uncertainty box this value set is the image of.
    pub fn param_box(&self) -> &crate::model::ParamBox {
        &self.plant.param_box
    }

    /// A box of the Nyquist plane that contains the value set: the extent of L0 and of every
    /// edge image sampled at `points` points, padded by `pad_rel` of its diagonal (a chord of
    /// 48 points cuts inside an arc by at most r (1 - cos(pi / 47)), 0.3 %). Returns (min, max).
    pub fn bounding_box(&self, points: usize, pad_rel: f64) -> (Complex64, Complex64) {
        let (mut lo, mut hi) = (self.l0, self.l0);
        for e in &self.edges {
            for p in e.shape.polyline(points) {
                lo = Complex64::new(lo.re.min(p.re), lo.im.min(p.im));
                hi = Complex64::new(hi.re.max(p.re), hi.im.max(p.im));
            }
        }
        let pad = (hi - lo).norm() * pad_rel + 1e-12;
        (lo - Complex64::new(pad, pad), hi + Complex64::new(pad, pad))
    }

    /// The edge image nearest to `z` and its exact distance (for picking an edge under the
    /// pointer); None for a value set without edges.
    pub fn nearest_edge(&self, z: Complex64) -> Option<(usize, f64)> {
        self.edges
            .iter()
            .enumerate()
            .map(|(i, e)| (i, e.shape.distance_to(z)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
    }

    /// The box point that edge `i` maps to where its varying parameter is `value`: the two
    /// other parameters sit at the edge's bounds.
    pub fn edge_member(&self, i: usize, value: f64) -> PlantParams {
        let q = &self.plant.param_box;
        let id = self.edges[i].id;
        let mut p = PlantParams::new(q.k.lo, q.tau.lo, q.theta.lo);
        let mut set = |param: Param, v: f64| match param {
            Param::K => p.k = v,
            Param::Tau => p.tau = v,
            Param::Theta => p.theta = v,
        };
        let interval = |param: Param| match param {
            Param::K => q.k,
            Param::Tau => q.tau,
            Param::Theta => q.theta,
        };
        for (param, bound) in id.fixed {
            let iv = interval(param);
            set(param, bound.pick(iv.lo, iv.hi));
        }
        // The varying value comes from a point of the image (a root, an angle): kept inside
        // the box, where rounding could put it an ulp or two outside.
        let iv = interval(id.varying);
        set(id.varying, value.clamp(iv.lo, iv.hi));
        p
    }

    /// The box point at fraction `s` of edge image `i`.
    pub fn edge_params(&self, i: usize, s: f64) -> PlantParams {
        self.edge_member(i, self.edges[i].param_at(s, self.omega_rad_s))
    }

    /// The loop value L(jw, q) of one parameter vector.
    pub fn point(&self, q: &PlantParams) -> Complex64 {
        let w = self.omega_rad_s;
        q.k * Complex64::from_polar(1.0, -w * q.theta) * self.g / Complex64::new(1.0, w * q.tau)
    }

    /// The smallest multiplicative bound l(w) = max over V of |L - L0| / |L0| (Section
    /// 2.2.2.1, step 3), exact: the farthest point of each edge image is found in closed form.
    pub fn uncertainty_bound(&self) -> UncertaintyBound {
        let mut best = UncertaintyBound {
            l_mult: 0.0,
            radius: 0.0,
            point: self.l0,
            edge: None,
        };
        for (i, e) in self.edges.iter().enumerate() {
            let (mut d, s) = e.shape.farthest_from(self.l0);
            let mut point = e.shape.point_at(s);
            if e.kind == PrimitiveKind::TauArc {
                // The ends of a tau-arc, evaluated as the members' L(jw, q) themselves: through
                // the arc's centre and radius (w tau times larger than the points at high w)
                // they carry a rounding of about 1e-16 w tau. An interior farthest point (the
                // antipode of L0) only occurs on an arc of a wide angle, well conditioned.
                if s == 0.0 || s == 1.0 {
                    d = 0.0;
                }
                for value in e.param_range {
                    let end = self.point(&self.edge_member(i, value));
                    if (end - self.l0).norm() > d {
                        d = (end - self.l0).norm();
                        point = end;
                    }
                }
            }
            if d > best.radius {
                best = UncertaintyBound {
                    l_mult: 0.0,
                    radius: d,
                    point,
                    edge: Some(i),
                };
            }
        }
        best.l_mult = if self.l0.norm() > 0.0 {
            best.radius / self.l0.norm()
        } else {
            0.0
        };
        // |L - L0| <= |L| + |L0| and |L / L0| = (K / K0) |1 + jw tau0| / |1 + jw tau| (the
        // controller cancels), so l <= (K+ / K0) |1 + jw tau0| / |1 + jw tau-| + 1. At w tau near 1e9 the
        // tau-arcs' points (centre + radius e^{j phi}, with a radius w tau times their distance
        // from the origin) carry a rounding of about 1e-16 w tau, which can put the farthest
        // distance a few digits above that identity: it is held to it.
        let cap = self.l_cap();
        if best.l_mult > cap {
            best.l_mult = cap;
            best.radius = cap * self.l0.norm();
        }
        best
    }

    /// The identity bound of l(w): (K+ / K0) |1 + jw tau0| / |1 + jw tau-| + 1.
    fn l_cap(&self) -> f64 {
        let (n, b, w) = (&self.plant.nominal, &self.plant.param_box, self.omega_rad_s);
        b.k.hi / n.k * (w * n.tau).hypot(1.0) / (w * b.tau.lo).hypot(1.0) + 1.0
    }

    /// The largest alpha >= 0 with `from + alpha dir` in V, where the half-line starts in V:
    /// V is compact and its boundary lies on the edge images, which all belong to V, so that
    /// alpha is the largest intersection of the half-line with any edge image (Appendix).
    pub fn farthest_along(&self, from: Complex64, dir: Complex64) -> RayHit {
        let mut best = RayHit {
            alpha: 0.0,
            point: from,
            edge: None,
            param_value: None,
        };
        for (i, e) in self.edges.iter().enumerate() {
            for (alpha, s) in e.shape.intersect_ray(from, dir) {
                if alpha > best.alpha || best.edge.is_none() && alpha >= best.alpha {
                    best = RayHit {
                        alpha,
                        point: e.shape.point_at(s),
                        edge: Some(i),
                        param_value: Some(e.param_at(s, self.omega_rad_s)),
                    };
                }
            }
        }
        best
    }

    /// Exact membership: z is in V(jw) iff for some tau in the box, r = z / (G / (1 + j w tau))
    /// has |r| in [K-, K+] and -arg r in w [theta-, theta+] (mod 2 pi). |r| and arg r are both
    /// monotone in tau, so the tau interval allowed by K is found in closed form and the angle
    /// it sweeps is compared with the theta interval on the circle.
    pub fn contains(&self, z: Complex64) -> bool {
        let q = &self.plant.param_box;
        let w = self.omega_rad_s;
        let zr = z / self.g; // = r / (1 + j w tau)
        let m = zr.norm();
        if m == 0.0 {
            return false;
        }
        // |r| = m sqrt(1 + (w tau)^2) in [K-, K+]  <=>  w tau in [xa, xb].
        let x_of = |k: f64| {
            let ratio = k / m;
            if ratio < 1.0 {
                -1.0
            } else {
                (ratio * ratio - 1.0).sqrt()
            }
        };
        let xa = (w * q.tau.lo).max(x_of(q.k.lo).max(0.0));
        let xb = (w * q.tau.hi).min(x_of(q.k.hi));
        let tol = 1e-12 * (1.0 + xb.abs());
        if xb < xa - tol {
            return false;
        }
        // arg r = arg zr + atan(w tau), increasing in tau: -arg r sweeps [-A(xb), -A(xa)].
        let lo_angle = -(zr.arg() + xb.atan());
        let width = (xb.atan() - xa.atan()).max(0.0);
        arcs_overlap(lo_angle, width, w * q.theta.lo, w * q.theta.width())
    }
}

/// Whether the arcs [a, a + wa] and [b, b + wb] (radians, widths >= 0) meet on the circle.
pub fn arcs_overlap(a: f64, wa: f64, b: f64, wb: f64) -> bool {
    let tol = 1e-12;
    wa + wb >= TAU - tol
        || (b - a).rem_euclid(TAU) <= wa + tol
        || (a - b).rem_euclid(TAU) <= wb + tol
        || (b - a).rem_euclid(TAU) >= TAU - tol
}

/// The exact l(w) and where it is attained.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct UncertaintyBound {
    /// l(w) = radius / |L0| (dimensionless).
    pub l_mult: f64,
    /// The disk radius |L0| l(w) in the frame of the value set.
    pub radius: f64,
    /// The farthest point of V from L0.
    pub point: Complex64,
    /// Index into [`ValueSet::edges`] of the edge attaining it (None for a point set).
    pub edge: Option<usize>,
}

/// The farthest point of V along a half-line.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RayHit {
    pub alpha: f64,
    pub point: Complex64,
    pub edge: Option<usize>,
    /// The varying parameter's value at the hit.
    pub param_value: Option<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Family;

    #[test]
    fn the_bounding_box_holds_every_member_and_the_loop_factor_rebuilds_them() {
        let up = Family::table2().uncertain_plant();
        let c = ImcPd::design(&up.nominal, 0.265).unwrap();
        for w in [0.5, 5.0, 13.0, 120.0] {
            let vs = ValueSet::new(&up, &c, w);
            let (lo, hi) = vs.bounding_box(48, 0.01);
            let b = &up.param_box;
            let g = vs.loop_factor();
            for i in 0..=6 {
                for j in 0..=6 {
                    for k in 0..=6 {
                        let s = |iv: &crate::model::Interval, n: usize| {
                            iv.lo + iv.width() * n as f64 / 6.0
                        };
                        let q = PlantParams::new(s(&b.k, i), s(&b.tau, j), s(&b.theta, k));
                        let z = crate::model::loop_response(&q, &c, w);
                        assert!(z.re >= lo.re && z.re <= hi.re && z.im >= lo.im && z.im <= hi.im);
                        // L = K e^{-j w theta} G / (1 + j w tau).
                        let again = q.k * Complex64::from_polar(1.0, -w * q.theta) * g
                            / Complex64::new(1.0, w * q.tau);
                        assert!((again - z).norm() <= 1e-12 * z.norm());
                    }
                }
            }
        }
    }

    #[test]
    fn the_exact_distance_to_an_edge_matches_a_dense_polyline() {
        let up = Family::table2().uncertain_plant();
        let c = ImcPd::design(&up.nominal, 0.265).unwrap();
        for w in [5.0, 120.0] {
            let vs = ValueSet::new(&up, &c, w);
            let (lo, hi) = vs.bounding_box(48, 0.5);
            for i in 0..=10 {
                for j in 0..=10 {
                    let z = Complex64::new(
                        lo.re + (hi.re - lo.re) * i as f64 / 10.0,
                        lo.im + (hi.im - lo.im) * j as f64 / 10.0,
                    );
                    for e in &vs.edges {
                        // The oracle: the nearest of 20001 points along the primitive.
                        let dense = e
                            .shape
                            .polyline(20001)
                            .into_iter()
                            .map(|p| (p - z).norm())
                            .fold(f64::INFINITY, f64::min);
                        let exact = e.shape.distance_to(z);
                        let scale = (hi - lo).norm();
                        assert!(exact <= dense + 1e-12 * scale, "{exact} > {dense}");
                        assert!(dense - exact <= 1e-6 * scale, "{exact} vs {dense} at {z}");
                    }
                    let (k, d) = vs.nearest_edge(z).unwrap();
                    assert_eq!(d, vs.edges[k].shape.distance_to(z));
                }
            }
        }
    }
}
