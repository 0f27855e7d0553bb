//! GPU memory stays bounded: the pool evicts, and a budget refuses a texture before it is
//! created.

use std::path::Path;

use warpgraph_graph::Graph;
use warpgraph_runtime::pool::PoolBudget;
use warpgraph_runtime::testing::project_engine;
use warpgraph_runtime::{EngineError, ImageData, Request};

/// `photo` (64x48) `-> resize -> blur`, the blur's output kept on the GPU.
const GRAPH: &str = r#"(
    version: 1,
    nodes: [
        (id: "photo", kind: "image_input"),
        (id: "size", kind: "resize", params: {"scale": 0.5}),
        (id: "blur", kind: "gaussian_blur", params: {"sigma": 2.0}),
    ],
    edges: [
        (from: "photo.image", to: "size.input"),
        (from: "size.output", to: "blur.input"),
    ],
    outputs: [(name: "result", port: "blur.output")],
)"#;

fn engine() -> warpgraph_runtime::Engine {
    let mut engine = project_engine();
    engine.set_graph(
        Graph::from_ron(GRAPH, Path::new("memory.ron")).unwrap(),
        Path::new("."),
    );
    engine.set_image(
        "photo",
        ImageData::from_fn(64, 48, 4, |x, y| {
            [x as f32 / 64.0, y as f32 / 48.0, 0.5, 1.0]
        }),
    );
    engine
}

fn request() -> Request {
    Request {
        ports: vec!["blur.output".parse().unwrap()],
        ..Request::default()
    }
}

#[test]
fn the_pool_stays_bounded_over_fifty_size_changes() {
    let mut engine = engine();
    let idle = PoolBudget::default().idle_evaluations;
    let mut peak_free = 0;
    let mut peak_allocated = 0;
    for i in 0..50u32 {
        // Every evaluation has a width no earlier one had (32 + i): nothing can be reused.
        engine
            .set_param_text("size.scale", &((32 + i) as f64 / 64.0).to_string())
            .unwrap();
        engine.evaluate(&request()).unwrap();
        let stats = engine.pool_stats();
        peak_free = peak_free.max(stats.free);
        peak_allocated = peak_allocated.max(stats.allocated_bytes);
    }
    let stats = engine.pool_stats();
    let live = engine.memory_stats().live_bytes;
    // Each evaluation hands back the resize and blur outputs of the old size and the
    // blur's temporary: 3 textures, kept for `idle` evaluations.
    assert!(
        peak_free <= 3 * (idle as usize + 1),
        "{peak_free} free textures at most; {stats:?}"
    );
    assert!(stats.evicted >= 50 * 3 - 3 * (idle + 1), "{stats:?}");
    // What the pool made and still holds is what is live plus what is free.
    assert_eq!(stats.allocated_bytes, live + stats.free_bytes, "{stats:?}");
    // The largest textures are 81x60 RGBA float (78 KB): what the bounds above allow is
    // about 30 of them, 2.3 MB; without eviction it would be 150.
    assert!(
        peak_allocated < 3 << 20,
        "{peak_allocated} bytes at the peak"
    );
}

#[test]
fn free_textures_beyond_the_byte_budget_are_dropped_oldest_first() {
    let mut engine = engine();
    engine.set_pool_budget(PoolBudget {
        free_bytes: 200_000,
        ..PoolBudget::default()
    });
    for i in 0..10u32 {
        engine
            .set_param_text("size.scale", &((64 + i) as f64 / 64.0).to_string())
            .unwrap();
        engine.evaluate(&request()).unwrap();
        assert!(
            engine.pool_stats().free_bytes <= 200_000,
            "{:?}",
            engine.pool_stats()
        );
    }
}

#[test]
fn a_texture_beyond_the_device_budget_is_refused_before_anything_runs() {
    let mut engine = engine();
    engine.set_pool_budget(PoolBudget {
        device_bytes: 1 << 20,
        ..PoolBudget::default()
    });
    // 64x48 scaled by 16 is 1024x768: 12 MB as RGBA float.
    engine.set_param_text("size.scale", "16").unwrap();
    let err = engine.evaluate(&request()).unwrap_err();
    assert!(matches!(err, EngineError::TooMuchMemory { .. }), "{err}");
    let text = err.to_string();
    assert!(
        text.contains("node `size`") && text.contains("1024x768"),
        "{text}"
    );
    // Nothing was half-done: within the budget, the same engine evaluates again.
    engine.set_param_text("size.scale", "0.5").unwrap();
    engine.evaluate(&request()).unwrap();
}
