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
    for &i in hits {
        let (g, at) = (i as usize / n, i as usize % n);
        if origins[g] != Origin::CHANGED && at < orf_length(&alleles[g * n..(g + 1) * n]) {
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
    (from, to): (usize, usize),
    origins: [&mut [Origin]; 2],
) {
    let n = shape.gene_len();
    let [oa, ob] = origins;
    for g in 0..shape.genes() {
        let (s, e) = (g * n, (g + 1) * n);
        if from <= s && e <= to {
            std::mem::swap(&mut oa[g], &mut ob[g]);
        } else if from < e && s < to {
            // Within the gene, alleles s' .. e' were exchanged.
            let (cs, ce) = (from.max(s) - s, to.min(e) - s);
            let (was_a, was_b) = (oa[g], ob[g]);
            for (c, o) in [(0, &mut oa[g]), (1, &mut ob[g])] {
                let orf = orf_length(&children[c][s..e]);
                let (own, other) = if c == 0 {
                    (was_a, was_b)
                } else {
                    (was_b, was_a)
                };
                *o = if cs > 0 && orf <= cs {
                    own
                } else if cs == 0 && orf <= ce {
                    other
                } else {
                    Origin::CHANGED
                };
            }
        }
    }
}

/// Every gene changed: compile the whole drone.
pub fn all_changed(genes: usize) -> Vec<Origin> {
    vec![Origin::CHANGED; genes]
}
