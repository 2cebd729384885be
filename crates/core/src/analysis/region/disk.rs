//! The disk test along a ray, exact at each w.
//!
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

use super::intervals::{Sample, subtract};
use super::plane::Plane;
use super::ray::RayCore;
use super::{LATTICE_PER_DECADE, RegionError, map_all};

/// The most decades the lattice spans over all the rays.
const LATTICE_MAX_DECADES: f64 = 60.0;
use crate::analysis::gain_ray::{GainBoundary, GainInterval};
use crate::analysis::{AnalysisError, ValueSet};
use crate::cancel::CancelToken;
use crate::model::{Controller, UncertainPlant};

/// The plant's l(w) at the points of a lattice w_k = 10^(k / LATTICE_PER_DECADE) / T shared by
/// every ray, T = tau0.
pub(super) struct Lattice {
    pub(super) unit_rad_s: f64,
    pub(super) k_lo: i64,
    pub(super) k_hi: i64,
    pub(super) l: Vec<f64>,
}

impl Lattice {
    pub(super) fn new(plant: &UncertainPlant, cores: &[RayCore]) -> Result<Self, AnalysisError> {
        let unit_rad_s = 1.0 / plant.nominal().tau();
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
        if k_hi - k_lo > (LATTICE_MAX_DECADES * LATTICE_PER_DECADE) as i64 {
            return Err(RegionError::LatticeSpan {
                decades: (k_hi - k_lo) as f64 / LATTICE_PER_DECADE,
                max_decades: LATTICE_MAX_DECADES,
            }
            .into());
        }
        Ok(Self {
            unit_rad_s,
            k_lo,
            k_hi,
            l: Vec::new(),
        })
    }

    pub(super) fn omega(&self, k: i64) -> f64 {
        self.unit_rad_s * 10f64.powf(k as f64 / LATTICE_PER_DECADE)
    }

    pub(super) fn fill(
        mut self,
        plant: &UncertainPlant,
        cancel: &CancelToken,
    ) -> Result<Self, AnalysisError> {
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
pub(super) fn plant_l(plant: &UncertainPlant, w: f64) -> f64 {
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
pub(super) fn disk_range(plant: &UncertainPlant, tf: f64, core: &RayCore) -> [f64; 2] {
    if core.box_intervals.is_empty() {
        return core.omega_range_rad_s;
    }
    let (n, b) = (&plant.nominal(), &plant.param_box());
    let t_max = core
        .box_intervals
        .iter()
        .map(|i| i.hi.unwrap_or(i.lo))
        .fold(0.0, f64::max);
    let l_cap = |w: f64| {
        b.k().hi() / n.k() * (w * n.tau()).hypot(1.0) / (w * b.tau().lo()).hypot(1.0) + 1.0
    };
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
    let p0 = plant.nominal().freq_response(w);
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
pub(super) fn disk_intervals(
    plant: &UncertainPlant,
    plane: &Plane,
    core: &RayCore,
    lattice: &Lattice,
) -> Vec<GainInterval> {
    if core.box_intervals.is_empty() {
        return Vec::new();
    }
    let n = &plant.nominal();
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
}
