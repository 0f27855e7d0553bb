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
