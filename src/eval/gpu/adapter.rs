//! Choosing an adapter: which adapters a backend considers and how they rank, listing
//! what wgpu sees, and one-line summaries of adapters.

use std::fmt;
use std::sync::Once;

use super::GpuEvaluator;
use super::GpuLimits;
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
}
