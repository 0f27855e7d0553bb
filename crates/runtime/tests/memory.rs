//! GPU memory stays bounded: the pool evicts, and a budget refuses a texture before it is
//! created.

use std::path::Path;

use warpgraph_graph::{Graph, StorageFormat};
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
    engine_on_photo(GRAPH)
}

/// An engine on `graph`.
fn engine_on(graph: &str) -> warpgraph_runtime::Engine {
    let mut engine = project_engine();
    engine.set_graph(
        Graph::from_ron(graph, Path::new("memory.ron")).unwrap(),
        Path::new("."),
    );
    engine
}

/// An engine on `graph`, whose `photo` input is a 64x48 gradient.
fn engine_on_photo(graph: &str) -> warpgraph_runtime::Engine {
    let mut engine = engine_on(graph);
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
fn a_texture_beyond_the_device_budget_is_refused_before_it_is_created() {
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

fn port(text: &str) -> warpgraph_graph::PortRef {
    text.parse().unwrap()
}

fn read(engine: &mut warpgraph_runtime::Engine, ports: &[&str]) -> warpgraph_runtime::Report {
    engine
        .evaluate(&Request {
            read: ports.iter().map(|p| port(p)).collect(),
            ..Request::default()
        })
        .unwrap()
}

fn dispatches_of(report: &warpgraph_runtime::Report, id: &str) -> Option<u32> {
    report.ran.iter().find(|r| r.id == id).map(|r| r.dispatches)
}

#[test]
fn a_resize_by_one_passes_its_input_on_and_a_later_scale_gets_a_texture_of_its_own() {
    let mut engine = engine();
    engine.set_param_text("size.scale", "1").unwrap();
    let report = read(&mut engine, &["blur.output", "photo.image"]);
    // No pass ran for the resize, and its output is the photograph's texture.
    assert_eq!(dispatches_of(&report, "size"), Some(0));
    let passed_through = |report: &warpgraph_runtime::Report| {
        report
            .ran
            .iter()
            .find(|r| r.id == "size")
            .map(|r| r.passed_through)
    };
    assert_eq!(passed_through(&report), Some(true));
    let photo = engine.texture(&port("photo.image")).unwrap().id;
    assert_eq!(engine.texture(&port("size.output")).unwrap().id, photo);
    // The blur of the passed-on photograph is the blur of the photograph.
    let mut direct = project_engine();
    let text = GRAPH.replace(
        "\"size\", kind: \"resize\", params: {\"scale\": 0.5}",
        "\"size\", kind: \"gaussian_blur\", params: {\"sigma\": 0.0}",
    );
    direct.set_graph(
        Graph::from_ron(&text, Path::new("m.ron")).unwrap(),
        Path::new("."),
    );
    direct.set_image("photo", engine_photo());
    let expected = read(&mut direct, &["blur.output"]);
    assert_eq!(
        dispatches_of(&expected, "size"),
        Some(0),
        "a blur of sigma 0 is an identity too"
    );
    assert_eq!(
        report.images[&port("blur.output")].pixels,
        expected.images[&port("blur.output")].pixels
    );
    // A scale of 0.5 writes a texture of its own and leaves the photograph as it was.
    engine.set_param_text("size.scale", "0.5").unwrap();
    let report = read(&mut engine, &["size.output", "photo.image"]);
    assert_eq!(dispatches_of(&report, "size"), Some(1));
    assert_eq!(passed_through(&report), Some(false));
    let resized = engine.texture(&port("size.output")).unwrap();
    assert_ne!(resized.id, photo);
    assert_eq!((resized.desc.width, resized.desc.height), (32, 24));
    assert_eq!(
        report.images[&port("photo.image")].pixels,
        engine_photo().pixels
    );
}

#[test]
fn a_blur_that_stops_being_an_identity_does_not_write_into_its_input() {
    let mut engine = project_engine();
    let text = GRAPH.replace(
        "\"size\", kind: \"resize\", params: {\"scale\": 0.5}",
        "\"size\", kind: \"gaussian_blur\", params: {\"sigma\": 0.0}",
    );
    engine.set_graph(
        Graph::from_ron(&text, Path::new("m.ron")).unwrap(),
        Path::new("."),
    );
    engine.set_image("photo", engine_photo());
    read(&mut engine, &["blur.output"]);
    // Same size, same format: a texture reused in place would be the photograph's.
    engine.set_param_text("size.sigma", "3").unwrap();
    let report = read(&mut engine, &["size.output", "photo.image"]);
    assert_eq!(dispatches_of(&report, "size"), Some(2));
    assert_ne!(
        engine.texture(&port("size.output")).unwrap().id,
        engine.texture(&port("photo.image")).unwrap().id
    );
    assert_eq!(
        report.images[&port("photo.image")].pixels,
        engine_photo().pixels
    );
    assert_ne!(
        report.images[&port("size.output")].pixels,
        engine_photo().pixels
    );
}

fn engine_photo() -> ImageData {
    ImageData::from_fn(64, 48, 4, |x, y| {
        [x as f32 / 64.0, y as f32 / 48.0, 0.5, 1.0]
    })
}

/// `graphs/flow_warp.ron` on a 96x72 pattern, its mask and maps unbound.
fn flow_warp_engine() -> warpgraph_runtime::Engine {
    let path = warpgraph_runtime::testing::checkout().join("graphs/flow_warp.ron");
    let graph = Graph::load(&path).unwrap();
    let mut engine = project_engine();
    engine.set_graph(graph, path.parent().unwrap());
    engine.set_image(
        "image",
        ImageData::from_fn(96, 72, 4, |x, y| {
            let (u, v) = (x as f32 / 96.0 - 0.5, y as f32 / 72.0 - 0.5);
            let shade = (1.0 - 3.0 * (u * u + v * v)).max(0.0);
            [shade, shade * 0.8, 0.3 + 0.2 * (x as f32 * 0.3).sin(), 1.0]
        }),
    );
    engine
}

fn ran(report: &warpgraph_runtime::Report) -> Vec<(String, String)> {
    report
        .ran
        .iter()
        .map(|r| (r.id.clone(), r.reason.to_string()))
        .collect()
}

#[test]
fn flow_warp_frees_what_only_the_next_stage_reads_and_makes_it_again_on_demand() {
    let mut engine = flow_warp_engine();
    let result = read(&mut engine, &["compose.output"]);
    // Kept: the graph's outputs and what a change of a parameter or an input needs. Freed:
    // the scale space and the stages between the structure tensor and the guiding flow.
    for kept in [
        "image.image",
        "gradients.tensor",
        "scale_selection.scale",
        "structure_tensor.output",
        "guiding_flow.flow",
        "warp.output",
        "warp_smoothing.output",
        "compose.output",
    ] {
        assert!(engine.texture(&port(kept)).is_some(), "{kept} was freed");
    }
    for freed in [
        "scale_selection.scale_space",
        "coherence.output",
        "max_eigenvalue.output",
        "local_adaptation.output",
    ] {
        assert!(engine.texture(&port(freed)).is_none(), "{freed} was kept");
    }
    // A slider move on alpha still re-runs the last three stages only.
    engine.set_param_text("alpha", "-0.5").unwrap();
    let report = read(&mut engine, &["compose.output"]);
    let ids: Vec<&str> = report.ran.iter().map(|r| r.id.as_str()).collect();
    assert_eq!(ids, ["warp", "warp_smoothing", "compose"]);
    // Back to the default (-1): the picture of the first evaluation again.
    engine.set_param_text("alpha", "-1").unwrap();
    let again = read(&mut engine, &["compose.output"]);
    assert_eq!(
        again.images[&port("compose.output")].pixels,
        result.images[&port("compose.output")].pixels
    );
    // Asking for the coherent tensor makes it again from the structure tensor (kept: a
    // graph output), and gives what a fresh engine computes.
    let report = read(&mut engine, &["coherence.output"]);
    let freed = "outputs freed after use, needed again".to_string();
    assert_eq!(ran(&report), [("coherence".to_string(), freed.clone())]);
    let mut fresh = flow_warp_engine();
    let expected = read(&mut fresh, &["coherence.output"]);
    assert_eq!(
        report.images[&port("coherence.output")].pixels,
        expected.images[&port("coherence.output")].pixels
    );
    // They came out as before, so nothing downstream of them runs again.
    assert!(read(&mut engine, &["compose.output"]).ran.is_empty());
}

/// `photo` (64x48) `-> blur -> resize (x2) -> luminance`: every texture of a different
/// description from those made after it, so none is reused within the evaluation.
const CHAIN: &str = r#"(
    version: 1,
    nodes: [
        (id: "photo", kind: "image_input"),
        (id: "blur", kind: "gaussian_blur", params: {"sigma": 2.0}),
        (id: "size", kind: "resize", params: {"scale": 2.0}),
        (id: "grey", kind: "luminance"),
    ],
    edges: [
        (from: "photo.image", to: "blur.input"),
        (from: "blur.output", to: "size.input"),
        (from: "size.output", to: "grey.input"),
    ],
    outputs: [(name: "result", port: "grey.output")],
)"#;

/// The pool's peak after evaluating `CHAIN` once with parts of at least `part_bytes`.
fn chain_peak(part_bytes: u64) -> (u64, warpgraph_runtime::Engine) {
    let mut engine = engine_on_photo(CHAIN);
    engine.set_pool_budget(PoolBudget {
        part_bytes,
        ..PoolBudget::default()
    });
    engine
        .evaluate(&Request {
            ports: vec!["grey.output".parse().unwrap()],
            ..Request::default()
        })
        .unwrap();
    (engine.pool_stats().peak_bytes, engine)
}

#[test]
fn a_texture_no_later_node_takes_is_freed_before_the_next_node_takes_its_own() {
    // Textures this small make one part by default: here every node ends one.
    let (peak, engine) = chain_peak(0);
    let formats = &engine.gpu().formats;
    let bytes = |w: u64, h: u64, format: StorageFormat| {
        w * h * 4 * formats.stored(format).channels() as u64
    };
    let photo = bytes(64, 48, StorageFormat::Rgba32Float);
    let blurred = bytes(64, 48, StorageFormat::Rgba32Float);
    let resized = bytes(128, 96, StorageFormat::Rgba32Float);
    let grey = bytes(128, 96, StorageFormat::R32Float);
    // The blur: the photo, its output and its temporary. The blur's output stays (a
    // change of the resize's scale reads it again); the resized image goes after the
    // luminance read it, too late to lower the peak.
    let blurring = photo + 2 * blurred;
    // The resize and the luminance, once the blur's temporary is gone.
    let resizing = photo + blurred + resized;
    let greying = resizing + grey;
    let stats = engine.pool_stats();
    assert_eq!(peak, blurring.max(greying), "{stats:?}");
    // Had the temporary stayed until the evaluation ended, the peak would be every texture
    // made.
    let every_texture = blurring + resized + grey;
    assert!(peak < every_texture);
    // By default these few kilobytes are one part: every texture lives to its end.
    assert_eq!(
        chain_peak(PoolBudget::default().part_bytes).0,
        every_texture
    );
    assert_eq!(stats.reused, 0, "{stats:?}");
}

#[test]
fn with_no_edit_sites_flow_warp_keeps_only_what_is_asked_for_and_its_input() {
    let mut engine = flow_warp_engine();
    engine.set_edit_sites(warpgraph_runtime::EditSites::None);
    let result = read(&mut engine, &["compose.output"]);
    // What an edit of gamma or alpha would read again goes, and so do the graph's outputs
    // not asked for.
    for freed in [
        "gradients.tensor",
        "warp.output",
        "scale_selection.scale",
        "structure_tensor.output",
        "guiding_flow.flow",
        "warp_smoothing.output",
    ] {
        assert!(engine.texture(&port(freed)).is_none(), "{freed} was kept");
    }
    for kept in ["image.image", "compose.output"] {
        assert!(engine.texture(&port(kept)).is_some(), "{kept} was freed");
    }
    // The picture is the one an engine expecting edits makes. An edit after all makes what
    // it reads again (a gamma change: the gradients, freed), and gives that engine's picture.
    let mut expecting = flow_warp_engine();
    let expected = read(&mut expecting, &["compose.output"]);
    assert_eq!(
        result.images[&port("compose.output")].pixels,
        expected.images[&port("compose.output")].pixels
    );
    engine.set_param_text("gamma", "0.6").unwrap();
    expecting.set_param_text("gamma", "0.6").unwrap();
    let after = read(&mut engine, &["compose.output"]);
    let freed = "outputs freed after use, needed again".to_string();
    assert!(
        ran(&after).contains(&("gradients".to_string(), freed)),
        "{:?}",
        ran(&after)
    );
    let with_cache = read(&mut expecting, &["compose.output"]);
    assert!(!ran(&with_cache).iter().any(|(id, _)| id == "gradients"));
    assert_eq!(
        after.images[&port("compose.output")].pixels,
        with_cache.images[&port("compose.output")].pixels
    );
}

/// `photo` (64x48) `-> blur -> resize (x2) -> resize (x0.5)`: the last output has the
/// description of the blur's, and of its temporary.
const ROUND_TRIP: &str = r#"(
    version: 1,
    nodes: [
        (id: "photo", kind: "image_input"),
        (id: "blur", kind: "gaussian_blur", params: {"sigma": 2.0}),
        (id: "big", kind: "resize", params: {"scale": 2.0}),
        (id: "small", kind: "resize", params: {"scale": 0.5}),
    ],
    edges: [
        (from: "photo.image", to: "blur.input"),
        (from: "blur.output", to: "big.input"),
        (from: "big.output", to: "small.input"),
    ],
    outputs: [(name: "result", port: "small.output")],
)"#;

#[test]
fn an_evaluation_that_runs_everything_again_peaks_where_the_first_did() {
    let mut engine = engine_on_photo(ROUND_TRIP);
    // A part per node, as at full size.
    engine.set_pool_budget(PoolBudget {
        part_bytes: 0,
        ..PoolBudget::default()
    });
    let first = read(&mut engine, &["small.output"]);
    let formats = &engine.gpu().formats;
    let small = 64 * 48 * 4 * formats.stored(StorageFormat::Rgba32Float).channels() as u64;
    let big = 4 * small;
    // The first time, at the last node: the photo, the blur's output, the enlarged image
    // (the blur's temporary went before the enlargement; both resizes' inputs stay for an
    // edit of their scale) and the result.
    let first_peak = 3 * small + big;
    assert_eq!(engine.pool_stats().peak_bytes, first_peak);

    // Everything runs again, as for a new photograph. Were every output kept to be
    // rewritten in place, the blur's new temporary would come on top of them: 4 small +
    // big. The old result goes back to the pool instead, and the blur takes it.
    engine.invalidate_all();
    let again = read(&mut engine, &["small.output"]);
    assert_eq!(again.ran.len(), 4);
    let stats = engine.pool_stats();
    assert_eq!(stats.peak_bytes, first_peak, "{stats:?}");
    assert_eq!(
        again.images[&port("small.output")].pixels,
        first.images[&port("small.output")].pixels
    );
}

/// An image input and a mask input, read straight back.
const INPUTS: &str = r#"(
    version: 1,
    nodes: [
        (id: "photo", kind: "image_input"),
        (id: "matte", kind: "mask_input"),
    ],
    edges: [],
    outputs: [(name: "photo", port: "photo.image"), (name: "matte", port: "matte.mask")],
)"#;

#[test]
fn outputs_larger_than_a_read_back_band_come_back_whole_and_exact() {
    // 1000x1100: RGBA float rows of 16000 bytes, padded to 16128 for the copy, come back in
    // bands of 260 rows (the last one 60); the mask's 4000-byte rows in bands of 1024.
    let (w, h) = (1000, 1100);
    let photo = ImageData::from_fn(w, h, 4, |x, y| {
        [
            x as f32,
            y as f32,
            (x * 7 + y * 13) as f32 * 1e-3,
            1.0 - x as f32 * 1e-4,
        ]
    });
    let matte = ImageData::from_fn(w, h, 1, |x, y| {
        [((x + 3 * y) % 251) as f32 / 250.0, 0.0, 0.0, 0.0]
    });
    let mut engine = engine_on(INPUTS);
    engine.set_image("photo", photo.clone());
    engine.set_image("matte", matte.clone());
    let report = read(&mut engine, &["photo.image", "matte.mask"]);
    assert_eq!(report.images[&port("photo.image")], photo);
    assert_eq!(report.images[&port("matte.mask")], matte);
}

/// `photo` (64x48) followed by `length` blurs, `b0` to `b{length-1}`, the last one the output.
fn blur_chain(length: usize) -> String {
    let mut nodes = vec![r#"(id: "photo", kind: "image_input")"#.to_string()];
    let mut edges = Vec::new();
    let mut previous = "photo.image".to_string();
    for i in 0..length {
        nodes.push(format!(
            r#"(id: "b{i}", kind: "gaussian_blur", params: {{"sigma": 0.5}})"#
        ));
        edges.push(format!(r#"(from: "{previous}", to: "b{i}.input")"#));
        previous = format!("b{i}.output");
    }
    format!(
        "(version: 1, nodes: [{}], edges: [{}], outputs: [(name: \"result\", port: \"{previous}\")])",
        nodes.join(", "),
        edges.join(", ")
    )
}

/// The outputs of the chain's blurs that `engine` holds, by blur index.
fn held_blurs(engine: &warpgraph_runtime::Engine, length: usize) -> Vec<usize> {
    (0..length)
        .filter(|i| engine.texture(&port(&format!("b{i}.output"))).is_some())
        .collect()
}

#[test]
fn a_long_chain_evaluated_once_keeps_only_its_result() {
    // Under "every node with parameters is an edit site", a chain kept every output:
    // 4.8 GB for 10,000 blurs of a 200x133 image.
    let mut engine = engine_on_photo(&blur_chain(60));
    engine.set_edit_sites(warpgraph_runtime::EditSites::None);
    read(&mut engine, &["b59.output"]);
    assert_eq!(held_blurs(&engine, 60), [59]);
}

#[test]
fn an_interactive_engine_keeps_what_its_most_recently_edited_nodes_read() {
    let mut engine = engine_on_photo(&blur_chain(60));
    engine.set_edit_sites(warpgraph_runtime::EditSites::Recent { limit: 3 });
    read(&mut engine, &["b59.output"]);
    // Before any edit, the first nodes with parameters or files stand in: the photo and the
    // first two blurs, whose inputs are the photo's image and b0's output.
    assert_eq!(held_blurs(&engine, 60), [0, 59]);
    for edited in [40, 20, 50, 30] {
        engine
            .set_param_text(&format!("b{edited}.sigma"), "0.7")
            .unwrap();
        read(&mut engine, &["b59.output"]);
    }
    // The three most recent edits (b30, b50, b20) are the sites: the outputs they read are
    // kept, that of b39 (read by b40, edited first) is not.
    assert_eq!(held_blurs(&engine, 60), [19, 29, 49, 59]);
    // An edit at a site re-runs from it, reading what was kept: b20 to b59 run, not b0.
    engine.set_param_text("b20.sigma", "0.8").unwrap();
    let report = read(&mut engine, &["b59.output"]);
    let ran: Vec<&str> = report.ran.iter().map(|r| r.id.as_str()).collect();
    assert_eq!(ran.len(), 40, "{ran:?}");
    assert_eq!(ran[0], "b20");
}

#[test]
fn a_batch_engine_keeps_only_what_the_nodes_it_names_read() {
    let mut engine = engine_on_photo(&blur_chain(60));
    engine.set_edit_sites(warpgraph_runtime::EditSites::Nodes(
        ["b30".to_string()].into_iter().collect(),
    ));
    read(&mut engine, &["b59.output"]);
    assert_eq!(held_blurs(&engine, 60), [29, 59]);
}

#[test]
fn a_refusal_says_what_the_graph_needs_whatever_the_budget() {
    let under = |budget: u64| {
        let mut engine = flow_warp_engine();
        engine.set_edit_sites(warpgraph_runtime::EditSites::None);
        engine.set_param_text("analysis_scale", "8").unwrap();
        engine.set_pool_budget(PoolBudget {
            device_bytes: budget,
            ..PoolBudget::default()
        });
        engine.evaluate(&request_of("compose.output"))
    };
    let needed_under = |budget: u64| match under(budget) {
        Err(EngineError::TooMuchMemory { needed_mb, .. }) => needed_mb,
        other => panic!("under {budget} bytes: {other:?}"),
    };
    let needed = needed_under(1 << 20);
    let mib = 1u64 << 20;
    // Before, the figure was what was held when the budget ran out: smaller under a
    // smaller budget.
    for fraction in [0.3, 0.6, 0.9] {
        let budget = (needed as f64 * fraction * mib as f64) as u64;
        assert_eq!(needed_under(budget), needed, "under {fraction} of it");
    }
    // And it is what the evaluation takes, as the pool counts the textures it actually
    // makes: it runs within that budget, and not within 3 % less.
    // (Measured: 29 MiB estimated, 28.83 MiB the smallest budget it runs in.)
    under(needed * mib).unwrap();
    assert!(under((needed as f64 * 0.97 * mib as f64) as u64).is_err());
}

fn request_of(port_text: &str) -> Request {
    Request {
        read: vec![port(port_text)],
        ..Request::default()
    }
}
