// The passes that build a scale-space pyramid (lib/scale_space.wgsl), for any storage
// format: the including shader declares
//     alias PyramidTarget = texture_storage_2d<FORMAT, write>;
// and its manifest runs `pyramid_base_x` (field -> a full-size temporary),
// `pyramid_base_y` (temporary -> level 0) and `pyramid_reduce` (a `separable` `mip_chain`
// over the pyramid), binding `pyramid_src` and `pyramid_dst` to those textures.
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

// Which of the two 1-D passes of a level this dispatch is: 0 along x, 1 along y.
struct PyramidPassInfo {
    iteration: u32,
}

@group(0) @binding(22) var<uniform> pass_info: PyramidPassInfo;

@compute @workgroup_size(8, 8)
fn pyramid_reduce(@builtin(global_invocation_id) id: vec3<u32>) {
    if inside(id, textureDimensions(pyramid_dst)) {
        let p = vec2<i32>(id.xy);
        let axis = select(vec2<i32>(0, 1), vec2<i32>(1, 0), pass_info.iteration == 0u);
        textureStore(pyramid_dst, p, scale_space_reduce(pyramid_src, p, axis));
    }
}
