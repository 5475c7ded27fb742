//! The population store's copies: the run copy (`Writer::copy_run`, which
//! `survivors::assemble` uses for the members a ranked population keeps side by side)
//! against drone-by-drone copies, and the whole-store copy a checkpoint takes
//! (shared, copy on write), and the store's round trip, record reuse and size.

use immunooptidrone::algo::operators::Alphabet;
use immunooptidrone::algo::rng::{Op, Streams};
use immunooptidrone::genome::program::{ProgramBatch, Programs};
use immunooptidrone::genome::store::{all_changed, Genomes, Origin, SEGMENT};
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

/// The checkpoint's copy (`Clone`) shares the store's buffers, copy on write: the copy
/// keeps what the store held however the store is rebuilt, rewritten or edited after it,
/// and a store that no copy shares any more is written in place, not copied.
#[test]
fn copies_share_until_written_and_never_see_a_change() {
    let shape = Shape::new(7, 4).unwrap();
    let pop = random(shape, 3 * SEGMENT + 5);
    let mut rev: Vec<Chromosome> = pop[..SEGMENT / 2].to_vec();
    rev.reverse();
    let check = |a: &Genomes, b: &[Chromosome]| {
        let whole = store_of(shape, b);
        assert_eq!(a.len(), b.len());
        for (d, c) in b.iter().enumerate() {
            assert_eq!(&a.chromosome(d), c);
            assert_eq!(a.codes(d), whole.codes(d));
            assert_eq!(a.program(d), whole.program(d));
            assert_eq!(a.nodes(d), whole.nodes(d));
            assert_eq!(a.constants(d), whole.constants(d));
        }
    };
    let origins = all_changed(shape.genes());
    let rebuild = |g: &mut Genomes, from: &[Chromosome]| {
        g.rebuild(&Genomes::segment_lens(from.len()), |_, first, w| {
            for c in &from[first..first + (from.len() - first).min(SEGMENT)] {
                w.push(c.alleles(), &origins, None);
            }
        });
    };

    // Rebuilt while a copy is held: the copy keeps the old drones.
    let mut g = store_of(shape, &pop);
    let copy = g.clone();
    assert!(g.is_shared() && copy.is_shared());
    rebuild(&mut g, &rev);
    assert!(!g.is_shared() && !copy.is_shared());
    check(&copy, &pop);
    check(&g, &rev);

    // Rewritten in place while a copy is held (every segment reversed).
    let copy = g.clone();
    g.rewrite(|_, _, w, old| {
        for i in (0..old.len()).rev() {
            old.copy_to(i, w);
        }
    });
    check(&copy, &rev);
    let mut back = rev.clone();
    back.reverse();
    check(&g, &back);

    // One drone replaced while two copies are held.
    let (a, b) = (g.clone(), g.clone());
    g.replace(0, &copy, 1);
    check(&a, &back);
    check(&b, &back);
    let mut edited = back.clone();
    edited[0] = rev[1].clone();
    check(&g, &edited);

    // No copy left: written in place, in the buffers it had.
    drop((a, b, copy));
    assert!(!g.is_shared());
    let before = g.heap_bytes();
    rebuild(&mut g, &rev);
    check(&g, &rev);
    assert_eq!(g.heap_bytes(), before);
}

#[test]
fn round_trips_and_compiles_like_the_batch() {
    let shape = Shape::new(7, 4).unwrap();
    let pop = random(shape, 2 * SEGMENT + 17);
    let g = store_of(shape, &pop);
    assert_eq!(g.len(), pop.len());
    let batch = ProgramBatch::new(shape, &pop);
    for (d, c) in pop.iter().enumerate() {
        assert_eq!(&g.chromosome(d), c);
        assert_eq!(g.program(d), batch.program(d));
        assert_eq!(g.nodes(d), batch.nodes(d));
    }
}

#[test]
fn reused_records_equal_compiled_ones() {
    let shape = Shape::new(9, 3).unwrap();
    let pop = random(shape, 300);
    let src = store_of(shape, &pop);
    // Each child: drone d's genes in reverse order, records reused by origin.
    let mut kids = Genomes::new(shape);
    kids.rebuild(&[pop.len()], |_, _, w| {
        let n = shape.gene_len();
        for (d, c) in pop.iter().enumerate() {
            let mut a = Vec::new();
            let mut o = Vec::new();
            for g in (0..shape.genes()).rev() {
                a.extend_from_slice(&c.alleles()[g * n..(g + 1) * n]);
                o.push(Origin::of(d, g));
            }
            w.push(&a, &o, Some(&src));
        }
    });
    for d in 0..pop.len() {
        let c = kids.chromosome(d);
        let b = ProgramBatch::new(shape, std::slice::from_ref(&c));
        assert_eq!(kids.program(d), b.program(0));
        assert_eq!(kids.nodes(d), b.nodes(0));
    }
}

#[test]
fn rewrite_and_copy_keep_drones_whole() {
    let shape = Shape::new(5, 5).unwrap();
    let pop = random(shape, SEGMENT + 5);
    let mut g = store_of(shape, &pop);
    let other = g.clone();
    // Reverse every segment in place.
    g.rewrite(|_, _, w, old| {
        for i in (0..old.len()).rev() {
            old.copy_to(i, w);
        }
    });
    assert_eq!(g.chromosome(0), pop[SEGMENT - 1]);
    assert_eq!(g.chromosome(SEGMENT), pop[SEGMENT + 4]);
    assert!(g.same(SEGMENT - 1, &other, 0));
    assert!(!g.same(0, &other, 0) || pop[0] == pop[SEGMENT - 1]);
    let mut h = Genomes::new(shape);
    h.rebuild(&[3], |_, _, w| {
        for d in [4, 0, SEGMENT + 2] {
            w.copy(&other, d);
        }
    });
    assert_eq!(h.chromosome(0), pop[4]);
    assert_eq!(h.program(2), other.program(SEGMENT + 2));
    assert_eq!(h.chromosome(1), pop[0]);
}

#[test]
fn compact_at_30_by_5() {
    // The resident bytes a drone needs at Table 2's shape stay well under 2 KB.
    let shape = Shape::new(30, 5).unwrap();
    let pop = random(shape, 4 * SEGMENT);
    let g = store_of(shape, &pop);
    let per = g.heap_bytes() / pop.len();
    // About 1.2 KB measured; with its id and evaluation a drone stays within 2 KB.
    assert!(per < 1500, "{per} bytes per drone");
    let member = per + 8 + std::mem::size_of::<immunooptidrone::eval::Evaluation>();
    assert!(member <= 2048, "{member} bytes per member");
}
