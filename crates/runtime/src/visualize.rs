//! CPU visualisations of float fields, for writing them to 8/16-bit files: the same colour
//! map and hue conventions as the GPU view nodes, without their line integral convolution.

use warpgraph_graph::PortType;

use crate::image_io::ImageData;

/// The colour map of `shaders/lib/visualize.wgsl`, linear RGB, `t` in [0, 1].
pub fn colour_map(t: f32) -> [f32; 3] {
    const STOPS: [[f32; 3]; 5] = [
        [0.002, 0.002, 0.02],
        [0.06, 0.02, 0.25],
        [0.45, 0.05, 0.30],
        [0.95, 0.30, 0.04],
        [0.98, 0.92, 0.45],
    ];
    let x = t.clamp(0.0, 1.0) * 4.0;
    let i = (x as usize).min(3);
    let f = x - i as f32;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    [0, 1, 2].map(|c| a[c] + (b[c] - a[c]) * f)
}

/// HSV to linear RGB, all in [0, 1].
pub fn hsv(h: f32, s: f32, v: f32) -> [f32; 3] {
    let k = [5.0f32, 3.0, 1.0];
    k.map(|k| {
        let q = ((h + k / 6.0).fract() * 6.0 - 3.0).abs();
        v * (1.0 + ((q - 1.0).clamp(0.0, 1.0) - 1.0) * s)
    })
}

fn major_eigen(t: [f32; 4]) -> (f32, [f32; 2]) {
    let (a, b, c) = (t[0], t[1], t[2]);
    let root = ((a - c) * (a - c) + 4.0 * b * b).sqrt();
    let l_max = 0.5 * (a + c + root);
    let u = [l_max - c, b];
    let w = [b, l_max - a];
    let v = if u[0] * u[0] + u[1] * u[1] >= w[0] * w[0] + w[1] * w[1] {
        u
    } else {
        w
    };
    let len = (v[0] * v[0] + v[1] * v[1]).sqrt();
    if len > 1e-20 {
        (l_max, [v[0] / len, v[1] / len])
    } else {
        (l_max, [1.0, 0.0])
    }
}

/// How a field of type `ty` is shown, pixel by pixel (linear RGBA): scalars through the
/// colour map over their range, vectors and warps as hue (direction) and saturation (length
/// over the longest), tensors as hue (orientation of the major eigenvector, modulo 180
/// degrees) and brightness (square root of l_max over the largest). Colour and masks give
/// their pixels as they are (the channels they have, the rest 0). A file writer encodes it
/// pixel by pixel, so no float picture of a large output is made, on several threads.
pub fn shown_pixel<'a>(
    image: &'a ImageData,
    ty: PortType,
) -> Box<dyn Fn(u32, u32) -> [f32; 4] + Sync + 'a> {
    let (w, h) = (image.width, image.height);
    match ty {
        PortType::Scalar => {
            let values = image.pixels.iter().step_by(image.channels).copied();
            let (lo, hi) = values
                .filter(|v| v.is_finite())
                .fold((f32::MAX, f32::MIN), |(lo, hi), v| (lo.min(v), hi.max(v)));
            let span = (hi - lo).max(1e-30);
            Box::new(move |x, y| {
                let c = colour_map((image.get(x, y)[0] - lo) / span);
                [c[0], c[1], c[2], 1.0]
            })
        }
        PortType::Vector | PortType::Warp => {
            let longest = (0..h)
                .flat_map(|y| (0..w).map(move |x| (x, y)))
                .map(|(x, y)| {
                    let v = image.get(x, y);
                    (v[0] * v[0] + v[1] * v[1]).sqrt()
                })
                .fold(0.0f32, f32::max)
                .max(1e-30);
            Box::new(move |x, y| {
                let v = image.get(x, y);
                let hue = (v[1].atan2(v[0]) / std::f32::consts::TAU + 1.0).fract();
                let c = hsv(
                    hue,
                    ((v[0] * v[0] + v[1] * v[1]).sqrt() / longest).min(1.0),
                    1.0,
                );
                [c[0], c[1], c[2], 1.0]
            })
        }
        PortType::Tensor => {
            let largest = (0..h)
                .flat_map(|y| (0..w).map(move |x| (x, y)))
                .map(|(x, y)| major_eigen(image.get(x, y)).0)
                .fold(0.0f32, f32::max)
                .max(1e-30);
            Box::new(move |x, y| {
                let (l, v) = major_eigen(image.get(x, y));
                let hue = (v[1].atan2(v[0]) / std::f32::consts::PI + 1.0).fract();
                let c = hsv(hue, 0.85, (l / largest).clamp(0.0, 1.0).sqrt());
                [c[0], c[1], c[2], 1.0]
            })
        }
        PortType::Color | PortType::Mask | PortType::Any => Box::new(move |x, y| image.get(x, y)),
    }
}
