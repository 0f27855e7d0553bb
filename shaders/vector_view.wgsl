// A vector field as colour: hue from its direction, brightness from its length (normalised
// by the field's longest), over a line integral convolution of noise along the vectors.
#include "lib/range_passes.wgsl"

struct Params {
    length: f32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var vectors: texture_2d<f32>;
@group(0) @binding(4) var range: texture_2d<f32>;
@group(0) @binding(5) var output: texture_storage_2d<rgba32float, write>;

@compute @workgroup_size(8, 8)
fn range_base(@builtin(global_invocation_id) id: vec3<u32>) {
    if inside(id, textureDimensions(range_dst)) {
        let l = length(textureLoad(vectors, vec2<i32>(id.xy), 0).xy);
        textureStore(range_dst, vec2<i32>(id.xy), vec4<f32>(l, l, 0.0, 0.0));
    }
}

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if !inside(id, textureDimensions(output)) {
        return;
    }
    let p = vec2<i32>(id.xy);
    let start = vec2<f32>(p) + vec2<f32>(0.5);
    let v = textureLoad(vectors, p, 0).xy;
    let steps = i32(ceil(params.length));
    var sum = noise_bilinear(start);
    var total = 1.0;
    for (var side = -1.0; side <= 1.0; side += 2.0) {
        var pos = start;
        for (var k = 0; k < steps; k++) {
            let d = sample_bilinear(vectors, pos).xy;
            let len = length(d);
            if len < 1e-12 {
                break;
            }
            pos += side * d / len;
            sum += noise_bilinear(pos);
            total += 1.0;
        }
    }
    let pattern = clamp(0.5 + 2.5 * (sum / total - 0.5), 0.0, 1.0);
    let strength = clamp(length(v) / max(range_of(range).y, 1e-30), 0.0, 1.0);
    let hue = fract(atan2(v.y, v.x) / 6.2831853 + 1.0);
    let rgb = hsv(hue, 0.8 * strength, 0.25 + 0.75 * pattern);
    textureStore(output, p, vec4<f32>(rgb, 1.0));
}
