//! Property tests of the genetic operators: lengths kept, tails stay terminals, and only
//! the chosen genes or positions change.

use immunooptidrone::algo::operators::{
    mutate, recombine, transpose_gene, transpose_root, Alphabet, Recombination,
};
use immunooptidrone::algo::rng::{Op, Streams};
use immunooptidrone::algo::selection::roulette;
use immunooptidrone::genome::{Chromosome, Shape, Symbol};
use proptest::prelude::*;

fn random(shape: Shape, seed: u64, who: u64) -> Chromosome {
    Alphabet::default().chromosome(shape, &mut Streams::new(seed).rng(0, who, Op::Init))
}

fn shapes() -> impl Strategy<Value = Shape> {
    (1usize..=12, 1usize..=10).prop_map(|(g, h)| Shape::new(g, h).unwrap())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn random_chromosomes_are_valid(shape in shapes(), seed in any::<u64>()) {
        let c = random(shape, seed, 0);
        prop_assert!(c.is_valid());
        prop_assert_eq!(c.alleles().len(), shape.genes() * (shape.head() * 4 + 1));
    }

    #[test]
    fn mutation_keeps_shape_and_changes_at_most_what_it_counts(
        shape in shapes(), seed in any::<u64>(), rate in 0.0f64..=1.0,
    ) {
        let before = random(shape, seed, 0);
        let mut after = before.clone();
        let n = mutate(&mut after, rate, &Alphabet::default(), &mut Streams::new(seed).rng(1, 0, Op::Mutate));
        prop_assert!(after.is_valid());
        let changed = before.alleles().iter().zip(after.alleles()).filter(|(a, b)| a != b).count();
        prop_assert!(changed <= n);
        if rate == 0.0 {
            prop_assert_eq!(&after, &before);
        }
    }

    #[test]
    fn recombination_swaps_only_its_range(
        shape in shapes(), seed in any::<u64>(), two in any::<bool>(),
    ) {
        let (a0, b0) = (random(shape, seed, 0), random(shape, seed, 1));
        let (mut a, mut b) = (a0.clone(), b0.clone());
        let op = if two { Recombination::TwoPoint } else { Recombination::OnePoint };
        let (from, to) = recombine(&mut a, &mut b, op, &mut Streams::new(seed).rng(1, 0, Op::Recombine));
        prop_assert!(a.is_valid() && b.is_valid());
        prop_assert!(from <= to && to <= shape.len());
        if !two { prop_assert_eq!(to, shape.len()); }
        for i in 0..shape.len() {
            if (from..to).contains(&i) {
                prop_assert_eq!(a.alleles()[i], b0.alleles()[i]);
                prop_assert_eq!(b.alleles()[i], a0.alleles()[i]);
            } else {
                prop_assert_eq!(a.alleles()[i], a0.alleles()[i]);
                prop_assert_eq!(b.alleles()[i], b0.alleles()[i]);
            }
        }
    }

    #[test]
    fn gene_transposition_moves_one_gene_to_the_front(shape in shapes(), seed in any::<u64>()) {
        let before = random(shape, seed, 0);
        let mut after = before.clone();
        let moved = transpose_gene(&mut after, &mut Streams::new(seed).rng(1, 0, Op::Transpose));
        prop_assert!(after.is_valid());
        match moved {
            None => {
                prop_assert_eq!(shape.genes(), 1);
                prop_assert_eq!(&after, &before);
            }
            Some(g) => {
                prop_assert!(g >= 1 && g < shape.genes());
                // The gene is at the front, deleted where it was; the others keep their order.
                let mut want: Vec<&[_]> = vec![before.gene(g)];
                want.extend((0..shape.genes()).filter(|&i| i != g).map(|i| before.gene(i)));
                let got: Vec<&[_]> = after.genes().collect();
                prop_assert_eq!(got, want);
            }
        }
    }

    #[test]
    fn root_transposition_changes_one_head_only(shape in shapes(), seed in any::<u64>()) {
        let before = random(shape, seed, 0);
        let mut after = before.clone();
        let r = transpose_root(&mut after, &mut Streams::new(seed).rng(1, 0, Op::Transpose));
        prop_assert!(after.is_valid());
        let h = shape.head();
        match r {
            None => prop_assert_eq!(&after, &before),
            Some((g, start, len)) => {
                prop_assert!((1..=3).contains(&len));
                for i in 0..shape.genes() {
                    if i != g {
                        prop_assert_eq!(after.gene(i), before.gene(i));
                    }
                }
                let (old, new) = (before.gene(g), after.gene(g));
                // The tail is untouched; the head starts with the transposon, a function,
                // followed by the old head shifted right and cut at the head's end.
                prop_assert_eq!(&new[h..], &old[h..]);
                prop_assert!(new[0].symbol.is_function());
                let seq = &old[start..start + len];
                let keep = h.saturating_sub(len);
                prop_assert_eq!(&new[..len.min(h)], &seq[..len.min(h)]);
                prop_assert_eq!(&new[len.min(h)..h], &old[..keep]);
            }
        }
    }

    #[test]
    fn roulette_draws_indices_in_range(fit in prop::collection::vec(0.0f64..1e6, 1..50), seed in any::<u64>()) {
        let picks = roulette(&fit, 100, &mut Streams::new(seed).rng(0, 0, Op::Select));
        prop_assert_eq!(picks.len(), 100);
        prop_assert!(picks.iter().all(|&i| i < fit.len()));
    }
}

#[test]
fn tails_never_receive_functions_even_at_full_mutation() {
    let shape = Shape::new(5, 6).unwrap();
    for seed in 0..200 {
        let mut c = random(shape, seed, 0);
        mutate(
            &mut c,
            1.0,
            &Alphabet::default(),
            &mut Streams::new(seed).rng(1, 0, Op::Mutate),
        );
        for (i, a) in c.alleles().iter().enumerate() {
            if !shape.is_head(i) {
                assert!(!a.symbol.is_function());
            }
        }
    }
}

#[test]
fn constants_move_by_a_tenth_or_are_regenerated() {
    // Mutated at rate 1, an allele that stays a constant is moved by ±0.1 or regenerated;
    // either way constants stay on the paper's 0.1 grid.
    let shape = Shape::new(1, 1).unwrap();
    let mut stepped = 0;
    for seed in 0..400 {
        let mut c = random(shape, seed, 0);
        let before = c.clone();
        mutate(
            &mut c,
            1.0,
            &Alphabet::default(),
            &mut Streams::new(seed).rng(1, 0, Op::Mutate),
        );
        for (a, b) in before.alleles().iter().zip(c.alleles()) {
            if a.symbol == Symbol::X
                && b.symbol == Symbol::X
                && (a.constant - b.constant).abs() == 100
            {
                stepped += 1;
            }
            if b.symbol == Symbol::X {
                assert_eq!(b.constant % 100, 0);
            }
        }
    }
    assert!(stepped > 0, "some constants were moved by ±0.1");
}
