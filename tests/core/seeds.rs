//! The seeded streams are pinned: the first draws of the generator and of the two
//! distributions the program draws from, for the seeds it uses. Snapshots, the campaign, the
//! calibration goals and the README's tables hang on these streams; a dependency update that
//! changes one fails here first, by name, instead of as a drift elsewhere.

use rand::{Rng, RngCore, SeedableRng};
use rand_distr::{Distribution, Normal};
use robust_servo_core::seeded::SeededRng;

#[test]
fn the_generator_gives_the_same_first_words_for_a_seed() {
    // CAMPAIGN_SEED (2002) and the conservatism ladder's seed (1).
    let words = |seed| {
        let mut rng = SeededRng::seed_from_u64(seed);
        [rng.next_u64(), rng.next_u64()]
    };
    let (a, b) = (words(2002), words(1));
    assert_eq!(a, PINNED_2002);
    assert_eq!(b, PINNED_1);
    assert_ne!(a, b, "two seeds, two streams");
}

#[test]
fn the_uniform_and_normal_draws_are_pinned() {
    let mut rng = SeededRng::seed_from_u64(1);
    let u: f64 = rng.random_range(0.0..=1.0);
    let normal = Normal::new(0.0, 1.0).unwrap();
    let z = normal.sample(&mut rng);
    assert_eq!((u, z), PINNED_DRAWS);
    // A property besides: a uniform draw in its range, a normal draw of ordinary size.
    assert!((0.0..=1.0).contains(&u) && z.abs() < 6.0);
}

/// The values drawn on 2026-12-17 (rand_chacha 0.9.0, rand 0.9.5, rand_distr 0.5), the
/// same as rand 0.9's StdRng gave (a ChaCha12 too), so no stream of the program changed.
const PINNED_2002: [u64; 2] = [8620108176217478461, 11913956877012802391];
const PINNED_1: [u64; 2] = [17971643333364160609, 12751046405260142922];
const PINNED_DRAWS: (f64, f64) = (0.9742447372584027, 0.740667540660361);
