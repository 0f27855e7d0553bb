// The passes that build a scale-space pyramid (lib/scale_space.wgsl), for any storage
// format: the including shader declares
//     alias PyramidTarget = texture_storage_2d<FORMAT, write>;
// and its manifest runs `pyramid_base_x` (field -> a full-size temporary),
// `pyramid_base_y` (temporary -> level 0) and `pyramid_reduce` (a `mip_chain` over the
// pyramid), binding `pyramid_src` and `pyramid_dst` to those textures.
#requires PyramidTarget
#include "lib/scale_space.wgsl"

@group(0) @binding(20) var pyramid_src: texture_2d<f32>;
@group(0) @binding(21) var pyramid_dst: PyramidTarget;

@compute @workgroup_size(8, 8)
fn pyramid_base_x(@builtin(global_invocation_id) id: vec3<u32>) {
    if inside(id, textureDimensions(pyramid_dst)) {
        let p = vec2<i32>(id.xy);
        textureStore(pyramid_dst, p, scale_space_base(pyramid_src, p, vec2<i32>(1, 0)));
    }
}

@compute @workgroup_size(8, 8)
fn pyramid_base_y(@builtin(global_invocation_id) id: vec3<u32>) {
    if inside(id, textureDimensions(pyramid_dst)) {
        let p = vec2<i32>(id.xy);
        textureStore(pyramid_dst, p, scale_space_base(pyramid_src, p, vec2<i32>(0, 1)));
    }
}

@compute @workgroup_size(8, 8)
fn pyramid_reduce(@builtin(workgroup_id) group: vec3<u32>, @builtin(local_invocation_id) local: vec3<u32>) {
    let value = scale_space_reduce_tile(pyramid_src, group.xy, local.xy);
    let id = vec3<u32>(group.xy * SCALE_SPACE_TILE + local.xy, 0u);
    if inside(id, textureDimensions(pyramid_dst)) {
        textureStore(pyramid_dst, vec2<i32>(id.xy), value);
    }
}
