// A lit sphere (matcap) image: a sphere seen from the front, shaded by a directional light
// with diffuse, Blinn-Phong specular and ambient terms, optionally striped with `bands` bands
// of the diffuse term to give the high-frequency shading functions of the paper's Fig. 4.
// Pixel (u, v) holds the shading of the normal (x, y, sqrt(1 - x^2 - y^2)), x and y in
// [-1, 1] across the image (y down); outside the disc the rim's shading is repeated.

struct Params {
    size: i32,
    light: vec4<f32>,
    diffuse: vec4<f32>,
    specular: vec4<f32>,
    ambient: vec4<f32>,
    shininess: f32,
    bands: i32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var output: texture_storage_2d<rgba32float, write>;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(output);
    if id.x >= size.x || id.y >= size.y {
        return;
    }
    var xy = (vec2<f32>(id.xy) + vec2<f32>(0.5)) / vec2<f32>(size) * 2.0 - vec2<f32>(1.0);
    let r = length(xy);
    if r > 0.999 {
        xy = xy / r * 0.999;
    }
    let n = vec3<f32>(xy, sqrt(max(0.0, 1.0 - dot(xy, xy))));
    let l = normalize(params.light.xyz);
    var diffuse = max(dot(n, l), 0.0);
    if params.bands > 0 {
        diffuse = 0.5 + 0.5 * sin(diffuse * f32(params.bands) * 6.2831853);
    }
    let h = normalize(l + vec3<f32>(0.0, 0.0, 1.0));
    let specular = pow(max(dot(n, h), 0.0), params.shininess);
    let rgb = params.ambient.rgb + diffuse * params.diffuse.rgb + specular * params.specular.rgb;
    textureStore(output, vec2<i32>(id.xy), vec4<f32>(rgb, 1.0));
}
