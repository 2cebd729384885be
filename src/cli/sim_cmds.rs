//! `simulate`, `identify`, `campaign` and `servo-limit`.

use super::{
    CliError, DesignArgs, FamilyArg, Format, csv_write_error, design_flag, parse_duration,
    parse_step, write_out,
};
use crate::cli::report::{
    CampaignReport, ControllerGainsReport, ControllerReport, IdentifyReport, LoopModel, PerTest,
    RefusedReport, ServoLimitReport, ServoLimitRowReport, SimulateReport, SimulatedController,
    to_json_text,
};
use robust_servo_core::analysis::LambdaMin;
use robust_servo_core::analysis::design::RobustnessTest;
use robust_servo_core::ident::{self, Record};
use robust_servo_core::model::{ImcPd, load_family};
use robust_servo_core::sim::{self, ServoParams, StepResponse};
use std::io::Write;
use std::path::PathBuf;

/// Which loop `simulate` runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SimModel {
    /// The nonlinear servo under the digital controller (the filtered IMC-PD or --controller).
    Nonlinear,
    /// The exact nominal loop L0 = e^{-theta0 s}/(lambda s) (T0), or the nominal plant under
    /// the continuous --controller.
    Linear,
}

/// A simulator's error as the CLI reports it: a duration too long for the plant's time
/// scales names `--duration`.
impl From<sim::SimError> for CliError {
    fn from(e: sim::SimError) -> Self {
        match e {
            sim::SimError::TooManySteps { .. } => Self::flag("--duration", Self::Sim(e)),
            _ => Self::Sim(e),
        }
    }
}

impl From<SimModel> for LoopModel {
    fn from(m: SimModel) -> Self {
        match m {
            SimModel::Nonlinear => LoopModel::Nonlinear,
            SimModel::Linear => LoopModel::Linear,
        }
    }
}

/// The options of `simulate`.
#[derive(Debug, Clone, clap::Args)]
pub struct SimulateArgs {
    #[command(flatten)]
    pub family: FamilyArg,
    #[command(flatten)]
    pub design: DesignArgs<false>,
    /// Set-point step amplitude, rev (nonzero, within [-1, 1]).
    #[arg(long, allow_hyphen_values = true, value_parser = parse_step)]
    pub step: f64,
    /// nonlinear: the servo model under the digital controller (the filtered IMC-PD, or the
    /// --controller as the rig runs it); linear: the exact nominal loop
    /// L0 = e^{-theta0 s}/(lambda s), or the nominal plant under the continuous --controller.
    #[arg(long, value_enum, default_value_t = SimModel::Nonlinear)]
    pub model: SimModel,
    /// Simulated time, seconds, in (0, 3600]: at most 428572 samples at T = 0.0084 s. The
    /// linear loop's work is bounded whatever theta0 is (theta0 = 0 included).
    #[arg(long, default_value_t = 3.0, allow_hyphen_values = true, value_parser = parse_duration)]
    pub duration: f64,
    #[arg(long, value_enum, default_value_t = Format::Csv)]
    pub format: Format,
    /// Seed of the measurement noise.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

pub fn simulate(args: &SimulateArgs, out: &mut dyn Write) -> Result<(), CliError> {
    let SimulateArgs {
        ref family,
        ref design,
        step,
        model,
        duration,
        format,
        seed,
    } = *args;
    let f = load_family(family.family.as_ref())?;
    let nominal = f.nominal();
    let servo = ServoParams::default();
    let (resp, report, tf_s) = match design.controller.resolve_for(&f.uncertain_plant())? {
        Some(c) => {
            let resp = match model {
                SimModel::Nonlinear => {
                    sim::simulate_step_nonlinear_controller(&servo, &c, step, duration, seed)
                }
                SimModel::Linear => sim::simulate_step_linear_controller(
                    &nominal,
                    &c,
                    step,
                    duration,
                    sim::Integration::Accurate,
                ),
            }
            .map_err(|e| {
                CliError::design(
                    design_flag(&robust_servo_core::analysis::Design::Free(c)),
                    e,
                )
            })?;
            if !response_finite(&resp) {
                return Err(CliError::design(
                    design_flag(&robust_servo_core::analysis::Design::Free(c)),
                    CliError::StepNotFinite {
                        why: Some(super::Divergence::Loop),
                    },
                ));
            }
            let tf_s = match model {
                SimModel::Nonlinear => {
                    sim::SampledController::rig(&c, &servo).derivative_filter_s()
                }
                SimModel::Linear => c.tf_s(),
            };
            (
                resp,
                SimulatedController::Gains(ControllerGainsReport::from(&c)),
                tf_s,
            )
        }
        None => {
            let lambda = design.lambda()?;
            let c = ImcPd::design(&nominal, lambda)?;
            let resp = match model {
                SimModel::Nonlinear => {
                    sim::simulate_step_nonlinear(&servo, &c, step, duration, seed)?
                }
                SimModel::Linear => sim::simulate_step_linear(&nominal, &c, step, duration)?,
            };
            check_response_finite(&resp, lambda, &nominal)?;
            // The exact nominal loop T0 is the unfiltered IMC-PD's.
            let tf_s = match model {
                SimModel::Nonlinear => {
                    sim::SampledController::imc_pd(&c, servo.derivative_filter_ratio)
                        .derivative_filter_s()
                }
                SimModel::Linear => 0.0,
            };
            (
                resp,
                SimulatedController::Imc(ControllerReport::from(&c)),
                tf_s,
            )
        }
    };
    let text = match format {
        Format::Csv => {
            return resp.signals.write_csv(&mut *out).map_err(csv_write_error);
        }
        Format::Json => to_json_text(&SimulateReport::new(
            model.into(),
            report,
            tf_s,
            step,
            &resp,
        )),
    };
    write_out(out, &text)
}

/// Every number `simulate` prints is finite (y, u, the normalised response, the metrics).
fn response_finite(resp: &StepResponse) -> bool {
    let m = &resp.metrics;
    let scalars = [
        m.overshoot_pct,
        m.steady_state_error_rev,
        m.final_value_rev,
        m.final_fraction,
        m.rise_time_s.unwrap_or(0.0),
        m.settling_time_s.unwrap_or(0.0),
    ];
    resp.signals
        .y_rev
        .iter()
        .chain(&resp.signals.u)
        .chain(&resp.signals.t_s)
        .chain(&resp.normalised())
        .chain(&scalars)
        .all(|v| v.is_finite())
}

/// Every number `simulate` prints finite, or an error naming --lambda: never a NaN, inf or
/// null at exit 0.
fn check_response_finite(
    resp: &StepResponse,
    lambda: f64,
    nominal: &robust_servo_core::model::PlantParams,
) -> Result<(), CliError> {
    if response_finite(resp) {
        return Ok(());
    }
    let limit = robust_servo_core::model::nominal_stability_limit(nominal);
    let why = (lambda <= limit).then_some(super::Divergence::BelowNominalLimit { limit_s: limit });
    Err(CliError::design(
        format!("--lambda {lambda} s"),
        CliError::StepNotFinite { why },
    ))
}

/// The options of `identify`.
#[derive(Debug, Clone, clap::Args)]
pub struct IdentifyArgs {
    /// The record, CSV with the header t,r,u,y.
    pub file: PathBuf,
    /// Print JSON instead of a table.
    #[arg(long, conflicts_with = "family_csv")]
    pub json: bool,
    /// Print the used experiments as a family CSV (label,amplitude_rev,K,tau,theta), the
    /// format that --family reads: one member per experiment.
    #[arg(long)]
    pub family_csv: bool,
    /// Use the fits that end on a bound of the fit's box (theta -> 0 included) or leave a
    /// residual far above the record's noise; each is marked as accepted by this flag.
    #[arg(long)]
    pub accept_poor_fits: bool,
}

/// `identify`: the table, `--json`, or `--family-csv` (the used experiments as a family).
pub fn identify(args: &IdentifyArgs, out: &mut dyn Write) -> Result<(), CliError> {
    let record = Record::from_csv_path(&args.file)?;
    let options = if args.accept_poor_fits {
        ident::IdentifyOptions::ACCEPT_POOR_FITS
    } else {
        ident::IdentifyOptions::default()
    };
    let id = match ident::identify_with(&record, &options) {
        Ok(id) => id,
        Err(e @ ident::IdentError::NoUsableExperiments { .. }) => {
            return Err(refused(&record, &e, args.json, out));
        }
        Err(e) => return Err(e.into()),
    };
    if args.family_csv {
        return id.family()?.write_csv(&mut *out).map_err(csv_write_error);
    }
    if args.json {
        return write_out(out, &to_json_text(&IdentifyReport::from(&id)));
    }
    let mut s = format!(
        "{} experiments in {} (T = {:.6} s), {} used; noise {:.2e} rev, set-point threshold {:.2e} rev\n\
         {:>3} {:>8} {:>8} {:>8} {:>18} {:>18} {:>18} {:>9} {:>6}  verdict\n",
        id.experiments.len(),
        record.source,
        id.sample_period_s,
        id.used,
        id.noise.sigma_rev,
        id.noise.threshold_rev,
        "#",
        "from_rev",
        "to_rev",
        "from_s",
        "K +- se",
        "tau_s +- se",
        "theta_s +- se",
        "rms_rev",
        "/noise",
    );
    let pm = |v: f64, se: Option<f64>| match se {
        Some(se) => format!("{v:.4} +- {se:.4}"),
        None => format!("{v:.4} +- ?"),
    };
    for (i, e) in id.experiments.iter().enumerate() {
        let se = e.std_error;
        s.push_str(&format!(
            "{:>3} {:>8.4} {:>8.4} {:>8.3} {:>18} {:>18} {:>18} {:>9.2e} {:>6.1}  {}\n",
            i + 1,
            e.from_rev,
            e.to_rev,
            e.from_s,
            pm(e.params.k(), se.map(|x| x.k)),
            pm(e.params.tau(), se.map(|x| x.tau_s)),
            pm(e.params.theta(), se.map(|x| x.theta_s)),
            e.rms_rev,
            e.rms_to_noise,
            if e.used && !e.accepted.is_empty() {
                format!(
                    "used ({}), accepted by --accept-poor-fits: {}",
                    e.termination,
                    e.accepted_text()
                )
            } else if e.used {
                format!("used ({})", e.termination)
            } else {
                format!("not used: {}", e.reason_text())
            }
        ));
    }
    let se = id.mean_std_error;
    s.push_str(&format!(
        "{:>3} {:>8} {:>8} {:>8} {:>18} {:>18} {:>18}  mean of {} used\n",
        "",
        "mean",
        "",
        "",
        pm(id.mean.k(), Some(se.k)),
        pm(id.mean.tau(), Some(se.tau_s)),
        pm(id.mean.theta(), Some(se.theta_s)),
        id.used
    ));
    write_out(out, &s)
}

/// The error of a record without a usable experiment: the summary of
/// [`ident::refusal_summary`] (counts by reason, the first experiments); with `--json` the
/// report of every experiment is written to `out` first.
fn refused(record: &Record, e: &ident::IdentError, json: bool, out: &mut dyn Write) -> CliError {
    let ident::IdentError::NoUsableExperiments { experiments, .. } = e else {
        return CliError::Ident(e.clone());
    };
    let mut summary = String::new();
    if experiments
        .iter()
        .any(|x| x.reasons.iter().any(ident::Unusable::is_poor_fit))
    {
        summary.push_str(
            "\n  (--accept-poor-fits uses the fits at a bound or far above the noise, marked as such)",
        );
    }
    if json {
        let report = RefusedReport::new(
            format!("{e}{summary}"),
            experiments,
            &ident::estimate_noise(record),
            record.sample_period_s(),
        );
        if let Err(w) = write_out(out, &to_json_text(&report)) {
            return w;
        }
    } else if experiments.len() > ident::REFUSAL_LISTED {
        summary.push_str("\n  (--json lists every experiment)");
    }
    CliError::Refused {
        error: e.clone(),
        summary,
    }
}

/// The options of `campaign`.
#[derive(Debug, Clone, clap::Args)]
pub struct CampaignArgs {
    /// Print JSON.
    #[arg(long, conflicts_with = "csv")]
    pub json: bool,
    /// Print the members in the family CSV format that --family reads.
    #[arg(long)]
    pub csv: bool,
    /// Seed of the measurement noise.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Print the campaign's family beside Table 2 (relative differences, RMS errors, box
    /// widths, lambda_min of both families); with --json as JSON.
    #[arg(long, conflicts_with = "csv")]
    pub compare: bool,
}

pub fn campaign(args: &CampaignArgs, out: &mut dyn Write) -> Result<(), CliError> {
    let res = ident::run_campaign(&ServoParams::default(), args.seed)?;
    if args.csv {
        return res.family.write_csv(&mut *out).map_err(csv_write_error);
    }
    if args.compare {
        let report = ident::CalibrationReport::against_table2(&res)?;
        if args.json {
            return write_out(out, &to_json_text(&report));
        }
        let mut s = String::from("The simulated campaign's family beside Table 2\n");
        s.push_str(&super::text::calibration_table(&report));
        return write_out(out, &s);
    }
    if args.json {
        return write_out(out, &to_json_text(&CampaignReport::from(&res)));
    }
    let mut s = String::from("Identification campaign on the simulated servo (Table 2 analogue)\n");
    s.push_str(&format!(
        "{:>10} {:>8} {:>8} {:>8} {:>12}\n",
        "amplitude", "K", "tau_s", "theta_s", "experiments"
    ));
    for m in &res.members {
        s.push_str(&format!(
            "{:>10} {:>8.4} {:>8.4} {:>8.4} {:>12}\n",
            m.label,
            m.params.k(),
            m.params.tau(),
            m.params.theta(),
            m.identification.experiments.len()
        ));
    }
    let n = &res.nominal;
    let b = &res.param_box;
    s.push_str(&format!(
        "Nominal (mean, Eq. 6): K0 = {:.4}, tau0 = {:.4} s, theta0 = {:.4} s\n\
         Box (Eq. 11): K in [{:.4}, {:.4}], tau in [{:.4}, {:.4}] s, theta in [{:.4}, {:.4}] s\n",
        n.k(),
        n.tau(),
        n.theta(),
        b.k().lo(),
        b.k().hi(),
        b.tau().lo(),
        b.tau().hi(),
        b.theta().lo(),
        b.theta().hi()
    ));
    write_out(out, &s)
}

/// The options of `servo-limit`.
#[derive(Debug, Clone, clap::Args)]
pub struct ServoLimitArgs {
    #[command(flatten)]
    pub family: FamilyArg,
    /// Step amplitudes, rev (each nonzero, within [-1, 1]); default 1/4, 1/2 and 1 rev
    /// (Fig. 7).
    #[arg(long = "step", allow_hyphen_values = true, value_parser = parse_step)]
    pub steps: Vec<f64>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// `servo-limit`: the smallest lambda at which the servo's step still settles, per amplitude
/// (`sim::limit`), beside the family's lambda_min.
pub fn servo_limit(args: &ServoLimitArgs, out: &mut dyn Write) -> Result<(), CliError> {
    let (_, search) = super::load_search(&args.family)?;
    let nominal = search.plant().nominal();
    let servo = ServoParams::default();
    let options = sim::LambdaLimitOptions::default();
    let steps: Vec<f64> = if args.steps.is_empty() {
        sim::limit::FIG7_AMPLITUDES_REV.to_vec()
    } else {
        args.steps.clone()
    };
    let rows = sim::limit::servo_limit_table(&servo, &nominal, &steps, &options)?;
    let lambda_min = PerTest {
        disk: search.lambda_min(RobustnessTest::Disk),
        cdt: search.lambda_min(RobustnessTest::Cdt),
    };
    let small_signal = servo.small_signal_plant()?;
    let report = ServoLimitReport {
        nominal,
        lambda_min_s: lambda_min.map(LambdaMin::lambda_s),
        lambda_min_reason: lambda_min.map(LambdaMin::reason),
        nominal_limit_s: robust_servo_core::model::nominal_stability_limit(&nominal),
        small_signal,
        small_signal_limit_s: sim::limit::linear_lambda_limit(&small_signal, &nominal)?,
        rows: rows.iter().map(ServoLimitRowReport::from).collect(),
        options,
    };
    if args.json {
        return write_out(out, &to_json_text(&report));
    }
    let opt = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.4}"));
    let mut s = format!(
        "The servo's own lambda limit (the step settles: within {:.0} % of |A| over the last {} s of {} s)\n\
         {:>10} {:>16} {:>14} {:>12}\n",
        100.0 * options.band_fraction,
        options.window_s,
        options.duration_s,
        "step_rev",
        "lambda_limit_s",
        "fails_at_s",
        "failure"
    );
    for r in &report.rows {
        s.push_str(&format!(
            "{:>10.4} {:>16} {:>14} {:>12}\n",
            r.amplitude_rev,
            match r.outcome {
                "below_scan" => format!("< {}", options.lambda_lo_s),
                _ => opt(r.lambda_limit_s),
            },
            opt(r.fails_at_s),
            r.failure.unwrap_or("-")
        ));
    }
    s.push_str(&format!(
        "Family: lambda_min disk {}; CDT {}; nominal loop stable above {:.4} s\n\
         Small-signal servo K = {:.4}, tau = {:.4} s, theta = {:.4} s: linear limit {} s\n",
        super::text::lambda_min_text(&lambda_min.disk),
        super::text::lambda_min_text(&lambda_min.cdt),
        report.nominal_limit_s,
        small_signal.k(),
        small_signal.tau(),
        small_signal.theta(),
        super::text::format_4(report.small_signal_limit_s)
    ));
    write_out(out, &s)
}
