// One axis of a separable Gaussian blur; the node runs it horizontally, then vertically.
#include "lib/sampling.wgsl"
#include "lib/gaussian.wgsl"

struct Params {
    sigma: f32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var src: texture_2d<f32>;
@group(0) @binding(2) var dst: texture_storage_2d<rgba32float, write>;

// 0: horizontal, 1: vertical.
override AXIS: u32 = 0u;

@compute @workgroup_size(8, 8)
fn blur(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(dst);
    if !inside(id, size) {
        return;
    }
    let p = vec2<i32>(id.xy);
    let centre = textureLoad(src, p, 0);
    // Below this the kernel is a unit impulse at f32 precision.
    if params.sigma < 0.05 {
        textureStore(dst, p, centre);
        return;
    }
    let step = select(vec2<i32>(0, 1), vec2<i32>(1, 0), AXIS == 0u);
    let radius = gaussian_radius(params.sigma);
    var weights = gaussian_weights(params.sigma);
    var sum = centre;
    var total = 1.0;
    for (var x = 1; x <= radius; x++) {
        let w = gaussian_next(&weights);
        sum += w * (load_clamped(src, p + x * step) + load_clamped(src, p - x * step));
        total += 2.0 * w;
    }
    textureStore(dst, p, sum / total);
}
