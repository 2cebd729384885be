//! The nonlinear dc servo: drive, motor, friction, backlash and sensor (Section 2.1.1).
//!
//! # Signal chain and unit convention
//! The digital controller outputs `u` in *controller units*. The identified gain K of
//! Table 2 (about 2.6) relates this `u` to the disk position `y` in revolutions, with the
//! unity proportional controller `u = r - y` (r, y in rev) of the identification
//! experiments. One controller unit is mapped to volts by the interface gain
//! [`ServoParams::drive_gain_v_per_unit`] (a D/A converter and scaling amplifier): a
//! 1 rev error under unity P control commands `drive_gain_v_per_unit` volts. Hence the
//! small-signal plant seen by identification is, ignoring friction and backlash,
//!
//! ```text
//! K   = g Kt / (2 pi (Kt Ke + R b))       [rev / (unit s)]
//! tau = J R / (Kt Ke + R b)               [s]
//! ```
//! with g the drive gain, Kt, Ke the torque and back-emf constants, R the armature
//! resistance, J = J_motor + J_disk and b the total viscous coefficient.
//!
//! The chain from `u` to the motor terminals is
//! 1. compensation circuit: `v1 = g u + sgn(u) V_comp` (adds the dead-zone threshold with
//!    the polarity of the command, as the paper's added electronics; `V_comp = 0` switches
//!    it off, any other value mis-sets it);
//! 2. power amplifier with a first-order lag `drive_lag_s` (0 = none);
//! 3. amplifier dead zone: `v2 = sgn(v) max(|v| - V_dz, 0)` with `V_dz = dead_zone_v`
//!    (about 15 % of 12 V);
//! 4. supply saturation at +-`supply_limit_v` (12 V);
//! 5. the amplifier's current limit `current_limit_a`: the armature current
//!    `i = (v - Ke w_m)/R` is clipped to +-I_max (a torque limit Kt I_max during large,
//!    fast transients).
//!
//! # Mechanics
//! Armature inductance is neglected (electrical time constant L/R of a few ms against
//! mechanical time constants of tenths of a second), so the motor torque is the static
//! `Tm = Kt (v - Ke w_m) / R`.
//!
//! The motor rotor (inertia `motor_inertia_kg_m2`) drives the disk (inertia
//! `disk_inertia_kg_m2`) through a coupling with a dead band of `backlash_rad` (about 2
//! degrees) on the disk's axis: with `delta = q_m - q_d` the two bodies are free while
//! `|delta| < backlash/2`; at contact they engage with a perfectly plastic impact (momentum
//! conserved, relative speed lost) and move as one body while the contact torque pushes;
//! they separate when the contact torque would pull. This is a real dead band (lost
//! motion on reversal), not a delay.
//!
//! Friction acts on the disk's side of the drive:
//! `F(w) = m(q) [Fc + (Fs - Fc) exp(-(w/ws)^2)] sgn(w) + bv w1 (|w|/w1)^delta sgn(w)`
//! (w1 = 1 rad/s), static breakaway `Fs`, Coulomb `Fc`, Stribeck velocity `ws`, a drag of
//! coefficient `bv` and exponent `delta`, and a position-dependent factor
//! `m(q) = 1 + a sin(2 pi q_rev / P + phi)` (the paper: friction non-uniform over the
//! operating space). The motor has a viscous loss `motor_viscous_n_m_s_per_rad`.
//!
//! ## Why K grows with the amplitude: the Stribeck drop under a compensation set for the start
//! Table 2's K grows from 2.27 (1/8 rev) to 2.94 (1 rev), fastest between 1/2 and 5/8 rev
//! (+9 %), while tau grows fourfold and theta halves. Two physical effects of the friction
//! in a lubricated gear train give this here; the calibration (below) sets their sizes.
//!
//! 1. **The breakaway is high and falls with speed (the Stribeck curve).** A gear train and
//!    its bearings start in boundary lubrication: the breakaway `Fs` (0.294 N m) is more
//!    than twice the running level `Fc` (0.128 N m), and the friction falls to it over the
//!    Stribeck velocity `ws` = 5.6 rad/s as a lubricant film builds (Olsson et al.,
//!    "Friction models and friction compensation", 1998; Armstrong-Helouvry, Dupont and
//!    Canudas de Wit, Automatica 30 (1994)). The paper's compensation circuit "adds the
//!    threshold voltage": the voltage that starts the motor from a stop
//!    ([`ServoParams::start_threshold_v`], dead zone plus `R Fs / Kt`: 1.90 V by default,
//!    the paper's "around 15 % of 12 V"). The friction's position variation (+-25 %) makes
//!    that threshold 1.61 to 2.19 V over the operating space, and a circuit that must start
//!    the motor everywhere is set above the highest: `dead_zone_compensation_v` = 2.375 V.
//!    At rest and at low speed this just cancels dead zone and breakaway; once the disk runs
//!    faster than `ws` the friction it cancelled is gone, and the surplus (2.375 - 0.726 -
//!    0.512 = 1.14 V past the dead zone and the Coulomb level) drives the motor in the
//!    direction of motion. A linear model fitted to a step sees that as more speed per unit
//!    of u: a larger K. The identification steps up to 1/2 rev peak at 1.3 to 5.2 rad/s,
//!    below `ws`; those from 5/8 rev at 6.7 to 10.5 rad/s, above it: the model's K rises by
//!    6 % from 1/2 to 5/8 rev, Table 2's by 9 %.
//! 2. **The lubricant's drag grows less than in proportion to the speed.** Past the
//!    boundary and mixed regimes the friction of a lubricated contact rises again with speed
//!    (churning and shearing of the film: the hydrodynamic branch of the Stribeck curve;
//!    Andersson, Soderberg and Bjorklund, Tribology International 40 (2007)), commonly fitted
//!    as `Fv |w|^delta` with `delta < 1` instead of the linear `bv w`. Its share of the
//!    motor's load, `drag / w = bv (|w|/w1)^(delta-1)`, is large at the low speeds of a small
//!    step and small at the speeds of a large one, so the identified K grows smoothly with the
//!    amplitude (and tau, K over the acceleration gain, with it). The calibrated `delta` =
//!    0.189 lies between a Coulomb level (`delta = 0`) and viscous friction (`delta = 1`).
//!
//! With linear viscous friction, `Fs` = `Fc` and a compensation at the threshold (a simpler
//! model) the campaign's K hardly depends on the amplitude (2.52 to 2.76, no order).
//!
//! # Integration
//! Inside each sampling period the input is held (ZOH) and the mechanics advance by
//! `substeps_per_sample` fixed semi-implicit Euler steps: the velocity-proportional terms
//! (back emf, viscous) are implicit, so the step is unconditionally stable for them, and
//! the positions use the new velocities. Stick-slip uses Karnopp's method: a body whose
//! speed is below `stick_velocity_rad_s` is stuck while the torque applied to it is within
//! the breakaway level (its speed is then set to exactly zero), and friction is never
//! allowed to reverse a velocity within one step (a sign change sets the speed to zero and
//! the body re-enters the stick test). This is free of the chattering of a naive sgn(w).
//!
//! # Sensor
//! The disk angle is measured as `y = clamp(Q(q_d/2pi + n), -range, range)` in rev, with
//! an optional Gaussian noise `n` of standard deviation `noise_std_rev` and a quantiser Q of
//! step `sensor_resolution_rev` (default: a 12-bit converter over [-1, 1] rev).
//!
//! # Calibration
//! The defaults were calibrated so that the paper's identification procedure
//! ([`crate::ident::run_campaign`]) applied to this model reproduces Table 2: the program
//! `examples/calibrate_servo.rs` (its docs state the cost, the seed and the free parameters;
//! `cargo run --release --no-default-features --example calibrate_servo`), its result in
//! README.md ("Calibration") and in `crate::ident::campaign`, asserted against the paper's
//! numbers by tests/core/sim_calibration.rs.
//!
//! # Small signal and the servo's own lambda limit
//! [`ServoParams::small_signal_plant`] (K 2.09, tau 0.36 s, theta 0.044 s by default) is the
//! linear plant of the signal chain with the drag taken as its secant at 1 rad/s (`bv`); its
//! delay is only the computation delay, half a sample of the ZOH and the amplifier's lag. The
//! identified delays (0.067 to 0.165 s) are larger: they hold the breakaway (the time the
//! drive needs to build the threshold torque through the amplifier's lag), the backlash's
//! lost motion and the friction-shaped start of a step, effects that shrink as the loop gain
//! grows (a high gain crosses the threshold at once). The IMC-PD loop on the servo is
//! therefore limited by its small-signal delay, not by the box: see `crate::sim::limit`.

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Physical parameters of the servo and its digital control, SI units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ServoParams {
    /// Sampling period of the digital control, s (paper: 0.0084 s).
    pub sample_period_s: f64,
    /// Fixed integration steps inside each sampling period.
    pub substeps_per_sample: u32,
    /// Whole sampling periods between measuring y and applying the computed u
    /// (computation and output latency of the digital controller).
    pub computation_delay_samples: u32,
    /// Interface gain from the controller output unit to the amplifier input, V per unit.
    pub drive_gain_v_per_unit: f64,
    /// Supply limit of the drive, V (saturation at +-12 V).
    pub supply_limit_v: f64,
    /// Dead zone of the power amplifier, V. Together with the breakaway friction it makes
    /// the threshold the motor needs to start from a stop: `dead_zone_v + R Fs / Kt`
    /// = 0.726 + 1.176 = 1.90 V by default ([`ServoParams::start_threshold_v`]; 1.61-2.19 V
    /// over the friction's position variation), the paper's "around 15 %" of 12 V (1.8 V).
    pub dead_zone_v: f64,
    /// Threshold voltage added by the compensation circuit with the command's polarity, V
    /// (0 when switched off). The paper's circuit adds the starting threshold; the calibrated
    /// default, 2.375 V, lies above the highest threshold over the operating space (2.19 V),
    /// as a circuit set to start the motor from every position must. Above the Stribeck
    /// velocity it over-cancels the running friction, which is what makes the identified K
    /// grow with the amplitude (module docs). Set it to [`ServoParams::start_threshold_v`]
    /// (1.90 V) for the mean threshold.
    pub dead_zone_compensation_v: f64,
    /// First-order time constant of the power amplifier, s (0 = instantaneous).
    pub drive_lag_s: f64,
    /// Current limit of the power amplifier, A (`f64::INFINITY` or a large value = none).
    pub current_limit_a: f64,
    /// Armature resistance, ohm.
    pub armature_resistance_ohm: f64,
    /// Motor torque constant, N m / A.
    pub torque_constant_n_m_per_a: f64,
    /// Motor back-emf constant, V s / rad.
    pub back_emf_constant_v_s_per_rad: f64,
    /// Inertia of the motor rotor (motor side of the backlash), kg m^2.
    pub motor_inertia_kg_m2: f64,
    /// Viscous loss of the motor, N m s / rad.
    pub motor_viscous_n_m_s_per_rad: f64,
    /// Inertia of the disk (disk side of the backlash), kg m^2.
    pub disk_inertia_kg_m2: f64,
    /// Static (breakaway) friction torque of the disk's bearings, N m.
    pub static_friction_n_m: f64,
    /// Coulomb (kinetic) friction torque, N m.
    pub coulomb_friction_n_m: f64,
    /// Stribeck velocity of the transition from static to Coulomb friction, rad/s.
    pub stribeck_velocity_rad_s: f64,
    /// Coefficient b_v of the disk side's viscous (lubricant) drag, N m s / rad: the drag
    /// torque is `b_v w_1 (|w| / w_1)^delta sgn(w)` with w_1 = 1 rad/s, so b_v is the
    /// drag at 1 rad/s divided by 1 rad/s (and the plain viscous coefficient for delta = 1).
    pub viscous_friction_n_m_s_per_rad: f64,
    /// Exponent delta of the drag's speed law, in (0, 1]: 1 is linear viscous friction,
    /// below 1 the drag of a lubricated gear train (see the module docs).
    pub viscous_friction_exponent: f64,
    /// Relative amplitude a of the friction's variation with the angle (0 = uniform).
    pub friction_variation_fraction: f64,
    /// Period P of the friction's variation with the angle, rev.
    pub friction_variation_period_rev: f64,
    /// Phase phi of the friction's variation, rad.
    pub friction_variation_phase_rad: f64,
    /// Total lost motion of the coupling on the disk's axis, rad (2 degrees = 0.0349 rad).
    pub backlash_rad: f64,
    /// Karnopp zero-velocity band, rad/s.
    pub stick_velocity_rad_s: f64,
    /// Quantisation step of the position sensor, rev (0 = none).
    pub sensor_resolution_rev: f64,
    /// Measurement range of the sensor: y is clipped to [-range, range] rev.
    pub sensor_range_rev: f64,
    /// Standard deviation of the measurement noise, rev (0 = noise-free).
    pub noise_std_rev: f64,
    /// Derivative filter of the digital IMC-PD: Tf = ratio * Td (see `loops`).
    pub derivative_filter_ratio: f64,
}

impl Default for ServoParams {
    /// The calibrated servo (see `crate::ident::campaign` for the calibration).
    fn default() -> Self {
        Self {
            sample_period_s: crate::model::SAMPLING_PERIOD_S,
            substeps_per_sample: 6,
            computation_delay_samples: 1,
            drive_gain_v_per_unit: 9.895,
            supply_limit_v: 12.0,
            dead_zone_v: 0.7256,
            dead_zone_compensation_v: 2.375,
            drive_lag_s: 0.0316,
            current_limit_a: 10.0,
            armature_resistance_ohm: 2.0,
            torque_constant_n_m_per_a: 0.5,
            back_emf_constant_v_s_per_rad: 0.5,
            motor_inertia_kg_m2: 0.002,
            motor_viscous_n_m_s_per_rad: 0.001,
            disk_inertia_kg_m2: 0.06531,
            static_friction_n_m: 0.294,
            coulomb_friction_n_m: 0.1281,
            stribeck_velocity_rad_s: 5.605,
            viscous_friction_n_m_s_per_rad: 0.06198,
            viscous_friction_exponent: 0.1891,
            friction_variation_fraction: 0.2451,
            friction_variation_period_rev: 0.5,
            friction_variation_phase_rad: 0.0,
            backlash_rad: 2.0_f64.to_radians(),
            stick_velocity_rad_s: 1e-3,
            sensor_resolution_rev: 2.0 / 4096.0,
            sensor_range_rev: 1.0,
            noise_std_rev: 0.0,
            derivative_filter_ratio: 0.1,
        }
    }
}

impl ServoParams {
    /// The same servo with friction, backlash and the dead zone removed (and the
    /// compensation off): the linear plant of the signal chain, used as a conservation check.
    pub fn linearised(&self) -> Self {
        Self {
            dead_zone_v: 0.0,
            dead_zone_compensation_v: 0.0,
            static_friction_n_m: 0.0,
            current_limit_a: f64::INFINITY,
            coulomb_friction_n_m: 0.0,
            viscous_friction_n_m_s_per_rad: 0.0,
            friction_variation_fraction: 0.0,
            backlash_rad: 0.0,
            ..*self
        }
    }

    /// The small-signal plant of this servo, Coulomb friction and backlash ignored and the
    /// drag taken as its secant at 1 rad/s, `bv` (see the module docs): K in rev/(unit s), tau
    /// in s, and the delay of the computation delay, the drive lag and half a sample of the
    /// ZOH. An error where these are not a plant (a servo whose parameters make K or tau
    /// leave their bounds).
    pub fn small_signal_plant(
        &self,
    ) -> Result<crate::model::PlantParams, crate::model::ModelError> {
        let r = self.armature_resistance_ohm;
        let kt = self.torque_constant_n_m_per_a;
        let ke = self.back_emf_constant_v_s_per_rad;
        let b = self.motor_viscous_n_m_s_per_rad + self.viscous_friction_n_m_s_per_rad;
        let damping = kt * ke + r * b;
        let j = self.motor_inertia_kg_m2 + self.disk_inertia_kg_m2;
        crate::model::PlantParams::new(
            self.drive_gain_v_per_unit * kt / (2.0 * PI * damping),
            j * r / damping,
            self.computation_delay_samples as f64 * self.sample_period_s
                + 0.5 * self.sample_period_s
                + self.drive_lag_s,
        )
    }

    /// The voltage the motor needs to start the disk from a stop, V, at the friction's mean
    /// level: the amplifier's dead zone plus the armature voltage whose current gives the
    /// breakaway torque, `dead_zone_v + R Fs / Kt` (the paper's "threshold of around 15 % of
    /// the nominal value (12 V)", Section 2.1.1). The position variation scales Fs by
    /// `1 +- friction_variation_fraction`.
    pub fn start_threshold_v(&self) -> f64 {
        self.dead_zone_v
            + self.armature_resistance_ohm * self.static_friction_n_m
                / self.torque_constant_n_m_per_a
    }

    /// The controller output beyond which the drive saturates, controller units: the output
    /// stage clips `|v| - V_dz` at the supply limit, and the amplifier's input is
    /// `g u + sgn(u) V_comp`, so in steady state the terminal voltage reaches the supply limit
    /// at `|u| = (supply_limit_v + dead_zone_v - dead_zone_compensation_v) / g` (1.046 units
    /// by default; 0 where the compensation alone saturates). The sampled PID's anti-windup
    /// stops integrating beyond it ([`super::SampledController`]).
    pub fn saturation_output_limit(&self) -> f64 {
        ((self.supply_limit_v + self.dead_zone_v - self.dead_zone_compensation_v)
            / self.drive_gain_v_per_unit)
            .max(0.0)
    }

    /// Checks that every parameter is finite and in its range.
    pub fn validate(&self) -> Result<(), super::SimError> {
        let bad = |name: &'static str, value: f64| super::SimError::BadParameter { name, value };
        let positive = [
            ("sample_period_s", self.sample_period_s),
            ("drive_gain_v_per_unit", self.drive_gain_v_per_unit),
            ("supply_limit_v", self.supply_limit_v),
            ("armature_resistance_ohm", self.armature_resistance_ohm),
            ("torque_constant_n_m_per_a", self.torque_constant_n_m_per_a),
            (
                "back_emf_constant_v_s_per_rad",
                self.back_emf_constant_v_s_per_rad,
            ),
            ("motor_inertia_kg_m2", self.motor_inertia_kg_m2),
            ("disk_inertia_kg_m2", self.disk_inertia_kg_m2),
            ("stribeck_velocity_rad_s", self.stribeck_velocity_rad_s),
            (
                "friction_variation_period_rev",
                self.friction_variation_period_rev,
            ),
            ("stick_velocity_rad_s", self.stick_velocity_rad_s),
            ("sensor_range_rev", self.sensor_range_rev),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(name, v));
            }
        }
        let non_negative = [
            ("dead_zone_v", self.dead_zone_v),
            ("dead_zone_compensation_v", self.dead_zone_compensation_v),
            ("drive_lag_s", self.drive_lag_s),
            (
                "motor_viscous_n_m_s_per_rad",
                self.motor_viscous_n_m_s_per_rad,
            ),
            ("static_friction_n_m", self.static_friction_n_m),
            ("coulomb_friction_n_m", self.coulomb_friction_n_m),
            (
                "viscous_friction_n_m_s_per_rad",
                self.viscous_friction_n_m_s_per_rad,
            ),
            ("backlash_rad", self.backlash_rad),
            ("sensor_resolution_rev", self.sensor_resolution_rev),
            ("noise_std_rev", self.noise_std_rev),
            ("derivative_filter_ratio", self.derivative_filter_ratio),
        ];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(name, v));
            }
        }
        if !(self.friction_variation_fraction.is_finite()
            && (0.0..1.0).contains(&self.friction_variation_fraction))
        {
            return Err(bad(
                "friction_variation_fraction",
                self.friction_variation_fraction,
            ));
        }
        if !self.friction_variation_phase_rad.is_finite() {
            return Err(bad(
                "friction_variation_phase_rad",
                self.friction_variation_phase_rad,
            ));
        }
        if !(self.viscous_friction_exponent.is_finite()
            && self.viscous_friction_exponent > 0.0
            && self.viscous_friction_exponent <= 1.0)
        {
            return Err(bad(
                "viscous_friction_exponent",
                self.viscous_friction_exponent,
            ));
        }
        if self.static_friction_n_m < self.coulomb_friction_n_m {
            return Err(bad(
                "static_friction_n_m (below coulomb_friction_n_m)",
                self.static_friction_n_m,
            ));
        }
        if self.current_limit_a.is_nan() || self.current_limit_a <= 0.0 {
            return Err(bad("current_limit_a", self.current_limit_a));
        }
        if self.substeps_per_sample == 0 || self.substeps_per_sample > 10_000 {
            return Err(bad("substeps_per_sample", self.substeps_per_sample as f64));
        }
        if self.computation_delay_samples > 100 {
            return Err(bad(
                "computation_delay_samples",
                self.computation_delay_samples as f64,
            ));
        }
        Ok(())
    }
}

/// The contact state of the backlash coupling.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Contact {
    /// Inside the dead band: motor and disk move independently.
    Free,
    /// Engaged with the motor ahead of the disk (delta = +backlash/2).
    Positive,
    /// Engaged with the motor behind the disk (delta = -backlash/2).
    Negative,
}

/// The state of the servo's mechanics and drive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoState {
    /// Motor angle, rad.
    pub motor_angle_rad: f64,
    /// Motor speed, rad/s.
    pub motor_speed_rad_s: f64,
    /// Disk angle, rad.
    pub disk_angle_rad: f64,
    /// Disk speed, rad/s.
    pub disk_speed_rad_s: f64,
    /// Output of the amplifier's lag before dead zone and saturation, V.
    pub amplifier_v: f64,
    /// Backlash contact state.
    pub contact: Contact,
}

impl ServoState {
    /// At rest with the disk at `position_rev`, the motor centred in the dead band.
    pub fn at_rest(position_rev: f64) -> Self {
        let q = position_rev * 2.0 * PI;
        Self {
            motor_angle_rad: q,
            motor_speed_rad_s: 0.0,
            disk_angle_rad: q,
            disk_speed_rad_s: 0.0,
            amplifier_v: 0.0,
            contact: Contact::Free,
        }
    }

    /// Disk angle in rev.
    pub fn disk_rev(&self) -> f64 {
        self.disk_angle_rad / (2.0 * PI)
    }
}

/// Constants of one servo precomputed for the integration.
#[derive(Debug, Clone, Copy)]
pub struct ServoModel {
    p: ServoParams,
    h_s: f64,
    /// Kt / R, N m / V.
    torque_per_v: f64,
    /// Kt Ke / R + b_motor: the motor's velocity damping, N m s / rad.
    motor_damping: f64,
    j_total: f64,
    half_gap_rad: f64,
    lag_alpha: f64,
    /// 2 pi / (P * 2 pi) : angle (rad) to the phase of the friction variation.
    variation_k: f64,
}

impl ServoModel {
    /// Precomputes the integration constants (parameters must be valid).
    pub fn new(p: &ServoParams) -> Self {
        let h_s = p.sample_period_s / p.substeps_per_sample as f64;
        let torque_per_v = p.torque_constant_n_m_per_a / p.armature_resistance_ohm;
        let motor_damping =
            torque_per_v * p.back_emf_constant_v_s_per_rad + p.motor_viscous_n_m_s_per_rad;
        let lag_alpha = if p.drive_lag_s > 0.0 {
            1.0 - (-h_s / p.drive_lag_s).exp()
        } else {
            1.0
        };
        Self {
            p: *p,
            h_s,
            torque_per_v,
            motor_damping,
            j_total: p.motor_inertia_kg_m2 + p.disk_inertia_kg_m2,
            half_gap_rad: 0.5 * p.backlash_rad,
            lag_alpha,
            variation_k: 1.0 / p.friction_variation_period_rev,
        }
    }

    pub fn params(&self) -> &ServoParams {
        &self.p
    }

    /// The amplifier's input for a controller output u: gain plus compensation.
    #[inline]
    pub fn commanded_v(&self, u: f64) -> f64 {
        let comp = if u > 0.0 {
            self.p.dead_zone_compensation_v
        } else if u < 0.0 {
            -self.p.dead_zone_compensation_v
        } else {
            0.0
        };
        self.p.drive_gain_v_per_unit * u + comp
    }

    /// Dead zone and saturation of the amplifier's output stage.
    #[inline]
    pub fn terminal_v(&self, amplifier_v: f64) -> f64 {
        let mag = (amplifier_v.abs() - self.p.dead_zone_v).max(0.0);
        (mag.min(self.p.supply_limit_v)).copysign(amplifier_v)
    }

    /// Position factor m(q) of the friction.
    #[inline]
    fn friction_factor(&self, disk_angle_rad: f64) -> f64 {
        if self.p.friction_variation_fraction == 0.0 {
            return 1.0;
        }
        let phase = disk_angle_rad * self.variation_k + self.p.friction_variation_phase_rad;
        1.0 + self.p.friction_variation_fraction * phase.sin()
    }

    /// Kinetic (Coulomb + Stribeck) friction magnitude at `speed` for the position factor m.
    #[inline]
    fn kinetic_friction(&self, m: f64, speed: f64) -> f64 {
        let fs = m * self.p.static_friction_n_m;
        let fc = m * self.p.coulomb_friction_n_m;
        let x = speed / self.p.stribeck_velocity_rad_s;
        let x2 = x * x;
        // exp(-40) is below the rounding of fc: skip the exponential at speed.
        if x2 > 40.0 {
            fc
        } else {
            fc + (fs - fc) * (-x2).exp()
        }
    }

    /// The disk side's drag at `speed` >= 0: its magnitude `b_v speed^delta` and its slope,
    /// the slope taken at `max(speed, stick velocity)` (finite at rest for delta < 1).
    #[inline]
    fn drag(&self, speed: f64) -> (f64, f64) {
        let b = self.p.viscous_friction_n_m_s_per_rad;
        let delta = self.p.viscous_friction_exponent;
        if delta == 1.0 {
            return (b * speed, b);
        }
        let s = speed.max(self.p.stick_velocity_rad_s);
        let at_s = b * s.powf(delta);
        (at_s * (speed / s).powf(delta), delta * at_s / s)
    }

    /// One Karnopp step of a body of inertia `j` with speed `w`, driven by
    /// `drive - damping w`, with the disk's friction scaled by the position factor `m`.
    /// The drag is linearised at `w` and taken implicitly with the damping (exact for
    /// delta = 1). Returns the new speed.
    #[inline]
    fn friction_body_step(&self, j: f64, w: f64, drive: f64, damping: f64, m: f64) -> f64 {
        let h = self.h_s;
        let fs = m * self.p.static_friction_n_m;
        if w.abs() < self.p.stick_velocity_rad_s {
            // Stick test with the torque applied at rest.
            if drive.abs() <= fs {
                return 0.0;
            }
            let (_, slope) = self.drag(0.0);
            let f = fs.copysign(drive);
            let w_new = (j * w + h * (drive - f)) / (j + h * (damping + slope));
            // Breaking away in the drive's direction only.
            if w_new * drive < 0.0 { 0.0 } else { w_new }
        } else {
            let (drag, slope) = self.drag(w.abs());
            // Coulomb/Stribeck plus the drag's part not carried by the implicit slope.
            let f = (self.kinetic_friction(m, w) + drag - slope * w.abs()).copysign(w);
            let w_new = (j * w + h * (drive - f)) / (j + h * (damping + slope));
            if w_new * w < 0.0 {
                // Friction may not reverse the motion within one step: stop, then re-test.
                0.0
            } else {
                w_new
            }
        }
    }

    /// Advances the mechanics by one substep with the amplifier input `v_cmd` held; `m` is
    /// the friction's position factor m(q), evaluated once per sampling period (the disk
    /// turns at most a few mrad in a period, m changes by well under 1 %).
    #[inline]
    pub fn substep(&self, s: &mut ServoState, v_cmd: f64, m: f64) {
        let h = self.h_s;
        s.amplifier_v += self.lag_alpha * (v_cmd - s.amplifier_v);
        let v = self.terminal_v(s.amplifier_v);
        // Armature current (inductance neglected), limited by the amplifier: while limited
        // the torque is the constant Kt I_max and the back emf no longer damps the motion.
        let kt = self.p.torque_constant_n_m_per_a;
        let current = (v - self.p.back_emf_constant_v_s_per_rad * s.motor_speed_rad_s)
            / self.p.armature_resistance_ohm;
        let (drive, motor_damping) = if current.abs() > self.p.current_limit_a {
            (
                kt * self.p.current_limit_a.copysign(current),
                self.p.motor_viscous_n_m_s_per_rad,
            )
        } else {
            (self.torque_per_v * v, self.motor_damping)
        };
        match s.contact {
            Contact::Free => {
                let jm = self.p.motor_inertia_kg_m2;
                s.motor_speed_rad_s =
                    (jm * s.motor_speed_rad_s + h * drive) / (jm + h * motor_damping);
                s.disk_speed_rad_s = self.friction_body_step(
                    self.p.disk_inertia_kg_m2,
                    s.disk_speed_rad_s,
                    0.0,
                    0.0,
                    m,
                );
                s.motor_angle_rad += h * s.motor_speed_rad_s;
                s.disk_angle_rad += h * s.disk_speed_rad_s;
                let delta = s.motor_angle_rad - s.disk_angle_rad;
                if delta.abs() >= self.half_gap_rad {
                    // Plastic impact: momentum conserved, the bodies engage.
                    let w = (jm * s.motor_speed_rad_s
                        + self.p.disk_inertia_kg_m2 * s.disk_speed_rad_s)
                        / self.j_total;
                    s.motor_speed_rad_s = w;
                    s.disk_speed_rad_s = w;
                    let side = if delta > 0.0 { 1.0 } else { -1.0 };
                    s.contact = if delta > 0.0 {
                        Contact::Positive
                    } else {
                        Contact::Negative
                    };
                    // Position correction onto the contact surface (momentum-weighted).
                    let excess = delta - side * self.half_gap_rad;
                    let share_m = self.p.disk_inertia_kg_m2 / self.j_total;
                    s.motor_angle_rad -= share_m * excess;
                    s.disk_angle_rad += (1.0 - share_m) * excess;
                }
            }
            Contact::Positive | Contact::Negative => {
                let side = if s.contact == Contact::Positive {
                    1.0
                } else {
                    -1.0
                };
                let w0 = s.disk_speed_rad_s;
                let w = self.friction_body_step(self.j_total, w0, drive, motor_damping, m);
                // Contact torque on the disk: motor torque minus the motor's own inertia.
                let accel = (w - w0) / h;
                let contact_torque = drive - motor_damping * w - self.p.motor_inertia_kg_m2 * accel;
                s.disk_speed_rad_s = w;
                s.motor_speed_rad_s = w;
                s.disk_angle_rad += h * w;
                s.motor_angle_rad = s.disk_angle_rad + side * self.half_gap_rad;
                if side * contact_torque < 0.0 && self.half_gap_rad > 0.0 {
                    s.contact = Contact::Free;
                    // Step just inside the band so the next step starts free.
                    s.motor_angle_rad -= side * 1e-12;
                }
            }
        }
    }

    /// Advances one sampling period with the controller output `u` held (ZOH).
    #[inline]
    pub fn period(&self, s: &mut ServoState, u: f64) {
        let v_cmd = self.commanded_v(u);
        let m = self.friction_factor(s.disk_angle_rad);
        for _ in 0..self.p.substeps_per_sample {
            self.substep(s, v_cmd, m);
        }
    }

    /// The sensor's reading of the disk angle, rev, with `noise_rev` added before the
    /// quantiser.
    #[inline]
    pub fn measure(&self, s: &ServoState, noise_rev: f64) -> f64 {
        let mut y = s.disk_rev() + noise_rev;
        let q = self.p.sensor_resolution_rev;
        if q > 0.0 {
            y = (y / q).round() * q;
        }
        y.clamp(-self.p.sensor_range_rev, self.p.sensor_range_rev)
    }
}
