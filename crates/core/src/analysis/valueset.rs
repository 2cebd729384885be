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

use super::geometry::{Modulus, Shape, arcs_overlap};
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

/// Distance, relative to the interval's width, within which a computed member sits at a bound
/// of the box (at least a few ulps of the bound, for a parameter of zero width): members found
/// by a search (the gain ray's trace) land on a face only to rounding.
const AT_BOUND_REL: f64 = 1e-9;

impl EdgeId {
    /// The edge of `b` that member `q` lies on, and `q` moved onto it exactly (each parameter
    /// within rounding of a bound, [`AT_BOUND_REL`] of the width, put at it); None and `q` as
    /// it is in a point box or unless two of its parameters sit at a bound. At a vertex its
    /// K-edge is named (the value set's first edges are its K-edges); a parameter of zero width
    /// sits at both bounds and is named by its lower one (the value set's first of the two).
    pub fn of_member(b: &crate::model::ParamBox, q: &PlantParams) -> (Option<EdgeId>, PlantParams) {
        let at = |v: f64, iv: crate::model::Interval| {
            let tol = (AT_BOUND_REL * iv.width())
                .max(8.0 * f64::EPSILON * iv.lo().abs().max(iv.hi().abs()));
            if (v - iv.lo()).abs() <= tol {
                Some(Bound::Lo)
            } else if (v - iv.hi()).abs() <= tol {
                Some(Bound::Hi)
            } else {
                None
            }
        };
        if [b.k(), b.tau(), b.theta()]
            .iter()
            .all(|iv| iv.width() == 0.0)
        {
            // A point box has no edge.
            return (None, *q);
        }
        let (k, tau, theta) = (
            at(q.k(), b.k()),
            at(q.tau(), b.tau()),
            at(q.theta(), b.theta()),
        );
        let id = match (k, tau, theta) {
            (_, Some(bt), Some(bth)) => EdgeId {
                varying: Param::K,
                fixed: [(Param::Tau, bt), (Param::Theta, bth)],
            },
            (Some(bk), Some(bt), None) => EdgeId {
                varying: Param::Theta,
                fixed: [(Param::K, bk), (Param::Tau, bt)],
            },
            (Some(bk), None, Some(bth)) => EdgeId {
                varying: Param::Tau,
                fixed: [(Param::K, bk), (Param::Theta, bth)],
            },
            _ => return (None, *q),
        };
        // Every parameter at a bound is put there (a vertex's three).
        let snap = |v: f64, at: Option<Bound>, iv: crate::model::Interval| {
            at.map_or(v, |bound| bound.pick(iv.lo(), iv.hi()))
        };
        // Each value is the member's own or an end of the box: a valid parameter.
        let on = PlantParams::new(
            snap(q.k(), k, b.k()),
            snap(q.tau(), tau, b.tau()),
            snap(q.theta(), theta, b.theta()),
        )
        .expect("a member's values and the box's ends are valid parameters");
        (Some(id), on)
    }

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
        controller: &crate::model::Controller,
        omega_rad_s: f64,
    ) -> Self {
        let g = controller.freq_response(omega_rad_s) / Complex64::new(0.0, omega_rad_s);
        Self::from_g(plant, g, omega_rad_s)
    }

    fn from_g(plant: &UncertainPlant, g: Complex64, w: f64) -> Self {
        let q = &plant.param_box();
        let n = &plant.nominal();
        let jw = Complex64::new(0.0, w);
        let l0 = n.k() * Complex64::from_polar(1.0, -w * n.theta()) * g / (1.0 + jw * n.tau());
        let mut edges = Vec::with_capacity(12);
        // K-edges: segments on rays.
        for bt in Bound::BOTH {
            for bth in Bound::BOTH {
                let tau = bt.pick(q.tau().lo(), q.tau().hi());
                let theta = bth.pick(q.theta().lo(), q.theta().hi());
                let unit = Complex64::from_polar(1.0, -w * theta) * g / (1.0 + jw * tau);
                edges.push(EdgeImage {
                    id: EdgeId {
                        varying: Param::K,
                        fixed: [(Param::Tau, bt), (Param::Theta, bth)],
                    },
                    kind: PrimitiveKind::SegmentOnRay,
                    shape: Shape::Segment {
                        a: unit * q.k().lo(),
                        b: unit * q.k().hi(),
                    },
                    param_range: q.k().bounds(),
                });
            }
        }
        // theta-edges: arcs about the origin, clockwise as theta grows.
        for bk in Bound::BOTH {
            for bt in Bound::BOTH {
                let k = bk.pick(q.k().lo(), q.k().hi());
                let tau = bt.pick(q.tau().lo(), q.tau().hi());
                let base = k * g / (1.0 + jw * tau);
                edges.push(EdgeImage {
                    id: EdgeId {
                        varying: Param::Theta,
                        fixed: [(Param::K, bk), (Param::Tau, bt)],
                    },
                    kind: PrimitiveKind::ArcAboutOrigin,
                    shape: Shape::Arc {
                        center: Complex64::new(0.0, 0.0),
                        radius: base.modulus(),
                        start_rad: base.arg() - w * q.theta().lo(),
                        sweep_rad: -w * q.theta().width(),
                    },
                    param_range: q.theta().bounds(),
                });
            }
        }
        // tau-edges: arcs of the circle through the origin with centre h/2.
        for bk in Bound::BOTH {
            for bth in Bound::BOTH {
                let k = bk.pick(q.k().lo(), q.k().hi());
                let theta = bth.pick(q.theta().lo(), q.theta().hi());
                let h = k * Complex64::from_polar(1.0, -w * theta) * g;
                let (a_lo, a_hi) = ((w * q.tau().lo()).atan(), (w * q.tau().hi()).atan());
                edges.push(EdgeImage {
                    id: EdgeId {
                        varying: Param::Tau,
                        fixed: [(Param::K, bk), (Param::Theta, bth)],
                    },
                    kind: PrimitiveKind::TauArc,
                    shape: Shape::Arc {
                        center: h * 0.5,
                        radius: h.modulus() * 0.5,
                        start_rad: h.arg() - 2.0 * a_lo,
                        sweep_rad: -2.0 * (a_hi - a_lo),
                    },
                    param_range: q.tau().bounds(),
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
    pub fn nominal(&self) -> PlantParams {
        self.plant.nominal()
    }

    /// The uncertainty box this value set is the image of.
    pub fn param_box(&self) -> crate::model::ParamBox {
        self.plant.param_box()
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
        let pad = (hi - lo).modulus() * pad_rel + 1e-12;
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
        let q = &self.plant.param_box();
        let id = self.edges[i].id;
        let mut p = [q.k().lo(), q.tau().lo(), q.theta().lo()];
        let index = |param: Param| match param {
            Param::K => 0,
            Param::Tau => 1,
            Param::Theta => 2,
        };
        for (param, bound) in id.fixed {
            let iv = q.get(param);
            p[index(param)] = bound.pick(iv.lo(), iv.hi());
        }
        // The varying value comes from a point of the image (a root, an angle): kept inside
        // the box ([`ParamBox::member`]), where rounding could put it an ulp or two outside.
        p[index(id.varying)] = value;
        q.member(p[0], p[1], p[2])
    }

    /// The box point at fraction `s` of edge image `i`.
    pub fn edge_params(&self, i: usize, s: f64) -> PlantParams {
        self.edge_member(i, self.edges[i].param_at(s, self.omega_rad_s))
    }

    /// The loop value L(jw, q) of one parameter vector.
    pub fn point(&self, q: &PlantParams) -> Complex64 {
        let w = self.omega_rad_s;
        q.k() * Complex64::from_polar(1.0, -w * q.theta()) * self.g
            / Complex64::new(1.0, w * q.tau())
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
                    if (end - self.l0).modulus() > d {
                        d = (end - self.l0).modulus();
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
        best.l_mult = if self.l0.modulus() > 0.0 {
            best.radius / self.l0.modulus()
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
            best.radius = cap * self.l0.modulus();
        }
        best
    }

    /// The identity bound of l(w): (K+ / K0) |1 + jw tau0| / |1 + jw tau-| + 1.
    fn l_cap(&self) -> f64 {
        let (n, b, w) = (
            &self.plant.nominal(),
            &self.plant.param_box(),
            self.omega_rad_s,
        );
        b.k().hi() / n.k() * (w * n.tau()).hypot(1.0) / (w * b.tau().lo()).hypot(1.0) + 1.0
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
        let q = &self.plant.param_box();
        let w = self.omega_rad_s;
        let zr = z / self.g; // = r / (1 + j w tau)
        let m = zr.modulus();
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
        let xa = (w * q.tau().lo()).max(x_of(q.k().lo()).max(0.0));
        let xb = (w * q.tau().hi()).min(x_of(q.k().hi()));
        let tol = 1e-12 * (1.0 + xb.abs());
        if xb < xa - tol {
            return false;
        }
        // arg r = arg zr + atan(w tau), increasing in tau: -arg r sweeps [-A(xb), -A(xa)].
        let lo_angle = -(zr.arg() + xb.atan());
        let width = (xb.atan() - xa.atan()).max(0.0);
        arcs_overlap(lo_angle, width, w * q.theta().lo(), w * q.theta().width())
    }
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
        let c = ImcPd::design(&up.nominal(), 0.265).unwrap();
        for w in [0.5, 5.0, 13.0, 120.0] {
            let vs = ValueSet::new(&up, &c, w);
            let (lo, hi) = vs.bounding_box(48, 0.01);
            let b = &up.param_box();
            let g = vs.loop_factor();
            for i in 0..=6 {
                for j in 0..=6 {
                    for k in 0..=6 {
                        let s = |iv: &crate::model::Interval, n: usize| {
                            iv.lo() + iv.width() * n as f64 / 6.0
                        };
                        let q = PlantParams::new(s(&b.k(), i), s(&b.tau(), j), s(&b.theta(), k))
                            .unwrap();
                        let z = crate::model::loop_response(&q, &c, w);
                        assert!(z.re >= lo.re && z.re <= hi.re && z.im >= lo.im && z.im <= hi.im);
                        // L = K e^{-j w theta} G / (1 + j w tau).
                        let again = q.k() * Complex64::from_polar(1.0, -w * q.theta()) * g
                            / Complex64::new(1.0, w * q.tau());
                        assert!((again - z).modulus() <= 1e-12 * z.modulus());
                    }
                }
            }
        }
    }

    #[test]
    fn the_exact_distance_to_an_edge_matches_a_dense_polyline() {
        let up = Family::table2().uncertain_plant();
        let c = ImcPd::design(&up.nominal(), 0.265).unwrap();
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
                            .map(|p| (p - z).modulus())
                            .fold(f64::INFINITY, f64::min);
                        let exact = e.shape.distance_to(z);
                        let scale = (hi - lo).modulus();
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
