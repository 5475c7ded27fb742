//! Breeding in packed form (`genome::packed::Packed`, which GEP's children are bred in)
//! against breeding the same chromosomes as alleles: the same operators with the same
//! draws give the same chromosomes, the same hits and the same lineage, whatever the
//! shape, rates and operators; and the packed counts and edits they rest on agree with
//! reading the alleles one by one.

use immunooptidrone::algo::operators::{
    mutate_alleles, recombine_alleles, recombine_packed, transpose_gene_alleles,
    transpose_root_alleles, Alphabet, Recombination,
};
use immunooptidrone::algo::rng::{Op, Streams};
use immunooptidrone::genome::packed::Packed;
use immunooptidrone::genome::store::{
    after_mutation, after_mutation_by, after_recombination, after_recombination_by, all_changed,
    Genomes, Origin,
};
use immunooptidrone::genome::{Allele, Chromosome, Shape, Symbol};
use proptest::prelude::*;

fn random(shape: Shape, seed: u64, who: u64, alphabet: &Alphabet) -> Chromosome {
    alphabet.chromosome(shape, &mut Streams::new(seed).rng(0, who, Op::Init))
}

fn packed(c: &[Allele], shape: Shape) -> Packed {
    let mut p = Packed::new(shape);
    p.set_alleles(c);
    p
}

fn same(p: &mut Packed, a: &[Allele]) -> Result<(), TestCaseError> {
    // The counts it keeps, after whatever edits came before: a count an edit left stale
    // shows here.
    for i in (0..=a.len()).rev() {
        let want = a[..i].iter().filter(|x| x.symbol == Symbol::X).count();
        prop_assert_eq!(p.x_before(i), want);
    }
    let want = packed(a, p.shape());
    prop_assert_eq!(p.codes(), want.codes());
    prop_assert_eq!(p.constants(), want.constants());
    let mut back = Vec::new();
    p.alleles_into(&mut back);
    prop_assert_eq!(back.as_slice(), a);
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn packed_breeding_is_allele_breeding(
        genes in 1usize..=8,
        head in 1usize..=12,
        seed in any::<u64>(),
        // Sparse (geometric skips), dense (a draw per allele) and every allele.
        rate in prop_oneof![0.0f64..0.125, 0.125f64..1.0, Just(1.0), Just(0.02)],
        two_point in any::<bool>(),
        root in any::<bool>(),
        // Many constants: mutations of a constant into a constant, inserts, removals.
        function_prob in prop_oneof![Just(0.5), Just(0.0), Just(1.0)],
    ) {
        let shape = Shape::new(genes, head).unwrap();
        let alphabet = Alphabet { head_function_prob: function_prob, ..Alphabet::default() };
        let op = if two_point { Recombination::TwoPoint } else { Recombination::OnePoint };
        let mut a = random(shape, seed, 0, &alphabet).alleles().to_vec();
        let mut b = random(shape, seed, 1, &alphabet).alleles().to_vec();
        let (mut pa, mut pb) = (packed(&a, shape), packed(&b, shape));
        // The parents in a store: the packed lineage reads their frames from its records.
        let mut parents = Genomes::new(shape);
        parents.rebuild(&[2], |_, _, w| {
            w.push(&a, &all_changed(genes), None);
            w.push(&b, &all_changed(genes), None);
        });
        let orf = |_: usize, o: Origin| parents.orf_of(o);
        let origins = |d: usize| (0..genes).map(|g| Origin::of(d, g)).collect::<Vec<_>>();
        let (mut oa, mut ob) = (origins(0), origins(1));
        let (mut qa, mut qb) = (origins(0), origins(1));
        let mut r1 = Streams::new(seed).rng(1, 0, Op::Mutate);
        let mut r2 = r1.clone();

        let range = recombine_alleles(&mut a, &mut b, op, &mut r1);
        prop_assert_eq!(recombine_packed(&mut pa, &mut pb, op, &mut r2), range);
        same(&mut pa, &a)?;
        same(&mut pb, &b)?;
        after_recombination([a.as_slice(), b.as_slice()], shape, range, [&mut oa, &mut ob]);
        after_recombination_by(|_, g, o| orf(g, o), shape, range, [&mut qa, &mut qb]);
        prop_assert_eq!(&oa, &qa);
        prop_assert_eq!(&ob, &qb);

        for (kid, p, o, q) in [(&mut a, &mut pa, &mut oa, &mut qa), (&mut b, &mut pb, &mut ob, &mut qb)] {
            let (mut h1, mut h2) = (Vec::new(), Vec::new());
            let n1 = mutate_alleles(kid.as_mut_slice(), shape, rate, &alphabet, &mut r1, |i| h1.push(i as u32));
            let n2 = mutate_alleles(p, shape, rate, &alphabet, &mut r2, |i| h2.push(i as u32));
            prop_assert_eq!(n1, n2);
            prop_assert_eq!(&h1, &h2);
            same(p, kid)?;
            after_mutation(kid.as_slice(), shape, &h1, o);
            after_mutation_by(orf, shape, &h2, q);
            prop_assert_eq!(&*o, &*q);
            let t1 = if root {
                transpose_root_alleles(kid, shape, &mut r1).map(|t| t.0)
            } else {
                transpose_gene_alleles(kid, shape, &mut r1)
            };
            let t2 = p.edit(|x| if root {
                transpose_root_alleles(x, shape, &mut r2).map(|t| t.0)
            } else {
                transpose_gene_alleles(x, shape, &mut r2)
            });
            prop_assert_eq!(t1, t2);
            same(p, kid)?;
            prop_assert!(Chromosome::from_alleles(shape, kid.clone()).is_some());
        }
        // The same draws, no more and no fewer.
        prop_assert_eq!(r1.next_u64(), r2.next_u64());
    }

    #[test]
    fn packed_counts_edits_and_frames_read_as_the_alleles(
        genes in 1usize..=6,
        head in 1usize..=12,
        seed in any::<u64>(),
        cuts in proptest::collection::vec(any::<u16>(), 4),
    ) {
        let shape = Shape::new(genes, head).unwrap();
        let alphabet = Alphabet::default();
        let a = random(shape, seed, 0, &alphabet).alleles().to_vec();
        let b = random(shape, seed, 1, &alphabet).alleles().to_vec();
        let len = a.len();
        let mut p = packed(&a, shape);
        let (from, to) = {
            let (x, y) = (cuts[0] as usize % (len + 1), cuts[1] as usize % (len + 1));
            (x.min(y), x.max(y))
        };
        let xs = a[from..to].iter().filter(|x| x.symbol == Symbol::X).count();
        prop_assert_eq!(p.x_before(to) - p.x_before(from), xs);
        for g in 0..genes {
            let n = shape.gene_len();
            prop_assert_eq!(p.orf_length(g), immunooptidrone::genome::orf_length(&a[g * n..(g + 1) * n]));
        }
        for (i, want) in a.iter().enumerate() {
            prop_assert_eq!(p.allele(i), *want);
        }
        // Exchanging a range, then setting one allele to another's (a constant inserted,
        // replaced or removed).
        let mut q = packed(&b, shape);
        p.exchange(&mut q, from, to);
        let (mut a2, mut b2) = (a.clone(), b.clone());
        a2[from..to].swap_with_slice(&mut b2[from..to]);
        same(&mut p, &a2)?;
        same(&mut q, &b2)?;
        let (i, j) = (cuts[2] as usize % len, cuts[3] as usize % len);
        p.set(i, b2[j]);
        a2[i] = b2[j];
        same(&mut p, &a2)?;
    }
}
