//! Embeds the project's standard files (`nodes/`, `shaders/`, `graphs/`, `samples/`) in the
//! crate: writes `$OUT_DIR/files.rs`, a sorted table of `(path, include_bytes!(..))`, so
//! that a binary copied anywhere, or installed with `cargo install`, carries them.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The folders embedded, relative to the checkout.
const FOLDERS: [&str; 4] = ["nodes", "shaders", "graphs", "samples"];

fn main() {
    let crate_dir = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").expect("set by cargo"));
    let checkout = crate_dir
        .join("../..")
        .canonicalize()
        .expect("the crate sits two folders below the checkout");
    let mut files = Vec::new();
    for folder in FOLDERS {
        let dir = checkout.join(folder);
        // A folder given to rerun-if-changed is scanned whole: any file added, removed or
        // edited under it re-embeds.
        println!("cargo::rerun-if-changed={}", dir.display());
        collect(&dir, &checkout, &mut files);
    }
    files.sort();
    let mut out = String::from(
        "/// Every embedded file: its path below the checkout, with `/`, and its bytes; \
         sorted by path.\npub static FILES: &[(&str, &[u8])] = &[\n",
    );
    for (relative, absolute) in &files {
        writeln!(out, "    ({relative:?}, include_bytes!({absolute:?})),").expect("to a String");
    }
    out.push_str("];\n\n/// The checkout this crate was built from.\n");
    writeln!(
        out,
        "pub const CHECKOUT: &str = {:?};",
        checkout.display().to_string()
    )
    .expect("to a String");
    let target = PathBuf::from(std::env::var_os("OUT_DIR").expect("set by cargo")).join("files.rs");
    std::fs::write(&target, out).expect("OUT_DIR is writable");
}

/// Every regular file under `dir` (hidden files and editors' backups left out), as (path
/// relative to `checkout` with `/`, absolute path).
fn collect(dir: &Path, checkout: &Path, files: &mut Vec<(String, String)>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.starts_with('.') || name.ends_with('~') {
            continue;
        }
        let Ok(file_type) = entry.file_type() else {
            continue;
        };
        if file_type.is_dir() {
            collect(&path, checkout, files);
        } else if file_type.is_file() {
            let relative = path
                .strip_prefix(checkout)
                .expect("under the checkout")
                .components()
                .map(|c| c.as_os_str().to_string_lossy().into_owned())
                .collect::<Vec<_>>()
                .join("/");
            files.push((relative, path.display().to_string()));
        }
    }
}
