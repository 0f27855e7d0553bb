// Mean curvature of a height field h(x, y) seen as the surface z = h (a Monge patch):
//     H = -((1 + hy^2) hxx - 2 hx hy hxy + (1 + hx^2) hyy) / (2 (1 + hx^2 + hy^2)^(3/2)),
// signed so that a bump's top, which bulges toward the viewer, is positive; 1 / pixels.
// Second-order central differences; reads outside the field clamp to its edge.
#include "lib/sampling.wgsl"

@group(0) @binding(0) var heights: texture_2d<f32>;
@group(0) @binding(1) var curvature: texture_storage_2d<r32float, write>;

fn h(p: vec2<i32>) -> f32 {
    return load_clamped(heights, p).r;
}

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if !inside(id, textureDimensions(curvature)) {
        return;
    }
    let p = vec2<i32>(id.xy);
    let x = vec2<i32>(1, 0);
    let y = vec2<i32>(0, 1);
    let c = h(p);
    let hx = 0.5 * (h(p + x) - h(p - x));
    let hy = 0.5 * (h(p + y) - h(p - y));
    let hxx = h(p + x) - 2.0 * c + h(p - x);
    let hyy = h(p + y) - 2.0 * c + h(p - y);
    let hxy = 0.25 * (h(p + x + y) - h(p + x - y) - h(p - x + y) + h(p - x - y));
    let g = 1.0 + hx * hx + hy * hy;
    let k = -((1.0 + hy * hy) * hxx - 2.0 * hx * hy * hxy + (1.0 + hx * hx) * hyy) / (2.0 * g * sqrt(g));
    textureStore(curvature, p, vec4<f32>(k, 0.0, 0.0, 0.0));
}
