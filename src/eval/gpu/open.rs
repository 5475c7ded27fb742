//! Opening a device on an adapter: the features and limits asked for (timestamp queries
//! where the adapter has them), the fault callbacks, the layouts and fixed buffers, and the
//! evaluator's starting settings (interleave, indirect dispatches) for that adapter.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use super::adapter::{AdapterChoice, AdapterSummary};
use super::errors::{one_line, scoped, ErrorKind, Faults};
use super::limits::{
    GpuLimits, DEFAULT_INTERLEAVE_CPU, DEFAULT_INTERLEAVE_GPU, MAX_CHUNK_BINDING_BYTES,
};
use super::resources::{build_layout, Timestamps};
use super::GpuEvaluator;
use crate::eval::EvalError;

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
        };
        e.interleave = if e.is_cpu_adapter() {
            DEFAULT_INTERLEAVE_CPU
        } else {
            DEFAULT_INTERLEAVE_GPU
        };
        Ok(e)
    }
}
