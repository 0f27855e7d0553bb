//! What a batch finished, so that a rerun skips it: one small file per output folder,
//! `.warpgraph-batch.jsonl`, a JSON line per file written, appended only after the file is
//! in place. A line says which key produced the file (the graph, its parameters, the
//! output's settings and the content of the item's inputs, hashed) and the size and time
//! the file had then. A file is up to date when its last line has the same key and the
//! file still has that size and time: an edited or replaced output is made again.
//!
//! Shards of one batch may share an output folder: each line is one append, which local
//! file systems do not interleave.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use warpgraph_files::FileRole;

pub const JOURNAL_NAME: &str = ".warpgraph-batch.jsonl";

struct Entry {
    key: String,
    size: u64,
    modified_ns: u64,
}

/// The journals of a batch's output folders, as they were when it started.
#[derive(Default)]
pub struct Journal {
    folders: HashMap<PathBuf, HashMap<String, Entry>>,
}

/// The journal file of an output folder.
pub fn journal_path(folder: &Path) -> PathBuf {
    folder.join(JOURNAL_NAME)
}

fn stamp(path: &Path) -> Option<(u64, u64)> {
    let meta = std::fs::metadata(path).ok().filter(|m| m.is_file())?;
    let modified = meta
        .modified()
        .ok()?
        .duration_since(std::time::UNIX_EPOCH)
        .ok()?
        .as_nanos();
    Some((meta.len(), u64::try_from(modified).unwrap_or(u64::MAX)))
}

impl Journal {
    /// Reads the journals of `folders`; a folder without one has finished nothing. Lines
    /// that do not parse (a line cut short by a crash) are skipped; the next line written
    /// starts on a line of its own ([`warpgraph_files::append_line`]).
    pub fn load<'a>(folders: impl IntoIterator<Item = &'a Path>) -> Result<Journal, String> {
        let mut journal = Journal::default();
        for folder in folders {
            let path = journal_path(folder);
            let bytes = match std::fs::symlink_metadata(&path) {
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => Vec::new(),
                _ => warpgraph_files::read_bytes(&path, FileRole::Journal)
                    .map_err(|e| e.to_string())?,
            };
            let entries = journal.folders.entry(folder.to_path_buf()).or_default();
            // Line by line: a line cut short by a crash (even inside a character) costs
            // only its own item.
            for line in bytes.split(|b| *b == b'\n') {
                let Ok(value) = serde_json::from_slice::<serde_json::Value>(line) else {
                    continue;
                };
                let (Some(file), Some(key), Some(size), Some(modified_ns)) = (
                    value["file"].as_str(),
                    value["key"].as_str(),
                    value["size"].as_u64(),
                    value["modified_ns"].as_u64(),
                ) else {
                    continue;
                };
                entries.insert(
                    file.to_string(),
                    Entry {
                        key: key.to_string(),
                        size,
                        modified_ns,
                    },
                );
            }
        }
        Ok(journal)
    }

    /// Whether `output` was written from `key` and has not changed since.
    pub fn is_done(&self, output: &Path, key: &str) -> bool {
        let Some(name) = output.file_name().map(|n| n.to_string_lossy()) else {
            return false;
        };
        let Some(entry) = self
            .folders
            .get(&warpgraph_files::paths::folder_of(output))
            .and_then(|entries| entries.get(name.as_ref()))
        else {
            return false;
        };
        entry.key == key && stamp(output) == Some((entry.size, entry.modified_ns))
    }
}

/// Records that `output`, now in place, was written from `key` (for `item`).
pub fn record(output: &Path, key: &str, item: &str) -> Result<(), String> {
    let (size, modified_ns) =
        stamp(output).ok_or_else(|| format!("{}: written, but gone", output.display()))?;
    let line = serde_json::json!({
        "file": output.file_name().map(|n| n.to_string_lossy()).unwrap_or_default(),
        "key": key,
        "size": size,
        "modified_ns": modified_ns,
        "item": item,
    });
    warpgraph_files::append_line(
        &journal_path(&warpgraph_files::paths::folder_of(output)),
        &line.to_string(),
    )
    .map_err(|e| format!("cannot record the finished file in the journal: {e}"))
}
