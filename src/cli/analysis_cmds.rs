//! `analyze`, `curves` and `valueset`, for the IMC-PD of `--lambda` or any `--controller`.

use super::{
    CliError, DesignArgs, FamilyArg, Format, csv_write_error, design_flag, parse_omega,
    parse_omega_range, parse_points, write_out,
};
use crate::cli::report::{AnalyzeReport, ValueSetReport, first_null, to_json_text};
use crate::cli::text::lambda_min_text;
use robust_servo_core::analysis::{Design, OmegaGrid, analyse};
use robust_servo_core::model::{Family, UncertainPlant, load_family, nominal_stability_limit};
use std::io::Write;

pub(super) fn load(family: &FamilyArg) -> Result<(Family, UncertainPlant), CliError> {
    let f = load_family(family.family.as_ref())?;
    let up = f.uncertain_plant();
    Ok((f, up))
}

/// The options of `analyze`: a family, lambda, `--json`.
pub type AnalyzeArgs = super::LambdaArgs;

pub fn analyze(args: &AnalyzeArgs, out: &mut dyn Write) -> Result<(), CliError> {
    let (f, search) = super::load_search(&args.family)?;
    let up = *search.plant();
    let design = super::design_of(&args.design, &search)?;
    let a = analyse(&search, &design)?;
    if args.json {
        return write_out(out, &to_json_text(&AnalyzeReport::new(&up, &a)));
    }
    let g = super::text::format_4;
    let (n, b, v) = (&up.nominal(), &up.param_box(), &a.verdicts);
    // The robust gain margin and intervals, for every design (the IMC-PD's: lambda /
    // lambda_min (CDT) along its line).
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
        .robust_gain_intervals
        .iter()
        .map(|(lo, hi)| format!("({}, {})", g(*lo), hi.map_or("inf".into(), g)))
        .collect();
    let gain_lines = format!(
        "Robust gain margin (gains times g): {margin}\n\
         Robustly stable gain factors g: {}\n",
        if intervals.is_empty() {
            "none".to_string()
        } else {
            intervals.join(" ")
        }
    );
    let nominal = if v.nominal_stable {
        "stable"
    } else {
        "UNSTABLE"
    };
    // The design's lines: the IMC-PD with its nominal limit and lambda_min per test, or the
    // controller.
    let (design_lines, disk_min, cdt_min) = match (&design, a.lambda_min) {
        (Design::ImcPd(c), Some(m)) => (
            format!(
                "IMC-PD at lambda = {} s (Eqs. 18-20): Kc = {}, Ti -> inf, Td = {} s\n\
                 Nominal stability limit: lambda > 2 theta0/pi = {} s -> nominal loop {nominal}\n",
                g(c.lambda_s()),
                g(c.kc()),
                g(c.td_s()),
                g(nominal_stability_limit(n)),
            ),
            format!("; lambda_min = {}", lambda_min_text(&m.disk)),
            format!("; lambda_min = {}", lambda_min_text(&m.cdt)),
        ),
        _ => (
            format!("Controller {}\nNominal loop: {nominal}\n", a.controller),
            String::new(),
            String::new(),
        ),
    };
    let text = format!(
        "Nominal plant (mean of {members} members, Eq. 6): K0 = {}, tau0 = {} s, theta0 = {} s\n\
         Uncertainty box (Eq. 11): K in [{}, {}], tau in [{}, {}] s, theta in [{}, {}] s\n\
         {design_lines}\
         Disk test (Eq. 21):  max |T0| l = {:.4} at w = {:.3} rad/s -> {}{disk_min}\n\
         CDT (Eq. 22):        max k_N    = {:.4} at w = {:.3} rad/s -> {}{cdt_min}\n\
         {gain_lines}\
         Frequencies examined: {:.3e} .. {:.3e} rad/s\n",
        g(n.k()),
        g(n.tau()),
        g(n.theta()),
        g(b.k().lo()),
        g(b.k().hi()),
        g(b.tau().lo()),
        g(b.tau().hi()),
        g(b.theta().lo()),
        g(b.theta().hi()),
        a.peaks.disk.value,
        a.peaks.disk.omega_rad_s,
        v.disk.text(),
        a.peaks.cdt.value,
        a.peaks.cdt.omega_rad_s,
        v.cdt.text(),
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
        allow_hyphen_values = true,
        value_parser = parse_omega,
        conflicts_with = "omega_range",
        required_unless_present = "omega_range"
    )]
    pub omega: Option<Vec<f64>>,
    /// MIN,MAX,N: N log-spaced frequencies from MIN to MAX rad/s (N in 1 ..= 100000). A
    /// frequency where a number of the curves is not finite is an error.
    #[arg(long, allow_hyphen_values = true, value_name = "MIN,MAX,N", value_parser = parse_omega_range)]
    pub omega_range: Option<OmegaGrid>,
    #[arg(long, value_enum, default_value_t = Format::Csv)]
    pub format: Format,
}

pub fn curves(args: &CurvesArgs, out: &mut dyn Write) -> Result<(), CliError> {
    let grid = match (&args.omega, &args.omega_range) {
        (Some(list), _) => {
            if list.len() > MAX_CURVE_POINTS {
                return Err(CliError::flag(
                    "--omega",
                    CliError::TooManyFrequencies {
                        count: list.len(),
                        max: MAX_CURVE_POINTS,
                    },
                ));
            }
            OmegaGrid::list(list.clone()).map_err(|e| CliError::flag("--omega", e))?
        }
        (None, Some(grid)) => grid.clone(),
        (None, None) => {
            return Err(CliError::NoFrequencies);
        }
    };
    let (_, search) = super::load_search(&args.family)?;
    let design = super::design_of(&args.design, &search)?;
    let curves = design
        .curves(&search, &grid)
        .map_err(|e| CliError::flag("--omega", e))?;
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
            return Err(CliError::NotFiniteAt {
                flag: "--omega",
                value: p.omega_rad_s,
                design: design_flag(&design),
                field: name.to_string(),
                number: *v,
            });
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
    #[arg(long, allow_hyphen_values = true, value_parser = parse_omega)]
    pub omega: f64,
    /// Points of each edge's display polyline (2 ..= 10000).
    #[arg(long, allow_hyphen_values = true, default_value_t = 64, value_parser = parse_points)]
    pub points: usize,
    /// Print JSON (the edge images with their exact primitives and polylines, and every
    /// number of the summary); without it a three-line readable summary.
    #[arg(long)]
    pub json: bool,
}

pub fn valueset(args: &ValuesetArgs, out: &mut dyn Write) -> Result<(), CliError> {
    let omega = args.omega;
    let (_, search) = super::load_search(&args.family)?;
    let design = super::design_of(&args.design, &search)?;
    let omega = design
        .check_omega(&search, omega)
        .map_err(|e| CliError::flag("--omega", e))?;
    let fa = design.at(search.plant(), omega);
    let report = ValueSetReport::new(&design, &fa, args.points);
    let design_text = design_flag(&design);
    if let Some(p) = fa.cpr.param_value.filter(|p| !p.is_finite()) {
        return Err(not_finite_valueset(
            omega,
            &design_text,
            "cpr.param_value",
            p,
        ));
    }
    // serde_json writes a NaN or inf as null: a null anywhere else than at the optional
    // edge labels and parameter value (None: no such edge) is a number that is not finite.
    let value = serde_json::to_value(&report).unwrap_or(serde_json::Value::Null);
    if let Some(path) = first_null(&value, "", &ValueSetReport::OPTIONAL_KEYS) {
        return Err(not_finite_valueset(omega, &design_text, &path, f64::NAN));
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
        match &design {
            Design::Free(c) => c.to_string(),
            Design::ImcPd(c) => format!("lambda = {} s", c.lambda_s()),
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
    CliError::NotFiniteAt {
        flag: "--omega",
        value: omega,
        design: design.to_string(),
        field: field.to_string(),
        number: v,
    }
}
