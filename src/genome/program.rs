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
//! | 0 | `F \| C << 8 \| S << 16 \| h << 24`: functions, constants, action sites, head |
//! | 1 | (reserved, 0) |
//! | 2 … 2 + h − 1 | function `j`'s arguments: `a \| b << 8 \| c << 16 \| d << 24` |
//! | 2 + h … 2 + 3h − 1 | function `j`'s path masks, two words each (below) |
//! | 2 + 3h … 2 + 6h | the constants, in thousandths (as `u32` bits) |
//! | 2 + 6h + 1 … 2 + 8h | the action sites, in K-expression order: `op \| j << 8 \| want << 16` |
//!
//! Every function is compiled to the comparison `value(a) ≤ value(b)`: for G, whose test
//! is `value(a) ≥ value(b)`, the first two arguments are stored swapped. (Both are value
//! positions, with no actions, so swapping them changes nothing else.)
//!
//! **Actions.** An *action site* is a sensor terminal in a function's true (3rd) or false
//! (4th) argument: it performs its true or false action when that function is executed
//! and took that branch (`want` = 1 for the true branch). Function `j` is executed when
//! every function on the path from the root to it took the branch the path goes through:
//! its path masks hold, as bits of function numbers, the ancestors whose true branch
//! (first mask) and whose false branch (second mask) lie on that path (first and second
//! arguments are always executed). So with `cond` the mask of outcomes, a site fires when
//! `(t | want << j) & !cond == 0` and `(f | !want << j) & cond == 0`.
//!
//! A gene whose root is a terminal, or which has no action site, has `F = 0` and does
//! nothing: no value it computes is ever used.

use super::{orf_length, Allele, Chromosome, Shape, Symbol};
use crate::layout::{GENE_HEADER_WORDS, NUM_SENSORS};

/// Whether terminal `s` does something in a function's true (`truth`) or false argument
/// (Table 1): `l f k` both ways, `g h i j` only when true.
pub fn has_action(s: Symbol, truth: bool) -> bool {
    match s {
        Symbol::L | Symbol::F | Symbol::K => true,
        Symbol::Gt | Symbol::H | Symbol::It | Symbol::J => truth,
        _ => false,
    }
}

/// Words per compiled gene for heads of `head` alleles: 2 + h + 2h + (3h + 1) + 2h.
pub fn gene_stride(head: usize) -> usize {
    GENE_HEADER_WORDS as usize + 8 * head + 1
}

/// Where the parts of a compiled gene with heads of `head` start: (functions, path masks,
/// constants, action sites).
pub fn offsets(head: usize) -> (usize, usize, usize, usize) {
    let h0 = GENE_HEADER_WORDS as usize;
    (h0, h0 + head, h0 + 3 * head, h0 + 6 * head + 1)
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
    let (first_fn, first_mask, first_const, first_site) = offsets(head);
    // The register of each ORF position, and each function's number.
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
    // Path masks, root first: function j's arguments are at 4j + 1 … 4j + 4.
    let mut masks = vec![(0u32, 0u32); n_fn];
    let mut sites = Vec::new();
    for j in 0..n_fn {
        let (t, fm) = masks[j];
        for slot in 0..4 {
            let pos = 4 * j + 1 + slot;
            let (ct, cf) = match slot {
                2 => (t | 1 << j, fm),
                3 => (t, fm | 1 << j),
                _ => (t, fm),
            };
            if orf[pos].symbol.is_function() {
                masks[reg[pos] - results] = (ct, cf);
            } else if slot >= 2 && has_action(orf[pos].symbol, slot == 2) {
                sites.push((pos, orf[pos].symbol.opcode(), j, u32::from(slot == 2)));
            }
        }
    }
    sites.sort_by_key(|s| s.0);
    if sites.is_empty() {
        return; // nothing this gene computes is ever used
    }
    out[0] =
        n_fn as u32 | (consts.len() as u32) << 8 | (sites.len() as u32) << 16 | (head as u32) << 24;
    for (j, a) in orf.iter().filter(|a| a.symbol.is_function()).enumerate() {
        let args = 4 * j + 1;
        let mut r = [reg[args], reg[args + 1], reg[args + 2], reg[args + 3]];
        if a.symbol == Symbol::G {
            r.swap(0, 1);
        }
        out[first_fn + j] = (0..4).fold(0u32, |w, k| w | (r[k] as u32) << (8 * k));
        out[first_mask + 2 * j] = masks[j].0;
        out[first_mask + 2 * j + 1] = masks[j].1;
    }
    for (i, v) in consts.iter().enumerate() {
        out[first_const + i] = *v as u32;
    }
    for (i, &(_, op, j, want)) in sites.iter().enumerate() {
        out[first_site + i] = op | (j as u32) << 8 | want << 16;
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
        // Action sites: h of function 1 (true; h does nothing when false) and h of
        // function 3 (true); c has no action.
        assert_eq!(out[0], 4 | 2 << 8 | 2 << 16 | 6 << 24);
        assert_eq!(out[1], 0);
        let (first_const, first_site) = (2 + 18, 2 + 18 + 19);
        let w = |a: u32, b: u32, c: u32, d: u32| a | b << 8 | c << 16 | d << 24;
        let (h, j, e, k, c, i) = (9, 11, 7, 2, 5, 10);
        assert_eq!(out[2], w(h, 15, 16, 17));
        assert_eq!(out[3], w(12, j, h, h));
        assert_eq!(out[4], w(e, k, c, c));
        // G(i, 0, h, c) is stored as 0 ≤ i.
        assert_eq!(out[5], w(13, i, h, c));
        // Path masks: 1 is the root's second argument (always executed), 2 its true
        // branch, 3 its false branch.
        let m = 2 + 6;
        assert_eq!(&out[m..m + 8], &[0, 0, 0, 0, 0b1, 0, 0, 0b1]);
        assert_eq!(out[first_const as usize], 25_100);
        assert_eq!(out[first_const as usize + 1], 0);
        let s = first_site as usize;
        assert_eq!(
            &out[s..s + 3],
            &[h | 1 << 8 | 1 << 16, h | 3 << 8 | 1 << 16, 0]
        );
    }

    #[test]
    fn genes_that_cannot_act_compile_to_nothing() {
        for (text, head) in [
            ("kIabcdefg", 2),
            ("Iabcdefgh", 2),
            ("Ikl(1)(2)", 1),
            ("Iabdg", 1),
        ] {
            let c = parse_chromosome(text, head).unwrap();
            let p = Programs::new(c.shape(), &[c]);
            assert!(p.words.iter().all(|&w| w == 0), "{text}");
        }
        let c = parse_chromosome("Iabkd", 1).unwrap();
        let p = Programs::new(c.shape(), &[c]);
        assert_eq!(p.words[0], 1 | 1 << 16 | 1 << 24);
    }

    #[test]
    fn both_orders_hold_the_same_words() {
        let a = parse_chromosome("Iabcdefgh G(1)bkfefgh", 2).unwrap();
        let b = parse_chromosome("abcdefgh(3) IIablkefg", 2).unwrap();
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
        assert!(nm.iter().any(|&w| w != 0));
    }
}
