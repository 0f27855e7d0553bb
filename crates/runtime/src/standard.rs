//! The standard files: the node library, its shaders, the graphs and the samples that
//! warpgraph ships, read from the checkout a contributor's build runs in or from the copies
//! embedded in the binary ([`Location::current`]).

use std::path::{Path, PathBuf};

use warpgraph_files::builtin;
use warpgraph_graph::{Graph, HostKind, Literal};

pub use warpgraph_files::builtin::Location;

use crate::NodeLibrary;

/// The folder holding the standard `nodes/`, `shaders/`, `graphs/` and `samples/`: the
/// checkout, for a binary that runs from the checkout it was built in (so that edits show
/// at once), else the copies embedded in the binary (`builtin:`).
pub fn standard_root() -> PathBuf {
    match Location::current() {
        Location::Checkout(root) => root.clone(),
        Location::Embedded => builtin::path(""),
    }
}

/// A folder of the standard files (`graphs`, `samples`...).
pub fn standard_folder(name: &str) -> PathBuf {
    warpgraph_files::paths::resolve(&standard_root(), Path::new(name))
}

/// The standard graphs, by name (`flow_warp` for `graphs/flow_warp.ron`), sorted.
pub fn standard_graphs() -> Vec<(String, PathBuf)> {
    warpgraph_files::files_in(&standard_folder("graphs"))
        .unwrap_or_default()
        .into_iter()
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .filter_map(|p| Some((p.file_stem()?.to_str()?.to_string(), p)))
        .collect()
}

/// The standard graph called `name`, if there is one.
pub fn standard_graph(name: &str) -> Option<PathBuf> {
    standard_graphs()
        .into_iter()
        .find(|(n, _)| n == name)
        .map(|(_, p)| p)
}

/// The standard graph that a command-line argument names, when the argument is a bare name
/// (one component, no extension, not a `builtin:` path) of a standard graph: `flow_warp`.
/// Whether a file of that name should win is the caller's choice.
pub fn standard_graph_named(arg: &Path) -> Option<(String, PathBuf)> {
    let bare =
        arg.extension().is_none() && arg.components().count() == 1 && !builtin::is_builtin(arg);
    let name = arg.to_str().filter(|_| bare)?;
    standard_graph(name).map(|path| (name.to_string(), path))
}

/// The standard graph `name`, to be saved elsewhere and edited: the files its image
/// inputs read and its inputs' examples are rewritten so that they stay valid wherever the
/// copy goes (the shipped samples become `builtin:samples/...`). Its image-output paths
/// stay relative to the output folder.
pub fn standard_graph_copy(name: &str, library: &NodeLibrary) -> Result<Graph, String> {
    let source = standard_graph(name).ok_or_else(|| {
        format!("no standard graph is called `{name}` (`warpgraph graphs` lists them)")
    })?;
    let mut graph = Graph::load(&source).map_err(|e| e.to_string())?;
    let folder = source.parent().map(Path::to_path_buf).unwrap_or_default();
    for node in &mut graph.nodes {
        let reads_a_file = library
            .kind(&node.kind)
            .is_some_and(|k| k.host == Some(HostKind::ImageInput));
        if let (true, Some(Literal::Str(path))) = (reads_a_file, node.params.get_mut("path")) {
            *path = portable(&folder, path);
        }
    }
    for input in &mut graph.inputs {
        input.example = portable(&folder, &input.example);
    }
    Ok(graph)
}

/// A path written in a file of the standard folder `folder`, as a path valid anywhere: a
/// standard file becomes its built-in path, anything else absolute.
fn portable(folder: &Path, written: &str) -> String {
    if written.is_empty() {
        return String::new();
    }
    let resolved = warpgraph_files::paths::normalize(&warpgraph_files::paths::resolve(
        folder,
        Path::new(written),
    ));
    let portable = match Location::current() {
        _ if builtin::is_builtin(&resolved) => resolved,
        Location::Checkout(root) => match resolved.strip_prefix(root) {
            Ok(inside) => builtin::path(&inside.to_string_lossy()),
            Err(_) => warpgraph_files::paths::absolute(&resolved),
        },
        Location::Embedded => warpgraph_files::paths::absolute(&resolved),
    };
    portable.to_string_lossy().into_owned()
}
