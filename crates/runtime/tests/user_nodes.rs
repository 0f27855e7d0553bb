//! Node kinds added as files, the way a user adds them: a manifest and its WGSL in a folder,
//! no Rust and no rebuild. Covers the pass features (repeat with ping-pong, mip pyramids)
//! and the errors a broken node gets.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use warpgraph_graph::{Graph, PortRef};
use warpgraph_runtime::testing::shared_gpu;
use warpgraph_runtime::{
    Engine, ImageData, LibraryError, LibraryPaths, NodeLibrary, Request, testing::checkout,
};

/// A fresh folder holding the given files.
fn folder(name: &str, files: &[(&str, &str)]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "warpgraph-user-nodes-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    for (file, text) in files {
        std::fs::write(dir.join(file), text).unwrap();
    }
    dir
}

fn library_with(dir: &Path) -> Arc<NodeLibrary> {
    let mut paths = LibraryPaths::project(&checkout());
    paths.add_node_dir(dir.to_path_buf());
    Arc::new(NodeLibrary::load(&paths))
}

const ADD_ONE_RON: &str = r#"(
    name: "add_one",
    category: "Test",
    inputs: [(name: "input", type: Color)],
    outputs: [(name: "output", type: Color, size: Like("input"))],
    params: [(name: "times", value: Int(default: 1, min: 1, max: 16))],
    passes: [(shader: "add_one.wgsl", repeat: Param("times"), ping_pong: ("src", "dst"), bind: {"src": "input", "dst": "output"})],
)"#;

const ADD_ONE_WGSL: &str = r#"// Adds one to every channel; repeated, each iteration reads the previous one's result.
#include "lib/sampling.wgsl"

@group(0) @binding(0) var src: texture_2d<f32>;
@group(0) @binding(1) var dst: texture_storage_2d<rgba32float, write>;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if !inside(id, textureDimensions(dst)) {
        return;
    }
    let p = vec2<i32>(id.xy);
    textureStore(dst, p, textureLoad(src, p, 0) + vec4<f32>(1.0));
}
"#;

const PYRAMID_RON: &str = r#"(
    name: "mean_by_pyramid",
    category: "Test",
    inputs: [(name: "input", type: Color)],
    outputs: [
        (name: "pyramid", type: Color, size: Like("input"), levels: Full),
        (name: "mean", type: Color, size: Fixed(width: Const(1.0), height: Const(1.0))),
    ],
    passes: [
        (shader: "pyramid.wgsl", entry: "copy", bind: {"src": "input", "dst": "pyramid"}),
        (shader: "pyramid.wgsl", entry: "reduce", mip_chain: "pyramid", bind: {"src": "pyramid", "dst": "pyramid"}),
        (shader: "pyramid.wgsl", entry: "top", bind: {"all": "pyramid", "dst_top": "mean"}),
    ],
)"#;

const PYRAMID_WGSL: &str = r#"
struct PassInfo {
    level: u32,
    levels: u32,
}

@group(0) @binding(0) var src: texture_2d<f32>;
@group(0) @binding(1) var dst: texture_storage_2d<rgba32float, write>;
@group(0) @binding(2) var<uniform> pass_info: PassInfo;
@group(0) @binding(3) var all: texture_2d<f32>;
@group(0) @binding(4) var dst_top: texture_storage_2d<rgba32float, write>;

@compute @workgroup_size(8, 8)
fn copy(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(dst);
    if id.x < size.x && id.y < size.y {
        textureStore(dst, vec2<i32>(id.xy), textureLoad(src, vec2<i32>(id.xy), 0));
    }
}

// Level `pass_info.level` from the level below it: the mean of each 2x2 block.
@compute @workgroup_size(8, 8)
fn reduce(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(dst);
    if id.x >= size.x || id.y >= size.y || pass_info.level == 0u {
        return;
    }
    let p = vec2<i32>(id.xy) * 2;
    let s = textureLoad(src, p, 0) + textureLoad(src, p + vec2<i32>(1, 0), 0)
        + textureLoad(src, p + vec2<i32>(0, 1), 0) + textureLoad(src, p + vec2<i32>(1, 1), 0);
    textureStore(dst, vec2<i32>(id.xy), s * 0.25);
}

@compute @workgroup_size(1, 1)
fn top(@builtin(global_invocation_id) id: vec3<u32>) {
    let last = i32(textureNumLevels(all)) - 1;
    textureStore(dst_top, vec2<i32>(0, 0), textureLoad(all, vec2<i32>(0, 0), last));
}
"#;

fn run_single(
    library: Arc<NodeLibrary>,
    kind: &str,
    params: &str,
    output: &str,
    image: ImageData,
) -> ImageData {
    let mut engine = Engine::new(shared_gpu(), library);
    let text = format!(
        r#"(version: 1,
            nodes: [(id: "in", kind: "image_input"), (id: "n", kind: "{kind}", params: {{{params}}})],
            edges: [(from: "in.image", to: "n.input")])"#
    );
    engine.set_graph(
        Graph::from_ron(&text, Path::new("t.ron")).unwrap(),
        Path::new("."),
    );
    engine.set_image("in", image);
    let port: PortRef = format!("n.{output}").parse().unwrap();
    let mut report = engine
        .evaluate(&Request {
            read: vec![port.clone()],
            ..Request::default()
        })
        .unwrap();
    report.images.remove(&port).unwrap()
}

#[test]
fn a_user_node_folder_adds_a_kind_without_rebuilding() {
    let dir = folder(
        "add",
        &[("add_one.ron", ADD_ONE_RON), ("add_one.wgsl", ADD_ONE_WGSL)],
    );
    let library = library_with(&dir);
    assert!(library.errors().is_empty(), "{:?}", library.errors());
    assert!(library.kind("add_one").is_some());
    let image = ImageData::from_fn(13, 7, 4, |x, y| [x as f32, y as f32, 0.5, 0.0]);
    let out = run_single(library, "add_one", "", "output", image.clone());
    for (a, b) in out.pixels.iter().zip(&image.pixels) {
        assert_eq!(*a, b + 1.0);
    }
}

#[test]
fn repeated_ping_pong_passes_chain_their_results_for_odd_and_even_counts() {
    let dir = folder(
        "pingpong",
        &[("add_one.ron", ADD_ONE_RON), ("add_one.wgsl", ADD_ONE_WGSL)],
    );
    let library = library_with(&dir);
    let image = ImageData::from_fn(9, 9, 4, |x, _| [x as f32, 0.0, 0.0, 0.0]);
    for times in 1..=4 {
        let out = run_single(
            library.clone(),
            "add_one",
            &format!("\"times\": {times}"),
            "output",
            image.clone(),
        );
        assert_eq!(out.get(3, 3)[0], 3.0 + times as f32, "times = {times}");
        assert_eq!(out.get(3, 3)[1], times as f32, "times = {times}");
    }
}

#[test]
fn a_mip_chain_pass_builds_every_level_of_a_pyramid() {
    let dir = folder(
        "pyramid",
        &[("pyramid.ron", PYRAMID_RON), ("pyramid.wgsl", PYRAMID_WGSL)],
    );
    let library = library_with(&dir);
    assert!(library.errors().is_empty(), "{:?}", library.errors());
    // 16x16: levels 16, 8, 4, 2, 1; each 2x2 mean is exact, so the top is the mean.
    let image = ImageData::from_fn(16, 16, 4, |x, y| [(x + 16 * y) as f32, 1.0, 0.0, 0.0]);
    let mean = image.pixels.iter().step_by(4).sum::<f32>() / 256.0;
    let out = run_single(library, "mean_by_pyramid", "", "mean", image);
    assert_eq!((out.width, out.height), (1, 1));
    assert!(
        (out.get(0, 0)[0] - mean).abs() < 1e-3,
        "{} vs {mean}",
        out.get(0, 0)[0]
    );
    assert_eq!(out.get(0, 0)[1], 1.0);
}

const GROUP_RON: &str = r#"(
    name: "grouped",
    category: "Test",
    inputs: [(name: "input", type: Color)],
    outputs: [(name: "output", type: Color, size: Like("input"))],
    params: [(name: "rounds", value: Int(default: 1, min: 1, max: 16))],
    temporaries: [(name: "step", type: Color, size: Like("input"))],
    passes: [
        (shader: "grouped.wgsl", entry: "start", bind: {"dst": "output"}),
        (shader: "grouped.wgsl", entry: "add_one", bind: {"src": "output", "dst": "step"}, group: (passes: 2, repeat: Param("rounds"))),
        (shader: "grouped.wgsl", entry: "double", bind: {"src": "step", "dst": "output"}),
    ],
)"#;

const GROUP_WGSL: &str = r#"
struct PassInfo {
    group_iteration: u32,
}

@group(0) @binding(0) var src: texture_2d<f32>;
@group(0) @binding(1) var dst: texture_storage_2d<rgba32float, write>;
@group(0) @binding(2) var<uniform> pass_info: PassInfo;
@group(0) @binding(3) var input: texture_2d<f32>;

@compute @workgroup_size(8, 8)
fn start(@builtin(global_invocation_id) id: vec3<u32>) {
    textureStore(dst, vec2<i32>(id.xy), textureLoad(input, vec2<i32>(id.xy), 0));
}

@compute @workgroup_size(8, 8)
fn add_one(@builtin(global_invocation_id) id: vec3<u32>) {
    textureStore(dst, vec2<i32>(id.xy), textureLoad(src, vec2<i32>(id.xy), 0) + vec4<f32>(1.0, 0.0, 0.0, 0.0));
}

// Doubles red, and records which round of the group this is in green.
@compute @workgroup_size(8, 8)
fn double(@builtin(global_invocation_id) id: vec3<u32>) {
    let v = textureLoad(src, vec2<i32>(id.xy), 0);
    textureStore(dst, vec2<i32>(id.xy), vec4<f32>(2.0 * v.x, f32(pass_info.group_iteration), 0.0, 0.0));
}
"#;

#[test]
fn a_group_of_passes_runs_as_a_block_as_many_times_as_asked() {
    let dir = folder(
        "group",
        &[("grouped.ron", GROUP_RON), ("grouped.wgsl", GROUP_WGSL)],
    );
    let library = library_with(&dir);
    assert!(library.errors().is_empty(), "{:?}", library.errors());
    let image = ImageData::from_fn(8, 8, 4, |_, _| [1.0, 0.0, 0.0, 0.0]);
    for rounds in 1..=4 {
        let out = run_single(
            library.clone(),
            "grouped",
            &format!("\"rounds\": {rounds}"),
            "output",
            image.clone(),
        );
        // x -> 2 (x + 1), `rounds` times over, from 1: 4, 10, 22, 46.
        let expected = (0..rounds).fold(1.0f32, |x, _| 2.0 * (x + 1.0));
        assert_eq!(out.get(5, 2)[0], expected, "rounds = {rounds}");
        assert_eq!(
            out.get(5, 2)[1],
            (rounds - 1) as f32,
            "the last round's number"
        );
    }
}

const DOWN_RON: &str = r#"(
    name: "down_the_pyramid",
    category: "Test",
    inputs: [(name: "input", type: Color)],
    outputs: [(name: "output", type: Color, size: Like("input"))],
    temporaries: [(name: "pyramid", type: Color, size: Like("input"), levels: Full)],
    passes: [
        (shader: "pyramid.wgsl", entry: "copy", bind: {"src": "input", "dst": "pyramid"}),
        (shader: "pyramid.wgsl", entry: "reduce", mip_chain: "pyramid", bind: {"src": "pyramid", "dst": "pyramid"}),
        (shader: "down.wgsl", entry: "down", mip_chain: "pyramid", coarse_to_fine: true, bind: {"coarser": "pyramid", "finer": "pyramid"}),
        (shader: "down.wgsl", entry: "finest", bind: {"all": "pyramid"}),
    ],
)"#;

const DOWN_WGSL: &str = r#"
struct PassInfo {
    level: u32,
}

@group(0) @binding(0) var coarser: texture_2d<f32>;
@group(0) @binding(1) var finer: texture_storage_2d<rgba32float, write>;
@group(0) @binding(2) var<uniform> pass_info: PassInfo;
@group(0) @binding(3) var all: texture_2d<f32>;
@group(0) @binding(4) var output: texture_storage_2d<rgba32float, write>;

// Level l: the value of its parent at level l + 1, plus one; green says which level.
@compute @workgroup_size(8, 8)
fn down(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(finer);
    if id.x < size.x && id.y < size.y {
        let parent = textureLoad(coarser, vec2<i32>(id.xy) / 2, 0);
        textureStore(finer, vec2<i32>(id.xy), vec4<f32>(parent.x + 1.0, f32(pass_info.level), 0.0, 0.0));
    }
}

@compute @workgroup_size(8, 8)
fn finest(@builtin(global_invocation_id) id: vec3<u32>) {
    textureStore(output, vec2<i32>(id.xy), textureLoad(all, vec2<i32>(id.xy), 0));
}
"#;

#[test]
fn a_coarse_to_fine_chain_goes_down_the_pyramid_from_its_top() {
    let dir = folder(
        "down",
        &[
            ("pyramid.ron", PYRAMID_RON),
            ("pyramid.wgsl", PYRAMID_WGSL),
            ("down.ron", DOWN_RON),
            ("down.wgsl", DOWN_WGSL),
        ],
    );
    let library = library_with(&dir);
    assert!(library.errors().is_empty(), "{:?}", library.errors());
    // 16x16: levels 16, 8, 4, 2, 1. The top keeps the mean; each of the four levels below
    // adds one to its parent, the finest last.
    let image = ImageData::from_fn(16, 16, 4, |x, y| [(x + 16 * y) as f32, 0.0, 0.0, 0.0]);
    let mean = image.pixels.iter().step_by(4).sum::<f32>() / 256.0;
    let out = run_single(library, "down_the_pyramid", "", "output", image);
    for (x, y) in [(0, 0), (7, 12), (15, 15)] {
        let v = out.get(x, y);
        assert!(
            (v[0] - (mean + 4.0)).abs() < 1e-3,
            "({x}, {y}): {v:?}, mean {mean}"
        );
        assert_eq!(v[1], 0.0, "the finest level is written last");
    }
}

fn shader_errors(library: &NodeLibrary) -> Vec<(String, warpgraph_runtime::shader::ShaderError)> {
    library
        .errors()
        .iter()
        .filter_map(|e| match e {
            LibraryError::Shader { kind, error } => Some((kind.clone(), error.clone())),
            _ => None,
        })
        .collect()
}

#[test]
fn a_binding_whose_format_does_not_match_its_port_is_refused_with_file_line_and_port() {
    let manifest = ADD_ONE_RON.replace(
        "(name: \"output\", type: Color",
        "(name: \"output\", type: Scalar",
    );
    let dir = folder(
        "mismatch",
        &[("add_one.ron", &manifest), ("add_one.wgsl", ADD_ONE_WGSL)],
    );
    let library = library_with(&dir);
    assert!(
        library.kind("add_one").is_none(),
        "a mismatched kind must be refused"
    );
    let errors = shader_errors(&library);
    let (kind, error) = errors
        .iter()
        .find(|(_, e)| e.message.contains("storage texture"))
        .unwrap_or_else(|| panic!("no binding error in {errors:?}"));
    assert_eq!(kind, "add_one");
    assert_eq!(error.file, dir.join("add_one.wgsl"));
    assert_eq!(error.line, 5, "{error}");
    assert!(
        error.message.contains("`dst`") && error.message.contains("`output`"),
        "{error}"
    );
    assert!(
        error.message.contains("rgba32float") && error.message.contains("Scalar"),
        "{error}"
    );
}

#[test]
fn a_binding_that_names_no_port_lists_the_ports() {
    let wgsl = ADD_ONE_WGSL
        .replace("var src:", "var source:")
        .replace("textureLoad(src", "textureLoad(source");
    let dir = folder(
        "unknown",
        &[("add_one.ron", ADD_ONE_RON), ("add_one.wgsl", &wgsl)],
    );
    let errors = shader_errors(&library_with(&dir));
    assert!(
        errors.iter().any(|(_, e)| e.line == 4
            && e.message.contains("binding `source` names no port")
            && e.message.contains("`input`")),
        "{errors:?}"
    );
}

#[test]
fn a_wgsl_syntax_error_points_at_its_line_in_the_original_file() {
    // Line 13 of the file, after an include that splices many lines in before it.
    let wgsl = ADD_ONE_WGSL.replace(
        "textureLoad(src, p, 0) + vec4<f32>(1.0)",
        "textureLoad(src, p, 0) + + ;",
    );
    let dir = folder(
        "syntax",
        &[("add_one.ron", ADD_ONE_RON), ("add_one.wgsl", &wgsl)],
    );
    let errors = shader_errors(&library_with(&dir));
    assert_eq!(errors.len(), 1, "{errors:?}");
    let (_, e) = &errors[0];
    assert_eq!(e.file, dir.join("add_one.wgsl"));
    assert_eq!(e.line, 13, "{e}");
    assert!(e.column > 1, "{e}");
}

#[test]
fn a_params_member_that_is_not_a_parameter_is_refused() {
    let wgsl = ADD_ONE_WGSL.replace(
        "@group(0) @binding(0) var src",
        "struct Params { strength: f32 }\n@group(0) @binding(2) var<uniform> params: Params;\n@group(0) @binding(0) var src",
    )
    .replace("vec4<f32>(1.0)", "vec4<f32>(params.strength)");
    let dir = folder(
        "params",
        &[("add_one.ron", ADD_ONE_RON), ("add_one.wgsl", &wgsl)],
    );
    let errors = shader_errors(&library_with(&dir));
    assert!(
        errors
            .iter()
            .any(|(_, e)| e.message.contains("`params.strength` is not a parameter")),
        "{errors:?}"
    );
}

#[test]
fn a_user_kind_replaces_a_project_kind_of_the_same_name() {
    let manifest = ADD_ONE_RON.replace("name: \"add_one\"", "name: \"luminance\"");
    let dir = folder(
        "override",
        &[("luminance.ron", &manifest), ("add_one.wgsl", ADD_ONE_WGSL)],
    );
    let library = library_with(&dir);
    assert_eq!(
        library.kind("luminance").unwrap().origin,
        dir.join("luminance.ron")
    );
    assert_eq!(library.overrides().len(), 1);
}

#[test]
fn a_sampler_of_its_own_is_refused_naming_the_engines() {
    let wgsl = ADD_ONE_WGSL
        .replace(
            "@group(0) @binding(1) var dst",
            "@group(0) @binding(2) var nearest: sampler;\n@group(0) @binding(1) var dst",
        )
        .replace(
            "textureLoad(src, p, 0)",
            "textureSampleLevel(src, nearest, vec2<f32>(p) / vec2<f32>(textureDimensions(src)), 0.0)",
        );
    let dir = folder(
        "sampler",
        &[("add_one.ron", ADD_ONE_RON), ("add_one.wgsl", &wgsl)],
    );
    let library = library_with(&dir);
    assert!(library.kind("add_one").is_none());
    let errors = shader_errors(&library);
    assert!(
        errors.iter().any(|(_, e)| e.line == 5
            && e.message.contains("sampler `nearest`")
            && e.message.contains("sample_bilinear")
            && e.message.contains("bilinear_sampler")),
        "{errors:?}"
    );
}

#[test]
fn a_binding_number_the_shared_sampler_takes_is_refused_at_its_line() {
    let wgsl = ADD_ONE_WGSL
        .replace("@binding(0) var src", "@binding(31) var src")
        .replace(
            "textureLoad(src, p, 0)",
            "sample_bilinear(src, vec2<f32>(p) + vec2<f32>(0.5))",
        );
    let dir = folder(
        "collision",
        &[("add_one.ron", ADD_ONE_RON), ("add_one.wgsl", &wgsl)],
    );
    let library = library_with(&dir);
    assert!(library.kind("add_one").is_none());
    let errors = shader_errors(&library);
    assert!(
        errors
            .iter()
            .any(|(_, e)| e.file == dir.join("add_one.wgsl")
                && e.message.contains("`src` takes @group(0) @binding(31)")
                && e.message.contains("`bilinear_sampler`")
                && e.message.contains("sampling.wgsl")),
        "{errors:?}"
    );
}

/// A kind that reads its temporary without ever writing it: what it outputs is what the
/// temporary held when the node got it.
fn peek_ron(writes_before_reads: bool) -> String {
    format!(
        r#"(
    name: "peek",
    category: "Test",
    inputs: [(name: "input", type: Color)],
    outputs: [(name: "output", type: Color, size: Like("input"))],
    temporaries: [(name: "scratch", type: Color, size: Like("input"))],
    passes: [(shader: "peek.wgsl")],
    writes_before_reads: {writes_before_reads},
)"#
    )
}

const PEEK_WGSL: &str = r#"
@group(0) @binding(0) var input: texture_2d<f32>;
@group(0) @binding(1) var scratch: texture_2d<f32>;
@group(0) @binding(2) var output: texture_storage_2d<rgba32float, write>;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(output);
    if id.x >= size.x || id.y >= size.y {
        return;
    }
    let p = vec2<i32>(id.xy);
    textureStore(output, p, textureLoad(scratch, p, 0) + 0.0 * textureLoad(input, p, 0));
}
"#;

/// What `peek` outputs after a chain of user kinds (`add_one`, which does not declare
/// `writes_before_reads`, so that wgpu makes its textures and can clear them) gave the pool
/// their textures back, holding 1.7 to 3.7; and whether its temporary was one of them.
fn peek_after_others(writes_before_reads: bool) -> (ImageData, bool) {
    let dir = folder(
        &format!("peek-{writes_before_reads}"),
        &[
            ("peek.ron", &peek_ron(writes_before_reads)),
            ("peek.wgsl", PEEK_WGSL),
            ("add_one.ron", ADD_ONE_RON),
            ("add_one.wgsl", ADD_ONE_WGSL),
        ],
    );
    let library = library_with(&dir);
    assert!(library.errors().is_empty(), "{:?}", library.errors());
    let mut engine = Engine::new(shared_gpu(), library);
    engine.set_edit_sites(warpgraph_runtime::EditSites::None);
    let grey = ImageData::from_fn(40, 24, 4, |_, _| [0.7, 0.7, 0.7, 1.0]);
    let chain = r#"(version: 1,
        nodes: [(id: "in", kind: "image_input"), (id: "a", kind: "add_one"),
                (id: "b", kind: "add_one"), (id: "c", kind: "add_one"), (id: "d", kind: "add_one")],
        edges: [(from: "in.image", to: "a.input"), (from: "a.output", to: "b.input"),
                (from: "b.output", to: "c.input"), (from: "c.output", to: "d.input")])"#;
    engine.set_graph(
        Graph::from_ron(chain, Path::new("t.ron")).unwrap(),
        Path::new("."),
    );
    engine.set_image("in", grey.clone());
    let d: PortRef = "d.output".parse().unwrap();
    engine
        .evaluate(&Request {
            read: vec![d],
            ..Request::default()
        })
        .unwrap();
    let peek = r#"(version: 1,
        nodes: [(id: "in", kind: "image_input"), (id: "p", kind: "peek")],
        edges: [(from: "in.image", to: "p.input")])"#;
    engine.set_graph(
        Graph::from_ron(peek, Path::new("t.ron")).unwrap(),
        Path::new("."),
    );
    engine.set_image("in", grey);
    let reused_before = engine.pool_stats().reused;
    let port: PortRef = "p.output".parse().unwrap();
    let mut report = engine
        .evaluate(&Request {
            read: vec![port.clone()],
            ..Request::default()
        })
        .unwrap();
    let reused = engine.pool_stats().reused > reused_before;
    (report.images.remove(&port).unwrap(), reused)
}

#[test]
fn a_user_kind_finds_zeros_in_textures_it_did_not_write() {
    // Its temporary is another node's texture handed back to the pool; before, it read
    // that node's values there (or, in a new texture, whatever the memory held).
    let (out, reused) = peek_after_others(false);
    assert!(out.pixels.iter().all(|v| *v == 0.0), "{out:?}");
    if shared_gpu().clears_textures() {
        assert!(reused, "the texture was reused, cleared");
    }
    // A kind that declares it writes before it reads is handed the texture as it is: the
    // earlier values show through, which is what the clearing prevents.
    let (out, reused) = peek_after_others(true);
    assert!(reused);
    assert!(
        out.pixels
            .iter()
            .any(|v| [1.7, 2.7, 3.7].iter().any(|e| (*v - e).abs() < 1e-4)),
        "{:?}",
        &out.pixels[..8]
    );
}

#[test]
fn the_standard_kinds_are_known_as_such_and_a_users_are_not() {
    // The standard kinds are trusted to write before they read; a misjudged one got
    // zeroed textures cleared after its upload (an image input's pixels lost).
    let (paths, _) = LibraryPaths::lookup(&[]);
    let standard = NodeLibrary::load(&paths);
    for name in ["image_input", "gaussian_blur", "compose"] {
        let kind = standard.kind(name).unwrap();
        assert!(
            standard.is_standard(kind),
            "{name}: {}",
            kind.origin.display()
        );
    }
    let dir = folder(
        "standard",
        &[("add_one.ron", ADD_ONE_RON), ("add_one.wgsl", ADD_ONE_WGSL)],
    );
    let library = library_with(&dir);
    assert!(!library.is_standard(library.kind("add_one").unwrap()));
}
