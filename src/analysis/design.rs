//! The design search: the smallest robust lambda by each test (Section 3).
//!
//! * Disk test (Eq. 21): lambda_min,disk solves max_w |T0(jw; lambda)| l(w) = 1.
//! * Critical direction theory (Eq. 22): lambda_min,CDT solves max_w k_N(w; lambda) = 1.
//!
//! The peak over w is found on a log grid wide enough to contain it (default 1e-2 .. 1e3
//! rad/s, 1000 points) and refined by a golden-section search between the neighbours of the
//! best grid points (the curves are continuous but, for k_N, not smooth: the edge that sets
//! rho_c changes with w, so a derivative-free search is used). The lambda root is bracketed
//! above the nominal stability limit 2 theta0 / pi by stepping lambda up by a factor until the
//! peak drops below 1, then refined by the Illinois method (regula falsi with bisection steps) to 1e-7 s: the smallest lambda above which
//! the grid never sees a peak above 1 again is found even where the peak is not monotone.

use super::AnalysisError;
use super::critical_perturbation;
use super::curves::{CurveCache, Curves, OmegaGrid, curve_point};
use super::valueset::ValueSet;
use crate::model::ImcPd;
use crate::model::{UncertainPlant, nominal_stability_limit};
use serde::Serialize;

/// A maximum over frequency.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Peak {
    pub value: f64,
    #[serde(rename = "omega")]
    pub omega_rad_s: f64,
}

/// max_w |T0| l and max_w k_N at one lambda.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Peaks {
    pub disk: Peak,
    pub cdt: Peak,
}

/// A smallest robust lambda and the frequency of the peak that sets it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LambdaMin {
    pub lambda_s: f64,
    #[serde(rename = "omega")]
    pub omega_rad_s: f64,
}

/// Which robustness test.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Test {
    Disk,
    Cdt,
}

/// The search machinery for one plant: a cached grid of lambda-free value sets.
#[derive(Debug, Clone)]
pub struct DesignSearch {
    plant: UncertainPlant,
    cache: CurveCache,
}

/// Candidates refined per peak search.
const REFINED_CANDIDATES: usize = 3;
/// Golden-section iterations: the bracket (two grid steps, 2.3 % of w) shrinks by 0.618 each,
/// so 40 reach 1e-10 of w, far below what moves the peak value by 1e-12.
const GOLDEN_ITERATIONS: usize = 40;
/// Factor between the lambda values tried while bracketing the root.
const BRACKET_FACTOR: f64 = 1.5;
/// lambda tolerance of the root, seconds.
const LAMBDA_TOL_S: f64 = 1e-7;

impl DesignSearch {
    /// The default grid: 1e-2 .. 1e3 rad/s, 1000 log-spaced points.
    pub fn new(plant: &UncertainPlant) -> Result<Self, AnalysisError> {
        Self::with_grid(plant, OmegaGrid::log_space(1e-2, 1e3, 1000)?)
    }

    pub fn with_grid(plant: &UncertainPlant, grid: OmegaGrid) -> Result<Self, AnalysisError> {
        Ok(Self {
            plant: *plant,
            cache: CurveCache::new(plant, grid)?,
        })
    }

    pub fn cache(&self) -> &CurveCache {
        &self.cache
    }

    fn value_at(&self, test: Test, lambda_s: f64, omega_rad_s: f64) -> f64 {
        match test {
            Test::Disk => curve_point(&self.plant, lambda_s, omega_rad_s).t0_l,
            // k_N alone: no need for l(w) here.
            Test::Cdt => k_n_at(&self.plant, lambda_s, omega_rad_s),
        }
    }

    /// max over w of the test's quantity at `lambda_s`, refined between grid points.
    pub fn peak(&self, test: Test, lambda_s: f64) -> Peak {
        let values: Vec<f64> = match test {
            Test::Disk => self.cache.disk_values(lambda_s).collect(),
            Test::Cdt => self.cache.k_n_values(lambda_s).collect(),
        };
        self.peak_of_grid_values(test, lambda_s, &values)
    }

    /// Both peaks from curves already computed on this search's grid (e.g. by
    /// `self.cache().curves(lambda)`), so that the grid is not evaluated a second time; only
    /// the refinement between grid points is added. Curves on another grid are recomputed.
    pub fn peaks_of(&self, curves: &Curves) -> Peaks {
        let same_grid = curves.points.len() == self.cache.grid.len()
            && curves
                .points
                .iter()
                .zip(&self.cache.grid.omega_rad_s)
                .all(|(p, &w)| p.omega_rad_s == w);
        if !same_grid {
            return self.peaks(curves.lambda_s);
        }
        let disk: Vec<f64> = curves.points.iter().map(|p| p.t0_l).collect();
        let cdt: Vec<f64> = curves.points.iter().map(|p| p.k_n).collect();
        Peaks {
            disk: self.peak_of_grid_values(Test::Disk, curves.lambda_s, &disk),
            cdt: self.peak_of_grid_values(Test::Cdt, curves.lambda_s, &cdt),
        }
    }

    /// The peak from the test's values on the grid, refined between grid points.
    fn peak_of_grid_values(&self, test: Test, lambda_s: f64, values: &[f64]) -> Peak {
        let w = &self.cache.grid.omega_rad_s;
        // Local maxima of the grid, best first.
        let mut candidates: Vec<usize> = (0..values.len())
            .filter(|&i| {
                (i == 0 || values[i] >= values[i - 1])
                    && (i + 1 == values.len() || values[i] >= values[i + 1])
            })
            .collect();
        candidates.sort_by(|&a, &b| values[b].total_cmp(&values[a]));
        let mut best = Peak {
            value: f64::NEG_INFINITY,
            omega_rad_s: w[0],
        };
        for &i in candidates.iter().take(REFINED_CANDIDATES) {
            if values[i] > best.value {
                best = Peak {
                    value: values[i],
                    omega_rad_s: w[i],
                };
            }
            let lo = if i > 0 { w[i - 1] } else { w[i] };
            let hi = if i + 1 < w.len() { w[i + 1] } else { w[i] };
            if lo < hi {
                let refined = self.golden_max(test, lambda_s, lo, hi);
                if refined.value > best.value {
                    best = refined;
                }
            }
        }
        best
    }

    /// Golden-section search for the maximum over [lo, hi] in log w.
    fn golden_max(&self, test: Test, lambda_s: f64, lo: f64, hi: f64) -> Peak {
        let ratio = (5f64.sqrt() - 1.0) / 2.0;
        let (mut a, mut b) = (lo.ln(), hi.ln());
        let f = |x: f64| self.value_at(test, lambda_s, x.exp());
        let mut c = b - ratio * (b - a);
        let mut d = a + ratio * (b - a);
        let (mut fc, mut fd) = (f(c), f(d));
        for _ in 0..GOLDEN_ITERATIONS {
            if fc >= fd {
                b = d;
                d = c;
                fd = fc;
                c = b - ratio * (b - a);
                fc = f(c);
            } else {
                a = c;
                c = d;
                fc = fd;
                d = a + ratio * (b - a);
                fd = f(d);
            }
        }
        let (x, v) = if fc >= fd { (c, fc) } else { (d, fd) };
        Peak {
            value: v,
            omega_rad_s: x.exp(),
        }
    }

    /// Both peaks at one lambda.
    pub fn peaks(&self, lambda_s: f64) -> Peaks {
        Peaks {
            disk: self.peak(Test::Disk, lambda_s),
            cdt: self.peak(Test::Cdt, lambda_s),
        }
    }

    /// The smallest lambda for which the test's peak is <= 1 (and stays so above it).
    pub fn lambda_min(&self, test: Test) -> LambdaMin {
        let mut search = LambdaMinSearch::new(test);
        loop {
            if let Some(found) = search.step(self) {
                return found;
            }
        }
    }
}

/// [`DesignSearch::lambda_min`] as a computation that can be resumed: each
/// [`LambdaMinSearch::step`] evaluates the test's peak at one lambda (about 0.5 ms natively),
/// so the browser build spreads a family change's searches over frames. Running it to the end
/// is exactly [`DesignSearch::lambda_min`] (which is this loop).
///
/// The search: the root of max_w(test) - 1 in lambda is bracketed by stepping lambda up by
/// [`BRACKET_FACTOR`] from just above the nominal stability limit, then refined by the Illinois
/// method (modified regula falsi: superlinear where the peak is smooth in lambda, and it never
/// leaves the bracket; after a step that fails to halve the bracket the next one bisects, so it
/// converges even where the peak has kinks in lambda) to [`LAMBDA_TOL_S`].
#[derive(Debug, Clone)]
pub struct LambdaMinSearch {
    test: Test,
    state: SearchState,
    evaluations: usize,
}

#[derive(Debug, Clone)]
enum SearchState {
    /// Evaluate just above the nominal stability limit.
    Start,
    /// f(lo) > 0 is known; evaluate f(hi).
    Bracketing {
        lo: f64,
        f_lo: f64,
        hi: f64,
        steps: usize,
    },
    /// f(lo) > 0 >= f(hi): refine.
    Refining {
        lo: f64,
        f_lo: f64,
        hi: f64,
        f_hi: f64,
        retained: i8,
        bisect_next: bool,
        iterations: usize,
    },
    /// The root is known; evaluate the peak there for its frequency.
    Final {
        lambda_s: f64,
    },
    Done(LambdaMin),
}

impl LambdaMinSearch {
    pub fn new(test: Test) -> Self {
        Self {
            test,
            state: SearchState::Start,
            evaluations: 0,
        }
    }

    pub fn test(&self) -> Test {
        self.test
    }

    /// The peak evaluations so far.
    pub fn evaluations(&self) -> usize {
        self.evaluations
    }

    /// The result, once found.
    pub fn result(&self) -> Option<LambdaMin> {
        match self.state {
            SearchState::Done(found) => Some(found),
            _ => None,
        }
    }

    /// Advances by one evaluation of the peak (none once done); returns the result when found.
    /// `search` must be the same for every step.
    pub fn step(&mut self, search: &DesignSearch) -> Option<LambdaMin> {
        let test = self.test;
        let mut peak_at = |lambda: f64| {
            self.evaluations += 1;
            search.peak(test, lambda)
        };
        let limit = nominal_stability_limit(&search.plant.nominal);
        let next = match self.state {
            SearchState::Done(found) => return Some(found),
            SearchState::Start => {
                let lo = limit * 1.02;
                let p = peak_at(lo);
                if p.value - 1.0 <= 0.0 {
                    // Robust as soon as the nominal loop is stable (e.g. a point box).
                    SearchState::Done(LambdaMin {
                        lambda_s: limit,
                        omega_rad_s: p.omega_rad_s,
                    })
                } else {
                    SearchState::Bracketing {
                        lo,
                        f_lo: p.value - 1.0,
                        hi: lo * BRACKET_FACTOR,
                        steps: 0,
                    }
                }
            }
            SearchState::Bracketing {
                lo,
                f_lo,
                hi,
                steps,
            } => {
                let f_hi = peak_at(hi).value - 1.0;
                if f_hi > 0.0 && steps < 200 {
                    SearchState::Bracketing {
                        lo: hi,
                        f_lo: f_hi,
                        hi: hi * BRACKET_FACTOR,
                        steps: steps + 1,
                    }
                } else {
                    SearchState::Refining {
                        lo,
                        f_lo,
                        hi,
                        f_hi,
                        retained: 0,
                        bisect_next: false,
                        iterations: 0,
                    }
                }
            }
            SearchState::Refining {
                mut lo,
                mut f_lo,
                mut hi,
                mut f_hi,
                mut retained,
                bisect_next,
                iterations,
            } => {
                let width = hi - lo;
                if iterations >= 200 || width <= LAMBDA_TOL_S {
                    let lambda_s = 0.5 * (lo + hi);
                    self.state = SearchState::Final { lambda_s };
                    return self.step(search);
                }
                let secant = (lo * f_hi - hi * f_lo) / (f_hi - f_lo);
                let mid = if bisect_next || !(secant > lo && secant < hi) {
                    0.5 * (lo + hi)
                } else {
                    secant
                };
                let f_mid = peak_at(mid).value - 1.0;
                if f_mid.abs() < 1e-13 {
                    // The peak is 1 to rounding: lambda is known far better than the tolerance.
                    SearchState::Final { lambda_s: mid }
                } else {
                    if f_mid > 0.0 {
                        (lo, f_lo) = (mid, f_mid);
                        if retained == 1 {
                            f_hi *= 0.5;
                        }
                        retained = 1;
                    } else {
                        (hi, f_hi) = (mid, f_mid);
                        if retained == -1 {
                            f_lo *= 0.5;
                        }
                        retained = -1;
                    }
                    SearchState::Refining {
                        lo,
                        f_lo,
                        hi,
                        f_hi,
                        retained,
                        bisect_next: hi - lo > 0.5 * width,
                        iterations: iterations + 1,
                    }
                }
            }
            SearchState::Final { lambda_s } => SearchState::Done(LambdaMin {
                lambda_s,
                omega_rad_s: peak_at(lambda_s).omega_rad_s,
            }),
        };
        self.state = next;
        self.result()
    }
}

/// k_N at one frequency, in the frame of lambda = 1 with the critical point at -lambda.
fn k_n_at(plant: &UncertainPlant, lambda_s: f64, omega_rad_s: f64) -> f64 {
    let unit = ImcPd {
        lambda_s: 1.0,
        kc: 1.0 / plant.nominal.k,
        td_s: plant.nominal.tau,
    };
    let vs = ValueSet::new(plant, &unit, omega_rad_s);
    critical_perturbation(&vs, num_complex::Complex64::new(-lambda_s, 0.0))
        .1
        .k_n
}
