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

use std::sync::{Arc, Mutex};

use rayon::prelude::*;

use super::packed::Packed;
use super::packing;
use super::program::{Nodes, Programs};
use super::{Allele, Chromosome, Shape};

pub use super::lineage::{
    after_mutation, after_mutation_by, after_recombination, after_recombination_by, all_changed,
    Origin,
};
pub use super::segment::Segment;

/// Drones per segment (about; segments may be shorter to keep a group together).
pub const SEGMENT: usize = 1024;

/// The chromosomes of a population and their compiled programs.
#[derive(Debug)]
pub struct Genomes {
    shape: Shape,
    bytes_per: usize,
    /// Shared with the store's copies until either is rebuilt (see [`Clone`]).
    codes: Arc<Vec<u8>>,
    segs: Arc<Vec<Segment>>,
    /// Where each segment starts, and the total at the end.
    starts: Vec<usize>,
    /// Spare segments for rebuilding in place.
    spare: Mutex<Vec<(Segment, Vec<u8>)>>,
}

impl Clone for Genomes {
    /// A copy that shares this store's buffers until one of the two is rebuilt
    /// (copy on write): taking a generation's copy for its checkpoint costs nothing, and
    /// the writer reads the same bytes the next generation breeds from. A store rebuilt
    /// while a copy still shares its buffers leaves them to the copy and starts new ones;
    /// one rewritten or edited copies them first; so a copy never sees a change.
    fn clone(&self) -> Self {
        Genomes {
            shape: self.shape,
            bytes_per: self.bytes_per,
            codes: Arc::clone(&self.codes),
            segs: Arc::clone(&self.segs),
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

    /// [`Writer::push`] for a child held packed: its bytes taken as they are, and its
    /// changed genes compiled straight from them.
    pub fn push_packed(
        &mut self,
        child: &mut Packed,
        origins: &[Origin],
        source: Option<&Genomes>,
    ) {
        debug_assert_eq!(child.shape(), self.shape);
        let b = self.bytes_per;
        self.codes[self.n * b..(self.n + 1) * b].copy_from_slice(child.codes());
        self.seg.push_packed(child, origins, |d| {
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
            codes: Arc::new(Vec::new()),
            segs: Arc::new(Vec::new()),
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

    /// Whether this store's buffers are shared with a copy ([`Clone`]).
    pub fn is_shared(&self) -> bool {
        Arc::strong_count(&self.codes) > 1 || Arc::strong_count(&self.segs) > 1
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
        packing::unpack(self.codes(d), self.constants(d), self.shape.len(), out);
    }

    /// The ORF length of the gene that `origin` names (0 for [`Origin::CHANGED`]), as
    /// its compiled record keeps it.
    pub fn orf_of(&self, origin: Origin) -> usize {
        origin.parts().map_or(0, |(d, g)| {
            let (s, i) = self.locate(d);
            self.segs[s].orf(i, self.shape.genes(), g)
        })
    }

    /// Makes `out` drone `d`, packed as it is held.
    pub fn load(&self, d: usize, out: &mut Packed) {
        out.load(self.codes(d), self.constants(d));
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
        // The old contents are not read: buffers still shared with a copy are left to it.
        if Arc::get_mut(&mut self.codes).is_none() {
            self.codes = Arc::default();
        }
        if Arc::get_mut(&mut self.segs).is_none() {
            self.segs = Arc::default();
        }
        let (codes, segs) = own(&mut self.codes, &mut self.segs);
        codes.resize(total * self.bytes_per, 0);
        segs.resize_with(lens.len(), Segment::default);
        let slices = split_codes(codes, lens, self.bytes_per);
        let (shape, bytes_per) = (self.shape, self.bytes_per);
        let starts = &self.starts;
        segs.par_iter_mut()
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
        let (codes, segs) = own(&mut self.codes, &mut self.segs);
        let slices = split_codes(codes, &lens, bytes_per);
        let spare = &self.spare;
        let starts = &self.starts;
        segs.par_iter_mut()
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
        let (codes, segs) = own(&mut self.codes, &mut self.segs);
        let old_codes = codes[range.clone()].to_vec();
        let old = std::mem::take(&mut segs[k]);
        let view = SegmentView {
            shape,
            bytes_per,
            seg: &old,
            codes: &old_codes,
        };
        let mut w = Writer {
            shape,
            bytes_per,
            seg: &mut segs[k],
            codes: &mut codes[range],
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

/// A store's buffers, for writing: copied first (in parallel) where a copy of the store
/// still shares them.
fn own<'a>(
    codes: &'a mut Arc<Vec<u8>>,
    segs: &'a mut Arc<Vec<Segment>>,
) -> (&'a mut Vec<u8>, &'a mut Vec<Segment>) {
    if Arc::get_mut(codes).is_none() {
        *codes = Arc::new(codes.par_iter().copied().collect());
    }
    if Arc::get_mut(segs).is_none() {
        *segs = Arc::new(segs.par_iter().cloned().collect());
    }
    // Neither is shared now, so neither is copied again.
    (Arc::make_mut(codes), Arc::make_mut(segs))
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
