//! The flow-warp pipeline as shipped (graphs/flow_warp.ron) shown to do what the paper says:
//! alpha = 0 and a zero mask leave the image alone, sharpening narrows edges and rounding
//! widens them, larger features select larger scales, the tensor follows the gradient, and
//! a slider drag re-runs only what it must.

use warpgraph_graph::{Graph, ParamRef, ParamValue, PortRef};
use warpgraph_runtime::testing::project_engine;
use warpgraph_runtime::{Engine, ImageData, Request, testing::checkout};
use warpgraph_tests::read_port;

fn flow_warp(image: ImageData) -> Engine {
    let path = checkout().join("graphs/flow_warp.ron");
    let mut engine = project_engine();
    engine.set_graph(Graph::load(&path).unwrap(), path.parent().unwrap());
    engine.set_image("image", image);
    engine
}

fn port(text: &str) -> PortRef {
    text.parse().unwrap()
}

fn read(engine: &mut Engine, ports: &[&str]) -> warpgraph_runtime::Report {
    engine
        .evaluate(&Request {
            read: ports.iter().map(|p| port(p)).collect(),
            ..Request::default()
        })
        .unwrap()
}

fn result(engine: &mut Engine) -> ImageData {
    read_port(engine, "compose.output")
}

/// A vertical soft step 0.5 + 0.5 tanh((x - centre) / w), grey.
fn step(width: u32, height: u32, w: f32) -> ImageData {
    let centre = width as f32 / 2.0;
    ImageData::from_fn(width, height, 4, |x, _| {
        let v = 0.5 + 0.5 * ((x as f32 + 0.5 - centre) / w).tanh();
        [v, v, v, 1.0]
    })
}

/// Width between the 10 % and 90 % crossings along row `y`, interpolated.
fn rise_width(img: &ImageData, y: u32) -> f32 {
    let values: Vec<f32> = (0..img.width).map(|x| img.get(x, y)[0]).collect();
    let (lo, hi) = (values[0], values[values.len() - 1]);
    let crossing = |level: f32| -> f32 {
        let target = lo + level * (hi - lo);
        for x in 1..values.len() {
            let (a, b) = (values[x - 1], values[x]);
            if (a - target) * (b - target) <= 0.0 && a != b {
                return (x - 1) as f32 + (target - a) / (b - a);
            }
        }
        f32::NAN
    };
    crossing(0.9) - crossing(0.1)
}

#[test]
fn alpha_zero_returns_the_input_exactly() {
    let img = step(64, 32, 4.0);
    let mut engine = flow_warp(img.clone());
    engine.set_param_text("alpha", "0").unwrap();
    assert_eq!(result(&mut engine), img);
}

#[test]
fn a_zero_mask_returns_the_input_exactly() {
    let img = step(64, 32, 4.0);
    let mut engine = flow_warp(img.clone());
    engine.set_image("mask", ImageData::from_fn(64, 32, 1, |_, _| [0.0; 4]));
    assert_eq!(result(&mut engine), img);
}

#[test]
fn sharpening_narrows_a_soft_edge_and_rounding_widens_it() {
    let img = step(96, 24, 5.0);
    let before = rise_width(&img, 12);
    let mut engine = flow_warp(img);
    let mut width_at = |alpha: &str| {
        engine.set_param_text("alpha", alpha).unwrap();
        rise_width(&result(&mut engine), 12)
    };
    let sharpened = width_at("-1");
    let rounded = width_at("1");
    eprintln!("10-90 % widths: {before:.3} before, {sharpened:.3} at alpha -1, {rounded:.3} at +1");
    // 2 w atanh(0.8) = 10.986 px for the tanh step of w = 5, sampled at pixel centres.
    assert!((before - 10.99).abs() < 0.02, "width before {before}");
    // Measured 6.02 and 20.49 px (docs/ALGORITHM-NOTES.md).
    assert!(
        (sharpened - 6.02).abs() < 0.1,
        "alpha -1: 10-90 % width {sharpened} vs {before} before"
    );
    assert!(
        (rounded - 20.49).abs() < 0.2,
        "alpha +1: 10-90 % width {rounded} vs {before} before"
    );
}

/// A soft disc of radius `radius` centred at (`cx`, `cy`), on a grey background.
fn disc(x: u32, y: u32, cx: f32, cy: f32, radius: f32) -> f32 {
    let r = ((x as f32 + 0.5 - cx).powi(2) + (y as f32 + 0.5 - cy).powi(2)).sqrt();
    0.5 * (1.0 - ((r - radius) / 1.5).tanh())
}

/// Mean selected scale within `reach` pixels of (`cx`, `cy`).
fn mean_scale_near(scale: &ImageData, cx: f32, cy: f32, reach: f32) -> f32 {
    let mut sum = 0.0;
    let mut count = 0;
    for y in 0..scale.height {
        for x in 0..scale.width {
            if (x as f32 + 0.5 - cx).hypot(y as f32 + 0.5 - cy) <= reach {
                sum += scale.get(x, y)[0];
                count += 1;
            }
        }
    }
    sum / count as f32
}

#[test]
fn larger_features_select_larger_scales() {
    // Three discs of radius 3, 7 and 14 side by side (paper Fig. 7 and 13: features of
    // different sizes in one image). The scale is averaged over each disc and its rim.
    let discs = [(16.0, 3.0), (48.0, 7.0), (104.0, 14.0)];
    let image = ImageData::from_fn(128, 48, 4, |x, y| {
        let v = 0.2
            + 0.6
                * discs
                    .iter()
                    .map(|&(cx, r)| disc(x, y, cx, 24.0, r))
                    .sum::<f32>();
        [v, v, v, 1.0]
    });
    let mut engine = flow_warp(image);
    engine.set_param_text("s_max", "12").unwrap();
    let scale = read(&mut engine, &["scale_selection.scale"])
        .images
        .remove(&port("scale_selection.scale"))
        .unwrap();
    let means: Vec<f32> = discs
        .iter()
        .map(|&(cx, r)| mean_scale_near(&scale, cx, 24.0, r + 2.0))
        .collect();
    eprintln!("mean sigma over discs of radius 3, 7, 14 (s_max 12): {means:?}");
    // Measured 4.25, 5.15, 6.16 (docs/ALGORITHM-NOTES.md).
    for (mean, measured) in means.iter().zip([4.25, 5.15, 6.16]) {
        assert!(
            (mean - measured).abs() < 0.03,
            "mean sigma over discs of radius 3, 7, 14: {means:?}"
        );
    }
}

#[test]
fn gamma_biases_the_selected_scale() {
    let rings = ImageData::from_fn(64, 64, 4, |x, y| {
        let v = 0.5 + 0.4 * ((x as f32 - 32.0).hypot(y as f32 - 32.0) * 0.6).sin();
        [v, v, v, 1.0]
    });
    let mean_with = |gamma: &str| {
        let mut engine = flow_warp(rings.clone());
        engine.set_param_text("gamma", gamma).unwrap();
        let s = read(&mut engine, &["scale_selection.scale"])
            .images
            .remove(&port("scale_selection.scale"))
            .unwrap();
        s.pixels.iter().sum::<f32>() / s.pixels.len() as f32
    };
    // The paper takes gamma in R: below 0 it biases toward the smallest scales further.
    let means: Vec<f32> = ["-1", "0.1", "0.5", "1.5"]
        .iter()
        .map(|g| mean_with(g))
        .collect();
    eprintln!("mean sigma at gamma -1, 0.1, 0.5, 1.5: {means:?}");
    assert!(
        means.windows(2).all(|p| p[0] < p[1]),
        "mean sigma at gamma -1, 0.1, 0.5, 1.5: {means:?}"
    );
    // Measured 1.00, 3.10, 4.33, 6.21 (docs/ALGORITHM-NOTES.md).
    for (mean, measured) in means.iter().zip([1.00, 3.10, 4.33, 6.21]) {
        assert!(
            (mean - measured).abs() < 0.03,
            "mean sigma at gamma -1, 0.1, 0.5, 1.5: {means:?}"
        );
    }
}

#[test]
fn the_tensor_orientation_follows_the_analytic_gradient() {
    // Concentric rings: the gradient is radial everywhere.
    let (w, h) = (96u32, 96u32);
    let (cx, cy) = (48.0f32, 48.0f32);
    let rings = ImageData::from_fn(w, h, 4, |x, y| {
        let r = ((x as f32 + 0.5 - cx).powi(2) + (y as f32 + 0.5 - cy).powi(2)).sqrt();
        let v = 0.5 + 0.4 * (r * 0.5).sin();
        [v, v, v, 1.0]
    });
    let mut engine = flow_warp(rings);
    let tensor = read(&mut engine, &["structure_tensor.output"])
        .images
        .remove(&port("structure_tensor.output"))
        .unwrap();
    let mut total = 0.0f64;
    let mut count = 0;
    for y in 0..h {
        for x in 0..w {
            let (dx, dy) = (x as f32 + 0.5 - cx, y as f32 + 0.5 - cy);
            let r = (dx * dx + dy * dy).sqrt();
            if !(12.0..40.0).contains(&r) {
                continue;
            }
            let (_, _, v, _) = warpgraph_tests::flow::eigen(tensor.get(x, y));
            // Orientations: compare modulo 180 degrees.
            let cos = ((v[0] * dx + v[1] * dy) / r).abs().min(1.0);
            total += (cos.acos() as f64).to_degrees();
            count += 1;
        }
    }
    let mean_error = total / count as f64;
    eprintln!("mean orientation error {mean_error:.4} degrees");
    // Measured 0.05 degrees (docs/ALGORITHM-NOTES.md).
    assert!(
        mean_error < 0.08,
        "mean orientation error {mean_error} degrees"
    );
}

#[test]
fn changing_alpha_reruns_only_warp_smoothing_and_composition() {
    let mut engine = flow_warp(step(48, 32, 3.0));
    read(&mut engine, &["compose.output"]);
    engine
        .set_param(&ParamRef::new("warp", "alpha"), ParamValue::Float(0.7))
        .unwrap();
    let report = read(&mut engine, &["compose.output"]);
    assert_eq!(report.ran_ids(), vec!["warp", "warp_smoothing", "compose"]);
}

#[test]
fn changing_the_mask_reruns_composition_alone() {
    let mut engine = flow_warp(step(48, 32, 3.0));
    engine.set_image("mask", ImageData::from_fn(48, 32, 1, |_, _| [1.0; 4]));
    read(&mut engine, &["compose.output"]);
    engine.set_image(
        "mask",
        ImageData::from_fn(48, 32, 1, |x, _| [x as f32 / 48.0, 0.0, 0.0, 0.0]),
    );
    let report = read(&mut engine, &["compose.output"]);
    // The mask's own input node uploads the new mask; of the GPU stages, only composition runs.
    assert_eq!(report.ran_ids(), vec!["mask", "compose"]);
}

#[test]
fn the_analysis_resolution_warps_the_full_resolution_image() {
    let img = step(96, 48, 6.0);
    let mut engine = flow_warp(img.clone());
    engine.set_param_text("analysis_scale", "0.5").unwrap();
    let report = read(&mut engine, &["compose.output", "warp_smoothing.output"]);
    let out = &report.images[&port("compose.output")];
    let d = &report.images[&port("warp_smoothing.output")];
    assert_eq!(
        (out.width, out.height),
        (96, 48),
        "the result keeps the image's resolution"
    );
    assert_eq!(
        (d.width, d.height),
        (48, 24),
        "the analysis runs at half resolution"
    );
    assert!(rise_width(out, 24) < 0.9 * rise_width(&img, 24));
}
