// Stage 8: smoothing of the warp, D = G_sigma(p) * D, read from the displacement's scale
// space. Smoothing displacements (not absolute coordinates) keeps the identity exact at the
// borders. `strength` multiplies the scale (0 leaves the warp as it is).
alias PyramidTarget = texture_storage_2d<rg32float, write>;
#include "lib/pyramid_passes.wgsl"

struct Params {
    strength: f32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var warp: texture_2d<f32>;
@group(0) @binding(3) var pyramid: texture_2d<f32>;
@group(0) @binding(4) var scale: texture_2d<f32>;
@group(0) @binding(5) var output: texture_storage_2d<rg32float, write>;

@compute @workgroup_size(8, 8)
fn smoothing(@builtin(global_invocation_id) id: vec3<u32>) {
    if !inside(id, textureDimensions(output)) {
        return;
    }
    let p = vec2<i32>(id.xy);
    let sigma = params.strength * load_clamped(scale, p).r;
    textureStore(output, p, scale_space_sample(textureLoad(warp, p, 0), pyramid, p, sigma));
}
