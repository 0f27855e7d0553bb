// Stage 0: the per-pixel tensor J0 = sum over channels of g g^T, g the channel's gradient.
// Colour images add their channels' tensors (Di Zenzo) rather than going to grey first.
// Gradients use the Scharr operator, normalised to unit gain:
//   d/dx = [-3 0 3; -10 0 10; -3 0 3] / 32, and its transpose for d/dy.
// The same shader serves surface slopes (two channels) with CHANNELS = 2.
#include "lib/sampling.wgsl"
#include "lib/tensor.wgsl"

@group(0) @binding(0) var input: texture_2d<f32>;
@group(0) @binding(1) var output: texture_storage_2d<rgba32float, write>;

override CHANNELS: u32 = 3u;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if !inside(id, textureDimensions(output)) {
        return;
    }
    let p = vec2<i32>(id.xy);
    let nw = load_clamped(input, p + vec2<i32>(-1, -1));
    let n = load_clamped(input, p + vec2<i32>(0, -1));
    let ne = load_clamped(input, p + vec2<i32>(1, -1));
    let w = load_clamped(input, p + vec2<i32>(-1, 0));
    let e = load_clamped(input, p + vec2<i32>(1, 0));
    let sw = load_clamped(input, p + vec2<i32>(-1, 1));
    let s = load_clamped(input, p + vec2<i32>(0, 1));
    let se = load_clamped(input, p + vec2<i32>(1, 1));
    let gx = (3.0 * (ne + se - nw - sw) + 10.0 * (e - w)) / 32.0;
    let gy = (3.0 * (sw + se - nw - ne) + 10.0 * (s - n)) / 32.0;
    var j = vec4<f32>(0.0);
    for (var c = 0u; c < CHANNELS; c++) {
        j += outer(vec2<f32>(gx[c], gy[c]));
    }
    textureStore(output, p, j);
}
