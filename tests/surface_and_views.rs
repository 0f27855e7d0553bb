//! The synthetic-object nodes (height field, normals, slopes, matcap, lit sphere), the view
//! nodes, and the two classic operators the paper compares against.

use warpgraph_graph::Graph;
use warpgraph_runtime::testing::project_engine;
use warpgraph_runtime::{ImageData, Request, testing::checkout};
use warpgraph_tests::{run_graph, run_node, run_shipped};

#[test]
fn slopes_of_the_normals_of_a_plane_are_its_gradient() {
    // h = 0.3 x - 0.2 y, depth 2: slopes (0.6, -0.4) everywhere but the clamped borders.
    let heights = ImageData::from_fn(32, 24, 1, |x, y| {
        [0.3 * x as f32 - 0.2 * y as f32, 0.0, 0.0, 0.0]
    });
    let slopes = run_graph(
        r#"(version: 1,
            nodes: [(id: "h", kind: "scalar_input"), (id: "n", kind: "height_to_normals", params: {"depth": 2.0}),
                    (id: "m", kind: "normals_to_slopes")],
            edges: [(from: "h.scalar", to: "n.heights"), (from: "n.normals", to: "m.normals")])"#,
        &[("h", heights)],
        "m.slopes",
    );
    for y in 1..23 {
        for x in 1..31 {
            let s = slopes.get(x, y);
            assert!(
                (s[0] - 0.6).abs() < 1e-4 && (s[1] + 0.4).abs() < 1e-4,
                "({x}, {y}): {s:?}"
            );
        }
    }
}

#[test]
fn a_lit_sphere_shades_each_normal_with_the_matcap_colour_for_it() {
    // A matcap whose colour encodes where it was read: red = u, green = v.
    let matcap = ImageData::from_fn(64, 64, 4, |x, y| {
        [(x as f32 + 0.5) / 64.0, (y as f32 + 0.5) / 64.0, 0.0, 1.0]
    });
    let normals = ImageData::from_fn(8, 8, 4, |x, y| {
        let n = [x as f32 / 8.0 - 0.45, y as f32 / 8.0 - 0.45];
        let z = (1.0 - n[0] * n[0] - n[1] * n[1]).sqrt();
        [0.5 * (n[0] + 1.0), 0.5 * (n[1] + 1.0), 0.5 * (z + 1.0), 1.0]
    });
    let out = run_node(
        "lit_sphere",
        "",
        &[("normals", normals.clone()), ("matcap", matcap)],
        "output",
    );
    for y in 0..8 {
        for x in 0..8 {
            let (n, c) = (normals.get(x, y), out.get(x, y));
            assert!(
                (c[0] - n[0]).abs() < 1e-4 && (c[1] - n[1]).abs() < 1e-4,
                "({x}, {y}): {c:?} for {n:?}"
            );
        }
    }
}

#[test]
fn the_matcap_is_brightest_toward_the_light() {
    let m = run_node(
        "matcap",
        "\"size\": 64, \"light\": [0.0, -1.0, 1.0, 0.0]",
        &[],
        "output",
    );
    let brightness = |x: u32, y: u32| m.get(x, y)[0] + m.get(x, y)[1] + m.get(x, y)[2];
    assert!(
        brightness(32, 16) > brightness(32, 48),
        "a light from above lights the top"
    );
}

#[test]
fn the_height_field_is_deterministic_and_changes_with_its_seed() {
    let a = run_node(
        "height_field",
        "\"width\": 48, \"height\": 32, \"seed\": 3",
        &[],
        "output",
    );
    let b = run_node(
        "height_field",
        "\"width\": 48, \"height\": 32, \"seed\": 3",
        &[],
        "output",
    );
    let c = run_node(
        "height_field",
        "\"width\": 48, \"height\": 32, \"seed\": 4",
        &[],
        "output",
    );
    assert_eq!(a, b);
    assert_ne!(a, c);
    assert!(a.pixels.iter().all(|v| v.is_finite()) && a.pixels.iter().any(|v| *v != 0.0));
}

#[test]
fn the_scalar_view_maps_its_range_onto_the_colour_map() {
    let ramp = ImageData::from_fn(32, 4, 1, |x, _| [x as f32 * 3.0 - 10.0, 0.0, 0.0, 0.0]);
    let out = run_node(
        "scalar_view",
        "\"map\": \"grey\"",
        &[("value", ramp)],
        "output",
    );
    assert!(
        out.get(0, 0)[0].abs() < 1e-5,
        "the minimum is black: {:?}",
        out.get(0, 0)
    );
    assert!(
        (out.get(31, 0)[0] - 1.0).abs() < 1e-5,
        "the maximum is white: {:?}",
        out.get(31, 0)
    );
    assert!((out.get(16, 2)[0] - 16.0 / 31.0).abs() < 1e-4);
}

#[test]
fn the_tensor_view_gives_its_hue_by_orientation() {
    // Horizontal and vertical major eigenvectors of equal strength: hues half a turn apart.
    let tensor = ImageData::from_fn(32, 16, 4, |x, _| {
        if x < 16 {
            [1.0, 0.0, 0.0, 0.0]
        } else {
            [0.0, 0.0, 1.0, 0.0]
        }
    });
    let out = run_node(
        "tensor_view",
        "\"length\": 0.0",
        &[("tensor", tensor)],
        "output",
    );
    assert!(out.pixels.iter().all(|v| v.is_finite()));
    // The hue of an RGB colour in turns, by the usual hexagonal formula.
    let hue = |c: [f32; 4]| {
        let (r, g, b) = (c[0] as f64, c[1] as f64, c[2] as f64);
        let (max, min) = (r.max(g).max(b), r.min(g).min(b));
        let d = max - min;
        assert!(d > 0.05, "{c:?} is nearly grey");
        let sector = if max == r {
            ((g - b) / d).rem_euclid(6.0)
        } else if max == g {
            (b - r) / d + 2.0
        } else {
            (r - g) / d + 4.0
        };
        sector / 6.0
    };
    // Horizontal: hue 0 (red); vertical: a quarter turn of the eigenvector, which the view
    // maps to half a turn of hue (orientations repeat every half turn): 0.5 (cyan).
    for y in [3, 8, 12] {
        let (left, right) = (hue(out.get(4, y)), hue(out.get(28, y)));
        let from_red = left.min(1.0 - left);
        assert!(from_red < 0.005, "horizontal: hue {left:.4}, expected 0");
        assert!(
            (right - 0.5).abs() < 0.005,
            "vertical: hue {right:.4}, expected 0.5"
        );
    }
}

#[test]
fn the_warp_view_draws_an_undistorted_grid_for_a_zero_warp() {
    let zero = ImageData::from_fn(33, 33, 2, |_, _| [0.0; 4]);
    let out = run_node("warp_view", "\"spacing\": 8.0", &[("warp", zero)], "output");
    // Pixel centres at 8k + 0.5 sit half a pixel from the lines at 8k: partly covered; the
    // cell centres are background.
    assert!(out.get(8, 4)[0] > 0.5, "{:?}", out.get(8, 4));
    assert!(out.get(4, 4)[0] < 0.1, "{:?}", out.get(4, 4));
}

/// A vertical soft step.
fn step(width: u32, height: u32) -> ImageData {
    ImageData::from_fn(width, height, 4, |x, _| {
        let v = 0.5 + 0.5 * ((x as f32 + 0.5 - width as f32 / 2.0) / 4.0).tanh();
        [v, v, v, 1.0]
    })
}

fn steepest(img: &ImageData) -> f32 {
    (1..img.width)
        .map(|x| (img.get(x, 4)[0] - img.get(x - 1, 4)[0]).abs())
        .fold(0.0, f32::max)
}

#[test]
fn the_shock_filter_steepens_an_edge() {
    let img = step(48, 8);
    let out = run_node(
        "shock_filter",
        "\"iterations\": 20",
        &[("input", img.clone())],
        "output",
    );
    assert!(
        steepest(&out) > 1.5 * steepest(&img),
        "{} vs {}",
        steepest(&out),
        steepest(&img)
    );
}

fn value_range(img: &ImageData) -> (f32, f32) {
    img.pixels
        .iter()
        .step_by(img.channels)
        .fold((f32::MAX, f32::MIN), |(a, b), v| (a.min(*v), b.max(*v)))
}

#[test]
fn unsharp_masking_changes_intensities_where_warping_only_moves_them() {
    // Paper Fig. 16: the classic operators change pixel values (unsharp masking overshoots
    // the original range); flow-guided warping moves pixels, so its values stay in range.
    let img = step(48, 8);
    let (lo, hi) = value_range(&img);
    let unsharp = run_shipped(
        "unsharp_mask.ron",
        img.clone(),
        &[("amount", "2")],
        "result.output",
    );
    let (u_lo, u_hi) = value_range(&unsharp);
    assert!(
        u_lo < lo - 0.005 && u_hi > hi + 0.005,
        "unsharp masking: {u_lo}..{u_hi} from {lo}..{hi}"
    );
    let warped = run_shipped("flow_warp.ron", img, &[("alpha", "-1")], "compose.output");
    let (w_lo, w_hi) = value_range(&warped);
    assert!(
        w_lo >= lo - 1e-6 && w_hi <= hi + 1e-6,
        "warping: {w_lo}..{w_hi} from {lo}..{hi}"
    );
    assert!(
        steepest(&warped) > 1.2 * steepest(&step(48, 8)),
        "and it does sharpen"
    );
}

#[test]
fn surface_based_warping_runs_on_the_synthetic_sample() {
    let path = checkout().join("graphs/flow_warp_surface.ron");
    let mut engine = project_engine();
    engine.set_graph(Graph::load(&path).unwrap(), path.parent().unwrap());
    let ports = ["compose.output", "image.image"].map(|p| p.parse().unwrap());
    let report = engine
        .evaluate(&Request {
            read: ports.to_vec(),
            ..Request::default()
        })
        .unwrap();
    let (out, input) = (&report.images[&ports[0]], &report.images[&ports[1]]);
    assert_eq!((out.width, out.height), (256, 192));
    assert!(out.pixels.iter().all(|v| v.is_finite()));
    let changed = out
        .pixels
        .iter()
        .zip(&input.pixels)
        .filter(|(a, b)| (*a - *b).abs() > 0.02)
        .count();
    assert!(
        changed > out.pixels.len() / 20,
        "the warp moves a visible part of the image"
    );
}
