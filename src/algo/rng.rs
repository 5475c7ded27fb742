//! Random streams. Every random draw of a run comes from its seed through ChaCha8, split
//! into independent streams by generation, individual and operator, so a run is the same
//! whatever the thread count, the backend or the order in which streams are used.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The generator every stream uses.
pub type Rng = ChaCha8Rng;

/// What a stream is drawn for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u64)]
pub enum Op {
    /// Random chromosomes of the initial population.
    Init = 1,
    /// Roulette-wheel selection.
    Select = 2,
    /// Recombination of a pair.
    Recombine = 3,
    /// Mutation of one individual.
    Mutate = 4,
    /// Transposition of one individual.
    Transpose = 5,
    /// Hypermutation of one clone.
    Hypermutate = 6,
    /// New random lymphocytes replacing the worst.
    Replace = 7,
    /// Anything else drawn once per generation.
    Misc = 8,
    /// Where an island's emigrants go (the `random` topology).
    Migrate = 9,
    /// The pairs of members whose alleles `history.csv`'s diversity columns compare
    /// (drawn by the run layer; no operator's draws depend on it).
    Diversity = 10,
    /// A config's random scenario sets (`[scenarios.train]`, `[scenarios.test]`), drawn
    /// once before a run: generation 0, individual 0 for the training set, 1 for the test
    /// set. No operator draws from it, so adding sets changes no other draw.
    Scenarios = 11,
}

/// The run's seed, from which every stream is derived.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Streams {
    seed: u64,
}

/// SplitMix64's finaliser: a bijective mix of 64 bits.
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

impl Streams {
    /// Streams of `seed`.
    pub fn new(seed: u64) -> Streams {
        Streams { seed }
    }

    /// The seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The streams of island `island` of a run with these streams: island 0's are the
    /// run's own (so one island is the single-population run), island i's come from the
    /// seed mixed with i.
    pub fn island(&self, island: u64) -> Streams {
        if island == 0 {
            *self
        } else {
            Streams {
                seed: mix(mix(self.seed) ^ mix(island)),
            }
        }
    }

    /// The generator for `op` on `individual` in `generation`.
    pub fn rng(&self, generation: u64, individual: u64, op: Op) -> Rng {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let stream = mix(mix(mix(generation) ^ individual) ^ (op as u64));
        rng.set_stream(stream);
        rng
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngExt;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let s = Streams::new(7);
        let a: u64 = s.rng(3, 4, Op::Mutate).random();
        let b: u64 = s.rng(3, 4, Op::Mutate).random();
        let c: u64 = s.rng(3, 5, Op::Mutate).random();
        let d: u64 = s.rng(4, 4, Op::Mutate).random();
        let e: u64 = s.rng(3, 4, Op::Transpose).random();
        let f: u64 = Streams::new(8).rng(3, 4, Op::Mutate).random();
        assert_eq!(a, b);
        for x in [c, d, e, f] {
            assert_ne!(a, x);
        }
    }
}
