//! Helpers for tests and benchmarks: one device per process (creating a device on a
//! software rasteriser takes a while), and an engine on the project's node library.

use std::path::PathBuf;
use std::sync::{Arc, OnceLock};

use crate::{AdapterRequest, Engine, GpuContext, LibraryPaths, NodeLibrary, standard_root};

/// The process-wide test device: the best adapter, as `warpgraph` itself would choose,
/// honouring `WGPU_BACKEND` and `WGPU_ADAPTER_NAME`.
///
/// On OpenGL the calling thread also takes the device's turn, until it ends (a test's
/// thread ends with the test): wgpu has one GL context per device, and a thread that waits
/// more than a few seconds for it while another runs a long submission panics, so tests on
/// GL take turns instead of `--test-threads=1` being needed.
///
/// # Panics
/// When no adapter exists: GPU tests cannot run without one.
pub fn shared_gpu() -> Arc<GpuContext> {
    let gpu = the_shared_gpu();
    if gpu.chosen.backend == wgpu::Backend::Gl {
        gl_turn::take();
    }
    gpu
}

/// One test thread at a time on an OpenGL device ([`shared_gpu`]).
mod gl_turn {
    use std::cell::RefCell;
    use std::sync::{Condvar, Mutex};

    /// Whether a thread holds the turn.
    static TAKEN: Mutex<bool> = Mutex::new(false);
    static RETURNED: Condvar = Condvar::new();

    /// Gives the turn back when the thread holding it ends.
    struct Turn;

    impl Drop for Turn {
        fn drop(&mut self) {
            *TAKEN.lock().unwrap_or_else(|e| e.into_inner()) = false;
            RETURNED.notify_one();
        }
    }

    thread_local! {
        static HELD: RefCell<Option<Turn>> = const { RefCell::new(None) };
    }

    /// Waits for the turn, unless this thread has it already.
    pub fn take() {
        HELD.with(|held| {
            if held.borrow().is_some() {
                return;
            }
            let mut taken = TAKEN.lock().unwrap_or_else(|e| e.into_inner());
            while *taken {
                taken = RETURNED.wait(taken).unwrap_or_else(|e| e.into_inner());
            }
            *taken = true;
            *held.borrow_mut() = Some(Turn);
        });
    }
}

fn the_shared_gpu() -> Arc<GpuContext> {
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
