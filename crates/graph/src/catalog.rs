//! The set of node kinds a graph may use, read from manifest folders.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::kind::{ManifestError, NodeKind};

/// Node kinds by name.
#[derive(Clone, Debug, Default)]
pub struct Catalog {
    kinds: BTreeMap<String, Arc<NodeKind>>,
}

/// What reading manifest folders produced besides the kinds themselves.
#[derive(Debug, Default)]
pub struct CatalogReport {
    /// Manifests that could not be used; their kinds are absent from the catalog.
    pub errors: Vec<ManifestError>,
    /// Kinds defined in a later folder that replace one of the same name from an earlier one.
    pub overrides: Vec<(String, PathBuf, PathBuf)>,
}

impl Catalog {
    /// An empty catalog.
    pub fn new() -> Self {
        Catalog::default()
    }

    /// Adds or replaces a kind; returns the one it replaced.
    pub fn insert(&mut self, kind: NodeKind) -> Option<Arc<NodeKind>> {
        self.kinds.insert(kind.name.clone(), Arc::new(kind))
    }

    /// Removes a kind by name; returns it if it was there.
    pub fn remove(&mut self, name: &str) -> Option<Arc<NodeKind>> {
        self.kinds.remove(name)
    }

    /// The kind of that name, if there is one.
    pub fn get(&self, name: &str) -> Option<&Arc<NodeKind>> {
        self.kinds.get(name)
    }

    /// Kinds in name order.
    pub fn iter(&self) -> impl Iterator<Item = &Arc<NodeKind>> {
        self.kinds.values()
    }

    /// The number of kinds.
    pub fn len(&self) -> usize {
        self.kinds.len()
    }

    /// Whether the catalog holds no kind.
    pub fn is_empty(&self) -> bool {
        self.kinds.is_empty()
    }

    /// Reads every `*.ron` manifest of the given folders (not recursively), in order; a kind
    /// from a later folder replaces one of the same name from an earlier folder.
    pub fn read_dirs(dirs: &[PathBuf]) -> (Catalog, CatalogReport) {
        let mut catalog = Catalog::new();
        let mut report = CatalogReport::default();
        for dir in dirs {
            for path in manifest_files(dir, &mut report.errors) {
                let text = match read_manifest(&path) {
                    Ok(t) => t,
                    Err(e) => {
                        report.errors.push(e);
                        continue;
                    }
                };
                match NodeKind::from_ron(&text, &path) {
                    Ok(kind) => {
                        let name = kind.name.clone();
                        if let Some(old) = catalog.insert(kind) {
                            report
                                .overrides
                                .push((name, old.origin.clone(), path.clone()));
                        }
                    }
                    Err(e) => report.errors.push(e),
                }
            }
        }
        (catalog, report)
    }
}

/// A manifest's text, through the checked reader (regular file, size cap, UTF-8).
pub fn read_manifest(path: &Path) -> Result<String, ManifestError> {
    warpgraph_files::read_text(path, warpgraph_files::FileRole::Manifest).map_err(|e| {
        ManifestError {
            file: path.to_path_buf(),
            message: strip_path_prefix(&e.to_string(), path),
        }
    })
}

/// File errors start with the path; manifest (and library) errors print it already.
pub fn strip_path_prefix(message: &str, path: &Path) -> String {
    let prefix = format!("{}: ", path.display());
    message.strip_prefix(&prefix).unwrap_or(message).to_string()
}

/// The file name ending of a group file: a graph used as a node kind (`crate::group`).
pub const GROUP_FILE_SUFFIX: &str = ".graph.ron";

/// The kind name of a group file (`blur_twice.graph.ron` gives `blur_twice`); `None` for
/// other files.
pub fn group_name(path: &Path) -> Option<String> {
    let name = path.file_name()?.to_str()?;
    name.strip_suffix(GROUP_FILE_SUFFIX)
        .filter(|stem| !stem.is_empty())
        .map(str::to_string)
}

/// The group files of a folder, sorted by name; a folder that cannot be read has none here
/// (its error comes from [`manifest_files`]).
pub fn group_files(dir: &Path) -> Vec<PathBuf> {
    warpgraph_files::files_in(dir)
        .map(|files| {
            files
                .into_iter()
                .filter(|p| group_name(p).is_some())
                .collect()
        })
        .unwrap_or_default()
}

/// The manifest files of a folder (built-in or not), sorted by name so that loading is
/// deterministic.
pub fn manifest_files(dir: &Path, errors: &mut Vec<ManifestError>) -> Vec<PathBuf> {
    match warpgraph_files::files_in(dir) {
        Ok(files) => files
            .into_iter()
            .filter(|p| p.extension().is_some_and(|x| x == "ron") && group_name(p).is_none())
            .collect(),
        Err(e) => {
            let why = match &e {
                warpgraph_files::FileError::Missing { .. } => "it does not exist".to_string(),
                warpgraph_files::FileError::Io { source, .. }
                    if source.kind() == std::io::ErrorKind::NotADirectory =>
                {
                    "it is not a folder".to_string()
                }
                _ => strip_path_prefix(&e.to_string(), dir),
            };
            errors.push(ManifestError {
                file: dir.to_path_buf(),
                message: format!("cannot read the node folder: {why}"),
            });
            Vec::new()
        }
    }
}
