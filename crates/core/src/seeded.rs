//! Seeded random streams: every reproducible draw (the servo's sensor noise, the conservatism
//! ladder's sampled members, the campaign, the calibration) comes from [`SeededRng`],
//! rand_chacha's ChaCha12, whose output for a seed is promised stable across its releases
//! (rand's `StdRng` is documented as free to change its algorithm). The distributions drawn
//! from it (rand's uniform ranges, rand_distr's `Normal`) keep their values within their major
//! versions, which Cargo.toml pins; `tests/core/seeds.rs` pins drawn values so that a change
//! of any of them is seen.

/// The generator of every seeded stream (`SeededRng::seed_from_u64(seed)`).
pub type SeededRng = rand_chacha::ChaCha12Rng;
