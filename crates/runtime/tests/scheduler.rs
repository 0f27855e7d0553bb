//! The scheduler on a real device: what runs after each kind of change, asserted on the
//! engine's report, and that results follow.

use std::path::Path;

use warpgraph_graph::{Graph, ParamRef, ParamValue, PortRef, RunReason};
use warpgraph_runtime::testing::project_engine;
use warpgraph_runtime::{Engine, ImageData, Request};

/// `photo -> a -> b -> c -> mix.a`, `photo -> mix.b`, and a side branch `photo -> side`.
const GRAPH: &str = r#"(
    version: 1,
    nodes: [
        (id: "photo", kind: "image_input"),
        (id: "a", kind: "gaussian_blur", params: {"sigma": 1.0}),
        (id: "b", kind: "gaussian_blur", params: {"sigma": 1.5}),
        (id: "c", kind: "gaussian_blur", params: {"sigma": 1.0}),
        (id: "mix", kind: "mix", params: {"amount": 0.5}),
        (id: "side", kind: "luminance"),
    ],
    edges: [
        (from: "photo.image", to: "a.input"),
        (from: "a.output", to: "b.input"),
        (from: "b.output", to: "c.input"),
        (from: "c.output", to: "mix.a"),
        (from: "photo.image", to: "mix.b"),
        (from: "photo.image", to: "side.input"),
    ],
    outputs: [(name: "result", port: "mix.output"), (name: "side", port: "side.output")],
    parameters: [(name: "middle_sigma", targets: ["b.sigma"])],
)"#;

fn pattern(width: u32, height: u32, phase: f32) -> ImageData {
    ImageData::from_fn(width, height, 4, |x, y| {
        let v = ((x as f32 * 0.7 + phase).sin() * (y as f32 * 0.4).cos()) * 0.5 + 0.5;
        [v, 1.0 - v, 0.25, 1.0]
    })
}

fn engine() -> Engine {
    let mut engine = project_engine();
    let graph = Graph::from_ron(GRAPH, Path::new("scheduler.ron")).unwrap();
    engine.set_graph(graph, Path::new("."));
    engine.set_image("photo", pattern(40, 30, 0.0));
    engine
}

fn port(text: &str) -> PortRef {
    text.parse().unwrap()
}

fn read(ports: &[&str]) -> Request {
    Request {
        read: ports.iter().map(|p| port(p)).collect(),
        ..Request::default()
    }
}

#[test]
fn the_first_evaluation_runs_what_the_output_needs_in_order() {
    let mut engine = engine();
    let report = engine.evaluate(&read(&["mix.output"])).unwrap();
    assert_eq!(report.ran_ids(), vec!["photo", "a", "b", "c", "mix"]);
    assert!(
        report
            .ran
            .iter()
            .all(|r| r.reason == RunReason::NotComputed)
    );
    assert_eq!(
        report.ran[1].dispatches, 2,
        "a separable blur is two passes"
    );
}

#[test]
fn a_second_evaluation_with_nothing_changed_runs_nothing() {
    let mut engine = engine();
    let first = engine.evaluate(&read(&["mix.output"])).unwrap();
    let second = engine.evaluate(&read(&["mix.output"])).unwrap();
    assert!(second.ran.is_empty(), "ran {:?}", second.ran_ids());
    // The cached output is still there and unchanged.
    assert_eq!(
        first.images[&port("mix.output")],
        second.images[&port("mix.output")]
    );
}

#[test]
fn changing_a_middle_parameter_reruns_that_node_and_its_downstream_only() {
    let mut engine = engine();
    let before = engine.evaluate(&read(&["mix.output"])).unwrap();
    engine
        .set_param(&ParamRef::new("b", "sigma"), ParamValue::Float(3.0))
        .unwrap();
    let after = engine.evaluate(&read(&["mix.output"])).unwrap();
    assert_eq!(after.ran_ids(), vec!["b", "c", "mix"]);
    assert_eq!(after.ran[0].reason, RunReason::SettingsChanged);
    assert_ne!(
        before.images[&port("mix.output")],
        after.images[&port("mix.output")]
    );
}

#[test]
fn an_exposed_parameter_reaches_its_node() {
    let mut engine = engine();
    engine.evaluate(&read(&["mix.output"])).unwrap();
    engine.set_param_text("middle_sigma", "2.5").unwrap();
    let report = engine.evaluate(&read(&["mix.output"])).unwrap();
    assert_eq!(report.ran_ids(), vec!["b", "c", "mix"]);
}

#[test]
fn requesting_one_output_does_not_run_an_unrelated_branch() {
    let mut engine = engine();
    let report = engine.evaluate(&read(&["side.output"])).unwrap();
    assert_eq!(report.ran_ids(), vec!["photo", "side"]);
    let report = engine.evaluate(&read(&["mix.output"])).unwrap();
    assert_eq!(report.ran_ids(), vec!["a", "b", "c", "mix"]);
}

#[test]
fn a_new_input_image_reruns_everything_downstream_of_it() {
    let mut engine = engine();
    engine
        .evaluate(&read(&["mix.output", "side.output"]))
        .unwrap();
    engine.set_image("photo", pattern(40, 30, 1.0));
    let report = engine.evaluate(&read(&["mix.output"])).unwrap();
    assert_eq!(report.ran_ids(), vec!["photo", "a", "b", "c", "mix"]);
}

#[test]
fn a_rewired_edge_reruns_its_consumer() {
    let mut engine = engine();
    engine.evaluate(&read(&["mix.output"])).unwrap();
    let edge = engine
        .graph_mut()
        .edges
        .iter_mut()
        .find(|e| e.to == port("mix.a"))
        .unwrap();
    edge.from = port("a.output");
    let report = engine.evaluate(&read(&["mix.output"])).unwrap();
    assert_eq!(report.ran_ids(), vec!["mix"]);
}

#[test]
fn an_intermediate_port_can_be_read_back() {
    let mut engine = engine();
    let report = engine
        .evaluate(&read(&["b.output", "side.output"]))
        .unwrap();
    let b = &report.images[&port("b.output")];
    assert_eq!((b.width, b.height, b.channels), (40, 30, 4));
    let side = &report.images[&port("side.output")];
    assert_eq!(side.channels, 1);
    assert_eq!(report.ran_ids(), vec!["photo", "a", "b", "side"]);
}

#[test]
fn temporaries_are_reused_and_removed_nodes_return_their_textures() {
    let mut engine = engine();
    engine.evaluate(&read(&["mix.output"])).unwrap();
    let stats = engine.pool_stats();
    // Three blurs each need one temporary of the same size: the second and third reuse the
    // first's.
    assert!(stats.reused >= 2, "{stats:?}");
    let free_before = stats.free;
    engine.graph_mut().remove_node("side");
    engine.graph_mut().remove_node("mix");
    engine.evaluate(&read(&["c.output"])).unwrap();
    assert!(
        engine.pool_stats().free > free_before,
        "{:?}",
        engine.pool_stats()
    );
}

#[test]
fn gpu_times_are_reported_where_the_adapter_has_timestamps() {
    let mut engine = engine();
    let report = engine.evaluate(&read(&["mix.output"])).unwrap();
    let gpu_nodes: Vec<_> = report.ran.iter().filter(|r| r.dispatches > 0).collect();
    assert_eq!(gpu_nodes.len(), 4);
    if engine.gpu().timestamps {
        // Every GPU node has a time, each a real duration, and together no more than the
        // evaluation's wall-clock time (the GPU ran inside it).
        let times: Vec<f64> = gpu_nodes.iter().filter_map(|r| r.gpu_ms).collect();
        assert_eq!(times.len(), gpu_nodes.len(), "{:?}", report.ran);
        assert!(
            times.iter().all(|ms| ms.is_finite() && *ms > 0.0),
            "{:?}",
            report.ran
        );
        let sum: f64 = times.iter().sum();
        assert!(
            sum <= report.total_ms,
            "GPU {sum} ms within {} ms",
            report.total_ms
        );
    } else {
        assert!(gpu_nodes.iter().all(|r| r.gpu_ms.is_none()));
    }
}

#[test]
fn each_pass_is_timed_on_its_own_when_asked() {
    let mut engine = project_engine();
    let graph = Graph::from_ron(
        r#"(
            version: 1,
            nodes: [
                (id: "photo", kind: "image_input"),
                (id: "blur", kind: "gaussian_blur", params: {"sigma": 1.5}),
                (id: "tensor", kind: "gradient_tensor"),
                (id: "pyramid", kind: "scale_space"),
            ],
            edges: [
                (from: "photo.image", to: "blur.input"),
                (from: "blur.output", to: "tensor.image"),
                (from: "tensor.tensor", to: "pyramid.tensor"),
            ],
        )"#,
        Path::new("passes.ron"),
    )
    .unwrap();
    engine.set_graph(graph, Path::new("."));
    // 48x32: a pyramid of 6 levels, 5 made by two dispatches each.
    engine.set_image("photo", pattern(48, 32, 0.0));
    let passes = |report: &warpgraph_runtime::Report, id: &str| -> Vec<(String, u32)> {
        let run = report.ran.iter().find(|r| r.id == id).unwrap();
        run.passes
            .iter()
            .map(|p| (p.name.clone(), p.dispatches))
            .collect()
    };
    let request = read(&["pyramid.scale_space"]);
    let report = engine.evaluate(&request).unwrap();
    assert!(
        report.ran.iter().all(|r| r.passes.is_empty()),
        "off by default"
    );

    engine.set_pass_timings(true);
    engine.invalidate_all();
    let report = engine.evaluate(&request).unwrap();
    let own = |name: &str, n: u32| (name.to_string(), n);
    assert_eq!(
        passes(&report, "blur"),
        vec![own("1:blur", 1), own("2:blur", 1)]
    );
    assert_eq!(passes(&report, "tensor"), vec![own("1:main", 1)]);
    assert_eq!(
        passes(&report, "pyramid"),
        vec![
            own("1:pyramid_base_x", 1),
            own("2:pyramid_base_y", 1),
            own("3:pyramid_reduce", 10)
        ]
    );
    assert!(
        passes(&report, "photo").is_empty(),
        "an upload has no passes"
    );
    for run in report.ran.iter().filter(|r| r.dispatches > 0) {
        let dispatches: u32 = run.passes.iter().map(|p| p.dispatches).sum();
        assert_eq!(dispatches, run.dispatches, "{run:?}");
        if engine.gpu().timestamps {
            // Every pass and its node have a time, each a real duration.
            let times = run.passes.iter().map(|p| p.gpu_ms).chain([run.gpu_ms]);
            assert!(
                times
                    .into_iter()
                    .all(|ms| ms.is_some_and(|ms| ms.is_finite() && ms > 0.0)),
                "{run:?}"
            );
        }
    }
}

#[test]
fn an_invalid_graph_is_refused_before_any_gpu_work() {
    let mut engine = engine();
    engine
        .graph_mut()
        .set_param(
            &ParamRef::new("a", "sigma"),
            warpgraph_graph::Literal::Float(-4.0),
        )
        .unwrap();
    let err = engine.evaluate(&read(&["mix.output"])).unwrap_err();
    assert!(
        err.to_string().contains("node `a`, parameter `sigma`"),
        "{err}"
    );
}

#[test]
fn an_unbound_required_input_is_a_clear_error() {
    let mut engine = project_engine();
    engine.set_graph(
        Graph::from_ron(GRAPH, Path::new("g.ron")).unwrap(),
        Path::new("."),
    );
    let err = engine.evaluate(&read(&["mix.output"])).unwrap_err();
    assert_eq!(
        err.to_string(),
        "node `photo`: no image is bound (set its `path`)"
    );
}

#[test]
fn an_input_uploaded_into_a_recycled_temporary_keeps_its_own_data() {
    // `blur` runs before `second` and hands its temporary back to the pool; `second` then
    // takes that texture for its image. The upload must land after the blur's passes.
    let text = r#"(version: 1,
        nodes: [
            (id: "photo", kind: "image_input"),
            (id: "blur", kind: "gaussian_blur", params: {"sigma": 2.0}),
            (id: "second", kind: "image_input"),
            (id: "mix", kind: "mix", params: {"amount": 1.0}),
        ],
        edges: [
            (from: "photo.image", to: "blur.input"),
            (from: "blur.output", to: "mix.a"),
            (from: "second.image", to: "mix.b"),
        ])"#;
    let mut engine = project_engine();
    engine.set_graph(
        Graph::from_ron(text, Path::new("g.ron")).unwrap(),
        Path::new("."),
    );
    engine.set_image("photo", pattern(40, 30, 0.0));
    let second = pattern(40, 30, 2.0);
    engine.set_image("second", second.clone());
    let report = engine.evaluate(&read(&["mix.output"])).unwrap();
    assert_eq!(report.ran_ids(), vec!["photo", "blur", "second", "mix"]);
    // `mix` at 1 may round `a + (b - a)` (OpenGL does), but an upload recorded before the
    // blur's passes would leave the blurred pattern: values off by far more.
    let mixed = &report.images[&port("mix.output")];
    assert_eq!((mixed.width, mixed.height), (second.width, second.height));
    let worst = mixed
        .pixels
        .iter()
        .zip(&second.pixels)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max);
    assert!(worst < 1e-6, "off by {worst}");
}
