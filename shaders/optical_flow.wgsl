// Motion between two frames by pyramidal Lucas-Kanade (Bouguet 2001), coarse to fine.
//
// Each frame becomes a pyramid of four images, each holding (luminance, d/dx, d/dy) at its
// own resolution (1, 1/2, 1/4, 1/8): level 0 from the frame, each coarser level the 2x2
// mean of the finer one. The flow is then estimated at the coarsest level and refined one
// level finer at a time, each level at its own resolution (so the whole costs about 4/3 of
// level 0): a pixel starts from the coarser level's flow, scaled, and takes `iterations`
// Lucas-Kanade steps over a (2 radius + 1)^2 window, with the previous frame sampled where
// its estimate says and the gradient the mean of both frames' (the symmetric form). The
// result says where each pixel of the current frame was in the previous one:
//     current(x) ~ previous(x + flow(x)).
// A small ridge keeps flat regions at zero motion; a step is clamped to 2 pixels.
#include "lib/sampling.wgsl"
#include "lib/color.wgsl"

struct Params {
    iterations: i32,
    radius: i32,
}

// The coarsest level starts from no motion.
override COARSEST: bool = false;

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var frame: texture_2d<f32>;
@group(0) @binding(2) var level_out: texture_storage_2d<rgba32float, write>;
@group(0) @binding(3) var finer: texture_2d<f32>;
@group(0) @binding(4) var current_level: texture_2d<f32>;
@group(0) @binding(5) var previous_level: texture_2d<f32>;
@group(0) @binding(6) var coarser_flow: texture_2d<f32>;
@group(0) @binding(7) var flow_out: texture_storage_2d<rg32float, write>;

fn frame_luminance(p: vec2<i32>) -> f32 {
    return luminance(load_clamped(frame, p).rgb);
}

// Level 0 of a frame (read at the same relative place, should it differ in size).
@compute @workgroup_size(8, 8)
fn prepare(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(level_out);
    if !inside(id, size) {
        return;
    }
    let p = vec2<i32>(id.xy);
    var l: f32;
    var g: vec2<f32>;
    if all(textureDimensions(frame) == size) {
        l = frame_luminance(p);
        g = 0.5 * vec2<f32>(
            frame_luminance(p + vec2<i32>(1, 0)) - frame_luminance(p - vec2<i32>(1, 0)),
            frame_luminance(p + vec2<i32>(0, 1)) - frame_luminance(p - vec2<i32>(0, 1)),
        );
    } else {
        let ratio = vec2<f32>(textureDimensions(frame)) / vec2<f32>(size);
        let pos = (vec2<f32>(p) + vec2<f32>(0.5)) * ratio;
        l = luminance(sample_bilinear(frame, pos).rgb);
        g = 0.5 * vec2<f32>(
            luminance(sample_bilinear(frame, pos + vec2<f32>(ratio.x, 0.0)).rgb) - luminance(sample_bilinear(frame, pos - vec2<f32>(ratio.x, 0.0)).rgb),
            luminance(sample_bilinear(frame, pos + vec2<f32>(0.0, ratio.y)).rgb) - luminance(sample_bilinear(frame, pos - vec2<f32>(0.0, ratio.y)).rgb),
        );
    }
    textureStore(level_out, p, vec4<f32>(l, g, 0.0));
}

// The 2x2 mean of the finer level's luminance around coarse pixel `q`.
fn mean_of_finer(q: vec2<i32>) -> f32 {
    let f = 2 * q;
    return 0.25 * (load_clamped(finer, f).r + load_clamped(finer, f + vec2<i32>(1, 0)).r
        + load_clamped(finer, f + vec2<i32>(0, 1)).r + load_clamped(finer, f + vec2<i32>(1, 1)).r);
}

// A coarser level: luminance, and its gradient in this level's pixels.
@compute @workgroup_size(8, 8)
fn reduce(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = vec2<i32>(textureDimensions(level_out));
    if !inside(id, vec2<u32>(size)) {
        return;
    }
    let q = vec2<i32>(id.xy);
    let last = size - vec2<i32>(1);
    textureStore(level_out, q, vec4<f32>(
        mean_of_finer(q),
        0.5 * (mean_of_finer(clamp(q + vec2<i32>(1, 0), vec2<i32>(0), last)) - mean_of_finer(clamp(q - vec2<i32>(1, 0), vec2<i32>(0), last))),
        0.5 * (mean_of_finer(clamp(q + vec2<i32>(0, 1), vec2<i32>(0), last)) - mean_of_finer(clamp(q - vec2<i32>(0, 1), vec2<i32>(0), last))),
        0.0,
    ));
}

// Keeps the system solvable where the window has no texture.
const RIDGE: f32 = 1e-6;

// One level: the coarser level's flow, scaled, refined by `iterations` steps.
@compute @workgroup_size(8, 8)
fn solve(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(flow_out);
    if !inside(id, size) {
        return;
    }
    let p = vec2<i32>(id.xy);
    var d = vec2<f32>(0.0);
    if !COARSEST {
        let ratio = vec2<f32>(textureDimensions(coarser_flow)) / vec2<f32>(size);
        let coarse = sample_bilinear(coarser_flow, (vec2<f32>(p) + vec2<f32>(0.5)) * ratio).xy;
        d = coarse / ratio;
    }
    let r = clamp(params.radius, 1, 7);
    let centre = vec2<f32>(p) + vec2<f32>(0.5);
    for (var k = 0; k < clamp(params.iterations, 1, 8); k++) {
        var a = vec3<f32>(0.0);
        var b = vec2<f32>(0.0);
        for (var j = -r; j <= r; j++) {
            for (var i = -r; i <= r; i++) {
                let here = load_clamped(current_level, p + vec2<i32>(i, j)).xyz;
                let there = sample_bilinear(previous_level, centre + vec2<f32>(f32(i), f32(j)) + d).xyz;
                let g = 0.5 * (here.yz + there.yz);
                let e = here.x - there.x;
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
        let length_ = length(step);
        if length_ > 2.0 {
            step *= 2.0 / length_;
        }
        d += step;
    }
    textureStore(flow_out, p, vec4<f32>(d, 0.0, 0.0));
}
