// One iteration of a shock filter (Osher and Rudin 1990), I <- I - dt sign(L) |grad I|, with
// L the Laplacian of the luminance pre-smoothed by a 3x3 binomial kernel (so that noise does
// not choose the sign) and |grad I| per channel from minmod upwind differences. Repeated,
// it sharpens edges into steps; the node runs `iterations` of it.
#include "lib/sampling.wgsl"
#include "lib/color.wgsl"

struct Params {
    dt: f32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var src: texture_2d<f32>;
@group(0) @binding(2) var dst: texture_storage_2d<rgba32float, write>;

fn smoothed_luminance(p: vec2<i32>) -> f32 {
    var sum = 0.0;
    for (var j = -1; j <= 1; j++) {
        for (var i = -1; i <= 1; i++) {
            let w = f32((2 - abs(i)) * (2 - abs(j)));
            sum += w * luminance(load_clamped(src, p + vec2<i32>(i, j)).rgb);
        }
    }
    return sum / 16.0;
}

fn minmod(a: vec4<f32>, b: vec4<f32>) -> vec4<f32> {
    return 0.5 * (sign(a) + sign(b)) * min(abs(a), abs(b));
}

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if !inside(id, textureDimensions(dst)) {
        return;
    }
    let p = vec2<i32>(id.xy);
    let c = textureLoad(src, p, 0);
    let laplacian = smoothed_luminance(p + vec2<i32>(1, 0)) + smoothed_luminance(p - vec2<i32>(1, 0))
        + smoothed_luminance(p + vec2<i32>(0, 1)) + smoothed_luminance(p - vec2<i32>(0, 1))
        - 4.0 * smoothed_luminance(p);
    let gx = minmod(load_clamped(src, p + vec2<i32>(1, 0)) - c, c - load_clamped(src, p - vec2<i32>(1, 0)));
    let gy = minmod(load_clamped(src, p + vec2<i32>(0, 1)) - c, c - load_clamped(src, p - vec2<i32>(0, 1)));
    let gradient = sqrt(gx * gx + gy * gy);
    var next = c - params.dt * sign(laplacian) * gradient;
    next.a = c.a;
    textureStore(dst, p, next);
}
