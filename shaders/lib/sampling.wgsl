// Texel access shared by node shaders.
//
// Every texture in warpgraph is 32-bit float, which WebGPU filters only with an optional
// feature, and most GPUs filter with 8-bit weights, too coarse for the stages: shaders fetch
// with textureLoad and interpolate themselves. Where the device has the feature and filters
// in floating point (measured when its context is made, crates/runtime/src/filtering.rs),
// the runtime sets `hardware_bilinear` and a bilinear read is one filtered sample through
// `bilinear_sampler` instead: about a third faster on llvmpipe, and the same values within
// the rounding of the normalised coordinate (1e-7 of the texture's size, in pixels).
// Continuous coordinates are in pixels with pixel (i, j) centred at (i + 0.5, j + 0.5).
// Reads outside the texture clamp to the nearest edge texel.

override hardware_bilinear: bool = false;
@group(0) @binding(31) var bilinear_sampler: sampler;

fn load_clamped(t: texture_2d<f32>, p: vec2<i32>) -> vec4<f32> {
    let last = vec2<i32>(textureDimensions(t)) - vec2<i32>(1);
    return textureLoad(t, clamp(p, vec2<i32>(0), last), 0);
}

// The size of mip level `level`, from level 0's: each level halves, rounding down, to no
// less than 1. (Derived rather than queried: Mesa's llvmpipe answers a size query whose level
// differs between invocations of a SIMD group with one invocation's level for all.)
fn level_size(t: texture_2d<f32>, level: i32) -> vec2<i32> {
    return max(vec2<i32>(textureDimensions(t)) >> vec2<u32>(u32(level)), vec2<i32>(1));
}

fn load_clamped_level(t: texture_2d<f32>, p: vec2<i32>, level: i32) -> vec4<f32> {
    let last = level_size(t, level) - vec2<i32>(1);
    return textureLoad(t, clamp(p, vec2<i32>(0), last), level);
}

// Bilinear interpolation at a continuous position `pos` (pixels, centres at +0.5).
fn sample_bilinear(t: texture_2d<f32>, pos: vec2<f32>) -> vec4<f32> {
    if hardware_bilinear {
        return textureSampleLevel(t, bilinear_sampler, pos / vec2<f32>(textureDimensions(t)), 0.0);
    }
    let q = pos - vec2<f32>(0.5);
    let base = floor(q);
    let f = q - base;
    let i = vec2<i32>(base);
    // The four texels' columns and rows clamped once: the same texels as four
    // `load_clamped` calls, with one size query instead of four.
    let last = vec2<i32>(textureDimensions(t)) - vec2<i32>(1);
    let lo = clamp(i, vec2<i32>(0), last);
    let hi = clamp(i + vec2<i32>(1), vec2<i32>(0), last);
    let a = textureLoad(t, lo, 0);
    let b = textureLoad(t, vec2<i32>(hi.x, lo.y), 0);
    let c = textureLoad(t, vec2<i32>(lo.x, hi.y), 0);
    let d = textureLoad(t, hi, 0);
    return mix(mix(a, b, f.x), mix(c, d, f.x), f.y);
}

// The last finer texel (inclusive) that texel `i` of the next, coarser pyramid level covers,
// its first being 2 i: 2x2 texels, and the finer level's last row or column too for the
// coarse level's last when the finer size is odd.
fn last_child(i: vec2<i32>, coarse: vec2<i32>, fine: vec2<i32>) -> vec2<i32> {
    return select(2 * i + vec2<i32>(1), fine - vec2<i32>(1), i == coarse - vec2<i32>(1));
}

// An invocation id is inside a storage texture of `size` texels.
fn inside(id: vec3<u32>, size: vec2<u32>) -> bool {
    return id.x < size.x && id.y < size.y;
}
