//! The population store: every chromosome of a population, with its compiled program, in
//! a few flat buffers that are reused from generation to generation.
//!
//! - **Alleles** live in one flat buffer, 4 bits each (the alphabet has 15 symbols; the
//!   code of an allele is its symbol's opcode), two to a byte, `⌈L / 2⌉` bytes a drone.
//! - **Constants** live apart: the values of a drone's `x` alleles, in position order.
//! - **Programs**: each drone's compiled program ([`super::program`]) is kept with it, and
//!   the offset of each gene's record within it, so that a child whose gene is unchanged
//!   copies the record instead of compiling it again.
//!
//! Constants and programs have a variable length per drone, so they are kept in
//! *segments* of about [`SEGMENT`] drones, each with its own buffers: a generation is
//! built segment by segment in parallel, each segment appending to its own buffers, and a
//! segment's buffers keep their capacity when it is rebuilt. Nothing is allocated per
//! drone.

use std::sync::Mutex;

use rayon::prelude::*;

use super::program::{self, compile_gene, Nodes, Programs};
use super::{orf_length, Allele, Chromosome, Shape, Symbol};

/// Drones per segment (about; segments may be shorter to keep a group together).
pub const SEGMENT: usize = 1024;

/// Symbols by opcode: the inverse of [`Symbol::opcode`].
const BY_CODE: [Symbol; 16] = {
    let mut t = [Symbol::L; 16];
    let mut i = 0;
    while i < Symbol::TERMINALS.len() {
        t[Symbol::TERMINALS[i] as usize] = Symbol::TERMINALS[i];
        i += 1;
    }
    let mut j = 0;
    while j < Symbol::FUNCTIONS.len() {
        t[Symbol::FUNCTIONS[j] as usize] = Symbol::FUNCTIONS[j];
        j += 1;
    }
    t
};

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

    fn parts(self) -> Option<(usize, usize)> {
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

/// The bits of a segment's `gene_at` entry that hold the record's offset within its
/// drone's program (0: compiled away); the top byte holds the gene's ORF length (at most
/// 129). A drone's program is at most 1 + 1024 genes × 227 words, well within 24 bits.
const GENE_AT_OFFSET: u32 = 0xff_ffff;

/// One segment's variable-length data.
#[derive(Clone, Debug, Default)]
pub struct Segment {
    consts: Vec<i32>,
    const_end: Vec<u32>,
    words: Vec<u32>,
    word_end: Vec<u32>,
    gene_at: Vec<u32>,
    nodes: Vec<Nodes>,
}

impl Segment {
    fn clear(&mut self) {
        self.consts.clear();
        self.const_end.clear();
        self.words.clear();
        self.word_end.clear();
        self.gene_at.clear();
        self.nodes.clear();
    }

    fn len(&self) -> usize {
        self.nodes.len()
    }

    fn consts(&self, i: usize) -> &[i32] {
        let a = if i == 0 {
            0
        } else {
            self.const_end[i - 1] as usize
        };
        &self.consts[a..self.const_end[i] as usize]
    }

    fn words(&self, i: usize) -> &[u32] {
        let a = if i == 0 {
            0
        } else {
            self.word_end[i - 1] as usize
        };
        &self.words[a..self.word_end[i] as usize]
    }

    fn bytes(&self) -> usize {
        self.consts.capacity() * 4
            + self.const_end.capacity() * 4
            + self.words.capacity() * 4
            + self.word_end.capacity() * 4
            + self.gene_at.capacity() * 4
            + self.nodes.capacity() * std::mem::size_of::<Nodes>()
    }
}

/// The chromosomes of a population and their compiled programs.
#[derive(Debug)]
pub struct Genomes {
    shape: Shape,
    bytes_per: usize,
    codes: Vec<u8>,
    segs: Vec<Segment>,
    /// Where each segment starts, and the total at the end.
    starts: Vec<usize>,
    /// Spare segments for rebuilding in place.
    spare: Mutex<Vec<(Segment, Vec<u8>)>>,
}

impl Clone for Genomes {
    fn clone(&self) -> Self {
        Genomes {
            shape: self.shape,
            bytes_per: self.bytes_per,
            codes: self.codes.clone(),
            segs: self.segs.clone(),
            starts: self.starts.clone(),
            spare: Mutex::new(Vec::new()),
        }
    }
}

impl PartialEq for Genomes {
    fn eq(&self, other: &Self) -> bool {
        self.shape == other.shape
            && self.len() == other.len()
            && (0..self.len()).all(|d| self.same(d, other, d))
    }
}

/// Appends drones to one segment of a store being built.
pub struct Writer<'a> {
    shape: Shape,
    bytes_per: usize,
    seg: &'a mut Segment,
    codes: &'a mut [u8],
    n: usize,
}

impl Writer<'_> {
    /// Drones written so far.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether nothing was written yet.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Appends a drone whose alleles are `alleles`. Gene `g` whose `origins[g]` names an
    /// unchanged gene of `source` reuses its compiled record; the others are compiled.
    pub fn push(&mut self, alleles: &[Allele], origins: &[Origin], source: Option<&Genomes>) {
        let shape = self.shape;
        debug_assert_eq!(alleles.len(), shape.len());
        // Alleles, two to a byte.
        let out = &mut self.codes[self.n * self.bytes_per..(self.n + 1) * self.bytes_per];
        let pairs = alleles.chunks_exact(2);
        if let ([a], Some(b)) = (pairs.remainder(), out.last_mut()) {
            *b = a.symbol as u8;
        }
        for (b, pair) in out.iter_mut().zip(pairs) {
            *b = pair[0].symbol as u8 | (pair[1].symbol as u8) << 4;
        }
        // Branch-free: write every allele's constant into a buffer on the stack, advancing
        // only past those of the x's, and keep those.
        let mut buf = [0i32; 256];
        for chunk in alleles.chunks(buf.len()) {
            let mut k = 0;
            for a in chunk {
                buf[k] = a.constant;
                k += usize::from(a.symbol == Symbol::X);
            }
            self.seg.consts.extend_from_slice(&buf[..k]);
        }
        self.seg.const_end.push(self.seg.consts.len() as u32);
        // The program: copy unchanged records, compile the others.
        let words = &mut self.seg.words;
        let start = words.len();
        words.push(0);
        let mut nodes = Nodes::default();
        let mut live = 0;
        let n = shape.gene_len();
        let mut cached: Option<(usize, (usize, usize))> = None;
        for (g, gene) in alleles.chunks(n).enumerate() {
            let at = (words.len() - start) as u32;
            let reuse = origins
                .get(g)
                .and_then(|o| o.parts())
                .and_then(|(d, sg)| source.map(|s| (s, d, sg)));
            let (orf, is_live) = match reuse {
                Some((src, d, sg)) => {
                    let (seg, i) = match cached {
                        Some((cd, loc)) if cd == d => loc,
                        _ => {
                            let loc = src.locate(d);
                            cached = Some((d, loc));
                            loc
                        }
                    };
                    let s = &src.segs[seg];
                    let at = s.gene_at[i * shape.genes() + sg];
                    let (rec, orf) = ((at & GENE_AT_OFFSET) as usize, (at >> 24) as usize);
                    debug_assert_eq!(orf, orf_length(gene));
                    if rec == 0 {
                        (orf, false)
                    } else {
                        let prog = s.words(i);
                        let len = program::record_len(prog[rec]);
                        words.extend_from_slice(&prog[rec..rec + len]);
                        (orf, true)
                    }
                }
                None => compile_gene(gene, words),
            };
            nodes.orf += orf as u32;
            // The record's offset, and the gene's ORF length in the top byte.
            let orf_bits = (orf as u32) << 24;
            if is_live {
                nodes.live += orf as u32;
                live += 1;
                self.seg.gene_at.push(at | orf_bits);
            } else {
                self.seg.gene_at.push(orf_bits);
            }
        }
        words[start] = live;
        self.seg.word_end.push(words.len() as u32);
        self.seg.nodes.push(nodes);
        self.n += 1;
    }

    /// Appends a copy of drone `d` of `source` (of the same shape), program included.
    pub fn copy(&mut self, source: &Genomes, d: usize) {
        debug_assert_eq!(source.shape, self.shape);
        let (seg, i) = source.locate(d);
        let s = &source.segs[seg];
        let b = self.bytes_per;
        self.codes[self.n * b..(self.n + 1) * b].copy_from_slice(source.codes(d));
        self.seg.consts.extend_from_slice(s.consts(i));
        self.seg.const_end.push(self.seg.consts.len() as u32);
        self.seg.words.extend_from_slice(s.words(i));
        self.seg.word_end.push(self.seg.words.len() as u32);
        let g = self.shape.genes();
        self.seg
            .gene_at
            .extend_from_slice(&s.gene_at[i * g..(i + 1) * g]);
        self.seg.nodes.push(s.nodes[i]);
        self.n += 1;
    }
}

impl Genomes {
    /// An empty store for chromosomes of `shape`.
    pub fn new(shape: Shape) -> Genomes {
        Genomes {
            shape,
            bytes_per: shape.len().div_ceil(2),
            codes: Vec::new(),
            segs: Vec::new(),
            starts: vec![0],
            spare: Mutex::new(Vec::new()),
        }
    }

    /// The shape of every chromosome held.
    pub fn shape(&self) -> Shape {
        self.shape
    }

    /// Chromosomes held.
    pub fn len(&self) -> usize {
        *self.starts.last().expect("starts holds the end")
    }

    /// Whether none is held.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Bytes the store holds on the heap (capacity, not length).
    pub fn heap_bytes(&self) -> usize {
        self.codes.capacity()
            + self.segs.iter().map(Segment::bytes).sum::<usize>()
            + self.starts.capacity() * 8
    }

    /// Segment and index within it of drone `d`.
    fn locate(&self, d: usize) -> (usize, usize) {
        let s = self.starts.partition_point(|&x| x <= d) - 1;
        (s, d - self.starts[s])
    }

    /// Asks the processor to start loading drone `d`'s data (codes, constants, program,
    /// record offsets) into cache, ahead of a [`Genomes::decode`] or a reuse of its records:
    /// parents are drawn at random, so without it every child waits on memory.
    pub fn prefetch(&self, d: usize) {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
            let (s, i) = self.locate(d);
            let seg = &self.segs[s];
            let g = self.shape.genes();
            let lines = |bytes: &[u8]| {
                for k in (0..bytes.len()).step_by(64) {
                    // SAFETY: a prefetch never faults and reads nothing; the address lies
                    // within a live slice.
                    unsafe { _mm_prefetch::<_MM_HINT_T0>(bytes.as_ptr().add(k).cast()) };
                }
            };
            lines(self.codes(d));
            lines(bytemuck::cast_slice(seg.consts(i)));
            lines(bytemuck::cast_slice(seg.words(i)));
            lines(bytemuck::cast_slice(&seg.gene_at[i * g..(i + 1) * g]));
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = d;
    }

    /// Drone `d`'s packed allele codes.
    pub fn codes(&self, d: usize) -> &[u8] {
        &self.codes[d * self.bytes_per..(d + 1) * self.bytes_per]
    }

    /// Drone `d`'s constants, in position order.
    pub fn constants(&self, d: usize) -> &[i32] {
        let (s, i) = self.locate(d);
        self.segs[s].consts(i)
    }

    /// Writes drone `d`'s alleles into `out` (resized to fit).
    pub fn decode(&self, d: usize, out: &mut Vec<Allele>) {
        let len = self.shape.len();
        if out.len() != len {
            out.clear();
            out.resize(len, Allele::symbol(Symbol::A));
        }
        let codes = self.codes(d);
        let consts = self.constants(d);
        let mut k = 0;
        for (pair, &b) in out.chunks_mut(2).zip(codes) {
            for (j, a) in pair.iter_mut().enumerate() {
                let s = BY_CODE[usize::from(b >> (4 * j) & 0xf)];
                let x = s == Symbol::X;
                a.symbol = s;
                // Branch-free: constants are too irregular to predict.
                a.constant = consts.get(k).copied().unwrap_or(0) & -i32::from(x);
                k += usize::from(x);
            }
        }
        debug_assert_eq!(k, consts.len());
    }

    /// Drone `d` as a chromosome.
    pub fn chromosome(&self, d: usize) -> Chromosome {
        let mut a = Vec::with_capacity(self.shape.len());
        self.decode(d, &mut a);
        Chromosome::from_alleles(self.shape, a).expect("the store holds valid chromosomes")
    }

    /// Whether drone `d` has the same alleles as drone `e` of `other`.
    pub fn same(&self, d: usize, other: &Genomes, e: usize) -> bool {
        self.shape == other.shape
            && self.codes(d) == other.codes(e)
            && self.constants(d) == other.constants(e)
    }

    /// Empties the store and fills it again in segments of `lens` drones, in parallel:
    /// `fill(segment, first drone, writer)` must write exactly `lens[segment]` drones.
    /// The buffers keep their capacity.
    pub fn rebuild<F>(&mut self, lens: &[usize], fill: F)
    where
        F: Fn(usize, usize, &mut Writer<'_>) + Sync,
    {
        let total: usize = lens.iter().sum();
        self.starts.clear();
        self.starts.push(0);
        for &l in lens {
            self.starts
                .push(self.starts.last().copied().unwrap_or(0) + l);
        }
        self.codes.resize(total * self.bytes_per, 0);
        self.segs.resize_with(lens.len(), Segment::default);
        let slices = split_codes(&mut self.codes, lens, self.bytes_per);
        let (shape, bytes_per) = (self.shape, self.bytes_per);
        let starts = &self.starts;
        self.segs
            .par_iter_mut()
            .zip(slices)
            .enumerate()
            .for_each(|(k, (seg, codes))| {
                seg.clear();
                let mut w = Writer {
                    shape,
                    bytes_per,
                    seg,
                    codes,
                    n: 0,
                };
                fill(k, starts[k], &mut w);
                assert_eq!(w.n, lens[k], "segment {k} written whole");
            });
    }

    /// Rebuilds the segments in place, in parallel: `fill(segment, first drone, writer,
    /// old)` writes the segment's new drones (as many as it had) given its old contents
    /// `old` (a store view of that one segment, drone 0 its first). Drone codes are
    /// written through the writer, so `fill` must read what it needs from `old` and from
    /// other stores only.
    pub fn rewrite<F>(&mut self, fill: F)
    where
        F: Fn(usize, usize, &mut Writer<'_>, &SegmentView<'_>) + Sync,
    {
        let (shape, bytes_per) = (self.shape, self.bytes_per);
        let lens: Vec<usize> = self.starts.windows(2).map(|w| w[1] - w[0]).collect();
        let slices = split_codes(&mut self.codes, &lens, bytes_per);
        let spare = &self.spare;
        let starts = &self.starts;
        self.segs
            .par_iter_mut()
            .zip(slices)
            .enumerate()
            .for_each(|(k, (seg, codes))| {
                // A spare segment and code buffer, reused from rewrite to rewrite.
                let (mut fresh, mut old_codes) = spare
                    .lock()
                    .unwrap_or_else(|p| p.into_inner())
                    .pop()
                    .unwrap_or_default();
                old_codes.clear();
                old_codes.extend_from_slice(codes);
                fresh.clear();
                std::mem::swap(seg, &mut fresh);
                let old = SegmentView {
                    shape,
                    bytes_per,
                    seg: &fresh,
                    codes: &old_codes,
                };
                let mut w = Writer {
                    shape,
                    bytes_per,
                    seg,
                    codes,
                    n: 0,
                };
                fill(k, starts[k], &mut w, &old);
                assert_eq!(w.n, lens[k], "segment {k} rewritten whole");
                spare
                    .lock()
                    .unwrap_or_else(|p| p.into_inner())
                    .push((fresh, old_codes));
            });
    }

    /// Replaces drone `d` with a copy of drone `e` of `source` (rebuilding `d`'s segment).
    pub fn replace(&mut self, d: usize, source: &Genomes, e: usize) {
        let (k, i) = self.locate(d);
        let (shape, bytes_per) = (self.shape, self.bytes_per);
        let range = self.starts[k] * bytes_per..self.starts[k + 1] * bytes_per;
        let old_codes = self.codes[range.clone()].to_vec();
        let old = std::mem::take(&mut self.segs[k]);
        let view = SegmentView {
            shape,
            bytes_per,
            seg: &old,
            codes: &old_codes,
        };
        let mut w = Writer {
            shape,
            bytes_per,
            seg: &mut self.segs[k],
            codes: &mut self.codes[range],
            n: 0,
        };
        for j in 0..view.len() {
            if j == i {
                w.copy(source, e);
            } else {
                view.copy_to(j, &mut w);
            }
        }
    }

    /// The lengths of segments of at most [`SEGMENT`] drones covering `n` drones.
    pub fn segment_lens(n: usize) -> Vec<usize> {
        let mut v = vec![SEGMENT; n / SEGMENT];
        if n % SEGMENT > 0 {
            v.push(n % SEGMENT);
        }
        v
    }
}

/// The allele codes cut into one slice per segment of `lens` drones.
fn split_codes<'a>(codes: &'a mut [u8], lens: &[usize], bytes_per: usize) -> Vec<&'a mut [u8]> {
    let mut slices = Vec::with_capacity(lens.len());
    let mut rest = codes;
    for &l in lens {
        let (a, b) = rest.split_at_mut(l * bytes_per);
        slices.push(a);
        rest = b;
    }
    slices
}

/// A read-only view of one segment's old contents during [`Genomes::rewrite`].
pub struct SegmentView<'a> {
    shape: Shape,
    bytes_per: usize,
    seg: &'a Segment,
    codes: &'a [u8],
}

impl SegmentView<'_> {
    /// Copies drone `i` of this view into `w`.
    pub fn copy_to(&self, i: usize, w: &mut Writer<'_>) {
        let b = self.bytes_per;
        w.codes[w.n * b..(w.n + 1) * b].copy_from_slice(&self.codes[i * b..(i + 1) * b]);
        w.seg.consts.extend_from_slice(self.seg.consts(i));
        w.seg.const_end.push(w.seg.consts.len() as u32);
        w.seg.words.extend_from_slice(self.seg.words(i));
        w.seg.word_end.push(w.seg.words.len() as u32);
        let g = self.shape.genes();
        w.seg
            .gene_at
            .extend_from_slice(&self.seg.gene_at[i * g..(i + 1) * g]);
        w.seg.nodes.push(self.seg.nodes[i]);
        w.n += 1;
    }

    /// Drones in the view.
    pub fn len(&self) -> usize {
        self.seg.len()
    }

    /// Whether the view is empty.
    pub fn is_empty(&self) -> bool {
        self.seg.len() == 0
    }
}

impl Programs for Genomes {
    fn len(&self) -> usize {
        Genomes::len(self)
    }

    fn program(&self, d: usize) -> &[u32] {
        let (s, i) = self.locate(d);
        self.segs[s].words(i)
    }

    fn nodes(&self, d: usize) -> Nodes {
        let (s, i) = self.locate(d);
        self.segs[s].nodes[i]
    }
}

/// Every gene changed: compile the whole drone.
pub fn all_changed(genes: usize) -> Vec<Origin> {
    vec![Origin::CHANGED; genes]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::algo::operators::Alphabet;
    use crate::algo::rng::{Op, Streams};
    use crate::genome::program::ProgramBatch;

    fn random(shape: Shape, n: usize) -> Vec<Chromosome> {
        let s = Streams::new(3);
        (0..n)
            .map(|i| Alphabet::default().chromosome(shape, &mut s.rng(0, i as u64, Op::Init)))
            .collect()
    }

    fn store_of(shape: Shape, pop: &[Chromosome]) -> Genomes {
        let mut g = Genomes::new(shape);
        let origins = all_changed(shape.genes());
        g.rebuild(&Genomes::segment_lens(pop.len()), |_, first, w| {
            for c in &pop[first..first + w_len(pop.len(), first)] {
                w.push(c.alleles(), &origins, None);
            }
        });
        g
    }

    fn w_len(n: usize, first: usize) -> usize {
        (n - first).min(SEGMENT)
    }

    #[test]
    fn round_trips_and_compiles_like_the_batch() {
        let shape = Shape::new(7, 4).unwrap();
        let pop = random(shape, 2 * SEGMENT + 17);
        let g = store_of(shape, &pop);
        assert_eq!(g.len(), pop.len());
        let batch = ProgramBatch::new(shape, &pop);
        for (d, c) in pop.iter().enumerate() {
            assert_eq!(&g.chromosome(d), c);
            assert_eq!(g.program(d), batch.program(d));
            assert_eq!(g.nodes(d), batch.nodes(d));
        }
    }

    #[test]
    fn reused_records_equal_compiled_ones() {
        let shape = Shape::new(9, 3).unwrap();
        let pop = random(shape, 300);
        let src = store_of(shape, &pop);
        // Each child: drone d's genes in reverse order, records reused by origin.
        let mut kids = Genomes::new(shape);
        kids.rebuild(&[pop.len()], |_, _, w| {
            let n = shape.gene_len();
            for (d, c) in pop.iter().enumerate() {
                let mut a = Vec::new();
                let mut o = Vec::new();
                for g in (0..shape.genes()).rev() {
                    a.extend_from_slice(&c.alleles()[g * n..(g + 1) * n]);
                    o.push(Origin::of(d, g));
                }
                w.push(&a, &o, Some(&src));
            }
        });
        for d in 0..pop.len() {
            let c = kids.chromosome(d);
            let b = ProgramBatch::new(shape, std::slice::from_ref(&c));
            assert_eq!(kids.program(d), b.program(0));
            assert_eq!(kids.nodes(d), b.nodes(0));
        }
    }

    #[test]
    fn rewrite_and_copy_keep_drones_whole() {
        let shape = Shape::new(5, 5).unwrap();
        let pop = random(shape, SEGMENT + 5);
        let mut g = store_of(shape, &pop);
        let other = g.clone();
        // Reverse every segment in place.
        g.rewrite(|_, _, w, old| {
            for i in (0..old.len()).rev() {
                old.copy_to(i, w);
            }
        });
        assert_eq!(g.chromosome(0), pop[SEGMENT - 1]);
        assert_eq!(g.chromosome(SEGMENT), pop[SEGMENT + 4]);
        assert!(g.same(SEGMENT - 1, &other, 0));
        assert!(!g.same(0, &other, 0) || pop[0] == pop[SEGMENT - 1]);
        let mut h = Genomes::new(shape);
        h.rebuild(&[3], |_, _, w| {
            for d in [4, 0, SEGMENT + 2] {
                w.copy(&other, d);
            }
        });
        assert_eq!(h.chromosome(0), pop[4]);
        assert_eq!(h.program(2), other.program(SEGMENT + 2));
        assert_eq!(h.chromosome(1), pop[0]);
    }

    #[test]
    fn compact_at_30_by_5() {
        // The resident bytes a drone needs at Table 2's shape stay well under 2 KB.
        let shape = Shape::new(30, 5).unwrap();
        let pop = random(shape, 4 * SEGMENT);
        let g = store_of(shape, &pop);
        let per = g.heap_bytes() / pop.len();
        // About 1.2 KB measured; with its id and evaluation a drone stays within 2 KB.
        assert!(per < 1500, "{per} bytes per drone");
        let member = per + 8 + std::mem::size_of::<crate::eval::Evaluation>();
        assert!(member <= 2048, "{member} bytes per member");
    }
}
