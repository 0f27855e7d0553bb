// Helpers for the visualisation nodes: a colour map, HSV, white noise, and the min/max
// reduction that lets a view normalise by the field's range.
#include "lib/sampling.wgsl"

// A sequential colour map from dark blue through magenta and orange to pale yellow, linear
// RGB, interpolated between five stops. t in [0, 1].
fn colour_map(t: f32) -> vec3<f32> {
    let x = clamp(t, 0.0, 1.0) * 4.0;
    let i = min(u32(x), 3u);
    let f = x - f32(i);
    var a: vec3<f32>;
    var b: vec3<f32>;
    switch i {
        case 0u: { a = vec3<f32>(0.002, 0.002, 0.02); b = vec3<f32>(0.06, 0.02, 0.25); }
        case 1u: { a = vec3<f32>(0.06, 0.02, 0.25); b = vec3<f32>(0.45, 0.05, 0.30); }
        case 2u: { a = vec3<f32>(0.45, 0.05, 0.30); b = vec3<f32>(0.95, 0.30, 0.04); }
        default: { a = vec3<f32>(0.95, 0.30, 0.04); b = vec3<f32>(0.98, 0.92, 0.45); }
    }
    return mix(a, b, f);
}

// A diverging map for signed fields, t in [0, 1] with 0.5 at zero: blue below, white at
// zero, red above (linear RGB).
fn diverging_map(t: f32) -> vec3<f32> {
    let x = clamp(t, 0.0, 1.0) * 2.0 - 1.0;
    let blue = vec3<f32>(0.02, 0.08, 0.55);
    let red = vec3<f32>(0.60, 0.02, 0.02);
    return select(mix(vec3<f32>(1.0), blue, -x), mix(vec3<f32>(1.0), red, x), x >= 0.0);
}

// HSV to linear RGB, all in [0, 1].
fn hsv(h: f32, s: f32, v: f32) -> vec3<f32> {
    // Hue 0 red, 1/3 green, 2/3 blue.
    let k = vec3<f32>(3.0, 2.0, 1.0) / 3.0;
    let q = abs(fract(vec3<f32>(h) + k) * 6.0 - vec3<f32>(3.0));
    return v * mix(vec3<f32>(1.0), clamp(q - vec3<f32>(1.0), vec3<f32>(0.0), vec3<f32>(1.0)), s);
}

// White noise in [0, 1) per integer pixel.
fn noise(p: vec2<i32>) -> f32 {
    var h = u32(p.x) * 374761393u + u32(p.y) * 668265263u;
    h = (h ^ (h >> 13u)) * 1274126177u;
    h = h ^ (h >> 16u);
    return f32(h & 0x00ffffffu) / 16777216.0;
}

// Noise at a continuous position, bilinearly, so that line integrals are smooth.
fn noise_bilinear(pos: vec2<f32>) -> f32 {
    let q = pos - vec2<f32>(0.5);
    let b = floor(q);
    let f = q - b;
    let i = vec2<i32>(b);
    let top = mix(noise(i), noise(i + vec2<i32>(1, 0)), f.x);
    let bottom = mix(noise(i + vec2<i32>(0, 1)), noise(i + vec2<i32>(1, 1)), f.x);
    return mix(top, bottom, f.y);
}

// (min, max) over the texels of the finer level `finer` that texel `i` of the next level
// covers: 2x2, plus the extra row or column when the finer size is odd.
fn range_reduce(finer: texture_2d<f32>, i: vec2<i32>, coarse_size: vec2<u32>) -> vec2<f32> {
    let fine = vec2<i32>(textureDimensions(finer));
    var lo = 3.4e38;
    var hi = -3.4e38;
    let last = last_child(i, vec2<i32>(coarse_size), fine);
    for (var y = 2 * i.y; y <= last.y; y++) {
        for (var x = 2 * i.x; x <= last.x; x++) {
            let r = textureLoad(finer, min(vec2<i32>(x, y), fine - vec2<i32>(1)), 0).xy;
            lo = min(lo, r.x);
            hi = max(hi, r.y);
        }
    }
    return vec2<f32>(lo, hi);
}

// The (min, max) at the top of a range pyramid.
fn range_of(pyramid: texture_2d<f32>) -> vec2<f32> {
    return textureLoad(pyramid, vec2<i32>(0, 0), i32(textureNumLevels(pyramid)) - 1).xy;
}
