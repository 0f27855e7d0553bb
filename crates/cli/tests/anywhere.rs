//! The binary away from its checkout: copied into an empty folder, run with another home
//! and working folder, it finds its node library, its graphs and its samples inside
//! itself; and the lookup of node folders, the standard graphs by name, their export and
//! the logging flags.

mod support;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use support::{repo, text, warpgraph};

/// The binary copied into `dir/bin`, as an installed one would be.
fn installed_copy(dir: &Path) -> PathBuf {
    let bin = dir.join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    let copy = bin.join("warpgraph");
    std::fs::copy(env!("CARGO_BIN_EXE_warpgraph"), &copy).unwrap();
    copy
}

/// `binary ARGS` in `cwd`, with `home` as the home folder and nothing of the checkout's
/// environment that could point back at it.
fn run_away(binary: &Path, cwd: &Path, home: &Path, args: &[&str]) -> Output {
    let mut command = Command::new(binary);
    command
        .args(args)
        .current_dir(cwd)
        .env("HOME", home)
        .env_remove("XDG_DATA_HOME")
        .env_remove("XDG_CONFIG_HOME")
        .env_remove("XDG_CACHE_HOME")
        .env_remove("WARPGRAPH_CACHE_DIR")
        .env_remove("WARPGRAPH_NODES")
        .env_remove("WARPGRAPH_BUILTIN")
        .env_remove("RUST_LOG");
    // A process another test thread forks while the copy is being written holds its write
    // descriptor until that process execs, and the kernel refuses to run a file open for
    // writing ("text file busy"): try again shortly.
    for _ in 0..100 {
        match command.output() {
            Err(e) if e.kind() == std::io::ErrorKind::ExecutableFileBusy => {
                std::thread::sleep(std::time::Duration::from_millis(20));
            }
            result => return result.unwrap(),
        }
    }
    panic!("{} stayed busy for 2 s", binary.display());
}

fn assert_ok(o: &Output) {
    assert!(
        o.status.success(),
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status.code(),
        text(&o.stdout),
        text(&o.stderr)
    );
}

/// A temporary folder with `home/` and `work/` in it.
fn sandbox() -> (tempfile::TempDir, PathBuf, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let home = dir.path().join("home");
    let work = dir.path().join("work");
    std::fs::create_dir_all(&home).unwrap();
    std::fs::create_dir_all(&work).unwrap();
    (dir, home, work)
}

#[test]
fn a_copied_binary_runs_flow_warp_on_its_embedded_sample_and_matches_the_checkout() {
    let (dir, home, work) = sandbox();
    let binary = installed_copy(dir.path());
    let away = run_away(&binary, &work, &home, &["run", "flow_warp"]);
    assert_ok(&away);
    assert!(text(&away.stdout).contains("wrote out/result.png"));
    let info = run_away(&binary, &work, &home, &["info"]);
    assert_ok(&info);
    assert!(
        text(&info.stdout).contains("standard files: embedded in this binary"),
        "{}",
        text(&info.stdout)
    );

    // The checkout's binary, reading the checkout's files, on the same sample and mask:
    // the embedded library is the same library, so the result is the same file.
    let here = dir.path().join("checkout_run");
    std::fs::create_dir(&here).unwrap();
    let checkout = warpgraph()
        .args(["run", "flow_warp", "--out-dir"])
        .arg(&here)
        .output()
        .unwrap();
    assert_ok(&checkout);
    let embedded = std::fs::read(work.join("out/result.png")).unwrap();
    let from_disk = std::fs::read(here.join("result.png")).unwrap();
    assert!(embedded == from_disk, "results differ");
    // Nothing was written beside the binary, nor in the home folder but the pipeline cache
    // in the platform's cache folder (where the adapter has one: Vulkan).
    assert_eq!(
        std::fs::read_dir(dir.path().join("bin")).unwrap().count(),
        1
    );
    assert_eq!(written_under(&home), pipeline_cache_files(&home));
}

/// Every file under `folder`, relative to it.
fn written_under(folder: &Path) -> Vec<PathBuf> {
    let mut files = Vec::new();
    let mut pending = vec![folder.to_path_buf()];
    while let Some(dir) = pending.pop() {
        for entry in std::fs::read_dir(&dir).unwrap().flatten() {
            let path = entry.path();
            if path.is_dir() {
                pending.push(path);
            } else {
                files.push(path.strip_prefix(folder).unwrap().to_path_buf());
            }
        }
    }
    files.sort();
    files
}

/// The pipeline cache files under a home folder: at most one, in `.cache/warpgraph/pipelines`.
fn pipeline_cache_files(home: &Path) -> Vec<PathBuf> {
    let folder = Path::new(".cache/warpgraph/pipelines");
    let files: Vec<PathBuf> = std::fs::read_dir(home.join(folder))
        .map(|d| d.flatten().map(|e| folder.join(e.file_name())).collect())
        .unwrap_or_default();
    assert!(files.len() <= 1, "{files:?}");
    assert!(
        files
            .iter()
            .all(|f| f.extension().is_some_and(|e| e == "bin"))
    );
    files
}

#[test]
fn with_no_input_the_example_mask_is_bound_and_with_an_image_it_is_not() {
    let (dir, _home, work) = sandbox();
    let run = |name: &str, extra: &[&str]| {
        let out = dir.path().join(name);
        let mut command = warpgraph();
        command
            .current_dir(&work)
            .args(["run", "flow_warp", "--output"])
            .arg(format!("result={}", out.display()))
            .args(extra);
        assert_ok(&command.output().unwrap());
        image::open(&out).unwrap().to_rgb32f()
    };
    let mask = repo().join("samples/coffee_mask.png");
    let photo = repo().join("samples/coffee.png");
    let example = run("example.exr", &[]);
    let masked = run(
        "masked.exr",
        &["--input", &format!("mask={}", mask.display())],
    );
    let unmasked = run(
        "unmasked.exr",
        &["--input", &format!("image={}", photo.display())],
    );
    assert_eq!(example.as_raw(), masked.as_raw());
    // Without the mask, the background is warped too.
    let differing = example
        .as_raw()
        .iter()
        .zip(unmasked.as_raw())
        .filter(|(a, b)| (*a - *b).abs() > 1e-3)
        .count();
    assert!(differing > 1000, "{differing} values differ");
}

#[test]
fn graphs_lists_the_standard_graphs_and_an_exported_copy_runs_anywhere() {
    let (dir, home, work) = sandbox();
    let binary = installed_copy(dir.path());
    let listed = run_away(&binary, &work, &home, &["graphs"]);
    assert_ok(&listed);
    let listing = text(&listed.stdout);
    for expected in [
        "flow_warp  (builtin:graphs/flow_warp.ron)",
        "example ../samples/coffee_mask.png",
        "    alpha          -1",
        "    result         The warped image",
        "unsharp_mask",
    ] {
        assert!(listing.contains(expected), "{expected}\n{listing}");
    }

    let export = run_away(
        &binary,
        &work,
        &home,
        &["graphs", "--export", "flow_warp", "mine.ron"],
    );
    assert_ok(&export);
    let copy = std::fs::read_to_string(work.join("mine.ron")).unwrap();
    assert!(
        copy.contains(r#""path": "builtin:samples/coffee.png""#),
        "{copy}"
    );
    assert!(copy.contains(r#"example: "builtin:samples/coffee_mask.png""#));
    // A second export does not replace the file unless asked to.
    let again = run_away(
        &binary,
        &work,
        &home,
        &["graphs", "--export", "flow_warp", "mine.ron"],
    );
    assert_eq!(again.status.code(), Some(2));
    assert!(text(&again.stderr).contains("mine.ron exists; give --force"));

    // Moved to another folder, the copy still finds its sample and mask.
    let elsewhere = dir.path().join("elsewhere");
    std::fs::create_dir(&elsewhere).unwrap();
    std::fs::rename(work.join("mine.ron"), elsewhere.join("mine.ron")).unwrap();
    let ran = run_away(&binary, &work, &home, &["run", "../elsewhere/mine.ron"]);
    assert_ok(&ran);
    assert!(work.join("out/result.png").is_file());
}

#[test]
fn a_misspelt_graph_name_lists_the_standard_graphs() {
    let o = warpgraph().args(["run", "flow_wrap"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = text(&o.stderr);
    assert!(
        err.contains("flow_wrap: no such file, and no standard graph of that name"),
        "{err}"
    );
    assert!(err.contains("flow_warp, flow_warp_global_scale"), "{err}");
}

#[test]
fn built_in_files_are_read_but_never_written() {
    let dir = tempfile::tempdir().unwrap();
    let o = warpgraph()
        .current_dir(dir.path())
        .args([
            "run",
            "builtin:graphs/blur.ron",
            "--input",
            "image=builtin:samples/synthetic/rendered.png",
            "--output",
            "blurred=builtin:samples/blurred.png",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    assert!(
        text(&o.stderr).contains("built-in files are read-only"),
        "{}",
        text(&o.stderr)
    );
    let escape = warpgraph()
        .current_dir(dir.path())
        .args(["run", "blur", "--input", "image=builtin:../../etc/hostname"])
        .output()
        .unwrap();
    assert_eq!(escape.status.code(), Some(2));
    assert!(
        text(&escape.stderr).contains("builtin:../../etc/hostname: the image does not exist"),
        "{}",
        text(&escape.stderr)
    );
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

/// A node folder with one kind: `luminance` under another name, so that it can be told apart.
fn node_folder(root: &Path, kind: &str) -> PathBuf {
    let dir = root.join(format!("nodes_{kind}"));
    std::fs::create_dir_all(&dir).unwrap();
    let manifest = std::fs::read_to_string(repo().join("nodes/luminance.ron")).unwrap();
    let renamed = manifest.replacen("name: \"luminance\"", &format!("name: \"{kind}\""), 1);
    assert!(
        kind == "luminance" || manifest != renamed,
        "the manifest names its kind as expected"
    );
    std::fs::write(dir.join(format!("{kind}.ron")), renamed).unwrap();
    std::fs::copy(
        repo().join("shaders/luminance.wgsl"),
        dir.join("luminance.wgsl"),
    )
    .unwrap();
    dir
}

#[test]
fn node_kinds_are_looked_up_in_flags_the_environment_and_the_user_folder() {
    let (dir, home, work) = sandbox();
    let user = home.join(".local/share/warpgraph");
    std::fs::create_dir_all(&user).unwrap();
    let from_user = node_folder(&user, "from_user");
    std::fs::rename(&from_user, user.join("nodes")).unwrap();
    let from_env = node_folder(dir.path(), "from_env");
    let from_flag = node_folder(dir.path(), "from_flag");
    let o = Command::new(env!("CARGO_BIN_EXE_warpgraph"))
        .current_dir(&work)
        .env("HOME", &home)
        .env_remove("XDG_DATA_HOME")
        .env("WARPGRAPH_NODES", &from_env)
        .args(["nodes", "--nodes"])
        .arg(&from_flag)
        .output()
        .unwrap();
    assert_ok(&o);
    let listing = text(&o.stdout);
    for kind in ["from_user", "from_env", "from_flag", "luminance"] {
        assert!(
            listing
                .lines()
                .any(|l| l.trim_start().starts_with(&format!("{kind} "))),
            "{kind}\n{listing}"
        );
    }
    let info = Command::new(env!("CARGO_BIN_EXE_warpgraph"))
        .env("HOME", &home)
        .env_remove("XDG_DATA_HOME")
        .env("WARPGRAPH_NODES", &from_env)
        .args(["info", "--nodes"])
        .arg(&from_flag)
        .output()
        .unwrap();
    let info = text(&info.stdout);
    let order: Vec<usize> = [
        "standard library",
        "user folder",
        "$WARPGRAPH_NODES",
        "--nodes",
    ]
    .iter()
    .map(|label| {
        info.find(label)
            .unwrap_or_else(|| panic!("{label}\n{info}"))
    })
    .collect();
    assert!(order.windows(2).all(|w| w[0] < w[1]), "{info}");

    // A folder of the environment that went away is skipped with a warning; one named on
    // the command line is refused.
    let missing = warpgraph()
        .env("WARPGRAPH_NODES", dir.path().join("nope"))
        .args(["nodes"])
        .output()
        .unwrap();
    assert_ok(&missing);
    assert!(
        text(&missing.stderr).contains("warning: $WARPGRAPH_NODES")
            && text(&missing.stderr).contains("skipped"),
        "{}",
        text(&missing.stderr)
    );
    let flag = warpgraph()
        .args(["nodes", "--nodes"])
        .arg(dir.path().join("nope"))
        .output()
        .unwrap();
    assert_eq!(flag.status.code(), Some(2));

    // A user's kind that does not load is not silently replaced by the standard one.
    let broken = node_folder(dir.path(), "luminance");
    std::fs::write(broken.join("luminance.wgsl"), "this is not WGSL").unwrap();
    let o = warpgraph()
        .args(["nodes", "luminance", "--nodes"])
        .arg(&broken)
        .output()
        .unwrap();
    assert_ok(&o);
    let err = text(&o.stderr);
    assert!(
        err.contains("warning: node library:") && err.contains("luminance.wgsl:1:1"),
        "{err}"
    );
    assert!(err.contains("is used instead"), "{err}");
}

#[test]
fn an_unknown_backend_is_refused_with_the_list_of_backends() {
    let o = warpgraph()
        .args(["info", "--backend", "vulkan,bogus"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("unknown backend `bogus`; the backends are vulkan, gl"),
        "{}",
        text(&o.stderr)
    );
}

#[test]
fn a_graph_file_named_like_a_standard_graph_wins_with_a_note() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(repo().join("graphs/blur.ron"), dir.path().join("blur")).unwrap();
    std::fs::create_dir(dir.path().join("flow_warp")).unwrap();
    let o = warpgraph()
        .current_dir(dir.path())
        .args(["validate", "blur"])
        .output()
        .unwrap();
    // The copy's sample path does not resolve from here: proof that the file was read.
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("note: running the file blur of this folder"),
        "{}",
        text(&o.stderr)
    );
    // A folder of that name is no graph file: the standard graph runs.
    let o = warpgraph()
        .current_dir(dir.path())
        .args(["validate", "flow_warp"])
        .output()
        .unwrap();
    assert_ok(&o);
}

#[test]
fn verbosity_flags_and_rust_log_choose_what_is_logged() {
    let dir = tempfile::tempdir().unwrap();
    let run = |args: &[&str], rust_log: Option<&str>| {
        let mut command = warpgraph();
        command
            .current_dir(dir.path())
            .args(args)
            .args(["run", "blur", "--input"])
            .arg(format!(
                "image={}",
                repo().join("samples/synthetic/rendered.png").display()
            ));
        match rust_log {
            Some(filter) => command.env("RUST_LOG", filter),
            None => command.env_remove("RUST_LOG"),
        };
        let o = command.output().unwrap();
        assert_ok(&o);
        text(&o.stderr)
    };
    let quiet = run(&["-q"], None);
    assert!(!quiet.contains("evaluated"), "{quiet}");
    let verbose = run(&["-v"], None);
    assert!(verbose.contains("evaluated"), "{verbose}");
    assert!(!verbose.contains("recorded"), "{verbose}");
    let nodes = run(&["-vv"], None);
    assert!(
        nodes.contains("node{id=blur kind=gaussian_blur}") && nodes.contains("recorded"),
        "{nodes}"
    );
    let from_env = run(&[], Some("warpgraph_runtime=debug"));
    assert!(from_env.contains("reason=NotComputed"), "{from_env}");
}
