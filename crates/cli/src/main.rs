//! `warpgraph`: runs node graphs from files on the GPU, headless.

mod batch;
mod bench;
mod error;
mod graphs;
mod inspect;
mod run;
mod say;
mod session;
mod watchdog;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "warpgraph",
    version,
    about = "Run warpgraph node graphs on the GPU"
)]
struct Cli {
    #[command(flatten)]
    common: CommonArgs,
    #[command(subcommand)]
    command: Command,
}

/// Options every command takes.
#[derive(Args, Clone, Debug, Default)]
pub struct CommonArgs {
    /// An extra folder of node kinds (manifests and their WGSL); may be repeated. Kinds
    /// there replace those of the standard library, the per-user folder
    /// (~/.local/share/warpgraph/nodes on Linux) and $WARPGRAPH_NODES (a path list);
    /// a later folder replaces an earlier one's. `warpgraph info` shows the lookup.
    #[arg(long = "nodes", value_name = "DIR", global = true)]
    pub node_dirs: Vec<PathBuf>,
    /// Log more: -v says what each evaluation did, -vv each node and why it ran, -vvv
    /// everything (wgpu's too). RUST_LOG, when set, decides instead.
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    pub verbose: u8,
    /// Log only errors.
    #[arg(short, long, global = true, conflicts_with = "verbose")]
    pub quiet: bool,
    /// GPU backends to consider: vulkan, gl, metal, dx12 (comma-separated). Overrides
    /// WGPU_BACKEND.
    #[arg(long, value_name = "LIST", global = true)]
    pub backend: Option<String>,
    /// Use the adapter whose name contains this text. Overrides WGPU_ADAPTER_NAME.
    #[arg(long, value_name = "NAME", global = true)]
    pub adapter: Option<String>,
}

/// How evaluations treat input files and slow GPUs (`run`, `batch` and `bench`).
#[derive(Args, Clone, Debug)]
pub struct EngineArgs {
    /// Give up when the GPU has not finished an evaluation after this many seconds (the
    /// error names the nodes in flight); 0 waits forever.
    #[arg(long, value_name = "SECONDS", default_value_t = 300.0, value_parser = warpgraph_cli::parse::parse_seconds)]
    pub timeout: f64,
    /// What to do with NaN and infinite values in float image files: error (the default),
    /// zero, or clamp (to the largest finite value).
    #[arg(long, value_name = "POLICY", default_value = "error")]
    pub nonfinite: warpgraph_runtime::image_io::NonFinitePolicy,
    /// Accept JPEG files that end before their end-of-image marker.
    #[arg(long)]
    pub accept_truncated: bool,
    /// The most GPU memory (MB) the evaluation's textures may take at once; a graph that
    /// needs more is refused before the texture beyond it is created, and writes nothing.
    /// Default: half the system memory on a CPU adapter, no limit of ours elsewhere (the
    /// GPU's own out-of-memory errors are reported).
    #[arg(long, value_name = "MB")]
    pub gpu_memory: Option<u64>,
}

impl EngineArgs {
    pub fn apply(&self, engine: &mut warpgraph_runtime::Engine) {
        engine.set_gpu_timeout(
            (self.timeout > 0.0).then(|| std::time::Duration::from_secs_f64(self.timeout)),
        );
        let mut options = engine.load_options();
        options.non_finite = self.nonfinite;
        options.accept_truncated = self.accept_truncated;
        engine.set_load_options(options);
        if let Some(mb) = self.gpu_memory {
            let mut budget = engine.pool_budget();
            budget.device_bytes = mb.saturating_mul(1 << 20);
            engine.set_pool_budget(budget);
        }
    }
}

#[derive(Subcommand)]
enum Command {
    /// Evaluate a graph and write its outputs.
    Run(run::RunArgs),
    /// Run a graph over many images, a numbered sequence or a video: one engine for all,
    /// resumable, with progress; `--shard K/N` for array jobs.
    Batch(batch::BatchArgs),
    /// Check a graph without running it; every problem is reported.
    Validate {
        /// The graph: a file, or the name of a standard graph (`warpgraph graphs` lists them).
        graph: PathBuf,
        /// The output folder a run would use (image-output paths are checked against it).
        #[arg(long, value_name = "DIR", default_value = "out")]
        out_dir: PathBuf,
        /// As for `run`: let image-output nodes write outside OUT_DIR.
        #[arg(long)]
        allow_outside_out_dir: bool,
    },
    /// List the node kinds: ports, parameters, descriptions.
    Nodes {
        /// Show only this kind.
        kind: Option<String>,
    },
    /// Show the GPU adapters found and which one is used, and why.
    Info,
    /// Rewrite graph files in the form warpgraph saves them (checks the syntax, not the
    /// node kinds; comments are not kept). With --check, only report files that would change.
    Fmt {
        /// Graph files.
        #[arg(required = true)]
        graphs: Vec<PathBuf>,
        /// Change nothing; exit 1 if a file is not in canonical form.
        #[arg(long)]
        check: bool,
    },
    /// Time full evaluations and parameter updates of a graph.
    Bench(bench::BenchArgs),
    /// List the standard graphs with their inputs, outputs and exposed parameters; run one
    /// by name (`warpgraph run flow_warp`).
    Graphs {
        /// Write an editable copy of a standard graph, its sample paths made valid anywhere.
        #[arg(long, num_args = 2, value_names = ["NAME", "FILE"])]
        export: Option<Vec<String>>,
        /// Replace FILE if it exists.
        #[arg(long, requires = "export")]
        force: bool,
    },
}

fn main() -> ExitCode {
    // SAFETY: first thing in main, before any other thread exists.
    unsafe { warpgraph_runtime::gpu::quiet_headless_wayland_probe() };
    // On a CPU adapter textures are this process's memory: freed ones go back at once.
    warpgraph_runtime::gpu::return_freed_memory_to_the_system();
    if let Err(e) = warpgraph_files::cleanup::remove_temporaries_on_signals(|_| {
        eprintln!("interrupted: no partial file is left");
    }) {
        eprintln!(
            "warning: cannot watch for Ctrl-C ({e}); an interrupted write may leave a temporary file"
        );
    }
    let cli = Cli::parse();
    say::set_quiet(cli.common.quiet);
    warpgraph_runtime::logging::init(if cli.common.quiet {
        -1
    } else {
        cli.common.verbose.min(3) as i8
    });
    let result = match cli.command {
        Command::Run(args) => run::run(&cli.common, &args),
        Command::Batch(args) => batch::batch(&cli.common, &args),
        Command::Validate {
            graph,
            out_dir,
            allow_outside_out_dir,
        } => inspect::validate(&cli.common, &graph, &out_dir, allow_outside_out_dir),
        Command::Nodes { kind } => inspect::nodes(&cli.common, kind.as_deref()),
        Command::Info => inspect::info(&cli.common),
        Command::Fmt { graphs, check } => inspect::fmt(&graphs, check),
        Command::Bench(args) => bench::bench(&cli.common, &args),
        Command::Graphs { export, force } => graphs::graphs(&cli.common, export.as_deref(), force),
    };
    say::flush();
    // A report that could not be written is a failure, unless its reader simply left.
    let result = result.and_then(|()| match say::write_failure() {
        Some(why) => Err(error::CliError::failure(format!(
            "cannot write to standard output: {why}"
        ))),
        None => Ok(()),
    });
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => error::exit_with(error),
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
