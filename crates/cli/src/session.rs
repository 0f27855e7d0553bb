//! What every command sets up: the node library, a graph with the command line's inputs
//! and parameters applied, and (when needed) the GPU.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use warpgraph_files::FileRole;
use warpgraph_graph::{Graph, edit};
use warpgraph_runtime::engine::graph_input_files;
use warpgraph_runtime::open;
use warpgraph_runtime::{
    AdapterRequest, GpuContext, GpuError, LibraryPaths, NodeLibrary, NodeSourceKind,
};

use crate::CommonArgs;
use crate::error::CliError;
use crate::say::say_warn;

/// The node library, from the folders of the lookup ([`LibraryPaths::lookup`]). A
/// `--nodes` or `$WARPGRAPH_NODES` folder that cannot be read is an error of the command
/// line, not a list of unknown kinds later; an absent per-user folder is skipped.
pub fn library(common: &CommonArgs) -> Result<Arc<NodeLibrary>, CliError> {
    let (paths, sources) = LibraryPaths::lookup(&common.node_dirs);
    let mut problems = Vec::new();
    for source in &sources {
        if source.kind == NodeSourceKind::User || source.kind == NodeSourceKind::Standard {
            continue;
        }
        let what = source.kind.label();
        // A path list in the environment is set once and forgotten: a folder of it that
        // went away is worth a warning, not a refusal of every command.
        if source.kind == NodeSourceKind::Environment && !source.present {
            say_warn!(
                "warning: {what} {}: not a folder; skipped",
                source.dir.display()
            );
            continue;
        }
        match std::fs::metadata(&source.dir) {
            Ok(meta) if meta.is_dir() => {}
            Ok(_) => problems.push(format!("{what} {}: not a folder", source.dir.display())),
            Err(e) => problems.push(format!("{what} {}: {e}", source.dir.display())),
        }
    }
    if !problems.is_empty() {
        return Err(CliError::usage("cannot read the node folders").with_details(problems));
    }
    let library = NodeLibrary::load(&paths);
    // A kind someone is writing that does not load must not pass unnoticed, least of all
    // when a kind of the same name from an earlier folder silently stands in for it.
    for error in library.errors() {
        let stand_in = error
            .kind()
            .and_then(|name| library.kind(name))
            .map(|kind| {
                format!(
                    " (`{}` of {} is used instead)",
                    kind.name,
                    kind.origin.display()
                )
            })
            .unwrap_or_default();
        say_warn!("warning: node library: {error}{stand_in}");
    }
    Ok(Arc::new(library))
}

/// The device, on the best adapter that can run `library`.
pub fn gpu(common: &CommonArgs, library: &NodeLibrary) -> Result<Arc<GpuContext>, CliError> {
    let from_env = std::env::var("WGPU_BACKEND").ok();
    let (flag, backends) = match (&common.backend, &from_env) {
        (Some(b), _) => ("--backend", Some(b)),
        (None, Some(b)) => ("WGPU_BACKEND", Some(b)),
        (None, None) => ("", None),
    };
    if let Some(list) = backends {
        let unknown = warpgraph_runtime::gpu::unknown_backends(list);
        if !unknown.is_empty() {
            return Err(CliError::usage(format!(
                "{flag} {list}: unknown backend {}; the backends are {}",
                unknown
                    .iter()
                    .map(|b| format!("`{b}`"))
                    .collect::<Vec<_>>()
                    .join(", "),
                warpgraph_runtime::gpu::BACKEND_NAMES.join(", ")
            )));
        }
    }
    GpuContext::new(&AdapterRequest {
        backends: common.backend.clone(),
        name: common.adapter.clone(),
        needs: library.needs(),
        ..AdapterRequest::default()
    })
    .map_err(|e| match e {
        GpuError::NoMatchingAdapter { .. } | GpuError::BadVariable { .. } => {
            CliError::usage(e.to_string())
        }
        _ => CliError::failure(e.to_string()),
    })
}

/// Splits `NAME=VALUE`.
pub fn split_assignment<'a>(text: &'a str, flag: &str) -> Result<(&'a str, &'a str), CliError> {
    warpgraph_cli::parse::split_assignment(text, flag).map_err(CliError::usage)
}

/// A path given on the command line, made absolute so that it does not get resolved against
/// the graph's folder.
pub fn cli_path(text: &str) -> PathBuf {
    warpgraph_files::paths::absolute(Path::new(text))
}

/// A graph loaded from a file with `--input` and `--set` applied and validated; warnings are
/// printed, errors returned.
pub struct LoadedGraph {
    pub graph: Graph,
    pub path: PathBuf,
    pub base_dir: PathBuf,
}

impl LoadedGraph {
    /// The files the graph's image-input nodes read, by node.
    pub fn input_files(&self, library: &NodeLibrary) -> Vec<(String, PathBuf)> {
        graph_input_files(&self.graph, library, &self.base_dir)
    }
}

/// The command line's problems, gathered so that all are reported at once.
#[derive(Default)]
pub struct Problems(pub Vec<String>);

impl Problems {
    pub fn push(&mut self, problem: impl Into<String>) {
        self.0.push(problem.into());
    }

    /// The error listing them all, if there are any.
    pub fn finish(self) -> Result<(), CliError> {
        if self.0.is_empty() {
            return Ok(());
        }
        Err(CliError::usage(if self.0.len() == 1 {
            "the command line has a problem".to_string()
        } else {
            format!("the command line has {} problems", self.0.len())
        })
        .with_details(self.0))
    }
}

/// The graph a command names: a file, or else a standard graph by name (`flow_warp`). A
/// regular file of that name in the current folder wins over the standard graph, with a
/// note saying so.
pub fn graph_path(arg: &Path) -> Result<PathBuf, CliError> {
    let (path, note) = open::locate_graph(arg).map_err(CliError::usage)?;
    if let Some(note) = note {
        say_warn!("note: {note}");
    }
    Ok(path)
}

/// Loads the graph, applies every `--input` and `--set`, and validates it. Problems of the
/// command line go to `problems`, for the caller to add its own and report them all; a
/// graph that cannot be read or is not valid is an error at once (with the command line's
/// problems so far in front).
pub fn load_graph(
    library: &NodeLibrary,
    path: &Path,
    inputs: &[String],
    sets: &[String],
    problems: &mut Problems,
) -> Result<LoadedGraph, CliError> {
    load_graph_with(library, path, inputs, sets, inputs.is_empty(), problems)
}

/// [`load_graph`], binding the inputs' example files only if `bind_examples` (a batch
/// binds its inputs itself).
pub fn load_graph_with(
    library: &NodeLibrary,
    path: &Path,
    inputs: &[String],
    sets: &[String],
    bind_examples: bool,
    problems: &mut Problems,
) -> Result<LoadedGraph, CliError> {
    let path = &graph_path(path)?;
    let mut graph = Graph::load(path).map_err(|e| CliError::usage(e.to_string()))?;
    if bind_examples
        && let Some((name, e)) = edit::bind_examples(&mut graph, library.catalog()).pop()
    {
        return Err(CliError::usage(format!(
            "graph input `{name}`: its example: {e}"
        )));
    }
    let catalog = library.catalog();
    for input in inputs {
        let (name, file) = match split_assignment(input, "--input") {
            Ok(pair) => pair,
            Err(e) => {
                problems.push(e.message);
                continue;
            }
        };
        let file = cli_path(file);
        if graph.input(name).is_none() {
            problems.push(format!(
                "--input {name}: the graph has no input `{name}` (its inputs: {})",
                input_names(&graph)
            ));
            continue;
        }
        if let Err(e) = warpgraph_files::check_readable(&file, FileRole::Image) {
            problems.push(format!("--input {name}: {e}"));
            continue;
        }
        if let Err(e) = edit::bind_input(&mut graph, catalog, name, &file.to_string_lossy()) {
            problems.push(format!("--input {name}: {e}"));
        }
    }
    for set in sets {
        match split_assignment(set, "--set") {
            Ok((name, value)) => {
                if let Err(e) = edit::set_param_text(&mut graph, catalog, name, value) {
                    problems.push(format!("--set {set}: {e}"));
                }
            }
            Err(e) => problems.push(e.message),
        }
    }
    let warnings = open::check_graph(&graph, library, path).map_err(|invalid| {
        let mut details = std::mem::take(&mut problems.0);
        details.extend(invalid.details);
        CliError::usage(invalid.summary).with_details(details)
    })?;
    for d in &warnings {
        say_warn!("{}: {d}", path.display());
    }
    let base_dir = warpgraph_files::paths::folder_of(path);
    Ok(LoadedGraph {
        graph,
        path: path.to_path_buf(),
        base_dir,
    })
}

/// The graph's input names, for messages: `image, mask`, or `none`.
pub fn input_names(graph: &Graph) -> String {
    if graph.inputs.is_empty() {
        return "none".to_string();
    }
    graph
        .inputs
        .iter()
        .map(|i| i.name.as_str())
        .collect::<Vec<_>>()
        .join(", ")
}

/// Every image file the graph reads must be a regular, readable file: checked before any
/// GPU work, by `run`, `bench` and `validate` alike.
pub fn check_input_files(loaded: &LoadedGraph, library: &NodeLibrary) -> Result<(), CliError> {
    check_files_of(&loaded.graph, library, &loaded.base_dir)
}

/// [`check_input_files`] for any graph (a sweep's variant, say).
pub fn check_files_of(
    graph: &Graph,
    library: &NodeLibrary,
    base_dir: &Path,
) -> Result<(), CliError> {
    let problems: Vec<String> = graph_input_files(graph, library, base_dir)
        .iter()
        .filter_map(|(node, file)| {
            warpgraph_files::check_readable(file, FileRole::Image)
                .err()
                .map(|e| format!("node `{node}`: {e}"))
        })
        .collect();
    if problems.is_empty() {
        Ok(())
    } else {
        Err(CliError::usage("input files cannot be read").with_details(problems))
    }
}
