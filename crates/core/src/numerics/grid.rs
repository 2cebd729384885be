//! Logarithmically spaced points: x_i = lo (hi/lo)^(i/n), i = 0..=n, for positive ends
//! (frequencies, gains and time constants over decades).

/// The most intervals a grid by density takes.
const MAX_INTERVALS: usize = 2_000_000;

/// The number of intervals `per_decade` a decade gives from `lo` to `hi`: ceil(decades
/// per_decade), at least 2 and at most `max`.
pub fn intervals(lo: f64, hi: f64, per_decade: f64, max: usize) -> usize {
    (((hi / lo).log10() * per_decade).ceil() as usize).clamp(2, max)
}

/// Log-spaced points from `lo` to `hi` inclusive (`hi` exactly), `per_decade` a decade (at
/// least 2 intervals, at most 2,000,000).
pub fn log_grid(lo: f64, hi: f64, per_decade: f64) -> Vec<f64> {
    log_grid_n(lo, hi, intervals(lo, hi, per_decade, MAX_INTERVALS))
}

/// `n` + 1 log-spaced points from `lo` to `hi` inclusive (`hi` exactly).
pub fn log_grid_n(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    (0..=n)
        .map(|i| if i == n { hi } else { log_point(lo, hi, i, n) })
        .collect()
}

/// The point i of n intervals from `lo` to `hi`: lo (hi/lo)^(i/n).
pub fn log_point(lo: f64, hi: f64, i: usize, n: usize) -> f64 {
    lo * (hi / lo).powf(i as f64 / n as f64)
}

/// The points strictly between `a` and `b` that divide it into `m` log-equal steps,
/// ascending from `a`.
pub fn log_between(a: f64, b: f64, m: usize) -> impl Iterator<Item = f64> {
    (1..m).map(move |i| log_point(a, b, i, m))
}

/// `n` log-spaced points above `from` (excluded) up to `to` (included).
pub fn log_points_above(from: f64, to: f64, n: usize) -> impl Iterator<Item = f64> {
    (1..=n).map(move |i| log_point(from, to, i, n))
}

/// `n` log-spaced points from `to` (included) up to `from` (excluded), ascending.
pub fn log_points_below(from: f64, to: f64, n: usize) -> impl Iterator<Item = f64> {
    (0..n).map(move |i| log_point(to, from, i, n))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_grid_spans_its_ends_at_its_density() {
        let g = log_grid(1e-2, 1e3, 10.0);
        assert_eq!(g.len(), 51);
        assert_eq!((g[0], g[50]), (1e-2, 1e3));
        assert!(
            g.windows(2)
                .all(|p| (p[1] / p[0] / 10f64.powf(0.1) - 1.0).abs() < 1e-12)
        );
        let above: Vec<f64> = log_points_above(1.0, 10.0, 4).collect();
        let below: Vec<f64> = log_points_below(1.0, 0.1, 4).collect();
        assert_eq!((above.len(), below.len()), (4, 4));
        assert!((above[3] - 10.0).abs() < 1e-14 && below[0] == 0.1);
        assert_eq!(log_between(1.0, 8.0, 3).count(), 2);
    }
}
