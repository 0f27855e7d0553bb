// Stage 1: one scale per pixel (paper Eq. 6), from the scale space of the tensor J0.
//
//   sigma(p) = integral s^(2 gamma) beta(p, s) ds / integral s^(2 gamma - 1) beta(p, s) ds,
//   beta(p, s) = trace((G_s * J0)(p)).
//
// At gamma = 0.5 this is the beta-weighted mean scale; gamma near 0 biases toward the
// smallest scales, gamma > 1 toward the largest (Lindeberg's gamma-normalisation). The
// integrals run over `scales` geometric samples s_k from s_min to s_max, where
// ds = s d(ln s), so each sum is over s_k^(2 gamma + 1) beta_k and s_k^(2 gamma) beta_k,
// by the trapezoidal rule in ln s.
#include "lib/scale_space.wgsl"

struct Params {
    gamma: f32,
    s_min: f32,
    s_max: f32,
    scales: i32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var tensor: texture_2d<f32>;
@group(0) @binding(2) var scale_space: texture_2d<f32>;
// Scales gamma per pixel; 1 when unconnected.
@group(0) @binding(3) var gamma_map: texture_2d<f32>;
@group(0) @binding(4) var scale: texture_storage_2d<r32float, write>;

// Keeps flat regions defined: with no gradient energy at all, every scale weighs the same.
const BETA_FLOOR: f32 = 1e-12;

// Versions of the tensor: the unblurred one and one per pyramid level, of which a texture
// of at most 32768 pixels a side has 16.
const MAX_VERSIONS: i32 = 17;

// The trace of version `index` of the tensor at pixel `p`: 0 the unblurred tensor, l + 1
// level l of its scale space.
fn version_trace(unblurred: vec4<f32>, p: vec2<i32>, index: i32) -> f32 {
    var t = unblurred;
    if index == 1 {
        t = textureLoad(scale_space, p, 0);
    } else if index > 1 {
        t = scale_space_level(scale_space, vec2<f32>(p) + vec2<f32>(0.5), index - 1);
    }
    return t.x + t.z;
}

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(scale);
    if !inside(id, size) {
        return;
    }
    let p = vec2<i32>(id.xy);
    // The gamma map may have any resolution: read it at the same relative position.
    let map_pos = (vec2<f32>(p) + vec2<f32>(0.5)) * vec2<f32>(textureDimensions(gamma_map)) / vec2<f32>(size);
    let gamma = params.gamma * sample_bilinear(gamma_map, map_pos).r;
    let unblurred = textureLoad(tensor, p, 0);
    let levels = min(i32(textureNumLevels(scale_space)), MAX_VERSIONS - 1);
    let count = max(params.scales, 2);
    let ratio = log(params.s_max / params.s_min) / f32(count - 1);
    // The trace is linear, so the trace of a mix of two versions is the mix of their traces:
    // each version is read once, however many samples fall between the same two levels
    // (12 samples from 0.5 to 8 pixels read 5 versions instead of 24). The samples' scales
    // grow, so the versions they mix only move up: sample k mixes versions
    // `coarser_version` - 1 and `coarser_version`, whose variances bracket s_k^2.
    //
    // The versions are read in a loop of their own before the samples are summed: llvmpipe
    // runs texel reads inside the samples' loop (whose advance from version to version it
    // cannot see is the same for every pixel) about three times slower. A first walk over
    // the samples, without reads, finds the coarsest version the last sample needs. The
    // scales are the same at every pixel, so the levels read are too (uniform control flow,
    // which OpenGL on llvmpipe needs for reads at a level).
    let growth = exp(ratio);
    var last_version = 1;
    var last_variance = 1.0;
    var s = params.s_min;
    for (var k = 0; k < count; k++) {
        if k > 0 {
            s *= growth;
        }
        while s * s > last_variance && last_version < levels {
            last_version++;
            last_variance = scale_space_level_variance(last_version - 1);
        }
    }
    // Up to version 6 (scales to about 35 px; 12 samples to 8 px need 5 versions) the reads
    // are straight-line code, each behind a test that is the same for every pixel: faster on
    // llvmpipe than the loop that takes the rarer coarser ones (scale selection 200 against
    // 225 ms at 1600x1200, the same values to the bit; 16 such tests were slower).
    var traces: array<f32, MAX_VERSIONS>;
    traces[0] = version_trace(unblurred, p, 0);
    traces[1] = version_trace(unblurred, p, 1);
    if last_version <= 6 {
        if last_version >= 2 {
            traces[2] = version_trace(unblurred, p, 2);
        }
        if last_version >= 3 {
            traces[3] = version_trace(unblurred, p, 3);
        }
        if last_version >= 4 {
            traces[4] = version_trace(unblurred, p, 4);
        }
        if last_version >= 5 {
            traces[5] = version_trace(unblurred, p, 5);
        }
        if last_version >= 6 {
            traces[6] = version_trace(unblurred, p, 6);
        }
    } else {
        for (var version = 2; version <= last_version; version++) {
            traces[version] = version_trace(unblurred, p, version);
        }
    }
    var coarser_version = 1;
    var finer = traces[0];
    var coarser = traces[1];
    var finer_variance = 0.0;
    var coarser_variance = 1.0;
    var numerator = 0.0;
    var denominator = 0.0;
    // s_k and s_k^(2 gamma) by one multiplication a sample rather than a power each.
    let weight_growth = pow(growth, 2.0 * gamma);
    s = params.s_min;
    var s_weight = pow(params.s_min, 2.0 * gamma);
    for (var k = 0; k < count; k++) {
        if k > 0 {
            s *= growth;
            s_weight *= weight_growth;
        }
        let v = s * s;
        while v > coarser_variance && coarser_version < levels {
            coarser_version++;
            finer = coarser;
            finer_variance = coarser_variance;
            coarser = traces[coarser_version];
            coarser_variance = scale_space_level_variance(coarser_version - 1);
        }
        // Beyond the coarsest level both ends are the coarsest (t is 1).
        let t = clamp((v - finer_variance) / (coarser_variance - finer_variance), 0.0, 1.0);
        let beta = max(mix(finer, coarser, t), 0.0) + BETA_FLOOR;
        // The trapezoidal rule: the two end samples weigh half. Full end weights bias sigma
        // by 7 to 12 % toward the middle of the range (measured against Eq. 6 integrated over
        // 200 scales, tests/paper_references.rs).
        let end = select(1.0, 0.5, k == 0 || k == count - 1);
        let w = end * s_weight * beta;
        numerator += s * w;
        denominator += w;
    }
    textureStore(scale, p, vec4<f32>(numerator / denominator, 0.0, 0.0, 0.0));
}
