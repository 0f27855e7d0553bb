// Stage 6: the guiding flow, the normalised gradient of the adapted eigenvalue at each
// pixel's scale: v = grad (G_sigma(p) * l~)(p) (a first-order Gaussian derivative, taken as
// central differences of the blurred field read from its scale space), f = v / |v|, and
// f = 0 where |v| < 1e-6 (l~ is standardised, so that is flat).
alias PyramidTarget = texture_storage_2d<r32float, write>;
#include "lib/pyramid_passes.wgsl"

@group(0) @binding(0) var value: texture_2d<f32>;
@group(0) @binding(2) var pyramid: texture_2d<f32>;
@group(0) @binding(3) var scale: texture_2d<f32>;
@group(0) @binding(4) var flow: texture_storage_2d<rg32float, write>;

// The field at `q` blurred as `m` says (the pixel's scale: the same for its four
// neighbours, so the versions to mix are chosen once).
fn blurred(q: vec2<i32>, m: ScaleSpaceMix) -> f32 {
    var unblurred = vec4<f32>(0.0);
    if m.finer < 0 {
        unblurred = load_clamped(value, q);
    }
    return scale_space_sample_mix(unblurred, pyramid, q, m).r;
}

@compute @workgroup_size(8, 8)
fn gradient(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(flow);
    if !inside(id, size) {
        return;
    }
    let p = vec2<i32>(id.xy);
    let sigma = load_clamped(scale, p).r;
    let m = scale_space_mix(sigma * sigma, i32(textureNumLevels(pyramid)));
    let last = vec2<i32>(size) - vec2<i32>(1);
    let east = min(p + vec2<i32>(1, 0), last);
    let west = max(p - vec2<i32>(1, 0), vec2<i32>(0));
    let south = min(p + vec2<i32>(0, 1), last);
    let north = max(p - vec2<i32>(0, 1), vec2<i32>(0));
    // One-sided at the borders: divide by the distance actually spanned.
    let v = vec2<f32>(
        (blurred(east, m) - blurred(west, m)) / f32(max(east.x - west.x, 1)),
        (blurred(south, m) - blurred(north, m)) / f32(max(south.y - north.y, 1)),
    );
    let len = length(v);
    var f = vec2<f32>(0.0);
    if len >= 1e-6 {
        f = v / len;
    }
    textureStore(flow, p, vec4<f32>(f, 0.0, 0.0));
}
