//! The device and what lives on it: opening a device on an adapter, the shader source and
//! the pipelines built from it (one per entry point, slice length and register count),
//! the error scopes and fault callbacks, the world's resources, the population buffers
//! (the programs, the results and the queue of drones still flying between slices) and
//! the bind groups.

use std::borrow::Cow;
use std::collections::HashMap;
use std::fmt;
use std::num::NonZeroU64;
use std::sync::{Arc, Mutex};

use super::adapter::{AdapterChoice, AdapterSummary};
use super::batch::{DEFAULT_INTERLEAVE_CPU, DEFAULT_INTERLEAVE_GPU, MAX_CHUNK_BINDING_BYTES};
use super::{GpuEvaluator, RESULT_BYTES};
use crate::eval::EvalError;
use crate::layout::{BatchParams, FlightParams, TABLES_LEN};
use crate::world::World;

/// The shader files, in the order they are concatenated into one module.
pub const SHADER_FILES: [&str; 4] = ["layout.wgsl", "fixed.wgsl", "drone.wgsl", "fly.wgsl"];

/// The flight shader: `shaders/layout.wgsl`, `fixed.wgsl`, `drone.wgsl` and `fly.wgsl`
/// concatenated. The host compiles exactly this text; `tests/layout.rs` checks it.
pub const SHADER_SOURCE: &str = concat!(
    include_str!("../../../shaders/layout.wgsl"),
    "\n",
    include_str!("../../../shaders/fixed.wgsl"),
    "\n",
    include_str!("../../../shaders/drone.wgsl"),
    "\n",
    include_str!("../../../shaders/fly.wgsl"),
);

/// The line of [`SHADER_SOURCE`] that sizes the register file.
const MAX_REGS_LINE: &str = "const MAX_REGS: u32 = 144u;";

/// The flight shader with a register file of `regs` registers (the population's own
/// count, `genome::program::registers`): WGSL override constants cannot size a
/// function-scope array, so the text is rewritten.
pub fn shader_source(regs: u32) -> String {
    debug_assert!(SHADER_SOURCE.contains(MAX_REGS_LINE));
    SHADER_SOURCE.replace(MAX_REGS_LINE, &format!("const MAX_REGS: u32 = {regs}u;"))
}

/// The compute entry point of [`SHADER_SOURCE`] that flies every drone of a dispatch for
/// one slice: a whole flight in one dispatch; the first slice of a packed flight (with
/// [`QUEUE_OVERRIDE`] set, queueing the drones still flying); or, where the adapter cannot
/// dispatch indirectly, every slice, every drone resumed.
pub const ENTRY_POINT: &str = "fly_drones";

/// The other entry points of a flight in packed slices (see `shaders/fly.wgsl`): a later
/// slice over the queue of drones still flying, and the step between two slices that
/// makes the queue current and sizes the next dispatch.
pub const SLICE_ENTRY_POINTS: [&str; 2] = ["fly_queued_slice", "next_slice"];

/// The shader's override constant bounding the cycles one dispatch flies.
pub const CYCLES_OVERRIDE: &str = "MAX_CYCLES_PER_DISPATCH";

/// The shader's override constant bounding an indirect dispatch's workgroups along one
/// dimension.
pub const GROUPS_OVERRIDE: &str = "MAX_GROUPS_PER_DIM";

/// The shader's override constant that makes [`ENTRY_POINT`] queue the drones still
/// flying.
pub const QUEUE_OVERRIDE: &str = "QUEUE_SURVIVORS";

/// Bytes of the queue's state (`SliceQueue`: the current half and the two counts).
const SLICE_STATE_BYTES: u64 = 16;
/// Bytes of an indirect dispatch's arguments (three workgroup counts), rounded up.
const SLICE_ARGS_BYTES: u64 = 16;

/// Limits a test (or a user) imposes below the device's own, so that the chunked and the
/// 2-D dispatch paths, and an adapter without timestamp queries or indirect dispatches,
/// can be exercised with small populations on any adapter. `None` (and `false`): the
/// device's.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct GpuLimits {
    /// Largest buffer one chunk binds, bytes (the compiled genes, the results).
    pub max_binding_bytes: Option<u64>,
    /// Most workgroups along one dispatch dimension.
    pub max_groups_per_dim: Option<u32>,
    /// Leave the adapter's timestamp queries unused, as if it had none.
    pub no_timestamps: bool,
    /// Fly slices without indirect dispatches, as on an adapter without them: every
    /// drone resumed by every dispatch, none packed.
    pub no_indirect: bool,
}

/// One line, whatever wgpu's message holds.
pub(super) fn one_line(text: &str) -> String {
    text.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// [`EvalError::DeviceLost`] with `text` on one line.
pub(super) fn lost(text: impl fmt::Display) -> EvalError {
    EvalError::DeviceLost(one_line(&text.to_string()))
}

/// [`EvalError::Request`] with `text` on one line.
pub(super) fn request(text: impl fmt::Display) -> EvalError {
    EvalError::Request(one_line(&text.to_string()))
}

/// What a validation error inside [`scoped`] means.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum ErrorKind {
    /// The request was refused (a buffer, binding or texture the device does not allow,
    /// a pipeline it cannot build): [`EvalError::Request`].
    Request,
    /// The device failed (a write or submission of a request already validated):
    /// [`EvalError::DeviceLost`].
    DeviceLost,
}

/// Runs `f` inside out-of-memory, validation and internal error scopes and turns what
/// they catch into an error that says `what` failed: running out of memory and internal
/// errors leave the device unusable ([`EvalError::DeviceLost`]); a validation error is
/// what `validation` says.
pub(super) fn scoped<T>(
    device: &wgpu::Device,
    what: &str,
    validation_kind: ErrorKind,
    f: impl FnOnce() -> T,
) -> Result<T, EvalError> {
    let internal = device.push_error_scope(wgpu::ErrorFilter::Internal);
    let validation = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let oom = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
    let value = f();
    let oom = pollster::block_on(oom.pop());
    let validation = pollster::block_on(validation.pop());
    let internal = pollster::block_on(internal.pop());
    match (oom, validation, internal) {
        (Some(e), _, _) => Err(lost(format!("{what}: the GPU is out of memory ({e})"))),
        (None, Some(e), _) if validation_kind == ErrorKind::Request => {
            Err(request(format!("{what}: {e}")))
        }
        (None, Some(e), _) | (None, None, Some(e)) => Err(lost(format!("{what}: {e}"))),
        (None, None, None) => Ok(value),
    }
}

/// The first error the device reported outside an error scope (and whether it was a
/// validation error), and whether the device was lost.
#[derive(Debug, Default)]
pub(super) struct Faults {
    pub(super) uncaptured: Option<(String, ErrorKind)>,
    pub(super) lost: Option<String>,
}

/// The timestamp queries written at the beginning and end of a chunk's compute pass, and
/// the buffers that bring them back.
#[derive(Debug)]
pub(super) struct Timestamps {
    pub(super) set: wgpu::QuerySet,
    pub(super) resolve: wgpu::Buffer,
    pub(super) readback: wgpu::Buffer,
    /// Nanoseconds per timestamp tick.
    pub(super) period_ns: f64,
}

/// Bytes of the two resolved timestamps.
pub(super) const TIMESTAMP_BYTES: u64 = 2 * wgpu::QUERY_SIZE as u64;

impl Timestamps {
    fn new(device: &wgpu::Device, queue: &wgpu::Queue) -> Timestamps {
        let set = device.create_query_set(&wgpu::QuerySetDescriptor {
            label: Some("flight timestamps"),
            ty: wgpu::QueryType::Timestamp,
            count: 2,
        });
        let buffer = |label: &str, usage: wgpu::BufferUsages| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: TIMESTAMP_BYTES,
                usage,
                mapped_at_creation: false,
            })
        };
        use wgpu::BufferUsages as U;
        Timestamps {
            set,
            resolve: buffer("timestamps", U::QUERY_RESOLVE | U::COPY_SRC),
            readback: buffer("timestamps readback", U::MAP_READ | U::COPY_DST),
            period_ns: f64::from(queue.get_timestamp_period()),
        }
    }
}

/// The world's resources on the device.
#[derive(Debug)]
pub(super) struct WorldOnDevice {
    pub(super) id: u64,
    pub(super) grid: (u32, u32),
    pub(super) texture: wgpu::Texture,
    pub(super) view: wgpu::TextureView,
}

/// The population's buffers, reused from batch to batch.
#[derive(Debug)]
pub(super) struct PopulationBuffers {
    pub(super) programs: wgpu::Buffer,
    pub(super) results: wgpu::Buffer,
    pub(super) readback: wgpu::Buffer,
    /// The queue of drones still flying: two halves of one index per drone.
    pub(super) queue: wgpu::Buffer,
    /// The queue's state (`SliceQueue`), cleared before a batch.
    pub(super) slice: wgpu::Buffer,
    /// The queued dispatch's workgroup counts, written by `next_slice`.
    pub(super) args: wgpu::Buffer,
}

/// The bind groups of a batch: the flight's resources (group 0), the queue (group 1) and
/// the queued dispatch's arguments (group 2, bound by `next_slice` alone).
#[derive(Debug)]
pub(super) struct BindGroups {
    pub(super) flight: wgpu::BindGroup,
    pub(super) queue: wgpu::BindGroup,
    pub(super) args: wgpu::BindGroup,
}

/// The bind group layouts and the pipeline layouts built from them.
#[derive(Debug)]
pub(super) struct Layouts {
    pub(super) flight: wgpu::BindGroupLayout,
    pub(super) queue: wgpu::BindGroupLayout,
    pub(super) args: wgpu::BindGroupLayout,
    /// Groups 0 and 1: the flight entry points.
    pub(super) fly: wgpu::PipelineLayout,
    /// Groups 0, 1 and 2: `next_slice`.
    pub(super) next: wgpu::PipelineLayout,
}

impl GpuEvaluator {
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
        // Timestamps at the beginning and end of a compute pass need TIMESTAMP_QUERY alone
        // (not the inside-pass or inside-encoder features): one pass flies a chunk.
        let timestamp_feature = if limits.no_timestamps {
            wgpu::Features::empty()
        } else {
            adapter.features() & wgpu::Features::TIMESTAMP_QUERY
        };
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("immunooptidrone"),
            required_features: timestamp_feature,
            required_limits: adapter_limits.clone(),
            memory_hints: wgpu::MemoryHints::Performance,
            ..Default::default()
        }))
        .map_err(|e| {
            EvalError::Backend(one_line(&format!("cannot open a device on {summary}: {e}")))
        })?;

        let faults = Arc::new(Mutex::new(Faults::default()));
        let sink = Arc::clone(&faults);
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            let mut f = sink.lock().unwrap_or_else(|p| p.into_inner());
            let kind = match e {
                wgpu::Error::Validation { .. } => ErrorKind::Request,
                _ => ErrorKind::DeviceLost,
            };
            f.uncaptured
                .get_or_insert_with(|| (one_line(&e.to_string()), kind));
        }));
        let sink = Arc::clone(&faults);
        device.set_device_lost_callback(move |reason, message| {
            let mut f = sink.lock().unwrap_or_else(|p| p.into_inner());
            f.lost
                .get_or_insert_with(|| one_line(&format!("{reason:?}: {message}")));
        });

        let (layouts, params, batch, tables) = scoped(
            &device,
            "cannot build the flight pipeline",
            ErrorKind::Request,
            || build_layout(&device),
        )?;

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
        let timestamps = if timestamp_feature.is_empty() {
            None
        } else {
            Some(scoped(
                &device,
                "cannot create the timestamp queries",
                ErrorKind::Request,
                || Timestamps::new(&device, &queue),
            )?)
        };
        let indirect = !limits.no_indirect
            && adapter
                .get_downlevel_capabilities()
                .flags
                .contains(wgpu::DownlevelFlags::INDIRECT_EXECUTION);
        let mut e = GpuEvaluator {
            backend: choice.backend_name(),
            info,
            device,
            queue,
            layouts,
            modules: HashMap::new(),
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
            bind_groups: None,
            indirect,
            cycles_override: None,
            slices_flown: 0,
            scratch_words: Vec::new(),
            scratch_next: Vec::new(),
            interleave: 1,
            chunks_flown: 0,
            dispatches_2d: 0,
            uploaded_bytes: 0,
            timestamps,
            kernel_ns: 0.0,
            last_kernel: None,
        };
        e.interleave = if e.is_cpu_adapter() {
            DEFAULT_INTERLEAVE_CPU
        } else {
            DEFAULT_INTERLEAVE_GPU
        };
        Ok(e)
    }

    /// The pipeline of entry point `entry` ([`ENTRY_POINT`] or one of
    /// [`SLICE_ENTRY_POINTS`]) whose dispatches fly at most `cycles` cycles with a register
    /// file of `regs` registers, queueing the drones still flying where `queue` is set
    /// ([`QUEUE_OVERRIDE`]), compiled on first use.
    pub(super) fn pipeline(
        &mut self,
        entry: &'static str,
        cycles: u32,
        regs: u32,
        queue: bool,
    ) -> Result<wgpu::ComputePipeline, EvalError> {
        let key = (entry, cycles, regs, queue);
        if let Some(p) = self.pipelines.get(&key) {
            return Ok(p.clone());
        }
        let device = &self.device;
        if let std::collections::hash_map::Entry::Vacant(slot) = self.modules.entry(regs) {
            let text = shader_source(regs);
            let module = scoped(
                device,
                "cannot build the flight shader",
                ErrorKind::Request,
                || {
                    device.create_shader_module(wgpu::ShaderModuleDescriptor {
                        label: Some("fly.wgsl"),
                        source: wgpu::ShaderSource::Wgsl(Cow::Owned(text)),
                    })
                },
            )?;
            slot.insert(module);
        }
        let module = &self.modules[&regs];
        let constants = [
            (CYCLES_OVERRIDE, f64::from(cycles)),
            (GROUPS_OVERRIDE, f64::from(self.max_groups)),
            (QUEUE_OVERRIDE, f64::from(u8::from(queue))),
        ];
        let layout = if entry == SLICE_ENTRY_POINTS[1] {
            &self.layouts.next
        } else {
            &self.layouts.fly
        };
        let pipeline = scoped(
            device,
            "cannot build the flight pipeline",
            ErrorKind::Request,
            || {
                device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some(entry),
                    layout: Some(layout),
                    module,
                    entry_point: Some(entry),
                    compilation_options: wgpu::PipelineCompilationOptions {
                        constants: &constants,
                        ..Default::default()
                    },
                    cache: None,
                })
            },
        )?;
        self.pipelines.insert(key, pipeline.clone());
        Ok(pipeline)
    }

    pub(super) fn check_faults(&self) -> Result<(), EvalError> {
        let mut f = self.faults.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(lost) = &f.lost {
            return Err(EvalError::DeviceLost(format!(
                "the GPU device ({}) was lost: {lost}",
                self.info.name
            )));
        }
        match f.uncaptured.take() {
            Some((e, ErrorKind::Request)) => {
                return Err(EvalError::Request(format!("GPU error: {e}")))
            }
            Some((e, ErrorKind::DeviceLost)) => {
                return Err(EvalError::DeviceLost(format!("GPU error: {e}")))
            }
            None => {}
        }
        Ok(())
    }

    /// Uploads the flight parameters of a batch's parts (one for a single population),
    /// growing their buffer when it is too small.
    pub(super) fn upload_params(&mut self, parts: &[FlightParams]) -> Result<(), EvalError> {
        let bytes = std::mem::size_of_val(parts) as u64;
        if bytes > self.params.size() {
            let n = parts.len().next_power_of_two();
            let device = &self.device;
            self.params = scoped(
                device,
                "cannot allocate the flight parameters",
                ErrorKind::Request,
                || params_buffer(device, n),
            )?;
            self.bind_groups = None;
        }
        self.queue
            .write_buffer(&self.params, 0, bytemuck::cast_slice(parts));
        Ok(())
    }

    /// Uploads `world`'s landscape (heightmap and tables) unless it is the one already on
    /// the device; its flight parameters go up with each batch ([`Self::upload_params`]).
    pub(super) fn upload_world(&mut self, world: &World) -> Result<(), EvalError> {
        if self.world.as_ref().is_some_and(|w| w.id == world.id) {
            return Ok(());
        }
        let p = &world.params;
        let grid = (p.grid_w, p.grid_h);
        if grid.0 > self.max_texture_side || grid.1 > self.max_texture_side {
            return Err(EvalError::Request(format!(
                "the heightmap is {} × {}; this GPU's textures are at most {} on a side",
                grid.0, grid.1, self.max_texture_side
            )));
        }
        if world.heights.len() != grid.0 as usize * grid.1 as usize
            || world.tables.words.len() != TABLES_LEN as usize
        {
            return Err(EvalError::Request(
                "the world's heightmap or tables do not match its parameters".into(),
            ));
        }
        let reuse = self.world.take().filter(|w| w.grid == grid);
        let device = &self.device;
        let queue = &self.queue;
        let on_device = scoped(
            device,
            "cannot upload the world",
            ErrorKind::Request,
            || {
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
                            usage: wgpu::TextureUsages::TEXTURE_BINDING
                                | wgpu::TextureUsages::COPY_DST,
                            view_formats: &[],
                        });
                        let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
                        (texture, view)
                    }
                };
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
            },
        )?;
        self.world = Some(on_device);
        self.bind_groups = None;
        Ok(())
    }

    /// Makes sure the population buffers hold `program_bytes` of laid-out programs and the
    /// results of `len` drones.
    pub(super) fn ensure_buffers(
        &mut self,
        program_bytes: u64,
        len: usize,
    ) -> Result<(), EvalError> {
        let len = len as u64;
        let need = [program_bytes.max(4), len * RESULT_BYTES, len * 8];
        let have = self
            .buffers
            .as_ref()
            .map(|b| [b.programs.size(), b.results.size(), b.queue.size()]);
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
        let sizes = [size(0), size(1), size(2)];
        self.buffers = None;
        self.bind_groups = None;
        let device = &self.device;
        let buffers = scoped(
            device,
            "cannot allocate the population buffers",
            ErrorKind::Request,
            || {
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
                    queue: buffer("slice queue", sizes[2], U::STORAGE),
                    slice: buffer("slice state", SLICE_STATE_BYTES, U::STORAGE | U::COPY_DST),
                    args: buffer("slice args", SLICE_ARGS_BYTES, U::STORAGE | U::INDIRECT),
                }
            },
        )?;
        self.buffers = Some(buffers);
        Ok(())
    }

    pub(super) fn ensure_bind_groups(&mut self) -> Result<(), EvalError> {
        if self.bind_groups.is_some() {
            return Ok(());
        }
        let (Some(world), Some(b)) = (&self.world, &self.buffers) else {
            return Err(EvalError::DeviceLost(
                "internal error: the bind group was needed before its resources".into(),
            ));
        };
        let device = &self.device;
        let groups = scoped(
            device,
            "cannot bind the flight resources",
            ErrorKind::Request,
            || {
                fn entry(binding: u32, buffer: &wgpu::Buffer) -> wgpu::BindGroupEntry<'_> {
                    wgpu::BindGroupEntry {
                        binding,
                        resource: buffer.as_entire_binding(),
                    }
                }
                let flight = device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("flight"),
                    layout: &self.layouts.flight,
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
                });
                let queue = device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("slice queue"),
                    layout: &self.layouts.queue,
                    entries: &[entry(0, &b.queue), entry(1, &b.slice)],
                });
                let args = device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("slice args"),
                    layout: &self.layouts.args,
                    entries: &[entry(0, &b.args)],
                });
                BindGroups {
                    flight,
                    queue,
                    args,
                }
            },
        )?;
        self.bind_groups = Some(groups);
        Ok(())
    }
}

/// A storage buffer for the flight parameters of `n` parts.
fn params_buffer(device: &wgpu::Device, n: usize) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("flight params"),
        size: (n.max(1) * std::mem::size_of::<FlightParams>()) as u64,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// The bind group layouts, the pipeline layouts and the fixed-size buffers.
pub(super) fn build_layout(
    device: &wgpu::Device,
) -> (Layouts, wgpu::Buffer, wgpu::Buffer, wgpu::Buffer) {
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
            storage(0, true, std::mem::size_of::<FlightParams>() as u64),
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
    let queue = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("slice queue"),
        entries: &[storage(0, false, 4), storage(1, false, SLICE_STATE_BYTES)],
    });
    let args = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("slice args"),
        entries: &[storage(0, false, 12)],
    });
    let pipeline_layout = |label: &str, groups: &[Option<&wgpu::BindGroupLayout>]| {
        device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some(label),
            bind_group_layouts: groups,
            immediate_size: 0,
        })
    };
    let fly = pipeline_layout("flight", &[Some(&layout), Some(&queue)]);
    let next = pipeline_layout("next slice", &[Some(&layout), Some(&queue), Some(&args)]);
    let layouts = Layouts {
        flight: layout,
        queue,
        args,
        fly,
        next,
    };
    let buffer = |label: &str, size: u64, usage: wgpu::BufferUsages| {
        device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size,
            usage: usage | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        })
    };
    let params = params_buffer(device, 1);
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
    (layouts, params, batch, tables)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_register_file_is_sized_for_the_head() {
        let text = shader_source(crate::genome::program::registers(5) as u32);
        assert!(text.contains("const MAX_REGS: u32 = 36u;"));
        assert!(!text.contains(MAX_REGS_LINE));
    }

    #[test]
    fn the_shader_source_holds_every_file_in_order() {
        let files = [
            include_str!("../../../shaders/layout.wgsl"),
            include_str!("../../../shaders/fixed.wgsl"),
            include_str!("../../../shaders/drone.wgsl"),
            include_str!("../../../shaders/fly.wgsl"),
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
        for entry in std::iter::once(ENTRY_POINT).chain(SLICE_ENTRY_POINTS) {
            assert!(SHADER_SOURCE.contains(&format!("fn {entry}(")));
        }
        for name in [GROUPS_OVERRIDE, QUEUE_OVERRIDE] {
            assert!(SHADER_SOURCE.contains(&format!("override {name}:")));
        }
        assert!(SHADER_SOURCE.contains(&format!("override {CYCLES_OVERRIDE}:")));
    }
}
