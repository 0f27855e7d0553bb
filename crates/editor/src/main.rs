//! `warpgraph-editor`: the node editor, in a window.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use warpgraph_runtime::{AdapterRequest, GpuContext, LibraryPaths, NodeLibrary};

#[derive(Parser)]
#[command(
    name = "warpgraph-editor",
    version,
    about = "Edit warpgraph node graphs, with a live preview"
)]
struct Cli {
    /// The graph to open: a file, or the name of a standard graph (`warpgraph graphs`
    /// lists them), opened as an untitled copy.
    graph: Option<PathBuf>,
    /// An extra folder of node kinds; may be repeated. Looked up as by `warpgraph`:
    /// standard library, per-user folder, $WARPGRAPH_NODES, then these.
    #[arg(long = "nodes", value_name = "DIR")]
    node_dirs: Vec<PathBuf>,
    /// GPU backends to consider: vulkan, gl, metal, dx12 (comma-separated). Overrides
    /// WGPU_BACKEND.
    #[arg(long, value_name = "LIST")]
    backend: Option<String>,
    /// Use the adapter whose name contains this text. Overrides WGPU_ADAPTER_NAME.
    #[arg(long, value_name = "NAME")]
    adapter: Option<String>,
    /// Log more (-v, -vv, -vvv); RUST_LOG, when set, decides instead.
    #[arg(short, long, action = clap::ArgAction::Count)]
    verbose: u8,
    /// Log only errors.
    #[arg(short, long, conflicts_with = "verbose")]
    quiet: bool,
}

fn main() -> ExitCode {
    // On a CPU adapter textures are this process's memory: freed ones go back at once.
    warpgraph_runtime::gpu::return_freed_memory_to_the_system();
    let cli = Cli::parse();
    warpgraph_runtime::logging::init(if cli.quiet {
        -1
    } else {
        cli.verbose.min(3) as i8
    });
    let (paths, sources) = LibraryPaths::lookup(&cli.node_dirs);
    let unreadable = sources
        .iter()
        .find(|s| !s.present && s.kind != warpgraph_runtime::NodeSourceKind::User);
    if let Some(source) = unreadable {
        eprintln!(
            "error: {} {}: not a readable folder",
            source.kind.label(),
            source.dir.display()
        );
        return ExitCode::from(2);
    }
    if let Some(graph) = &cli.graph {
        let name = graph.to_string_lossy();
        if !graph.is_file() && warpgraph_runtime::standard_graph_named(graph).is_none() {
            eprintln!(
                "error: {}: no such file, and no standard graph of that name",
                name.escape_debug()
            );
            return ExitCode::from(2);
        }
    }
    if let Some(list) = &cli.backend
        && let Some(bad) = warpgraph_runtime::gpu::unknown_backends(list).first()
    {
        eprintln!(
            "error: --backend {list}: unknown backend `{bad}`; the backends are {}",
            warpgraph_runtime::gpu::BACKEND_NAMES.join(", ")
        );
        return ExitCode::from(2);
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
    let library = NodeLibrary::load(&paths);
    let request = AdapterRequest {
        backends: cli.backend,
        name: cli.adapter,
        needs: library.needs(),
        ..AdapterRequest::default()
    };
    let gpu = match GpuContext::new(&request) {
        Ok(gpu) => gpu,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(1);
        }
    };
    let graph = cli.graph;
    // On OpenGL the window's instance must know its display: eframe creates the device
    // there, on the adapter chosen here, and the editor's context is made from it.
    let on_gl = gpu.chosen.backend == wgpu::Backend::Gl;
    let options = if on_gl {
        warpgraph_editor::native_options_creating(&gpu)
    } else {
        warpgraph_editor::native_options(&gpu)
    };
    let needs = library.needs();
    let chosen = (!on_gl).then_some(gpu);
    let result = eframe::run_native(
        "warpgraph",
        options,
        Box::new(move |cc| {
            let gpu = match chosen {
                Some(gpu) => gpu,
                None => {
                    let rs = cc
                        .wgpu_render_state
                        .as_ref()
                        .ok_or("the window has no wgpu device")?;
                    GpuContext::from_existing(
                        rs.instance.clone(),
                        rs.adapter.clone(),
                        rs.device.clone(),
                        rs.queue.clone(),
                        &needs,
                    )?
                }
            };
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
            eprintln!(
                "error: the editor window could not open or run; is the desktop session \
                 (DISPLAY or WAYLAND_DISPLAY) reachable?\n  cause: {e}"
            );
            ExitCode::from(1)
        }
    }
}

#[cfg(test)]
mod tests {
    use clap::CommandFactory;

    #[test]
    fn the_command_line_definition_is_consistent() {
        super::Cli::command().debug_assert();
    }
}
