//! The maximum of a function of one positive variable (a frequency, a time constant), searched
//! in its logarithm: golden sections, Brent's search, and the refinement of a sampled curve's
//! best local maxima by either (see [`super`] for each method's convergence).

/// Candidates refined per maximum by [`refine_maxima`].
pub const REFINED_CANDIDATES: usize = 3;
/// Golden-section iterations of [`refine_maxima`]: the bracket (two grid steps) shrinks by
/// 0.618 each, so 40 reach 1e-10 of w, far below what moves a peak value by 1e-12.
pub const GOLDEN_ITERATIONS: usize = 40;

/// The index of the largest value (the first of equals).
pub fn argmax(samples: &[(f64, f64)]) -> usize {
    let mut best = 0;
    for (i, s) in samples.iter().enumerate() {
        if s.1 > samples[best].1 {
            best = i;
        }
    }
    best
}

/// Extends `samples` (ascending in w) by decades below while the maximum sits on the first
/// point and above while it sits on the last, up to [`MAX_END_DECADES`] each way or until the
/// values are flat to rounding (the curve has reached its limit).
pub fn extend_while_at_ends(samples: &mut Vec<(f64, f64)>, value: &impl Fn(f64) -> f64) {
    if samples.is_empty() {
        return;
    }
    let best = argmax;
    for _ in 0..MAX_END_DECADES {
        if best(samples) != 0 {
            break;
        }
        let (w0, v0) = samples[0];
        let below: Vec<(f64, f64)> = (1..=DECADE_POINTS)
            .rev()
            .map(|i| {
                let w = w0 * 10f64.powf(-(i as f64) / DECADE_POINTS as f64);
                (w, value(w))
            })
            .collect();
        samples.splice(0..0, below);
        if samples[best(samples)].1 <= v0 * (1.0 + 1e-12) {
            break;
        }
    }
    for _ in 0..MAX_END_DECADES {
        let last = samples.len() - 1;
        if best(samples) != last {
            break;
        }
        let (w1, v1) = samples[last];
        samples.extend((1..=DECADE_POINTS).map(|i| {
            let w = w1 * 10f64.powf(i as f64 / DECADE_POINTS as f64);
            (w, value(w))
        }));
        if samples[best(samples)].1 <= v1 * (1.0 + 1e-12) {
            break;
        }
    }
}

/// Decades [`extend_while_at_ends`] adds at most, each way.
pub const MAX_END_DECADES: usize = 12;
/// Points per decade of such an extension.
pub const DECADE_POINTS: usize = 50;

/// The maximum of `f` from its samples (ascending in w): the best local maxima refined by a
/// golden-section search between their neighbours. Returns (w, value).
pub fn refine_maxima(samples: &[(f64, f64)], f: impl Fn(f64) -> f64) -> (f64, f64) {
    refine_maxima_with(samples, f, REFINED_CANDIDATES, GOLDEN_ITERATIONS)
}

/// [`refine_maxima`] with `candidates` local maxima refined by `iterations` golden sections.
pub fn refine_maxima_with(
    samples: &[(f64, f64)],
    f: impl Fn(f64) -> f64,
    candidates_refined: usize,
    iterations: usize,
) -> (f64, f64) {
    refine_candidates(samples, candidates_refined, |lo, hi| {
        golden_max(&f, lo, hi, iterations)
    })
}

/// The best `candidates_refined` local maxima of `samples` (ascending in w), each refined by
/// `search` over the bracket between its neighbours; the best point found, (w, value).
fn refine_candidates(
    samples: &[(f64, f64)],
    candidates_refined: usize,
    search: impl Fn(f64, f64) -> (f64, f64),
) -> (f64, f64) {
    let n = samples.len();
    let v = |i: usize| samples[i].1;
    let mut candidates: Vec<usize> = (0..n)
        .filter(|&i| (i == 0 || v(i) >= v(i - 1)) && (i + 1 == n || v(i) >= v(i + 1)))
        .collect();
    candidates.sort_by(|&a, &b| v(b).total_cmp(&v(a)));
    let mut best = (samples[0].0, f64::NEG_INFINITY);
    for &i in candidates.iter().take(candidates_refined) {
        if v(i) > best.1 {
            best = samples[i];
        }
        let lo = samples[i.saturating_sub(1)].0;
        let hi = samples[(i + 1).min(n - 1)].0;
        if lo < hi {
            let refined = search(lo, hi);
            if refined.1 > best.1 {
                best = refined;
            }
        }
    }
    best
}

/// [`refine_maxima_with`] with Brent's search ([`brent_max`]) in place of the golden sections:
/// the same candidates and brackets, each refined until its bracket is as narrow as
/// `iterations` golden sections would leave it, in far fewer evaluations where `f` is smooth.
pub fn refine_maxima_brent(
    samples: &[(f64, f64)],
    f: impl Fn(f64) -> f64,
    candidates_refined: usize,
    iterations: usize,
) -> (f64, f64) {
    refine_candidates(samples, candidates_refined, |lo, hi| {
        brent_max(&f, lo, hi, iterations)
    })
}

/// Brent's search for the maximum of `f` over [lo, hi] in log w: golden sections, with a
/// parabola through the three best points taken instead wherever it falls well inside the
/// bracket and shrinks it fast enough (R. P. Brent, Algorithms for Minimization without
/// Derivatives, 1973, ch. 5). It stops once the bracket is as narrow as `iterations` golden
/// sections leave it (0.618^iterations of its width), which a smooth maximum reaches in a
/// handful of parabolic steps; a kink or a value that is not finite falls back to golden
/// sections, at most twice as many as [`golden_max`] takes. Returns the best point evaluated,
/// (w, value).
pub fn brent_max(f: &impl Fn(f64) -> f64, lo: f64, hi: f64, iterations: usize) -> (f64, f64) {
    const GOLD: f64 = 0.381_966_011_250_105_1; // (3 - sqrt 5) / 2
    // Minimises g = -f(e^x) over [a, b].
    let g = |x: f64| {
        let v = -f(x.exp());
        if v.is_nan() { f64::INFINITY } else { v }
    };
    let (mut a, mut b) = (lo.ln(), hi.ln());
    let tol = 0.25 * (b - a) * (1.0 - GOLD).powi(iterations.min(1000) as i32);
    // From the bracket's middle: the grid's sample there is the candidate.
    let mut x = 0.5 * (a + b);
    let (mut w, mut v) = (x, x);
    let mut fx = g(x);
    let (mut fw, mut fv) = (fx, fx);
    let (mut d, mut e) = (0.0f64, 0.0f64);
    for _ in 0..2 * iterations + 2 {
        let m = 0.5 * (a + b);
        let tol1 = tol + 1e-15 * x.abs();
        let tol2 = 2.0 * tol1;
        if (x - m).abs() <= tol2 - 0.5 * (b - a) {
            break;
        }
        let mut golden = true;
        if e.abs() > tol1 && fx.is_finite() && fw.is_finite() && fv.is_finite() {
            // The parabola through (x, fx), (w, fw), (v, fv).
            let r = (x - w) * (fx - fv);
            let mut q = (x - v) * (fx - fw);
            let mut p = (x - v) * q - (x - w) * r;
            q = 2.0 * (q - r);
            if q > 0.0 {
                p = -p;
            }
            q = q.abs();
            let e_prev = e;
            if p.abs() < (0.5 * q * e_prev).abs() && p > q * (a - x) && p < q * (b - x) {
                e = d;
                d = p / q;
                let u = x + d;
                if u - a < tol2 || b - u < tol2 {
                    d = if m >= x { tol1 } else { -tol1 };
                }
                golden = false;
            }
        }
        if golden {
            e = if x >= m { a - x } else { b - x };
            d = GOLD * e;
        }
        let u = if d.abs() >= tol1 {
            x + d
        } else if d > 0.0 {
            x + tol1
        } else {
            x - tol1
        };
        let fu = g(u);
        if fu <= fx {
            if u >= x {
                a = x;
            } else {
                b = x;
            }
            (v, fv) = (w, fw);
            (w, fw) = (x, fx);
            (x, fx) = (u, fu);
        } else {
            if u < x {
                a = u;
            } else {
                b = u;
            }
            if fu <= fw || w == x {
                (v, fv) = (w, fw);
                (w, fw) = (u, fu);
            } else if fu <= fv || v == x || v == w {
                (v, fv) = (u, fu);
            }
        }
    }
    (x.exp(), -fx)
}

/// Golden-section search for the maximum of `f` over [lo, hi] in log w, `iterations` steps:
/// (w, value). An empty bracket (lo >= hi, or an end NaN) gives (lo, f(lo)).
pub fn golden_max(f: &impl Fn(f64) -> f64, lo: f64, hi: f64, iterations: usize) -> (f64, f64) {
    if lo.is_nan() || hi.is_nan() || lo >= hi {
        return (lo, f(lo));
    }
    let ratio = (5f64.sqrt() - 1.0) / 2.0;
    let (mut a, mut b) = (lo.ln(), hi.ln());
    let g = |x: f64| f(x.exp());
    let mut c = b - ratio * (b - a);
    let mut d = a + ratio * (b - a);
    let (mut fc, mut fd) = (g(c), g(d));
    for _ in 0..iterations {
        if fc >= fd {
            b = d;
            d = c;
            fd = fc;
            c = b - ratio * (b - a);
            fc = g(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + ratio * (b - a);
            fd = g(d);
        }
    }
    if fc >= fd {
        (c.exp(), fc)
    } else {
        (d.exp(), fd)
    }
}
