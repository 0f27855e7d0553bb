//! Each flow-warp stage on the GPU against its CPU reference (tests/support/flow.rs) on small
//! images. Inputs are smooth so that the streamline and warp walks follow the same paths on
//! both sides; tolerances are stated per stage, relative to the size of the values.

use warpgraph_runtime::ImageData;
use warpgraph_tests::{flow, max_abs_diff, run_node, structure_tensor_on_gpu};

/// Soft colour blobs and a ridge: orientation structure at several scales.
fn photo(width: u32, height: u32) -> ImageData {
    ImageData::from_fn(width, height, 4, |x, y| {
        let (fx, fy) = (x as f32, y as f32);
        let blob = |cx: f32, cy: f32, r: f32| {
            (-((fx - cx).powi(2) + (fy - cy).powi(2)) / (2.0 * r * r)).exp()
        };
        let a = blob(20.0, 18.0, 7.0) + 0.6 * blob(46.0, 30.0, 11.0);
        let ridge = 0.5 + 0.5 * ((fx * 0.35 + fy * 0.2).sin());
        [0.2 + 0.6 * a, 0.3 * ridge + 0.4 * a, 0.5 * ridge, 1.0]
    })
}

const W: u32 = 64;
const H: u32 = 48;

fn largest(img: &ImageData) -> f32 {
    img.pixels.iter().fold(0.0f32, |m, v| m.max(v.abs()))
}

/// The error of `gpu` against `cpu` relative to the largest value of `cpu`, and the fraction
/// of values whose relative error exceeds `tolerance`.
fn compare(gpu: &ImageData, cpu: &ImageData, tolerance: f32) -> (f32, f32) {
    let scale = largest(cpu).max(1e-20);
    let bad = gpu
        .pixels
        .iter()
        .zip(&cpu.pixels)
        .filter(|(a, b)| ((*a - *b).abs() / scale) > tolerance)
        .count();
    (
        max_abs_diff(gpu, cpu) / scale,
        bad as f32 / gpu.pixels.len() as f32,
    )
}

fn assert_matches(gpu: &ImageData, cpu: &ImageData, tolerance: f32, what: &str) {
    let (err, _) = compare(gpu, cpu, tolerance);
    assert!(
        err <= tolerance,
        "{what}: relative error {err} above {tolerance}"
    );
}

/// All but `fraction` of the values within `tolerance`: for stages that walk streamlines,
/// where a rounding difference can send a walk along a neighbouring path.
fn assert_mostly_matches(
    gpu: &ImageData,
    cpu: &ImageData,
    tolerance: f32,
    fraction: f32,
    what: &str,
) {
    let (_, bad) = compare(gpu, cpu, tolerance);
    assert!(
        bad <= fraction,
        "{what}: {:.2}% of values off by more than {tolerance}",
        bad * 100.0
    );
}

fn tensor_of(img: &ImageData) -> ImageData {
    flow::gradient_tensor(img, 3)
}

fn constant_scale(sigma: f32) -> ImageData {
    ImageData::from_fn(W, H, 1, |_, _| [sigma, 0.0, 0.0, 0.0])
}

fn varying_scale() -> ImageData {
    ImageData::from_fn(W, H, 1, |x, y| {
        [
            0.4 + 6.0 * x as f32 / W as f32 + 0.05 * y as f32,
            0.0,
            0.0,
            0.0,
        ]
    })
}

#[test]
fn gradient_tensor_matches() {
    let img = photo(W, H);
    let gpu = run_node("gradient_tensor", "", &[("image", img.clone())], "tensor");
    assert_matches(&gpu, &tensor_of(&img), 1e-5, "gradient tensor");
}

#[test]
fn slope_tensor_sums_two_channels() {
    let slopes = ImageData::from_fn(W, H, 2, |x, y| {
        [(x as f32 * 0.2).sin(), (y as f32 * 0.13).cos(), 0.0, 0.0]
    });
    let gpu = run_node("slope_tensor", "", &[("slopes", slopes.clone())], "tensor");
    assert_matches(
        &gpu,
        &flow::gradient_tensor(&slopes, 2),
        1e-5,
        "slope tensor",
    );
}

#[test]
fn the_scale_space_pyramid_matches_at_every_level() {
    // Read through structure_tensor at scales from below level 0 to beyond the top level.
    let tensor = tensor_of(&photo(W, H));
    let pyr = flow::scale_space(&tensor);
    for sigma in [0.3, 1.0, 1.7, 3.0, 5.5, 12.0, 40.0] {
        let scale = constant_scale(sigma);
        let gpu = structure_tensor_on_gpu(&tensor, &scale);
        assert_matches(
            &gpu,
            &flow::structure_tensor(&tensor, &pyr, &scale),
            2e-4,
            &format!("sigma {sigma}"),
        );
    }
}

/// The largest difference, over the middle of the image and the colour channels, between
/// the GPU scale space read at a constant `sigma` and an exact Gaussian blur (f64,
/// separable direct convolution), as a fraction of the field's range.
fn scale_space_error(field: &ImageData, sigma: f32) -> f32 {
    let exact = warpgraph_tests::reference::gaussian_blur(field, sigma as f64);
    let scale = ImageData::from_fn(field.width, field.height, 1, |_, _| [sigma, 0.0, 0.0, 0.0]);
    let gpu = structure_tensor_on_gpu(field, &scale);
    let (lo, hi) = field
        .pixels
        .iter()
        .fold((f32::MAX, f32::MIN), |(lo, hi), v| (lo.min(*v), hi.max(*v)));
    let margin = (3.0 * sigma).ceil() as u32;
    let mut worst = 0.0f32;
    for y in margin..field.height - margin {
        for x in margin..field.width - margin {
            for c in 0..3 {
                worst = worst.max((gpu.get(x, y)[c] - exact.get(x, y)[c]).abs());
            }
        }
    }
    worst / (hi - lo)
}

#[test]
fn the_scale_space_approximates_a_true_gaussian() {
    // Read at a constant scale, the pyramid is close to an exact Gaussian blur: within 3.1 %
    // of the range on a smooth field, 6.3 % on a rendering, whose fine detail the
    // pyramid's coarse levels alias a little.
    let img = photo(96, 96);
    let smooth = ImageData::from_fn(96, 96, 4, |x, y| img.get(x, y));
    let render = warpgraph_runtime::image_io::load_image(
        &warpgraph_runtime::testing::checkout().join("samples/synthetic/rendered.png"),
        warpgraph_graph::PortType::Color,
        warpgraph_runtime::image_io::Encoding::Srgb,
    )
    .unwrap();
    // (sigma, measured on the smooth field, measured on the rendering); the bounds sit a
    // tenth above.
    for (sigma, smooth_measured, render_measured) in [
        (1.5f32, 0.0019, 0.0599),
        (3.0, 0.0151, 0.0576),
        (6.0, 0.0306, 0.0631),
    ] {
        let (a, b) = (
            scale_space_error(&smooth, sigma),
            scale_space_error(&render, sigma),
        );
        eprintln!(
            "sigma {sigma}: {a:.4} of the range on the smooth field, {b:.4} on the rendering"
        );
        assert!(
            a < 1.1 * smooth_measured,
            "sigma {sigma}: smooth field off by {a:.4}"
        );
        assert!(
            b < 1.1 * render_measured,
            "sigma {sigma}: rendering off by {b:.4}"
        );
    }
}

#[test]
fn scale_selection_matches_for_several_gammas() {
    let tensor = tensor_of(&photo(W, H));
    let pyr = flow::scale_space(&tensor);
    for gamma in [0.1f32, 0.5, 1.2] {
        let params =
            format!("\"gamma\": {gamma:?}, \"s_min\": 0.5, \"s_max\": 8.0, \"scales\": 10");
        let gpu = run_node(
            "scale_selection",
            &params,
            &[("tensor", tensor.clone())],
            "scale",
        );
        let cpu = flow::scale_selection(&tensor, &pyr, gamma, 0.5, 8.0, 10);
        assert_matches(&gpu, &cpu, 2e-4, &format!("scale selection, gamma {gamma}"));
    }
}

/// Scales up to 64 px read every level of a 64x48 pyramid (versions beyond the sixth are
/// read in a loop, the finer ones in straight-line code).
#[test]
fn scale_selection_matches_over_every_level() {
    let tensor = tensor_of(&photo(W, H));
    let pyr = flow::scale_space(&tensor);
    let params = "\"gamma\": 1.2, \"s_min\": 0.5, \"s_max\": 64.0, \"scales\": 16";
    let gpu = run_node(
        "scale_selection",
        params,
        &[("tensor", tensor.clone())],
        "scale",
    );
    let cpu = flow::scale_selection(&tensor, &pyr, 1.2, 0.5, 64.0, 16);
    assert_matches(&gpu, &cpu, 2e-4, "scale selection to 64 px");
}

#[test]
fn structure_tensor_at_varying_scales_matches() {
    let tensor = tensor_of(&photo(W, H));
    let scale = varying_scale();
    let gpu = structure_tensor_on_gpu(&tensor, &scale);
    let cpu = flow::structure_tensor(&tensor, &flow::scale_space(&tensor), &scale);
    assert_matches(&gpu, &cpu, 2e-4, "structure tensor");
}

#[test]
fn coherence_matches() {
    let tensor = flow::structure_tensor(
        &tensor_of(&photo(W, H)),
        &flow::scale_space(&tensor_of(&photo(W, H))),
        &constant_scale(2.0),
    );
    let scale = varying_scale();
    let gpu = run_node(
        "coherence",
        "",
        &[("tensor", tensor.clone()), ("scale", scale.clone())],
        "output",
    );
    assert_mostly_matches(
        &gpu,
        &flow::coherence(&tensor, &scale),
        1e-3,
        0.005,
        "coherence",
    );
}

#[test]
fn max_eigenvalue_matches() {
    let tensor = tensor_of(&photo(W, H));
    let gpu = run_node(
        "max_eigenvalue",
        "",
        &[("tensor", tensor.clone())],
        "output",
    );
    assert_matches(&gpu, &flow::max_eigenvalue(&tensor), 1e-5, "max eigenvalue");
}

#[test]
fn local_adaptation_matches_and_is_zero_on_flat_input() {
    let value = flow::max_eigenvalue(&tensor_of(&photo(W, H)));
    let scale = varying_scale();
    let gpu = run_node(
        "local_adaptation",
        "",
        &[("value", value.clone()), ("scale", scale.clone())],
        "output",
    );
    assert_mostly_matches(
        &gpu,
        &flow::local_adaptation(&value, &scale),
        1e-3,
        0.01,
        "local adaptation",
    );
    let flat = ImageData::from_fn(W, H, 1, |_, _| [0.25, 0.0, 0.0, 0.0]);
    let gpu = run_node(
        "local_adaptation",
        "",
        &[("value", flat), ("scale", scale)],
        "output",
    );
    assert!(
        gpu.pixels.iter().all(|v| *v == 0.0),
        "a flat field adapts to exactly 0, never NaN"
    );
}

#[test]
fn guiding_flow_matches_and_has_unit_length() {
    let value = ImageData::from_fn(W, H, 1, |x, y| {
        [
            ((x as f32 - 30.0).powi(2) + (y as f32 - 20.0).powi(2))
                .sqrt()
                .sin(),
            0.0,
            0.0,
            0.0,
        ]
    });
    let scale = varying_scale();
    let gpu = run_node(
        "guiding_flow",
        "",
        &[("value", value.clone()), ("scale", scale.clone())],
        "flow",
    );
    assert_mostly_matches(
        &gpu,
        &flow::guiding_flow(&value, &scale),
        2e-3,
        0.01,
        "guiding flow",
    );
    for y in 0..H {
        for x in 0..W {
            let f = gpu.get(x, y);
            let len = (f[0] * f[0] + f[1] * f[1]).sqrt();
            assert!(
                len == 0.0 || (len - 1.0).abs() < 1e-4,
                "flow at ({x}, {y}) has length {len}"
            );
        }
    }
}

fn smooth_flow() -> ImageData {
    ImageData::from_fn(W, H, 2, |x, y| {
        let a = 0.08 * x as f32 + 0.05 * y as f32;
        [a.cos(), a.sin(), 0.0, 0.0]
    })
}

#[test]
fn warp_matches_algorithm_2_for_both_signs_and_an_alpha_map() {
    let scale = varying_scale();
    let map = ImageData::from_fn(W / 2, H / 2, 1, |x, _| {
        [x as f32 / (W / 2) as f32, 0.0, 0.0, 0.0]
    });
    for alpha in [-1.0f32, 0.5, 1.7] {
        let params = format!("\"alpha\": {alpha:?}");
        let gpu = run_node(
            "warp",
            &params,
            &[("flow", smooth_flow()), ("scale", scale.clone())],
            "output",
        );
        assert_mostly_matches(
            &gpu,
            &flow::warp(&smooth_flow(), &scale, alpha, None),
            1e-3,
            0.005,
            &format!("warp alpha {alpha}"),
        );
        let gpu = run_node(
            "warp",
            &params,
            &[
                ("flow", smooth_flow()),
                ("scale", scale.clone()),
                ("alpha_map", map.clone()),
            ],
            "output",
        );
        let cpu = flow::warp(&smooth_flow(), &scale, alpha, Some(&map));
        assert_mostly_matches(
            &gpu,
            &cpu,
            1e-3,
            0.005,
            &format!("warp alpha {alpha} with a map"),
        );
    }
}

#[test]
fn warp_smoothing_matches() {
    let d = flow::warp(&smooth_flow(), &varying_scale(), -1.3, None);
    let gpu = run_node(
        "warp_smoothing",
        "\"strength\": 1.0",
        &[("warp", d.clone()), ("scale", varying_scale())],
        "output",
    );
    assert_matches(
        &gpu,
        &flow::warp_smoothing(&d, &varying_scale(), 1.0),
        2e-4,
        "warp smoothing",
    );
}

#[test]
fn compose_matches_with_a_mask_and_a_lower_resolution_warp() {
    let img = photo(W, H);
    let d = flow::warp(&smooth_flow(), &varying_scale(), 1.0, None);
    let gpu = run_node(
        "compose",
        "",
        &[("image", img.clone()), ("warp", d.clone())],
        "output",
    );
    assert_matches(&gpu, &flow::compose(&img, &d, None), 1e-4, "compose");
    let mask = ImageData::from_fn(W, H, 1, |x, _| {
        [if x < W / 2 { 0.0 } else { 1.0 }, 0.0, 0.0, 0.0]
    });
    let small = ImageData::from_fn(W / 2, H / 2, 2, |x, y| d.get(2 * x, 2 * y));
    let gpu = run_node(
        "compose",
        "",
        &[
            ("image", img.clone()),
            ("warp", small.clone()),
            ("mask", mask.clone()),
        ],
        "output",
    );
    assert_matches(
        &gpu,
        &flow::compose(&img, &small, Some(&mask)),
        1e-4,
        "masked compose from a half-size warp",
    );
}
