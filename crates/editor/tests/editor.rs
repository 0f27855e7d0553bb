//! The editor driven headlessly with egui_kittest, rendering through wgpu on the same device
//! as the runtime (lavapipe in CI).

use std::path::{Path, PathBuf};

use egui::accesskit;
use egui_kittest::kittest::{NodeT, Queryable};
use egui_kittest::{Harness, wgpu::WgpuTestRenderer};
use warpgraph_editor::EditorApp;
use warpgraph_graph::{Graph, ParamRef, PortRef};
use warpgraph_runtime::testing::shared_gpu;
use warpgraph_runtime::{LibraryPaths, project_root};

fn harness_with(paths: LibraryPaths, graph: Option<PathBuf>) -> Harness<'static, EditorApp> {
    let gpu = shared_gpu();
    let renderer = WgpuTestRenderer::from_setup(warpgraph_editor::wgpu_setup(&gpu));
    Harness::builder()
        .with_size(egui::vec2(1400.0, 900.0))
        .renderer(renderer)
        .build_eframe(move |cc| EditorApp::new(cc, gpu.clone(), paths, graph.as_deref()))
}

fn project_paths() -> LibraryPaths {
    LibraryPaths::project(&project_root())
}

/// The flow-warp graph on the small synthetic rendering (256x192) rather than the photo.
fn flow_warp() -> Harness<'static, EditorApp> {
    let mut harness = harness_with(
        project_paths(),
        Some(project_root().join("graphs/flow_warp.ron")),
    );
    let small = project_root().join("samples/synthetic/rendered.png");
    harness.state_mut().bind_input("image", &small);
    harness.state_mut().doc.end_coalescing();
    harness.run();
    harness
}

fn set_slider(harness: &mut Harness<'_, EditorApp>, label: &str, value: f64) {
    let (target_node, target_tree) = harness
        .get_by_role_and_label(accesskit::Role::Slider, label)
        .accesskit_node()
        .locate();
    harness.event(egui::Event::AccessKitActionRequest(
        accesskit::ActionRequest {
            action: accesskit::Action::SetValue,
            target_node,
            target_tree,
            data: Some(accesskit::ActionData::NumericValue(value)),
        },
    ));
    harness.run();
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("warpgraph-editor-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn opening_the_flow_warp_graph_previews_its_result() {
    let harness = flow_warp();
    let app = harness.state();
    assert_eq!(
        app.preview_port(),
        Some(&"compose.output".parse::<PortRef>().unwrap())
    );
    assert!(app.shown_texture_id().is_some(), "the result is on the GPU");
    assert!(
        app.last_ran.contains(&"compose".to_string()),
        "{:?}",
        app.last_ran
    );
    assert!(
        app.log
            .iter()
            .all(|l| l.level != warpgraph_editor::app::LogLevel::Error),
        "{:?}",
        app.log
    );
}

#[test]
fn dragging_alpha_reruns_only_the_warp_stages_and_the_preview_follows() {
    let mut harness = flow_warp();
    let before = harness.render().expect("renders");
    set_slider(&mut harness, "alpha", 1.0);
    let app = harness.state();
    assert_eq!(
        app.param_literal(&ParamRef::new("warp", "alpha")),
        Some(&warpgraph_graph::Literal::Float(1.0))
    );
    assert_eq!(app.last_ran, vec!["warp", "warp_smoothing", "compose"]);
    let after = harness.render().expect("renders");
    let changed = before
        .pixels()
        .zip(after.pixels())
        .filter(|(a, b)| a != b)
        .count();
    assert!(
        changed > 1000,
        "the preview changed in only {changed} pixels"
    );
}

#[test]
fn a_mismatched_connection_is_refused_and_the_reason_shown() {
    let mut harness = flow_warp();
    let edges = harness.state().doc.graph.edges.len();
    let result = harness.state_mut().connect(
        &"scale_selection.scale".parse().unwrap(),
        &"compose.image".parse().unwrap(),
    );
    let message = result.unwrap_err();
    assert!(message.contains("the types differ"), "{message}");
    assert_eq!(
        harness.state().doc.graph.edges.len(),
        edges,
        "nothing was connected"
    );
}

#[test]
fn undo_and_redo_restore_the_exact_graph() {
    let mut harness = flow_warp();
    let original = harness.state().doc.graph.clone();
    set_slider(&mut harness, "alpha", 0.5);
    harness.state_mut().doc.end_coalescing();
    harness.state_mut().select(Some("warp_smoothing"));
    harness.run();
    set_slider(&mut harness, "strength", 2.0);
    harness.get_by_label("Filter").click();
    harness.run();
    harness.get_by_label("gaussian_blur").click();
    harness.run();
    let edited = harness.state().doc.graph.clone();
    assert_ne!(edited, original);
    assert!(
        edited.node("gaussian_blur").is_some(),
        "the library button added a node"
    );
    for _ in 0..3 {
        harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
        harness.run();
    }
    assert_eq!(harness.state().doc.graph, original);
    for _ in 0..3 {
        harness.key_press_modifiers(
            egui::Modifiers::COMMAND | egui::Modifiers::SHIFT,
            egui::Key::Z,
        );
        harness.run();
    }
    assert_eq!(harness.state().doc.graph, edited);
}

#[test]
fn saving_then_reopening_gives_an_equal_graph() {
    let mut harness = flow_warp();
    set_slider(&mut harness, "gamma", 0.8);
    let dir = scratch("save");
    let path = dir.join("saved.ron");
    harness.state_mut().save_as(&path);
    assert!(!harness.state().doc.is_modified());
    let saved = harness.state().doc.graph.clone();
    assert_eq!(Graph::load(&path).unwrap(), saved);
    harness.state_mut().open(&path);
    harness.run();
    assert_eq!(harness.state().doc.graph, saved);
}

const INVERT_RON: &str = r#"(name: "my_invert", category: "Test", inputs: [(name: "input", type: Color)],
    outputs: [(name: "output", type: Color, size: Like("input"))], passes: [(shader: "my_invert.wgsl")])"#;
const INVERT_WGSL: &str = "@group(0) @binding(0) var input: texture_2d<f32>;\n\
    @group(0) @binding(1) var output: texture_storage_2d<rgba32float, write>;\n\
    @compute @workgroup_size(8, 8)\n\
    fn main(@builtin(global_invocation_id) id: vec3<u32>) {\n\
        let s = textureDimensions(output);\n\
        if id.x >= s.x || id.y >= s.y { return; }\n\
        let c = textureLoad(input, vec2<i32>(id.xy), 0);\n\
        textureStore(output, vec2<i32>(id.xy), vec4<f32>(1.0 - c.rgb, c.a));\n\
    }\n";

#[test]
fn a_broken_shader_shows_its_error_on_its_node_and_the_last_good_version_keeps_running() {
    let dir = scratch("reload");
    std::fs::write(dir.join("my_invert.ron"), INVERT_RON).unwrap();
    std::fs::write(dir.join("my_invert.wgsl"), INVERT_WGSL).unwrap();
    let graph = dir.join("g.ron");
    std::fs::write(
        &graph,
        format!(
            r#"(version: 1,
                nodes: [(id: "photo", kind: "image_input", params: {{"path": "{}"}}), (id: "inv", kind: "my_invert")],
                edges: [(from: "photo.image", to: "inv.input")],
                inputs: [(name: "image", node: "photo")],
                outputs: [(name: "inverted", port: "inv.output")])"#,
            project_root().join("samples/synthetic/rendered.png").display()
        ),
    )
    .unwrap();
    let mut paths = project_paths();
    paths.add_node_dir(dir.clone());
    let mut harness = harness_with(paths, Some(graph));
    harness.run();
    assert!(
        harness
            .state()
            .status_of("inv")
            .is_some_and(|s| s.errors.is_empty())
    );

    std::fs::write(
        dir.join("my_invert.wgsl"),
        INVERT_WGSL.replace("1.0 - c.rgb", "1.0 - c.rgb +"),
    )
    .unwrap();
    harness.state_mut().check_library(0.0, true);
    harness.run();
    let status = harness
        .state()
        .status_of("inv")
        .cloned()
        .unwrap_or_default();
    let error = status.errors.join("\n");
    assert!(
        error.contains("my_invert.wgsl:8:"),
        "the error names file and line: {error}"
    );
    assert!(
        harness
            .state()
            .engine()
            .library()
            .kind("my_invert")
            .is_some(),
        "the last good version stays"
    );
    // The app goes on: it still renders and evaluates.
    harness
        .state_mut()
        .set_preview(Some("inv.output".parse().unwrap()));
    harness.run();
    assert!(harness.state().shown_texture_id().is_some());
    // Fixed again, the error goes.
    std::fs::write(dir.join("my_invert.wgsl"), INVERT_WGSL).unwrap();
    harness.state_mut().check_library(0.0, true);
    harness.run();
    assert!(
        harness
            .state()
            .status_of("inv")
            .is_some_and(|s| s.errors.is_empty())
    );
}

#[test]
fn a_missing_file_is_reported_in_the_log_not_a_crash() {
    let mut harness = harness_with(
        project_paths(),
        Some(Path::new("/nowhere/graph.ron").to_path_buf()),
    );
    harness.run();
    assert!(
        harness
            .state()
            .log
            .iter()
            .any(|l| l.text.contains("/nowhere/graph.ron"))
    );
}

#[test]
fn snapshot_of_the_flow_warp_graph_open_in_the_editor() {
    let mut harness = flow_warp();
    let app = harness.state_mut();
    app.show_timings = false;
    // Paths in the log depend on where the checkout is.
    app.log.clear();
    app.select(Some("warp"));
    harness.run();
    // Text rendering differs by a few pixels between runs of the rasteriser: allow that.
    harness.snapshot_options(
        "flow_warp_editor",
        &egui_kittest::SnapshotOptions::new().max_failed_pixels(400),
    );
}
