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

// The variance of version `index` of the tensor: 0 unblurred, then the pyramid's levels.
fn version_variance(index: i32) -> f32 {
    if index == 0 {
        return 0.0;
    }
    return scale_space_level_variance(index - 1);
}

// The samples' scales: `count` of them, each `growth` times the one before; their weights
// s^(2 gamma) grow by `weight_growth`.
struct Walk {
    count: i32,
    growth: f32,
    weight_growth: f32,
}

// The sums of Eq. 6 so far, and the next sample: its index, scale and weight.
struct Sums {
    k: i32,
    s: f32,
    s_weight: f32,
    numerator: f32,
    denominator: f32,
}

// Adds the samples from `sums.k` on whose variance s^2 is at most `coarser_variance` (every
// one left when `last`), each reading the trace at its scale as the mix of two versions'
// traces, `finer` and `coarser`, whose variances bracket s^2. The trace is linear, so the
// trace of a mix of two versions is the mix of their traces; beyond the coarsest version t
// is 1.
fn add_samples(sums: Sums, walk: Walk, finer: f32, coarser: f32, finer_variance: f32, coarser_variance: f32, last: bool) -> Sums {
    var r = sums;
    loop {
        if r.k >= walk.count {
            break;
        }
        let v = r.s * r.s;
        if v > coarser_variance && !last {
            break;
        }
        let t = clamp((v - finer_variance) / (coarser_variance - finer_variance), 0.0, 1.0);
        let beta = max(mix(finer, coarser, t), 0.0) + BETA_FLOOR;
        // The trapezoidal rule: the two end samples weigh half. Full end weights bias sigma
        // by 7 to 12 % toward the middle of the range (measured against Eq. 6 integrated over
        // 200 scales, tests/paper_references.rs).
        let end = select(1.0, 0.5, r.k == 0 || r.k == walk.count - 1);
        let w = end * r.s_weight * beta;
        r.numerator += r.s * w;
        r.denominator += w;
        r.k++;
        r.s *= walk.growth;
        r.s_weight *= walk.weight_growth;
    }
    return r;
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
    // grow, so the versions they mix only move up: the samples are summed stretch by
    // stretch, each stretch between two consecutive versions.
    //
    // No version is read inside a loop over the samples: llvmpipe runs texel reads inside
    // such a loop (whose advance from version to version it cannot see is the same for every
    // pixel) about three times slower. A first walk over the samples, without reads, finds
    // the coarsest version the last sample needs. The scales are the same at every pixel, so
    // the levels read are too (uniform control flow, which OpenGL on llvmpipe needs for
    // reads at a level).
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
    // s_k and s_k^(2 gamma) by one multiplication a sample rather than a power each.
    let weight_growth = pow(growth, 2.0 * gamma);
    let walk = Walk(count, growth, weight_growth);
    var sums = Sums(0, params.s_min, pow(params.s_min, 2.0 * gamma), 0.0, 0.0);
    // Up to version 6 (scales to about 35 px; 12 samples to 8 px need 5 versions) the reads
    // and the stretches are straight-line code, each behind a test that is the same for
    // every pixel, with the versions' traces in variables rather than an array indexed at
    // run time: faster on llvmpipe (the reads: 200 against 225 ms at 1600x1200; the stretches:
    // 115 to 119 against 129 to 131 ms for the pass), the same values to the bit.
    if last_version <= 6 {
        let t0 = version_trace(unblurred, p, 0);
        let t1 = version_trace(unblurred, p, 1);
        sums = add_samples(sums, walk, t0, t1, 0.0, 1.0, last_version == 1);
        if last_version >= 2 {
            let t2 = version_trace(unblurred, p, 2);
            sums = add_samples(sums, walk, t1, t2, version_variance(1), version_variance(2), last_version == 2);
            if last_version >= 3 {
                let t3 = version_trace(unblurred, p, 3);
                sums = add_samples(sums, walk, t2, t3, version_variance(2), version_variance(3), last_version == 3);
                if last_version >= 4 {
                    let t4 = version_trace(unblurred, p, 4);
                    sums = add_samples(sums, walk, t3, t4, version_variance(3), version_variance(4), last_version == 4);
                    if last_version >= 5 {
                        let t5 = version_trace(unblurred, p, 5);
                        sums = add_samples(sums, walk, t4, t5, version_variance(4), version_variance(5), last_version == 5);
                        if last_version >= 6 {
                            let t6 = version_trace(unblurred, p, 6);
                            sums = add_samples(sums, walk, t5, t6, version_variance(5), version_variance(6), true);
                        }
                    }
                }
            }
        }
    } else {
        var traces: array<f32, MAX_VERSIONS>;
        for (var version = 0; version <= last_version; version++) {
            traces[version] = version_trace(unblurred, p, version);
        }
        for (var version = 1; version <= last_version; version++) {
            sums = add_samples(sums, walk, traces[version - 1], traces[version], version_variance(version - 1), version_variance(version), version == last_version);
        }
    }
    let numerator = sums.numerator;
    let denominator = sums.denominator;
    textureStore(scale, p, vec4<f32>(numerator / denominator, 0.0, 0.0, 0.0));
}
