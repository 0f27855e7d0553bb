//! Textures that wgpu does not fill with zeros before their first use.
//!
//! wgpu zero-fills every texture it makes before the first command that uses it, unless it
//! has seen the texture written, and a compute shader's storage write does not count. On a
//! CPU adapter that fill is a copy of a zero buffer on the queue thread while the shader
//! threads wait (lavapipe: 80 to 90 ms of a full `flow_warp` evaluation at 1600x1200, and
//! most of the process's page faults). A texture made by the backend itself and handed to
//! wgpu (`create_texture_from_hal`) is taken as already written, and is never filled.
//!
//! The standard kinds do not rely on the zeros: a texture the pool hands out again holds
//! what its last user left, and every pass reads only texels a pass wrote before it, which
//! the `nan` setting of [`crate::gpu::NewTextures`] lets the tests check. A kind of a user's
//! own is not checked so: unless its manifest declares `writes_before_reads`, it gets
//! textures that read as zeros (`pool::Contents::Zeros`), made by wgpu or cleared.

/// A new texture of `desc` (made with the pool's own descriptor,
/// [`crate::pool::texture_descriptor`]) whose contents are whatever its memory holds, made
/// by the device's backend and wrapped, so that wgpu never fills it; `None` where that is
/// not available (backends other than Vulkan and OpenGL, or the backend refused: the caller
/// then makes it through wgpu, which reports the error). Only the pool calls it, for nodes
/// that write before they read ([`crate::pool::Contents::Any`]).
pub fn create(
    adapter: &wgpu::Adapter,
    device: &wgpu::Device,
    desc: &crate::pool::TextureDesc,
    label: &str,
) -> Option<wgpu::Texture> {
    let descriptor = crate::pool::texture_descriptor(desc, label, false);
    // What the SAFETY argument below relies on: a plain 2D texture of one sample, of one
    // of the engine's storage formats, with exactly the pool's uses.
    debug_assert_eq!(
        descriptor.usage,
        wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::STORAGE_BINDING
            | wgpu::TextureUsages::COPY_SRC
            | wgpu::TextureUsages::COPY_DST
    );
    debug_assert!(
        warpgraph_graph::StorageFormat::ALL
            .iter()
            .any(|f| crate::pool::wgpu_format(*f) == descriptor.format)
    );
    debug_assert_eq!(descriptor.dimension, wgpu::TextureDimension::D2);
    debug_assert_eq!(descriptor.sample_count, 1);
    debug_assert!(descriptor.view_formats.is_empty());
    #[cfg(any(windows, all(unix, not(target_vendor = "apple"))))]
    {
        use wgpu::hal::api::{Gles, Vulkan};
        let uses = backend_uses(adapter, &descriptor);
        // SAFETY: relies on three things. (1) Each call makes the texture on this device's
        // own backend device, from the pool's descriptor alone (asserted above), with the
        // backend uses wgpu itself would ask for (`backend_uses` follows wgpu-core's
        // `map_texture_usage`), so wgpu's barriers match the texture. (2) It is wrapped as
        // uninitialised, wgpu's one remaining requirement being that the texture be
        // initialised, which it needs for its zeros alone. (3) Nothing reads its texels
        // before a pass writes them: the pool makes such textures only for standard kinds
        // (checked by the tests with `nan` textures) and kinds that declare
        // `writes_before_reads`; every other kind gets zeros.
        unsafe {
            wrap::<Vulkan>(device, &descriptor, uses)
                .or_else(|| wrap::<Gles>(device, &descriptor, uses))
        }
    }
    #[cfg(not(any(windows, all(unix, not(target_vendor = "apple")))))]
    {
        let _ = (adapter, device, descriptor);
        None
    }
}

/// The backend uses wgpu gives a texture of `descriptor` (`wgpu-core`'s
/// `map_texture_usage`): barriers between them are all it will record for the texture.
fn backend_uses(
    adapter: &wgpu::Adapter,
    descriptor: &wgpu::TextureDescriptor,
) -> wgpu::TextureUses {
    use wgpu::{TextureFormatFeatureFlags as Flags, TextureUsages as Usages, TextureUses as Uses};
    let usage = descriptor.usage;
    let flags = adapter.get_texture_format_features(descriptor.format).flags;
    let mut uses = Uses::empty();
    uses.set(Uses::COPY_SRC, usage.contains(Usages::COPY_SRC));
    uses.set(Uses::COPY_DST, usage.contains(Usages::COPY_DST));
    uses.set(Uses::RESOURCE, usage.contains(Usages::TEXTURE_BINDING));
    uses.set(
        Uses::COLOR_TARGET,
        usage.contains(Usages::RENDER_ATTACHMENT),
    );
    if usage.contains(Usages::STORAGE_BINDING) {
        uses.set(
            Uses::STORAGE_READ_ONLY,
            flags.contains(Flags::STORAGE_READ_ONLY),
        );
        uses.set(
            Uses::STORAGE_WRITE_ONLY,
            flags.contains(Flags::STORAGE_WRITE_ONLY),
        );
        uses.set(
            Uses::STORAGE_READ_WRITE,
            flags.contains(Flags::STORAGE_READ_WRITE),
        );
    }
    uses
}

/// Makes the texture on backend `A` and wraps it, if `device` runs on `A`.
///
/// # Safety
///
/// `uses` must be the uses wgpu gives a texture of `descriptor` on this device.
#[cfg(any(windows, all(unix, not(target_vendor = "apple"))))]
unsafe fn wrap<A: wgpu::hal::Api>(
    device: &wgpu::Device,
    descriptor: &wgpu::TextureDescriptor,
    uses: wgpu::TextureUses,
) -> Option<wgpu::Texture> {
    use wgpu::hal::Device as _;
    let backend_descriptor = wgpu::hal::TextureDescriptor {
        label: descriptor.label,
        size: descriptor.size,
        mip_level_count: descriptor.mip_level_count,
        sample_count: descriptor.sample_count,
        dimension: descriptor.dimension,
        format: descriptor.format,
        usage: uses,
        memory_flags: wgpu::hal::MemoryFlags::empty(),
        view_formats: descriptor.view_formats.to_vec(),
    };
    // SAFETY: the backend device is used for this one call and let go before wgpu is
    // called again.
    let texture = unsafe {
        let backend_device = device.as_hal::<A>()?;
        backend_device.create_texture(&backend_descriptor).ok()?
    };
    // SAFETY: made just above by this device's backend from `descriptor` (the caller's
    // contract for `uses`), and in no layout yet.
    Some(unsafe {
        device.create_texture_from_hal::<A>(texture, descriptor, wgpu::TextureUses::UNINITIALIZED)
    })
}
