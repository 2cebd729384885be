//! `region`: the region of robust controllers in the PD, PI or PID (fixed Ki) plane, as JSON
//! (every ray's intervals and boundary points, the IMC-PD line) or CSV (the boundary polylines).

use super::{
    CliError, ControllerChoice, FamilyArg, csv_write_error, parse_controller_gain, parse_filter,
    write_out,
};
use crate::cli::report::to_json_text;
use robust_servo_core::analysis::region::{MAX_RAYS, MIN_RAYS};
use robust_servo_core::analysis::{GainInterval, Plane, Region, region};
use robust_servo_core::cancel::CancelToken;
use robust_servo_core::model::ControllerKind;
use serde::Serialize;
use std::io::Write;

/// The options of `region`.
#[derive(Debug, Clone, clap::Args)]
pub struct RegionArgs {
    #[command(flatten)]
    pub family: FamilyArg,
    /// The plane: pd (Kp, Kd), pi (Kp, Ki) or pid ((Kp, Kd) at the fixed --ki).
    #[arg(long, value_enum)]
    pub controller: ControllerChoice,
    /// The fixed integral gain Ki (1/s) of the pid plane.
    #[arg(long, allow_hyphen_values = true, value_parser = parse_controller_gain)]
    pub ki: Option<f64>,
    /// Derivative filter time constant Tf, s, of the pd and pid planes (default 0).
    #[arg(long, allow_hyphen_values = true, value_parser = parse_filter)]
    pub tf: Option<f64>,
    /// Number of rays from the plane's origin, spread evenly in angle.
    #[arg(long, allow_hyphen_values = true, default_value_t = 128, value_parser = parse_rays)]
    pub rays: usize,
    /// Print JSON: every ray's direction, intervals and boundary points, and the IMC-PD line.
    #[arg(long, conflicts_with = "csv")]
    pub json: bool,
    /// Print the boundary polylines as CSV: set,polyline,x,y (x, y: the plane's axes).
    #[arg(long)]
    pub csv: bool,
}

/// `--rays`: an integer within MIN_RAYS ..= MAX_RAYS.
pub fn parse_rays(text: &str) -> Result<usize, String> {
    let n: usize = text
        .parse()
        .map_err(|_| format!("`{text}` is not a whole number"))?;
    if (MIN_RAYS..=MAX_RAYS).contains(&n) {
        Ok(n)
    } else {
        Err(format!("{n} must be within {MIN_RAYS} ..= {MAX_RAYS}"))
    }
}

impl RegionArgs {
    /// The plane, each refusal naming its flag.
    pub fn plane(&self) -> Result<Plane, CliError> {
        let tf = self.tf.unwrap_or(0.0);
        match self.controller {
            ControllerChoice::Pd | ControllerChoice::Pi if self.ki.is_some() => {
                Err(CliError::KiOffThePidPlane)
            }
            ControllerChoice::Pi if tf != 0.0 => {
                Err(CliError::flag("--tf", CliError::NoDerivativeTerm))
            }
            ControllerChoice::Pd => Ok(Plane::pd(tf)),
            ControllerChoice::Pi => Ok(Plane::pi()),
            ControllerChoice::Pid => match self.ki {
                Some(ki) => Ok(Plane::pid(ki, tf)),
                None => Err(CliError::PidPlaneNeedsKi),
            },
        }
    }
}

/// One interval [lo, hi] of gains (hi null: unbounded).
type Pair = (f64, Option<f64>);

fn pairs(intervals: &[GainInterval]) -> Vec<Pair> {
    intervals.iter().map(|i| (i.lo, i.hi)).collect()
}

#[derive(Serialize)]
struct PlaneReport {
    kind: &'static str,
    axes: [&'static str; 2],
    #[serde(rename = "Ki")]
    ki: Option<f64>,
    #[serde(rename = "Tf")]
    tf_s: f64,
}

#[derive(Serialize)]
struct RayReport {
    direction: [f64; 2],
    box_intervals: Vec<Pair>,
    nominal_intervals: Vec<Pair>,
    disk_intervals: Vec<Pair>,
    boundary: Vec<[f64; 2]>,
}

#[derive(Serialize)]
struct TickReport {
    lambda_s: f64,
    point: [f64; 2],
}

#[derive(Serialize)]
struct ImcReport {
    direction: [f64; 2],
    ticks: Vec<TickReport>,
    lambda_min_cdt: Option<TickReport>,
    lambda_min_disk: Option<TickReport>,
}

#[derive(Serialize)]
struct RegionReport {
    plane: PlaneReport,
    rays: Vec<RayReport>,
    imc_line: Option<ImcReport>,
}

fn report(r: &Region) -> RegionReport {
    let plane = &r.plane;
    let kind = plane.kind.name();
    let ki = (plane.kind == ControllerKind::Pid).then_some(plane.ki);
    let tick = |l: Option<f64>, p: Option<[f64; 2]>| match (l, p) {
        (Some(lambda_s), Some(point)) => Some(TickReport { lambda_s, point }),
        _ => None,
    };
    RegionReport {
        plane: PlaneReport {
            kind,
            axes: plane.axes(),
            ki,
            tf_s: plane.tf_s,
        },
        rays: r
            .rays
            .iter()
            .map(|ray| RayReport {
                direction: ray.direction,
                box_intervals: pairs(&ray.box_intervals),
                nominal_intervals: pairs(&ray.nominal_intervals),
                disk_intervals: pairs(&ray.disk_intervals),
                boundary: ray.boundary.clone(),
            })
            .collect(),
        imc_line: r.imc_line.as_ref().map(|l| ImcReport {
            direction: l.direction,
            ticks: l
                .ticks
                .iter()
                .map(|&(lambda_s, point)| TickReport { lambda_s, point })
                .collect(),
            lambda_min_cdt: tick(l.lambda_min_cdt_s, l.lambda_min_cdt),
            lambda_min_disk: tick(l.lambda_min_disk_s, l.lambda_min_disk),
        }),
    }
}

/// The CSV of the boundary polylines: set,polyline,x,y with x, y named by the plane's axes.
fn write_csv(r: &Region, out: &mut dyn Write) -> Result<(), CliError> {
    let mut w = csv::Writer::from_writer(out);
    let [x, y] = r.plane.axes();
    w.write_record(["set", "polyline", x, y])
        .map_err(csv_write_error)?;
    for (i, line) in r.boundary_polylines().iter().enumerate() {
        for p in &line.points {
            w.write_record([
                line.set.name().to_string(),
                i.to_string(),
                p[0].to_string(),
                p[1].to_string(),
            ])
            .map_err(csv_write_error)?;
        }
    }
    w.flush().map_err(CliError::Output)?;
    Ok(())
}

pub fn region_cmd(args: &RegionArgs, out: &mut dyn Write) -> Result<(), CliError> {
    let plane = args.plane()?;
    let (_, search) = super::load_search(&args.family)?;
    let r = region(search.plant(), &plane, args.rays, &CancelToken::new())?;
    if args.json {
        return write_out(out, &to_json_text(&report(&r)));
    }
    if args.csv {
        return write_csv(&r, out);
    }
    let g = super::text::format_4;
    let [x, y] = plane.axes();
    let robust = r
        .rays
        .iter()
        .filter(|r| !r.box_intervals.is_empty())
        .count();
    let disk = r
        .rays
        .iter()
        .filter(|r| !r.disk_intervals.is_empty())
        .count();
    let mut text = format!(
        "Plane ({x}, {y}){}, Tf = {} s: {} rays; the box is robustly stable along {robust} of \
         them, the disk test along {disk}\n",
        match plane.kind {
            ControllerKind::Pid => format!(" at Ki = {}", g(plane.ki)),
            _ => String::new(),
        },
        g(plane.tf_s),
        r.rays.len(),
    );
    if let Some(l) = &r.imc_line {
        for (name, lambda, p) in [
            ("CDT", l.lambda_min_cdt_s, l.lambda_min_cdt),
            ("disk", l.lambda_min_disk_s, l.lambda_min_disk),
        ] {
            if let (Some(lambda), Some(p)) = (lambda, p) {
                text.push_str(&format!(
                    "IMC-PD line leaves the {name} region at lambda_min = {} s: ({x}, {y}) = ({}, {})\n",
                    g(lambda),
                    g(p[0]),
                    g(p[1])
                ));
            }
        }
    }
    text.push_str("(--json for every ray, --csv for the boundary polylines)\n");
    write_out(out, &text)
}
