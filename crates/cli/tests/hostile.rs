//! The attack graphs of `attacks/` (written by `attacks/make.py`): each once made the binary
//! write outside its output folder, hang, or grow without bound. Every command that takes a
//! graph (`validate`, `run`, `batch`, `batch --dry-run`) now refuses them at once, with a
//! message naming what is at fault, and writes nothing.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::Duration;

mod support;

use support::{repo, text, warpgraph};

fn finish(command: &mut Command) -> Output {
    support::finish_within(command, Duration::from_secs(60))
}

fn attack(name: &str) -> String {
    std::fs::read_to_string(repo().join("crates/cli/tests/attacks").join(name)).unwrap()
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

/// Every file under `dir`, relative to it.
fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut found = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(at) = stack.pop() {
        for entry in std::fs::read_dir(&at).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else {
                found.push(path.strip_prefix(dir).unwrap().to_path_buf());
            }
        }
    }
    found.sort();
    found
}

/// A work folder `work/` holding the graph `g.ron` and a photograph, with the output folder
/// `work/a/b/out` two levels down, so that `../../escape` lands in `work/a`.
struct Scene {
    dir: tempfile::TempDir,
}

impl Scene {
    fn new(graph: &str) -> Scene {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("g.ron"), graph).unwrap();
        std::fs::create_dir_all(dir.path().join("photos")).unwrap();
        std::fs::copy(
            repo().join("samples/coffee.png"),
            dir.path().join("photos/one.png"),
        )
        .unwrap();
        std::fs::create_dir_all(dir.path().join("a/b")).unwrap();
        Scene { dir }
    }

    fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    fn command(&self, args: &[&str]) -> Command {
        let mut c = warpgraph();
        c.current_dir(self.dir.path()).args(args);
        c
    }

    /// The four ways a graph is taken, each with its output folder `a/b/out`.
    fn every_command(&self) -> Vec<(&'static str, Command)> {
        let out = ["--out-dir", "a/b/out"];
        let batch = ["batch", "g.ron", "--input", "image=photos/*.png"];
        vec![
            (
                "validate",
                self.command(&[&["validate", "g.ron"][..], &out].concat()),
            ),
            ("run", self.command(&[&["run", "g.ron"][..], &out].concat())),
            ("batch", self.command(&[&batch[..], &out].concat())),
            (
                "batch --dry-run",
                self.command(&[&batch[..], &out, &["--dry-run"]].concat()),
            ),
        ]
    }
}

/// `name` runs once in every command: refused with `needle`, and the scene's files are
/// exactly what they were (the victim's bytes included).
fn refused_everywhere(scene: &Scene, needle: &str) {
    let before = files_under(scene.dir.path());
    for (what, mut command) in scene.every_command() {
        let o = finish(&mut command);
        assert_refused(&o, needle);
        assert_eq!(
            files_under(scene.dir.path()),
            before,
            "`{what}` wrote something"
        );
    }
}

#[test]
fn an_output_name_that_climbs_out_of_the_folder_is_refused_by_every_command() {
    let scene = Scene::new(&attack("output_name_parent.ron"));
    let victim = scene.path("a/escape.png");
    std::fs::write(&victim, b"precious").unwrap();
    refused_everywhere(
        &scene,
        "graph output \"../../escape\": not a valid output name",
    );
    assert_eq!(std::fs::read(&victim).unwrap(), b"precious");
}

#[test]
fn an_absolute_output_name_is_refused_by_every_command() {
    let victim_dir = tempfile::tempdir().unwrap();
    let victim = victim_dir.path().join("precious.png");
    std::fs::write(&victim, b"precious").unwrap();
    let graph = attack("output_name_absolute.ron")
        .replace("/tmp/warpgraph-attack", victim_dir.path().to_str().unwrap());
    let scene = Scene::new(&graph);
    refused_everywhere(&scene, "path separator");
    assert_eq!(std::fs::read(&victim).unwrap(), b"precious");
    assert_eq!(
        files_under(victim_dir.path()),
        [PathBuf::from("precious.png")]
    );
}

#[test]
fn an_output_name_with_a_terminal_escape_is_refused_and_not_echoed_raw() {
    let graph = attack("output_name_parent.ron").replace("../../escape", "\\u{1b}]0;TITLE\\u{7}");
    let scene = Scene::new(&graph);
    refused_everywhere(&scene, "control character");
    for (_, mut command) in scene.every_command() {
        let o = finish(&mut command);
        assert!(!o.stderr.contains(&0x1b), "{:?}", text(&o.stderr));
    }
}

#[test]
fn exponentially_nested_groups_are_refused_before_they_expand() {
    // 15 levels of 4 uses each: 2.7e8 nodes. `validate` said "valid"; `run` grew by 50 MB/s.
    let scene = Scene::new(&attack("nested_groups.ron"));
    refused_everywhere(&scene, "expand to");
    let o = finish(&mut scene.command(&["validate", "g.ron"]));
    assert!(
        text(&o.stderr).contains("more than the 100000 a graph may have"),
        "{}",
        text(&o.stderr)
    );
}

#[test]
fn a_group_that_uses_itself_is_named_as_such() {
    // It was reported as an unknown node kind.
    let scene = Scene::new(&attack("self_recursive_group.ron"));
    refused_everywhere(&scene, "group `loop`: it uses itself (loop -> loop)");
    let o = finish(&mut scene.command(&["validate", "g.ron"]));
    assert!(
        !text(&o.stderr).contains("unknown node kind"),
        "{}",
        text(&o.stderr)
    );
}

#[test]
fn an_image_output_inside_a_group_is_refused() {
    // It was never checked, nor written; `validate` said "valid".
    let victim_dir = tempfile::tempdir().unwrap();
    let graph = attack("group_image_output.ron")
        .replace("/tmp/warpgraph-attack", victim_dir.path().to_str().unwrap());
    let scene = Scene::new(&graph);
    refused_everywhere(&scene, "a group cannot write files");
    assert!(files_under(victim_dir.path()).is_empty());
}

#[cfg(target_os = "linux")]
#[test]
fn control_characters_in_file_names_reach_the_terminal_escaped() {
    // A photograph named to retitle the terminal (ESC ] 0 ; ... BEL), processed by a batch
    // that names each item in its report lines and in its error.
    let scene = Scene::new(&attack("output_name_parent.ron").replace("../../escape", "ok"));
    let evil = scene.path("photos/\u{1b}]0;TITLE\u{7}.png");
    std::fs::rename(scene.path("photos/one.png"), &evil).unwrap();
    for args in [
        // Its report line per item, on standard error.
        &[
            "batch",
            "g.ron",
            "--input",
            "image=photos/*.png",
            "--out-dir",
            "out",
        ][..],
        // An output template that does not exist as a folder: the error names the item.
        &[
            "batch",
            "g.ron",
            "--input",
            "image=photos/*.png",
            "--output",
            "ok=/dev/null/{stem}.png",
        ][..],
    ] {
        let o = finish(&mut scene.command(args));
        let err = text(&o.stderr);
        assert!(!o.stderr.contains(&0x1b), "{args:?}: {err:?}");
        assert!(!o.stderr.contains(&0x07), "{args:?}: {err:?}");
        assert!(err.contains("\\u{1b}]0;TITLE\\u{7}"), "{args:?}: {err}");
    }
}
