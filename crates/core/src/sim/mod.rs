//! The nonlinear servo model and the sampled control loops (Sections 2.1.1 and 4).
//!
//! * [`servo`]: the physical model (drive with saturation, dead zone and its compensation,
//!   dc motor, backlash between motor and disk, friction with stiction, Stribeck and a
//!   position dependence, quantised sensor) and its integration; [`ServoParams`] holds
//!   every parameter in SI units (`Default` = the calibrated servo).
//! * [`loops`]: the sampled loop (ZOH at T = 0.0084 s) with the unity proportional
//!   controller of the identification, the filtered IMC-PD or any PD, PI or PID (backward
//!   Euler, the rig's derivative filter, anti-windup by conditional integration), and the
//!   linear references (the exact nominal loop `lambda y' = r(t - theta0) - y(t - theta0)`
//!   and any member of the family under the ideal IMC-PD or any continuous PD, PI or PID).
//! * [`limit`]: the servo's own lambda limit (the smallest lambda at which its step still
//!   settles), by simulation and bisection.
//! * [`metrics`]: overshoot, rise time, settling time, steady-state error and the
//!   normalised response of Fig. 7.
//!
//! Unit convention: positions in rev; the controller output `u` in controller units, which
//! the drive maps to volts by `ServoParams::drive_gain_v_per_unit`, so that under unity P
//! control `u = r - y` and the identified K (about 2.6, Table 2) is in rev/(unit s).
//!
//! All step responses start at rest at y = 0 with the set point stepping to the amplitude
//! at t = 0.

pub mod amplitudes;
pub mod limit;
pub mod loops;
pub mod metrics;
pub mod servo;
pub mod signals;

pub use amplitudes::{StepAmplitudes, StepAmplitudesError};
pub use limit::{
    LambdaLimitError, LambdaLimitOptions, ServoLambdaLimit, Settling, servo_lambda_limit,
    step_settling,
};
pub use loops::{SampledController, run_sampled_loop};
pub use metrics::{StepMetrics, normalise, step_metrics};
pub use servo::{Contact, ServoModel, ServoParams, ServoState};
pub use signals::Signals;

use crate::model::Controller;
use crate::model::{ImcPd, ModelError, PlantParams};
use serde::{Deserialize, Serialize};

/// Longest simulated duration accepted, s.
pub const MAX_DURATION_S: f64 = 3600.0;

/// Errors of the simulator.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum SimError {
    #[error("servo parameter `{name}` = {value} is out of range")]
    BadParameter { name: &'static str, value: f64 },
    #[error("step amplitude {0} rev must be finite, nonzero and within the sensor range +-{1} rev")]
    BadAmplitude(f64, f64),
    #[error("duration {0} s must be finite, > 0 and at most {max} s", max = MAX_DURATION_S)]
    BadDuration(f64),
    /// The IMC-PD the simulation was asked for cannot be designed (lambda, or the gain).
    #[error("controller: {0}")]
    BadController(ModelError),
    #[error("plant: {0}")]
    BadPlant(PlantReason),
    #[error("the simulation diverged (non-finite values)")]
    NonFinite,
    #[error(
        "the simulation would need {needed:.3e} {what} (at most {max}); shorten the simulated duration or use a plant with a larger tau"
    )]
    TooManySteps {
        what: &'static str,
        needed: f64,
        max: usize,
    },
}

/// Why the simulator has no answer for a plant (every plant it receives is valid as built).
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum PlantReason {
    /// The stability limit of member `k` under the IMC-PD designed on `k0` is not a finite
    /// number (K/K0 too large).
    #[error(
        "the stability limit of K = {k} under the IMC-PD designed on K0 = {k0} is beyond the \
         largest number (K/K0 = {ratio:e})",
        ratio = .k / .k0
    )]
    LimitOverflow { k: f64, k0: f64 },
}

/// A sampled step response: set point, controller output and measured output, and its
/// metrics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepResponse {
    /// t, r, u, y (fields `t_s`, `r_rev`, `u`, `y_rev` of the serialised form).
    #[serde(flatten)]
    pub signals: Signals,
    /// Metrics of the response.
    pub metrics: StepMetrics,
}

impl StepResponse {
    fn from_signals(signals: Signals, amplitude: f64) -> Result<Self, SimError> {
        if signals
            .y_rev
            .iter()
            .chain(signals.u.iter())
            .any(|v| !v.is_finite())
        {
            return Err(SimError::NonFinite);
        }
        let metrics = step_metrics(&signals.t_s, &signals.y_rev, amplitude);
        Ok(Self { signals, metrics })
    }

    /// The normalised response of Fig. 7: output / steady-state value.
    pub fn normalised(&self) -> Vec<f64> {
        normalise(&self.signals.y_rev, self.metrics.final_value_rev)
    }
}

fn check_duration(duration_s: f64) -> Result<(), SimError> {
    if duration_s.is_finite() && duration_s > 0.0 && duration_s <= MAX_DURATION_S {
        Ok(())
    } else {
        Err(SimError::BadDuration(duration_s))
    }
}

fn check_amplitude(amplitude_rev: f64, range_rev: f64) -> Result<(), SimError> {
    if amplitude_rev.is_finite() && amplitude_rev != 0.0 && amplitude_rev.abs() <= range_rev {
        Ok(())
    } else {
        Err(SimError::BadAmplitude(amplitude_rev, range_rev))
    }
}

/// The step response of the nonlinear servo under the digital filtered IMC-PD, from rest
/// at 0, set point `amplitude_rev` from t = 0, sampled at T. Deterministic for `seed`.
pub fn simulate_step_nonlinear(
    servo: &ServoParams,
    controller: &ImcPd,
    amplitude_rev: f64,
    duration_s: f64,
    seed: u64,
) -> Result<StepResponse, SimError> {
    nonlinear_step(servo, amplitude_rev, duration_s, seed, || {
        Ok(SampledController::imc_pd(
            controller,
            servo.derivative_filter_ratio,
        ))
    })
}

/// A step of the nonlinear servo from rest under the sampled controller that `ctrl` makes;
/// `ctrl` runs once the servo, the duration and the amplitude are checked, in that order.
fn nonlinear_step(
    servo: &ServoParams,
    amplitude_rev: f64,
    duration_s: f64,
    seed: u64,
    ctrl: impl FnOnce() -> Result<SampledController, SimError>,
) -> Result<StepResponse, SimError> {
    servo.validate()?;
    check_duration(duration_s)?;
    check_amplitude(amplitude_rev, servo.sensor_range_rev)?;
    let ctrl = ctrl()?;
    let n = loops::sample_count(duration_s, servo.sample_period_s);
    let setpoints = vec![amplitude_rev; n];
    let signals = run_sampled_loop(servo, ctrl, &setpoints, 0.0, seed)?;
    StepResponse::from_signals(signals, amplitude_rev)
}

/// The step response of the nonlinear servo under any digital PD, PI or PID `controller` as
/// the rig runs it ([`SampledController::rig`]: its derivative filter, or the rig's where it
/// has none, and anti-windup at the drive's saturation), from rest at 0, set point
/// `amplitude_rev` from t = 0, sampled at T. Deterministic for `seed`. For the IMC-PD
/// written as a PD (Kp = Kc, Kd = Kc Td) it is [`simulate_step_nonlinear`]'s response.
pub fn simulate_step_nonlinear_controller(
    servo: &ServoParams,
    controller: &Controller,
    amplitude_rev: f64,
    duration_s: f64,
    seed: u64,
) -> Result<StepResponse, SimError> {
    nonlinear_step(servo, amplitude_rev, duration_s, seed, || {
        Ok(SampledController::rig(controller, servo))
    })
}

/// The step response of any plant K e^{-theta s}/(s (tau s + 1)) of the family under any
/// continuous PD, PI or PID `controller`, exact delay ([`loops::controller_loop_step`]),
/// sampled at T. `u` is without the ideal derivative's impulse at t = 0.
pub fn simulate_step_linear_controller(
    plant: &PlantParams,
    controller: &Controller,
    amplitude_rev: f64,
    duration_s: f64,
    integration: Integration,
) -> Result<StepResponse, SimError> {
    check_duration(duration_s)?;
    check_amplitude(amplitude_rev, f64::INFINITY)?;
    let (t, y, u) = loops::controller_loop_step(
        plant,
        controller,
        amplitude_rev,
        duration_s,
        crate::model::SAMPLING_PERIOD_S,
        integration.steps_per_sample(),
    )?;
    linear_step_response(t, y, u, amplitude_rev)
}

/// The exact step response of the nominal loop L0 = e^{-theta0 s}/(lambda s) with unity
/// feedback (ideal IMC-PD on the nominal), sampled at T = 0.0084 s. `u` is
/// Kc (e + Td e') without the derivative's impulse at t = 0.
pub fn simulate_step_linear(
    nominal: &PlantParams,
    controller: &ImcPd,
    amplitude_rev: f64,
    duration_s: f64,
) -> Result<StepResponse, SimError> {
    check_duration(duration_s)?;
    check_amplitude(amplitude_rev, f64::INFINITY)?;
    let t_sample = crate::model::SAMPLING_PERIOD_S;
    let (t, y, dy) = loops::nominal_loop_step(
        controller.lambda_s(),
        nominal.theta(),
        amplitude_rev,
        duration_s,
        t_sample,
    );
    let u = y
        .iter()
        .zip(&dy)
        .map(|(yk, dyk)| controller.kc() * ((amplitude_rev - yk) - controller.td_s() * dyk))
        .collect();
    linear_step_response(t, y, u, amplitude_rev)
}

/// The step response of any plant K e^{-theta s}/(s (tau s + 1)) of the family under the
/// ideal continuous IMC-PD c(s) = Kc (1 + Td s), exact delay, sampled at T.
pub fn simulate_step_linear_plant(
    plant: &PlantParams,
    controller: &ImcPd,
    amplitude_rev: f64,
    duration_s: f64,
) -> Result<StepResponse, SimError> {
    simulate_step_linear_plant_with(
        plant,
        controller,
        amplitude_rev,
        duration_s,
        Integration::Accurate,
    )
}

/// How finely [`simulate_step_linear_plant_with`] integrates a member's loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Integration {
    /// [`loops::ACCURATE_STEPS_PER_SAMPLE`] RK4 steps per sample: every number printed.
    Accurate,
    /// [`loops::DISPLAY_STEPS_PER_SAMPLE`]: within 5e-6 of the step of the accurate response
    /// (far under a pixel of a 1000-pixel plot), 4 times faster. For plots that follow a
    /// slider (the app's band of the members' responses).
    Display,
}

impl Integration {
    fn steps_per_sample(self) -> f64 {
        match self {
            Self::Accurate => loops::ACCURATE_STEPS_PER_SAMPLE,
            Self::Display => loops::DISPLAY_STEPS_PER_SAMPLE,
        }
    }
}

/// [`simulate_step_linear_plant`] with the integration's fineness chosen.
pub fn simulate_step_linear_plant_with(
    plant: &PlantParams,
    controller: &ImcPd,
    amplitude_rev: f64,
    duration_s: f64,
    integration: Integration,
) -> Result<StepResponse, SimError> {
    check_duration(duration_s)?;
    check_amplitude(amplitude_rev, f64::INFINITY)?;
    let (t, y, u) = loops::plant_loop_step_with(
        plant,
        controller,
        amplitude_rev,
        duration_s,
        crate::model::SAMPLING_PERIOD_S,
        integration.steps_per_sample(),
    )?;
    linear_step_response(t, y, u, amplitude_rev)
}

fn linear_step_response(
    t: Vec<f64>,
    y: Vec<f64>,
    u: Vec<f64>,
    amplitude_rev: f64,
) -> Result<StepResponse, SimError> {
    let r_rev = vec![amplitude_rev; t.len()];
    let signals = Signals {
        t_s: t,
        r_rev,
        u,
        y_rev: y,
    };
    StepResponse::from_signals(signals, amplitude_rev)
}

/// The band of several step responses (the family's members under one controller): at each
/// sample the lowest and the highest output, over the samples all responses have.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ResponseBand {
    pub t_s: Vec<f64>,
    pub lo_rev: Vec<f64>,
    pub hi_rev: Vec<f64>,
}

impl ResponseBand {
    /// The envelope of `responses` (empty for none); truncated to the shortest response.
    pub fn of<'a>(responses: impl IntoIterator<Item = &'a StepResponse>) -> Self {
        let mut band = Self::default();
        for (k, r) in responses.into_iter().enumerate() {
            let r = &r.signals;
            if k == 0 {
                band.t_s = r.t_s.clone();
                band.lo_rev = r.y_rev.clone();
                band.hi_rev = r.y_rev.clone();
                continue;
            }
            let n = band.t_s.len().min(r.y_rev.len());
            band.t_s.truncate(n);
            band.lo_rev.truncate(n);
            band.hi_rev.truncate(n);
            for (i, &y) in r.y_rev.iter().take(n).enumerate() {
                band.lo_rev[i] = band.lo_rev[i].min(y);
                band.hi_rev[i] = band.hi_rev[i].max(y);
            }
        }
        band
    }
}

#[cfg(test)]
mod band_tests {
    use super::*;
    use crate::model::Family;

    #[test]
    fn the_band_holds_every_member_and_touches_each_bound() {
        let f = Family::table2();
        let c = ImcPd::design(&f.nominal(), 0.265).unwrap();
        let responses: Vec<StepResponse> = f
            .members()
            .iter()
            .map(|m| simulate_step_linear_plant(&m.params, &c, 1.0, 2.0).unwrap())
            .collect();
        let band = ResponseBand::of(&responses);
        assert_eq!(band.t_s.len(), responses[0].signals.t_s.len());
        for i in 0..band.t_s.len() {
            let ys: Vec<f64> = responses.iter().map(|r| r.signals.y_rev[i]).collect();
            let lo = ys.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = ys.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            assert_eq!((band.lo_rev[i], band.hi_rev[i]), (lo, hi));
        }
        // The members differ: the band has a width somewhere.
        assert!(
            band.hi_rev
                .iter()
                .zip(&band.lo_rev)
                .any(|(h, l)| h - l > 1e-3)
        );
        assert_eq!(ResponseBand::of(&[]), ResponseBand::default());
    }
}
