//! The diversity columns of `history.csv`: how many distinct flights a population holds
//! (distinct final fitness values, compared bit for bit) and the mean Hamming distance
//! between the alleles of a fixed-size sample of pairs of members, drawn from the run's
//! own [`Op::Diversity`] stream so that the columns are the same on every backend and
//! thread count. See docs/model.md, "Diversity columns".

use rand::RngExt;
use rayon::slice::ParallelSliceMut;

use crate::algo::rng::Op;
use crate::algo::{Population, Streams};
use crate::genome::Allele;

/// Pairs of members sampled for the mean Hamming distance (every pair where a
/// population has no more).
pub const PAIRS: usize = 256;

/// The number of distinct final fitness values (bitwise `f64`) in `pop`.
pub fn distinct_flights(pop: &Population) -> u64 {
    let mut keys: Vec<u64> = pop.evals.iter().map(|e| e.fitness.to_bits()).collect();
    keys.par_sort_unstable();
    keys.dedup();
    keys.len() as u64
}

/// Positions at which alleles `a` and `b` differ: another symbol, or the same `x` with
/// another constant (every other symbol's constant is 0).
pub fn hamming(a: &[Allele], b: &[Allele]) -> u64 {
    debug_assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .filter(|(x, y)| x.symbol != y.symbol || x.constant != y.constant)
        .count() as u64
}

/// The pairs of members of a population of `n` whose distances are averaged in
/// `generation`: every pair `i < j` where there are at most [`PAIRS`], else [`PAIRS`]
/// pairs of two distinct members drawn from `streams`' [`Op::Diversity`] stream (with
/// replacement).
pub fn sample_pairs(n: usize, streams: Streams, generation: u64) -> Vec<(usize, usize)> {
    if n < 2 {
        return Vec::new();
    }
    if n * (n - 1) / 2 <= PAIRS {
        return (0..n)
            .flat_map(|i| (i + 1..n).map(move |j| (i, j)))
            .collect();
    }
    let mut rng = streams.rng(generation, 0, Op::Diversity);
    (0..PAIRS)
        .map(|_| {
            let i = rng.random_range(0..n);
            // A second member other than the first.
            let j = (i + 1 + rng.random_range(0..n - 1)) % n;
            (i, j)
        })
        .collect()
}

/// The mean Hamming distance between the alleles of [`sample_pairs`] of `pop` (0 for a
/// population of one).
pub fn mean_hamming(pop: &Population, streams: Streams, generation: u64) -> f64 {
    let pairs = sample_pairs(pop.len(), streams, generation);
    if pairs.is_empty() {
        return 0.0;
    }
    let (mut a, mut b) = (Vec::new(), Vec::new());
    let total: u64 = pairs
        .iter()
        .map(|&(i, j)| {
            pop.genomes.decode(i, &mut a);
            pop.genomes.decode(j, &mut b);
            hamming(&a, &b)
        })
        .sum();
    total as f64 / pairs.len() as f64
}

#[cfg(test)]
mod tests {
    use std::sync::atomic::AtomicBool;

    use super::*;
    use crate::eval::CpuEvaluator;
    use crate::genome::lineage::all_changed;
    use crate::genome::store::Genomes;
    use crate::genome::Symbol;
    use crate::run::{execute, RunConfig, RunError, RunState};

    /// The initial population of a small run of `population`.
    fn population(population: usize) -> Population {
        let cfg = RunConfig {
            population,
            generations: 0,
            seed: 5,
            ..RunConfig::default()
        };
        let world = cfg.world().unwrap();
        let mut eval = CpuEvaluator::with_threads(1).unwrap();
        let mut nothing = |_: &RunState| -> Result<(), RunError> { Ok(()) };
        let stop = AtomicBool::new(false);
        execute(&cfg, &world, &mut eval, None, &stop, &mut nothing)
            .unwrap()
            .population
    }

    #[test]
    fn distinct_flights_compare_fitness_bit_for_bit() {
        let mut pop = population(8);
        let fitness = [3.5, 1.0, 3.5, 2.0, 0.0, -0.0, 1.0, 3.5];
        for (e, f) in pop.evals.iter_mut().zip(fitness) {
            e.fitness = f;
        }
        // 3.5, 1.0, 2.0, 0.0 and -0.0 (another bit pattern).
        assert_eq!(distinct_flights(&pop), 5);
        for e in &mut pop.evals {
            e.fitness = 7.25;
        }
        assert_eq!(distinct_flights(&pop), 1);
    }

    #[test]
    fn hamming_counts_symbols_and_constants_that_differ() {
        let pop = population(4);
        let shape = pop.genomes.shape();
        let mut a = Vec::new();
        pop.genomes.decode(0, &mut a);
        // Three tail positions of the first gene (terminals, so any terminal is valid).
        let h = shape.head();
        a[h] = Allele::symbol(Symbol::A);
        a[h + 1] = Allele::constant(5);
        a[h + 2] = Allele::constant(5);
        let mut b = a.clone();
        b[h] = Allele::symbol(Symbol::B);
        b[h + 1] = Allele::constant(7);
        assert_eq!(hamming(&a, &a), 0);
        assert_eq!(hamming(&a, &b), 2);
        // x against a symbol differs once, whatever the constant.
        b[h + 2] = Allele::symbol(Symbol::C);
        assert_eq!(hamming(&a, &b), 3);
        // Through the store: a population of those two has every pair, (0, 1), at 3.
        let mut two = Population::new(shape);
        let origins = all_changed(shape.genes());
        two.genomes.rebuild(&[2], |_, _, w| {
            w.push(&a, &origins, None);
            w.push(&b, &origins, None);
        });
        two.ids = vec![0, 1];
        two.evals = pop.evals[..2].to_vec();
        assert_eq!(mean_hamming(&two, Streams::new(1), 0), 3.0);
        // Copies of one drone are at 0.
        let mut same = Genomes::new(shape);
        same.rebuild(&[4], |_, _, w| {
            for _ in 0..4 {
                w.copy(&pop.genomes, 1);
            }
        });
        let copies = Population {
            genomes: same,
            ..pop.clone()
        };
        assert_eq!(mean_hamming(&copies, Streams::new(1), 0), 0.0);
        assert!(mean_hamming(&pop, Streams::new(1), 0) > 0.0);
    }

    #[test]
    fn pairs_are_every_pair_or_a_seeded_sample() {
        assert!(sample_pairs(1, Streams::new(1), 0).is_empty());
        // 23 members have 253 pairs: all of them.
        let all = sample_pairs(23, Streams::new(1), 0);
        assert_eq!(all.len(), 253);
        assert!(all.iter().all(|&(i, j)| i < j && j < 23));
        // 24 have 276: a sample of 256, the same for the same seed and generation.
        let s = Streams::new(1);
        let a = sample_pairs(1000, s, 3);
        assert_eq!(a.len(), PAIRS);
        assert!(a.iter().all(|&(i, j)| i != j && i < 1000 && j < 1000));
        assert_eq!(a, sample_pairs(1000, s, 3));
        assert_ne!(a, sample_pairs(1000, s, 4));
        assert_ne!(a, sample_pairs(1000, Streams::new(2), 3));
        assert_ne!(a, sample_pairs(1000, s.island(1), 3));
        assert_eq!(sample_pairs(24, s, 0).len(), PAIRS);
    }
}
