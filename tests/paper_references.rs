//! The GPU stages against references written from the paper in f64 (tests/support/paper.rs),
//! not from the shaders: the gradient tensor against exact derivatives, the structure tensor
//! at spatially varying scales by direct 2-D convolution, Eq. 6 by numeric integration over
//! 200 scales, and Algorithm 2 walked on a flow and scale given in closed form. The shaders'
//! approximations (a Gaussian pyramid read between levels, 12 geometric scale samples,
//! bilinear textures) are what each test measures; the bounds sit just above the measured
//! figures, which docs/ALGORITHM-NOTES.md quotes.

use warpgraph_runtime::ImageData;
use warpgraph_tests::{paper, run_node, structure_tensor_on_gpu};

const W: u32 = 96;
const H: u32 = 80;

/// A smooth image with structure at several scales and orientations, in closed form, and
/// its exact gradient.
fn image_at(x: f64, y: f64) -> f64 {
    let blob =
        |cx: f64, cy: f64, r: f64| (-((x - cx).powi(2) + (y - cy).powi(2)) / (2.0 * r * r)).exp();
    0.3 + 0.5 * blob(28.0, 30.0, 9.0)
        + 0.3 * blob(66.0, 46.0, 4.0)
        + 0.1 * (0.31 * x + 0.17 * y).sin()
}

fn gradient_at(x: f64, y: f64) -> [f64; 2] {
    let blob_grad = |cx: f64, cy: f64, r: f64, a: f64| {
        let g = a * (-((x - cx).powi(2) + (y - cy).powi(2)) / (2.0 * r * r)).exp();
        [-g * (x - cx) / (r * r), -g * (y - cy) / (r * r)]
    };
    let (b1, b2) = (
        blob_grad(28.0, 30.0, 9.0, 0.5),
        blob_grad(66.0, 46.0, 4.0, 0.3),
    );
    let c = 0.1 * (0.31 * x + 0.17 * y).cos();
    [b1[0] + b2[0] + 0.31 * c, b1[1] + b2[1] + 0.17 * c]
}

/// Pixel (i, j) holds the image at its centre; the closed forms take pixel indices as
/// coordinates, so the centre of pixel (i, j) is (i, j) there.
fn image() -> ImageData {
    ImageData::from_fn(W, H, 4, |x, y| {
        let v = image_at(x as f64, y as f64) as f32;
        [v, v, v, 1.0]
    })
}

/// J0 = sum over the three channels of g g^T, from the exact gradient.
fn exact_tensor() -> ImageData {
    ImageData::from_fn(W, H, 4, |x, y| {
        let g = gradient_at(x as f64, y as f64);
        [
            (3.0 * g[0] * g[0]) as f32,
            (3.0 * g[0] * g[1]) as f32,
            (3.0 * g[1] * g[1]) as f32,
            0.0,
        ]
    })
}

fn largest(t: &ImageData) -> f64 {
    t.pixels.iter().fold(0.0f64, |m, v| m.max(v.abs() as f64))
}

#[test]
fn the_gradient_tensor_matches_exact_derivatives() {
    let gpu = run_node("gradient_tensor", "", &[("image", image())], "tensor");
    let exact = exact_tensor();
    let scale = largest(&exact);
    let mut worst = 0.0f64;
    for y in 1..H - 1 {
        for x in 1..W - 1 {
            for c in 0..3 {
                worst = worst.max((gpu.get(x, y)[c] as f64 - exact.get(x, y)[c] as f64).abs());
            }
        }
    }
    // Scharr's derivatives are second-order accurate: on the 4 px blob the tensor, a square
    // of them, is off by 6.0 % of its largest value.
    eprintln!("gradient tensor: {:.5} of the largest value", worst / scale);
    assert!(worst / scale < 0.066, "{}", worst / scale);
}

/// A scale varying across the image from 0.5 to 7 px.
fn varying_scale(x: u32, y: u32) -> f64 {
    0.5 + 6.5 * (x as f64 / W as f64) * (0.6 + 0.4 * y as f64 / H as f64)
}

#[test]
fn the_structure_tensor_matches_direct_convolution_at_varying_scales() {
    let j0 = exact_tensor();
    let scale = ImageData::from_fn(W, H, 1, |x, y| [varying_scale(x, y) as f32, 0.0, 0.0, 0.0]);
    let gpu = structure_tensor_on_gpu(&j0, &scale);
    let mut worst = 0.0f64;
    let mut largest_value = 0.0f64;
    let (mut sum, mut n) = (0.0f64, 0.0f64);
    for y in (2..H).step_by(3) {
        for x in (2..W).step_by(3) {
            let exact = paper::structure_tensor_at(&j0, x, y, varying_scale(x, y));
            for (c, e) in exact.iter().enumerate() {
                let d = (gpu.get(x, y)[c] as f64 - e).abs();
                worst = worst.max(d);
                sum += d;
                n += 1.0;
                largest_value = largest_value.max(e.abs());
            }
        }
    }
    let (worst, mean) = (worst / largest_value, sum / n / largest_value);
    eprintln!("structure tensor: largest error {worst:.4}, mean {mean:.5} of the largest value");
    assert!(
        worst < 0.037 && mean < 0.0036,
        "largest {worst}, mean {mean}"
    );
}

#[test]
fn scale_selection_matches_eq_6_integrated_over_200_scales() {
    let j0 = exact_tensor();
    // (gamma, measured largest and mean relative error). What remains is the 12 geometric
    // samples' quadrature; the pyramid adds little (its sigma agrees with exact Gaussians
    // sampled at the same 12 scales to within 0.3 % on average).
    for (gamma, measured_worst, measured_mean) in [
        (-0.5f64, 0.0519, 0.0062),
        (0.1, 0.0335, 0.0115),
        (0.5, 0.0338, 0.0178),
        (1.2, 0.0387, 0.0301),
    ] {
        let params = format!("\"gamma\": {gamma:?}, \"s_min\": 0.5, \"s_max\": 8.0");
        let gpu = run_node(
            "scale_selection",
            &params,
            &[("tensor", j0.clone())],
            "scale",
        );
        let (mut worst, mut sum, mut n) = (0.0f64, 0.0f64, 0.0f64);
        for y in (3..H).step_by(7) {
            for x in (3..W).step_by(7) {
                let exact = paper::selected_scale_at(&j0, x, y, gamma, 0.5, 8.0, 200);
                let relative = (gpu.get(x, y)[0] as f64 - exact).abs() / exact;
                worst = worst.max(relative);
                sum += relative;
                n += 1.0;
            }
        }
        let mean = sum / n;
        eprintln!("gamma {gamma}: largest relative error {worst:.4}, mean {mean:.4}");
        assert!(
            worst < 1.1 * measured_worst && mean < 1.1 * measured_mean,
            "gamma {gamma}: largest {worst}, mean {mean}"
        );
    }
}

/// The flow and scale of the walk in closed form, at a continuous position (pixel units,
/// centres at +0.5).
fn flow_at(x: f64, y: f64) -> [f64; 2] {
    let a = 0.08 * (x - 0.5) + 0.05 * (y - 0.5);
    [a.cos(), a.sin()]
}

fn scale_at(x: f64, y: f64) -> f64 {
    0.4 + 6.0 * (x - 0.5) / W as f64 + 0.05 * (y - 0.5)
}

#[test]
fn the_warp_matches_algorithm_2_walked_in_closed_form() {
    let flow = ImageData::from_fn(W, H, 2, |x, y| {
        let f = flow_at(x as f64 + 0.5, y as f64 + 0.5);
        [f[0] as f32, f[1] as f32, 0.0, 0.0]
    });
    let scale = ImageData::from_fn(W, H, 1, |x, y| {
        [
            scale_at(x as f64 + 0.5, y as f64 + 0.5) as f32,
            0.0,
            0.0,
            0.0,
        ]
    });
    for (alpha, measured) in [(-1.0f64, 0.00744), (0.5, 0.00340), (1.7, 0.01367)] {
        let params = format!("\"alpha\": {alpha:?}");
        let gpu = run_node(
            "warp",
            &params,
            &[("flow", flow.clone()), ("scale", scale.clone())],
            "output",
        );
        let (mut worst, mut count) = (0.0f64, 0);
        for y in 0..H {
            for x in 0..W {
                let start = [x as f64 + 0.5, y as f64 + 0.5];
                let walk = paper::warp_walk(&flow_at, &scale_at, alpha, start);
                // Walks that reach the outer half pixel meet the textures' clamped edges,
                // which the closed form does not have.
                let (lo, hi) = (walk.lowest, walk.highest);
                if lo[0] < 0.5 || lo[1] < 0.5 || hi[0] > W as f64 - 0.5 || hi[1] > H as f64 - 0.5 {
                    continue;
                }
                let (g, d) = (gpu.get(x, y), walk.displacement);
                let e = (g[0] as f64 - d[0]).hypot(g[1] as f64 - d[1]);
                worst = worst.max(e);
                count += 1;
            }
        }
        eprintln!("alpha {alpha}: {count} walks, largest difference {worst:.5} px");
        assert!(count > 1000, "alpha {alpha}: only {count} walks compared");
        assert!(worst < 1.1 * measured, "alpha {alpha}: {worst} px");
    }
}
