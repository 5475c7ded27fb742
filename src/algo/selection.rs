//! Roulette-wheel selection over a minimised fitness.
//!
//! The wheel needs weights that grow as fitness falls. Equation 4 is a sum of
//! non-negative penalties whose zero is the perfect drone (at the goal, unharmed, having
//! used no power and no cycles), so individual i gets the usual mapping for a minimised
//! fitness, `w_i = 1 / (1 + f_i)`: a drone half as costly gets about twice the slice, and
//! no drone gets none. (A linear mapping, `f_max − f_i`, was tried while calibrating: it
//! drives the average onto the best within a few generations, far faster than Figure 5
//! shows.)

use rand::RngExt;

use super::rng::Rng;

/// The wheel's weight for a fitness (minimised, at least 0): `1 / (1 + f)`.
pub fn roulette_weight(fitness: f64) -> f64 {
    1.0 / (1.0 + fitness.max(0.0))
}

/// The wheel's weights for `fitness` (minimised, at least 0): `1 / (1 + f)`.
pub fn roulette_weights(fitness: &[f64]) -> Vec<f64> {
    fitness.iter().map(|&f| roulette_weight(f)).collect()
}

/// Spins the wheel `count` times; returns the indices drawn.
pub fn roulette(fitness: &[f64], count: usize, rng: &mut Rng) -> Vec<usize> {
    let weights = roulette_weights(fitness);
    let mut cumulative = Vec::with_capacity(weights.len());
    let mut total = 0.0;
    for w in &weights {
        total += w;
        cumulative.push(total);
    }
    (0..count)
        .map(|_| {
            let r = rng.random::<f64>() * total;
            cumulative
                .partition_point(|&c| c <= r)
                .min(weights.len() - 1)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::algo::rng::{Op, Streams};

    #[test]
    fn weights_favour_low_fitness() {
        let w = roulette_weights(&[0.0, 1.0, 3.0, 99.0]);
        assert_eq!(w, vec![1.0, 0.5, 0.25, 0.01]);
    }

    #[test]
    fn draws_follow_the_weights() {
        let mut rng = Streams::new(1).rng(0, 0, Op::Select);
        // Weights 1/2, 1/3, 1/4, 1/6: shares 6 : 4 : 3 : 2 of 15.
        let picks = roulette(&[1.0, 2.0, 3.0, 5.0], 150_000, &mut rng);
        let mut counts = [0usize; 4];
        for p in picks {
            counts[p] += 1;
        }
        for (c, share) in counts.iter().zip([6.0, 4.0, 3.0, 2.0]) {
            let want = 150_000.0 * share / 15.0;
            assert!((*c as f64 - want).abs() < want * 0.05, "{counts:?}");
        }
    }
}
