// Stage 9: composition, out(p) = I(p + m(p) D(p)), sampled bilinearly. The displacement may
// come from a lower analysis resolution: it is read at the same relative position and
// scaled to the image's pixels. The optional grey mask (1 when unconnected) is read the same
// way, so it may have any resolution too.
#include "lib/sampling.wgsl"

@group(0) @binding(0) var image: texture_2d<f32>;
@group(0) @binding(1) var warp: texture_2d<f32>;
@group(0) @binding(2) var mask: texture_2d<f32>;
@group(0) @binding(3) var output: texture_storage_2d<rgba32float, write>;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = vec2<f32>(textureDimensions(output));
    if !inside(id, textureDimensions(output)) {
        return;
    }
    let pos = vec2<f32>(id.xy) + vec2<f32>(0.5);
    let warp_size = vec2<f32>(textureDimensions(warp));
    let to_image = size / warp_size;
    let d = sample_bilinear(warp, pos / to_image).xy * to_image;
    let m = sample_bilinear(mask, pos * vec2<f32>(textureDimensions(mask)) / size).r;
    textureStore(output, vec2<i32>(id.xy), sample_bilinear(image, pos + m * d));
}
