// Resampling to another size. Downscaling averages every input pixel under the output
// pixel's footprint, weighted by overlap (an exact box filter, so no aliasing); upscaling
// interpolates bilinearly.
#include "lib/sampling.wgsl"

@group(0) @binding(0) var input: texture_2d<f32>;
@group(0) @binding(1) var output: texture_storage_2d<rgba32float, write>;

// Overlap of [a0, a1) with the unit interval [i, i + 1).
fn overlap(a0: f32, a1: f32, i: f32) -> f32 {
    return max(0.0, min(a1, i + 1.0) - max(a0, i));
}

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let out_size = textureDimensions(output);
    if !inside(id, out_size) {
        return;
    }
    let in_size = vec2<f32>(textureDimensions(input));
    let scale = in_size / vec2<f32>(out_size);
    let p = vec2<f32>(id.xy);
    // Footprint of the output pixel in input pixels.
    let lo = p * scale;
    let hi = (p + vec2<f32>(1.0)) * scale;
    var r: vec4<f32>;
    if scale.x <= 1.0 && scale.y <= 1.0 {
        r = sample_bilinear(input, (p + vec2<f32>(0.5)) * scale);
    } else {
        // Along an axis that is upscaled the footprint is under a pixel: take the pixel under
        // its centre there, and the box average along the other axis.
        let centre = (p + vec2<f32>(0.5)) * scale;
        let x0 = select(floor(centre.x), floor(lo.x), scale.x > 1.0);
        let x1 = select(floor(centre.x), ceil(hi.x) - 1.0, scale.x > 1.0);
        let y0 = select(floor(centre.y), floor(lo.y), scale.y > 1.0);
        let y1 = select(floor(centre.y), ceil(hi.y) - 1.0, scale.y > 1.0);
        var sum = vec4<f32>(0.0);
        var total = 0.0;
        for (var y = y0; y <= y1; y += 1.0) {
            let wy = select(1.0, overlap(lo.y, hi.y, y), scale.y > 1.0);
            for (var x = x0; x <= x1; x += 1.0) {
                let wx = select(1.0, overlap(lo.x, hi.x, x), scale.x > 1.0);
                sum += wx * wy * load_clamped(input, vec2<i32>(i32(x), i32(y)));
                total += wx * wy;
            }
        }
        r = sum / total;
    }
    textureStore(output, vec2<i32>(id.xy), r);
}
