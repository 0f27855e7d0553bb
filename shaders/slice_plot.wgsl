// A plot of one row of one or two scalar fields: `a` in black, `b` (when connected) in red,
// on white, the row at `row` (0 the top, 1 the bottom) of each field, across the plot's
// width. Each curve spans [low, high] of its own, given or (auto_range) its row's minimum
// and maximum with a 5 % margin. Lines are 1.5 px wide and anti-aliased.
#include "lib/sampling.wgsl"

struct Params {
    row: f32,
    auto_range: u32,
    a_low: f32,
    a_high: f32,
    b_low: f32,
    b_high: f32,
}

struct PassInfo {
    connected: u32,
}

// Bit of input `b` in `pass_info.connected` (inputs in manifest order: a, b).
const B_CONNECTED: u32 = 2u;

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<uniform> pass_info: PassInfo;
@group(0) @binding(2) var a: texture_2d<f32>;
@group(0) @binding(3) var b: texture_2d<f32>;
@group(0) @binding(4) var ranges_out: texture_storage_2d<rgba32float, write>;
@group(0) @binding(5) var ranges: texture_2d<f32>;
@group(0) @binding(6) var output: texture_storage_2d<rgba32float, write>;

fn row_of(t: texture_2d<f32>) -> i32 {
    let h = f32(textureDimensions(t).y);
    return clamp(i32(floor(clamp(params.row, 0.0, 1.0) * h)), 0, i32(h) - 1);
}

fn row_range(t: texture_2d<f32>) -> vec2<f32> {
    let y = row_of(t);
    var lo = 3.4e38;
    var hi = -3.4e38;
    for (var x = 0; x < i32(textureDimensions(t).x); x++) {
        let v = textureLoad(t, vec2<i32>(x, y), 0).r;
        lo = min(lo, v);
        hi = max(hi, v);
    }
    let margin = 0.05 * max(hi - lo, 1e-12);
    return vec2<f32>(lo - margin, hi + margin);
}

// The two ranges, (a low, a high, b low, b high): one invocation reads both rows.
@compute @workgroup_size(1, 1)
fn slice_range(@builtin(global_invocation_id) id: vec3<u32>) {
    var r = vec4<f32>(params.a_low, params.a_high, params.b_low, params.b_high);
    if params.auto_range != 0u {
        r = vec4<f32>(row_range(a), row_range(b));
    }
    textureStore(ranges_out, vec2<i32>(0), r);
}

// The field's row at plot column position `u` (0 to 1 across), linearly interpolated.
fn value_at(t: texture_2d<f32>, u: f32) -> f32 {
    let w = f32(textureDimensions(t).x);
    return sample_bilinear(t, vec2<f32>(u * w, f32(row_of(t)) + 0.5)).r;
}

// How much of the pixel at height `y` (plot pixels, 0 at the top) the curve covers over the
// column from u0 to u1.
fn coverage(t: texture_2d<f32>, u0: f32, u1: f32, range: vec2<f32>, y: f32, h: f32) -> f32 {
    let span = max(range.y - range.x, 1e-30);
    let y0 = (1.0 - (value_at(t, u0) - range.x) / span) * h;
    let y1 = (1.0 - (value_at(t, u1) - range.x) / span) * h;
    let distance = max(max(min(y0, y1) - y, y - max(y0, y1)), 0.0);
    return clamp(1.25 - distance, 0.0, 1.0);
}

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(output);
    if !inside(id, size) {
        return;
    }
    let w = f32(size.x);
    let h = f32(size.y);
    let u0 = f32(id.x) / w;
    let u1 = (f32(id.x) + 1.0) / w;
    let y = f32(id.y) + 0.5;
    let r = textureLoad(ranges, vec2<i32>(0), 0);
    var colour = vec3<f32>(1.0);
    colour = mix(colour, vec3<f32>(0.0), coverage(a, u0, u1, r.xy, y, h));
    if (pass_info.connected & B_CONNECTED) != 0u {
        colour = mix(colour, vec3<f32>(0.8, 0.02, 0.02), coverage(b, u0, u1, r.zw, y, h));
    }
    textureStore(output, vec2<i32>(id.xy), vec4<f32>(colour, 1.0));
}
