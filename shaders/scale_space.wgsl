// The scale space of a tensor field as a mip pyramid (see lib/scale_space.wgsl). Shared by
// the scale-space and scale-selection nodes.
#include "lib/scale_space.wgsl"

@group(0) @binding(0) var src: texture_2d<f32>;
@group(0) @binding(1) var dst: texture_storage_2d<rgba32float, write>;

// Level 0 of the pyramid along x (into a temporary), then along y.
@compute @workgroup_size(8, 8)
fn base_x(@builtin(global_invocation_id) id: vec3<u32>) {
    if inside(id, textureDimensions(dst)) {
        textureStore(dst, vec2<i32>(id.xy), scale_space_base(src, vec2<i32>(id.xy), vec2<i32>(1, 0)));
    }
}

@compute @workgroup_size(8, 8)
fn base_y(@builtin(global_invocation_id) id: vec3<u32>) {
    if inside(id, textureDimensions(dst)) {
        textureStore(dst, vec2<i32>(id.xy), scale_space_base(src, vec2<i32>(id.xy), vec2<i32>(0, 1)));
    }
}

@compute @workgroup_size(8, 8)
fn reduce(@builtin(workgroup_id) group: vec3<u32>, @builtin(local_invocation_id) local: vec3<u32>) {
    let value = scale_space_reduce_tile(src, group.xy, local.xy);
    let id = vec3<u32>(group.xy * SCALE_SPACE_TILE + local.xy, 0u);
    if inside(id, textureDimensions(dst)) {
        textureStore(dst, vec2<i32>(id.xy), value);
    }
}
