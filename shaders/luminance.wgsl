// Luminance of a linear colour image.
#include "lib/color.wgsl"

@group(0) @binding(0) var input: texture_2d<f32>;
@group(0) @binding(1) var output: texture_storage_2d<r32float, write>;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(output);
    if id.x >= size.x || id.y >= size.y {
        return;
    }
    let c = textureLoad(input, vec2<i32>(id.xy), 0);
    textureStore(output, vec2<i32>(id.xy), vec4<f32>(luminance(c.rgb), 0.0, 0.0, 0.0));
}
