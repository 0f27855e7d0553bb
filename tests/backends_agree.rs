//! The shipped graphs give the same results on OpenGL as on Vulkan: both devices in one
//! process, every graph output compared. Skipped (with a note) where either backend has no
//! adapter.

use std::sync::Arc;

use warpgraph_graph::Graph;
use warpgraph_runtime::testing::{checkout, project_library};
use warpgraph_runtime::{AdapterRequest, Engine, GpuContext, ImageData, Request};

fn device(backend: &str) -> Option<Arc<GpuContext>> {
    device_with(backend, false)
}

/// A device of `backend`; with `shader_bilinear`, one whose shaders interpolate themselves
/// even where its filtering would do.
fn device_with(backend: &str, shader_bilinear: bool) -> Option<Arc<GpuContext>> {
    let request = AdapterRequest {
        backends: Some(backend.into()),
        needs: project_library().needs(),
        shader_bilinear,
        ..AdapterRequest::default()
    };
    GpuContext::new(&request)
        .map_err(|e| eprintln!("no {backend} device: {e}"))
        .ok()
}

/// Every graph output of `graph`, evaluated on `gpu` with its `image` input set to a small
/// sample (so that the comparison stays quick on a software renderer). A graph that carries
/// values over frames is evaluated on a second frame, the sample shifted, so that what it
/// carries and the motion it finds are compared too.
fn outputs(gpu: &Arc<GpuContext>, graph: &str) -> Vec<(String, ImageData)> {
    let path = checkout().join("graphs").join(graph);
    let loaded = Graph::load(&path).unwrap();
    let names: Vec<String> = loaded.outputs.iter().map(|o| o.name.clone()).collect();
    let mut engine = Engine::new(gpu.clone(), project_library());
    engine.set_graph(loaded.clone(), path.parent().unwrap());
    let image_node = loaded
        .inputs
        .iter()
        .find(|i| i.name == "image")
        .map(|i| i.node.clone());
    let small = warpgraph_runtime::image_io::load_image(
        &checkout().join("samples/synthetic/rendered.png"),
        warpgraph_graph::PortType::Color,
        warpgraph_runtime::image_io::Encoding::Srgb,
    )
    .unwrap();
    if let Some(node) = &image_node {
        engine.set_image(node, small.clone());
    }
    let ports: Vec<_> = loaded.outputs.iter().map(|o| o.port.clone()).collect();
    let request = Request {
        read: ports.clone(),
        ..Request::default()
    };
    engine.set_frame(Some(0)).unwrap();
    let mut report = engine
        .evaluate(&request)
        .unwrap_or_else(|e| panic!("{graph}: {e}"));
    let temporal = loaded.nodes.iter().any(|n| n.kind.starts_with("previous_"));
    if temporal && let Some(node) = &image_node {
        let shifted = ImageData::from_fn(small.width, small.height, 4, |x, y| {
            small.get_clamped(x as i64 - 2, y as i64 - 1)
        });
        engine.set_frame(Some(1)).unwrap();
        engine.set_image(node, shifted);
        report = engine
            .evaluate(&request)
            .unwrap_or_else(|e| panic!("{graph}, second frame: {e}"));
    }
    names
        .into_iter()
        .zip(ports)
        .map(|(name, port)| (name, report.images[&port].clone()))
        .collect()
}

/// Every graph output of every shipped graph on `a` and on `b`: the worst difference of each
/// relative to its range, and the failures beyond `tolerance` (plots: 1e-2; see below).
fn compare_shipped_graphs(
    a_gpu: &Arc<GpuContext>,
    b_gpu: &Arc<GpuContext>,
    tolerance: f32,
) -> (f32, Vec<String>) {
    let mut graphs: Vec<String> = std::fs::read_dir(checkout().join("graphs"))
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".ron"))
        .collect();
    graphs.sort();
    let mut failures = Vec::new();
    let mut worst_of_all = 0.0f32;
    for graph in &graphs {
        let file = Graph::load(&checkout().join("graphs").join(graph)).unwrap();
        for ((name, a), (_, b)) in outputs(a_gpu, graph).iter().zip(outputs(b_gpu, graph)) {
            assert_eq!(
                (a.width, a.height, a.channels),
                (b.width, b.height, b.channels)
            );
            let scale = b.pixels.iter().fold(1e-6f32, |m, v| m.max(v.abs()));
            let mut worst = (0.0f32, 0usize);
            for (i, (x, y)) in a.pixels.iter().zip(&b.pixels).enumerate() {
                let d = (x - y).abs() / scale;
                if d > worst.0 {
                    worst = (d, i);
                }
            }
            eprintln!("{graph} {name}: worst relative difference {:.2e}", worst.0);
            // A plot draws anti-aliased curves, whose edge pixels' coverage moves as much as
            // the curve does in pixels: 1e-3 px from a difference of 1e-5 in the values
            // plotted.
            let plotted = file
                .output(name)
                .and_then(|o| file.nodes.iter().find(|n| n.id == o.port.node))
                .is_some_and(|n| n.kind == "slice_plot");
            if !plotted {
                worst_of_all = worst_of_all.max(worst.0);
            }
            let allowed = if plotted { 1e-2 } else { tolerance };
            if worst.0 > allowed {
                let texel = worst.1 / a.channels;
                failures.push(format!(
                    "{graph} {name}: off by {:.3} of its range at ({}, {}): {} against {}",
                    worst.0,
                    texel % a.width as usize,
                    texel / a.width as usize,
                    a.pixels[worst.1],
                    b.pixels[worst.1]
                ));
            }
        }
    }
    (worst_of_all, failures)
}

#[test]
fn every_shipped_graph_gives_the_same_outputs_on_gl_and_vulkan() {
    let (Some(gl), Some(vulkan)) = (device("gl"), device("vulkan")) else {
        eprintln!("skipped: needs both an OpenGL and a Vulkan adapter");
        return;
    };
    // Same shaders, same float formats: only the drivers' rounding may differ, and the
    // bilinear reads where one device filters in hardware and the other in the shaders.
    let (_, failures) = compare_shipped_graphs(&gl, &vulkan, 1e-3);
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The device's filtering, where it is used, gives what the shaders' own four texel reads
/// give, over every output of every shipped graph.
#[test]
fn the_devices_filtering_gives_the_outputs_of_the_shaders_interpolation() {
    let (Some(filtering), Some(shaders)) = (device("vulkan"), device_with("vulkan", true)) else {
        eprintln!("skipped: needs a Vulkan adapter");
        return;
    };
    assert!(!shaders.hardware_bilinear);
    if !filtering.hardware_bilinear {
        // llvmpipe filters in floating point: it must not lose the faster path.
        assert!(
            !filtering.chosen.name.contains("llvmpipe"),
            "llvmpipe should filter 32-bit floats exactly"
        );
        eprintln!(
            "skipped: {} does not filter 32-bit floats exactly",
            filtering.chosen
        );
        return;
    }
    let (worst, failures) = compare_shipped_graphs(&filtering, &shaders, TOLERANCE);
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    eprintln!("worst relative difference over every output: {worst:.2e}");
}

/// How far the device's bilinear filtering may take an output from the shaders'
/// interpolation, relative to its range: the normalised coordinate's rounding (1e-7 of the
/// texture's size) moves a read by a few 1e-5 px on these samples, and the streamline and
/// warp walks compound it. Measured: 1.75e-4 at most (a guiding flow), most outputs below
/// 5e-5.
const TOLERANCE: f32 = 4e-4;
