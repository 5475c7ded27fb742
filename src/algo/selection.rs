//! Roulette-wheel selection over a minimised fitness.
//!
//! The wheel needs weights that grow as fitness falls. Equation 4 is a sum of
//! non-negative penalties whose zero is the perfect drone (at the goal, unharmed, having
//! used no power and no cycles), so individual i gets the usual mapping for a minimised
//! fitness, `w_i = 1 / (1 + f_i)`: a drone half as costly gets about twice the slice, and
//! no drone gets none. (A linear mapping, `f_max − f_i`, was tried while calibrating: it
//! drives the average onto the best within a few generations, far faster than Figure 5
//! shows.)
//!
//! The wheel is an alias table ([`Wheel`]), so a spin costs one draw and two lookups.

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

/// The roulette wheel as an alias table (Walker, Vose): one draw picks a slot and, by a
/// comparison with the slot's share, either its own index or its alias, each index with
/// probability proportional to its weight, in constant time.
#[derive(Clone, Debug)]
pub struct Wheel {
    share: Vec<f64>,
    alias: Vec<u32>,
}

impl Wheel {
    /// The wheel for `weights` (positive, finite). Built in one deterministic pass.
    pub fn new(weights: impl ExactSizeIterator<Item = f64>) -> Wheel {
        let n = weights.len();
        let mut share: Vec<f64> = weights.collect();
        let total: f64 = share.iter().sum();
        for s in &mut share {
            *s = *s * n as f64 / total;
        }
        let mut alias: Vec<u32> = (0..n as u32).collect();
        let (mut small, mut large): (Vec<u32>, Vec<u32>) =
            (0..n as u32).partition(|&i| share[i as usize] < 1.0);
        while let (Some(&s), Some(&l)) = (small.last(), large.last()) {
            small.pop();
            alias[s as usize] = l;
            share[l as usize] -= 1.0 - share[s as usize];
            if share[l as usize] < 1.0 {
                large.pop();
                small.push(l);
            }
        }
        // What is left is 1 up to rounding.
        for i in small.into_iter().chain(large) {
            share[i as usize] = 1.0;
        }
        Wheel { share, alias }
    }

    /// Spins the wheel once.
    pub fn spin(&self, rng: &mut Rng) -> usize {
        let n = self.share.len();
        let u = rng.random::<f64>() * n as f64;
        let i = (u as usize).min(n - 1);
        if u - (i as f64) < self.share[i] {
            i
        } else {
            self.alias[i] as usize
        }
    }
}

/// Spins the wheel of `fitness` `count` times from one stream; returns the indices drawn.
/// (GEP spins a [`Wheel`] from each family's own stream.)
pub fn roulette(fitness: &[f64], count: usize, rng: &mut Rng) -> Vec<usize> {
    let wheel = Wheel::new(fitness.iter().map(|&f| roulette_weight(f)));
    (0..count).map(|_| wheel.spin(rng)).collect()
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
