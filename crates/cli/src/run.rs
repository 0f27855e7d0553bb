//! `warpgraph run`: evaluate a graph and write the requested outputs.

use std::path::{Path, PathBuf};

use clap::Args;
use warpgraph_graph::{HostKind, PortRef};
use warpgraph_runtime::engine::canonical_or_self;
use warpgraph_runtime::image_io::{self, SaveOptions};
use warpgraph_runtime::{Engine, Report, Request};

use crate::CommonArgs;
use crate::error::CliError;
use crate::session::{self, cli_path, split_assignment};

#[derive(Args, Debug)]
pub struct RunArgs {
    /// The graph file.
    pub graph: PathBuf,
    /// Bind a graph input to an image file; may be repeated.
    #[arg(long = "input", value_name = "NAME=PATH")]
    pub inputs: Vec<String>,
    /// Set an exposed parameter (`alpha=-1`) or a node's (`blur.sigma=3`); may be repeated.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub sets: Vec<String>,
    /// Write a graph output, or any node's output port (`blur.output`), to a file (.png,
    /// .jpg, .tif, .exr); may be repeated. Without it, every graph output is written to
    /// OUT_DIR/NAME.png.
    #[arg(long = "output", value_name = "NAME=PATH")]
    pub outputs: Vec<String>,
    /// Where outputs go when no --output is given.
    #[arg(long, value_name = "DIR", default_value = "out")]
    pub out_dir: PathBuf,
    /// Bits per channel of PNG and TIFF outputs (8 or 16).
    #[arg(long, value_name = "BITS", default_value_t = 8, value_parser = parse_bits)]
    pub bits: u8,
    /// Evaluate once per value of a parameter (`alpha=-1,1`), writing each output as
    /// NAME_PARAMVALUE.EXT. Only what the parameter affects re-runs between values.
    #[arg(long, value_name = "NAME=V1,V2,...")]
    pub sweep: Option<String>,
    /// Print which nodes ran, why, and how long they took.
    #[arg(long)]
    pub stats: bool,
}

fn parse_bits(text: &str) -> Result<u8, String> {
    match text {
        "8" => Ok(8),
        "16" => Ok(16),
        _ => Err("PNG and TIFF outputs take 8 or 16 bits".to_string()),
    }
}

struct Target {
    name: String,
    port: PortRef,
    path: PathBuf,
}

pub fn run(common: &CommonArgs, args: &RunArgs) -> Result<(), CliError> {
    let library = session::library(common);
    let loaded = session::load_graph(&library, &args.graph, &args.inputs, &args.sets)?;

    let mut targets = Vec::new();
    for output in &args.outputs {
        let (name, file) = split_assignment(output, "--output")?;
        targets.push(Target {
            name: name.to_string(),
            port: resolve_port(&loaded.graph, &library, name)?,
            path: cli_path(file),
        });
    }
    let has_sinks = loaded.graph.nodes.iter().any(|n| {
        library
            .kind(&n.kind)
            .is_some_and(|k| k.host == Some(HostKind::ImageOutput))
    });
    if targets.is_empty() {
        for output in &loaded.graph.outputs {
            targets.push(Target {
                name: output.name.clone(),
                port: output.port.clone(),
                path: args.out_dir.join(format!("{}.png", output.name)),
            });
        }
        if targets.is_empty() && !has_sinks {
            return Err(CliError::usage(format!(
                "{} has no graph outputs and no image-output nodes: name what to write with --output NODE.PORT=FILE",
                args.graph.display()
            )));
        }
    }
    let inputs = input_files(&loaded, &library);
    for (node, file) in &inputs {
        if !file.is_file() {
            return Err(CliError::usage(format!(
                "node `{node}`: the input file {} does not exist",
                file.display()
            )));
        }
    }
    let input_paths: Vec<PathBuf> = inputs.into_iter().map(|(_, p)| p).collect();
    let sweep = parse_sweep(args.sweep.as_deref(), &loaded, &library)?;
    let runs: Vec<Vec<Target>> = match &sweep {
        None => vec![targets],
        Some((name, values)) => values
            .iter()
            .map(|value| targets.iter().map(|t| t.for_sweep(name, value)).collect())
            .collect(),
    };
    let all: Vec<&Target> = runs.iter().flatten().collect();
    check_targets(&all, &loaded.path, &input_paths)?;

    let gpu = session::gpu(common)?;
    let mut engine = Engine::new(gpu, library);
    engine.set_graph(loaded.graph, &loaded.base_dir);
    if args.outputs.is_empty() && !all.is_empty() {
        std::fs::create_dir_all(&args.out_dir).map_err(|e| {
            CliError::failure(format!("cannot create {}: {e}", args.out_dir.display()))
        })?;
    }
    for (index, targets) in runs.iter().enumerate() {
        if let Some((name, values)) = &sweep {
            engine.set_param_text(name, &values[index])?;
            println!("{name} = {}", values[index]);
        }
        let request = Request {
            ports: Vec::new(),
            read: targets.iter().map(|t| t.port.clone()).collect(),
            sinks: true,
        };
        let report = engine.evaluate(&request)?;
        write_targets(&engine, &report, targets, args.bits)?;
        for path in &report.written {
            println!("wrote {}", path.display());
        }
        if args.stats {
            print_stats(&engine, &report);
        }
    }
    Ok(())
}

impl Target {
    /// This target's file for one value of a sweep: `result.png` -> `result_alpha-1.png`.
    fn for_sweep(&self, name: &str, value: &str) -> Target {
        let stem = self.path.file_stem().unwrap_or_default().to_string_lossy();
        let tag: String = format!("{name}{value}")
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '-' || c == '.' {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        let mut file = format!("{stem}_{tag}");
        if let Some(ext) = self.path.extension() {
            file = format!("{file}.{}", ext.to_string_lossy());
        }
        Target {
            name: self.name.clone(),
            port: self.port.clone(),
            path: self.path.with_file_name(file),
        }
    }
}

/// `NAME=V1,V2,...`, each value checked against the parameter before any GPU work.
fn parse_sweep(
    text: Option<&str>,
    loaded: &session::LoadedGraph,
    library: &warpgraph_runtime::NodeLibrary,
) -> Result<Option<(String, Vec<String>)>, CliError> {
    let Some(text) = text else {
        return Ok(None);
    };
    let (name, values) = split_assignment(text, "--sweep")?;
    let values: Vec<String> = values.split(',').map(|v| v.trim().to_string()).collect();
    if values.iter().any(String::is_empty) {
        return Err(CliError::usage(format!("--sweep {text}: a value is empty")));
    }
    for value in &values {
        let mut scratch = loaded.graph.clone();
        warpgraph_graph::edit::set_param_text(&mut scratch, library.catalog(), name, value)?;
    }
    Ok(Some((name.to_string(), values)))
}

fn write_targets(
    engine: &Engine,
    report: &Report,
    targets: &[Target],
    bits: u8,
) -> Result<(), CliError> {
    for target in targets {
        let image = report
            .images
            .get(&target.port)
            .expect("every target port was read back");
        let ty = engine.port_type(&target.port).expect("validated port");
        image_io::save_image(
            &target.path,
            image,
            ty,
            SaveOptions {
                bits,
                ..SaveOptions::default()
            },
        )
        .map_err(|e| CliError::failure(format!("output `{}`: {e}", target.name)))?;
        println!(
            "wrote {} ({}x{}, {})",
            target.path.display(),
            image.width,
            image.height,
            target.port
        );
    }
    Ok(())
}

/// A graph output name or `node.port`.
pub fn resolve_port(
    graph: &warpgraph_graph::Graph,
    library: &warpgraph_runtime::NodeLibrary,
    name: &str,
) -> Result<PortRef, CliError> {
    if let Some(output) = graph.output(name) {
        return Ok(output.port.clone());
    }
    let names: Vec<&str> = graph.outputs.iter().map(|o| o.name.as_str()).collect();
    let port: PortRef = name.parse().map_err(|_| {
        CliError::usage(format!(
            "`{name}` is neither a graph output ({}) nor of the form `node.port`",
            if names.is_empty() {
                "this graph has none".to_string()
            } else {
                names.join(", ")
            }
        ))
    })?;
    let node = graph
        .node(&port.node)
        .ok_or_else(|| CliError::usage(format!("`{name}`: there is no node `{}`", port.node)))?;
    let kind = library.kind(&node.kind).expect("validated graph");
    if kind.output(&port.port).is_none() {
        let outputs: Vec<&str> = kind.outputs.iter().map(|o| o.name.as_str()).collect();
        return Err(CliError::usage(format!(
            "`{name}`: node `{}` (kind `{}`) has no output `{}` (outputs: {})",
            port.node,
            node.kind,
            port.port,
            if outputs.is_empty() {
                "none".to_string()
            } else {
                outputs.join(", ")
            }
        )));
    }
    Ok(port)
}

/// The files the graph's image-input nodes read, by node.
fn input_files(
    loaded: &session::LoadedGraph,
    library: &warpgraph_runtime::NodeLibrary,
) -> Vec<(String, PathBuf)> {
    let reads_files = |kind: &str| {
        library
            .kind(kind)
            .is_some_and(|k| k.host == Some(HostKind::ImageInput))
    };
    loaded
        .graph
        .nodes
        .iter()
        .filter(|n| reads_files(&n.kind))
        .filter_map(|n| match n.params.get("path") {
            Some(warpgraph_graph::Literal::Str(s)) if !s.is_empty() => {
                Some((n.id.clone(), loaded.base_dir.join(s)))
            }
            _ => None,
        })
        .collect()
}

/// Refuses unsupported file types, and any output that would overwrite an input, the graph
/// file or another output, before any GPU work.
fn check_targets(
    targets: &[&Target],
    graph_path: &Path,
    inputs: &[PathBuf],
) -> Result<(), CliError> {
    let protected: Vec<PathBuf> = inputs
        .iter()
        .chain(std::iter::once(&graph_path.to_path_buf()))
        .map(|p| canonical_or_self(p))
        .collect();
    let mut seen: Vec<PathBuf> = Vec::new();
    for t in targets {
        let canonical = canonical_or_self(&t.path);
        if protected.contains(&canonical) {
            return Err(CliError::usage(format!(
                "output `{}`: refusing to overwrite {}, which this run reads",
                t.name,
                t.path.display()
            )));
        }
        if !image_io::is_supported_output(&t.path) {
            return Err(CliError::usage(format!(
                "output `{}`: {} has an unsupported file type (use .png, .jpg, .tif or .exr)",
                t.name,
                t.path.display()
            )));
        }
        if seen.contains(&canonical) {
            return Err(CliError::usage(format!(
                "output `{}`: {} is written by another --output too",
                t.name,
                t.path.display()
            )));
        }
        seen.push(canonical);
    }
    Ok(())
}

pub fn print_stats(engine: &Engine, report: &Report) {
    let total_nodes = engine.graph().nodes.len();
    let gpu = match report.gpu_ms() {
        Some(ms) => format!("{ms:.2} ms"),
        None => "not measured (no timestamp queries)".to_string(),
    };
    println!(
        "ran {} of {} nodes: {:.2} ms in all, {:.2} ms recording; GPU time {gpu}",
        report.ran.len(),
        total_nodes,
        report.total_ms,
        report.record_ms
    );
    println!("adapter: {}", engine.gpu().chosen);
    if report.ran.is_empty() {
        return;
    }
    let id_width = report
        .ran
        .iter()
        .map(|r| r.id.len())
        .max()
        .unwrap_or(4)
        .max(4);
    let kind_width = report
        .ran
        .iter()
        .map(|r| r.kind.len())
        .max()
        .unwrap_or(4)
        .max(4);
    println!(
        "  {:id_width$}  {:kind_width$}  {:>10}  {:>9}  why",
        "node", "kind", "dispatches", "GPU ms"
    );
    for r in &report.ran {
        let gpu = r.gpu_ms.map_or("-".to_string(), |ms| format!("{ms:.3}"));
        let why = match &r.reason {
            warpgraph_graph::RunReason::NotComputed => "not computed yet".to_string(),
            warpgraph_graph::RunReason::SettingsChanged => "settings changed".to_string(),
            warpgraph_graph::RunReason::InputChanged { port } => format!("input `{port}` changed"),
        };
        println!(
            "  {:id_width$}  {:kind_width$}  {:>10}  {:>9}  {why}",
            r.id, r.kind, r.dispatches, gpu
        );
    }
}
