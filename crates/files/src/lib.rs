//! The one place warpgraph touches the file system. Every path a graph, a manifest, a shader
//! or the command line names is opened here, so the rules hold everywhere:
//!
//! - Reads open regular files only (a FIFO, a device or a folder is refused before anything
//!   blocks on it) and never read more than a cap chosen for what the file is.
//! - Writes are atomic: a temporary with a random name, created exclusively beside the
//!   target, then renamed over it. A symbolic link is written through (the link stays), the
//!   mode of the file it replaces is kept, and a file with several hard links is rewritten in
//!   place so that every link sees the new content. Temporaries still open when the process
//!   is interrupted are removed ([`cleanup`]).
//! - `builtin:PATH` names a file warpgraph ships ([`builtin`]); such files are read from
//!   the binary (or a contributor's checkout) and never written.
//! - Paths from files someone may have sent (a graph's sinks) are confined to a folder
//!   ([`paths::confine`]); comparisons of paths that may not exist yet are done on
//!   [`paths::identity`], which resolves what exists and normalises the rest lexically.

pub mod builtin;
pub mod cleanup;
pub mod paths;
mod read;
mod write;

use std::path::PathBuf;

pub use read::{check_readable, files_in, open_regular, read_bytes, read_text};
pub use write::{
    HardLinks, StagedFile, append_line, probe_writable, write_atomic, write_atomic_with,
};

/// What a file is, for messages and size caps.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FileRole {
    Graph,
    Manifest,
    Shader,
    Image,
    /// A list of recent files, settings and the like.
    Settings,
    /// A folder that is listed.
    Folder,
    /// A list of files to process, one per line.
    List,
    /// A record of finished work (a batch's journal).
    Journal,
}

impl FileRole {
    /// The largest file of this role that is read: far above any real one, low enough that
    /// a wrong path (a disk image, `/dev/zero` behind a link) fails at once.
    pub fn cap(self) -> u64 {
        const MIB: u64 = 1 << 20;
        match self {
            FileRole::Graph => 64 * MIB,
            FileRole::Manifest => MIB,
            FileRole::Shader => 4 * MIB,
            FileRole::Image => 2048 * MIB,
            FileRole::Settings => MIB,
            FileRole::Folder => 0,
            FileRole::List | FileRole::Journal => 256 * MIB,
        }
    }

    pub fn noun(self) -> &'static str {
        match self {
            FileRole::Graph => "graph file",
            FileRole::Manifest => "node manifest",
            FileRole::Shader => "shader",
            FileRole::Image => "image",
            FileRole::Settings => "settings file",
            FileRole::Folder => "folder",
            FileRole::List => "list file",
            FileRole::Journal => "journal",
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum FileError {
    #[error("{}: the {} does not exist", path.display(), role.noun())]
    Missing { path: PathBuf, role: FileRole },
    #[error("{}: is {found}, not a regular file", path.display())]
    NotRegular { path: PathBuf, found: &'static str },
    #[error(
        "{}: {size} bytes is more than the {} bytes a {} may have",
        path.display(),
        role.cap(),
        role.noun()
    )]
    TooLarge {
        path: PathBuf,
        role: FileRole,
        size: u64,
    },
    #[error("{}: line {line}, column {column}: the text is not valid UTF-8", path.display())]
    NotUtf8 {
        path: PathBuf,
        line: usize,
        column: usize,
    },
    #[error("{}: {reason}", path.display())]
    Refused { path: PathBuf, reason: String },
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}

impl FileError {
    pub fn path(&self) -> &std::path::Path {
        match self {
            FileError::Missing { path, .. }
            | FileError::NotRegular { path, .. }
            | FileError::TooLarge { path, .. }
            | FileError::NotUtf8 { path, .. }
            | FileError::Refused { path, .. }
            | FileError::Io { path, .. } => path,
        }
    }

    pub(crate) fn io(path: &std::path::Path, source: std::io::Error) -> FileError {
        FileError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}

/// What a file is, in a few words (`a regular file`, `a folder`, `a character device`...).
pub(crate) fn describe_kind(meta: &std::fs::Metadata) -> &'static str {
    if meta.is_file() {
        "a regular file"
    } else {
        describe(meta.file_type())
    }
}

/// A short description of what a non-regular file is.
pub(crate) fn describe(file_type: std::fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if file_type.is_fifo() {
            return "a named pipe (FIFO)";
        }
        if file_type.is_char_device() {
            return "a character device";
        }
        if file_type.is_block_device() {
            return "a block device";
        }
        if file_type.is_socket() {
            return "a socket";
        }
    }
    if file_type.is_dir() {
        "a folder"
    } else if file_type.is_symlink() {
        "a symbolic link"
    } else {
        "not a regular file"
    }
}
