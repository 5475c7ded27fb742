//! Choosing an adapter: which adapters a backend considers and how they rank, listing
//! what wgpu sees, and one-line summaries of adapters.

use std::fmt;
use std::sync::Once;

use super::limits::GpuLimits;
use super::GpuEvaluator;
use crate::eval::EvalError;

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
    pub(super) fn rank(self, info: &wgpu::AdapterInfo) -> Option<u32> {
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

/// The environment variable naming which hardware GPU to open when a machine has several:
/// an index into the hardware adapters of the best kind (discrete first, Vulkan first), in
/// wgpu's order, taken modulo their count. Without it, `run --mpi` opens on each rank the
/// GPU of its local rank (its rank among the ranks on its host), so that one rank per GPU
/// uses every GPU of a host; with it, every rank opens the GPU it names.
pub const GPU_INDEX_ENV: &str = "IMMUNOOPTIDRONE_GPU_INDEX";

/// Which of the adapters, ranked for an [`AdapterChoice`] (lower is better; `None`: excluded), to open: the
/// best-ranked one, or with `index` the `index`-th (modulo their count) of those sharing the
/// best rank, in the given order.
pub fn pick_adapter(ranks: &[Option<u32>], index: Option<usize>) -> Option<usize> {
    let best = ranks.iter().flatten().min()?;
    let tied: Vec<usize> = (0..ranks.len())
        .filter(|&i| ranks[i] == Some(*best))
        .collect();
    Some(tied[index.unwrap_or(0) % tied.len()])
}

/// The GPU index [`GPU_INDEX_ENV`] asks for, if set.
fn gpu_index_from_env() -> Result<Option<usize>, EvalError> {
    match std::env::var(GPU_INDEX_ENV) {
        Err(std::env::VarError::NotPresent) => Ok(None),
        Ok(v) => v.trim().parse().map(Some).map_err(|_| {
            EvalError::Backend(format!(
                "{GPU_INDEX_ENV} = {v:?} is not a GPU index (0, 1, …)"
            ))
        }),
        Err(e) => Err(EvalError::Backend(format!("{GPU_INDEX_ENV}: {e}"))),
    }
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
    pub(super) fn of(info: &wgpu::AdapterInfo) -> AdapterSummary {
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
pub(super) fn ensure_runtime_dir() {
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

pub(super) fn instance() -> wgpu::Instance {
    ensure_runtime_dir();
    wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env())
}

pub(super) fn enumerate(instance: &wgpu::Instance) -> Vec<wgpu::Adapter> {
    pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()))
}

/// Every adapter wgpu sees (honouring `WGPU_BACKEND`), in wgpu's order.
pub fn list_adapters() -> Vec<AdapterSummary> {
    enumerate(&instance())
        .iter()
        .map(|a| AdapterSummary::of(&a.get_info()))
        .collect()
}

/// The largest texture side, and the name, of the adapter a wgpu backend would open (the
/// best hardware one, else the best software one), without opening a device; `None`
/// where wgpu sees no adapter.
pub fn texture_limit() -> Option<(u32, String)> {
    let adapters = enumerate(&instance());
    let best = |choice: AdapterChoice| {
        adapters
            .iter()
            .filter_map(|a| choice.rank(&a.get_info()).map(|r| (r, a)))
            .min_by_key(|(r, _)| *r)
            .map(|(_, a)| a)
    };
    let pick = best(AdapterChoice::Hardware).or_else(|| best(AdapterChoice::Software))?;
    Some((pick.limits().max_texture_dimension_2d, pick.get_info().name))
}

/// Whether an adapter of `choice` exists, without opening a device.
pub fn adapter_available(choice: AdapterChoice) -> bool {
    enumerate(&instance())
        .iter()
        .any(|a| choice.rank(&a.get_info()).is_some())
}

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
        GpuEvaluator::open(choice, limits, None)
    }

    /// Opens hardware GPU `index` ([`pick_adapter`]) of `choice`'s adapters; `None`: the
    /// one [`GPU_INDEX_ENV`] names, else the best.
    pub fn on_index(
        choice: AdapterChoice,
        index: Option<usize>,
    ) -> Result<GpuEvaluator, EvalError> {
        GpuEvaluator::open(choice, GpuLimits::default(), index)
    }

    fn open(
        choice: AdapterChoice,
        limits: GpuLimits,
        index: Option<usize>,
    ) -> Result<GpuEvaluator, EvalError> {
        let instance = instance();
        let adapters = enumerate(&instance);
        let found: Vec<String> = adapters
            .iter()
            .map(|a| AdapterSummary::of(&a.get_info()).to_string())
            .collect();
        let index = match (choice, index) {
            (AdapterChoice::Hardware, None) => gpu_index_from_env()?,
            (AdapterChoice::Hardware, Some(i)) => Some(i),
            (AdapterChoice::Software, _) => None,
        };
        let ranks: Vec<Option<u32>> = adapters
            .iter()
            .map(|a| choice.rank(&a.get_info()))
            .collect();
        let best = pick_adapter(&ranks, index).map(|i| &adapters[i]);
        let Some(adapter) = best else {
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
        GpuEvaluator::from_adapter(adapter, limits)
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
}

#[cfg(test)]
mod tests {
    use super::pick_adapter;

    #[test]
    fn the_gpu_index_picks_among_the_best_kind_in_order() {
        // Two discrete Vulkan GPUs (rank 0), the same GPUs through GL (rank 2), and a CPU
        // adapter excluded.
        let ranks = [Some(2), Some(0), None, Some(0), Some(2)];
        assert_eq!(pick_adapter(&ranks, None), Some(1));
        assert_eq!(pick_adapter(&ranks, Some(0)), Some(1));
        assert_eq!(pick_adapter(&ranks, Some(1)), Some(3));
        // Local ranks beyond the GPU count share them round-robin.
        assert_eq!(pick_adapter(&ranks, Some(2)), Some(1));
        assert_eq!(pick_adapter(&ranks, Some(5)), Some(3));
        assert_eq!(pick_adapter(&[None, None], Some(1)), None);
        assert_eq!(pick_adapter(&[], None), None);
    }
}
