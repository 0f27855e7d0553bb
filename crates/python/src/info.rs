//! The plain descriptions the package hands out: ports, parameters, node kinds, adapters and
//! run reports, each a frozen object with a readable `repr`.

use std::path::PathBuf;

use pyo3::IntoPyObjectExt;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyFloat, PyString};
use warpgraph_graph::{Literal, NodeKind, ParamKind, ParamValue, PortType};
use warpgraph_runtime::gpu::AdapterSummary;

/// The name Python code uses for a port type: `color`, `scalar`, `vector`, `tensor`,
/// `warp`, `mask` (`any` for a port that takes every type).
pub fn type_name(ty: PortType) -> String {
    ty.to_string().to_lowercase()
}

/// The port type a name means (`colour` is accepted for `color`).
pub fn parse_type(text: &str) -> Result<PortType, String> {
    let lower = text.to_ascii_lowercase();
    let lower = if lower == "colour" {
        "color".to_string()
    } else {
        lower
    };
    PortType::ALL
        .into_iter()
        .filter(|t| *t != PortType::Any)
        .find(|t| type_name(*t) == lower)
        .ok_or_else(|| {
            format!("`{text}`: not a port type (color, scalar, vector, tensor, warp or mask)")
        })
}

/// An input or output: of a graph, or of a node kind.
#[pyclass(module = "warpgraph", frozen, get_all)]
#[derive(Clone)]
pub struct Port {
    /// Its name.
    pub name: String,
    /// Its port type: `color`, `scalar`, `vector`, `tensor`, `warp` or `mask`.
    pub r#type: String,
    /// What it holds or is for.
    pub description: String,
    /// For an input: whether it may be left unbound.
    pub optional: bool,
}

impl Port {
    pub fn new(name: &str, ty: PortType, description: &str, optional: bool) -> Port {
        Port {
            name: name.to_string(),
            r#type: type_name(ty),
            description: description.to_string(),
            optional,
        }
    }
}

#[pymethods]
impl Port {
    fn __repr__(&self) -> String {
        let optional = if self.optional { ", optional" } else { "" };
        format!("<Port {}: {}{optional}>", self.name, self.r#type)
    }
}

/// A parameter: of a graph (exposed) or of a node kind.
#[pyclass(module = "warpgraph", frozen, get_all)]
pub struct Parameter {
    /// Its name.
    pub name: String,
    /// Its type: `float`, `int`, `bool`, `enum`, `vec2`, `vec4`, `colour` or `path`.
    pub r#type: String,
    /// What it controls.
    pub description: String,
    /// The value a node that does not set it has.
    pub default: Py<PyAny>,
    /// The value it has now (the default for a node kind's parameter).
    pub value: Py<PyAny>,
    /// The smallest value allowed, if any.
    pub min: Option<f64>,
    /// The largest value allowed, if any.
    pub max: Option<f64>,
    /// For an `enum`: the names allowed.
    pub choices: Option<Vec<String>>,
}

impl Parameter {
    pub fn new(
        py: Python<'_>,
        name: &str,
        description: &str,
        kind: &ParamKind,
        value: &ParamValue,
    ) -> PyResult<Parameter> {
        let (min, max) = match kind {
            ParamKind::Float { min, max, .. }
            | ParamKind::Vec2 { min, max, .. }
            | ParamKind::Vec4 { min, max, .. } => (*min, *max),
            ParamKind::Int { min, max, .. } => (min.map(|v| v as f64), max.map(|v| v as f64)),
            _ => (None, None),
        };
        let choices = match kind {
            ParamKind::Enum { choices, .. } => Some(choices.clone()),
            _ => None,
        };
        Ok(Parameter {
            name: name.to_string(),
            r#type: kind.type_name().to_string(),
            description: description.to_string(),
            default: value_to_py(py, &kind.default_value())?,
            value: value_to_py(py, value)?,
            min,
            max,
            choices,
        })
    }
}

#[pymethods]
impl Parameter {
    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let range = match (self.min, self.max) {
            (Some(lo), Some(hi)) => format!(" in [{lo}, {hi}]"),
            (Some(lo), None) => format!(" >= {lo}"),
            (None, Some(hi)) => format!(" <= {hi}"),
            (None, None) => String::new(),
        };
        Ok(format!(
            "<Parameter {}: {} = {}{range}, default {}>",
            self.name,
            self.r#type,
            self.value.bind(py).repr()?,
            self.default.bind(py).repr()?
        ))
    }
}

/// A parameter value as Python holds it: a number, a bool, a string or a tuple of numbers.
pub fn value_to_py(py: Python<'_>, value: &ParamValue) -> PyResult<Py<PyAny>> {
    match value {
        ParamValue::Float(v) => v.into_py_any(py),
        ParamValue::Int(v) => v.into_py_any(py),
        ParamValue::Bool(v) => v.into_py_any(py),
        ParamValue::Enum(v) | ParamValue::Path(v) => v.into_py_any(py),
        ParamValue::Vec2(v) => (v[0], v[1]).into_py_any(py),
        ParamValue::Vec4(v) | ParamValue::Color(v) => (v[0], v[1], v[2], v[3]).into_py_any(py),
    }
}

/// A Python value as a graph file would write it, for the parameter's type to interpret.
pub fn literal(value: &Bound<'_, PyAny>) -> Result<Literal, String> {
    if let Ok(b) = value.cast::<PyBool>() {
        return Ok(Literal::Bool(b.is_true()));
    }
    if value.is_instance_of::<PyFloat>() {
        return value
            .extract::<f64>()
            .map(Literal::Float)
            .map_err(|e| e.to_string());
    }
    if let Ok(i) = value.extract::<i64>() {
        return Ok(Literal::Int(i));
    }
    if let Ok(f) = value.extract::<f64>() {
        return Ok(Literal::Float(f));
    }
    if value.is_instance_of::<PyString>() {
        return value
            .extract::<String>()
            .map(Literal::Str)
            .map_err(|e| e.to_string());
    }
    if value.hasattr("__fspath__").unwrap_or(false) {
        let path = value.extract::<PathBuf>().map_err(|e| e.to_string())?;
        return Ok(Literal::Str(path.to_string_lossy().into_owned()));
    }
    if let Ok(list) = value.extract::<Vec<f64>>() {
        return Ok(Literal::List(list));
    }
    let type_name = value
        .get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_default();
    Err(format!(
        "a value of type {type_name} is not a parameter value (a number, a bool, a string, a \
         path or a sequence of numbers)"
    ))
}

/// A node kind of the library.
#[pyclass(module = "warpgraph", frozen, get_all)]
pub struct NodeKindInfo {
    /// Its name, as graph files write it.
    pub name: String,
    /// Its category in the editor's library.
    pub category: String,
    /// What it does.
    pub description: String,
    /// Its input ports.
    pub inputs: Vec<Port>,
    /// Its output ports.
    pub outputs: Vec<Port>,
    /// Its parameters, their values the defaults.
    pub parameters: Vec<Py<Parameter>>,
    /// The manifest it was read from.
    pub origin: PathBuf,
}

impl NodeKindInfo {
    pub fn new(py: Python<'_>, kind: &NodeKind) -> PyResult<NodeKindInfo> {
        let parameters = kind
            .params
            .iter()
            .map(|p| {
                Py::new(
                    py,
                    Parameter::new(
                        py,
                        &p.name,
                        &p.description,
                        &p.value,
                        &p.value.default_value(),
                    )?,
                )
            })
            .collect::<PyResult<Vec<_>>>()?;
        Ok(NodeKindInfo {
            name: kind.name.clone(),
            category: kind.category.clone(),
            description: kind.description.clone(),
            inputs: kind
                .inputs
                .iter()
                .map(|i| Port::new(&i.name, i.ty, &i.description, i.optional))
                .collect(),
            outputs: kind
                .outputs
                .iter()
                .map(|o| Port::new(&o.name, o.ty, &o.description, false))
                .collect(),
            parameters,
            origin: kind.origin.clone(),
        })
    }
}

#[pymethods]
impl NodeKindInfo {
    fn __repr__(&self) -> String {
        let names = |ports: &[Port]| {
            ports
                .iter()
                .map(|p| format!("{}: {}", p.name, p.r#type))
                .collect::<Vec<_>>()
                .join(", ")
        };
        format!(
            "<NodeKind {} ({}) -> ({})>",
            self.name,
            names(&self.inputs),
            names(&self.outputs)
        )
    }
}

/// A GPU adapter found on this machine.
#[pyclass(module = "warpgraph", frozen, get_all)]
pub struct Adapter {
    /// Its name (`llvmpipe (LLVM 15.0.6, 256 bits)`, `NVIDIA H100`).
    pub name: String,
    /// The API it is reached through: `vulkan`, `gl`, `metal` or `dx12`.
    pub backend: String,
    /// `discrete`, `integrated`, `virtual`, `cpu` or `other`.
    pub device_type: String,
    /// Its driver and the driver's version, when the adapter says.
    pub driver: String,
    /// Why it cannot run the node library, if it cannot.
    pub unusable: Option<String>,
    /// Whether graphs opened without a choice run on it.
    pub chosen: bool,
}

impl Adapter {
    pub fn new(summary: &AdapterSummary, chosen: bool) -> Adapter {
        let device_type = match summary.device_type {
            wgpu::DeviceType::DiscreteGpu => "discrete",
            wgpu::DeviceType::IntegratedGpu => "integrated",
            wgpu::DeviceType::VirtualGpu => "virtual",
            wgpu::DeviceType::Cpu => "cpu",
            wgpu::DeviceType::Other => "other",
        };
        Adapter {
            name: summary.name.clone(),
            backend: summary.backend.to_str().to_string(),
            device_type: device_type.to_string(),
            driver: summary.driver.clone(),
            unusable: summary.unusable.clone(),
            chosen,
        }
    }
}

#[pymethods]
impl Adapter {
    fn __repr__(&self) -> String {
        let mark = if self.chosen { ", chosen" } else { "" };
        let unusable = self
            .unusable
            .as_deref()
            .map(|r| format!(", unusable: {r}"))
            .unwrap_or_default();
        format!(
            "<Adapter {} ({}, {}){mark}{unusable}>",
            self.name, self.backend, self.device_type
        )
    }
}

/// A node that ran in an evaluation.
#[pyclass(module = "warpgraph", frozen, get_all)]
#[derive(Clone)]
pub struct NodeRun {
    /// The node's id.
    pub id: String,
    /// Its kind.
    pub kind: String,
    /// Why it ran: `not computed yet`, `settings changed`, `input `x` changed`.
    pub reason: String,
    /// Compute dispatches it recorded.
    pub dispatches: u32,
    /// Its GPU time in milliseconds, where the adapter has timestamp queries.
    pub gpu_ms: Option<f64>,
    /// Each pass of its manifest, timed on its own, when `Graph.time_passes` is set; else
    /// empty.
    pub passes: Vec<PassRun>,
}

/// `, 12.345 ms` for a GPU time in a repr, nothing without one.
fn gpu_suffix(gpu_ms: Option<f64>) -> String {
    gpu_ms.map(|ms| format!(", {ms:.3} ms")).unwrap_or_default()
}

/// One pass of a node's manifest, as it ran.
#[pyclass(module = "warpgraph", frozen, get_all)]
#[derive(Clone)]
pub struct PassRun {
    /// Its position in the manifest (from 1) and its entry point: `3:pyramid_reduce`.
    pub name: String,
    /// Compute dispatches it took (a pyramid or a repeated pass takes several).
    pub dispatches: u32,
    /// Its GPU time in milliseconds, where the adapter has timestamp queries.
    pub gpu_ms: Option<f64>,
}

#[pymethods]
impl PassRun {
    fn __repr__(&self) -> String {
        let gpu = gpu_suffix(self.gpu_ms);
        format!(
            "<PassRun {} ({} dispatches){gpu}>",
            self.name, self.dispatches
        )
    }
}

#[pymethods]
impl NodeRun {
    fn __repr__(&self) -> String {
        let gpu = gpu_suffix(self.gpu_ms);
        format!(
            "<NodeRun {} ({}): {}{gpu}>",
            self.id, self.kind, self.reason
        )
    }
}

/// What an evaluation did.
#[pyclass(module = "warpgraph", frozen, get_all)]
#[derive(Clone)]
pub struct Report {
    /// The ids of the nodes that ran, in the order they ran.
    pub nodes_run: Vec<String>,
    /// Each node that ran, why, and its GPU time.
    pub nodes: Vec<NodeRun>,
    /// The GPU time of the nodes that ran, in milliseconds, where the adapter can tell.
    pub gpu_ms: Option<f64>,
    /// The evaluation's wall time, read-backs included, in milliseconds.
    pub total_ms: f64,
}

impl Report {
    pub fn from_engine(report: &warpgraph_runtime::Report) -> Report {
        Report {
            nodes_run: report.ran.iter().map(|r| r.id.clone()).collect(),
            nodes: report
                .ran
                .iter()
                .map(|r| NodeRun {
                    id: r.id.clone(),
                    kind: r.kind.clone(),
                    reason: r.reason.to_string(),
                    dispatches: r.dispatches,
                    gpu_ms: r.gpu_ms,
                    passes: r
                        .passes
                        .iter()
                        .map(|p| PassRun {
                            name: p.name.clone(),
                            dispatches: p.dispatches,
                            gpu_ms: p.gpu_ms,
                        })
                        .collect(),
                })
                .collect(),
            gpu_ms: report.gpu_ms(),
            total_ms: report.total_ms,
        }
    }
}

#[pymethods]
impl Report {
    fn __repr__(&self) -> String {
        let gpu = self
            .gpu_ms
            .map(|ms| format!(", GPU {ms:.1} ms"))
            .unwrap_or_default();
        format!(
            "<Report {} nodes ran ({}) in {:.1} ms{gpu}>",
            self.nodes_run.len(),
            self.nodes_run.join(", "),
            self.total_ms
        )
    }
}
