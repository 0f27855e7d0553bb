//! Logging for both binaries: `tracing` events and spans printed to standard error, with
//! the `log` records of wgpu and naga forwarded, so that their warnings show too.
//!
//! The level comes from `RUST_LOG` when it is set (`RUST_LOG=debug`,
//! `RUST_LOG=warpgraph_runtime=trace,wgpu=info`), else from `-q` / `-v`: errors only,
//! warnings (the default), warpgraph's progress, warpgraph's every node, everything.

use std::io::IsTerminal;

use tracing_subscriber::EnvFilter;

/// The filter for a verbosity: -1 for `-q`, 0 by default, 1, 2, 3 for `-v`, `-vv`, `-vvv`.
pub fn filter_for(verbosity: i8) -> &'static str {
    match verbosity {
        i8::MIN..=-1 => "error",
        0 => "warn",
        1 => "warn,warpgraph=info",
        2 => "warn,warpgraph=debug",
        _ => "debug",
    }
}

/// Installs the logger once; later calls do nothing.
pub fn init(verbosity: i8) {
    let filter = match std::env::var("RUST_LOG") {
        Ok(text) if !text.trim().is_empty() => EnvFilter::try_new(&text).unwrap_or_else(|e| {
            eprintln!("warning: RUST_LOG={text} is not a valid filter ({e}); using warnings");
            EnvFilter::new(filter_for(0))
        }),
        _ => EnvFilter::new(filter_for(verbosity)),
    };
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal())
        .with_target(verbosity >= 2)
        .try_init();
}
