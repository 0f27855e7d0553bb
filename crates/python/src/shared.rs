//! What every graph of the process shares: one node library per list of extra node folders,
//! and one device per adapter choice, so that two graphs (or a hundred) in one notebook do
//! not each bring up a device.

use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use warpgraph_runtime::{AdapterRequest, GpuContext, GpuError, LibraryPaths, NodeLibrary};

/// The node folders given, beside the standard lookup ([`LibraryPaths::lookup`]).
type LibraryKey = Vec<PathBuf>;
/// A backend list and an adapter name, as `Graph.open` takes them.
type DeviceKey = (Option<String>, Option<String>);

static LIBRARIES: Mutex<Vec<(LibraryKey, Arc<NodeLibrary>)>> = Mutex::new(Vec::new());
static DEVICES: Mutex<Vec<(DeviceKey, Arc<GpuContext>)>> = Mutex::new(Vec::new());

/// Extra node folders as given: made absolute, each checked to be a folder (a folder that
/// cannot be read is an error of the call, not a list of unknown kinds later).
pub fn node_dirs(dirs: &[PathBuf]) -> Result<Vec<PathBuf>, String> {
    dirs.iter()
        .map(|dir| {
            let dir = warpgraph_files::paths::absolute(dir);
            match std::fs::metadata(&dir) {
                Ok(meta) if meta.is_dir() => Ok(dir),
                Ok(_) => Err(format!("nodes: {}: not a folder", dir.display())),
                Err(e) => Err(format!("nodes: {}: {e}", dir.display())),
            }
        })
        .collect()
}

/// The library of the standard kinds, the user's folders and `node_dirs`, loaded once.
pub fn library(node_dirs: &[PathBuf]) -> Arc<NodeLibrary> {
    let mut libraries = LIBRARIES.lock().unwrap_or_else(|e| e.into_inner());
    if let Some((_, library)) = libraries.iter().find(|(key, _)| key == node_dirs) {
        return library.clone();
    }
    let (paths, _sources) = LibraryPaths::lookup(node_dirs);
    let library = Arc::new(NodeLibrary::load(&paths));
    libraries.push((node_dirs.to_vec(), library.clone()));
    library
}

/// The device for `backends` and `adapter` (`None`: the best one for `library`), created
/// once: it is made with its adapter's own limits, so any library the adapter can run runs
/// on it.
pub fn device(
    backends: Option<String>,
    adapter: Option<String>,
    library: &NodeLibrary,
) -> Result<Arc<GpuContext>, GpuError> {
    let key = (backends, adapter);
    let needs = library.needs();
    let mut devices = DEVICES.lock().unwrap_or_else(|e| e.into_inner());
    if let Some((_, gpu)) = devices.iter().find(|(k, _)| *k == key) {
        return Ok(gpu.clone());
    }
    let gpu = GpuContext::new(&AdapterRequest {
        backends: key.0.clone(),
        name: key.1.clone(),
        needs,
        ..AdapterRequest::default()
    })?;
    devices.push((key, gpu.clone()));
    Ok(gpu)
}
