//! CPU references of the flow-guided warping stages, mirroring the shaders step by step in
//! f32 so that results can be compared pixel by pixel (see each shader for the maths).

use warpgraph_runtime::ImageData;

use crate::reference::bilinear;

type Px = [f32; 4];

fn add(a: Px, b: Px) -> Px {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3]]
}

fn scale(a: Px, s: f32) -> Px {
    a.map(|v| v * s)
}

fn mix(a: Px, b: Px, t: f32) -> Px {
    [0, 1, 2, 3].map(|i| a[i] * (1.0 - t) + b[i] * t)
}

/// Scharr gradients of `channels` channels, summed as g g^T.
pub fn gradient_tensor(img: &ImageData, channels: usize) -> ImageData {
    ImageData::from_fn(img.width, img.height, 4, |x, y| {
        let p = |dx: i64, dy: i64| img.get_clamped(x as i64 + dx, y as i64 + dy);
        let mut j = [0.0f32; 4];
        for c in 0..channels {
            let gx = (3.0 * (p(1, -1)[c] + p(1, 1)[c] - p(-1, -1)[c] - p(-1, 1)[c])
                + 10.0 * (p(1, 0)[c] - p(-1, 0)[c]))
                / 32.0;
            let gy = (3.0 * (p(-1, 1)[c] + p(1, 1)[c] - p(-1, -1)[c] - p(1, -1)[c])
                + 10.0 * (p(0, 1)[c] - p(0, -1)[c]))
                / 32.0;
            j[0] += gx * gx;
            j[1] += gx * gy;
            j[2] += gy * gy;
        }
        j
    })
}

/// The scale-space pyramid of `lib/scale_space.wgsl`.
pub struct Pyramid {
    pub levels: Vec<ImageData>,
}

pub fn full_levels(w: u32, h: u32) -> u32 {
    32 - w.max(h).max(1).leading_zeros()
}

pub fn scale_space(field: &ImageData) -> Pyramid {
    let base = ImageData::from_fn(field.width, field.height, field.channels, |x, y| {
        let mut sum = [0.0f32; 4];
        let mut total = 0.0f32;
        for dy in -3i64..=3 {
            for dx in -3i64..=3 {
                let w = (-0.5 * (dx * dx + dy * dy) as f32).exp();
                sum = add(
                    sum,
                    scale(field.get_clamped(x as i64 + dx, y as i64 + dy), w),
                );
                total += w;
            }
        }
        scale(sum, 1.0 / total)
    });
    let mut levels = vec![base];
    let count = full_levels(field.width, field.height);
    let step_sigma: f32 = 1.7320508;
    let inv_two_var = 1.0 / (2.0 * step_sigma * step_sigma);
    for l in 1..count {
        let finer = levels.last().expect("level 0");
        let (w, h) = ((field.width >> l).max(1), (field.height >> l).max(1));
        let next = ImageData::from_fn(w, h, field.channels, |x, y| {
            let mut sum = [0.0f32; 4];
            let mut total = 0.0f32;
            for j in -5i64..=6 {
                let oy = j as f32 - 0.5;
                let wy = (-oy * oy * inv_two_var).exp();
                for k in -5i64..=6 {
                    let ox = k as f32 - 0.5;
                    let wgt = wy * (-ox * ox * inv_two_var).exp();
                    sum = add(
                        sum,
                        scale(finer.get_clamped(2 * x as i64 + k, 2 * y as i64 + j), wgt),
                    );
                    total += wgt;
                }
            }
            scale(sum, 1.0 / total)
        });
        levels.push(next);
    }
    Pyramid { levels }
}

fn level_variance(l: usize) -> f32 {
    if l == 0 {
        1.0
    } else {
        (2.0f32).powi(2 * l as i32) * (7.0 / 6.0)
    }
}

fn level_sample(pyr: &Pyramid, px: f32, py: f32, l: usize) -> Px {
    let s = (2.0f32).powi(l as i32);
    bilinear(&pyr.levels[l], (px / s) as f64, (py / s) as f64)
}

/// The field at pixel (x, y) blurred by sigma, as `scale_space_sample` reads it.
pub fn sample(unblurred: Px, pyr: &Pyramid, x: u32, y: u32, sigma: f32) -> Px {
    let v = sigma * sigma;
    if v <= 1.0 {
        return mix(unblurred, pyr.levels[0].get(x, y), v);
    }
    let levels = pyr.levels.len();
    let (px, py) = (x as f32 + 0.5, y as f32 + 0.5);
    let mut l = 0;
    while l + 1 < levels && level_variance(l + 1) < v {
        l += 1;
    }
    if l + 1 >= levels {
        return level_sample(pyr, px, py, levels - 1);
    }
    let (v0, v1) = (level_variance(l), level_variance(l + 1));
    mix(
        level_sample(pyr, px, py, l),
        level_sample(pyr, px, py, l + 1),
        (v - v0) / (v1 - v0),
    )
}

/// Eq. 6 over `scales` geometric scales.
pub fn scale_selection(
    tensor: &ImageData,
    pyr: &Pyramid,
    gamma: f32,
    s_min: f32,
    s_max: f32,
    scales: i32,
) -> ImageData {
    let count = scales.max(2);
    let ratio = (s_max / s_min).ln() / (count - 1) as f32;
    ImageData::from_fn(tensor.width, tensor.height, 1, |x, y| {
        let own = tensor.get(x, y);
        let (mut num, mut den) = (0.0f32, 0.0f32);
        for k in 0..count {
            let s = s_min * (ratio * k as f32).exp();
            let t = sample(own, pyr, x, y, s);
            let beta = (t[0] + t[2]).max(0.0) + 1e-12;
            let end = if k == 0 || k == count - 1 { 0.5 } else { 1.0 };
            let w = end * s.powf(2.0 * gamma) * beta;
            num += s * w;
            den += w;
        }
        [num / den, 0.0, 0.0, 0.0]
    })
}

pub fn structure_tensor(tensor: &ImageData, pyr: &Pyramid, scale_map: &ImageData) -> ImageData {
    ImageData::from_fn(tensor.width, tensor.height, 4, |x, y| {
        sample(tensor.get(x, y), pyr, x, y, scale_map.get(x, y)[0])
    })
}

/// (l_max, l_min, v_max, v_min) as `tensor_eigen`.
pub fn eigen(t: Px) -> (f32, f32, [f32; 2], [f32; 2]) {
    let (a, b, c) = (t[0], t[1], t[2]);
    let root = ((a - c) * (a - c) + 4.0 * b * b).sqrt();
    let l_max = 0.5 * (a + c + root);
    let l_min = 0.5 * (a + c - root);
    let u = [l_max - c, b];
    let w = [b, l_max - a];
    let mut v = if u[0] * u[0] + u[1] * u[1] >= w[0] * w[0] + w[1] * w[1] {
        u
    } else {
        w
    };
    let len = (v[0] * v[0] + v[1] * v[1]).sqrt();
    v = if len > 1e-20 {
        [v[0] / len, v[1] / len]
    } else {
        [1.0, 0.0]
    };
    (l_max, l_min, v, [-v[1], v[0]])
}

fn anisotropy(l_max: f32, l_min: f32) -> f32 {
    let total = l_max + l_min;
    if total <= 1e-20 {
        0.0
    } else {
        ((l_max - l_min) / total).clamp(0.0, 1.0)
    }
}

fn bl(img: &ImageData, px: f32, py: f32) -> Px {
    bilinear(img, px as f64, py as f64)
}

pub fn coherence(tensor: &ImageData, scale_map: &ImageData) -> ImageData {
    let across = ImageData::from_fn(tensor.width, tensor.height, 4, |x, y| {
        let centre = tensor.get(x, y);
        let (l_max, l_min, v_max, _) = eigen(centre);
        let sigma = scale_map.get(x, y)[0] * (1.0 - anisotropy(l_max, l_min));
        if sigma < 0.05 {
            return centre;
        }
        let (px, py) = (x as f32 + 0.5, y as f32 + 0.5);
        let radius = (3.0 * sigma).ceil() as i32;
        let inv = 1.0 / (2.0 * sigma * sigma);
        let (mut sum, mut total) = (centre, 1.0f32);
        for k in 1..=radius.min(512) {
            let w = (-((k * k) as f32) * inv).exp();
            let (ox, oy) = (k as f32 * v_max[0], k as f32 * v_max[1]);
            sum = add(
                sum,
                scale(
                    add(bl(tensor, px + ox, py + oy), bl(tensor, px - ox, py - oy)),
                    w,
                ),
            );
            total += 2.0 * w;
        }
        scale(sum, 1.0 / total)
    });
    ImageData::from_fn(tensor.width, tensor.height, 4, |x, y| {
        let centre = across.get(x, y);
        let sigma = scale_map.get(x, y)[0];
        if sigma < 0.05 {
            return centre;
        }
        let (px, py) = (x as f32 + 0.5, y as f32 + 0.5);
        let radius = (3.0 * sigma).ceil() as i32;
        let inv = 1.0 / (2.0 * sigma * sigma);
        let heading = eigen(centre).3;
        let (mut sum, mut total) = (centre, 1.0f32);
        for side in [1.0f32, -1.0] {
            let (mut pos, mut dir) = ([px, py], [heading[0] * side, heading[1] * side]);
            for k in 1..=radius.min(512) {
                pos = [pos[0] + dir[0], pos[1] + dir[1]];
                let t = bl(&across, pos[0], pos[1]);
                let w = (-((k * k) as f32) * inv).exp();
                sum = add(sum, scale(t, w));
                total += w;
                let mut next = eigen(t).3;
                if next[0] * dir[0] + next[1] * dir[1] < 0.0 {
                    next = [-next[0], -next[1]];
                }
                dir = next;
            }
        }
        scale(sum, 1.0 / total)
    })
}

pub fn max_eigenvalue(tensor: &ImageData) -> ImageData {
    ImageData::from_fn(tensor.width, tensor.height, 1, |x, y| {
        [eigen(tensor.get(x, y)).0, 0.0, 0.0, 0.0]
    })
}

pub fn local_adaptation(value: &ImageData, scale_map: &ImageData) -> ImageData {
    let moments = ImageData::from_fn(value.width, value.height, 2, |x, y| {
        let l = value.get(x, y)[0];
        [l, l * l, 0.0, 0.0]
    });
    let pyr = scale_space(&moments);
    ImageData::from_fn(value.width, value.height, 1, |x, y| {
        let own = moments.get(x, y);
        let m = sample(own, &pyr, x, y, scale_map.get(x, y)[0]);
        let variance = m[1] - m[0] * m[0];
        let adapted = if variance > (1e-6 * m[0] * m[0]).max(1e-30) {
            (own[0] - m[0]) / variance.sqrt()
        } else {
            0.0
        };
        [adapted, 0.0, 0.0, 0.0]
    })
}

pub fn guiding_flow(value: &ImageData, scale_map: &ImageData) -> ImageData {
    let pyr = scale_space(value);
    let (w, h) = (value.width as i64, value.height as i64);
    ImageData::from_fn(value.width, value.height, 2, |x, y| {
        let sigma = scale_map.get(x, y)[0];
        let blurred = |qx: i64, qy: i64| {
            sample(
                value.get(qx as u32, qy as u32),
                &pyr,
                qx as u32,
                qy as u32,
                sigma,
            )[0]
        };
        let (x, y) = (x as i64, y as i64);
        let (east, west) = ((x + 1).min(w - 1), (x - 1).max(0));
        let (south, north) = ((y + 1).min(h - 1), (y - 1).max(0));
        let vx = (blurred(east, y) - blurred(west, y)) / (east - west).max(1) as f32;
        let vy = (blurred(x, south) - blurred(x, north)) / (south - north).max(1) as f32;
        let len = (vx * vx + vy * vy).sqrt();
        if len >= 1e-6 {
            [vx / len, vy / len, 0.0, 0.0]
        } else {
            [0.0; 4]
        }
    })
}

/// Algorithm 2 per pixel; `alpha_map` scales alpha (read at the same relative position).
pub fn warp(
    flow: &ImageData,
    scale_map: &ImageData,
    alpha: f32,
    alpha_map: Option<&ImageData>,
) -> ImageData {
    ImageData::from_fn(flow.width, flow.height, 2, |x, y| {
        let start = [x as f32 + 0.5, y as f32 + 0.5];
        let a = alpha
            * alpha_map.map_or(1.0, |m| {
                let sx = m.width as f32 / flow.width as f32;
                let sy = m.height as f32 / flow.height as f32;
                bl(m, start[0] * sx, start[1] * sy)[0]
            });
        let (amount, direction) = (a.abs(), a.signum() * if a == 0.0 { 0.0 } else { 1.0 });
        let mut pos = start;
        let mut d = amount * bl(scale_map, pos[0], pos[1])[0];
        let mut steps = 0;
        while d >= 1.0 && steps < 4096 {
            let f = bl(flow, pos[0], pos[1]);
            pos = [pos[0] + direction * f[0], pos[1] + direction * f[1]];
            d = (d - 1.0).min(amount * bl(scale_map, pos[0], pos[1])[0]);
            steps += 1;
        }
        let f = bl(flow, pos[0], pos[1]);
        let d = d.max(0.0);
        pos = [pos[0] + direction * f[0] * d, pos[1] + direction * f[1] * d];
        [pos[0] - start[0], pos[1] - start[1], 0.0, 0.0]
    })
}

pub fn warp_smoothing(warp: &ImageData, scale_map: &ImageData, strength: f32) -> ImageData {
    let pyr = scale_space(warp);
    ImageData::from_fn(warp.width, warp.height, 2, |x, y| {
        sample(
            warp.get(x, y),
            &pyr,
            x,
            y,
            strength * scale_map.get(x, y)[0],
        )
    })
}

pub fn compose(image: &ImageData, warp: &ImageData, mask: Option<&ImageData>) -> ImageData {
    ImageData::from_fn(image.width, image.height, 4, |x, y| {
        let pos = [x as f32 + 0.5, y as f32 + 0.5];
        let to_image = [
            image.width as f32 / warp.width as f32,
            image.height as f32 / warp.height as f32,
        ];
        let d = bl(warp, pos[0] / to_image[0], pos[1] / to_image[1]);
        let d = [d[0] * to_image[0], d[1] * to_image[1]];
        let m = mask.map_or(1.0, |m| {
            bl(
                m,
                pos[0] * m.width as f32 / image.width as f32,
                pos[1] * m.height as f32 / image.height as f32,
            )[0]
        });
        bl(image, pos[0] + m * d[0], pos[1] + m * d[1])
    })
}
