//! The GPU evaluator: the wgpu host side of the flight shader in `shaders/`.
//!
//! The shader is the WGSL twin of the CPU reference ([`super::cpu`], `world::drone`,
//! `world::fixed`): one invocation per drone flies the drone's whole life inside one
//! dispatch and writes its final [`DroneResult`], which equals the CPU's bit for bit. It
//! reads the genes compiled by [`crate::genome::program`], laid out node-major (word `w`
//! of gene `g` of drone `d` at `(g · stride + w) · n + d`) so that neighbouring
//! invocations read neighbouring words; the host compiles and lays them out in parallel
//! ([`lay_out_programs`]).
//!
//! [`GpuEvaluator`] follows wgpu's `repeated_compute` example: the device, queue,
//! pipeline and bind group layout are created once in [`GpuEvaluator::new`]; the
//! population buffers are created on the first batch and reused, growing only when a
//! batch needs more; the world (its [`crate::layout::FlightParams`] uniform, the shared
//! tables and the heightmap texture) is uploaded once per [`World::id`]. A batch whose
//! buffers would exceed the device's binding or buffer size is flown in chunks (the host
//! compiles chunk i + 1 while the device flies chunk i), and a chunk needing more
//! workgroups than one dispatch dimension allows is dispatched in 2-D.
//!
//! On a CPU adapter (llvmpipe, lavapipe) a flight is split over several dispatches of at
//! most [`GpuEvaluator::cycles_per_dispatch`] cycles, each resuming where the last one
//! stopped: Mesa ends every loop of an invocation after 65 535 loop iterations in all
//! ([`LLVMPIPE_LOOP_ITERATIONS`]), which would otherwise cut long flights short.
//!
//! Every failure becomes an [`EvalError`] with one line; nothing panics. No adapter or no
//! device is [`EvalError::Backend`]; a batch or world the device refuses (a buffer over a
//! binding limit, a texture over the size limit, a program too long for a software
//! adapter, a mixed shape) is [`EvalError::Request`], after which the evaluator still
//! works; a lost device, running out of memory, a failed submission, wait or map is
//! [`EvalError::DeviceLost`].

mod adapter;
mod batch;
mod device;

use std::collections::HashMap;
use std::fmt;
use std::sync::{Arc, Mutex};

pub use adapter::{adapter_available, list_adapters, AdapterChoice, AdapterSummary};
pub use batch::{
    lay_out_programs, loop_iterations_per_cycle, LLVMPIPE_LOOP_ITERATIONS, MAX_CHUNK_BINDING_BYTES,
};
pub use device::{GpuLimits, CYCLES_OVERRIDE, ENTRY_POINT, SHADER_FILES, SHADER_SOURCE};

use super::{EvalError, Evaluator};
use crate::genome::{Chromosome, Shape};
use crate::layout::DroneResult;
use crate::world::World;
use device::{Faults, PopulationBuffers, Timestamps, WorldOnDevice};

/// The wgpu evaluator.
pub struct GpuEvaluator {
    backend: &'static str,
    info: wgpu::AdapterInfo,
    device: wgpu::Device,
    queue: wgpu::Queue,
    layout: wgpu::BindGroupLayout,
    module: wgpu::ShaderModule,
    pipeline_layout: wgpu::PipelineLayout,
    /// Pipelines by their `MAX_CYCLES_PER_DISPATCH` (one on a hardware GPU).
    pipelines: HashMap<u32, wgpu::ComputePipeline>,
    params: wgpu::Buffer,
    batch: wgpu::Buffer,
    tables: wgpu::Buffer,
    max_binding: u64,
    max_groups: u32,
    max_texture_side: u32,
    faults: Arc<Mutex<Faults>>,
    world: Option<WorldOnDevice>,
    buffers: Option<PopulationBuffers>,
    bind_group: Option<wgpu::BindGroup>,
    /// The chunk being compiled (drone-major) and laid out (node-major), kept between
    /// batches.
    scratch_compiled: Vec<u32>,
    scratch_words: Vec<u32>,
    chunks_flown: u64,
    dispatches_2d: u64,
    /// The timestamp queries, where the adapter has them.
    timestamps: Option<Timestamps>,
    /// Nanoseconds of kernel time of the batch being flown, summed over its chunks.
    kernel_ns: f64,
    /// Seconds of kernel time of the last batch flown.
    last_kernel: Option<f64>,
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

const RESULT_BYTES: u64 = std::mem::size_of::<DroneResult>() as u64;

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

    /// Chunks flown so far (one dispatch each), and how many of them were 2-D.
    pub fn dispatch_counts(&self) -> (u64, u64) {
        (self.chunks_flown, self.dispatches_2d)
    }

    /// Whether the adapter has timestamp queries, so that [`Evaluator::kernel_seconds`]
    /// measures each batch's dispatches.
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

    fn kernel_seconds(&self) -> Option<f64> {
        self.last_kernel
    }

    fn fly(
        &mut self,
        world: &World,
        shape: Shape,
        population: &[Chromosome],
    ) -> Result<Vec<DroneResult>, EvalError> {
        self.last_kernel = None;
        self.kernel_ns = 0.0;
        self.check_faults()?;
        if population.is_empty() {
            return Ok(Vec::new());
        }
        if let Some((i, c)) = population
            .iter()
            .enumerate()
            .find(|(_, c)| c.shape() != shape)
        {
            return Err(EvalError::Request(format!(
                "chromosome {i} has {} genes with heads of {}; the batch has {} genes with \
                 heads of {}",
                c.shape().genes(),
                c.shape().head(),
                shape.genes(),
                shape.head()
            )));
        }
        self.upload_world(world)?;
        let chunk = self.chunk_len(shape)?;
        let n = population.len();
        let mut out = Vec::with_capacity(n);
        let mut compiled = std::mem::take(&mut self.scratch_compiled);
        let mut words = std::mem::take(&mut self.scratch_words);
        let mut start = 0;
        let mut end = chunk.min(n);
        lay_out_programs(shape, &population[start..end], &mut compiled, &mut words);
        let result = loop {
            let lifespan = world.params.lifespan;
            let mapped = match self.submit_chunk(shape, lifespan, end - start, &words) {
                Ok(m) => m,
                Err(e) => break Err(e),
            };
            // Compile the next chunk while the device flies this one.
            let (next_start, next_end) = (end, (end + chunk).min(n));
            if next_start < n {
                lay_out_programs(
                    shape,
                    &population[next_start..next_end],
                    &mut compiled,
                    &mut words,
                );
            }
            if let Err(e) = self.finish_chunk(mapped, end - start, &mut out) {
                break Err(e);
            }
            if next_start >= n {
                break Ok(());
            }
            (start, end) = (next_start, next_end);
        };
        self.scratch_compiled = compiled;
        self.scratch_words = words;
        result?;
        self.check_faults()?;
        self.last_kernel = self.timestamps.as_ref().map(|_| self.kernel_ns * 1e-9);
        Ok(out)
    }
}
