//! The warpgraph GPU runtime on wgpu: adapter and device, the node library (manifests and
//! WGSL checked with naga), the texture pool and the executor that evaluates graphs.

pub mod bench;
pub mod engine;
pub mod gpu;
pub mod image_io;
pub mod library;
pub mod pool;
pub mod shader;
pub mod testing;
pub mod visualize;

pub use engine::{Engine, EngineError, NodeRun, Report, Request};
pub use gpu::{AdapterRequest, GpuContext, GpuError};
pub use image_io::ImageData;
pub use library::{LibraryError, LibraryPaths, NodeLibrary};

use std::path::PathBuf;

/// The project folder holding `nodes/`, `shaders/`, `graphs/` and `samples/`:
/// `$WARPGRAPH_HOME` if set, else the checkout this binary was built from.
pub fn project_root() -> PathBuf {
    if let Some(home) = std::env::var_os("WARPGRAPH_HOME") {
        return PathBuf::from(home);
    }
    let built_from = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join("..");
    built_from.canonicalize().unwrap_or(built_from)
}
