//! `warpgraph batch` as a pipeline engineer meets it: folders of small images in a
//! temporary folder, the built binary, its files and its JSON events. Images are tiny
//! (llvmpipe is slow); the mechanics do not depend on their size.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::Duration;

mod support;

use support::{temporaries_in, text, warpgraph};

/// Runs to the end, failing the test instead of hanging if it takes more than two minutes.
fn finish(command: &mut Command) -> Output {
    support::finish_within(command, Duration::from_secs(120))
}

/// A picture that differs from item to item: a gradient with a bright square at `seed`.
fn picture(width: u32, height: u32, seed: u32) -> image::RgbImage {
    image::RgbImage::from_fn(width, height, |x, y| {
        let inside = (x + 7 * seed) % width < 12 && (y + 3 * seed) % height < 10;
        let v = if inside {
            250
        } else {
            ((x * 255) / width) as u8
        };
        image::Rgb([v, (y * 255 / height) as u8, (seed * 40 % 256) as u8])
    })
}

/// `names` as PNG pictures in `dir` (created).
fn pictures(dir: &Path, names: &[&str]) -> Vec<PathBuf> {
    std::fs::create_dir_all(dir).unwrap();
    names
        .iter()
        .enumerate()
        .map(|(i, name)| {
            let path = dir.join(name);
            picture(48, 32, i as u32 + 1).save(&path).unwrap();
            path
        })
        .collect()
}

fn events(o: &Output) -> Vec<serde_json::Value> {
    text(&o.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect()
}

fn count(events: &[serde_json::Value], kind: &str) -> usize {
    events.iter().filter(|e| e["event"] == kind).count()
}

fn assert_ok(o: &Output) {
    assert!(
        o.status.success(),
        "status {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status,
        text(&o.stdout),
        text(&o.stderr)
    );
}

fn blur_batch(dir: &Path) -> Command {
    let mut c = warpgraph();
    c.current_dir(dir)
        .args(["batch", "blur", "--input", "image=photos/*.png"])
        .args(["--output", "blurred=out/{stem}_blur.png", "--json"]);
    c
}

#[test]
fn a_batch_writes_every_item_as_run_would_and_a_rerun_skips_what_is_up_to_date() {
    let dir = tempfile::tempdir().unwrap();
    pictures(&dir.path().join("photos"), &["a2.png", "a10.png", "b.png"]);
    std::fs::write(dir.path().join("photos/notes.txt"), "not an image").unwrap();
    let o = finish(&mut blur_batch(dir.path()));
    assert_ok(&o);
    let ev = events(&o);
    assert_eq!(count(&ev, "done"), 3, "{ev:?}");
    // Natural order: a2 before a10.
    let order: Vec<&str> = ev
        .iter()
        .filter(|e| e["event"] == "done")
        .map(|e| e["item"].as_str().unwrap())
        .collect();
    assert_eq!(order, ["photos/a2.png", "photos/a10.png", "photos/b.png"]);
    let done = ev.iter().find(|e| e["event"] == "done").unwrap();
    for field in ["decode_ms", "evaluate_ms", "write_ms", "latency_ms", "time"] {
        assert!(done[field].as_f64().is_some(), "{field} in {done}");
    }

    // The same item through `warpgraph run`, in its own process: the same pixels.
    let single = finish(
        warpgraph()
            .current_dir(dir.path())
            .args(["run", "blur", "--input", "image=photos/a10.png"])
            .args(["--output", "blurred=single.png"]),
    );
    assert_ok(&single);
    let batch = image::open(dir.path().join("out/a10_blur.png")).unwrap();
    let alone = image::open(dir.path().join("single.png")).unwrap();
    assert_eq!(batch.to_rgba8().as_raw(), alone.to_rgba8().as_raw());

    // A rerun: nothing to do.
    let again = finish(&mut blur_batch(dir.path()));
    assert_ok(&again);
    let ev = events(&again);
    assert_eq!(
        (count(&ev, "skipped"), count(&ev, "done")),
        (3, 0),
        "{ev:?}"
    );

    // A changed input, an output someone replaced, a changed parameter: redone.
    picture(48, 32, 9)
        .save(dir.path().join("photos/b.png"))
        .unwrap();
    std::fs::copy(
        dir.path().join("single.png"),
        dir.path().join("out/a2_blur.png"),
    )
    .unwrap();
    let ev = events(&finish(&mut blur_batch(dir.path())));
    let redone: Vec<&str> = ev
        .iter()
        .filter(|e| e["event"] == "done")
        .map(|e| e["item"].as_str().unwrap())
        .collect();
    assert_eq!(redone, ["photos/a2.png", "photos/b.png"], "{ev:?}");
    let ev = events(&finish(blur_batch(dir.path()).args(["--set", "sigma=2"])));
    assert_eq!(count(&ev, "done"), 3, "{ev:?}");
    let ev = events(&finish(
        blur_batch(dir.path()).args(["--set", "sigma=2", "--force"]),
    ));
    assert_eq!(count(&ev, "done"), 3, "--force redoes: {ev:?}");
    // Nothing but the outputs and the journal in the output folder.
    let mut names: Vec<String> = std::fs::read_dir(dir.path().join("out"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            ".warpgraph-batch.jsonl",
            "a10_blur.png",
            "a2_blur.png",
            "b_blur.png"
        ]
    );
}

#[test]
fn a_failing_item_is_reported_by_file_and_the_others_go_on_unless_fail_fast() {
    let dir = tempfile::tempdir().unwrap();
    pictures(&dir.path().join("photos"), &["1.png", "3.png"]);
    std::fs::write(dir.path().join("photos/2.png"), "not a png at all").unwrap();
    let o = finish(&mut blur_batch(dir.path()));
    assert_eq!(o.status.code(), Some(1), "{}", text(&o.stderr));
    let ev = events(&o);
    assert_eq!((count(&ev, "done"), count(&ev, "failed")), (2, 1), "{ev:?}");
    let failed = ev.iter().find(|e| e["event"] == "failed").unwrap();
    assert_eq!(failed["item"], "photos/2.png");
    assert!(
        failed["error"].as_str().unwrap().contains("photos/2.png"),
        "{failed}"
    );
    let summary = ev.last().unwrap();
    assert_eq!(
        (summary["event"].as_str(), summary["failed"].as_u64()),
        (Some("summary"), Some(1))
    );
    assert!(
        text(&o.stderr).contains("1 of 3 items failed"),
        "{}",
        text(&o.stderr)
    );
    assert!(dir.path().join("out/3_blur.png").is_file());

    // The plain-line report names the file too, and --fail-fast stops at it.
    std::fs::remove_dir_all(dir.path().join("out")).unwrap();
    let o = finish(
        warpgraph()
            .current_dir(dir.path())
            .args(["batch", "blur", "--input", "image=photos", "--fail-fast"])
            .args(["--output", "blurred=out/{stem}.png"]),
    );
    assert_eq!(o.status.code(), Some(1));
    let err = text(&o.stderr);
    assert!(
        err.contains("failed: photos/2.png") && err.contains("--fail-fast"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    assert!(!dir.path().join("out/3.png").exists(), "{err}");
}

#[test]
fn refused_before_anything_runs_outputs_over_inputs_and_items_sharing_a_file() {
    let dir = tempfile::tempdir().unwrap();
    pictures(&dir.path().join("day1"), &["x.png", "y.png"]);
    pictures(&dir.path().join("day2"), &["x.png"]);
    let refused = |args: &[&str], needle: &str| {
        let o = finish(warpgraph().current_dir(dir.path()).arg("batch").args(args));
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains(needle),
            "{args:?}: expected `{needle}` in:\n{err}"
        );
        assert!(!err.contains("panicked"), "{err}");
    };
    let glob = "image=day*/*.png";
    refused(
        &["blur", "--input", glob, "--output", "blurred=day1/{name}"],
        "refusing to overwrite",
    );
    refused(
        &["blur", "--input", glob, "--output", "blurred=out/all.png"],
        "every item would write the same file",
    );
    refused(
        &[
            "blur",
            "--input",
            glob,
            "--output",
            "blurred=out/{stem}.png",
        ],
        "{parent}",
    );
    refused(
        &[
            "blur",
            "--input",
            glob,
            "--output",
            "blurred=out/{stme}.png",
        ],
        "unknown placeholder `{stme}`",
    );
    refused(&["blur", "--input", "image=nothing/*.png"], "names no file");
    refused(
        &["blur", "--input", "image=day1/x.png"],
        "no --input names the items",
    );
    refused(
        &["blur", "--input", glob, "--input", "mask=m.png"],
        "the graph has no input `mask`",
    );
    refused(
        &[
            "blur",
            "--input",
            glob,
            "--output",
            "blurred=out/{parent}_{stem}.gif",
        ],
        "unsupported file type",
    );
    let with = |extra: [&'static str; 2]| -> Vec<&'static str> {
        [
            "blur",
            "--input",
            glob,
            "--output",
            "blurred=out/{parent}_{stem}.png",
        ]
        .into_iter()
        .chain(extra)
        .collect()
    };
    refused(
        &with([
            "--output",
            "luminance=out/.warpgraph-batch.jsonl/{parent}_{stem}.png",
        ]),
        "the name of the batch's journal",
    );
    refused(
        &[
            "blur",
            "--input",
            glob,
            "--output",
            "blurred=out/{parent}_{stem}/",
        ],
        "names a folder, not a file",
    );
    // A folder that cannot be made (a pseudo file system) is found before any work, and the
    // folders made for the other output are removed again.
    #[cfg(target_os = "linux")]
    refused(
        &with([
            "--output",
            "luminance=/proc/warpgraph-test/{parent}_{stem}.png",
        ]),
        "cannot create the folder /proc/warpgraph-test",
    );
    // Frames that --frames leaves out are still the sequence's files.
    pictures(&dir.path().join("seq"), &["1.png", "2.png", "3.png"]);
    refused(
        &[
            "blur",
            "--input",
            "image=seq/%d.png",
            "--frames",
            "2-3",
            "--output",
            "blurred=seq/{index}.png",
        ],
        "outside --frames",
    );
    // Nothing was written by any of them.
    assert!(!dir.path().join("out").exists());
    // {parent} tells them apart.
    let o = finish(
        warpgraph()
            .current_dir(dir.path())
            .args(["batch", "blur", "--input", glob, "--dry-run", "--json"])
            .args(["--output", "blurred=out/{parent}_{stem}.png"]),
    );
    assert_ok(&o);
    assert_eq!(text(&o.stdout).lines().count(), 3);
}

/// A journal whose last line a crash cut in the middle of a character still serves: the
/// items before it are skipped, and the next line starts on a line of its own.
#[test]
fn a_journal_cut_short_by_a_crash_still_serves() {
    let dir = tempfile::tempdir().unwrap();
    pictures(&dir.path().join("photos"), &["a.png", "b.png"]);
    assert_ok(&finish(&mut blur_batch(dir.path())));
    let journal = dir.path().join("out/.warpgraph-batch.jsonl");
    let mut bytes = std::fs::read(&journal).unwrap();
    bytes.extend_from_slice(b"{\"file\":\"p\xc3");
    std::fs::write(&journal, &bytes).unwrap();
    let ev = events(&finish(&mut blur_batch(dir.path())));
    assert_eq!(count(&ev, "skipped"), 2, "{ev:?}");
    assert_ok(&finish(blur_batch(dir.path()).arg("--force")));
    let text = String::from_utf8_lossy(&std::fs::read(&journal).unwrap()).into_owned();
    let parsed = text
        .lines()
        .filter(|l| serde_json::from_str::<serde_json::Value>(l).is_ok())
        .count();
    assert_eq!(parsed, 4, "the first run's lines and --force's: {text}");
    let ev = events(&finish(&mut blur_batch(dir.path())));
    assert_eq!(count(&ev, "skipped"), 2, "{ev:?}");
}

#[test]
fn the_shards_of_a_batch_together_cover_every_item_exactly_once() {
    let dir = tempfile::tempdir().unwrap();
    let names: Vec<String> = (0..11).map(|i| format!("p{i}.png")).collect();
    let refs: Vec<&str> = names.iter().map(String::as_str).collect();
    pictures(&dir.path().join("photos"), &refs);
    let mut seen: Vec<String> = Vec::new();
    for k in 1..=4 {
        let o = finish(
            warpgraph()
                .current_dir(dir.path())
                .args([
                    "batch",
                    "blur",
                    "--input",
                    "image=photos/*.png",
                    "--dry-run",
                    "--json",
                ])
                .args(["--shard", &format!("{k}/4")]),
        );
        assert_ok(&o);
        for e in events(&o) {
            seen.push(e["item"].as_str().unwrap().to_string());
        }
    }
    let mut sorted = seen.clone();
    sorted.sort();
    sorted.dedup();
    assert_eq!(seen.len(), 11, "{seen:?}");
    assert_eq!(sorted.len(), 11, "an item in two shards: {seen:?}");

    // Two real shards into one folder, one journal: every output once.
    for k in ["1/2", "2/2"] {
        let o = finish(blur_batch(dir.path()).args(["--shard", k]));
        assert_ok(&o);
        assert!(count(&events(&o), "done") >= 5);
    }
    let journal = std::fs::read_to_string(dir.path().join("out/.warpgraph-batch.jsonl")).unwrap();
    assert_eq!(journal.lines().count(), 11, "{journal}");
    for i in 0..11 {
        assert!(dir.path().join(format!("out/p{i}_blur.png")).is_file());
    }
    let o = finish(warpgraph().current_dir(dir.path()).args([
        "batch",
        "blur",
        "--input",
        "image=photos/*.png",
        "--shard",
        "0/4",
    ]));
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("1 <= K <= N"),
        "{}",
        text(&o.stderr)
    );
}

#[test]
fn a_numbered_sequence_runs_in_frame_order_within_frames_and_names_outputs_by_frame() {
    let dir = tempfile::tempdir().unwrap();
    pictures(
        &dir.path().join("shot"),
        &[
            "0100.png",
            "0009.png",
            "0011.png",
            "0010.png",
            "0013.png",
            "notes.png",
        ],
    );
    let o = finish(
        warpgraph()
            .current_dir(dir.path())
            .args([
                "batch",
                "blur",
                "--input",
                "image=shot/%04d.png",
                "--frames",
                "10-100",
            ])
            .args(["--output", "blurred=out/f%06d.png", "--json"]),
    );
    assert_ok(&o);
    let order: Vec<String> = events(&o)
        .iter()
        .filter(|e| e["event"] == "done")
        .map(|e| e["outputs"][0].as_str().unwrap().to_string())
        .collect();
    let names: Vec<String> = order
        .iter()
        .map(|p| {
            Path::new(p)
                .file_name()
                .unwrap()
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    assert_eq!(
        names,
        ["f000010.png", "f000011.png", "f000013.png", "f000100.png"]
    );
    let err = text(&o.stderr);
    assert!(err.contains("no frame 12"), "the gap is reported: {err}");
}

/// Ctrl-C stops after the item on the GPU, leaving only whole files and a journal that
/// lists them; the same command then does the rest.
#[cfg(unix)]
#[cfg(unix)]
#[test]
fn a_rerun_removes_the_temporary_a_batch_killed_outright_left() {
    let dir = tempfile::tempdir().unwrap();
    pictures(&dir.path().join("photos"), &["a.png"]);
    let out = dir.path().join("out");
    std::fs::create_dir_all(&out).unwrap();
    // What a process killed in the middle of a write leaves: its temporary, named with its
    // process number and this host (a write in progress here gives the rest of the name).
    let mut child = Command::new("true").spawn().unwrap();
    let gone = child.id();
    child.wait().unwrap();
    let staged = warpgraph_files::StagedFile::new(&out.join("a_blur.png")).unwrap();
    let name = staged
        .path()
        .file_name()
        .unwrap()
        .to_str()
        .unwrap()
        .to_string();
    let left = name.replacen(
        &format!(".wg-{}-", std::process::id()),
        &format!(".wg-{gone}-"),
        1,
    );
    assert_ne!(left, name);
    std::fs::write(out.join(&left), b"half a file").unwrap();
    drop(staged);

    let o = finish(&mut blur_batch(dir.path()));
    assert_ok(&o);
    assert_eq!(temporaries_in(&out), Vec::<String>::new());
    assert!(out.join("a_blur.png").exists());
}

#[test]
fn an_interrupted_batch_leaves_whole_files_and_a_rerun_goes_on_where_it_stopped() {
    use std::io::{BufRead, BufReader};
    let dir = tempfile::tempdir().unwrap();
    let photos = dir.path().join("photos");
    std::fs::create_dir_all(&photos).unwrap();
    // Large enough that an item takes a while on llvmpipe.
    for i in 0..12 {
        picture(256, 192, i + 1)
            .save(photos.join(format!("{i:02}.png")))
            .unwrap();
    }
    let mut command = warpgraph();
    command
        .current_dir(dir.path())
        .args(["batch", "flow_warp", "--input", "image=photos/*.png"])
        .args(["--output", "result=out/{stem}.png", "--json"]);
    let mut child = command
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stdout = BufReader::new(child.stdout.take().unwrap());
    let mut lines = stdout.lines();
    let mut seen = Vec::new();
    for line in lines.by_ref() {
        let line = line.unwrap();
        let event: serde_json::Value = serde_json::from_str(&line).unwrap();
        let done = event["event"] == "done";
        seen.push(event);
        if done {
            // SIGTERM as a scheduler sends it; SIGINT is the same path with its own code.
            // SAFETY: signals a child process this test started.
            unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
            break;
        }
    }
    for line in lines {
        seen.push(serde_json::from_str(&line.unwrap()).unwrap());
    }
    let status = child.wait().unwrap();
    // 128 + SIGTERM, as docs/reliability.md says (it was 130 whatever the signal).
    assert_eq!(status.code(), Some(143), "{seen:?}");
    let done = count(&seen, "done");
    assert!((1..12).contains(&done), "{seen:?}");
    let summary = seen.last().unwrap();
    assert_eq!(summary["interrupted"], true, "{summary}");
    let out = dir.path().join("out");
    let files: Vec<PathBuf> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "png"))
        .collect();
    let leftovers = temporaries_in(&out);
    assert!(leftovers.is_empty(), "temporaries left: {leftovers:?}");
    assert_eq!(files.len(), done, "every finished item, and only those");
    for f in &files {
        let img = image::open(f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        assert_eq!((img.width(), img.height()), (256, 192));
    }
    let journal = std::fs::read_to_string(out.join(".warpgraph-batch.jsonl")).unwrap();
    assert_eq!(journal.lines().count(), done);

    let o = finish(&mut command);
    assert_ok(&o);
    let ev = events(&o);
    assert_eq!(
        (count(&ev, "skipped"), count(&ev, "done")),
        (done, 12 - done),
        "{ev:?}"
    );
}

fn has_ffmpeg() -> bool {
    Command::new("ffmpeg")
        .arg("-version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// A 64x48 H.264 test pattern at 10 frames a second, made by ffmpeg in `dir`.
fn test_clip(dir: &Path, name: &str, seconds: f64) {
    let made = Command::new("ffmpeg")
        .current_dir(dir)
        .args(["-v", "error", "-f", "lavfi", "-i"])
        .arg(format!("testsrc=size=64x48:rate=10:duration={seconds}"))
        .args(["-c:v", "libx264", "-pix_fmt", "yuv420p", name])
        .status()
        .unwrap();
    assert!(made.success());
}

#[test]
fn videos_in_and_out_through_ffmpeg() {
    if !has_ffmpeg() {
        eprintln!("skipped: no ffmpeg program here (`.ci/run` installs it)");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    test_clip(dir.path(), "clip.mp4", 0.8);
    let o = finish(
        warpgraph()
            .current_dir(dir.path())
            .args([
                "batch",
                "blur",
                "--input",
                "image=clip.mp4",
                "--frames",
                "2-7",
            ])
            .args([
                "--output",
                "blurred=out/blurred.mkv",
                "--output",
                "luminance=out/l%03d.png",
            ])
            .arg("--json"),
    );
    assert_ok(&o);
    assert_eq!(count(&events(&o), "done"), 6);
    for f in 2..=7 {
        assert!(
            dir.path().join(format!("out/l{f:03}.png")).is_file(),
            "frame {f}"
        );
    }
    let probe = Command::new("ffprobe")
        .args(["-v", "error", "-count_frames", "-select_streams", "v:0"])
        .args([
            "-show_entries",
            "stream=nb_read_frames,width,height",
            "-of",
            "csv=p=0",
        ])
        .arg(dir.path().join("out/blurred.mkv"))
        .output()
        .unwrap();
    assert_eq!(text(&probe.stdout).trim(), "64,48,6");
    let leftovers = temporaries_in(&dir.path().join("out"));
    assert!(leftovers.is_empty(), "{leftovers:?}");

    // Frames past the end of the video, a video with --shard: refused.
    let o = finish(
        warpgraph()
            .current_dir(dir.path())
            .args([
                "batch",
                "blur",
                "--input",
                "image=clip.mp4",
                "--frames",
                "50-60",
            ])
            .args(["--output", "blurred=f/%04d.png"]),
    );
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    assert!(
        text(&o.stderr).contains("the video has 8 frames"),
        "{}",
        text(&o.stderr)
    );
    let o = finish(
        warpgraph()
            .current_dir(dir.path())
            .args([
                "batch",
                "blur",
                "--input",
                "image=clip.mp4",
                "--shard",
                "1/2",
            ])
            .args(["--output", "blurred=sharded.mp4"]),
    );
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    assert!(text(&o.stderr).contains("every shard would write the whole video"));

    // Interrupted twice while the video is being written: the encoder is stopped before its
    // temporary is removed, so nothing is left.
    test_clip(dir.path(), "long.mp4", 6.0);
    #[cfg(unix)]
    {
        use std::io::{BufRead, BufReader};
        let mut child = warpgraph()
            .current_dir(dir.path())
            .args(["batch", "blur", "--input", "image=long.mp4", "--json"])
            .args(["--output", "blurred=twice/long.mp4"])
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
        while let Some(Ok(line)) = lines.next() {
            if line.contains("\"done\"") {
                break;
            }
        }
        // SAFETY: signals a child process this test started.
        unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
        std::thread::sleep(Duration::from_millis(20));
        // SAFETY: as above.
        unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
        drop(lines);
        assert_eq!(child.wait().unwrap().code(), Some(130));
        let left = temporaries_in(&dir.path().join("twice"));
        assert!(left.is_empty(), "{left:?}");
        assert!(!dir.path().join("twice/long.mp4").exists());
    }

    // Without the program: an error that names it, and nothing written.
    let empty = tempfile::tempdir().unwrap();
    let o = finish(
        warpgraph()
            .current_dir(dir.path())
            .env("PATH", empty.path())
            .args(["batch", "blur", "--input", "image=clip.mp4"])
            .args(["--output", "blurred=none/%03d.png"]),
    );
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    let err = text(&o.stderr);
    assert!(
        err.contains("`ffprobe` program") && err.contains("apt install ffmpeg"),
        "{err}"
    );
    assert!(!dir.path().join("none").exists());
    // Writing a video without it: refused before any item is processed.
    pictures(&dir.path().join("photos"), &["a.png", "b.png"]);
    let o = finish(
        warpgraph()
            .current_dir(dir.path())
            .env("PATH", empty.path())
            .args(["batch", "blur", "--input", "image=photos/*.png"])
            .args(["--output", "blurred=none/v.mp4"]),
    );
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    assert!(
        text(&o.stderr).contains("`ffmpeg` program"),
        "{}",
        text(&o.stderr)
    );
    assert!(!dir.path().join("none").exists());
}

/// A graph that exposes `frame` and `time` gets them from each frame of a sequence: here
/// they multiply a white image, written raw to EXR.
#[test]
fn frames_of_a_sequence_set_the_frame_and_time_parameters() {
    let dir = tempfile::tempdir().unwrap();
    let shot = dir.path().join("shot");
    std::fs::create_dir_all(&shot).unwrap();
    for f in [2, 3, 4] {
        image::RgbImage::from_pixel(8, 6, image::Rgb([255, 255, 255]))
            .save(shot.join(format!("{f}.png")))
            .unwrap();
    }
    std::fs::write(
        dir.path().join("clock.ron"),
        r#"(version: 1,
            nodes: [
                (id: "image", kind: "image_input"),
                (id: "f", kind: "arithmetic", params: {"operation": "multiply", "value": (1.0, 1.0, 1.0, 1.0)}),
                (id: "t", kind: "arithmetic", params: {"operation": "multiply", "value": (1.0, 1.0, 1.0, 1.0)}),
            ],
            edges: [(from: "image.image", to: "f.a"), (from: "image.image", to: "t.a")],
            inputs: [(name: "image", node: "image")],
            outputs: [(name: "by_frame", port: "f.output"), (name: "by_time", port: "t.output")],
            parameters: [(name: "frame", targets: ["f.gain"]), (name: "time", targets: ["t.gain"])],
        )"#,
    )
    .unwrap();
    let o = finish(
        warpgraph()
            .current_dir(dir.path())
            .args([
                "batch",
                "clock.ron",
                "--input",
                "image=shot/%d.png",
                "--fps",
                "10",
            ])
            .args([
                "--output",
                "by_frame=out/f%d.exr",
                "--output",
                "by_time=out/t%d.exr",
            ]),
    );
    assert_ok(&o);
    for (f, seconds) in [(2, 0.0f32), (3, 0.1), (4, 0.2)] {
        let read = |name: String| image::open(dir.path().join(name)).unwrap().to_rgba32f();
        let by_frame = read(format!("out/f{f}.exr"));
        let by_time = read(format!("out/t{f}.exr"));
        assert_eq!(by_frame.get_pixel(3, 3).0[0], f as f32, "frame {f}");
        assert!(
            (by_time.get_pixel(3, 3).0[0] - seconds).abs() < 1e-6,
            "frame {f}: {:?}",
            by_time.get_pixel(3, 3)
        );
    }

    // The temporally coherent graph through the command line, frame after frame.
    let o = finish(
        warpgraph()
            .current_dir(dir.path())
            .args(["batch", "flow_warp_video", "--input", "image=shot/%d.png"])
            .args(["--output", "result=video/%d.png", "--json"]),
    );
    assert_ok(&o);
    assert_eq!(count(&events(&o), "done"), 3);
}

#[cfg(target_os = "linux")]
#[test]
fn a_file_name_that_is_not_utf8_is_refused_by_a_glob_as_by_a_folder() {
    use std::os::unix::ffi::OsStrExt;
    let dir = tempfile::tempdir().unwrap();
    pictures(&dir.path().join("photos"), &["a.png"]);
    let odd = std::ffi::OsStr::from_bytes(b"b\xff.png");
    std::fs::copy(
        dir.path().join("photos/a.png"),
        dir.path().join("photos").join(odd),
    )
    .unwrap();
    // Before, the glob dropped `b\xff.png` without a word: one item, exit 0.
    for input in ["image=photos/*.png", "image=photos"] {
        let o = finish(
            warpgraph()
                .current_dir(dir.path())
                .args(["batch", "blur", "--input", input])
                .args(["--output", "blurred=out/{stem}_blur.png"]),
        );
        assert_eq!(o.status.code(), Some(2), "{input}: {}", text(&o.stderr));
        let err = text(&o.stderr);
        assert!(
            err.contains("b\u{fffd}.png: the name is not valid UTF-8"),
            "{input}: {err}"
        );
        assert!(!dir.path().join("out").exists(), "{input}");
    }
}

#[test]
fn a_journal_of_mostly_superseded_lines_is_compacted_on_rerun() {
    let dir = tempfile::tempdir().unwrap();
    pictures(&dir.path().join("photos"), &["a.png", "b.png"]);
    assert_ok(&finish(&mut blur_batch(dir.path())));
    let journal = dir.path().join("out/.warpgraph-batch.jsonl");
    let first = std::fs::read_to_string(&journal).unwrap();
    assert_eq!(first.lines().count(), 2, "{first}");
    // Many reruns with --force write the same files again and again: 20000 lines that
    // a later line supersedes, then the two live ones.
    let a_line = first.lines().next().unwrap();
    let mut grown = format!("{a_line}\n").repeat(20_000);
    grown.push_str(&first);
    std::fs::write(&journal, &grown).unwrap();
    let ev = events(&finish(&mut blur_batch(dir.path())));
    assert_eq!(count(&ev, "skipped"), 2, "still up to date: {ev:?}");
    let compacted = std::fs::read_to_string(&journal).unwrap();
    let mut lines: Vec<&str> = compacted.lines().collect();
    let mut expected: Vec<&str> = first.lines().collect();
    lines.sort_unstable();
    expected.sort_unstable();
    assert_eq!(lines, expected, "only the last line of each file is kept");
}

#[cfg(unix)]
#[test]
fn a_journal_that_is_a_link_is_refused_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    pictures(&dir.path().join("photos"), &["a.png", "b.png"]);
    std::fs::create_dir(dir.path().join("out")).unwrap();
    std::fs::write(dir.path().join("elsewhere.jsonl"), "").unwrap();
    std::os::unix::fs::symlink(
        dir.path().join("elsewhere.jsonl"),
        dir.path().join("out/.warpgraph-batch.jsonl"),
    )
    .unwrap();
    let o = finish(&mut blur_batch(dir.path()));
    // Before, every item was written, then reported failed, with exit code 1.
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    let err = text(&o.stderr);
    assert!(
        err.contains(".warpgraph-batch.jsonl") && err.contains("symbolic link"),
        "{err}"
    );
    assert_eq!(count(&events(&o), "done"), 0);
    let written: Vec<_> = std::fs::read_dir(dir.path().join("out"))
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(written, [".warpgraph-batch.jsonl"], "nothing but the link");
}

/// The temporal resume: after one frame of a sequence changes, a rerun of a graph with
/// previous-frame nodes must leave the folder as a full run over the new frames would.
#[test]
fn a_changed_frame_of_a_temporal_sequence_redoes_it_and_every_later_frame_with_history() {
    let dir = tempfile::tempdir().unwrap();
    let names: Vec<String> = (1..=6).map(|f| format!("{f:04}.png")).collect();
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    pictures(&dir.path().join("shot"), &names);
    let batch = |out: &str| {
        let mut c = warpgraph();
        c.current_dir(dir.path())
            .args(["batch", "flow_warp_video", "--input", "image=shot/%04d.png"])
            .args(["--output", &format!("result={out}/%04d.png"), "--json"]);
        c
    };
    let pixels = |path: PathBuf| image::open(&path).unwrap().to_rgb8().into_raw();
    assert_ok(&finish(&mut batch("out")));
    let before: Vec<Vec<u8>> = (1..=6)
        .map(|f| pixels(dir.path().join(format!("out/{f:04}.png"))))
        .collect();

    // Frame 3 is replaced by another picture.
    picture(48, 32, 9)
        .save(dir.path().join("shot/0003.png"))
        .unwrap();
    let o = finish(&mut batch("out"));
    assert_ok(&o);
    let ev = events(&o);
    let done: Vec<String> = ev
        .iter()
        .filter(|e| e["event"] == "done")
        .map(|e| e["outputs"][0].as_str().unwrap().to_string())
        .collect();
    let done: Vec<&str> = done.iter().map(|p| p.rsplit('/').next().unwrap()).collect();
    // Before, only 0003.png was redone (last, without history) and 0004-0006 stayed.
    assert_eq!(
        done,
        ["0003.png", "0004.png", "0005.png", "0006.png"],
        "{ev:?}"
    );
    assert_eq!(count(&ev, "skipped"), 2, "{ev:?}");

    // What a full run over the new frames makes.
    assert_ok(&finish(&mut batch("fresh")));
    for f in 1..=6 {
        let resumed = pixels(dir.path().join(format!("out/{f:04}.png")));
        let fresh = pixels(dir.path().join(format!("fresh/{f:04}.png")));
        assert!(resumed == fresh, "frame {f} differs from a full run's");
    }
    // The later frames do depend on frame 3 through the history.
    let fresh4 = pixels(dir.path().join("fresh/0004.png"));
    assert!(fresh4 != before[3], "frame 4 does not depend on frame 3");
}
