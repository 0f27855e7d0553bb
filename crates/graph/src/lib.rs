//! The warpgraph graph model, with no GPU dependency: node-kind manifests, graph files,
//! validation and evaluation planning. Everything here runs and is tested without an adapter.

pub mod catalog;
pub mod edit;
pub mod graph;
pub mod kind;
pub mod param;
pub mod plan;
mod ron_util;
pub mod types;
pub mod validate;

pub use catalog::Catalog;
pub use edit::EditError;
pub use graph::{
    Edge, ExposedParam, Frame, Graph, GraphFileError, GraphInput, GraphOutput, Node, ParamRef,
    PortRef,
};
pub use kind::{
    HostKind, InputPort, Levels, ManifestError, NodeKind, Num, PassSpec, SizeRule, TextureSpec,
};
pub use param::{Literal, ParamError, ParamKind, ParamSpec, ParamValue};
pub use plan::{EvalState, Plan, PlannedNode, RunReason};
pub use ron_util::TextError;
pub use types::{PortType, StorageFormat};
pub use validate::{Diagnostic, Problem, Severity, validate};

use std::io::Write;
use std::path::Path;

/// Writes `bytes` to `path` through a temporary file in the same folder and a rename, so
/// readers see either the old file or the whole new one.
pub fn atomic_write(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let name = path.file_name().ok_or_else(|| {
        std::io::Error::new(std::io::ErrorKind::InvalidInput, "path has no file name")
    })?;
    let tmp = dir.join(format!(
        ".{}.{}.tmp",
        name.to_string_lossy(),
        std::process::id()
    ));
    let result = (|| {
        let mut file = std::fs::File::create(&tmp)?;
        file.write_all(bytes)?;
        file.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}
