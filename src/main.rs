//! The `robust-servo` binary: the command-line interface, and the app when run without one.

#[cfg(not(target_arch = "wasm32"))]
use clap::Parser;
#[cfg(not(target_arch = "wasm32"))]
use robust_servo::cli::{self, Cli, USER_ERROR_EXIT};

#[cfg(not(target_arch = "wasm32"))]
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
        None => open_app(),
    }
}

/// Without a subcommand: the interactive app (feature `gui`), else the help.
#[cfg(all(feature = "gui", not(target_arch = "wasm32")))]
fn open_app() -> anyhow::Result<()> {
    if let Err(e) = robust_servo::app::run_native() {
        eprintln!("error: {e}");
        std::process::exit(USER_ERROR_EXIT);
    }
    Ok(())
}

#[cfg(all(not(feature = "gui"), not(target_arch = "wasm32")))]
fn open_app() -> anyhow::Result<()> {
    use clap::CommandFactory as _;
    Cli::command().print_help()?;
    println!();
    Ok(())
}

/// The browser build (web/, scripts/build-web.sh): the app on the page's canvas (src/web.rs).
#[cfg(target_arch = "wasm32")]
fn main() {
    #[cfg(feature = "gui")]
    robust_servo::web::main();
}
