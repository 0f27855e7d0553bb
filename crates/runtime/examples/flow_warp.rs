//! The runtime as a library: the built-in flow-warp graph on an image, sharpened, then
//! rounded by changing alpha (only the nodes alpha affects run again).
//!
//!     cargo run -p warpgraph-runtime --example flow_warp -- [IMAGE] [OUT_DIR]
//!
//! Without IMAGE it uses the bundled photograph; the two results go to OUT_DIR (default
//! `out`) as `sharpened.png` and `rounded.png`.

use std::path::PathBuf;
use std::sync::Arc;

use warpgraph_graph::PortType;
use warpgraph_runtime::image_io::{self, SaveOptions};
use warpgraph_runtime::{AdapterRequest, Engine, GpuContext, LibraryPaths, NodeLibrary, Request};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let image = args.next().map(PathBuf::from);
    let out_dir = PathBuf::from(args.next().unwrap_or_else(|| "out".into()));

    // The node library (standard kinds, then the user's folders), and the best adapter
    // that can run it.
    let (paths, _sources) = LibraryPaths::lookup(&[]);
    let library = Arc::new(NodeLibrary::load(&paths));
    let gpu = GpuContext::new(&AdapterRequest {
        needs: library.needs(),
        ..AdapterRequest::default()
    })?;
    println!("adapter: {}", gpu.chosen);

    // The standard graph, its sample paths made valid anywhere.
    let graph = warpgraph_runtime::standard_graph_copy("flow_warp", &library)?;
    let mut engine = Engine::new(gpu, library);
    engine.set_graph(graph, &std::env::current_dir()?);
    if let Some(image) = &image {
        engine.set_input_path("image", &std::fs::canonicalize(image)?)?;
    }
    let result = engine.output_port("result")?;
    let request = Request {
        read: vec![result.clone()],
        ..Request::default()
    };
    std::fs::create_dir_all(&out_dir)?;

    for (alpha, name) in [("-1", "sharpened.png"), ("1", "rounded.png")] {
        engine.set_param_text("alpha", alpha)?;
        let report = engine.evaluate(&request)?;
        let path = out_dir.join(name);
        image_io::save_image(
            &path,
            &report.images[&result],
            PortType::Color,
            SaveOptions::default(),
        )?;
        println!(
            "alpha {alpha}: ran {} nodes ({}) in {:.0} ms, wrote {}",
            report.ran.len(),
            report.ran_ids().join(", "),
            report.total_ms,
            path.display()
        );
    }
    Ok(())
}
