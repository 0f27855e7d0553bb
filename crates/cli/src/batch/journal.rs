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

/// The longest journal line read; a real one is a few hundred bytes.
const MAX_LINE: usize = 64 * 1024;

/// A journal is rewritten with only its last line per file once more than this many of its
/// lines are superseded (the same file written again) or unreadable, and they are most of
/// it: reruns into one folder would otherwise grow it without end.
const COMPACT_AFTER_DEAD_LINES: usize = 10_000;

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

/// One journal line: the file it is about, and its entry.
fn parse_line(line: &[u8]) -> Option<(String, Entry)> {
    let value = serde_json::from_slice::<serde_json::Value>(line).ok()?;
    Some((
        value["file"].as_str()?.to_string(),
        Entry {
            key: value["key"].as_str()?.to_string(),
            size: value["size"].as_u64()?,
            modified_ns: value["modified_ns"].as_u64()?,
        },
    ))
}

impl Journal {
    /// Reads the journals of `folders`; a folder without one has finished nothing. Lines
    /// that do not parse (a line cut short by a crash) are skipped; the next line written
    /// starts on a line of its own ([`warpgraph_files::append_line`]). A journal that
    /// could not be appended to (a link, not a regular file) is refused here, before any
    /// work, rather than after every item; one mostly made of dead lines is compacted.
    pub fn load<'a>(folders: impl IntoIterator<Item = &'a Path>) -> Result<Journal, String> {
        let mut journal = Journal::default();
        for folder in folders {
            let path = journal_path(folder);
            warpgraph_files::check_appendable(&path).map_err(|e| {
                format!(
                    "{e}; the batch records its finished files there (remove it to start afresh)"
                )
            })?;
            let entries = journal.folders.entry(folder.to_path_buf()).or_default();
            if !path.exists() {
                continue;
            }
            // Line by line: a line cut short by a crash (even inside a character) costs
            // only its own item. The last line of a file wins; its text is kept for a
            // compaction.
            let mut last_lines: HashMap<String, Vec<u8>> = HashMap::new();
            let mut lines = 0usize;
            warpgraph_files::read_lines(&path, FileRole::Journal, MAX_LINE, |line| {
                lines += 1;
                if let Some((file, entry)) = parse_line(line) {
                    last_lines.insert(file.clone(), line.to_vec());
                    entries.insert(file, entry);
                }
            })
            .map_err(|e| e.to_string())?;
            let dead = lines - last_lines.len();
            if dead > COMPACT_AFTER_DEAD_LINES && dead > last_lines.len() {
                compact(&path, last_lines.into_values())?;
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

/// Rewrites a journal with `lines` only, atomically. A shard appending to it meanwhile may
/// lose its line; that costs a redo of its file on the next rerun, never a stale file.
fn compact(path: &Path, lines: impl Iterator<Item = Vec<u8>>) -> Result<(), String> {
    let mut text = Vec::new();
    for line in lines {
        text.extend_from_slice(&line);
        text.push(b'\n');
    }
    tracing::info!(journal = %path.display(), "journal compacted");
    warpgraph_files::write_atomic(path, &text)
        .map_err(|e| format!("cannot compact the journal: {e}"))
}
