//! One segment of the population store ([`super::store::Genomes`]): the variable-length
//! data of about [`super::store::SEGMENT`] drones (their constants, their compiled
//! programs with each gene record's offset, their node counts) in buffers of its own, so
//! that segments are built in parallel and keep their capacity from generation to
//! generation. Appending a drone here compiles its changed genes and copies the records
//! of the unchanged ones ([`super::lineage`]).

use super::lineage::Origin;
use super::packed::Packed;
use super::packing;
use super::program::{self, compile_gene, Nodes};
use super::{orf_length, Allele, Shape};

/// The bits of a segment's `gene_at` entry that hold the record's offset within its
/// drone's program (0: compiled away); the top byte holds the gene's ORF length (at most
/// 129). A drone's program is at most 1 + 1024 genes × 227 words, well within 24 bits.
const GENE_AT_OFFSET: u32 = 0xff_ffff;

/// One segment's variable-length data.
#[derive(Debug, Default)]
pub struct Segment {
    consts: Vec<i32>,
    const_end: Vec<u32>,
    words: Vec<u32>,
    word_end: Vec<u32>,
    gene_at: Vec<u32>,
    nodes: Vec<Nodes>,
}

impl Clone for Segment {
    fn clone(&self) -> Self {
        let mut s = Segment::default();
        s.clone_from(self);
        s
    }

    /// Copies `source` into this segment's buffers, keeping their capacity.
    fn clone_from(&mut self, source: &Self) {
        self.consts.clone_from(&source.consts);
        self.const_end.clone_from(&source.const_end);
        self.words.clone_from(&source.words);
        self.word_end.clone_from(&source.word_end);
        self.gene_at.clone_from(&source.gene_at);
        self.nodes.clone_from(&source.nodes);
    }
}

impl Segment {
    /// Empties the segment, keeping its capacity.
    pub(super) fn clear(&mut self) {
        self.consts.clear();
        self.const_end.clear();
        self.words.clear();
        self.word_end.clear();
        self.gene_at.clear();
        self.nodes.clear();
    }

    /// Drones held.
    pub(super) fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Drone `i`'s constants, in position order.
    pub(super) fn consts(&self, i: usize) -> &[i32] {
        let a = if i == 0 {
            0
        } else {
            self.const_end[i - 1] as usize
        };
        &self.consts[a..self.const_end[i] as usize]
    }

    /// Drone `i`'s compiled program.
    pub(super) fn words(&self, i: usize) -> &[u32] {
        let a = if i == 0 {
            0
        } else {
            self.word_end[i - 1] as usize
        };
        &self.words[a..self.word_end[i] as usize]
    }

    /// Drone `i`'s node counts per cycle.
    pub(super) fn nodes(&self, i: usize) -> Nodes {
        self.nodes[i]
    }

    /// Drone `i`'s `gene_at` entries, one per gene of its `genes`.
    pub(super) fn gene_at(&self, i: usize, genes: usize) -> &[u32] {
        &self.gene_at[i * genes..(i + 1) * genes]
    }

    /// The ORF length of gene `g` of drone `i` (of `genes` genes), as its record keeps it.
    pub(super) fn orf(&self, i: usize, genes: usize, g: usize) -> usize {
        (self.gene_at[i * genes + g] >> 24) as usize
    }

    /// Bytes held on the heap (capacity, not length).
    pub(super) fn bytes(&self) -> usize {
        self.consts.capacity() * 4
            + self.const_end.capacity() * 4
            + self.words.capacity() * 4
            + self.word_end.capacity() * 4
            + self.gene_at.capacity() * 4
            + self.nodes.capacity() * std::mem::size_of::<Nodes>()
    }

    /// Appends a copy of drone `i` of `from` (of `genes` genes): constants, program,
    /// record offsets and node counts.
    pub(super) fn copy_drone(&mut self, from: &Segment, i: usize, genes: usize) {
        self.consts.extend_from_slice(from.consts(i));
        self.const_end.push(self.consts.len() as u32);
        self.words.extend_from_slice(from.words(i));
        self.word_end.push(self.words.len() as u32);
        self.gene_at.extend_from_slice(from.gene_at(i, genes));
        self.nodes.push(from.nodes[i]);
    }

    /// Appends copies of the `n` drones `i .. i + n` of `from` (of `genes` genes): as
    /// [`Segment::copy_drone`] drone by drone, with one copy of each buffer's range and
    /// the ends moved by one offset.
    pub(super) fn copy_run(&mut self, from: &Segment, i: usize, n: usize, genes: usize) {
        if n == 0 {
            return;
        }
        let before = |ends: &[u32]| if i == 0 { 0 } else { ends[i - 1] };
        let (c0, w0) = (before(&from.const_end), before(&from.word_end));
        let (c1, w1) = (from.const_end[i + n - 1], from.word_end[i + n - 1]);
        let (cb, wb) = (self.consts.len() as u32, self.words.len() as u32);
        self.consts
            .extend_from_slice(&from.consts[c0 as usize..c1 as usize]);
        self.const_end
            .extend(from.const_end[i..i + n].iter().map(|&e| e - c0 + cb));
        self.words
            .extend_from_slice(&from.words[w0 as usize..w1 as usize]);
        self.word_end
            .extend(from.word_end[i..i + n].iter().map(|&e| e - w0 + wb));
        self.gene_at
            .extend_from_slice(&from.gene_at[i * genes..(i + n) * genes]);
        self.nodes.extend_from_slice(&from.nodes[i..i + n]);
    }

    /// Appends the constants and the program of a drone of `shape` whose alleles are
    /// `alleles` (packed: `codes`). Gene `g` whose `origins[g]` names an unchanged gene of a
    /// source drone that `locate` finds (its segment and index there) reuses its compiled
    /// record; the others are compiled.
    pub(super) fn push_drone<'s>(
        &mut self,
        shape: Shape,
        alleles: &[Allele],
        codes: &[u8],
        origins: &[Origin],
        locate: impl FnMut(usize) -> Option<(&'s Segment, usize)>,
    ) {
        packing::constants_into(alleles, codes, &mut self.consts);
        let n = shape.gene_len();
        let gene = |g: usize| &alleles[g * n..(g + 1) * n];
        self.push_program(
            shape,
            origins,
            locate,
            |g, words| compile_gene(gene(g), words),
            |g| orf_length(gene(g)),
        );
    }

    /// [`Segment::push_drone`] for a drone held packed ([`Packed`]): its constants are
    /// copied as they are, and the genes to compile are read from the packed codes.
    pub(super) fn push_packed<'s>(
        &mut self,
        child: &mut Packed,
        origins: &[Origin],
        locate: impl FnMut(usize) -> Option<(&'s Segment, usize)>,
    ) {
        child.count_all();
        let child = &*child;
        let shape = child.shape();
        let (codes, consts) = (child.codes(), child.constants());
        self.consts.extend_from_slice(consts);
        let n = shape.gene_len();
        self.push_program(
            shape,
            origins,
            locate,
            |g, words| {
                let consts = &consts[child.x_before_counted(g * n)..];
                program::compile_with(
                    |i| packing::symbol_at(codes, g * n + i),
                    |_, c| consts[c],
                    words,
                )
            },
            |g| child.orf_length(g),
        );
    }

    /// The program of a drone whose constants were just appended: each gene's record
    /// copied from its origin's where `locate` finds one, compiled by `compile` otherwise
    /// (called in gene order); `orf(g)` is gene `g`'s ORF length, checked against a
    /// reused record's in debug builds.
    fn push_program<'s>(
        &mut self,
        shape: Shape,
        origins: &[Origin],
        mut locate: impl FnMut(usize) -> Option<(&'s Segment, usize)>,
        mut compile: impl FnMut(usize, &mut Vec<u32>) -> (usize, bool),
        orf: impl Fn(usize) -> usize,
    ) {
        self.const_end.push(self.consts.len() as u32);
        // The program: copy unchanged records, compile the others.
        let words = &mut self.words;
        let start = words.len();
        words.push(0);
        let mut nodes = Nodes::default();
        let mut live = 0;
        let mut cached: Option<(usize, Option<(&Segment, usize)>)> = None;
        for g in 0..shape.genes() {
            let at = (words.len() - start) as u32;
            let reuse = origins.get(g).and_then(|o| o.parts()).and_then(|(d, sg)| {
                let loc = match cached {
                    Some((cd, loc)) if cd == d => loc,
                    _ => {
                        let loc = locate(d);
                        cached = Some((d, loc));
                        loc
                    }
                };
                loc.map(|(s, i)| (s, i, sg))
            });
            let (orf_len, is_live) = match reuse {
                Some((s, i, sg)) => {
                    let at = s.gene_at[i * shape.genes() + sg];
                    let (rec, orf_len) = ((at & GENE_AT_OFFSET) as usize, (at >> 24) as usize);
                    debug_assert_eq!(orf_len, orf(g));
                    if rec == 0 {
                        (orf_len, false)
                    } else {
                        let prog = s.words(i);
                        let len = program::record_len(prog[rec]);
                        words.extend_from_slice(&prog[rec..rec + len]);
                        (orf_len, true)
                    }
                }
                None => compile(g, words),
            };
            nodes.orf += orf_len as u32;
            // The record's offset, and the gene's ORF length in the top byte.
            let orf_bits = (orf_len as u32) << 24;
            if is_live {
                nodes.live += orf_len as u32;
                live += 1;
                self.gene_at.push(at | orf_bits);
            } else {
                self.gene_at.push(orf_bits);
            }
        }
        words[start] = live;
        self.word_end.push(words.len() as u32);
        self.nodes.push(nodes);
    }
}
