//! The genetic operators of canonical GEP (Ferreira 2001), as the paper configures them:
//! random chromosomes, per-allele mutation, one- and two-point recombination, gene
//! transposition and root (RIS) transposition. Every operator keeps the chromosome's
//! shape and its tails terminal-only.

use rand::{Rng as _, RngExt};
use serde::{Deserialize, Serialize};

use super::rng::Rng;
use crate::genome::packed::Packed;
use crate::genome::{Allele, Chromosome, Shape, Symbol};
use crate::layout;

/// How random alleles are drawn.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Alphabet {
    /// Chance that a random head allele is a function (else a terminal).
    pub head_function_prob: f64,
    /// Smallest random constant.
    pub const_min: f64,
    /// Largest random constant.
    pub const_max: f64,
}

impl Default for Alphabet {
    fn default() -> Self {
        Alphabet {
            head_function_prob: 0.5,
            const_min: -100.0,
            const_max: 600.0,
        }
    }
}

/// The ± step of a constant's mutation, in thousandths (0.1).
pub const CONST_STEP_MILLI: i32 = 100;

impl Alphabet {
    /// Checks the settings, naming the first bad one.
    pub fn validate(&self) -> Result<(), String> {
        if !(0.0..=1.0).contains(&self.head_function_prob) {
            return Err(format!(
                "head_function_prob = {} is out of range: it must be between 0 and 1",
                self.head_function_prob
            ));
        }
        let lim = f64::from(layout::MAX_CONST_MILLI) / 1000.0;
        for (n, v) in [("const_min", self.const_min), ("const_max", self.const_max)] {
            if !v.is_finite() || v.abs() > lim {
                return Err(format!(
                    "{n} = {v} is out of range: |c| must be at most {lim}"
                ));
            }
        }
        if self.const_min > self.const_max {
            return Err(format!(
                "const_min = {} is above const_max = {}",
                self.const_min, self.const_max
            ));
        }
        Ok(())
    }

    /// A random constant, in tenths as the paper writes them, held in thousandths.
    pub fn constant(&self, rng: &mut Rng) -> i32 {
        let lo = (self.const_min * 10.0).ceil() as i32;
        let hi = (self.const_max * 10.0).floor() as i32;
        rng.random_range(lo..=hi.max(lo)) * 100
    }

    /// The terminal that 32 random bits pick: `⌊bits · 13 / 2³²⌋` (a bias below 13 / 2³²,
    /// one draw instead of a rejection loop); a constant gets a fresh value.
    fn terminal_of(&self, bits: u32, rng: &mut Rng) -> Allele {
        let i = ((u64::from(bits) * Symbol::TERMINALS.len() as u64) >> 32) as usize;
        let s = Symbol::TERMINALS[i];
        if s == Symbol::X {
            Allele::constant(self.constant(rng))
        } else {
            Allele::symbol(s)
        }
    }

    /// A random terminal (a constant gets a fresh value), from one 32-bit draw.
    pub fn terminal(&self, rng: &mut Rng) -> Allele {
        let bits = rng.next_u32();
        self.terminal_of(bits, rng)
    }

    /// A random head allele: a function with probability `head_function_prob`. One 64-bit
    /// draw decides: its high half against the probability (in 2⁻³² steps), its low half
    /// which function or terminal.
    pub fn head(&self, rng: &mut Rng) -> Allele {
        self.head_below(self.head_threshold(), rng)
    }

    /// `head_function_prob` in steps of 2⁻³²: what [`Alphabet::head`] compares a draw's
    /// high half with (worked out once for many draws).
    fn head_threshold(&self) -> u64 {
        (self.head_function_prob * 4_294_967_296.0) as u64
    }

    /// [`Alphabet::head`] with its threshold worked out.
    #[inline]
    fn head_below(&self, threshold: u64, rng: &mut Rng) -> Allele {
        let r = rng.next_u64();
        if r >> 32 < threshold {
            Allele::symbol(Symbol::FUNCTIONS[(r & 1) as usize])
        } else {
            self.terminal_of(r as u32, rng)
        }
    }

    /// A random chromosome.
    pub fn chromosome(&self, shape: Shape, rng: &mut Rng) -> Chromosome {
        let mut alleles = Vec::with_capacity(shape.len());
        self.alleles(shape, rng, &mut alleles);
        Chromosome::from_alleles(shape, alleles).expect("drawn within the shape")
    }

    /// A random chromosome's alleles, into `out`.
    pub fn alleles(&self, shape: Shape, rng: &mut Rng, out: &mut Vec<Allele>) {
        out.clear();
        out.reserve(shape.len());
        // Gene by gene, head then tail: the same draws in the same order as asking
        // `shape.is_head(i)` of every position, without a division per allele.
        let threshold = self.head_threshold();
        for _ in 0..shape.genes() {
            out.extend((0..shape.head()).map(|_| self.head_below(threshold, rng)));
            out.extend((0..shape.tail()).map(|_| self.terminal(rng)));
        }
    }
}

/// Alleles passed over before the next one a per-allele chance of `rate` hits: geometric
/// on {0, 1, …}, drawn from one uniform with `ln_keep` = ln(1 − rate). (The same law as
/// one Bernoulli draw per allele, with one draw per hit instead; `libm`'s logarithm, so
/// the count is the same on every platform.)
fn skip(rng: &mut Rng, ln_keep: f64) -> usize {
    let u = 1.0 - rng.random::<f64>(); // (0, 1]
    let k = (libm::log(u) / ln_keep).floor();
    if k >= usize::MAX as f64 {
        usize::MAX
    } else {
        k as usize
    }
}

/// Rates at or above this find their hits with one 32-bit draw per allele; lower ones
/// skip ahead geometrically, one draw per hit.
pub const DENSE_MUTATION_RATE: f64 = 0.125;

/// A chromosome the operators edit in place: its alleles, or the chromosome packed
/// ([`Packed`]). One operator body serves both, so both make the same draws.
pub trait Genes {
    /// Alleles held.
    fn count(&self) -> usize;
    /// The symbol of allele `i`.
    fn symbol_at(&self, i: usize) -> Symbol;
    /// Allele `i`, its constant included (`&mut`: a packed chromosome counts on).
    fn get(&mut self, i: usize) -> Allele;
    /// Makes allele `i` `a`.
    fn set(&mut self, i: usize, a: Allele);
}

impl Genes for [Allele] {
    fn count(&self) -> usize {
        self.len()
    }
    fn symbol_at(&self, i: usize) -> Symbol {
        self[i].symbol
    }
    fn get(&mut self, i: usize) -> Allele {
        self[i]
    }
    fn set(&mut self, i: usize, a: Allele) {
        self[i] = a;
    }
}

impl Genes for Packed {
    fn count(&self) -> usize {
        self.len()
    }
    fn symbol_at(&self, i: usize) -> Symbol {
        self.symbol(i)
    }
    fn get(&mut self, i: usize) -> Allele {
        self.allele(i)
    }
    fn set(&mut self, i: usize, a: Allele) {
        Packed::set(self, i, a);
    }
}

/// Per-allele mutation: each allele, with probability `rate`, is replaced by a random
/// symbol (a function or terminal in a head, a terminal in a tail). When a constant is
/// replaced by a constant, its value is either regenerated or moved by ±0.1, with equal
/// chance. Below [`DENSE_MUTATION_RATE`] the alleles hit are found by geometric skips
/// (`⌊ln u / ln(1 − rate)⌋` alleles passed over, `u` uniform on (0, 1]), one draw per hit; at or above it, by one 32-bit draw per allele against
/// `rate` in steps of 2⁻³² (the same law, fewer draws for each). `hit(i)` is told of each.
/// Returns the number of alleles mutated.
pub fn mutate_alleles<G: Genes + ?Sized>(
    alleles: &mut G,
    shape: Shape,
    rate: f64,
    alphabet: &Alphabet,
    rng: &mut Rng,
    mut hit: impl FnMut(usize),
) -> usize {
    if rate.is_nan() || rate <= 0.0 {
        return 0;
    }
    let every = rate >= 1.0;
    let dense = rate >= DENSE_MUTATION_RATE;
    let ln_keep = libm::log1p(-rate.min(1.0));
    let threshold = (rate.min(1.0) * 4_294_967_296.0) as u64;
    // Alleles passed over before the next hit.
    let next = |rng: &mut Rng| {
        if every {
            0
        } else if dense {
            let mut k = 0;
            while u64::from(rng.next_u32()) >= threshold {
                k += 1;
            }
            k
        } else {
            skip(rng, ln_keep)
        }
    };
    let head_threshold = alphabet.head_threshold();
    let (gene_len, head) = (shape.gene_len(), shape.head());
    // The start of the gene that holds allele i, moved on as i grows: `shape.is_head(i)`
    // without a division per hit.
    let mut gene_start = 0;
    let mut n = 0;
    let mut i = next(rng);
    while i < alleles.count() {
        n += 1;
        hit(i);
        while i - gene_start >= gene_len {
            gene_start += gene_len;
        }
        debug_assert_eq!(i - gene_start < head, shape.is_head(i));
        let new = if i - gene_start < head {
            alphabet.head_below(head_threshold, rng)
        } else {
            alphabet.terminal(rng)
        };
        let new = if new.symbol == Symbol::X && alleles.symbol_at(i) == Symbol::X {
            if rng.random_bool(0.5) {
                Allele::constant(alphabet.constant(rng))
            } else {
                let step = if rng.random_bool(0.5) {
                    CONST_STEP_MILLI
                } else {
                    -CONST_STEP_MILLI
                };
                Allele::constant(
                    (alleles.get(i).constant + step)
                        .clamp(-layout::MAX_CONST_MILLI, layout::MAX_CONST_MILLI),
                )
            }
        } else {
            new
        };
        alleles.set(i, new);
        i = i.saturating_add(1).saturating_add(next(rng));
    }
    n
}

/// [`mutate_alleles`] on a chromosome.
pub fn mutate(c: &mut Chromosome, rate: f64, alphabet: &Alphabet, rng: &mut Rng) -> usize {
    let shape = c.shape();
    mutate_alleles(c.alleles_mut(), shape, rate, alphabet, rng, |_| {})
}

/// The recombination operator.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Recombination {
    /// One-point recombination.
    #[serde(rename = "one-point", alias = "One Point", alias = "one_point")]
    OnePoint,
    /// Two-point recombination.
    #[serde(rename = "two-point", alias = "Two Point", alias = "two_point")]
    TwoPoint,
}

/// Exchanges the alleles of two chromosomes after one random point (one-point) or between
/// two (two-point). Alleles stay at their positions, so each gene keeps its place.
/// Returns the exchanged range.
pub fn recombine(
    a: &mut Chromosome,
    b: &mut Chromosome,
    op: Recombination,
    rng: &mut Rng,
) -> (usize, usize) {
    assert_eq!(a.shape(), b.shape());
    recombine_alleles(a.alleles_mut(), b.alleles_mut(), op, rng)
}

/// [`recombine`] on two chromosomes' alleles (of one shape).
pub fn recombine_alleles(
    a: &mut [Allele],
    b: &mut [Allele],
    op: Recombination,
    rng: &mut Rng,
) -> (usize, usize) {
    debug_assert_eq!(a.len(), b.len());
    let (from, to) = recombination_range(a.len(), op, rng);
    a[from..to].swap_with_slice(&mut b[from..to]);
    (from, to)
}

/// [`recombine`] on two chromosomes held packed (of one shape).
pub fn recombine_packed(
    a: &mut Packed,
    b: &mut Packed,
    op: Recombination,
    rng: &mut Rng,
) -> (usize, usize) {
    let (from, to) = recombination_range(a.len(), op, rng);
    a.exchange(b, from, to);
    (from, to)
}

/// The range of alleles that recombination `op` exchanges between chromosomes of `len`
/// alleles: after one random point (one-point) or between two (two-point).
fn recombination_range(len: usize, op: Recombination, rng: &mut Rng) -> (usize, usize) {
    if len < 2 {
        return (0, 0);
    }
    match op {
        Recombination::OnePoint => (rng.random_range(1..len), len),
        Recombination::TwoPoint if len >= 3 => {
            let p = rng.random_range(1..len);
            let mut q = rng.random_range(1..len - 1);
            if q >= p {
                q += 1;
            }
            (p.min(q), p.max(q))
        }
        Recombination::TwoPoint => (1, len),
    }
}

/// The transposition operator.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Transposition {
    /// Gene transposition: a gene moves to the front.
    #[serde(rename = "gene", alias = "Gene")]
    Gene,
    /// Root (RIS) transposition: a sequence starting with a function is copied to the
    /// root of its gene.
    #[serde(rename = "root", alias = "Root", alias = "ris")]
    Root,
}

/// Lengths a root-insertion sequence may have.
pub const RIS_LENGTHS: [usize; 3] = [1, 2, 3];

/// Gene transposition (Ferreira): a random gene other than the first is moved to the
/// front of the chromosome and deleted where it was; the genes before it shift back one
/// place. Returns the gene moved, if any.
pub fn transpose_gene(c: &mut Chromosome, rng: &mut Rng) -> Option<usize> {
    let shape = c.shape();
    transpose_gene_alleles(c.alleles_mut(), shape, rng)
}

/// [`transpose_gene`] on a chromosome's alleles.
pub fn transpose_gene_alleles(c: &mut [Allele], shape: Shape, rng: &mut Rng) -> Option<usize> {
    let genes = shape.genes();
    if genes < 2 {
        return None;
    }
    let g = rng.random_range(1..genes);
    let n = shape.gene_len();
    c[..(g + 1) * n].rotate_right(n);
    Some(g)
}

/// Root transposition (RIS, Ferreira): in a random gene, scan the head from a random
/// point for a function; the sequence of 1–3 alleles that starts there is inserted at the
/// root, the head shifting right and losing its last alleles; the tail is untouched.
/// Returns (gene, start of the sequence, its length), or `None` when the scan finds no
/// function.
pub fn transpose_root(c: &mut Chromosome, rng: &mut Rng) -> Option<(usize, usize, usize)> {
    let shape = c.shape();
    transpose_root_alleles(c.alleles_mut(), shape, rng)
}

/// [`transpose_root`] on a chromosome's alleles.
pub fn transpose_root_alleles(
    c: &mut [Allele],
    shape: Shape,
    rng: &mut Rng,
) -> Option<(usize, usize, usize)> {
    let (h, n) = (shape.head(), shape.gene_len());
    let g = rng.random_range(0..shape.genes());
    let from = rng.random_range(0..h);
    let len = RIS_LENGTHS[rng.random_range(0..RIS_LENGTHS.len())];
    let gene = &mut c[g * n..(g + 1) * n];
    let start = (from..h).find(|&i| gene[i].symbol.is_function())?;
    let seq_len = len.min(n - start);
    let mut seq = [gene[start]; 3];
    seq[..seq_len].copy_from_slice(&gene[start..start + seq_len]);
    // Shift the head right by the sequence's length (its last alleles fall off), then
    // put the sequence at the root.
    let keep = h.saturating_sub(seq_len);
    gene.copy_within(0..keep, h - keep);
    let put = seq_len.min(h);
    gene[..put].copy_from_slice(&seq[..put]);
    Some((g, start, seq_len))
}

/// Applies `op`.
pub fn transpose(c: &mut Chromosome, op: Transposition, rng: &mut Rng) -> bool {
    match op {
        Transposition::Gene => transpose_gene(c, rng).is_some(),
        Transposition::Root => transpose_root(c, rng).is_some(),
    }
}
