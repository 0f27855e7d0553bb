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

#![warn(missing_docs)]

pub mod builtin;
pub mod cleanup;
pub mod paths;
mod read;
mod write;

use std::path::PathBuf;

pub use read::{check_readable, files_in, open_regular, read_bytes, read_lines, read_text};
pub use write::{
    HardLinks, StagedFile, append_line, check_appendable, probe_writable,
    remove_orphaned_temporaries, write_atomic, write_atomic_with,
};

/// What a file is, for messages and size caps.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FileRole {
    /// A graph file.
    Graph,
    /// A node-kind manifest.
    Manifest,
    /// A WGSL shader source.
    Shader,
    /// An image that is read or written.
    Image,
    /// A list of recent files, settings and the like.
    Settings,
    /// A folder that is listed.
    Folder,
    /// A list of files to process, one per line.
    List,
    /// A record of finished work (a batch's journal).
    Journal,
    /// Data a program keeps to start faster (compiled GPU pipelines).
    Cache,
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
            FileRole::List | FileRole::Cache => 256 * MIB,
            // Read line by line (`read_lines`): what it costs in memory is the lines kept,
            // not the file's size, so only the time it takes bounds it.
            FileRole::Journal => 4096 * MIB,
        }
    }

    /// What the file is called in messages (`graph file`, `node manifest`...).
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
            FileRole::Cache => "cache file",
        }
    }
}

/// Why a file could not be read or written; every variant names the path as it was given.
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    /// Nothing is at the path, or a `builtin:` path names no shipped file.
    #[error("{}: the {} does not exist", path.display(), role.noun())]
    Missing {
        /// The path as given.
        path: PathBuf,
        /// What the file was to be.
        role: FileRole,
    },
    /// The path names a folder, a FIFO, a device or another thing that is not a regular
    /// file (links are followed first).
    #[error("{}: is {found}, not a regular file", path.display())]
    NotRegular {
        /// The path as given.
        path: PathBuf,
        /// What is there instead, in a few words (`a folder`, `a named pipe (FIFO)`).
        found: &'static str,
    },
    /// The file is larger than its role's [`FileRole::cap`], found before or while reading.
    #[error(
        "{}: {size} bytes is more than the {} bytes a {} may have",
        path.display(),
        role.cap(),
        role.noun()
    )]
    TooLarge {
        /// The path as given.
        path: PathBuf,
        /// What the file was to be, which sets the cap.
        role: FileRole,
        /// The file's size (or the bytes read so far), in bytes.
        size: u64,
    },
    /// A file read as text is not valid UTF-8.
    #[error("{}: line {line}, column {column}: the text is not valid UTF-8", path.display())]
    NotUtf8 {
        /// The path as given.
        path: PathBuf,
        /// The line of the first invalid byte, counted from 1.
        line: usize,
        /// The column of the first invalid byte, in characters counted from 1.
        column: usize,
    },
    /// warpgraph itself will not do it: a write to a built-in file, or a write through a
    /// symbolic link that does not lead to a file.
    #[error("{}: {reason}", path.display())]
    Refused {
        /// The path as given.
        path: PathBuf,
        /// Why, as words that follow the path in the message.
        reason: String,
    },
    /// Any other error from the operating system.
    #[error("{}: {source}", path.display())]
    Io {
        /// The path as given.
        path: PathBuf,
        /// The error the operating system reported.
        source: std::io::Error,
    },
}

impl FileError {
    /// The path the error is about, as it was given.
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
