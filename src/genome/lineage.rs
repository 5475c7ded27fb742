//! Lineage rules: where a child's gene came from ([`Origin`]), and how mutation and
//! recombination change it. A gene whose open reading frame is unchanged since a parent
//! keeps that parent's compiled record ([`super::store::Writer::push`] copies it instead
//! of compiling the gene again); these rules decide when a frame is unchanged.

use super::{orf_length, Allele, Shape};

/// Where a child's gene came from, for reusing its compiled record: the drone and gene of
/// the source store whose alleles it still holds unchanged, or [`Origin::CHANGED`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Origin(pub u64);

impl Origin {
    /// A gene that must be compiled.
    pub const CHANGED: Origin = Origin(u64::MAX);

    /// Gene `gene` of drone `drone` of the source, unchanged.
    pub fn of(drone: usize, gene: usize) -> Origin {
        Origin((drone as u64) << 16 | gene as u64)
    }

    /// The source's drone and gene, or `None` for [`Origin::CHANGED`].
    pub(super) fn parts(self) -> Option<(usize, usize)> {
        (self != Origin::CHANGED).then_some(((self.0 >> 16) as usize, (self.0 & 0xffff) as usize))
    }
}

/// Updates `origins` after mutation hit the alleles at `hits` (positions in the
/// chromosome): a gene keeps its origin only if every hit in it lies past its open reading
/// frame, which then (and so its compiled record) is unchanged.
pub fn after_mutation(alleles: &[Allele], shape: Shape, hits: &[u32], origins: &mut [Origin]) {
    let n = shape.gene_len();
    after_mutation_by(
        |g, _| orf_length(&alleles[g * n..(g + 1) * n]),
        shape,
        hits,
        origins,
    );
}

/// [`after_mutation`] with the genes' ORF lengths from `orf(gene, origin)`, which is
/// asked only of a gene whose origin is kept: a kept gene's open reading frame is its
/// origin's, so a caller that knows the origins' lengths (the source store's records,
/// [`super::store::Genomes::orf_of`]) need not read the child's alleles.
pub fn after_mutation_by(
    orf: impl Fn(usize, Origin) -> usize,
    shape: Shape,
    hits: &[u32],
    origins: &mut [Origin],
) {
    let n = shape.gene_len();
    // The gene that holds hit i, moved on as the hits grow (the operators report them in
    // order): no division per hit.
    let (mut g, mut start) = (0, 0);
    for &i in hits {
        let i = i as usize;
        if i < start {
            (g, start) = (i / n, i / n * n);
        }
        while i - start >= n {
            (g, start) = (g + 1, start + n);
        }
        if origins[g] != Origin::CHANGED && i - start < orf(g, origins[g]) {
            origins[g] = Origin::CHANGED;
        }
    }
}

/// Updates the origins of two children after their alleles `from .. to` were exchanged:
/// a gene wholly inside the range now holds the other parent's gene; a gene the range cuts
/// through keeps the origin of whichever parent its open reading frame lies with, if it
/// lies with one, and must be compiled otherwise.
pub fn after_recombination(
    children: [&[Allele]; 2],
    shape: Shape,
    range: (usize, usize),
    origins: [&mut [Origin]; 2],
) {
    let n = shape.gene_len();
    let orf = |c: usize, g: usize, _| orf_length(&children[c][g * n..(g + 1) * n]);
    after_recombination_by(orf, shape, range, origins);
}

/// [`after_recombination`] with the ORF lengths from `orf(child, gene, origin)`: the
/// frame of the child's gene after the exchange, asked only where `origin`, the origin
/// that the child's gene would keep, is not changed. That frame is the origin's: a
/// child cut at `s'` holds its own parent's first `s'` alleles of the gene, so its frame
/// lies within them exactly when its own parent's does, and is then that frame (Karva
/// reads a frame from its front); likewise for the other parent's alleles of a gene
/// taken from its start. So a caller that knows the origins' lengths (the source store's
/// records, [`super::store::Genomes::orf_of`]) need not read the children's alleles.
pub fn after_recombination_by(
    orf: impl Fn(usize, usize, Origin) -> usize,
    shape: Shape,
    (from, to): (usize, usize),
    origins: [&mut [Origin]; 2],
) {
    let n = shape.gene_len();
    let [oa, ob] = origins;
    // Only the genes the range touches change.
    for g in from / n..to.div_ceil(n).min(shape.genes()) {
        let (s, e) = (g * n, (g + 1) * n);
        if from <= s && e <= to {
            std::mem::swap(&mut oa[g], &mut ob[g]);
        } else {
            // Within the gene, alleles s' .. e' were exchanged: a child keeps its own
            // origin if its frame lies within its first s' alleles, or takes the other's
            // if s' is 0 and its frame lies within the e' exchanged.
            let (cs, ce) = (from.max(s) - s, to.min(e) - s);
            let (was_a, was_b) = (oa[g], ob[g]);
            let keep = |c: usize, o: Origin, within: usize| {
                if o != Origin::CHANGED && orf(c, g, o) <= within {
                    o
                } else {
                    Origin::CHANGED
                }
            };
            (oa[g], ob[g]) = if cs > 0 {
                (keep(0, was_a, cs), keep(1, was_b, cs))
            } else {
                (keep(0, was_b, ce), keep(1, was_a, ce))
            };
        }
    }
}

/// Every gene changed: compile the whole drone.
pub fn all_changed(genes: usize) -> Vec<Origin> {
    vec![Origin::CHANGED; genes]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hits_in_any_order_change_the_genes_whose_frames_they_hit() {
        let shape = Shape::new(4, 2).expect("a valid shape"); // genes of 9 alleles
        let frames = [1, 5, 9, 5];
        let orf = |g: usize, _| frames[g];
        let kept: Vec<Origin> = (0..4).map(|g| Origin::of(7, g)).collect();
        // Gene 0 hit past its frame, gene 1 within it, gene 2 at its last allele, gene 3
        // past it; then the same hits out of order.
        for hits in [[3u32, 13, 26, 33], [33, 3, 26, 13]] {
            let mut o = kept.clone();
            after_mutation_by(orf, shape, &hits, &mut o);
            assert_eq!(o, [kept[0], Origin::CHANGED, Origin::CHANGED, kept[3]]);
        }
    }
}
