//! The `warpgraph` binary as a user runs it: exit codes, messages that name what is wrong,
//! outputs written whole, inputs never overwritten, no panics.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn warpgraph() -> Command {
    Command::new(env!("CARGO_BIN_EXE_warpgraph"))
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("warpgraph-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Exit code and no panic, whatever happened.
fn assert_exit(o: &Output, code: i32) {
    assert_eq!(
        o.status.code(),
        Some(code),
        "stdout:\n{}\nstderr:\n{}",
        stdout(o),
        stderr(o)
    );
    assert!(!stderr(o).contains("panicked"), "{}", stderr(o));
    assert!(!stderr(o).contains("RUST_BACKTRACE"), "{}", stderr(o));
}

/// A copy of graphs/blur.ron reading the bundled sample, in its own folder.
fn blur_graph(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(repo().join("graphs/blur.ron"))
        .unwrap()
        .replace(
            "../samples/coffee.png",
            &repo().join("samples/coffee.png").display().to_string(),
        );
    let path = dir.join("blur.ron");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn validate_accepts_every_shipped_graph() {
    for entry in std::fs::read_dir(repo().join("graphs")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "ron") {
            let o = warpgraph().arg("validate").arg(&path).output().unwrap();
            assert_exit(&o, 0);
            // "PATH: valid (N nodes, ...", N counted here from the file's own node list.
            let text = std::fs::read_to_string(&path).unwrap();
            let nodes = text.matches("id: \"").count();
            let expected = format!("{}: valid ({nodes} nodes, ", path.display());
            assert!(
                stdout(&o).starts_with(&expected),
                "{} (expected {expected})",
                stdout(&o)
            );
        }
    }
}

#[test]
fn validate_reports_every_problem_with_node_and_port_and_exits_2() {
    let dir = scratch("invalid");
    let path = dir.join("bad.ron");
    std::fs::write(
        &path,
        r#"(version: 1,
            nodes: [(id: "photo", kind: "image_input"), (id: "l", kind: "luminance"),
                    (id: "b", kind: "gaussian_blur", params: {"sigma": -2.0}), (id: "x", kind: "sharpen")],
            edges: [(from: "photo.image", to: "l.input"), (from: "l.output", to: "b.input")])"#,
    )
    .unwrap();
    let o = warpgraph().arg("validate").arg(&path).output().unwrap();
    assert_exit(&o, 2);
    let err = stderr(&o);
    assert!(err.contains("bad.ron is not a valid graph"), "{err}");
    assert!(
        err.contains("node `x`: unknown node kind `sharpen`"),
        "{err}"
    );
    assert!(err.contains("node `b`, parameter `sigma`"), "{err}");
    assert!(
        err.contains("node `b`, port `input`: type mismatch"),
        "{err}"
    );
}

#[test]
fn malformed_ron_is_reported_with_line_and_column() {
    let dir = scratch("malformed");
    let path = dir.join("broken.ron");
    std::fs::write(
        &path,
        "(\n  version: 1,\n  nodes: [\n    (id: \"a\", kind: \"luminance\"\n  ],\n)\n",
    )
    .unwrap();
    let o = warpgraph().arg("validate").arg(&path).output().unwrap();
    assert_exit(&o, 2);
    assert!(
        stderr(&o).contains("broken.ron: line 5, column"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn run_writes_requested_outputs_and_intermediate_ports() {
    let dir = scratch("run");
    let graph = blur_graph(&dir);
    let o = warpgraph()
        .arg("run")
        .arg(&graph)
        .args(["--set", "sigma=1.5", "--stats"])
        .arg("--output")
        .arg(format!("blurred={}", dir.join("b.png").display()))
        .arg("--output")
        .arg(format!("luma.output={}", dir.join("l.exr").display()))
        .output()
        .unwrap();
    assert_exit(&o, 0);
    let out = stdout(&o);
    assert!(out.contains("ran 3 of 3 nodes"), "{out}");
    assert!(out.contains("gaussian_blur"), "{out}");
    let b = image::open(dir.join("b.png")).unwrap();
    assert_eq!((b.width(), b.height()), (600, 400));
    let l = image::open(dir.join("l.exr")).unwrap();
    assert_eq!(
        l.color(),
        image::ColorType::Rgba32F,
        "EXR keeps float values"
    );
}

#[test]
fn stats_with_passes_list_each_pass_under_its_node() {
    let dir = scratch("passes");
    let graph = blur_graph(&dir);
    let o = warpgraph()
        .arg("run")
        .arg(&graph)
        .args(["--stats", "--passes", "--out-dir"])
        .arg(dir.join("out"))
        .output()
        .unwrap();
    assert_exit(&o, 0);
    let out = stdout(&o);
    // The blur's two passes (along x, then y), one dispatch each, under its row.
    let blur_row = out.find("gaussian_blur").expect("the blur's row");
    let first = out.find("pass 1:blur").expect("the blur's first pass");
    let second = out.find("pass 2:blur").expect("the blur's second pass");
    assert!(blur_row < first && first < second, "{out}");

    let o = warpgraph()
        .arg("run")
        .arg(&graph)
        .arg("--passes")
        .output()
        .unwrap();
    assert_exit(&o, 2);
    assert!(stderr(&o).contains("--stats"), "{}", stderr(&o));
}

#[test]
fn run_without_outputs_writes_every_graph_output_to_the_output_folder() {
    let dir = scratch("default-out");
    let graph = blur_graph(&dir);
    let out_dir = dir.join("results");
    let o = warpgraph()
        .arg("run")
        .arg(&graph)
        .arg("--out-dir")
        .arg(&out_dir)
        .output()
        .unwrap();
    assert_exit(&o, 0);
    assert!(out_dir.join("blurred.png").is_file());
    assert!(out_dir.join("luminance.png").is_file());
}

#[test]
fn bad_parameters_are_usage_errors_that_name_the_parameter() {
    let dir = scratch("bad-set");
    let graph = blur_graph(&dir);
    let cases = [
        (
            "sigma=-3",
            "node `blur`, parameter `sigma`: value -3.0 is outside the allowed range",
        ),
        ("sigma=abc", "cannot read `abc` as a float value"),
        (
            "blur.radius=2",
            "node `blur` (kind `gaussian_blur`) has no parameter `radius`",
        ),
        (
            "nothing=2",
            "`nothing` is neither an exposed parameter nor of the form `node.parameter`",
        ),
        ("sigma", "expected NAME=VALUE"),
    ];
    for (set, message) in cases {
        let o = warpgraph()
            .arg("run")
            .arg(&graph)
            .args(["--set", set])
            .output()
            .unwrap();
        assert_exit(&o, 2);
        assert!(stderr(&o).contains(message), "--set {set}: {}", stderr(&o));
    }
}

#[test]
fn unknown_outputs_inputs_and_file_types_are_usage_errors() {
    let dir = scratch("bad-io");
    let graph = blur_graph(&dir);
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec!["--output".into(), "nope=x.png".into()],
            "`nope` is neither a graph output (blurred, luminance)",
        ),
        (
            vec!["--output".into(), "blur.nope=x.png".into()],
            "node `blur` (kind `gaussian_blur`) has no output `nope`",
        ),
        (
            vec!["--output".into(), "blurred=x.bmp".into()],
            "unsupported file type",
        ),
        (
            vec!["--input".into(), "image=/does/not/exist.png".into()],
            "--input image: /does/not/exist.png: the image does not exist",
        ),
        (
            vec!["--input".into(), "picture=x.png".into()],
            "--input picture: the graph has no input `picture` (its inputs: image)",
        ),
    ];
    for (args, message) in cases {
        let o = warpgraph()
            .arg("run")
            .arg(&graph)
            .args(&args)
            .current_dir(&dir)
            .output()
            .unwrap();
        assert_exit(&o, 2);
        assert!(stderr(&o).contains(message), "{args:?}: {}", stderr(&o));
    }
}

#[test]
fn an_input_file_or_the_graph_is_never_overwritten() {
    let dir = scratch("overwrite");
    let input = dir.join("photo.png");
    std::fs::copy(repo().join("samples/coffee.png"), &input).unwrap();
    let graph = blur_graph(&dir);
    let before = std::fs::read(&input).unwrap();
    for target in [input.clone(), graph.clone()] {
        let o = warpgraph()
            .arg("run")
            .arg(&graph)
            .arg("--input")
            .arg(format!("image={}", input.display()))
            .arg("--output")
            .arg(format!("blurred={}", target.display()))
            .output()
            .unwrap();
        assert_exit(&o, 2);
        assert!(
            stderr(&o).contains("refusing to overwrite"),
            "{}",
            stderr(&o)
        );
    }
    assert_eq!(std::fs::read(&input).unwrap(), before);
}

#[test]
fn a_corrupt_input_is_the_users_fault_exit_2_and_no_partial_output() {
    let dir = scratch("corrupt");
    let bad = dir.join("bad.png");
    std::fs::write(&bad, b"\x89PNG\r\n\x1a\nbroken").unwrap();
    let graph = blur_graph(&dir);
    let out = dir.join("never.png");
    let o = warpgraph()
        .arg("run")
        .arg(&graph)
        .arg("--input")
        .arg(format!("image={}", bad.display()))
        .arg("--output")
        .arg(format!("blurred={}", out.display()))
        .output()
        .unwrap();
    assert_exit(&o, 2);
    assert!(stderr(&o).contains("node `photo`"), "{}", stderr(&o));
    assert!(!out.exists());
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(
        leftovers.len(),
        2,
        "only the graph and the bad input: {leftovers:?}"
    );
}

#[test]
fn nodes_lists_kinds_and_describes_one() {
    let o = warpgraph().arg("nodes").output().unwrap();
    assert_exit(&o, 0);
    for kind in [
        "gaussian_blur",
        "luminance",
        "arithmetic",
        "mix",
        "constant",
        "resize",
        "image_input",
        "image_output",
    ] {
        assert!(
            stdout(&o).contains(kind),
            "{kind} missing from:\n{}",
            stdout(&o)
        );
    }
    let o = warpgraph()
        .args(["nodes", "gaussian_blur"])
        .output()
        .unwrap();
    assert_exit(&o, 0);
    assert!(stdout(&o).contains("sigma"), "{}", stdout(&o));
    let o = warpgraph().args(["nodes", "sharpen"]).output().unwrap();
    assert_exit(&o, 2);
}

#[test]
fn a_user_node_folder_is_picked_up_with_nodes_flag() {
    let dir = scratch("user-nodes");
    std::fs::write(
        dir.join("invert.ron"),
        r#"(name: "invert", category: "Colour", inputs: [(name: "input", type: Color)],
            outputs: [(name: "output", type: Color, size: Like("input"))],
            passes: [(shader: "invert.wgsl")])"#,
    )
    .unwrap();
    std::fs::write(
        dir.join("invert.wgsl"),
        "@group(0) @binding(0) var input: texture_2d<f32>;\n\
         @group(0) @binding(1) var output: texture_storage_2d<rgba32float, write>;\n\
         @compute @workgroup_size(8, 8)\n\
         fn main(@builtin(global_invocation_id) id: vec3<u32>) {\n\
             let s = textureDimensions(output);\n\
             if id.x >= s.x || id.y >= s.y { return; }\n\
             let c = textureLoad(input, vec2<i32>(id.xy), 0);\n\
             textureStore(output, vec2<i32>(id.xy), vec4<f32>(1.0 - c.rgb, c.a));\n\
         }\n",
    )
    .unwrap();
    let o = warpgraph()
        .arg("--nodes")
        .arg(&dir)
        .args(["nodes", "invert"])
        .output()
        .unwrap();
    assert_exit(&o, 0);
    let graph = dir.join("g.ron");
    std::fs::write(
        &graph,
        format!(
            r#"(version: 1,
                nodes: [(id: "photo", kind: "image_input", params: {{"path": "{}"}}), (id: "inv", kind: "invert")],
                edges: [(from: "photo.image", to: "inv.input")],
                outputs: [(name: "inverted", port: "inv.output")])"#,
            repo().join("samples/coffee.png").display()
        ),
    )
    .unwrap();
    let o = warpgraph()
        .arg("--nodes")
        .arg(&dir)
        .arg("run")
        .arg(&graph)
        .arg("--output")
        .arg(format!("inverted={}", dir.join("inv.png").display()))
        .output()
        .unwrap();
    assert_exit(&o, 0);
    assert!(dir.join("inv.png").is_file());
}

#[test]
fn info_names_the_adapter_and_why_it_was_chosen() {
    let o = warpgraph().arg("info").output().unwrap();
    assert_exit(&o, 0);
    assert!(stdout(&o).contains("using: "), "{}", stdout(&o));
    assert!(stdout(&o).contains("because: "), "{}", stdout(&o));
}

#[test]
fn info_says_what_new_textures_hold_and_a_wrong_setting_is_refused() {
    let o = warpgraph().arg("info").output().unwrap();
    assert_exit(&o, 0);
    assert!(stdout(&o).contains("new textures: "), "{}", stdout(&o));
    let o = warpgraph()
        .env("WARPGRAPH_NEW_TEXTURES", "zeros")
        .arg("info")
        .output()
        .unwrap();
    assert_exit(&o, 2);
    assert!(
        stderr(&o).contains(r#"WARPGRAPH_NEW_TEXTURES="zeros" is not a value it takes; it takes: zero, undefined, nan"#),
        "{}",
        stderr(&o)
    );
}

#[test]
fn a_backend_with_no_adapter_says_what_to_install() {
    let o = warpgraph()
        .args(["--backend", "metal", "info"])
        .output()
        .unwrap();
    if cfg!(target_os = "macos") {
        return;
    }
    assert_exit(&o, 1);
    assert!(
        stderr(&o).contains("no GPU adapter found for backends `metal`"),
        "{}",
        stderr(&o)
    );
    assert!(stderr(&o).contains("mesa-vulkan-drivers"), "{}", stderr(&o));
}

#[test]
fn bench_prints_one_json_object_with_the_figures() {
    let dir = scratch("bench");
    let graph = blur_graph(&dir);
    let o = warpgraph()
        .arg("bench")
        .arg(&graph)
        .args([
            "--size",
            "64x48",
            "--vary",
            "sigma=1,2",
            "--repeat",
            "2",
            "--json",
        ])
        .output()
        .unwrap();
    assert_exit(&o, 0);
    let v: serde_json::Value = serde_json::from_str(stdout(&o).trim()).unwrap();
    assert_eq!(v["width"], 64);
    assert_eq!(v["height"], 48);
    assert!(v["full_ms"].as_f64().unwrap() > 0.0);
    assert!(v["update_ms"].as_f64().unwrap() > 0.0);
    // Each update over the full evaluation before it: positive, the median at most the
    // largest.
    let (ratio, ratio_max) = (
        v["update_ratio"].as_f64().unwrap(),
        v["update_ratio_max"].as_f64().unwrap(),
    );
    assert!(ratio > 0.0 && ratio <= ratio_max, "{ratio} {ratio_max}");
    assert_eq!(
        v["update_nodes"], 2,
        "changing sigma re-runs the blur and the luminance"
    );
    assert!(v["adapter"].as_str().is_some());
}

#[test]
fn a_graph_reading_a_missing_file_is_a_usage_error_naming_node_and_file() {
    let dir = scratch("missing-input");
    let graph = dir.join("g.ron");
    std::fs::write(
        &graph,
        r#"(version: 1,
            nodes: [(id: "photo", kind: "image_input", params: {"path": "nowhere.png"}), (id: "l", kind: "luminance")],
            edges: [(from: "photo.image", to: "l.input")],
            outputs: [(name: "l", port: "l.output")])"#,
    )
    .unwrap();
    let o = warpgraph()
        .arg("run")
        .arg(&graph)
        .arg("--out-dir")
        .arg(dir.join("o"))
        .output()
        .unwrap();
    assert_exit(&o, 2);
    assert!(
        stderr(&o).contains("node `photo`:") && stderr(&o).contains("the image does not exist"),
        "{}",
        stderr(&o)
    );
    assert!(stderr(&o).contains("nowhere.png"), "{}", stderr(&o));
    assert!(!dir.join("o").exists(), "nothing written");
}

#[test]
fn a_sweep_writes_one_file_per_value_and_reruns_only_what_the_parameter_affects() {
    let dir = scratch("sweep");
    let graph = blur_graph(&dir);
    let out = dir.join("out");
    let o = warpgraph()
        .arg("run")
        .arg(&graph)
        .args(["--sweep", "sigma=1,2.5", "--stats", "--out-dir"])
        .arg(&out)
        .output()
        .unwrap();
    assert_exit(&o, 0);
    for file in [
        "blurred_sigma1.png",
        "blurred_sigma2.5.png",
        "luminance_sigma1.png",
        "luminance_sigma2.5.png",
    ] {
        assert!(
            out.join(file).is_file(),
            "{file} missing; stdout:\n{}",
            stdout(&o)
        );
    }
    let text = stdout(&o);
    assert!(text.contains("ran 3 of 3 nodes"), "{text}");
    assert!(
        text.contains("ran 2 of 3 nodes"),
        "the second value re-runs blur and luminance only: {text}"
    );

    let o = warpgraph()
        .arg("run")
        .arg(&graph)
        .args(["--sweep", "sigma=1,-4"])
        .output()
        .unwrap();
    assert_exit(&o, 2);
    assert!(stderr(&o).contains("parameter `sigma`"), "{}", stderr(&o));
}

#[test]
fn a_one_pixel_output_is_printed_as_its_value() {
    let dir = scratch("value");
    let graph = dir.join("value.ron");
    std::fs::write(
        &graph,
        r#"(version: 1,
            nodes: [(id: "c", kind: "constant", params: {"width": 1, "height": 1, "color": (0.25, 0.5, 0.125, 1.0)}),
                    (id: "wide", kind: "constant", params: {"width": 2, "height": 1})],
            outputs: [(name: "value", port: "c.output"), (name: "image", port: "wide.output")])"#,
    )
    .unwrap();
    let o = warpgraph()
        .arg("run")
        .arg(&graph)
        .arg("--out-dir")
        .arg(dir.join("out"))
        .output()
        .unwrap();
    assert_exit(&o, 0);
    let out = stdout(&o);
    let value_line = out
        .lines()
        .find(|l| l.contains("c.output"))
        .unwrap_or_else(|| panic!("{out}"));
    assert!(value_line.ends_with("= 0.25 0.5 0.125 1"), "{out}");
    let image_line = out
        .lines()
        .find(|l| l.contains("wide.output"))
        .unwrap_or_else(|| panic!("{out}"));
    assert!(!image_line.contains('='), "{out}");
}

/// Two blurs, written out, inside a group defined in the graph, and as a group file of a
/// node folder: the three write the same picture, and the group file is listed as a kind.
#[test]
fn groups_run_from_the_command_line() {
    let dir = scratch("groups");
    let photo = repo().join("samples/coffee.png").display().to_string();
    let blurs = r#"
        nodes: [
            (id: "in", kind: "image_input"),
            (id: "one", kind: "gaussian_blur", params: {"sigma": 1.0}),
            (id: "two", kind: "gaussian_blur", params: {"sigma": 2.0}),
        ],
        edges: [(from: "in.image", to: "one.input"), (from: "one.output", to: "two.input")],
        inputs: [(name: "image", node: "in")],
        outputs: [(name: "blurred", port: "two.output")],
        parameters: [(name: "sigma", targets: ["two.sigma"])],"#;
    std::fs::create_dir_all(dir.join("nodes")).unwrap();
    std::fs::write(
        dir.join("nodes/soften.graph.ron"),
        format!("(version: 1, description: \"Two blurs\", {blurs})"),
    )
    .unwrap();
    let user = |kind: &str, groups: &str| {
        format!(
            r#"(version: 1,
            nodes: [(id: "photo", kind: "image_input", params: {{"path": "{photo}"}}),
                    (id: "s", kind: "{kind}", params: {{"sigma": 3.0}})],
            edges: [(from: "photo.image", to: "s.image")],
            outputs: [(name: "soft", port: "s.blurred")],
            {groups})"#
        )
    };
    std::fs::write(dir.join("library.ron"), user("soften", "")).unwrap();
    std::fs::write(
        dir.join("embedded.ron"),
        user(
            "mine",
            &format!("groups: {{\"mine\": (version: 1, {blurs})}}"),
        ),
    )
    .unwrap();
    std::fs::write(
        dir.join("explicit.ron"),
        format!(
            r#"(version: 1,
            nodes: [(id: "photo", kind: "image_input", params: {{"path": "{photo}"}}),
                    (id: "one", kind: "gaussian_blur", params: {{"sigma": 1.0}}),
                    (id: "two", kind: "gaussian_blur", params: {{"sigma": 3.0}})],
            edges: [(from: "photo.image", to: "one.input"), (from: "one.output", to: "two.input")],
            outputs: [(name: "soft", port: "two.output")])"#
        ),
    )
    .unwrap();
    let mut pictures = Vec::new();
    for name in ["explicit", "embedded", "library"] {
        let out = dir.join(format!("out-{name}"));
        let o = warpgraph()
            .arg("run")
            .arg(dir.join(format!("{name}.ron")))
            .arg("--nodes")
            .arg(dir.join("nodes"))
            .arg("--out-dir")
            .arg(&out)
            .output()
            .unwrap();
        assert_exit(&o, 0);
        pictures.push(std::fs::read(out.join("soft.png")).expect("the output is written"));
    }
    assert!(
        pictures[0] == pictures[1],
        "the embedded group computes the chain"
    );
    assert!(
        pictures[0] == pictures[2],
        "the group file computes the chain"
    );

    let o = warpgraph()
        .arg("nodes")
        .arg("--nodes")
        .arg(dir.join("nodes"))
        .output()
        .unwrap();
    assert_exit(&o, 0);
    assert!(stdout(&o).contains("soften") && stdout(&o).contains("Two blurs"));
    // Without the folder the kind is unknown, and said to be.
    let o = warpgraph()
        .arg("validate")
        .arg(dir.join("library.ron"))
        .output()
        .unwrap();
    assert_exit(&o, 2);
    assert!(
        stderr(&o).contains("unknown node kind `soften`"),
        "{}",
        stderr(&o)
    );
}

/// A second run of a graph finds its pipelines in the pipeline cache where the adapter has
/// one (Vulkan), and `--stats` says how many; OpenGL keeps none, and says so.
#[test]
fn stats_say_how_many_pipelines_the_pipeline_cache_held() {
    let dir = scratch("pipeline_cache");
    let graph = blur_graph(&dir);
    let run = || {
        let o = warpgraph()
            .env("WARPGRAPH_CACHE_DIR", dir.join("cache"))
            .arg("run")
            .arg(&graph)
            .arg("--stats")
            .arg("--out-dir")
            .arg(dir.join("out"))
            .output()
            .unwrap();
        assert_exit(&o, 0);
        stdout(&o)
            .lines()
            .find(|l| l.starts_with("pipelines:"))
            .expect("--stats counts pipelines")
            .to_string()
    };
    let first = run();
    let second = run();
    let cache_files: Vec<_> = std::fs::read_dir(dir.join("cache/pipelines"))
        .map(|d| d.flatten().map(|e| e.path()).collect())
        .unwrap_or_default();
    let numbers = |line: &str| -> Vec<usize> {
        line.split(|c: char| !c.is_ascii_digit())
            .filter_map(|w| w.parse().ok())
            .collect()
    };
    if first.contains("keeps no pipeline cache") {
        assert!(second.contains("keeps no pipeline cache"), "{second}");
        assert!(cache_files.is_empty(), "nothing stored: {cache_files:?}");
        return;
    }
    let (a, b) = (numbers(&first), numbers(&second));
    assert!(
        a[0] > 0 && a[1] == 0,
        "the first run builds, none cached: {first}"
    );
    assert_eq!(b[0], a[0], "{second}");
    assert_eq!(
        b[1], b[0],
        "the second run finds every pipeline in the cache: {second}"
    );
    assert_eq!(
        cache_files.len(),
        1,
        "one file for the adapter: {cache_files:?}"
    );
}

#[test]
fn a_sweep_of_flow_warp_alpha_reruns_only_the_warp_and_what_follows_it() {
    // The README's first command. Each graph output is read back on its own; a read of
    // one (the flow, say) let go of what the next value's warp reads again, and the second
    // value re-ran seven nodes, the scale space included.
    let dir = scratch("sweep-alpha");
    let o = warpgraph()
        .current_dir(&dir)
        .args(["run", "flow_warp", "--sweep", "alpha=-1,1", "--stats"])
        .output()
        .unwrap();
    assert_exit(&o, 0);
    let out = stdout(&o);
    let second = out
        .split("alpha = 1")
        .nth(1)
        .expect("the second value's report");
    let ran: Vec<&str> = second
        .lines()
        .filter_map(|l| l.strip_prefix("  "))
        .filter_map(|l| l.split_whitespace().next())
        .filter(|id| *id != "node")
        .collect();
    assert_eq!(ran, ["warp", "warp_smoothing", "compose"], "{second}");
}
