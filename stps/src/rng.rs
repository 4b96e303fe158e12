//! Derived random streams.
//!
//! Every episode (and every other consumer of randomness) gets its own RNG, seeded
//! from a hash of `(seed, iteration, index, purpose)`. Nothing shares a generator,
//! so results do not depend on thread count or scheduling, and any single
//! episode can be replayed alone.

use rand::SeedableRng;

/// The generator used everywhere in gpstps: ChaCha12, from a crate pinned to one version
/// (rand's `StdRng` is the same algorithm today, but rand documents that it may change it in
/// any release, and a seed must keep giving the same results).
pub type StpsRng = chacha20::ChaCha12Rng;

/// Purpose tags keep streams that share `(seed, iteration, index)` apart.
pub mod purpose {
    /// Episodes sampled for learning.
    pub const TRAIN: u64 = 1;
    /// Episodes sampled to evaluate final policies with stochastic actions.
    pub const EVAL_STOCHASTIC: u64 = 2;
    /// Episodes sampled to evaluate final policies with greedy actions.
    pub const EVAL_GREEDY: u64 = 3;
    /// Randomness a learner needs (minibatch order, initialisation).
    pub const LEARNER: u64 = 4;
    /// Environment noise inside an episode (derived from the episode stream).
    pub const ENV: u64 = 5;
}

/// SplitMix64 finaliser: a strong 64-bit mixer.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A 64-bit seed derived from a base seed and a path of stream coordinates.
pub fn derive_seed(seed: u64, path: &[u64]) -> u64 {
    path.iter().fold(mix(seed), |acc, &p| mix(acc ^ mix(p)))
}

/// The seed of run `seed_index` of an experiment with base seed `base_seed`.
///
/// [`derive_seed`]'s first step combines the seed and the first path entry symmetrically, so
/// `derive_seed(b, [i])` equals `derive_seed(i, [b])` and `derive_seed(k, [k])` is the same for
/// every `k`: with small base seeds, two runs of base seed `b` would repeat two runs of base
/// seed 0. The base seed is therefore mixed in after the seed index
/// (`derive_seed(derive_seed(0, [i]), [b])`), and left out when it is 0, so that base seed 0
/// keeps the seeds every published figure was made with.
pub fn run_seed(base_seed: u64, seed_index: u64) -> u64 {
    let unbased = derive_seed(0, &[seed_index]);
    if base_seed == 0 {
        unbased
    } else {
        derive_seed(unbased, &[base_seed])
    }
}

/// A generator for the stream `(seed, path...)`.
pub fn stream_rng(seed: u64, path: &[u64]) -> StpsRng {
    StpsRng::seed_from_u64(derive_seed(seed, path))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_differ_and_repeat() {
        let a = derive_seed(1, &[0, 0, purpose::TRAIN]);
        let b = derive_seed(1, &[0, 1, purpose::TRAIN]);
        let c = derive_seed(2, &[0, 0, purpose::TRAIN]);
        assert_ne!(a, b);
        assert_ne!(a, c);
        assert_eq!(a, derive_seed(1, &[0, 0, purpose::TRAIN]));
        // Order of the path matters.
        assert_ne!(derive_seed(1, &[0, 1]), derive_seed(1, &[1, 0]));
    }

    #[test]
    fn streams_equal_rands_std_rng_of_this_version() {
        use rand::{Rng, RngExt};
        // The figures published before the generator was pinned were made with rand's
        // `StdRng` (ChaCha12 in rand 0.10): the pinned generator gives the same streams.
        for seed in [0, 1, 42, u64::MAX] {
            let mut pinned = StpsRng::seed_from_u64(seed);
            let mut std = rand::rngs::StdRng::seed_from_u64(seed);
            for _ in 0..100 {
                assert_eq!(pinned.next_u64(), std.next_u64());
            }
            assert_eq!(pinned.random::<f64>(), std.random::<f64>());
            assert_eq!(pinned.random_range(0..7u32), std.random_range(0..7u32));
        }
    }

    #[test]
    fn run_seeds_of_different_base_seeds_never_coincide() {
        let mut seen = std::collections::HashMap::new();
        for base in (0..64).chain([1000, u64::MAX]) {
            for index in 0..64 {
                let s = run_seed(base, index);
                if let Some(prev) = seen.insert(s, (base, index)) {
                    panic!("run ({base}, {index}) has the seed of run {prev:?}");
                }
            }
        }
        // Base seed 0 keeps the derivation the shipped results were made with.
        for index in 0..64 {
            assert_eq!(run_seed(0, index), derive_seed(0, &[index]));
        }
    }
}
