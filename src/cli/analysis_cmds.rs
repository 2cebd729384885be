//! `analyze`, `curves` and `valueset`, for the IMC-PD of `--lambda` or any `--controller`.

use super::{
    CliError, DesignArgs, FamilyArg, Format, csv_write_error, design_flag, parse_omega,
    parse_omega_range, parse_points, write_out,
};
use crate::cli::report::{AnalyzeReport, PerTest, ValueSetReport, first_null, to_json_text};
use robust_servo_core::analysis::curves::controller_curves;
use robust_servo_core::analysis::design::RobustnessTest;
use robust_servo_core::analysis::{CurveCache, Curves, FrequencyAnalysis, LoopAnalysis, OmegaGrid};
use robust_servo_core::model::{Family, UncertainPlant, load_family};
use std::io::Write;

pub(super) fn load(family: &FamilyArg) -> Result<(Family, UncertainPlant), CliError> {
    let f = load_family(family.family.as_ref())?;
    let up = f.uncertain_plant();
    Ok((f, up))
}

/// The options of `analyze`: a family, lambda, `--json`.
pub type AnalyzeArgs = super::LambdaArgs;

pub fn analyze(args: &AnalyzeArgs, out: &mut dyn Write) -> Result<(), CliError> {
    if let Some(c) = args.design.controller.resolve()? {
        return analyze_controller(args, &c, out);
    }
    let (f, search) = super::load_search(&args.family)?;
    let up = *search.plant();
    let c = super::design_at(&search, args.design.lambda()?)?;
    let lambda = c.lambda_s;
    let min_disk = search.lambda_min(RobustnessTest::Disk);
    let min_cdt = search.lambda_min(RobustnessTest::Cdt);
    let peaks = search.peaks(lambda);
    let verdicts = search.verdicts(lambda);
    let n = &up.nominal;
    let b = &up.param_box;
    let limit = robust_servo_core::model::nominal_stability_limit(n);
    let range = peaks.omega_range_rad_s();
    if args.json {
        let lambda_min = PerTest {
            disk: min_disk,
            cdt: min_cdt,
        };
        let reach = robust_servo_core::analysis::NegativeReach::of(&search);
        let report = AnalyzeReport::new(&up, &c, &lambda_min, &peaks, reach.as_ref());
        return write_out(out, &to_json_text(&report));
    }
    let g = robust_servo_core::analysis::design::format_4;
    let text = format!(
        "Nominal plant (mean of {members} members, Eq. 6): K0 = {}, tau0 = {} s, theta0 = {} s\n\
         Uncertainty box (Eq. 11): K in [{}, {}], tau in [{}, {}] s, theta in [{}, {}] s\n\
         IMC-PD at lambda = {} s (Eqs. 18-20): Kc = {}, Ti -> inf, Td = {} s\n\
         Nominal stability limit: lambda > 2 theta0/pi = {} s -> nominal loop {}\n\
         Disk test (Eq. 21):  max |T0| l = {:.4} at w = {:.3} rad/s -> {}; lambda_min = {}\n\
         CDT (Eq. 22):        max k_N    = {:.4} at w = {:.3} rad/s -> {}; lambda_min = {}\n\
         Frequencies examined: {:.3e} .. {:.3e} rad/s\n",
        g(n.k),
        g(n.tau),
        g(n.theta),
        g(b.k.lo),
        g(b.k.hi),
        g(b.tau.lo),
        g(b.tau.hi),
        g(b.theta.lo),
        g(b.theta.hi),
        g(c.lambda_s),
        g(c.kc),
        g(c.td_s),
        g(limit),
        if verdicts.nominal_stable {
            "stable"
        } else {
            "UNSTABLE"
        },
        peaks.disk.value,
        peaks.disk.omega_rad_s,
        verdicts.disk.text(),
        min_disk.describe(),
        peaks.cdt.value,
        peaks.cdt.omega_rad_s,
        verdicts.cdt.text(),
        min_cdt.describe(),
        range[0],
        range[1],
        members = f.members().len(),
    );
    write_out(out, &text)
}

/// `analyze --controller`: any PD, PI or PID over the box.
fn analyze_controller(
    args: &AnalyzeArgs,
    c: &robust_servo_core::model::Controller,
    out: &mut dyn Write,
) -> Result<(), CliError> {
    let (f, search) = super::load_search(&args.family)?;
    let up = *search.plant();
    let a = robust_servo_core::analysis::analyse_controller(&up, c)?;
    if args.json {
        let report = crate::cli::report::ControllerAnalyzeReport::new(&up, &a);
        return write_out(out, &to_json_text(&report));
    }
    let g = robust_servo_core::analysis::design::format_4;
    let (n, b, v) = (&up.nominal, &up.param_box, &a.verdicts);
    let margin = match a.robust_gain_margin.value {
        None => "infinite".to_string(),
        Some(m) => format!(
            "{}{}",
            g(m),
            a.robust_gain_margin
                .omega_rad_s
                .map(|w| format!(" (member through -1/g at w = {w:.3} rad/s)"))
                .unwrap_or_default()
        ),
    };
    let intervals: Vec<String> = a
        .ray
        .robust_intervals
        .iter()
        .map(|i| format!("({}, {})", g(i.lo), i.hi.map_or("inf".into(), g)))
        .collect();
    let text = format!(
        "Nominal plant (mean of {members} members, Eq. 6): K0 = {}, tau0 = {} s, theta0 = {} s\n\
         Uncertainty box (Eq. 11): K in [{}, {}], tau in [{}, {}] s, theta in [{}, {}] s\n\
         Controller {}: Kp = {}, Ki = {} 1/s, Kd = {} s, Tf = {} s\n\
         Nominal loop: {}\n\
         Disk test (Eq. 21):  max |T0| l = {:.4} at w = {:.3} rad/s -> {}\n\
         CDT (Eq. 22):        max k_N    = {:.4} at w = {:.3} rad/s -> {}\n\
         Robust gain margin (gains times g): {margin}\n\
         Robustly stable gain factors g: {}\n\
         Frequencies examined: {:.3e} .. {:.3e} rad/s\n",
        g(n.k),
        g(n.tau),
        g(n.theta),
        g(b.k.lo),
        g(b.k.hi),
        g(b.tau.lo),
        g(b.tau.hi),
        g(b.theta.lo),
        g(b.theta.hi),
        c.kind().name().to_uppercase(),
        g(c.kp()),
        g(c.ki()),
        g(c.kd()),
        g(c.tf_s()),
        if v.nominal_stable {
            "stable"
        } else {
            "UNSTABLE"
        },
        a.peaks.disk.value,
        a.peaks.disk.omega_rad_s,
        v.disk.text(),
        a.peaks.cdt.value,
        a.peaks.cdt.omega_rad_s,
        v.cdt.text(),
        if intervals.is_empty() {
            "none".to_string()
        } else {
            intervals.join(" ")
        },
        a.omega_range_rad_s[0],
        a.omega_range_rad_s[1],
        members = f.members().len(),
    );
    write_out(out, &text)
}

/// Most frequencies `curves` computes (`--omega` list or `--omega-range`'s N).
pub const MAX_CURVE_POINTS: usize = 100_000;

/// Most points of each edge's polyline in `valueset --points`.
pub const MAX_POLYLINE_POINTS: usize = 10_000;

/// The options of `curves`.
#[derive(Debug, Clone, clap::Args)]
pub struct CurvesArgs {
    #[command(flatten)]
    pub family: FamilyArg,
    #[command(flatten)]
    pub design: DesignArgs<false>,
    /// Frequencies in rad/s, comma separated, in the order wanted (at most 100000).
    #[arg(
        long,
        value_delimiter = ',',
        allow_negative_numbers = true,
        value_parser = parse_omega,
        conflicts_with = "omega_range",
        required_unless_present = "omega_range"
    )]
    pub omega: Option<Vec<f64>>,
    /// MIN,MAX,N: N log-spaced frequencies from MIN to MAX rad/s (N in 1 ..= 100000). A
    /// frequency where a number of the curves is not finite is an error.
    #[arg(long, value_name = "MIN,MAX,N", value_parser = parse_omega_range)]
    pub omega_range: Option<OmegaGrid>,
    #[arg(long, value_enum, default_value_t = Format::Csv)]
    pub format: Format,
}

pub fn curves(args: &CurvesArgs, out: &mut dyn Write) -> Result<(), CliError> {
    let grid = match (&args.omega, &args.omega_range) {
        (Some(list), _) => {
            if list.len() > MAX_CURVE_POINTS {
                return Err(CliError::new(format!(
                    "--omega: {} frequencies, at most {MAX_CURVE_POINTS}",
                    list.len()
                )));
            }
            OmegaGrid::list(list.clone()).map_err(|e| CliError::new(format!("--omega: {e}")))?
        }
        (None, Some(grid)) => grid.clone(),
        (None, None) => {
            return Err(CliError::new(
                "give --omega W1,W2,... or --omega-range MIN,MAX,N",
            ));
        }
    };
    let (_, search) = super::load_search(&args.family)?;
    let controller = args.design.controller.resolve_for(search.plant())?;
    let curves = match &controller {
        Some(c) => Curves {
            lambda_s: f64::NAN,
            points: controller_curves(search.plant(), c, &grid),
        },
        None => {
            let lambda = args.design.lambda()?;
            super::design_at(&search, lambda)?;
            for &w in &grid.omega_rad_s {
                search
                    .check_omega(lambda, w)
                    .map_err(|e| CliError::new(format!("--omega: {e}")))?;
            }
            CurveCache::new(search.plant(), grid)?.curves(lambda)
        }
    };
    // Every number finite, or an error naming the frequency (e.g. 1/(lambda w) overflows
    // for a subnormal w): never a NaN or inf at exit 0.
    for p in &curves.points {
        let fields = [
            ("l", p.l_mult),
            ("T0", p.t0_abs),
            ("T0_l", p.t0_l),
            ("rho_c", p.rho_c),
            ("kN", p.k_n),
        ];
        if let Some((name, v)) = fields.iter().find(|(_, v)| !v.is_finite()) {
            return Err(CliError::new(format!(
                "--omega {:?} rad/s with {}: `{name}` = {v} is not finite at this frequency; \
                 choose frequencies where the loop's numbers are representable",
                p.omega_rad_s,
                design_flag(args.design.lambda, controller.as_ref())
            )));
        }
    }
    let text = match args.format {
        Format::Json => to_json_text(&curves.points),
        Format::Csv => return curves.write_csv(&mut *out).map_err(csv_write_error),
    };
    write_out(out, &text)
}

/// The options of `valueset`.
#[derive(Debug, Clone, clap::Args)]
pub struct ValuesetArgs {
    #[command(flatten)]
    pub family: FamilyArg,
    #[command(flatten)]
    pub design: DesignArgs<false>,
    /// Frequency w, rad/s.
    #[arg(long, allow_negative_numbers = true, value_parser = parse_omega)]
    pub omega: f64,
    /// Points of each edge's display polyline (2 ..= 10000).
    #[arg(long, default_value_t = 64, value_parser = parse_points)]
    pub points: usize,
    /// Print JSON (the edge images with their exact primitives and polylines, and every
    /// number of the summary); without it a three-line readable summary.
    #[arg(long)]
    pub json: bool,
}

pub fn valueset(args: &ValuesetArgs, out: &mut dyn Write) -> Result<(), CliError> {
    let omega = args.omega;
    let (_, search) = super::load_search(&args.family)?;
    let controller = args.design.controller.resolve_for(search.plant())?;
    let (fa, report) = match &controller {
        Some(c) => {
            let fa = LoopAnalysis::new(search.plant(), c, omega).as_frequency_analysis(f64::NAN);
            let report = ValueSetReport::of_controller(&fa, c, args.points);
            (fa, report)
        }
        None => {
            let lambda = args.design.lambda()?;
            let c = super::design_at(&search, lambda)?;
            search
                .check_omega(lambda, omega)
                .map_err(|e| CliError::new(format!("--omega: {e}")))?;
            let fa = FrequencyAnalysis::new(search.plant(), &c, omega);
            let report = ValueSetReport::new(&fa, args.points);
            (fa, report)
        }
    };
    let design = design_flag(args.design.lambda, controller.as_ref());
    if let Some(p) = fa.cpr.param_value.filter(|p| !p.is_finite()) {
        return Err(not_finite_valueset(omega, &design, "cpr.param_value", p));
    }
    // serde_json writes a NaN or inf as null: a null anywhere else than at the optional
    // edge labels and parameter value (None: no such edge) is a number that is not finite.
    let value = serde_json::to_value(&report).unwrap_or(serde_json::Value::Null);
    if let Some(path) = first_null(&value, "", &ValueSetReport::OPTIONAL_KEYS) {
        return Err(not_finite_valueset(omega, &design, &path, f64::NAN));
    }
    if args.json {
        return write_out(out, &to_json_text(&report));
    }
    // The readable summary (the numbers of the JSON, whose edges and polylines it leaves out).
    let l0 = fa.value_set.l0;
    let cpr_at = match (&report.cpr.edge, fa.cpr.param_value) {
        (Some(e), Some(p)) => format!(
            " on the {e} at {} = {p:.4}",
            fa.value_set.edges[fa.cpr.edge.unwrap_or(0)]
                .id
                .varying
                .name()
        ),
        _ => String::new(),
    };
    let text = format!(
        "Value set V(jw) at w = {omega} rad/s, {}: 12 edge images{}\n\
         L0 = {:.4} {:+.4}j, |T0| = {:.4}, l(w) = {:.4} (disk radius {:.4}{})\n\
         Critical line to -1: length |1 + L0| = {:.4}; rho_c = {:.4}{cpr_at}; k_N = {:.4}\n",
        match &controller {
            Some(c) => format!(
                "{} Kp = {}, Ki = {} 1/s, Kd = {} s, Tf = {} s",
                c.kind().name().to_uppercase(),
                c.kp(),
                c.ki(),
                c.kd(),
                c.tf_s()
            ),
            None => format!("lambda = {} s", args.design.lambda()?),
        },
        if report.wrapped {
            ", wrapped around the origin"
        } else {
            ""
        },
        l0.re,
        l0.im,
        fa.t0_abs,
        fa.l_mult,
        fa.disk.radius,
        report
            .disk
            .farthest_edge
            .as_ref()
            .map(|e| format!(", farthest point on the {e}"))
            .unwrap_or_default(),
        fa.critical_line.distance_to_critical,
        fa.cpr.rho_c,
        fa.cpr.k_n,
    );
    write_out(out, &text)
}

fn not_finite_valueset(omega: f64, design: &str, field: &str, v: f64) -> CliError {
    CliError::new(format!(
        "--omega {omega:?} rad/s with {design}: `{field}` = {v} is not finite at this \
         frequency; choose a frequency where the loop's numbers are representable"
    ))
}
