// The (min, max) reduction that lets a view normalise by its field's range: the view's own
// `range_base` writes (v, v) per pixel to level 0 of a Vector pyramid through `range_dst`,
// then `range_reduce_level` (a `mip_chain` over it) takes min and max level by level;
// `range_of` reads the result at the top.
#include "lib/visualize.wgsl"

@group(0) @binding(20) var range_src: texture_2d<f32>;
@group(0) @binding(21) var range_dst: texture_storage_2d<rg32float, write>;

@compute @workgroup_size(8, 8)
fn range_reduce_level(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(range_dst);
    if inside(id, size) {
        textureStore(range_dst, vec2<i32>(id.xy), vec4<f32>(range_reduce(range_src, vec2<i32>(id.xy), size), 0.0, 0.0));
    }
}
