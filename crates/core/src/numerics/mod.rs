//! General numerics, apart from the domain: every analysis file takes its searches, grids and
//! root finders from here, and none keeps a copy of its own. Each method's budget is bounded
//! by an iteration cap, so that no input can make one run forever.
//!
//! * [`bisection`]: a bracket [inside, outside] of a predicate halved (arithmetic or geometric
//!   midpoint) until its ends are neighbouring floats or close enough for the caller; at most
//!   2100 halvings. Assumes only that the predicate holds at one end and not at the other; it
//!   converges linearly (one bit a step) to a point where the predicate changes.
//! * [`maxima`]: the maximum of a function of one positive variable over [lo, hi], searched
//!   in its logarithm. Golden sections ([`maxima::golden_max`]) shrink the bracket by
//!   (sqrt 5 - 1)/2 a step for a fixed number of steps and assume only that the function is
//!   unimodal there (elsewhere they return a local maximum). Brent's search
//!   ([`maxima::brent_max`]; R. P. Brent, Algorithms for Minimization without Derivatives,
//!   1973, ch. 5) takes a parabolic step where one falls well inside the bracket and shrinks it
//!   fast enough, converging superlinearly at a smooth maximum, and golden sections elsewhere;
//!   it stops at the bracket width the same number of golden sections leaves, after at most
//!   twice as many steps. The refinement of maxima ([`maxima::refine_maxima_with`] and its
//!   kin) takes a sampled curve's best local maxima and refines each between its neighbours;
//!   [`maxima::extend_while_at_ends`] first extends the samples a decade at a time (at most 12
//!   each way) while the maximum sits on an end.
//! * [`budget`]: a cap on the units of work of one computation, shared by its parts (threads
//!   too): each charges before it works, and the first charge past the cap is refused.
//! * [`grid`]: logarithmically spaced points, x_i = lo (hi/lo)^(i/n), by density per decade or
//!   by count (at most 2,000,000 intervals).
//! * [`newton`]: Newton's iteration z <- z - f(z)/f'(z) for a root of an analytic function of
//!   a complex variable, at most 100 steps from one start, quadratically convergent at a
//!   simple root; a root is accepted only where the residual is tiny relative to the size of
//!   the function's terms there.
//! * [`winding`]: the change of the argument of a continuous complex curve, each step
//!   subdivided (at most 40 halvings deep) until it turns by less than pi/4, so that the total
//!   is the winding number times 2 pi (the argument principle counts zeros this way). It
//!   assumes the curve does not pass through 0 and turns by less than pi/4 between the points
//!   of a fine enough subdivision; it says None where a value is 0 or not finite, or the
//!   subdivision runs out.

pub mod bisection;
pub mod budget;
pub mod grid;
pub mod maxima;
pub mod newton;
pub mod winding;
