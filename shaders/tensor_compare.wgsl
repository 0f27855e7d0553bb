// Two tensor fields compared as the paper's statistical analysis does (Sec. 3.3, Fig. 6).
//
// Orientation similarity: |cos| of the angle between the two major eigenvectors, per pixel,
// averaged over the pixels where both have one (an isotropic tensor, such as a zero one in
// a flat region, has none), weighted by the mask.
//
// Eigenvalue cross-correlation: the normalised (Pearson) correlation of the two maximum
// eigenvalue fields over the mask, with b shifted by every s in [-r, r]^2 and the best one
// kept, since distortion shifts shading patterns (Sec. 3.3). For a shift s, the pixels p
// counted are those inside the mask whose p + s lies inside b; weights w = mask(p).
//
// Passes:
//   sums_pass       level 0 of `sums`: (w, w a, w b, 0), a and b the l_max of a and b at p
//   reduce_sums     a pyramid summed level by level (a mip_chain; once for each pyramid)
//   orientation_pass  the orientation map and level 0 of `orientation_sums`: (w_o |cos|, w_o),
//                   w_o = w where both tensors have a major direction (see DEFINED), else 0
//   tile_sums       for each shift s and each of TILES x TILES tiles of the image, the sums
//                   over the tile of w, w a', w a'^2, w b', w b'^2, w a' b', with a' and b'
//                   centred on the global means (for accuracy in f32), b' read at p + s
//   correlogram_pass  per shift, the tiles summed and the correlation formed
//   best_pass       the best shift, its correlation and the mean orientation similarity
//   correlation_map the per-pixel product of the standardised eigenvalues at the best shift,
//                   whose weighted mean over the counted pixels is the correlation
#include "lib/sampling.wgsl"
#include "lib/tensor.wgsl"

const TILES: i32 = 8;

struct Params {
    max_shift: i32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var a: texture_2d<f32>;
@group(0) @binding(2) var b: texture_2d<f32>;
@group(0) @binding(3) var mask: texture_2d<f32>;
@group(0) @binding(4) var orientation: texture_storage_2d<r32float, write>;
@group(0) @binding(5) var sums_base: texture_storage_2d<rgba32float, write>;
@group(0) @binding(6) var orientation_base: texture_storage_2d<rgba32float, write>;
@group(0) @binding(7) var sums_finer: texture_2d<f32>;
@group(0) @binding(8) var sums_coarser: texture_storage_2d<rgba32float, write>;
@group(0) @binding(9) var sums: texture_2d<f32>;
@group(0) @binding(10) var orientation_sums: texture_2d<f32>;
@group(0) @binding(11) var tiles_out: texture_storage_2d<rgba32float, write>;
@group(0) @binding(12) var cross_tiles_out: texture_storage_2d<rg32float, write>;
@group(0) @binding(13) var tiles: texture_2d<f32>;
@group(0) @binding(14) var cross_tiles: texture_2d<f32>;
@group(0) @binding(15) var correlogram_out: texture_storage_2d<r32float, write>;
@group(0) @binding(16) var correlogram: texture_2d<f32>;
@group(0) @binding(17) var orientation_mean: texture_storage_2d<r32float, write>;
@group(0) @binding(18) var correlation_mean: texture_storage_2d<r32float, write>;
@group(0) @binding(19) var best_shift: texture_storage_2d<rg32float, write>;
@group(0) @binding(20) var moments_out: texture_storage_2d<rgba32float, write>;
@group(0) @binding(21) var moments: texture_2d<f32>;
@group(0) @binding(22) var correlation: texture_storage_2d<r32float, write>;
@group(0) @binding(23) var best_shift_read: texture_2d<f32>;

// The mask at pixel p of `a`, read at the same relative position (it may be any size).
fn weight(p: vec2<i32>) -> f32 {
    let size = vec2<f32>(textureDimensions(a));
    let pos = (vec2<f32>(p) + 0.5) * vec2<f32>(textureDimensions(mask)) / size;
    return clamp(sample_bilinear(mask, pos).r, 0.0, 1.0);
}

fn top(t: texture_2d<f32>) -> vec4<f32> {
    return textureLoad(t, vec2<i32>(0, 0), i32(textureNumLevels(t)) - 1);
}

// A tensor's largest eigenvalue, the quantity correlated; rounding noise (below NOISE) is 0,
// so that a field that is flat but for rounding does not correlate with anything.
fn strength(t: vec4<f32>) -> f32 {
    let l = tensor_max_eigenvalue(t);
    return select(0.0, l, l > NOISE);
}

// Whether b has a pixel at p.
fn in_b(p: vec2<i32>) -> bool {
    let size = vec2<i32>(textureDimensions(b));
    return all(p >= vec2<i32>(0)) && all(p < size);
}

@compute @workgroup_size(8, 8)
fn sums_pass(@builtin(global_invocation_id) id: vec3<u32>) {
    if !inside(id, textureDimensions(sums_base)) {
        return;
    }
    let p = vec2<i32>(id.xy);
    let w = weight(p);
    let la = strength(textureLoad(a, p, 0));
    let lb = select(0.0, strength(textureLoad(b, p, 0)), in_b(p));
    textureStore(sums_base, p, vec4<f32>(w, w * la, w * lb, 0.0));
}

// A tensor has a major direction where its eigenvalues differ by more than DEFINED times
// its field's mean l_max, and by more than NOISE: below that, in flat regions (or a whole
// field that is flat but for rounding), the direction is rounding noise and differs from one
// GPU to the next.
const DEFINED: f32 = 1e-3;
const NOISE: f32 = 1e-14;

@compute @workgroup_size(8, 8)
fn orientation_pass(@builtin(global_invocation_id) id: vec3<u32>) {
    if !inside(id, textureDimensions(orientation)) {
        return;
    }
    let p = vec2<i32>(id.xy);
    let mu = means();
    let ea = tensor_eigen(textureLoad(a, p, 0));
    var similarity = 0.0;
    var w_o = 0.0;
    if in_b(p) {
        let eb = tensor_eigen(textureLoad(b, p, 0));
        let da = ea.l_max - ea.l_min;
        let db = eb.l_max - eb.l_min;
        if da > max(DEFINED * mu.x, NOISE) && db > max(DEFINED * mu.y, NOISE) {
            // |cos| of unit vectors, kept within [0, 1] despite rounding.
            similarity = min(abs(dot(ea.v_max, eb.v_max)), 1.0);
            w_o = weight(p);
        }
    }
    textureStore(orientation, p, vec4<f32>(similarity, 0.0, 0.0, 0.0));
    textureStore(orientation_base, p, vec4<f32>(w_o * similarity, w_o, 0.0, 0.0));
}

fn sum_children(finer: texture_2d<f32>, i: vec2<i32>, coarse: vec2<i32>) -> vec4<f32> {
    let fine = vec2<i32>(textureDimensions(finer));
    let last = last_child(i, coarse, fine);
    var total = vec4<f32>(0.0);
    for (var y = 2 * i.y; y <= last.y; y++) {
        for (var x = 2 * i.x; x <= last.x; x++) {
            total += textureLoad(finer, min(vec2<i32>(x, y), fine - vec2<i32>(1)), 0);
        }
    }
    return total;
}

@compute @workgroup_size(8, 8)
fn reduce_sums(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(sums_coarser);
    if inside(id, size) {
        textureStore(sums_coarser, vec2<i32>(id.xy), sum_children(sums_finer, vec2<i32>(id.xy), vec2<i32>(size)));
    }
}

// The global means of a and b over the mask (0 where the mask is empty).
fn means() -> vec2<f32> {
    let s = top(sums);
    if s.x <= 0.0 {
        return vec2<f32>(0.0);
    }
    return s.yz / s.x;
}

// The shift of correlogram texel k: (k - r).
fn shift_of(k: vec2<i32>) -> vec2<i32> {
    return k - vec2<i32>(params.max_shift);
}

@compute @workgroup_size(8, 8)
fn tile_sums(@builtin(global_invocation_id) id: vec3<u32>) {
    if !inside(id, textureDimensions(tiles_out)) {
        return;
    }
    let k = vec2<i32>(id.xy) / TILES;
    let tile = vec2<i32>(id.xy) % TILES;
    let s = shift_of(k);
    let size = vec2<i32>(textureDimensions(a));
    let start = tile * size / TILES;
    let end = (tile + vec2<i32>(1)) * size / TILES;
    let mu = means();
    var t = vec4<f32>(0.0);
    var c = vec2<f32>(0.0);
    for (var y = start.y; y < end.y; y++) {
        for (var x = start.x; x < end.x; x++) {
            let p = vec2<i32>(x, y);
            let q = p + s;
            if !in_b(q) {
                continue;
            }
            let w = weight(p);
            let da = strength(textureLoad(a, p, 0)) - mu.x;
            let db = strength(textureLoad(b, q, 0)) - mu.y;
            t += w * vec4<f32>(1.0, da, da * da, db);
            c += w * vec2<f32>(db * db, da * db);
        }
    }
    textureStore(tiles_out, vec2<i32>(id.xy), t);
    textureStore(cross_tiles_out, vec2<i32>(id.xy), vec4<f32>(c, 0.0, 0.0));
}

// Mean of a, standard deviation of a, mean of b, standard deviation of b, all centred, and
// the correlation, for the shift at correlogram texel k.
struct Shifted {
    mean_a: f32,
    std_a: f32,
    mean_b: f32,
    std_b: f32,
    correlation: f32,
}

fn shifted(k: vec2<i32>) -> Shifted {
    var t = vec4<f32>(0.0);
    var c = vec2<f32>(0.0);
    for (var y = 0; y < TILES; y++) {
        for (var x = 0; x < TILES; x++) {
            let i = k * TILES + vec2<i32>(x, y);
            t += textureLoad(tiles, i, 0);
            c += textureLoad(cross_tiles, i, 0).xy;
        }
    }
    if t.x <= 0.0 {
        return Shifted(0.0, 0.0, 0.0, 0.0, 0.0);
    }
    let mean_a = t.y / t.x;
    let mean_b = t.w / t.x;
    let var_a = max(t.z / t.x - mean_a * mean_a, 0.0);
    let var_b = max(c.x / t.x - mean_b * mean_b, 0.0);
    let cov = c.y / t.x - mean_a * mean_b;
    let denominator = sqrt(var_a * var_b);
    // Two constant fields do not correlate: 0, never NaN.
    let r = select(0.0, cov / denominator, denominator > 1e-30);
    return Shifted(mean_a, sqrt(var_a), mean_b, sqrt(var_b), r);
}

@compute @workgroup_size(8, 8)
fn correlogram_pass(@builtin(global_invocation_id) id: vec3<u32>) {
    if inside(id, textureDimensions(correlogram_out)) {
        let k = vec2<i32>(id.xy);
        textureStore(correlogram_out, k, vec4<f32>(shifted(k).correlation, 0.0, 0.0, 0.0));
    }
}

@compute @workgroup_size(1, 1)
fn best_pass(@builtin(global_invocation_id) id: vec3<u32>) {
    if !inside(id, textureDimensions(orientation_mean)) {
        return;
    }
    // The best correlation; among equal ones, the smallest shift (scanned from the centre
    // outward ring by ring).
    let r = params.max_shift;
    var best = vec2<i32>(r, r);
    var best_value = textureLoad(correlogram, best, 0).r;
    for (var ring = 1; ring <= r; ring++) {
        for (var y = r - ring; y <= r + ring; y++) {
            for (var x = r - ring; x <= r + ring; x++) {
                if max(abs(x - r), abs(y - r)) != ring {
                    continue;
                }
                let v = textureLoad(correlogram, vec2<i32>(x, y), 0).r;
                if v > best_value {
                    best_value = v;
                    best = vec2<i32>(x, y);
                }
            }
        }
    }
    let o = top(orientation_sums);
    let mean_similarity = select(0.0, o.x / o.y, o.y > 0.0);
    let stats = shifted(best);
    let mu = means();
    textureStore(orientation_mean, vec2<i32>(0), vec4<f32>(mean_similarity, 0.0, 0.0, 0.0));
    textureStore(correlation_mean, vec2<i32>(0), vec4<f32>(best_value, 0.0, 0.0, 0.0));
    textureStore(best_shift, vec2<i32>(0), vec4<f32>(vec2<f32>(shift_of(best)), 0.0, 0.0));
    textureStore(moments_out, vec2<i32>(0), vec4<f32>(mu.x + stats.mean_a, stats.std_a, mu.y + stats.mean_b, stats.std_b));
}

@compute @workgroup_size(8, 8)
fn correlation_map(@builtin(global_invocation_id) id: vec3<u32>) {
    if !inside(id, textureDimensions(correlation)) {
        return;
    }
    let p = vec2<i32>(id.xy);
    let m = textureLoad(moments, vec2<i32>(0), 0);
    let s = vec2<i32>(textureLoad(best_shift_read, vec2<i32>(0), 0).xy);
    let q = p + s;
    var value = 0.0;
    if in_b(q) && m.y > 0.0 && m.w > 0.0 {
        let za = (strength(textureLoad(a, p, 0)) - m.x) / m.y;
        let zb = (strength(textureLoad(b, q, 0)) - m.z) / m.w;
        value = za * zb;
    }
    textureStore(correlation, p, vec4<f32>(value, 0.0, 0.0, 0.0));
}
