//! Scheduler benchmark: the per-node dispatch overhead on a chain of 100 trivial nodes, and a
//! full evaluation of a chain of 10 Gaussian blurs at 1600x1200.
//!
//! `cargo bench -p warpgraph-runtime --bench scheduler [-- --repeat N]`

use std::path::Path;

use warpgraph_graph::{Edge, Graph, Literal, Node, PortRef};
use warpgraph_runtime::bench::{Timing, time_full};
use warpgraph_runtime::testing::{project_library, shared_gpu};
use warpgraph_runtime::{Engine, ImageData, Request};

/// `source -> n1 -> ... -> n{len}`, each node of `kind` with `params`.
fn chain(kind: &str, input_port: &str, params: &[(&str, Literal)], len: usize) -> (Graph, PortRef) {
    let mut graph = Graph::new();
    graph.nodes.push(Node {
        id: "source".into(),
        kind: "image_input".into(),
        position: (0.0, 0.0),
        params: Default::default(),
    });
    let mut previous = PortRef::new("source", "image");
    for i in 1..=len {
        let id = format!("n{i}");
        graph.nodes.push(Node {
            id: id.clone(),
            kind: kind.into(),
            position: (i as f32 * 200.0, 0.0),
            params: params
                .iter()
                .map(|(k, v)| (k.to_string(), v.clone()))
                .collect(),
        });
        graph.edges.push(Edge {
            from: previous,
            to: PortRef::new(&id, input_port),
        });
        previous = PortRef::new(&id, "output");
    }
    (graph, previous)
}

fn engine_for(graph: Graph, width: u32, height: u32) -> Engine {
    let mut engine = Engine::new(shared_gpu(), project_library());
    engine.set_graph(graph, Path::new("."));
    engine.set_image(
        "source",
        ImageData::from_fn(width, height, 4, |x, y| {
            [x as f32 / width as f32, y as f32 / height as f32, 0.5, 1.0]
        }),
    );
    engine
}

fn full(graph: Graph, last: PortRef, width: u32, height: u32, repeat: usize) -> (Timing, f64) {
    let mut engine = engine_for(graph, width, height);
    let request = Request {
        ports: vec![last],
        ..Request::default()
    };
    let (timing, _) = time_full(&mut engine, &request, repeat).expect("benchmark graph evaluates");
    engine.invalidate_all();
    let record_ms = engine.evaluate(&request).expect("evaluates").record_ms;
    (timing, record_ms)
}

fn main() {
    // SAFETY: first thing in main, before any other thread exists.
    unsafe { warpgraph_runtime::gpu::quiet_headless_wayland_probe() };
    let repeat = std::env::args()
        .skip_while(|a| a != "--repeat")
        .nth(1)
        .and_then(|n| n.parse().ok())
        .unwrap_or(10);
    let gpu = shared_gpu();
    println!("adapter: {}", gpu.chosen);

    // Trivial nodes on a tiny image: what remains is the scheduler's own cost per node
    // (planning, uniforms, bind group, dispatch) plus the GPU's cost of a tiny dispatch.
    let add = [
        ("operation", Literal::Str("add".into())),
        ("value", Literal::List(vec![0.001, 0.0, 0.0, 0.0])),
    ];
    let (g1, last1) = chain("arithmetic", "a", &add, 1);
    let (g100, last100) = chain("arithmetic", "a", &add, 100);
    let (t1, _) = full(g1, last1, 16, 16, repeat);
    let (t100, record100) = full(g100, last100, 16, 16, repeat);
    let per_node = (t100.median_ms - t1.median_ms) / 99.0;
    println!(
        "chain of 100 trivial nodes (16x16): full evaluation {:.2} ms median (min {:.2}), {:.1} ms of it recording on the CPU",
        t100.median_ms, t100.min_ms, record100
    );
    println!(
        "  per-node dispatch overhead: {:.3} ms ({:.1} us), from (T100 - T1) / 99 with T1 = {:.2} ms",
        per_node,
        per_node * 1e3,
        t1.median_ms
    );

    let (blur, last) = chain(
        "gaussian_blur",
        "input",
        &[("sigma", Literal::Float(2.0))],
        10,
    );
    let blur_repeat = repeat.min(5);
    let (t, record) = full(blur, last, 1600, 1200, blur_repeat);
    println!(
        "chain of 10 gaussian_blur (sigma 2) at 1600x1200: full evaluation {:.1} ms median (min {:.1}, {} runs), {:.1} ms recording",
        t.median_ms, t.min_ms, t.samples, record
    );
}
