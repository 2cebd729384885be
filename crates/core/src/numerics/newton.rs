//! Newton's iteration for a root of an analytic function of a complex variable.

use num_complex::Complex64;

/// Newton steps from one start at most.
pub const MAX_ITERATIONS: usize = 100;
/// A step below this fraction of 1 + |z| ends the iteration.
const STEP_TOL: f64 = 1e-14;
/// The largest residual accepted, relative to the size of the function's terms at the root.
const RESIDUAL_TOL: f64 = 1e-9;

/// Newton's method z <- z - f(z)/f'(z) from `z`, `eval` giving (f(z), f'(z)), for at most
/// [`MAX_ITERATIONS`] steps or until a step falls below 1e-14 (1 + |z|). The root if it
/// converged: z finite and |f(z)| <= 1e-9 `scale`(z), `scale` the size of f's terms at z (so
/// that the test is relative whatever f's magnitude). None where f' vanishes or f is not finite
/// on the way.
pub fn complex_root(
    eval: impl Fn(Complex64) -> (Complex64, Complex64),
    scale: impl Fn(Complex64) -> f64,
    mut z: Complex64,
) -> Option<Complex64> {
    for _ in 0..MAX_ITERATIONS {
        let (f, df) = eval(z);
        if df.norm() == 0.0 || !f.is_finite() {
            return None;
        }
        let step = f / df;
        z -= step;
        if step.norm() <= STEP_TOL * (1.0 + z.norm()) {
            break;
        }
    }
    let (f, _) = eval(z);
    (z.is_finite() && f.norm() <= RESIDUAL_TOL * scale(z).max(1e-300)).then_some(z)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_complex_root_and_a_refusal() {
        // z^2 + 1 from 1 + j: the root j.
        let eval = |z: Complex64| (z * z + 1.0, 2.0 * z);
        let scale = |z: Complex64| z.norm_sqr() + 1.0;
        let r = complex_root(eval, scale, Complex64::new(1.0, 1.0)).unwrap();
        assert!((r - Complex64::new(0.0, 1.0)).norm() < 1e-14, "{r}");
        // From the real axis the iteration never leaves it and never converges.
        assert_eq!(complex_root(eval, scale, Complex64::new(0.5, 0.0)), None);
    }
}
