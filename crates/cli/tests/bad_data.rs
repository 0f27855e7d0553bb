//! Bad data and slow GPUs, as a user meets them with the binary: each is refused (or given
//! up) with a message naming the file, parameter or node, and leaves no partial file.

use std::path::{Path, PathBuf};
use std::process::{Output, Stdio};
use std::time::{Duration, Instant};

mod support;

use support::{repo, runs_on_gl, text, warpgraph};

fn run_in(dir: &Path, args: &[&str]) -> Output {
    warpgraph()
        .current_dir(dir)
        .args(args)
        .stdin(Stdio::null())
        .output()
        .unwrap()
}

fn assert_exit(o: &Output, code: i32, needle: &str) {
    let err = text(&o.stderr);
    assert_eq!(
        o.status.code(),
        Some(code),
        "stdout:\n{}\nstderr:\n{err}",
        text(&o.stdout)
    );
    assert!(err.contains(needle), "expected `{needle}` in:\n{err}");
    assert!(!err.contains("panicked"), "{err}");
}

/// A graph reading `file` through an input node of `kind` into a graph output `out`.
fn reader_graph(dir: &Path, kind: &str, port: &str, file: &str) -> PathBuf {
    let path = dir.join("g.ron");
    std::fs::write(
        &path,
        format!(
            r#"(version: 1, nodes: [(id: "photo", kind: "{kind}", params: {{"path": "{file}"}})],
                outputs: [(name: "out", port: "photo.{port}")])"#
        ),
    )
    .unwrap();
    path
}

fn no_temporaries_in(dir: &Path) {
    for entry in walk(dir) {
        let name = entry.file_name().unwrap().to_string_lossy().into_owned();
        assert!(
            !name.starts_with(".wg-"),
            "temporary left: {}",
            entry.display()
        );
    }
}

fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            out.extend(walk(&path));
        } else {
            out.push(path);
        }
    }
    out
}

#[test]
fn a_truncated_jpeg_is_refused_unless_accepted() {
    let dir = tempfile::tempdir().unwrap();
    let photo = image::open(repo().join("samples/coffee.png"))
        .unwrap()
        .to_rgb8();
    let mut jpeg = Vec::new();
    image::DynamicImage::ImageRgb8(photo)
        .write_to(
            &mut std::io::Cursor::new(&mut jpeg),
            image::ImageFormat::Jpeg,
        )
        .unwrap();
    std::fs::write(dir.path().join("whole.jpg"), &jpeg).unwrap();
    std::fs::write(dir.path().join("cut.jpg"), &jpeg[..jpeg.len() / 2]).unwrap();

    reader_graph(dir.path(), "image_input", "image", "whole.jpg");
    let o = run_in(dir.path(), &["run", "g.ron"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));

    reader_graph(dir.path(), "image_input", "image", "cut.jpg");
    let o = run_in(dir.path(), &["run", "g.ron", "--out-dir", "cut"]);
    assert_exit(
        &o,
        2,
        "cut.jpg: cannot read the image: the JPEG file is truncated",
    );
    assert!(!dir.path().join("cut").exists());
    let o = run_in(
        dir.path(),
        &["run", "g.ron", "--out-dir", "cut", "--accept-truncated"],
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
}

#[test]
fn non_finite_values_in_an_exr_are_counted_and_refused_or_replaced() {
    let dir = tempfile::tempdir().unwrap();
    let mut field = image::Rgba32FImage::from_pixel(8, 4, image::Rgba([0.5, 0.5, 0.5, 1.0]));
    field.put_pixel(0, 0, image::Rgba([f32::NAN, 0.5, 0.5, 1.0]));
    field.put_pixel(
        1,
        0,
        image::Rgba([f32::INFINITY, f32::NEG_INFINITY, 0.5, 1.0]),
    );
    image::DynamicImage::ImageRgba32F(field)
        .save(dir.path().join("field.exr"))
        .unwrap();
    reader_graph(dir.path(), "image_input", "image", "field.exr");
    let o = run_in(dir.path(), &["run", "g.ron", "--output", "out=o.exr"]);
    assert_exit(&o, 2, "1 NaN and 2 infinite values");
    assert!(!dir.path().join("o.exr").exists());

    let o = run_in(
        dir.path(),
        &[
            "run",
            "g.ron",
            "--output",
            "out=o.exr",
            "--nonfinite",
            "clamp",
        ],
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let back = image::open(dir.path().join("o.exr")).unwrap().to_rgba32f();
    assert_eq!(back.get_pixel(0, 0).0[0], 0.0);
    assert_eq!(back.get_pixel(1, 0).0[0], f32::MAX);
    assert_eq!(back.get_pixel(1, 0).0[1], f32::MIN);
}

#[test]
fn parameters_are_checked_as_the_shaders_see_them() {
    // Finite as f64, infinite as f32.
    let o = run_in(&repo(), &["validate", "graphs/blur.ron"]);
    assert_eq!(o.status.code(), Some(0));
    let o = run_in(&repo(), &["run", "graphs/blur.ron", "--set", "sigma=1e300"]);
    assert_exit(&o, 2, "not a finite number (as a 32-bit float");
    // A huge but finite value is shown briefly, not as 31 digits.
    let o = run_in(&repo(), &["run", "graphs/blur.ron", "--set", "sigma=1e30"]);
    assert_exit(&o, 2, "value 1e30 is outside");
    assert!(
        text(&o.stderr).lines().all(|l| l.len() < 200),
        "{}",
        text(&o.stderr)
    );
}

#[test]
fn an_inverted_scale_range_is_refused() {
    let o = run_in(
        &repo(),
        &[
            "run",
            "graphs/flow_warp.ron",
            "--set",
            "s_min=6",
            "--set",
            "s_max=2",
        ],
    );
    assert_exit(&o, 2, "`s_min` (6.0) is greater than `s_max` (2.0)");
}

#[test]
fn a_byte_order_mark_is_accepted_and_bad_utf8_located() {
    let dir = tempfile::tempdir().unwrap();
    let graph = std::fs::read_to_string(repo().join("graphs/blur.ron")).unwrap();
    let path = dir.path().join("bom.ron");
    std::fs::write(&path, format!("\u{feff}{graph}")).unwrap();
    // Its input is relative to graphs/: only the syntax matters here.
    let o = warpgraph()
        .arg("fmt")
        .arg("--check")
        .arg(&path)
        .output()
        .unwrap();
    assert!(!text(&o.stderr).contains("line 1"), "{}", text(&o.stderr));
    let mut bytes = b"(version: 1,\n nodes: [],\n edges: [\xC3\x28])".to_vec();
    bytes.push(b'\n');
    std::fs::write(&path, bytes).unwrap();
    let o = warpgraph().arg("validate").arg(&path).output().unwrap();
    assert_exit(&o, 2, "line 3, column 10: the text is not valid UTF-8");
}

#[cfg(unix)]
#[test]
fn fmt_keeps_a_link_and_the_mode_of_the_graph_it_rewrites() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let real = dir.path().join("real.ron");
    std::fs::write(&real, "(version: 1, nodes: [], edges: [])").unwrap();
    std::fs::set_permissions(&real, std::fs::Permissions::from_mode(0o600)).unwrap();
    let link = dir.path().join("link.ron");
    std::os::unix::fs::symlink(&real, &link).unwrap();
    let o = warpgraph().arg("fmt").arg(&link).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert!(
        std::fs::read_to_string(&real)
            .unwrap()
            .contains("version: 1")
    );
    assert_eq!(
        std::fs::metadata(&real).unwrap().permissions().mode() & 0o777,
        0o600
    );
}

#[cfg(unix)]
#[test]
fn ctrl_c_at_any_moment_leaves_no_temporary_and_no_partial_output() {
    // A 2400x1600 float output takes a while to read back, encode and write; interrupt it
    // at moments spread over the run.
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(
        repo().join("samples/coffee.png"),
        dir.path().join("photo.png"),
    )
    .unwrap();
    std::fs::write(
        dir.path().join("g.ron"),
        r#"(version: 1, nodes: [(id: "photo", kind: "image_input", params: {"path": "photo.png"}),
                            (id: "big", kind: "resize", params: {"scale": 4.0})],
            edges: [(from: "photo.image", to: "big.input")],
            outputs: [(name: "big", port: "big.output")])"#,
    )
    .unwrap();
    let started = Instant::now();
    let o = run_in(dir.path(), &["run", "g.ron", "--output", "big=big.exr"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let whole = started.elapsed();
    std::fs::remove_file(dir.path().join("big.exr")).unwrap();
    for step in 1..=8u32 {
        let mut child = warpgraph()
            .current_dir(dir.path())
            .args(["run", "g.ron", "--output", "big=big.exr"])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(whole * step / 8);
        // SAFETY: signalling our own child by its pid.
        unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
        let status = child.wait().unwrap();
        assert!(
            status.code() == Some(0) || status.code() == Some(130),
            "step {step}: {status:?}"
        );
        no_temporaries_in(dir.path());
        let out = dir.path().join("big.exr");
        if out.exists() {
            // Whatever is there is whole.
            let back = image::open(&out).unwrap();
            assert_eq!((back.width(), back.height()), (2400, 1600));
            std::fs::remove_file(&out).unwrap();
        }
    }
}

#[test]
fn a_shader_that_never_finishes_is_given_up_after_the_timeout() {
    // Mesa's llvmpipe through OpenGL ends this loop early and writes a result within
    // seconds, so the shader does not spin there; the time-out is the same code on every
    // backend and is tested on the others.
    if runs_on_gl() {
        eprintln!("skipped on OpenGL: llvmpipe does not run the endless loop");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let nodes = dir.path().join("nodes");
    std::fs::create_dir(&nodes).unwrap();
    std::fs::write(
        nodes.join("spin.ron"),
        r#"(name: "spin", inputs: [(name: "input", type: Color)],
            outputs: [(name: "output", type: Color, size: Like("input"))],
            passes: [(shader: "spin.wgsl")])"#,
    )
    .unwrap();
    // 2^31 iterations a texel: hours on a software renderer.
    std::fs::write(
        nodes.join("spin.wgsl"),
        r#"@group(0) @binding(0) var input: texture_2d<f32>;
@group(0) @binding(1) var output: texture_storage_2d<rgba32float, write>;
@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    var v = textureLoad(input, vec2<i32>(id.xy), 0);
    for (var i = 0u; i < 2147483648u; i = i + 1u) {
        v = fract(v * 1.0001 + vec4<f32>(0.1));
    }
    textureStore(output, vec2<i32>(id.xy), v);
}
"#,
    )
    .unwrap();
    std::fs::copy(
        repo().join("samples/coffee.png"),
        dir.path().join("photo.png"),
    )
    .unwrap();
    std::fs::write(
        dir.path().join("g.ron"),
        r#"(version: 1, nodes: [(id: "photo", kind: "image_input", params: {"path": "photo.png"}),
                            (id: "s", kind: "spin")],
            edges: [(from: "photo.image", to: "s.input")],
            outputs: [(name: "spun", port: "s.output")])"#,
    )
    .unwrap();
    let started = Instant::now();
    let o = run_in(
        dir.path(),
        &["run", "g.ron", "--nodes", "nodes", "--timeout", "2"],
    );
    assert!(
        started.elapsed() < Duration::from_secs(60),
        "{:?}",
        started.elapsed()
    );
    assert_exit(&o, 1, "did not finish within 2 s (nodes in flight: s)");
    assert!(!dir.path().join("out").exists());
}

/// A folder with a user kind `grind` whose pass is repeated `n` times (each pass a long
/// loop a texel), a photo, and a graph running it with `n` = 4096: an hour of work on any
/// renderer, in many short dispatches rather than one endless one.
fn grinding_graph(dir: &Path) {
    let nodes = dir.join("nodes");
    std::fs::create_dir(&nodes).unwrap();
    std::fs::write(
        nodes.join("grind.ron"),
        r#"(name: "grind", inputs: [(name: "input", type: Color)],
            outputs: [(name: "output", type: Color, size: Like("input"))],
            params: [(name: "n", value: Int(default: 1, min: 1, max: 4096))],
            passes: [(shader: "grind.wgsl", repeat: Param("n"), ping_pong: ("src", "dst"),
                      bind: {"src": "input", "dst": "output"})])"#,
    )
    .unwrap();
    std::fs::write(
        nodes.join("grind.wgsl"),
        r#"@group(0) @binding(0) var src: texture_2d<f32>;
@group(0) @binding(1) var dst: texture_storage_2d<rgba32float, write>;
@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    var v = textureLoad(src, vec2<i32>(id.xy), 0);
    for (var i = 0u; i < 4000u; i = i + 1u) {
        v = fract(v * 1.0001 + vec4<f32>(0.1));
    }
    textureStore(dst, vec2<i32>(id.xy), v);
}
"#,
    )
    .unwrap();
    std::fs::create_dir(dir.join("photos")).unwrap();
    std::fs::copy(
        repo().join("samples/coffee.png"),
        dir.join("photos/photo.png"),
    )
    .unwrap();
    std::fs::write(
        dir.join("g.ron"),
        r#"(version: 1, nodes: [(id: "photo", kind: "image_input", params: {"path": "photos/photo.png"}),
                            (id: "g", kind: "grind", params: {"n": 4096})],
            edges: [(from: "photo.image", to: "g.input")],
            inputs: [(name: "image", node: "photo")],
            outputs: [(name: "ground", port: "g.output")])"#,
    )
    .unwrap();
}

#[test]
fn a_timed_out_run_ends_the_process_and_says_so_even_when_quiet() {
    let dir = tempfile::tempdir().unwrap();
    grinding_graph(dir.path());
    for quiet in [false, true] {
        let mut command = warpgraph();
        command.current_dir(dir.path()).args([
            "run",
            "g.ron",
            "--nodes",
            "nodes",
            "--timeout",
            "2",
        ]);
        if quiet {
            command.arg("-q");
        }
        let started = Instant::now();
        // Before the fix, the process was still alive after 200 s.
        let o = support::finish_within(&mut command, Duration::from_secs(90));
        assert_exit(&o, 1, "did not finish within 2 s (nodes in flight: g)");
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "{:?}",
            started.elapsed()
        );
        assert!(!dir.path().join("out").exists());
    }
}

#[test]
fn a_timed_out_batch_reports_the_item_and_its_summary_then_ends() {
    let dir = tempfile::tempdir().unwrap();
    grinding_graph(dir.path());
    let o = support::finish_within(
        warpgraph().current_dir(dir.path()).args([
            "batch",
            "g.ron",
            "--nodes",
            "nodes",
            "--input",
            "image=photos/*.png",
            "--out-dir",
            "out",
            "--timeout",
            "2",
            "--json",
        ]),
        Duration::from_secs(90),
    );
    assert_exit(&o, 1, "did not finish within 2 s");
    let events: Vec<serde_json::Value> = text(&o.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let failed = events
        .iter()
        .find(|e| e["event"] == "failed")
        .unwrap_or_else(|| panic!("no failed event in {events:?}"));
    assert!(
        failed["error"]
            .as_str()
            .unwrap()
            .contains("did not finish within 2 s"),
        "{failed}"
    );
    let summary = events.last().unwrap();
    assert_eq!(summary["event"], "summary", "{events:?}");
    assert_eq!(summary["failed"], 1, "{summary}");
}

#[cfg(target_os = "linux")]
#[test]
fn a_report_that_cannot_be_written_fails_but_a_closed_pipe_does_not() {
    // A full disk: the listing is lost, and the exit code says so.
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .unwrap();
    let o = warpgraph().arg("nodes").stdout(full).output().unwrap();
    assert_exit(&o, 1, "cannot write to standard output");
    // A reader that went away before the first line (the read end closed at once, so the
    // first write fails with a broken pipe): a quiet end, as `| head` expects.
    let mut child = warpgraph()
        .arg("nodes")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    assert!(o.stderr.is_empty(), "{}", text(&o.stderr));
}

#[cfg(unix)]
#[test]
fn a_second_ctrl_c_ends_the_batch_at_once_with_its_summary() {
    use std::io::{BufRead, BufReader};
    let dir = tempfile::tempdir().unwrap();
    grinding_graph(dir.path());
    // Without a time-out the item on the GPU never finishes: only the second signal ends
    // the process.
    let mut child = warpgraph()
        .current_dir(dir.path())
        .args([
            "batch",
            "g.ron",
            "--nodes",
            "nodes",
            "--input",
            "image=photos/*.png",
        ])
        .args(["--out-dir", "out", "--timeout", "0", "--json"])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    let mut seen: Vec<serde_json::Value> = Vec::new();
    for line in lines.by_ref() {
        let event: serde_json::Value = serde_json::from_str(&line.unwrap()).unwrap();
        let started = event["event"] == "start";
        seen.push(event);
        if started {
            break;
        }
    }
    // SAFETY: signals a child process this test started.
    unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
    std::thread::sleep(Duration::from_millis(300));
    // SAFETY: as above.
    unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
    for line in lines {
        seen.push(serde_json::from_str(&line.unwrap()).unwrap());
    }
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130), "{seen:?}");
    let summary = seen.last().unwrap();
    // Before, the JSON report ended without it.
    assert_eq!(summary["event"], "summary", "{seen:?}");
    assert_eq!(summary["interrupted"], true, "{summary}");
    assert_eq!(summary["done"], 0, "{summary}");
    no_temporaries_in(dir.path());
}

#[cfg(target_os = "linux")]
#[test]
fn an_output_folder_that_cannot_be_written_is_refused_before_the_gpu_work() {
    let dir = tempfile::tempdir().unwrap();
    // A folder no file can be made in: read-only for a user; for root, who may write
    // anywhere permissions say no, a folder of /proc.
    let folder = if unsafe { libc::geteuid() } == 0 {
        PathBuf::from("/proc/self")
    } else {
        let folder = dir.path().join("locked");
        std::fs::create_dir(&folder).unwrap();
        std::fs::set_permissions(&folder, std::os::unix::fs::PermissionsExt::from_mode(0o555))
            .unwrap();
        folder
    };
    let target = format!("blurred={}", folder.join("blurred.png").display());
    let o = run_in(dir.path(), &["run", "blur", "--output", &target]);
    // Before, the GPU work ran and the write failed after it, with exit code 1.
    assert_exit(&o, 2, "cannot write in the folder");
    assert!(text(&o.stderr).contains(&folder.display().to_string()));
}

#[test]
fn finite_inputs_that_overflow_in_the_graph_are_written_with_a_warning() {
    let dir = tempfile::tempdir().unwrap();
    // Finite, but its square is not a 32-bit float.
    let huge = image::Rgba32FImage::from_pixel(8, 8, image::Rgba([1e38, 1.0, 0.5, 1.0]));
    image::DynamicImage::ImageRgba32F(huge)
        .save(dir.path().join("huge.exr"))
        .unwrap();
    std::fs::write(
        dir.path().join("g.ron"),
        r#"(version: 1, nodes: [(id: "photo", kind: "image_input", params: {"path": "huge.exr"}),
                            (id: "sq", kind: "arithmetic", params: {"operation": "multiply"})],
            edges: [(from: "photo.image", to: "sq.a"), (from: "photo.image", to: "sq.b")],
            outputs: [(name: "squared", port: "sq.output")])"#,
    )
    .unwrap();
    let o = run_in(dir.path(), &["run", "g.ron", "--output", "squared=sq.exr"]);
    // Before, the file held 64 infinities and nothing was said.
    assert_exit(
        &o,
        0,
        "--output squared: 64 of its 256 values are not finite (0 NaN, 64 infinite)",
    );
    let written = image::open(dir.path().join("sq.exr")).unwrap().to_rgba32f();
    assert!(written.get_pixel(0, 0).0[0].is_infinite());
    let quiet = run_in(
        dir.path(),
        &["run", "g.ron", "--output", "squared=sq.exr", "-q"],
    );
    assert_eq!(quiet.status.code(), Some(0));
    assert!(quiet.stderr.is_empty(), "{}", text(&quiet.stderr));
}

/// Peak resident memory of a run of the binary, in bytes, read from /proc while it runs
/// (the kernel's high-water mark: a late reading can only be lower), and its output.
#[cfg(target_os = "linux")]
fn peak_resident(dir: &Path, args: &[&str]) -> (u64, Output) {
    let child = warpgraph()
        .current_dir(dir)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let status = format!("/proc/{}/status", child.id());
    let (done_tx, done_rx) = std::sync::mpsc::channel();
    let watcher = std::thread::spawn(move || {
        let mut peak = 0;
        while done_rx.try_recv().is_err() {
            if let Ok(text) = std::fs::read_to_string(&status)
                && let Some(kb) = text
                    .lines()
                    .find_map(|l| l.strip_prefix("VmHWM:"))
                    .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
            {
                peak = kb * 1024;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        peak
    });
    let output = child.wait_with_output().unwrap();
    done_tx.send(()).unwrap();
    (watcher.join().unwrap(), output)
}

#[cfg(target_os = "linux")]
#[test]
fn on_a_cpu_adapter_the_process_holds_about_what_the_pool_counts() {
    // flow_warp at 8 times the photograph's resolution: about 1 GB of textures at their
    // peak. Textures the pool let go stayed alive in the part being recorded; the process
    // then held 1.45 GB on lavapipe for 1.05 GB counted (7.39 GB for 4.18 GB at scale 16).
    if !text(&warpgraph().arg("info").output().unwrap().stdout).contains("Cpu") {
        eprintln!("skipped: not a CPU adapter, whose textures are not this process's memory");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (resident, o) = peak_resident(
        dir.path(),
        &[
            "run",
            "flow_warp",
            "--set",
            "analysis_scale=8",
            "--output",
            "result=r.png",
            "--stats",
        ],
    );
    assert_exit(&o, 0, "");
    let out = text(&o.stdout);
    let counted_mb: f64 = out
        .lines()
        .find(|l| l.starts_with("GPU memory:"))
        .and_then(|l| l.rsplit("at most ").next())
        .and_then(|rest| rest.split(" MB at once").next())
        .and_then(|mb| mb.parse().ok())
        .unwrap_or_else(|| panic!("no peak in:\n{out}"));
    let resident_mb = resident as f64 / 1e6;
    // The driver and the binary take about 100 MB besides (measured: 1131 MB resident for
    // 1048 MB counted through Vulkan, 1689 for 1376 through OpenGL).
    assert!(
        resident_mb <= counted_mb * 1.2 + 120.0,
        "{resident_mb:.0} MB resident for {counted_mb:.0} MB counted"
    );
}
