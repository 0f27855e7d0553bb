//! Checked reads: regular files only, never more than the role's cap.

use std::fs::File;
use std::io::Read;
use std::path::Path;

use crate::{FileError, FileRole, builtin, describe};

/// Opens `path` for reading if it is a regular file (links followed) no larger than the
/// role's cap, and returns it with its size. Built-in files are not files to open: they
/// are read with [`read_bytes`]. The check is made on the opened file itself,
/// so nothing can be swapped in between; on Unix the open does not block, so a FIFO is
/// refused instead of waiting for a writer.
pub fn open_regular(path: &Path, role: FileRole) -> Result<(File, u64), FileError> {
    let file = open_nonblocking(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => FileError::Missing {
            path: path.to_path_buf(),
            role,
        },
        _ => FileError::io(path, e),
    })?;
    let meta = file.metadata().map_err(|e| FileError::io(path, e))?;
    if !meta.is_file() {
        return Err(FileError::NotRegular {
            path: path.to_path_buf(),
            found: describe(meta.file_type()),
        });
    }
    if meta.len() > role.cap() {
        return Err(FileError::TooLarge {
            path: path.to_path_buf(),
            role,
            size: meta.len(),
        });
    }
    Ok((file, meta.len()))
}

#[cfg(unix)]
fn open_nonblocking(path: &Path) -> std::io::Result<File> {
    use std::os::unix::fs::OpenOptionsExt;
    std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK | libc::O_NOCTTY)
        .open(path)
}

#[cfg(not(unix))]
fn open_nonblocking(path: &Path) -> std::io::Result<File> {
    File::open(path)
}

/// Whether `path` could be read as a `role`: a regular file within the cap, or a built-in
/// file. Nothing is read.
pub fn check_readable(path: &Path, role: FileRole) -> Result<(), FileError> {
    if builtin::is_builtin(path) {
        return match builtin::on_disk(path) {
            Some(disk) => open_regular(&disk, role).map(|_| ()),
            None => embedded(path, role).map(|_| ()),
        };
    }
    open_regular(path, role).map(|_| ())
}

/// An embedded built-in file, checked as a file on disk would be.
fn embedded(path: &Path, role: FileRole) -> Result<&'static [u8], FileError> {
    match builtin::embedded(path) {
        builtin::Embedded::File(bytes) if bytes.len() as u64 > role.cap() => {
            Err(FileError::TooLarge {
                path: path.to_path_buf(),
                role,
                size: bytes.len() as u64,
            })
        }
        builtin::Embedded::File(bytes) => Ok(bytes),
        builtin::Embedded::Folder => Err(FileError::NotRegular {
            path: path.to_path_buf(),
            found: "a folder",
        }),
        builtin::Embedded::Missing => Err(FileError::Missing {
            path: path.to_path_buf(),
            role,
        }),
    }
}

/// The whole content of a regular file, within the role's cap (checked again while
/// reading, for a file that grows). Built-in paths read the shipped files.
pub fn read_bytes(path: &Path, role: FileRole) -> Result<Vec<u8>, FileError> {
    if builtin::is_builtin(path) {
        return match builtin::on_disk(path) {
            Some(disk) => read_bytes(&disk, role),
            None => embedded(path, role).map(<[u8]>::to_vec),
        };
    }
    let (file, size) = open_regular(path, role)?;
    let mut bytes = Vec::with_capacity(size as usize);
    file.take(role.cap() + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| FileError::io(path, e))?;
    if bytes.len() as u64 > role.cap() {
        return Err(FileError::TooLarge {
            path: path.to_path_buf(),
            role,
            size: bytes.len() as u64,
        });
    }
    Ok(bytes)
}

/// Calls `each` with every line of a regular file within the role's cap (without its
/// newline), read a buffer at a time: memory stays bounded whatever the file's size. A
/// line longer than `max_line` bytes (garbage, or no newline at all) is passed cut to
/// `max_line` bytes; the rest of it is skipped.
pub fn read_lines(
    path: &Path,
    role: FileRole,
    max_line: usize,
    mut each: impl FnMut(&[u8]),
) -> Result<(), FileError> {
    use std::io::BufRead;
    let (file, _) = open_regular(path, role)?;
    let mut reader = std::io::BufReader::new(file.take(role.cap()));
    let mut line = Vec::new();
    let mut cut = false;
    loop {
        let buffer = reader.fill_buf().map_err(|e| FileError::io(path, e))?;
        if buffer.is_empty() {
            if !line.is_empty() {
                each(&line);
            }
            return Ok(());
        }
        let (taken, ends) = match buffer.iter().position(|b| *b == b'\n') {
            Some(at) => (at + 1, true),
            None => (buffer.len(), false),
        };
        let text = &buffer[..if ends { taken - 1 } else { taken }];
        if !cut {
            let room = max_line - line.len();
            line.extend_from_slice(&text[..text.len().min(room)]);
            cut = text.len() > room;
        }
        reader.consume(taken);
        if ends {
            each(&line);
            line.clear();
            cut = false;
        }
    }
}

/// A text file as UTF-8, without a leading byte-order mark; invalid UTF-8 is reported with
/// the line and column of the first bad byte.
pub fn read_text(path: &Path, role: FileRole) -> Result<String, FileError> {
    let bytes = read_bytes(path, role)?;
    let bytes = bytes
        .strip_prefix(b"\xEF\xBB\xBF")
        .map(<[u8]>::to_vec)
        .unwrap_or(bytes);
    String::from_utf8(bytes).map_err(|e| {
        let valid = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let text = std::str::from_utf8(valid).expect("the prefix is valid");
        let line = text.matches('\n').count() + 1;
        let column = text.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
        FileError::NotUtf8 {
            path: path.to_path_buf(),
            line,
            column,
        }
    })
}

/// The regular files directly in `dir` (links followed), sorted; built-in folders list the
/// shipped files.
pub fn files_in(dir: &Path) -> Result<Vec<std::path::PathBuf>, FileError> {
    if builtin::is_builtin(dir) && builtin::on_disk(dir).is_none() {
        return builtin::files_in(dir).ok_or_else(|| FileError::Missing {
            path: dir.to_path_buf(),
            role: FileRole::Folder,
        });
    }
    let disk = builtin::on_disk(dir).unwrap_or_else(|| dir.to_path_buf());
    let entries = std::fs::read_dir(&disk).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => FileError::Missing {
            path: dir.to_path_buf(),
            role: FileRole::Folder,
        },
        _ => FileError::io(dir, e),
    })?;
    let mut files: Vec<std::path::PathBuf> = entries
        .filter_map(|e| e.ok())
        .map(|e| dir.join(e.file_name()))
        .filter(|p| crate::paths::is_file(p))
        .map(|p| builtin::normalize(&p).unwrap_or(p))
        .collect();
    files.sort();
    Ok(files)
}
