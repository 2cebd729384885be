//! The tasks' checks: each task ([`Task`], its kind in the lesson module's docs) is checked
//! against plain facts from the analysis at the current state ([`TaskFacts`]), which the
//! caller takes from results it has (the app, from its derived results) or computes
//! ([`TaskFacts::compute`]). The feedback names the values the student can read on the views.

use super::schema::{LessonTest, PeakCurve, Task, TaskKind};
use crate::analysis::design::RobustnessTest;
use crate::analysis::{
    AnalysisError, Design, DesignSearch, FrequencyAnalysis, Peaks, Verdict, Verdicts, analyse,
};
use crate::model::{Family, Param};
use serde::Serialize;

impl Task {
    /// Whether the task asks the student to choose a parameter (K, tau or theta).
    pub fn is_choice(&self) -> bool {
        matches!(
            self.kind,
            TaskKind::CprEdge { .. } | TaskKind::LargestSpread
        )
    }

    /// The task's check against the facts at the current state.
    pub fn check(&self, facts: &TaskFacts) -> TaskOutcome {
        match self.kind {
            TaskKind::LambdaLimit { test, tolerance } => check_lambda(facts, test, tolerance),
            TaskKind::OmegaPeak { curve, tolerance } => check_peak(facts, curve, tolerance),
            TaskKind::CprEdge { omega_rad_s } => match facts.cpr_edge {
                None => TaskOutcome::not_yet(format!(
                    "at w = {omega_rad_s} rad/s no edge attains rho_c (the value set meets the \
                     critical line only at L0)"
                )),
                Some(edge) => check_choice(
                    facts.answer,
                    edge,
                    &format!(
                        "the {}-edge gives rho_c at w = {omega_rad_s} rad/s",
                        edge.name()
                    ),
                    "look at which edge the critical line leaves the value set through",
                ),
            },
            TaskKind::RobustKp { ratio } => check_robust_kp(facts, ratio),
            TaskKind::LargestSpread => check_choice(
                facts.answer,
                facts.largest_spread,
                &format!(
                    "{} varies most over the family ({:.0} % of its nominal)",
                    facts.largest_spread.name(),
                    facts.largest_spread_percent
                ),
                "compare (max - min) / nominal of each column of the family's table",
            ),
        }
    }
}

/// What a task's check reads: plain numbers from the analysis at the current state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskFacts {
    pub lambda_s: f64,
    pub omega_rad_s: f64,
    /// lambda_min of each test (None: no lambda passes).
    pub lambda_min_disk_s: Option<f64>,
    pub lambda_min_cdt_s: Option<f64>,
    /// Whether each test holds at lambda, and its peak (max |T0| l, max k_N) and where.
    pub disk_holds: bool,
    pub cdt_holds: bool,
    pub peak_t0l: f64,
    pub peak_t0l_omega_rad_s: f64,
    pub peak_k_n: f64,
    pub peak_k_n_omega_rad_s: f64,
    /// The kind of edge attaining rho_c at the task's w (cpr_edge tasks).
    pub cpr_edge: Option<Param>,
    /// The parameter with the largest relative spread over the family, and that spread, %.
    pub largest_spread: Param,
    pub largest_spread_percent: f64,
    /// The student's choice (choice tasks).
    pub answer: Option<Param>,
    /// The design's proportional gain Kp (the IMC-PD's Kc on its line).
    pub kp: f64,
    /// The largest robust Kp (CDT) on the IMC-PD line: 1/(lambda_min K0) (None: every lambda
    /// passes).
    pub imc_kp_limit: Option<f64>,
}

impl TaskFacts {
    /// The facts from results already computed: lambda_min of both tests, the verdicts and
    /// peaks at lambda, the analysis at the task's w (a `cpr_edge` task; None otherwise).
    #[allow(clippy::too_many_arguments)]
    pub fn from_results(
        family: &Family,
        lambda_s: f64,
        omega_rad_s: f64,
        lambda_min_disk_s: Option<f64>,
        lambda_min_cdt_s: Option<f64>,
        verdicts: &Verdicts,
        peaks: &Peaks,
        at_task_omega: Option<&FrequencyAnalysis>,
        answer: Option<Param>,
        kp: f64,
    ) -> Self {
        let (largest_spread, largest_spread_percent) = largest_spread(family);
        let k0 = family.uncertain_plant().nominal().k();
        Self {
            lambda_s,
            omega_rad_s,
            lambda_min_disk_s,
            lambda_min_cdt_s,
            disk_holds: verdicts.disk == Verdict::Robust,
            cdt_holds: verdicts.cdt == Verdict::Robust,
            peak_t0l: peaks.disk.value,
            peak_t0l_omega_rad_s: peaks.disk.omega_rad_s,
            peak_k_n: peaks.cdt.value,
            peak_k_n_omega_rad_s: peaks.cdt.omega_rad_s,
            cpr_edge: at_task_omega.and_then(cpr_edge_kind),
            largest_spread,
            largest_spread_percent,
            answer,
            kp,
            imc_kp_limit: lambda_min_cdt_s.map(|l| 1.0 / (l * k0)),
        }
    }

    /// The facts computed from scratch for a task at (lambda, w) (the CLI, tests).
    pub fn compute(
        search: &DesignSearch,
        family: &Family,
        task: &Task,
        lambda_s: f64,
        omega_rad_s: f64,
        answer: Option<Param>,
    ) -> Result<Self, AnalysisError> {
        let plant = search.plant();
        let design = Design::imc_pd(search, lambda_s)?;
        let a = analyse(search, &design)?;
        let (peaks, verdicts) = (a.peaks, a.verdicts);
        let at_task = match task.kind {
            TaskKind::CprEdge { omega_rad_s } => Some(design.at(plant, omega_rad_s)),
            _ => None,
        };
        Ok(Self::from_results(
            family,
            lambda_s,
            omega_rad_s,
            search.lambda_min(RobustnessTest::Disk).lambda_s(),
            search.lambda_min(RobustnessTest::Cdt).lambda_s(),
            &verdicts,
            &peaks,
            at_task.as_ref(),
            answer,
            a.controller.kp(),
        ))
    }
}

/// The task's w of a `cpr_edge` task.
pub fn task_omega_rad_s(task: &Task) -> Option<f64> {
    match task.kind {
        TaskKind::CprEdge { omega_rad_s } => Some(omega_rad_s),
        _ => None,
    }
}

/// The kind of edge (its varying parameter) that attains rho_c.
pub fn cpr_edge_kind(analysis: &FrequencyAnalysis) -> Option<Param> {
    analysis
        .cpr
        .edge
        .and_then(|i| analysis.value_set.edges.get(i))
        .map(|e| e.id.varying)
}

/// A task's verdict and what to tell the student.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TaskOutcome {
    pub solved: bool,
    pub feedback: String,
}

impl TaskOutcome {
    fn solved(feedback: String) -> Self {
        Self {
            solved: true,
            feedback,
        }
    }
    fn not_yet(feedback: String) -> Self {
        Self {
            solved: false,
            feedback,
        }
    }
}

/// The parameter of the family with the largest (max - min) / nominal, and that ratio in %.
pub fn largest_spread(family: &Family) -> (Param, f64) {
    let plant = family.uncertain_plant();
    let (b, n) = (&plant.param_box(), &plant.nominal());
    let spread = |lo: f64, hi: f64, nominal: f64| {
        if nominal > 0.0 {
            (hi - lo) / nominal
        } else {
            0.0
        }
    };
    let candidates = [
        (Param::K, spread(b.k().lo(), b.k().hi(), n.k())),
        (Param::Tau, spread(b.tau().lo(), b.tau().hi(), n.tau())),
        (
            Param::Theta,
            spread(b.theta().lo(), b.theta().hi(), n.theta()),
        ),
    ];
    let (p, s) = candidates
        .into_iter()
        .fold((Param::K, f64::NEG_INFINITY), |best, c| {
            if c.1 > best.1 { c } else { best }
        });
    (p, s * 100.0)
}

fn check_lambda(facts: &TaskFacts, test: LessonTest, tolerance: f64) -> TaskOutcome {
    let (name, lambda_min, holds, peak, what) = match test {
        LessonTest::Disk => (
            "disk",
            facts.lambda_min_disk_s,
            facts.disk_holds,
            facts.peak_t0l,
            "|T0| l",
        ),
        LessonTest::Cdt => (
            "CDT",
            facts.lambda_min_cdt_s,
            facts.cdt_holds,
            facts.peak_k_n,
            "k_N",
        ),
    };
    let lambda = facts.lambda_s;
    let Some(lambda_min) = lambda_min else {
        return TaskOutcome::not_yet(format!("no lambda passes the {name} test for this family"));
    };
    if !holds {
        return TaskOutcome::not_yet(format!(
            "At lambda = {lambda:.4} s the {name} test fails (max {what} = {peak:.3}): make \
             lambda larger."
        ));
    }
    let above_percent = (lambda / lambda_min - 1.0) * 100.0;
    if lambda > lambda_min * (1.0 + tolerance) {
        return TaskOutcome::not_yet(format!(
            "The {name} test holds at lambda = {lambda:.4} s (max {what} = {peak:.3}), with room \
             to spare: come down until it just holds (within {:.0} %).",
            tolerance * 100.0
        ));
    }
    TaskOutcome::solved(format!(
        "Solved: the {name} test just holds (max {what} = {peak:.3}). lambda_min ({name}) = \
         {lambda_min:.4} s; you are {above_percent:.1} % above it."
    ))
}

fn check_peak(facts: &TaskFacts, curve: PeakCurve, tolerance: f64) -> TaskOutcome {
    let (name, peak, at) = match curve {
        PeakCurve::KN => ("k_N", facts.peak_k_n, facts.peak_k_n_omega_rad_s),
        PeakCurve::T0L => ("|T0| l", facts.peak_t0l, facts.peak_t0l_omega_rad_s),
    };
    let w = facts.omega_rad_s;
    if at.is_nan() || at <= 0.0 {
        return TaskOutcome::not_yet(format!(
            "{name} has no peak inside the frequency range at this lambda (it rises toward w -> 0)"
        ));
    }
    if (w - at).abs() <= tolerance * at {
        TaskOutcome::solved(format!(
            "Solved: {name} peaks at w = {at:.3} rad/s ({name} = {peak:.3}); you are at \
             {w:.3} rad/s."
        ))
    } else {
        let direction = if w < at { "higher" } else { "lower" };
        TaskOutcome::not_yet(format!(
            "Not yet: {name} peaks at a {direction} frequency than w = {w:.3} rad/s (within {:.0} \
             % counts).",
            tolerance * 100.0
        ))
    }
}

/// A robust design (CDT) whose Kp exceeds `ratio` times the IMC-PD line's largest robust Kp.
fn check_robust_kp(facts: &TaskFacts, ratio: f64) -> TaskOutcome {
    let kp = facts.kp;
    let Some(limit) = facts.imc_kp_limit else {
        return TaskOutcome::not_yet(
            "every lambda of the IMC-PD line passes CDT for this family: its Kc has no robust \
             limit to beat"
                .to_string(),
        );
    };
    let target = ratio * limit;
    if !facts.cdt_holds {
        TaskOutcome::not_yet(format!(
            "Kp = {kp:.3} here is not robust (CDT fails): drag the point back inside the box's \
             robust region"
        ))
    } else if kp <= target {
        TaskOutcome::not_yet(format!(
            "robust, with Kp = {kp:.3}; the IMC-PD line stays robust up to Kc = {limit:.3} \
             (lambda_min of CDT): find a Kd off the line where Kp passes {target:.3}"
        ))
    } else {
        TaskOutcome::solved(format!(
            "robust with Kp = {kp:.3}, {:.2} times the IMC-PD line's largest robust Kc = \
             {limit:.3}: Td = tau0 is not what makes the box robust; it cancels the nominal \
             pole, so that the nominal loop is exp(-theta0 s)/(lambda s) with one knob",
            kp / limit
        ))
    }
}

fn check_choice(answer: Option<Param>, right: Param, why: &str, hint: &str) -> TaskOutcome {
    match answer {
        None => TaskOutcome::not_yet("Choose K, tau or theta.".into()),
        Some(a) if a == right => TaskOutcome::solved(format!("Solved: {why}.")),
        Some(a) => TaskOutcome::not_yet(format!("Not {}: {hint}.", a.name())),
    }
}
