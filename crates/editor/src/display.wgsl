// The editor's preview: a linear colour image (a node's output, or a view node's picture of
// it) converted to sRGB-encoded RGBA8, which egui draws as is. Left of `split` (a fraction of
// the width) shows `before` instead, read at the same relative position, for before/after
// comparisons. The picture may be smaller than the port (a thumbnail), which is then read at
// the nearest pixel. Both sides are inspected alike: one channel (or the luminance) as grey, an
// exposure gain, and a range [low, high] stretched to [0, 1]. A mask being painted may be laid
// over the picture in red. Transparent pixels are shown over a checkerboard.
#include "lib/color.wgsl"

struct Params {
    split: f32,
    has_before: u32,
    // 0 RGB, 1 red, 2 green, 3 blue, 4 alpha, 5 luminance (Rec. 709).
    channel: u32,
    gain: f32,
    low: f32,
    high: f32,
    has_overlay: u32,
    pad: u32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var shown: texture_2d<f32>;
@group(0) @binding(2) var before: texture_2d<f32>;
@group(0) @binding(3) var picture: texture_storage_2d<rgba8unorm, write>;
@group(0) @binding(4) var overlay: texture_2d<f32>;

fn at_relative(t: texture_2d<f32>, relative: vec2<f32>) -> vec4<f32> {
    let size = vec2<f32>(textureDimensions(t));
    let q = clamp(vec2<i32>(relative * size), vec2<i32>(0), vec2<i32>(size) - vec2<i32>(1));
    return textureLoad(t, q, 0);
}

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(picture);
    if id.x >= size.x || id.y >= size.y {
        return;
    }
    let p = vec2<i32>(id.xy);
    let relative = (vec2<f32>(id.xy) + vec2<f32>(0.5)) / vec2<f32>(size);
    // Read at the same relative position: the picture may be smaller (a node thumbnail).
    var c = at_relative(shown, relative);
    if params.has_before != 0u && relative.x < params.split {
        c = at_relative(before, relative);
    }
    let lit = c.rgb * params.gain;
    var rgb = lit;
    var alpha = c.a;
    switch params.channel {
        case 1u: { rgb = vec3<f32>(lit.r); alpha = 1.0; }
        case 2u: { rgb = vec3<f32>(lit.g); alpha = 1.0; }
        case 3u: { rgb = vec3<f32>(lit.b); alpha = 1.0; }
        case 4u: { rgb = vec3<f32>(c.a); alpha = 1.0; }
        case 5u: { rgb = vec3<f32>(dot(lit, vec3<f32>(0.2126, 0.7152, 0.0722))); alpha = 1.0; }
        default: {}
    }
    rgb = (rgb - vec3<f32>(params.low)) / max(params.high - params.low, 1e-12);
    let checker = select(0.35, 0.55, ((id.x / 8u) + (id.y / 8u)) % 2u == 0u);
    var shown_rgb = mix(vec3<f32>(checker), clamp(rgb, vec3<f32>(0.0), vec3<f32>(1.0)), clamp(alpha, 0.0, 1.0));
    if params.has_overlay != 0u {
        let m = clamp(at_relative(overlay, relative).r, 0.0, 1.0);
        shown_rgb = mix(shown_rgb, vec3<f32>(1.0, 0.08, 0.08), 0.4 * m);
    }
    textureStore(picture, p, vec4<f32>(linear_to_srgb(shown_rgb), 1.0));
}
