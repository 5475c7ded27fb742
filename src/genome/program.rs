//! Compiled genes: the form both evaluators interpret, built once per evaluation on the
//! host.
//!
//! A gene's open reading frame of `L = 4F + 1` alleles holds `F` functions (at most one
//! per head position) and `3F + 1` terminals. Compiling gives every value a *register*:
//! the 12 sensor readings are registers 0–11 (a sensor terminal's register is its
//! opcode), the ORF's `C` constants are registers `12 … 12 + C − 1`, in position order,
//! and function `j` (counting breadth-first from the root, 0) writes register
//! `12 + C + j`. Function `j`'s four arguments are the alleles at positions `4j + 1 …
//! 4j + 4` (Karva order), so each function compiles to one word holding its arguments'
//! four register numbers, one byte each. A gene record is [`gene_stride`] words:
//!
//! | word | holds |
//! |---|---|
//! | 0 | `F | C << 8 | first constant word << 16` |
//! | 1 | (reserved, 0) |
//! | 2 … 2 + h − 1 | function `j`'s arguments: `a | b << 8 | c << 16 | d << 24` |
//! | 2 + h … 2 + 4h | the constants, in thousandths (as `u32` bits) |
//!
//! Every function is compiled to the comparison `value(a) ≤ value(b)`: for G, whose test
//! is `value(a) ≥ value(b)`, the first two arguments are stored swapped. (Both are value
//! positions, with no actions, so swapping them changes nothing else.) A gene whose root
//! is a terminal has `F = 0` and does nothing.

use super::{orf_length, Allele, Chromosome, Shape, Symbol};
use crate::layout::{GENE_HEADER_WORDS, NUM_SENSORS};

/// Words per compiled gene for heads of `head` alleles: 2 + h + (3h + 1).
pub fn gene_stride(head: usize) -> usize {
    GENE_HEADER_WORDS as usize + head + 3 * head + 1
}

/// Compiles one gene (of a chromosome with heads of `head`) into `out`, which must be
/// [`gene_stride`] words long; unused words are zeroed.
pub fn compile_gene(gene: &[Allele], head: usize, out: &mut [u32]) {
    debug_assert_eq!(out.len(), gene_stride(head));
    out.fill(0);
    let orf = &gene[..orf_length(gene)];
    let n_fn = (orf.len() - 1) / 4;
    let consts: Vec<i32> = orf
        .iter()
        .filter(|a| a.symbol == Symbol::X)
        .map(|a| a.constant)
        .collect();
    let first_const = GENE_HEADER_WORDS as usize + head;
    out[0] = n_fn as u32 | (consts.len() as u32) << 8 | (first_const as u32) << 16;
    // The register of each ORF position.
    let results = NUM_SENSORS as usize + consts.len();
    let mut reg = Vec::with_capacity(orf.len());
    let (mut c, mut f) = (0, 0);
    for a in orf {
        reg.push(if a.symbol.is_function() {
            f += 1;
            results + f - 1
        } else if a.symbol == Symbol::X {
            c += 1;
            NUM_SENSORS as usize + c - 1
        } else {
            a.symbol.opcode() as usize
        });
    }
    for (j, a) in orf.iter().filter(|a| a.symbol.is_function()).enumerate() {
        let args = 4 * j + 1;
        let mut r = [reg[args], reg[args + 1], reg[args + 2], reg[args + 3]];
        if a.symbol == Symbol::G {
            r.swap(0, 1);
        }
        out[GENE_HEADER_WORDS as usize + j] =
            (0..4).fold(0u32, |w, k| w | (r[k] as u32) << (8 * k));
    }
    for (i, v) in consts.iter().enumerate() {
        out[first_const + i] = *v as u32;
    }
}

/// A population compiled in drone-major order: drone `d`'s gene `g` at
/// `(d · nGenes + g) · stride`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Programs {
    /// Genes per chromosome.
    pub n_genes: usize,
    /// Words per compiled gene.
    pub stride: usize,
    /// The words.
    pub words: Vec<u32>,
}

impl Programs {
    /// Compiles chromosomes that all have `shape`.
    pub fn new(shape: Shape, population: &[Chromosome]) -> Programs {
        let stride = gene_stride(shape.head());
        let per = shape.genes() * stride;
        let mut words = vec![0u32; population.len() * per];
        for (c, out) in population.iter().zip(words.chunks_mut(per)) {
            assert_eq!(
                c.shape(),
                shape,
                "every chromosome of a batch has one shape"
            );
            for (g, o) in c.genes().zip(out.chunks_mut(stride)) {
                compile_gene(g, shape.head(), o);
            }
        }
        Programs {
            n_genes: shape.genes(),
            stride,
            words,
        }
    }

    /// Drones held.
    pub fn len(&self) -> usize {
        self.words
            .len()
            .checked_div(self.n_genes * self.stride)
            .unwrap_or(0)
    }

    /// Whether no drone is held.
    pub fn is_empty(&self) -> bool {
        self.words.is_empty()
    }

    /// Drone `d`'s compiled genes.
    pub fn drone(&self, d: usize) -> &[u32] {
        let n = self.n_genes * self.stride;
        &self.words[d * n..(d + 1) * n]
    }
}

/// Writes `population` compiled in node-major order into `words`: word `w` of gene `g` of
/// drone `d` at `(g · stride + w) · n + d`, `n = population.len()`, so that neighbouring
/// GPU invocations read neighbouring words. `words` is resized to fit.
pub fn write_node_major(shape: Shape, population: &[Chromosome], words: &mut Vec<u32>) {
    let n = population.len();
    let stride = gene_stride(shape.head());
    words.clear();
    words.resize(n * shape.genes() * stride, 0);
    let mut rec = vec![0u32; stride];
    for (d, c) in population.iter().enumerate() {
        assert_eq!(
            c.shape(),
            shape,
            "every chromosome of a batch has one shape"
        );
        for (g, gene) in c.genes().enumerate() {
            compile_gene(gene, shape.head(), &mut rec);
            for (w, v) in rec.iter().enumerate() {
                words[(g * stride + w) * n + d] = *v;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::genome::kexpr::{parse_alleles, parse_chromosome};

    #[test]
    fn figure_3_compiles_by_hand() {
        // I(h, I(25.1, j, h, h), I(e, k, c, c), G(i, 0, h, c)): four functions, two
        // constants (25.1 and the bare x), so constants are registers 12, 13 and
        // functions 14 … 17.
        let gene = parse_alleles("IhIIG(25.1)jhhekccixhcifkcfab").unwrap();
        let mut out = vec![0u32; gene_stride(6)];
        compile_gene(&gene, 6, &mut out);
        assert_eq!(out[0], 4 | 2 << 8 | 8 << 16);
        assert_eq!(out[1], 0);
        let w = |a: u32, b: u32, c: u32, d: u32| a | b << 8 | c << 16 | d << 24;
        let (h, j, e, k, c, i) = (9, 11, 7, 2, 5, 10);
        assert_eq!(out[2], w(h, 15, 16, 17));
        assert_eq!(out[3], w(12, j, h, h));
        assert_eq!(out[4], w(e, k, c, c));
        // G(i, 0, h, c) is stored as 0 ≤ i.
        assert_eq!(out[5], w(13, i, h, c));
        assert_eq!(out[8], 25_100);
        assert_eq!(out[9], 0);
    }

    #[test]
    fn terminal_roots_compile_to_nothing() {
        let c = parse_chromosome("kIabcdefg", 2).unwrap();
        let p = Programs::new(c.shape(), &[c]);
        assert_eq!(p.stride, 11);
        assert_eq!(p.words[0] & 0xff, 0);
    }

    #[test]
    fn both_orders_hold_the_same_words() {
        let a = parse_chromosome("Iabcdefgh G(1)bcdefgh", 2).unwrap();
        let b = parse_chromosome("abcdefgh(3) IIabcdefg", 2).unwrap();
        let pop = vec![a, b];
        let dm = Programs::new(pop[0].shape(), &pop);
        let mut nm = Vec::new();
        write_node_major(pop[0].shape(), &pop, &mut nm);
        let s = dm.stride;
        for d in 0..2 {
            for g in 0..2 {
                for w in 0..s {
                    assert_eq!(dm.drone(d)[g * s + w], nm[(g * s + w) * 2 + d]);
                }
            }
        }
    }
}
