//! What lives on the device between batches: the timestamp queries, the world (its
//! heightmap texture and tables, uploaded once per world), the flight parameters of a
//! batch's parts, the population buffers (the programs, the results and the queue of
//! drones still flying between slices, grown when a batch needs more), the bind group
//! layouts and the bind groups.

use std::num::NonZeroU64;

use super::errors::{scoped, ErrorKind};
use super::limits::{RESULT_BYTES, SLICE_ARGS_BYTES, SLICE_STATE_BYTES, TIMESTAMP_BYTES};
use super::GpuEvaluator;
use crate::eval::EvalError;
use crate::layout::{BatchParams, FlightParams, TABLES_LEN};
use crate::world::World;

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

impl Timestamps {
    pub(super) fn new(device: &wgpu::Device, queue: &wgpu::Queue) -> Timestamps {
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
    /// Its heightmap, shared with every world of the same map's scenarios: a world of
    /// another scenario on it finds its landscape already on the device.
    pub(super) heights: std::sync::Arc<[i32]>,
    /// Its tables.
    pub(super) tables: Vec<i32>,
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
    /// the device (the same world, or another scenario's world sharing its heightmap and
    /// tables); its flight parameters go up with each batch ([`Self::upload_params`]).
    pub(super) fn upload_world(&mut self, world: &World) -> Result<(), EvalError> {
        let grid_of = |p: &crate::layout::FlightParams| (p.grid_w, p.grid_h);
        if self.world.as_ref().is_some_and(|w| {
            w.id == world.id
                || (std::sync::Arc::ptr_eq(&w.heights, &world.heights)
                    && w.grid == grid_of(&world.params)
                    && w.tables == world.tables.words)
        }) {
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
                    heights: world.heights.clone(),
                    tables: world.tables.words.clone(),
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
