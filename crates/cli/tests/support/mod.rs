//! What the binary's tests share: the binary, the repository, output as text.
//!
//! Each test binary compiles this module and uses part of it.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

pub fn warpgraph() -> Command {
    Command::new(env!("CARGO_BIN_EXE_warpgraph"))
}

pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Whether the binary runs on OpenGL here (asked of `warpgraph info`, which follows
/// WGPU_BACKEND and falls back to GL where no Vulkan driver is installed).
pub fn runs_on_gl() -> bool {
    let o = warpgraph()
        .arg("info")
        .stdin(Stdio::null())
        .output()
        .unwrap();
    text(&o.stdout)
        .lines()
        .any(|l| l.starts_with("using:") && l.contains("(Gl,"))
}

pub fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// Runs to the end, failing the test instead of hanging if it takes more than `limit`.
pub fn finish_within(command: &mut Command, limit: Duration) -> Output {
    let mut child = command
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let started = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            return child.wait_with_output().unwrap();
        }
        if started.elapsed() > limit {
            child.kill().unwrap();
            panic!("{command:?} hung");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Names of the temporaries (`.wg-*`) left in `dir`.
pub fn temporaries_in(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(".wg-"))
        .collect()
}
