//! The flight shader as the host compiles it: the WGSL files concatenated, the register
//! file sized for a population's heads, the entry points and override constants, and the
//! pipelines built from them (one per entry point, slice length, register count and
//! queueing), compiled on first use.

use std::borrow::Cow;

use super::errors::{scoped, ErrorKind};
use super::GpuEvaluator;
use crate::eval::EvalError;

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

impl GpuEvaluator {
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
