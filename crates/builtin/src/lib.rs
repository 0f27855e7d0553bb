//! The files warpgraph ships: the node library (`nodes/`), its shaders (`shaders/`, with
//! `lib/`), the graphs (`graphs/`) and the sample images (`samples/`), embedded in every
//! binary at build time, so that a copied or installed binary needs nothing beside it.
//!
//! They are named by paths below the checkout (`graphs/flow_warp.ron`); users write them
//! as `builtin:graphs/flow_warp.ron` (`warpgraph-files` reads those). A binary that runs
//! from the checkout it was built in reads the checkout's files instead
//! ([`Location::Checkout`]), so that contributors' edits show at once and hot reload works.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

mod generated {
    include!(concat!(env!("OUT_DIR"), "/files.rs"));
}

/// Every embedded file, as (path below the checkout, bytes), sorted by path.
pub fn files() -> &'static [(&'static str, &'static [u8])] {
    generated::FILES
}

/// The embedded file at `path` (`nodes/resize.ron`), if there is one.
pub fn file(path: &str) -> Option<&'static [u8]> {
    let files = files();
    files
        .binary_search_by(|(p, _)| (*p).cmp(path))
        .ok()
        .map(|i| files[i].1)
}

/// Whether `path` is a folder of embedded files (`""` is the root).
pub fn is_folder(path: &str) -> bool {
    let path = path.trim_end_matches('/');
    path.is_empty() || files().iter().any(|(p, _)| folder_of(p, path).is_some())
}

/// The embedded files directly in `folder`, by path, sorted.
pub fn files_in(folder: &str) -> Vec<&'static str> {
    let folder = folder.trim_end_matches('/');
    files()
        .iter()
        .filter(|(p, _)| folder_of(p, folder).is_some_and(|rest| !rest.contains('/')))
        .map(|(p, _)| *p)
        .collect()
}

/// What follows `folder/` in `path`, if `path` is below `folder`.
fn folder_of<'a>(path: &'a str, folder: &str) -> Option<&'a str> {
    if folder.is_empty() {
        return Some(path);
    }
    path.strip_prefix(folder)?.strip_prefix('/')
}

/// Where the standard files are read from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Location {
    /// From the checkout the binary was built in, on disk: the binary runs from that
    /// checkout's `target/` folder and the checkout still has `nodes/`.
    Checkout(PathBuf),
    /// From the copies embedded in the binary.
    Embedded,
}

impl Location {
    /// Checkout files for a binary inside the checkout's `target/` (a contributor's
    /// `cargo run` or `cargo test`), embedded copies otherwise (installed, copied, or after
    /// the checkout moved). `WARPGRAPH_BUILTIN=embedded` asks for the embedded copies
    /// anywhere.
    pub fn current() -> &'static Location {
        static LOCATION: OnceLock<Location> = OnceLock::new();
        LOCATION.get_or_init(|| {
            if std::env::var_os("WARPGRAPH_BUILTIN").is_some_and(|v| v == "embedded") {
                return Location::Embedded;
            }
            let checkout = Path::new(generated::CHECKOUT);
            let runs_from_checkout = std::env::current_exe()
                .and_then(|exe| exe.canonicalize())
                .is_ok_and(|exe| exe.starts_with(checkout.join("target")));
            if runs_from_checkout && checkout.join("nodes").is_dir() {
                Location::Checkout(checkout.to_path_buf())
            } else {
                Location::Embedded
            }
        })
    }

    /// In a sentence, for `warpgraph info` and the editor.
    pub fn describe(&self) -> String {
        match self {
            Location::Checkout(root) => format!(
                "the files of the checkout {} (this binary runs from its target/ folder; \
                 WARPGRAPH_BUILTIN=embedded uses the embedded copies)",
                root.display()
            ),
            Location::Embedded => {
                format!("embedded in this binary ({} files)", generated::FILES.len())
            }
        }
    }
}

/// The checkout the embedded files were taken from.
pub fn built_from() -> &'static Path {
    Path::new(generated::CHECKOUT)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_is_sorted_and_holds_every_folder() {
        assert!(files().windows(2).all(|w| w[0].0 < w[1].0));
        for folder in ["nodes", "shaders", "shaders/lib", "graphs", "samples"] {
            assert!(is_folder(folder), "{folder}");
            assert!(!files_in(folder).is_empty(), "{folder}");
        }
        assert!(!is_folder("graphs/flow_warp.ron"));
        assert!(file("graphs/flow_warp.ron").is_some());
        assert!(file("graphs").is_none());
        assert!(files_in("shaders").iter().all(|p| !p.contains("lib/")));
    }

    #[test]
    fn every_embedded_file_is_the_checkout_file_byte_for_byte() {
        // The build script re-embeds on any change below the four folders; this catches a
        // table that went stale anyway, and a file the walk missed.
        let root = built_from();
        for (path, bytes) in files() {
            let on_disk = std::fs::read(root.join(path)).unwrap();
            assert_eq!(&on_disk[..], *bytes, "{path}");
        }
        for folder in ["nodes", "graphs", "shaders/lib"] {
            let on_disk = std::fs::read_dir(root.join(folder))
                .unwrap()
                .filter_map(|e| e.ok())
                .filter(|e| e.path().is_file())
                .count();
            assert_eq!(on_disk, files_in(folder).len(), "{folder}");
        }
    }
}
