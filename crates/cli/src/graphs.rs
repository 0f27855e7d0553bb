//! `warpgraph graphs`: the standard graphs, with their inputs, outputs and exposed
//! parameters, and `--export`, an editable copy of one.

use std::path::Path;

use warpgraph_graph::{Graph, Literal, edit};
use warpgraph_runtime::NodeLibrary;

use crate::CommonArgs;
use crate::error::CliError;
use crate::say::say;
use crate::session;

pub fn graphs(common: &CommonArgs, export: Option<&[String]>, force: bool) -> Result<(), CliError> {
    let library = session::library(common)?;
    match export {
        Some([name, file]) => export_graph(&library, name, Path::new(file), force),
        Some(_) => Err(CliError::usage(
            "--export takes a graph's name and the file to write: --export flow_warp my.ron",
        )),
        None => {
            list(&library);
            Ok(())
        }
    }
}

fn list(library: &NodeLibrary) {
    for (name, path) in warpgraph_runtime::standard_graphs() {
        let graph = match Graph::load(&path) {
            Ok(g) => g,
            Err(e) => {
                say!("{name}: cannot be read: {e}");
                continue;
            }
        };
        say!("{name}  ({})", path.display());
        if !graph.description.is_empty() {
            say!("  {}", graph.description);
        }
        if !graph.inputs.is_empty() {
            say!("  inputs:");
        }
        for input in &graph.inputs {
            let mut notes = Vec::new();
            if input.optional {
                notes.push("optional".to_string());
            }
            if let Some(Literal::Str(default)) = graph
                .node(&input.node)
                .and_then(|n| n.params.get("path"))
                .filter(|p| !matches!(p, Literal::Str(s) if s.is_empty()))
            {
                notes.push(format!("default {default}"));
            }
            if !input.example.is_empty() {
                notes.push(format!("example {}", input.example));
            }
            let notes = if notes.is_empty() {
                String::new()
            } else {
                format!(" [{}]", notes.join("; "))
            };
            say!("    {:14} {}{notes}", input.name, input.description);
        }
        if !graph.outputs.is_empty() {
            say!("  outputs:");
        }
        for output in &graph.outputs {
            say!("    {:14} {}", output.name, output.description);
        }
        if !graph.parameters.is_empty() {
            say!("  parameters:");
        }
        for exposed in &graph.parameters {
            let value = exposed
                .targets
                .first()
                .and_then(|t| {
                    let literal = graph.node(&t.node)?.params.get(&t.param).cloned();
                    match literal {
                        Some(l) => Some(l.to_string()),
                        None => edit::param_kind(&graph, library.catalog(), t)
                            .ok()
                            .map(|k| k.default_value().to_literal().to_string()),
                    }
                })
                .unwrap_or_default();
            say!("    {:14} {value:10} {}", exposed.name, exposed.description);
        }
        say!("");
    }
    say!(
        "run one with `warpgraph run NAME` (on its sample) or `warpgraph run NAME --input image=FILE`;"
    );
    say!("`warpgraph graphs --export NAME FILE.ron` writes a copy to edit.");
}

/// Writes an editable copy of the standard graph `name` to `file`
/// ([`warpgraph_runtime::standard_graph_copy`]); an existing file is replaced only with
/// `--force`.
fn export_graph(
    library: &NodeLibrary,
    name: &str,
    file: &Path,
    force: bool,
) -> Result<(), CliError> {
    let graph = warpgraph_runtime::standard_graph_copy(name, library).map_err(CliError::usage)?;
    let problem =
        |why: String| CliError::usage(format!("--export {name} {}: {why}", file.display()));
    if file.as_os_str().is_empty() {
        return Err(problem("no file named".into()));
    }
    if warpgraph_files::builtin::is_builtin(file) {
        return Err(problem("built-in files are read-only".into()));
    }
    let folder = match file.parent() {
        Some(f) if !f.as_os_str().is_empty() => f,
        _ => Path::new("."),
    };
    if !folder.is_dir() {
        return Err(problem(format!(
            "the folder {} does not exist",
            folder.display()
        )));
    }
    if file.is_dir() {
        return Err(problem("is a folder".into()));
    }
    if warpgraph_files::paths::is_file(file) && !force {
        return Err(CliError::usage(format!(
            "{} exists; give --force to replace it",
            file.display()
        )));
    }
    graph
        .save(file)
        .map_err(|e| CliError::usage(e.to_string()))?;
    say!(
        "wrote {} (a copy of the standard graph `{name}`)",
        file.display()
    );
    Ok(())
}
