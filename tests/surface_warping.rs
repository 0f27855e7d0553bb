//! Surface-based warping read geometrically (paper Sec. 4.3, Fig. 10): sharpening raises the
//! mean curvature of a surface's strongest ridges and rounding lowers it, on heights
//! reconstructed from the warped normals; alpha 0 gives the input back.

use std::path::Path;

use warpgraph_graph::Graph;
use warpgraph_runtime::ImageData;
use warpgraph_runtime::testing::{checkout, project_engine};
use warpgraph_tests::{read_port, run_node};

/// The Fig. 10 graph on `heights`, with its parameters set, reading the outputs named.
fn fig10(heights: &ImageData, sets: &[(&str, &str)], outputs: &[&str]) -> Vec<ImageData> {
    let path = checkout().join("graphs/fig10_surface_warp.ron");
    let mut engine = project_engine();
    engine.set_graph(Graph::load(&path).expect("shipped graph"), Path::new("."));
    engine.set_image("heights", heights.clone());
    for (name, value) in sets {
        engine.set_param_text(name, value).expect("parameter");
    }
    outputs
        .iter()
        .map(|name| {
            let port = engine
                .graph()
                .output(name)
                .expect("graph output")
                .port
                .to_string();
            read_port(&mut engine, &port)
        })
        .collect()
}

/// The 99th percentile of the mean curvature away from the borders: the strongest ridges.
fn strongest_curvature(curvature: &ImageData, border: u32) -> f64 {
    let mut values = Vec::new();
    for y in border..curvature.height - border {
        for x in border..curvature.width - border {
            values.push(curvature.get(x, y)[0] as f64);
        }
    }
    values.sort_by(f64::total_cmp);
    values[values.len() * 99 / 100]
}

/// Two parallel vertical ridges, 20 px high, sigma 8 px, 56 px apart.
fn ridges() -> ImageData {
    ImageData::from_fn(256, 192, 1, |x, _| {
        let x = x as f64 + 0.5;
        let ridge = |c: f64| 20.0 * (-(x - c).powi(2) / (2.0 * 64.0)).exp();
        [(ridge(100.0) + ridge(156.0)) as f32, 0.0, 0.0, 0.0]
    })
}

/// The mean over rows (away from the top and bottom) of each ridge's crest curvature: the
/// largest within 12 px of its centre line.
fn crest_curvature(curvature: &ImageData) -> f64 {
    let mut sum = 0.0;
    let mut n = 0.0;
    for y in 16..curvature.height - 16 {
        for centre in [100i64, 156] {
            let crest = (centre - 12..=centre + 12)
                .map(|x| curvature.get(x as u32, y)[0] as f64)
                .fold(f64::MIN, f64::max);
            sum += crest;
            n += 1.0;
        }
    }
    sum / n
}

/// The change in percent of the Fig. 10 curvature measure `measure` of the sharpened and the
/// rounded surface from the input's (all three reconstructed from normals).
fn curvature_changes(heights: &ImageData, measure: fn(&ImageData) -> f64) -> (f64, f64) {
    let names = ["curvature", "sharpened_curvature", "rounded_curvature"];
    let k: Vec<f64> = fig10(heights, &[("depth", "1.0")], &names)
        .iter()
        .map(measure)
        .collect();
    (100.0 * (k[1] / k[0] - 1.0), 100.0 * (k[2] / k[0] - 1.0))
}

fn assert_near(what: &str, got: f64, measured: f64) {
    assert!(
        (got - measured).abs() < 4.0,
        "{what}: {got:+.1} %, measured {measured:+.1} % when this test was written"
    );
}

#[test]
fn sharpening_raises_the_curvature_of_blob_ridges_and_rounding_lowers_it() {
    // (cell, seed, measured change sharpened, rounded): 99th percentile of H inside a
    // 12 px border.
    for (cell, seed, sharpened, rounded) in [
        (48.0, 1, 22.3, -20.7),
        (48.0, 3, 22.9, -23.2),
        (32.0, 5, 17.9, -13.8),
        (64.0, 7, 28.0, -16.8),
    ] {
        let blobs = run_node(
            "height_field",
            &format!("\"width\": 256, \"height\": 192, \"cell\": {cell}, \"seed\": {seed}"),
            &[],
            "output",
        );
        let (s, r) = curvature_changes(&blobs, |c| strongest_curvature(c, 12));
        eprintln!("blobs, cell {cell}, seed {seed}: sharpened {s:+.1} %, rounded {r:+.1} %");
        assert!(s > 0.0 && r < 0.0, "sharpened {s:+.1} %, rounded {r:+.1} %");
        assert_near("sharpened", s, sharpened);
        assert_near("rounded", r, rounded);
    }
}

#[test]
fn sharpening_raises_the_curvature_of_parallel_ridges_and_rounding_lowers_it() {
    let (s, r) = curvature_changes(&ridges(), crest_curvature);
    eprintln!("ridges: sharpened {s:+.1} %, rounded {r:+.1} %");
    assert_near("sharpened", s, 69.5);
    assert_near("rounded", r, -45.1);
}

#[test]
fn alpha_zero_reconstructs_the_input() {
    let blobs = run_node(
        "height_field",
        "\"width\": 256, \"height\": 192",
        &[],
        "output",
    );
    let out = fig10(
        &blobs,
        &[("depth", "1.0"), ("sharpen_alpha", "0")],
        &["heights", "sharpened_heights"],
    );
    // No displacement: the warped normals are the normals, bit for bit.
    assert_eq!(out[0].pixels, out[1].pixels, "alpha 0 changed the surface");
    // And the normals' heights are the input's (lowest at zero), to the central differences
    // the normals were taken with: they round the smallest bumps' tops a little.
    let lowest = blobs.pixels.iter().cloned().fold(f32::MAX, f32::min);
    let highest = blobs.pixels.iter().cloned().fold(f32::MIN, f32::max);
    let error = blobs
        .pixels
        .iter()
        .zip(&out[0].pixels)
        .map(|(h, r)| ((h - lowest) - r).abs())
        .fold(0.0f32, f32::max)
        / (highest - lowest);
    eprintln!("alpha 0: largest error {error:.4} of the height range");
    // Measured 0.0054.
    assert!(
        error < 0.006,
        "largest error {error:.4} of the height range"
    );
}
