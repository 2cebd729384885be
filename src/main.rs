//! The `robust-servo` binary: the command-line interface, and the app when run without one.

use clap::{CommandFactory, Parser};
use robust_servo::cli::{self, Cli, USER_ERROR_EXIT};

fn main() -> anyhow::Result<()> {
    let parsed = Cli::parse();
    match parsed.command {
        Some(command) => {
            let stdout = std::io::stdout();
            let mut lock = stdout.lock();
            if let Err(e) = cli::run(command, &mut lock) {
                eprintln!("error: {e}");
                std::process::exit(USER_ERROR_EXIT);
            }
            Ok(())
        }
        None => {
            // The interactive app arrives with the `gui` feature (issue 4); until then the help.
            Cli::command().print_help()?;
            println!();
            Ok(())
        }
    }
}
