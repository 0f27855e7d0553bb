// Symmetric 2x2 tensors stored as (xx, xy, yy, _) and their eigen decomposition.

struct Eigen {
    // Largest and smallest eigenvalues.
    l_max: f32,
    l_min: f32,
    // Unit eigenvectors: the dominant orientation (across isophotes) and the one along them.
    v_max: vec2<f32>,
    v_min: vec2<f32>,
}

fn tensor_eigen(t: vec4<f32>) -> Eigen {
    let a = t.x;
    let b = t.y;
    let c = t.z;
    let root = sqrt((a - c) * (a - c) + 4.0 * b * b);
    let l_max = 0.5 * (a + c + root);
    let l_min = 0.5 * (a + c - root);
    // (l_max - c, b) and (b, l_max - a) both solve (T - l_max I) v = 0; take the longer one
    // for accuracy. An isotropic tensor has no preferred orientation: report x.
    let u = vec2<f32>(l_max - c, b);
    let w = vec2<f32>(b, l_max - a);
    var v = select(w, u, dot(u, u) >= dot(w, w));
    let len = length(v);
    if len > 1e-20 {
        v = v / len;
    } else {
        v = vec2<f32>(1.0, 0.0);
    }
    return Eigen(l_max, l_min, v, vec2<f32>(-v.y, v.x));
}

fn tensor_max_eigenvalue(t: vec4<f32>) -> f32 {
    return 0.5 * (t.x + t.z + sqrt((t.x - t.z) * (t.x - t.z) + 4.0 * t.y * t.y));
}

// (l_max - l_min) / (l_max + l_min): 0 when isotropic, 1 for a single orientation.
fn tensor_anisotropy(e: Eigen) -> f32 {
    let total = e.l_max + e.l_min;
    if total <= 1e-20 {
        return 0.0;
    }
    return clamp((e.l_max - e.l_min) / total, 0.0, 1.0);
}

fn outer(g: vec2<f32>) -> vec4<f32> {
    return vec4<f32>(g.x * g.x, g.x * g.y, g.y * g.y, 0.0);
}
