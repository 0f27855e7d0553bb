//! The editor driven headlessly with egui_kittest, rendering through wgpu on the same device
//! as the runtime (lavapipe in CI).

use std::path::{Path, PathBuf};

use egui::accesskit;
use egui_kittest::kittest::{NodeT, Queryable};
use egui_kittest::{Harness, wgpu::WgpuTestRenderer};
use warpgraph_editor::EditorApp;
use warpgraph_graph::{Graph, ParamRef, PortRef};
use warpgraph_runtime::testing::shared_gpu;
use warpgraph_runtime::{LibraryPaths, testing::checkout};

fn harness_with(paths: LibraryPaths, graph: Option<PathBuf>) -> Harness<'static, EditorApp> {
    harness_keeping_recent_in(paths, graph, None)
}

/// An editor whose recent-files list is kept in `recent_list` (tests never touch the user's).
fn harness_keeping_recent_in(
    paths: LibraryPaths,
    graph: Option<PathBuf>,
    recent_list: Option<PathBuf>,
) -> Harness<'static, EditorApp> {
    let gpu = shared_gpu();
    let renderer = WgpuTestRenderer::from_setup(warpgraph_editor::wgpu_setup(&gpu));
    let mut harness = Harness::builder()
        .with_size(egui::vec2(1400.0, 900.0))
        // Opening a graph takes a few frames: node sizes settle, then the view fits them.
        .with_max_steps(16)
        .renderer(renderer)
        .build_eframe(move |cc| {
            EditorApp::new(cc, gpu.clone(), paths, graph.as_deref(), recent_list)
        });
    // The first evaluation runs on the editor's thread: wait for the window to show it.
    settle(&mut harness);
    harness
}

/// Runs frames until the editor is idle: nothing evaluating or being read on its thread, and
/// no frame asked for at once.
fn settle(harness: &mut Harness<'_, EditorApp>) {
    let started = std::time::Instant::now();
    loop {
        // While it evaluates, the progress spinner asks for frames: run what it can.
        let _ = harness.try_run();
        if !harness.state().is_evaluating() {
            // Its outcome may have asked for more (a read for the cursor, say).
            harness.run();
            if !harness.state().is_evaluating() {
                return;
            }
        }
        assert!(
            started.elapsed() < std::time::Duration::from_secs(300),
            "still evaluating after 300 s"
        );
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
}

fn project_paths() -> LibraryPaths {
    LibraryPaths::project(&checkout())
}

/// The flow-warp graph on the small synthetic rendering (256x192) rather than the photo.
fn flow_warp() -> Harness<'static, EditorApp> {
    let mut harness = harness_with(
        project_paths(),
        Some(checkout().join("graphs/flow_warp.ron")),
    );
    let small = checkout().join("samples/synthetic/rendered.png");
    harness.state_mut().bind_input("image", &small);
    harness.state_mut().doc.end_coalescing();
    settle(&mut harness);
    harness
}

/// Asks for a slider's value as an accessibility client does, without waiting.
fn request_slider_value(harness: &mut Harness<'_, EditorApp>, label: &str, value: f64) {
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
}

fn set_slider(harness: &mut Harness<'_, EditorApp>, label: &str, value: f64) {
    request_slider_value(harness, label, value);
    settle(harness);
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

/// Drags a wire with the pointer from an output pin to an input pin, as a user does (with
/// the whole graph in view: Shift+Home).
fn drag_wire(harness: &mut Harness<'_, EditorApp>, from: &str, to: &str) -> egui::Pos2 {
    harness.state_mut().fit_whole_graph();
    settle(harness);
    let (from, to): (PortRef, PortRef) = (from.parse().unwrap(), to.parse().unwrap());
    let start = harness
        .state()
        .pin_position(&from, false)
        .unwrap_or_else(|| panic!("pin {from} is drawn"));
    let end = harness
        .state()
        .pin_position(&to, true)
        .unwrap_or_else(|| panic!("pin {to} is drawn"));
    // A wire being dragged repaints every frame: step frame by frame until it is dropped.
    harness.hover_at(start);
    harness.step();
    harness.drag_at(start);
    harness.step();
    for i in 1..=6 {
        harness.hover_at(start + (end - start) * (i as f32 / 6.0));
        harness.step();
    }
    harness.drop_at(end);
    settle(harness);
    end
}

#[test]
fn a_mismatched_connection_dragged_by_the_pointer_is_refused_and_the_reason_shown_there() {
    let mut harness = flow_warp();
    let edges = harness.state().doc.graph.edges.clone();
    let dropped_at = drag_wire(&mut harness, "max_eigenvalue.output", "compose.image");
    assert_eq!(
        harness.state().doc.graph.edges,
        edges,
        "nothing was connected"
    );
    // Shown twice: next to the pin where the wire was dropped, and in the log panel.
    let shown: Vec<egui::Rect> = harness
        .query_all_by_label_contains("the types differ")
        .map(|n| n.rect())
        .collect();
    assert!(
        shown
            .iter()
            .any(|r| r.left_top().distance(dropped_at) < 60.0),
        "the reason is shown at the pin where the wire was dropped ({dropped_at:?}), not only at {shown:?}"
    );
    assert!(
        harness
            .state()
            .log
            .iter()
            .any(|l| l.text.contains("compose.image") && l.text.contains("the types differ")),
        "and in the log"
    );
}

#[test]
fn a_wire_dragged_between_matching_free_ports_connects_them_in_one_undo_step() {
    let mut harness = flow_warp();
    let mask_edge: (PortRef, PortRef) = (
        "mask.mask".parse().unwrap(),
        "compose.mask".parse().unwrap(),
    );
    harness
        .state_mut()
        .doc
        .edit(|g| warpgraph_graph::edit::disconnect(g, &mask_edge.0, &mask_edge.1));
    settle(&mut harness);
    let disconnected = harness.state().doc.graph.clone();
    drag_wire(&mut harness, "mask.mask", "compose.mask");
    let graph = &harness.state().doc.graph;
    assert_eq!(
        graph.edge_into(&mask_edge.1).map(|e| &e.from),
        Some(&mask_edge.0),
        "the drag made the edge"
    );
    harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    settle(&mut harness);
    assert_eq!(harness.state().doc.graph, disconnected);
}

#[test]
fn a_wire_dropped_on_an_occupied_input_replaces_the_old_one_in_one_undo_step() {
    let mut harness = flow_warp();
    let before = harness.state().doc.graph.clone();
    let into: PortRef = "grid_view.background".parse().unwrap();
    assert_eq!(
        before.edge_into(&into).map(|e| e.from.to_string()),
        Some("analysis.output".to_string())
    );
    drag_wire(&mut harness, "image.image", "grid_view.background");
    let graph = harness.state().doc.graph.clone();
    assert_eq!(
        graph.edge_into(&into).map(|e| e.from.to_string()),
        Some("image.image".to_string()),
        "the new wire replaced the old: {:?}",
        harness.state().log.last()
    );
    assert_eq!(graph.edges.len(), before.edges.len());
    harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    settle(&mut harness);
    assert_eq!(harness.state().doc.graph, before);
}

#[test]
fn undo_and_redo_restore_the_exact_graph() {
    let mut harness = flow_warp();
    let original = harness.state().doc.graph.clone();
    set_slider(&mut harness, "alpha", 0.5);
    harness.state_mut().doc.end_coalescing();
    harness.state_mut().select(Some("warp_smoothing"));
    settle(&mut harness);
    set_slider(&mut harness, "strength", 2.0);
    harness.get_by_label("Filter").click();
    settle(&mut harness);
    harness.get_by_label("gaussian_blur").click();
    settle(&mut harness);
    let edited = harness.state().doc.graph.clone();
    assert_ne!(edited, original);
    assert!(
        edited.node("gaussian_blur").is_some(),
        "the library button added a node"
    );
    for _ in 0..3 {
        harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
        settle(&mut harness);
    }
    assert_eq!(harness.state().doc.graph, original);
    for _ in 0..3 {
        harness.key_press_modifiers(
            egui::Modifiers::COMMAND | egui::Modifiers::SHIFT,
            egui::Key::Z,
        );
        settle(&mut harness);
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
    let saved = harness.state().doc.graph.clone();
    assert_eq!(Graph::load(&path).unwrap(), saved);
    harness.state_mut().open(&path);
    settle(&mut harness);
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

/// Writes a file as an editor would, with a modification time clearly after the last one
/// (file systems with coarse timestamps could otherwise hide the change).
fn edit_on_disk(path: &Path, text: &str) {
    let before = std::fs::metadata(path).and_then(|m| m.modified()).ok();
    std::fs::write(path, text).unwrap();
    if let Some(t) = before {
        let later = t + std::time::Duration::from_secs(2);
        std::fs::File::options()
            .write(true)
            .open(path)
            .and_then(|f| f.set_modified(later))
            .unwrap();
    }
}

/// Runs frames for a second of the editor's time: its watch looks at the files every 0.5 s.
fn wait_for_the_watch(harness: &mut Harness<'_, EditorApp>) {
    let reloads = |h: &Harness<'_, EditorApp>| {
        h.state()
            .log
            .iter()
            .filter(|l| l.text == "node library reloaded")
            .count()
    };
    let before = reloads(harness);
    let started = std::time::Instant::now();
    while reloads(harness) == before {
        assert!(
            started.elapsed() < std::time::Duration::from_secs(10),
            "no reload within 10 s of the change"
        );
        harness.step();
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    settle(harness);
}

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
            checkout().join("samples/synthetic/rendered.png").display()
        ),
    )
    .unwrap();
    let mut paths = project_paths();
    paths.add_node_dir(dir.clone());
    let mut harness = harness_with(paths, Some(graph));
    settle(&mut harness);
    assert!(
        harness
            .state()
            .status_of("inv")
            .is_some_and(|s| s.errors.is_empty())
    );

    edit_on_disk(
        &dir.join("my_invert.wgsl"),
        &INVERT_WGSL.replace("1.0 - c.rgb", "1.0 - c.rgb +"),
    );
    wait_for_the_watch(&mut harness);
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
        harness.state().library().kind("my_invert").is_some(),
        "the last good version stays"
    );
    // The app goes on: it still renders and evaluates.
    harness
        .state_mut()
        .set_preview(Some("inv.output".parse().unwrap()));
    settle(&mut harness);
    assert!(harness.state().shown_texture_id().is_some());
    // Fixed again, the error goes.
    edit_on_disk(&dir.join("my_invert.wgsl"), INVERT_WGSL);
    wait_for_the_watch(&mut harness);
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
    settle(&mut harness);
    assert!(
        harness
            .state()
            .log
            .iter()
            .any(|l| l.text.contains("/nowhere/graph.ron"))
    );
}

/// Drags the pointer across `points` with the primary button down, frame by frame.
fn stroke(harness: &mut Harness<'_, EditorApp>, points: &[egui::Pos2]) {
    harness.hover_at(points[0]);
    harness.step();
    harness.drag_at(points[0]);
    harness.step();
    for &p in &points[1..] {
        harness.hover_at(p);
        harness.step();
    }
    harness.drop_at(*points.last().unwrap());
    settle(harness);
}

/// How many pixels differ between two renderings inside `rect` (one point is one pixel here).
fn differing_pixels(a: &image::RgbaImage, b: &image::RgbaImage, rect: egui::Rect) -> usize {
    let (x0, y0) = (rect.min.x.ceil() as u32, rect.min.y.ceil() as u32);
    let (x1, y1) = (rect.max.x.floor() as u32, rect.max.y.floor() as u32);
    (y0..y1.min(a.height()))
        .flat_map(|y| (x0..x1.min(a.width())).map(move |x| (x, y)))
        .filter(|&(x, y)| a.get_pixel(x, y) != b.get_pixel(x, y))
        .count()
}

#[test]
fn painting_the_mask_with_the_brush_changes_only_the_composite_and_undoes_as_one_stroke() {
    let mut harness = flow_warp();
    harness.state_mut().show_timings = false;
    harness.state_mut().select(Some("mask"));
    settle(&mut harness);
    harness.get_by_label("Paint on the preview").click();
    settle(&mut harness);
    harness.get_by_label("erase").click();
    settle(&mut harness);
    let before_paint = harness.state().doc.graph.clone();
    // The pointer rests away from the preview for each picture compared (a tooltip's shadow
    // at the last control clicked would otherwise reach the image's corner).
    let away = egui::pos2(400.0, 450.0);
    harness.hover_at(away);
    settle(&mut harness);
    let before = harness.render().expect("renders");
    let rect = harness
        .state()
        .preview_image_rect()
        .expect("the result is shown");
    let points: Vec<egui::Pos2> = (0..=8)
        .map(|i| rect.lerp_inside(egui::vec2(0.2 + 0.6 * i as f32 / 8.0, 0.5)))
        .collect();
    stroke(&mut harness, &points);

    let app = harness.state();
    let map = app.painted_map("mask").expect("the stroke made a mask");
    let erased = map.pixels.iter().filter(|&&v| v < 0.99).count();
    let untouched = map.pixels.iter().filter(|&&v| v == 1.0).count();
    assert!(
        erased > 500 && untouched > erased,
        "erased {erased}, untouched {untouched}"
    );
    // The mask feeds only the composite: nothing upstream of it re-ran.
    assert!(
        app.last_ran.contains(&"compose".to_string()),
        "{:?}",
        app.last_ran
    );
    assert!(
        !app.last_ran.contains(&"warp".to_string()),
        "{:?}",
        app.last_ran
    );
    assert!(app.doc.is_modified(), "a painted mask is an unsaved change");
    let after = harness.render().expect("renders");
    let changed = differing_pixels(&before, &after, rect);
    assert!(
        changed > 500,
        "the preview changed in only {changed} pixels"
    );

    harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    harness.hover_at(away);
    settle(&mut harness);
    assert!(
        harness.state().painted_map("mask").is_none(),
        "one undo takes back the whole stroke"
    );
    assert_eq!(harness.state().doc.graph, before_paint);
    let undone = harness.render().expect("renders");
    let still_changed = differing_pixels(&before, &undone, rect);

    assert_eq!(still_changed, 0, "the preview went back");
}

#[test]
fn a_comment_frame_around_nodes_is_one_undo_step_and_is_saved_with_the_graph() {
    let mut harness = flow_warp();
    let frames = harness.state().doc.graph.frames.len();
    harness
        .state_mut()
        .group_into_frame(vec!["warp".into(), "compose".into()], true);
    settle(&mut harness);
    assert_eq!(harness.state().doc.graph.frames.len(), frames + 1);
    let dir = scratch("frames");
    let path = dir.join("framed.ron");
    harness.state_mut().save_as(&path);
    let saved = Graph::load(&path).unwrap();
    let frame = saved.frames.last().unwrap();
    assert_eq!(frame.nodes, ["warp", "compose"]);
    assert!(!frame.comment.is_empty());
    harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    settle(&mut harness);
    assert_eq!(harness.state().doc.graph.frames.len(), frames);
}

#[test]
fn exporting_a_tensor_preview_writes_the_picture_or_the_raw_values() {
    let mut harness = flow_warp();
    harness
        .state_mut()
        .set_preview(Some("structure_tensor.output".parse().unwrap()));
    settle(&mut harness);
    let dir = scratch("export");
    harness.state_mut().export_preview(&dir.join("tensor.png"));
    harness.state_mut().export_preview(&dir.join("tensor.exr"));
    // The values are read on the evaluation thread and written when they arrive.
    settle(&mut harness);
    let picture = image::open(dir.join("tensor.png")).expect("a PNG was written");
    let raw = image::open(dir.join("tensor.exr")).expect("an EXR was written");
    assert_eq!((picture.width(), picture.height()), (256, 192));
    assert_eq!((raw.width(), raw.height()), (256, 192));
    // The picture is the tensor view (hue and LIC in [0, 1]); the raw file holds the tensor
    // itself, whose components are not colours.
    let raw = raw.to_rgba32f();
    let picture = picture.to_rgba32f();
    assert!(raw.pixels().zip(picture.pixels()).any(|(r, p)| r != p));
}

/// Snapshots of the main views. Text rendering differs by a few pixels between runs of the
/// rasteriser: allow that.
fn snapshot(harness: &mut Harness<'_, EditorApp>, name: &str) {
    harness.snapshot_options(
        name,
        &egui_kittest::SnapshotOptions::new().max_failed_pixels(400),
    );
}

/// The editor in a state that is the same on every machine: no timings, no paths in the log.
fn reproducible(harness: &mut Harness<'_, EditorApp>) {
    let app = harness.state_mut();
    app.show_timings = false;
    app.log.clear();
}

#[test]
fn snapshot_of_the_flow_warp_graph_open_in_the_editor() {
    // The README's screenshot: the graph as shipped, on the bundled photograph (600x400).
    let mut harness = harness_with(
        project_paths(),
        Some(checkout().join("graphs/flow_warp.ron")),
    );
    settle(&mut harness);
    assert!(!harness.state().doc.is_modified());
    reproducible(&mut harness);
    harness.state_mut().select(Some("warp"));
    settle(&mut harness);
    snapshot(&mut harness, "flow_warp_editor");
}

#[test]
fn snapshot_of_a_tensor_previewed_as_orientation_hue_and_lic() {
    let mut harness = flow_warp();
    reproducible(&mut harness);
    harness
        .state_mut()
        .set_preview(Some("structure_tensor.output".parse().unwrap()));
    harness.state_mut().select(Some("structure_tensor"));
    settle(&mut harness);
    snapshot(&mut harness, "tensor_preview");
}

#[test]
fn snapshot_of_the_library_searched_with_a_kind_described() {
    let mut harness = flow_warp();
    reproducible(&mut harness);
    let search = harness.get_by_role_and_label(accesskit::Role::TextInput, "Nodes");
    search.focus();
    search.type_text("blur");
    settle(&mut harness);
    harness.get_by_label("gaussian_blur").hover();
    settle(&mut harness);
    assert!(
        harness.query_all_by_label_contains("sigma").count() > 0,
        "the kind's parameters are described"
    );
    snapshot(&mut harness, "library_search");
}

/// A file dropped on the window, as the windowing layer hands it over.
#[derive(Debug)]
struct Dropped(PathBuf);

impl egui::DroppedFile for Dropped {
    fn path(&self) -> &Path {
        &self.0
    }

    fn bytes(&self) -> Result<Vec<u8>, String> {
        std::fs::read(&self.0).map_err(|e| e.to_string())
    }
}

fn drop_file(harness: &mut Harness<'_, EditorApp>, path: &Path) {
    harness
        .input_mut()
        .dropped_files
        .push(std::sync::Arc::new(Dropped(path.to_path_buf())));
    settle(harness);
}

#[test]
fn a_dropped_graph_asks_before_losing_unsaved_changes_and_a_dropped_mask_binds_the_mask() {
    let mut harness = flow_warp();
    assert!(
        harness.state().doc.title().contains("(modified)"),
        "binding the small image is an unsaved change: {}",
        harness.state().doc.title()
    );
    let mask = checkout().join("samples/coffee_mask.png");
    drop_file(&mut harness, &mask);
    let graph = &harness.state().doc.graph;
    let mask_node = graph.input("mask").unwrap().node.clone();
    assert_eq!(
        graph.node(&mask_node).unwrap().params.get("path"),
        Some(&warpgraph_graph::Literal::Str(mask.display().to_string())),
        "a file named like an input binds to it"
    );

    drop_file(&mut harness, &checkout().join("graphs/blur.ron"));
    harness.get_by_label("The graph has unsaved changes.");
    harness.get_by_label("Cancel").click();
    settle(&mut harness);
    assert!(
        harness
            .query_by_label("The graph has unsaved changes.")
            .is_none()
    );
    assert!(
        harness
            .state()
            .doc
            .path
            .as_ref()
            .unwrap()
            .ends_with("flow_warp.ron")
    );

    drop_file(&mut harness, &checkout().join("graphs/blur.ron"));
    harness.get_by_label("Discard").click();
    settle(&mut harness);
    assert!(
        harness
            .state()
            .doc
            .path
            .as_ref()
            .unwrap()
            .ends_with("blur.ron")
    );
    assert!(!harness.state().doc.title().contains("(modified)"));
}

#[test]
fn opened_and_saved_files_are_remembered_newest_first_across_sessions() {
    let dir = scratch("recent");
    let list = dir.join("recent.txt");
    let blur = checkout().join("graphs/blur.ron");
    let mut harness =
        harness_keeping_recent_in(project_paths(), Some(blur.clone()), Some(list.clone()));
    settle(&mut harness);
    let copy = dir.join("copy.ron");
    harness.state_mut().save_as(&copy);
    harness.state_mut().open(&blur);
    let expected = vec![blur.canonicalize().unwrap(), copy.canonicalize().unwrap()];
    assert_eq!(harness.state().recent_files(), expected);

    // A new session reads the same list.
    let next = harness_keeping_recent_in(project_paths(), None, Some(list));
    assert_eq!(next.state().recent_files(), expected);
}

#[test]
fn closing_the_window_with_unsaved_changes_asks_first() {
    let mut harness = flow_warp();
    assert!(harness.state().doc.is_modified());
    harness
        .input_mut()
        .viewports
        .entry(egui::ViewportId::ROOT)
        .or_default()
        .events
        .push(egui::ViewportEvent::Close);
    settle(&mut harness);
    harness.get_by_label("The graph has unsaved changes.");
    harness.get_by_label("Cancel").click();
    settle(&mut harness);
    assert!(
        harness
            .query_by_label("The graph has unsaved changes.")
            .is_none()
    );
    assert!(harness.state().doc.is_modified(), "nothing was lost");
}

#[test]
fn dragging_a_frame_by_its_label_moves_its_nodes_together_in_one_undo_step() {
    let mut harness = flow_warp();
    harness.state_mut().fit_whole_graph();
    settle(&mut harness);
    harness.state_mut().doc.end_coalescing();
    let before = harness.state().doc.graph.clone();
    let frame = before
        .frames
        .iter()
        .position(|f| f.label.starts_with("Stages 7-8"))
        .expect("the shipped graph frames the warp stages");
    let start = harness
        .state()
        .frame_label_position(frame)
        .expect("the frame is drawn");
    let points: Vec<egui::Pos2> = (0..=5)
        .map(|i| start + egui::vec2(12.0, 8.0) * i as f32)
        .collect();
    stroke(&mut harness, &points);

    let after = &harness.state().doc.graph;
    let members = &before.frames[frame].nodes;
    let shift = |id: &str| {
        let (a, b) = (
            before.node(id).unwrap().position,
            after.node(id).unwrap().position,
        );
        (b.0 - a.0, b.1 - a.1)
    };
    let (dx, dy) = shift(&members[0]);
    assert!(dx > 20.0 && dy > 10.0, "the frame moved by ({dx}, {dy})");
    for id in members {
        let (x, y) = shift(id);
        assert!(
            (x - dx).abs() < 0.01 && (y - dy).abs() < 0.01,
            "{id} moved with the frame"
        );
    }
    for node in before.nodes.iter().filter(|n| !members.contains(&n.id)) {
        assert_eq!(shift(&node.id), (0.0, 0.0), "{} stayed", node.id);
    }
    harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    settle(&mut harness);
    assert_eq!(harness.state().doc.graph, before);
}

#[test]
fn every_shipped_graph_opens_and_previews_without_an_error() {
    let mut graphs: Vec<PathBuf> = std::fs::read_dir(checkout().join("graphs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .collect();
    graphs.sort();
    assert!(graphs.len() >= 7);
    let mut harness = harness_with(project_paths(), None);
    for graph in graphs {
        harness.state_mut().log.clear();
        harness.state_mut().open(&graph);
        settle(&mut harness);
        let app = harness.state();
        let errors: Vec<&str> = app
            .log
            .iter()
            .filter(|l| l.level != warpgraph_editor::app::LogLevel::Info)
            .map(|l| l.text.as_str())
            .collect();
        assert!(errors.is_empty(), "{}: {errors:?}", graph.display());
        assert!(
            app.shown_texture_id().is_some(),
            "{}: its first output is shown",
            graph.display()
        );
    }
}

#[test]
fn a_standard_graph_named_on_the_command_line_opens_as_an_untitled_copy_on_its_samples() {
    let harness = harness_with(project_paths(), Some(PathBuf::from("flow_warp")));
    let app = harness.state();
    assert_eq!(
        app.doc.path, None,
        "saving must ask where, never the shipped file"
    );
    assert!(!app.doc.is_modified());
    let path_of = |node: &str| {
        app.doc
            .graph
            .node(node)
            .unwrap()
            .params
            .get("path")
            .cloned()
    };
    assert_eq!(
        path_of("image"),
        Some(warpgraph_graph::Literal::Str(
            "builtin:samples/coffee.png".into()
        ))
    );
    assert_eq!(
        path_of("mask"),
        Some(warpgraph_graph::Literal::Str(
            "builtin:samples/coffee_mask.png".into()
        ))
    );
    assert!(app.shown_texture_id().is_some(), "the result is on the GPU");
    assert!(
        app.log
            .iter()
            .all(|l| l.level != warpgraph_editor::app::LogLevel::Error),
        "{:?}",
        app.log
    );
}

/// A node kind that keeps the GPU busy for a while on a software renderer: `rounds` of
/// arithmetic per texel.
fn slow_kind(dir: &Path) {
    std::fs::write(
        dir.join("slow.ron"),
        r#"(name: "slow", category: "Test", inputs: [(name: "input", type: Color)],
            outputs: [(name: "output", type: Color, size: Like("input"))],
            params: [(name: "rounds", value: Int(default: 3000, min: 1, max: 100000))],
            passes: [(shader: "slow.wgsl")])"#,
    )
    .unwrap();
    std::fs::write(
        dir.join("slow.wgsl"),
        "struct Params { rounds: u32 }\n\
         @group(0) @binding(0) var<uniform> params: Params;\n\
         @group(0) @binding(1) var input: texture_2d<f32>;\n\
         @group(0) @binding(2) var output: texture_storage_2d<rgba32float, write>;\n\
         @compute @workgroup_size(8, 8)\n\
         fn main(@builtin(global_invocation_id) id: vec3<u32>) {\n\
             let s = textureDimensions(output);\n\
             if id.x >= s.x || id.y >= s.y { return; }\n\
             var v = textureLoad(input, vec2<i32>(id.xy), 0);\n\
             for (var i = 0u; i < params.rounds; i = i + 1u) { v = fract(v * 1.0001 + vec4<f32>(1e-7)); }\n\
             textureStore(output, vec2<i32>(id.xy), v);\n\
         }\n",
    )
    .unwrap();
}

/// A graph of `n` slow nodes in a chain on the small synthetic rendering.
fn slow_chain(dir: &Path, n: usize) -> PathBuf {
    let mut nodes = format!(
        r#"(id: "photo", kind: "image_input", params: {{"path": "{}"}})"#,
        checkout().join("samples/synthetic/rendered.png").display()
    );
    let mut edges = String::new();
    let mut previous = "photo.image".to_string();
    for i in 0..n {
        nodes += &format!(
            r#", (id: "s{i}", kind: "slow", position: ({}.0, 0.0))"#,
            200 * (i + 1)
        );
        edges += &format!(r#"(from: "{previous}", to: "s{i}.input"), "#);
        previous = format!("s{i}.output");
    }
    let path = dir.join("slow.ron");
    std::fs::write(
        &path,
        format!(
            "(version: 1, nodes: [{nodes}], edges: [{edges}], outputs: [(name: \"out\", port: \"{previous}\")])"
        ),
    )
    .unwrap();
    path
}

#[test]
fn the_window_keeps_drawing_while_an_evaluation_runs_and_esc_cancels_it_keeping_finished_nodes() {
    let dir = scratch("slow");
    let nodes = dir.join("nodes");
    std::fs::create_dir_all(&nodes).unwrap();
    slow_kind(&nodes);
    let graph = slow_chain(&dir, 24);
    let mut paths = project_paths();
    paths.node_dirs.push(nodes);
    let mut harness = harness_with(paths, Some(graph));
    // Frames while the thread works: each one is drawn at once, and the progress moves.
    let mut frames_while_running = 0;
    let mut seen_done = Vec::new();
    for _ in 0..400 {
        harness.step();
        match harness.state().running() {
            Some(running) => {
                frames_while_running += 1;
                seen_done.push(running.done);
                // The status names the node the GPU works on: `photo` and `s0` went in one
                // submission, so while `s{i}` runs (i >= 1), i + 1 nodes are done.
                if running.done >= 2 {
                    assert_eq!(running.current, format!("s{}", running.done - 1));
                    break;
                }
            }
            None if harness.state().is_evaluating() => {}
            None => break,
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    if harness.state().running().is_none() {
        eprintln!("the evaluation ended before it could be cancelled (a fast GPU): skipped");
        return;
    }
    assert!(frames_while_running >= 2, "{frames_while_running} frames");
    assert!(seen_done.windows(2).all(|w| w[0] <= w[1]), "{seen_done:?}");
    // Esc cancels at the next node boundary; the log says how far it went.
    harness.key_press(egui::Key::Escape);
    settle(&mut harness);
    let log: Vec<String> = harness.state().log.iter().map(|l| l.text.clone()).collect();
    let cancelled = log
        .iter()
        .find(|l| l.starts_with("evaluation cancelled after"))
        .unwrap_or_else(|| panic!("{log:?}"));
    let completed: usize = cancelled
        .trim_start_matches("evaluation cancelled after ")
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!((2..25).contains(&completed), "{cancelled}");
    // Asked again, it resumes: the nodes that finished do not run again.
    harness
        .state_mut()
        .set_preview(Some("s23.output".parse().unwrap()));
    settle(&mut harness);
    let ran = harness.state().last_ran.clone();
    assert!(!ran.contains(&"s0".to_string()), "{ran:?}");
    assert!(ran.contains(&"s23".to_string()), "{ran:?}");
    assert_eq!(ran.len(), 25 - completed, "{ran:?} after {cancelled}");
}

#[test]
fn values_set_faster_than_they_evaluate_end_on_the_last_one() {
    let mut harness = flow_warp();
    let reference = {
        let mut other = flow_warp();
        set_slider(&mut other, "alpha", 0.9);
        other.render().expect("renders")
    };
    // Five values in five frames, without waiting: only the newest counts.
    for value in [-1.5, -0.5, 0.3, 0.6, 0.9] {
        request_slider_value(&mut harness, "alpha", value);
        harness.step();
    }
    settle(&mut harness);
    assert_eq!(
        harness
            .state()
            .param_literal(&ParamRef::new("warp", "alpha")),
        Some(&warpgraph_graph::Literal::Float(0.9))
    );
    let shown = harness.render().expect("renders");
    let preview = harness.state().preview_image_rect().expect("previewed");
    assert_eq!(
        differing_pixels(&shown, &reference, preview),
        0,
        "the preview is the last value's"
    );
}

#[test]
fn save_as_to_another_folder_rewrites_relative_inputs_and_reopens_to_the_same_picture() {
    let dir = scratch("save_as");
    let (a, b) = (dir.join("a"), dir.join("b/deeper"));
    std::fs::create_dir_all(&a).unwrap();
    std::fs::create_dir_all(&b).unwrap();
    std::fs::copy(
        checkout().join("samples/synthetic/rendered.png"),
        a.join("photo.png"),
    )
    .unwrap();
    let text = std::fs::read_to_string(checkout().join("graphs/flow_warp.ron"))
        .unwrap()
        .replace("../samples/coffee.png", "photo.png")
        .replace("../samples/coffee_mask.png", "");
    std::fs::write(a.join("graph.ron"), text).unwrap();
    let mut harness = harness_with(project_paths(), Some(a.join("graph.ron")));
    settle(&mut harness);
    let before = harness.render().expect("renders");
    let copy = b.join("copy.ron");
    harness.state_mut().save_as(&copy);
    settle(&mut harness);
    let saved = Graph::load(&copy).unwrap();
    let image = saved.input("image").unwrap().node.clone();
    let written = saved.node(&image).unwrap().params["path"].to_string();
    assert!(
        written.contains("../../a/photo.png"),
        "the saved path names the same file from the new folder: {written}"
    );
    // A fresh session on the copy shows the same picture.
    let mut reopened = harness_with(project_paths(), Some(copy));
    settle(&mut reopened);
    assert!(
        reopened
            .state()
            .log
            .iter()
            .all(|l| l.level != warpgraph_editor::app::LogLevel::Error),
        "{:?}",
        reopened.state().log
    );
    let after = reopened.render().expect("renders");
    let preview = reopened.state().preview_image_rect().expect("previewed");
    assert_eq!(differing_pixels(&before, &after, preview), 0);
}

#[test]
fn arranging_lays_the_graph_out_without_overlaps_in_one_undo_step() {
    let mut harness = flow_warp();
    let before = harness.state().doc.graph.clone();
    harness.state_mut().arrange();
    settle(&mut harness);
    let rects = harness.state().node_rects();
    let overlaps = warpgraph_editor::layout::overlaps(rects);
    let positions: Vec<_> = overlaps
        .iter()
        .flat_map(|(a, b)| [a, b])
        .map(|id| {
            (
                id,
                rects[id],
                harness.state().doc.graph.node(id).unwrap().position,
            )
        })
        .collect();
    assert!(overlaps.is_empty(), "{overlaps:?} {positions:?}");
    assert_ne!(harness.state().doc.graph, before);
    // Left to right: every edge goes from a node left of the one it feeds.
    let g = &harness.state().doc.graph;
    for e in &g.edges {
        let (from, to) = (g.node(&e.from.node).unwrap(), g.node(&e.to.node).unwrap());
        assert!(from.position.0 < to.position.0, "{} -> {}", e.from, e.to);
    }
    harness.state_mut().undo();
    settle(&mut harness);
    assert_eq!(harness.state().doc.graph, before);
}

#[test]
fn the_shipped_flow_warp_graph_is_drawn_without_overlapping_nodes_at_a_readable_zoom() {
    let mut harness = harness_with(
        project_paths(),
        Some(checkout().join("graphs/flow_warp.ron")),
    );
    settle(&mut harness);
    let overlaps = warpgraph_editor::layout::overlaps(harness.state().node_rects());
    assert!(overlaps.is_empty(), "{overlaps:?}");
    let zoom = harness.state().graph_zoom();
    assert!(
        zoom >= warpgraph_editor::graph_view::READABLE_ZOOM,
        "fit zoom {zoom}"
    );
}

#[test]
fn a_node_kind_written_into_the_library_folder_appears_without_touching_the_window() {
    let dir = scratch("new_kind");
    let mut paths = project_paths();
    paths.node_dirs.push(dir.clone());
    let mut harness = harness_with(paths, None);
    settle(&mut harness);
    assert!(harness.state().library().kind("my_invert").is_none());
    std::fs::write(dir.join("my_invert.wgsl"), INVERT_WGSL).unwrap();
    std::fs::write(dir.join("my_invert.ron"), INVERT_RON).unwrap();
    wait_for_the_watch(&mut harness);
    assert!(harness.state().library().kind("my_invert").is_some());
}

#[test]
fn gpu_memory_returns_to_its_level_after_a_large_image_is_replaced() {
    let mut harness = flow_warp();
    let held = |h: &Harness<'_, EditorApp>| {
        h.state()
            .gpu_memory
            .expect("an evaluation reported its memory")
            .pool
            .allocated_bytes
    };
    let small = held(&harness);
    let dir = scratch("large");
    let large = dir.join("large.png");
    image::open(checkout().join("samples/synthetic/rendered.png"))
        .unwrap()
        .resize_exact(768, 576, image::imageops::FilterType::Triangle)
        .save(&large)
        .unwrap();
    harness.state_mut().bind_input("image", &large);
    settle(&mut harness);
    let with_large = held(&harness);
    assert!(
        with_large > 4 * small,
        "{with_large} bytes for 9x the pixels, {small} before"
    );
    harness
        .state_mut()
        .bind_input("image", &checkout().join("samples/synthetic/rendered.png"));
    settle(&mut harness);
    let back = held(&harness);
    assert!(
        back as f64 <= small as f64 * 1.05,
        "{back} bytes after going back, {small} before, {with_large} with the large image"
    );
}

#[test]
fn a_node_dropped_on_a_wire_is_inserted_into_it_in_one_undo_step() {
    let mut harness = flow_warp();
    let id = harness
        .state_mut()
        .add_kind_at("gaussian_blur", egui::pos2(0.0, -600.0))
        .expect("added");
    harness.state_mut().doc.end_coalescing();
    harness.state_mut().fit_whole_graph();
    settle(&mut harness);
    let before = harness.state().doc.graph.clone();
    let (from, to): (PortRef, PortRef) = (
        "image.image".parse().unwrap(),
        "compose.image".parse().unwrap(),
    );
    let a = harness.state().pin_position(&from, false).expect("drawn");
    let b = harness.state().pin_position(&to, true).expect("drawn");
    let middle = a + (b - a) / 2.0;
    let rect = harness.state().node_rects()[&id];
    let header = harness.state().graph_to_screen(rect.left_top()) + egui::vec2(12.0, 8.0);
    let centre = harness.state().graph_to_screen(rect.center());
    let target = header + (middle - centre);
    let points: Vec<egui::Pos2> = (0..=8)
        .map(|i| header + (target - header) * (i as f32 / 8.0))
        .collect();
    stroke(&mut harness, &points);
    let after = harness.state().doc.graph.clone();
    let into = after
        .edge_into(&PortRef::new(&id, "input"))
        .map(|e| e.from.clone())
        .unwrap_or_else(|| {
            panic!(
                "the dropped node takes the wire's source: moved from {:?} to {:?} (rect now {:?}), wire middle at {:?} on screen",
                before.node(&id).unwrap().position,
                after.node(&id).unwrap().position,
                harness.state().node_rects().get(&id),
                middle
            )
        });
    let out = PortRef::new(&id, "output");
    let fed: Vec<&PortRef> = after
        .edges
        .iter()
        .filter(|e| e.from == out)
        .map(|e| &e.to)
        .collect();
    assert_eq!(fed.len(), 1, "{fed:?}");
    assert!(
        before
            .edges
            .iter()
            .any(|e| e.from == into && &e.to == fed[0]),
        "it replaced a wire that was there: {into} -> {}",
        fed[0]
    );
    assert_eq!(after.edges.len(), before.edges.len() + 1);
    harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    settle(&mut harness);
    assert_eq!(harness.state().doc.graph, before, "one undo step");
}

#[test]
fn alt_clicking_an_input_pin_detaches_its_wire() {
    let mut harness = flow_warp();
    harness.state_mut().fit_whole_graph();
    settle(&mut harness);
    let before = harness.state().doc.graph.clone();
    let mask: PortRef = "compose.mask".parse().unwrap();
    let pin = harness.state().pin_position(&mask, true).expect("drawn");
    harness.hover_at(pin);
    harness.step();
    for pressed in [true, false] {
        harness.event_modifiers(
            egui::Event::PointerButton {
                pos: pin,
                button: egui::PointerButton::Primary,
                pressed,
                modifiers: egui::Modifiers::ALT,
            },
            egui::Modifiers::ALT,
        );
        harness.step();
    }
    settle(&mut harness);
    assert!(harness.state().doc.graph.edge_into(&mask).is_none());
    harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    settle(&mut harness);
    assert_eq!(harness.state().doc.graph, before);
}

/// The previewed port's values, exported as raw floats and read back.
fn preview_values(harness: &mut Harness<'_, EditorApp>, name: &str) -> Vec<f32> {
    let file = scratch("group_values").join(format!("{name}.exr"));
    harness.state_mut().export_preview(&file);
    settle(harness);
    image::open(&file)
        .expect("the preview was exported")
        .to_rgba32f()
        .into_raw()
}

/// The flow-warp graph's analysis stages collapsed into a group node: the same picture, a
/// value edited inside the group reaches the file's graph and the preview, and ungrouping
/// gives the graph back.
#[test]
fn grouping_stages_keeps_the_picture_edits_inside_count_and_ungrouping_restores_the_graph() {
    let mut harness = flow_warp();
    let original = harness.state().doc.graph.clone();
    let before = preview_values(&mut harness, "before");
    let stages: Vec<String> = [
        "gradients",
        "scale_selection",
        "structure_tensor",
        "coherence",
        "max_eigenvalue",
    ]
    .map(String::from)
    .to_vec();
    harness.state_mut().group_selection(stages.clone());
    settle(&mut harness);
    let app = harness.state();
    let node = app
        .selected_node()
        .expect("the group node is selected")
        .to_string();
    let kind = app.doc.graph.node(&node).unwrap().kind.clone();
    assert!(app.doc.graph.groups.contains_key(&kind));
    assert!(stages.iter().all(|s| app.doc.graph.node(s).is_none()));
    assert!(
        app.log
            .iter()
            .all(|l| l.level != warpgraph_editor::app::LogLevel::Error),
        "{:?}",
        app.log
    );
    assert!(
        preview_values(&mut harness, "grouped") == before,
        "the group computes what its nodes did"
    );

    // Inside the group, its nodes are edited as any graph's.
    harness.state_mut().enter_group();
    harness.run();
    assert_eq!(
        harness.state().doc.scope().next(),
        Some((kind.as_str(), node.as_str()))
    );
    assert!(harness.state().doc.graph.node("coherence").is_some());
    harness.state_mut().doc.end_coalescing();
    harness.state_mut().set_param(
        &ParamRef::new("scale_selection", "s_max"),
        warpgraph_graph::ParamValue::Float(3.0),
    );
    settle(&mut harness);
    assert!(
        preview_values(&mut harness, "edited") != before,
        "the edit inside the group reaches the preview"
    );
    harness.state_mut().leave_group();
    harness.run();
    let app = harness.state();
    assert!(app.doc.scope().next().is_none());
    assert_eq!(
        app.doc.graph.groups[&kind]
            .node("scale_selection")
            .unwrap()
            .params["s_max"],
        warpgraph_graph::Literal::Float(3.0)
    );

    // Undo the edit, ungroup: the graph as it was, node for node and wire for wire.
    harness.state_mut().undo();
    harness.state_mut().leave_group();
    harness.state_mut().select(Some(&node));
    harness.state_mut().ungroup_selected();
    settle(&mut harness);
    let graph = &harness.state().doc.graph;
    assert!(graph.groups.is_empty());
    let mut nodes: Vec<String> = graph
        .nodes
        .iter()
        .map(|n| format!("{} {} {:?}", n.id, n.kind, n.params))
        .collect();
    let mut expected: Vec<String> = original
        .nodes
        .iter()
        .map(|n| format!("{} {} {:?}", n.id, n.kind, n.params))
        .collect();
    nodes.sort();
    expected.sort();
    assert_eq!(nodes, expected);
    let mut edges: Vec<String> = graph
        .edges
        .iter()
        .map(|e| format!("{} {}", e.from, e.to))
        .collect();
    let mut expected: Vec<String> = original
        .edges
        .iter()
        .map(|e| format!("{} {}", e.from, e.to))
        .collect();
    edges.sort();
    expected.sort();
    assert_eq!(edges, expected);
    assert!(preview_values(&mut harness, "ungrouped") == before);
}

/// A graph file that defines a group opens with the group node known, previewing its output.
#[test]
fn a_graph_file_with_a_group_opens_with_its_group_node_working() {
    let dir = scratch("group_file");
    let photo = checkout().join("samples/synthetic/rendered.png");
    std::fs::write(
        dir.join("grouped.ron"),
        format!(
            r#"(version: 1,
            nodes: [
                (id: "photo", kind: "image_input", params: {{"path": "{}"}}),
                (id: "soft", kind: "soften", position: (330.0, 0.0), params: {{"sigma": 3.0}}),
            ],
            edges: [(from: "photo.image", to: "soft.image")],
            outputs: [(name: "soft", port: "soft.blurred")],
            groups: {{"soften": (version: 1,
                nodes: [(id: "in", kind: "image_input"), (id: "one", kind: "gaussian_blur")],
                edges: [(from: "in.image", to: "one.input")],
                inputs: [(name: "image", node: "in")],
                outputs: [(name: "blurred", port: "one.output")],
                parameters: [(name: "sigma", targets: ["one.sigma"])])}})"#,
            photo.display()
        ),
    )
    .unwrap();
    let mut harness = harness_with(project_paths(), Some(dir.join("grouped.ron")));
    settle(&mut harness);
    let app = harness.state();
    assert_eq!(
        app.preview_port().map(|p| p.to_string()).as_deref(),
        Some("soft.blurred")
    );
    assert!(
        app.shown_texture_id().is_some(),
        "the group's output is shown"
    );
    assert!(
        app.status_of("soft").is_none_or(|s| s.errors.is_empty()),
        "{:?}",
        app.status_of("soft").map(|s| &s.errors)
    );
    assert!(
        app.catalog()
            .get("soften")
            .is_some_and(|k| k.group.is_some())
    );
    assert!(
        app.shown_status("soft").is_some_and(|s| s.ran),
        "the group node shows that the nodes inside ran"
    );
    assert!(
        app.log
            .iter()
            .all(|l| l.level != warpgraph_editor::app::LogLevel::Error),
        "{:?}",
        app.log
    );
}

/// The standard sRGB curves, written here from the specification (IEC 61966-2-1).
fn srgb_to_linear(v: f32) -> f32 {
    if v <= 0.04045 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

fn linear_to_srgb(v: f32) -> f32 {
    let v = v.clamp(0.0, 1.0);
    if v <= 0.0031308 {
        v * 12.92
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

/// Asserts that a picture level `shown` is `f` (in linear light) of the level `full`. Levels
/// hold 8 bits: `full` says a value to within half a level, and the expected level is what
/// those bounds give, give or take one.
fn shown_as(shown: u8, full: u8, f: &dyn Fn(f32) -> f32, what: &str) {
    let level = |c: f32| f(srgb_to_linear((c / 255.0).clamp(0.0, 1.0)));
    let a = (linear_to_srgb(level(full as f32 - 0.5)) * 255.0).round();
    let b = (linear_to_srgb(level(full as f32 + 0.5)) * 255.0).round();
    let (lo, hi) = (a.min(b) - 1.0, a.max(b) + 1.0);
    assert!(
        (lo..=hi).contains(&(shown as f32)),
        "{what}: shown {shown}, expected {lo}..{hi} from {full}"
    );
}

/// The preview picture's levels (as converted for the screen, before egui draws it) at
/// relative positions of the image.
fn preview_samples(harness: &mut Harness<'_, EditorApp>, at: &[(f32, f32)]) -> Vec<[u8; 3]> {
    let (w, h, pixels) = harness
        .state()
        .displayed_pixels()
        .expect("a picture is shown");
    at.iter()
        .map(|&(u, v)| {
            let (x, y) = ((u * w as f32) as usize, (v * h as f32) as usize);
            let i = (y * w as usize + x) * 4;
            [pixels[i], pixels[i + 1], pixels[i + 2]]
        })
        .collect()
}

const SAMPLES: [(f32, f32); 6] = [
    (0.3, 0.3),
    (0.5, 0.5),
    (0.7, 0.4),
    (0.45, 0.7),
    (0.6, 0.62),
    (0.35, 0.55),
];

/// Channel, exposure and range change the picture as their definitions say, checked against
/// the RGB picture through the sRGB curves.
#[test]
fn the_preview_shows_a_channel_an_exposure_and_a_range_as_defined() {
    use warpgraph_editor::display::{Channel, Inspect};
    let mut harness = flow_warp();
    let rgb = preview_samples(&mut harness, &SAMPLES);
    let lin = |c: u8| srgb_to_linear(c as f32 / 255.0);

    for (channel, index) in [(Channel::Red, 0), (Channel::Green, 1), (Channel::Blue, 2)] {
        harness.state_mut().set_inspect(Inspect {
            channel,
            ..Inspect::default()
        });
        settle(&mut harness);
        for (shown, full) in preview_samples(&mut harness, &SAMPLES).iter().zip(&rgb) {
            assert!(
                shown[0] == shown[1] && shown[1] == shown[2],
                "{channel:?} is grey: {shown:?}"
            );
            shown_as(shown[0], full[index], &|v| v, &format!("{channel:?}"));
        }
    }
    harness.state_mut().set_inspect(Inspect {
        channel: Channel::Luminance,
        ..Inspect::default()
    });
    settle(&mut harness);
    for (shown, full) in preview_samples(&mut harness, &SAMPLES).iter().zip(&rgb) {
        let y = 0.2126 * lin(full[0]) + 0.7152 * lin(full[1]) + 0.0722 * lin(full[2]);
        let got = srgb_to_linear(shown[0] as f32 / 255.0);
        assert!(
            (got - y).abs() <= 0.02 * y.max(0.05),
            "luminance: {got} for {y}"
        );
    }
    harness.state_mut().set_inspect(Inspect {
        exposure: 1.0,
        ..Inspect::default()
    });
    settle(&mut harness);
    for (shown, full) in preview_samples(&mut harness, &SAMPLES).iter().zip(&rgb) {
        for c in 0..3 {
            shown_as(shown[c], full[c], &|v| 2.0 * v, "one stop up");
        }
    }
    harness.state_mut().set_inspect(Inspect {
        low: 0.1,
        high: 0.4,
        ..Inspect::default()
    });
    settle(&mut harness);
    for (shown, full) in preview_samples(&mut harness, &SAMPLES).iter().zip(&rgb) {
        for c in 0..3 {
            shown_as(shown[c], full[c], &|v| (v - 0.1) / 0.3, "range 0.1..0.4");
        }
    }
}

#[test]
fn dragging_the_wipe_handle_moves_the_before_after_line() {
    let mut harness = flow_warp();
    harness.state_mut().set_split(Some(0.5));
    settle(&mut harness);
    let handle = harness
        .state()
        .wipe_handle_position()
        .expect("a handle is drawn");
    let rect = harness.state().preview_image_rect().unwrap();
    let to = egui::pos2(rect.min.x + 0.8 * rect.width(), handle.y);
    harness.hover_at(handle);
    harness.step();
    harness.drag_at(handle);
    harness.step();
    for k in 1..=4 {
        harness.hover_at(handle + (to - handle) * (k as f32 / 4.0));
        harness.step();
    }
    harness.drop_at(to);
    settle(&mut harness);
    let split = harness.state().split().expect("still split");
    assert!((split - 0.8).abs() < 0.02, "split {split}");
    // Left of the line is the input, right of it the result: they differ.
    let samples = preview_samples(&mut harness, &[(0.4, 0.5), (0.9, 0.5)]);
    let mut unsplit = flow_warp();
    let whole = preview_samples(&mut unsplit, &[(0.4, 0.5), (0.9, 0.5)]);
    assert_eq!(samples[1], whole[1], "right of the line: the result");
    assert_ne!(samples[0], whole[0], "left of the line: the input");
}

/// A scalar preview has a colour bar whose ends are the field's minimum and maximum.
#[test]
fn a_scalar_preview_has_a_colour_bar_spanning_the_fields_range() {
    let mut harness = flow_warp();
    harness
        .state_mut()
        .set_preview(Some("scale_selection.scale".parse().unwrap()));
    settle(&mut harness);
    let mut range = None;
    for _ in 0..20 {
        range = harness.state_mut().colour_bar_range();
        if range.is_some() {
            break;
        }
        settle(&mut harness);
    }
    let (lo, hi) = range.expect("the values arrived");
    let file = scratch("colour_bar").join("scale.exr");
    harness.state_mut().export_preview(&file);
    settle(&mut harness);
    let values = image::open(&file).unwrap().to_rgba32f();
    let (mut min, mut max) = (f32::INFINITY, f32::NEG_INFINITY);
    for p in values.pixels() {
        min = min.min(p[0]);
        max = max.max(p[0]);
    }
    assert!(min < max, "a field with some range: {min}..{max}");
    assert_eq!((lo, hi), (min, max));
    harness.get_by_label("map: field's range").click();
    settle(&mut harness);
    assert_eq!(
        harness.state_mut().colour_bar_range(),
        Some((min, max)),
        "set from the field"
    );
}

/// While a mask is painted it is laid over the picture in red, unless turned off.
#[test]
fn the_mask_being_painted_is_laid_over_the_preview() {
    let mut harness = flow_warp();
    harness.state_mut().select(Some("mask"));
    settle(&mut harness);
    harness.get_by_label("Paint on the preview").click();
    settle(&mut harness);
    harness.get_by_label("erase").click();
    settle(&mut harness);
    // An erasing stroke across the middle: the map (1 where untouched) exists from then on.
    let rect = harness.state().preview_image_rect().expect("shown");
    let points: Vec<egui::Pos2> = (0..=8)
        .map(|i| rect.lerp_inside(egui::vec2(0.2 + 0.6 * i as f32 / 8.0, 0.5)))
        .collect();
    stroke(&mut harness, &points);
    let away = [(0.3, 0.2), (0.6, 0.15), (0.45, 0.85), (0.7, 0.8)];
    let on_stroke = [(0.4, 0.5), (0.6, 0.5)];
    let with = preview_samples(&mut harness, &away);
    let with_stroke = preview_samples(&mut harness, &on_stroke);
    harness.get_by_label("show").click();
    settle(&mut harness);
    let without = preview_samples(&mut harness, &away);
    let without_stroke = preview_samples(&mut harness, &on_stroke);
    // Where the map is 1, the picture is 40 % of the way to red in linear light.
    for (a, b) in with.iter().zip(&without) {
        for (c, tint) in [1.0f32, 0.08, 0.08].into_iter().enumerate() {
            shown_as(a[c], b[c], &|v| 0.6 * v + 0.4 * tint, "tinted");
        }
    }
    // Where the stroke erased, the tint is weaker.
    for ((a, b), (c, d)) in with_stroke
        .iter()
        .zip(&without_stroke)
        .zip(with.iter().zip(&without))
    {
        let erased = a[0] as i32 - b[0] as i32;
        let kept = c[0] as i32 - d[0] as i32;
        assert!(erased < kept, "erased tint {erased}, untouched tint {kept}");
    }
}

/// New node kind writes a manifest and shader that load; the code panel shows a shader
/// error saved into it at its line, and the fix clears it.
#[test]
fn a_new_node_kind_is_edited_in_the_code_panel_with_errors_at_their_lines() {
    let mut harness = flow_warp();
    // A folder of its own: tests run side by side, and another one clears `new_kind`.
    let folder = scratch("code_panel_kind");
    harness.state_mut().new_node_kind_in(&folder, "my_tint");
    // A library reload may start an evaluation, whose spinner asks for frames.
    settle(&mut harness);
    let app = harness.state();
    assert!(app.catalog().get("my_tint").is_some(), "{:?}", app.log);
    assert!(folder.join("my_tint.ron").is_file() && folder.join("my_tint.wgsl").is_file());
    let code = app.code.as_ref().expect("the shader is open");
    assert_eq!(code.path, folder.join("my_tint.wgsl"));
    assert!(app.code_errors().is_empty(), "{:?}", app.code_errors());

    // Break the line that mixes, save: the error is at that line.
    let text = code.text.clone();
    let line = text
        .lines()
        .position(|l| l.contains("let inverted"))
        .expect("the template has it") as u32
        + 1;
    harness.state_mut().code.as_mut().unwrap().text = text.replace(
        "let inverted = vec3<f32>(1.0) - c.rgb;",
        "let inverted = vec3<f32>(1.0) - c.nope;",
    );
    harness.state_mut().save_code();
    settle(&mut harness);
    let errors = harness.state().code_errors();
    assert_eq!(errors.len(), 1, "{errors:?}");
    assert_eq!(errors[0].0, line, "{errors:?}");
    assert!(
        harness.state().catalog().get("my_tint").is_some(),
        "the last good version stays"
    );

    harness.state_mut().code.as_mut().unwrap().text = text;
    harness.state_mut().save_code();
    settle(&mut harness);
    assert!(harness.state().code_errors().is_empty());
    // Never over an existing kind's files: refused (by the kind's name, or the files').
    let shader = std::fs::read(folder.join("my_tint.wgsl")).unwrap();
    harness.state_mut().new_node_kind_in(&folder, "my_tint");
    let last = harness
        .state()
        .log
        .last()
        .map(|l| l.text.clone())
        .unwrap_or_default();
    assert!(
        last.contains("already") || last.contains("exists"),
        "{last}"
    );
    assert_eq!(std::fs::read(folder.join("my_tint.wgsl")).unwrap(), shader);
}

/// Thumbnails: a node's first output pictured small under it, on the GPU after each
/// evaluation; a colour one is the preview's picture read at the nearest pixel.
#[test]
fn node_thumbnails_show_their_output_under_the_node() {
    let mut harness = flow_warp();
    let height_before = harness.state().node_rects()["compose"].height();
    harness.state_mut().set_thumbnail("compose", true);
    harness.state_mut().set_thumbnail("scale_selection", true);
    settle(&mut harness);
    assert!(harness.state().has_thumbnail("compose"));
    let (w, h, thumb) = harness
        .state()
        .thumbnail_pixels("compose")
        .expect("a thumbnail");
    assert_eq!((w, h), (160, 120), "256x192 at most 160 wide");
    let (pw, ph, preview) = harness.state().displayed_pixels().expect("the preview");
    assert_eq!((pw, ph), (256, 192));
    for y in 0..h {
        for x in 0..w {
            let (sx, sy) = (
                ((x as f32 + 0.5) / w as f32 * pw as f32) as u32,
                ((y as f32 + 0.5) / h as f32 * ph as f32) as u32,
            );
            let t = ((y * w + x) * 4) as usize;
            let p = ((sy * pw + sx) * 4) as usize;
            assert_eq!(thumb[t..t + 4], preview[p..p + 4], "at ({x}, {y})");
        }
    }
    // A scalar's thumbnail is its colour-mapped view: not one flat colour.
    let (_, _, scale) = harness
        .state()
        .thumbnail_pixels("scale_selection")
        .expect("a scalar thumbnail");
    let first = &scale[0..3];
    assert!(scale.chunks(4).any(|p| &p[0..3] != first));
    // The node grew by the picture.
    harness.run();
    let height_after = harness.state().node_rects()["compose"].height();
    let zoom = harness.state().graph_zoom();
    assert!(
        height_after - height_before >= 0.9 * 120.0 * zoom,
        "{height_before} -> {height_after} at zoom {zoom}"
    );
    harness.state_mut().set_thumbnail("compose", false);
    settle(&mut harness);
    assert!(harness.state().thumbnail_pixels("compose").is_none());
    assert!(
        harness
            .state()
            .thumbnail_pixels("scale_selection")
            .is_some()
    );
}

/// A previewed output of one pixel (a mean, a statistic) is shown as its number.
#[test]
fn a_one_pixel_output_is_previewed_as_its_value() {
    let dir = scratch("one_pixel");
    std::fs::write(
        dir.join("mean.ron"),
        r#"(version: 1,
            nodes: [
                (id: "c", kind: "constant", params: {"width": 1, "height": 1, "color": [0.25, 0.5, 0.75, 1.0]}),
                (id: "l", kind: "luminance", position: (330.0, 0.0)),
            ],
            edges: [(from: "c.output", to: "l.input")],
            outputs: [(name: "luma", port: "l.output")])"#,
    )
    .unwrap();
    let mut harness = harness_with(project_paths(), Some(dir.join("mean.ron")));
    let mut text = None;
    for _ in 0..20 {
        settle(&mut harness);
        text = harness.state_mut().single_value_text();
        if text.is_some() {
            break;
        }
    }
    let text = text.expect("the value arrived");
    // Rec. 709 luminance of (0.25, 0.5, 0.75): 0.2126 * 0.25 + 0.7152 * 0.5 + 0.0722 * 0.75.
    let expected = 0.2126 * 0.25 + 0.7152 * 0.5 + 0.0722 * 0.75;
    assert_eq!(text, format!("output = {expected:.4}"));
    // A larger port is a picture, not a number.
    harness
        .state_mut()
        .set_preview(Some("c.output".parse().unwrap()));
    harness.state_mut().doc.edit(|g| {
        g.node_mut("c")
            .unwrap()
            .params
            .insert("width".into(), warpgraph_graph::Literal::Int(8));
    });
    settle(&mut harness);
    settle(&mut harness);
    assert_eq!(harness.state_mut().single_value_text(), None);
}

/// The preview follows a port into the group made around it, and back out on ungrouping.
#[test]
fn the_preview_follows_its_port_into_a_group_and_out() {
    let mut harness = harness_with(project_paths(), Some(checkout().join("graphs/blur.ron")));
    harness
        .state_mut()
        .set_preview(Some("blur.output".parse().unwrap()));
    settle(&mut harness);
    harness
        .state_mut()
        .group_selection(vec!["blur".to_string()]);
    settle(&mut harness);
    let node = harness.state().selected_node().unwrap().to_string();
    assert_eq!(
        harness.state().preview_port().map(|p| p.to_string()),
        Some(format!("{node}.output"))
    );
    assert!(harness.state().shown_texture_id().is_some());
    harness.state_mut().ungroup_selected();
    settle(&mut harness);
    assert_eq!(
        harness
            .state()
            .preview_port()
            .map(|p| p.to_string())
            .as_deref(),
        Some("blur.output")
    );
}

#[test]
fn a_large_image_is_previewed_first_at_a_reduced_resolution_then_in_full() {
    let mut harness = flow_warp();
    // The default policy leaves the 256x192 rendering alone (it is under a megapixel).
    assert_eq!(harness.state().proxies_shown, 0);
    let full_before = harness.state().displayed_pixels().expect("a picture");
    // A policy under which it is large: above 10000 pixels, a proxy of at most 4000
    // (a quarter a side: 64x48).
    harness.state_mut().proxy = Some(warpgraph_editor::evaluator::ProxyPolicy {
        above_pixels: 10_000,
        target_pixels: 4_000,
    });
    set_slider(&mut harness, "alpha", -0.5);
    settle(&mut harness);
    assert_eq!(
        harness.state().proxies_shown,
        1,
        "one proxy before the full picture"
    );
    let (w, h, after) = harness.state().displayed_pixels().expect("a picture");
    // The full picture replaced it, at the full size, and it shows the change.
    assert_eq!((w, h), (full_before.0, full_before.1));
    assert_ne!(after, full_before.2);
    // Turned off, none.
    let policy = harness.state().proxy;
    harness.state_mut().proxy = None;
    set_slider(&mut harness, "alpha", 0.5);
    settle(&mut harness);
    assert_eq!(harness.state().proxies_shown, 1);
    // Turned on again while only what is shown changes (before/after turned on): the full
    // picture is computed, so no proxy flashes first, though the proxy copy is gone.
    harness.state_mut().proxy = policy;
    harness.state_mut().set_split(Some(0.5));
    settle(&mut harness);
    assert_eq!(harness.state().proxies_shown, 1);
    // The next edit has one again.
    set_slider(&mut harness, "alpha", -0.25);
    settle(&mut harness);
    assert_eq!(harness.state().proxies_shown, 2);
}

/// Turning before/after on adds its split slider without moving the preview's buttons: the
/// checkbox clicked again to turn it off is where it was.
#[test]
fn the_before_after_checkbox_stays_under_the_pointer() {
    let mut harness = flow_warp();
    let checkbox = |h: &Harness<'_, EditorApp>| h.get_by_label("before/after").rect();
    let off = checkbox(&harness);
    harness.get_by_label("before/after").click();
    settle(&mut harness);
    assert!(harness.state().split().is_some(), "turned on");
    let on = checkbox(&harness);
    assert_eq!(on, off, "the checkbox moved");
    harness.get_by_label("before/after").click();
    settle(&mut harness);
    assert!(harness.state().split().is_none(), "turned off");
    assert_eq!(checkbox(&harness), off);
}
