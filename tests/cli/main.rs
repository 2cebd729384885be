//! The `robust-servo` binary's integration tests, one binary: each module runs the CLI as a
//! user does (tests/common/cli.rs) and checks what it prints against the core crate.
//!
//! * [`cli_analysis`], [`cli_worst`] (the analysis subcommands' JSON and CSV), [`cli_app`]
//!   (the app's files on the command line), [`cli_controller`] (`analyze --controller`), [`docs`]
//!   (the paths ARCHITECTURE.md names exist),
//!   [`cli_region`] (`region`), [`one_design`] (the IMC-PD given either way prints the same
//!   numbers), [`sim_cli`], [`ident_cli`];
//! * identification by the CLI: [`ident_rig`] (records of the rig), [`ident_poor_fits`];
//! * [`lessons`] (lesson files), [`fuzz_inputs`] (every input a user brings, malformed on
//!   purpose), [`limits`] (lesson files' limits, the refusals every family subcommand shares,
//!   the time of a big family).

#[path = "../common/cli.rs"]
mod cli_support;
#[path = "../common/mod.rs"]
mod common;
#[path = "../common/cpu_time.rs"]
mod cpu_time;

mod cli_analysis;
mod cli_app;
mod cli_controller;
mod cli_region;
mod cli_worst;
mod docs;
mod fuzz_inputs;
mod ident_cli;
mod ident_poor_fits;
mod ident_rig;
mod lessons;
mod limits;
mod one_design;
mod sim_cli;
