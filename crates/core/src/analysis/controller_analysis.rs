//! The robust analysis of one fixed controller C (any PD, PI or PID, [`super::controller`]) over
//! the box: the same tests as for the IMC-PD, for C.
//!
//! * At one frequency the loop's value set is C(jw) V(jw), a rotation and scaling of the plant's
//!   exact set, so its boundary is still on the 12 edge images; the disk (l(w) is the plant's,
//!   since C cancels in |L - L0| / |L0|; T0 = L0/(1 + L0) with L0 = C p0), the critical line,
//!   rho_c and k_N (Eqs. 21, 22, 33) are read on it as for the IMC-PD ([`super::LoopAnalysis`]).
//! * Nominal stability and the CDT verdict are exact, from the gain ray through C
//!   ([`super::gain_ray`]: g = 1 on the ray g C): the nominal loop is stable iff its root count
//!   Z(1) is 0, and the box is robustly stable (zero exclusion, Eq. 22's theorem with exact value
//!   sets) iff g = 1 lies in one of the ray's robustly stable intervals. The robust gain margin
//!   is that interval's upper end. For the IMC-PD of lambda, the ray through it is the IMC line
//!   (g = lambda / lambda'), so lambda_min (CDT) = lambda / margin.
//! * The peaks max_w |T0| l and max_w k_N are taken on a log grid over the family's and the
//!   controller's frequencies (the lowest 1e-2 / T, T the slowest time scale; the highest where
//!   the loop-magnitude bound of every member falls to 0.01, above which both quantities are
//!   below 0.0203, as in [`super::frequency`]), refined by golden sections, with the frequencies
//!   of the nominal's crossings and of the ray's boundary members added; where the CDT fails
//!   with a stable nominal, a member whose loop passes through -1 is found on the trace and its
//!   frequency added too (-1 lies in V and in the disk there, so both peaks are >= 1). The disk
//!   test's verdict is its peak < 1 (and, since the disk holds V, never robust where the CDT is
//!   not).
//! * The worst member: at the k_N peak (or a given w), the box point at the critical
//!   perturbation point (Eq. 33); where the box is not robust, among that one, the member through
//!   -1 and the members at the ends of the trace's component holding 1, the one whose rightmost
//!   closed-loop pole lies farthest right (Newton on the characteristic quasi-polynomial,
//!   checked by the argument principle).
//! * The margins of the box: the gain margin is the robust gain margin; Ms = max 1/dist(-1, V),
//!   Mt = max |z/(1 + z)| over V, the phase margin min over the members' gain crossovers of
//!   pi + Phi (the edge images' intersections with the unit circle, Phi the continuous phase of
//!   [`super::controller`]), the delay margin min PM/w: as in [`super::margins`], on the grid and
//!   refined.
//!
//! Assumptions: the loop is strictly proper ([`Controller::check_loop`]) and the box connected.

use super::controller::{Controller, LoopPhase, Pole, phase_residual, rightmost_pole};
use super::design::{Peak, Peaks, refine_maxima};
use super::gain_ray::{GainRay, RobustGainMargin, gain_ray, member_crossings, member_reaching};
use super::margins::{FamilyMargin, ms_at, mt_at, unit_circle_fractions};
use super::{AnalysisError, EdgeId, LoopAnalysis, ValueSet, Verdict, WorstKind};
use crate::model::{PlantParams, UncertainPlant};
use num_complex::Complex64;
use serde::Serialize;

/// Points per decade of the peak grid.
const POINTS_PER_DECADE: f64 = 200.0;
/// Where every member's |L| is below this, neither test can reach 1 (see the module docs).
const TAIL_MAGNITUDE: f64 = 0.01;

/// Both verdicts and the nominal's stability under C.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct ControllerVerdicts {
    pub nominal_stable: bool,
    pub disk: Verdict,
    pub cdt: Verdict,
}

/// The analysis of one controller over the box.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ControllerAnalysis {
    pub controller: Controller,
    pub verdicts: ControllerVerdicts,
    pub peaks: Peaks,
    pub robust_gain_margin: RobustGainMargin,
    pub ray: GainRay,
    /// A member whose loop passes through -1 (frequency, member), where the CDT fails with a
    /// stable nominal.
    pub event: Option<(f64, PlantParams)>,
    /// The frequencies the peaks were searched over, rad/s.
    pub omega_range_rad_s: [f64; 2],
}

/// The worst member under a controller.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ControllerWorst {
    pub omega_rad_s: f64,
    pub plant: PlantParams,
    pub edge: Option<EdgeId>,
    pub kind: WorstKind,
    /// k_N at `omega_rad_s`.
    pub k_n: f64,
    /// Its closed loop has a pole with Re > 0.
    pub destabilising: bool,
    pub rightmost_pole: Complex64,
    pub pole_verified: bool,
}

/// The frequency range of the peaks for `c` on `plant`.
pub fn peak_range_rad_s(plant: &UncertainPlant, c: &Controller) -> [f64; 2] {
    let (n, b) = (&plant.nominal, &plant.param_box);
    let slow = [b.tau.hi, n.tau, b.theta.hi]
        .into_iter()
        .chain(c.time_scales_s())
        .fold(0.0, f64::max);
    let lo = 1e-2 / slow;
    let bound = |w: f64| b.k.hi * c.magnitude_bound(w) / (w * (w * b.tau.lo).hypot(1.0));
    let mut hi = lo * 10.0;
    while bound(hi) >= TAIL_MAGNITUDE && hi < f64::MAX / 4.0 {
        hi *= 2.0;
    }
    [lo, hi]
}

fn log_points(lo: f64, hi: f64) -> Vec<f64> {
    let n = (((hi / lo).log10() * POINTS_PER_DECADE).ceil() as usize).clamp(2, 1_000_000);
    (0..=n)
        .map(|i| lo * (hi / lo).powf(i as f64 / n as f64))
        .collect()
}

/// The analysis of `c` over the box of `plant` (module docs).
pub fn analyse_controller(
    plant: &UncertainPlant,
    c: &Controller,
) -> Result<ControllerAnalysis, AnalysisError> {
    let ray = gain_ray(plant, c)?;
    let margin = ray.margin();
    let nominal_stable = ray.nominal_stable_at(1.0);
    let event = if nominal_stable && !margin.robust {
        member_reaching(plant, c, 1.0, ray.omega_range_rad_s)
    } else {
        None
    };
    let range = peak_range_rad_s(plant, c);
    let mut grid = log_points(range[0], range[1]);
    let mut extra: Vec<f64> = ray
        .nominal_crossings
        .iter()
        .map(|x| x.omega_rad_s)
        .collect();
    for r in &ray.reach {
        extra.extend(r.lo_at.map(|a| a.0));
        extra.extend(r.hi_at.map(|a| a.0));
    }
    extra.extend(event.map(|e| e.0));
    grid.extend(extra.iter().copied().filter(|w| w.is_finite() && *w > 0.0));
    grid.sort_by(f64::total_cmp);
    grid.dedup();
    let values: Vec<(f64, f64, f64)> = grid
        .iter()
        .map(|&w| {
            let at = LoopAnalysis::new(plant, c, w);
            (w, at.t0_abs * at.l_mult, at.cpr.k_n)
        })
        .collect();
    let disk_at = |w: f64| {
        let at = LoopAnalysis::new(plant, c, w);
        at.t0_abs * at.l_mult
    };
    let cdt_at = |w: f64| LoopAnalysis::new(plant, c, w).cpr.k_n;
    let peak = |pick: fn(&(f64, f64, f64)) -> f64, f: &dyn Fn(f64) -> f64| {
        let samples: Vec<(f64, f64)> = values.iter().map(|v| (v.0, pick(v))).collect();
        let mut best = refine_maxima(&samples, f);
        if let Some((w, _)) = event {
            let v = f(w).max(1.0);
            if v > best.1 {
                best = (w, v);
            }
        }
        Peak {
            value: best.1,
            omega_rad_s: best.0,
            range_rad_s: range,
        }
    };
    let peaks = Peaks {
        disk: peak(|v| v.1, &disk_at),
        cdt: peak(|v| v.2, &cdt_at),
    };
    let cdt = if !nominal_stable {
        Verdict::NominalUnstable
    } else if margin.robust {
        Verdict::Robust
    } else {
        Verdict::NotRobust
    };
    let disk = match cdt {
        Verdict::NominalUnstable => Verdict::NominalUnstable,
        Verdict::Robust if peaks.disk.value < 1.0 => Verdict::Robust,
        _ => Verdict::NotRobust,
    };
    Ok(ControllerAnalysis {
        controller: *c,
        verdicts: ControllerVerdicts {
            nominal_stable,
            disk,
            cdt,
        },
        peaks,
        robust_gain_margin: margin,
        ray,
        event,
        omega_range_rad_s: range,
    })
}

/// The rightmost pole of member `q` under `c`, with its own crossings as Newton's starts.
pub fn member_pole(c: &Controller, q: &PlantParams, range: [f64; 2], hint: f64) -> Pole {
    let phase = LoopPhase::new(c);
    let mut hints: Vec<f64> = member_crossings(c, &phase, q, range[0], range[1])
        .into_iter()
        .map(|x| x.omega_rad_s)
        .collect();
    hints.push(hint);
    rightmost_pole(c, q, &hints)
}

impl ControllerAnalysis {
    /// The worst member at `omega_rad_s` if given, else at the k_N peak (module docs).
    pub fn worst_member(
        &self,
        plant: &UncertainPlant,
        omega_rad_s: Option<f64>,
    ) -> Result<ControllerWorst, AnalysisError> {
        let c = &self.controller;
        let w = match omega_rad_s {
            Some(w) if w.is_finite() && w > 0.0 => w,
            Some(w) => return Err(AnalysisError::BadOmega(w)),
            None => self.peaks.cdt.omega_rad_s.max(self.omega_range_rad_s[0]),
        };
        let at = LoopAnalysis::new(plant, c, w);
        let (q, edge) = match (at.cpr.edge, at.cpr.param_value) {
            (Some(i), Some(v)) => (
                at.value_set.edge_member(i, v),
                Some(at.value_set.edges[i].id),
            ),
            _ => (plant.nominal, None),
        };
        let range = self.ray.omega_range_rad_s;
        let mut best = (
            w,
            q,
            edge,
            WorstKind::CriticalPerturbation,
            member_pole(c, &q, range, w),
        );
        if omega_rad_s.is_none() && !self.verdicts.cdt.is_robust() {
            let mut candidates: Vec<(f64, PlantParams)> = Vec::new();
            candidates.extend(self.event);
            if let Some(r) = self
                .ray
                .reach
                .iter()
                .find(|r| r.lo <= 1.0 && r.hi.is_none_or(|h| h >= 1.0))
            {
                candidates.extend(r.lo_at);
                candidates.extend(r.hi_at);
            }
            if !self.verdicts.nominal_stable {
                candidates.push((w, plant.nominal));
            }
            for (wc, qc) in candidates {
                let pole = member_pole(c, &qc, range, wc);
                if pole.pole.re > best.4.pole.re {
                    best = (wc, qc, None, WorstKind::NegativeAxisReach, pole);
                }
            }
        }
        let (w, q, edge, kind, pole) = best;
        let k_n = LoopAnalysis::new(plant, c, w).cpr.k_n;
        Ok(ControllerWorst {
            omega_rad_s: w,
            plant: q,
            edge,
            kind,
            k_n,
            destabilising: pole.pole.re > 1e-9 * pole.pole.norm(),
            rightmost_pole: pole.pole,
            pole_verified: pole.verified,
        })
    }

    /// The worst margins of the box under the controller (module docs).
    pub fn margins(&self, plant: &UncertainPlant) -> ControllerMargins {
        let c = &self.controller;
        let null = |reason: &'static str| FamilyMargin {
            value: None,
            omega_rad_s: None,
            plant: None,
            reason: Some(reason),
        };
        let nominal_stable = self.verdicts.nominal_stable;
        let robust = self.verdicts.cdt.is_robust();
        if !nominal_stable {
            let n = null(
                "the nominal loop is unstable under this controller: no margin of the family is defined",
            );
            return ControllerMargins {
                nominal_stable,
                robust,
                gain_margin: n,
                phase_margin_deg: n,
                delay_margin_s: n,
                ms: n,
                mt: n,
            };
        }
        let m = &self.robust_gain_margin;
        let gain_margin = FamilyMargin {
            value: m.value,
            omega_rad_s: m.omega_rad_s,
            plant: m.plant,
            reason: match (m.robust, m.value) {
                (true, None) => Some("infinite: no gain above makes a member unstable"),
                (true, _) => None,
                (false, _) => Some(
                    "<= 1: a member is unstable or on the stability boundary; the value is the \
                     factor the gains must shrink by to be robust (0: no smaller gain is)",
                ),
            },
        };
        let [lo, hi] = self.omega_range_rad_s;
        let grid = log_points(lo, hi);
        let vs_at = |w: f64| ValueSet::with_controller(plant, c, w);
        let phase = LoopPhase::new(c);
        let pm_at = |vs: &ValueSet| -> (f64, Option<PlantParams>) {
            let w = vs.omega_rad_s;
            let mut best = (f64::INFINITY, None);
            for (i, e) in vs.edges.iter().enumerate() {
                for s in unit_circle_fractions(&e.shape, 1.0) {
                    let q = vs.edge_params(i, s);
                    let pm = phase_residual(&phase, &q, w);
                    if pm < best.0 {
                        best = (pm, Some(q));
                    }
                }
            }
            best
        };
        let margin_of =
            |w: f64, value: f64, q: Option<PlantParams>, finite_only: bool| FamilyMargin {
                value: (value.is_finite() || !finite_only).then_some(value),
                omega_rad_s: Some(w),
                plant: q,
                reason: None,
            };
        let maximum = |f: &dyn Fn(f64) -> f64| {
            let samples: Vec<(f64, f64)> = grid.iter().map(|&w| (w, f(w))).collect();
            refine_maxima(&samples, f)
        };
        let (ms, mt) = if robust {
            let ms_f = |w: f64| ms_at(&vs_at(w), 1.0, true).0;
            let mt_f = |w: f64| mt_at(&vs_at(w), 1.0, true).0;
            let (w_ms, v_ms) = maximum(&ms_f);
            let (w_mt, v_mt) = maximum(&mt_f);
            let member = |w: f64, f: fn(&ValueSet, f64, bool) -> super::margins::Attained| {
                let vs = vs_at(w);
                f(&vs, 1.0, true).1.map(|(i, s)| vs.edge_params(i, s))
            };
            (
                margin_of(w_ms, v_ms, member(w_ms, ms_at), true),
                margin_of(w_mt, v_mt, member(w_mt, mt_at), true),
            )
        } else {
            let unbounded = FamilyMargin {
                value: None,
                omega_rad_s: self.event.map(|e| e.0),
                plant: self.event.map(|e| e.1),
                reason: Some(
                    "unbounded: a member of the box has a closed-loop pole on or right of the \
                     imaginary axis",
                ),
            };
            (unbounded, unbounded)
        };
        let pm_f = |w: f64| -pm_at(&vs_at(w)).0;
        let dm_f = |w: f64| -pm_at(&vs_at(w)).0 / w;
        let (w_pm, neg_pm) = maximum(&pm_f);
        let (w_dm, neg_dm) = maximum(&dm_f);
        let none = null("infinite: no member of the box has a gain crossover");
        let (mut pm, mut dm) = if neg_pm.is_finite() {
            (
                margin_of(w_pm, (-neg_pm).to_degrees(), pm_at(&vs_at(w_pm)).1, true),
                margin_of(w_dm, -neg_dm, pm_at(&vs_at(w_dm)).1, true),
            )
        } else {
            (none, none)
        };
        if !robust {
            pm.reason = Some("<= 0: a member of the box is unstable or on the stability boundary");
            if pm.value.is_none_or(|v| v > 0.0)
                && let Some((w, q)) = self.event
            {
                pm.value = Some(0.0);
                pm.omega_rad_s = Some(w);
                pm.plant = Some(q);
            }
            dm = null("none: a member of the box is already unstable or on the stability boundary");
        }
        ControllerMargins {
            nominal_stable,
            robust,
            gain_margin,
            phase_margin_deg: pm,
            delay_margin_s: dm,
            ms,
            mt,
        }
    }
}

/// The worst margins over the box under one controller.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ControllerMargins {
    pub nominal_stable: bool,
    pub robust: bool,
    /// The robust gain margin ([`RobustGainMargin`]).
    pub gain_margin: FamilyMargin,
    pub phase_margin_deg: FamilyMargin,
    pub delay_margin_s: FamilyMargin,
    pub ms: FamilyMargin,
    pub mt: FamilyMargin,
}
