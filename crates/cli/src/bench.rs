//! `warpgraph bench`: median times of full evaluations and of re-evaluations after a
//! parameter change, printed as text or one JSON object.

use std::path::PathBuf;

use clap::Args;
use warpgraph_graph::HostKind;
use warpgraph_runtime::bench::{resample, time_full, time_update};
use warpgraph_runtime::image_io::{self, Encoding};
use warpgraph_runtime::{Engine, Request};

use crate::CommonArgs;
use crate::error::CliError;
use crate::session::{self, split_assignment};

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// The graph file.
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
    #[arg(long, default_value_t = 10)]
    pub repeat: usize,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

fn parse_size(text: &str) -> Result<(u32, u32), CliError> {
    let bad = || {
        CliError::usage(format!(
            "--size {text}: expected WIDTHxHEIGHT, e.g. 1600x1200"
        ))
    };
    let (w, h) = text.split_once(['x', 'X']).ok_or_else(bad)?;
    let w: u32 = w.trim().parse().map_err(|_| bad())?;
    let h: u32 = h.trim().parse().map_err(|_| bad())?;
    if w == 0 || h == 0 {
        return Err(bad());
    }
    Ok((w, h))
}

pub fn bench(common: &CommonArgs, args: &BenchArgs) -> Result<(), CliError> {
    let size = args.size.as_deref().map(parse_size).transpose()?;
    let vary = match &args.vary {
        None => None,
        Some(v) => {
            let (name, values) = split_assignment(v, "--vary")?;
            let values: Vec<String> = values.split(',').map(|s| s.trim().to_string()).collect();
            if values.len() < 2 {
                return Err(CliError::usage(format!(
                    "--vary {v}: give at least two values, e.g. alpha=-1,1"
                )));
            }
            Some((name.to_string(), values))
        }
    };
    let library = session::library(common);
    let loaded = session::load_graph(&library, &args.graph, &args.inputs, &args.sets)?;
    if loaded.graph.outputs.is_empty() && args.outputs.is_empty() {
        return Err(CliError::usage(format!(
            "{} has no graph outputs to time: name some with --output",
            args.graph.display()
        )));
    }
    let gpu = session::gpu(common)?;
    let adapter = gpu.chosen.clone();
    let mut engine = Engine::new(gpu, library.clone());
    engine.set_graph(loaded.graph.clone(), &loaded.base_dir);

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
        let ty = kind.outputs[0].ty;
        let encoding = match node.params.get("encoding") {
            Some(warpgraph_graph::Literal::Str(e)) if e == "linear" => Encoding::Linear,
            Some(_) => Encoding::Srgb,
            None if ty == warpgraph_graph::PortType::Color => Encoding::Srgb,
            None => Encoding::Linear,
        };
        let file = loaded.base_dir.join(path);
        let image = image_io::load_image(&file, ty, encoding)
            .map_err(|e| CliError::usage(format!("node `{}`: {e}", node.id)))?;
        let image = match size {
            Some((w, h)) => resample(&image, w, h),
            None => image,
        };
        dims.get_or_insert((image.width, image.height));
        engine.set_image(&node.id, image);
    }
    let request = Request {
        ports: loaded
            .graph
            .outputs
            .iter()
            .map(|o| o.port.clone())
            .collect(),
        read: Vec::new(),
        sinks: false,
    };
    let (full, full_nodes) = time_full(&mut engine, &request, args.repeat)?;
    let update = match &vary {
        Some((name, values)) => Some(time_update(
            &mut engine,
            &request,
            name,
            values,
            args.repeat,
        )?),
        None => None,
    };
    let (width, height) = dims
        .or_else(|| {
            let port = &request.ports[0];
            engine.texture(port).map(|t| (t.desc.width, t.desc.height))
        })
        .unwrap_or((0, 0));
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
        });
        if let Some(((timing, nodes), (name, values))) = update.zip(vary.as_ref()) {
            object["vary"] = serde_json::json!({ "name": name, "values": values });
            object["update_ms"] = serde_json::json!(timing.median_ms);
            object["update_min_ms"] = serde_json::json!(timing.min_ms);
            object["update_nodes"] = serde_json::json!(nodes);
        }
        println!("{object}");
    } else {
        println!(
            "{} on {adapter}, {width}x{height}, {} runs each",
            args.graph.display(),
            args.repeat
        );
        println!(
            "  full evaluation: median {:.2} ms (min {:.2}), {full_nodes} nodes",
            full.median_ms, full.min_ms
        );
        if let Some(((timing, nodes), (name, _))) = update.zip(vary.as_ref()) {
            println!(
                "  after changing {name}: median {:.2} ms (min {:.2}), {nodes} nodes",
                timing.median_ms, timing.min_ms
            );
        }
    }
    Ok(())
}
