// Per-pixel arithmetic between two colour images, or an image and a constant, times a gain.
#include "lib/sampling.wgsl"

struct Params {
    operation: u32,
    gain: f32,
    value: vec4<f32>,
}

struct PassInfo {
    connected: u32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<uniform> pass_info: PassInfo;
@group(0) @binding(2) var a: texture_2d<f32>;
@group(0) @binding(3) var b: texture_2d<f32>;
@group(0) @binding(4) var output: texture_storage_2d<rgba32float, write>;

// Bit of input `b` in `pass_info.connected` (inputs in manifest order: a, b).
const B_CONNECTED: u32 = 2u;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(output);
    if !inside(id, size) {
        return;
    }
    let p = vec2<i32>(id.xy);
    let x = textureLoad(a, p, 0);
    var y = params.value;
    if (pass_info.connected & B_CONNECTED) != 0u {
        y = load_clamped(b, p);
    }
    var r: vec4<f32>;
    switch params.operation {
        case 0u: { r = x + y; }
        case 1u: { r = x - y; }
        case 2u: { r = x * y; }
        // Division by zero gives zero rather than infinities that would poison later stages.
        case 3u: { r = select(x / y, vec4<f32>(0.0), y == vec4<f32>(0.0)); }
        case 4u: { r = min(x, y); }
        case 5u: { r = max(x, y); }
        default: { r = abs(x - y); }
    }
    textureStore(output, p, r * params.gain);
}
