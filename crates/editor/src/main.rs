//! `warpgraph-editor [GRAPH] [--nodes DIR]... [--backend LIST] [--adapter NAME]`

use std::path::PathBuf;
use std::process::ExitCode;

use warpgraph_runtime::{AdapterRequest, GpuContext, LibraryPaths, project_root};

fn usage() -> ExitCode {
    eprintln!(
        "usage: warpgraph-editor [GRAPH] [--nodes DIR]... [--backend vulkan|gl|metal|dx12] [--adapter NAME]"
    );
    ExitCode::from(2)
}

fn main() -> ExitCode {
    let mut graph: Option<PathBuf> = None;
    let mut paths = LibraryPaths::project(&project_root());
    let mut request = AdapterRequest::default();
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--nodes" => match args.next() {
                Some(dir) => paths.add_node_dir(PathBuf::from(dir)),
                None => return usage(),
            },
            "--backend" => request.backends = args.next(),
            "--adapter" => request.name = args.next(),
            "-h" | "--help" => {
                usage();
                return ExitCode::SUCCESS;
            }
            a if a.starts_with('-') => return usage(),
            a if graph.is_none() => graph = Some(PathBuf::from(a)),
            _ => return usage(),
        }
    }
    #[cfg(all(unix, not(target_os = "macos")))]
    if ["WAYLAND_DISPLAY", "WAYLAND_SOCKET", "DISPLAY"]
        .iter()
        .all(|v| std::env::var_os(v).is_none())
    {
        eprintln!(
            "error: the editor needs a desktop session, and none of WAYLAND_DISPLAY, \
             WAYLAND_SOCKET or DISPLAY is set; `warpgraph run GRAPH` runs graphs without one"
        );
        return ExitCode::from(1);
    }
    let gpu = match GpuContext::new(&request) {
        Ok(gpu) => gpu,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(1);
        }
    };
    let options = warpgraph_editor::native_options(&gpu);
    let result = eframe::run_native(
        "warpgraph",
        options,
        Box::new(move |cc| {
            Ok(Box::new(warpgraph_editor::EditorApp::new(
                cc,
                gpu,
                paths,
                graph.as_deref(),
                warpgraph_editor::app::default_recent_list(),
            )))
        }),
    );
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: the editor window could not run: {e}");
            ExitCode::from(1)
        }
    }
}
