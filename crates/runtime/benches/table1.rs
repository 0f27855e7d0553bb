//! The paper's Table 1: stages 1-6 of Algorithm 1 (scale space, structure tensor, coherence,
//! maximum eigenvalue, local adaptation, guiding flow) with one global scale, for
//! neighbourhood diameters 6 sigma + 1 = 3, 11, 21, 41, 101 at 800x600 and 1600x1200. Runs
//! graphs/flow_warp_global_scale.ron up to its `flow` output on the bundled photo resampled
//! to each size, and prints milliseconds (median of full evaluations, GPU work included).
//!
//! `cargo bench -p warpgraph-runtime --bench table1 [-- --repeat N] [-- --sizes 800x600]`

use warpgraph_graph::{Graph, PortType};
use warpgraph_runtime::bench::{resample, time_full};
use warpgraph_runtime::image_io::{Encoding, load_image};
use warpgraph_runtime::testing::{project_library, shared_gpu};
use warpgraph_runtime::{Engine, Request, testing::checkout};

const DIAMETERS: [u32; 5] = [3, 11, 21, 41, 101];
/// The paper's figures (Quadro M6000), ms, by size then diameter.
const PAPER: [[f64; 5]; 2] = [
    [5.0, 60.0, 170.0, 670.0, 4160.0],
    [10.0, 180.0, 680.0, 2700.0, 10300.0],
];

fn arg(name: &str) -> Option<String> {
    std::env::args().skip_while(|a| a != name).nth(1)
}

fn main() {
    // SAFETY: first thing in main, before any other thread exists.
    unsafe { warpgraph_runtime::gpu::quiet_headless_wayland_probe() };
    let repeat: usize = arg("--repeat").and_then(|n| n.parse().ok()).unwrap_or(5);
    let sizes: Vec<(u32, u32)> = arg("--sizes")
        .unwrap_or_else(|| "800x600,1600x1200".into())
        .split(',')
        .filter_map(|s| {
            let (w, h) = s.split_once('x')?;
            Some((w.parse().ok()?, h.parse().ok()?))
        })
        .collect();
    let root = checkout();
    let path = root.join("graphs/flow_warp_global_scale.ron");
    let graph = Graph::load(&path).expect("the shipped graph loads");
    let photo = load_image(
        &root.join("samples/coffee.png"),
        PortType::Color,
        Encoding::Srgb,
    )
    .expect("sample photo");
    let gpu = shared_gpu();
    println!("adapter: {}", gpu.chosen);
    println!("stages 1-6, one global scale, median of {repeat} full evaluations, ms");
    print!("{:>10}", "size");
    for d in DIAMETERS {
        print!("{:>12}", format!("d = {d}"));
    }
    println!();
    for &(w, h) in &sizes {
        let mut engine = Engine::new(gpu.clone(), project_library());
        engine.set_graph(graph.clone(), path.parent().expect("graph folder"));
        engine.set_image("image", resample(&photo, w, h));
        let request = Request {
            ports: vec!["guiding_flow.flow".parse().expect("port")],
            ..Request::default()
        };
        print!("{:>10}", format!("{w}x{h}"));
        for d in DIAMETERS {
            let sigma = (d as f64 - 1.0) / 6.0;
            engine
                .set_param_text("sigma", &sigma.to_string())
                .expect("sigma is exposed");
            let (timing, _) = time_full(&mut engine, &request, repeat).expect("evaluates");
            print!("{:>12.1}", timing.median_ms);
        }
        println!();
        let paper = match (w, h) {
            (800, 600) => Some(PAPER[0]),
            (1600, 1200) => Some(PAPER[1]),
            _ => None,
        };
        if let Some(paper) = paper {
            print!("{:>10}", "paper");
            for ms in paper {
                print!("{ms:>12.1}");
            }
            println!();
        }
    }
}
