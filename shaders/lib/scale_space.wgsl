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

// Building a level from the one below it (bound alone as `finer`). A coarse texel's centre
// falls between fine texels 2i and 2i + 1, and the step Gaussian reaches
// SCALE_SPACE_STEP_TAPS fine texels each side: fine texels 2i - 5 ... 2i + 6. A workgroup
// makes an 8x8 tile of coarse texels: it loads the 26x26 fine texels they need once into
// workgroup memory, filters them along x into a 26x8 block, then along y. That is the same
// separable filter as a 12x12 window per texel at a sixth of the reads.
const SCALE_SPACE_TILE: u32 = 8u;
const SCALE_SPACE_SPAN: u32 = 26u;

var<workgroup> scale_space_fine: array<vec4<f32>, 676>;
var<workgroup> scale_space_rows: array<vec4<f32>, 208>;

fn scale_space_step_weight(k: i32) -> f32 {
    let o = f32(k) - 0.5;
    return exp(-o * o / (2.0 * SCALE_SPACE_STEP_SIGMA * SCALE_SPACE_STEP_SIGMA));
}

// The coarse texel of this invocation (`group` * 8 + `local`). Call it from uniform
// control flow with an 8x8 workgroup: it synchronises the workgroup.
fn scale_space_reduce_tile(finer: texture_2d<f32>, group: vec2<u32>, local: vec2<u32>) -> vec4<f32> {
    let thread = local.y * SCALE_SPACE_TILE + local.x;
    let origin = vec2<i32>(group * SCALE_SPACE_TILE) * 2 - vec2<i32>(SCALE_SPACE_STEP_TAPS - 1);
    for (var n = thread; n < SCALE_SPACE_SPAN * SCALE_SPACE_SPAN; n += 64u) {
        let at = vec2<i32>(vec2<u32>(n % SCALE_SPACE_SPAN, n / SCALE_SPACE_SPAN));
        scale_space_fine[n] = load_clamped(finer, origin + at);
    }
    workgroupBarrier();
    var total = 0.0;
    for (var k = 1 - SCALE_SPACE_STEP_TAPS; k <= SCALE_SPACE_STEP_TAPS; k++) {
        total += scale_space_step_weight(k);
    }
    for (var n = thread; n < SCALE_SPACE_SPAN * SCALE_SPACE_TILE; n += 64u) {
        let row = n / SCALE_SPACE_TILE;
        let column = n % SCALE_SPACE_TILE;
        var sum = vec4<f32>(0.0);
        for (var k = 1 - SCALE_SPACE_STEP_TAPS; k <= SCALE_SPACE_STEP_TAPS; k++) {
            let x = u32(i32(2u * column) + k + SCALE_SPACE_STEP_TAPS - 1);
            sum += scale_space_step_weight(k) * scale_space_fine[row * SCALE_SPACE_SPAN + x];
        }
        scale_space_rows[n] = sum / total;
    }
    workgroupBarrier();
    var sum = vec4<f32>(0.0);
    for (var k = 1 - SCALE_SPACE_STEP_TAPS; k <= SCALE_SPACE_STEP_TAPS; k++) {
        let y = u32(i32(2u * local.y) + k + SCALE_SPACE_STEP_TAPS - 1);
        sum += scale_space_step_weight(k) * scale_space_rows[y * SCALE_SPACE_TILE + local.x];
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
    if !uniform_level_reads {
        return mix(scale_space_level(pyramid, pos, l), scale_space_level(pyramid, pos, l + 1), t);
    }
    var finer = vec4<f32>(0.0);
    var coarser = vec4<f32>(0.0);
    for (var k = 0; k < levels; k++) {
        if k == l {
            finer = scale_space_level(pyramid, pos, k);
        } else if k == l + 1 {
            coarser = scale_space_level(pyramid, pos, k);
        }
    }
    return mix(finer, coarser, t);
}
