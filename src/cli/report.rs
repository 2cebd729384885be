//! The JSON the CLI prints, as `Serialize` structs: the output contract of README.md's
//! command-line section in one place. Each report is built from the library's results
//! (`analysis`, `sim`, `ident`) and serialised with serde_json; the key names here are the
//! documented ones (`K`, `Kc`, `L0`, `kN`, ...), not the Rust field names.
//!
//! A number that is not finite would be written as `null` by serde_json; the CLI refuses such
//! output where it can arise ([`first_null`]), so that the only `null`s are optional values.

use num_complex::Complex64;
use robust_servo_core::analysis::design::{LambdaMin, Peaks};
use robust_servo_core::analysis::valueset::Bound;
use robust_servo_core::analysis::{
    Analysis, Design, FrequencyAnalysis, PrimitiveKind, RobustGainMargin, Shape, Verdict,
};
use robust_servo_core::ident::fit::AtBound;
use robust_servo_core::ident::{
    CampaignResult, ExperimentFit, Identification, InitialOutput, ParamStdError,
};
use robust_servo_core::model::{
    Controller, ControllerKind, ImcPd, Param, ParamBox, PlantParams, UncertainPlant,
    nominal_stability_limit,
};
use robust_servo_core::sim::{StepMetrics, StepResponse};
use serde::Serialize;

/// One value for each robustness test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PerTest<T> {
    pub disk: T,
    pub cdt: T,
}

impl<T> PerTest<T> {
    /// The same function of both tests' values.
    pub fn map<U>(&self, f: impl Fn(&T) -> U) -> PerTest<U> {
        PerTest {
            disk: f(&self.disk),
            cdt: f(&self.cdt),
        }
    }
}

/// The uncertainty box, `[lo, hi]` for each parameter.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BoxReport {
    #[serde(rename = "K")]
    pub k: [f64; 2],
    pub tau: [f64; 2],
    pub theta: [f64; 2],
}

impl From<&ParamBox> for BoxReport {
    fn from(b: &ParamBox) -> Self {
        Self {
            k: b.k().bounds(),
            tau: b.tau().bounds(),
            theta: b.theta().bounds(),
        }
    }
}

/// The IMC-PD: lambda (s), Kc, Td (s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ControllerReport {
    pub lambda: f64,
    #[serde(rename = "Kc")]
    pub kc: f64,
    #[serde(rename = "Td")]
    pub td: f64,
}

impl From<&ImcPd> for ControllerReport {
    fn from(c: &ImcPd) -> Self {
        Self {
            lambda: c.lambda_s(),
            kc: c.kc(),
            td: c.td_s(),
        }
    }
}

/// The design of a report: the IMC-PD {lambda, Kc, Td} or a controller {kind, Kp, Ki, Kd, Tf}.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(untagged)]
pub enum DesignReport {
    ImcPd(ControllerReport),
    Free(ControllerGainsReport),
}

/// A report's design keys: `lambda` of the IMC-PD, or the controller's kind and gains.
fn design_keys(design: &Design) -> (Option<f64>, Option<ControllerGainsReport>) {
    match design {
        Design::ImcPd(c) => (Some(c.lambda_s()), None),
        Design::Free(c) => (None, Some(ControllerGainsReport::from(c))),
    }
}

impl From<&Design> for DesignReport {
    fn from(d: &Design) -> Self {
        match d {
            Design::ImcPd(c) => Self::ImcPd(ControllerReport::from(c)),
            Design::Free(c) => Self::Free(ControllerGainsReport::from(c)),
        }
    }
}

/// `analyze --json`: the nominal, the box, the design, the verdicts, the peaks, the robust gain
/// margin and intervals; for the IMC-PD of `--lambda` also its nominal stability limit and
/// lambda_min of both tests (absent under `--controller`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AnalyzeReport {
    pub nominal: PlantParams,
    #[serde(rename = "box")]
    pub param_box: BoxReport,
    pub controller: DesignReport,
    /// 2 theta0 / pi, s (the IMC-PD's nominal loop is stable above it).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub nominal_stability_limit: Option<f64>,
    pub nominal_stable: bool,
    pub robust: PerTest<bool>,
    pub verdict: PerTest<Verdict>,
    /// The smallest robust lambda of each test (None where no lambda passes).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lambda_min: Option<PerTest<Option<f64>>>,
    /// The frequency of the peak that sets it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lambda_min_omega: Option<PerTest<Option<f64>>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lambda_min_reason: Option<PerTest<Option<String>>>,
    pub peaks: Peaks,
    pub omega_range_rad_s: [f64; 2],
    /// The factor the design's gains may be multiplied by before a member becomes unstable.
    pub robust_gain_margin: GainMarginReport,
    /// The robustly stable gain factors g, ascending, as [lo, hi] (hi null: unbounded).
    pub robust_gain_intervals: Vec<(f64, Option<f64>)>,
}

/// A robust gain margin: its value (null: infinite) and the member and frequency that set it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GainMarginReport {
    /// The factor (null: infinite).
    pub value: Option<f64>,
    pub omega_rad_s: Option<f64>,
    pub plant: Option<PlantParams>,
    /// Why it is not an ordinary factor > 1 set by its member (absent where it is one).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

impl From<&RobustGainMargin> for GainMarginReport {
    fn from(m: &RobustGainMargin) -> Self {
        Self {
            value: m.value,
            omega_rad_s: m.omega_rad_s,
            plant: m.plant,
            reason: m.reason().map(|r| r.to_string()),
        }
    }
}

/// A controller's kind and gains.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ControllerGainsReport {
    pub kind: ControllerKind,
    #[serde(rename = "Kp")]
    pub kp: f64,
    #[serde(rename = "Ki")]
    pub ki: f64,
    #[serde(rename = "Kd")]
    pub kd: f64,
    #[serde(rename = "Tf")]
    pub tf: f64,
}

impl From<&Controller> for ControllerGainsReport {
    fn from(c: &Controller) -> Self {
        Self {
            kind: c.kind(),
            kp: c.kp(),
            ki: c.ki(),
            kd: c.kd(),
            tf: c.tf_s(),
        }
    }
}

impl AnalyzeReport {
    /// The report of the analysis `a` of a design on `plant`.
    pub fn new(plant: &UncertainPlant, a: &Analysis) -> Self {
        let v = &a.verdicts;
        let imc = matches!(a.design, Design::ImcPd(_));
        let lambda_min = a.lambda_min.filter(|_| imc).map(|m| PerTest {
            disk: m.disk,
            cdt: m.cdt,
        });
        Self {
            nominal: plant.nominal(),
            param_box: BoxReport::from(&plant.param_box()),
            controller: DesignReport::from(&a.design),
            nominal_stability_limit: imc.then(|| nominal_stability_limit(&plant.nominal())),
            nominal_stable: v.nominal_stable,
            robust: PerTest {
                disk: v.disk.is_robust(),
                cdt: v.cdt.is_robust(),
            },
            verdict: PerTest {
                disk: v.disk,
                cdt: v.cdt,
            },
            lambda_min: lambda_min.map(|m| m.map(LambdaMin::lambda_s)),
            lambda_min_omega: lambda_min.map(|m| m.map(LambdaMin::omega_rad_s)),
            lambda_min_reason: lambda_min.map(|m| m.map(LambdaMin::reason)),
            peaks: a.peaks,
            omega_range_rad_s: a.omega_range_rad_s,
            robust_gain_margin: GainMarginReport::from(&a.robust_gain_margin),
            robust_gain_intervals: a.robust_gain_intervals.clone(),
        }
    }
}

/// A bound an edge's fixed parameter sits at.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FixedBound {
    pub param: Param,
    pub bound: Bound,
}

/// One of the 12 edge images of `valueset --json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EdgeReport {
    /// E.g. `K-edge (tau+, theta-)`.
    pub label: String,
    pub varying: Param,
    pub fixed: [FixedBound; 2],
    pub kind: PrimitiveKind,
    pub param_range: [f64; 2],
    /// The exact primitive.
    pub primitive: Shape,
    /// A display polyline of the primitive, `[re, im]` points.
    pub polyline: Vec<Complex64>,
}

/// The disk of `valueset --json`: centre L0, radius |L0| l, the farthest point of V and its
/// edge.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DiskReport {
    pub center: Complex64,
    pub radius: f64,
    pub farthest_point: Complex64,
    /// `null` where no edge attains it.
    pub farthest_edge: Option<String>,
}

/// The critical line from L0 to -1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CriticalLineReport {
    pub from: Complex64,
    pub to: Complex64,
    pub d_c: Complex64,
    /// |1 + L0|.
    pub length: f64,
}

/// The critical perturbation point L0 + rho_c d_c, its edge and the edge parameter's value.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CprReport {
    pub point: Complex64,
    /// `null` where no edge attains it.
    pub edge: Option<String>,
    /// `null` where no edge attains it.
    pub param_value: Option<f64>,
}

/// `valueset --json`: the exact value set at one frequency and what the two tests read on it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ValueSetReport {
    pub omega: f64,
    /// The IMC-PD's lambda, s (absent under `--controller`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lambda: Option<f64>,
    /// The controller of `--controller` (absent for the IMC-PD of lambda).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub controller: Option<ControllerGainsReport>,
    #[serde(rename = "L0")]
    pub l0: Complex64,
    /// |T0(jw)|.
    #[serde(rename = "T0")]
    pub t0: f64,
    /// l(w).
    pub l: f64,
    pub disk: DiskReport,
    pub critical_line: CriticalLineReport,
    pub rho_c: f64,
    pub cpr: CprReport,
    #[serde(rename = "kN")]
    pub k_n: f64,
    /// Whether the set wraps around the origin (a theta-arc of 2 pi or more).
    pub wrapped: bool,
    pub edges: Vec<EdgeReport>,
}

impl ValueSetReport {
    /// The report of `fa` under `design` with `points` points per edge polyline.
    pub fn new(design: &Design, fa: &FrequencyAnalysis, points: usize) -> Self {
        let (lambda, controller) = design_keys(design);
        let vs = &fa.value_set;
        let edge_label = |i: Option<usize>| i.and_then(|i| vs.edges.get(i)).map(|e| e.id.label());
        let edges = vs
            .edges
            .iter()
            .map(|e| EdgeReport {
                label: e.id.label(),
                varying: e.id.varying,
                fixed: e.id.fixed.map(|(param, bound)| FixedBound { param, bound }),
                kind: e.kind,
                param_range: e.param_range,
                primitive: e.shape,
                polyline: e.shape.polyline(points),
            })
            .collect();
        Self {
            omega: fa.omega_rad_s,
            lambda,
            controller,
            l0: vs.l0,
            t0: fa.t0_abs,
            l: fa.l_mult,
            disk: DiskReport {
                center: fa.disk.center,
                radius: fa.disk.radius,
                farthest_point: fa.l_point,
                farthest_edge: edge_label(fa.l_edge),
            },
            critical_line: CriticalLineReport {
                from: fa.critical_line.from,
                to: fa.critical_line.to,
                d_c: fa.critical_line.d_c,
                length: fa.critical_line.distance_to_critical,
            },
            rho_c: fa.cpr.rho_c,
            cpr: CprReport {
                point: fa.cpr.point,
                edge: edge_label(fa.cpr.edge),
                param_value: fa.cpr.param_value,
            },
            k_n: fa.cpr.k_n,
            wrapped: vs.wraps(),
            edges,
        }
    }

    /// The keys whose `null` is an optional value (no such edge), not a number that is not
    /// finite.
    pub const OPTIONAL_KEYS: [&'static str; 3] = ["farthest_edge", "edge", "param_value"];
}

/// Which loop `simulate` ran.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LoopModel {
    /// The nonlinear servo under the digital controller.
    Nonlinear,
    /// The exact nominal loop L0 = e^{-theta0 s}/(lambda s), or the nominal plant under the
    /// continuous controller.
    Linear,
}

/// The controller `simulate` ran: the IMC-PD (`lambda`, `Kc`, `Td`) or any PD, PI or PID
/// (`kind`, `Kp`, `Ki`, `Kd`, `Tf`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(untagged)]
pub enum SimulatedController {
    Imc(ControllerReport),
    Gains(ControllerGainsReport),
}

/// `simulate --format json`: the response (t, r, u, y), the normalised response of Fig. 7
/// and the metrics.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SimulateReport<'a> {
    pub model: LoopModel,
    pub controller: SimulatedController,
    /// The derivative filter time constant Tf of the controller that ran, s: on the nonlinear
    /// model the sampled controller's (`--tf`, or where none is given the rig's
    /// `derivative_filter_ratio |Kd/Kp|`; the IMC-PD's `derivative_filter_ratio Td`), on the
    /// linear model the continuous controller's (`--tf`, else 0; the IMC-PD's T0: 0).
    pub tf_s: f64,
    /// Set-point step, rev.
    pub step: f64,
    pub t: &'a [f64],
    pub r: &'a [f64],
    pub u: &'a [f64],
    pub y: &'a [f64],
    pub normalised: Vec<f64>,
    /// Measured against the set point (`step`): rise and settling times are `null` where the
    /// response never reaches 90 % of the step or does not settle within 2 % of it inside
    /// the window (then `settled` is false).
    pub metrics: StepMetrics,
}

impl<'a> SimulateReport<'a> {
    pub fn new(
        model: LoopModel,
        controller: SimulatedController,
        tf_s: f64,
        step_rev: f64,
        response: &'a StepResponse,
    ) -> Self {
        let s = &response.signals;
        Self {
            model,
            controller,
            tf_s,
            step: step_rev,
            t: &s.t_s,
            r: &s.r_rev,
            u: &s.u,
            y: &s.y_rev,
            normalised: response.normalised(),
            metrics: response.metrics,
        }
    }
}

/// Standard errors (or deviations) of K, tau (s), theta (s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StdErrorReport {
    #[serde(rename = "K")]
    pub k: f64,
    pub tau: f64,
    pub theta: f64,
}

impl From<&ParamStdError> for StdErrorReport {
    fn from(se: &ParamStdError) -> Self {
        Self {
            k: se.k,
            tau: se.tau_s,
            theta: se.theta_s,
        }
    }
}

/// One experiment of `identify --json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ExperimentReport<'a> {
    /// Set point before and of the step, rev.
    pub from: f64,
    pub to: f64,
    /// Start and end of the experiment, s.
    pub from_s: f64,
    pub to_s: f64,
    #[serde(rename = "K")]
    pub k: f64,
    pub tau: f64,
    pub theta: f64,
    pub offset_rev: f64,
    pub initial_output: InitialOutput,
    pub rest_samples: usize,
    /// Residual rms, rev.
    pub rms: f64,
    pub rms_to_noise: f64,
    pub termination: &'a str,
    pub converged: bool,
    pub settled: bool,
    pub started_at_rest: bool,
    pub at_bound: &'a [AtBound],
    pub used: bool,
    /// Absent where `J^T J` is singular.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub std_error: Option<StdErrorReport>,
    /// Why the experiment is not used; absent when it is.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    /// The poor-fit reasons waived by `--accept-poor-fits`; absent when none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub accepted_by_flag: Option<String>,
}

impl<'a> From<&'a ExperimentFit> for ExperimentReport<'a> {
    fn from(e: &'a ExperimentFit) -> Self {
        Self {
            from: e.from_rev,
            to: e.to_rev,
            from_s: e.from_s,
            to_s: e.to_s,
            k: e.params.k(),
            tau: e.params.tau(),
            theta: e.params.theta(),
            offset_rev: e.offset_rev,
            initial_output: e.initial_output,
            rest_samples: e.rest_samples,
            rms: e.rms_rev,
            rms_to_noise: e.rms_to_noise,
            termination: &e.termination,
            converged: e.converged,
            settled: e.settled,
            started_at_rest: e.started_at_rest,
            at_bound: &e.at_bound,
            used: e.used,
            std_error: e.std_error.as_ref().map(StdErrorReport::from),
            reason: (!e.used).then(|| e.reason_text()),
            accepted_by_flag: (!e.accepted.is_empty()).then(|| e.accepted_text()),
        }
    }
}

/// The mean of the used experiments.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MeanReport {
    #[serde(rename = "K")]
    pub k: f64,
    pub tau: f64,
    pub theta: f64,
    pub std_error: StdErrorReport,
    pub std_dev: StdErrorReport,
    pub experiments_used: usize,
}

/// `identify --json`: every experiment's fit and the mean of the used ones.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IdentifyReport<'a> {
    pub experiments: Vec<ExperimentReport<'a>>,
    pub mean: MeanReport,
    pub noise_rev: f64,
    pub threshold_rev: f64,
    pub sample_period_s: f64,
}

impl<'a> From<&'a Identification> for IdentifyReport<'a> {
    fn from(id: &'a Identification) -> Self {
        Self {
            experiments: id.experiments.iter().map(ExperimentReport::from).collect(),
            mean: MeanReport {
                k: id.mean.k(),
                tau: id.mean.tau(),
                theta: id.mean.theta(),
                std_error: StdErrorReport::from(&id.mean_std_error),
                std_dev: StdErrorReport::from(&id.spread),
                experiments_used: id.used,
            },
            noise_rev: id.noise.sigma_rev,
            threshold_rev: id.noise.threshold_rev,
            sample_period_s: id.sample_period_s,
        }
    }
}

/// How many experiments share one set of reasons (`identify --json` of a refused record).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReasonCountReport {
    pub reasons: String,
    pub experiments: usize,
}

/// `identify --json` of a record with no usable experiment: the summary, the counts by
/// reason and every experiment.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RefusedReport<'a> {
    pub error: String,
    pub experiments_used: usize,
    pub reason_counts: Vec<ReasonCountReport>,
    pub experiments: Vec<ExperimentReport<'a>>,
    pub noise_rev: f64,
    pub threshold_rev: f64,
    pub sample_period_s: f64,
}

impl<'a> RefusedReport<'a> {
    /// The report of `experiments`, all refused, of a record with this noise and period.
    pub fn new(
        error: String,
        experiments: &'a [ExperimentFit],
        noise: &robust_servo_core::ident::NoiseEstimate,
        sample_period_s: f64,
    ) -> Self {
        Self {
            error,
            experiments_used: 0,
            reason_counts: robust_servo_core::ident::reason_counts(experiments)
                .into_iter()
                .map(|(reasons, experiments)| ReasonCountReport {
                    reasons,
                    experiments,
                })
                .collect(),
            experiments: experiments.iter().map(ExperimentReport::from).collect(),
            noise_rev: noise.sigma_rev,
            threshold_rev: noise.threshold_rev,
            sample_period_s,
        }
    }
}

/// One member of `campaign --json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CampaignMemberReport<'a> {
    pub label: &'a str,
    pub amplitude_rev: f64,
    #[serde(rename = "K")]
    pub k: f64,
    pub tau: f64,
    pub theta: f64,
    /// How many experiments the member's record has.
    pub experiments: usize,
}

/// `campaign --json`: the members, their nominal and box.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CampaignReport<'a> {
    pub members: Vec<CampaignMemberReport<'a>>,
    pub nominal: PlantParams,
    #[serde(rename = "box")]
    pub param_box: BoxReport,
}

impl<'a> From<&'a CampaignResult> for CampaignReport<'a> {
    fn from(res: &'a CampaignResult) -> Self {
        Self {
            members: res
                .members
                .iter()
                .map(|m| CampaignMemberReport {
                    label: &m.label,
                    amplitude_rev: m.amplitude_rev,
                    k: m.params.k(),
                    tau: m.params.tau(),
                    theta: m.params.theta(),
                    experiments: m.identification.experiments.len(),
                })
                .collect(),
            nominal: res.nominal,
            param_box: BoxReport::from(&res.param_box),
        }
    }
}

/// Pretty JSON of a report, with a final newline.
pub fn to_json_text<T: Serialize>(report: &T) -> String {
    // The reports hold plain numbers, strings and sequences: serialising cannot fail.
    let mut s = serde_json::to_string_pretty(report).unwrap_or_default();
    s.push('\n');
    s
}

/// The path (`a.b[2].c`) of the first `null` in `v` outside the keys `allowed`: serde_json
/// writes a NaN or inf as `null`, so such a path is a number that is not finite.
pub fn first_null(v: &serde_json::Value, path: &str, allowed: &[&str]) -> Option<String> {
    match v {
        serde_json::Value::Null => Some(path.to_string()),
        serde_json::Value::Array(a) => a
            .iter()
            .enumerate()
            .find_map(|(i, x)| first_null(x, &format!("{path}[{i}]"), allowed)),
        serde_json::Value::Object(m) => m.iter().find_map(|(k, x)| {
            let sub = if path.is_empty() {
                k.clone()
            } else {
                format!("{path}.{k}")
            };
            if x.is_null() && allowed.contains(&k.as_str()) {
                None
            } else {
                first_null(x, &sub, allowed)
            }
        }),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use robust_servo_core::analysis::DesignSearch;
    use robust_servo_core::model::Family;

    fn keys(v: &serde_json::Value) -> Vec<&str> {
        let mut k: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
        k.sort_unstable();
        k
    }

    #[test]
    fn analyze_report_has_the_documented_keys() {
        let up = Family::table2().uncertain_plant();
        let search = DesignSearch::new(&up).unwrap();
        let design = Design::imc_pd(&search, 0.265).unwrap();
        let a = robust_servo_core::analysis::analyse(&search, &design).unwrap();
        let report = AnalyzeReport::new(&up, &a);
        let v = serde_json::to_value(&report).unwrap();
        let mut want = vec![
            "nominal",
            "box",
            "controller",
            "nominal_stability_limit",
            "nominal_stable",
            "robust",
            "verdict",
            "lambda_min",
            "lambda_min_omega",
            "lambda_min_reason",
            "peaks",
            "omega_range_rad_s",
            "robust_gain_margin",
            "robust_gain_intervals",
        ];
        want.sort_unstable();
        assert_eq!(keys(&v), want);
        assert_eq!(keys(&v["controller"]), ["Kc", "Td", "lambda"]);
        assert_eq!(v["box"]["K"][0].as_f64(), Some(2.2669));
        assert_eq!(v["verdict"]["disk"], "robust");
        assert_eq!(keys(&v["peaks"]["cdt"]), ["omega", "value"]);
        // The only nulls: no reason where a peak sets lambda_min.
        let null = first_null(&v, "", &[]).unwrap();
        assert!(null.starts_with("lambda_min_reason."), "{null}");
        assert_eq!(first_null(&v, "", &["disk", "cdt"]), None);
    }

    #[test]
    fn a_number_that_is_not_finite_is_found_by_its_path() {
        let up = Family::table2().uncertain_plant();
        let c = ImcPd::design(&up.nominal(), 0.265).unwrap();
        let mut fa = FrequencyAnalysis::new(&up, &c, 5.0);
        let design = Design::ImcPd(c);
        let ok = serde_json::to_value(ValueSetReport::new(&design, &fa, 4)).unwrap();
        assert_eq!(first_null(&ok, "", &ValueSetReport::OPTIONAL_KEYS), None);
        assert_eq!(ok["L0"].as_array().unwrap().len(), 2, "[re, im]");
        fa.disk.radius = f64::NAN;
        fa.l_edge = None;
        let bad = serde_json::to_value(ValueSetReport::new(&design, &fa, 4)).unwrap();
        assert!(bad["disk"]["farthest_edge"].is_null());
        assert_eq!(
            first_null(&bad, "", &ValueSetReport::OPTIONAL_KEYS).as_deref(),
            Some("disk.radius")
        );
        assert_eq!(
            first_null(&serde_json::json!({"a": [1, null]}), "", &[]).as_deref(),
            Some("a[1]")
        );
    }
}

/// A closed-loop pole.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PoleReport {
    pub re: f64,
    pub im: f64,
}

/// `worst --json`: the worst member of the box at one lambda or under `--controller`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WorstReport {
    /// The IMC-PD's lambda, s (absent under `--controller`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lambda_s: Option<f64>,
    /// The controller of `--controller` (absent for the IMC-PD of lambda).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub controller: Option<ControllerGainsReport>,
    pub omega_rad_s: f64,
    pub plant: PlantParams,
    /// The box edge it lies on, e.g. `K-edge (tau-, theta+)` (a vertex is named by its K-edge);
    /// `null` for a member inside a face (e.g. the nominal) or a point box.
    pub edge: Option<String>,
    /// `critical_perturbation` (the CPR point's member) or `negative_axis_reach` (below
    /// lambda_min CDT: a member whose loop is unstable).
    pub kind: robust_servo_core::analysis::WorstKind,
    pub k_n: f64,
    pub destabilising: bool,
    pub rightmost_pole: PoleReport,
    /// No pole lies right of `rightmost_pole` (argument principle).
    pub pole_verified: bool,
}

impl WorstReport {
    /// The worst member `w` of the box under `design`.
    pub fn new(design: &Design, w: &robust_servo_core::analysis::WorstMember) -> Self {
        let (lambda_s, controller) = design_keys(design);
        Self {
            lambda_s,
            controller,
            omega_rad_s: w.omega_rad_s,
            plant: w.plant,
            edge: w.edge.map(|e| e.label()),
            kind: w.kind,
            k_n: w.k_n,
            destabilising: w.destabilising,
            rightmost_pole: PoleReport {
                re: w.rightmost_pole.re,
                im: w.rightmost_pole.im,
            },
            pole_verified: w.pole_verified,
        }
    }
}

/// `margins --json`: the worst margins over the box under the design; each `{value,
/// omega_rad_s, plant, reason}`, `value` `null` where the margin is infinite or undefined, and
/// `reason` saying why (or what a value that is not an ordinary margin means). The design is
/// `lambda_s` for the IMC-PD of `--lambda`, `controller` (its kind and gains) under
/// `--controller`; the gain margin is the box's robust gain margin along the design's ray.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MarginsReport {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lambda_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub controller: Option<ControllerGainsReport>,
    pub nominal_stable: bool,
    /// Every member of the box is stable (gain margin > 1).
    pub robust: bool,
    pub gain_margin: robust_servo_core::analysis::FamilyMargin,
    pub phase_margin_deg: robust_servo_core::analysis::FamilyMargin,
    pub delay_margin_s: robust_servo_core::analysis::FamilyMargin,
    pub ms: robust_servo_core::analysis::FamilyMargin,
    pub mt: robust_servo_core::analysis::FamilyMargin,
}

impl MarginsReport {
    /// The margins `m` of the box under `design`.
    pub fn new(design: &Design, m: &robust_servo_core::analysis::FamilyMargins) -> Self {
        let (lambda_s, controller) = design_keys(design);
        Self {
            lambda_s,
            controller,
            nominal_stable: m.nominal_stable,
            robust: m.robust,
            gain_margin: m.gain_margin,
            phase_margin_deg: m.phase_margin_deg,
            delay_margin_s: m.delay_margin_s,
            ms: m.ms,
            mt: m.mt,
        }
    }
}

/// lambda_min by each description of the uncertainty, s (`null` where no lambda passes).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LadderReport {
    pub cdt: Option<f64>,
    pub disk: Option<f64>,
    pub weight: Option<f64>,
    pub sampled: Option<f64>,
}

/// Why each lambda_min of the ladder is not set by a peak (no lambda passes, or the nominal
/// limit); `null` where a peak sets it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LadderReasons {
    pub cdt: Option<String>,
    pub disk: Option<String>,
    pub weight: Option<String>,
    pub sampled: Option<String>,
}

/// `conservatism --json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ConservatismReport {
    pub lambda_min: LadderReport,
    pub lambda_min_reason: LadderReasons,
    /// The rational weight over l(w): `num`, `den` (highest power of s first), `verified`.
    pub weight: robust_servo_core::analysis::RationalWeight,
    /// Members of the sampled family: `samples` random ones plus the family's.
    pub sampled_members: usize,
    pub samples: usize,
    pub seed: u64,
}

impl From<&robust_servo_core::analysis::Conservatism> for ConservatismReport {
    fn from(c: &robust_servo_core::analysis::Conservatism) -> Self {
        Self {
            lambda_min: LadderReport {
                cdt: c.lambda_min_cdt.lambda_s(),
                disk: c.lambda_min_disk.lambda_s(),
                weight: c.lambda_min_weight.lambda_s(),
                sampled: c.lambda_min_sampled.lambda_s(),
            },
            lambda_min_reason: LadderReasons {
                cdt: c.lambda_min_cdt.reason(),
                disk: c.lambda_min_disk.reason(),
                weight: c.lambda_min_weight.reason(),
                sampled: c.lambda_min_sampled.reason(),
            },
            weight: c.weight.clone(),
            sampled_members: c.sampled_members,
            samples: c.samples,
            seed: c.seed,
        }
    }
}

/// One amplitude of `servo-limit`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ServoLimitRowReport {
    pub amplitude_rev: f64,
    /// `limit`, `below_scan` (every lambda of the scan settles) or `fails_at_top`.
    pub outcome: &'static str,
    /// The smallest lambda found that settles, s (`null` unless `limit`).
    pub lambda_limit_s: Option<f64>,
    /// The largest lambda found that does not settle, s (`null` for `below_scan`).
    pub fails_at_s: Option<f64>,
    /// How the failing step ends: `oscillates` or `diverges` (`null` for `below_scan`).
    pub failure: Option<&'static str>,
}

impl From<&robust_servo_core::sim::limit::ServoLimitRow> for ServoLimitRowReport {
    fn from(r: &robust_servo_core::sim::limit::ServoLimitRow) -> Self {
        use robust_servo_core::sim::limit::{ServoLambdaLimit, Settling};
        let failure_name = |s: &Settling| match s {
            Settling::Settles { .. } => "settles",
            Settling::Oscillates { .. } => "oscillates",
            Settling::Diverges => "diverges",
        };
        let (outcome, lambda_limit_s, fails_at_s, failure) = match &r.limit {
            ServoLambdaLimit::Limit {
                lambda_s,
                fails_at_s,
                failure,
            } => (
                "limit",
                Some(*lambda_s),
                Some(*fails_at_s),
                Some(failure_name(failure)),
            ),
            ServoLambdaLimit::BelowScan { .. } => ("below_scan", None, None, None),
            ServoLambdaLimit::FailsAtTop { lambda_s, failure } => (
                "fails_at_top",
                None,
                Some(*lambda_s),
                Some(failure_name(failure)),
            ),
        };
        Self {
            amplitude_rev: r.amplitude_rev,
            outcome,
            lambda_limit_s,
            fails_at_s,
            failure,
        }
    }
}

/// `servo-limit --json`: the servo's own lambda limit per amplitude beside the family's
/// lambda_min and the limits of linear loops.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ServoLimitReport {
    pub nominal: PlantParams,
    /// lambda_min of the family by the disk test and by the CDT, s; `null` where no lambda
    /// passes (then `lambda_min_reason` says why).
    pub lambda_min_s: PerTest<Option<f64>>,
    /// Why a lambda_min is not set by a peak (no lambda passes, or the nominal limit);
    /// `null` where a peak sets it.
    pub lambda_min_reason: PerTest<Option<String>>,
    /// The nominal loop's stability limit 2 theta0 / pi, s.
    pub nominal_limit_s: f64,
    /// The servo's small-signal plant (friction and backlash ignored).
    pub small_signal: PlantParams,
    /// The stability limit of the small-signal plant under the ideal IMC-PD, s.
    pub small_signal_limit_s: f64,
    pub rows: Vec<ServoLimitRowReport>,
    pub options: robust_servo_core::sim::LambdaLimitOptions,
}
