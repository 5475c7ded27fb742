//! Compiled genes: the packed form both evaluators interpret, compiled once per
//! chromosome on the host and kept with it (only genes that change are recompiled).
//!
//! A gene's open reading frame of `L = 4F + 1` alleles holds `F` functions (at most one
//! per head position) and `3F + 1` terminals. Compiling gives every value a *register*:
//! the 12 sensor readings are registers 0–11 (a sensor terminal's register is its
//! opcode), the ORF's `C` constants are registers `12 … 12 + C − 1`, in position order,
//! and function `j` (counting breadth-first from the root, 0) writes register
//! `12 + C + j`. Function `j`'s four arguments are the alleles at positions `4j + 1 …
//! 4j + 4` (Karva order), so each function compiles to one word holding its arguments'
//! four register numbers, one byte each.
//!
//! **A drone's program** is one word holding the number of *live* gene records, then the
//! records, in gene order. A gene that can do nothing (its root is a terminal, or it has no
//! action site) is compiled away: it has no record. Records are of variable length and
//! carry only live words; with `M` = 1 mask word per function when `F ≤ 16`, else 2:
//!
//! | words | hold |
//! |---|---|
//! | 1 | the header `F \| C << 8 \| S << 16`: functions, constants, action sites |
//! | F | function `j`'s arguments: `a \| b << 8 \| c << 16 \| d << 24` |
//! | M·F | function `j`'s path masks (below): `t \| f << 16` (M = 1) or `t`, `f` (M = 2) |
//! | C | the constants, in thousandths (as `u32` bits) |
//! | ⌈S/2⌉ | the action sites, in K-expression order, two per word (site `i` in the low half of word `i / 2` when `i` is even): `op \| j << 5 \| want << 10` |
//!
//! The bit fields of these words are named in [`crate::layout`] (`RECORD_*`, `FN_ARG_*`,
//! `PATH_*`, `SITE_*`), which the shader shares and `tests/layout.rs` checks.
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
//! **A batch** ([`Programs`]) is any sequence of drone programs; [`ProgramBatch`] lays them
//! end to end with an offset table, which is what the GPU upload carries (see
//! `eval::gpu`), and the population store ([`super::store::Genomes`]) keeps them in
//! segments that both evaluators read without a copy on the CPU.

use super::{Allele, Chromosome, Shape, Symbol};
use crate::layout::{
    ARITY, FN_ARG_A_SHIFT, FN_ARG_B_SHIFT, FN_ARG_FALSE_SHIFT, FN_ARG_TRUE_SHIFT, MAX_GENE_LEN,
    MAX_HEAD, NUM_SENSORS, OP_FIRST_FUNCTION, PATH_FALSE_SHIFT, PATH_NARROW_FNS, PATH_TRUE_SHIFT,
    RECORD_CONSTS_SHIFT, RECORD_COUNT_MASK, RECORD_FNS_SHIFT, RECORD_SITES_SHIFT, SITE_BITS,
    SITE_FN_MASK, SITE_FN_SHIFT, SITE_OP_SHIFT, SITE_WANT_SHIFT,
};

/// Whether terminal `s` does something in a function's true (`truth`) or false argument
/// (Table 1): `l f k` both ways, `g h i j` only when true.
pub const fn has_action(s: Symbol, truth: bool) -> bool {
    match s {
        Symbol::L | Symbol::F | Symbol::K => true,
        Symbol::Gt | Symbol::H | Symbol::It | Symbol::J => truth,
        _ => false,
    }
}

/// Words before a drone's first gene record: the count of live records.
pub const DRONE_HEADER_WORDS: usize = crate::layout::DRONE_HEADER_WORDS as usize;

/// Path-mask words per function for a record of `n_fn` functions: 1 (two 16-bit masks)
/// up to [`PATH_NARROW_FNS`] functions, else 2.
pub fn mask_words(n_fn: u32) -> u32 {
    if n_fn <= PATH_NARROW_FNS {
        1
    } else {
        2
    }
}

/// Where the parts of a record with this header start, from the record's header word:
/// (functions, path masks, constants, action sites, the record's length).
pub fn record_parts(header: u32) -> (u32, u32, u32, u32, u32) {
    let f = (header >> RECORD_FNS_SHIFT) & RECORD_COUNT_MASK;
    let c = (header >> RECORD_CONSTS_SHIFT) & RECORD_COUNT_MASK;
    let s = (header >> RECORD_SITES_SHIFT) & RECORD_COUNT_MASK;
    let first_mask = 1 + f;
    let first_const = first_mask + mask_words(f) * f;
    let first_site = first_const + c;
    (
        1,
        first_mask,
        first_const,
        first_site,
        first_site + s.div_ceil(2),
    )
}

/// Words of the record whose header is `header`.
pub fn record_len(header: u32) -> usize {
    record_parts(header).4 as usize
}

/// Most words one gene's record may take with heads of `head` alleles.
pub fn max_record_len(head: usize) -> usize {
    let f = head as u32;
    1 + (f + mask_words(f) * f + 3 * f + 1 + f) as usize
}

/// Registers a gene with heads of `head` may use: the sensors, then at most `C + F ≤ 4h +
/// 1` constants and function results. The shader's register file has this many (rounded
/// up to a multiple of 4).
pub fn registers(head: usize) -> usize {
    (NUM_SENSORS as usize + 4 * head + 1).next_multiple_of(4)
}

/// Compiles one gene and appends its record to `out`. Returns the gene's ORF length and
/// whether it is live (a gene that can do nothing appends nothing).
pub fn compile_gene(gene: &[Allele], out: &mut Vec<u32>) -> (usize, bool) {
    compile_with(|i| gene[i].symbol, |p, _| gene[p].constant, out)
}

/// [`compile_gene`] for a gene read through `symbol(i)`, its allele `i`'s symbol, and
/// `constant(p, c)`, the constant of its allele `p`, which is its `c`-th constant: so
/// that a gene held packed is compiled without being unpacked first. `symbol` is asked
/// for the positions of the open reading frame only, in order.
#[inline(always)]
pub fn compile_with(
    symbol: impl Fn(usize) -> Symbol,
    constant: impl Fn(usize, usize) -> i32,
    out: &mut Vec<u32>,
) -> (usize, bool) {
    const N: usize = MAX_GENE_LEN as usize;
    const F: usize = MAX_HEAD as usize;
    // One pass over the ORF gives each position's value: a sensor terminal's register
    // (its opcode), constant `c`'s register (`NUM_SENSORS + c`, at most 108), or function
    // `j` (position order) as `FUNC | j`, whose register waits for the count of constants.
    // It also notes where the constants are and which functions are G.
    let mut val = [0u8; N];
    let mut const_pos = [0u8; N];
    let (mut n_fn, mut n_const, mut is_g) = (0usize, 0usize, 0u32);
    let mut need = 1usize;
    let mut len = 0usize;
    while need > 0 {
        let s = symbol(len) as u8;
        if u32::from(s) >= OP_FIRST_FUNCTION {
            need += ARITY as usize - 1;
            val[len] = FUNC | n_fn as u8;
            is_g |= u32::from(s == Symbol::G as u8) << n_fn;
            n_fn += 1;
        } else {
            need -= 1;
            val[len] = if s == Symbol::X as u8 {
                const_pos[n_const] = len as u8;
                n_const += 1;
                (NUM_SENSORS as usize + n_const - 1) as u8
            } else {
                s
            };
        }
        len += 1;
    }
    if n_fn == 0 {
        return (len, false);
    }
    let results = NUM_SENSORS as usize + n_const;
    // Path masks, root first, as `t | f << 32`: function j's arguments are at 4j + 1 …
    // 4j + 4. Sites come out in position order, since positions grow with (j, slot).
    let mut masks = [0u64; F];
    let mut sites = [0u16; 2 * F];
    let mut n_sites = 0usize;
    for j in 0..n_fn {
        let m = masks[j];
        for (slot, &v) in val[4 * j + 1..4 * j + 5].iter().enumerate() {
            if v & FUNC != 0 {
                let branch = match slot {
                    2 => 1u64 << j,
                    3 => 1u64 << (j + 32),
                    _ => 0,
                };
                masks[usize::from(v & !FUNC)] = m | branch;
            } else if slot >= 2 && u32::from(v) < NUM_SENSORS && ACTS[slot - 2] >> v & 1 == 1 {
                sites[n_sites] = (u32::from(v) << SITE_OP_SHIFT
                    | (j as u32) << SITE_FN_SHIFT
                    | u32::from(slot == 2) << SITE_WANT_SHIFT)
                    as u16;
                n_sites += 1;
            }
        }
    }
    if n_sites == 0 {
        return (len, false); // nothing this gene computes is ever used
    }
    // Only functions whose outcome or value something uses are kept: those on the path to
    // an action site (their outcomes decide it), and those whose values the kept ones
    // compare or pass on, transitively. A parent comes before its arguments, so one pass
    // in order finds them all. The kept ones are renumbered in order. Sets of functions
    // are bits.
    let on_paths = sites[..n_sites].iter().fold(0u32, |acc, &site| {
        let f = site_fn(site);
        acc | masks[f] as u32 | (masks[f] >> 32) as u32 | 1 << f
    });
    let (mut keep, mut value) = (0u32, 0u32);
    for j in 0..n_fn {
        if (on_paths | value) >> j & 1 == 0 {
            continue;
        }
        keep |= 1 << j;
        let passes_on = value >> j & 1 == 1;
        for (slot, &v) in val[4 * j + 1..4 * j + 5].iter().enumerate() {
            if v & FUNC != 0 && (slot < 2 || passes_on) {
                value |= 1 << (v & !FUNC);
            }
        }
    }
    let kept = keep.count_ones() as usize;
    // Every function kept (the common case): numbers and masks stay as they are.
    // Otherwise kept function j becomes the number of kept ones before it (a dropped one,
    // which no kept mask or site names, 0).
    let identity = kept == n_fn;
    let mut renumber = [0u8; F];
    if !identity {
        let mut k = 0;
        for (j, r) in renumber[..n_fn].iter_mut().enumerate() {
            if keep >> j & 1 == 1 {
                *r = k;
                k += 1;
            }
        }
    }
    let number = |f: usize| -> u32 {
        if identity {
            f as u32
        } else {
            u32::from(renumber[f])
        }
    };
    // A dropped function's register is never read by a kept one's comparison; a kept
    // function that passes on a dropped one's value is kept for its outcome alone, so
    // what it reads there (register 0) does not matter.
    let register = |v: u8| -> u32 {
        if v & FUNC == 0 {
            u32::from(v)
        } else {
            let f = usize::from(v & !FUNC);
            if keep >> f & 1 == 1 {
                results as u32 + number(f)
            } else {
                0
            }
        }
    };
    let bits = |mut m: u32| -> u32 {
        if identity {
            return m;
        }
        let mut acc = 0;
        while m != 0 {
            acc |= 1 << renumber[m.trailing_zeros() as usize];
            m &= m - 1;
        }
        acc
    };
    // The record, written in place: header, arguments, masks, constants, sites.
    let m_words = mask_words(kept as u32) as usize;
    let (first_mask, first_const) = (1 + kept, 1 + kept * (1 + m_words));
    let first_site = first_const + n_const;
    let base = out.len();
    out.resize(base + first_site + n_sites.div_ceil(2), 0);
    let rec = &mut out[base..];
    rec[0] = (kept as u32) << RECORD_FNS_SHIFT
        | (n_const as u32) << RECORD_CONSTS_SHIFT
        | (n_sites as u32) << RECORD_SITES_SHIFT;
    for (k, j) in (0..n_fn).filter(|&j| keep >> j & 1 == 1).enumerate() {
        // Function j takes positions 4j + 1 … 4j + 4; G's first two are stored swapped
        // (see the module's notes).
        let a = 4 * j + 1;
        let (r0, r1) = (register(val[a]), register(val[a + 1]));
        let (r0, r1) = if is_g >> j & 1 == 1 {
            (r1, r0)
        } else {
            (r0, r1)
        };
        rec[1 + k] = r0 << FN_ARG_A_SHIFT
            | r1 << FN_ARG_B_SHIFT
            | register(val[a + 2]) << FN_ARG_TRUE_SHIFT
            | register(val[a + 3]) << FN_ARG_FALSE_SHIFT;
        let (t, f) = (bits(masks[j] as u32), bits((masks[j] >> 32) as u32));
        if m_words == 1 {
            rec[first_mask + k] = t << PATH_TRUE_SHIFT | f << PATH_FALSE_SHIFT;
        } else {
            rec[first_mask + 2 * k] = t;
            rec[first_mask + 2 * k + 1] = f;
        }
    }
    for (c, (w, &p)) in rec[first_const..first_site]
        .iter_mut()
        .zip(&const_pos[..n_const])
        .enumerate()
    {
        *w = constant(usize::from(p), c) as u32;
    }
    let site = |s: u16| -> u32 {
        u32::from(s) & !(SITE_FN_MASK << SITE_FN_SHIFT) | number(site_fn(s)) << SITE_FN_SHIFT
    };
    for (w, pair) in rec[first_site..].iter_mut().zip(sites[..n_sites].chunks(2)) {
        *w = site(pair[0]) | pair.get(1).map_or(0, |&s| site(s) << SITE_BITS);
    }
    (len, true)
}

/// [`compile_gene`]'s tag for a function's value (its number below).
const FUNC: u8 = 1 << 7;

/// The function number of action site `site` (the bits [`SITE_FN_SHIFT`] up).
fn site_fn(site: u16) -> usize {
    (u32::from(site) >> SITE_FN_SHIFT & SITE_FN_MASK) as usize
}

/// [`has_action`] by opcode, as bits: in a true argument (`[0]`) and a false one (`[1]`).
const ACTS: [u16; 2] = {
    let mut t = [0u16; 2];
    let mut i = 0;
    while i < Symbol::TERMINALS.len() {
        let s = Symbol::TERMINALS[i];
        if has_action(s, true) {
            t[0] |= 1 << s as u16;
        }
        if has_action(s, false) {
            t[1] |= 1 << s as u16;
        }
        i += 1;
    }
    t
};

/// What compiling a drone gives besides its words: node counts per control cycle.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Nodes {
    /// Summed ORF lengths of every gene: the node evaluations a cycle counts (the usual GP
    /// measure, DESIGN.md's unit).
    pub orf: u32,
    /// Summed ORF lengths of the live genes: the nodes a cycle actually executes.
    pub live: u32,
}

/// Compiles a drone of `shape` whose alleles are `alleles` and appends its program to
/// `out`; `gene_at[g]` receives the offset of gene `g`'s record within the program, or 0
/// when the gene is compiled away.
pub fn compile_drone(
    shape: Shape,
    alleles: &[Allele],
    out: &mut Vec<u32>,
    gene_at: &mut [u32],
) -> Nodes {
    let start = out.len();
    out.push(0);
    let mut nodes = Nodes::default();
    let mut live = 0;
    for (g, gene) in alleles.chunks(shape.gene_len()).enumerate() {
        let at = out.len() - start;
        let (orf, is_live) = compile_gene(gene, out);
        nodes.orf += orf as u32;
        if is_live {
            nodes.live += orf as u32;
            live += 1;
            gene_at[g] = at as u32;
        } else {
            gene_at[g] = 0;
        }
    }
    out[start] = live;
    nodes
}

/// A batch of compiled drones, as the evaluators read it.
pub trait Programs: Sync {
    /// Drones held.
    fn len(&self) -> usize;
    /// Whether no drone is held.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Drone `d`'s program (see the module documentation).
    fn program(&self, d: usize) -> &[u32];
    /// Drone `d`'s node counts per cycle.
    fn nodes(&self, d: usize) -> Nodes;
}

/// Drone programs end to end, with an offset table.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ProgramBatch {
    /// Where drone `d`'s program starts in `words`; one more entry for the end.
    pub starts: Vec<usize>,
    /// The words.
    pub words: Vec<u32>,
    /// Per drone.
    pub nodes: Vec<Nodes>,
}

impl ProgramBatch {
    /// Compiles chromosomes that all have `shape`.
    pub fn new(shape: Shape, population: &[Chromosome]) -> ProgramBatch {
        let mut b = ProgramBatch {
            starts: vec![0],
            ..Default::default()
        };
        let mut gene_at = vec![0u32; shape.genes()];
        for c in population {
            assert_eq!(
                c.shape(),
                shape,
                "every chromosome of a batch has one shape"
            );
            let n = compile_drone(shape, c.alleles(), &mut b.words, &mut gene_at);
            b.nodes.push(n);
            b.starts.push(b.words.len());
        }
        b
    }
}

impl Programs for ProgramBatch {
    fn len(&self) -> usize {
        self.nodes.len()
    }
    fn program(&self, d: usize) -> &[u32] {
        &self.words[self.starts[d]..self.starts[d + 1]]
    }
    fn nodes(&self, d: usize) -> Nodes {
        self.nodes[d]
    }
}

/// Every record of a drone program, in order: (offset of its header, header).
pub fn records(program: &[u32]) -> impl Iterator<Item = (usize, u32)> + '_ {
    let mut at = DRONE_HEADER_WORDS;
    (0..program[0]).map(move |_| {
        let h = program[at];
        let r = (at, h);
        at += record_len(h);
        r
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::genome::kexpr::{parse_alleles, parse_chromosome};

    #[test]
    fn figure_3_compiles_by_hand() {
        // I(h, I(25.1, j, h, h), I(e, k, c, c), G(i, 0, h, c)): four functions, two
        // constants (25.1 and the bare x), so constants are registers 12 and 13. The third
        // function, I(e, k, c, c), can do nothing (c has no action) and nothing uses its
        // value (the root's is never used): it is dropped, and the others, renumbered 0,
        // 1, 2, write registers 14, 15 and 16.
        let gene = parse_alleles("IhIIG(25.1)jhhekccixhcifkcfab").unwrap();
        let mut out = Vec::new();
        let (orf, live) = compile_gene(&gene, &mut out);
        assert_eq!((orf, live), (17, true));
        // Action sites: h of function 1 (true; h does nothing when false) and h of the
        // last function (true); c has no action.
        assert_eq!(out[0], 3 | 2 << 8 | 2 << 16);
        let w = |a: u32, b: u32, c: u32, d: u32| a | b << 8 | c << 16 | d << 24;
        let (h, j, c, i) = (9, 11, 5, 10);
        // The root's true branch was the dropped function: it reads register 0 there, and
        // its value is never used.
        assert_eq!(out[1], w(h, 15, 0, 16));
        assert_eq!(out[2], w(12, j, h, h));
        // G(i, 0, h, c) is stored as 0 ≤ i.
        assert_eq!(out[3], w(13, i, h, c));
        // Path masks, one word each (t | f << 16): 1 is the root's second argument
        // (always executed), the last its false branch.
        assert_eq!(&out[4..7], &[0, 0, 0b1 << 16]);
        assert_eq!(&out[7..9], &[25_100, 0]);
        // Two sites in one word.
        let site = |op: u32, f: u32, want: u32| op | f << 5 | want << 10;
        assert_eq!(out[9], site(h, 1, 1) | site(h, 2, 1) << 16);
        assert_eq!(out.len(), 10);
        assert_eq!(record_len(out[0]), 10);
    }

    #[test]
    fn unused_functions_are_dropped_and_used_ones_kept() {
        // I(a, G(b, c, d, e), k, l): the root's comparison needs G's value, so G stays
        // though it can do nothing itself; k and l act.
        let gene = parse_alleles("IaGklbcdeabcdefghijk").unwrap();
        let mut out = Vec::new();
        compile_gene(&gene, &mut out);
        assert_eq!(out[0] & 0xff, 2);
        // I(a, b, G(c, d, e, e), k): G is on the true branch, can do nothing (e has no
        // action), and its value is unused: dropped.
        let gene = parse_alleles("IabGkcdeeab").unwrap();
        let mut out = Vec::new();
        compile_gene(&gene, &mut out);
        assert_eq!(out[0] & 0xff, 1);
    }

    #[test]
    fn wide_masks_past_16_functions() {
        // 17 nested I's down the true branch: I(a, b, I(…), k) with k acting when false.
        let head = 17;
        let mut text = String::new();
        text.push_str(&"I".repeat(head));
        // Tail of 3h + 1 terminals.
        text.push_str(&"k".repeat(3 * head + 1));
        let gene = parse_alleles(&text).unwrap();
        let mut out = Vec::new();
        let (orf, live) = compile_gene(&gene, &mut out);
        assert!(live);
        assert_eq!(orf, 4 * head + 1);
        let (_, first_mask, first_const, first_site, len) = record_parts(out[0]);
        assert_eq!(first_const - first_mask, 2 * head as u32);
        assert_eq!(len as usize, out.len());
        assert!(first_site <= len);
        assert!(out.len() <= max_record_len(head));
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
            let p = ProgramBatch::new(c.shape(), &[c]);
            assert_eq!(p.program(0), &[0], "{text}");
        }
        let c = parse_chromosome("Iabkd", 1).unwrap();
        let p = ProgramBatch::new(c.shape(), &[c]);
        assert_eq!(p.program(0)[0], 1);
        assert_eq!(p.program(0)[1], 1 | 1 << 16);
        assert_eq!(p.nodes(0), Nodes { orf: 5, live: 5 });
    }

    #[test]
    fn records_and_offsets_agree() {
        let c = parse_chromosome("Iabcdefgh G(1)bkfefgh IIablkefg", 2).unwrap();
        let mut words = Vec::new();
        let mut gene_at = vec![9; 3];
        let n = compile_drone(c.shape(), c.alleles(), &mut words, &mut gene_at);
        assert_eq!(gene_at[0], 0, "the first gene cannot act");
        let recs: Vec<usize> = records(&words).map(|r| r.0).collect();
        assert_eq!(recs, vec![gene_at[1] as usize, gene_at[2] as usize]);
        assert_eq!(words[0], 2);
        assert_eq!(n.orf, 5 + 5 + 9);
        assert_eq!(n.live, 5 + 9);
    }

    #[test]
    fn at_most_the_registers_of_the_head() {
        for h in 1..=32 {
            assert!(registers(h) > NUM_SENSORS as usize + 4 * h);
            assert!(registers(h) <= crate::layout::MAX_REGS as usize);
        }
    }
}
