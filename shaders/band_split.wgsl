// Two scale bands of an image: low = G_sigma * image, read from the image's scale-space
// pyramid (lib/scale_space.wgsl) as the flow-warp stages read theirs, and high = image - low.
// The split is exact whatever the pyramid's approximation of the Gaussian: high + low gives
// the image back to rounding.
alias PyramidTarget = texture_storage_2d<rgba32float, write>;
#include "lib/pyramid_passes.wgsl"

struct Params {
    sigma: f32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var image: texture_2d<f32>;
@group(0) @binding(3) var pyramid: texture_2d<f32>;
@group(0) @binding(4) var low: texture_storage_2d<rgba32float, write>;
@group(0) @binding(5) var high: texture_storage_2d<rgba32float, write>;

@compute @workgroup_size(8, 8)
fn split(@builtin(global_invocation_id) id: vec3<u32>) {
    if !inside(id, textureDimensions(low)) {
        return;
    }
    let p = vec2<i32>(id.xy);
    let own = textureLoad(image, p, 0);
    let blurred = scale_space_sample(own, pyramid, p, params.sigma);
    textureStore(low, p, blurred);
    // Alpha stays with the low band, so that low is an ordinary image and high adds to it.
    textureStore(high, p, vec4<f32>(own.rgb - blurred.rgb, 0.0));
}
