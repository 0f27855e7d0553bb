//! Showing a port on screen: its colour picture converted on the GPU to the RGBA8 texture
//! egui draws, registered once with egui's renderer and updated in place. No read-back.

use std::num::NonZeroU64;
use std::sync::Arc;

use warpgraph_runtime::GpuContext;
use warpgraph_runtime::pool::GpuTexture;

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
                        min_binding_size: NonZeroU64::new(16),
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
            size: 16,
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

    pub fn size(&self) -> (u32, u32) {
        self.size
    }

    pub fn texture_id(&self) -> Option<egui::TextureId> {
        self.texture_id
    }

    /// Converts `shown` (a linear colour texture) into the display texture; `before` fills
    /// the part left of `split` (0 to 1) when given.
    pub fn update(
        &mut self,
        gpu: &Arc<GpuContext>,
        renderer: &egui_wgpu::RenderState,
        shown: &GpuTexture,
        before: Option<&GpuTexture>,
        split: f32,
    ) -> egui::TextureId {
        let device = &gpu.device;
        let size = (shown.desc.width, shown.desc.height);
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
                usage: wgpu::TextureUsages::STORAGE_BINDING | wgpu::TextureUsages::TEXTURE_BINDING,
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
        let mut params = [0u8; 16];
        params[0..4].copy_from_slice(&split.to_le_bytes());
        params[4..8].copy_from_slice(&u32::from(before.is_some()).to_le_bytes());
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
