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
use crate::layout::{ARITY, MAX_GENE_LEN, MAX_HEAD, NUM_SENSORS};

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
/// up to 16 functions, else 2.
pub fn mask_words(n_fn: u32) -> u32 {
    if n_fn <= 16 {
        1
    } else {
        2
    }
}

/// Where the parts of a record with this header start, from the record's header word:
/// (functions, path masks, constants, action sites, the record's length).
pub fn record_parts(header: u32) -> (u32, u32, u32, u32, u32) {
    let f = header & 0xff;
    let c = (header >> 8) & 0xff;
    let s = (header >> 16) & 0xff;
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
    const N: usize = MAX_GENE_LEN as usize;
    const F: usize = MAX_HEAD as usize;
    // One pass over the ORF gives each position's value: a sensor terminal's opcode (its
    // register), constant `c` as `CONST | c`, function `f` (position order) as `FUNC | f`.
    // Registers follow once the constants are counted (see [`register_of`]).
    let mut val = [0u16; N];
    let mut fn_pos = [0u8; F];
    let (mut n_fn, mut n_const) = (0usize, 0usize);
    let mut need = 1usize;
    let mut len = 0usize;
    while need > 0 {
        let s = gene[len].symbol;
        if s.is_function() {
            need += ARITY as usize - 1;
            val[len] = FUNC | n_fn as u16;
            fn_pos[n_fn] = len as u8;
            n_fn += 1;
        } else {
            need -= 1;
            val[len] = if s == Symbol::X {
                n_const += 1;
                CONST | (n_const - 1) as u16
            } else {
                s.opcode() as u16
            };
        }
        len += 1;
    }
    let (orf, val) = (&gene[..len], &val[..len]);
    if n_fn == 0 {
        return (len, false);
    }
    let results = NUM_SENSORS as usize + n_const;
    // Path masks, root first: function j's arguments are at 4j + 1 … 4j + 4. Sites come
    // out in position order, since positions grow with (j, slot).
    let mut masks = [(0u32, 0u32); F];
    let mut sites = [0u32; 2 * F];
    let mut n_sites = 0usize;
    for j in 0..n_fn {
        let (t, fm) = masks[j];
        let args: &[u16; 4] = val[4 * j + 1..4 * j + 5]
            .try_into()
            .expect("four arguments");
        for (slot, &v) in args.iter().enumerate() {
            if v & FUNC != 0 {
                masks[usize::from(v & INDEX)] = match slot {
                    2 => (t | 1 << j, fm),
                    3 => (t, fm | 1 << j),
                    _ => (t, fm),
                };
            } else if slot >= 2 && v & CONST == 0 && ACTS[slot - 2] >> v & 1 == 1 {
                sites[n_sites] = u32::from(v) | (j as u32) << 5 | u32::from(slot == 2) << 10;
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
    // in order finds them all. The kept ones are renumbered in order.
    // The functions on some site's path, as bits, gathered first and spread once.
    let on_paths = sites[..n_sites].iter().fold(0u32, |acc, &site| {
        let f = (site >> 5 & 0x1f) as usize;
        acc | masks[f].0 | masks[f].1 | 1 << f
    });
    let mut keep = [false; F];
    let mut value = [false; F];
    let mut renumber = [0u8; F];
    let mut kept = 0usize;
    for j in 0..n_fn {
        if on_paths >> j & 1 == 0 && !value[j] {
            continue;
        }
        keep[j] = true;
        renumber[j] = kept as u8;
        kept += 1;
        for (slot, &v) in val[4 * j + 1..4 * j + 5].iter().enumerate() {
            if v & FUNC != 0 && (slot < 2 || value[j]) {
                value[usize::from(v & INDEX)] = true;
            }
        }
    }
    // A dropped function's register is never read by a kept one's comparison; a kept
    // function that passes on a dropped one's value is kept for its outcome alone, so
    // what it reads there (register 0) does not matter.
    // Every function kept (the common case): numbers and masks stay as they are.
    let identity = kept == n_fn;
    let register = |v: u16| -> u32 {
        if v & FUNC == 0 {
            register_of(v)
        } else {
            let f = usize::from(v & INDEX);
            if identity {
                (results + f) as u32
            } else if keep[f] {
                (results + usize::from(renumber[f])) as u32
            } else {
                0
            }
        }
    };
    let bits = |m: u32| -> u32 {
        if identity {
            return m;
        }
        (0..n_fn)
            .filter(|&j| m >> j & 1 == 1)
            .fold(0, |acc, j| acc | 1 << renumber[j])
    };
    let m_words = mask_words(kept as u32) as usize;
    out.reserve(1 + kept * (1 + m_words) + n_const + n_sites.div_ceil(2));
    out.push(kept as u32 | (n_const as u32) << 8 | (n_sites as u32) << 16);
    // Arguments: function j (the j-th function in position order) takes positions
    // 4j + 1 … 4j + 4; G's first two are stored swapped (see the module's notes).
    for (j, &p) in fn_pos[..n_fn].iter().enumerate() {
        if !keep[j] {
            continue;
        }
        let a = 4 * j + 1;
        let (r0, r1) = (register(val[a]), register(val[a + 1]));
        let (r0, r1) = if orf[usize::from(p)].symbol == Symbol::G {
            (r1, r0)
        } else {
            (r0, r1)
        };
        out.push(r0 | r1 << 8 | register(val[a + 2]) << 16 | register(val[a + 3]) << 24);
    }
    for j in (0..n_fn).filter(|&j| keep[j]) {
        let (t, f) = (bits(masks[j].0), bits(masks[j].1));
        if m_words == 1 {
            out.push(t | f << 16);
        } else {
            out.extend([t, f]);
        }
    }
    for (&v, a) in val.iter().zip(orf) {
        if v & CONST != 0 {
            out.push(a.constant as u32);
        }
    }
    for site in &mut sites[..n_sites] {
        let f = (*site >> 5 & 0x1f) as usize;
        *site = (*site & !(0x1f << 5)) | u32::from(renumber[f]) << 5;
    }
    for pair in sites[..n_sites].chunks(2) {
        out.push(pair[0] | pair.get(1).map_or(0, |s| s << 16));
    }
    (len, true)
}

/// [`compile_gene`]'s value tags: a function's, and a constant's (the index below).
const FUNC: u16 = 1 << 8;
const CONST: u16 = 1 << 9;
const INDEX: u16 = 0xff;

/// The register of a value that is not a function's: a sensor's opcode, or constant `c`
/// after the sensors.
#[inline]
fn register_of(v: u16) -> u32 {
    if v & CONST != 0 {
        NUM_SENSORS + u32::from(v & INDEX)
    } else {
        u32::from(v)
    }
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
