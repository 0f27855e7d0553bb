// Stage 3: coherence enforcement. The tensor field is smoothed along its minor eigenvector
// (along the isophotes), so that orientations continue where shading breaks them.
//
// The kernel is an elliptic Gaussian made of two 1-D passes, so its cost grows linearly with
// the scale: first across the flow, a straight 1-D Gaussian along the major eigenvector with
// standard deviation sigma (1 - A); then along the flow, a 1-D Gaussian of standard
// deviation sigma following the streamline of the minor eigenvector (a line integral
// convolution with unit steps, bilinear samples, the direction kept consistent from step to
// step). sigma is the pixel's scale and A = (l_max - l_min) / (l_max + l_min) its anisotropy:
// isotropic at A = 0, a pure streamline at A = 1. Both passes truncate at 3 standard
// deviations.
#include "lib/sampling.wgsl"
#include "lib/tensor.wgsl"

@group(0) @binding(0) var src: texture_2d<f32>;
@group(0) @binding(1) var scale: texture_2d<f32>;
@group(0) @binding(2) var dst: texture_storage_2d<rgba32float, write>;
// The input tensor, whose anisotropy shapes the kernel.
@group(0) @binding(3) var tensor: texture_2d<f32>;

// Steps along a streamline before giving up, whatever the scale.
const MAX_STREAMLINE_STEPS: i32 = 512;

@compute @workgroup_size(8, 8)
fn across(@builtin(global_invocation_id) id: vec3<u32>) {
    if !inside(id, textureDimensions(dst)) {
        return;
    }
    let p = vec2<i32>(id.xy);
    let centre = textureLoad(tensor, p, 0);
    let e = tensor_eigen(centre);
    let sigma = load_clamped(scale, p).r * (1.0 - tensor_anisotropy(e));
    if sigma < 0.05 {
        textureStore(dst, p, centre);
        return;
    }
    let pos = vec2<f32>(p) + vec2<f32>(0.5);
    let radius = i32(ceil(3.0 * sigma));
    let inv_two_var = 1.0 / (2.0 * sigma * sigma);
    var sum = centre;
    var total = 1.0;
    for (var k = 1; k <= min(radius, MAX_STREAMLINE_STEPS); k++) {
        let w = exp(-f32(k * k) * inv_two_var);
        let offset = f32(k) * e.v_max;
        sum += w * (sample_bilinear(tensor, pos + offset) + sample_bilinear(tensor, pos - offset));
        total += 2.0 * w;
    }
    textureStore(dst, p, sum / total);
}

// The heading after a step that sampled tensor `t`, having come along `dir`: eigenvectors
// have no sign, so keep heading the way we came.
fn next_heading(t: vec4<f32>, dir: vec2<f32>) -> vec2<f32> {
    let next = tensor_eigen(t).v_min;
    return select(next, -next, dot(next, dir) < 0.0);
}

@compute @workgroup_size(8, 8)
fn along(@builtin(global_invocation_id) id: vec3<u32>) {
    if !inside(id, textureDimensions(dst)) {
        return;
    }
    let p = vec2<i32>(id.xy);
    let centre = textureLoad(src, p, 0);
    let sigma = load_clamped(scale, p).r;
    if sigma < 0.05 {
        textureStore(dst, p, centre);
        return;
    }
    let start = vec2<f32>(p) + vec2<f32>(0.5);
    let radius = i32(ceil(3.0 * sigma));
    let inv_two_var = 1.0 / (2.0 * sigma * sigma);
    let heading = tensor_eigen(centre).v_min;
    // Both halves of the streamline, forward and backward, walked in the same loop: they
    // take the same number of steps with the same weights, and two independent samples a
    // step run about a tenth faster on llvmpipe than one half after the other.
    var forward_pos = start;
    var forward_dir = heading;
    var backward_pos = start;
    var backward_dir = -heading;
    var forward_sum = vec4<f32>(0.0);
    var backward_sum = vec4<f32>(0.0);
    var half_total = 0.0;
    for (var k = 1; k <= min(radius, MAX_STREAMLINE_STEPS); k++) {
        forward_pos += forward_dir;
        backward_pos += backward_dir;
        let forward_t = sample_bilinear(src, forward_pos);
        let backward_t = sample_bilinear(src, backward_pos);
        let w = exp(-f32(k * k) * inv_two_var);
        forward_sum += w * forward_t;
        backward_sum += w * backward_t;
        half_total += w;
        forward_dir = next_heading(forward_t, forward_dir);
        backward_dir = next_heading(backward_t, backward_dir);
    }
    let sum = centre + forward_sum + backward_sum;
    let total = 1.0 + half_total + half_total;
    textureStore(dst, p, sum / total);
}
