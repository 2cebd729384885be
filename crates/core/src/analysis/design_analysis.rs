//! The one analysis of one design over the box: what the user designs ([`Design`]: the paper's
//! rule, the IMC-PD with its knob lambda, or any PD, PI or PID [`Controller`]) and one set of
//! results for it ([`Analysis`]: the nominal's stability, both verdicts, both peaks, the robust
//! gain margin and intervals, the smallest robust knob, and on request the margins, the worst
//! member and the curves). The app and the CLI call this and nothing beside it.
//!
//! Two engines compute it, into the same types:
//! * the IMC-PD's exact events ([`super::design`], [`super::stability_limit`],
//!   [`super::margins`], [`super::worst`]): lambda_min from the box's critical member and the
//!   disk test's failing bands, the peaks on the family's lambda-free cache of value sets with
//!   their w -> 0 limits in closed form;
//! * any controller's ([`super::controller_analysis`]): the gain ray through C (nominal
//!   stability and the CDT verdict exact, by zero exclusion), the peaks and margins on a
//!   geometric lattice of the family's grid, refined.
//!
//! Which engine reads a design is decided once, here, from the design: an IMC-PD is read by
//! the first, whether it was built as one or given as a PD without filter or integral action
//! whose Td = Kd/Kp is tau0 to [`IMC_TD_REL`] (the IMC-PD of lambda = 1/(Kp K0), Eqs. 18-20)
//! with that lambda in the range the family supports. So the same controller gives the same
//! numbers however it was entered. Every other design is read by the second. On an IMC-PD both
//! engines agree (the verdicts exactly, peaks and margins to their refinement; the tests hold
//! them equal).
//!
//! The IMC-PD's gain ray is its line: g times the IMC-PD of lambda is the IMC-PD of lambda / g.
//! Along it every crossing of the negative real axis is destabilising
//! ([`super::stability_limit`]), so the robustly stable gains are (0, lambda / x0), x0 the box's
//! largest first-crossover reach, which is lambda_min (CDT): the robust gain margin is
//! lambda / lambda_min and lambda_min = lambda / margin.

use super::controller_analysis::{ControllerAnalysis, analyse_controller_cached};
use super::curves::{CurveCache, Curves, OmegaGrid, controller_curves};
use super::design::{DesignSearch, LambdaMin, Peaks, RobustnessTest};
use super::gain_ray::RobustGainMargin;
use super::margins::{FamilyMargins, NegativeReach, family_margins};
use super::worst::{worst_at_peak, worst_member};
use super::{AnalysisError, Controller, FrequencyAnalysis, ValueSet, Verdicts, WorstMember};
use crate::model::{ImcPd, PlantParams, UncertainPlant, loop_response};
use num_complex::Complex64;
use serde::Serialize;

/// How close Kd/Kp must be to tau0, relative, for a filterless PD to be read as the IMC-PD:
/// far above the rounding of Kp = 1/(lambda K0), Kd = tau0/(lambda K0) written out in decimal,
/// far below what moves any result by 1e-9.
pub const IMC_TD_REL: f64 = 1e-12;

/// What the user designs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Design {
    /// The paper's rule on the family's nominal: the IMC-PD at lambda (Eqs. 18-20).
    ImcPd(ImcPd),
    /// Any PD, PI or PID.
    Free(Controller),
}

impl Design {
    /// The IMC-PD at `lambda_s`, in the range the family supports.
    pub fn imc_pd(search: &DesignSearch, lambda_s: f64) -> Result<Self, AnalysisError> {
        let lambda_s = search.check_lambda(lambda_s)?;
        Ok(Self::ImcPd(ImcPd::design(
            &search.plant().nominal(),
            lambda_s,
        )?))
    }

    /// Any controller whose loops with the family are strictly proper.
    pub fn free(search: &DesignSearch, c: Controller) -> Result<Self, AnalysisError> {
        c.check_loop(search.plant())?;
        Ok(Self::Free(c))
    }

    /// C(s) of the design (the IMC-PD as the PD it is).
    pub fn controller(&self) -> Controller {
        match self {
            Self::ImcPd(c) => Controller::imc_pd(c),
            Self::Free(c) => *c,
        }
    }

    /// The knob lambda, where the design was built as an IMC-PD.
    pub fn lambda_s(&self) -> Option<f64> {
        match self {
            Self::ImcPd(c) => Some(c.lambda_s()),
            Self::Free(_) => None,
        }
    }

    /// The IMC-PD this design is, where it is one (module docs): then the IMC engine reads it.
    pub fn as_imc_pd(&self, search: &DesignSearch) -> Option<ImcPd> {
        let c = match self {
            Self::ImcPd(c) => return Some(*c),
            Self::Free(c) => c,
        };
        let n = &search.plant().nominal();
        if c.ki() != 0.0 || c.tf_s() != 0.0 || c.kp() <= 0.0 {
            return None;
        }
        if (c.kd() / c.kp() - n.tau()).abs() > IMC_TD_REL * n.tau() {
            return None;
        }
        let lambda_s = search.check_lambda(1.0 / (c.kp() * n.k())).ok()?;
        ImcPd::design(n, lambda_s).ok()
    }

    /// The loop L(jw) of member `q` under the design.
    pub fn loop_response(&self, q: &PlantParams, omega_rad_s: f64) -> Complex64 {
        match self {
            Self::ImcPd(c) => loop_response(q, c, omega_rad_s),
            Self::Free(c) => super::controller::loop_response(c, q, omega_rad_s),
        }
    }

    /// The loops' value set at `omega_rad_s` under the design.
    pub fn value_set(&self, plant: &UncertainPlant, omega_rad_s: f64) -> ValueSet {
        match self {
            Self::ImcPd(c) => ValueSet::new(plant, c, omega_rad_s),
            Self::Free(c) => ValueSet::with_controller(plant, c, omega_rad_s),
        }
    }

    /// Everything at one frequency under the design.
    pub fn at(&self, plant: &UncertainPlant, omega_rad_s: f64) -> FrequencyAnalysis {
        FrequencyAnalysis::of(self.value_set(plant, omega_rad_s))
    }

    /// `omega_rad_s` where the design is analysed at it: finite and > 0, and for an IMC-PD
    /// within the frequencies its family is analysed at ([`DesignSearch::check_omega`]).
    pub fn check_omega(
        &self,
        search: &DesignSearch,
        omega_rad_s: f64,
    ) -> Result<f64, AnalysisError> {
        if !(omega_rad_s.is_finite() && omega_rad_s > 0.0) {
            return Err(AnalysisError::BadOmega(omega_rad_s));
        }
        match self.as_imc_pd(search) {
            Some(c) => search.check_omega(c.lambda_s(), omega_rad_s),
            None => Ok(omega_rad_s),
        }
    }

    /// The curves over `grid`, every frequency checked ([`Design::check_omega`]).
    pub fn curves(&self, search: &DesignSearch, grid: &OmegaGrid) -> Result<Curves, AnalysisError> {
        for &w in &grid.omega_rad_s {
            self.check_omega(search, w)?;
        }
        match self.as_imc_pd(search) {
            Some(c) => Ok(CurveCache::new(search.plant(), grid.clone())?.curves(c.lambda_s())),
            None => Ok(Curves {
                lambda_s: f64::NAN,
                points: controller_curves(search.plant(), &self.controller(), grid),
            }),
        }
    }
}

/// The smallest robust lambda of each test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LambdaMins {
    pub disk: LambdaMin,
    pub cdt: LambdaMin,
}

impl LambdaMins {
    /// Both tests' lambda_min of the family of `search` (computed once per family, cached).
    pub fn of(search: &DesignSearch) -> Self {
        Self {
            disk: search.lambda_min(RobustnessTest::Disk),
            cdt: search.lambda_min(RobustnessTest::Cdt),
        }
    }

    /// The test's lambda_min.
    pub fn get(&self, test: RobustnessTest) -> LambdaMin {
        match test {
            RobustnessTest::Disk => self.disk,
            RobustnessTest::Cdt => self.cdt,
        }
    }
}

/// The analysis of one design over the box.
#[derive(Debug, Clone, PartialEq)]
pub struct Analysis {
    pub design: Design,
    /// C(s) of the design.
    pub controller: Controller,
    pub verdicts: Verdicts,
    pub peaks: Peaks,
    /// The factor the design's gains may be multiplied by before a member becomes unstable.
    pub robust_gain_margin: RobustGainMargin,
    /// The robustly stable gains g of the ray g C, ascending, as (lo, hi) (hi None: unbounded).
    pub robust_gain_intervals: Vec<(f64, Option<f64>)>,
    /// The smallest robust knob where the design is an IMC-PD: lambda_min of each test.
    pub lambda_min: Option<LambdaMins>,
    /// The frequencies the peaks were searched over, rad/s.
    pub omega_range_rad_s: [f64; 2],
    engine: Engine,
}

/// Which engine read the design, with what its later questions need.
#[derive(Debug, Clone, PartialEq)]
enum Engine {
    Imc(ImcPd),
    Free(Box<ControllerAnalysis>),
}

/// The analysis of `design` over the box of `search` (module docs).
pub fn analyse(search: &DesignSearch, design: &Design) -> Result<Analysis, AnalysisError> {
    Ok(analyse_on(search, design, false)?.0)
}

/// [`analyse`] with the curves on the family's grid (what the app draws), read from the same
/// values the peaks were searched on.
pub fn analyse_with_curves(
    search: &DesignSearch,
    design: &Design,
) -> Result<(Analysis, Curves), AnalysisError> {
    let (analysis, curves) = analyse_on(search, design, true)?;
    let curves = match curves {
        Some(c) => c,
        None => design.curves(search, &search.cache().grid)?,
    };
    Ok((analysis, curves))
}

fn analyse_on(
    search: &DesignSearch,
    design: &Design,
    with_curves: bool,
) -> Result<(Analysis, Option<Curves>), AnalysisError> {
    let controller = design.controller();
    if let Some(imc) = design.as_imc_pd(search) {
        let lambda_s = imc.lambda_s();
        let (peaks, curves) = if with_curves {
            let curves = search.cache().curves(lambda_s);
            (search.peaks_of(&curves), Some(curves))
        } else {
            (search.peaks(lambda_s), None)
        };
        let verdicts = search.verdicts(lambda_s);
        let robust_gain_margin = imc_gain_margin(search, lambda_s, verdicts.cdt.is_robust());
        let analysis = Analysis {
            design: *design,
            controller,
            verdicts,
            peaks,
            robust_gain_margin,
            robust_gain_intervals: vec![(0.0, robust_gain_margin.value)],
            lambda_min: Some(LambdaMins::of(search)),
            omega_range_rad_s: peaks.omega_range_rad_s(),
            engine: Engine::Imc(imc),
        };
        return Ok((analysis, curves));
    }
    controller.check_loop(search.plant())?;
    let (a, points) = analyse_controller_cached(search, &controller, with_curves)?;
    let curves = points.map(|points| Curves {
        lambda_s: f64::NAN,
        points,
    });
    let analysis = Analysis {
        design: *design,
        controller,
        verdicts: a.verdicts,
        peaks: a.peaks,
        robust_gain_margin: a.robust_gain_margin,
        robust_gain_intervals: a.ray.interval_pairs(),
        lambda_min: None,
        omega_range_rad_s: a.omega_range_rad_s,
        engine: Engine::Free(Box::new(a)),
    };
    Ok((analysis, curves))
}

/// The IMC-PD's robust gain margin at `lambda_s`: lambda / x0 (module docs), infinite where no
/// member reaches the negative real axis (a delay-free box).
fn imc_gain_margin(search: &DesignSearch, lambda_s: f64, robust: bool) -> RobustGainMargin {
    match NegativeReach::of(search) {
        Some(r) if r.reach > 0.0 => RobustGainMargin {
            value: Some(lambda_s / r.reach),
            omega_rad_s: Some(r.omega_rad_s),
            plant: r.plant,
            robust,
        },
        _ => RobustGainMargin {
            value: None,
            omega_rad_s: None,
            plant: None,
            robust,
        },
    }
}

impl Analysis {
    /// The worst margins of the box under the design (gain margin: the robust gain margin).
    pub fn margins(&self, search: &DesignSearch) -> Result<FamilyMargins, AnalysisError> {
        match &self.engine {
            Engine::Imc(c) => {
                family_margins(search, NegativeReach::of(search).as_ref(), c.lambda_s())
            }
            Engine::Free(a) => Ok(a.margins_in(search)),
        }
    }

    /// The worst member at `omega_rad_s` if given, else at the k_N peak; where the box is not
    /// robust, one that is unstable.
    pub fn worst_member(
        &self,
        search: &DesignSearch,
        omega_rad_s: Option<f64>,
    ) -> Result<WorstMember, AnalysisError> {
        match &self.engine {
            Engine::Imc(c) => match omega_rad_s {
                None => worst_at_peak(search, c.lambda_s(), &self.peaks.cdt),
                Some(_) => worst_member(search, c.lambda_s(), omega_rad_s),
            },
            Engine::Free(a) => a.worst_member(search.plant(), omega_rad_s),
        }
    }

    /// The IMC-PD the analysis read the design as, if it did.
    pub fn imc_pd(&self) -> Option<&ImcPd> {
        match &self.engine {
            Engine::Imc(c) => Some(c),
            Engine::Free(_) => None,
        }
    }
}
