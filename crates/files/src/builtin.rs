//! Paths of the files warpgraph ships: `builtin:graphs/flow_warp.ron`. They read from the
//! copies embedded in the binary, or from the checkout a contributor's build runs in
//! ([`warpgraph_builtin::Location`]); they are never written.

use std::path::{Component, Path, PathBuf};

pub use warpgraph_builtin::{Location, built_from};

/// What built-in paths start with.
pub const SCHEME: &str = "builtin:";

/// Whether `path` is written as a built-in path.
pub fn is_builtin(path: &Path) -> bool {
    path.as_os_str()
        .as_encoded_bytes()
        .starts_with(SCHEME.as_bytes())
}

/// The path below the checkout that a built-in path names, with `.` and `..` resolved and
/// `/` as separator; `None` for other paths, and for a built-in path that climbs above the
/// root (which names nothing).
pub fn inner(path: &Path) -> Option<String> {
    let text = path.to_str()?.strip_prefix(SCHEME)?;
    let mut parts: Vec<&str> = Vec::new();
    for component in Path::new(text).components() {
        match component {
            Component::Normal(part) => parts.push(part.to_str()?),
            Component::ParentDir => {
                parts.pop()?;
            }
            Component::CurDir | Component::RootDir | Component::Prefix(_) => {}
        }
    }
    Some(parts.join("/"))
}

/// The built-in path of `inner` (`graphs/flow_warp.ron` gives `builtin:graphs/flow_warp.ron`).
pub fn path(inner: &str) -> PathBuf {
    PathBuf::from(format!("{SCHEME}{}", inner.trim_start_matches('/')))
}

/// `path` in its shortest spelling, if it is a built-in path: `builtin:graphs/../samples/a`
/// is `builtin:samples/a`. A path that climbs above the root is kept as written, and reads
/// of it fail.
pub fn normalize(path: &Path) -> Option<PathBuf> {
    if !is_builtin(path) {
        return None;
    }
    Some(inner(path).map_or_else(|| path.to_path_buf(), |i| self::path(&i)))
}

/// Where a built-in file is on disk, when the files are read from a checkout.
pub fn on_disk(path: &Path) -> Option<PathBuf> {
    match Location::current() {
        Location::Checkout(root) => inner(path).map(|i| root.join(i)),
        Location::Embedded => None,
    }
}

/// The bytes of an embedded file, or whether it is a folder.
pub(crate) enum Embedded {
    File(&'static [u8]),
    Folder,
    Missing,
}

pub(crate) fn embedded(path: &Path) -> Embedded {
    match inner(path) {
        Some(i) => match warpgraph_builtin::file(&i) {
            Some(bytes) => Embedded::File(bytes),
            None if warpgraph_builtin::is_folder(&i) => Embedded::Folder,
            None => Embedded::Missing,
        },
        None => Embedded::Missing,
    }
}

/// The embedded files directly in a built-in folder, as built-in paths, sorted; `None` if
/// it is not one. [`crate::files_in`] lists any folder, built-in files read from a
/// checkout included.
pub(crate) fn files_in(folder: &Path) -> Option<Vec<PathBuf>> {
    let i = inner(folder)?;
    if !warpgraph_builtin::is_folder(&i) {
        return None;
    }
    Some(
        warpgraph_builtin::files_in(&i)
            .into_iter()
            .map(path)
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn built_in_paths_resolve_dots_without_leaving_the_root() {
        assert_eq!(
            inner(Path::new("builtin:graphs/../samples/./coffee.png")).as_deref(),
            Some("samples/coffee.png")
        );
        assert_eq!(inner(Path::new("builtin:/nodes")).as_deref(), Some("nodes"));
        assert_eq!(inner(Path::new("builtin:graphs/../../etc/passwd")), None);
        assert_eq!(inner(Path::new("graphs/flow_warp.ron")), None);
        assert_eq!(
            normalize(&Path::new("builtin:graphs").join("../samples/coffee.png")),
            Some(PathBuf::from("builtin:samples/coffee.png"))
        );
    }
}
