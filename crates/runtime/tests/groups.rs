//! Groups on a real device: a graph whose nodes were collapsed into a group computes what it
//! computed before, edits inside a group re-run only what they affect, and a group saved to
//! a node folder is a kind of the library.

use std::path::Path;
use std::sync::Arc;

use warpgraph_graph::{Graph, ParamRef, ParamValue, PortRef, group};
use warpgraph_runtime::testing::{checkout, project_engine, shared_gpu};
use warpgraph_runtime::{Engine, ImageData, LibraryPaths, NodeLibrary, Request};

/// `photo -> a -> b -> c -> mix.a`, `photo -> mix.b`.
const GRAPH: &str = r#"(
    version: 1,
    nodes: [
        (id: "photo", kind: "image_input"),
        (id: "a", kind: "gaussian_blur", params: {"sigma": 1.0}),
        (id: "b", kind: "gaussian_blur", params: {"sigma": 1.5}),
        (id: "c", kind: "luminance"),
        (id: "d", kind: "scalar_view"),
        (id: "mix", kind: "mix", params: {"amount": 0.5}),
    ],
    edges: [
        (from: "photo.image", to: "a.input"),
        (from: "a.output", to: "b.input"),
        (from: "b.output", to: "c.input"),
        (from: "c.output", to: "d.value"),
        (from: "d.output", to: "mix.a"),
        (from: "photo.image", to: "mix.b"),
    ],
    outputs: [(name: "result", port: "mix.output"), (name: "luma", port: "c.output")],
)"#;

fn pattern() -> ImageData {
    ImageData::from_fn(48, 32, 4, |x, y| {
        let v = ((x as f32 * 0.7).sin() * (y as f32 * 0.4).cos()) * 0.5 + 0.5;
        [v, 1.0 - v, 0.25, 1.0]
    })
}

fn graph() -> Graph {
    Graph::from_ron(GRAPH, Path::new("groups.ron")).unwrap()
}

fn evaluate(engine: &mut Engine, ports: &[PortRef]) -> Vec<ImageData> {
    let report = engine
        .evaluate(&Request {
            read: ports.to_vec(),
            ..Request::default()
        })
        .expect("evaluates");
    ports.iter().map(|p| report.images[p].clone()).collect()
}

fn engine_with(graph: Graph) -> Engine {
    let mut engine = project_engine();
    engine.set_graph(graph, Path::new("."));
    engine.set_image("photo", pattern());
    engine
}

#[test]
fn a_collapsed_graph_computes_the_same_pixels() {
    let original = graph();
    let mut ungrouped = engine_with(original.clone());
    let ports = [
        ungrouped.output_port("result").unwrap(),
        ungrouped.output_port("luma").unwrap(),
    ];
    let expected = evaluate(&mut ungrouped, &ports);

    let mut grouped = original.clone();
    let catalog = ungrouped.library().catalog().clone();
    let ids: Vec<String> = ["a", "b", "c"].map(String::from).to_vec();
    let node = group::collapse(&mut grouped, &catalog, &ids).expect("collapses");
    let mut engine = engine_with(grouped.clone());
    let ports = [
        engine.output_port("result").unwrap(),
        engine.output_port("luma").unwrap(),
    ];
    assert_eq!(ports[1].node, node, "the output is the group's now");
    let got = evaluate(&mut engine, &ports);
    for (g, e) in got.iter().zip(&expected) {
        assert_eq!((g.width, g.height), (e.width, e.height));
        assert_eq!(g.pixels, e.pixels, "bit for bit: the same passes ran");
    }
    assert!(
        engine.texture(&ports[1]).is_some(),
        "a group output has a texture"
    );

    // Ungrouped again, the same once more.
    group::ungroup(&mut grouped, &catalog, &node).expect("ungroups");
    let mut again = engine_with(grouped);
    let ports = [again.output_port("result").unwrap()];
    assert_eq!(evaluate(&mut again, &ports)[0].pixels, expected[0].pixels);
}

#[test]
fn an_edit_to_a_groups_parameter_reruns_only_what_follows_inside() {
    let mut grouped = graph();
    let catalog = project_engine().library().catalog().clone();
    let ids: Vec<String> = ["a", "b", "c"].map(String::from).to_vec();
    let node = group::collapse(&mut grouped, &catalog, &ids).unwrap();
    let mut engine = engine_with(grouped);
    let result = engine.output_port("result").unwrap();
    let first = evaluate(&mut engine, std::slice::from_ref(&result));
    engine
        .set_param(&ParamRef::new(&node, "b_sigma"), ParamValue::Float(3.0))
        .expect("the group's parameter");
    let report = engine
        .evaluate(&Request {
            read: vec![result.clone()],
            ..Request::default()
        })
        .unwrap();
    assert_eq!(
        report.ran_ids(),
        ["group/b", "group/c", "d", "mix"],
        "the first blur is reused"
    );
    assert_ne!(report.images[&result].pixels, first[0].pixels);
}

#[test]
fn a_group_file_in_a_node_folder_is_a_library_kind() {
    let folder = tempfile::tempdir().unwrap();
    let blur_twice = r#"(
        version: 1,
        description: "blurs twice",
        nodes: [
            (id: "in", kind: "image_input"),
            (id: "one", kind: "gaussian_blur", params: {"sigma": 1.0}),
            (id: "two", kind: "gaussian_blur", params: {"sigma": 1.5}),
        ],
        edges: [(from: "in.image", to: "one.input"), (from: "one.output", to: "two.input")],
        inputs: [(name: "image", node: "in")],
        outputs: [(name: "blurred", port: "two.output")],
        parameters: [(name: "second", targets: ["two.sigma"])],
    )"#;
    std::fs::write(folder.path().join("blur_twice.graph.ron"), blur_twice).unwrap();
    std::fs::write(
        folder.path().join("broken.graph.ron"),
        "(version: 1, nodes: [(id: \"x\", kind: \"nope\")])",
    )
    .unwrap();
    let mut paths = LibraryPaths::project(&checkout());
    paths.add_node_dir(folder.path().to_path_buf());
    let library = Arc::new(NodeLibrary::load(&paths));
    let kind = library
        .kind("blur_twice")
        .expect("the group file is a kind");
    assert_eq!(kind.description, "blurs twice");
    assert_eq!(kind.inputs[0].name, "image");
    assert!(library.kind("broken").is_none());
    let error = library
        .errors_for("broken")
        .first()
        .map(|e| e.to_string())
        .expect("the broken group is reported");
    assert!(
        error.contains("broken.graph.ron") && error.contains("nope"),
        "{error}"
    );

    let user = Graph::from_ron(
        r#"(version: 1,
            nodes: [(id: "photo", kind: "image_input"), (id: "g", kind: "blur_twice", params: {"second": 1.5})],
            edges: [(from: "photo.image", to: "g.image")],
            outputs: [(name: "out", port: "g.blurred")])"#,
        Path::new("user.ron"),
    )
    .unwrap();
    let mut engine = Engine::new(shared_gpu(), library);
    engine.set_graph(user, Path::new("."));
    engine.set_image("photo", pattern());
    let out = engine.output_port("out").unwrap();
    let got = evaluate(&mut engine, &[out]);

    // The same two blurs written out.
    let mut explicit = graph();
    explicit.outputs = vec![warpgraph_graph::GraphOutput {
        name: "out".into(),
        port: PortRef::new("b", "output"),
        description: String::new(),
    }];
    let mut reference = engine_with(explicit);
    let port = reference.output_port("out").unwrap();
    assert_eq!(got[0].pixels, evaluate(&mut reference, &[port])[0].pixels);
}

/// The flow-warp graph's analysis stages, 1 to 5.
fn analysis_stages() -> Vec<String> {
    [
        "gradients",
        "scale_selection",
        "structure_tensor",
        "coherence",
        "max_eigenvalue",
    ]
    .map(String::from)
    .to_vec()
}

#[test]
fn the_flow_warp_analysis_stages_collapsed_compute_the_same_result() {
    let path = checkout().join("graphs/flow_warp.ron");
    let original = Graph::load(&path).unwrap();
    let small = checkout().join("samples/synthetic/rendered.png");
    let run = |graph: Graph| {
        let mut engine = project_engine();
        engine.set_graph(graph, &checkout().join("graphs"));
        engine.set_input_path("image", &small).unwrap();
        let ports = [engine.output_port("result").unwrap()];
        evaluate(&mut engine, &ports).remove(0)
    };
    let expected = run(original.clone());
    let mut grouped = original;
    let catalog = project_engine().library().catalog().clone();
    group::collapse(&mut grouped, &catalog, &analysis_stages()).expect("collapses");
    let got = run(grouped);
    let differing = got
        .pixels
        .iter()
        .zip(&expected.pixels)
        .filter(|(a, b)| a != b)
        .count();
    assert_eq!(differing, 0, "of {}", got.pixels.len());
}

#[test]
fn collapsing_in_a_warm_engine_computes_the_same_result() {
    let path = checkout().join("graphs/flow_warp.ron");
    let original = Graph::load(&path).unwrap();
    let small = checkout().join("samples/synthetic/rendered.png");
    let mut engine = project_engine();
    engine.set_graph(original.clone(), &checkout().join("graphs"));
    engine.set_input_path("image", &small).unwrap();
    let ports = [engine.output_port("result").unwrap()];
    let expected = evaluate(&mut engine, &ports).remove(0);
    let mut grouped = engine.graph().clone();
    let catalog = engine.library().catalog().clone();
    group::collapse(&mut grouped, &catalog, &analysis_stages()).expect("collapses");
    engine.set_graph(grouped, &checkout().join("graphs"));
    let report = engine
        .evaluate(&Request {
            read: ports.to_vec(),
            ..Request::default()
        })
        .unwrap();
    eprintln!("{:?}", report.ran_ids());
    let got = &report.images[&ports[0]];
    let differing = got
        .pixels
        .iter()
        .zip(&expected.pixels)
        .filter(|(a, b)| a != b)
        .count();
    assert_eq!(differing, 0, "of {}", got.pixels.len());
}
