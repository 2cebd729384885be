//! `worst`, `margins` and `conservatism`: the worst case of the box.

use super::{CliError, DesignArgs, FamilyArg, parse_omega, write_out};
use crate::cli::report::{
    ConservatismReport, MarginsReport, WorstDesign, WorstReport, to_json_text,
};
use robust_servo_core::analysis::conservatism::{DEFAULT_SAMPLES, MAX_SAMPLES};
use robust_servo_core::analysis::design::DesignSearch;
use robust_servo_core::analysis::{
    FamilyMargin, NegativeReach, analyse_controller, conservatism, family_margins, worst_member,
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
    #[arg(long, allow_negative_numbers = true, value_parser = parse_omega)]
    pub omega: Option<f64>,
    /// Print JSON instead of a readable report.
    #[arg(long)]
    pub json: bool,
}

pub fn worst(args: &WorstArgs, out: &mut dyn Write) -> Result<(), CliError> {
    if let Some(c) = args.design.controller.resolve()? {
        return worst_controller(args, &c, out);
    }
    let (_, search) = load(&args.family)?;
    let lambda_s = search.check_lambda(args.design.lambda()?)?;
    if let Some(w) = args.omega {
        search
            .check_omega(lambda_s, w)
            .map_err(|e| CliError::new(format!("--omega: {e}")))?;
    }
    let w = worst_member(&search, lambda_s, args.omega)?;
    let report = WorstReport::new(WorstDesign::Lambda(lambda_s), &w);
    if args.json {
        return write_out(out, &to_json_text(&report));
    }
    write_out(
        out,
        &worst_text(
            &format!("at lambda = {lambda_s} s"),
            &report,
            &search.plant().nominal,
        ),
    )
}

/// `worst --controller`: the worst member of the box under any PD, PI or PID
/// ([`robust_servo_core::analysis::ControllerAnalysis::worst_member`]).
fn worst_controller(
    args: &WorstArgs,
    c: &robust_servo_core::model::Controller,
    out: &mut dyn Write,
) -> Result<(), CliError> {
    let (_, search) = load(&args.family)?;
    let plant = search.plant();
    let a = analyse_controller(plant, c)?;
    let w = a
        .worst_member(plant, args.omega)
        .map_err(|e| CliError::new(format!("--omega: {e}")))?;
    let report = WorstReport::new(WorstDesign::Controller(c), &w);
    if args.json {
        return write_out(out, &to_json_text(&report));
    }
    let design = format!(
        "under {} Kp = {}, Ki = {} 1/s, Kd = {} s, Tf = {} s",
        c.kind().name().to_uppercase(),
        c.kp(),
        c.ki(),
        c.kd(),
        c.tf_s()
    );
    write_out(out, &worst_text(&design, &report, &plant.nominal))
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
        q.k,
        q.tau,
        q.theta,
        w.k_n,
        p.re,
        p.im,
        if w.destabilising {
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
    let controller = args.design.controller.resolve()?;
    let (_, search) = load(&args.family)?;
    let (report, design) = match &controller {
        None => {
            let reach = NegativeReach::of(&search);
            let m = family_margins(&search, reach.as_ref(), args.design.lambda()?)?;
            (
                MarginsReport::from(&m),
                format!("lambda = {} s", m.lambda_s),
            )
        }
        Some(c) => {
            let plant = search.plant();
            let a = analyse_controller(plant, c)?;
            let m = a.margins(plant);
            let design = format!(
                "{} Kp = {}, Ki = {} 1/s, Kd = {} s, Tf = {} s",
                c.kind().name().to_uppercase(),
                c.kp(),
                c.ki(),
                c.kd(),
                c.tf_s()
            );
            (MarginsReport::of_controller(c, &m), design)
        }
    };
    if args.json {
        return write_out(out, &to_json_text(&report));
    }
    let row = |name: &str, m: &FamilyMargin| {
        let value = match (m.value, m.omega_rad_s, m.plant) {
            (Some(v), Some(w), Some(q)) => format!(
                "{v:.4} at w = {w:.4} rad/s, plant K = {}, tau = {} s, theta = {} s",
                q.k, q.tau, q.theta
            ),
            (Some(v), Some(w), None) => format!("{v:.4} at w = {w:.4} rad/s"),
            (Some(v), _, _) => format!("{v:.4}"),
            // The reason's first word says which: "infinite", "unbounded" or "none".
            (None, _, _) => match m.reason {
                Some(r) if r.starts_with("unbounded") => "unbounded".to_string(),
                Some(r) if r.starts_with("infinite") => "infinite".to_string(),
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
    #[arg(long, default_value_t = DEFAULT_SAMPLES, value_parser = parse_samples)]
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
            || m.describe(),
            |l| format!("{} s", robust_servo_core::analysis::design::format_4(l)),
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
