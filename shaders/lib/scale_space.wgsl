// A Gaussian scale space stored as a mip pyramid, built in constant time per pixel whatever
// the largest scale, and read at any per-pixel scale.
//
// Level 0 holds the field blurred by a Gaussian of sigma 1 at full resolution; level l
// holds it blurred by sigma 2^l (in full-resolution pixels) at 1/2^l resolution. Each level
// is made from the one below by a Gaussian of sigma sqrt(3) (in that level's pixels), which
// takes the scale from 2^(l-1) to 2^l, sampled at the centres of the coarser grid.
//
// Reading scale s at a full-resolution pixel mixes the two levels whose variances bracket
// s^2 so that the mixture has variance s^2 exactly. Reading level l >= 1 back at full
// resolution interpolates bilinearly, which adds the variance of a tent of width 2^l,
// (2^l)^2 / 6; the bracketing uses those effective variances. Below sigma 1 the mix is
// between the unblurred field (variance 0) and level 0.
#include "lib/sampling.wgsl"

// sqrt(3), the step from one level to the next, and the taps it needs each side.
const SCALE_SPACE_STEP_SIGMA: f32 = 1.7320508;
const SCALE_SPACE_STEP_TAPS: i32 = 6;

// Level 0 is a Gaussian of sigma 1 (7 taps a side) at full resolution, made in two 1-D
// passes: along `axis` (1, 0) into a temporary, then along (0, 1). These are its weights.
fn scale_space_base_weight(k: i32) -> f32 {
    return exp(-0.5 * f32(k * k));
}

fn scale_space_base(src: texture_2d<f32>, p: vec2<i32>, axis: vec2<i32>) -> vec4<f32> {
    var sum = vec4<f32>(0.0);
    var total = 0.0;
    for (var k = -3; k <= 3; k++) {
        let w = scale_space_base_weight(k);
        sum += w * load_clamped(src, p + k * axis);
        total += w;
    }
    return sum / total;
}

// Texel `i` of a level from the level below it (`finer`, bound to that single level).
// The coarse texel's centre falls between fine texels 2i and 2i + 1.
fn scale_space_reduce(finer: texture_2d<f32>, i: vec2<i32>) -> vec4<f32> {
    let inv_two_var = 1.0 / (2.0 * SCALE_SPACE_STEP_SIGMA * SCALE_SPACE_STEP_SIGMA);
    var sum = vec4<f32>(0.0);
    var total = 0.0;
    for (var j = 1 - SCALE_SPACE_STEP_TAPS; j <= SCALE_SPACE_STEP_TAPS; j++) {
        let oy = f32(j) - 0.5;
        let wy = exp(-oy * oy * inv_two_var);
        for (var k = 1 - SCALE_SPACE_STEP_TAPS; k <= SCALE_SPACE_STEP_TAPS; k++) {
            let ox = f32(k) - 0.5;
            let w = wy * exp(-ox * ox * inv_two_var);
            sum += w * load_clamped(finer, 2 * i + vec2<i32>(k, j));
            total += w;
        }
    }
    return sum / total;
}

// Effective variance of level `l` read back at full resolution.
fn scale_space_level_variance(l: i32) -> f32 {
    if l == 0 {
        return 1.0;
    }
    let s2 = exp2(2.0 * f32(l));
    return s2 * (7.0 / 6.0);
}

// Level `l` of `pyramid` at full-resolution continuous position `pos` (pixel centres at
// +0.5), bilinearly.
fn scale_space_level(pyramid: texture_2d<f32>, pos: vec2<f32>, l: i32) -> vec4<f32> {
    let q = pos / exp2(f32(l)) - vec2<f32>(0.5);
    let base = floor(q);
    let f = q - base;
    let i = vec2<i32>(base);
    let a = load_clamped_level(pyramid, i, l);
    let b = load_clamped_level(pyramid, i + vec2<i32>(1, 0), l);
    let c = load_clamped_level(pyramid, i + vec2<i32>(0, 1), l);
    let d = load_clamped_level(pyramid, i + vec2<i32>(1, 1), l);
    return mix(mix(a, b, f.x), mix(c, d, f.x), f.y);
}

// The field at full-resolution pixel `p` blurred by a Gaussian of standard deviation `sigma`
// pixels. `unblurred` is the field's own value at `p`.
fn scale_space_sample(unblurred: vec4<f32>, pyramid: texture_2d<f32>, p: vec2<i32>, sigma: f32) -> vec4<f32> {
    let v = sigma * sigma;
    if v <= 1.0 {
        return mix(unblurred, textureLoad(pyramid, p, 0), v);
    }
    let levels = i32(textureNumLevels(pyramid));
    let pos = vec2<f32>(p) + vec2<f32>(0.5);
    var l = 0;
    loop {
        if l + 1 >= levels || scale_space_level_variance(l + 1) >= v {
            break;
        }
        l++;
    }
    if l + 1 >= levels {
        // Beyond the coarsest level: the coarsest is the best there is.
        return scale_space_level(pyramid, pos, levels - 1);
    }
    let v0 = scale_space_level_variance(l);
    let v1 = scale_space_level_variance(l + 1);
    let t = (v - v0) / (v1 - v0);
    return mix(scale_space_level(pyramid, pos, l), scale_space_level(pyramid, pos, l + 1), t);
}
