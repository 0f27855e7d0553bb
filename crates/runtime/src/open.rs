//! Opening a graph the way every front end does (the command line, the Python package): a
//! file, or else a standard graph by name; validated against the library, with the reasons
//! a kind is unknown, so that each front end reports the same problems in the same words.

use std::path::{Path, PathBuf};

#[cfg(doc)]
use warpgraph_graph::edit;
use warpgraph_graph::validate::has_errors;
use warpgraph_graph::{Diagnostic, Graph, PortRef, PortType, Severity, validate};

use crate::NodeLibrary;

/// Why a graph cannot be used: one line, and every problem below it.
#[derive(Clone, Debug, PartialEq)]
pub struct GraphProblems {
    /// What is wrong, in one line (`graphs/x.ron is not a valid graph`).
    pub summary: String,
    /// Each problem, one per line, in the graph's order.
    pub details: Vec<String>,
}

impl std::fmt::Display for GraphProblems {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.summary)?;
        for detail in &self.details {
            write!(f, "\n  {detail}")?;
        }
        Ok(())
    }
}

impl std::error::Error for GraphProblems {}

/// A graph read from its file and validated.
#[derive(Clone, Debug)]
pub struct OpenedGraph {
    /// The graph.
    pub graph: Graph,
    /// The file it was read from.
    pub path: PathBuf,
    /// The folder its relative paths are resolved against (the file's folder).
    pub base_dir: PathBuf,
    /// What validation found that does not stop it from running.
    pub warnings: Vec<Diagnostic>,
    /// Set when a file shadows the standard graph of the same name: the file is used, and
    /// this says so.
    pub note: Option<String>,
}

/// The file a graph argument names: a file, or else a standard graph by name (`flow_warp`).
/// A regular file of that name in the current folder wins over the standard graph; the
/// second value is then a note saying so.
pub fn locate_graph(arg: &Path) -> Result<(PathBuf, Option<String>), String> {
    let standard = crate::standard_graph_named(arg);
    if warpgraph_files::builtin::is_builtin(arg) || arg.is_file() {
        let note = standard.map(|(_, shadowed)| {
            format!(
                "running the file {} of this folder; the standard graph of that name is {}",
                arg.display(),
                shadowed.display()
            )
        });
        return Ok((arg.to_path_buf(), note));
    }
    if let Some((_, path)) = standard {
        return Ok((path, None));
    }
    let bare = arg.extension().is_none() && arg.components().count() == 1;
    if bare && !arg.exists() {
        let names: Vec<String> = crate::standard_graphs()
            .into_iter()
            .map(|(name, _)| name)
            .collect();
        return Err(format!(
            "{}: no such file, and no standard graph of that name (they are: {}; \
             `warpgraph graphs` describes them)",
            arg.to_string_lossy().escape_debug(),
            names.join(", ")
        ));
    }
    Ok((arg.to_path_buf(), None))
}

/// Reads the graph `arg` names ([`locate_graph`]) and validates it against `library`. Its
/// inputs stay as the file has them: their examples are not bound
/// ([`edit::bind_examples`] does that).
pub fn open_graph(library: &NodeLibrary, arg: &Path) -> Result<OpenedGraph, GraphProblems> {
    let plain = |summary: String| GraphProblems {
        summary,
        details: Vec::new(),
    };
    let (path, note) = locate_graph(arg).map_err(plain)?;
    let graph = Graph::load(&path).map_err(|e| plain(e.to_string()))?;
    let warnings = check_graph(&graph, library, &path)?;
    let base_dir = warpgraph_files::paths::folder_of(&path);
    Ok(OpenedGraph {
        graph,
        path,
        base_dir,
        warnings,
        note,
    })
}

/// Validates `graph` (read from `path`) against `library`: its warnings, or every error with
/// the reasons its unknown kinds are unknown (their files were refused, or a folder of the
/// library could not be read).
pub fn check_graph(
    graph: &Graph,
    library: &NodeLibrary,
    path: &Path,
) -> Result<Vec<Diagnostic>, GraphProblems> {
    let catalog = library.catalog();
    let (errors, warnings): (Vec<Diagnostic>, Vec<Diagnostic>) = validate(graph, catalog)
        .into_iter()
        .partition(|d| d.severity == Severity::Error);
    if !has_errors(&errors) {
        return Ok(warnings);
    }
    let mut details: Vec<String> = errors.iter().map(|d| d.to_string()).collect();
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
    if graph.nodes.iter().any(|n| catalog.get(&n.kind).is_none()) {
        details.extend(library.folder_errors().map(|e| format!("because: {e}")));
    }
    details.dedup();
    Err(GraphProblems {
        summary: format!("{} is not a valid graph", path.display()),
        details,
    })
}

/// The port an output name means, and its type: a graph output, or any node's output as
/// `node.port`. The message says what the graph has instead.
pub fn resolve_port(
    graph: &Graph,
    library: &NodeLibrary,
    name: &str,
) -> Result<(PortRef, PortType), String> {
    let port = match graph.output(name) {
        Some(output) => output.port.clone(),
        None => {
            let names: Vec<&str> = graph.outputs.iter().map(|o| o.name.as_str()).collect();
            name.parse().map_err(|_| {
                format!(
                    "`{name}` is neither a graph output ({}) nor of the form `node.port`",
                    if names.is_empty() {
                        "this graph has none".to_string()
                    } else {
                        names.join(", ")
                    }
                )
            })?
        }
    };
    let node = graph
        .node(&port.node)
        .ok_or_else(|| format!("`{name}`: there is no node `{}`", port.node))?;
    let scoped = warpgraph_graph::group::scope(library.catalog(), graph);
    let kind = scoped.catalog.get(&node.kind).ok_or_else(|| {
        format!(
            "`{name}`: node `{}` has an unknown kind `{}`",
            port.node, node.kind
        )
    })?;
    match kind.output(&port.port) {
        Some(output) => Ok((port, output.ty)),
        None => {
            let outputs: Vec<&str> = kind.outputs.iter().map(|o| o.name.as_str()).collect();
            Err(format!(
                "`{name}`: node `{}` (kind `{}`) has no output `{}` (outputs: {})",
                port.node,
                node.kind,
                port.port,
                if outputs.is_empty() {
                    "none".to_string()
                } else {
                    outputs.join(", ")
                }
            ))
        }
    }
}
