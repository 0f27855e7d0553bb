// One scale for every pixel, in place of scale selection (paper Table 1 and Fig. 13).

struct Params {
    sigma: f32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var scale: texture_storage_2d<r32float, write>;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(scale);
    if id.x < size.x && id.y < size.y {
        textureStore(scale, vec2<i32>(id.xy), vec4<f32>(params.sigma, 0.0, 0.0, 0.0));
    }
}
