//! `warpgraph bench`: median times of full evaluations and of re-evaluations after a
//! parameter change, printed as text or one JSON object.

use std::path::{Path, PathBuf};

use clap::Args;
use warpgraph_graph::HostKind;
use warpgraph_runtime::bench::{resample, time_full, time_full_and_update};
use warpgraph_runtime::image_io::{self, Encoding};
use warpgraph_runtime::{Engine, Request};

use crate::error::CliError;
use crate::say::say;
use crate::session::{self, split_assignment};
use crate::{CommonArgs, EngineArgs};

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// The graph: a file, or the name of a standard graph (`warpgraph graphs` lists them).
    pub graph: PathBuf,
    /// Bind a graph input to an image file; may be repeated.
    #[arg(long = "input", value_name = "NAME=PATH")]
    pub inputs: Vec<String>,
    /// Set a parameter before timing; may be repeated.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub sets: Vec<String>,
    /// Resample every input image to this size first.
    #[arg(long, value_name = "WxH")]
    pub size: Option<String>,
    /// Also time re-evaluations that alternate this parameter between the values.
    #[arg(long, value_name = "NAME=V1,V2")]
    pub vary: Option<String>,
    /// Time only these outputs (graph output names or `node.port`); default: every graph
    /// output. May be repeated.
    #[arg(long = "output", value_name = "NAME")]
    pub outputs: Vec<String>,
    /// Timed evaluations of each kind.
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u32).range(1..=100_000))]
    pub repeat: u32,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub engine: EngineArgs,
}

pub fn bench(common: &CommonArgs, args: &BenchArgs) -> Result<(), CliError> {
    let size = args
        .size
        .as_deref()
        .map(warpgraph_cli::parse::parse_size)
        .transpose()
        .map_err(CliError::usage)?;
    let vary = match &args.vary {
        None => None,
        Some(v) => {
            let (name, values) = split_assignment(v, "--vary")?;
            let values = warpgraph_cli::parse::list_values(values).map_err(|problems| {
                CliError::usage(format!("--vary {v}")).with_details(problems)
            })?;
            if values.len() < 2 {
                return Err(CliError::usage(format!(
                    "--vary {v}: give at least two values, e.g. alpha=-1,1"
                )));
            }
            Some((name.to_string(), values))
        }
    };
    let library = session::library(common)?;
    let mut problems = session::Problems::default();
    let loaded = session::load_graph(
        &library,
        &args.graph,
        &args.inputs,
        &args.sets,
        &mut problems,
    )?;
    problems.finish()?;
    session::check_input_files(&loaded, &library)?;
    if loaded.graph.outputs.is_empty() && args.outputs.is_empty() {
        return Err(CliError::usage(format!(
            "{} has no graph outputs to time: name some with --output",
            args.graph.display()
        )));
    }
    let gpu = session::gpu(common, &library)?;
    let adapter = gpu.chosen.clone();
    let mut engine = Engine::new(gpu, library.clone());
    args.engine.apply(&mut engine);
    engine.set_graph(loaded.graph.clone(), &loaded.base_dir);
    let load_options = engine.load_options();
    if let Some((w, h)) = size {
        // Checked before resampling allocates anything.
        image_io::check_size(w, h, &load_options)
            .map_err(|e| CliError::usage(format!("--size {w}x{h}: {e}")))?;
    }

    // Decode inputs up front (and resample them) so that file decoding is not timed.
    let mut dims = None;
    for node in &loaded.graph.nodes {
        let Some(kind) = library.kind(&node.kind) else {
            continue;
        };
        if kind.host != Some(HostKind::ImageInput) {
            continue;
        }
        let Some(warpgraph_graph::Literal::Str(path)) = node.params.get("path") else {
            continue;
        };
        if path.is_empty() {
            continue;
        }
        let Some(output) = kind.outputs.first() else {
            continue;
        };
        let ty = output.ty;
        let encoding = match node.params.get("encoding") {
            Some(warpgraph_graph::Literal::Str(e)) if e == "linear" => Encoding::Linear,
            Some(_) => Encoding::Srgb,
            None if ty == warpgraph_graph::PortType::Color => Encoding::Srgb,
            None => Encoding::Linear,
        };
        let file = warpgraph_files::paths::resolve(&loaded.base_dir, Path::new(path));
        let image = image_io::load_image_with(&file, ty, encoding, &load_options)
            .map_err(|e| CliError::usage(format!("node `{}`: {e}", node.id)))?;
        let image = match size {
            Some((w, h)) => resample(&image, w, h),
            None => image,
        };
        dims.get_or_insert((image.width, image.height));
        engine.set_image(&node.id, image);
    }
    let request = Request {
        ports: if args.outputs.is_empty() {
            loaded
                .graph
                .outputs
                .iter()
                .map(|o| o.port.clone())
                .collect()
        } else {
            args.outputs
                .iter()
                .map(|name| crate::run::resolve_port(&loaded.graph, &library, name))
                .collect::<Result<_, _>>()?
        },
        read: Vec::new(),
        sinks: false,
        progress: None,
        proxy: false,
    };
    // With a parameter to vary, full evaluations and updates alternate, so that the
    // machine's drift moves both alike.
    let (full, full_nodes, update) = match &vary {
        Some((name, values)) => {
            let timed =
                time_full_and_update(&mut engine, &request, name, values, args.repeat as usize)?;
            (timed.full, timed.full_nodes, Some(timed))
        }
        None => {
            let (full, nodes) = time_full(&mut engine, &request, args.repeat as usize)?;
            (full, nodes, None)
        }
    };
    let (width, height) = dims
        .or_else(|| {
            let port = request.ports.first()?;
            engine.texture(port).map(|t| (t.desc.width, t.desc.height))
        })
        .unwrap_or((0, 0));
    let memory = engine.memory_stats();
    if args.json {
        let mut object = serde_json::json!({
            "graph": args.graph.display().to_string(),
            "adapter": adapter.name,
            "backend": format!("{:?}", adapter.backend),
            "device_type": format!("{:?}", adapter.device_type),
            "width": width,
            "height": height,
            "repeat": args.repeat,
            "full_ms": full.median_ms,
            "full_min_ms": full.min_ms,
            "full_nodes": full_nodes,
            "gpu_live_bytes": memory.live_bytes,
            "gpu_pool_free_bytes": memory.pool.free_bytes,
            "gpu_peak_bytes": memory.pool.peak_bytes,
        });
        if let Some((timed, (name, values))) = update.zip(vary.as_ref()) {
            object["vary"] = serde_json::json!({ "name": name, "values": values });
            object["update_ms"] = serde_json::json!(timed.update.median_ms);
            object["update_min_ms"] = serde_json::json!(timed.update.min_ms);
            object["update_nodes"] = serde_json::json!(timed.update_nodes);
            object["update_ratio"] = serde_json::json!(timed.update_ratio_median);
            object["update_ratio_max"] = serde_json::json!(timed.update_ratio_max);
        }
        say!("{object}");
    } else {
        say!(
            "{} on {adapter}, {width}x{height}, {} runs each",
            args.graph.display(),
            args.repeat
        );
        say!(
            "  full evaluation: median {:.2} ms (min {:.2}), {full_nodes} nodes",
            full.median_ms,
            full.min_ms
        );
        if let Some((timed, (name, _))) = update.zip(vary.as_ref()) {
            say!(
                "  after changing {name}: median {:.2} ms (min {:.2}), {} nodes; {:.3} of the full evaluation before it (median; at most {:.3})",
                timed.update.median_ms,
                timed.update.min_ms,
                timed.update_nodes,
                timed.update_ratio_median,
                timed.update_ratio_max
            );
        }
        say!(
            "  GPU memory: {:.1} MB in node outputs and {:.1} MB free in the pool after it, at most {:.1} MB at once",
            memory.live_bytes as f64 / 1e6,
            memory.pool.free_bytes as f64 / 1e6,
            memory.pool.peak_bytes as f64 / 1e6
        );
    }
    Ok(())
}
