//! The paper's identification campaign on the simulated servo (Section 2.1.2-2.1.3,
//! Tables 1 and 2).
//!
//! For each amplitude A in 1/8, 1/4, ..., 1 rev the set point moves through the operating
//! space [-1/2, 1/2] rev in both directions: from -1/2 up in steps of A while it stays
//! within 1/2, then down in steps of A while it stays within -1/2 (for A = 1/4: -1/2,
//! -1/4, 0, 1/4, 1/2, 1/4, 0, -1/4, -1/2, the eight experiments of Table 1), the cycle
//! repeated until there are at least [`MIN_EXPERIMENTS_PER_AMPLITUDE`] experiments. Each
//! set point is held [`HOLD_S`] seconds (the closed loop under unity P control settles in
//! about 3 s). The servo starts at rest at -1/2 rev. Each experiment is fitted (Eqs. 2-5)
//! and the fits are averaged per amplitude into a member; the members form the family
//! (Table 2 analogue), whose mean is the nominal (Eq. 6) and whose ranges the box (Eq. 11).
//!
//! Every amplitude has its own noise seed derived from the campaign's seed, so the
//! parallel [`run_campaign`] and the incremental [`CampaignRunner`] give identical results.
//!
//! # Calibration of the default servo
//! The defaults of [`crate::sim::ServoParams`] were tuned by hand against this campaign
//! (no automatic fit of the physical parameters: a handful of campaign runs with varied
//! inertia, friction levels, dead zone and compensation, current limit and drive lag).
//! The reasoning: the motor constants, inertia and drive gain set the large-amplitude K and
//! tau (small-signal plant K = 3.04 rev/(unit s), tau = 0.36 s,
//! `ServoParams::small_signal_plant`); the computation delay, the ZOH and the amplifier lag
//! give the large-amplitude delay (0.043 s); the paper's starting threshold of 15 % of 12 V
//! is the amplifier's dead zone (1.3 V) plus the breakaway friction (0.5 V equivalent), and
//! the compensation adds the whole 1.8 V; Coulomb friction (0.12 N m, close to the
//! 0.125 N m the compensation supplies beyond the dead zone, with a narrow Stribeck
//! transition of 0.2 rad/s), its position dependence and the backlash lower K and tau and
//! raise theta at small amplitudes. Final choice from a grid over Coulomb and static
//! friction, dead zone and Stribeck velocity (about 30 campaign runs).
//!
//! Measured (no noise by default, so the seed does not matter), campaign vs Table 2:
//!
//! | amplitude | K      | tau    | theta  | Table 2: K | tau    | theta  |
//! |-----------|--------|--------|--------|------------|--------|--------|
//! | 1/8       | 2.4966 | 0.2528 | 0.0965 | 2.2858     | 0.0883 | 0.1499 |
//! | 1/4       | 2.5424 | 0.2092 | 0.0889 | 2.2669     | 0.1453 | 0.1411 |
//! | 3/8       | 2.5741 | 0.2065 | 0.0919 | 2.3935     | 0.2019 | 0.1192 |
//! | 1/2       | 2.6928 | 0.2549 | 0.0694 | 2.5229     | 0.2516 | 0.1045 |
//! | 5/8       | 2.6683 | 0.2515 | 0.0750 | 2.7573     | 0.3062 | 0.0825 |
//! | 3/4       | 2.7275 | 0.2586 | 0.0709 | 2.8144     | 0.3523 | 0.0693 |
//! | 7/8       | 2.7967 | 0.2839 | 0.0600 | 2.8499     | 0.3461 | 0.0736 |
//! | 1         | 2.8445 | 0.3041 | 0.0504 | 2.9354     | 0.3658 | 0.0687 |
//! | nominal   | 2.6679 | 0.2527 | 0.0754 | 2.6033     | 0.2572 | 0.1011 |
//!
//! K grows and theta shrinks with the amplitude as in Table 2, with values of the same
//! size; tau grows from 3/8 rev on. The spread is smaller than the paper's (tau at 1/8 rev
//! is 0.25 s against 0.09 s, theta stays below 0.1 s against 0.15 s): around small set
//! points the compensated drive hunts a little (a relay with delay) and those fits have the
//! largest residuals (up to 0.012 rev at 1/8 rev).

use super::{
    IdentError, Identification, Record, fit_span, identify, mean_params, split_experiments,
};
use crate::model::{Family, Member, ParamBox, PlantParams};
use crate::sim::{SampledController, ServoParams, run_sampled_loop};
use serde::{Deserialize, Serialize};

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

/// The set-point levels for one amplitude (see the module docs), starting at -1/2.
pub fn setpoint_levels(amplitude_rev: f64) -> Vec<f64> {
    let eps = 1e-9;
    let mut levels = vec![-HALF_RANGE_REV];
    if !(amplitude_rev > 0.0 && amplitude_rev <= 2.0 * HALF_RANGE_REV + eps) {
        return levels;
    }
    while levels.len() - 1 < MIN_EXPERIMENTS_PER_AMPLITUDE {
        let mut x = *levels.last().unwrap_or(&-HALF_RANGE_REV);
        while x + amplitude_rev <= HALF_RANGE_REV + eps {
            x += amplitude_rev;
            levels.push(x);
        }
        while x - amplitude_rev >= -HALF_RANGE_REV - eps {
            x -= amplitude_rev;
            levels.push(x);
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
    let tr = run_sampled_loop(
        servo,
        SampledController::unity_proportional(),
        &r,
        levels[0],
        seed,
    )?;
    Record::new(
        tr.t_s,
        tr.r_rev,
        tr.u,
        tr.y_rev,
        &format!("campaign {}", label(amplitude_rev)),
    )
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
    fn from_members(members: Vec<CampaignMember>) -> Self {
        let family = Family {
            members: members
                .iter()
                .map(|m| Member {
                    label: m.label.clone(),
                    amplitude_rev: Some(m.amplitude_rev),
                    params: m.params,
                })
                .collect(),
        };
        Self {
            nominal: family.nominal(),
            param_box: family.param_box(),
            family,
            members,
        }
    }
}

fn run_member(
    servo: &ServoParams,
    index: usize,
    amplitude_rev: f64,
    seed: u64,
) -> Result<CampaignMember, IdentError> {
    let record = simulate_member_record(servo, amplitude_rev, member_seed(seed, index))?;
    let identification = identify(&record)?;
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
    Ok(CampaignResult::from_members(members?))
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
            stage,
            members: Vec::new(),
            result: None,
            error,
            done_units: 0,
            total_units,
        }
    }

    /// Does one slice of work; returns the progress in [0, 1].
    pub fn step(&mut self) -> f64 {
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
                    Ok(record) => {
                        let spans = split_experiments(&record);
                        self.done_units += 1;
                        Stage::Fit {
                            index,
                            record,
                            spans,
                            fits: Vec::new(),
                        }
                    }
                    Err(e) => {
                        self.error = Some(e);
                        Stage::Done
                    }
                }
            }
            Stage::Fit {
                index,
                record,
                spans,
                mut fits,
            } => {
                if fits.len() < spans.len() {
                    match fit_span(&record, &spans[fits.len()]) {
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
                        spans,
                        fits,
                    }
                } else if fits.is_empty() {
                    self.error = Some(IdentError::NoExperiments {
                        file: record.source.clone(),
                    });
                    Stage::Done
                } else {
                    let identification = Identification {
                        mean: mean_params(&fits),
                        sample_period_s: record.sample_period_s(),
                        experiments: fits,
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
                        self.result = Some(CampaignResult::from_members(std::mem::take(
                            &mut self.members,
                        )));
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
