//! CPU references of the node kinds, written for clarity rather than speed, following the
//! same conventions as the shaders: edges clamp, Gaussians are truncated at 3 sigma,
//! pixel centres are at +0.5.

use warpgraph_runtime::ImageData;
use warpgraph_runtime::image_io::luminance as luma;

/// One axis of the Gaussian blur (`axis` 0 horizontal, 1 vertical).
fn blur_axis(img: &ImageData, sigma: f64, axis: usize) -> ImageData {
    if sigma < 0.05 {
        return img.clone();
    }
    let radius = (3.0 * sigma).ceil() as i64;
    let weights: Vec<f64> = (0..=radius)
        .map(|x| (-(x * x) as f64 / (2.0 * sigma * sigma)).exp())
        .collect();
    let total: f64 = weights[0] + 2.0 * weights[1..].iter().sum::<f64>();
    ImageData::from_fn(img.width, img.height, img.channels, |x, y| {
        let mut acc = [0.0f64; 4];
        for d in -radius..=radius {
            let (sx, sy) = if axis == 0 {
                (x as i64 + d, y as i64)
            } else {
                (x as i64, y as i64 + d)
            };
            let p = img.get_clamped(sx, sy);
            let w = weights[d.unsigned_abs() as usize];
            for c in 0..4 {
                acc[c] += w * p[c] as f64;
            }
        }
        acc.map(|v| (v / total) as f32)
    })
}

pub fn gaussian_blur(img: &ImageData, sigma: f64) -> ImageData {
    blur_axis(&blur_axis(img, sigma, 0), sigma, 1)
}

pub fn luminance(img: &ImageData) -> ImageData {
    ImageData::from_fn(img.width, img.height, 1, |x, y| {
        let p = img.get(x, y);
        [luma([p[0], p[1], p[2]]), 0.0, 0.0, 0.0]
    })
}

/// `operation` as the manifest names it.
pub fn arithmetic(
    a: &ImageData,
    b: Option<&ImageData>,
    operation: &str,
    value: [f32; 4],
    gain: f32,
) -> ImageData {
    ImageData::from_fn(a.width, a.height, 4, |x, y| {
        let p = a.get(x, y);
        let q = b.map_or(value, |b| b.get_clamped(x as i64, y as i64));
        let mut r = [0.0; 4];
        for c in 0..4 {
            r[c] = match operation {
                "add" => p[c] + q[c],
                "subtract" => p[c] - q[c],
                "multiply" => p[c] * q[c],
                "divide" => {
                    if q[c] == 0.0 {
                        0.0
                    } else {
                        p[c] / q[c]
                    }
                }
                "minimum" => p[c].min(q[c]),
                "maximum" => p[c].max(q[c]),
                "difference" => (p[c] - q[c]).abs(),
                other => panic!("unknown operation {other}"),
            } * gain;
        }
        r
    })
}

pub fn mix(a: &ImageData, b: &ImageData, mask: Option<&ImageData>, amount: f32) -> ImageData {
    ImageData::from_fn(a.width, a.height, 4, |x, y| {
        let t = amount * mask.map_or(1.0, |m| m.get_clamped(x as i64, y as i64)[0]);
        let (p, q) = (a.get(x, y), b.get_clamped(x as i64, y as i64));
        [0, 1, 2, 3].map(|c| p[c] * (1.0 - t) + q[c] * t)
    })
}

/// Bilinear interpolation at a continuous position (pixels, centres at +0.5).
pub fn bilinear(img: &ImageData, px: f64, py: f64) -> [f32; 4] {
    let (qx, qy) = (px - 0.5, py - 0.5);
    let (x0, y0) = (qx.floor(), qy.floor());
    let (fx, fy) = (qx - x0, qy - y0);
    let (x0, y0) = (x0 as i64, y0 as i64);
    let a = img.get_clamped(x0, y0);
    let b = img.get_clamped(x0 + 1, y0);
    let c = img.get_clamped(x0, y0 + 1);
    let d = img.get_clamped(x0 + 1, y0 + 1);
    [0, 1, 2, 3].map(|k| {
        let top = a[k] as f64 * (1.0 - fx) + b[k] as f64 * fx;
        let bottom = c[k] as f64 * (1.0 - fx) + d[k] as f64 * fx;
        (top * (1.0 - fy) + bottom * fy) as f32
    })
}

/// Resize to `width` x `height`: box average over the footprint when shrinking (per axis),
/// bilinear when enlarging on both axes.
pub fn resize(img: &ImageData, width: u32, height: u32) -> ImageData {
    let sx = img.width as f64 / width as f64;
    let sy = img.height as f64 / height as f64;
    ImageData::from_fn(width, height, 4, |x, y| {
        let (cx, cy) = ((x as f64 + 0.5) * sx, (y as f64 + 0.5) * sy);
        if sx <= 1.0 && sy <= 1.0 {
            return bilinear(img, cx, cy);
        }
        let range = |lo: f64, hi: f64, c: f64, s: f64| -> Vec<(i64, f64)> {
            if s > 1.0 {
                ((lo.floor() as i64)..(hi.ceil() as i64))
                    .map(|i| (i, (hi.min(i as f64 + 1.0) - lo.max(i as f64)).max(0.0)))
                    .collect()
            } else {
                vec![(c.floor() as i64, 1.0)]
            }
        };
        let xs = range(x as f64 * sx, (x + 1) as f64 * sx, cx, sx);
        let ys = range(y as f64 * sy, (y + 1) as f64 * sy, cy, sy);
        let mut acc = [0.0f64; 4];
        let mut total = 0.0;
        for &(j, wy) in &ys {
            for &(i, wx) in &xs {
                let p = img.get_clamped(i, j);
                for c in 0..4 {
                    acc[c] += wx * wy * p[c] as f64;
                }
                total += wx * wy;
            }
        }
        acc.map(|v| (v / total) as f32)
    })
}
