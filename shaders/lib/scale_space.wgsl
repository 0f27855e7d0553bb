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

// Set by the runtime on devices that read wrong values at a texture level that varies
// between neighbouring pixels (zeros, on Mesa's llvmpipe through OpenGL): the levels are then
// read in a loop over all of them, whose counter is the same for every pixel. Elsewhere the
// direct read is used, which is much faster.
override uniform_level_reads: bool = false;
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

// Building a level from the one below it, in two 1-D passes (`separable` in the manifest:
// no workgroup barriers, which llvmpipe runs slowly). A coarse texel's centre falls between
// fine texels 2i and 2i + 1, and the step Gaussian reaches SCALE_SPACE_STEP_TAPS fine texels
// each side: fine texels 2i - 5 ... 2i + 6. Along `axis` (1, 0), texel `p` of a scratch
// texture of the coarse width and the fine height is made from the finer level; along
// (0, 1), texel `p` of the level from the scratch.
fn scale_space_step_weight(k: i32) -> f32 {
    let o = f32(k) - 0.5;
    return exp(-o * o / (2.0 * SCALE_SPACE_STEP_SIGMA * SCALE_SPACE_STEP_SIGMA));
}

fn scale_space_reduce(src: texture_2d<f32>, p: vec2<i32>, axis: vec2<i32>) -> vec4<f32> {
    // 2 p along the axis, p across it.
    let centre = p + p * axis;
    var sum = vec4<f32>(0.0);
    var total = 0.0;
    for (var k = 1 - SCALE_SPACE_STEP_TAPS; k <= SCALE_SPACE_STEP_TAPS; k++) {
        let w = scale_space_step_weight(k);
        sum += w * load_clamped(src, centre + k * axis);
        total += w;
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
    if hardware_bilinear {
        let uv = pos / exp2(f32(l)) / vec2<f32>(level_size(pyramid, l));
        return textureSampleLevel(pyramid, bilinear_sampler, uv, f32(l));
    }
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

// Which two versions of the field a read at variance `v` mixes, and how: `finer` and
// `coarser` are pyramid levels, -1 standing for the unblurred field, and the read is
// mix(finer, coarser, t). Beyond the coarsest level both are the coarsest (the best there
// is).
struct ScaleSpaceMix {
    finer: i32,
    coarser: i32,
    t: f32,
}

fn scale_space_mix(v: f32, levels: i32) -> ScaleSpaceMix {
    if v <= 1.0 {
        return ScaleSpaceMix(-1, 0, v);
    }
    var l = 0;
    loop {
        if l + 1 >= levels || scale_space_level_variance(l + 1) >= v {
            break;
        }
        l++;
    }
    if l + 1 >= levels {
        return ScaleSpaceMix(levels - 1, levels - 1, 0.0);
    }
    let v0 = scale_space_level_variance(l);
    let v1 = scale_space_level_variance(l + 1);
    return ScaleSpaceMix(l, l + 1, (v - v0) / (v1 - v0));
}

// The field at full-resolution pixel `p` blurred by a Gaussian of standard deviation `sigma`
// pixels. `unblurred` is the field's own value at `p`.
fn scale_space_sample(unblurred: vec4<f32>, pyramid: texture_2d<f32>, p: vec2<i32>, sigma: f32) -> vec4<f32> {
    let levels = i32(textureNumLevels(pyramid));
    return scale_space_sample_mix(unblurred, pyramid, p, scale_space_mix(sigma * sigma, levels));
}

// The same, with the versions to mix already chosen (for several reads at one scale).
fn scale_space_sample_mix(unblurred: vec4<f32>, pyramid: texture_2d<f32>, p: vec2<i32>, m: ScaleSpaceMix) -> vec4<f32> {
    if m.finer < 0 {
        return mix(unblurred, textureLoad(pyramid, p, 0), m.t);
    }
    let pos = vec2<f32>(p) + vec2<f32>(0.5);
    if m.finer == m.coarser {
        return scale_space_level(pyramid, pos, m.finer);
    }
    if !uniform_level_reads {
        return mix(scale_space_level(pyramid, pos, m.finer), scale_space_level(pyramid, pos, m.coarser), m.t);
    }
    let levels = i32(textureNumLevels(pyramid));
    var finer = vec4<f32>(0.0);
    var coarser = vec4<f32>(0.0);
    for (var k = 0; k < levels; k++) {
        if k == m.finer {
            finer = scale_space_level(pyramid, pos, k);
        } else if k == m.coarser {
            coarser = scale_space_level(pyramid, pos, k);
        }
    }
    return mix(finer, coarser, m.t);
}
