// A procedural height field: Gaussian bumps on jittered grids of several octaves, each
// octave's cells half the size of the previous one's. With `graded`, the field fades from
// bumps on cells of a quarter of `cell` on the left to bumps on cells of `cell` on the
// right, so that one image holds features of many scales.

struct Params {
    width: i32,
    height: i32,
    cell: f32,
    octaves: i32,
    seed: i32,
    graded: u32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var output: texture_storage_2d<r32float, write>;

// A hash of integer coordinates to [0, 1).
fn hash(c: vec3<i32>) -> f32 {
    var h = u32(c.x) * 73856093u ^ u32(c.y) * 19349663u ^ u32(c.z) * 83492791u;
    h = (h ^ (h >> 13u)) * 1274126177u;
    h = h ^ (h >> 16u);
    return f32(h & 0x00ffffffu) / 16777216.0;
}

fn octave(pos: vec2<f32>, cell: f32, layer: i32) -> f32 {
    let c = vec2<i32>(floor(pos / cell));
    var h = 0.0;
    // Bumps reach 1.2 cells (3 standard deviations of at most 0.4 cell) from a centre that
    // may sit anywhere in its cell: a 5x5 block of cells holds every bump that reaches `pos`.
    for (var j = -2; j <= 2; j++) {
        for (var i = -2; i <= 2; i++) {
            let k = c + vec2<i32>(i, j);
            let salt = layer * 7919 + params.seed * 104729;
            let centre = (vec2<f32>(k) + vec2<f32>(hash(vec3<i32>(k, salt)), hash(vec3<i32>(k, salt + 1)))) * cell;
            let radius = cell * (0.2 + 0.2 * hash(vec3<i32>(k, salt + 2)));
            let amplitude = select(-1.0, 1.0, hash(vec3<i32>(k, salt + 3)) < 0.75) * radius;
            let d = pos - centre;
            h += amplitude * exp(-dot(d, d) / (2.0 * radius * radius));
        }
    }
    return h;
}

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(output);
    if id.x >= size.x || id.y >= size.y {
        return;
    }
    let pos = vec2<f32>(id.xy) + vec2<f32>(0.5);
    var h = 0.0;
    if params.graded != 0u {
        let t = pos.x / f32(size.x);
        h = mix(octave(pos, 0.25 * params.cell, 100), octave(pos, params.cell, 0), t);
        var cell = 0.5 * params.cell;
        for (var o = 1; o < params.octaves; o++) {
            h += t * octave(pos, cell, o);
            cell *= 0.5;
        }
    } else {
        var cell = params.cell;
        for (var o = 0; o < params.octaves; o++) {
            h += octave(pos, cell, o);
            cell *= 0.5;
        }
    }
    textureStore(output, vec2<i32>(id.xy), vec4<f32>(h, 0.0, 0.0, 0.0));
}
