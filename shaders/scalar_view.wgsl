// A scalar field as colour: the colour map (or grey) over [min, max], taken from the field
// itself when `auto_range` is on; or the diverging map, white at zero, blue below and red
// above, full colour at the range's larger magnitude.
#include "lib/range_passes.wgsl"

struct Params {
    auto_range: u32,
    low: f32,
    high: f32,
    map: u32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var value: texture_2d<f32>;
@group(0) @binding(4) var range: texture_2d<f32>;
@group(0) @binding(5) var output: texture_storage_2d<rgba32float, write>;

@compute @workgroup_size(8, 8)
fn range_base(@builtin(global_invocation_id) id: vec3<u32>) {
    if inside(id, textureDimensions(range_dst)) {
        let v = textureLoad(value, vec2<i32>(id.xy), 0).r;
        textureStore(range_dst, vec2<i32>(id.xy), vec4<f32>(v, v, 0.0, 0.0));
    }
}

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if !inside(id, textureDimensions(output)) {
        return;
    }
    var r = vec2<f32>(params.low, params.high);
    if params.auto_range != 0u {
        r = range_of(range);
    }
    let v = textureLoad(value, vec2<i32>(id.xy), 0).r;
    var rgb: vec3<f32>;
    if params.map == 2u {
        // Symmetric about zero: the range's larger magnitude maps to full colour.
        let m = max(max(abs(r.x), abs(r.y)), 1e-30);
        rgb = diverging_map(0.5 + 0.5 * v / m);
    } else {
        let t = (v - r.x) / max(r.y - r.x, 1e-30);
        rgb = select(colour_map(t), vec3<f32>(clamp(t, 0.0, 1.0)), params.map == 1u);
    }
    textureStore(output, vec2<i32>(id.xy), vec4<f32>(rgb, 1.0));
}
