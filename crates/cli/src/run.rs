//! `warpgraph run`: evaluate a graph and write the requested outputs.
//!
//! Where files go: `--output NAME=PATH` writes where the user says (relative to the
//! current folder). Without it, every graph output goes to `OUT_DIR/NAME.png`. The graph's
//! own image-output nodes write inside `OUT_DIR` too: their paths are relative to it, and
//! one that is absolute or leaves it is refused unless `--allow-outside-out-dir`. Whatever
//! the source, no file this run reads (the graph, an input image) is ever written, no two
//! outputs share a file, and every path is checked before the GPU starts.

use std::path::{Path, PathBuf};

use clap::Args;
use warpgraph_graph::PortRef;
use warpgraph_runtime::engine::{graph_input_files, resolve_sinks};
use warpgraph_runtime::image_io::{self, Encoding, SaveOptions};
use warpgraph_runtime::{EditSites, Engine, Report, Request};

use crate::error::CliError;
use crate::say::{say, say_warn};
use crate::session::{self, Problems, cli_path, split_assignment};
use crate::watchdog;
use crate::{CommonArgs, EngineArgs};

#[derive(Args, Debug)]
pub struct RunArgs {
    /// The graph: a file, or the name of a standard graph (`warpgraph graphs` lists them).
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
    /// Where graph outputs go when no --output is given, and the folder the graph's
    /// image-output nodes write in.
    #[arg(long, value_name = "DIR", default_value = "out")]
    pub out_dir: PathBuf,
    /// Let the graph's image-output nodes write outside OUT_DIR (absolute paths, `..`).
    /// Inputs and the graph file stay protected.
    #[arg(long)]
    pub allow_outside_out_dir: bool,
    /// Bits per channel of PNG and TIFF outputs (8 or 16).
    #[arg(long, value_name = "BITS", default_value_t = 8, value_parser = warpgraph_cli::parse::parse_bits)]
    pub bits: u8,
    /// Evaluate once per value of a parameter (`alpha=-1,1`), writing each output as
    /// NAME_PARAMVALUE.EXT. Only what the parameter affects re-runs between values.
    #[arg(long, value_name = "NAME=V1,V2,...")]
    pub sweep: Option<String>,
    /// Print which nodes ran, why, and how long they took, and the GPU memory held.
    #[arg(long)]
    pub stats: bool,
    /// With --stats, time each pass of a node's manifest too (each pass then runs as a
    /// compute pass of its own).
    #[arg(long, requires = "stats")]
    pub passes: bool,
    #[command(flatten)]
    pub engine: EngineArgs,
}

/// One file to write.
#[derive(Clone, Debug)]
struct Target {
    /// What asked for it, for messages: `--output result`, `output result`, `node save`.
    origin: String,
    port: PortRef,
    path: PathBuf,
    options: SaveOptions,
    /// Inside the output folder, which is created as needed; other files need their folder.
    in_out_dir: bool,
}

pub fn run(common: &CommonArgs, args: &RunArgs) -> Result<(), CliError> {
    let library = session::library(common)?;
    let mut problems = Problems::default();
    let loaded = session::load_graph(
        &library,
        &args.graph,
        &args.inputs,
        &args.sets,
        &mut problems,
    )?;
    let sweep = parse_sweep(args.sweep.as_deref(), &loaded, &library, &mut problems);
    let outputs = resolve_outputs(args, &loaded, &library, &mut problems);
    problems.finish()?;
    let runs = plan_writes(&loaded, &library, args, sweep.as_ref(), outputs)?;

    // Only the nodes a sweep sets are edited after an evaluation; without one, nothing is.
    let edit_sites = match &sweep {
        Some((name, values)) => {
            EditSites::Nodes(swept_nodes(&loaded.graph, &library, name, values))
        }
        None => EditSites::None,
    };
    let gpu = session::gpu(common, &library)?;
    let mut engine = Engine::new(gpu, library);
    args.engine.apply(&mut engine);
    engine.set_graph(loaded.graph, &loaded.base_dir);
    engine.set_edit_sites(edit_sites);
    engine.set_pass_timings(args.passes);
    engine.set_output_folder(&args.out_dir, args.allow_outside_out_dir);
    engine.protect(&loaded.path);
    let watch = engine.gpu_watch();
    watchdog::guard(
        &watch,
        |_| {},
        || evaluate_runs(&mut engine, args, sweep.as_ref(), &runs),
    )
}

/// Evaluates each run (one, or one per value of the sweep) and writes its targets.
fn evaluate_runs(
    engine: &mut Engine,
    args: &RunArgs,
    sweep: Option<&(String, Vec<String>)>,
    runs: &[Vec<Target>],
) -> Result<(), CliError> {
    for (index, targets) in runs.iter().enumerate() {
        if let Some((name, values)) = sweep {
            engine.set_param_text(name, &values[index])?;
            say!("{name} = {}", values[index]);
        }
        let mut ports: Vec<PortRef> = Vec::new();
        for t in targets {
            if !ports.contains(&t.port) {
                ports.push(t.port.clone());
            }
        }
        let request = Request {
            ports: ports.clone(),
            read: Vec::new(),
            // The image-output nodes are among the targets, written below like the others.
            sinks: false,
            progress: None,
            proxy: false,
        };
        let report = engine.evaluate(&request)?;
        let more_values = sweep.is_some_and(|(_, values)| index + 1 < values.len());
        write_targets(engine, &ports, targets, more_values)?;
        if args.stats {
            print_stats(engine, &report);
        }
    }
    Ok(())
}

/// The `--output` targets (their ports resolved), or every graph output in OUT_DIR.
fn resolve_outputs(
    args: &RunArgs,
    loaded: &session::LoadedGraph,
    library: &warpgraph_runtime::NodeLibrary,
    problems: &mut Problems,
) -> Vec<Target> {
    let options = SaveOptions {
        bits: args.bits,
        encoding: Encoding::Srgb,
    };
    if args.outputs.is_empty() {
        return loaded
            .graph
            .outputs
            .iter()
            .map(|output| Target {
                origin: format!("graph output `{}`", output.name),
                port: output.port.clone(),
                path: args.out_dir.join(format!("{}.png", output.name)),
                options,
                in_out_dir: true,
            })
            .collect();
    }
    let mut targets = Vec::new();
    for output in &args.outputs {
        let resolved = split_assignment(output, "--output").and_then(|(name, file)| {
            let port = resolve_port(&loaded.graph, library, name)?;
            Ok(Target {
                origin: format!("--output {name}"),
                port,
                path: cli_path(file),
                options,
                in_out_dir: false,
            })
        });
        match resolved {
            Ok(target) => targets.push(target),
            Err(e) => problems.push(format!("--output {output}: {}", e.message)),
        }
    }
    targets
}

/// Every file of every run (one per sweep value), checked before any GPU work. Each sweep
/// value is applied to a copy of the graph first, so a sweep over a file path is checked for
/// every file it names: inputs that must exist, image-output paths that must stay inside
/// OUT_DIR, and no run writing what any run reads.
fn plan_writes(
    loaded: &session::LoadedGraph,
    library: &warpgraph_runtime::NodeLibrary,
    args: &RunArgs,
    sweep: Option<&(String, Vec<String>)>,
    outputs: Vec<Target>,
) -> Result<Vec<Vec<Target>>, CliError> {
    let variants: Vec<(Option<&str>, std::borrow::Cow<warpgraph_graph::Graph>)> = match sweep {
        None => vec![(None, std::borrow::Cow::Borrowed(&loaded.graph))],
        Some((name, values)) => values
            .iter()
            .map(|value| {
                let mut graph = loaded.graph.clone();
                warpgraph_graph::edit::set_param_text(&mut graph, library.catalog(), name, value)
                    .map(|()| (Some(value.as_str()), std::borrow::Cow::Owned(graph)))
            })
            .collect::<Result<_, _>>()?,
    };
    let mut protected: Vec<PathBuf> = vec![loaded.path.clone()];
    for (_, graph) in &variants {
        session::check_files_of(graph, library, &loaded.base_dir)?;
        for (_, file) in graph_input_files(graph, library, &loaded.base_dir) {
            if !protected.contains(&file) {
                protected.push(file);
            }
        }
    }
    let mut runs = Vec::new();
    for (value, graph) in &variants {
        let mut targets = outputs.clone();
        let sinks = resolve_sinks(
            graph,
            library,
            &args.out_dir,
            args.allow_outside_out_dir,
            &protected,
        )?;
        for sink in sinks {
            let Some(port) = sink.port else { continue };
            targets.push(Target {
                origin: format!("node `{}`", sink.node),
                port,
                in_out_dir: warpgraph_files::paths::identity(&sink.path)
                    .starts_with(warpgraph_files::paths::identity(&args.out_dir)),
                path: sink.path,
                options: sink.options,
            });
        }
        if targets.is_empty() {
            return Err(CliError::usage(format!(
                "{} has no graph outputs and no image-output nodes: name what to write with --output NODE.PORT=FILE",
                args.graph.display()
            )));
        }
        if let (Some((name, _)), Some(value)) = (sweep, value) {
            targets = targets.iter().map(|t| t.for_sweep(name, value)).collect();
        }
        runs.push(targets);
    }
    let all: Vec<&Target> = runs.iter().flatten().collect();
    check_targets(&all, &protected, &args.out_dir)?;
    Ok(runs)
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
            path: self.path.with_file_name(file),
            ..self.clone()
        }
    }
}

/// `NAME=V1,V2,...`, each value checked against the parameter before any GPU work; a value
/// given twice is refused (both runs would write the same files). Problems go to
/// `problems`.
/// The nodes of `graph` whose parameters setting `name` to one of `values` changes.
fn swept_nodes(
    graph: &warpgraph_graph::Graph,
    library: &warpgraph_runtime::NodeLibrary,
    name: &str,
    values: &[String],
) -> std::collections::BTreeSet<String> {
    let mut changed = std::collections::BTreeSet::new();
    for value in values {
        let mut swept = graph.clone();
        if warpgraph_graph::edit::set_param_text(&mut swept, library.catalog(), name, value).is_ok()
        {
            for (before, after) in graph.nodes.iter().zip(&swept.nodes) {
                if before.params != after.params {
                    changed.insert(before.id.clone());
                }
            }
        }
    }
    changed
}

fn parse_sweep(
    text: Option<&str>,
    loaded: &session::LoadedGraph,
    library: &warpgraph_runtime::NodeLibrary,
    problems: &mut Problems,
) -> Option<(String, Vec<String>)> {
    let text = text?;
    let (name, values) = match split_assignment(text, "--sweep") {
        Ok(pair) => pair,
        Err(e) => {
            problems.push(e.message);
            return None;
        }
    };
    let values = match warpgraph_cli::parse::list_values(values) {
        Ok(values) => values,
        Err(found) => {
            for p in found {
                problems.push(format!("--sweep {text}: {p}"));
            }
            return None;
        }
    };
    let before = problems.0.len();
    // A wrong name fails every value alike: say it once.
    let mut seen: Vec<String> = Vec::new();
    for value in &values {
        let mut scratch = loaded.graph.clone();
        if let Err(e) =
            warpgraph_graph::edit::set_param_text(&mut scratch, library.catalog(), name, value)
        {
            let e = e.to_string();
            if !seen.contains(&e) {
                problems.push(format!("--sweep {text}: `{value}`: {e}"));
                seen.push(e);
            }
        }
    }
    (problems.0.len() == before).then(|| (name.to_string(), values))
}

/// Reads the evaluated `ports` back one at a time, writing each one's files before the next
/// is read: one output at a time is held on the CPU, however many the graph has. Each read
/// asks for the ports still to be written, so that (when no edit is expected) those written
/// already leave the GPU; when a sweep's next value follows (`sweeping`), it asks for them
/// all, so that what that value's evaluation reads again stays.
fn write_targets(
    engine: &mut Engine,
    ports: &[PortRef],
    targets: &[Target],
    sweeping: bool,
) -> Result<(), CliError> {
    for (index, port) in ports.iter().enumerate() {
        let asked = if sweeping { ports } else { &ports[index..] };
        // Evaluated already: this runs nothing, it reads the port back.
        let mut report = engine.evaluate(&Request {
            ports: asked.to_vec(),
            read: vec![port.clone()],
            ..Request::default()
        })?;
        let image = report
            .images
            .remove(port)
            .expect("the port asked for was read back");
        let ty = engine.port_type(port).expect("validated port");
        for target in targets.iter().filter(|t| &t.port == port) {
            write_target(target, &image, ty)?;
        }
    }
    Ok(())
}

/// Writes one target's file from its port's image.
fn write_target(
    target: &Target,
    image: &warpgraph_runtime::ImageData,
    ty: warpgraph_graph::PortType,
) -> Result<(), CliError> {
    if target.in_out_dir
        && let Some(folder) = target.path.parent()
    {
        std::fs::create_dir_all(folder).map_err(|e| {
            CliError::failure(format!(
                "{}: cannot create the output folder {}: {e}",
                target.origin,
                folder.display()
            ))
        })?;
    }
    if let Some(why) = image_io::non_finite_warning(image) {
        say_warn!("warning: {}: {why}", target.origin);
    }
    image_io::save_image(&target.path, image, ty, target.options)
        .map_err(|e| CliError::failure(format!("{}: {e}", target.origin)))?;
    say!(
        "wrote {} ({}x{}, {}){}",
        target.path.display(),
        image.width,
        image.height,
        target.port,
        value_text(image)
    );
    Ok(())
}

/// A 1x1 output is a value, such as a mean over a mask: ` = 0.8734` (the channels of its
/// type, unrounded by the file's encoding), so that it can be read without opening the file.
fn value_text(image: &warpgraph_runtime::ImageData) -> String {
    if (image.width, image.height) != (1, 1) {
        return String::new();
    }
    let values: Vec<String> = image.pixels[..image.channels]
        .iter()
        .map(|v| format!("{v}"))
        .collect();
    format!(" = {}", values.join(" "))
}

/// A graph output name or `node.port`.
pub fn resolve_port(
    graph: &warpgraph_graph::Graph,
    library: &warpgraph_runtime::NodeLibrary,
    name: &str,
) -> Result<PortRef, CliError> {
    warpgraph_runtime::open::resolve_port(graph, library, name)
        .map(|(port, _)| port)
        .map_err(CliError::usage)
}

/// Refuses, before any GPU work: unsupported file types, a file this run reads (through any
/// spelling or link), two outputs on one file, something other than a regular file where
/// an output goes, and an output whose folder (outside OUT_DIR) does not exist.
fn check_targets(
    targets: &[&Target],
    protected: &[PathBuf],
    out_dir: &Path,
) -> Result<(), CliError> {
    use warpgraph_files::paths::{creatable_folder, same_file};
    let mut problems = Vec::new();
    let mut probed: Vec<PathBuf> = Vec::new();
    if targets.iter().any(|t| t.in_out_dir)
        && let Err(why) = creatable_folder(out_dir)
    {
        problems.push(format!("--out-dir {}: {why}", out_dir.display()));
    }
    for (i, t) in targets.iter().enumerate() {
        let shown = t.path.display();
        if !image_io::is_supported_output(&t.path) {
            problems.push(format!(
                "{}: {shown} has an unsupported file type (use .png, .jpg, .tif or .exr)",
                t.origin
            ));
        }
        if let Some(p) = protected.iter().find(|p| same_file(p, &t.path)) {
            let also = if warpgraph_files::paths::normalize(p)
                == warpgraph_files::paths::normalize(&t.path)
            {
                String::new()
            } else {
                format!(" (it is {})", p.display())
            };
            problems.push(format!(
                "{}: refusing to overwrite {shown}{also}, which this run reads",
                t.origin
            ));
        }
        if warpgraph_files::builtin::is_builtin(&t.path) {
            problems.push(format!(
                "{}: {shown} is a built-in file: built-in files are read-only",
                t.origin
            ));
            continue;
        }
        if let Some(other) = targets[..i].iter().find(|o| same_file(&o.path, &t.path)) {
            problems.push(format!(
                "{}: {shown} is written by {} too",
                t.origin, other.origin
            ));
        }
        match (
            std::fs::symlink_metadata(&t.path),
            std::fs::metadata(&t.path),
        ) {
            (Ok(link), Err(_)) if link.file_type().is_symlink() => problems.push(format!(
                "{}: {shown} is a symbolic link that leads to no file",
                t.origin
            )),
            (_, Ok(meta)) if !meta.is_file() => problems.push(format!(
                "{}: {shown} exists and is not a regular file",
                t.origin
            )),
            _ => {}
        }
        let folder = &warpgraph_files::paths::folder_of(&t.path);
        if t.in_out_dir {
            if let Err(why) = creatable_folder(folder) {
                problems.push(format!("{}: {why}", t.origin));
                continue;
            }
        } else if !folder.is_dir() {
            problems.push(format!(
                "{}: the folder {} does not exist",
                t.origin,
                folder.display()
            ));
            continue;
        }
        // Permissions and read-only file systems are found now, not after the GPU work:
        // in the folder, or in the nearest one that exists, where it is to be made.
        let existing = folder
            .ancestors()
            .find(|a| a.as_os_str().is_empty() || a.is_dir())
            .map(|a| {
                if a.as_os_str().is_empty() {
                    Path::new(".")
                } else {
                    a
                }
            });
        if let Some(existing) = existing
            && !probed.iter().any(|p| p == existing)
        {
            probed.push(existing.to_path_buf());
            if let Err(e) = warpgraph_files::probe_writable(existing) {
                let why = match e {
                    warpgraph_files::FileError::Io { source, .. } => source.to_string(),
                    other => other.to_string(),
                };
                problems.push(format!(
                    "{}: cannot write in the folder {}: {why}",
                    t.origin,
                    existing.display()
                ));
            }
        }
    }
    problems.dedup();
    if problems.is_empty() {
        Ok(())
    } else {
        Err(CliError::usage("some outputs cannot be written").with_details(problems))
    }
}

pub fn print_stats(engine: &Engine, report: &Report) {
    // Groups count as the nodes they expand to, as `ran` does.
    let total_nodes = engine.flat().nodes.len();
    let gpu = match report.gpu_ms() {
        Some(ms) => format!("{ms:.2} ms"),
        None => "not measured (no timestamp queries)".to_string(),
    };
    say!(
        "ran {} of {} nodes: {:.2} ms in all, {:.2} ms recording; GPU time {gpu}",
        report.ran.len(),
        total_nodes,
        report.total_ms,
        report.record_ms
    );
    say!("adapter: {}", engine.gpu().chosen);
    let memory = engine.memory_stats();
    say!(
        "GPU memory: {:.1} MB in node outputs, {:.1} MB free in the pool ({} textures; it keeps at most {:.0} MB free); at most {:.1} MB at once",
        memory.live_bytes as f64 / 1e6,
        memory.pool.free_bytes as f64 / 1e6,
        memory.pool.free,
        memory.pool.budget_bytes as f64 / 1e6,
        memory.pool.peak_bytes as f64 / 1e6
    );
    let pipelines = engine.pipeline_counts();
    if pipelines.cache_available {
        say!(
            "pipelines: {} built, {} of them held by the pipeline cache ({} bytes of driver data, in {})",
            pipelines.built,
            pipelines.from_cache,
            pipelines.cache_bytes,
            warpgraph_runtime::pipeline_cache::cache_folder().map_or_else(
                || "no cache folder".to_string(),
                |d| d.display().to_string()
            )
        );
    } else {
        say!(
            "pipelines: {} built (this adapter keeps no pipeline cache)",
            pipelines.built
        );
    }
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
        .flat_map(|r| {
            let passes = r.passes.iter().map(|p| "  pass ".len() + p.name.len());
            std::iter::once(r.kind.len()).chain(passes)
        })
        .max()
        .unwrap_or(4)
        .max(4);
    say!(
        "  {:id_width$}  {:kind_width$}  {:>10}  {:>9}  why",
        "node",
        "kind",
        "dispatches",
        "GPU ms"
    );
    let ms = |gpu_ms: Option<f64>| gpu_ms.map_or("-".to_string(), |ms| format!("{ms:.3}"));
    for r in &report.ran {
        let why = if r.passed_through {
            format!("{}; passed its input on (an identity)", r.reason)
        } else {
            r.reason.to_string()
        };
        say!(
            "  {:id_width$}  {:kind_width$}  {:>10}  {:>9}  {why}",
            r.id,
            r.kind,
            r.dispatches,
            ms(r.gpu_ms)
        );
        // Under its node, each pass: its position in the manifest and entry point.
        for pass in &r.passes {
            say!(
                "  {:id_width$}  {:kind_width$}  {:>10}  {:>9}",
                "",
                format!("  pass {}", pass.name),
                pass.dispatches,
                ms(pass.gpu_ms)
            );
        }
    }
}
