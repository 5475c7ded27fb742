//! The population store: every chromosome of a population, with its compiled program, in
//! a few flat buffers that are reused from generation to generation.
//!
//! - **Alleles** live in one flat buffer, 4 bits each (the alphabet has 15 symbols; the
//!   code of an allele is its symbol's opcode), two to a byte, `⌈L / 2⌉` bytes a drone
//!   ([`super::packing`]).
//! - **Constants** live apart: the values of a drone's `x` alleles, in position order.
//! - **Programs**: each drone's compiled program ([`super::program`]) is kept with it, and
//!   the offset of each gene's record within it, so that a child whose gene is unchanged
//!   copies the record instead of compiling it again ([`super::lineage`] says when).
//!
//! Constants and programs have a variable length per drone, so they are kept in
//! *segments* of about [`SEGMENT`] drones ([`super::segment`]), each with its own
//! buffers: a generation is built segment by segment in parallel, each segment appending
//! to its own buffers, and a segment's buffers keep their capacity when it is rebuilt.
//! Nothing is allocated per drone.

use std::sync::Mutex;

use rayon::prelude::*;

use super::packing;
use super::program::{Nodes, Programs};
use super::{Allele, Chromosome, Shape, Symbol};

pub use super::lineage::{after_mutation, after_recombination, all_changed, Origin};
pub use super::segment::Segment;

/// Drones per segment (about; segments may be shorter to keep a group together).
pub const SEGMENT: usize = 1024;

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
    /// A copy made in parallel, as [`Genomes::clone_from`] makes it.
    fn clone(&self) -> Self {
        let mut g = Genomes::new(self.shape);
        g.clone_from(self);
        g
    }

    /// Copies `source` into this store's buffers, keeping their capacity (a checkpoint's
    /// copy, made again every generation without allocating). Segment by segment in
    /// parallel, and the codes in parallel runs, so that a copy of 10⁶ drones (about
    /// 1.3 GB, allocated and first touched by the first copy) uses every core.
    fn clone_from(&mut self, source: &Self) {
        self.shape = source.shape;
        self.bytes_per = source.bytes_per;
        if self.codes.len() == source.codes.len() {
            self.codes
                .par_chunks_mut(1 << 16)
                .zip(source.codes.par_chunks(1 << 16))
                .for_each(|(d, s)| d.copy_from_slice(s));
        } else {
            self.codes.clear();
            self.codes.par_extend(source.codes.par_iter().copied());
        }
        self.segs.truncate(source.segs.len());
        let have = self.segs.len();
        self.segs
            .par_iter_mut()
            .zip(&source.segs[..have])
            .for_each(|(d, s)| d.clone_from(s));
        self.segs
            .par_extend(source.segs[have..].par_iter().cloned());
        self.starts.clone_from(&source.starts);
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
        let out = &mut self.codes[self.n * self.bytes_per..(self.n + 1) * self.bytes_per];
        packing::pack_into(alleles, out);
        self.seg.push_drone(shape, alleles, out, origins, |d| {
            source.map(|s| {
                let (k, i) = s.locate(d);
                (&s.segs[k], i)
            })
        });
        self.n += 1;
    }

    /// Appends a copy of drone `d` of `source` (of the same shape), program included.
    pub fn copy(&mut self, source: &Genomes, d: usize) {
        debug_assert_eq!(source.shape, self.shape);
        let (seg, i) = source.locate(d);
        let b = self.bytes_per;
        self.codes[self.n * b..(self.n + 1) * b].copy_from_slice(source.codes(d));
        self.seg
            .copy_drone(&source.segs[seg], i, self.shape.genes());
        self.n += 1;
    }
}

impl Writer<'_> {
    /// Appends copies of the `n` drones `d .. d + n` of `source` (of the same shape), as
    /// `n` calls of [`Writer::copy`] would, a run of drones within one of `source`'s
    /// segments at a time: a survivor set that keeps whole runs of a ranked population
    /// copies at the speed of its bytes.
    pub fn copy_run(&mut self, source: &Genomes, mut d: usize, mut n: usize) {
        debug_assert_eq!(source.shape, self.shape);
        let b = self.bytes_per;
        while n > 0 {
            let (seg, i) = source.locate(d);
            let m = n.min(source.starts[seg + 1] - d);
            self.codes[self.n * b..(self.n + m) * b]
                .copy_from_slice(&source.codes[d * b..(d + m) * b]);
            self.seg
                .copy_run(&source.segs[seg], i, m, self.shape.genes());
            self.n += m;
            d += m;
            n -= m;
        }
    }
}

impl Genomes {
    /// An empty store for chromosomes of `shape`.
    pub fn new(shape: Shape) -> Genomes {
        Genomes {
            shape,
            bytes_per: packing::packed_len(shape.len()),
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
            lines(bytemuck::cast_slice(seg.gene_at(i, g)));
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
        // A byte at a time, both of its symbols from one table look-up; then the
        // constants, found from masks of the x's (the work goes with the constants).
        let (pairs, rest) = out.as_chunks_mut::<2>();
        for (pair, &b) in pairs.iter_mut().zip(codes) {
            *pair = packing::ALLELE_PAIRS[usize::from(b)];
        }
        if let ([a], Some(&b)) = (rest, codes.last()) {
            *a = Allele::symbol_or_zero(packing::PAIRS[usize::from(b)][0]);
        }
        let mut k = 0;
        for (r, mut m) in packing::x_masks(codes).enumerate() {
            while m != 0 {
                let i = 64 * r + m.trailing_zeros() as usize;
                if let (Some(a), Some(&c)) = (out.get_mut(i), consts.get(k)) {
                    a.constant = c;
                    k += 1;
                }
                m &= m - 1;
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
        if !n.is_multiple_of(SEGMENT) {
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
        w.seg.copy_drone(self.seg, i, self.shape.genes());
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
        self.segs[s].nodes(i)
    }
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
