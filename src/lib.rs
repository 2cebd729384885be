//! The `robust-servo` binary's library: the command-line interface ([`cli`]) and its reports.
//!
//! It owns the subcommands, their flags and the JSON and CSV they print, a contract that
//! scripts depend on. It reads the plain results of [`robust_servo_core`] and prints them,
//! computing no maths of its own; with the `gui` feature it also opens the app of
//! `robust_servo_app` (the app without a subcommand, and `render`). Nothing depends on it.

pub mod cli;
