//! Helpers for tests and benchmarks: one device per process (creating a device on a
//! software rasteriser takes a while), and an engine on the project's node library.

use std::path::PathBuf;
use std::sync::{Arc, OnceLock};

use crate::{AdapterRequest, Engine, GpuContext, LibraryPaths, NodeLibrary, standard_root};

/// The process-wide test device: the best adapter, as `warpgraph` itself would choose,
/// honouring `WGPU_BACKEND` and `WGPU_ADAPTER_NAME`.
///
/// # Panics
/// When no adapter exists: GPU tests cannot run without one.
pub fn shared_gpu() -> Arc<GpuContext> {
    static GPU: OnceLock<Arc<GpuContext>> = OnceLock::new();
    GPU.get_or_init(|| {
        let request = AdapterRequest {
            needs: project_library().needs(),
            ..AdapterRequest::default()
        };
        match GpuContext::new(&request) {
            Ok(gpu) => gpu,
            Err(e) => panic!("GPU tests need an adapter: {e}"),
        }
    })
    .clone()
}

/// The checkout the tests run in (they read its folders directly).
pub fn checkout() -> PathBuf {
    warpgraph_files::builtin::built_from().to_path_buf()
}

/// The standard node library, loaded once per process.
pub fn project_library() -> Arc<NodeLibrary> {
    static LIBRARY: OnceLock<Arc<NodeLibrary>> = OnceLock::new();
    LIBRARY
        .get_or_init(|| Arc::new(NodeLibrary::load(&LibraryPaths::project(&standard_root()))))
        .clone()
}

/// An engine on the shared device and the project's library.
pub fn project_engine() -> Engine {
    Engine::new(shared_gpu(), project_library())
}
