// Stage 8: smoothing of the warp, D = G_sigma(p) * D, read from the displacement's scale
// space. Smoothing displacements (not absolute coordinates) keeps the identity exact at the
// borders. `strength` multiplies the scale (0 leaves the warp as it is).
#include "lib/scale_space.wgsl"

struct Params {
    strength: f32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var warp: texture_2d<f32>;
@group(0) @binding(2) var dst: texture_storage_2d<rg32float, write>;
@group(0) @binding(3) var pyramid: texture_2d<f32>;
@group(0) @binding(4) var scale: texture_2d<f32>;
@group(0) @binding(5) var output: texture_storage_2d<rg32float, write>;
@group(0) @binding(6) var src: texture_2d<f32>;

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
@compute @workgroup_size(8, 8)
fn smoothing(@builtin(global_invocation_id) id: vec3<u32>) {
    if !inside(id, textureDimensions(output)) {
        return;
    }
    let p = vec2<i32>(id.xy);
    let sigma = params.strength * load_clamped(scale, p).r;
    textureStore(output, p, scale_space_sample(textureLoad(warp, p, 0), pyramid, p, sigma));
}
