//! Node kinds and graphs built to break the runtime: each is refused with a message, or runs,
//! but never panics, hangs or reads a file it should not.

use std::path::Path;
use std::sync::Arc;

use warpgraph_graph::Graph;
use warpgraph_runtime::testing::shared_gpu;
use warpgraph_runtime::{Engine, ImageData, LibraryPaths, NodeLibrary, Request, testing::checkout};

fn library_with(files: &[(&str, &str)]) -> (tempfile::TempDir, Arc<NodeLibrary>) {
    let dir = tempfile::tempdir().unwrap();
    for (name, text) in files {
        std::fs::write(dir.path().join(name), text).unwrap();
    }
    let mut paths = LibraryPaths::project(&checkout());
    paths.add_node_dir(dir.path().to_path_buf());
    let library = Arc::new(NodeLibrary::load(&paths));
    (dir, library)
}

fn errors_of(library: &NodeLibrary, kind: &str) -> String {
    assert!(library.kind(kind).is_none(), "`{kind}` was accepted");
    library
        .errors()
        .iter()
        .map(|e| e.to_string())
        .filter(|e| e.contains(kind))
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn a_host_input_kind_without_an_output_is_refused() {
    let (_dir, library) = library_with(&[(
        "bad_input.ron",
        r#"(name: "bad_input", host: ImageInput, params: [(name: "path", value: Path(default: ""))])"#,
    )]);
    let errors = errors_of(&library, "bad_input");
    assert!(errors.contains("exactly one output, not 0"), "{errors}");
}

#[test]
fn a_host_output_kind_with_odd_bits_is_refused() {
    let (_dir, library) = library_with(&[(
        "bad_output.ron",
        r#"(name: "bad_output", host: ImageOutput,
            inputs: [(name: "image", type: Any)],
            params: [(name: "path", value: Path(default: "")),
                     (name: "bits", value: Enum(default: "32", choices: ["32"]))])"#,
    )]);
    let errors = errors_of(&library, "bad_output");
    assert!(errors.contains("`bits`"), "{errors}");
}

#[test]
fn more_than_32_inputs_are_refused() {
    let inputs: Vec<String> = (0..33)
        .map(|i| format!("(name: \"in{i}\", type: Color, optional: true)"))
        .collect();
    let manifest = format!(
        r#"(name: "wide", inputs: [{}], outputs: [(name: "output", type: Color, size: Like("in0"))],
            passes: [(shader: "wide.wgsl")])"#,
        inputs.join(", ")
    );
    let (_dir, library) = library_with(&[("wide.ron", &manifest)]);
    let errors = errors_of(&library, "wide");
    assert!(
        errors.contains("33 inputs; a node may have at most 32"),
        "{errors}"
    );
}

#[test]
fn a_repeat_count_without_a_bound_is_refused() {
    let (_dir, library) = library_with(&[(
        "loop.ron",
        r#"(name: "loop", inputs: [(name: "input", type: Color)],
            outputs: [(name: "output", type: Color, size: Like("input"))],
            params: [(name: "n", value: Int(default: 1, min: 0))],
            passes: [(shader: "loop.wgsl", repeat: Param("n"))])"#,
    )]);
    let errors = errors_of(&library, "loop");
    assert!(errors.contains("`n`, which has no `max`"), "{errors}");
}

#[test]
fn an_include_outside_the_shader_folders_is_refused_and_not_quoted() {
    let secret = tempfile::NamedTempFile::with_suffix(".wgsl").unwrap();
    std::fs::write(secret.path(), "root:x:0:0:secret-token\n").unwrap();
    let shader = format!(
        "#include \"{}\"\n@compute @workgroup_size(1) fn main() {{}}\n",
        secret.path().display()
    );
    let (_dir, library) = library_with(&[
        (
            "peek.ron",
            r#"(name: "peek", inputs: [(name: "input", type: Color)],
                outputs: [(name: "output", type: Color, size: Like("input"))],
                passes: [(shader: "peek.wgsl")])"#,
        ),
        ("peek.wgsl", &shader),
    ]);
    let errors = errors_of(&library, "peek");
    assert!(errors.contains("cannot find the included file"), "{errors}");
    assert!(
        !errors.contains("secret-token") && !errors.contains("root"),
        "{errors}"
    );
    // Not even with `..` from a shader folder.
    let (_dir, library) = library_with(&[(
        "peek2.ron",
        r#"(name: "peek2", inputs: [(name: "input", type: Color)],
                outputs: [(name: "output", type: Color, size: Like("input"))],
                passes: [(shader: "../../../../../../../../etc/passwd")])"#,
    )]);
    let errors = errors_of(&library, "peek2");
    assert!(!errors.contains("root:"), "{errors}");
}

/// `photo` feeding `n` luminance nodes, each a graph output.
fn fan_out(n: usize) -> Graph {
    let mut nodes = vec![r#"(id: "photo", kind: "image_input")"#.to_string()];
    let mut edges = Vec::new();
    for i in 0..n {
        nodes.push(format!(r#"(id: "c{i}", kind: "luminance")"#));
        edges.push(format!(r#"(from: "photo.image", to: "c{i}.input")"#));
    }
    let text = format!(
        "(version: 1, nodes: [{}], edges: [{}])",
        nodes.join(", "),
        edges.join(", ")
    );
    Graph::from_ron(&text, Path::new("fan_out.ron")).unwrap()
}

#[test]
fn more_than_2048_gpu_nodes_run_and_are_timed() {
    // Two timestamps a node; one query set holds 4096.
    let n = 2100;
    let graph = fan_out(n);
    let mut engine = Engine::new(shared_gpu(), warpgraph_runtime::testing::project_library());
    engine.set_graph(graph, Path::new("."));
    engine.set_image(
        "photo",
        ImageData::from_fn(4, 4, 4, |x, _| [x as f32, 0.5, 0.25, 1.0]),
    );
    let request = Request {
        ports: (0..n)
            .map(|i| format!("c{i}.output").parse().unwrap())
            .collect(),
        ..Request::default()
    };
    let report = engine.evaluate(&request).unwrap();
    assert_eq!(report.ran.len(), n + 1);
    if shared_gpu().timestamps {
        let timed = report.ran.iter().filter(|r| r.gpu_ms.is_some()).count();
        assert_eq!(timed, n, "every GPU node has a time");
    }
}
