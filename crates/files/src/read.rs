//! Checked reads: regular files only, never more than the role's cap.

use std::fs::File;
use std::io::Read;
use std::path::Path;

use crate::{FileError, FileRole, describe};

/// Opens `path` for reading if it is a regular file (links followed) no larger than the
/// role's cap, and returns it with its size. The check is made on the opened file itself,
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

/// The whole content of a regular file, within the role's cap (checked again while
/// reading, for a file that grows).
pub fn read_bytes(path: &Path, role: FileRole) -> Result<Vec<u8>, FileError> {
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
