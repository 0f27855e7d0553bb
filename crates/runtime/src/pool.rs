//! GPU textures: one wrapper holding the views every binding needs, and a pool that hands
//! out reference-counted textures, takes them back for reuse, and keeps what it holds
//! within a budget.

use std::collections::HashMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use warpgraph_graph::StorageFormat;

use crate::gpu::{GpuContext, NewTextures};

/// Size, format and mip levels: what makes two textures interchangeable.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct TextureDesc {
    /// Width of level 0, in pixels.
    pub width: u32,
    /// Height of level 0, in pixels.
    pub height: u32,
    /// The format the texture is stored in on this device
    /// ([`crate::gpu::StoredFormats`]), which may be wider than the port's type.
    pub format: StorageFormat,
    /// The number of mip levels, at least 1.
    pub levels: u32,
}

impl TextureDesc {
    /// The size of mip level `level`.
    pub fn level_size(&self, level: u32) -> (u32, u32) {
        ((self.width >> level).max(1), (self.height >> level).max(1))
    }

    /// The bytes its texels take, every level counted (4 bytes a channel).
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

/// The wgpu texture format of a storage format.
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
    /// A number no other texture of this process has (counted from 1), for caches keyed by
    /// texture.
    pub id: u64,
    /// Its size, format and levels.
    pub desc: TextureDesc,
    /// The texture itself.
    pub texture: wgpu::Texture,
    /// A view of every level.
    pub all_levels: wgpu::TextureView,
    /// One view per level, level 0 first.
    pub level_views: Vec<wgpu::TextureView>,
    /// Made by the backend and wrapped ([`crate::unfilled`]): wgpu cannot clear it.
    pub unfilled: bool,
    /// The pool's count of the bytes its textures hold, decreased when this one goes.
    accounting: Option<Arc<AtomicU64>>,
}

/// The wgpu description of a texture of `desc`: usable for sampling, storage writes and
/// copies both ways, and with `attachable` as a render target (for [`fill_with_nan`]);
/// `label` names it in GPU debuggers and errors.
pub fn texture_descriptor<'a>(
    desc: &TextureDesc,
    label: &'a str,
    attachable: bool,
) -> wgpu::TextureDescriptor<'a> {
    let render = if attachable {
        wgpu::TextureUsages::RENDER_ATTACHMENT
    } else {
        wgpu::TextureUsages::empty()
    };
    wgpu::TextureDescriptor {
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
            | wgpu::TextureUsages::COPY_DST
            | render,
        view_formats: &[],
    }
}

impl GpuTexture {
    /// A new texture of `desc` outside any pool (see [`texture_descriptor`]), holding
    /// `contents` until a pass writes it: as [`GpuContext::new_texture_contents`] says,
    /// which this does not check (`Undefined` falls back to zeros where the backend refuses
    /// it). `label` names it in GPU debuggers and errors.
    pub fn new(
        gpu: &GpuContext,
        desc: TextureDesc,
        label: &str,
        contents: NewTextures,
    ) -> GpuTexture {
        let descriptor = texture_descriptor(&desc, label, contents == NewTextures::Nan);
        let unfilled = match contents {
            NewTextures::Undefined => {
                crate::unfilled::create(&gpu.adapter, &gpu.device, &desc, label)
            }
            _ => None,
        };
        let unfilled_made = unfilled.is_some();
        let texture = unfilled.unwrap_or_else(|| gpu.device.create_texture(&descriptor));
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
        let texture = GpuTexture {
            id: NEXT_TEXTURE_ID.fetch_add(1, Ordering::Relaxed),
            desc,
            texture,
            all_levels,
            level_views,
            unfilled: unfilled_made,
            accounting: None,
        };
        if contents == NewTextures::Nan {
            fill_with_nan(gpu, &texture);
        }
        texture
    }
}

/// Fills a texture just made (render-attachable), which nothing has used yet, with NaN: one
/// render pass per level that clears and stores, submitted at once, ahead of any work that
/// uses the texture. wgpu takes a texture a render pass stores into as written, and so does
/// not zero-fill it.
fn fill_with_nan(gpu: &GpuContext, texture: &GpuTexture) {
    let mut encoder = gpu
        .device
        .create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("NaN in new textures"),
        });
    for view in &texture.level_views {
        // Begun and ended: the clear and store are all it does.
        encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("NaN"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color {
                        r: f64::NAN,
                        g: f64::NAN,
                        b: f64::NAN,
                        a: f64::NAN,
                    }),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
    }
    gpu.submit(encoder.finish());
}

impl Drop for GpuTexture {
    fn drop(&mut self) {
        if let Some(counter) = &self.accounting {
            counter.fetch_sub(self.desc.bytes(), Ordering::Relaxed);
        }
    }
}

/// Free bytes the pool may keep however little is in use.
pub const MIN_FREE_BYTES: u64 = 32 << 20;

/// How much the pool may hold.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PoolBudget {
    /// The most bytes of free textures kept for reuse; beyond it the least recently used
    /// are dropped. The pool also never keeps more free bytes than are in use (or
    /// [`MIN_FREE_BYTES`], if more), so it at most doubles what an evaluation needs.
    pub free_bytes: u64,
    /// A free texture unused for this many evaluations is dropped.
    pub idle_evaluations: u64,
    /// The most bytes all textures of the pool (in use and free) may hold: a texture that
    /// would go beyond it is refused before it is created. `u64::MAX`: no limit.
    pub device_bytes: u64,
    /// Memory worth ending a part of an evaluation for: once free textures and upload
    /// staging buffers reach it, the nodes recorded so far are submitted, and what no later
    /// node takes goes when the GPU is done with it. Below it, nodes go on into the same
    /// submission, since each costs a little (a few milliseconds on llvmpipe).
    pub part_bytes: u64,
}

impl Default for PoolBudget {
    fn default() -> Self {
        PoolBudget {
            free_bytes: 256 << 20,
            idle_evaluations: 8,
            device_bytes: u64::MAX,
            part_bytes: 16 << 20,
        }
    }
}

struct FreeTexture {
    texture: Arc<GpuTexture>,
    /// The evaluation it was handed back in.
    released: u64,
}

/// Textures for node outputs and temporaries. Textures in use are owned by their users
/// (node outputs, bind groups); the pool holds the ones handed back, for reuse, within a
/// byte budget and for a bounded number of evaluations, least recently used first out.
#[derive(Default)]
pub struct TexturePool {
    free: Vec<FreeTexture>,
    /// Bytes held by every live texture the pool created, in use or free.
    allocated: Arc<AtomicU64>,
    budget: PoolBudget,
    evaluation: u64,
    /// The most bytes its textures held at once.
    peak: u64,
    created: u64,
    reused: u64,
    evicted: u64,
    evicted_bytes: u64,
}

impl std::fmt::Debug for TexturePool {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TexturePool")
            .field("stats", &self.stats())
            .finish()
    }
}

/// Counters of a pool, for reports and tests.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PoolStats {
    /// Textures the pool has created.
    pub created: u64,
    /// Acquires served by a free texture instead of a new one.
    pub reused: u64,
    /// Free textures dropped for the budget or for being unused.
    pub evicted: u64,
    /// Free textures held now.
    pub free: usize,
    /// Bytes of the free textures held now.
    pub free_bytes: u64,
    /// Bytes of every live texture the pool made, in use or free.
    pub allocated_bytes: u64,
    /// The most bytes the pool's textures held at once (in use and free), since it was made:
    /// the peak of an evaluation's textures.
    pub peak_bytes: u64,
    /// The budget's cap on free bytes ([`PoolBudget::free_bytes`]).
    pub budget_bytes: u64,
}

/// What a node may find in a texture it takes from the pool.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Contents {
    /// Anything: what the memory held, or what the texture's last user left (the node
    /// writes every texel before it reads it).
    Any,
    /// Zeros in every texel of every level.
    Zeros,
}

/// A texture taken from the pool.
pub struct Acquired {
    /// The texture.
    pub texture: Arc<GpuTexture>,
    /// A free texture handed out for [`Contents::Zeros`]: the caller clears it before its
    /// first use (`CommandEncoder::clear_texture`).
    pub to_clear: bool,
}

/// A texture the budget has no room for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct OverBudget {
    /// Bytes the texture would take.
    pub needed: u64,
    /// Bytes the pool's textures held when it was asked for (after free ones were dropped).
    pub allocated: u64,
    /// The pool's device budget ([`PoolBudget::device_bytes`]).
    pub budget: u64,
}

impl TexturePool {
    /// A pool whose textures may take at most `device_bytes` (none: no limit).
    pub fn with_device_budget(device_bytes: Option<u64>) -> TexturePool {
        TexturePool {
            budget: PoolBudget {
                device_bytes: device_bytes.unwrap_or(u64::MAX),
                ..PoolBudget::default()
            },
            ..TexturePool::default()
        }
    }

    /// Replaces the budget; free textures over its cap on free bytes are dropped at once.
    pub fn set_budget(&mut self, budget: PoolBudget) {
        self.budget = budget;
        self.evict_over_budget();
    }

    /// The budget now in force.
    pub fn budget(&self) -> PoolBudget {
        self.budget
    }

    /// A texture of `desc`: a free one if there is one, else a new one, if the device
    /// budget has room for it (free textures are dropped first to make room). A new one
    /// holds what [`GpuContext::new_textures`] says, and with [`NewTextures::Nan`] every
    /// texture is a new one. With [`Contents::Zeros`], a new one is zero-filled by wgpu,
    /// and a free one is handed out only where the device can clear it and wgpu made it
    /// (the caller then records the clear: [`Acquired::to_clear`]).
    pub fn acquire(
        &mut self,
        gpu: &GpuContext,
        desc: TextureDesc,
        label: &str,
        wanted: Contents,
    ) -> Result<Acquired, OverBudget> {
        let mut contents = gpu.new_texture_contents(desc.format);
        let zeros = wanted == Contents::Zeros && contents != NewTextures::Nan;
        if zeros {
            contents = NewTextures::Zero;
        }
        if contents != NewTextures::Nan
            && let Some(i) = self.free.iter().rposition(|f| {
                f.texture.desc == desc && (!zeros || (gpu.clears_textures() && !f.texture.unfilled))
            })
        {
            self.reused += 1;
            return Ok(Acquired {
                texture: self.free.swap_remove(i).texture,
                to_clear: zeros,
            });
        }
        let needed = desc.bytes();
        while self.allocated_bytes().saturating_add(needed) > self.budget.device_bytes
            && !self.free.is_empty()
        {
            self.evict_oldest();
        }
        let allocated = self.allocated_bytes();
        if allocated.saturating_add(needed) > self.budget.device_bytes {
            return Err(OverBudget {
                needed,
                allocated,
                budget: self.budget.device_bytes,
            });
        }
        self.created += 1;
        let mut texture = GpuTexture::new(gpu, desc, label, contents);
        let now = self.allocated.fetch_add(needed, Ordering::Relaxed) + needed;
        self.peak = self.peak.max(now);
        texture.accounting = Some(self.allocated.clone());
        Ok(Acquired {
            texture: Arc::new(texture),
            to_clear: false,
        })
    }

    /// Hands a texture back for reuse by a later acquire.
    pub fn release(&mut self, texture: Arc<GpuTexture>) {
        self.free.push(FreeTexture {
            texture,
            released: self.evaluation,
        });
        self.evict_over_budget();
    }

    /// Marks the end of an evaluation: free textures unused for too long are dropped.
    pub fn end_evaluation(&mut self) {
        self.evaluation += 1;
        let oldest_kept = self.evaluation.saturating_sub(self.budget.idle_evaluations);
        let before = self.free.len();
        self.free.retain(|f| f.released >= oldest_kept);
        self.evicted += (before - self.free.len()) as u64;
        // What is in use may have shrunk: the free part follows it.
        self.evict_over_budget();
    }

    /// Drops the free textures that no later acquire is expected to take: `wanted` lists
    /// the descriptions expected, with repeats; of each description the most recently
    /// released are kept (the ones [`TexturePool::acquire`] hands out first).
    pub fn keep_free_for(&mut self, wanted: &[TextureDesc]) {
        let mut wanted_count: HashMap<TextureDesc, usize> = HashMap::new();
        for desc in wanted {
            *wanted_count.entry(*desc).or_default() += 1;
        }
        let mut keep = vec![false; self.free.len()];
        for (i, free) in self.free.iter().enumerate().rev() {
            if let Some(n) = wanted_count.get_mut(&free.texture.desc).filter(|n| **n > 0) {
                *n -= 1;
                keep[i] = true;
            }
        }
        let before = self.free.len();
        let mut keep = keep.into_iter();
        self.free.retain(|_| keep.next().unwrap_or(false));
        self.evicted += (before - self.free.len()) as u64;
    }

    /// Drops every free texture.
    pub fn trim(&mut self) {
        self.evicted += self.free.len() as u64;
        self.free.clear();
    }

    /// Bytes of the free textures held now.
    pub fn free_bytes(&self) -> u64 {
        self.free.iter().map(|f| f.texture.desc.bytes()).sum()
    }

    fn allocated_bytes(&self) -> u64 {
        self.allocated.load(Ordering::Relaxed)
    }

    fn evict_oldest(&mut self) {
        if let Some(i) = (0..self.free.len()).min_by_key(|&i| self.free[i].released) {
            let gone = self.free.remove(i);
            self.evicted += 1;
            self.evicted_bytes += gone.texture.desc.bytes();
        }
    }

    /// Bytes of the free textures dropped to make room or to keep the free part within its
    /// cap, since the pool was made. Dropped in the middle of a recording, such a texture
    /// still lives until the commands recorded with it are done: the recording ends its
    /// part once these reach [`PoolBudget::part_bytes`], so that the memory really goes.
    pub fn evicted_bytes(&self) -> u64 {
        self.evicted_bytes
    }

    /// The free bytes kept now: the budget's cap, and no more than what is in use.
    fn free_limit(&self) -> u64 {
        let free = self.free_bytes();
        let in_use = self.allocated_bytes().saturating_sub(free);
        self.budget.free_bytes.min(in_use.max(MIN_FREE_BYTES))
    }

    fn evict_over_budget(&mut self) {
        while !self.free.is_empty() && self.free_bytes() > self.free_limit() {
            self.evict_oldest();
        }
    }

    /// The counters now.
    pub fn stats(&self) -> PoolStats {
        PoolStats {
            created: self.created,
            reused: self.reused,
            evicted: self.evicted,
            free: self.free.len(),
            free_bytes: self.free_bytes(),
            allocated_bytes: self.allocated_bytes(),
            peak_bytes: self.peak,
            budget_bytes: self.budget.free_bytes,
        }
    }
}
