//! Proxy evaluation: the graph's copy at a fraction of the resolution computes what the
//! full graph computes, seen at that resolution, and updates incrementally beside it.

use std::path::Path;

use warpgraph_graph::{Graph, PortRef};
use warpgraph_runtime::testing::{checkout, project_engine};
use warpgraph_runtime::{Engine, ImageData, Report, Request};

fn port(text: &str) -> PortRef {
    text.parse().unwrap()
}

fn read(engine: &mut Engine, ports: &[&str], proxy: bool) -> Report {
    engine
        .evaluate(&Request {
            read: ports.iter().map(|p| port(p)).collect(),
            proxy,
            ..Request::default()
        })
        .unwrap()
}

/// Shading with a few edges, smooth enough that shrinking it loses little.
fn photo(width: u32, height: u32) -> ImageData {
    ImageData::from_fn(width, height, 4, |x, y| {
        let (u, v) = (
            x as f32 / width as f32 - 0.5,
            y as f32 / height as f32 - 0.5,
        );
        let shade = (1.0 - 3.0 * (u * u + v * v)).max(0.0);
        let stripe = if (x / 24 + y / 32) % 2 == 0 { 0.2 } else { 0.0 };
        [
            shade,
            0.8 * shade + stripe,
            0.3 + 0.2 * (u * 9.0).sin(),
            1.0,
        ]
    })
}

/// The largest and the mean difference between two images of one size, over the colour
/// channels, as fractions of `b`'s range.
fn difference(a: &ImageData, b: &ImageData) -> (f32, f32) {
    assert_eq!((a.width, a.height), (b.width, b.height));
    let (lo, hi) = b
        .pixels
        .iter()
        .fold((f32::MAX, f32::MIN), |(lo, hi), v| (lo.min(*v), hi.max(*v)));
    let (mut worst, mut sum, mut n) = (0.0f32, 0.0f64, 0usize);
    for y in 0..a.height {
        for x in 0..a.width {
            for c in 0..3 {
                let d = (a.get(x, y)[c] - b.get(x, y)[c]).abs() / (hi - lo);
                worst = worst.max(d);
                sum += d as f64;
                n += 1;
            }
        }
    }
    (worst, (sum / n as f64) as f32)
}

const BLUR: &str = r#"(
    version: 1,
    nodes: [
        (id: "photo", kind: "image_input"),
        (id: "blur", kind: "gaussian_blur", params: {"sigma": 4.0}),
    ],
    edges: [(from: "photo.image", to: "blur.input")],
)"#;

#[test]
fn a_blur_in_pixels_at_half_the_resolution_is_the_full_blur_shrunk() {
    let mut engine = project_engine();
    engine.set_graph(
        Graph::from_ron(BLUR, Path::new("b.ron")).unwrap(),
        Path::new("."),
    );
    engine.set_image("photo", photo(192, 128));
    engine.set_proxy(Some(0.5));
    let proxy = read(&mut engine, &["blur.output"], true);
    let proxied = &proxy.images[&port("blur.output")];
    assert_eq!((proxied.width, proxied.height), (96, 64));
    // The proxy ran a blur of 2 pixels on the photograph shrunk to 96x64.
    assert!(proxy.ran.iter().any(|r| r.id == "proxy/blur"));
    let full = read(&mut engine, &["blur.output"], false);
    let shrunk = full.images[&port("blur.output")].reduced(0.5);
    let (worst, mean) = difference(proxied, &shrunk);
    eprintln!(
        "proxy against the full blur shrunk: largest {worst:.4}, mean {mean:.5} of the range"
    );
    // Measured: largest 0.0047, mean 0.00030 (the two orders of blurring and shrinking
    // differ only where the stripes' edges fall inside a pixel of the proxy).
    assert!(worst < 0.0055, "largest difference {worst}");
    assert!(mean < 0.00035, "mean difference {mean}");
    // Unshrunk, a blur of 4 pixels would differ far more: the factor reached the sigma.
    let mut unscaled = project_engine();
    unscaled.set_graph(
        Graph::from_ron(BLUR, Path::new("b.ron")).unwrap(),
        Path::new("."),
    );
    unscaled.set_image("photo", photo(192, 128).reduced(0.5));
    let wrong = read(&mut unscaled, &["blur.output"], false);
    let (_, wrong_mean) = difference(&wrong.images[&port("blur.output")], &shrunk);
    eprintln!("a blur of 4 px on the small image: mean {wrong_mean:.5}");
    assert!(
        wrong_mean > 3.0 * mean,
        "a blur of 4 px on the small image: {wrong_mean}"
    );
}

fn flow_warp() -> Engine {
    let path = checkout().join("graphs/flow_warp.ron");
    let mut engine = project_engine();
    engine.set_graph(Graph::load(&path).unwrap(), path.parent().unwrap());
    engine.set_image("image", photo(192, 144));
    engine
}

#[test]
fn flow_warp_at_half_the_resolution_is_close_to_the_full_result_and_updates_alike() {
    let mut engine = flow_warp();
    engine.set_proxy(Some(0.5));
    let proxy = read(&mut engine, &["compose.output"], true);
    let full = read(&mut engine, &["compose.output"], false);
    let proxied = &proxy.images[&port("compose.output")];
    let shrunk = full.images[&port("compose.output")].reduced(0.5);
    let (worst, mean) = difference(proxied, &shrunk);
    eprintln!("flow_warp proxy against the full result shrunk: largest {worst:.4}, mean {mean:.5}");
    // Measured: largest 0.094 (at the stripes' edges, which the warp moves by a pixel of
    // the proxy or so), mean 0.0042; against the photograph itself, shrunk, the mean
    // difference is several times larger: the proxy shows the warp.
    assert!(mean < 0.0048, "mean difference {mean}");
    let (_, unwarped) = difference(&photo(192, 144).reduced(0.5), &shrunk);
    eprintln!("the photograph against the full result shrunk: mean {unwarped:.5}");
    assert!(
        unwarped > 2.0 * mean,
        "the warp moved too little to tell: {unwarped}"
    );
    // A change of alpha re-runs the same three stages in each.
    engine.set_param_text("alpha", "-0.5").unwrap();
    let ids = |report: &Report| report.ran.iter().map(|r| r.id.clone()).collect::<Vec<_>>();
    assert_eq!(
        ids(&read(&mut engine, &["compose.output"], true)),
        ["proxy/warp", "proxy/warp_smoothing", "proxy/compose"]
    );
    assert_eq!(
        ids(&read(&mut engine, &["compose.output"], false)),
        ["warp", "warp_smoothing", "compose"]
    );
}

#[test]
fn a_proxy_request_without_a_proxy_is_refused_and_removing_it_frees_its_outputs() {
    let mut engine = project_engine();
    engine.set_graph(
        Graph::from_ron(BLUR, Path::new("b.ron")).unwrap(),
        Path::new("."),
    );
    engine.set_image("photo", photo(64, 48));
    let refused = engine.evaluate(&Request {
        ports: vec![port("blur.output")],
        proxy: true,
        ..Request::default()
    });
    assert!(refused.unwrap_err().to_string().contains("no proxy"));
    engine.set_proxy(Some(0.5));
    read(&mut engine, &["blur.output"], true);
    assert!(engine.proxy_texture(&port("blur.output")).is_some());
    let before = engine.memory_stats().live_bytes;
    engine.set_proxy(None);
    assert!(engine.proxy_texture(&port("blur.output")).is_none());
    assert!(engine.memory_stats().live_bytes < before);
}

#[test]
fn a_proxy_evaluation_writes_no_file() {
    let dir = tempfile::tempdir().unwrap();
    let text = r#"(
        version: 1,
        nodes: [
            (id: "photo", kind: "image_input"),
            (id: "blur", kind: "gaussian_blur"),
            (id: "save", kind: "image_output", params: {"path": "out.png"}),
        ],
        edges: [
            (from: "photo.image", to: "blur.input"),
            (from: "blur.output", to: "save.image"),
        ],
    )"#;
    let mut engine = project_engine();
    engine.set_graph(
        Graph::from_ron(text, &dir.path().join("g.ron")).unwrap(),
        dir.path(),
    );
    engine.set_image("photo", photo(64, 48));
    engine.set_proxy(Some(0.5));
    let asked = |proxy| Request {
        ports: vec![port("blur.output")],
        sinks: true,
        proxy,
        ..Request::default()
    };
    engine.evaluate(&asked(true)).unwrap();
    assert!(
        !dir.path().join("out.png").exists(),
        "the proxy wrote the file"
    );
    engine.evaluate(&asked(false)).unwrap();
    assert!(
        dir.path().join("out.png").exists(),
        "the full evaluation writes it"
    );
}

#[test]
fn asking_the_proxy_for_a_port_it_holds_runs_nothing() {
    let mut engine = flow_warp();
    engine.set_proxy(Some(0.5));
    read(&mut engine, &["compose.output"], true);
    read(&mut engine, &["compose.output"], false);
    // The editor's before/after adds the input to what it shows.
    let again = read(&mut engine, &["compose.output", "image.image"], true);
    let ran: Vec<String> = again
        .ran
        .iter()
        .map(|r| format!("{} ({})", r.id, r.reason))
        .collect();
    assert!(ran.is_empty(), "{ran:?}");
}

#[test]
fn a_proxy_request_to_an_engine_without_one_is_the_callers_mistake() {
    let mut engine = flow_warp();
    let error = engine
        .evaluate(&Request {
            read: vec![port("compose.output")],
            proxy: true,
            ..Request::default()
        })
        .unwrap_err();
    // It was a GPU error: exit code 1 on the command line, `GpuError` in Python.
    assert!(
        matches!(error, warpgraph_runtime::EngineError::Request(_)),
        "{error:?}"
    );
    assert!(error.is_callers_fault());
    assert!(error.to_string().contains("set_proxy"), "{error}");
}
