// The editor's preview: a linear colour image (a node's output, or a view node's picture of
// it) converted to sRGB-encoded RGBA8, which egui draws as is. Left of `split` (a fraction of
// the width) shows `before` instead, read at the same relative position, for before/after
// comparisons. Transparent pixels are shown over a checkerboard.
#include "lib/color.wgsl"

struct Params {
    split: f32,
    has_before: u32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var shown: texture_2d<f32>;
@group(0) @binding(2) var before: texture_2d<f32>;
@group(0) @binding(3) var picture: texture_storage_2d<rgba8unorm, write>;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(picture);
    if id.x >= size.x || id.y >= size.y {
        return;
    }
    let p = vec2<i32>(id.xy);
    let relative = (vec2<f32>(id.xy) + vec2<f32>(0.5)) / vec2<f32>(size);
    var c = textureLoad(shown, p, 0);
    if params.has_before != 0u && relative.x < params.split {
        let bsize = vec2<f32>(textureDimensions(before));
        let q = clamp(vec2<i32>(relative * bsize), vec2<i32>(0), vec2<i32>(bsize) - vec2<i32>(1));
        c = textureLoad(before, q, 0);
    }
    let checker = select(0.35, 0.55, ((id.x / 8u) + (id.y / 8u)) % 2u == 0u);
    let rgb = mix(vec3<f32>(checker), c.rgb, clamp(c.a, 0.0, 1.0));
    textureStore(picture, p, vec4<f32>(linear_to_srgb(rgb), 1.0));
}
