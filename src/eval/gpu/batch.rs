//! Flying a batch: its layout on the device (compiled programs behind an offset table,
//! laid out in parallel), its split into chunks and into slices of at most so many cycles,
//! the dispatches (the first slice over every drone, each later one an indirect dispatch
//! over the drones still flying, packed on the device) and the readback of the results.

use std::sync::mpsc;

use rayon::prelude::*;

use super::errors::{lost, scoped, ErrorKind};
use super::limits::{
    loop_iterations_per_cycle, DEFAULT_CYCLES_PER_DISPATCH_CPU, DEFAULT_CYCLES_PER_DISPATCH_GPU,
    LLVMPIPE_LOOP_ITERATIONS, LOOP_BUDGET, RESULT_BYTES, TIMESTAMP_BYTES,
};
use super::shader::{ENTRY_POINT, SLICE_ENTRY_POINTS};
use super::GpuEvaluator;
use crate::eval::EvalError;
use crate::genome::program::{self, Programs};
use crate::genome::Shape;
use crate::layout::{BatchParams, DroneResult, DRONE_PART_SHIFT, WORKGROUP_SIZE};

impl GpuEvaluator {
    /// Whether the adapter is a CPU (software) one, with llvmpipe's loop limit.
    pub fn is_cpu_adapter(&self) -> bool {
        self.info.device_type == wgpu::DeviceType::Cpu
    }

    /// Control cycles one slice flies for `shape`: the count asked for with
    /// [`GpuEvaluator::set_cycles_per_dispatch`], else [`DEFAULT_CYCLES_PER_DISPATCH_CPU`]
    /// on a CPU adapter and [`DEFAULT_CYCLES_PER_DISPATCH_GPU`] on a hardware GPU; at most
    /// [`GpuEvaluator::max_cycles_per_dispatch`].
    pub fn cycles_per_dispatch(&self, shape: Shape) -> Result<u32, EvalError> {
        let most = self.max_cycles_per_dispatch(shape)?;
        let default = if self.is_cpu_adapter() {
            DEFAULT_CYCLES_PER_DISPATCH_CPU
        } else {
            DEFAULT_CYCLES_PER_DISPATCH_GPU
        };
        Ok(self.cycles_override.unwrap_or(default).clamp(1, most))
    }

    /// Control cycles one slice flies for a chunk of `len` drones of `shape`: the
    /// [`GpuEvaluator::cycles_per_dispatch`], except that without a count asked for, a
    /// chunk of one workgroup or less flies slices as long as the adapter allows (packing
    /// cannot make it fewer workgroups, and each slice's dispatch costs about 0.1 ms on
    /// lavapipe: 30 drones took 10.3 ms a flight at 16 cycles and 6.8 ms at 64).
    pub fn cycles_for_chunk(&self, shape: Shape, len: usize) -> Result<u32, EvalError> {
        if self.cycles_override.is_none() && len <= WORKGROUP_SIZE as usize {
            return self.max_cycles_per_dispatch(shape);
        }
        self.cycles_per_dispatch(shape)
    }

    /// The most control cycles one dispatch may fly for `shape`: every cycle
    /// (`u32::MAX`) on a hardware GPU; on a CPU adapter as many as keep one dispatch
    /// within llvmpipe's loop limit (see [`LLVMPIPE_LOOP_ITERATIONS`]).
    pub fn max_cycles_per_dispatch(&self, shape: Shape) -> Result<u32, EvalError> {
        if !self.is_cpu_adapter() {
            return Ok(u32::MAX);
        }
        let per_cycle = loop_iterations_per_cycle(shape);
        if per_cycle >= LOOP_BUDGET {
            return Err(EvalError::Request(format!(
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
    pub(super) fn chunks(
        &self,
        shape: Shape,
        batch: &dyn Programs,
    ) -> Result<Vec<(usize, usize)>, EvalError> {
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

    /// Uploads one chunk of `len` drones whose programs are `words` ([`lay_out_chunk`]),
    /// dispatches it and asks for its results; [`GpuEvaluator::finish_chunk`] collects
    /// them.
    pub(super) fn submit_chunk(
        &mut self,
        shape: Shape,
        lifespan: u32,
        len: usize,
        words: &[u32],
    ) -> Result<InFlight, EvalError> {
        let cycles = self.cycles_for_chunk(shape, len)?;
        let regs = program::registers(shape.head()) as u32;
        // Every slice flies up to `cycles` cycles, resuming where the last one stopped;
        // after `slices` of them every drone has ended (at its lifespan at the latest).
        let slices = lifespan.div_ceil(cycles).max(1);
        let compact = slices > 1 && self.indirect;
        let pipelines = if compact {
            let [queued, next] = SLICE_ENTRY_POINTS;
            Pipelines::Compacted {
                first: self.pipeline(ENTRY_POINT, cycles, regs, true)?,
                queued: self.pipeline(queued, cycles, regs, false)?,
                next: self.pipeline(next, cycles, regs, false)?,
            }
        } else {
            Pipelines::EveryDrone(self.pipeline(ENTRY_POINT, cycles, regs, false)?)
        };
        self.ensure_buffers(words.len() as u64 * 4, len)?;
        self.ensure_bind_groups()?;
        let (Some(b), Some(bind)) = (&self.buffers, &self.bind_groups) else {
            return Err(EvalError::DeviceLost(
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
        let (stamps_tx, stamps_rx) = mpsc::channel();
        let stamps = self.timestamps.as_ref();
        // Whatever fails here (a write, the submission, the map) leaves the device unusable
        // for the batch: the request itself was checked when the buffers and bind group
        // were made.
        scoped(
            &self.device,
            "cannot fly the batch on the GPU",
            ErrorKind::DeviceLost,
            || {
                self.queue
                    .write_buffer(&self.batch, 0, bytemuck::bytes_of(&batch));
                self.queue
                    .write_buffer(&b.programs, 0, bytemuck::cast_slice(words));
                let mut encoder =
                    self.device
                        .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                            label: Some("flight"),
                        });
                // A cleared state (0 cycles) is a drone the shader starts; a cleared queue
                // is empty, its first half current.
                encoder.clear_buffer(&b.results, 0, Some(result_bytes));
                encoder.clear_buffer(&b.slice, 0, None);
                {
                    let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                        label: Some("flight"),
                        timestamp_writes: stamps.map(|t| wgpu::ComputePassTimestampWrites {
                            query_set: &t.set,
                            beginning_of_pass_write_index: Some(0),
                            end_of_pass_write_index: Some(1),
                        }),
                    });
                    pass.set_bind_group(0, &bind.flight, &[]);
                    pass.set_bind_group(1, &bind.queue, &[]);
                    match &pipelines {
                        Pipelines::EveryDrone(fly) => {
                            pass.set_pipeline(fly);
                            for _ in 0..slices {
                                pass.dispatch_workgroups(groups_x, groups_y, 1);
                            }
                        }
                        Pipelines::Compacted {
                            first,
                            queued,
                            next,
                        } => {
                            pass.set_pipeline(first);
                            pass.dispatch_workgroups(groups_x, groups_y, 1);
                            for _ in 1..slices {
                                pass.set_pipeline(next);
                                pass.set_bind_group(2, &bind.args, &[]);
                                pass.dispatch_workgroups(1, 1, 1);
                                pass.set_pipeline(queued);
                                pass.dispatch_workgroups_indirect(&b.args, 0);
                            }
                        }
                    }
                }
                encoder.copy_buffer_to_buffer(&b.results, 0, &b.readback, 0, result_bytes);
                if let Some(t) = stamps {
                    encoder.resolve_query_set(&t.set, 0..2, &t.resolve, 0);
                    encoder.copy_buffer_to_buffer(&t.resolve, 0, &t.readback, 0, TIMESTAMP_BYTES);
                }
                self.queue.submit([encoder.finish()]);
                b.readback
                    .slice(..result_bytes)
                    .map_async(wgpu::MapMode::Read, move |r| {
                        let _ = tx.send(r);
                    });
                if let Some(t) = stamps {
                    t.readback
                        .slice(..)
                        .map_async(wgpu::MapMode::Read, move |r| {
                            let _ = stamps_tx.send(r);
                        });
                }
            },
        )?;
        self.chunks_flown += 1;
        self.slices_flown += u64::from(slices);
        self.uploaded_bytes += words.len() as u64 * 4;
        if groups_y > 1 {
            self.dispatches_2d += 1;
        }
        Ok(InFlight {
            results: rx,
            timestamps: stamps.map(|_| stamps_rx),
        })
    }

    /// Waits for the chunk `submit_chunk` dispatched and appends its `len` results.
    pub(super) fn finish_chunk(
        &mut self,
        mapped: InFlight,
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
            Ok(Err(e)) => return Err(lost(format!("waiting for the GPU failed: {e}"))),
            Err(_) => {
                return Err(EvalError::DeviceLost(
                    "waiting for the GPU failed: the device stopped responding".into(),
                ))
            }
        }
        mapped_ok(&mapped.results, "cannot read the GPU's results")?;
        let Some(b) = &self.buffers else {
            return Err(EvalError::DeviceLost(
                "internal error: the results buffer vanished".into(),
            ));
        };
        let bytes = len as u64 * RESULT_BYTES;
        {
            let view = b
                .readback
                .slice(..bytes)
                .get_mapped_range()
                .map_err(|e| lost(format!("cannot read the GPU's results: {e}")))?;
            out.extend_from_slice(bytemuck::cast_slice::<u8, DroneResult>(&view));
        }
        b.readback.unmap();
        if let (Some(t), Some(rx)) = (&self.timestamps, &mapped.timestamps) {
            mapped_ok(rx, "cannot read the GPU's timestamps")?;
            let ticks = {
                let view = t
                    .readback
                    .slice(..)
                    .get_mapped_range()
                    .map_err(|e| lost(format!("cannot read the GPU's timestamps: {e}")))?;
                let stamps: &[u64] = bytemuck::cast_slice(&view);
                stamps[1].saturating_sub(stamps[0])
            };
            t.readback.unmap();
            self.kernel_ns += ticks as f64 * t.period_ns;
        }
        Ok(())
    }
}

/// The pipelines a chunk's slices run.
enum Pipelines {
    /// [`ENTRY_POINT`], dispatched over every drone for every slice.
    EveryDrone(wgpu::ComputePipeline),
    /// [`ENTRY_POINT`] queueing the drones still flying for the first slice, over every
    /// drone; then, after each slice, `next_slice` and an indirect dispatch of
    /// `fly_queued_slice` over the drones queued.
    Compacted {
        first: wgpu::ComputePipeline,
        queued: wgpu::ComputePipeline,
        next: wgpu::ComputePipeline,
    },
}

/// A chunk on the device: its results' map request and, where the adapter has timestamp
/// queries, its timestamps' map request.
pub(super) struct InFlight {
    results: mpsc::Receiver<Result<(), wgpu::BufferAsyncError>>,
    timestamps: Option<mpsc::Receiver<Result<(), wgpu::BufferAsyncError>>>,
}

/// Whether the map request `rx` answered succeeded (after a poll that waited for it).
fn mapped_ok(
    rx: &mpsc::Receiver<Result<(), wgpu::BufferAsyncError>>,
    what: &str,
) -> Result<(), EvalError> {
    match rx.try_recv() {
        Ok(Ok(())) => Ok(()),
        Ok(Err(e)) => Err(lost(format!("{what}: {e}"))),
        Err(_) => Err(EvalError::DeviceLost(format!(
            "{what}: the map request never completed"
        ))),
    }
}

/// Groups one task of [`lay_out_chunk`] lays out.
const GROUPS_PER_TASK: usize = 64;

/// Lays out drones `range` of `batch` for upload into `out`: one word per drone, the
/// index in `out` of its program's word 0; then the programs, interleaved in groups of
/// `g` drones (word `k` of lane `l` of a group at the group's first word + `k · g + l`;
/// a group has as many rows as its longest program, shorter programs padded with
/// zeros). With `g` = 1 the programs lie end to end. Drone `d`'s header word gets its
/// part `parts[d]` from bit [`DRONE_PART_SHIFT`] (no part, 0, where `parts` is empty). In
/// parallel over bands of groups; `out` keeps its allocation from batch to batch.
pub fn lay_out_chunk(
    batch: &dyn Programs,
    parts: &[u32],
    range: (usize, usize),
    g: usize,
    out: &mut Vec<u32>,
) {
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
                let d = first + q * g + l;
                let prog = batch.program(d);
                let at = base - origin + l;
                for (k, w) in prog.iter().enumerate() {
                    band[at + k * g] = *w;
                }
                if let Some(&part) = parts.get(d) {
                    band[at] |= part << DRONE_PART_SHIFT;
                }
            }
        }
    });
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
            lay_out_chunk(&batch, &[], (a, b), g, &mut words);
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
}
