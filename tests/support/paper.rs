//! References written from the paper's definitions in f64, independent of how the shaders
//! approximate them: no pyramid, no discrete scale list, no texture interpolation where the
//! definition has none. Conventions are the paper's and docs/ALGORITHM-NOTES.md's: a
//! Gaussian of standard deviation s is truncated at 3 s, edges clamp, pixel centres are at
//! +0.5.

use warpgraph_runtime::ImageData;

/// A sampled 2-D Gaussian of standard deviation `s`, truncated at 3 s and normalised,
/// applied by direct convolution to channel `c` of `field` at pixel (x, y). Below s = 0.05
/// the kernel is a single tap.
pub fn gaussian_at(field: &ImageData, c: usize, x: u32, y: u32, s: f64) -> f64 {
    if s < 0.05 {
        return field.get(x, y)[c] as f64;
    }
    let radius = (3.0 * s).ceil() as i64;
    let (mut sum, mut total) = (0.0, 0.0);
    for dy in -radius..=radius {
        for dx in -radius..=radius {
            let r2 = (dx * dx + dy * dy) as f64;
            if r2 > 9.0 * s * s {
                continue;
            }
            let w = (-r2 / (2.0 * s * s)).exp();
            sum += w * field.get_clamped(x as i64 + dx, y as i64 + dy)[c] as f64;
            total += w;
        }
    }
    sum / total
}

/// The structure tensor at pixel (x, y) and scale `s`: (G_s * J0)(p), each component by
/// direct convolution.
pub fn structure_tensor_at(j0: &ImageData, x: u32, y: u32, s: f64) -> [f64; 3] {
    [0, 1, 2].map(|c| gaussian_at(j0, c, x, y, s))
}

/// Eq. 6 at pixel (x, y):
///   sigma(p) = integral s^(2 gamma) beta(p, s) ds / integral s^(2 gamma - 1) beta(p, s) ds
/// over [s_min, s_max], beta(p, s) = trace((G_s * J0)(p)), by the trapezoidal rule on
/// `samples` scales evenly spaced in s (not in log s, as the shader samples them).
pub fn selected_scale_at(
    j0: &ImageData,
    x: u32,
    y: u32,
    gamma: f64,
    s_min: f64,
    s_max: f64,
    samples: usize,
) -> f64 {
    let trace = ImageData::from_fn(j0.width, j0.height, 1, |x, y| {
        let t = j0.get(x, y);
        [t[0] + t[2], 0.0, 0.0, 0.0]
    });
    let (mut num, mut den) = (0.0, 0.0);
    let ds = (s_max - s_min) / (samples - 1) as f64;
    for k in 0..samples {
        let s = s_min + ds * k as f64;
        let beta = gaussian_at(&trace, 0, x, y, s);
        let end = if k == 0 || k + 1 == samples { 0.5 } else { 1.0 };
        num += end * s.powf(2.0 * gamma) * beta;
        den += end * s.powf(2.0 * gamma - 1.0) * beta;
    }
    num / den
}

/// One walk of Algorithm 2: where it ends, relative to its start, and the box its steps
/// stayed in.
pub struct Walk {
    /// W(p) - p.
    pub displacement: [f64; 2],
    /// The smallest x and y any step reached.
    pub lowest: [f64; 2],
    /// The largest.
    pub highest: [f64; 2],
}

/// Algorithm 2 as the paper writes it, walking a flow and a scale given as functions of the
/// continuous position (so with no interpolation): from p, unit steps along sign(alpha) f
/// while the remaining distance d, which starts at |alpha| sigma(p) and is capped at every
/// step by |alpha| sigma at the new position, is at least 1, then a last step of length d.
pub fn warp_walk(
    flow: &dyn Fn(f64, f64) -> [f64; 2],
    scale: &dyn Fn(f64, f64) -> f64,
    alpha: f64,
    start: [f64; 2],
) -> Walk {
    let sign = alpha.signum();
    let mut p = start;
    let (mut lowest, mut highest) = (start, start);
    let mut visit = |p: [f64; 2]| {
        lowest = [lowest[0].min(p[0]), lowest[1].min(p[1])];
        highest = [highest[0].max(p[0]), highest[1].max(p[1])];
    };
    let mut d = alpha.abs() * scale(p[0], p[1]);
    while d >= 1.0 {
        let f = flow(p[0], p[1]);
        p = [p[0] + sign * f[0], p[1] + sign * f[1]];
        visit(p);
        d = (d - 1.0).min(alpha.abs() * scale(p[0], p[1]));
    }
    let f = flow(p[0], p[1]);
    let end = [p[0] + sign * f[0] * d, p[1] + sign * f[1] * d];
    visit(end);
    Walk {
        displacement: [end[0] - start[0], end[1] - start[1]],
        lowest,
        highest,
    }
}
