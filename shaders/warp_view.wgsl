// A warp as a distorted grid (paper Fig. 8d): lines of constant warped coordinate x or y,
// every `spacing` pixels, anti-aliased, over the optional background (dark grey without).
#include "lib/sampling.wgsl"

struct Params {
    spacing: f32,
    line_width: f32,
    color: vec4<f32>,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var warp: texture_2d<f32>;
@group(0) @binding(2) var background: texture_2d<f32>;
@group(0) @binding(3) var output: texture_storage_2d<rgba32float, write>;

fn warped(p: vec2<i32>) -> vec2<f32> {
    return vec2<f32>(p) + vec2<f32>(0.5) + load_clamped(warp, p).xy;
}

// Coverage of a grid line along one warped coordinate `u` whose rate of change per output
// pixel is `rate`.
fn line(u: f32, rate: f32) -> f32 {
    let cell = u / params.spacing;
    let distance = abs(cell - round(cell)) * params.spacing / max(rate, 1e-3);
    return clamp(0.5 * params.line_width + 0.5 - distance, 0.0, 1.0);
}

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(output);
    if !inside(id, size) {
        return;
    }
    let p = vec2<i32>(id.xy);
    let w = warped(p);
    let wx = warped(p + vec2<i32>(1, 0)) - w;
    let wy = warped(p + vec2<i32>(0, 1)) - w;
    let rate = vec2<f32>(length(vec2<f32>(wx.x, wy.x)), length(vec2<f32>(wx.y, wy.y)));
    let coverage = max(line(w.x, rate.x), line(w.y, rate.y));
    let bg_pos = (vec2<f32>(p) + vec2<f32>(0.5)) * vec2<f32>(textureDimensions(background)) / vec2<f32>(size);
    let bg = sample_bilinear(background, bg_pos).rgb * 0.6;
    textureStore(output, p, vec4<f32>(mix(bg, params.color.rgb, coverage * params.color.a), 1.0));
}
