// Motion between two frames by pyramidal Lucas-Kanade (Bouguet 2001), coarse to fine.
//
// Both frames' luminance is reduced into mip pyramids (2x2 means). The flow is kept at
// full resolution, in full-resolution pixels, and refined `iterations` times per level
// from level `levels - 1` down to 0: at level l, each pixel solves the 2x2 Lucas-Kanade
// system over a (2 radius + 1)^2 window around its position at that level, with the
// previous frame sampled where the current estimate says, and adds the step. The result
// says where each pixel of the current frame was in the previous one:
//     current(x) ~ previous(x + flow(x)).
// Gradients are the mean of both frames' at the matched places (the symmetric form, which
// converges in fewer steps than either frame's alone); a small ridge term keeps flat
// regions at zero motion.
#include "lib/sampling.wgsl"
#include "lib/color.wgsl"

struct Params {
    levels: i32,
    iterations: i32,
    radius: i32,
}

struct PassInfo {
    iteration: u32,
    iterations: u32,
    level: u32,
    levels: u32,
    connected: u32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<uniform> pass_info: PassInfo;
@group(0) @binding(2) var current: texture_2d<f32>;
@group(0) @binding(3) var previous: texture_2d<f32>;
@group(0) @binding(4) var current_pyramid: texture_2d<f32>;
@group(0) @binding(5) var previous_pyramid: texture_2d<f32>;
@group(0) @binding(6) var luma_dst: texture_storage_2d<r32float, write>;
@group(0) @binding(7) var finer: texture_2d<f32>;
@group(0) @binding(8) var coarser: texture_storage_2d<r32float, write>;
@group(0) @binding(9) var flow_in: texture_2d<f32>;
@group(0) @binding(10) var flow_out: texture_storage_2d<rg32float, write>;

@compute @workgroup_size(8, 8)
fn luma_current(@builtin(global_invocation_id) id: vec3<u32>) {
    if inside(id, textureDimensions(luma_dst)) {
        let p = vec2<i32>(id.xy);
        textureStore(luma_dst, p, vec4<f32>(luminance(textureLoad(current, p, 0).rgb)));
    }
}

@compute @workgroup_size(8, 8)
fn luma_previous(@builtin(global_invocation_id) id: vec3<u32>) {
    if inside(id, textureDimensions(luma_dst)) {
        let p = vec2<i32>(id.xy);
        // The previous frame may differ in size (a cut): read it at the same relative place.
        let pos = (vec2<f32>(p) + vec2<f32>(0.5)) * vec2<f32>(textureDimensions(previous)) / vec2<f32>(textureDimensions(luma_dst));
        textureStore(luma_dst, p, vec4<f32>(luminance(sample_bilinear(previous, pos).rgb)));
    }
}

// One level of a pyramid: the mean of the 2x2 finer texels (a lone edge row or column is
// repeated).
@compute @workgroup_size(8, 8)
fn reduce(@builtin(global_invocation_id) id: vec3<u32>) {
    if inside(id, textureDimensions(coarser)) {
        let q = 2 * vec2<i32>(id.xy);
        let v = load_clamped(finer, q) + load_clamped(finer, q + vec2<i32>(1, 0))
            + load_clamped(finer, q + vec2<i32>(0, 1)) + load_clamped(finer, q + vec2<i32>(1, 1));
        textureStore(coarser, vec2<i32>(id.xy), 0.25 * v);
    }
}

// Bilinear read of level `level` at a continuous position of that level.
fn sample_level(t: texture_2d<f32>, pos: vec2<f32>, level: i32) -> f32 {
    let q = pos - vec2<f32>(0.5);
    let base = floor(q);
    let f = q - base;
    let i = vec2<i32>(base);
    let a = load_clamped_level(t, i, level).r;
    let b = load_clamped_level(t, i + vec2<i32>(1, 0), level).r;
    let c = load_clamped_level(t, i + vec2<i32>(0, 1), level).r;
    let d = load_clamped_level(t, i + vec2<i32>(1, 1), level).r;
    return mix(mix(a, b, f.x), mix(c, d, f.x), f.y);
}

const RIDGE: f32 = 1e-6;

// Central differences of bilinear reads, pixels of `level`.
fn gradient(t: texture_2d<f32>, q: vec2<f32>, level: i32) -> vec2<f32> {
    return 0.5 * vec2<f32>(
        sample_level(t, q + vec2<f32>(1.0, 0.0), level) - sample_level(t, q - vec2<f32>(1.0, 0.0), level),
        sample_level(t, q + vec2<f32>(0.0, 1.0), level) - sample_level(t, q - vec2<f32>(0.0, 1.0), level),
    );
}

// The Lucas-Kanade step at `level` for the pixel at `centre` (a position of that level)
// from the displacement `d` (pixels of that level).
fn lucas_kanade_step(centre: vec2<f32>, d: vec2<f32>, level: i32) -> vec2<f32> {
    var a = vec3<f32>(0.0);
    var b = vec2<f32>(0.0);
    let r = clamp(params.radius, 1, 7);
    for (var j = -r; j <= r; j++) {
        for (var i = -r; i <= r; i++) {
            let q = centre + vec2<f32>(f32(i), f32(j));
            let g = 0.5 * (gradient(current_pyramid, q, level) + gradient(previous_pyramid, q + d, level));
            let e = sample_level(current_pyramid, q, level) - sample_level(previous_pyramid, q + d, level);
            a += vec3<f32>(g.x * g.x, g.x * g.y, g.y * g.y);
            b += g * e;
        }
    }
    let n = f32((2 * r + 1) * (2 * r + 1));
    let ridge = RIDGE * n + 1e-3 * (a.x + a.z);
    let det = (a.x + ridge) * (a.z + ridge) - a.y * a.y;
    var step = vec2<f32>(0.0);
    if det > 1e-12 {
        step = vec2<f32>((a.z + ridge) * b.x - a.y * b.y, (a.x + ridge) * b.y - a.y * b.x) / det;
    }
    // A step beyond two pixels of this level is noise, not motion.
    let size = length(step);
    if size > 2.0 {
        step *= 2.0 / size;
    }
    return step;
}

// One dispatch per level, coarsest first (the pass repeats `levels` times); each pixel's
// refinements use only its own estimate, so they loop here.
@compute @workgroup_size(8, 8)
fn refine(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(flow_out);
    if !inside(id, size) {
        return;
    }
    let p = vec2<i32>(id.xy);
    let top = clamp(params.levels, 1, i32(textureNumLevels(current_pyramid))) - 1;
    let level = max(top - i32(pass_info.iteration), 0);
    var flow = vec2<f32>(0.0);
    if pass_info.iteration > 0u {
        flow = textureLoad(flow_in, p, 0).xy;
    }
    let scale = f32(1 << u32(level));
    let centre = (vec2<f32>(p) + vec2<f32>(0.5)) / scale;
    var d = flow / scale;
    for (var k = 0; k < clamp(params.iterations, 1, 8); k++) {
        d += lucas_kanade_step(centre, d, level);
    }
    textureStore(flow_out, p, vec4<f32>(d * scale, 0.0, 0.0));
}
