//! The GPU evaluator: the wgpu host side of the flight shader in `shaders/`.
//!
//! The shader is the WGSL twin of the CPU reference ([`crate::sim`], which
//! [`super::cpu`] flies): one invocation per drone flies a slice of the drone's life and writes
//! its state; the final [`crate::layout::DroneResult`] equals the CPU's bit for bit. It
//! reads the programs compiled by [`crate::genome::program`] (kept with each chromosome,
//! live words only), behind a per-drone offset table and interleaved in groups of
//! [`GpuEvaluator::interleave`] drones, word by word, so that the lanes of a group read
//! one block; the host lays each chunk out in parallel ([`lay_out_chunk`]). The register
//! file is sized for the population's heads: each pipeline is built from the shader text
//! with `MAX_REGS` rewritten ([`shader_source`]).
//!
//! [`GpuEvaluator`] follows wgpu's `repeated_compute` example: the device, queue,
//! pipeline and bind group layout are created once in [`GpuEvaluator::new`]; the
//! population buffers are created on the first batch and reused, growing only when a
//! batch needs more; the world (its [`crate::layout::FlightParams`] uniform, the shared
//! tables and the heightmap texture) is uploaded once per [`World::id`]. A batch whose
//! buffers would exceed the device's binding or buffer size is flown in chunks (the host
//! lays out chunk i + 1 while the device flies chunk i), and a chunk needing more
//! workgroups than one dispatch dimension allows is dispatched in 2-D.
//!
//! A flight is split over dispatches of at most [`GpuEvaluator::cycles_per_dispatch`]
//! cycles (*slices*), each resuming where the last one stopped; between two slices the
//! device packs the drones still flying into a queue of their original indices and the
//! next slice is an indirect dispatch over that queue alone, so that no lane group waits
//! on one long-lived drone while its other lanes have ended (`shaders/fly.wgsl`; no
//! readback between slices). The slice length is the evaluator's default
//! ([`DEFAULT_CYCLES_PER_DISPATCH_CPU`], [`DEFAULT_CYCLES_PER_DISPATCH_GPU`]) unless set
//! ([`GpuEvaluator::set_cycles_per_dispatch`]); on a CPU adapter (llvmpipe, lavapipe) it is
//! bounded so that one dispatch stays inside Mesa's 65 535 loop iterations per invocation
//! ([`LLVMPIPE_LOOP_ITERATIONS`]), which would otherwise cut long flights short. Where the
//! adapter has no indirect dispatch, every slice is dispatched over every drone.
//!
//! Every failure becomes an [`EvalError`] with one line; nothing panics. No adapter or no
//! device is [`EvalError::Backend`]; a batch or world the device refuses (a buffer over a
//! binding limit, a texture over the size limit, a program too long for a software
//! adapter, a mixed shape) is [`EvalError::Request`], after which the evaluator still
//! works; a lost device, running out of memory, a failed submission, wait or map is
//! [`EvalError::DeviceLost`].

mod adapter;
mod batch;
mod errors;
mod limits;
mod open;
mod resources;
mod shader;

use std::collections::HashMap;
use std::fmt;
use std::sync::{Arc, Mutex};

pub use adapter::{
    adapter_available, list_adapters, pick_adapter, texture_limit, AdapterChoice, AdapterSummary,
    GPU_INDEX_ENV,
};
pub use batch::lay_out_chunk;
pub use limits::{
    loop_iterations_per_cycle, GpuLimits, DEFAULT_CYCLES_PER_DISPATCH_CPU,
    DEFAULT_CYCLES_PER_DISPATCH_GPU, DEFAULT_INTERLEAVE_CPU, DEFAULT_INTERLEAVE_GPU,
    LLVMPIPE_LOOP_ITERATIONS, MAX_CHUNK_BINDING_BYTES,
};
pub use shader::{
    shader_source, CYCLES_OVERRIDE, ENTRY_POINT, GROUPS_OVERRIDE, QUEUE_OVERRIDE, SHADER_FILES,
    SHADER_SOURCE, SLICE_ENTRY_POINTS,
};

use super::{EvalError, Evaluator, Flights, MixedBatch};
use crate::genome::Shape;
use crate::layout::{FlightParams, DRONE_PART_SHIFT};
use crate::world::World;
use errors::Faults;
use resources::{BindGroups, Layouts, PopulationBuffers, Timestamps, WorldOnDevice};

/// The wgpu evaluator.
pub struct GpuEvaluator {
    backend: &'static str,
    info: wgpu::AdapterInfo,
    device: wgpu::Device,
    queue: wgpu::Queue,
    layouts: Layouts,
    /// Shader modules by their register count.
    modules: HashMap<u32, wgpu::ShaderModule>,
    /// Pipelines by their entry point, `MAX_CYCLES_PER_DISPATCH`, register count and
    /// `QUEUE_SURVIVORS`.
    pipelines: HashMap<(&'static str, u32, u32, bool), wgpu::ComputePipeline>,
    params: wgpu::Buffer,
    batch: wgpu::Buffer,
    tables: wgpu::Buffer,
    max_binding: u64,
    max_groups: u32,
    max_texture_side: u32,
    faults: Arc<Mutex<Faults>>,
    world: Option<WorldOnDevice>,
    buffers: Option<PopulationBuffers>,
    bind_groups: Option<BindGroups>,
    /// Whether slices are packed on the device with indirect dispatches (the adapter has
    /// them, and [`GpuLimits::no_indirect`] is not set).
    indirect: bool,
    /// Cycles per dispatch asked for ([`GpuEvaluator::set_cycles_per_dispatch`]).
    cycles_override: Option<u32>,
    /// Flight dispatches recorded so far, every slice of every chunk.
    slices_flown: u64,
    /// The chunk being flown and the next one, laid out for upload, kept between batches.
    scratch_words: Vec<u32>,
    scratch_next: Vec<u32>,
    /// Drones whose programs are interleaved word by word in the upload.
    interleave: usize,
    chunks_flown: u64,
    dispatches_2d: u64,
    uploaded_bytes: u64,
    /// The timestamp queries, where the adapter has them.
    timestamps: Option<Timestamps>,
    /// Nanoseconds of kernel time of the batch being flown, summed over its chunks.
    kernel_ns: f64,
}

impl fmt::Debug for GpuEvaluator {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("GpuEvaluator")
            .field("backend", &self.backend)
            .field("adapter", &self.adapter())
            .field("max_binding", &self.max_binding)
            .field("max_groups", &self.max_groups)
            .finish_non_exhaustive()
    }
}

impl GpuEvaluator {
    /// The adapter this evaluator runs on.
    pub fn adapter_summary(&self) -> AdapterSummary {
        AdapterSummary::of(&self.info)
    }

    /// Largest buffer one chunk binds, bytes.
    pub fn max_binding_bytes(&self) -> u64 {
        self.max_binding
    }

    /// Most workgroups along one dispatch dimension.
    pub fn max_groups_per_dim(&self) -> u32 {
        self.max_groups
    }

    /// Chunks flown so far (one compute pass each, of one or more slices), and how many
    /// of them were dispatched in 2-D.
    pub fn dispatch_counts(&self) -> (u64, u64) {
        (self.chunks_flown, self.dispatches_2d)
    }

    /// Drones whose programs are interleaved word by word in the upload (1: end to end).
    pub fn interleave(&self) -> usize {
        self.interleave
    }

    /// Sets [`GpuEvaluator::interleave`] (1 to 65 536), for measuring the layouts.
    pub fn set_interleave(&mut self, drones: usize) {
        self.interleave = drones.clamp(1, 1 << 16);
    }

    /// Asks for slices of `cycles` control cycles (`None`: the evaluator's default, see
    /// [`GpuEvaluator::cycles_per_dispatch`]), for measuring and testing the slices. A
    /// count above what the adapter allows for a shape is flown at that bound; 0 counts
    /// as 1.
    pub fn set_cycles_per_dispatch(&mut self, cycles: Option<u32>) {
        self.cycles_override = cycles.map(|c| c.max(1));
    }

    /// Whether slices are packed on the device (indirect dispatches over the drones still
    /// flying) rather than every drone resumed by every dispatch.
    pub fn compacts_slices(&self) -> bool {
        self.indirect
    }

    /// Flight dispatches recorded so far: one per slice of every chunk (a whole flight in
    /// one dispatch counts one).
    pub fn slices_flown(&self) -> u64 {
        self.slices_flown
    }

    /// Bytes of laid-out programs (offset tables included) uploaded so far.
    pub fn uploaded_bytes(&self) -> u64 {
        self.uploaded_bytes
    }

    /// Whether the adapter has timestamp queries, so that each batch's [`Flights`] carries
    /// the time of its dispatches.
    pub fn has_timestamps(&self) -> bool {
        self.timestamps.is_some()
    }
}

impl Evaluator for GpuEvaluator {
    fn backend(&self) -> &'static str {
        self.backend
    }

    fn adapter(&self) -> String {
        self.adapter_summary().to_string()
    }

    /// Every drone of the mixed batch in the same dispatches, each with its part's flight
    /// parameters (one copy of each distinct set on the device, indexed from the drone's
    /// header word), sized for the batch's envelope shape. A one-part batch is uploaded
    /// with no part in the drones' header words, as a single population always was. The
    /// hook is told once a chunk's results are read back (a batch of one chunk reports
    /// once, at its end).
    fn fly_mixed(&mut self, batch: &MixedBatch<'_>) -> Result<Flights, EvalError> {
        batch.check()?;
        let Some(first) = batch.parts.first() else {
            return Ok(Flights::default());
        };
        let shape = batch.envelope()?;
        let mut params: Vec<FlightParams> = Vec::new();
        let index: Vec<u32> = batch
            .parts
            .iter()
            .map(|p| {
                let at = params.iter().position(|q| *q == p.world.params);
                at.unwrap_or_else(|| {
                    params.push(p.world.params);
                    params.len() - 1
                }) as u32
            })
            .collect();
        if params.len() > (u32::MAX >> DRONE_PART_SHIFT) as usize {
            return Err(EvalError::Request(format!(
                "a mixed batch with {} sets of flight parameters; the GPU takes at most {}",
                params.len(),
                u32::MAX >> DRONE_PART_SHIFT
            )));
        }
        let part_of: Vec<u32> = batch.part_of.iter().map(|&p| index[p as usize]).collect();
        self.fly_parts(first.world, &params, &part_of, shape, batch)
    }
}

impl GpuEvaluator {
    /// Flies `batch` over `world`'s landscape, drone `d` with the flight parameters
    /// `params[part_of[d]]` (`params[0]` for all where `part_of` is empty), telling the
    /// mixed batch's hook after each chunk.
    fn fly_parts(
        &mut self,
        world: &World,
        params: &[FlightParams],
        part_of: &[u32],
        shape: Shape,
        mixed: &MixedBatch<'_>,
    ) -> Result<Flights, EvalError> {
        let batch = mixed.programs;
        self.kernel_ns = 0.0;
        self.check_faults()?;
        if batch.is_empty() {
            return Ok(Flights::default());
        }
        self.upload_world(world)?;
        self.upload_params(params)?;
        let chunks = self.chunks(shape, batch)?;
        let g = self.interleave;
        let mut out = Vec::with_capacity(batch.len());
        let mut words = std::mem::take(&mut self.scratch_words);
        let mut next = std::mem::take(&mut self.scratch_next);
        lay_out_chunk(batch, part_of, chunks[0], g, &mut words);
        let lifespan = params.iter().map(|p| p.lifespan).max().unwrap_or(0);
        let flown = mixed.hook.map(|h| h.batch(batch.len()));
        let mut result = Ok(());
        for (i, &(start, end)) in chunks.iter().enumerate() {
            let mapped = match self.submit_chunk(shape, lifespan, end - start, &words) {
                Ok(m) => m,
                Err(e) => {
                    result = Err(e);
                    break;
                }
            };
            // Lay out the next chunk while the device flies this one.
            if let Some(&c) = chunks.get(i + 1) {
                lay_out_chunk(batch, part_of, c, g, &mut next);
            }
            if let Err(e) = self.finish_chunk(mapped, end - start, &mut out) {
                result = Err(e);
                break;
            }
            super::progress::add(flown.as_ref(), end - start);
            std::mem::swap(&mut words, &mut next);
        }
        self.scratch_words = words;
        self.scratch_next = next;
        result?;
        self.check_faults()?;
        Ok(Flights {
            results: out,
            kernel_seconds: self.timestamps.as_ref().map(|_| self.kernel_ns * 1e-9),
        })
    }
}
