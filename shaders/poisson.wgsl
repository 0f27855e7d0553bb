// Heights from slopes by Poisson reconstruction (Perez et al. 2003, as the paper's Sec. 4.3
// uses it), solved by multigrid.
//
// The heights u minimise the squared difference between their differences across every
// face inside the image and the slopes there (the mean of the two pixels' slopes):
//     sum over faces (u_q - u_p - g_pq)^2.
// Its normal equations are the Poisson equation A u = f with Neumann borders: A u at p is
// the sum over p's neighbours inside the image of (u_q - u_p), and f, the divergence, the
// sum of the slopes g_pq leaving p. Heights are defined up to a constant; `finish` fixes it.
//
// The solver runs V(1,1) cycles: one damped Jacobi step (weight OMEGA) before and one after
// each coarse-grid correction, on a cell-centred pyramid (each coarse cell the sum of its
// 2x2 finer cells, 3 at an odd edge; corrections interpolated bilinearly back). The coarse
// operator is A on the coarse grid: summing the residual makes it consistent without any
// scale factor. One cycle divides the residual by 1.7 to 3.4 (measured on an odd-sized field). At every coarse level the
// correction starts from zero, so its first Jacobi step needs only the right-hand side and
// is folded into the passes on either side of it:
//   smooth_solution    u1 = u + one Jacobi step                        (level 0)
//   residual_base      r0 = f - A u1                                   (level 0)
//   restrict_residual  f_l = the sum over the children of f_{l-1} - A e_{l-1}, with
//                      e_{l-1} the first step from zero (levels 1 up; at level 1 the
//                      children are r0, smoothed already)
//   prolong            e_l = one Jacobi step from e_l's first step plus e_{l+1}
//                      interpolated (from the level below the coarsest down to 0; the 1x1
//                      top level is the free constant, 0)
//   apply_correction   u = u1 + e_0
#include "lib/sampling.wgsl"

const OMEGA: f32 = 0.8;

struct Params {
    offset: u32,
}

struct PassInfo {
    level: u32,
    levels: u32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<uniform> pass_info: PassInfo;
@group(0) @binding(2) var slopes: texture_2d<f32>;
@group(0) @binding(3) var divergence_out: texture_storage_2d<r32float, write>;
@group(0) @binding(5) var divergence: texture_2d<f32>;
@group(0) @binding(6) var solution: texture_2d<f32>;
@group(0) @binding(7) var smoothed_out: texture_storage_2d<r32float, write>;
@group(0) @binding(8) var smoothed: texture_2d<f32>;
@group(0) @binding(9) var rhs_base: texture_storage_2d<r32float, write>;
@group(0) @binding(10) var rhs_finer: texture_2d<f32>;
@group(0) @binding(11) var rhs_coarser: texture_storage_2d<r32float, write>;
@group(0) @binding(12) var rhs: texture_2d<f32>;
@group(0) @binding(13) var correction_coarser: texture_2d<f32>;
@group(0) @binding(14) var correction_out: texture_storage_2d<r32float, write>;
@group(0) @binding(15) var correction: texture_2d<f32>;
@group(0) @binding(16) var solution_out: texture_storage_2d<r32float, write>;
@group(0) @binding(17) var sums_base: texture_storage_2d<rg32float, write>;
@group(0) @binding(18) var sums_finer: texture_2d<f32>;
@group(0) @binding(19) var sums_coarser: texture_storage_2d<rg32float, write>;
@group(0) @binding(20) var sums: texture_2d<f32>;
@group(0) @binding(21) var heights: texture_storage_2d<r32float, write>;
@group(0) @binding(22) var residual: texture_storage_2d<r32float, write>;

// The k-th of the four neighbour steps: +x, -x, +y, -y (arithmetic rather than a constant
// array, which Mesa indexes slowly).
fn neighbour_step(k: i32) -> vec2<i32> {
    let sign = 1 - 2 * (k & 1);
    return select(vec2<i32>(0, sign), vec2<i32>(sign, 0), k < 2);
}

fn in_grid(q: vec2<i32>, size: vec2<i32>) -> bool {
    return all(q >= vec2<i32>(0)) && all(q < size);
}

// How many neighbours p has inside a grid of `size`: minus the diagonal of A.
fn neighbour_count(p: vec2<i32>, size: vec2<i32>) -> f32 {
    var n = 0.0;
    for (var k = 0; k < 4; k++) {
        n += select(0.0, 1.0, in_grid(p + neighbour_step(k), size));
    }
    return n;
}

// (A u)(p) on level `level` of `t`, a grid of `size`.
fn apply_a(t: texture_2d<f32>, level: i32, p: vec2<i32>, size: vec2<i32>) -> f32 {
    let centre = textureLoad(t, p, level).r;
    var sum = 0.0;
    for (var k = 0; k < 4; k++) {
        let q = p + neighbour_step(k);
        if in_grid(q, size) {
            sum += textureLoad(t, q, level).r - centre;
        }
    }
    return sum;
}

// A damped Jacobi step of A e = f at p: e + OMEGA (f - A e) / diag(A). A 1x1 grid has no
// neighbours; its one unknown is the free constant and stays where it is.
fn jacobi_step(e: f32, f: f32, a_e: f32, n: f32) -> f32 {
    return select(e, e - OMEGA * (f - a_e) / n, n > 0.0);
}

// The first Jacobi step from zero: needs only the right-hand side.
fn first_step(f: f32, n: f32) -> f32 {
    return select(0.0, -OMEGA * f / n, n > 0.0);
}

@compute @workgroup_size(8, 8)
fn divergence_pass(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = vec2<i32>(textureDimensions(slopes));
    if !inside(id, vec2<u32>(size)) {
        return;
    }
    let p = vec2<i32>(id.xy);
    let g = textureLoad(slopes, p, 0).xy;
    var f = 0.0;
    for (var k = 0; k < 4; k++) {
        let step = neighbour_step(k);
        let q = p + step;
        if in_grid(q, size) {
            // The slope along the face from p to q, signed along the step.
            f += dot(0.5 * (g + textureLoad(slopes, q, 0).xy), vec2<f32>(step));
        }
    }
    textureStore(divergence_out, p, vec4<f32>(f, 0.0, 0.0, 0.0));
    textureStore(solution_out, p, vec4<f32>(0.0));
}

@compute @workgroup_size(8, 8)
fn smooth_solution(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = vec2<i32>(textureDimensions(solution));
    if !inside(id, vec2<u32>(size)) {
        return;
    }
    let p = vec2<i32>(id.xy);
    let u = textureLoad(solution, p, 0).r;
    let f = textureLoad(divergence, p, 0).r;
    let u1 = jacobi_step(u, f, apply_a(solution, 0, p, size), neighbour_count(p, size));
    textureStore(smoothed_out, p, vec4<f32>(u1, 0.0, 0.0, 0.0));
}

@compute @workgroup_size(8, 8)
fn residual_base(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = vec2<i32>(textureDimensions(smoothed));
    if !inside(id, vec2<u32>(size)) {
        return;
    }
    let p = vec2<i32>(id.xy);
    let r = textureLoad(divergence, p, 0).r - apply_a(smoothed, 0, p, size);
    textureStore(rhs_base, p, vec4<f32>(r, 0.0, 0.0, 0.0));
}

// The residual left at a finer cell c once its first Jacobi step from zero is taken (at
// level 1 the finer level is the residual of u1 itself, smoothed already).
fn finer_residual(c: vec2<i32>, fine: vec2<i32>, smoothed_here: bool) -> f32 {
    let f = textureLoad(rhs_finer, c, 0).r;
    if !smoothed_here {
        return f;
    }
    let e = first_step(f, neighbour_count(c, fine));
    var a_e = 0.0;
    for (var k = 0; k < 4; k++) {
        let q = c + neighbour_step(k);
        if in_grid(q, fine) {
            a_e += first_step(textureLoad(rhs_finer, q, 0).r, neighbour_count(q, fine)) - e;
        }
    }
    return f - a_e;
}

@compute @workgroup_size(8, 8)
fn restrict_residual(@builtin(global_invocation_id) id: vec3<u32>) {
    let coarse = vec2<i32>(textureDimensions(rhs_coarser));
    if !inside(id, vec2<u32>(coarse)) {
        return;
    }
    let fine = vec2<i32>(textureDimensions(rhs_finer));
    let i = vec2<i32>(id.xy);
    let hi = last_child(i, coarse, fine);
    let smoothed_here = pass_info.level > 1u;
    var sum = 0.0;
    for (var y = 2 * i.y; y <= hi.y; y++) {
        for (var x = 2 * i.x; x <= hi.x; x++) {
            sum += finer_residual(vec2<i32>(x, y), fine, smoothed_here);
        }
    }
    textureStore(rhs_coarser, i, vec4<f32>(sum, 0.0, 0.0, 0.0));
}

// The correction at level l before its last Jacobi step: its first step from zero (none
// at level 0) plus the coarser correction interpolated bilinearly.
fn correction_guess(q: vec2<i32>, size: vec2<i32>, level: i32, coarse: vec2<i32>) -> f32 {
    var e = 0.0;
    if level > 0 {
        e = first_step(textureLoad(rhs, q, level).r, neighbour_count(q, size));
    }
    if pass_info.level + 2u < pass_info.levels {
        let pos = (vec2<f32>(q) + vec2<f32>(0.5)) * vec2<f32>(coarse) / vec2<f32>(size);
        e += sample_bilinear(correction_coarser, pos).r;
    }
    return e;
}

@compute @workgroup_size(8, 8)
fn prolong(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = vec2<i32>(textureDimensions(correction_out));
    if !inside(id, vec2<u32>(size)) {
        return;
    }
    let level = i32(pass_info.level);
    let coarse = vec2<i32>(textureDimensions(correction_coarser));
    let p = vec2<i32>(id.xy);
    let e = correction_guess(p, size, level, coarse);
    var a_e = 0.0;
    for (var k = 0; k < 4; k++) {
        let q = p + neighbour_step(k);
        if in_grid(q, size) {
            a_e += correction_guess(q, size, level, coarse) - e;
        }
    }
    let f = textureLoad(rhs, p, level).r;
    let corrected = jacobi_step(e, f, a_e, neighbour_count(p, size));
    textureStore(correction_out, p, vec4<f32>(corrected, 0.0, 0.0, 0.0));
}

@compute @workgroup_size(8, 8)
fn apply_correction(@builtin(global_invocation_id) id: vec3<u32>) {
    if !inside(id, textureDimensions(smoothed)) {
        return;
    }
    let p = vec2<i32>(id.xy);
    let u = textureLoad(smoothed, p, 0).r + textureLoad(correction, p, 0).r;
    textureStore(solution_out, p, vec4<f32>(u, 0.0, 0.0, 0.0));
}

// The constant: a (minimum, sum) pyramid of the solution.
@compute @workgroup_size(8, 8)
fn offset_base(@builtin(global_invocation_id) id: vec3<u32>) {
    if !inside(id, textureDimensions(solution)) {
        return;
    }
    let u = textureLoad(solution, vec2<i32>(id.xy), 0).r;
    textureStore(sums_base, vec2<i32>(id.xy), vec4<f32>(u, u, 0.0, 0.0));
}

@compute @workgroup_size(8, 8)
fn offset_reduce(@builtin(global_invocation_id) id: vec3<u32>) {
    let coarse = vec2<i32>(textureDimensions(sums_coarser));
    if !inside(id, vec2<u32>(coarse)) {
        return;
    }
    let fine = vec2<i32>(textureDimensions(sums_finer));
    let i = vec2<i32>(id.xy);
    let hi = last_child(i, coarse, fine);
    var lowest = 3.4e38;
    var sum = 0.0;
    for (var y = 2 * i.y; y <= hi.y; y++) {
        for (var x = 2 * i.x; x <= hi.x; x++) {
            let s = textureLoad(sums_finer, vec2<i32>(x, y), 0).xy;
            lowest = min(lowest, s.x);
            sum += s.y;
        }
    }
    textureStore(sums_coarser, i, vec4<f32>(lowest, sum, 0.0, 0.0));
}

// Heights with the constant fixed (`offset`: 0 the lowest at zero, 1 a zero mean), and the
// residual f - A u left in the equation.
@compute @workgroup_size(8, 8)
fn finish(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = vec2<i32>(textureDimensions(solution));
    if !inside(id, vec2<u32>(size)) {
        return;
    }
    let p = vec2<i32>(id.xy);
    let top = textureLoad(sums, vec2<i32>(0), i32(textureNumLevels(sums)) - 1).xy;
    let offset = select(top.x, top.y / f32(size.x * size.y), params.offset == 1u);
    let u = textureLoad(solution, p, 0).r;
    textureStore(heights, p, vec4<f32>(u - offset, 0.0, 0.0, 0.0));
    let r = textureLoad(divergence, p, 0).r - apply_a(solution, 0, p, size);
    textureStore(residual, p, vec4<f32>(r, 0.0, 0.0, 0.0));
}
