//! Atomic writes that keep what the user made of the file: its links and its mode.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::{FileError, cleanup, describe};

/// Writes `bytes` to `path` so that readers see either the old file or the whole new one.
///
/// - A symbolic link is written through: the file it points to is replaced, the link stays.
/// - An existing file must be a regular file; its permissions are kept.
/// - A file with more than one hard link is rewritten in place once the new content is
///   safely on disk beside it (a rename would detach this name from the other links); see
///   [`write_atomic_with`] for results, which detach instead.
/// - The temporary has a short random name created exclusively (`O_EXCL`), so a link placed
///   in advance is never followed and a target name of any allowed length works.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), FileError> {
    write_atomic_with(path, bytes, HardLinks::Keep)
}

/// What to do when the file being replaced has other hard links.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HardLinks {
    /// Rewrite it in place, so that every link sees the new content: for documents the
    /// user edits (graphs, settings), which are small. Interruption waits for the rewrite
    /// to finish, so the file is never left half written.
    Keep,
    /// Replace this name only; the other links keep the old content. For results: a link
    /// planted in an output folder must not carry a write to a file outside it.
    Detach,
}

/// [`write_atomic`] with a choice for files that have other hard links.
pub fn write_atomic_with(
    path: &Path,
    bytes: &[u8],
    hard_links: HardLinks,
) -> Result<(), FileError> {
    let (target, existing) = writable_target(path)?;
    let mut temp = listed_temporary(&crate::paths::folder_of(&target), ".tmp")
        .map_err(|e| FileError::io(path, e))?;
    let temp_path = temp.path().to_path_buf();
    let result = (|| {
        temp.write_all(bytes)?;
        temp.as_file().sync_all()?;
        match &existing {
            Some(meta) if links(meta) > 1 && hard_links == HardLinks::Keep => {
                cleanup::uninterrupted(|| {
                    let mut file = std::fs::OpenOptions::new()
                        .write(true)
                        .truncate(true)
                        .open(&target)?;
                    file.write_all(bytes)?;
                    file.sync_all()
                })
            }
            Some(meta) => {
                std::fs::set_permissions(&temp_path, meta.permissions())?;
                temp.persist(&target).map(drop).map_err(|e| e.error)
            }
            None => temp.persist(&target).map(drop).map_err(|e| e.error),
        }
    })();
    // Whatever happened, the temporary is gone now: renamed, or removed when `temp` dropped.
    cleanup::unlist(&temp_path);
    result.map_err(|e| FileError::io(path, e))
}

/// Where a write to `path` goes (links followed) and what is there now: refused for a
/// built-in path and for anything but a regular file.
fn writable_target(path: &Path) -> Result<(PathBuf, Option<std::fs::Metadata>), FileError> {
    if crate::builtin::is_builtin(path) {
        return Err(FileError::Refused {
            path: path.to_path_buf(),
            reason: "built-in files are read-only; write a copy elsewhere".into(),
        });
    }
    let target = resolve_link(path)?;
    let existing = match std::fs::metadata(&target) {
        Ok(meta) if !meta.is_file() => {
            return Err(FileError::NotRegular {
                path: path.to_path_buf(),
                found: describe(meta.file_type()),
            });
        }
        Ok(meta) => Some(meta),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
        Err(e) => return Err(FileError::io(path, e)),
    };
    Ok((target, existing))
}

/// An empty temporary with a short random name (`.wg-PID-HOST-XXXXXXXX` and `suffix`, the
/// writing process and its host: [`remove_orphaned_temporaries`]), created exclusively in
/// `dir` and listed for removal on interruption (the caller unlists it). A new file gets
/// the usual mode, 0666 less the umask (a temporary would be 0600).
fn listed_temporary(dir: &Path, suffix: &str) -> std::io::Result<tempfile::NamedTempFile> {
    cleanup::create_listed(|| {
        let mut builder = tempfile::Builder::new();
        let prefix = format!(
            "{TEMPORARY_PREFIX}{}-{:08x}-",
            std::process::id(),
            host_tag()
        );
        builder.prefix(&prefix).suffix(suffix).rand_bytes(8);
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            builder.permissions(std::fs::Permissions::from_mode(0o666));
        }
        let temp = builder.tempfile_in(dir)?;
        let p = temp.path().to_path_buf();
        Ok((temp, p))
    })
}

/// How every temporary of an atomic write begins.
const TEMPORARY_PREFIX: &str = ".wg-";

/// A short tag of this machine's host name, in temporaries' names: a process number means
/// something only on its own host (an output folder may be shared between machines).
fn host_tag() -> u32 {
    #[cfg(unix)]
    let name = {
        let mut buffer = [0u8; 256];
        // SAFETY: the buffer is valid for its length; gethostname writes at most that.
        let ok = unsafe { libc::gethostname(buffer.as_mut_ptr().cast(), buffer.len()) } == 0;
        let end = buffer.iter().position(|b| *b == 0).unwrap_or(buffer.len());
        if ok {
            buffer[..end].to_vec()
        } else {
            Vec::new()
        }
    };
    #[cfg(not(unix))]
    let name = std::env::var("COMPUTERNAME")
        .unwrap_or_default()
        .into_bytes();
    // FNV-1a: stable across processes and builds, unlike std's hasher.
    name.iter().fold(0x811c_9dc5_u32, |h, b| {
        (h ^ u32::from(*b)).wrapping_mul(0x0100_0193)
    })
}

/// Removes from `dir` the temporaries of atomic writes whose process is gone: a process
/// killed outright (SIGKILL, a lost machine's worker) cannot remove its own, and the file
/// it was writing is whole under its own name or not there at all. Only temporaries made
/// on this host by a process that no longer runs are removed, never a file of another
/// kind, nor one of a live process (which may still rename it). Returns how many went; a
/// folder that cannot be read removes none. Elsewhere than on Unix, removes none.
pub fn remove_orphaned_temporaries(dir: &Path) -> usize {
    #[cfg(unix)]
    {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return 0;
        };
        let host = format!("{:08x}", host_tag());
        let mut removed = 0;
        for entry in entries.flatten() {
            let name = entry.file_name();
            let Some(rest) = name.to_str().and_then(|n| n.strip_prefix(TEMPORARY_PREFIX)) else {
                continue;
            };
            let mut fields = rest.splitn(3, '-');
            let (Some(pid), Some(tag)) = (fields.next(), fields.next()) else {
                continue;
            };
            let Ok(pid) = pid.parse::<libc::pid_t>() else {
                continue;
            };
            let is_file = entry.file_type().is_ok_and(|t| t.is_file());
            if tag != host || !is_file || pid <= 0 || process_runs(pid) {
                continue;
            }
            if std::fs::remove_file(entry.path()).is_ok() {
                removed += 1;
            }
        }
        removed
    }
    #[cfg(not(unix))]
    {
        let _ = dir;
        0
    }
}

/// Whether process `pid` runs on this host (or may: one that cannot be signalled for lack
/// of permission counts as running).
#[cfg(unix)]
fn process_runs(pid: libc::pid_t) -> bool {
    // SAFETY: signal 0 only checks that the process exists; nothing is sent.
    let result = unsafe { libc::kill(pid, 0) };
    result == 0 || std::io::Error::last_os_error().raw_os_error() != Some(libc::ESRCH)
}

/// The file a path finally names: links followed, even when the file does not exist yet
/// (a link to a missing file is refused).
fn resolve_link(path: &Path) -> Result<PathBuf, FileError> {
    match std::fs::symlink_metadata(path) {
        Ok(meta) if meta.file_type().is_symlink() => {
            std::fs::canonicalize(path).map_err(|e| FileError::Refused {
                path: path.to_path_buf(),
                reason: format!("is a symbolic link that does not lead to a file ({e})"),
            })
        }
        _ => Ok(path.to_path_buf()),
    }
}

#[cfg(unix)]
fn links(meta: &std::fs::Metadata) -> u64 {
    use std::os::unix::fs::MetadataExt;
    meta.nlink()
}

#[cfg(not(unix))]
fn links(_meta: &std::fs::Metadata) -> u64 {
    1
}

/// Appends one line (a newline is added) to a log-like file, creating it if needed, in a
/// single write so that processes appending to the same file (shards of a batch) do not
/// interleave within a line. A symbolic link or anything but a regular file is refused.
pub fn append_line(path: &Path, line: &str) -> Result<(), FileError> {
    check_appendable(path)?;
    let mut options = std::fs::OpenOptions::new();
    options.read(true).append(true).create(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        // Not through a link planted after the check above.
        options.custom_flags(libc::O_NOFOLLOW);
    }
    let mut file = options.open(path).map_err(|e| FileError::io(path, e))?;
    let mut bytes = Vec::with_capacity(line.len() + 2);
    // A line cut short by a crash gets its end, so that this one stays a line of its own.
    if !ends_with_newline(&file).map_err(|e| FileError::io(path, e))? {
        bytes.push(b'\n');
    }
    bytes.extend_from_slice(line.as_bytes());
    bytes.push(b'\n');
    file.write_all(&bytes).map_err(|e| FileError::io(path, e))
}

/// Whether [`append_line`] would append to `path`: absent (it is created then) or a
/// regular file itself, not a link, not built in. For a caller to refuse before any work
/// what would otherwise fail at its end.
pub fn check_appendable(path: &Path) -> Result<(), FileError> {
    if crate::builtin::is_builtin(path) {
        return Err(FileError::Refused {
            path: path.to_path_buf(),
            reason: "built-in files are read-only".into(),
        });
    }
    if let Ok(meta) = std::fs::symlink_metadata(path)
        && !meta.is_file()
    {
        return Err(FileError::NotRegular {
            path: path.to_path_buf(),
            found: describe(meta.file_type()),
        });
    }
    Ok(())
}

/// Whether a file is empty or ends with a newline.
fn ends_with_newline(file: &std::fs::File) -> std::io::Result<bool> {
    use std::io::{Read, Seek, SeekFrom};
    let len = file.metadata()?.len();
    if len == 0 {
        return Ok(true);
    }
    let mut reader = file;
    reader.seek(SeekFrom::Start(len - 1))?;
    let mut last = [0u8; 1];
    reader.read_exact(&mut last)?;
    Ok(last[0] == b'\n')
}

/// Checks that files can be created in `folder` (an existing folder) by creating and
/// removing an empty temporary: permissions, a read-only or immutable file system and
/// pseudo file systems are found before any work, not at the first write.
pub fn probe_writable(folder: &Path) -> Result<(), FileError> {
    let probe = listed_temporary(folder, ".probe")
        .map_err(|e| FileError::io(folder, e))?
        .into_temp_path();
    let path = probe.to_path_buf();
    let removed = probe.close();
    cleanup::unlist(&path);
    removed.map_err(|e| FileError::io(folder, e))
}

/// A file another program writes (a video encoder) that must appear whole or not at all:
/// an empty temporary created exclusively beside `target`, with the target's extension so
/// that the program knows the format, listed for removal on interruption, renamed over the
/// target by [`StagedFile::commit`] and removed if dropped uncommitted.
pub struct StagedFile {
    temp: Option<tempfile::TempPath>,
    target: PathBuf,
}

impl StagedFile {
    /// Creates the temporary beside `target` (links followed); refused for a built-in path
    /// or a target that exists and is not a regular file.
    pub fn new(target: &Path) -> Result<StagedFile, FileError> {
        let (resolved, _) = writable_target(target)?;
        let suffix = resolved
            .extension()
            .map(|e| format!(".{}", e.to_string_lossy()))
            .unwrap_or_default();
        let temp = listed_temporary(&crate::paths::folder_of(&resolved), &suffix)
            .map_err(|e| FileError::io(target, e))?
            .into_temp_path();
        Ok(StagedFile {
            temp: Some(temp),
            target: resolved,
        })
    }

    /// Where the program writes.
    pub fn path(&self) -> &Path {
        self.temp.as_deref().expect("not yet committed")
    }

    /// Moves the finished file over the target.
    pub fn commit(mut self) -> Result<(), FileError> {
        let temp = self.temp.take().expect("not yet committed");
        let temp_path = temp.to_path_buf();
        let result = temp.persist(&self.target).map_err(|e| e.error);
        cleanup::unlist(&temp_path);
        result.map_err(|e| FileError::io(&self.target, e))
    }
}

impl Drop for StagedFile {
    fn drop(&mut self) {
        if let Some(temp) = self.temp.take() {
            let path = temp.to_path_buf();
            drop(temp);
            cleanup::unlist(&path);
        }
    }
}
