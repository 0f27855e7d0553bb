// Stage 7: the warp of Algorithm 2, per pixel. Starting at the pixel's centre, walk the
// guiding flow one pixel at a time, in the direction of sign(alpha), until |alpha| sigma
// pixels have been covered, where sigma is re-read at each position reached:
//
//   d = |alpha| sigma(p)
//   while d >= 1 { p += sign(alpha) f(p); d = min(d - 1, |alpha| sigma(p)) }
//   return p + sign(alpha) f(p) d
//
// f and sigma are sampled bilinearly. The result is stored as a displacement W(p) - p in
// pixels. alpha is the parameter times the optional alpha map.
#include "lib/sampling.wgsl"

struct Params {
    alpha: f32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var flow: texture_2d<f32>;
@group(0) @binding(2) var scale: texture_2d<f32>;
// Scales alpha per pixel; 1 when unconnected.
@group(0) @binding(3) var alpha_map: texture_2d<f32>;
@group(0) @binding(4) var output: texture_storage_2d<rg32float, write>;

// A walk never takes more steps than this, whatever alpha and the scale.
const MAX_STEPS: i32 = 4096;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(output);
    if !inside(id, size) {
        return;
    }
    let start = vec2<f32>(id.xy) + vec2<f32>(0.5);
    let map_pos = start * vec2<f32>(textureDimensions(alpha_map)) / vec2<f32>(size);
    let alpha = params.alpha * sample_bilinear(alpha_map, map_pos).r;
    let amount = abs(alpha);
    let direction = sign(alpha);
    var pos = start;
    var d = amount * sample_bilinear(scale, pos).r;
    var steps = 0;
    while d >= 1.0 && steps < MAX_STEPS {
        pos += direction * sample_bilinear(flow, pos).xy;
        d = min(d - 1.0, amount * sample_bilinear(scale, pos).r);
        steps++;
    }
    pos += direction * sample_bilinear(flow, pos).xy * max(d, 0.0);
    textureStore(output, vec2<i32>(id.xy), vec4<f32>(pos - start, 0.0, 0.0));
}
