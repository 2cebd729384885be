//! `worst`, `margins` and `conservatism`: the worst case of the box.

use super::{CliError, DesignArgs, FamilyArg, parse_omega, write_out};
use crate::cli::report::{ConservatismReport, MarginsReport, WorstReport, to_json_text};
use robust_servo_core::analysis::conservatism::{DEFAULT_SAMPLES, MAX_SAMPLES};
use robust_servo_core::analysis::design::DesignSearch;
use robust_servo_core::analysis::{
    Design, FamilyMargin, MarginKind, MarginReason, analyse, conservatism,
};
use robust_servo_core::model::Family;
use std::io::Write;

/// The family (as `analyze` loads it) and its design search.
fn load(family: &FamilyArg) -> Result<(Family, DesignSearch), CliError> {
    super::load_search(family)
}

/// The options of `worst`.
#[derive(Debug, Clone, clap::Args)]
pub struct WorstArgs {
    #[command(flatten)]
    pub family: FamilyArg,
    #[command(flatten)]
    pub design: DesignArgs<true>,
    /// The frequency to take the worst member at, rad/s (default: where k_N peaks).
    #[arg(long, allow_hyphen_values = true, value_parser = parse_omega)]
    pub omega: Option<f64>,
    /// Print JSON instead of a readable report.
    #[arg(long)]
    pub json: bool,
}

pub fn worst(args: &WorstArgs, out: &mut dyn Write) -> Result<(), CliError> {
    let (_, search) = load(&args.family)?;
    let design = super::design_of(&args.design, &search)?;
    if let Some(w) = args.omega {
        design
            .check_omega(&search, w)
            .map_err(|e| CliError::flag("--omega", e))?;
    }
    let a = analyse(&search, &design)?;
    let w = a
        .worst_member(&search, args.omega)
        .map_err(|e| CliError::flag("--omega", e))?;
    let report = WorstReport::new(&design, &w);
    if args.json {
        return write_out(out, &to_json_text(&report));
    }
    let at = match &design {
        Design::ImcPd(c) => format!("at lambda = {} s", c.lambda_s()),
        Design::Free(c) => format!("under {c}"),
    };
    write_out(out, &worst_text(&at, &report, &search.plant().nominal()))
}

/// The readable report of `worst`: the member (its edge, or whether it is the nominal), k_N
/// and its rightmost pole.
fn worst_text(
    design: &str,
    w: &WorstReport,
    nominal: &robust_servo_core::model::PlantParams,
) -> String {
    let q = &w.plant;
    let on = match &w.edge {
        Some(e) => e.as_str(),
        None if q == nominal => "the nominal",
        None => "a member of the box",
    };
    let p = &w.rightmost_pole;
    format!(
        "Worst member {design}, w = {:.4} rad/s ({}): K = {}, tau = {} s, theta = {} s\n\
         k_N = {:.4}; rightmost closed-loop pole {:.6} +- j{:.6} -> {}{}\n",
        w.omega_rad_s,
        on,
        q.k(),
        q.tau(),
        q.theta(),
        w.k_n,
        p.re,
        p.im,
        // A pole whose real part prints as 0 is on the stability boundary as far as the
        // reader can tell: said so, whichever side of it the last digits fall.
        if p.re.abs() < 5e-7 {
            "at the limit (on the imaginary axis to the digits shown)"
        } else if w.destabilising {
            "UNSTABLE"
        } else {
            "stable"
        },
        if w.pole_verified {
            ""
        } else {
            " (not verified: a pole further right was not excluded)"
        },
    )
}

/// The options of `margins`: a family, lambda, `--json`.
pub type MarginsArgs = super::LambdaArgs;

/// `margins`: the worst margins over the box, for the IMC-PD of `--lambda` or, with
/// `--controller`, for any PD, PI or PID (its gain margin: the robust gain margin along its ray).
pub fn margins(args: &MarginsArgs, out: &mut dyn Write) -> Result<(), CliError> {
    let (_, search) = load(&args.family)?;
    let design = super::design_of(&args.design, &search)?;
    let m = analyse(&search, &design)?.margins(&search)?;
    let report = MarginsReport::new(&design, &m);
    let design = match &design {
        Design::ImcPd(c) => format!("lambda = {} s", c.lambda_s()),
        Design::Free(c) => c.to_string(),
    };
    if args.json {
        return write_out(out, &to_json_text(&report));
    }
    let row = |name: &str, m: &FamilyMargin| {
        let at = match (m.omega_rad_s, m.plant) {
            (Some(w), Some(q)) => format!(
                " at w = {w:.4} rad/s, plant K = {}, tau = {} s, theta = {} s",
                q.k(),
                q.tau(),
                q.theta()
            ),
            (Some(w), None) => format!(" at w = {w:.4} rad/s"),
            _ => String::new(),
        };
        // A phase "margin" of a member already unstable is no margin: said so, with the
        // phase at its crossover for those who want it.
        if let (Some(MarginReason::NegativePhaseMargin), Some(v)) = (m.reason, m.value) {
            return format!(
                "{name:<18} unstable: a member of the box is unstable or on the stability \
                 boundary (180 + arg L at its gain crossover: {v:.4} deg{at})\n"
            );
        }
        let value = match (m.value, m.omega_rad_s, m.plant) {
            (Some(v), Some(w), Some(q)) => format!(
                "{v:.4} at w = {w:.4} rad/s, plant K = {}, tau = {} s, theta = {} s",
                q.k(),
                q.tau(),
                q.theta()
            ),
            (Some(v), Some(w), None) => format!("{v:.4} at w = {w:.4} rad/s"),
            (Some(v), _, _) => format!("{v:.4}"),
            (None, _, _) => match m.reason.map(MarginReason::null_kind) {
                Some(MarginKind::Unbounded) => "unbounded".to_string(),
                Some(MarginKind::Infinite) => "infinite".to_string(),
                _ => "none".to_string(),
            },
        };
        match m.reason {
            Some(reason) => format!("{name:<18} {value} ({reason})\n"),
            None => format!("{name:<18} {value}\n"),
        }
    };
    let state = if !report.nominal_stable {
        "the nominal loop is unstable"
    } else if report.robust {
        "every member of the box is stable"
    } else {
        "a member of the box is unstable or on the stability boundary"
    };
    let text = format!(
        "Worst margins over the box at {design} ({state}):\n{}{}{}{}{}",
        row("gain margin", &report.gain_margin),
        row("phase margin (deg)", &report.phase_margin_deg),
        row("delay margin (s)", &report.delay_margin_s),
        row("Ms = max |S|", &report.ms),
        row("Mt = max |T|", &report.mt),
    );
    write_out(out, &text)
}

/// `--samples`: 0 ..= MAX_SAMPLES random members.
pub fn parse_samples(text: &str) -> Result<usize, String> {
    let n: usize = text
        .parse()
        .map_err(|_| format!("`{text}` is not a whole number"))?;
    if n <= MAX_SAMPLES {
        Ok(n)
    } else {
        Err(format!("{n} is more than {MAX_SAMPLES}"))
    }
}

/// The options of `conservatism`.
#[derive(Debug, Clone, clap::Args)]
pub struct ConservatismArgs {
    #[command(flatten)]
    pub family: FamilyArg,
    /// Random members of the sampled description (drawn uniformly from the box).
    #[arg(long, allow_hyphen_values = true, default_value_t = DEFAULT_SAMPLES, value_parser = parse_samples)]
    pub samples: usize,
    /// Seed of the sampled members.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Print JSON instead of a readable report.
    #[arg(long)]
    pub json: bool,
}

pub fn conservatism_cmd(args: &ConservatismArgs, out: &mut dyn Write) -> Result<(), CliError> {
    let (family, search) = load(&args.family)?;
    let c = conservatism(&search, &family, args.samples, args.seed)?;
    if args.json {
        return write_out(out, &to_json_text(&ConservatismReport::from(&c)));
    }
    // A number in seconds, or why there is none.
    let l = |m: robust_servo_core::analysis::LambdaMin| {
        m.lambda_s().map_or_else(
            || super::text::lambda_min_text(&m),
            |l| format!("{} s", super::text::format_4(l)),
        )
    };
    let text = format!(
        "lambda_min by each description of the uncertainty:\n\
         sampled ({} members, seed {}): {}\n\
         CDT (exact value sets):       {}\n\
         disk (the paper's l(w)):      {}\n\
         weight ({:.4} s + {:.4}) / ({:.4} s + 1) over l(w){}: {}\n",
        c.sampled_members,
        c.seed,
        l(c.lambda_min_sampled),
        l(c.lambda_min_cdt),
        l(c.lambda_min_disk),
        c.weight.num[0],
        c.weight.num[1],
        c.weight.den[0],
        if c.weight.verified {
            ""
        } else {
            " (cover not verified)"
        },
        l(c.lambda_min_weight),
    );
    write_out(out, &text)
}
