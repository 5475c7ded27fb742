//! The flat buffer layout that both evaluators read: one `u32` node word per allele (see
//! [`crate::layout`]) and one open-reading-frame length per gene.
//!
//! Two orders of the same words exist. The CPU reference reads *drone-major* buffers
//! (drone `d`'s gene `g`, node `k` at `(d · nGenes + g) · geneLen + k`), which keeps one
//! drone's program in cache. The shader reads *node-major* buffers (node `k` of gene `g`
//! of drone `d` at `(g · geneLen + k) · n + d`), so that neighbouring invocations fetch
//! neighbouring words.

use super::{orf_length, Allele, Chromosome, Shape};
use crate::layout::{OP_BITS, OP_MASK};

/// The node word of one allele.
pub fn encode(a: &Allele) -> u32 {
    ((a.constant as u32) << OP_BITS) | a.symbol.opcode()
}

/// The opcode of a node word.
pub fn opcode(word: u32) -> u32 {
    word & OP_MASK
}

/// The constant of a node word, in thousandths.
pub fn constant(word: u32) -> i32 {
    (word as i32) >> OP_BITS
}

/// A population in drone-major order.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct DroneMajor {
    /// Genes per chromosome.
    pub n_genes: usize,
    /// Alleles per gene.
    pub gene_len: usize,
    /// Node words, `(d · n_genes + g) · gene_len + k`.
    pub nodes: Vec<u32>,
    /// ORF lengths, `d · n_genes + g`.
    pub orf: Vec<u32>,
}

impl DroneMajor {
    /// Flattens chromosomes that all have `shape`.
    pub fn new(shape: Shape, population: &[Chromosome]) -> DroneMajor {
        let mut nodes = Vec::with_capacity(population.len() * shape.len());
        let mut orf = Vec::with_capacity(population.len() * shape.genes());
        for c in population {
            assert_eq!(
                c.shape(),
                shape,
                "every chromosome of a batch has one shape"
            );
            nodes.extend(c.alleles().iter().map(encode));
            orf.extend(c.genes().map(|g| orf_length(g) as u32));
        }
        DroneMajor {
            n_genes: shape.genes(),
            gene_len: shape.gene_len(),
            nodes,
            orf,
        }
    }

    /// Drones held.
    pub fn len(&self) -> usize {
        self.orf.len().checked_div(self.n_genes).unwrap_or(0)
    }

    /// Whether no drone is held.
    pub fn is_empty(&self) -> bool {
        self.orf.is_empty()
    }

    /// Drone `d`'s node words.
    pub fn drone_nodes(&self, d: usize) -> &[u32] {
        let n = self.n_genes * self.gene_len;
        &self.nodes[d * n..(d + 1) * n]
    }

    /// Drone `d`'s ORF lengths.
    pub fn drone_orf(&self, d: usize) -> &[u32] {
        &self.orf[d * self.n_genes..(d + 1) * self.n_genes]
    }
}

/// Writes `population` in node-major order into `nodes` (`(g · gene_len + k) · n + d`) and
/// `orf` (`g · n + d`), where `n = population.len()`. The buffers are resized to fit.
pub fn write_node_major(
    shape: Shape,
    population: &[Chromosome],
    nodes: &mut Vec<u32>,
    orf: &mut Vec<u32>,
) {
    let n = population.len();
    let gl = shape.gene_len();
    nodes.clear();
    nodes.resize(n * shape.len(), 0);
    orf.clear();
    orf.resize(n * shape.genes(), 0);
    for (d, c) in population.iter().enumerate() {
        assert_eq!(
            c.shape(),
            shape,
            "every chromosome of a batch has one shape"
        );
        for (g, gene) in c.genes().enumerate() {
            orf[g * n + d] = orf_length(gene) as u32;
            for (k, a) in gene.iter().enumerate() {
                nodes[(g * gl + k) * n + d] = encode(a);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::genome::kexpr::parse_chromosome;
    use crate::genome::Symbol;

    #[test]
    fn words_round_trip() {
        for a in [
            Allele::constant(25_100),
            Allele::constant(-7),
            Allele::constant(crate::layout::MAX_CONST_MILLI),
            Allele::symbol(Symbol::G),
            Allele::symbol(Symbol::L),
        ] {
            let w = encode(&a);
            assert_eq!(opcode(w), a.symbol.opcode());
            assert_eq!(constant(w), a.constant);
        }
    }

    #[test]
    fn both_orders_hold_the_same_words() {
        let a = parse_chromosome("Iabcdefgh G(1)bcdefgh", 2).unwrap();
        let b = parse_chromosome("abcdefgh(3) IIabcdefg", 2).unwrap();
        let pop = vec![a, b];
        let dm = DroneMajor::new(pop[0].shape(), &pop);
        let (mut nodes, mut orf) = (Vec::new(), Vec::new());
        write_node_major(pop[0].shape(), &pop, &mut nodes, &mut orf);
        assert_eq!(dm.len(), 2);
        for d in 0..2 {
            for g in 0..2 {
                assert_eq!(dm.drone_orf(d)[g], orf[g * 2 + d]);
                for k in 0..9 {
                    assert_eq!(dm.drone_nodes(d)[g * 9 + k], nodes[(g * 9 + k) * 2 + d]);
                }
            }
        }
        assert_eq!(dm.drone_orf(0), &[5, 5]);
        assert_eq!(dm.drone_orf(1), &[1, 9]);
    }
}
