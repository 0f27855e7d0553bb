// A recursive filter over frames, along the motion: the previous frame's result, fetched
// where each pixel was (x + motion(x)), is mixed into this frame's by `blend`. Where the
// two frames disagree there (an occlusion, a cut, a motion the flow missed), the history
// is trusted less: its weight falls as exp(-(difference / tolerance)^2) of the frames'
// luminance at the matched places.
//
// Every input may have its own resolution; each is read at the same relative position,
// and the motion (pixels of its own texture) is rescaled to each texture's pixels.
#include "lib/sampling.wgsl"
#include "lib/color.wgsl"

struct Params {
    blend: f32,
    tolerance: f32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var current: texture_2d<f32>;
@group(0) @binding(2) var previous: texture_2d<f32>;
@group(0) @binding(3) var motion: texture_2d<f32>;
@group(0) @binding(4) var image: texture_2d<f32>;
@group(0) @binding(5) var previous_image: texture_2d<f32>;
@group(0) @binding(6) var output: texture_storage_2d<rg32float, write>;

// `uv` (0..1) in pixels of `t`.
fn at(t: texture_2d<f32>, uv: vec2<f32>) -> vec2<f32> {
    return uv * vec2<f32>(textureDimensions(t));
}

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(output);
    if !inside(id, size) {
        return;
    }
    let p = vec2<i32>(id.xy);
    let uv = (vec2<f32>(p) + vec2<f32>(0.5)) / vec2<f32>(size);
    let m = sample_bilinear(motion, at(motion, uv)).xy / vec2<f32>(textureDimensions(motion));
    let before = uv + m;
    let now = textureLoad(current, p, 0).xy;
    let carried = sample_bilinear(previous, at(previous, before)).xy;
    let difference = luminance(sample_bilinear(image, at(image, uv)).rgb)
        - luminance(sample_bilinear(previous_image, at(previous_image, before)).rgb);
    let trust = exp(-pow(difference / max(params.tolerance, 1e-4), 2.0));
    // A place that was outside the previous frame has no history.
    let within = all(before >= vec2<f32>(0.0)) && all(before <= vec2<f32>(1.0));
    let w = select(0.0, clamp(params.blend, 0.0, 0.99) * trust, within);
    textureStore(output, p, vec4<f32>(mix(now, carried, w), 0.0, 0.0));
}
