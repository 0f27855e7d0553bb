//! The user's files are safe from what a graph or a command line says, and the binary
//! neither panics nor hangs on hostile input: each case here once destroyed a file, panicked
//! or hung, and is now refused with a message naming what is at fault.

use std::io::Read;
use std::path::PathBuf;
use std::process::{Command, Output, Stdio};
use std::time::Duration;

mod support;

use support::{repo, text, warpgraph};

/// Runs to the end, failing the test instead of hanging if it takes more than a minute.
fn finish(command: &mut Command) -> Output {
    support::finish_within(command, Duration::from_secs(60))
}

fn assert_refused(o: &Output, needle: &str) {
    let err = text(&o.stderr);
    assert_eq!(
        o.status.code(),
        Some(2),
        "stdout:\n{}\nstderr:\n{err}",
        text(&o.stdout)
    );
    assert!(err.contains(needle), "expected `{needle}` in:\n{err}");
    assert!(!err.contains("panicked"), "{err}");
}

/// A folder with a photograph (a copy of the bundled one) and a graph that blurs it into
/// the image-output paths given.
struct Scene {
    dir: tempfile::TempDir,
}

impl Scene {
    fn new() -> Scene {
        let dir = tempfile::tempdir().unwrap();
        std::fs::copy(
            repo().join("samples/coffee.png"),
            dir.path().join("photo.png"),
        )
        .unwrap();
        Scene { dir }
    }

    fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    /// `g.ron`: photo.png -> resize to a tenth -> one image_output per path.
    fn graph(&self, sinks: &[&str]) -> PathBuf {
        let mut nodes = String::from(
            r#"(id: "photo", kind: "image_input", params: {"path": "photo.png"}),
               (id: "small", kind: "resize", params: {"scale": 0.1}),"#,
        );
        let mut edges = String::from(r#"(from: "photo.image", to: "small.input"),"#);
        for (i, sink) in sinks.iter().enumerate() {
            nodes.push_str(&format!(
                r#"(id: "save{i}", kind: "image_output", params: {{"path": "{sink}"}}),"#
            ));
            edges.push_str(&format!(r#"(from: "small.output", to: "save{i}.image"),"#));
        }
        let graph = format!(
            "(version: 1, nodes: [{nodes}], edges: [{edges}], outputs: [(name: \"small\", port: \"small.output\")])"
        );
        let path = self.path("g.ron");
        std::fs::write(&path, graph).unwrap();
        path
    }

    fn photo(&self) -> Vec<u8> {
        std::fs::read(self.path("photo.png")).unwrap()
    }

    fn run(&self, args: &[&str]) -> Output {
        finish(
            warpgraph()
                .current_dir(self.dir.path())
                .arg("run")
                .args(args),
        )
    }
}

#[test]
fn a_sink_that_climbs_out_of_the_output_folder_is_refused_and_the_photo_kept() {
    let scene = Scene::new();
    let before = scene.photo();
    scene.graph(&["../photo.png"]);
    let o = scene.run(&["g.ron"]);
    assert_refused(&o, "node `save0`: its path `../photo.png` leaves out");
    assert_eq!(scene.photo(), before);
    assert!(
        !scene.path("out").exists(),
        "nothing is written, not even the folder"
    );
}

#[test]
fn an_absolute_sink_path_is_refused_unless_allowed_and_never_over_an_input() {
    let scene = Scene::new();
    let elsewhere = tempfile::tempdir().unwrap();
    let target = elsewhere.path().join("x.png");
    scene.graph(&[target.to_str().unwrap()]);
    assert_refused(&scene.run(&["g.ron"]), "is an absolute path");
    assert!(!target.exists());

    let o = scene.run(&["g.ron", "--allow-outside-out-dir"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    assert!(target.is_file());

    // Allowed outside, but still not over what the run reads.
    let before = scene.photo();
    let photo = scene.path("photo.png");
    scene.graph(&[photo.to_str().unwrap()]);
    assert_refused(
        &scene.run(&["g.ron", "--allow-outside-out-dir"]),
        "this run reads",
    );
    assert_eq!(scene.photo(), before);
}

#[test]
fn a_sink_may_not_write_the_graph_file_itself() {
    let scene = Scene::new();
    let graph = scene.graph(&["../g.ron.png"]);
    let graph_text = std::fs::read(&graph).unwrap();
    // Through `..` even with the flag: the graph is protected like an input.
    let named = scene.path("g.ron");
    std::fs::write(
        &graph,
        text(&graph_text).replace("../g.ron.png", named.to_str().unwrap()),
    )
    .unwrap();
    let before = std::fs::read(&graph).unwrap();
    let o = scene.run(&["g.ron", "--allow-outside-out-dir"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    assert_eq!(std::fs::read(&graph).unwrap(), before);
}

#[test]
fn an_out_dir_that_folds_back_onto_an_input_is_refused() {
    // `newdir/..` does not exist yet, so comparing canonical paths alone misses it.
    let scene = Scene::new();
    std::fs::copy(scene.path("photo.png"), scene.path("small.png")).unwrap();
    let before = std::fs::read(scene.path("small.png")).unwrap();
    scene.graph(&[]);
    let graph = std::fs::read_to_string(scene.path("g.ron"))
        .unwrap()
        .replace("\"photo.png\"", "\"small.png\"");
    std::fs::write(scene.path("g.ron"), graph).unwrap();
    let o = scene.run(&["g.ron", "--out-dir", "newdir/.."]);
    assert_refused(&o, "which this run reads");
    assert_eq!(std::fs::read(scene.path("small.png")).unwrap(), before);
    assert!(!scene.path("newdir").exists());
}

#[test]
fn two_writers_of_one_file_are_refused_however_the_path_is_spelled() {
    let scene = Scene::new();
    scene.graph(&["a.png", "a.png"]);
    assert_refused(&scene.run(&["g.ron"]), "is written by node `save0` too");

    scene.graph(&["a.png", "d.png/../a.png"]);
    assert_refused(&scene.run(&["g.ron"]), "is written by node `save0` too");

    // A sink and an --output on one file.
    scene.graph(&["a.png"]);
    assert_refused(&scene.run(&["g.ron", "--output", "small=out/a.png"]), "too");
    assert!(!scene.path("out/a.png").exists());
}

#[test]
fn sinks_write_inside_the_output_folder() {
    let scene = Scene::new();
    scene.graph(&["sub/a.png"]);
    let o = scene.run(&["g.ron", "--out-dir", "results"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    assert!(scene.path("results/sub/a.png").is_file());
    assert!(!scene.path("sub").exists());
}

#[test]
fn a_repeated_sweep_value_is_blamed_on_the_sweep() {
    let o = finish(warpgraph().current_dir(repo()).args([
        "run",
        "graphs/blur.ron",
        "--sweep",
        "sigma=1,2,1",
    ]));
    assert_refused(&o, "the value `1` is given twice");
    assert!(text(&o.stderr).contains("--sweep"));
}

#[test]
fn every_command_line_problem_is_reported_at_once() {
    let o = finish(warpgraph().current_dir(repo()).args([
        "run",
        "graphs/blur.ron",
        "--set",
        "nope=1",
        "--set",
        "sigma=abc",
        "--input",
        "image=/nonexistent.png",
    ]));
    assert_refused(&o, "3 problems");
    let err = text(&o.stderr);
    assert!(
        err.contains("nope") && err.contains("abc") && err.contains("nonexistent"),
        "{err}"
    );
}

/// Reads a few bytes of standard output, then closes it, as `| head -c10` does.
fn with_early_closed_stdout(args: &[&str]) -> Output {
    let mut child = warpgraph()
        .current_dir(repo())
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = [0u8; 10];
    child.stdout.take().unwrap().read_exact(&mut first).unwrap();
    // The pipe's read end is dropped here.
    child.wait_with_output().unwrap()
}

#[test]
fn a_closed_pipe_ends_listings_quietly() {
    for args in [&["nodes"][..], &["validate", "graphs/flow_warp.ron"]] {
        let o = with_early_closed_stdout(args);
        assert_eq!(o.status.code(), Some(0), "{args:?}: {}", text(&o.stderr));
        assert!(text(&o.stderr).is_empty(), "{args:?}: {}", text(&o.stderr));
    }
}

#[test]
fn a_closed_pipe_does_not_stop_a_run_from_writing_every_output() {
    let scene = Scene::new();
    scene.graph(&["a.png", "b.png", "c.png"]);
    let mut child = warpgraph()
        .current_dir(scene.dir.path())
        .args(["run", "g.ron"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    for f in ["out/a.png", "out/b.png", "out/c.png", "out/small.png"] {
        assert!(scene.path(f).is_file(), "{f}");
    }
}

#[cfg(unix)]
#[test]
fn special_files_are_refused_without_hanging() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("g.ron");
    let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
    // SAFETY: a valid NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0);
    assert_refused(
        &finish(warpgraph().arg("validate").arg(&fifo)),
        "named pipe",
    );
    assert_refused(
        &finish(warpgraph().args(["validate", "/dev/zero"])),
        "character device",
    );
    // A FIFO as an image, bound on the command line or in a sweep of a path parameter.
    assert_refused(
        &finish(warpgraph().current_dir(repo()).args([
            "run",
            "graphs/blur.ron",
            "--input",
            &format!("image={}", fifo.display()),
        ])),
        "named pipe",
    );
    assert_refused(
        &finish(warpgraph().current_dir(repo()).args([
            "bench",
            "graphs/blur.ron",
            "--input",
            &format!("image={}", fifo.display()),
        ])),
        "named pipe",
    );
}

#[test]
fn bench_refuses_a_huge_size_before_resampling() {
    let o = finish(warpgraph().current_dir(repo()).args([
        "bench",
        "graphs/blur.ron",
        "--size",
        "20000x20000",
        "--repeat",
        "1",
    ]));
    assert_refused(&o, "--size 20000x20000");
}

#[test]
fn a_missing_nodes_folder_is_named() {
    let o = finish(warpgraph().current_dir(repo()).args([
        "validate",
        "graphs/blur.ron",
        "--nodes",
        "/no/such/folder",
    ]));
    assert_refused(&o, "--nodes /no/such/folder");
}

#[cfg(unix)]
#[test]
fn a_hard_link_planted_in_the_output_folder_does_not_carry_the_write_outside() {
    let scene = Scene::new();
    let outside = scene.path("victim.png");
    std::fs::write(&outside, b"precious").unwrap();
    std::fs::create_dir(scene.path("out")).unwrap();
    std::fs::hard_link(&outside, scene.path("out/a.png")).unwrap();
    scene.graph(&["a.png"]);
    let o = scene.run(&["g.ron"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    assert_eq!(std::fs::read(&outside).unwrap(), b"precious");
    assert!(image::open(scene.path("out/a.png")).is_ok());
}

#[test]
fn a_sweep_over_an_input_path_checks_every_value_before_anything_runs() {
    let scene = Scene::new();
    std::fs::create_dir(scene.path("out")).unwrap();
    // The first value's output (`small_` + the sweep's tag) is the second value's input.
    let second_output = "out/small_photo.pathq.png.png";
    std::fs::copy(scene.path("photo.png"), scene.path(second_output)).unwrap();
    std::fs::copy(scene.path("photo.png"), scene.path("q.png")).unwrap();
    let before = std::fs::read(scene.path(second_output)).unwrap();
    scene.graph(&[]);
    let o = scene.run(&[
        "g.ron",
        "--sweep",
        &format!("photo.path=q.png,{second_output}"),
    ]);
    assert_refused(&o, "which this run reads");
    assert_eq!(std::fs::read(scene.path(second_output)).unwrap(), before);

    // A value naming a file that does not exist: nothing is written for the others.
    let o = scene.run(&[
        "g.ron",
        "--out-dir",
        "fresh",
        "--sweep",
        "photo.path=photo.png,missing.png",
    ]);
    assert_refused(&o, "missing.png");
    assert!(!scene.path("fresh").exists());

    // A value sending an image-output node outside: refused before the first value runs.
    scene.graph(&["a.png"]);
    let o = scene.run(&[
        "g.ron",
        "--out-dir",
        "fresh",
        "--sweep",
        "save0.path=b.png,../esc.png",
    ]);
    assert_refused(&o, "leaves");
    assert!(!scene.path("fresh").exists());
}

#[test]
fn an_output_folder_that_cannot_be_one_is_refused_before_the_gpu() {
    let scene = Scene::new();
    std::fs::write(scene.path("regfile"), b"hi").unwrap();
    scene.graph(&["a.png"]);
    for dir in ["regfile", "regfile/sub", "photo.png"] {
        let o = scene.run(&["g.ron", "--out-dir", dir]);
        assert_refused(&o, "--out-dir");
        let o = finish(warpgraph().current_dir(scene.dir.path()).args([
            "validate",
            "g.ron",
            "--out-dir",
            dir,
        ]));
        assert_refused(&o, "--out-dir");
    }
    assert_eq!(std::fs::read(scene.path("regfile")).unwrap(), b"hi");
}

#[test]
fn a_nul_byte_in_an_output_path_is_refused_by_validate_and_run() {
    let scene = Scene::new();
    scene.graph(&["x\\u{0}.png"]);
    let o = finish(
        warpgraph()
            .current_dir(scene.dir.path())
            .args(["validate", "g.ron"]),
    );
    assert_refused(&o, "`x\\0.png` holds a NUL byte");
    assert_refused(&scene.run(&["g.ron"]), "holds a NUL byte");
    assert!(!scene.path("out").exists());
}

#[cfg(unix)]
#[test]
fn a_dangling_link_where_an_output_goes_is_refused_before_the_gpu() {
    let scene = Scene::new();
    std::fs::create_dir(scene.path("out")).unwrap();
    std::os::unix::fs::symlink("../nowhere.png", scene.path("out/x.png")).unwrap();
    scene.graph(&["x.png"]);
    assert_refused(&scene.run(&["g.ron"]), "leads to no file");
    assert!(!scene.path("nowhere.png").exists());
}

#[test]
fn outputs_and_sweeps_are_among_the_problems_reported_at_once() {
    let o = finish(warpgraph().current_dir(repo()).args([
        "run",
        "graphs/blur.ron",
        "--set",
        "nope=1",
        "--output",
        "nope=x.png",
        "--sweep",
        "zz=1,2",
    ]));
    assert_refused(&o, "3 problems");
    let err = text(&o.stderr);
    assert!(
        err.contains("--output nope") && err.contains("--sweep zz"),
        "{err}"
    );
}
