// Stage 2: the structure tensor at each pixel's own scale, T(p) = (G_sigma(p) * J0)(p), read
// from the tensor's scale space.
#include "lib/scale_space.wgsl"

@group(0) @binding(0) var tensor: texture_2d<f32>;
@group(0) @binding(1) var scale_space: texture_2d<f32>;
@group(0) @binding(2) var scale: texture_2d<f32>;
@group(0) @binding(3) var output: texture_storage_2d<rgba32float, write>;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if !inside(id, textureDimensions(output)) {
        return;
    }
    let p = vec2<i32>(id.xy);
    let sigma = load_clamped(scale, p).r;
    textureStore(output, p, scale_space_sample(textureLoad(tensor, p, 0), scale_space, p, sigma));
}
