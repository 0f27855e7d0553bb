//! A small catalog of node kinds, written as manifests, shared by the graph crate's tests.
// Each test binary uses a different part of this module.
#![allow(dead_code)]

use std::path::Path;

use warpgraph_graph::{Catalog, Graph, NodeKind};

const KINDS: &[&str] = &[
    r#"(
        name: "load",
        host: ImageInput,
        outputs: [(name: "image", type: Color)],
        params: [(name: "path", value: Path(default: ""))],
    )"#,
    r#"(
        name: "load_mask",
        host: ImageInput,
        outputs: [(name: "image", type: Mask)],
        params: [(name: "path", value: Path(default: ""))],
    )"#,
    r#"(
        name: "save",
        host: ImageOutput,
        inputs: [(name: "image", type: Any)],
        params: [(name: "path", value: Path(default: ""))],
    )"#,
    r#"(
        name: "box",
        inputs: [(name: "input", type: Color)],
        outputs: [(name: "output", type: Color, size: Like("input"))],
        params: [(name: "radius", value: Int(default: 4, min: 1, max: 64), unit: Pixels)],
        passes: [(shader: "box.wgsl")],
    )"#,
    r#"(
        name: "blur",
        inputs: [(name: "input", type: Color)],
        outputs: [(name: "output", type: Color, size: Like("input"))],
        params: [(name: "sigma", value: Float(default: 2.0, min: 0.0, max: 100.0), unit: Pixels)],
        passes: [(shader: "blur.wgsl")],
    )"#,
    r#"(
        name: "mix",
        inputs: [
            (name: "a", type: Color),
            (name: "b", type: Color),
            (name: "mask", type: Mask, optional: true, default: (1.0, 0.0, 0.0, 0.0)),
        ],
        outputs: [(name: "output", type: Color, size: Like("a"))],
        params: [
            (name: "amount", value: Float(default: 0.5, min: 0.0, max: 1.0)),
            (name: "mode", value: Enum(default: "linear", choices: ["linear", "smooth"])),
            (name: "steps", value: Int(default: 1, min: 1, max: 8)),
            (name: "invert", value: Bool(default: false)),
            (name: "tint", value: Color(default: (1.0, 1.0, 1.0, 1.0))),
        ],
        passes: [(shader: "mix.wgsl")],
    )"#,
    r#"(
        name: "luma",
        inputs: [(name: "input", type: Color)],
        outputs: [(name: "output", type: Scalar, size: Like("input"))],
        passes: [(shader: "luma.wgsl")],
    )"#,
    r#"(
        name: "mask_from_scalar",
        inputs: [(name: "input", type: Scalar)],
        outputs: [(name: "output", type: Mask, size: Like("input"))],
        passes: [(shader: "m.wgsl")],
    )"#,
];

pub fn catalog() -> Catalog {
    let mut catalog = Catalog::new();
    for text in KINDS {
        let kind = NodeKind::from_ron(text, Path::new("test.ron")).expect("test manifest parses");
        catalog.insert(kind);
    }
    catalog
}

pub fn graph(text: &str) -> Graph {
    Graph::from_ron(text, Path::new("test-graph.ron")).expect("test graph parses")
}

/// A chain `load -> a -> b -> c` plus a side branch `load -> side`, and a mix of `c` and
/// `side`.
pub const DIAMOND: &str = r#"(
    version: 1,
    nodes: [
        (id: "load", kind: "load", params: {"path": "in.png"}),
        (id: "a", kind: "blur"),
        (id: "b", kind: "blur", params: {"sigma": 3.0}),
        (id: "c", kind: "blur"),
        (id: "side", kind: "blur"),
        (id: "mix", kind: "mix"),
    ],
    edges: [
        (from: "load.image", to: "a.input"),
        (from: "a.output", to: "b.input"),
        (from: "b.output", to: "c.input"),
        (from: "load.image", to: "side.input"),
        (from: "c.output", to: "mix.a"),
        (from: "side.output", to: "mix.b"),
    ],
    outputs: [(name: "result", port: "mix.output"), (name: "chain", port: "c.output")],
    parameters: [(name: "sigma", targets: ["b.sigma"])],
)"#;
