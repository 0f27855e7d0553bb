//! Comparing and confining paths that may not exist yet.

use std::path::{Component, Path, PathBuf};

use crate::builtin;

/// The folder a file is in: its parent, or `.` for a bare file name.
pub fn folder_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(folder) if !folder.as_os_str().is_empty() => folder.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// `path` made absolute against the current folder, without touching the file system. A
/// built-in path is absolute already.
pub fn absolute(path: &Path) -> PathBuf {
    if let Some(builtin) = builtin::normalize(path) {
        return builtin;
    }
    std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf())
}

/// `path` as written in a file of the folder `base`: absolute and built-in paths stand as
/// they are, others are joined to `base`. `.` and `..` of built-in paths are resolved.
pub fn resolve(base: &Path, path: &Path) -> PathBuf {
    if let Some(builtin) = builtin::normalize(path) {
        return builtin;
    }
    if path.is_absolute() {
        return path.to_path_buf();
    }
    let joined = base.join(path);
    builtin::normalize(&joined).unwrap_or(joined)
}

/// A path written in a file of the folder `from`, rewritten to name the same file from a
/// file of the folder `to`: relative where it was (and where a relative path exists),
/// absolute and built-in paths as they are. Lexical: links are not followed.
pub fn rebase(path: &Path, from: &Path, to: &Path) -> PathBuf {
    if builtin::normalize(path).is_some() || path.is_absolute() {
        return path.to_path_buf();
    }
    let target = normalize(&absolute(&from.join(path)));
    let to = normalize(&absolute(to));
    pathdiff::diff_paths(&target, &to).unwrap_or(target)
}

/// Removes `.` and resolves `..` against the component before it, without looking at the
/// file system. Leading `..` of a relative path stay. A built-in path stays built-in.
pub fn normalize(path: &Path) -> PathBuf {
    if let Some(builtin) = builtin::normalize(path) {
        return builtin;
    }
    let mut out = PathBuf::new();
    for component in path.components() {
        match component {
            Component::CurDir => {}
            Component::ParentDir => {
                let last_is_normal =
                    matches!(out.components().next_back(), Some(Component::Normal(_)));
                if last_is_normal {
                    out.pop();
                } else if !out.has_root() {
                    out.push("..");
                }
                // `/..` is `/`.
            }
            other => out.push(other),
        }
    }
    out
}

/// What a path will name once written: the longest part of it that exists, resolved by the
/// file system (links, `..` through links), followed by the rest normalised lexically.
/// Two paths that name the same file, now or after folders are created, have the same
/// identity; a hard link to a file is caught by [`same_existing_file`] instead.
pub fn identity(path: &Path) -> PathBuf {
    if let Some(builtin) = builtin::normalize(path) {
        return builtin;
    }
    let path = absolute(path);
    let components: Vec<Component> = path.components().collect();
    for split in (1..=components.len()).rev() {
        let head: PathBuf = components[..split].iter().collect();
        if let Ok(resolved) = head.canonicalize() {
            let tail: PathBuf = components[split..].iter().collect();
            return normalize(&resolved.join(tail));
        }
    }
    normalize(&path)
}

/// Whether `path` names an existing regular file (links followed), built-in or not.
pub fn is_file(path: &Path) -> bool {
    if builtin::is_builtin(path) {
        return match builtin::on_disk(path) {
            Some(disk) => disk.is_file(),
            None => matches!(builtin::embedded(path), builtin::Embedded::File(_)),
        };
    }
    path.is_file()
}

/// Whether two paths are one existing file, through links of either kind.
pub fn same_existing_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        match (std::fs::metadata(a), std::fs::metadata(b)) {
            (Ok(x), Ok(y)) => x.dev() == y.dev() && x.ino() == y.ino(),
            _ => false,
        }
    }
    #[cfg(not(unix))]
    {
        match (a.canonicalize(), b.canonicalize()) {
            (Ok(x), Ok(y)) => x == y,
            _ => false,
        }
    }
}

/// Whether `a` and `b` name one file: the same identity, or one existing file.
pub fn same_file(a: &Path, b: &Path) -> bool {
    identity(a) == identity(b) || same_existing_file(a, b)
}

/// Whether `folder` exists as a folder or can be created: its nearest existing ancestor
/// must be a folder (not a file, a device or a link to nothing).
pub fn creatable_folder(folder: &Path) -> Result<(), String> {
    if builtin::is_builtin(folder) {
        return Err(format!(
            "{} is a built-in folder: built-in files are read-only",
            folder.display()
        ));
    }
    let mut current = absolute(folder);
    loop {
        match std::fs::metadata(&current) {
            Ok(meta) if meta.is_dir() => return Ok(()),
            Ok(meta) => {
                return Err(if current == absolute(folder) {
                    format!(
                        "{} is {}, not a folder",
                        folder.display(),
                        crate::describe_kind(&meta)
                    )
                } else {
                    format!(
                        "{} cannot be created: {} is {}",
                        folder.display(),
                        current.display(),
                        crate::describe_kind(&meta)
                    )
                });
            }
            Err(_) => {
                if !current.pop() {
                    return Err(format!("{} cannot be created", folder.display()));
                }
            }
        }
    }
}

/// A path that leaves the folder it must stay in.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("`{}` {reason} {}", written.display().to_string().replace('\0', "\\0"), folder.display())]
pub struct Escape {
    /// The path as written in the file.
    pub written: PathBuf,
    /// The folder the path must stay in.
    pub folder: PathBuf,
    /// How it leaves, as words placed between the two paths in the message (`leaves`).
    pub reason: &'static str,
}

/// `relative` resolved inside `folder`. An absolute path, or one that leaves `folder` (by
/// `..` or through a link), is refused unless `allow_outside`; then it resolves against
/// `folder` as written.
pub fn confine(folder: &Path, relative: &Path, allow_outside: bool) -> Result<PathBuf, Escape> {
    let escape = |reason| Escape {
        written: relative.to_path_buf(),
        folder: folder.to_path_buf(),
        reason,
    };
    if relative.as_os_str().as_encoded_bytes().contains(&0) {
        return Err(escape(
            "holds a NUL byte, which no file name can: nothing is written in",
        ));
    }
    let joined = normalize(&folder.join(relative));
    if allow_outside {
        return Ok(joined);
    }
    if relative.is_absolute() || relative.has_root() {
        return Err(escape("is an absolute path, outside"));
    }
    if !identity(&joined).starts_with(identity(folder)) {
        return Err(escape("leaves"));
    }
    Ok(joined)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalize_resolves_dots_lexically() {
        assert_eq!(normalize(Path::new("a/./b/../c")), PathBuf::from("a/c"));
        assert_eq!(
            normalize(Path::new("../x/../../y")),
            PathBuf::from("../../y")
        );
        assert_eq!(normalize(Path::new("/../a")), PathBuf::from("/a"));
        assert_eq!(
            normalize(Path::new("d.png/../a.png")),
            PathBuf::from("a.png")
        );
    }

    #[test]
    fn identity_sees_through_folders_that_do_not_exist_yet() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a.png");
        let b = dir.path().join("new/deeper/../../a.png");
        assert_eq!(identity(&a), identity(&b));
        assert!(same_file(&a, &b));
    }

    #[test]
    fn confine_refuses_escapes_and_accepts_inner_paths() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        assert!(confine(&out, Path::new("x/y.png"), false).is_ok());
        assert!(confine(&out, Path::new("x/../y.png"), false).is_ok());
        assert!(confine(&out, Path::new("../photo.png"), false).is_err());
        assert!(confine(&out, Path::new("/tmp/photo.png"), false).is_err());
        assert!(confine(&out, Path::new("../photo.png"), true).is_ok());
        let nul = confine(&out, Path::new("x\0.png"), false).unwrap_err();
        assert!(
            nul.to_string().contains("`x\\0.png` holds a NUL byte"),
            "{nul}"
        );
    }

    #[cfg(unix)]
    #[test]
    fn confine_refuses_an_escape_through_a_link() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        std::fs::create_dir(&out).unwrap();
        std::os::unix::fs::symlink(dir.path(), out.join("up")).unwrap();
        assert!(confine(&out, Path::new("up/photo.png"), false).is_err());
    }
}
