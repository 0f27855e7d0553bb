//! The package's exceptions, and how the runtime's errors become them: the same texts as
//! the command line's (the CLI's `error:` line, then its details), under a class that says
//! whose fault it is.

use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::PyList;
use warpgraph_runtime::EngineError;
use warpgraph_runtime::open::GraphProblems;

pyo3::create_exception!(
    warpgraph,
    Error,
    PyException,
    "Base class of every error warpgraph raises."
);
pyo3::create_exception!(
    warpgraph,
    ValidationError,
    Error,
    "The graph cannot be used: its `problems` attribute lists every problem found, one \
     string each, as `warpgraph validate` prints them."
);
pyo3::create_exception!(
    warpgraph,
    UsageError,
    Error,
    "What the caller gave is at fault: an unknown input, output or parameter, a value out of \
     range, an array that does not fit its port, a file that cannot be read."
);
pyo3::create_exception!(
    warpgraph,
    GpuError,
    Error,
    "No adapter can run the graph, the device was lost, or the GPU failed or timed out."
);

/// A [`ValidationError`] carrying its problems.
pub fn validation(py: Python<'_>, problems: GraphProblems) -> PyErr {
    let err = ValidationError::new_err(problems.to_string());
    // A graph that cannot be read at all has one problem: that.
    let listed = if problems.details.is_empty() {
        vec![problems.summary.clone()]
    } else {
        problems.details.clone()
    };
    let list = PyList::new(py, &listed).map(|l| err.value(py).setattr("problems", l));
    match list {
        Ok(Ok(())) => err,
        Ok(Err(e)) | Err(e) => e,
    }
}

/// The class an engine error belongs to: what the caller gave (as for the command line's
/// exit code 2), the GPU, or anything else.
pub fn engine(py: Python<'_>, e: EngineError) -> PyErr {
    match e {
        EngineError::Invalid(diagnostics) => validation(
            py,
            GraphProblems {
                summary: "the graph is not valid".to_string(),
                details: diagnostics.iter().map(|d| d.to_string()).collect(),
            },
        ),
        e if e.is_callers_fault() => UsageError::new_err(e.to_string()),
        EngineError::Gpu(_)
        | EngineError::GpuTimeout { .. }
        | EngineError::OutOfMemory(_)
        | EngineError::TooMuchMemory { .. } => GpuError::new_err(e.to_string()),
        other => Error::new_err(other.to_string()),
    }
}

/// No adapter, or none that can run the library: the device's own error.
pub fn gpu(e: warpgraph_runtime::GpuError) -> PyErr {
    GpuError::new_err(e.to_string())
}

/// A usage error from a text.
pub fn usage(message: impl Into<String>) -> PyErr {
    UsageError::new_err(message.into())
}
