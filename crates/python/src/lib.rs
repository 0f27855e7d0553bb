//! The `warpgraph` Python package's compiled half, `warpgraph._warpgraph`: graphs run on
//! NumPy arrays (`Graph`), image files read and written as the command line does, and what
//! the library and the machine offer (`nodes`, `adapters`). The Python half
//! (`python/warpgraph/`) re-exports it, and adds `warpgraph.dask`.

mod arrays;
mod errors;
mod graph;
mod info;
mod picture;
mod shared;

use std::path::PathBuf;

use pyo3::prelude::*;
use warpgraph_runtime::image_io::{self, Encoding, SaveOptions};

use crate::errors::usage;
use crate::info::{parse_type, type_name};

/// Reads an image file (PNG, JPEG, TIFF, OpenEXR) as a port of `type` would: a `float32`
/// array of linear values, `H x W x 4` RGBA for `"color"`, `H x W` luminance for
/// `"scalar"` and `"mask"`, `H x W x 2` for `"vector"` and `"warp"`. `encoding` is how the
/// file's 8/16-bit values are encoded (default: sRGB for colour, linear otherwise); float
/// files are linear.
#[pyfunction]
#[pyo3(signature = (path, r#type = "color", encoding = None))]
fn read_image<'py>(
    py: Python<'py>,
    path: PathBuf,
    r#type: &str,
    encoding: Option<&str>,
) -> PyResult<Bound<'py, numpy::PyArrayDyn<f32>>> {
    let ty = parse_type(r#type).map_err(usage)?;
    let encoding = match encoding {
        Some(text) => graph::parse_encoding(text, "encoding")?,
        None if ty == warpgraph_graph::PortType::Color => Encoding::Srgb,
        None => Encoding::Linear,
    };
    let path = warpgraph_files::paths::absolute(&path);
    let image = py
        .detach(|| image_io::load_image(&path, ty, encoding))
        .map_err(|e| usage(e.to_string()))?;
    arrays::to_numpy(py, image)
}

/// Writes `array` (values as `Graph.run` returns them: `float32`, linear) to an image file,
/// atomically, as the command line writes an output of port type `type`: colour in sRGB
/// (or `encoding="linear"`), masks as grey, other fields visualised; OpenEXR keeps the raw
/// values. `type` defaults by channels: 1 `mask`, 2 `vector`, 3 or 4 `color`. `bits` is 8
/// or 16 for PNG and TIFF.
#[pyfunction]
#[pyo3(signature = (path, array, r#type = None, encoding = "srgb", bits = 8))]
fn write_image(
    py: Python<'_>,
    path: PathBuf,
    array: &Bound<'_, PyAny>,
    r#type: Option<&str>,
    encoding: &str,
    bits: u8,
) -> PyResult<()> {
    if bits != 8 && bits != 16 {
        return Err(usage(format!("bits: {bits}: expected 8 or 16")));
    }
    let encoding = graph::parse_encoding(encoding, "encoding")?;
    let path = warpgraph_files::paths::absolute(&path);
    if !image_io::is_supported_output(&path) {
        return Err(usage(format!(
            "{}: unsupported file type (use .png, .jpg, .tif or .exr)",
            path.display()
        )));
    }
    let (image, ty) = picture::port_values(array, r#type, "array")?;
    py.detach(|| image_io::save_image(&path, &image, ty, SaveOptions { bits, encoding }))
        .map_err(|e| errors::Error::new_err(e.to_string()))
}

/// Removes from each folder the temporaries of atomic writes left by processes of this
/// host that have ended (`warpgraph.dask` after a worker was killed); returns how many.
#[pyfunction]
fn _remove_orphaned_temporaries(py: Python<'_>, folders: Vec<PathBuf>) -> usize {
    py.detach(|| {
        folders
            .iter()
            .map(|f| warpgraph_files::remove_orphaned_temporaries(f))
            .sum()
    })
}

/// The node kinds of the library (the standard kinds, the per-user folder,
/// `$WARPGRAPH_NODES` and the folders in `nodes`), sorted by name.
#[pyfunction]
#[pyo3(signature = (nodes = Vec::new()))]
fn nodes(py: Python<'_>, nodes: Vec<PathBuf>) -> PyResult<Vec<info::NodeKindInfo>> {
    let dirs = shared::node_dirs(&nodes).map_err(usage)?;
    let library = py.detach(|| shared::library(&dirs));
    if !dirs.is_empty() {
        for error in library.errors() {
            graph::warn(py, &format!("node library: {error}"))?;
        }
    }
    let mut kinds: Vec<_> = library.catalog().iter().collect();
    kinds.sort_by(|a, b| a.name.cmp(&b.name));
    kinds
        .into_iter()
        .map(|kind| info::NodeKindInfo::new(py, kind))
        .collect()
}

/// The GPU adapters found, best first, and which one graphs run on (for `backend` and
/// `adapter`, as `Graph.open` takes them).
#[pyfunction]
#[pyo3(signature = (*, backend = None, adapter = None))]
fn adapters(
    py: Python<'_>,
    backend: Option<String>,
    adapter: Option<String>,
) -> PyResult<Vec<info::Adapter>> {
    let gpu = py
        .detach(|| shared::device(backend, adapter, &shared::library(&[])))
        .map_err(errors::gpu)?;
    Ok(gpu
        .candidates
        .iter()
        .map(|c| {
            let chosen = c.name == gpu.chosen.name && c.backend == gpu.chosen.backend;
            info::Adapter::new(c, chosen)
        })
        .collect())
}

/// The standard graphs, by name, with what each does: the names `Graph.open` takes.
#[pyfunction]
fn graphs() -> Vec<(String, String)> {
    warpgraph_runtime::standard_graphs()
        .into_iter()
        .map(|(name, path)| {
            let description = warpgraph_graph::Graph::load(&path)
                .map(|g| g.description)
                .unwrap_or_default();
            (name, description)
        })
        .collect()
}

/// The port types, by the names the package uses.
#[pyfunction]
fn port_types() -> Vec<String> {
    warpgraph_graph::PortType::ALL
        .into_iter()
        .filter(|t| *t != warpgraph_graph::PortType::Any)
        .map(type_name)
        .collect()
}

#[pymodule]
mod _warpgraph {
    #[pymodule_export]
    use super::{
        _remove_orphaned_temporaries, adapters, graphs, nodes, port_types, read_image, write_image,
    };
    #[pymodule_export]
    use crate::errors::{Error, GpuError, UsageError, ValidationError};
    #[pymodule_export]
    use crate::graph::{Graph, check};
    #[pymodule_export]
    use crate::info::{Adapter, NodeKindInfo, NodeRun, Parameter, PassRun, Port, Report};
    #[pymodule_export]
    use crate::picture::{Picture, show};

    #[pymodule_init]
    fn init(m: &pyo3::Bound<'_, pyo3::types::PyModule>) -> pyo3::PyResult<()> {
        use pyo3::types::PyModuleMethods;
        m.add("__version__", env!("CARGO_PKG_VERSION"))
    }
}
