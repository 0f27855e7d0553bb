//! The GPU: adapter choice (best available, overridable), device creation, and what was
//! chosen and why.

use std::fmt;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use warpgraph_graph::StorageFormat;

use crate::pool::wgpu_format;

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

/// Set once [`return_freed_memory_to_the_system`] has fixed the allocator's threshold.
static FREED_MEMORY_RETURNED: AtomicBool = AtomicBool::new(false);

/// On a CPU adapter every texture is a heap allocation of the driver's, and glibc's malloc
/// raises its threshold for giving a block a mapping of its own to the largest block freed
/// so far (up to 32 MiB): once the first texture of a size goes, later ones come from the
/// heap, whose freed space stays with the process. This fixes the threshold at 4 MiB, so
/// that each larger block is a mapping of its own, returned to the system when freed, and
/// devices created afterwards on a CPU adapter use small memory blocks
/// ([`device_descriptor`]). `run` at 1600x1200 peaked at 287 MB with both, 305 MB without
/// either, and higher with the small blocks alone (their freed space stayed in the heap). For
/// programs, not libraries: it sets the whole process's allocator (the Python package leaves
/// its host's alone). Does nothing on other C libraries.
pub fn return_freed_memory_to_the_system() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        // SAFETY: mallopt only changes a tunable of glibc's allocator, which it locks.
        let set = unsafe { libc::mallopt(libc::M_MMAP_THRESHOLD, 4 << 20) };
        FREED_MEMORY_RETURNED.store(set == 1, Ordering::Relaxed);
    }
}

/// Set (to anything), the environment variable makes [`GpuContext::new`] keep the shaders'
/// own bilinear interpolation, as [`AdapterRequest::shader_bilinear`] does: for comparing
/// the two paths from the command line.
pub const SHADER_BILINEAR_VARIABLE: &str = "WARPGRAPH_SHADER_BILINEAR";

/// What a texture holds when an engine's pool makes it, before a pass first writes it.
///
/// wgpu fills a new texture with zeros before its first use (a compute shader's write does
/// not count as one for it), which on llvmpipe is a copy on one thread while the shader
/// threads wait: 80 to 90 ms of a full `flow_warp` evaluation at 1600x1200. Nothing relies on
/// the zeros (a texture the pool hands out again holds what its last user left; the engine's
/// passes read only texels a pass wrote), so by default new textures are made by the
/// device's backend and handed to wgpu, which then leaves them as they are
/// ([`crate::unfilled`]; Vulkan and OpenGL). Elsewhere, or with `Zero`, wgpu fills them.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum NewTextures {
    /// Zeros, filled in by wgpu before the first use.
    Zero,
    /// Whatever the memory held, where the backend allows it ([`GpuContext::leaves_unfilled`];
    /// the default), else zeros.
    #[default]
    Undefined,
    /// NaN in every channel, and no texture handed out twice: a pass that reads a texel no
    /// pass wrote gives NaN. For tests, and for checking a node of one's own. Needs a device
    /// that renders to the format ([`GpuContext::can_render_to`]); others are zero-filled.
    Nan,
}

impl NewTextures {
    /// The names [`NEW_TEXTURES_VARIABLE`] takes, in the order of the variants.
    pub const NAMES: [&str; 3] = ["zero", "undefined", "nan"];

    /// The setting a name gives, if it is one of [`NewTextures::NAMES`] (any case).
    pub fn from_name(name: &str) -> Option<NewTextures> {
        match name.trim().to_ascii_lowercase().as_str() {
            "undefined" => Some(NewTextures::Undefined),
            "zero" => Some(NewTextures::Zero),
            "nan" => Some(NewTextures::Nan),
            _ => None,
        }
    }

    /// The setting of [`NEW_TEXTURES_VARIABLE`], if it is set (empty counts as unset).
    fn from_env() -> Result<Option<NewTextures>, GpuError> {
        let Some(value) = std::env::var_os(NEW_TEXTURES_VARIABLE).filter(|v| !v.is_empty()) else {
            return Ok(None);
        };
        let text = value.to_string_lossy();
        NewTextures::from_name(&text)
            .map(Some)
            .ok_or_else(|| GpuError::BadVariable {
                variable: NEW_TEXTURES_VARIABLE,
                value: text.into_owned(),
                expected: NewTextures::NAMES.join(", "),
            })
    }
}

/// What new textures hold ([`NewTextures`]): `zero`, `undefined` or `nan`. Overridden by
/// [`AdapterRequest::new_textures`].
pub const NEW_TEXTURES_VARIABLE: &str = "WARPGRAPH_NEW_TEXTURES";

/// Whether an error wgpu reported comes from a window's surface (configuring it, taking or
/// presenting its frame): wgpu names the call it failed in, `In Surface::configure`.
pub fn is_surface_error(text: &str) -> bool {
    text.contains("In Surface::") || text.contains("In SurfaceTexture::")
}

/// What the user asked for, beside the environment (`WGPU_BACKEND`, `WGPU_ADAPTER_NAME`).
/// Flags win over the environment.
#[derive(Clone, Debug, Default)]
pub struct AdapterRequest {
    /// Comma-separated backends: `vulkan`, `gl`, `metal`, `dx12`.
    pub backends: Option<String>,
    /// A case-insensitive part of the adapter's name.
    pub name: Option<String>,
    /// What the node library needs of a device; adapters that cannot give it are skipped.
    pub needs: LibraryNeeds,
    /// Interpolate in the shaders even where the device's filtering would do (to compare
    /// the two; [`GpuContext::hardware_bilinear`]).
    pub shader_bilinear: bool,
    /// What new textures hold; `None`: [`NEW_TEXTURES_VARIABLE`], else
    /// [`NewTextures::Undefined`].
    pub new_textures: Option<NewTextures>,
}

/// What the node library needs of a device beyond compute shaders and float storage
/// textures: the most bindings of each kind any one pass declares.
/// [`crate::NodeLibrary::needs`] computes it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LibraryNeeds {
    /// The most storage textures (written) one pass binds.
    pub storage_textures: u32,
    /// The most sampled textures (read) one pass binds.
    pub sampled_textures: u32,
    /// The most uniform buffers (parameters and pass info) one pass binds.
    pub uniform_buffers: u32,
    /// The most invocations of one workgroup (x * y * z) any pass declares.
    pub workgroup_invocations: u32,
    /// The largest of each dimension of the workgroup sizes.
    pub workgroup_size: [u32; 3],
}

/// The backend names `--backend` and `WGPU_BACKEND` take.
pub const BACKEND_NAMES: [&str; 6] = ["vulkan", "gl", "metal", "dx12", "webgpu", "primary"];

/// The names of a comma-separated backend list that are no backend (wgpu would only warn
/// and then find no adapter).
pub fn unknown_backends(list: &str) -> Vec<&str> {
    list.split(',')
        .map(str::trim)
        .filter(|b| !BACKEND_NAMES.contains(&b.to_ascii_lowercase().as_str()))
        .collect()
}

/// One adapter that was found.
#[derive(Clone, Debug)]
pub struct AdapterSummary {
    /// The adapter's name, as its driver reports it.
    pub name: String,
    /// The API wgpu reaches it through.
    pub backend: wgpu::Backend,
    /// Discrete, integrated, virtual, CPU or other.
    pub device_type: wgpu::DeviceType,
    /// The driver's name and details, space-separated; empty where the driver gives none.
    pub driver: String,
    /// Why the library cannot run on it, if it cannot.
    pub unusable: Option<String>,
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

/// Why no GPU device could be had.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// No adapter was found at all (for the backends asked for, if any).
    #[error(
        "no GPU adapter found{filter}.\n  On Linux without a GPU, install Mesa's software drivers: \
         `apt-get install mesa-vulkan-drivers` (Vulkan, lavapipe) or `libegl-mesa0 libgl1-mesa-dri` (OpenGL, llvmpipe).\n  \
         Otherwise install your GPU vendor's Vulkan driver."
    )]
    NoAdapter {
        /// The backends asked for (in the request or `WGPU_BACKEND`), as a phrase for the
        /// message; empty when none were named.
        filter: String,
    },
    /// No adapter found has the name asked for (in the request or `WGPU_ADAPTER_NAME`) in
    /// its own.
    #[error("no adapter matches the name `{wanted}`; found: {found}")]
    NoMatchingAdapter {
        /// The name asked for.
        wanted: String,
        /// Every adapter found, described, separated by `; `.
        found: String,
    },
    /// Adapters were found, but none can run the node library.
    #[error("no adapter found{filter} can run warpgraph's node library:\n{reasons}")]
    NoUsableAdapter {
        /// The backends asked for, as in [`GpuError::NoAdapter`].
        filter: String,
        /// One indented line per adapter, with why it cannot.
        reasons: String,
    },
    /// The adapter asked for by name, or the one a window was created on, cannot run the
    /// node library.
    #[error("the adapter {adapter} cannot run warpgraph's node library: {reason}")]
    Unusable {
        /// The adapter, described (name, backend, type, driver).
        adapter: String,
        /// Why it cannot.
        reason: String,
    },
    /// An environment variable of ours has a value it does not take.
    #[error("{variable}={value:?} is not a value it takes; it takes: {expected}")]
    BadVariable {
        /// The variable.
        variable: &'static str,
        /// Its value.
        value: String,
        /// The values it takes, separated by `, `.
        expected: String,
    },
    /// The chosen adapter refused to create a device.
    #[error("the adapter `{adapter}` refused to create a device: {message}")]
    Device {
        /// The adapter's name.
        adapter: String,
        /// The error wgpu reported.
        message: String,
    },
}

/// The texture format each storage format of the library is kept in on one device: itself
/// where the device can write it from a compute shader, else the narrowest wider format it
/// can (on OpenGL, `rg32float` is kept as `rgba32float`). Shaders are given the stored
/// format ([`crate::shader::with_stored_formats`]); reads ignore it, since `textureLoad`
/// always returns four channels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StoredFormats {
    stored: [StorageFormat; 3],
}

impl Default for StoredFormats {
    /// Every format as itself.
    fn default() -> Self {
        StoredFormats {
            stored: StorageFormat::ALL,
        }
    }
}

/// Where `format` is in [`StorageFormat::ALL`], the order of the per-format tables here.
fn format_index(format: StorageFormat) -> usize {
    StorageFormat::ALL
        .iter()
        .position(|f| *f == format)
        .expect("ALL lists every format")
}

impl StoredFormats {
    /// What `format` is kept in.
    pub fn stored(&self, format: StorageFormat) -> StorageFormat {
        self.stored[format_index(format)]
    }

    /// The formats kept in another one: (declared, stored).
    pub fn substitutions(&self) -> Vec<(StorageFormat, StorageFormat)> {
        StorageFormat::ALL
            .iter()
            .map(|f| (*f, self.stored(*f)))
            .filter(|(a, b)| a != b)
            .collect()
    }

    /// The table for `adapter`, or why some format has no storage it can write.
    fn for_adapter(adapter: &wgpu::Adapter) -> Result<StoredFormats, String> {
        let writable = |format: StorageFormat| {
            let features = adapter.get_texture_format_features(wgpu_format(format));
            features.allowed_usages.contains(
                wgpu::TextureUsages::TEXTURE_BINDING
                    | wgpu::TextureUsages::STORAGE_BINDING
                    | wgpu::TextureUsages::COPY_SRC
                    | wgpu::TextureUsages::COPY_DST,
            ) && features
                .flags
                .contains(wgpu::TextureFormatFeatureFlags::STORAGE_WRITE_ONLY)
        };
        let mut stored = StorageFormat::ALL;
        for (slot, format) in stored.iter_mut().zip(StorageFormat::ALL) {
            *slot = StorageFormat::ALL
                .into_iter()
                .filter(|wider| wider.channels() >= format.channels())
                .find(|wider| writable(*wider))
                .ok_or_else(|| {
                    format!(
                        "compute shaders cannot write {} textures, nor any wider float format",
                        format.wgsl_name()
                    )
                })?;
        }
        Ok(StoredFormats { stored })
    }
}

/// The device warpgraph asks of `adapter`: all its limits, its timestamp queries, its
/// pipeline cache, its clearing of textures and its filtering of 32-bit floats where it has
/// them
/// ([`GpuContext::hardware_bilinear`]), and its own format features where it can say them
/// (the stored formats are chosen from those, [`StoredFormats`]; downlevel backends such as
/// OpenGL follow them anyway).
pub fn device_descriptor(adapter: &wgpu::Adapter) -> wgpu::DeviceDescriptor<'static> {
    let wanted = wgpu::Features::TIMESTAMP_QUERY
        | wgpu::Features::TEXTURE_ADAPTER_SPECIFIC_FORMAT_FEATURES
        | wgpu::Features::PIPELINE_CACHE
        | wgpu::Features::FLOAT32_FILTERABLE
        | wgpu::Features::CLEAR_TEXTURE;
    wgpu::DeviceDescriptor {
        label: Some("warpgraph"),
        required_features: adapter.features() & wanted,
        required_limits: adapter.limits(),
        memory_hints: memory_hints(adapter),
        ..Default::default()
    }
}

/// Smaller device-memory blocks than wgpu's default, which at 1600x1200 held 120 MB more
/// (flow_warp's bench). On a CPU adapter whose process returns freed blocks to the system
/// ([`return_freed_memory_to_the_system`]), small blocks, a texture larger than one getting
/// a block of its own that goes back when the texture does: `run` at 1600x1200 peaked 18 MB
/// higher with wgpu's `MemoryUsage` blocks, which grow to 64 MiB.
fn memory_hints(adapter: &wgpu::Adapter) -> wgpu::MemoryHints {
    if is_cpu(adapter) && FREED_MEMORY_RETURNED.load(Ordering::Relaxed) {
        wgpu::MemoryHints::Manual {
            suballocated_device_memory_block_size: (4 << 20)..(8 << 20),
        }
    } else {
        wgpu::MemoryHints::MemoryUsage
    }
}

/// Whether `adapter` is the CPU itself (llvmpipe, lavapipe, WARP).
fn is_cpu(adapter: &wgpu::Adapter) -> bool {
    adapter.get_info().device_type == wgpu::DeviceType::Cpu
}

/// Why the library cannot run on `adapter`, if it cannot.
fn unusable_reason(adapter: &wgpu::Adapter, needs: &LibraryNeeds) -> Option<String> {
    let downlevel = adapter.get_downlevel_capabilities();
    if !downlevel
        .flags
        .contains(wgpu::DownlevelFlags::COMPUTE_SHADERS)
    {
        return Some("it has no compute shaders".into());
    }
    if let Err(reason) = StoredFormats::for_adapter(adapter) {
        return Some(reason);
    }
    let limits = adapter.limits();
    let short = [
        (
            "storage textures per shader stage",
            needs.storage_textures,
            limits.max_storage_textures_per_shader_stage,
        ),
        (
            "sampled textures per shader stage",
            needs.sampled_textures,
            limits.max_sampled_textures_per_shader_stage,
        ),
        (
            "uniform buffers per shader stage",
            needs.uniform_buffers,
            limits.max_uniform_buffers_per_shader_stage,
        ),
        (
            "invocations per workgroup",
            needs.workgroup_invocations,
            limits.max_compute_invocations_per_workgroup,
        ),
        (
            "workgroup width",
            needs.workgroup_size[0],
            limits.max_compute_workgroup_size_x,
        ),
        (
            "workgroup height",
            needs.workgroup_size[1],
            limits.max_compute_workgroup_size_y,
        ),
        (
            "workgroup depth",
            needs.workgroup_size[2],
            limits.max_compute_workgroup_size_z,
        ),
    ];
    let missing: Vec<String> = short
        .iter()
        .filter(|(_, needed, offered)| needed > offered)
        .map(|(what, needed, offered)| {
            format!("a pass of the library needs {needed} {what}, the adapter offers {offered}")
        })
        .collect();
    (!missing.is_empty()).then(|| missing.join("; "))
}

/// The device every part of warpgraph shares.
pub struct GpuContext {
    /// The wgpu instance that found the adapter.
    pub instance: wgpu::Instance,
    /// The adapter chosen.
    pub adapter: wgpu::Adapter,
    /// The device created on it, shared by every engine.
    pub device: wgpu::Device,
    /// The device's queue; submit through [`GpuContext::submit`].
    pub queue: wgpu::Queue,
    /// The chosen adapter, described.
    pub chosen: AdapterSummary,
    /// Why this adapter was chosen.
    pub reason: String,
    /// Every adapter that was considered, best first, with why an unusable one was skipped.
    pub candidates: Vec<AdapterSummary>,
    /// Whether per-pass GPU timestamps are available.
    pub timestamps: bool,
    /// What each storage format is kept in on this device.
    pub formats: StoredFormats,
    /// Whether pyramid levels are written into textures of their own and copied into the
    /// chain. OpenGL keeps one range of readable levels per texture object (its base and
    /// max level), set by the binding that reads level L-1, and a store into level L
    /// outside that range is dropped; other backends write the level in place.
    pub mip_chains_by_copy: bool,
    /// Whether shaders must read texture levels through a counter that is the same for
    /// every pixel (`shaders/lib/scale_space.wgsl`): Mesa's llvmpipe through OpenGL reads
    /// zeros where the level varies between neighbouring pixels. Set for OpenGL, where that
    /// was seen; the direct read is faster elsewhere.
    pub uniform_level_reads: bool,
    /// Whether shaders read bilinearly through the device's own filtering
    /// (`shaders/lib/sampling.wgsl`): where it filters 32-bit floats as exactly as the
    /// shaders would (llvmpipe does, most GPUs use 8-bit weights), measured when the context
    /// is made ([`crate::filtering`]), unless [`AdapterRequest::shader_bilinear`] asks for
    /// the shaders' own interpolation.
    pub hardware_bilinear: bool,
    /// What `bilinear_sampler` is bound to: linear where `hardware_bilinear`, nearest (and
    /// unused) elsewhere.
    pub bilinear_sampler: wgpu::Sampler,
    /// What new textures hold, as asked: [`GpuContext::new_texture_contents`] says what they
    /// do hold on this device.
    pub new_textures: NewTextures,
    /// Whether the backend makes textures that wgpu does not zero-fill ([`crate::unfilled`]).
    leaves_unfilled: bool,
    /// Whether the device can render to each stored format, in the order of
    /// [`StorageFormat::ALL`].
    renderable: [bool; 3],
    /// GPU errors that escaped every error scope, and the device's loss, as they happened;
    /// [`GpuContext::take_escaped_errors`] hands them to the evaluation that raised them.
    escaped: Arc<Mutex<Vec<String>>>,
    /// Held while submitting or polling: a submission also polls, and wgpu-core asserts on
    /// its submission counters when two threads poll one device at once and one of them
    /// retires the submissions the other is waiting for.
    polling: Mutex<()>,
}

impl fmt::Debug for GpuContext {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("GpuContext")
            .field("chosen", &self.chosen)
            .field("timestamps", &self.timestamps)
            .field("formats", &self.formats)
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

fn new_instance(backends: wgpu::Backends) -> wgpu::Instance {
    let mut descriptor = wgpu::InstanceDescriptor::new_without_display_handle();
    descriptor.backends = backends;
    // wgpu-core validates every call regardless; backend validation layers only on request.
    descriptor.flags = wgpu::InstanceFlags::empty().with_env();
    descriptor.backend_options = wgpu::BackendOptions::from_env_or_default();
    wgpu::Instance::new(descriptor)
}

/// The adapters of `backends`, each with the instance that found it.
fn enumerate(backends: wgpu::Backends) -> Vec<(wgpu::Instance, wgpu::Adapter)> {
    if backends.is_empty() {
        return Vec::new();
    }
    let instance = new_instance(backends);
    pollster::block_on(instance.enumerate_adapters(backends))
        .into_iter()
        .map(|adapter| (instance.clone(), adapter))
        .collect()
}

fn summary(info: &wgpu::AdapterInfo, unusable: Option<String>) -> AdapterSummary {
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
        unusable,
    }
}

impl GpuContext {
    /// Whether the device can render to textures of `format` (stored format), which lets
    /// the pool fill a new texture with NaN ([`NewTextures::Nan`]).
    pub fn can_render_to(&self, format: StorageFormat) -> bool {
        self.renderable[format_index(format)]
    }

    /// Whether new textures can be left as their memory holds them
    /// ([`NewTextures::Undefined`]): made by the backend, which wgpu does not zero-fill.
    pub fn leaves_unfilled(&self) -> bool {
        self.leaves_unfilled
    }

    /// Whether commands can clear a texture to zeros (`CLEAR_TEXTURE`): a texture reused for
    /// a node that needs zeros is cleared then, else made anew.
    pub fn clears_textures(&self) -> bool {
        self.device
            .features()
            .contains(wgpu::Features::CLEAR_TEXTURE)
    }

    /// What a new texture of `format` holds before a pass writes it: the setting, where the
    /// device allows it, else zeros.
    pub fn new_texture_contents(&self, format: StorageFormat) -> NewTextures {
        match self.new_textures {
            NewTextures::Undefined if self.leaves_unfilled => NewTextures::Undefined,
            NewTextures::Nan if self.can_render_to(format) => NewTextures::Nan,
            _ => NewTextures::Zero,
        }
    }

    /// Whether the adapter is the CPU itself (llvmpipe, lavapipe, WARP): its textures are
    /// this process's memory and its work runs on the cores that record it.
    pub fn runs_on_host(&self) -> bool {
        is_cpu(&self.adapter)
    }

    /// The GPU memory an engine on this device may use, where it can be known: a CPU
    /// adapter (llvmpipe, WARP) takes its textures from system memory, so it gets half of
    /// it. Other adapters do not say how much they have; their out-of-memory errors are
    /// caught and reported instead.
    pub fn memory_budget(&self) -> Option<u64> {
        if self.runs_on_host() {
            return system_memory_bytes().map(|b| b / 2);
        }
        None
    }

    /// Submits `commands`, one thread at a time with [`GpuContext::wait`].
    pub fn submit(&self, commands: wgpu::CommandBuffer) -> wgpu::SubmissionIndex {
        let _one_at_a_time = self.polling.lock().unwrap_or_else(|e| e.into_inner());
        self.queue.submit([commands])
    }

    /// Waits up to `timeout` for `submission` (all work, for `None`), one thread at a time.
    pub fn wait(
        &self,
        submission: Option<wgpu::SubmissionIndex>,
        timeout: std::time::Duration,
    ) -> Result<wgpu::PollStatus, wgpu::PollError> {
        let _one_at_a_time = self.polling.lock().unwrap_or_else(|e| e.into_inner());
        self.device.poll(wgpu::PollType::Wait {
            submission_index: submission,
            timeout: Some(timeout),
        })
    }

    /// GPU errors raised outside any error scope (and the device's loss) since the last
    /// call.
    pub fn take_escaped_errors(&self) -> Vec<String> {
        std::mem::take(&mut *self.escaped.lock().unwrap_or_else(|e| e.into_inner()))
    }

    /// Picks the best adapter that can run the library (discrete, then integrated, then
    /// virtual, then CPU; native APIs before OpenGL), unless the request or the environment
    /// names a backend or an adapter, and creates a device.
    pub fn new(request: &AdapterRequest) -> Result<Arc<GpuContext>, GpuError> {
        let env_backends = std::env::var("WGPU_BACKEND").ok();
        let backends_text = request.backends.clone().or(env_backends.clone());
        let backends = backends_text
            .as_deref()
            .map(wgpu::Backends::from_comma_list)
            .unwrap_or(wgpu::Backends::all());
        let usable = |adapters: &[(wgpu::Instance, wgpu::Adapter)]| {
            adapters
                .iter()
                .any(|(_, a)| unusable_reason(a, &request.needs).is_none())
        };
        // Native APIs first; GL is only brought up when they offer nothing usable (or when
        // it is the only backend asked for), since it ranks below them anyway and bringing
        // up EGL is slow and noisy on headless machines.
        let mut adapters = enumerate(backends & !wgpu::Backends::GL);
        if !usable(&adapters) && backends.contains(wgpu::Backends::GL) {
            adapters.extend(enumerate(wgpu::Backends::GL));
        }
        adapters.sort_by_key(|(_, a)| {
            let info = a.get_info();
            (type_rank(info.device_type), backend_rank(info.backend))
        });
        let candidates: Vec<AdapterSummary> = adapters
            .iter()
            .map(|(_, a)| summary(&a.get_info(), unusable_reason(a, &request.needs)))
            .collect();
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
                if let Some(reason) = &candidates[index].unusable {
                    return Err(GpuError::Unusable {
                        adapter: candidates[index].to_string(),
                        reason: reason.clone(),
                    });
                }
                (index, format!("its name matches `{name}`"))
            }
            None => {
                let index = candidates
                    .iter()
                    .position(|c| c.unusable.is_none())
                    .ok_or_else(|| GpuError::NoUsableAdapter {
                        filter: filter.clone(),
                        reasons: candidates
                            .iter()
                            .map(|c| {
                                format!("  {c}: {}", c.unusable.as_deref().unwrap_or_default())
                            })
                            .collect::<Vec<_>>()
                            .join("\n"),
                    })?;
                let skipped = candidates[..index].len();
                (
                    index,
                    format!(
                        "best of {} adapter(s){filter}: discrete > integrated > virtual > CPU; \
                         GL only without a usable native API{}",
                        candidates.len(),
                        if skipped > 0 {
                            format!("; {skipped} better one(s) skipped as unusable")
                        } else {
                            String::new()
                        }
                    ),
                )
            }
        };
        let (instance, adapter) = adapters.swap_remove(index);
        let chosen = candidates[index].clone();
        let formats = StoredFormats::for_adapter(&adapter).expect("checked as usable");

        let new_textures = match request.new_textures {
            Some(setting) => setting,
            None => NewTextures::from_env()?.unwrap_or_default(),
        };
        let (device, queue) = pollster::block_on(
            adapter.request_device(&device_descriptor(&adapter)),
        )
        .map_err(|e| GpuError::Device {
            adapter: chosen.name.clone(),
            message: e.to_string(),
        })?;
        Ok(Self::assemble(
            instance,
            adapter,
            device,
            queue,
            chosen,
            reason,
            candidates,
            formats,
            request.shader_bilinear || std::env::var_os(SHADER_BILINEAR_VARIABLE).is_some(),
            new_textures,
        ))
    }

    /// A context on a device someone else created from `adapter` with
    /// [`device_descriptor`]: the editor's window on OpenGL, whose instance must know the
    /// window's display.
    pub fn from_existing(
        instance: wgpu::Instance,
        adapter: wgpu::Adapter,
        device: wgpu::Device,
        queue: wgpu::Queue,
        needs: &LibraryNeeds,
    ) -> Result<Arc<GpuContext>, GpuError> {
        let chosen = summary(&adapter.get_info(), None);
        if let Some(reason) = unusable_reason(&adapter, needs) {
            return Err(GpuError::Unusable {
                adapter: chosen.to_string(),
                reason,
            });
        }
        let formats = StoredFormats::for_adapter(&adapter).expect("checked as usable");
        let reason = "the adapter the window was created on".to_string();
        let new_textures = NewTextures::from_env()?.unwrap_or_default();
        Ok(Self::assemble(
            instance,
            adapter,
            device,
            queue,
            chosen.clone(),
            reason,
            vec![chosen],
            formats,
            false,
            new_textures,
        ))
    }

    #[allow(clippy::too_many_arguments)]
    fn assemble(
        instance: wgpu::Instance,
        adapter: wgpu::Adapter,
        device: wgpu::Device,
        queue: wgpu::Queue,
        chosen: AdapterSummary,
        reason: String,
        candidates: Vec<AdapterSummary>,
        formats: StoredFormats,
        shader_bilinear: bool,
        new_textures: NewTextures,
    ) -> Arc<GpuContext> {
        let timestamps = device.features().contains(wgpu::Features::TIMESTAMP_QUERY);
        let hardware_bilinear =
            !shader_bilinear && crate::filtering::filters_floats_exactly(&device, &queue);
        let bilinear_sampler = device.create_sampler(&if hardware_bilinear {
            crate::filtering::linear_clamp_sampler()
        } else {
            wgpu::SamplerDescriptor {
                label: Some("bilinear (unused: shaders interpolate)"),
                ..Default::default()
            }
        });
        // Errors are caught by error scopes around each evaluation; anything that escapes
        // them (or the device's loss) is logged and kept, and the next check of the
        // evaluation in progress returns it as its error, instead of aborting the process.
        let escaped: Arc<Mutex<Vec<String>>> = Arc::default();
        let sink = escaped.clone();
        device.on_uncaptured_error(Arc::new(move |error: wgpu::Error| {
            let text = error.to_string();
            if is_surface_error(&text) {
                // The editor's window draws on the same device, outside any scope of ours:
                // its surface's troubles (a reconfiguration that found the GPU busy) are
                // the window's, redrawn at the next frame, not the evaluation's.
                tracing::warn!("GPU error of the window's surface: {text}");
                return;
            }
            tracing::error!("GPU error outside an evaluation's scopes: {text}");
            sink.lock().unwrap_or_else(|e| e.into_inner()).push(text);
        }));
        let sink = escaped.clone();
        device.set_device_lost_callback(move |reason, message| {
            if reason != wgpu::DeviceLostReason::Destroyed {
                tracing::error!("the GPU device was lost ({reason:?}): {message}");
                sink.lock()
                    .unwrap_or_else(|e| e.into_inner())
                    .push(format!("the GPU device was lost ({reason:?}): {message}"));
            }
        });
        let mip_chains_by_copy = chosen.backend == wgpu::Backend::Gl;
        let renderable = StorageFormat::ALL.map(|format| {
            adapter
                .get_texture_format_features(wgpu_format(format))
                .allowed_usages
                .contains(wgpu::TextureUsages::RENDER_ATTACHMENT)
        });
        let leaves_unfilled = crate::unfilled::create(
            &adapter,
            &device,
            &crate::pool::TextureDesc {
                width: 1,
                height: 1,
                format: StorageFormat::R32Float,
                levels: 1,
            },
            "probe: a texture wgpu does not fill",
        )
        .is_some();
        Arc::new(GpuContext {
            new_textures,
            leaves_unfilled,
            renderable,
            mip_chains_by_copy,
            uniform_level_reads: mip_chains_by_copy,
            hardware_bilinear,
            bilinear_sampler,
            instance,
            adapter,
            device,
            queue,
            chosen,
            reason,
            candidates,
            timestamps,
            formats,
            escaped,
            polling: Mutex::new(()),
        })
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

#[cfg(test)]
mod tests {
    #[test]
    fn a_surface_error_is_the_windows_not_the_evaluations() {
        // As the usability test's editor reported it, from wgpu's own formatting.
        let reported = "Validation Error\n\nCaused by:\n  In Surface::configure\n    Failed to wait for GPU to come idle before reconfiguring the Surface\n";
        assert!(super::is_surface_error(reported));
        let evaluation = "Validation Error\n\nCaused by:\n  In Queue::submit\n    Texture with 'blur' label has been destroyed\n";
        assert!(!super::is_surface_error(evaluation));
    }
}
