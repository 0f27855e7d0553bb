//! What the binary's tests share: the binary, the repository, output as text.

use std::path::{Path, PathBuf};
use std::process::Command;

pub fn warpgraph() -> Command {
    Command::new(env!("CARGO_BIN_EXE_warpgraph"))
}

pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

pub fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}
