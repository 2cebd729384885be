//! The simulated campaign against Table 2: the comparison the servo's calibration minimises
//! and the app's campaign panel shows.
//!
//! For a campaign result (members q_i = (K_i, tau_i, theta_i), i = 1..8) and a reference
//! family (Table 2, members q_i^ref at the same amplitudes):
//! * per member and parameter the relative difference `d_i = q_i / q_i^ref - 1`;
//! * per parameter the RMS relative error `sqrt(mean_i d_i^2)`;
//! * per parameter the box width ratio `(max_i q_i - min_i q_i) / (max q^ref - min q^ref)`
//!   (1 = the paper's spread);
//! * lambda_min of the simulated family by the disk test and by the critical direction theory
//!   ([`crate::analysis::DesignSearch`]), beside the reference family's (Table 2: 0.2635 s and
//!   0.1960 s).
//!
//! [`CalibrationReport::of`] computes all of it; [`CalibrationReport::goals_met`] checks the
//! goals of the calibration: RMS relative error <= 5 % for each parameter, each
//! box width within 25 % of the paper's, both lambda_min within 5 % of the paper's.

use super::CampaignResult;
use crate::analysis::DesignSearch;
use crate::analysis::design::RobustnessTest;
use crate::model::{Family, PlantParams};
use serde::{Deserialize, Serialize};

/// Goal: the largest RMS relative error of each parameter.
pub const GOAL_RMS_REL_ERROR: f64 = 0.05;
/// Goal: the largest relative deviation of a box width from the paper's.
pub const GOAL_BOX_WIDTH_DEVIATION: f64 = 0.25;
/// Goal: the largest relative deviation of lambda_min (each test) from the paper's.
pub const GOAL_LAMBDA_MIN_DEVIATION: f64 = 0.05;

/// One parameter triple's relative differences, or any per-parameter figure.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct PerParameter {
    #[serde(rename = "K")]
    pub k: f64,
    pub tau: f64,
    pub theta: f64,
}

impl PerParameter {
    fn of(p: &PlantParams) -> Self {
        Self {
            k: p.k(),
            tau: p.tau(),
            theta: p.theta(),
        }
    }

    fn zip(self, o: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        Self {
            k: f(self.k, o.k),
            tau: f(self.tau, o.tau),
            theta: f(self.theta, o.theta),
        }
    }

    /// The three figures as an array (K, tau, theta).
    pub fn as_array(&self) -> [f64; 3] {
        [self.k, self.tau, self.theta]
    }
}

/// One member of the simulated family beside its reference.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrationRow {
    pub label: String,
    pub amplitude_rev: f64,
    /// The simulated member (K, tau_s, theta_s).
    pub simulated: PerParameter,
    /// The reference member (Table 2).
    pub reference: PerParameter,
    /// simulated / reference - 1.
    pub rel_diff: PerParameter,
}

/// lambda_min of one family by both tests, s (None where no lambda passes).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct LambdaMins {
    pub disk_s: Option<f64>,
    pub cdt_s: Option<f64>,
}

impl LambdaMins {
    /// Both lambda_min of a family (None for a family the analysis rejects).
    pub fn of(family: &Family) -> Self {
        match DesignSearch::new(&family.uncertain_plant()) {
            Ok(search) => Self {
                disk_s: search.lambda_min(RobustnessTest::Disk).lambda_s(),
                cdt_s: search.lambda_min(RobustnessTest::Cdt).lambda_s(),
            },
            Err(_) => Self::default(),
        }
    }
}

/// The simulated family against the reference (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrationReport {
    pub rows: Vec<CalibrationRow>,
    /// RMS over the members of the relative differences.
    pub rms_rel_error: PerParameter,
    /// Simulated box width / reference box width.
    pub box_width_ratio: PerParameter,
    pub simulated_nominal: PlantParams,
    pub reference_nominal: PlantParams,
    pub simulated_lambda_min: LambdaMins,
    pub reference_lambda_min: LambdaMins,
}

/// Why a campaign cannot be compared with a reference family.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CalibrationError {
    #[error("the campaign has {simulated} members, the reference family {reference}")]
    MemberCount { simulated: usize, reference: usize },
    #[error(
        "member {index}: the campaign's amplitude {simulated} rev differs from the reference's {reference:?}"
    )]
    Amplitude {
        index: usize,
        simulated: f64,
        reference: Option<f64>,
    },
    #[error("reference member {index} has a parameter <= 0 or not finite")]
    BadReference { index: usize },
}

impl CalibrationReport {
    /// The campaign `result` against Table 2.
    pub fn against_table2(result: &CampaignResult) -> Result<Self, CalibrationError> {
        // Table 2's lambda_min, searched once per process.
        static TABLE2_LAMBDA_MIN: std::sync::OnceLock<LambdaMins> = std::sync::OnceLock::new();
        let table2 = Family::table2();
        let reference_lambda_min = *TABLE2_LAMBDA_MIN.get_or_init(|| LambdaMins::of(&table2));
        Self::with_reference_lambda_min(result, &table2, reference_lambda_min)
    }

    /// The campaign `result` against `reference` (members in the same order and at the same
    /// amplitudes).
    pub fn of(result: &CampaignResult, reference: &Family) -> Result<Self, CalibrationError> {
        Self::with_reference_lambda_min(result, reference, LambdaMins::of(reference))
    }

    /// [`Self::of`] with the reference's lambda_min given.
    fn with_reference_lambda_min(
        result: &CampaignResult,
        reference: &Family,
        reference_lambda_min: LambdaMins,
    ) -> Result<Self, CalibrationError> {
        let sim = &result.members;
        let refm = reference.members();
        if sim.len() != refm.len() || sim.is_empty() {
            return Err(CalibrationError::MemberCount {
                simulated: sim.len(),
                reference: refm.len(),
            });
        }
        let mut rows = Vec::with_capacity(sim.len());
        for (i, (s, r)) in sim.iter().zip(refm).enumerate() {
            if let Some(a) = r.amplitude_rev
                && (a - s.amplitude_rev).abs() > 1e-9
            {
                return Err(CalibrationError::Amplitude {
                    index: i,
                    simulated: s.amplitude_rev,
                    reference: r.amplitude_rev,
                });
            }
            let reference = PerParameter::of(&r.params);
            if reference
                .as_array()
                .iter()
                .any(|v| !(v.is_finite() && *v > 0.0))
            {
                return Err(CalibrationError::BadReference { index: i });
            }
            let simulated = PerParameter::of(&s.params);
            rows.push(CalibrationRow {
                label: s.label.clone(),
                amplitude_rev: s.amplitude_rev,
                simulated,
                reference,
                rel_diff: simulated.zip(reference, |a, b| a / b - 1.0),
            });
        }
        let n = rows.len() as f64;
        let rms = |f: fn(&PerParameter) -> f64| {
            (rows.iter().map(|r| f(&r.rel_diff).powi(2)).sum::<f64>() / n).sqrt()
        };
        let width = |f: fn(&PerParameter) -> f64, sim: bool| {
            let vals = rows.iter().map(|r| {
                if sim {
                    f(&r.simulated)
                } else {
                    f(&r.reference)
                }
            });
            let (lo, hi) = vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            });
            hi - lo
        };
        let ratio = |f: fn(&PerParameter) -> f64| width(f, true) / width(f, false);
        Ok(Self {
            rms_rel_error: PerParameter {
                k: rms(|p| p.k),
                tau: rms(|p| p.tau),
                theta: rms(|p| p.theta),
            },
            box_width_ratio: PerParameter {
                k: ratio(|p| p.k),
                tau: ratio(|p| p.tau),
                theta: ratio(|p| p.theta),
            },
            rows,
            simulated_nominal: result.nominal,
            reference_nominal: reference.nominal(),
            simulated_lambda_min: LambdaMins::of(&result.family),
            reference_lambda_min,
        })
    }

    /// lambda_min simulated / reference - 1 by (disk, CDT); None where either is missing.
    pub fn lambda_min_rel_diff(&self) -> (Option<f64>, Option<f64>) {
        let d = |a: Option<f64>, b: Option<f64>| Some(a? / b? - 1.0);
        (
            d(
                self.simulated_lambda_min.disk_s,
                self.reference_lambda_min.disk_s,
            ),
            d(
                self.simulated_lambda_min.cdt_s,
                self.reference_lambda_min.cdt_s,
            ),
        )
    }

    /// Whether each goal of the module docs holds: (RMS errors, box widths, lambda_min).
    pub fn goals_met(&self) -> [bool; 3] {
        let rms = self
            .rms_rel_error
            .as_array()
            .iter()
            .all(|&e| e <= GOAL_RMS_REL_ERROR);
        let widths = self
            .box_width_ratio
            .as_array()
            .iter()
            .all(|&r| (r - 1.0).abs() <= GOAL_BOX_WIDTH_DEVIATION);
        let (disk, cdt) = self.lambda_min_rel_diff();
        let lambda = [disk, cdt]
            .iter()
            .all(|d| d.is_some_and(|d| d.abs() <= GOAL_LAMBDA_MIN_DEVIATION));
        [rms, widths, lambda]
    }
}
