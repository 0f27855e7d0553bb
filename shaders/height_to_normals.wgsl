// Screen-space normals of a height field, n = normalize(-depth dh/dx, -depth dh/dy, 1)
// (x right, y down, z toward the viewer), encoded as colour (n + 1) / 2. Central differences.
#include "lib/sampling.wgsl"

struct Params {
    depth: f32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var heights: texture_2d<f32>;
@group(0) @binding(2) var normals: texture_storage_2d<rgba32float, write>;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if !inside(id, textureDimensions(normals)) {
        return;
    }
    let p = vec2<i32>(id.xy);
    let dx = 0.5 * (load_clamped(heights, p + vec2<i32>(1, 0)).r - load_clamped(heights, p - vec2<i32>(1, 0)).r);
    let dy = 0.5 * (load_clamped(heights, p + vec2<i32>(0, 1)).r - load_clamped(heights, p - vec2<i32>(0, 1)).r);
    let n = normalize(vec3<f32>(-params.depth * dx, -params.depth * dy, 1.0));
    textureStore(normals, p, vec4<f32>(0.5 * (n + vec3<f32>(1.0)), 1.0));
}
