//! The population store's copies: the run copy (`Writer::copy_run`, which
//! `survivors::assemble` uses for the members a ranked population keeps side by side)
//! against drone-by-drone copies, and the whole-store copy a checkpoint takes.

use immunooptidrone::algo::operators::Alphabet;
use immunooptidrone::algo::rng::{Op, Streams};
use immunooptidrone::genome::program::Programs;
use immunooptidrone::genome::store::{all_changed, Genomes, SEGMENT};
use immunooptidrone::genome::{Chromosome, Shape};

fn random(shape: Shape, n: usize) -> Vec<Chromosome> {
    let s = Streams::new(3);
    (0..n)
        .map(|i| Alphabet::default().chromosome(shape, &mut s.rng(0, i as u64, Op::Init)))
        .collect()
}

fn store_of(shape: Shape, pop: &[Chromosome]) -> Genomes {
    let mut g = Genomes::new(shape);
    let origins = all_changed(shape.genes());
    g.rebuild(&Genomes::segment_lens(pop.len()), |_, first, w| {
        for c in &pop[first..first + (pop.len() - first).min(SEGMENT)] {
            w.push(c.alleles(), &origins, None);
        }
    });
    g
}

#[test]
fn a_run_copies_as_drone_by_drone_copies_do() {
    let shape = Shape::new(4, 3).unwrap();
    let pop = random(shape, 3 * SEGMENT + 11);
    let src = store_of(shape, &pop);
    // Runs across segment boundaries, of one drone, from the start and to the end,
    // in a store of uneven segments.
    let runs = [
        (SEGMENT - 5, 12),
        (0, 1),
        (7, 0),
        (2 * SEGMENT - 1, SEGMENT + 2),
        (pop.len() - 3, 3),
    ];
    let total: usize = runs.iter().map(|r| r.1).sum();
    let lens = [total / 3, total - total / 3];
    let fill = |by_run: bool| {
        let mut g = Genomes::new(shape);
        let flat: Vec<usize> = runs.iter().flat_map(|&(d, n)| d..d + n).collect();
        g.rebuild(&lens, |_, first, w| {
            let mine = &flat[first..first + lens[usize::from(first > 0)]];
            if by_run {
                // Cut the segment's drones back into runs of consecutive indices.
                let mut k = 0;
                while k < mine.len() {
                    let mut n = 1;
                    while k + n < mine.len() && mine[k + n] == mine[k] + n {
                        n += 1;
                    }
                    w.copy_run(&src, mine[k], n);
                    k += n;
                }
            } else {
                for &d in mine {
                    w.copy(&src, d);
                }
            }
        });
        (g, flat)
    };
    let ((runs_g, flat), (one_g, _)) = (fill(true), fill(false));
    assert_eq!(runs_g.len(), total);
    for (k, &d) in flat.iter().enumerate() {
        assert_eq!(runs_g.chromosome(k), pop[d]);
        assert_eq!(runs_g.program(k), one_g.program(k));
        assert_eq!(runs_g.program(k), src.program(d));
        assert_eq!(runs_g.nodes(k), src.nodes(d));
        assert_eq!(runs_g.constants(k), src.constants(d));
    }
}

/// The checkpoint's copy (`Clone` and `clone_from`, made in parallel over segments and
/// runs of codes) is whole whether the copy's buffers were empty, larger, smaller or of
/// the same length.
#[test]
fn parallel_copies_are_whole_whatever_the_buffers_held() {
    let shape = Shape::new(7, 4).unwrap();
    let pop = random(shape, 3 * SEGMENT + 5);
    let big = store_of(shape, &pop);
    let mut rev: Vec<Chromosome> = pop[..SEGMENT / 2].to_vec();
    rev.reverse();
    let small = store_of(shape, &rev);
    let shifted = store_of(shape, &pop[1..SEGMENT / 2 + 1]);
    let check = |a: &Genomes, b: &Genomes| {
        assert_eq!(a.len(), b.len());
        for d in 0..a.len() {
            assert_eq!(a.chromosome(d), b.chromosome(d));
            assert_eq!(a.codes(d), b.codes(d));
            assert_eq!(a.program(d), b.program(d));
            assert_eq!(a.nodes(d), b.nodes(d));
            assert_eq!(a.constants(d), b.constants(d));
        }
    };
    check(&big.clone(), &big);
    let mut into = small.clone();
    into.clone_from(&big); // grows: new segments and codes
    check(&into, &big);
    into.clone_from(&small); // shrinks
    check(&into, &small);
    into.clone_from(&shifted); // the same length: copied in place
    check(&into, &shifted);
    assert_ne!(small.chromosome(0), shifted.chromosome(0));
}
