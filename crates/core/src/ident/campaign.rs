//! The paper's identification campaign on the simulated servo (Section 2.1.2-2.1.3,
//! Tables 1 and 2).
//!
//! For each amplitude A in 1/8, 1/4, ..., 1 rev the set point moves through the operating
//! space [-1/2, 1/2] rev in both directions, as Table 1 does for 1/4 rev: it starts at 0,
//! goes up in steps of A to the highest level within 1/2, down to the lowest and back to 0
//! (for A = 1/4: 0, 1/4, 1/2, 1/4, 0, -1/4, -1/2, -1/4, 0, the eight experiments of Table 1
//! in its order), the cycle repeated until there are at least
//! [`MIN_EXPERIMENTS_PER_AMPLITUDE`] experiments. The levels are symmetric about 0, so no
//! side of the operating space (whose friction differs, [`crate::sim::servo`]) weighs more:
//! for A > 1/2 no step from 0 fits in the space, and the levels are +-A/2 (5/8 rev: -5/16,
//! 5/16, -5/16, ...), every experiment reversing the motion, as it must for any schedule of
//! such steps within 1 rev. Each set point is held [`HOLD_S`] seconds (the closed loop under
//! unity P control settles in about 3 s). The servo starts at rest at the first level. Each experiment is fitted (Eqs. 2-5)
//! and the fits are averaged per amplitude into a member; the members form the family
//! (Table 2 analogue), whose mean is the nominal (Eq. 6) and whose ranges the box (Eq. 11).
//!
//! Every amplitude has its own noise seed derived from the campaign's seed, so the
//! parallel [`run_campaign`] and the incremental [`CampaignRunner`] give identical results.
//!
//! # Calibration of the default servo
//! The defaults of [`crate::sim::ServoParams`] were fitted to Table 2 by running this campaign
//! inside a minimisation: `examples/calibrate_servo.rs` (seeded, deterministic; its docs give
//! the cost: the squared relative errors of the 24 identified numbers against Table 2, K's
//! weighted 4 times, plus small terms for the box widths, both lambda_min and Fig. 7's
//! overshoot), by a seeded random stage and restarted Nelder-Mead simplexes on the
//! parameters' logarithms (the campaign is deterministic but not smooth in the friction
//! parameters), plus a term holding the start threshold near the paper's 15 % of 12 V.
//! Fitted: drive gain, dead zone, compensation voltage, drive lag, disk inertia, static and
//! Coulomb friction, Stribeck velocity, the drag's coefficient and exponent and the friction's
//! position variation (`crate::sim::servo`'s docs: the Stribeck drop under a compensation set
//! for the start, and the power-law drag of a lubricated gear train, make K grow with the
//! amplitude). Held at their physical
//! values: the motor constants, the +-12 V supply, the backlash (2 degrees), the sampling and
//! computation delay, the sensor and the current limit. Values rounded to 4 digits.
//!
//! The result against Table 2 (README "Calibration", asserted within these tolerances by
//! tests/core/sim_calibration.rs): RMS relative errors K 2.6 %, tau 3.6 %, theta 4.2 %; box
//! widths 77 %, 100 %, 121 % of the paper's; lambda_min of the family 0.2542 s (disk) and
//! 0.1960 s (CDT) against 0.2635 and 0.1960. With lambda = 0.265 the IMC-PD steps of 1/4, 1/2
//! and 1 rev overshoot by at most 0.11 % (Fig. 7: none), steady-state errors below 0.0005 rev.

use super::{
    IdentError, Identification, IdentifyOptions, Record, experiment_spans, fit_span_cancellable,
    identification_of, identify_with,
};
use crate::cancel::CancelToken;
use crate::model::{Family, Member, ParamBox, PlantParams};
use crate::sim::{SampledController, ServoParams, run_sampled_loop};
use serde::{Deserialize, Serialize};

/// The campaign's identification: the linear model fitted to the nonlinear servo (as the
/// paper fits it to the rig) leaves a residual far above the simulated sensor's noise (its
/// quantisation: 85 times in the first experiment at 5/8 rev), which is the model's mismatch
/// and no failed fit; those fits are used, marked as accepted
/// ([`super::ExperimentFit::accepted`]). Fits on a bound stay refused.
pub const CAMPAIGN_OPTIONS: IdentifyOptions = IdentifyOptions {
    accept_at_bound: false,
    accept_above_noise: true,
};

/// Time each set point is held, s.
pub const HOLD_S: f64 = 4.0;
/// Fewest experiments per amplitude.
pub const MIN_EXPERIMENTS_PER_AMPLITUDE: usize = 4;
/// The operating space is [-HALF_RANGE_REV, HALF_RANGE_REV].
pub const HALF_RANGE_REV: f64 = 0.5;

/// The eight amplitudes of Table 2, rev.
pub fn campaign_amplitudes_rev() -> [f64; 8] {
    [0.125, 0.25, 0.375, 0.5, 0.625, 0.75, 0.875, 1.0]
}

fn label(amplitude_rev: f64) -> String {
    let eighths = (amplitude_rev * 8.0).round() as i64;
    if (amplitude_rev * 8.0 - eighths as f64).abs() > 1e-9 {
        return format!("{amplitude_rev} rev");
    }
    let g = gcd(eighths, 8);
    let (num, den) = (eighths / g, 8 / g);
    if den == 1 {
        format!("{num} rev")
    } else {
        format!("{num}/{den} rev")
    }
}

fn gcd(a: i64, b: i64) -> i64 {
    if b == 0 {
        a.abs().max(1)
    } else {
        gcd(b, a % b)
    }
}

/// The set-point levels for one amplitude (see the module docs): the first is where the servo
/// starts at rest, each later one ends an experiment.
pub fn setpoint_levels(amplitude_rev: f64) -> Vec<f64> {
    let eps = 1e-9;
    let a = amplitude_rev;
    if !(a > 0.0 && a <= 2.0 * HALF_RANGE_REV + eps) {
        return vec![0.0];
    }
    // The levels are c + n A, symmetric about 0: c = 0 (0 is a level, as in Table 1) or
    // c = A/2 (the levels straddle 0), whichever reaches farther into [-1/2, 1/2]; a tie
    // keeps Table 1's c = 0.
    let reach = |c: f64| c + a * ((HALF_RANGE_REV - c) / a + eps).floor();
    let top = if a <= HALF_RANGE_REV + eps && reach(0.0) + eps >= reach(0.5 * a) {
        reach(0.0)
    } else {
        reach(0.5 * a)
    };
    let steps_up = ((2.0 * top) / a + eps).floor() as usize;
    let level = |n: usize| -top + a * n as f64;
    // Start at the level nearest 0 from below, go up to the top, down to the bottom and back.
    let start = (0..=steps_up).rev().find(|&n| level(n) <= eps).unwrap_or(0);
    let mut n = start;
    let mut levels = vec![level(n)];
    while levels.len() - 1 < MIN_EXPERIMENTS_PER_AMPLITUDE {
        // One cycle: up to the top, down to the bottom, up to the start.
        let moves = std::iter::repeat_n(1isize, steps_up - start)
            .chain(std::iter::repeat_n(-1, steps_up))
            .chain(std::iter::repeat_n(1, start));
        for m in moves {
            n = n.wrapping_add_signed(m);
            levels.push(level(n));
        }
    }
    levels
}

/// The simulated record of one amplitude's experiments under unity P control.
pub fn simulate_member_record(
    servo: &ServoParams,
    amplitude_rev: f64,
    seed: u64,
) -> Result<Record, IdentError> {
    servo.validate()?;
    let levels = setpoint_levels(amplitude_rev);
    let hold = (HOLD_S / servo.sample_period_s).round() as usize;
    let mut r = Vec::with_capacity(hold * (levels.len() - 1));
    for &level in &levels[1..] {
        r.extend(std::iter::repeat_n(level, hold));
    }
    let signals = run_sampled_loop(
        servo,
        SampledController::unity_proportional(),
        &r,
        levels[0],
        seed,
    )?;
    Record::from_signals(signals, &format!("campaign {}", label(amplitude_rev)))
}

fn member_seed(seed: u64, index: usize) -> u64 {
    seed ^ 0x9E37_79B9_7F4A_7C15_u64.wrapping_mul(index as u64 + 1)
}

/// One member of the campaign: its record, the fits and their mean.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CampaignMember {
    pub amplitude_rev: f64,
    pub label: String,
    /// Mean of the experiments (the member of the family).
    pub params: PlantParams,
    pub identification: Identification,
    pub record: Record,
}

/// The campaign's family (Table 2 analogue), nominal and box.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CampaignResult {
    pub members: Vec<CampaignMember>,
    pub family: Family,
    pub nominal: PlantParams,
    pub param_box: ParamBox,
}

impl CampaignResult {
    fn from_members(members: Vec<CampaignMember>) -> Result<Self, IdentError> {
        let family = Family::new(
            members
                .iter()
                .map(|m| Member {
                    label: m.label.clone(),
                    amplitude_rev: Some(m.amplitude_rev),
                    params: m.params,
                })
                .collect(),
        )?;
        Ok(Self {
            nominal: family.nominal(),
            param_box: family.param_box(),
            family,
            members,
        })
    }
}

fn run_member(
    servo: &ServoParams,
    index: usize,
    amplitude_rev: f64,
    seed: u64,
) -> Result<CampaignMember, IdentError> {
    let record = simulate_member_record(servo, amplitude_rev, member_seed(seed, index))?;
    let identification = identify_with(&record, &CAMPAIGN_OPTIONS)?;
    Ok(CampaignMember {
        amplitude_rev,
        label: label(amplitude_rev),
        params: identification.mean,
        identification,
        record,
    })
}

/// Runs the whole campaign (in parallel over the amplitudes on native targets).
pub fn run_campaign(servo: &ServoParams, seed: u64) -> Result<CampaignResult, IdentError> {
    servo.validate()?;
    let amps = campaign_amplitudes_rev();
    #[cfg(not(target_arch = "wasm32"))]
    let members: Result<Vec<_>, _> = {
        use rayon::prelude::*;
        amps.par_iter()
            .enumerate()
            .map(|(i, &a)| run_member(servo, i, a, seed))
            .collect()
    };
    #[cfg(target_arch = "wasm32")]
    let members: Result<Vec<_>, _> = amps
        .iter()
        .enumerate()
        .map(|(i, &a)| run_member(servo, i, a, seed))
        .collect();
    CampaignResult::from_members(members?)
}

/// What the incremental runner does next.
#[derive(Debug, Clone)]
enum Stage {
    Simulate {
        index: usize,
    },
    Fit {
        index: usize,
        record: Record,
        noise: super::NoiseEstimate,
        spans: Vec<super::ExperimentSpan>,
        fits: Vec<super::ExperimentFit>,
    },
    Done,
}

/// The campaign in bounded slices of work (one simulation of an amplitude's record, or one
/// experiment's fit, per [`CampaignRunner::step`]) for a GUI frame loop or the web, where
/// there are no threads. Gives the same result as [`run_campaign`].
#[derive(Debug, Clone)]
pub struct CampaignRunner {
    servo: ServoParams,
    seed: u64,
    cancel: CancelToken,
    stage: Stage,
    members: Vec<CampaignMember>,
    result: Option<CampaignResult>,
    error: Option<IdentError>,
    done_units: usize,
    total_units: usize,
}

impl CampaignRunner {
    pub fn new(servo: ServoParams, seed: u64) -> Self {
        let total_units = campaign_amplitudes_rev()
            .iter()
            .map(|&a| setpoint_levels(a).len())
            .sum();
        let error = servo.validate().err().map(IdentError::from);
        let stage = if error.is_some() {
            Stage::Done
        } else {
            Stage::Simulate { index: 0 }
        };
        Self {
            servo,
            seed,
            cancel: CancelToken::new(),
            stage,
            members: Vec::new(),
            result: None,
            error,
            done_units: 0,
            total_units,
        }
    }

    /// The runner stops at `cancel`: the step after the request, or the fit it interrupts
    /// (which checks it at every model evaluation), ends the campaign with
    /// [`IdentError::Cancelled`] and no result.
    pub fn with_cancel(mut self, cancel: CancelToken) -> Self {
        self.cancel = cancel;
        self
    }

    /// Does one slice of work; returns the progress in [0, 1].
    pub fn step(&mut self) -> f64 {
        if !self.is_done() && self.cancel.is_cancelled() {
            self.stage = Stage::Done;
            self.members.clear();
            self.error = Some(IdentError::Cancelled);
            return self.progress();
        }
        let amps = campaign_amplitudes_rev();
        let stage = std::mem::replace(&mut self.stage, Stage::Done);
        self.stage = match stage {
            Stage::Done => Stage::Done,
            Stage::Simulate { index } => {
                match simulate_member_record(
                    &self.servo,
                    amps[index],
                    member_seed(self.seed, index),
                ) {
                    Ok(record) => match experiment_spans(&record) {
                        Ok((noise, spans)) => {
                            self.done_units += 1;
                            Stage::Fit {
                                index,
                                record,
                                noise,
                                spans,
                                fits: Vec::new(),
                            }
                        }
                        Err(e) => {
                            self.error = Some(e);
                            Stage::Done
                        }
                    },
                    Err(e) => {
                        self.error = Some(e);
                        Stage::Done
                    }
                }
            }
            Stage::Fit {
                index,
                record,
                noise,
                spans,
                mut fits,
            } => {
                if fits.len() < spans.len() {
                    match fit_span_cancellable(
                        &record,
                        &spans[fits.len()],
                        &CAMPAIGN_OPTIONS,
                        &self.cancel,
                    ) {
                        Ok(f) => {
                            fits.push(f);
                            self.done_units += 1;
                        }
                        Err(e) => {
                            self.error = Some(e);
                            return 1.0;
                        }
                    }
                }
                if fits.len() < spans.len() {
                    Stage::Fit {
                        index,
                        record,
                        noise,
                        spans,
                        fits,
                    }
                } else {
                    // experiment_spans gave at least one span, so fits is not empty here.
                    let identification = match identification_of(&record, &noise, fits) {
                        Ok(id) => id,
                        Err(e) => {
                            self.error = Some(e);
                            return 1.0;
                        }
                    };
                    self.members.push(CampaignMember {
                        amplitude_rev: amps[index],
                        label: label(amps[index]),
                        params: identification.mean,
                        identification,
                        record,
                    });
                    if index + 1 < amps.len() {
                        Stage::Simulate { index: index + 1 }
                    } else {
                        match CampaignResult::from_members(std::mem::take(&mut self.members)) {
                            Ok(result) => self.result = Some(result),
                            Err(e) => self.error = Some(e),
                        }
                        Stage::Done
                    }
                }
            }
        };
        self.progress()
    }

    /// Progress in [0, 1].
    pub fn progress(&self) -> f64 {
        if self.is_done() {
            1.0
        } else {
            (self.done_units as f64 / self.total_units.max(1) as f64).min(0.999)
        }
    }

    pub fn is_done(&self) -> bool {
        matches!(self.stage, Stage::Done)
    }

    pub fn result(&self) -> Option<&CampaignResult> {
        self.result.as_ref()
    }

    /// The error that stopped the campaign, if any.
    pub fn error(&self) -> Option<&IdentError> {
        self.error.as_ref()
    }
}
