// Shading of a normal map by a lit sphere (Sloan et al. 2001): each pixel takes the matcap's
// colour where the sphere has the same normal, read bilinearly at ((n + 1) / 2) * size.
#include "lib/sampling.wgsl"

@group(0) @binding(0) var normals: texture_2d<f32>;
@group(0) @binding(1) var matcap: texture_2d<f32>;
@group(0) @binding(2) var output: texture_storage_2d<rgba32float, write>;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if !inside(id, textureDimensions(output)) {
        return;
    }
    let p = vec2<i32>(id.xy);
    let encoded = textureLoad(normals, p, 0).xy;
    let c = sample_bilinear(matcap, encoded * vec2<f32>(textureDimensions(matcap)));
    textureStore(output, p, vec4<f32>(c.rgb, 1.0));
}
