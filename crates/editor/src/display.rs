//! Showing a port on screen: its colour picture converted on the GPU to the RGBA8 texture
//! egui draws, registered once with egui's renderer and updated in place. No read-back.

use std::num::NonZeroU64;
use std::sync::Arc;

use warpgraph_runtime::GpuContext;
use warpgraph_runtime::pool::GpuTexture;

/// Which part of the shown colour the preview pictures.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Channel {
    #[default]
    Rgb,
    Red,
    Green,
    Blue,
    Alpha,
    /// Rec. 709 luminance of the linear colour.
    Luminance,
}

impl Channel {
    pub const ALL: [Channel; 6] = [
        Channel::Rgb,
        Channel::Red,
        Channel::Green,
        Channel::Blue,
        Channel::Alpha,
        Channel::Luminance,
    ];

    pub fn label(self) -> &'static str {
        match self {
            Channel::Rgb => "RGB",
            Channel::Red => "R",
            Channel::Green => "G",
            Channel::Blue => "B",
            Channel::Alpha => "A",
            Channel::Luminance => "Luminance",
        }
    }

    fn code(self) -> u32 {
        match self {
            Channel::Rgb => 0,
            Channel::Red => 1,
            Channel::Green => 2,
            Channel::Blue => 3,
            Channel::Alpha => 4,
            Channel::Luminance => 5,
        }
    }
}

/// How the preview pictures its colour: a channel, an exposure in stops (a gain of
/// 2^exposure on RGB), and the range stretched to black..white.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inspect {
    pub channel: Channel,
    pub exposure: f32,
    pub low: f32,
    pub high: f32,
}

impl Default for Inspect {
    fn default() -> Self {
        Inspect {
            channel: Channel::Rgb,
            exposure: 0.0,
            low: 0.0,
            high: 1.0,
        }
    }
}

/// What the preview texture is made of, besides the shown port.
pub struct Sources<'a> {
    /// Left of `split`, for before/after.
    pub before: Option<&'a GpuTexture>,
    pub split: f32,
    /// A mask laid over the picture in red (the map being painted).
    pub overlay: Option<&'a GpuTexture>,
    pub inspect: Inspect,
    /// The picture's size; `None`: the shown port's.
    pub size: Option<(u32, u32)>,
}

impl Default for Sources<'_> {
    fn default() -> Self {
        Sources {
            before: None,
            split: 0.0,
            overlay: None,
            inspect: Inspect::default(),
            size: None,
        }
    }
}

pub struct Display {
    pipeline: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
    params: wgpu::Buffer,
    target: Option<(wgpu::Texture, wgpu::TextureView)>,
    size: (u32, u32),
    texture_id: Option<egui::TextureId>,
}

/// The display shader with the project's colour conversions spliced in where it includes
/// them, as node shaders do; both files are built into the binary, so the editor needs no
/// shader folder for its own preview.
/// The bytes of the shader's `Params`.
const PARAMS_SIZE: u64 = 32;

fn display_source() -> String {
    include_str!("display.wgsl").replacen(
        "#include \"lib/color.wgsl\"",
        include_str!("../../../shaders/lib/color.wgsl"),
        1,
    )
}

impl Display {
    /// Builds the conversion pipeline; an error (which would be a bug of the editor's own
    /// shader) is returned rather than left to the device's error handler.
    pub fn new(device: &wgpu::Device) -> Result<Display, String> {
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let display = Self::build(device);
        match pollster::block_on(scope.pop()) {
            Some(e) => Err(format!("the preview cannot be shown: {e}")),
            None => Ok(display),
        }
    }

    fn build(device: &wgpu::Device) -> Display {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("editor display"),
            source: wgpu::ShaderSource::Wgsl(display_source().into()),
        });
        let texture = |binding| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Texture {
                sample_type: wgpu::TextureSampleType::Float { filterable: false },
                view_dimension: wgpu::TextureViewDimension::D2,
                multisampled: false,
            },
            count: None,
        };
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("editor display"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: NonZeroU64::new(PARAMS_SIZE),
                    },
                    count: None,
                },
                texture(1),
                texture(2),
                wgpu::BindGroupLayoutEntry {
                    binding: 3,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::StorageTexture {
                        access: wgpu::StorageTextureAccess::WriteOnly,
                        format: wgpu::TextureFormat::Rgba8Unorm,
                        view_dimension: wgpu::TextureViewDimension::D2,
                    },
                    count: None,
                },
                texture(4),
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("editor display"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("editor display"),
            layout: Some(&pipeline_layout),
            module: &module,
            entry_point: Some("main"),
            compilation_options: Default::default(),
            cache: None,
        });
        let params = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("editor display params"),
            size: PARAMS_SIZE,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Display {
            pipeline,
            layout,
            params,
            target: None,
            size: (0, 0),
            texture_id: None,
        }
    }

    /// Gives the picture's texture back to egui's renderer (the display is going away).
    pub fn release(&mut self, renderer: &egui_wgpu::RenderState) {
        if let Some(id) = self.texture_id.take() {
            renderer.renderer.write().free_texture(&id);
        }
        self.target = None;
    }

    /// Another display with the same conversion pipeline (compiled once), its own
    /// parameters and picture: for node thumbnails.
    pub fn sibling(&self, device: &wgpu::Device) -> Display {
        Display {
            pipeline: self.pipeline.clone(),
            layout: self.layout.clone(),
            params: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("editor display params"),
                size: PARAMS_SIZE,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
            target: None,
            size: (0, 0),
            texture_id: None,
        }
    }

    pub fn size(&self) -> (u32, u32) {
        self.size
    }

    pub fn texture_id(&self) -> Option<egui::TextureId> {
        self.texture_id
    }

    /// The picture as converted (sRGB-encoded RGBA8, row by row), read back from the GPU:
    /// what the preview draws, before egui scales it onto the screen. For tests and checks.
    pub fn read_pixels(&self, gpu: &GpuContext) -> Option<Vec<u8>> {
        let (texture, _) = self.target.as_ref()?;
        let (w, h) = self.size;
        let row = (w * 4).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
            * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let buffer = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("editor preview read-back"),
            size: u64::from(row) * u64::from(h),
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        encoder.copy_texture_to_buffer(
            texture.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(row),
                    rows_per_image: Some(h),
                },
            },
            wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
        );
        let submission = gpu.submit(encoder.finish());
        let slice = buffer.slice(..);
        let (sender, receiver) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = sender.send(r);
        });
        gpu.wait(Some(submission), std::time::Duration::from_secs(60))
            .ok()?;
        receiver.recv().ok()?.ok()?;
        let mapped = slice.get_mapped_range().ok()?;
        let mut pixels = Vec::with_capacity((w * h * 4) as usize);
        for y in 0..h as usize {
            let start = y * row as usize;
            pixels.extend_from_slice(&mapped[start..start + (w * 4) as usize]);
        }
        Some(pixels)
    }

    /// Converts `shown` (a linear colour texture) into the display texture, inspected as
    /// `sources.inspect` says; `before` fills the part left of `split` (0 to 1) when given.
    pub fn update(
        &mut self,
        gpu: &Arc<GpuContext>,
        renderer: &egui_wgpu::RenderState,
        shown: &GpuTexture,
        sources: &Sources<'_>,
    ) -> egui::TextureId {
        let before = sources.before;
        let device = &gpu.device;
        let size = sources
            .size
            .unwrap_or((shown.desc.width, shown.desc.height));
        if self.target.is_none() || self.size != size {
            let texture = device.create_texture(&wgpu::TextureDescriptor {
                label: Some("editor preview"),
                size: wgpu::Extent3d {
                    width: size.0,
                    height: size.1,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: wgpu::TextureFormat::Rgba8Unorm,
                usage: wgpu::TextureUsages::STORAGE_BINDING
                    | wgpu::TextureUsages::TEXTURE_BINDING
                    | wgpu::TextureUsages::COPY_SRC,
                view_formats: &[],
            });
            let view = texture.create_view(&Default::default());
            let mut egui_renderer = renderer.renderer.write();
            let id = match self.texture_id {
                Some(id) => {
                    egui_renderer.update_egui_texture_from_wgpu_texture(
                        device,
                        &view,
                        wgpu::FilterMode::Nearest,
                        id,
                    );
                    id
                }
                None => {
                    egui_renderer.register_native_texture(device, &view, wgpu::FilterMode::Nearest)
                }
            };
            self.texture_id = Some(id);
            self.target = Some((texture, view));
            self.size = size;
        }
        let inspect = sources.inspect;
        let words: [[u8; 4]; 8] = [
            sources.split.to_le_bytes(),
            u32::from(before.is_some()).to_le_bytes(),
            inspect.channel.code().to_le_bytes(),
            inspect.exposure.exp2().to_le_bytes(),
            inspect.low.to_le_bytes(),
            inspect.high.to_le_bytes(),
            u32::from(sources.overlay.is_some()).to_le_bytes(),
            0u32.to_le_bytes(),
        ];
        let params: Vec<u8> = words.concat();
        gpu.queue.write_buffer(&self.params, 0, &params);
        let (_, target_view) = self.target.as_ref().expect("created above");
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("editor display"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: self.params.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&shown.level_views[0]),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::TextureView(
                        &before.unwrap_or(shown).level_views[0],
                    ),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: wgpu::BindingResource::TextureView(target_view),
                },
                wgpu::BindGroupEntry {
                    binding: 4,
                    resource: wgpu::BindingResource::TextureView(
                        &sources.overlay.unwrap_or(shown).level_views[0],
                    ),
                },
            ],
        });
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("editor display"),
        });
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("editor display"),
                timestamp_writes: None,
            });
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &bind_group, &[]);
            pass.dispatch_workgroups(size.0.div_ceil(8), size.1.div_ceil(8), 1);
        }
        gpu.submit(encoder.finish());
        self.texture_id.expect("registered above")
    }
}
