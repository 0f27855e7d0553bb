// Linear blend of two colour images, weighted by a parameter times an optional mask.
#include "lib/sampling.wgsl"

struct Params {
    amount: f32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var a: texture_2d<f32>;
@group(0) @binding(2) var b: texture_2d<f32>;
// Unconnected, the runtime binds a 1x1 texture holding the manifest's default (1).
@group(0) @binding(3) var mask: texture_2d<f32>;
@group(0) @binding(4) var output: texture_storage_2d<rgba32float, write>;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(output);
    if !inside(id, size) {
        return;
    }
    let p = vec2<i32>(id.xy);
    let t = params.amount * load_clamped(mask, p).r;
    textureStore(output, p, mix(textureLoad(a, p, 0), load_clamped(b, p), t));
}
