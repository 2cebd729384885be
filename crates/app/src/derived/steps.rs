//! The step responses at the current design: the nonlinear servo at each amplitude, the
//! linear nominal loop, the band of the members' linear loops and the worst member's, and both
//! views of the step plot (crates/core/src/sim computes them; this file chooses which).

use super::band_shown;
use crate::session::Session;
use crate::step_view::{StepView, ViewInputs};
use robust_servo_core::analysis::{Design as CoreDesign, WorstMember};
use robust_servo_core::model::{Controller, ImcPd, PlantParams, UncertainPlant};
use robust_servo_core::sim::{
    Integration, ServoParams, SimError, StepResponse, simulate_step_linear,
    simulate_step_linear_controller, simulate_step_linear_plant_with, simulate_step_nonlinear,
    simulate_step_nonlinear_controller,
};

/// Simulated duration of the step responses, s.
pub const STEP_DURATION_S: f64 = 2.5;
/// Seed of the nonlinear servo's sensor noise (fixed: the views are reproducible).
pub const STEP_SEED: u64 = 1;

/// One nonlinear step response or why it failed.
#[derive(Debug, Clone)]
pub struct NonlinearStep {
    pub amplitude_rev: f64,
    pub response: Result<StepResponse, SimError>,
}

/// The step responses at the current design.
#[derive(Debug, Clone)]
pub struct StepsData {
    pub nonlinear: Vec<NonlinearStep>,
    /// The linear nominal loop's response to a unit step (rev), or its error.
    pub linear_nominal: Result<StepResponse, SimError>,
    /// The family members' linear responses to a unit step: t and the pointwise min / max.
    pub band_t_s: Vec<f64>,
    pub band_lo: Vec<f64>,
    pub band_hi: Vec<f64>,
    /// The worst member's exact linear response to a unit step (it diverges below
    /// lambda_min CDT), if there is a worst member.
    pub worst: Option<Result<StepResponse, SimError>>,
    /// The amplitude the raw view scales the worst member's unit step to (the largest), rev.
    pub worst_amplitude_rev: f64,
    /// What each view draws: its y range, the worst member's response cut where it leaves
    /// it, the band clamped to it.
    pub raw_view: StepView,
    pub normalised_view: StepView,
}

/// The step-response panel's data: what the simulator gave, or why there is none.
#[derive(Debug, Clone)]
pub enum StepsState {
    /// Nothing to show (with the reason).
    NotAvailable(String),
    Ready(Box<StepsData>),
}

/// The controller the step responses simulate.
#[derive(Debug, Clone, Copy)]
pub(super) enum StepDesign<'a> {
    /// The IMC-PD of lambda: the servo under its filtered digital form, the exact nominal loop
    /// and the members under the ideal IMC-PD.
    ImcPd(&'a ImcPd),
    /// A free design point: the servo under it as the rig runs it
    /// ([`robust_servo_core::sim::SampledController::rig`]), the nominal and the members under
    /// the continuous controller.
    Free(&'a Controller),
}

impl<'a> StepDesign<'a> {
    /// How the step responses simulate a design.
    pub(super) fn of(design: &'a CoreDesign) -> Self {
        match design {
            CoreDesign::ImcPd(c) => Self::ImcPd(c),
            CoreDesign::Free(c) => Self::Free(c),
        }
    }

    /// The nonlinear servo's step.
    fn servo(&self, servo: &ServoParams, a: f64) -> Result<StepResponse, SimError> {
        match self {
            Self::ImcPd(c) => simulate_step_nonlinear(servo, c, a, STEP_DURATION_S, STEP_SEED),
            Self::Free(c) => {
                simulate_step_nonlinear_controller(servo, c, a, STEP_DURATION_S, STEP_SEED)
            }
        }
    }

    /// The nominal loop's unit step: the IMC-PD's exact (method of steps), a free point's by
    /// RK4 at the display's fineness (within 5e-6 of the step, 4 times faster than the accurate
    /// integration).
    fn nominal(&self, plant: &UncertainPlant) -> Result<StepResponse, SimError> {
        match self {
            Self::ImcPd(c) => simulate_step_linear(&plant.nominal(), c, 1.0, STEP_DURATION_S),
            Self::Free(c) => simulate_step_linear_controller(
                &plant.nominal(),
                c,
                1.0,
                STEP_DURATION_S,
                Integration::Display,
            ),
        }
    }

    /// A member's unit step.
    fn member(&self, q: &PlantParams, integration: Integration) -> Result<StepResponse, SimError> {
        match self {
            Self::ImcPd(c) => {
                simulate_step_linear_plant_with(q, c, 1.0, STEP_DURATION_S, integration)
            }
            Self::Free(c) => {
                simulate_step_linear_controller(q, c, 1.0, STEP_DURATION_S, integration)
            }
        }
    }
}

/// The step responses at the current design: the nonlinear servo for each amplitude, the
/// linear nominal loop and the band of the members' linear loops (crates/core/src/sim).
pub(super) fn steps_for(
    session: &Session,
    plant: &UncertainPlant,
    design: StepDesign,
    worst: Option<&WorstMember>,
) -> StepsState {
    let servo = ServoParams::default();
    let nonlinear: Vec<NonlinearStep> = session
        .options
        .step_amplitudes_rev
        .iter()
        .map(|&a| NonlinearStep {
            amplitude_rev: a,
            response: design.servo(&servo, a),
        })
        .collect();
    let linear_nominal = design.nominal(plant);
    // The members' linear responses cost most of a lambda change: only while the band shows.
    let members = if band_shown(session) {
        session.family.members()
    } else {
        &[]
    };
    let responses: Vec<_> = members
        .iter()
        .filter_map(|m| design.member(&m.params, Integration::Display).ok())
        .collect();
    let band = robust_servo_core::sim::ResponseBand::of(&responses);
    let worst_step = worst.map(|w| {
        (
            design.member(&w.plant, Integration::Accurate),
            w.destabilising,
        )
    });
    let worst_amplitude_rev = session.options.step_amplitudes_rev.largest();
    let (raw_view, normalised_view) = step_views(
        &nonlinear,
        &linear_nominal,
        &band,
        worst_step.as_ref(),
        worst_amplitude_rev,
    );
    StepsState::Ready(Box::new(StepsData {
        nonlinear,
        linear_nominal,
        band_t_s: band.t_s,
        band_lo: band.lo_rev,
        band_hi: band.hi_rev,
        worst: worst_step.map(|(r, _)| r),
        worst_amplitude_rev,
        raw_view,
        normalised_view,
    }))
}

/// Both views of the step plot: raw (rev; the linear loops scaled to each amplitude, the
/// worst member's to the largest) and normalised (the servo's y / y_final, the linear loops'
/// unit steps).
fn step_views(
    nonlinear: &[NonlinearStep],
    linear_nominal: &Result<StepResponse, SimError>,
    band: &robust_servo_core::sim::ResponseBand,
    worst: Option<&(Result<StepResponse, SimError>, bool)>,
    worst_amplitude_rev: f64,
) -> (StepView, StepView) {
    let servo: Vec<(f64, &StepResponse)> = nonlinear
        .iter()
        .filter_map(|s| s.response.as_ref().ok().map(|r| (s.amplitude_rev, r)))
        .collect();
    let unit_nominal = linear_nominal.as_ref().ok().map(|r| &r.signals.y_rev);
    let scaled = |y: &[f64], a: f64| -> Vec<f64> { y.iter().map(|v| v * a).collect() };
    let worst_pts = |a: f64| {
        worst.and_then(|(r, unstable)| {
            r.as_ref().ok().map(|r| {
                let pts = r
                    .signals
                    .t_s
                    .iter()
                    .zip(&r.signals.y_rev)
                    .map(|(t, y)| [*t, y * a])
                    .collect();
                (pts, *unstable)
            })
        })
    };
    let has_band = !band.t_s.is_empty();
    // Raw: each servo response, the nominal scaled to each amplitude.
    let nominal_raw: Vec<Vec<f64>> = unit_nominal
        .map(|y| servo.iter().map(|(a, _)| scaled(y, *a)).collect())
        .unwrap_or_default();
    let mut stable: Vec<&[f64]> = servo.iter().map(|(_, r)| &r.signals.y_rev[..]).collect();
    stable.extend(nominal_raw.iter().map(|y| &y[..]));
    let raw = StepView::new(ViewInputs {
        stable,
        worst: worst_pts(worst_amplitude_rev),
        bands: if has_band {
            servo
                .iter()
                .map(|(a, _)| (scaled(&band.lo_rev, *a), scaled(&band.hi_rev, *a)))
                .collect()
        } else {
            Vec::new()
        },
    });
    // Normalised: the servo's y / y_final, the unit steps as they are.
    let servo_norm: Vec<Vec<f64>> = servo.iter().map(|(_, r)| r.normalised()).collect();
    let mut stable: Vec<&[f64]> = servo_norm.iter().map(|y| &y[..]).collect();
    stable.extend(unit_nominal.map(|y| &y[..]));
    let normalised = StepView::new(ViewInputs {
        stable,
        worst: worst_pts(1.0),
        bands: if has_band {
            vec![(band.lo_rev.clone(), band.hi_rev.clone())]
        } else {
            Vec::new()
        },
    });
    (raw, normalised)
}
