//! What a batch processes: the one input that names many files (a glob, a folder, a list
//! file, a numbered sequence or a video) gives the items, in order; every other input is
//! either one file shared by all items or a template filled from each item.

use std::path::{Path, PathBuf};

use warpgraph_cli::pattern::{Fields, FrameRange, SequencePattern, Template, natural_cmp};
use warpgraph_files::FileRole;

use super::video::{self, VideoInfo};

/// Image files a folder input takes (other files in the folder are left alone).
const IMAGE_EXTENSIONS: [&str; 6] = ["png", "jpg", "jpeg", "tif", "tiff", "exr"];
/// Files read and written through the `ffmpeg` program.
pub const VIDEO_EXTENSIONS: [&str; 3] = ["mp4", "mov", "mkv"];

pub fn is_video(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| VIDEO_EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()))
}

/// The collection the items come from.
#[derive(Debug)]
pub enum Collection {
    /// Files, each with its frame number (from a sequence's names, else its index) and its
    /// path as the user named it (for messages).
    Files {
        files: Vec<(PathBuf, i64, String)>,
        numbered: bool,
        /// Files of the sequence that `--frames` left out: not processed, but still
        /// protected from being written.
        outside_range: Vec<PathBuf>,
    },
    Video {
        path: PathBuf,
        info: VideoInfo,
    },
}

/// One unit of work.
#[derive(Clone, Debug)]
pub struct Item {
    pub fields: Fields,
    /// The primary input's file; `None` for a video's frame.
    pub file: Option<PathBuf>,
    /// What messages call it: the file, or `clip.mp4 frame 12`.
    pub label: String,
}

impl Item {
    pub fn index(&self) -> usize {
        self.fields.index
    }
}

/// What the text of `--input NAME=SPEC` names.
#[derive(Clone, Debug)]
pub enum Spec {
    /// Many files: a glob, a folder, a list file (`@list.txt`) or a video.
    Collection,
    /// A numbered sequence (`shot/%04d.exr`): the collection, or, when another input is,
    /// a file per item named by its frame number.
    Sequence(Template),
    /// A file per item, named from it.
    PerItem(Template),
    /// One file.
    Shared(PathBuf),
}

pub fn classify(spec: &str) -> Result<Spec, String> {
    let path = Path::new(spec);
    if is_video(path) && !spec.contains('{') {
        return Ok(Spec::Collection);
    }
    // A file that exists is that file, whatever characters its name holds.
    if warpgraph_files::paths::is_file(path) {
        return Ok(Spec::Shared(warpgraph_files::paths::absolute(path)));
    }
    if spec.starts_with('@') || spec.contains(['*', '?', '[']) || path.is_dir() {
        return Ok(Spec::Collection);
    }
    let template = Template::parse(spec)?;
    if !spec.contains('{') && sequence_pattern(path)?.is_some() {
        return Ok(Spec::Sequence(template));
    }
    if template.varies() {
        Ok(Spec::PerItem(template))
    } else {
        Ok(Spec::Shared(warpgraph_files::paths::absolute(path)))
    }
}

/// The items a primary input names, in processing order: a list file's order, a
/// sequence's frame order, a video's frames, or the natural order of file names for globs
/// and folders. `--frames` keeps the frames in range (sequences and videos only).
pub fn collect(spec: &str, frames: Option<FrameRange>) -> Result<Collection, String> {
    let path = Path::new(spec);
    let mut numbered = false;
    let mut files: Vec<(PathBuf, i64)> = if let Some(list) = spec.strip_prefix('@') {
        from_list(Path::new(list))?
    } else if is_video(path) {
        let file = warpgraph_files::paths::absolute(path);
        warpgraph_files::check_readable(&file, FileRole::Image).map_err(|e| e.to_string())?;
        let info = video::probe(&file)?;
        return Ok(Collection::Video { path: file, info });
    } else if path.is_dir() {
        let files = warpgraph_files::files_in(path).map_err(|e| e.to_string())?;
        files
            .into_iter()
            .filter(|f| {
                let name = f
                    .file_name()
                    .map(|n| n.to_string_lossy())
                    .unwrap_or_default();
                let ext = f
                    .extension()
                    .map(|e| e.to_string_lossy().to_ascii_lowercase());
                !name.starts_with('.')
                    && ext.is_some_and(|e| IMAGE_EXTENSIONS.contains(&e.as_str()))
            })
            .map(|f| (f, 0))
            .collect()
    } else if let Some(pattern) = sequence_pattern(path)? {
        numbered = true;
        sequence(path, &pattern)?
    } else {
        from_glob(spec)?
    };
    if numbered {
        files.sort_by_key(|(_, frame)| *frame);
    } else if !spec.starts_with('@') {
        files.sort_by(|(a, _), (b, _)| natural_cmp(&a.to_string_lossy(), &b.to_string_lossy()));
    }
    if !numbered {
        if frames.is_some() {
            return Err(format!(
                "--frames selects frames of a numbered sequence (`shot/%04d.png`) or a video; `{spec}` is neither"
            ));
        }
        for (i, (_, frame)) in files.iter_mut().enumerate() {
            *frame = i as i64;
        }
    }
    let mut outside_range = Vec::new();
    if let Some(range) = frames {
        let (inside, outside): (Vec<_>, Vec<_>) = files
            .into_iter()
            .partition(|(_, frame)| range.contains(*frame));
        files = inside;
        outside_range = outside
            .into_iter()
            .map(|(p, _)| warpgraph_files::paths::absolute(&p))
            .collect();
    }
    if let Some((bad, _)) = files.iter().find(|(p, _)| {
        p.file_name().is_some_and(|n| n.to_str().is_none())
            || p.parent().is_some_and(|f| f.to_str().is_none())
    }) {
        return Err(format!(
            "{}: the name is not valid UTF-8, and output names are made from it; rename it",
            bad.display()
        ));
    }
    if files.is_empty() {
        return Err(format!(
            "`{spec}` names no file{}",
            if frames.is_some() {
                " in the --frames range"
            } else {
                ""
            }
        ));
    }
    let files = files
        .into_iter()
        .map(|(p, f)| {
            (
                warpgraph_files::paths::absolute(&p),
                f,
                p.display().to_string(),
            )
        })
        .collect();
    Ok(Collection::Files {
        files,
        numbered,
        outside_range,
    })
}

impl Collection {
    /// Every item, in order (before any shard is taken).
    pub fn items(&self, frames: Option<FrameRange>) -> Vec<Item> {
        match self {
            Collection::Files { files, .. } => files
                .iter()
                .enumerate()
                .map(|(index, (file, frame, shown))| Item {
                    fields: fields_of(file, index, *frame),
                    file: Some(file.clone()),
                    label: shown.clone(),
                })
                .collect(),
            Collection::Video { path, info } => (1..=info.frames as i64)
                .filter(|f| frames.is_none_or(|r| r.contains(*f)))
                .enumerate()
                .map(|(index, frame)| Item {
                    fields: fields_of(path, index, frame),
                    file: None,
                    label: format!("{} frame {frame}", path.display()),
                })
                .collect(),
        }
    }

    /// Frames missing from a sequence between its first and last (a warning: a temporal
    /// graph restarts its history after a gap).
    pub fn gaps(&self) -> Vec<i64> {
        let Collection::Files {
            files,
            numbered: true,
            ..
        } = self
        else {
            return Vec::new();
        };
        files
            .windows(2)
            .flat_map(|w| (w[0].1 + 1)..w[1].1)
            .take(1000)
            .collect()
    }
}

fn fields_of(file: &Path, index: usize, frame: i64) -> Fields {
    let text = |s: Option<&std::ffi::OsStr>| {
        s.map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default()
    };
    Fields {
        stem: text(file.file_stem()),
        name: text(file.file_name()),
        ext: text(file.extension()),
        parent: text(file.parent().and_then(Path::file_name)),
        index,
        frame,
    }
}

fn sequence_pattern(path: &Path) -> Result<Option<SequencePattern>, String> {
    let Some(name) = path.file_name() else {
        return Ok(None);
    };
    let pattern = SequencePattern::parse(&name.to_string_lossy())?;
    if pattern.is_some()
        && let Some(folder) = path.parent()
        && folder.to_string_lossy().contains('%')
    {
        return Err(format!(
            "`{}`: only the file name of a sequence may hold `%0Nd`, not its folder",
            path.display()
        ));
    }
    Ok(pattern)
}

fn sequence(path: &Path, pattern: &SequencePattern) -> Result<Vec<(PathBuf, i64)>, String> {
    let files = warpgraph_files::files_in(&warpgraph_files::paths::folder_of(path))
        .map_err(|e| e.to_string())?;
    Ok(files
        .into_iter()
        .filter_map(|f| {
            let name = f.file_name()?.to_string_lossy().into_owned();
            pattern.frame_of(&name).map(|frame| (f, frame))
        })
        .collect())
}

fn from_glob(spec: &str) -> Result<Vec<(PathBuf, i64)>, String> {
    let paths = glob::glob(spec).map_err(|e| format!("`{spec}`: {e}"))?;
    let mut files = Vec::new();
    for entry in paths {
        match entry {
            Ok(p) if warpgraph_files::paths::is_file(&p) => files.push((p, 0)),
            Ok(_) => {}
            Err(e) => return Err(format!("`{spec}`: {e}")),
        }
    }
    files.extend(skipped_by_glob(spec));
    Ok(files)
}

/// The files a glob would match but the `glob` crate skips without a word: it matches only
/// names that are UTF-8. Those whose name, read lossily, the pattern's last part matches are
/// returned, for `collect` to refuse by name as it does for a folder input. (A folder of
/// the pattern whose own name is not UTF-8 is not looked into.)
fn skipped_by_glob(spec: &str) -> Vec<(PathBuf, i64)> {
    let path = Path::new(spec);
    let (Some(parent), Some(last)) = (path.parent(), path.file_name().and_then(|n| n.to_str()))
    else {
        return Vec::new();
    };
    let Ok(last) = glob::Pattern::new(last) else {
        return Vec::new();
    };
    let parent = match parent.to_str() {
        Some("") => ".",
        Some(text) => text,
        None => return Vec::new(),
    };
    let folders: Vec<PathBuf> = if glob::Pattern::escape(parent) == parent {
        vec![PathBuf::from(parent)]
    } else {
        glob::glob(parent)
            .map(|found| found.filter_map(Result::ok).collect())
            .unwrap_or_default()
    };
    let options = glob::MatchOptions::new();
    folders
        .iter()
        .filter_map(|folder| warpgraph_files::files_in(folder).ok())
        .flatten()
        .filter(|file| {
            file.file_name().is_some_and(|name| {
                name.to_str().is_none() && last.matches_with(&name.to_string_lossy(), options)
            })
        })
        .map(|file| {
            // As the glob spells it: `./` only where the pattern has it.
            let shown = if path.parent() == Some(Path::new("")) {
                PathBuf::from(file.file_name().unwrap_or_default())
            } else {
                file
            };
            (shown, 0)
        })
        .collect()
}

/// One file per line, relative to the list's folder; blank lines and lines starting with
/// `#` are skipped.
fn from_list(list: &Path) -> Result<Vec<(PathBuf, i64)>, String> {
    let text = warpgraph_files::read_text(list, FileRole::List).map_err(|e| e.to_string())?;
    let base = warpgraph_files::paths::folder_of(list);
    Ok(text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(|l| (warpgraph_files::paths::resolve(&base, Path::new(l)), 0))
        .collect())
}
