//! Support for the repository-wide tests: CPU references of the node kinds, image
//! comparison, and graphs built around a single node.

pub mod flow;
pub mod paper;
pub mod reference;

use std::path::Path;

use warpgraph_graph::{Graph, PortRef};
use warpgraph_runtime::testing::project_engine;
use warpgraph_runtime::{Engine, ImageData, Request};

/// The largest absolute difference between two images of the same shape.
pub fn max_abs_diff(a: &ImageData, b: &ImageData) -> f32 {
    assert_eq!(
        (a.width, a.height, a.channels),
        (b.width, b.height, b.channels),
        "images differ in shape"
    );
    a.pixels
        .iter()
        .zip(&b.pixels)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

/// Asserts that two images agree within `tolerance` everywhere.
pub fn assert_close(gpu: &ImageData, cpu: &ImageData, tolerance: f32, what: &str) {
    let diff = max_abs_diff(gpu, cpu);
    assert!(
        diff <= tolerance,
        "{what}: GPU and CPU differ by up to {diff} (tolerance {tolerance})"
    );
}

/// Runs one node of `kind` with `params` (RON map body) on the given inputs and returns the
/// output port `output`. Each input is fed by an input node of its type, given the image
/// directly.
pub fn run_node(kind: &str, params: &str, inputs: &[(&str, ImageData)], output: &str) -> ImageData {
    run_node_outputs(kind, params, inputs, &[output]).remove(0)
}

/// As [`run_node`], reading several outputs of one evaluation.
pub fn run_node_outputs(
    kind: &str,
    params: &str,
    inputs: &[(&str, ImageData)],
    outputs: &[&str],
) -> Vec<ImageData> {
    let mut engine = project_engine();
    run_single_node(&mut engine, kind, params, inputs, outputs)
}

/// Evaluates one node of `kind` (of the engine's library) on `engine` as [`run_node`] does
/// (an input node of its type for each input) and reads the outputs named.
pub fn run_single_node(
    engine: &mut Engine,
    kind: &str,
    params: &str,
    inputs: &[(&str, ImageData)],
    outputs: &[&str],
) -> Vec<ImageData> {
    let library = engine.library().clone();
    let node_kind = library
        .kind(kind)
        .unwrap_or_else(|| panic!("no node kind `{kind}`"));
    let mut nodes = vec![format!(
        "(id: \"n\", kind: \"{kind}\", params: {{{params}}})"
    )];
    let mut edges = Vec::new();
    for (port, _) in inputs {
        let ty = node_kind
            .input(port)
            .unwrap_or_else(|| panic!("`{kind}` has no input `{port}`"))
            .ty;
        let source = source_kind(ty);
        let source_port = &library.kind(&source).expect("listed kind").outputs[0].name;
        nodes.push(format!("(id: \"in_{port}\", kind: \"{source}\")"));
        edges.push(format!(
            "(from: \"in_{port}.{source_port}\", to: \"n.{port}\")"
        ));
    }
    let text = format!(
        "(version: 1, nodes: [{}], edges: [{}])",
        nodes.join(", "),
        edges.join(", ")
    );
    let graph = Graph::from_ron(&text, Path::new("test-graph.ron")).expect("test graph parses");
    engine.set_graph(graph, Path::new("."));
    for (port, image) in inputs {
        engine.set_image(&format!("in_{port}"), image.clone());
    }
    let ports: Vec<PortRef> = outputs
        .iter()
        .map(|o| format!("n.{o}").parse().expect("port name"))
        .collect();
    let mut report = engine
        .evaluate(&Request {
            read: ports.clone(),
            ..Request::default()
        })
        .unwrap_or_else(|e| panic!("evaluating {kind}: {e}"));
    ports
        .iter()
        .map(|p| report.images.remove(p).expect("read back"))
        .collect()
}

/// Evaluates what `port` needs and reads it back.
pub fn read_port(engine: &mut Engine, port: &str) -> ImageData {
    let port: PortRef = port.parse().expect("port name");
    let mut report = engine
        .evaluate(&Request {
            read: vec![port.clone()],
            ..Request::default()
        })
        .unwrap_or_else(|e| panic!("evaluating {port}: {e}"));
    report.images.remove(&port).expect("read back")
}

/// An engine on a graph given as RON text (paths relative to `base_dir`), with input nodes
/// fed from memory.
pub fn engine_for(text: &str, base_dir: &Path, images: &[(&str, ImageData)]) -> Engine {
    let graph = Graph::from_ron(text, Path::new("test-graph.ron")).expect("test graph parses");
    let mut engine = project_engine();
    engine.set_graph(graph, base_dir);
    for (node, image) in images {
        engine.set_image(node, image.clone());
    }
    engine
}

/// Evaluates a graph given as RON text, feeding input nodes from memory, and reads `port`.
pub fn run_graph(text: &str, images: &[(&str, ImageData)], port: &str) -> ImageData {
    read_port(&mut engine_for(text, Path::new("."), images), port)
}

/// `scale_space -> structure_tensor` on the GPU: the structure tensor of `tensor` at each
/// pixel's `scale`.
pub fn structure_tensor_on_gpu(tensor: &ImageData, scale: &ImageData) -> ImageData {
    run_graph(
        r#"(version: 1,
            nodes: [(id: "t", kind: "tensor_input"), (id: "s", kind: "scalar_input"),
                    (id: "space", kind: "scale_space"), (id: "st", kind: "structure_tensor")],
            edges: [(from: "t.tensor", to: "space.tensor"), (from: "t.tensor", to: "st.tensor"),
                    (from: "space.scale_space", to: "st.scale_space"), (from: "s.scalar", to: "st.scale")])"#,
        &[("t", tensor.clone()), ("s", scale.clone())],
        "st.output",
    )
}

/// Runs a shipped graph of `graphs/` on `image` (its `image` node), with parameters set by
/// name, and reads `port`.
pub fn run_shipped(graph: &str, image: ImageData, sets: &[(&str, &str)], port: &str) -> ImageData {
    let path = warpgraph_runtime::testing::checkout()
        .join("graphs")
        .join(graph);
    let mut engine = project_engine();
    engine.set_graph(
        Graph::load(&path).expect("shipped graph"),
        path.parent().expect("folder"),
    );
    engine.set_image("image", image);
    for (name, value) in sets {
        engine.set_param_text(name, value).expect("parameter");
    }
    read_port(&mut engine, port)
}

/// The image-input kind whose output has type `ty`.
pub fn source_kind(ty: warpgraph_graph::PortType) -> String {
    let library = warpgraph_runtime::testing::project_library();
    library
        .catalog()
        .iter()
        .find(|k| k.host == Some(warpgraph_graph::HostKind::ImageInput) && k.outputs[0].ty == ty)
        .map(|k| k.name.clone())
        .unwrap_or_else(|| panic!("no input node kind gives {ty}"))
}

/// A smooth, non-symmetric colour pattern with some fine detail.
pub fn test_pattern(width: u32, height: u32) -> ImageData {
    ImageData::from_fn(width, height, 4, |x, y| {
        let (fx, fy) = (x as f32, y as f32);
        [
            0.5 + 0.5 * (fx * 0.31).sin() * (fy * 0.17).cos(),
            (fx + 2.0 * fy) / (width as f32 + 2.0 * height as f32),
            if (x / 4 + y / 3) % 2 == 0 { 0.9 } else { 0.1 },
            0.5 + 0.5 * (fx * fy * 0.01).sin(),
        ]
    })
}
