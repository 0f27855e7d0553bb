// Stage 4: the largest eigenvalue of each tensor,
// l_max = (xx + yy + sqrt((xx - yy)^2 + 4 xy^2)) / 2.
#include "lib/sampling.wgsl"
#include "lib/tensor.wgsl"

@group(0) @binding(0) var tensor: texture_2d<f32>;
@group(0) @binding(1) var output: texture_storage_2d<r32float, write>;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if !inside(id, textureDimensions(output)) {
        return;
    }
    let p = vec2<i32>(id.xy);
    textureStore(output, p, vec4<f32>(tensor_max_eigenvalue(textureLoad(tensor, p, 0)), 0.0, 0.0, 0.0));
}
