//! Which frequencies the analysis looks at: the range derived from the family, and the
//! frequencies where the value set can line up with the critical point.
//!
//! # The range rule
//! A rule fixed in rad/s fails for every family with a small delay: the peaks of |T0| l and
//! k_N move like 1/theta0 (and like 1/lambda). The range is therefore derived from the
//! family and lambda:
//!
//! * **Upper end.** With the IMC-PD, L(jw, q; lambda) = (K/K0) (1 + j w tau0) e^{-j w theta}
//!   / (lambda j w (1 + j w tau)), so for every member |L| <= M / (lambda w) with the loop-gain
//!   bound M = (K+ / K0) max(1, tau0 / tau-) (|1 + j w tau0| / |1 + j w tau| <= max(1, tau0 / tau)).
//!   Where every |L| <= delta < 1, both test quantities are at most 2 delta / (1 - delta):
//!   |L - L0| <= 2 delta and |1 + L0| >= 1 - delta, and |T0| l = max |L - L0| / |1 + L0|,
//!   k_N = rho_c / |1 + L0| with rho_c <= max |L - L0|. The range ends at
//!   w_hi = [`TAIL_FACTOR`] M / lambda, where delta = 1 / [`TAIL_FACTOR`] = 0.01 and both
//!   quantities are below 0.0203: nothing above w_hi can reach 1, nor change a reported peak
//!   by more than that.
//! * **Lower end.** As w -> 0, |T0| -> 1, |T0| l -> l(0) = max |K / K0 - 1| (the box's gain
//!   spread) and k_N to the limit of [`crate::analysis::design::DesignSearch::low_frequency_limit`]
//!   (at most 1 - K- / K0); both curves are flat below the slowest time scale of the
//!   loop. The range starts at w_lo = [`LOW_FACTOR`] / max(tau+, theta+, tau0, lambda). A peak
//!   search whose maximum sits on the first point extends the range downwards, a decade at a
//!   time, and takes the w -> 0 limit where the curve keeps rising (see
//!   [`crate::analysis::design`]).
//! * **Density.** [`POINTS_PER_DECADE`] log-spaced points, refined between grid points by a
//!   golden-section search.
//!
//! # Phase crossovers
//! Where the value set is thin (one parameter uncertain, the others fixed), k_N is a spike at
//! the frequency where the set lines up with the critical point, narrower than any grid. That
//! happens where a vertex of the box has its phase crossover:
//! arg L(jw, q) = -pi/2 - w theta - atan(w tau) + atan(w tau0) = -pi (mod 2 pi). [`phase_crossovers`] finds them exactly (to
//! machine precision, by bisection between the sign changes of a log scan), and the CDT is
//! evaluated there too. For theta = 0 the phase stays in (-pi, 0): no crossover.

use crate::model::{PlantParams, UncertainPlant};
use crate::numerics::bisection::{Midpoint, root};
use crate::numerics::grid::{self, log_point};
use std::f64::consts::{FRAC_PI_2, PI, TAU};

/// w_hi = TAIL_FACTOR * M / lambda (see the module docs).
pub const TAIL_FACTOR: f64 = 100.0;
/// w_lo = LOW_FACTOR / (slowest time scale).
pub const LOW_FACTOR: f64 = 1e-2;
/// Grid density, log-spaced points per decade.
pub const POINTS_PER_DECADE: f64 = 200.0;
/// Crossovers per vertex (k = 0, 1, 2 turns of the phase).
const CROSSOVERS_PER_VERTEX: usize = 3;

/// The loop-gain bound M = (K+ / K0) max(1, tau0 / tau-): |L(jw, q; lambda)| <= M / (lambda w)
/// for every member q of the box.
pub fn loop_gain_bound(plant: &UncertainPlant) -> f64 {
    let (n, b) = (&plant.nominal(), &plant.param_box());
    (b.k().hi() / n.k()) * (n.tau() / b.tau().lo()).max(1.0)
}

/// The slowest time scale of the loop at `lambda_s`: max(tau+, theta+, tau0, lambda).
pub fn slowest_time_scale_s(plant: &UncertainPlant, lambda_s: f64) -> f64 {
    let (n, b) = (&plant.nominal(), &plant.param_box());
    b.tau().hi().max(b.theta().hi()).max(n.tau()).max(lambda_s)
}

/// lambda may lie within this factor of the family's slowest time scale, either way.
pub const LAMBDA_SPAN: f64 = 1e6;

/// The lambda range (s) the analysis accepts for a family: [lo, T LAMBDA_SPAN] with
/// T = max(tau+, theta+, tau0) and lo = T / LAMBDA_SPAN, or down to the nominal stability limit
/// 2 theta0/pi where that lies lower, but not below T / [`LAMBDA_FLOOR_SPAN`]. Beyond it the
/// frequency range would run to absurd decades (and at lambda = 5e-324 to infinity). The
/// nominal limit is the smallest lambda the family's grid is built for
/// ([`crate::analysis::DesignSearch::family_grid`]), and lambda_min of either test is never
/// below it, so lambda_min is a lambda the analysis accepts for a delay as far as 1e9 below the
/// lag (a 1e-4 s delay beside a 3000 s lag); beyond that ratio the margins' lattice no longer
/// resolves the loop near the nominal limit, and such a lambda is refused.
pub fn lambda_range_s(plant: &UncertainPlant) -> [f64; 2] {
    let t = slowest_time_scale_s(plant, 0.0);
    let n = &plant.nominal();
    let mut lo = t / LAMBDA_SPAN;
    if n.theta() > 0.0 {
        lo = lo.min(crate::model::nominal_stability_limit(n).max(t / LAMBDA_FLOOR_SPAN));
    }
    [lo, t * LAMBDA_SPAN]
}

/// How far below the family's slowest time scale the lambda range may reach to take in the
/// nominal stability limit ([`lambda_range_s`]).
pub const LAMBDA_FLOOR_SPAN: f64 = 1e9;

/// theta0 and tau0 of the paper's Table 2, s: the app's default ranges are drawn for them.
pub const PAPER_THETA0_S: f64 = 0.1011;
pub const PAPER_TAU0_S: f64 = 0.2572;

/// The factor, a whole power of ten, by which a family's display ranges of frequency are the
/// paper's (its lambda ranges are divided by it): 10^round(log10(theta0_paper / theta0)), with
/// tau0 for a delay-free nominal. It is 1 for Table 2 and for every family within half a
/// decade of its delay, so the paper's views stay as they are, and the views of a family with
/// a 1 ms delay move two decades up in frequency, where its peaks are.
pub fn display_scale(plant: &UncertainPlant) -> f64 {
    let n = &plant.nominal();
    let ratio = if n.theta() > 0.0 {
        PAPER_THETA0_S / n.theta()
    } else {
        PAPER_TAU0_S / n.tau()
    };
    let decades = ratio.log10().round();
    if decades.is_finite() {
        10f64.powf(decades.clamp(-30.0, 30.0))
    } else {
        1.0
    }
}

/// The frequency range [w_lo, w_hi] (rad/s) of the curves and peak searches at `lambda_s`.
pub fn omega_range_rad_s(plant: &UncertainPlant, lambda_s: f64) -> [f64; 2] {
    let hi = TAIL_FACTOR * loop_gain_bound(plant) / lambda_s;
    let lo = LOW_FACTOR / slowest_time_scale_s(plant, lambda_s);
    [lo.min(hi * 1e-3), hi]
}

/// A frequency asked for explicitly (a value set, a curve point, the worst member at w) may lie
/// this factor beyond the range of [`omega_range_rad_s`], either way: far enough to see the
/// loop's asymptotes.
pub const OMEGA_SPAN: f64 = 1e6;

/// Above this w T (T the slowest time constant max(tau+, theta+, tau0)) the phases w theta
/// and the tau-arcs' geometry keep fewer than about 7 digits: an explicit frequency is refused
/// there, unless the family's own range reaches it.
pub const MAX_OMEGA_TIME: f64 = 1e9;

/// The frequencies (rad/s) the analysis answers for at `lambda_s`: [w_lo / OMEGA_SPAN,
/// min(w_hi OMEGA_SPAN, MAX_OMEGA_TIME / T)] of [`omega_range_rad_s`], never less than w_hi.
pub fn omega_limits_rad_s(plant: &UncertainPlant, lambda_s: f64) -> [f64; 2] {
    let [lo, hi] = omega_range_rad_s(plant, lambda_s);
    let precise = MAX_OMEGA_TIME / slowest_time_scale_s(plant, 0.0);
    [lo / OMEGA_SPAN, (hi * OMEGA_SPAN).min(precise).max(hi)]
}

/// `omega_rad_s` if it lies within [`omega_limits_rad_s`] at `lambda_s`, else the error that
/// names the range.
pub fn check_omega(
    plant: &UncertainPlant,
    lambda_s: f64,
    omega_rad_s: f64,
) -> Result<f64, super::AnalysisError> {
    let [lo, hi] = omega_limits_rad_s(plant, lambda_s);
    if omega_rad_s.is_finite() && omega_rad_s >= lo && omega_rad_s <= hi {
        Ok(omega_rad_s)
    } else {
        Err(super::AnalysisError::OmegaOutOfRange {
            omega_rad_s,
            lambda_s,
            lo,
            hi,
        })
    }
}

/// The number of grid points [`POINTS_PER_DECADE`] gives from `lo` to `hi`.
pub fn points_for(lo: f64, hi: f64) -> usize {
    // (At most 1e9: a bound, never reached by a range the analysis accepts.)
    ((hi / lo).log10() * POINTS_PER_DECADE)
        .ceil()
        .clamp(1.0, 1e9) as usize
        + 1
}

/// Log-spaced points above `from` (excluded) up to `to` (included), at the grid density.
pub fn log_points_above(from: f64, to: f64) -> impl Iterator<Item = f64> {
    grid::log_points_above(from, to, points_for(from, to) - 1)
}

/// Log-spaced points from `to` (included) up to `from` (excluded), ascending, at the grid
/// density.
pub fn log_points_below(from: f64, to: f64) -> impl Iterator<Item = f64> {
    grid::log_points_below(from, to, points_for(to, from) - 1)
}

/// The phase of L(jw, q) under the IMC-PD plus pi/2, negated and shifted by k turns:
/// h_k(w) = w theta + atan(w tau) - atan(w tau0) - pi/2 - 2 pi k (zero at a crossover).
fn crossover_residual(q: &PlantParams, tau0: f64, k: usize, w: f64) -> f64 {
    w * q.theta() + (w * q.tau()).atan() - (w * tau0).atan() - FRAC_PI_2 - TAU * k as f64
}

/// The phase crossovers of one member under the IMC-PD (Td = `tau0`): the frequencies where
/// arg L(jw, q) = -pi - 2 pi k, k = 0, 1, 2, ascending. Empty for theta = 0.
pub fn phase_crossovers(q: &PlantParams, tau0: f64) -> Vec<f64> {
    let mut out = Vec::new();
    if q.theta().is_nan() || q.theta() <= 0.0 {
        return out;
    }
    for k in 0..CROSSOVERS_PER_VERTEX {
        // h_k < 0 below w (theta + tau) = pi/2 (atan x <= x) and > 0 above w theta =
        // pi + 2 pi (k + 1) (the atan terms differ by less than pi/2).
        let lo = FRAC_PI_2 / (q.theta() + q.tau()) * 0.5;
        let hi = (PI + TAU * (k as f64 + 1.0)) / q.theta() * 2.0;
        if !hi.is_finite() {
            // A delay so small (5e-324 s) that its crossovers lie beyond any float frequency.
            break;
        }
        let n = points_for(lo, hi).min(4000) / 3 + 8;
        let f = |w: f64| crossover_residual(q, tau0, k, w);
        let mut prev_w = lo;
        let mut prev_f = f(lo);
        for i in 1..=n {
            let w = log_point(lo, hi, i, n);
            let fw = f(w);
            if prev_f < 0.0 && fw >= 0.0 || prev_f > 0.0 && fw <= 0.0 {
                out.push(root(f, prev_w, w, prev_f, Midpoint::Arithmetic));
            }
            prev_w = w;
            prev_f = fw;
        }
    }
    out.sort_by(f64::total_cmp);
    out.dedup();
    out
}

/// The phase crossovers of the box's 8 vertices and of the nominal (see the module docs),
/// ascending, without duplicates.
pub fn box_crossovers(plant: &UncertainPlant) -> Vec<f64> {
    let (n, b) = (&plant.nominal(), &plant.param_box());
    let mut out = phase_crossovers(n, n.tau());
    for q in b.vertices() {
        out.extend(phase_crossovers(&q, n.tau()));
    }
    out.sort_by(f64::total_cmp);
    out.dedup();
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Family;

    #[test]
    fn the_nominal_crossover_is_pi_over_two_theta0() {
        // tau = tau0: the phase is -pi/2 - w theta0, so the crossovers are (4k + 1) pi / (2 theta0).
        let q = PlantParams::new(2.6, 0.25, 0.1).unwrap();
        let w = phase_crossovers(&q, 0.25);
        assert_eq!(w.len(), 3);
        for (k, w) in w.iter().enumerate() {
            let exact = (4.0 * k as f64 + 1.0) * PI / 0.2;
            assert!((w / exact - 1.0).abs() < 1e-14, "{w} vs {exact}");
        }
    }

    #[test]
    fn crossovers_are_roots_of_the_phase() {
        let q = PlantParams::new(2.9354, 0.0883, 0.1499).unwrap();
        for w in phase_crossovers(&q, 0.2572) {
            let l = q.freq_response(w) * num_complex::Complex64::new(1.0, w * 0.2572);
            let turns = (l.arg() + PI).rem_euclid(TAU);
            assert!(turns.min(TAU - turns) < 1e-12, "arg at {w}: {}", l.arg());
        }
        assert!(phase_crossovers(&PlantParams::new(1.0, 0.3, 0.0).unwrap(), 0.2).is_empty());
    }

    #[test]
    fn display_scale_is_one_for_the_paper_and_moves_by_decades() {
        let up = Family::table2().uncertain_plant();
        assert_eq!(display_scale(&up), 1.0);
        let n = up.nominal();
        let with = |tau: f64, theta: f64| {
            UncertainPlant::new(PlantParams::new(n.k(), tau, theta).unwrap(), up.param_box())
        };
        assert_eq!(display_scale(&with(n.tau(), n.theta() / 100.0)), 100.0);
        assert_eq!(display_scale(&with(n.tau(), 0.0)), 1.0);
        assert_eq!(display_scale(&with(n.tau() * 1000.0, 0.0)), 1e-3);
    }

    #[test]
    fn the_range_scales_with_one_over_theta_and_lambda() {
        let up = Family::table2().uncertain_plant();
        let [lo, hi] = omega_range_rad_s(&up, 0.265);
        assert!(lo < 0.1 && hi > 1000.0, "{lo} {hi}");
        let [_, hi2] = omega_range_rad_s(&up, 0.00265);
        assert!((hi2 / hi - 100.0).abs() < 1e-9);
    }
}
