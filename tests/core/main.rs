//! The core crate's integration tests, one binary that links no GUI or CLI crate (tests/cli/
//! holds the binary's tests, tests/app/ the app's): each module is one concern.
//!
//! * analysis: [`analysis_paper`] (the paper's numbers), [`analysis_oracle`] (value sets, l,
//!   rho_c against oracles written from the definitions, tests/common), [`analysis_families`]
//!   (other families: tiny and huge parameters, zero delays, one member), [`analysis_edges`],
//!   [`analysis_worst`], [`analysis_conservatism`]; any controller: [`controller_oracle`]
//!   (PD, PI, PID over random boxes against Newton poles of sampled members, the gain ray's
//!   interval ends), [`engines_agree`] (the IMC-PD through both engines: the same ranges, peaks,
//!   w -> 0 limits, verdicts and margins; the closed-form limits against the value set),
//!   [`controller_drag`] (one dragged controller's analysis and margins
//!   against slow paths without its shortcuts), [`region_oracle`] (the region of robust controllers against gain rays,
//!   the design search and the members' poles), [`plane_mapping`] (a plane's points and
//!   their controllers, the IMC-PD line, the controller's JSON and text);
//! * simulation: [`sim_linear`], [`sim_controller`] (any PD, PI or PID on the rig and the
//!   linear plants), [`sim_metrics`] (step metrics against the set
//!   point), [`sim_servo`], [`sim_calibration`] (Table 2 and lambda_min from
//!   the campaign), [`sim_limit`] (the servo's own lambda limit);
//! * identification: [`ident_record`], [`ident_recovery`], [`ident_campaign`];
//! * [`cancel_jobs`] (long computations stopped between units), [`seeds`] (the seeded streams
//!   pinned).

#[path = "../common/mod.rs"]
mod common;

mod analysis_conservatism;
mod analysis_edges;
mod analysis_families;
mod analysis_oracle;
mod analysis_paper;
mod analysis_worst;
mod cancel_jobs;
mod controller_drag;
mod controller_oracle;
mod engines_agree;
mod fuzz;
mod ident_campaign;
mod ident_record;
mod ident_recovery;
mod plane_mapping;
mod region_exact;
mod region_oracle;
mod seeds;
mod sim_calibration;
mod sim_controller;
mod sim_limit;
mod sim_linear;
mod sim_metrics;
mod sim_servo;
