//! Plane geometry of the exact primitives the value sets are made of: segments and circular
//! arcs of the complex plane (the Nyquist plane), and what the analysis asks of them in closed
//! form: a point at a fraction, the farthest and nearest points from a point, intersections
//! with a ray and with a circle, the largest distance ratio |z - p| / |z - q| along one.
//!
//! Nothing here knows the plant or the controller: [`super::valueset`] maps each edge of the
//! box onto one of these shapes (a K-edge to a segment, a theta- or tau-edge to an arc).
//! Predicates use a relative tolerance of a few ulps of the values involved ([`REL_EPS`]); an
//! arc's sweep may exceed 2 pi in magnitude (a value set that wraps around the origin).

use num_complex::Complex64;
use serde::Serialize;
use std::f64::consts::TAU;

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

/// |z| without `hypot`'s cost: the square root of re^2 + im^2 where neither the sum overflows
/// nor its terms lose bits to underflow (within an ulp of `hypot` there), `hypot` elsewhere
/// (huge, tiny, infinite or NaN parts). The analysis of one controller takes tens of thousands of
/// moduli, and glibc's correctly rounded `hypot` is several times slower than a square root.
pub(crate) trait Modulus {
    fn modulus(self) -> f64;
}

impl Modulus for Complex64 {
    #[inline]
    fn modulus(self) -> f64 {
        let s = self.re * self.re + self.im * self.im;
        if s > 1e-290 && s < 1e300 {
            s.sqrt()
        } else {
            self.re.hypot(self.im)
        }
    }
}

/// Relative tolerance of the geometric predicates (a few ulps of the values involved).
pub const REL_EPS: f64 = 1e-12;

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
                let (da, db) = ((a - p).modulus(), (b - p).modulus());
                if da >= db { (da, 0.0) } else { (db, 1.0) }
            }
            Shape::Arc {
                center,
                start_rad,
                sweep_rad,
                ..
            } => {
                let mut best = {
                    let d0 = (self.point_at(0.0) - p).modulus();
                    let d1 = (self.point_at(1.0) - p).modulus();
                    if d0 >= d1 { (d0, 0.0) } else { (d1, 1.0) }
                };
                let away = center - p;
                // The farthest point of the whole circle lies opposite p, seen from the centre.
                let phi = if away.modulus() > 0.0 {
                    away.arg()
                } else {
                    start_rad
                };
                if let Some(s) = Self::arc_fraction(start_rad, sweep_rad, phi) {
                    // The distance of the arc's own point at s: where the opposite point was
                    // accepted within the angle tolerance of an end of a very short arc, the
                    // whole circle's farthest point would overstate it.
                    let d = (self.point_at(s) - p).modulus();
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
        let mut out = Vec::new();
        self.ray_hits_beyond(origin, dir, f64::NEG_INFINITY, &mut |alpha, s| {
            out.push((alpha, s))
        });
        out
    }

    /// The intersections of [`Shape::intersect_ray`] with alpha > `beyond`, handed to `hit` in
    /// the same order, without allocating; an arc's angle (its `atan2`) is taken only for a
    /// root beyond `beyond`. With `beyond` = -inf it reports every intersection.
    pub(crate) fn ray_hits_beyond(
        &self,
        origin: Complex64,
        dir: Complex64,
        beyond: f64,
        hit: &mut impl FnMut(f64, f64),
    ) {
        let cross = |u: Complex64, v: Complex64| u.re * v.im - u.im * v.re;
        let dot = |u: Complex64, v: Complex64| u.re * v.re + u.im * v.im;
        let mut out = |alpha: f64, s: f64| {
            if alpha > beyond {
                hit(alpha, s);
            }
        };
        match *self {
            Shape::Segment { a, b } => {
                let e = b - a;
                let scale = a
                    .modulus()
                    .max(b.modulus())
                    .max(origin.modulus())
                    .max(1e-300);
                let den = cross(dir, e);
                if den.abs() > REL_EPS * e.modulus() {
                    // origin + alpha dir = a + s e (Eqs. 26-28, without slopes).
                    let ao = a - origin;
                    let alpha = cross(ao, e) / den;
                    let s = cross(ao, dir) / den;
                    let tol = 1e-10;
                    if alpha >= -REL_EPS * scale && (-tol..=1.0 + tol).contains(&s) {
                        out(alpha.max(0.0), s.clamp(0.0, 1.0));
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
                        out(alpha.max(0.0), s);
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
                Shape::Segment { a: p, b: p }.ray_hits_beyond(origin, dir, beyond, hit);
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
                let scale = (oc.modulus() + radius).max(1e-300);
                if disc < -REL_EPS * scale * scale {
                    return;
                }
                let root = disc.max(0.0).sqrt();
                for alpha in [-half_b - root, -half_b + root] {
                    if alpha < -REL_EPS * scale {
                        continue;
                    }
                    let alpha = alpha.max(0.0);
                    if alpha <= beyond {
                        continue;
                    }
                    let phi = (origin + dir * alpha - center).arg();
                    if radius == 0.0 {
                        out(alpha, 0.0);
                    } else if let Some(s) = Self::arc_fraction(start_rad, sweep_rad, phi) {
                        out(alpha, s);
                    }
                }
            }
        }
    }

    /// The largest alpha of [`Shape::intersect_ray`]'s intersections if it exceeds `beyond`,
    /// else `beyond`: what rho_c needs of an edge. An arc's roots are tried from the farther,
    /// so the nearer one's angle is taken only where the farther misses the arc.
    pub(crate) fn ray_reach_beyond(&self, origin: Complex64, dir: Complex64, beyond: f64) -> f64 {
        let mut reach = beyond;
        match *self {
            Shape::Arc {
                center,
                radius,
                start_rad,
                sweep_rad,
            } if sweep_rad != 0.0 && radius != 0.0 => {
                // The roots and tolerances of [`Shape::ray_hits_beyond`], the farther first.
                let oc = origin - center;
                let half_b = dir.re * oc.re + dir.im * oc.im;
                let c = oc.norm_sqr() - radius * radius;
                let disc = half_b * half_b - c;
                let scale = (oc.modulus() + radius).max(1e-300);
                if disc < -REL_EPS * scale * scale {
                    return reach;
                }
                let root = disc.max(0.0).sqrt();
                for alpha in [-half_b + root, -half_b - root] {
                    if alpha < -REL_EPS * scale {
                        continue;
                    }
                    let alpha = alpha.max(0.0);
                    if alpha <= reach {
                        break;
                    }
                    let phi = (origin + dir * alpha - center).arg();
                    if Self::arc_fraction(start_rad, sweep_rad, phi).is_some() {
                        reach = alpha;
                        break;
                    }
                }
            }
            _ => self.ray_hits_beyond(origin, dir, beyond, &mut |alpha, _| {
                reach = reach.max(alpha);
            }),
        }
        reach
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
                (a + ab * t - z).modulus()
            }
            Shape::Arc {
                center,
                radius,
                start_rad,
                sweep_rad,
            } => {
                let v = z - center;
                let on_arc = v.modulus() > 0.0
                    && Self::arc_fraction(start_rad, sweep_rad, v.arg()).is_some();
                if on_arc || radius == 0.0 {
                    (v.modulus() - radius).abs()
                } else {
                    (self.point_at(0.0) - z)
                        .modulus()
                        .min((self.point_at(1.0) - z).modulus())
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
                let on_arc = (v.modulus() > 0.0)
                    .then(|| Self::arc_fraction(start_rad, sweep_rad, v.arg()))
                    .flatten();
                on_arc.unwrap_or_else(|| {
                    let (d0, d1) = (
                        (self.point_at(0.0) - z).modulus(),
                        (self.point_at(1.0) - z).modulus(),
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
                let d = (center - c2).modulus();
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
            let den = (z - q).modulus();
            if den > 0.0 {
                (z - p).modulus() / den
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
                    2.0 * radius * c1.modulus(),
                    c1.arg(),
                );
                let (big_c, big_d, beta) = (
                    c2.norm_sqr() + radius * radius,
                    2.0 * radius * c2.modulus(),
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

/// Whether the arcs [a, a + wa] and [b, b + wb] (radians, widths >= 0) meet on the circle.
pub fn arcs_overlap(a: f64, wa: f64, b: f64, wb: f64) -> bool {
    let tol = 1e-12;
    wa + wb >= TAU - tol
        || (b - a).rem_euclid(TAU) <= wa + tol
        || (a - b).rem_euclid(TAU) <= wb + tol
        || (b - a).rem_euclid(TAU) >= TAU - tol
}
