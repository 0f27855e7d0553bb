// Surface slopes m = (-n0 / n2, -n1 / n2) of a screen-space normal map (paper Eq. 1).
// Normals are encoded as colour (n + 1) / 2 with x right, y down, z toward the viewer; n2 is
// kept above 0.05 so that grazing normals give large but finite slopes.
#include "lib/sampling.wgsl"

@group(0) @binding(0) var normals: texture_2d<f32>;
@group(0) @binding(1) var slopes: texture_storage_2d<rg32float, write>;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if !inside(id, textureDimensions(slopes)) {
        return;
    }
    let p = vec2<i32>(id.xy);
    let n = textureLoad(normals, p, 0).xyz * 2.0 - vec3<f32>(1.0);
    let nz = max(n.z, 0.05);
    textureStore(slopes, p, vec4<f32>(-n.x / nz, -n.y / nz, 0.0, 0.0));
}
