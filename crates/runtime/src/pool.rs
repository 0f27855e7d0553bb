//! GPU textures: one wrapper holding the views every binding needs, and a pool that hands
//! out reference-counted textures and takes them back for reuse.

use std::collections::HashMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use warpgraph_graph::StorageFormat;

/// Size, format and mip levels: what makes two textures interchangeable.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct TextureDesc {
    pub width: u32,
    pub height: u32,
    pub format: StorageFormat,
    pub levels: u32,
}

impl TextureDesc {
    /// The size of mip level `level`.
    pub fn level_size(&self, level: u32) -> (u32, u32) {
        ((self.width >> level).max(1), (self.height >> level).max(1))
    }

    pub fn bytes(&self) -> u64 {
        let texel = self.format.channels() as u64 * 4;
        (0..self.levels)
            .map(|l| {
                let (w, h) = self.level_size(l);
                w as u64 * h as u64 * texel
            })
            .sum()
    }
}

/// The number of levels of a full mip chain down to 1x1.
pub fn full_chain_levels(width: u32, height: u32) -> u32 {
    32 - width.max(height).max(1).leading_zeros()
}

pub fn wgpu_format(format: StorageFormat) -> wgpu::TextureFormat {
    match format {
        StorageFormat::R32Float => wgpu::TextureFormat::R32Float,
        StorageFormat::Rg32Float => wgpu::TextureFormat::Rg32Float,
        StorageFormat::Rgba32Float => wgpu::TextureFormat::Rgba32Float,
    }
}

static NEXT_TEXTURE_ID: AtomicU64 = AtomicU64::new(1);

/// A texture with a view of all its levels (for reading pyramids) and one view per level
/// (for writing, and for reading a single level while building a pyramid).
#[derive(Debug)]
pub struct GpuTexture {
    pub id: u64,
    pub desc: TextureDesc,
    pub texture: wgpu::Texture,
    pub all_levels: wgpu::TextureView,
    pub level_views: Vec<wgpu::TextureView>,
}

impl GpuTexture {
    pub fn new(device: &wgpu::Device, desc: TextureDesc, label: &str) -> GpuTexture {
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d {
                width: desc.width,
                height: desc.height,
                depth_or_array_layers: 1,
            },
            mip_level_count: desc.levels,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu_format(desc.format),
            usage: wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::STORAGE_BINDING
                | wgpu::TextureUsages::COPY_SRC
                | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        let all_levels = texture.create_view(&wgpu::TextureViewDescriptor {
            label: Some(label),
            ..Default::default()
        });
        let level_views = (0..desc.levels)
            .map(|level| {
                texture.create_view(&wgpu::TextureViewDescriptor {
                    label: Some(label),
                    base_mip_level: level,
                    mip_level_count: Some(1),
                    ..Default::default()
                })
            })
            .collect();
        GpuTexture {
            id: NEXT_TEXTURE_ID.fetch_add(1, Ordering::Relaxed),
            desc,
            texture,
            all_levels,
            level_views,
        }
    }
}

/// Free textures by description. Textures in use are owned by their users (node outputs,
/// bind groups); the pool only holds the ones handed back.
#[derive(Debug, Default)]
pub struct TexturePool {
    free: HashMap<TextureDesc, Vec<Arc<GpuTexture>>>,
    created: u64,
    reused: u64,
}

/// Counters of a pool, for reports and tests.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PoolStats {
    pub created: u64,
    pub reused: u64,
    pub free: usize,
    pub free_bytes: u64,
}

impl TexturePool {
    /// A texture of `desc`: a free one if there is one, else a new one.
    pub fn acquire(
        &mut self,
        device: &wgpu::Device,
        desc: TextureDesc,
        label: &str,
    ) -> Arc<GpuTexture> {
        if let Some(tex) = self.free.get_mut(&desc).and_then(Vec::pop) {
            self.reused += 1;
            return tex;
        }
        self.created += 1;
        Arc::new(GpuTexture::new(device, desc, label))
    }

    /// Hands a texture back for reuse by a later acquire.
    pub fn release(&mut self, texture: Arc<GpuTexture>) {
        self.free.entry(texture.desc).or_default().push(texture);
    }

    /// Drops every free texture.
    pub fn trim(&mut self) {
        self.free.clear();
    }

    pub fn stats(&self) -> PoolStats {
        PoolStats {
            created: self.created,
            reused: self.reused,
            free: self.free.values().map(Vec::len).sum(),
            free_bytes: self.free.values().flatten().map(|t| t.desc.bytes()).sum(),
        }
    }
}
