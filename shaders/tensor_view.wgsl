// A tensor field as the paper's Fig. 4 shows it: the hue is the angle of the major
// eigenvector (modulo 180 degrees), the opacity its eigenvalue (normalised by the field's
// largest, to the power `gamma`), over a line integral convolution of white noise along the
// major eigenvector, `length` pixels each way.
#include "lib/range_passes.wgsl"
#include "lib/tensor.wgsl"

struct Params {
    length: f32,
    gamma: f32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var tensor: texture_2d<f32>;
@group(0) @binding(4) var range: texture_2d<f32>;
@group(0) @binding(5) var output: texture_storage_2d<rgba32float, write>;

@compute @workgroup_size(8, 8)
fn range_base(@builtin(global_invocation_id) id: vec3<u32>) {
    if inside(id, textureDimensions(range_dst)) {
        let l = tensor_max_eigenvalue(textureLoad(tensor, vec2<i32>(id.xy), 0));
        textureStore(range_dst, vec2<i32>(id.xy), vec4<f32>(l, l, 0.0, 0.0));
    }
}

fn lic(start: vec2<f32>) -> f32 {
    let steps = i32(ceil(params.length));
    var sum = noise_bilinear(start);
    var total = 1.0;
    for (var side = 0; side < 2; side++) {
        var pos = start;
        var dir = tensor_eigen(sample_bilinear(tensor, start)).v_max;
        if side == 1 {
            dir = -dir;
        }
        for (var k = 0; k < steps; k++) {
            pos += dir;
            sum += noise_bilinear(pos);
            total += 1.0;
            var next = tensor_eigen(sample_bilinear(tensor, pos)).v_max;
            if dot(next, dir) < 0.0 {
                next = -next;
            }
            dir = next;
        }
    }
    return sum / total;
}

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if !inside(id, textureDimensions(output)) {
        return;
    }
    let p = vec2<i32>(id.xy);
    let e = tensor_eigen(textureLoad(tensor, p, 0));
    let largest = max(range_of(range).y, 1e-30);
    let opacity = pow(clamp(e.l_max / largest, 0.0, 1.0), params.gamma);
    let angle = atan2(e.v_max.y, e.v_max.x);
    let hue = fract(angle / 3.14159265 + 1.0);
    // Contrast-stretch the averaged noise around its mean of 0.5.
    let pattern = clamp(0.5 + 2.5 * (lic(vec2<f32>(p) + vec2<f32>(0.5)) - 0.5), 0.0, 1.0);
    let rgb = mix(vec3<f32>(pattern * 0.5), hsv(hue, 0.85, 0.35 + 0.65 * pattern), opacity);
    textureStore(output, p, vec4<f32>(rgb, 1.0));
}
