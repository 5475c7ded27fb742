//! The GPU evaluator: the wgpu host side of the flight shader in `shaders/`.
//!
//! The shader is the WGSL twin of the CPU reference ([`super::cpu`], `world::drone`,
//! `world::fixed`): one invocation per drone flies the drone's whole life inside one
//! dispatch and writes its final [`DroneResult`], which equals the CPU's bit for bit. It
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
//! On a CPU adapter (llvmpipe, lavapipe) a flight is split over several dispatches of at
//! most [`GpuEvaluator::cycles_per_dispatch`] cycles, each resuming where the last one
//! stopped: Mesa ends every loop of an invocation after 65 535 loop iterations in all
//! ([`LLVMPIPE_LOOP_ITERATIONS`]), which would otherwise cut long flights short.
//!
//! Every failure (no adapter, no device, out of memory, a validation error, a lost
//! device, a failed map) becomes [`EvalError::Backend`] with one line; nothing panics.

use std::borrow::Cow;
use std::collections::HashMap;
use std::fmt;
use std::num::NonZeroU64;
use std::sync::{mpsc, Arc, Mutex, Once};

use rayon::prelude::*;

use super::{EvalError, Evaluator};
use crate::genome::program::{self, Programs};
use crate::genome::Shape;
use crate::layout::{
    BatchParams, DroneResult, FlightParams, NUM_SENSORS, TABLES_LEN, WORKGROUP_SIZE,
};
use crate::world::World;

/// The shader files, in the order they are concatenated into one module.
pub const SHADER_FILES: [&str; 4] = ["layout.wgsl", "fixed.wgsl", "drone.wgsl", "fly.wgsl"];

/// The flight shader: `shaders/layout.wgsl`, `fixed.wgsl`, `drone.wgsl` and `fly.wgsl`
/// concatenated. The host compiles exactly this text; `tests/layout.rs` checks it.
pub const SHADER_SOURCE: &str = concat!(
    include_str!("../../shaders/layout.wgsl"),
    "\n",
    include_str!("../../shaders/fixed.wgsl"),
    "\n",
    include_str!("../../shaders/drone.wgsl"),
    "\n",
    include_str!("../../shaders/fly.wgsl"),
);

/// The compute entry point of [`SHADER_SOURCE`].
pub const ENTRY_POINT: &str = "fly_drones";

/// The shader's override constant bounding the cycles one dispatch flies.
pub const CYCLES_OVERRIDE: &str = "MAX_CYCLES_PER_DISPATCH";

/// Loop iterations Mesa's llvmpipe and lavapipe allow one shader invocation, counted over
/// all its loops together (gallivm's `LP_MAX_TGSI_LOOP_ITERATIONS`); past it every loop
/// breaks at once and a flight silently stops short.
pub const LLVMPIPE_LOOP_ITERATIONS: u64 = 65_535;

/// The share of [`LLVMPIPE_LOOP_ITERATIONS`] one dispatch may use on a CPU adapter.
const LOOP_BUDGET: u64 = 60_000;

/// An upper bound on the loop iterations one control cycle of `shape` runs in the shader,
/// each loop's last, exiting pass included (an invocation group runs as many as its
/// longest lane): the cycle loop once; the copy of the 12 sensor registers; the gene loop
/// once per gene and once more; `isqrt`'s two loops (at most 16 passes each, plus the
/// exit) for the heat sensor, the movement sensor and the reach test; and per gene with
/// heads of h, the at most 3h + 1 constants, the pass over the at most h functions and
/// the pass over the at most 2h action sites, each loop plus its exit.
pub fn loop_iterations_per_cycle(shape: Shape) -> u64 {
    let isqrt = 2 * (16 + 1);
    let (genes, h) = (shape.genes() as u64, shape.head() as u64);
    let sensors = u64::from(NUM_SENSORS) + 1;
    let gene = (3 * h + 2) + (h + 1) + (2 * h + 1);
    1 + sensors + (genes + 1) + 3 * isqrt + genes * gene
}

/// Largest buffer one chunk binds, whatever the device allows: bounds the host memory a
/// batch holds at once (its compiled genes and wgpu's staging copy of them).
pub const MAX_CHUNK_BINDING_BYTES: u64 = 1 << 30;

/// Which adapters to consider.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AdapterChoice {
    /// Hardware GPUs only (any device type other than CPU), discrete first.
    Hardware,
    /// CPU adapters only (lavapipe through Vulkan preferred, else llvmpipe through GL).
    Software,
}

impl AdapterChoice {
    /// `gpu` or `software`: the backend name an evaluator on this choice reports.
    pub fn backend_name(self) -> &'static str {
        match self {
            AdapterChoice::Hardware => "gpu",
            AdapterChoice::Software => "software",
        }
    }

    /// Rank of an adapter for this choice, lower is better; `None` when excluded.
    fn rank(self, info: &wgpu::AdapterInfo) -> Option<u32> {
        let backend = match info.backend {
            wgpu::Backend::Vulkan => 0,
            wgpu::Backend::Metal | wgpu::Backend::Dx12 => 1,
            wgpu::Backend::Gl => 2,
            _ => 3,
        };
        let cpu = info.device_type == wgpu::DeviceType::Cpu;
        match self {
            AdapterChoice::Software if cpu => Some(backend),
            AdapterChoice::Hardware if !cpu => {
                let kind = match info.device_type {
                    wgpu::DeviceType::DiscreteGpu => 0,
                    wgpu::DeviceType::IntegratedGpu => 1,
                    wgpu::DeviceType::VirtualGpu => 2,
                    _ => 3,
                };
                Some(kind * 10 + backend)
            }
            _ => None,
        }
    }
}

/// Limits a test (or a user) imposes below the device's own, so that the chunked and the
/// 2-D dispatch paths can be exercised with small populations. `None`: the device's.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct GpuLimits {
    /// Largest buffer one chunk binds, bytes (the compiled genes, the results).
    pub max_binding_bytes: Option<u64>,
    /// Most workgroups along one dispatch dimension.
    pub max_groups_per_dim: Option<u32>,
}

/// One adapter wgpu sees.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct AdapterSummary {
    /// The adapter's name (`llvmpipe (LLVM 15.0.7, 256 bits)`, `NVIDIA H100 …`).
    pub name: String,
    /// The wgpu backend: `Vulkan`, `Gl`, `Metal`, `Dx12`.
    pub backend: String,
    /// The device type: `Cpu`, `DiscreteGpu`, `IntegratedGpu`, `VirtualGpu`, `Other`.
    pub device_type: String,
    /// The driver and its version, where the backend reports them.
    pub driver: String,
}

impl AdapterSummary {
    fn of(info: &wgpu::AdapterInfo) -> AdapterSummary {
        let driver = [info.driver.as_str(), info.driver_info.as_str()]
            .iter()
            .filter(|s| !s.is_empty())
            .copied()
            .collect::<Vec<_>>()
            .join(" ");
        AdapterSummary {
            name: info.name.clone(),
            backend: format!("{:?}", info.backend),
            device_type: format!("{:?}", info.device_type),
            driver,
        }
    }

    /// Whether this is a CPU (software) adapter.
    pub fn is_cpu(&self) -> bool {
        self.device_type == "Cpu"
    }
}

impl fmt::Display for AdapterSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} ({}, {})", self.name, self.backend, self.device_type)
    }
}

/// Lavapipe and the EGL loader complain when `XDG_RUNTIME_DIR` is unset; give them a
/// private directory, once, and only when the variable is unset.
fn ensure_runtime_dir() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        if std::env::var_os("XDG_RUNTIME_DIR").is_some() {
            return;
        }
        let user = std::env::var("USER").unwrap_or_else(|_| "user".into());
        let dir = std::env::temp_dir().join(format!("immunooptidrone-runtime-{user}"));
        if std::fs::create_dir_all(&dir).is_err() {
            return;
        }
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            if std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700)).is_err() {
                return;
            }
        }
        std::env::set_var("XDG_RUNTIME_DIR", &dir);
    });
}

fn instance() -> wgpu::Instance {
    ensure_runtime_dir();
    wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env())
}

fn enumerate(instance: &wgpu::Instance) -> Vec<wgpu::Adapter> {
    pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()))
}

/// Every adapter wgpu sees (honouring `WGPU_BACKEND`), in wgpu's order.
pub fn list_adapters() -> Vec<AdapterSummary> {
    enumerate(&instance())
        .iter()
        .map(|a| AdapterSummary::of(&a.get_info()))
        .collect()
}

/// Whether an adapter of `choice` exists, without opening a device.
pub fn adapter_available(choice: AdapterChoice) -> bool {
    enumerate(&instance())
        .iter()
        .any(|a| choice.rank(&a.get_info()).is_some())
}

/// One line, whatever wgpu's message holds.
fn one_line(text: &str) -> String {
    text.split_whitespace().collect::<Vec<_>>().join(" ")
}

fn backend_error(text: impl fmt::Display) -> EvalError {
    EvalError::Backend(one_line(&text.to_string()))
}

/// Runs `f` inside out-of-memory, validation and internal error scopes and turns what
/// they catch into an error that says `what` failed.
fn scoped<T>(device: &wgpu::Device, what: &str, f: impl FnOnce() -> T) -> Result<T, EvalError> {
    let internal = device.push_error_scope(wgpu::ErrorFilter::Internal);
    let validation = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let oom = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
    let value = f();
    let oom = pollster::block_on(oom.pop());
    let validation = pollster::block_on(validation.pop());
    let internal = pollster::block_on(internal.pop());
    match (oom, validation, internal) {
        (Some(e), _, _) => Err(backend_error(format!(
            "{what}: the GPU is out of memory ({e})"
        ))),
        (None, Some(e), _) | (None, None, Some(e)) => Err(backend_error(format!("{what}: {e}"))),
        (None, None, None) => Ok(value),
    }
}

/// The first error the device reported outside an error scope, and whether it was lost.
#[derive(Debug, Default)]
struct Faults {
    uncaptured: Option<String>,
    lost: Option<String>,
}

/// The world's resources on the device.
#[derive(Debug)]
struct WorldOnDevice {
    id: u64,
    grid: (u32, u32),
    texture: wgpu::Texture,
    view: wgpu::TextureView,
}

/// The population's buffers, reused from batch to batch.
#[derive(Debug)]
struct PopulationBuffers {
    programs: wgpu::Buffer,
    results: wgpu::Buffer,
    readback: wgpu::Buffer,
}

/// The wgpu evaluator.
pub struct GpuEvaluator {
    backend: &'static str,
    info: wgpu::AdapterInfo,
    device: wgpu::Device,
    queue: wgpu::Queue,
    layout: wgpu::BindGroupLayout,
    /// Shader modules by their register count.
    modules: HashMap<u32, wgpu::ShaderModule>,
    pipeline_layout: wgpu::PipelineLayout,
    /// Pipelines by their `MAX_CYCLES_PER_DISPATCH` and register count.
    pipelines: HashMap<(u32, u32), wgpu::ComputePipeline>,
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
    /// The chunk being flown and the next one, laid out for upload, kept between batches.
    scratch_words: Vec<u32>,
    scratch_next: Vec<u32>,
    interleave: usize,
    chunks_flown: u64,
    dispatches_2d: u64,
    uploaded_bytes: u64,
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
    /// Opens the best adapter of `choice` with the device's own limits.
    pub fn new(choice: AdapterChoice) -> Result<GpuEvaluator, EvalError> {
        GpuEvaluator::with_limits(choice, GpuLimits::default())
    }

    /// Opens the best adapter of `choice`, with `limits` imposed below the device's.
    pub fn with_limits(
        choice: AdapterChoice,
        limits: GpuLimits,
    ) -> Result<GpuEvaluator, EvalError> {
        let instance = instance();
        let adapters = enumerate(&instance);
        let found: Vec<String> = adapters
            .iter()
            .map(|a| AdapterSummary::of(&a.get_info()).to_string())
            .collect();
        let best = adapters
            .into_iter()
            .filter_map(|a| choice.rank(&a.get_info()).map(|r| (r, a)))
            .min_by_key(|(r, _)| *r);
        let Some((_, adapter)) = best else {
            let what = match choice {
                AdapterChoice::Hardware => "no hardware GPU adapter",
                AdapterChoice::Software => "no software (CPU) adapter",
            };
            return Err(EvalError::Backend(if found.is_empty() {
                format!("{what}: wgpu found no adapters at all")
            } else {
                format!("{what}: found {}", found.join(", "))
            }));
        };
        GpuEvaluator::from_adapter(&adapter, limits)
    }

    /// Opens every adapter of `choice`, best first (lavapipe and then llvmpipe for
    /// `Software`), so that a check can run on each of them.
    pub fn open_each(
        choice: AdapterChoice,
        limits: GpuLimits,
    ) -> Vec<Result<GpuEvaluator, EvalError>> {
        let mut ranked: Vec<(u32, wgpu::Adapter)> = enumerate(&instance())
            .into_iter()
            .filter_map(|a| choice.rank(&a.get_info()).map(|r| (r, a)))
            .collect();
        ranked.sort_by_key(|(r, _)| *r);
        ranked
            .iter()
            .map(|(_, a)| GpuEvaluator::from_adapter(a, limits))
            .collect()
    }

    /// Opens a device on `adapter` and builds the pipeline: a `software` evaluator on a
    /// CPU adapter, a `gpu` one on any other.
    pub fn from_adapter(
        adapter: &wgpu::Adapter,
        limits: GpuLimits,
    ) -> Result<GpuEvaluator, EvalError> {
        let info = adapter.get_info();
        let choice = if info.device_type == wgpu::DeviceType::Cpu {
            AdapterChoice::Software
        } else {
            AdapterChoice::Hardware
        };
        let summary = AdapterSummary::of(&info);
        let adapter_limits = adapter.limits();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("immunooptidrone"),
            required_features: wgpu::Features::empty(),
            required_limits: adapter_limits.clone(),
            memory_hints: wgpu::MemoryHints::Performance,
            ..Default::default()
        }))
        .map_err(|e| backend_error(format!("cannot open a device on {summary}: {e}")))?;

        let faults = Arc::new(Mutex::new(Faults::default()));
        let sink = Arc::clone(&faults);
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            let mut f = sink.lock().unwrap_or_else(|p| p.into_inner());
            f.uncaptured.get_or_insert_with(|| one_line(&e.to_string()));
        }));
        let sink = Arc::clone(&faults);
        device.set_device_lost_callback(move |reason, message| {
            let mut f = sink.lock().unwrap_or_else(|p| p.into_inner());
            f.lost
                .get_or_insert_with(|| one_line(&format!("{reason:?}: {message}")));
        });

        let (layout, pipeline_layout, params, batch, tables) =
            scoped(&device, "cannot build the flight pipeline", || {
                build_layout(&device)
            })?;

        let max_binding = adapter_limits
            .max_storage_buffer_binding_size
            .min(adapter_limits.max_buffer_size)
            .min(MAX_CHUNK_BINDING_BYTES)
            .min(limits.max_binding_bytes.unwrap_or(u64::MAX))
            & !3;
        let max_groups = adapter_limits
            .max_compute_workgroups_per_dimension
            .min(limits.max_groups_per_dim.unwrap_or(u32::MAX))
            .max(1);
        let mut e = GpuEvaluator {
            backend: choice.backend_name(),
            info,
            device,
            queue,
            layout,
            modules: HashMap::new(),
            pipeline_layout,
            pipelines: HashMap::new(),
            params,
            batch,
            tables,
            max_binding,
            max_groups,
            max_texture_side: adapter_limits.max_texture_dimension_2d,
            faults,
            world: None,
            buffers: None,
            bind_group: None,
            scratch_words: Vec::new(),
            scratch_next: Vec::new(),
            interleave: 1,
            chunks_flown: 0,
            dispatches_2d: 0,
            uploaded_bytes: 0,
        };
        e.interleave = if e.is_cpu_adapter() {
            DEFAULT_INTERLEAVE_CPU
        } else {
            DEFAULT_INTERLEAVE_GPU
        };
        Ok(e)
    }

    /// Whether the adapter is a CPU (software) one, with llvmpipe's loop limit.
    pub fn is_cpu_adapter(&self) -> bool {
        self.info.device_type == wgpu::DeviceType::Cpu
    }

    /// Control cycles one dispatch flies for `shape`: every cycle (`u32::MAX`) on a
    /// hardware GPU; on a CPU adapter as many as keep one dispatch within llvmpipe's loop
    /// limit (see [`LLVMPIPE_LOOP_ITERATIONS`]).
    pub fn cycles_per_dispatch(&self, shape: Shape) -> Result<u32, EvalError> {
        if !self.is_cpu_adapter() {
            return Ok(u32::MAX);
        }
        let per_cycle = loop_iterations_per_cycle(shape);
        if per_cycle >= LOOP_BUDGET {
            return Err(EvalError::Backend(format!(
                "{} genes with heads of {} need up to {per_cycle} shader loop iterations a \
                 control cycle, more than the {LLVMPIPE_LOOP_ITERATIONS} a software adapter \
                 ({}) runs in one dispatch; use fewer or shorter genes, or the cpu backend",
                shape.genes(),
                shape.head(),
                self.info.name
            )));
        }
        // The cycle loop's exiting pass once per dispatch.
        Ok(((LOOP_BUDGET - 1) / per_cycle) as u32)
    }

    /// The pipeline whose dispatches fly at most `cycles` cycles with a register file of
    /// `regs`, compiled on first use.
    fn pipeline(&mut self, cycles: u32, regs: u32) -> Result<wgpu::ComputePipeline, EvalError> {
        if let Some(p) = self.pipelines.get(&(cycles, regs)) {
            return Ok(p.clone());
        }
        let device = &self.device;
        if let std::collections::hash_map::Entry::Vacant(slot) = self.modules.entry(regs) {
            let text = shader_source(regs);
            let module = scoped(device, "cannot build the flight shader", || {
                device.create_shader_module(wgpu::ShaderModuleDescriptor {
                    label: Some("fly.wgsl"),
                    source: wgpu::ShaderSource::Wgsl(Cow::Owned(text)),
                })
            })?;
            slot.insert(module);
        }
        let module = &self.modules[&regs];
        let constants = [(CYCLES_OVERRIDE, f64::from(cycles))];
        let pipeline = scoped(device, "cannot build the flight pipeline", || {
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some("flight"),
                layout: Some(&self.pipeline_layout),
                module,
                entry_point: Some(ENTRY_POINT),
                compilation_options: wgpu::PipelineCompilationOptions {
                    constants: &constants,
                    ..Default::default()
                },
                cache: None,
            })
        })?;
        self.pipelines.insert((cycles, regs), pipeline.clone());
        Ok(pipeline)
    }

    /// Drones whose programs are interleaved word by word in the upload (1: end to end).
    pub fn interleave(&self) -> usize {
        self.interleave
    }

    /// Sets [`GpuEvaluator::interleave`] (at least 1), for measuring the layouts.
    pub fn set_interleave(&mut self, drones: usize) {
        self.interleave = drones.clamp(1, 1 << 16);
    }

    /// Bytes of compiled programs (offset tables included) uploaded so far.
    pub fn uploaded_bytes(&self) -> u64 {
        self.uploaded_bytes
    }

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

    /// Most drones one chunk of `shape` may hold, whatever their programs: what fits
    /// the binding limit in the results buffer and the workgroup limit in a 2-D dispatch.
    /// (Chunks are cut shorter where the programs would not fit one binding.)
    pub fn chunk_len(&self, shape: Shape) -> Result<usize, EvalError> {
        let _ = shape;
        let by_binding = self.max_binding / RESULT_BYTES;
        let groups = u64::from(self.max_groups);
        let by_groups = groups * groups * u64::from(WORKGROUP_SIZE);
        let g = self.interleave as u64;
        let len = by_binding.min(by_groups).min(usize::MAX as u64);
        Ok((len / g * g).max(g.min(len)) as usize)
    }

    /// Cuts drones `0 .. batch.len()` into chunks of whole interleave groups, each within
    /// [`GpuEvaluator::chunk_len`] drones and one binding of program words.
    fn chunks(&self, shape: Shape, batch: &dyn Programs) -> Result<Vec<(usize, usize)>, EvalError> {
        let n = batch.len();
        let g = self.interleave;
        let most = self.chunk_len(shape)?;
        let limit = (self.max_binding / 4) as usize;
        let rows: Vec<usize> = (0..n.div_ceil(g))
            .into_par_iter()
            .map(|q| {
                (q * g..((q + 1) * g).min(n))
                    .map(|d| batch.program(d).len())
                    .max()
                    .unwrap_or(0)
            })
            .collect();
        let mut out = Vec::new();
        let (mut start, mut words) = (0usize, 0usize);
        for (q, r) in rows.iter().enumerate() {
            let lanes = g.min(n - q * g);
            let need = lanes + r * g;
            if need > limit {
                return Err(EvalError::Request(format!(
                    "{} chromosome(s) of {} genes with heads of {} compile to {} bytes, more \
                     than the {} bytes a GPU buffer binding may hold",
                    lanes,
                    shape.genes(),
                    shape.head(),
                    need * 4,
                    self.max_binding
                )));
            }
            let end = q * g;
            if end > start && (words + need > limit || end + lanes - start > most) {
                out.push((start, end));
                (start, words) = (end, 0);
            }
            words += need;
        }
        if n > start {
            out.push((start, n));
        }
        Ok(out)
    }

    fn check_faults(&self) -> Result<(), EvalError> {
        let mut f = self.faults.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(lost) = &f.lost {
            return Err(EvalError::Backend(format!(
                "the GPU device ({}) was lost: {lost}",
                self.info.name
            )));
        }
        if let Some(e) = f.uncaptured.take() {
            return Err(EvalError::Backend(format!("GPU error: {e}")));
        }
        Ok(())
    }

    /// Uploads `world` unless it is the world already on the device.
    fn upload_world(&mut self, world: &World) -> Result<(), EvalError> {
        if self.world.as_ref().is_some_and(|w| w.id == world.id) {
            return Ok(());
        }
        let p = &world.params;
        let grid = (p.grid_w, p.grid_h);
        if grid.0 > self.max_texture_side || grid.1 > self.max_texture_side {
            return Err(EvalError::Backend(format!(
                "the heightmap is {} × {}; this GPU's textures are at most {} on a side",
                grid.0, grid.1, self.max_texture_side
            )));
        }
        if world.heights.len() != grid.0 as usize * grid.1 as usize
            || world.tables.words.len() != TABLES_LEN as usize
        {
            return Err(EvalError::Backend(
                "the world's heightmap or tables do not match its parameters".into(),
            ));
        }
        let reuse = self.world.take().filter(|w| w.grid == grid);
        let device = &self.device;
        let queue = &self.queue;
        let on_device = scoped(device, "cannot upload the world", || {
            let (texture, view) = match reuse {
                Some(w) => (w.texture, w.view),
                None => {
                    let texture = device.create_texture(&wgpu::TextureDescriptor {
                        label: Some("heightmap"),
                        size: wgpu::Extent3d {
                            width: grid.0,
                            height: grid.1,
                            depth_or_array_layers: 1,
                        },
                        mip_level_count: 1,
                        sample_count: 1,
                        dimension: wgpu::TextureDimension::D2,
                        format: wgpu::TextureFormat::R32Sint,
                        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
                        view_formats: &[],
                    });
                    let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
                    (texture, view)
                }
            };
            queue.write_buffer(&self.params, 0, bytemuck::bytes_of(p));
            queue.write_buffer(&self.tables, 0, bytemuck::cast_slice(&world.tables.words));
            queue.write_texture(
                wgpu::TexelCopyTextureInfo {
                    texture: &texture,
                    mip_level: 0,
                    origin: wgpu::Origin3d::ZERO,
                    aspect: wgpu::TextureAspect::All,
                },
                bytemuck::cast_slice(&world.heights),
                wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(grid.0 * 4),
                    rows_per_image: Some(grid.1),
                },
                wgpu::Extent3d {
                    width: grid.0,
                    height: grid.1,
                    depth_or_array_layers: 1,
                },
            );
            WorldOnDevice {
                id: world.id,
                grid,
                texture,
                view,
            }
        })?;
        self.world = Some(on_device);
        self.bind_group = None;
        Ok(())
    }

    /// Makes sure the population buffers hold `program_bytes` of programs and the results
    /// of `len` drones.
    fn ensure_buffers(&mut self, program_bytes: u64, len: usize) -> Result<(), EvalError> {
        let len = len as u64;
        let need = [program_bytes.max(4), len * RESULT_BYTES];
        let have = self
            .buffers
            .as_ref()
            .map(|b| [b.programs.size(), b.results.size()]);
        if let Some(have) = have {
            if have.iter().zip(&need).all(|(h, n)| h >= n) {
                return Ok(());
            }
        }
        // Grow to at least twice the old size (within the binding limit), so that a
        // slowly growing population does not re-create its buffers every batch.
        let size = |i: usize| -> u64 {
            let old = have.map_or(0, |h| h[i]);
            let want = if need[i] <= old {
                old
            } else {
                need[i]
                    .max(old.saturating_mul(2))
                    .min(self.max_binding.max(need[i]))
            };
            want.max(16).next_multiple_of(8)
        };
        let sizes = [size(0), size(1)];
        self.buffers = None;
        self.bind_group = None;
        let device = &self.device;
        let buffers = scoped(device, "cannot allocate the population buffers", || {
            let buffer = |label: &str, size: u64, usage: wgpu::BufferUsages| {
                device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some(label),
                    size,
                    usage,
                    mapped_at_creation: false,
                })
            };
            use wgpu::BufferUsages as U;
            PopulationBuffers {
                programs: buffer("programs", sizes[0], U::STORAGE | U::COPY_DST),
                results: buffer("results", sizes[1], U::STORAGE | U::COPY_SRC | U::COPY_DST),
                readback: buffer("results readback", sizes[1], U::MAP_READ | U::COPY_DST),
            }
        })?;
        self.buffers = Some(buffers);
        Ok(())
    }

    fn ensure_bind_group(&mut self) -> Result<(), EvalError> {
        if self.bind_group.is_some() {
            return Ok(());
        }
        let (Some(world), Some(b)) = (&self.world, &self.buffers) else {
            return Err(EvalError::Backend(
                "internal error: the bind group was needed before its resources".into(),
            ));
        };
        let device = &self.device;
        let group = scoped(device, "cannot bind the flight resources", || {
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("flight"),
                layout: &self.layout,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: self.params.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: self.batch.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 2,
                        resource: self.tables.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 3,
                        resource: wgpu::BindingResource::TextureView(&world.view),
                    },
                    wgpu::BindGroupEntry {
                        binding: 4,
                        resource: b.programs.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 5,
                        resource: b.results.as_entire_binding(),
                    },
                ],
            })
        })?;
        self.bind_group = Some(group);
        Ok(())
    }

    /// Uploads one chunk of `len` drones whose compiled genes are `words` (node-major),
    /// dispatches it and asks for its results; [`GpuEvaluator::finish_chunk`] collects
    /// them.
    fn submit_chunk(
        &mut self,
        shape: Shape,
        lifespan: u32,
        len: usize,
        words: &[u32],
    ) -> Result<mpsc::Receiver<Result<(), wgpu::BufferAsyncError>>, EvalError> {
        let cycles = self.cycles_per_dispatch(shape)?;
        let pipeline = self.pipeline(cycles, program::registers(shape.head()) as u32)?;
        // Every dispatch flies up to `cycles` cycles, resuming where the last one stopped.
        let passes = if cycles == u32::MAX {
            1
        } else {
            lifespan.div_ceil(cycles)
        };
        self.ensure_buffers(words.len() as u64 * 4, len)?;
        self.ensure_bind_group()?;
        let (Some(b), Some(group)) = (&self.buffers, &self.bind_group) else {
            return Err(EvalError::Backend(
                "internal error: no buffers for the chunk".into(),
            ));
        };
        let groups = (len as u64).div_ceil(u64::from(WORKGROUP_SIZE));
        let groups_x = groups.min(u64::from(self.max_groups)) as u32;
        let groups_y = groups.div_ceil(u64::from(groups_x)) as u32;
        let batch = BatchParams {
            n_drones: len as u32,
            n_genes: shape.genes() as u32,
            interleave: self.interleave as u32,
            groups_x,
        };
        let result_bytes = len as u64 * RESULT_BYTES;
        let (tx, rx) = mpsc::channel();
        scoped(&self.device, "cannot fly the batch on the GPU", || {
            self.queue
                .write_buffer(&self.batch, 0, bytemuck::bytes_of(&batch));
            self.queue
                .write_buffer(&b.programs, 0, bytemuck::cast_slice(words));
            let mut encoder = self
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("flight"),
                });
            // A cleared state (0 cycles) is a drone the shader starts.
            encoder.clear_buffer(&b.results, 0, Some(result_bytes));
            {
                let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("flight"),
                    timestamp_writes: None,
                });
                pass.set_pipeline(&pipeline);
                pass.set_bind_group(0, group, &[]);
                for _ in 0..passes {
                    pass.dispatch_workgroups(groups_x, groups_y, 1);
                }
            }
            encoder.copy_buffer_to_buffer(&b.results, 0, &b.readback, 0, result_bytes);
            self.queue.submit([encoder.finish()]);
            b.readback
                .slice(..result_bytes)
                .map_async(wgpu::MapMode::Read, move |r| {
                    let _ = tx.send(r);
                });
        })?;
        self.chunks_flown += 1;
        self.uploaded_bytes += words.len() as u64 * 4;
        if groups_y > 1 {
            self.dispatches_2d += 1;
        }
        Ok(rx)
    }

    /// Waits for the chunk `submit_chunk` dispatched and appends its `len` results.
    fn finish_chunk(
        &mut self,
        mapped: mpsc::Receiver<Result<(), wgpu::BufferAsyncError>>,
        len: usize,
        out: &mut Vec<DroneResult>,
    ) -> Result<(), EvalError> {
        let device = &self.device;
        // wgpu panics inside `poll` when the device is lost; turn that into an error.
        let polled = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            device.poll(wgpu::PollType::wait_indefinitely())
        }));
        self.check_faults()?;
        match polled {
            Ok(Ok(_)) => {}
            Ok(Err(e)) => return Err(backend_error(format!("waiting for the GPU failed: {e}"))),
            Err(_) => {
                return Err(EvalError::Backend(
                    "waiting for the GPU failed: the device stopped responding".into(),
                ))
            }
        }
        match mapped.try_recv() {
            Ok(Ok(())) => {}
            Ok(Err(e)) => return Err(backend_error(format!("cannot read the GPU's results: {e}"))),
            Err(_) => {
                return Err(EvalError::Backend(
                    "cannot read the GPU's results: the map request never completed".into(),
                ))
            }
        }
        let Some(b) = &self.buffers else {
            return Err(EvalError::Backend(
                "internal error: the results buffer vanished".into(),
            ));
        };
        let bytes = len as u64 * RESULT_BYTES;
        {
            let view = b
                .readback
                .slice(..bytes)
                .get_mapped_range()
                .map_err(|e| backend_error(format!("cannot read the GPU's results: {e}")))?;
            out.extend_from_slice(bytemuck::cast_slice::<u8, DroneResult>(&view));
        }
        b.readback.unmap();
        Ok(())
    }
}

/// The bind group layout, the pipeline layout and the fixed-size buffers.
fn build_layout(
    device: &wgpu::Device,
) -> (
    wgpu::BindGroupLayout,
    wgpu::PipelineLayout,
    wgpu::Buffer,
    wgpu::Buffer,
    wgpu::Buffer,
) {
    let uniform = |binding: u32, size: usize| wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: NonZeroU64::new(size as u64),
        },
        count: None,
    };
    let storage = |binding: u32, read_only: bool, min: u64| wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset: false,
            min_binding_size: NonZeroU64::new(min),
        },
        count: None,
    };
    let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("flight"),
        entries: &[
            uniform(0, std::mem::size_of::<FlightParams>()),
            uniform(1, std::mem::size_of::<BatchParams>()),
            storage(2, true, 4),
            wgpu::BindGroupLayoutEntry {
                binding: 3,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Sint,
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
                count: None,
            },
            storage(4, true, 4),
            storage(5, false, RESULT_BYTES),
        ],
    });
    let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("flight"),
        bind_group_layouts: &[Some(&layout)],
        immediate_size: 0,
    });
    let buffer = |label: &str, size: u64, usage: wgpu::BufferUsages| {
        device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size,
            usage: usage | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        })
    };
    let params = buffer(
        "flight params",
        std::mem::size_of::<FlightParams>() as u64,
        wgpu::BufferUsages::UNIFORM,
    );
    let batch = buffer(
        "batch params",
        std::mem::size_of::<BatchParams>() as u64,
        wgpu::BufferUsages::UNIFORM,
    );
    let tables = buffer(
        "tables",
        u64::from(TABLES_LEN) * 4,
        wgpu::BufferUsages::STORAGE,
    );
    (layout, pipeline_layout, params, batch, tables)
}

/// The line of [`SHADER_SOURCE`] that sizes the register file.
const MAX_REGS_LINE: &str = "const MAX_REGS: u32 = 144u;";

/// The flight shader with a register file of `regs` registers.
pub fn shader_source(regs: u32) -> String {
    debug_assert!(SHADER_SOURCE.contains(MAX_REGS_LINE));
    SHADER_SOURCE.replace(MAX_REGS_LINE, &format!("const MAX_REGS: u32 = {regs}u;"))
}

/// Interleave groups on a CPU adapter (lanes are SIMD columns of one core; measured on
/// lavapipe, see docs/performance.md).
pub const DEFAULT_INTERLEAVE_CPU: usize = 1;
/// Interleave groups on a hardware GPU: one NVIDIA warp.
pub const DEFAULT_INTERLEAVE_GPU: usize = 32;

/// Groups one task of [`lay_out_chunk`] lays out.
const GROUPS_PER_TASK: usize = 64;

/// Lays out drones `range` of `batch` for upload into `out`: one word per drone, the
/// index in `out` of its program's word 0; then the programs, interleaved in groups of
/// `g` drones (word `k` of lane `l` of a group at the group's first word + `k · g + l`;
/// a group has as many rows as its longest program, shorter programs padded with
/// zeros). With `g` = 1 the programs lie end to end. In parallel over bands of groups;
/// `out` keeps its allocation from batch to batch.
pub fn lay_out_chunk(batch: &dyn Programs, range: (usize, usize), g: usize, out: &mut Vec<u32>) {
    let (first, n) = (range.0, range.1 - range.0);
    let groups = n.div_ceil(g);
    let rows: Vec<usize> = (0..groups)
        .into_par_iter()
        .map(|q| {
            (q * g..((q + 1) * g).min(n))
                .map(|i| batch.program(first + i).len())
                .max()
                .unwrap_or(0)
        })
        .collect();
    let mut bases = Vec::with_capacity(groups + 1);
    let mut at = n;
    for r in &rows {
        bases.push(at);
        at += r * g;
    }
    bases.push(at);
    out.clear();
    out.resize(at, 0);
    let (table, rest) = out.split_at_mut(n);
    table.par_chunks_mut(g).enumerate().for_each(|(q, t)| {
        for (l, w) in t.iter_mut().enumerate() {
            *w = (bases[q] + l) as u32;
        }
    });
    // Bands of whole groups.
    let mut bands = Vec::with_capacity(groups.div_ceil(GROUPS_PER_TASK));
    let mut rest = rest;
    for b in (0..groups).step_by(GROUPS_PER_TASK) {
        let e = (b + GROUPS_PER_TASK).min(groups);
        let (band, tail) = rest.split_at_mut(bases[e] - bases[b]);
        bands.push((b, e, band));
        rest = tail;
    }
    bands.into_par_iter().for_each(|(b, e, band)| {
        let origin = bases[b];
        for (q, &base) in bases.iter().enumerate().take(e).skip(b) {
            for l in 0..g.min(n - q * g) {
                let prog = batch.program(first + q * g + l);
                let at = base - origin + l;
                for (k, w) in prog.iter().enumerate() {
                    band[at + k * g] = *w;
                }
            }
        }
    });
}

impl Evaluator for GpuEvaluator {
    fn backend(&self) -> &'static str {
        self.backend
    }

    fn adapter(&self) -> String {
        self.adapter_summary().to_string()
    }

    fn fly_programs(
        &mut self,
        world: &World,
        shape: Shape,
        batch: &dyn Programs,
    ) -> Result<Vec<DroneResult>, EvalError> {
        self.check_faults()?;
        if batch.is_empty() {
            return Ok(Vec::new());
        }
        self.upload_world(world)?;
        let chunks = self.chunks(shape, batch)?;
        let g = self.interleave;
        let mut out = Vec::with_capacity(batch.len());
        let mut words = std::mem::take(&mut self.scratch_words);
        let mut next = std::mem::take(&mut self.scratch_next);
        lay_out_chunk(batch, chunks[0], g, &mut words);
        let lifespan = world.params.lifespan;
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
                lay_out_chunk(batch, c, g, &mut next);
            }
            if let Err(e) = self.finish_chunk(mapped, end - start, &mut out) {
                result = Err(e);
                break;
            }
            std::mem::swap(&mut words, &mut next);
        }
        self.scratch_words = words;
        self.scratch_next = next;
        result?;
        self.check_faults()?;
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::algo::operators::Alphabet;
    use crate::algo::rng::{Op, Streams};
    use crate::genome::program::ProgramBatch;
    use crate::genome::Chromosome;

    #[test]
    fn every_layout_holds_every_program() {
        let streams = Streams::new(3);
        let mut words = Vec::new();
        for (genes, head, n, g) in [
            (20, 6, 37, 1),
            (20, 6, 37, 8),
            (1, 1, 5, 32),
            (3, 32, 200, 4),
            (30, 5, 1, 32),
            (7, 2, 130, 3),
        ] {
            let shape = Shape::new(genes, head).unwrap();
            let pop: Vec<Chromosome> = (0..n)
                .map(|i| Alphabet::default().chromosome(shape, &mut streams.rng(0, i, Op::Init)))
                .collect();
            let batch = ProgramBatch::new(shape, &pop);
            let (a, b) = (n as usize / 3, n as usize);
            lay_out_chunk(&batch, (a, b), g, &mut words);
            for d in a..b {
                let base = words[d - a] as usize;
                let prog = batch.program(d);
                let got: Vec<u32> = (0..prog.len()).map(|k| words[base + k * g]).collect();
                assert_eq!(got, prog, "{genes} × {head}, drone {d}, interleave {g}");
            }
            if g == 1 {
                let total: usize = (a..b).map(|d| batch.program(d).len()).sum();
                assert_eq!(words.len(), b - a + total, "end to end, nothing padded");
            }
        }
    }

    #[test]
    fn the_register_file_is_sized_for_the_head() {
        let text = shader_source(program::registers(5) as u32);
        assert!(text.contains("const MAX_REGS: u32 = 36u;"));
        assert!(!text.contains(MAX_REGS_LINE));
    }

    #[test]
    fn the_loop_bound_grows_with_the_program() {
        let a = loop_iterations_per_cycle(Shape::new(20, 6).unwrap());
        let b = loop_iterations_per_cycle(Shape::new(21, 6).unwrap());
        let c = loop_iterations_per_cycle(Shape::new(20, 7).unwrap());
        assert!(a < b && a < c);
        // 1 + 13 + 21 + 102 + 20 · (20 + 7 + 13)
        assert_eq!(a, 937);
    }

    #[test]
    fn the_shader_source_holds_every_file_in_order() {
        let files = [
            include_str!("../../shaders/layout.wgsl"),
            include_str!("../../shaders/fixed.wgsl"),
            include_str!("../../shaders/drone.wgsl"),
            include_str!("../../shaders/fly.wgsl"),
        ];
        assert_eq!(files.len(), SHADER_FILES.len());
        let mut at = 0;
        for (name, text) in SHADER_FILES.iter().zip(files) {
            assert!(text.starts_with("//! "), "{name} starts with a //! header");
            let pos = SHADER_SOURCE[at..]
                .find(text)
                .expect("every file, in order")
                + at;
            at = pos + text.len();
        }
        assert!(SHADER_SOURCE.contains(&format!("fn {ENTRY_POINT}(")));
        assert!(SHADER_SOURCE.contains(&format!("override {CYCLES_OVERRIDE}:")));
    }
}
