//! The library's and the CLI's integration tests, one binary (tests/app/ holds the app's):
//! each module is one concern.
//!
//! * analysis: [`analysis_paper`] (the paper's numbers), [`analysis_oracle`] (value sets, l,
//!   rho_c against oracles written from the definitions, tests/common), [`analysis_families`]
//!   (other families: tiny and huge parameters, zero delays, one member);
//! * simulation: [`sim_linear`], [`sim_metrics`] (step metrics against the set
//!   point), [`sim_servo`], [`sim_calibration`] (Table 2 and lambda_min from
//!   the campaign), [`sim_limit`] (the servo's own lambda limit);
//! * identification: [`ident_record`], [`ident_recovery`], [`ident_rig`], [`ident_campaign`];
//! * the CLI: [`cli_analysis`], [`cli_app`] (the app's files), [`sim_cli`], [`ident_cli`];
//!   and [`fuzz_inputs`] (every input a user brings, malformed on purpose), [`limits`]
//!   (lesson files' limits, the refusals every family subcommand shares, the time of a big
//!   family), [`seeds`] (the seeded streams pinned).

#[path = "../common/mod.rs"]
mod common;

mod analysis_conservatism;
mod analysis_edges;
mod analysis_families;
mod analysis_oracle;
mod analysis_paper;
mod analysis_worst;
mod cancel_jobs;
mod cli_analysis;
mod cli_app;
mod cli_controller;
mod cli_worst;
mod controller_oracle;
mod fuzz_inputs;
mod ident_campaign;
mod ident_cli;
mod ident_poor_fits;
mod ident_record;
mod ident_recovery;
mod ident_rig;
mod lessons;
mod limits;
mod seeds;
mod sim_calibration;
mod sim_cli;
mod sim_limit;
mod sim_linear;
mod sim_metrics;
mod sim_servo;
