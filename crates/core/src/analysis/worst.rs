//! The worst member of the box at one lambda: the plant whose loop comes closest to -1, and
//! below lambda_min (CDT) a plant that breaks the loop, with its rightmost closed-loop pole.
//!
//! * At a frequency w the critical perturbation radius rho_c is attained at a point of an edge
//!   image (Appendix, Eq. 33), known with its edge and the value of the edge's varying
//!   parameter; the box point q with L(jw, q) at that point is the worst member at w. Without
//!   a frequency, w is where k_N peaks (Eq. 22). A member is named by the edge it lies on
//!   ([`EdgeId::of_member`]: a vertex by its K-edge, whichever edge the search landed on).
//! * At or below lambda_min (CDT) the box's critical member ([`crate::analysis::stability_limit`]:
//!   K+, theta+ and the tau whose first phase crossover reaches farthest out on the negative
//!   real axis, x_0) is returned instead: its Nyquist curve crosses the negative real axis at
//!   -x_0 / lambda, and every crossover of this loop is a clockwise crossing, so its closed loop
//!   is unstable for lambda < x_0 = lambda_min (CDT) and has a pole on the imaginary axis at
//!   lambda = lambda_min. The CPR member need not be unstable itself (its point lies beyond -1
//!   on the critical line, not on the real axis).
//! * Below the nominal limit (lambda <= 2 theta0/pi) the nominal itself is unstable: of the CPR
//!   member, the critical member and the nominal, the one whose rightmost pole lies farthest
//!   right. Where every member so found is stable to rounding (a pole on the axis to the last
//!   digit), the box's vertices and members passing just beside -1 are searched
//!   ([`unstable_member`]). So where the box is not robust the worst member is unstable.
//! * The member's rightmost closed-loop pole comes from [`crate::analysis::poles`], checked by
//!   the argument principle; `destabilising` says whether it lies in the right half-plane.

use super::controller::LoopPhase;
use super::design::{DesignSearch, Peak, RobustnessTest};
use super::gain_ray::{member_crossings, member_reaching};
use super::poles::{RightmostPole, imc_pd_hints, rightmost_pole};
use super::{AnalysisError, Cpr, EdgeId, FrequencyAnalysis, ValueSet};
use crate::model::{Controller, ImcPd, PlantParams, UncertainPlant};
use num_complex::Complex64;
use serde::Serialize;

/// How the worst member was chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum WorstKind {
    /// The box point at the CPR point (at the given w, or at the k_N peak).
    CriticalPerturbation,
    /// The box point reaching farthest out on the negative real axis (below lambda_min CDT).
    NegativeAxisReach,
    /// The nominal plant: its own closed loop is unstable, and no member's pole lies further
    /// right.
    Nominal,
    /// The member with the rightmost closed-loop pole among the box's vertices and the members
    /// whose loops pass near -1 ([`unstable_member`]), where the members chosen above are
    /// stable to rounding.
    RightmostPole,
}

/// The worst member of the box under one controller: the IMC-PD of a lambda ([`worst_member`],
/// [`worst_at_peak`]) or any PD, PI or PID
/// ([`crate::analysis::ControllerAnalysis::worst_member`]). The caller knows the controller.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WorstMember {
    /// The frequency it is the worst at, rad/s.
    pub omega_rad_s: f64,
    pub plant: PlantParams,
    /// The edge of the box it lies on (None: a member inside a face or the box, e.g. the
    /// nominal).
    pub edge: Option<EdgeId>,
    pub kind: WorstKind,
    /// k_N at `omega_rad_s`.
    pub k_n: f64,
    /// Its closed loop has a pole with Re > 0.
    pub destabilising: bool,
    pub rightmost_pole: Complex64,
    /// The argument principle confirmed that no pole lies right of `rightmost_pole`.
    pub pole_verified: bool,
}

/// The worst member at `lambda_s`, at `omega_rad_s` if given, else at the k_N peak.
pub fn worst_member(
    search: &DesignSearch,
    lambda_s: f64,
    omega_rad_s: Option<f64>,
) -> Result<WorstMember, AnalysisError> {
    let lambda_s = search.check_lambda(lambda_s)?;
    let plant = search.plant();
    let controller = ImcPd::design(&plant.nominal(), lambda_s)?;
    let w = match omega_rad_s {
        Some(w) if w.is_finite() && w > 0.0 => search.check_omega(lambda_s, w)?,
        Some(w) => return Err(AnalysisError::BadOmega(w)),
        None => {
            return worst_at_peak(
                search,
                lambda_s,
                &search.peak(RobustnessTest::Cdt, lambda_s),
            );
        }
    };
    worst_at(search, &controller, w, None)
}

/// The box point at the critical perturbation point `cpr` of `vs` and its edge (the nominal and
/// None where no edge attains rho_c). A point within rounding of a vertex is moved onto it and
/// named by [`EdgeId::of_member`]: the same member is named alike whichever of its edges the
/// search landed on, at any frequency and under any controller.
pub(crate) fn cpr_member(vs: &ValueSet, cpr: &Cpr) -> (Option<EdgeId>, PlantParams) {
    match (cpr.edge, cpr.param_value) {
        (Some(i), Some(v)) => {
            let on_edge = vs.edge_member(i, v);
            match EdgeId::of_member(&vs.param_box(), &on_edge) {
                (Some(e), q) => (Some(e), q),
                // A point box: the value set's own edge.
                (None, q) => (Some(vs.edges[i].id), q),
            }
        }
        _ => (None, vs.nominal()),
    }
}

/// The worst member at `lambda_s` at the k_N peak `peak` (already computed, e.g. with the
/// curves); below lambda_min (CDT) an unstable one.
pub fn worst_at_peak(
    search: &DesignSearch,
    lambda_s: f64,
    peak: &Peak,
) -> Result<WorstMember, AnalysisError> {
    let lambda_s = search.check_lambda(lambda_s)?;
    let controller = ImcPd::design(&search.plant().nominal(), lambda_s)?;
    // At the w -> 0 limit: the lowest frequency examined.
    let w = if peak.omega_rad_s > 0.0 {
        peak.omega_rad_s
    } else {
        peak.range_rad_s[0]
    };
    worst_at(search, &controller, w, Some(peak))
}

fn worst_at(
    search: &DesignSearch,
    controller: &ImcPd,
    w: f64,
    peak: Option<&Peak>,
) -> Result<WorstMember, AnalysisError> {
    let plant = search.plant();
    let at = FrequencyAnalysis::new(plant, controller, w);
    // The member an isolated frequency gave the peak, where the value set read there again
    // misses it to rounding (a thin box's vertex on the critical line).
    let (edge, plant_q, k_n) = match peak.and_then(|p| p.member.map(|q| (p.value, q))) {
        Some((value, q)) => {
            let (edge, q) = EdgeId::of_member(&plant.param_box(), &q);
            (edge, q, value)
        }
        None => {
            let (edge, q) = cpr_member(&at.value_set, &at.cpr);
            (edge, q, at.cpr.k_n)
        }
    };
    let hints = imc_pd_hints(&plant_q, controller, Some(w));
    let pole = rightmost_pole(&Controller::imc_pd(controller), &plant_q, &hints);
    let mut worst = member(w, plant_q, edge, WorstKind::CriticalPerturbation, k_n, pole);
    let verdict = search.verdicts(controller.lambda_s()).cdt;
    let Some(range) = peak
        .map(|p| p.range_rad_s)
        .filter(|_| verdict != super::Verdict::Robust)
    else {
        return Ok(worst);
    };
    // Not robust: a member that is unstable. The box's critical member is, below lambda_min
    // (CDT) and above the nominal limit; below the nominal limit the nominal is, and the
    // member whose pole lies farthest right of the three is taken.
    let c = Controller::imc_pd(controller);
    let critical = critical_member(search, controller);
    if verdict == super::Verdict::NominalUnstable {
        let n = plant.nominal();
        let pole = member_pole(&c, &n, range, w);
        let nominal = member(w, n, None, WorstKind::Nominal, at.cpr.k_n, pole);
        for m in critical.into_iter().chain([nominal]) {
            if m.rightmost_pole.re > worst.rightmost_pole.re {
                worst = m;
            }
        }
    } else if let Some(m) = critical {
        worst = m;
    }
    if !worst.destabilising
        && let Some(m) = unstable_member(plant, &c, range)
        && m.rightmost_pole.re > worst.rightmost_pole.re
    {
        worst = m;
    }
    Ok(worst)
}

/// Where the box is not robust and the members found by construction are stable to rounding
/// (a pole on the axis itself, a crossing at -1 to the last digit): the member with the
/// rightmost closed-loop pole among the box's vertices and the members whose loops under `c`
/// pass through -x of the negative real axis for x = 1 +- 1e-2 and 1 +- 1e-4 (the trace's
/// deepest frequency, [`member_reaching`]): past a crossing of -1 one of each pair has a pole
/// to the right of the axis. Reported at its crossing of the axis beyond -1 nearest that pole
/// ([`crossing_near_pole`]). None where no candidate's pole is right of the axis.
pub(crate) fn unstable_member(
    plant: &UncertainPlant,
    c: &Controller,
    range: [f64; 2],
) -> Option<WorstMember> {
    let b = &plant.param_box();
    let mut candidates: Vec<(f64, PlantParams)> = Vec::new();
    for x in [1.0 + 1e-2, 1.0 - 1e-2, 1.0 + 1e-4, 1.0 - 1e-4] {
        candidates.extend(member_reaching(plant, c, x, range));
    }
    candidates.extend(b.vertices().map(|q| (f64::NAN, q)));
    let (w, q, pole) = candidates
        .into_iter()
        .map(|(w, q)| {
            let hint = if w.is_finite() { w } else { range[0] };
            (w, q, member_pole(c, &q, range, hint))
        })
        .filter(|(_, _, p)| p.pole.re.is_finite())
        .max_by(|a, b| a.2.pole.re.total_cmp(&b.2.pole.re))?;
    let w =
        crossing_near_pole(c, &q, range, &pole).unwrap_or(if w.is_finite() { w } else { range[0] });
    let (edge, q) = EdgeId::of_member(b, &q);
    let k_n = FrequencyAnalysis::with_controller(plant, c, w).cpr.k_n;
    let m = member(w, q, edge, WorstKind::RightmostPole, k_n, pole);
    m.destabilising.then_some(m)
}

/// The frequency nearest (in ratio) to the imaginary part of member `q`'s rightmost pole `pole`
/// where its loop under `c` crosses the negative real axis on the side of -1 that leaves a root
/// pair right of the axis at gain 1 ([`super::gain_ray`]: a falling phase beyond -1, a rising
/// one inside it): where its Nyquist curve passes the critical point on the wrong side. None
/// where it has no such crossing in `range`.
pub(crate) fn crossing_near_pole(
    c: &Controller,
    q: &PlantParams,
    range: [f64; 2],
    pole: &RightmostPole,
) -> Option<f64> {
    let phase = LoopPhase::new(c);
    let target = pole.pole.im.abs().max(range[0]);
    member_crossings(c, &phase, q, range[0], range[1])
        .into_iter()
        .filter(|x| x.destabilising == (x.reach >= 1.0))
        .map(|x| x.omega_rad_s)
        .min_by(|a, b| (a / target).ln().abs().total_cmp(&(b / target).ln().abs()))
}

fn member(
    omega_rad_s: f64,
    plant: PlantParams,
    edge: Option<EdgeId>,
    kind: WorstKind,
    k_n: f64,
    pole: RightmostPole,
) -> WorstMember {
    WorstMember::new(
        omega_rad_s,
        plant,
        edge,
        kind,
        k_n,
        pole.pole,
        pole.verified,
    )
}

impl WorstMember {
    /// The member with its rightmost closed-loop pole `pole` (`pole_verified`: by the argument
    /// principle); `destabilising` is read from the pole.
    pub(crate) fn new(
        omega_rad_s: f64,
        plant: PlantParams,
        edge: Option<EdgeId>,
        kind: WorstKind,
        k_n: f64,
        pole: Complex64,
        pole_verified: bool,
    ) -> Self {
        Self {
            omega_rad_s,
            plant,
            edge,
            kind,
            k_n,
            // Relative to the pole's own size, so that the test is the same at any time scale
            // (a box whose poles sit at 1e-8 rad/s is as unstable as one at 1e3).
            destabilising: pole.re > 1e-9 * pole.norm(),
            rightmost_pole: pole,
            pole_verified,
        }
    }
}

/// The box's critical member at its first crossover (None for a delay-free family).
fn critical_member(search: &DesignSearch, controller: &ImcPd) -> Option<WorstMember> {
    let c = search.critical_member()?;
    let plant = search.plant();
    // K+ and theta+: on a tau-edge, or at a vertex.
    let (edge, q) = EdgeId::of_member(&plant.param_box(), &c.plant);
    let at = FrequencyAnalysis::new(plant, controller, c.omega_rad_s);
    let hints = imc_pd_hints(&q, controller, Some(c.omega_rad_s));
    let pole = rightmost_pole(&Controller::imc_pd(controller), &q, &hints);
    Some(member(
        c.omega_rad_s,
        q,
        edge,
        WorstKind::NegativeAxisReach,
        at.cpr.k_n,
        pole,
    ))
}

/// The rightmost pole of member `q` under `c`, with its own crossings as Newton's starts.
pub fn member_pole(c: &Controller, q: &PlantParams, range: [f64; 2], hint: f64) -> RightmostPole {
    let phase = LoopPhase::new(c);
    let mut hints: Vec<f64> = member_crossings(c, &phase, q, range[0], range[1])
        .into_iter()
        .map(|x| x.omega_rad_s)
        .collect();
    hints.push(hint);
    rightmost_pole(c, q, &hints)
}
