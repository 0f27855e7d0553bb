//! What every command sets up: the node library, a graph with the command line's inputs
//! and parameters applied, and (when needed) the GPU.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use warpgraph_graph::validate::has_errors;
use warpgraph_graph::{Graph, Severity, edit, validate};
use warpgraph_runtime::{AdapterRequest, GpuContext, LibraryPaths, NodeLibrary, project_root};

use crate::CommonArgs;
use crate::error::CliError;

pub fn library(common: &CommonArgs) -> Arc<NodeLibrary> {
    let mut paths = LibraryPaths::project(&project_root());
    for dir in &common.node_dirs {
        paths.add_node_dir(dir.clone());
    }
    Arc::new(NodeLibrary::load(&paths))
}

pub fn gpu(common: &CommonArgs) -> Result<Arc<GpuContext>, CliError> {
    GpuContext::new(&AdapterRequest {
        backends: common.backend.clone(),
        name: common.adapter.clone(),
    })
    .map_err(|e| CliError::failure(e.to_string()))
}

/// Splits `NAME=VALUE`.
pub fn split_assignment<'a>(text: &'a str, flag: &str) -> Result<(&'a str, &'a str), CliError> {
    text.split_once('=')
        .filter(|(name, _)| !name.is_empty())
        .ok_or_else(|| CliError::usage(format!("`{flag} {text}`: expected NAME=VALUE")))
}

/// A path given on the command line, made absolute so that it does not get resolved against
/// the graph's folder.
pub fn cli_path(text: &str) -> PathBuf {
    let p = Path::new(text);
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        std::env::current_dir()
            .map(|d| d.join(p))
            .unwrap_or_else(|_| p.to_path_buf())
    }
}

/// A graph loaded from a file with `--input` and `--set` applied and validated; warnings are
/// printed, errors returned.
pub struct LoadedGraph {
    pub graph: Graph,
    pub path: PathBuf,
    pub base_dir: PathBuf,
}

pub fn load_graph(
    library: &NodeLibrary,
    path: &Path,
    inputs: &[String],
    sets: &[String],
) -> Result<LoadedGraph, CliError> {
    let mut graph = Graph::load(path).map_err(|e| CliError::usage(e.to_string()))?;
    let catalog = library.catalog();
    for input in inputs {
        let (name, file) = split_assignment(input, "--input")?;
        let file = cli_path(file);
        if !file.is_file() {
            return Err(CliError::usage(format!(
                "input `{name}`: {} is not a file",
                file.display()
            )));
        }
        edit::bind_input(&mut graph, catalog, name, &file.to_string_lossy())?;
    }
    for set in sets {
        let (name, value) = split_assignment(set, "--set")?;
        edit::set_param_text(&mut graph, catalog, name, value)?;
    }
    let diagnostics = validate(&graph, catalog);
    for d in diagnostics
        .iter()
        .filter(|d| d.severity == Severity::Warning)
    {
        eprintln!("{}: {d}", path.display());
    }
    if has_errors(&diagnostics) {
        let mut details: Vec<String> = diagnostics
            .iter()
            .filter(|d| d.severity == Severity::Error)
            .map(|d| d.to_string())
            .collect();
        // A kind that is unknown because its files were refused: say why.
        for node in &graph.nodes {
            if catalog.get(&node.kind).is_none() {
                details.extend(
                    library
                        .errors_for(&node.kind)
                        .iter()
                        .map(|e| format!("because: {e}")),
                );
            }
        }
        details.dedup();
        return Err(
            CliError::usage(format!("{} is not a valid graph", path.display()))
                .with_details(details),
        );
    }
    let base_dir = path
        .parent()
        .map(Path::to_path_buf)
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or_else(|| PathBuf::from("."));
    Ok(LoadedGraph {
        graph,
        path: path.to_path_buf(),
        base_dir,
    })
}
