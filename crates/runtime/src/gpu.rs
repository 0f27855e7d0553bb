//! The GPU: adapter choice (best available, overridable), device creation, and what was
//! chosen and why.

use std::fmt;
use std::sync::{Arc, Mutex};

/// Mesa's Vulkan drivers probe for a Wayland display and print an "error:" line to stderr
/// when `XDG_RUNTIME_DIR` is unset, as on headless servers and in CI. Headless programs call
/// this first to point the variable at a private folder instead; it does nothing when the
/// variable is set.
///
/// # Safety
/// It sets an environment variable: call it before any other thread exists.
pub unsafe fn quiet_headless_wayland_probe() {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        if std::env::var_os("XDG_RUNTIME_DIR").is_some() {
            return;
        }
        let dir = std::env::temp_dir().join("warpgraph-runtime-dir");
        if std::fs::create_dir_all(&dir).is_ok()
            && std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700)).is_ok()
        {
            // SAFETY: the caller guarantees no other thread runs.
            unsafe { std::env::set_var("XDG_RUNTIME_DIR", &dir) };
        }
    }
}

/// What the user asked for, beside the environment (`WGPU_BACKEND`, `WGPU_ADAPTER_NAME`).
/// Flags win over the environment.
#[derive(Clone, Debug, Default)]
pub struct AdapterRequest {
    /// Comma-separated backends: `vulkan`, `gl`, `metal`, `dx12`.
    pub backends: Option<String>,
    /// A case-insensitive part of the adapter's name.
    pub name: Option<String>,
}

/// One adapter that was found.
#[derive(Clone, Debug)]
pub struct AdapterSummary {
    pub name: String,
    pub backend: wgpu::Backend,
    pub device_type: wgpu::DeviceType,
    pub driver: String,
}

impl fmt::Display for AdapterSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} ({:?}, {:?}",
            self.name, self.backend, self.device_type
        )?;
        if !self.driver.is_empty() {
            write!(f, ", {}", self.driver)?;
        }
        write!(f, ")")
    }
}

#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    #[error(
        "no GPU adapter found{filter}.\n  On Linux without a GPU, install Mesa's software drivers: \
         `apt-get install mesa-vulkan-drivers` (Vulkan, lavapipe) or `libegl-mesa0 libgl1-mesa-dri` (OpenGL, llvmpipe).\n  \
         Otherwise install your GPU vendor's Vulkan driver."
    )]
    NoAdapter { filter: String },
    #[error("no adapter matches the name `{wanted}`; found: {found}")]
    NoMatchingAdapter { wanted: String, found: String },
    #[error("the adapter `{adapter}` refused to create a device: {message}")]
    Device { adapter: String, message: String },
}

/// The device every part of warpgraph shares.
pub struct GpuContext {
    pub instance: wgpu::Instance,
    pub adapter: wgpu::Adapter,
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub chosen: AdapterSummary,
    /// Why this adapter was chosen.
    pub reason: String,
    /// Every adapter that was considered, best first.
    pub candidates: Vec<AdapterSummary>,
    /// Whether per-pass GPU timestamps are available.
    pub timestamps: bool,
    /// GPU errors that escaped every error scope, and the device's loss, as they happened;
    /// [`GpuContext::take_escaped_errors`] hands them to the evaluation that raised them.
    escaped: Arc<Mutex<Vec<String>>>,
}

impl fmt::Debug for GpuContext {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("GpuContext")
            .field("chosen", &self.chosen)
            .field("timestamps", &self.timestamps)
            .finish()
    }
}

fn type_rank(t: wgpu::DeviceType) -> u32 {
    match t {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Cpu => 3,
        wgpu::DeviceType::Other => 4,
    }
}

/// Among equal device types, the native explicit APIs first: their compute support is the
/// most complete.
fn backend_rank(b: wgpu::Backend) -> u32 {
    match b {
        wgpu::Backend::Vulkan | wgpu::Backend::Metal | wgpu::Backend::Dx12 => 0,
        wgpu::Backend::Gl => 1,
        _ => 2,
    }
}

fn enumerate(backends: wgpu::Backends) -> (wgpu::Instance, Vec<wgpu::Adapter>) {
    let mut descriptor = wgpu::InstanceDescriptor::new_without_display_handle();
    descriptor.backends = backends;
    // wgpu-core validates every call regardless; backend validation layers only on request.
    descriptor.flags = wgpu::InstanceFlags::empty().with_env();
    descriptor.backend_options = wgpu::BackendOptions::from_env_or_default();
    let instance = wgpu::Instance::new(descriptor);
    let adapters = if backends.is_empty() {
        Vec::new()
    } else {
        pollster::block_on(instance.enumerate_adapters(backends))
    };
    (instance, adapters)
}

fn summary(info: &wgpu::AdapterInfo) -> AdapterSummary {
    AdapterSummary {
        name: info.name.clone(),
        backend: info.backend,
        device_type: info.device_type,
        driver: [info.driver.as_str(), info.driver_info.as_str()]
            .iter()
            .filter(|s| !s.is_empty())
            .cloned()
            .collect::<Vec<_>>()
            .join(" "),
    }
}

impl GpuContext {
    /// The GPU memory an engine on this device may use, where it can be known: a CPU
    /// adapter (llvmpipe, WARP) takes its textures from system memory, so it gets half of
    /// it. Other adapters do not say how much they have; their out-of-memory errors are
    /// caught and reported instead.
    pub fn memory_budget(&self) -> Option<u64> {
        if self.adapter.get_info().device_type == wgpu::DeviceType::Cpu {
            return system_memory_bytes().map(|b| b / 2);
        }
        None
    }

    /// GPU errors raised outside any error scope (and the device's loss) since the last
    /// call.
    pub fn take_escaped_errors(&self) -> Vec<String> {
        std::mem::take(&mut *self.escaped.lock().unwrap_or_else(|e| e.into_inner()))
    }

    /// Picks the best adapter (discrete, then integrated, then virtual, then CPU), unless
    /// the request or the environment names a backend or an adapter, and creates a device.
    pub fn new(request: &AdapterRequest) -> Result<Arc<GpuContext>, GpuError> {
        let env_backends = std::env::var("WGPU_BACKEND").ok();
        let backends_text = request.backends.clone().or(env_backends.clone());
        let backends = backends_text
            .as_deref()
            .map(wgpu::Backends::from_comma_list)
            .unwrap_or(wgpu::Backends::all());
        // Native APIs first; GL is only tried when they offer nothing (or when it is the only
        // backend asked for), since it ranks below them anyway and bringing up EGL is slow
        // and noisy on headless machines.
        let native = backends & !wgpu::Backends::GL;
        let (mut instance, mut adapters) = enumerate(native);
        if adapters.is_empty() && backends.contains(wgpu::Backends::GL) {
            (instance, adapters) = enumerate(wgpu::Backends::GL);
        }
        adapters.sort_by_key(|a| {
            let info = a.get_info();
            (type_rank(info.device_type), backend_rank(info.backend))
        });
        let candidates: Vec<AdapterSummary> =
            adapters.iter().map(|a| summary(&a.get_info())).collect();
        let filter = match &backends_text {
            Some(b) => format!(" for backends `{b}`"),
            None => String::new(),
        };
        if adapters.is_empty() {
            return Err(GpuError::NoAdapter { filter });
        }
        let wanted = request
            .name
            .clone()
            .or_else(|| std::env::var("WGPU_ADAPTER_NAME").ok());
        let (index, reason) = match &wanted {
            Some(name) => {
                let lower = name.to_lowercase();
                let index = candidates
                    .iter()
                    .position(|c| c.name.to_lowercase().contains(&lower))
                    .ok_or_else(|| GpuError::NoMatchingAdapter {
                        wanted: name.clone(),
                        found: candidates
                            .iter()
                            .map(|c| c.to_string())
                            .collect::<Vec<_>>()
                            .join("; "),
                    })?;
                (index, format!("its name matches `{name}`"))
            }
            None => (
                0,
                format!(
                    "best of {} adapter(s){filter}: discrete > integrated > virtual > CPU; GL only without a native API",
                    candidates.len()
                ),
            ),
        };
        let adapter = adapters.swap_remove(index);
        let chosen = candidates[index].clone();

        let timestamps = adapter.features().contains(wgpu::Features::TIMESTAMP_QUERY);
        let mut required_features = wgpu::Features::empty();
        if timestamps {
            required_features |= wgpu::Features::TIMESTAMP_QUERY;
        }
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("warpgraph"),
            required_features,
            required_limits: adapter.limits(),
            ..Default::default()
        }))
        .map_err(|e| GpuError::Device {
            adapter: chosen.name.clone(),
            message: e.to_string(),
        })?;
        // Errors are caught by error scopes around each evaluation; anything that escapes
        // them (or the device's loss) is logged and kept, and the next check of the
        // evaluation in progress returns it as its error, instead of aborting the process.
        let escaped: Arc<Mutex<Vec<String>>> = Arc::default();
        let sink = escaped.clone();
        device.on_uncaptured_error(Arc::new(move |error: wgpu::Error| {
            log::error!("GPU error outside an evaluation's scopes: {error}");
            sink.lock()
                .unwrap_or_else(|e| e.into_inner())
                .push(error.to_string());
        }));
        let sink = escaped.clone();
        device.set_device_lost_callback(move |reason, message| {
            if reason != wgpu::DeviceLostReason::Destroyed {
                log::error!("the GPU device was lost ({reason:?}): {message}");
                sink.lock()
                    .unwrap_or_else(|e| e.into_inner())
                    .push(format!("the GPU device was lost ({reason:?}): {message}"));
            }
        });
        Ok(Arc::new(GpuContext {
            instance,
            adapter,
            device,
            queue,
            chosen,
            reason,
            candidates,
            timestamps,
            escaped,
        }))
    }
}

/// Physical memory, from `/proc/meminfo` where there is one.
fn system_memory_bytes() -> Option<u64> {
    let text = warpgraph_files::read_text(
        std::path::Path::new("/proc/meminfo"),
        warpgraph_files::FileRole::Settings,
    )
    .ok()?;
    let line = text.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}
