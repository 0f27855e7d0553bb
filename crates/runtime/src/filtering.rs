//! Whether the device's own bilinear filtering of 32-bit float textures can stand in for the
//! four texel reads and two mixes of `sample_bilinear` (`shaders/lib/sampling.wgsl`).
//!
//! On llvmpipe a filtered sample costs about a third less than the four reads, and the
//! stages that walk streamlines and read pyramid levels spend most of their time in them.
//! But most GPUs interpolate with 8-bit weights (an error of up to 1/512 of the step between
//! two texels), beyond the stage tests' tolerances, so the device is measured once, when its
//! context is made: a few samples at fractional positions, at two mip levels that change
//! from one invocation to the next, against the exact interpolation in f64. Only a device
//! that filters in floating point, at the level asked for, passes.

use std::num::NonZeroU64;

/// The probe texture: level 0 `PROBE_W` x `PROBE_H`, level 1 half that.
const PROBE_W: u32 = 8;
const PROBE_H: u32 = 4;
/// Samples taken, one per invocation.
const SAMPLES: u32 = 64;
/// The largest error allowed, relative to the texel values' range: float weights are off
/// by about 1e-7, 8-bit ones by up to 2e-3.
const TOLERANCE: f64 = 1e-5;

const PROBE_SHADER: &str = r"
@group(0) @binding(0) var probe: texture_2d<f32>;
@group(0) @binding(1) var probe_sampler: sampler;
@group(0) @binding(2) var<storage, read_write> results: array<vec4<f32>>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    let level = i % 2u;
    // Level sizes derived, as lib/sampling.wgsl derives them (llvmpipe answers a size query
    // whose level varies between invocations with one invocation's).
    let size = vec2<f32>(max(textureDimensions(probe) >> vec2<u32>(level), vec2<u32>(1u)));
    let pos = position(i) / f32(1u << level);
    results[i] = textureSampleLevel(probe, probe_sampler, pos / size, f32(level));
}

// Where sample i is, in level-0 pixels (centres at +0.5): fractions of every size.
fn position(i: u32) -> vec2<f32> {
    return vec2<f32>(0.5 + f32(i) * 0.1234567, 0.75 + f32(i % 7u) * 0.4321);
}
";

/// Where sample `i` is, in level-0 pixels: the shader's `position`.
fn position(i: u32) -> (f64, f64) {
    (0.5 + i as f64 * 0.1234567, 0.75 + (i % 7) as f64 * 0.4321)
}

/// Texel (x, y) of level `level`: smooth enough to be interpolated, no two alike.
fn texel(level: u32, x: u32, y: u32) -> [f32; 4] {
    let (x, y) = (x as f32, y as f32);
    let l = level as f32;
    [
        0.25 + 0.5 * x + 0.125 * y * y + l,
        1.0 - 0.3 * y + 0.0625 * x * y,
        0.1 * x * x - 0.2 * y + 0.5 * l,
        0.75 * y - 0.05 * x,
    ]
}

/// The four texels a bilinear read of level `level` at level-0 position `pos` mixes (edges
/// clamped), top left, top right, bottom left, bottom right, with the read's fractions
/// across and down.
fn corners(level: u32, pos: (f64, f64)) -> ([[f32; 4]; 4], f64, f64) {
    let (w, h) = ((PROBE_W >> level) as i64, (PROBE_H >> level) as i64);
    let scale = (1u32 << level) as f64;
    let (qx, qy) = (pos.0 / scale - 0.5, pos.1 / scale - 0.5);
    let (x0, y0) = (qx.floor() as i64, qy.floor() as i64);
    let at = |x: i64, y: i64| texel(level, x.clamp(0, w - 1) as u32, y.clamp(0, h - 1) as u32);
    (
        [
            at(x0, y0),
            at(x0 + 1, y0),
            at(x0, y0 + 1),
            at(x0 + 1, y0 + 1),
        ],
        qx - qx.floor(),
        qy - qy.floor(),
    )
}

/// Bilinear interpolation of level `level` at level-0 position `pos`, edges clamped, in f64.
fn exact(level: u32, pos: (f64, f64)) -> [f64; 4] {
    let ([a, b, c, d], fx, fy) = corners(level, pos);
    std::array::from_fn(|k| {
        let top = a[k] as f64 * (1.0 - fx) + b[k] as f64 * fx;
        let bottom = c[k] as f64 * (1.0 - fx) + d[k] as f64 * fx;
        top * (1.0 - fy) + bottom * fy
    })
}

/// Whether `device` filters `rgba32float` textures exactly enough (see the module's doc).
/// False where it cannot filter them at all, and where the measurement fails in any way.
pub fn filters_floats_exactly(device: &wgpu::Device, queue: &wgpu::Queue) -> bool {
    if !device
        .features()
        .contains(wgpu::Features::FLOAT32_FILTERABLE)
    {
        return false;
    }
    let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let measured = sample_probe(device, queue);
    let error = pollster::block_on(scope.pop());
    match (measured, error) {
        (Some(samples), None) => {
            let error = largest_error(&samples);
            tracing::debug!(
                "bilinear filtering of 32-bit floats: largest error {error:.2e} of the range"
            );
            error <= TOLERANCE
        }
        (_, Some(error)) => {
            tracing::debug!("the filtering probe failed: {error}");
            false
        }
        (None, None) => false,
    }
}

/// The largest error of the probe's `samples` against the exact interpolation, relative to
/// the range of the texel values.
fn largest_error(samples: &[[f32; 4]]) -> f64 {
    let (lo, hi) = (0..2)
        .flat_map(|l| {
            (0..PROBE_H >> l).flat_map(move |y| (0..PROBE_W >> l).map(move |x| (l, x, y)))
        })
        .flat_map(|(l, x, y)| texel(l, x, y))
        .fold((f64::MAX, f64::MIN), |(lo, hi), v| {
            (lo.min(v as f64), hi.max(v as f64))
        });
    let worst = samples
        .iter()
        .enumerate()
        .flat_map(|(i, got)| {
            let want = exact(i as u32 % 2, position(i as u32));
            (0..4).map(move |k| (got[k] as f64 - want[k]).abs())
        })
        .fold(0.0, f64::max);
    worst / (hi - lo)
}

/// Runs the probe shader; its samples, or `None` where they could not be read back.
fn sample_probe(device: &wgpu::Device, queue: &wgpu::Queue) -> Option<Vec<[f32; 4]>> {
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("filtering probe"),
        size: wgpu::Extent3d {
            width: PROBE_W,
            height: PROBE_H,
            depth_or_array_layers: 1,
        },
        mip_level_count: 2,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba32Float,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    for level in 0..2 {
        let (w, h) = (PROBE_W >> level, PROBE_H >> level);
        let bytes: Vec<u8> = (0..h)
            .flat_map(|y| (0..w).flat_map(move |x| texel(level, x, y)))
            .flat_map(f32::to_le_bytes)
            .collect();
        queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &texture,
                mip_level: level,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            &bytes,
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(w * 16),
                rows_per_image: None,
            },
            wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
        );
    }
    let sampler = device.create_sampler(&linear_clamp_sampler());
    let size = SAMPLES as u64 * 16;
    let results = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("filtering probe results"),
        size,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let readback = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("filtering probe read-back"),
        size,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("filtering probe"),
        source: wgpu::ShaderSource::Wgsl(PROBE_SHADER.into()),
    });
    let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("filtering probe"),
        entries: &[
            wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Float { filterable: true },
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
                count: None,
            },
            wgpu::BindGroupLayoutEntry {
                binding: 1,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                count: None,
            },
            wgpu::BindGroupLayoutEntry {
                binding: 2,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Storage { read_only: false },
                    has_dynamic_offset: false,
                    min_binding_size: NonZeroU64::new(size),
                },
                count: None,
            },
        ],
    });
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some("filtering probe"),
        layout: Some(
            &device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("filtering probe"),
                bind_group_layouts: &[Some(&layout)],
                immediate_size: 0,
            }),
        ),
        module: &module,
        entry_point: Some("main"),
        compilation_options: Default::default(),
        cache: None,
    });
    let view = texture.create_view(&Default::default());
    let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("filtering probe"),
        layout: &layout,
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(&view),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: wgpu::BindingResource::Sampler(&sampler),
            },
            wgpu::BindGroupEntry {
                binding: 2,
                resource: results.as_entire_binding(),
            },
        ],
    });
    let mut encoder = device.create_command_encoder(&Default::default());
    {
        let mut pass = encoder.begin_compute_pass(&Default::default());
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &bind_group, &[]);
        pass.dispatch_workgroups(SAMPLES / 64, 1, 1);
    }
    encoder.copy_buffer_to_buffer(&results, 0, &readback, 0, size);
    queue.submit([encoder.finish()]);
    let slice = readback.slice(..);
    slice.map_async(wgpu::MapMode::Read, |_| {});
    device
        .poll(wgpu::PollType::Wait {
            submission_index: None,
            timeout: Some(std::time::Duration::from_secs(30)),
        })
        .ok()?;
    let data = slice.get_mapped_range().ok()?;
    Some(
        data.chunks_exact(16)
            .map(|c| {
                std::array::from_fn(|k| f32::from_le_bytes(c[4 * k..4 * k + 4].try_into().unwrap()))
            })
            .collect(),
    )
}

/// The sampler of bilinear reads: linear within a level, the level asked for exactly
/// (levels are read one at a time and mixed by the shaders), edges clamped as
/// `load_clamped` clamps them.
pub fn linear_clamp_sampler() -> wgpu::SamplerDescriptor<'static> {
    wgpu::SamplerDescriptor {
        label: Some("bilinear"),
        address_mode_u: wgpu::AddressMode::ClampToEdge,
        address_mode_v: wgpu::AddressMode::ClampToEdge,
        address_mode_w: wgpu::AddressMode::ClampToEdge,
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        mipmap_filter: wgpu::MipmapFilterMode::Nearest,
        ..Default::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The probe's samples as a device computes them whose weights are rounded to
    /// `weight_bits` bits (None: exact, in f32).
    fn filtered(weight_bits: Option<u32>) -> Vec<[f32; 4]> {
        (0..SAMPLES)
            .map(|i| {
                let ([a, b, c, d], fx, fy) = corners(i % 2, position(i));
                let round = |f: f64| match weight_bits {
                    Some(bits) => (f * (1 << bits) as f64).round() as f32 / (1 << bits) as f32,
                    None => f as f32,
                };
                let (fx, fy) = (round(fx), round(fy));
                std::array::from_fn(|k| {
                    let top = a[k] + (b[k] - a[k]) * fx;
                    let bottom = c[k] + (d[k] - c[k]) * fx;
                    top + (bottom - top) * fy
                })
            })
            .collect()
    }

    #[test]
    fn float_weights_pass_the_probe_and_eight_bit_weights_fail_it() {
        let exact = largest_error(&filtered(None));
        assert!(exact < 1e-6, "f32 interpolation off by {exact:e}");
        // Most GPUs keep 8 bits of the fraction: off by up to half a step of 1/256.
        let eight_bits = largest_error(&filtered(Some(8)));
        assert!(
            eight_bits > 10.0 * TOLERANCE,
            "8-bit weights off by only {eight_bits:e}"
        );
        assert!(eight_bits < 2e-3, "8-bit weights off by {eight_bits:e}");
    }

    #[test]
    fn a_level_read_at_the_wrong_level_fails_the_probe() {
        // OpenGL on llvmpipe once answered reads at a level varying between invocations
        // with zeros, or with one invocation's level for all.
        let mut samples = filtered(None);
        for (i, s) in samples.iter_mut().enumerate() {
            if i % 2 == 1 {
                *s = [0.0; 4];
            }
        }
        assert!(largest_error(&samples) > TOLERANCE);
    }
}
