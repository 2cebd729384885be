//! The `robust-servo` binary: the command-line interface, and the app when run without one.

#[cfg(not(target_arch = "wasm32"))]
use clap::Parser as _;
#[cfg(not(target_arch = "wasm32"))]
use robust_servo::cli::{self, Cli, USER_ERROR_EXIT};

#[cfg(not(target_arch = "wasm32"))]
fn main() -> std::io::Result<()> {
    let parsed = match Cli::try_parse() {
        Ok(parsed) => parsed,
        Err(e) => match cli::usage_error_line(&e) {
            // A bad flag or value: one line naming it and why, as every other user error
            // ("error: invalid value '3' for '--step <STEP>': 3 must be ...").
            Some(line) => {
                eprintln!("{line}");
                std::process::exit(USER_ERROR_EXIT);
            }
            // Help and version as clap prints them.
            None => e.exit(),
        },
    };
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
        None => open_app(&parsed),
    }
}

/// Without a subcommand: the interactive app (feature `gui`), else the help.
#[cfg(all(feature = "gui", not(target_arch = "wasm32")))]
fn open_app(cli: &Cli) -> std::io::Result<()> {
    // The files of --session, --family and --lessons are read and checked here: a bad one is
    // refused (its file, line and field) before the window opens.
    let files = match robust_servo_app::launch::StartFiles::read(
        cli.session.as_deref(),
        cli.family.as_deref(),
        cli.lessons.as_deref(),
    ) {
        Ok(files) => files,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(USER_ERROR_EXIT);
        }
    };
    if let Err(e) = robust_servo_app::run_native(files) {
        eprintln!("error: {e}");
        std::process::exit(USER_ERROR_EXIT);
    }
    Ok(())
}

#[cfg(all(not(feature = "gui"), not(target_arch = "wasm32")))]
fn open_app(_cli: &Cli) -> std::io::Result<()> {
    use clap::CommandFactory as _;
    Cli::command().print_help()?;
    println!();
    Ok(())
}

/// The browser build (web/, scripts/build-web.sh): the app on the page's canvas (crates/app/src/web/).
#[cfg(target_arch = "wasm32")]
fn main() {
    #[cfg(feature = "gui")]
    robust_servo_app::web::main();
}
