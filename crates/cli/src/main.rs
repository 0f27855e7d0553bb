//! `warpgraph`: runs node graphs from files on the GPU, headless.

mod bench;
mod error;
mod inspect;
mod run;
mod session;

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
    /// there replace the project's kinds of the same name.
    #[arg(long = "nodes", value_name = "DIR", global = true)]
    pub node_dirs: Vec<PathBuf>,
    /// GPU backends to consider: vulkan, gl, metal, dx12 (comma-separated). Overrides
    /// WGPU_BACKEND.
    #[arg(long, value_name = "LIST", global = true)]
    pub backend: Option<String>,
    /// Use the adapter whose name contains this text. Overrides WGPU_ADAPTER_NAME.
    #[arg(long, value_name = "NAME", global = true)]
    pub adapter: Option<String>,
}

#[derive(Subcommand)]
enum Command {
    /// Evaluate a graph and write its outputs.
    Run(run::RunArgs),
    /// Check a graph without running it; every problem is reported.
    Validate {
        /// The graph file.
        graph: PathBuf,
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
}

fn main() -> ExitCode {
    // SAFETY: first thing in main, before any other thread exists.
    unsafe { warpgraph_runtime::gpu::quiet_headless_wayland_probe() };
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(args) => run::run(&cli.common, &args),
        Command::Validate { graph } => inspect::validate(&cli.common, &graph),
        Command::Nodes { kind } => inspect::nodes(&cli.common, kind.as_deref()),
        Command::Info => inspect::info(&cli.common),
        Command::Fmt { graphs, check } => inspect::fmt(&graphs, check),
        Command::Bench(args) => bench::bench(&cli.common, &args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            error.print();
            ExitCode::from(error.code)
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
