//! A store filled for the first time like its parents (`Genomes::rebuild_like`) is sized
//! once: none of its buffers is grown, and so copied, while it is filled, where the same
//! fill into an unsized store grows them over and over. Counted by an allocator that
//! counts reallocations of buffers of a kilobyte or more (a segment's, not the thread
//! pool's); this file holds one test so nothing else allocates meanwhile.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use immunooptidrone::algo::operators::Alphabet;
use immunooptidrone::algo::rng::{Op, Streams};
use immunooptidrone::genome::program::Programs;
use immunooptidrone::genome::store::{all_changed, Genomes, Writer, SEGMENT};
use immunooptidrone::genome::{Chromosome, Shape};

/// The system allocator, counting reallocations of a kilobyte or more.
struct Counting;

static REALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if layout.size() >= 1024 {
            REALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

#[test]
fn a_store_filled_like_its_parents_is_sized_once() {
    let shape = Shape::new(30, 5).unwrap();
    let n = 2 * SEGMENT + 301;
    let streams = Streams::new(3);
    let pop: Vec<Chromosome> = (0..n)
        .map(|i| Alphabet::default().chromosome(shape, &mut streams.rng(0, i as u64, Op::Init)))
        .collect();
    let mut src = Genomes::new(shape);
    let origins = all_changed(shape.genes());
    src.rebuild(&Genomes::segment_lens(n), |_, first, w| {
        for c in &pop[first..first + (n - first).min(SEGMENT)] {
            w.push(c.alleles(), &origins, None);
        }
    });
    // The parents in reverse, so that every segment's drones come from elsewhere.
    let fill = |_: usize, first: usize, w: &mut Writer<'_>| {
        for d in first..first + (n - first).min(SEGMENT) {
            w.copy(&src, n - 1 - d);
        }
    };
    let (mut like, mut plain) = (Genomes::new(shape), Genomes::new(shape));
    let before = REALLOCS.load(Ordering::Relaxed);
    like.rebuild_like(&Genomes::segment_lens(n), &src, fill);
    let sized = REALLOCS.load(Ordering::Relaxed) - before;
    plain.rebuild(&Genomes::segment_lens(n), fill);
    let grown = REALLOCS.load(Ordering::Relaxed) - before - sized;
    assert_eq!(
        sized, 0,
        "a store filled like its parents grew {sized} times"
    );
    assert!(grown > 10, "an unsized store grew only {grown} times");
    for d in 0..n {
        assert!(like.same(d, &src, n - 1 - d), "drone {d}");
        assert_eq!(like.program(d), plain.program(d));
        assert_eq!(like.nodes(d), plain.nodes(d));
    }
}
