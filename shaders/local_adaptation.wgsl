// Stage 5: local adaptation, l~ = (l - E[l]) / Std[l], with the mean and standard deviation
// taken under a Gaussian of the pixel's scale (truncated at 3 sigma, so over a window of
// radius 3 sigma). E[l] and E[l^2] are read from one scale space of (l, l^2).
//
// Where the window is flat the result is 0, never NaN: a variance below 1e-6 E[l]^2 (the
// level at which f32 cancellation in E[l^2] - E[l]^2 makes it noise) or below 1e-30 counts
// as zero.
alias PyramidTarget = texture_storage_2d<rg32float, write>;
#include "lib/pyramid_passes.wgsl"

@group(0) @binding(0) var value: texture_2d<f32>;
@group(0) @binding(2) var moments: texture_2d<f32>;
@group(0) @binding(3) var scale: texture_2d<f32>;
@group(0) @binding(4) var output: texture_storage_2d<r32float, write>;

fn moments_at(p: vec2<i32>) -> vec4<f32> {
    let l = load_clamped(value, p).r;
    return vec4<f32>(l, l * l, 0.0, 0.0);
}

// The first pass of the scale space of (l, l^2) (`pyramid_base_x`), squaring as it reads,
// so that the moments need no full-size texture of their own.
@compute @workgroup_size(8, 8)
fn moments_base_x(@builtin(global_invocation_id) id: vec3<u32>) {
    if !inside(id, textureDimensions(pyramid_dst)) {
        return;
    }
    let p = vec2<i32>(id.xy);
    var sum = vec4<f32>(0.0);
    var total = 0.0;
    for (var k = -3; k <= 3; k++) {
        let w = scale_space_base_weight(k);
        sum += w * moments_at(p + vec2<i32>(k, 0));
        total += w;
    }
    textureStore(pyramid_dst, p, sum / total);
}

@compute @workgroup_size(8, 8)
fn adapt(@builtin(global_invocation_id) id: vec3<u32>) {
    if !inside(id, textureDimensions(output)) {
        return;
    }
    let p = vec2<i32>(id.xy);
    let own = moments_at(p);
    let m = scale_space_sample(own, moments, p, load_clamped(scale, p).r);
    let mean = m.x;
    let variance = m.y - mean * mean;
    var adapted = 0.0;
    if variance > max(1e-6 * mean * mean, 1e-30) {
        adapted = (own.x - mean) / sqrt(variance);
    }
    textureStore(output, p, vec4<f32>(adapted, 0.0, 0.0, 0.0));
}
