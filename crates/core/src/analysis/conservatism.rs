//! What each way of describing the uncertainty costs: lambda_min by four descriptions of the
//! same family, from the most exact to the most optimistic.
//!
//! * **CDT** (exact): the value sets of the box (Section 2.2.2.2), [`DesignSearch::lambda_min`].
//! * **Disk**: the paper's multiplicative bound l(w), the smallest disk about L0 holding V(jw)
//!   (Section 2.2.2.1, Eq. 21). Conservative: the disk holds points of no member.
//! * **Weight**: a first-order rational weight w_I(s) = (T s + r0) / ((T / r_inf) s + 1) with
//!   |w_I(jw)| >= l(w), the way MATLAB's ucover/makeweight cover a frequency-wise bound by a
//!   transfer function (what an H-infinity design needs). r0 = l(0) (1 + 1e-3), r_inf = max_w
//!   l(w) (1 + 1e-3); |w_I(jw)| grows with T, so the smallest T that covers l(w) on the family's
//!   grid is found by bisection, then the cover is checked on a grid four times finer (T grows
//!   by 10 % until it holds there too). The disk test with |w_I| in place of l gives its
//!   lambda_min: at least the disk's, since |w_I| >= l.
//! * **Sampled**: N members drawn uniformly from the box (a fixed seed) plus the family's own,
//!   each with its own stability limit (lambda > max over its phase crossovers of |L(jw; 1)|,
//!   |L| decreasing with w): a set of points inside the box, so its lambda_min can only be at
//!   most the CDT's. Optimistic, as a Monte Carlo study is.
//!
//! The analytic bound of Laughlin et al. (the paper's ref. [7]) needs the nominal at the box's
//! centre, which the paper's family does not have (Section 2.2.2.1); its formulas are not in
//! this project's references, so it is not part of the ladder.

use super::design::{DesignSearch, LambdaMin, NoLambdaReason, RobustnessTest};
use super::frequency::phase_crossovers;
use super::{AnalysisError, OmegaGrid, ValueSet};
use crate::model::{Family, ImcPd, PlantParams, nominal_stability_limit};
use crate::numerics::maxima::refine_maxima;
use crate::seeded::SeededRng;
use rand::{Rng, SeedableRng};
use serde::Serialize;

/// Relative margin of the weight over l(w) at its ends.
const WEIGHT_MARGIN: f64 = 1e-3;
/// Default number of sampled members.
pub const DEFAULT_SAMPLES: usize = 200;
/// Most sampled members.
pub const MAX_SAMPLES: usize = 100_000;

/// A rational transfer function, coefficients of s, highest power first.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RationalWeight {
    pub num: Vec<f64>,
    pub den: Vec<f64>,
    /// |w_I(jw)| >= l(w) was checked on a grid four times finer than the fit's.
    pub verified: bool,
}

impl RationalWeight {
    /// |w(jw)|.
    pub fn magnitude(&self, omega_rad_s: f64) -> f64 {
        let eval = |c: &[f64]| {
            c.iter()
                .fold(num_complex::Complex64::new(0.0, 0.0), |acc, &a| {
                    acc * num_complex::Complex64::new(0.0, omega_rad_s) + a
                })
        };
        (eval(&self.num) / eval(&self.den)).norm()
    }
}

/// lambda_min by each description of the family's uncertainty.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Conservatism {
    pub lambda_min_cdt: LambdaMin,
    pub lambda_min_disk: LambdaMin,
    pub lambda_min_weight: LambdaMin,
    pub lambda_min_sampled: LambdaMin,
    pub weight: RationalWeight,
    /// Members of the sampled description: the random ones and the family's.
    pub sampled_members: usize,
    pub samples: usize,
    pub seed: u64,
}

/// The ladder for `family` (whose design search is `search`), with `samples` random members
/// drawn with `seed`.
pub fn conservatism(
    search: &DesignSearch,
    family: &Family,
    samples: usize,
    seed: u64,
) -> Result<Conservatism, AnalysisError> {
    let plant = search.plant();
    let weight = fit_weight(search)?;
    let lambda_min_weight = lambda_min_with_bound(search, |w| weight.magnitude(w));
    let samples = samples.min(MAX_SAMPLES);
    let b = &plant.param_box();
    let mut rng = SeededRng::seed_from_u64(seed);
    let mut draw = |lo: f64, hi: f64| {
        if hi > lo {
            rng.random_range(lo..=hi)
        } else {
            lo
        }
    };
    let mut members: Vec<PlantParams> = (0..samples)
        .map(|_| {
            let (k, tau, theta) = (
                draw(b.k().lo(), b.k().hi()),
                draw(b.tau().lo(), b.tau().hi()),
                draw(b.theta().lo(), b.theta().hi()),
            );
            b.member(k, tau, theta)
        })
        .collect();
    members.extend(family.members().iter().map(|m| m.params));
    let limit = nominal_stability_limit(&plant.nominal());
    let mut best = (0.0, 0.0);
    for q in &members {
        if let Some((w, x)) = member_limit_at(q, &plant.nominal())
            && x > best.1
        {
            best = (w, x);
        }
    }
    if !best.1.is_finite() {
        return Err(AnalysisError::GainRatioOverflow {
            ratio: plant.param_box().k().hi() / plant.nominal().k(),
        });
    }
    let lambda_min_sampled = if best.1 > limit * (1.0 + 1e-12) {
        LambdaMin::Frequency {
            lambda_s: best.1,
            omega_rad_s: best.0,
        }
    } else {
        LambdaMin::NominalLimit { lambda_s: limit }
    };
    Ok(Conservatism {
        lambda_min_cdt: search.lambda_min(RobustnessTest::Cdt),
        lambda_min_disk: search.lambda_min(RobustnessTest::Disk),
        lambda_min_weight,
        lambda_min_sampled,
        weight,
        sampled_members: members.len(),
        samples,
        seed,
    })
}

/// The stability limit of one member `q` under the IMC-PD designed on `nominal`: the loop
/// L(s; lambda) = L(s; 1) / lambda is stable for lambda above max |L(jw; 1)| over the phase
/// crossovers w of L (0 for a delay-free q: stable for every lambda > 0); this is that maximum.
/// |L(jw; 1)| = (K / K0) |1 + jw tau0| / (w |1 + jw tau|) is computed in that form: the gains
/// enter only by their ratio, so it is exact whatever their size (K and Kc = 1/K0 apart would
/// overflow or lose digits for a gain near 1e308 or 1e-308); infinite only where the true limit
/// exceeds f64::MAX.
pub fn member_lambda_limit(q: &PlantParams, nominal: &PlantParams) -> f64 {
    member_limit_at(q, nominal).map_or(0.0, |(_, x)| x)
}

/// [`member_lambda_limit`] and the crossover attaining it (None: no crossover).
fn member_limit_at(q: &PlantParams, nominal: &PlantParams) -> Option<(f64, f64)> {
    let ratio = q.k() / nominal.k();
    let hypot = |w: f64, t: f64| (w * t).hypot(1.0);
    phase_crossovers(q, nominal.tau())
        .into_iter()
        .map(|w| (w, ratio * (hypot(w, nominal.tau()) / hypot(w, q.tau())) / w))
        .max_by(|a, b| a.1.total_cmp(&b.1))
}

/// The first-order weight over l(w) (module docs).
fn fit_weight(search: &DesignSearch) -> Result<RationalWeight, AnalysisError> {
    let frames = search.cache().frames();
    let grid: Vec<(f64, f64)> = frames
        .iter()
        .map(|f| (f.value_set.omega_rad_s, f.l_mult))
        .collect();
    let r0 = search.l_zero() * (1.0 + WEIGHT_MARGIN);
    let l_max = grid.iter().map(|g| g.1).fold(0.0, f64::max);
    let r_inf = l_max.max(r0) * (1.0 + WEIGHT_MARGIN);
    let weight = |t: f64| RationalWeight {
        num: vec![t, r0],
        den: vec![t / r_inf, 1.0],
        verified: false,
    };
    let covers =
        |w: &RationalWeight, pts: &[(f64, f64)]| pts.iter().all(|&(om, l)| w.magnitude(om) >= l);
    let p = search.plant();
    let scale = p
        .param_box()
        .tau()
        .hi()
        .max(p.param_box().theta().hi())
        .max(p.nominal().tau());
    let (lo, hi) = (scale * 1e-9, scale * 1e9);
    if !covers(&weight(hi), &grid) {
        return Ok(RationalWeight {
            verified: false,
            ..weight(hi)
        });
    }
    // The smallest corner that covers the grid (to a relative 1e-9).
    let hi = if covers(&weight(lo), &grid) {
        lo
    } else {
        crate::numerics::bisection::boundary_of(
            hi,
            lo,
            crate::numerics::bisection::Midpoint::Geometric,
            |covering, short| covering / short < 1.0 + 1e-9,
            |t| covers(&weight(t), &grid),
        )
        .0
    };
    // The cover on a grid four times finer, l(w) computed afresh.
    let ws = &search.cache().grid.omega_rad_s;
    let (w_lo, w_hi) = ws
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &w| (a.min(w), b.max(w)));
    let fine = OmegaGrid::log_space(w_lo, w_hi, 4 * ws.len())?;
    let unit = ImcPd::design(&p.nominal(), 1.0)?;
    let fine_l: Vec<(f64, f64)> = fine
        .omega_rad_s
        .iter()
        .map(|&w| (w, ValueSet::new(p, &unit, w).uncertainty_bound().l_mult))
        .collect();
    let mut t = hi;
    for _ in 0..100 {
        if covers(&weight(t), &fine_l) {
            return Ok(RationalWeight {
                verified: true,
                ..weight(t)
            });
        }
        t *= 1.1;
    }
    Ok(weight(t))
}

/// lambda_min of the disk test with the bound `l` in place of l(w): the nominal limit, or the
/// largest lambda_2(w) over the family's grid, refined.
fn lambda_min_with_bound(search: &DesignSearch, l: impl Fn(f64) -> f64) -> LambdaMin {
    let plant = search.plant();
    let l_zero = l(0.0);
    if l_zero >= 1.0 {
        return LambdaMin::NoLambda {
            reason: NoLambdaReason::GainSpread { l_zero },
        };
    }
    let mut ws = search.cache().grid.omega_rad_s.clone();
    ws.sort_by(f64::total_cmp);
    let f = |w: f64| search.disk_fail_max(w, l(w));
    let samples: Vec<(f64, f64)> = ws.iter().map(|&w| (w, f(w))).collect();
    let (w, lambda) = refine_maxima(&samples, f);
    let limit = nominal_stability_limit(&plant.nominal());
    if lambda > limit * (1.0 + 1e-12) {
        LambdaMin::Frequency {
            lambda_s: lambda,
            omega_rad_s: w,
        }
    } else {
        LambdaMin::NominalLimit { lambda_s: limit }
    }
}
