//! The command-line interface: every number and curve of the program as JSON or CSV.
//!
//! The names of subcommands, flags, JSON keys and CSV columns are a contract that scripts
//! depend on (see README.md). Errors are one line on stderr and exit code 2.

mod analysis_cmds;
mod lesson_cmds;
mod region_cmd;
#[cfg(all(feature = "gui", not(target_arch = "wasm32")))]
pub mod render_cmd;
pub mod report;
mod sim_cmds;
pub mod text;
mod worst_cmds;

pub use analysis_cmds::{
    AnalyzeArgs, CurvesArgs, MAX_CURVE_POINTS, MAX_POLYLINE_POINTS, ValuesetArgs,
};
pub use lesson_cmds::{BUILTIN_LESSON_ID, LessonsArgs, load_lesson};
pub use region_cmd::{RegionArgs, parse_rays};
pub use sim_cmds::{CampaignArgs, IdentifyArgs, ServoLimitArgs, SimModel, SimulateArgs};
pub use worst_cmds::{ConservatismArgs, MarginsArgs, WorstArgs, parse_samples};

use clap::{Parser, Subcommand, ValueEnum};
use robust_servo_core::analysis::OmegaGrid;
use std::path::PathBuf;

/// Exit code of every user error (bad file, bad flag value), as clap uses for usage errors.
pub const USER_ERROR_EXIT: i32 = 2;

#[derive(Debug, Parser)]
#[command(
    name = "robust-servo",
    version,
    about = "Robust Servo Lab: identification and robust control of a dc servo (ISA Trans. 2002)",
    long_about = "Robust Servo Lab: the exact value sets, uncertainty disk, critical direction \
                  theory, design search, servo simulation and identification of the paper \
                  \"Identification and robust control of an experimental servo motor\". \
                  Without a subcommand it opens the interactive app."
)]
#[command(args_conflicts_with_subcommands = true)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
    /// Without a subcommand: open the app with this session file (JSON, as File > Save
    /// session JSON writes it) instead of the session it restores.
    #[arg(long, value_name = "FILE.json")]
    pub session: Option<PathBuf>,
    /// Without a subcommand: open the app with this family (CSV label,K,tau,theta
    /// [,amplitude_rev]), replacing the session's family.
    #[arg(long, value_name = "FILE.csv", conflicts_with = "lessons")]
    pub family: Option<PathBuf>,
    /// Without a subcommand: open the app with this lesson file (JSON, schema in README.md)
    /// at its first step.
    #[arg(long, value_name = "FILE.json")]
    pub lessons: Option<PathBuf>,
}

/// Options every subcommand shares.
#[derive(Debug, Clone, clap::Args)]
pub struct FamilyArg {
    /// Family CSV (columns label,K,tau,theta[,amplitude_rev]); default: Table 2 of the paper.
    #[arg(long, value_name = "FILE.csv")]
    pub family: Option<PathBuf>,
}

/// The options of the subcommands that take a family and one design (`analyze`, `margins`).
#[derive(Debug, Clone, clap::Args)]
pub struct LambdaArgs {
    #[command(flatten)]
    pub family: FamilyArg,
    #[command(flatten)]
    pub design: DesignArgs<true>,
    /// Print JSON instead of a readable report.
    #[arg(long)]
    pub json: bool,
}

/// The design a subcommand analyses: the IMC-PD of `--lambda` or any `--controller` with its
/// gains, never both. With `DEFAULTED` (`analyze`, `worst`, `margins`, `render`) `--lambda` is
/// the paper's 0.265 s unless given; without it (`curves`, `valueset`, `simulate`) one of the
/// two must be given.
#[derive(Debug, Clone, clap::Args)]
pub struct DesignArgs<const DEFAULTED: bool> {
    #[arg(
        long,
        allow_hyphen_values = true,
        value_parser = parse_lambda,
        conflicts_with = "controller",
        default_value = DEFAULTED.then_some("0.265"),
        required_unless_present_any = if DEFAULTED { &[][..] } else { &["controller"][..] },
        help = if DEFAULTED {
            "IMC filter time constant lambda, seconds"
        } else {
            "IMC filter time constant lambda, seconds (or --controller)"
        }
    )]
    pub lambda: Option<f64>,
    #[command(flatten)]
    pub controller: ControllerArgs,
}

impl<const DEFAULTED: bool> DesignArgs<DEFAULTED> {
    /// The IMC-PD's lambda, s (for a command run without `--controller`).
    pub fn lambda(&self) -> Result<f64, CliError> {
        self.lambda.ok_or(CliError::NoDesign)
    }
}

/// Which controller `--controller` names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ControllerChoice {
    Pd,
    Pi,
    Pid,
}

/// Any PD, PI or PID controller C = Kp + Ki/s + Kd s/(Tf s + 1) instead of the IMC-PD of
/// `--lambda`.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct ControllerArgs {
    /// Design with this controller instead of the IMC-PD of --lambda (needs --kp; --kd for pd
    /// and pid, --ki for pi and pid, --tf optional).
    #[arg(long, value_enum)]
    pub controller: Option<ControllerChoice>,
    /// Proportional gain Kp.
    #[arg(long, allow_hyphen_values = true, value_parser = parse_controller_gain)]
    pub kp: Option<f64>,
    /// Integral gain Ki, 1/s.
    #[arg(long, allow_hyphen_values = true, value_parser = parse_controller_gain)]
    pub ki: Option<f64>,
    /// Derivative gain Kd, s.
    #[arg(long, allow_hyphen_values = true, value_parser = parse_controller_gain)]
    pub kd: Option<f64>,
    /// Derivative filter time constant Tf, s (default 0; `simulate` on the servo model takes
    /// the rig's 0.1 |Kd/Kp| where it is not given).
    #[arg(long, allow_hyphen_values = true, value_parser = parse_filter)]
    pub tf: Option<f64>,
}

impl ControllerArgs {
    /// The controller named, None for the IMC-PD default; errors name the flag.
    pub fn resolve(&self) -> Result<Option<robust_servo_core::model::Controller>, CliError> {
        use robust_servo_core::model::{Controller, ControllerKind};
        let Some(choice) = self.controller else {
            for (flag, v) in [
                ("--kp", self.kp),
                ("--ki", self.ki),
                ("--kd", self.kd),
                ("--tf", self.tf),
            ] {
                if v.is_some() {
                    return Err(CliError::NeedsController { flag });
                }
            }
            return Ok(None);
        };
        let kind = match choice {
            ControllerChoice::Pd => ControllerKind::Pd,
            ControllerChoice::Pi => ControllerKind::Pi,
            ControllerChoice::Pid => ControllerKind::Pid,
        };
        let need =
            |flag: &'static str, v: Option<f64>| v.ok_or(CliError::MissingTerm { kind, flag });
        let kp = need("--kp", self.kp)?;
        let (ki, kd) = match kind {
            ControllerKind::Pd => (self.ki.unwrap_or(0.0), need("--kd", self.kd)?),
            ControllerKind::Pi => (need("--ki", self.ki)?, self.kd.unwrap_or(0.0)),
            ControllerKind::Pid => (need("--ki", self.ki)?, need("--kd", self.kd)?),
        };
        Controller::of_kind(kind, kp, ki, kd, self.tf.unwrap_or(0.0))
            .map(Some)
            .map_err(|error| CliError::Controller { kind, error })
    }
}

impl ControllerArgs {
    /// [`ControllerArgs::resolve`], and the loop it makes with `plant` checked
    /// ([`robust_servo_core::model::Controller::check_loop`]): errors name `--controller`.
    pub fn resolve_for(
        &self,
        plant: &robust_servo_core::model::UncertainPlant,
    ) -> Result<Option<robust_servo_core::model::Controller>, CliError> {
        let Some(c) = self.resolve()? else {
            return Ok(None);
        };
        c.check_loop(plant).map_err(|error| CliError::Controller {
            kind: c.kind(),
            error,
        })?;
        Ok(Some(c))
    }
}

/// What a command that takes `--lambda` or `--controller` ran, for its messages:
/// `--lambda 0.265 s` or `--controller pd (PD Kp = 1.45, Ki = 0 1/s, Kd = 0.37 s, Tf = 0 s)`.
pub(crate) fn design_flag(design: &robust_servo_core::analysis::Design) -> String {
    use robust_servo_core::analysis::Design;
    match design {
        Design::Free(c) => format!("--controller {} ({c})", c.kind().name()),
        Design::ImcPd(c) => format!("--lambda {:?} s", c.lambda_s()),
    }
}

/// `--kp`, `--ki`, `--kd`: a gain as a controller accepts it
/// ([`robust_servo_core::model::controller::check_gain`]).
pub fn parse_controller_gain(text: &str) -> Result<f64, String> {
    use robust_servo_core::model::ControllerError;
    let v = number(text)?;
    robust_servo_core::model::controller::check_gain("gain", v).map_err(|e| match e {
        // The core's reason, without the name it was given here: clap names the flag.
        ControllerError::NegativeGain { .. } | ControllerError::BadGain { .. } => e
            .to_string()
            .strip_prefix("gain = ")
            .map(str::to_string)
            .unwrap_or_else(|| e.to_string()),
        other => other.to_string(),
    })
}

/// `--tf`: a derivative filter as a controller accepts it
/// ([`robust_servo_core::model::controller::check_filter`]).
pub fn parse_filter(text: &str) -> Result<f64, String> {
    let v = number(text)?;
    robust_servo_core::model::controller::check_filter(v)
        .map_err(|_| format!("{v} must be a finite number of seconds >= 0"))
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    Csv,
    Json,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Nominal, box, IMC-PD, lambda_min by both tests and the peaks at one lambda.
    Analyze(AnalyzeArgs),
    /// The curves l, |T0|, |T0| l, rho_c, k_N on a frequency grid (IMC-PD or --controller).
    Curves(CurvesArgs),
    /// The exact value set at one frequency: edge images, L0, disk, critical line, rho_c, k_N
    /// (IMC-PD or --controller).
    Valueset(ValuesetArgs),
    /// The app's frames (whole app or one view) written headless as a PNG file.
    #[cfg(all(feature = "gui", not(target_arch = "wasm32")))]
    Render(render_cmd::RenderArgs),
    /// The worst member of the box at one lambda or under --controller, with its rightmost
    /// closed-loop pole.
    Worst(WorstArgs),
    /// The worst gain, phase and delay margins, Ms and Mt over the box at one lambda.
    Margins(MarginsArgs),
    /// lambda_min by each description of the uncertainty: sampled, CDT, disk, rational weight.
    Conservatism(ConservatismArgs),
    /// Step response of the servo under the IMC-PD designed on the family's nominal, or under
    /// any --controller.
    Simulate(SimulateArgs),
    /// Fits K, tau, theta to every experiment of a record (CSV t,r,u,y) and their mean.
    Identify(IdentifyArgs),
    /// The paper's identification campaign on the simulated servo (Table 2 analogue).
    Campaign(CampaignArgs),
    /// The steps of a lesson (built-in or a teacher's file): id, title, section, state, task.
    Lessons(LessonsArgs),
    /// The servo's own lambda limit: the smallest lambda at which its step still settles.
    ServoLimit(ServoLimitArgs),
    /// The region of robust controllers in the PD, PI or PID (fixed Ki) plane: per ray the
    /// nominal's, the box's (exact) and the disk test's stable gains, and the IMC-PD line.
    Region(RegionArgs),
}

/// The family of `--family` and its design search, as every subcommand that analyses a family
/// takes it (`analyze`, `curves`, `valueset`, `worst`, `margins`, `conservatism`,
/// `servo-limit`): one check, so that each refuses what `analyze` refuses (a member or the
/// nominal out of range, gains and time constants too far apart for one frequency grid),
/// with the same message.
pub(crate) fn load_search(
    family: &FamilyArg,
) -> Result<
    (
        robust_servo_core::model::Family,
        robust_servo_core::analysis::DesignSearch,
    ),
    CliError,
> {
    let (f, up) = analysis_cmds::load(family)?;
    let search = robust_servo_core::analysis::DesignSearch::new(&up)?;
    Ok((f, search))
}

/// The design a command analyses: the `--controller` (checked for the family's loops, the
/// error naming the flag) or the IMC-PD of `--lambda` on the search's nominal (lambda within
/// the family's range, [`robust_servo_core::analysis::DesignSearch::check_lambda`]).
pub(crate) fn design_of<const DEFAULTED: bool>(
    args: &DesignArgs<DEFAULTED>,
    search: &robust_servo_core::analysis::DesignSearch,
) -> Result<robust_servo_core::analysis::Design, CliError> {
    use robust_servo_core::analysis::Design;
    match args.controller.resolve_for(search.plant())? {
        Some(c) => Ok(Design::Free(c)),
        None => Ok(Design::imc_pd(search, args.lambda()?)?),
    }
}

/// A user error: printed as one line (`error: ...`), exit code 2. The core's errors are
/// wrapped as they are; where a flag's value caused one, [`CliError::Flag`] names the flag.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// What a flag's value made fail, after its parser accepted it: `--omega: why`.
    #[error("{flag}: {reason}")]
    Flag {
        flag: &'static str,
        reason: Box<CliError>,
    },
    /// A gain or filter flag given without the `--controller` it belongs to.
    #[error("{flag} needs --controller pd|pi|pid (without it the IMC-PD of --lambda is analysed)")]
    NeedsController { flag: &'static str },
    /// A term `--controller KIND` needs, not given.
    #[error("--controller {} needs {flag}", kind.name())]
    MissingTerm {
        kind: robust_servo_core::model::ControllerKind,
        flag: &'static str,
    },
    /// The core refused the `--controller` (its gains, or its loops with the family); where
    /// a term its kind lacks was given, the message adds the kind that has all three.
    #[error("--controller {}: {error}{}", kind.name(), wrong_kind_hint(error))]
    Controller {
        kind: robust_servo_core::model::ControllerKind,
        error: robust_servo_core::model::ControllerError,
    },
    /// What the design a command ran (its flags as [`design_flag`] writes them) made fail.
    #[error("{design}: {reason}")]
    Design {
        design: String,
        reason: Box<CliError>,
    },
    #[error(transparent)]
    Model(#[from] robust_servo_core::model::ModelError),
    #[error(transparent)]
    Analysis(#[from] robust_servo_core::analysis::AnalysisError),
    /// The simulator's error; one a flag caused is wrapped in [`CliError::Flag`] (see its
    /// `From`).
    #[error(transparent)]
    Sim(robust_servo_core::sim::SimError),
    #[error(transparent)]
    Ident(#[from] robust_servo_core::ident::IdentError),
    #[error(transparent)]
    LambdaLimit(#[from] robust_servo_core::sim::LambdaLimitError),
    /// A record without a usable experiment: the error, then the summary of its refusals.
    #[error("{error}{summary}")]
    Refused {
        error: robust_servo_core::ident::IdentError,
        summary: String,
    },
    #[error(transparent)]
    Calibration(#[from] robust_servo_core::ident::CalibrationError),
    #[error(transparent)]
    Lesson(#[from] robust_servo_core::lesson::LessonError),
    /// The app's headless renderer (`render`).
    #[cfg(all(feature = "gui", not(target_arch = "wasm32")))]
    #[error(transparent)]
    Render(#[from] robust_servo_app::headless::HeadlessError),
    /// Writing a file.
    #[error("{}: cannot write: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// Writing the output (e.g. a closed pipe).
    #[error("cannot write the output: {0}")]
    Output(#[source] std::io::Error),
    /// Neither `--lambda` nor `--controller` given to a command that needs a design.
    #[error("give --lambda or --controller pd|pi|pid")]
    NoDesign,
    /// Neither `--omega` nor `--omega-range` given to `curves`.
    #[error("give --omega W1,W2,... or --omega-range MIN,MAX,N")]
    NoFrequencies,
    /// More frequencies in a list than a command computes (the list's flag is added by
    /// [`CliError::Flag`]).
    #[error("{count} frequencies, at most {max}")]
    TooManyFrequencies { count: usize, max: usize },
    /// A number of the results at the frequency `value` of `flag` (rad/s) under `design` is
    /// not finite (e.g. 1/(lambda w) overflows for a subnormal w): `field` names it.
    #[error(
        "{flag} {value:?} rad/s with {design}: `{field}` = {number} is not finite at this \
         frequency; choose a frequency where the loop's numbers are representable"
    )]
    NotFiniteAt {
        flag: &'static str,
        value: f64,
        design: String,
        field: String,
        number: f64,
    },
    /// `--ki` given for a plane other than pid's.
    #[error("--ki fixes Ki on the pid plane only (the pi plane's second axis is Ki)")]
    KiOffThePidPlane,
    /// A derivative filter given for the pi plane (the flag is added by [`CliError::Flag`]).
    #[error("the pi plane has no derivative term (use --controller pd or pid)")]
    NoDerivativeTerm,
    /// The pid plane without its fixed Ki.
    #[error("--controller pid needs --ki (the plane is (Kp, Kd) at that fixed Ki)")]
    PidPlaneNeedsKi,
    /// A step response with a number that is not finite.
    #[error("the step response is not finite{}", .why.map_or(String::new(), |w| format!(" ({w})")))]
    StepNotFinite { why: Option<Divergence> },
    /// The program's own lesson could not be loaded.
    #[error("the built-in lesson is missing")]
    NoBuiltInLesson,
}

/// Why a step response diverged, where the CLI can say.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum Divergence {
    /// The loop of any controller diverges.
    #[error("the loop diverges")]
    Loop,
    /// lambda at or below the nominal stability limit `limit_s` = 2 theta0 / pi.
    #[error("below the nominal stability limit 2 theta0/pi = {limit_s:.4} s the loop diverges")]
    BelowNominalLimit { limit_s: f64 },
}

impl CliError {
    /// `reason`, caused by the value of `flag`.
    pub fn flag(flag: &'static str, reason: impl Into<CliError>) -> Self {
        Self::Flag {
            flag,
            reason: Box::new(reason.into()),
        }
    }

    /// `reason`, caused by the design a command ran (`design` as [`design_flag`] writes it).
    pub fn design(design: String, reason: impl Into<CliError>) -> Self {
        Self::Design {
            design,
            reason: Box::new(reason.into()),
        }
    }
}

/// What [`CliError::Controller`] adds for a term the controller's kind lacks.
fn wrong_kind_hint(e: &robust_servo_core::model::ControllerError) -> &'static str {
    match e {
        robust_servo_core::model::ControllerError::WrongKind { .. } => {
            " (use --controller pid for all three terms)"
        }
        _ => "",
    }
}

/// Runs one subcommand, writing its output to `out`. The arguments' values were checked by
/// their parsers (the `parse_*` functions below).
pub fn run(command: Command, out: &mut dyn std::io::Write) -> Result<(), CliError> {
    match command {
        Command::Analyze(args) => analysis_cmds::analyze(&args, out),
        Command::Curves(args) => analysis_cmds::curves(&args, out),
        Command::Valueset(args) => analysis_cmds::valueset(&args, out),
        Command::Worst(args) => worst_cmds::worst(&args, out),
        Command::Margins(args) => worst_cmds::margins(&args, out),
        Command::Conservatism(args) => worst_cmds::conservatism_cmd(&args, out),
        Command::Simulate(args) => sim_cmds::simulate(&args, out),
        Command::Identify(args) => sim_cmds::identify(&args, out),
        Command::Campaign(args) => sim_cmds::campaign(&args, out),
        Command::Lessons(args) => lesson_cmds::lessons(&args, out),
        Command::ServoLimit(args) => sim_cmds::servo_limit(&args, out),
        Command::Region(args) => region_cmd::region_cmd(&args, out),
        #[cfg(all(feature = "gui", not(target_arch = "wasm32")))]
        Command::Render(args) => render_cmd::render(&args, out),
    }
}

/// A usage error of clap as the one line the binary prints: clap's first paragraph (the error
/// and its details, such as the missing arguments or the possible values) on one line, its
/// tips in parentheses and, where clap gives the usage, the help of the command in use
/// ("error: unexpected argument '--bogus' found; see 'robust-servo analyze --help'"). `None`
/// for help and version, which are printed as clap writes them.
pub fn usage_error_line(e: &clap::Error) -> Option<String> {
    use clap::error::ErrorKind;
    if matches!(
        e.kind(),
        ErrorKind::DisplayHelp
            | ErrorKind::DisplayVersion
            | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
    ) {
        return None;
    }
    let text = e.to_string();
    let mut lines = text.lines().map(str::trim);
    let mut line: Vec<&str> = lines.by_ref().take_while(|l| !l.is_empty()).collect();
    if line.is_empty() {
        line.push("error: bad usage");
    }
    let mut line = line.join(" ");
    let rest: Vec<&str> = lines.collect();
    for tip in rest.iter().filter_map(|l| l.strip_prefix("tip: ")) {
        line.push_str(&format!(" ({tip})"));
    }
    // A refused value says why in its first line; other errors point to the command's help.
    let command = rest
        .iter()
        .find_map(|l| l.strip_prefix("Usage: "))
        .map(|usage| {
            usage
                .split_whitespace()
                .take_while(|w| !w.starts_with(['[', '<', '-']))
                .collect::<Vec<_>>()
                .join(" ")
        });
    if let Some(command) = command.filter(|c| !c.is_empty())
        && e.kind() != ErrorKind::ValueValidation
    {
        line.push_str(&format!("; see '{command} --help'"));
    }
    Some(line)
}

// Value parsers: each checks one flag's value; clap names the flag in its error
// ("invalid value 'X' for '--flag <FLAG>': why"), which the binary prints as one line.

/// The flag's text as an f64.
fn number(text: &str) -> Result<f64, String> {
    text.parse()
        .map_err(|_| format!("`{text}` is not a number"))
}

/// `--lambda`: a finite number of seconds > 0.
pub fn parse_lambda(text: &str) -> Result<f64, String> {
    let v = number(text)?;
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(format!("{v} must be a finite number > 0 (seconds)"))
    }
}

/// A frequency (`valueset --omega`, each of `curves --omega`): finite and > 0, rad/s.
pub fn parse_omega(text: &str) -> Result<f64, String> {
    let v = number(text)?;
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(format!("{v} must be a finite number > 0 (rad/s)"))
    }
}

/// `--omega-range MIN,MAX,N`: N log-spaced frequencies from MIN to MAX, 0 < MIN < MAX
/// finite, N in 1 ..= [`MAX_CURVE_POINTS`].
pub fn parse_omega_range(text: &str) -> Result<OmegaGrid, String> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let bad = |what: &str| format!("{what} (expected MIN,MAX,N)");
    if parts.len() != 3 {
        return Err(bad("needs three comma-separated values"));
    }
    let min: f64 = parts[0].parse().map_err(|_| bad("MIN is not a number"))?;
    let max: f64 = parts[1].parse().map_err(|_| bad("MAX is not a number"))?;
    let n: i64 = parts[2].parse().map_err(|_| bad("N is not an integer"))?;
    if !(min.is_finite() && min > 0.0) {
        return Err(bad("MIN must be a finite number > 0"));
    }
    if !(max.is_finite() && min < max) {
        return Err(bad("MIN must be below MAX"));
    }
    if n < 1 {
        return Err(bad("N must be >= 1"));
    }
    if n > MAX_CURVE_POINTS as i64 {
        return Err(bad(&format!("N = {n} must be at most {MAX_CURVE_POINTS}")));
    }
    OmegaGrid::log_space(min, max, n as usize).map_err(|e| bad(&e.to_string()))
}

/// `valueset --points`: 2 ..= [`MAX_POLYLINE_POINTS`] points per edge polyline.
pub fn parse_points(text: &str) -> Result<usize, String> {
    let v: u128 = text
        .parse()
        .map_err(|_| format!("`{text}` is not a whole number"))?;
    if v < 2 {
        Err(format!("{v} must be >= 2"))
    } else if v > MAX_POLYLINE_POINTS as u128 {
        Err(format!("{v} must be at most {MAX_POLYLINE_POINTS}"))
    } else {
        Ok(v as usize)
    }
}

/// `simulate --step`: a nonzero number of rev within the sensor range [-1, 1].
pub fn parse_step(text: &str) -> Result<f64, String> {
    let v = number(text)?;
    if v.is_finite() && v != 0.0 && v.abs() <= 1.0 {
        Ok(v)
    } else {
        Err(format!(
            "{v} must be a nonzero number of rev within the sensor range [-1, 1]"
        ))
    }
}

/// `simulate --duration`: seconds in (0, [`robust_servo_core::sim::MAX_DURATION_S`]].
pub fn parse_duration(text: &str) -> Result<f64, String> {
    let v = number(text)?;
    if v.is_finite() && v > 0.0 && v <= robust_servo_core::sim::MAX_DURATION_S {
        Ok(v)
    } else {
        Err(format!(
            "{v} must be a number of seconds in (0, {}]",
            robust_servo_core::sim::MAX_DURATION_S
        ))
    }
}

/// The error of a CSV writer on the output (e.g. a closed pipe).
pub(crate) fn csv_write_error(e: csv::Error) -> CliError {
    CliError::Output(e.into())
}

/// Writes to the output, mapping a closed pipe to an error instead of a panic.
pub(crate) fn write_out(out: &mut dyn std::io::Write, text: &str) -> Result<(), CliError> {
    out.write_all(text.as_bytes()).map_err(CliError::Output)
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::error::ErrorKind;

    fn parse(args: &[&str]) -> Result<Command, clap::Error> {
        let argv = std::iter::once("robust-servo").chain(args.iter().copied());
        Cli::try_parse_from(argv).map(|c| c.command.expect("a subcommand"))
    }

    /// A value refused by its parser: clap's value error, naming the flag and why.
    fn refused(args: &[&str], flag: &str, why: &str) {
        let e = parse(args).expect_err(&format!("{args:?} parsed"));
        assert_eq!(e.kind(), ErrorKind::ValueValidation, "{args:?}: {e}");
        let first = e.to_string();
        let first = first.lines().next().unwrap();
        assert!(
            first.contains(&format!("'{flag} <")) && first.contains(why),
            "{args:?}: `{first}` lacks {flag} or `{why}`"
        );
    }

    #[test]
    fn omega_range_is_parsed_into_the_grid() {
        let Command::Curves(args) =
            parse(&["curves", "--lambda", "0.2", "--omega-range", "0.1,100,7"]).unwrap()
        else {
            panic!("not curves")
        };
        assert_eq!(
            args.omega_range,
            Some(OmegaGrid::log_space(0.1, 100.0, 7).unwrap())
        );
        assert_eq!((args.design.lambda, args.omega), (Some(0.2), None));
        // Spaces around the parts are accepted, as before.
        assert!(parse(&["curves", "--lambda", "0.2", "--omega-range", "1, 10, 3"]).is_ok());
    }

    #[test]
    fn refused_values_name_their_flag() {
        let curves = |range: &'static str| ["curves", "--lambda", "0.2", "--omega-range", range];
        refused(&curves("1,0,5"), "--omega-range", "MIN must be below MAX");
        refused(
            &curves("0,1,5"),
            "--omega-range",
            "MIN must be a finite number > 0",
        );
        refused(
            &curves("1,10"),
            "--omega-range",
            "three comma-separated values",
        );
        refused(&curves("1,10,x"), "--omega-range", "N is not an integer");
        refused(&curves("1,10,0"), "--omega-range", "N must be >= 1");
        refused(&curves("1,10,100001"), "--omega-range", "at most 100000");
        refused(
            &["curves", "--lambda", "0.2", "--omega", "1,-5"],
            "--omega",
            "-5 must be",
        );
        refused(
            &["curves", "--lambda", "nan", "--omega", "1"],
            "--lambda",
            "finite number > 0",
        );
        refused(&["analyze", "--lambda", "0"], "--lambda", "0 must be");
        let valueset = |points: &'static str| {
            [
                "valueset", "--lambda", "0.3", "--omega", "1", "--points", points,
            ]
        };
        refused(&valueset("1"), "--points", "must be >= 2");
        refused(&valueset("10001"), "--points", "at most 10000");
        refused(
            &valueset("18446744073709551616"),
            "--points",
            "at most 10000",
        );
        refused(
            &["valueset", "--lambda", "0.3", "--omega", "inf"],
            "--omega",
            "finite number > 0",
        );
        let sim = |flag: &'static str, v: &'static str| {
            ["simulate", "--lambda", "0.3", "--step", "0.5", flag, v]
        };
        let step = |v: &'static str| ["simulate", "--lambda", "0.3", "--step", v];
        refused(&step("3"), "--step", "within the sensor range");
        refused(&step("0"), "--step", "nonzero");
        refused(&sim("--duration", "0"), "--duration", "(0, 3600]");
        refused(&sim("--duration", "3600.5"), "--duration", "(0, 3600]");
        assert!(parse(&sim("--duration", "3600")).is_ok());
        // The PID's flags with one of them given `v`.
        let gain = |flag: &'static str, v: &'static str| {
            let mut args = vec!["analyze", "--controller", "pid"];
            for (f, default) in [("--kp", "1"), ("--ki", "1"), ("--kd", "1"), ("--tf", "0")] {
                args.extend([f, if f == flag { v } else { default }]);
            }
            args
        };
        // A negative value is a value, in any spelling, refused with its reason.
        refused(&gain("--kp", "-1"), "--kp", "-1 must be >= 0");
        refused(
            &gain("--ki", "-inf"),
            "--ki",
            "-inf must be a finite number",
        );
        refused(&gain("--kd", "-1e-3"), "--kd", "-0.001 must be >= 0");
        refused(
            &gain("--kd", "1e300"),
            "--kd",
            "1e300 must be a finite number",
        );
        refused(
            &gain("--tf", "-inf"),
            "--tf",
            "must be a finite number of seconds >= 0",
        );
        refused(&["analyze", "--lambda", "-5"], "--lambda", "-5 must be");
        refused(
            &["region", "--rays", "-3"],
            "--rays",
            "`-3` is not a whole number",
        );
        assert!(parse(&gain("--kp", "0")).is_ok());
    }

    /// The one line the binary prints for a usage error.
    fn usage_line(args: &[&str]) -> String {
        usage_error_line(&parse(args).expect_err("refused")).expect("a usage error")
    }

    #[test]
    fn usage_errors_are_one_line() {
        let line = usage_line(&["analyze", "--bogus"]);
        assert_eq!(
            line,
            "error: unexpected argument '--bogus' found; see 'robust-servo analyze --help'"
        );
        let line = usage_line(&["anlyze"]);
        assert!(
            line.starts_with("error: unrecognized subcommand 'anlyze'"),
            "{line}"
        );
        assert!(
            line.contains("(a similar subcommand exists: 'analyze')"),
            "{line}"
        );
        let line = usage_line(&["analyze", "--lambda", "abc"]);
        assert_eq!(
            line,
            "error: invalid value 'abc' for '--lambda <LAMBDA>': `abc` is not a number"
        );
        let line = usage_line(&["analyze", "--lambda", "1", "--controller", "pd"]);
        assert!(line.contains("cannot be used with"), "{line}");
        // The details clap gives below its first line stay on it.
        let line = usage_line(&["simulate", "--step", "0.5"]);
        assert!(
            line.starts_with("error: the following required arguments were not provided: --lambda")
                && line.ends_with("; see 'robust-servo simulate --help'"),
            "{line}"
        );
        let line = usage_line(&["region", "--controller", "p"]);
        assert!(
            line.contains("[possible values: pd, pi, pid]") && line.contains("similar value"),
            "{line}"
        );
        for args in [
            &["analyze", "--bogus"][..],
            &["anlyze"],
            &["valueset", "--lambda", "1"],
            &["region", "--controller"],
        ] {
            let line = usage_line(args);
            assert!(
                !line.contains('\n') && line.starts_with("error: "),
                "{args:?}: {line}"
            );
        }
        assert!(usage_error_line(&parse(&["--help"]).unwrap_err()).is_none());
        assert!(usage_error_line(&parse(&["analyze", "--help"]).unwrap_err()).is_none());
    }

    /// The error of a run refused after its flags parsed.
    fn run_error(args: &[&str]) -> CliError {
        run(parse(args).unwrap(), &mut Vec::new()).expect_err("refused")
    }

    #[test]
    fn errors_after_parsing_name_the_flag_that_caused_them() {
        use robust_servo_core::analysis::AnalysisError;
        use robust_servo_core::model::ControllerKind;
        // The core's refusal of a frequency, named at --omega.
        let e = run_error(&["valueset", "--lambda", "0.265", "--omega", "1e15"]);
        let CliError::Flag { flag, reason } = &e else {
            panic!("{e:?}")
        };
        assert_eq!(*flag, "--omega");
        assert!(
            matches!(
                **reason,
                CliError::Analysis(AnalysisError::OmegaOutOfRange { .. })
            ),
            "{reason:?}"
        );
        assert_eq!(e.to_string(), format!("--omega: {reason}"));
        // A gain without its --controller, and a term the kind needs.
        let e = run_error(&["analyze", "--kp", "1"]);
        assert!(
            matches!(e, CliError::NeedsController { flag: "--kp" }),
            "{e:?}"
        );
        assert!(
            e.to_string()
                .starts_with("--kp needs --controller pd|pi|pid")
        );
        let e = run_error(&["analyze", "--controller", "pd", "--kp", "1"]);
        assert!(
            matches!(
                e,
                CliError::MissingTerm {
                    kind: ControllerKind::Pd,
                    flag: "--kd"
                }
            ),
            "{e:?}"
        );
        assert_eq!(e.to_string(), "--controller pd needs --kd");
        // A term the kind lacks: the core's refusal, with the kind that has all three.
        let e = run_error(&[
            "analyze",
            "--controller",
            "pd",
            "--kp",
            "1",
            "--kd",
            "0.3",
            "--ki",
            "1",
        ]);
        assert!(matches!(e, CliError::Controller { .. }), "{e:?}");
        let text = e.to_string();
        assert!(
            text.starts_with("--controller pd: ")
                && text.ends_with(" (use --controller pid for all three terms)"),
            "{text}"
        );
        // A region flag the plane has no use for.
        let e = run_error(&["region", "--controller", "pi", "--tf", "0.1"]);
        assert!(matches!(e, CliError::Flag { flag: "--tf", .. }), "{e:?}");
        assert!(
            e.to_string()
                .starts_with("--tf: the pi plane has no derivative term")
        );
    }

    #[test]
    fn valueset_prints_json_only_with_json() {
        let run_text = |extra: &[&str]| {
            let mut args = vec![
                "valueset", "--lambda", "0.265", "--omega", "5", "--points", "4",
            ];
            args.extend_from_slice(extra);
            let mut out = Vec::new();
            run(parse(&args).unwrap(), &mut out).unwrap();
            String::from_utf8(out).unwrap()
        };
        let summary = run_text(&[]);
        assert_eq!(summary.lines().count(), 3, "{summary}");
        assert!(summary.starts_with("Value set V(jw) at w = 5 rad/s"));
        let json: serde_json::Value = serde_json::from_str(&run_text(&["--json"])).unwrap();
        assert_eq!(json["edges"].as_array().map(Vec::len), Some(12));
    }
}
