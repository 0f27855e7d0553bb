//! `warpgraph.Graph`: a graph bound to an engine that stays alive inside the object, so that
//! a second `run` re-runs only what changed since the first.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use pyo3::prelude::*;
use pyo3::pyclass_init::PyClassInitializer;
use pyo3::types::{PyDict, PyString};
use warpgraph_files::FileRole;
use warpgraph_graph::{Literal, PortRef, PortType, edit};
use warpgraph_runtime::image_io::{self, Encoding};
use warpgraph_runtime::{Engine, EngineError, ImageData, Request};

use crate::arrays::{self, ArrayImage};
use crate::errors::{self, usage};
use crate::info::{self, Parameter, Port, Report};
use crate::shared;

/// A graph bound to a GPU device, its nodes' outputs kept on the GPU between runs.
///
/// Open one with `Graph.open("flow_warp")` (a standard graph's name) or
/// `Graph.open("path/to/graph.ron")`, then `run` it on arrays or files. A `Graph` may be
/// used from several threads; their runs take turns.
#[pyclass(module = "warpgraph", name = "Graph")]
pub struct Graph {
    path: PathBuf,
    examples: Vec<(String, PathBuf)>,
    /// Everything the engine touches, locked only with the GIL released (a run holds it for
    /// the whole evaluation; a thread waiting for it must not hold the GIL meanwhile).
    state: Mutex<State>,
}

struct State {
    engine: Engine,
    /// The digest of the array each input was last given, so that handing the same array
    /// again changes nothing.
    arrays: HashMap<String, blake3::Hash>,
    report: Option<Report>,
}

/// What a caller gives for an input.
enum Given {
    File(PathBuf),
    Array(ArrayImage, Option<Encoding>),
    /// `None`: the input is unbound (an optional one then takes its default).
    Nothing,
}

/// An input checked and ready to bind: a file (empty: unbound) or a converted image.
enum Binding {
    File(PathBuf),
    Image(Arc<ImageData>, blake3::Hash),
}

/// What a run returns for an output: its values, or its visualisation.
enum Produced {
    Values(ImageData),
    Picture {
        width: u32,
        height: u32,
        rgb: Vec<u8>,
    },
}

/// An error raised inside the engine's lock, turned into an exception once the GIL is back.
enum Failure {
    Engine(EngineError),
    Usage(String),
    Invalid(warpgraph_runtime::open::GraphProblems),
}

impl From<EngineError> for Failure {
    fn from(e: EngineError) -> Self {
        Failure::Engine(e)
    }
}

impl Failure {
    fn into_py(self, py: Python<'_>) -> PyErr {
        match self {
            Failure::Engine(e) => errors::engine(py, e),
            Failure::Usage(message) => usage(message),
            Failure::Invalid(problems) => errors::validation(py, problems),
        }
    }
}

impl Graph {
    /// Runs `f` on the state with the GIL released.
    fn with_state<R: Send>(
        &self,
        py: Python<'_>,
        f: impl FnOnce(&mut State) -> Result<R, Failure> + Send,
    ) -> PyResult<R> {
        py.detach(|| {
            let mut state = self.state.lock().unwrap_or_else(|e| e.into_inner());
            f(&mut state)
        })
        .map_err(|failure| failure.into_py(py))
    }
}

#[pymethods]
impl Graph {
    /// Opens a graph: a standard graph's name (`"flow_warp"`; `warpgraph.graphs()` lists them)
    /// or a graph file. `nodes` adds folders of node kinds to the standard library; `backend`
    /// (`"vulkan"`, `"gl"`, `"metal"`, `"dx12"`, comma-separated) and `adapter` (part of its
    /// name) choose the GPU, as `--backend` and `--adapter` do. Graphs opened with the same
    /// choice share one device.
    ///
    /// Raises `ValidationError` (with every problem) if the graph is not valid, `GpuError`
    /// if no adapter can run it. `nonfinite` (`"error"`, `"zero"` or `"clamp"`) and
    /// `accept_truncated` are the command line's `--nonfinite` and `--accept-truncated`:
    /// what to do with NaN and infinite values in float inputs (arrays and files), and
    /// whether a JPEG that ends early is accepted.
    #[staticmethod]
    #[pyo3(signature = (
        graph, *, nodes = Vec::new(), backend = None, adapter = None, nonfinite = "error",
        accept_truncated = false
    ))]
    fn open(
        py: Python<'_>,
        graph: PathBuf,
        nodes: Vec<PathBuf>,
        backend: Option<String>,
        adapter: Option<String>,
        nonfinite: &str,
        accept_truncated: bool,
    ) -> PyResult<Graph> {
        let non_finite: image_io::NonFinitePolicy = nonfinite
            .parse()
            .map_err(|e: String| usage(format!("nonfinite: {e}")))?;
        if let Some(list) = &backend {
            let unknown = warpgraph_runtime::gpu::unknown_backends(list);
            if !unknown.is_empty() {
                return Err(usage(format!(
                    "backend {list}: unknown backend {}; the backends are {}",
                    unknown.join(", "),
                    warpgraph_runtime::gpu::BACKEND_NAMES.join(", ")
                )));
            }
        }
        let nodes = shared::node_dirs(&nodes).map_err(usage)?;
        let opened = py.detach(|| {
            let library = shared::library(&nodes);
            warpgraph_runtime::open::open_graph(&library, &graph).map(|opened| (library, opened))
        });
        let (library, opened) = opened.map_err(|problems| errors::validation(py, problems))?;
        if !nodes.is_empty() {
            // A kind someone is writing that does not load must not pass unnoticed.
            for error in library.errors() {
                warn(py, &format!("node library: {error}"))?;
            }
        }
        if let Some(note) = &opened.note {
            warn(py, note)?;
        }
        for warning in &opened.warnings {
            warn(py, &format!("{}: {warning}", opened.path.display()))?;
        }
        let gpu = py
            .detach(|| shared::device(backend, adapter, &library))
            .map_err(errors::gpu)?;
        let examples = examples(&opened.graph, &opened.base_dir);
        let mut engine = Engine::new(gpu, library);
        engine.set_graph(opened.graph, &opened.base_dir);
        engine.set_load_options(image_io::LoadOptions {
            non_finite,
            accept_truncated,
            ..engine.load_options()
        });
        Ok(Graph {
            path: opened.path,
            examples,
            state: Mutex::new(State {
                engine,
                arrays: HashMap::new(),
                report: None,
            }),
        })
    }

    /// The graph file.
    #[getter]
    fn path(&self) -> PathBuf {
        self.path.clone()
    }

    /// The graph's name: its file's name without the extension.
    #[getter]
    fn name(&self) -> String {
        graph_name(&self.path)
    }

    /// What the graph does, as its file says.
    #[getter]
    fn description(&self, py: Python<'_>) -> PyResult<String> {
        self.with_state(py, |s| Ok(s.engine.graph().description.clone()))
    }

    /// The name of the adapter the graph runs on, and its backend.
    #[getter]
    fn adapter(&self, py: Python<'_>) -> PyResult<String> {
        self.with_state(py, |s| Ok(s.engine.gpu().chosen.to_string()))
    }

    /// The graph's inputs by name: their port type, whether they are optional, what they
    /// are for.
    #[getter]
    fn inputs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let ports = self.with_state(py, |s| {
            let engine = &s.engine;
            Ok(engine
                .graph()
                .inputs
                .iter()
                .map(|input| {
                    let ty = engine
                        .input_decoder(&input.name)
                        .map_or(PortType::Any, |d| d.port_type());
                    let port = Port::new(&input.name, ty, &input.description, input.optional);
                    (input.name.clone(), port)
                })
                .collect::<Vec<_>>())
        })?;
        ordered_dict(py, ports)
    }

    /// The example file of each input that has one (or the file its node reads, when the
    /// graph file binds one), by input name, as the file gives them: `g.run(**g.examples)`
    /// runs the graph on them (for the standard graphs, the bundled samples).
    #[getter]
    fn examples(&self) -> HashMap<String, PathBuf> {
        self.examples.iter().cloned().collect()
    }

    /// The graph's outputs by name: their port type and what they hold.
    #[getter]
    fn outputs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let ports = self.with_state(py, |s| {
            let engine = &s.engine;
            Ok(engine
                .graph()
                .outputs
                .iter()
                .map(|output| {
                    let ty = engine.port_type(&output.port).unwrap_or(PortType::Any);
                    let port = Port::new(&output.name, ty, &output.description, false);
                    (output.name.clone(), port)
                })
                .collect::<Vec<_>>())
        })?;
        ordered_dict(py, ports)
    }

    /// The graph's exposed parameters by name: type, range, default and current value.
    #[getter]
    fn parameters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let specs = self.with_state(py, |s| {
            let engine = &s.engine;
            let graph = engine.graph();
            let catalog = engine.library().catalog();
            Ok(graph
                .parameters
                .iter()
                .filter_map(|exposed| {
                    let target = exposed.targets.first()?;
                    let kind = edit::param_kind(graph, catalog, target).ok()?;
                    let value = graph
                        .node(&target.node)
                        .and_then(|n| n.params.get(&target.param))
                        .and_then(|literal| kind.coerce(literal).ok())
                        .unwrap_or_else(|| kind.default_value());
                    Some((
                        exposed.name.clone(),
                        exposed.description.clone(),
                        kind.clone(),
                        value,
                    ))
                })
                .collect::<Vec<_>>())
        })?;
        let parameters = specs
            .into_iter()
            .map(|(name, description, kind, value)| {
                let parameter = Parameter::new(py, &name, &description, &kind, &value)?;
                Ok((name, parameter))
            })
            .collect::<PyResult<Vec<_>>>()?;
        ordered_dict(py, parameters)
    }

    /// Sets parameters by exposed name (`g.set(alpha=-1.0)`) or as `node.param`
    /// (`g.set(**{"blur.sigma": 3})`). Values are checked against the parameter's type and
    /// range first; nothing changes unless every value is accepted.
    #[pyo3(signature = (**params))]
    fn set(&self, py: Python<'_>, params: Option<&Bound<'_, PyDict>>) -> PyResult<()> {
        let literals = literals(params)?;
        self.with_state(py, move |s| {
            let engine = &mut s.engine;
            let values = checked_values(engine.graph(), engine.library().catalog(), &literals)?;
            for (target, value) in values {
                engine.set_param(&target, value)?;
            }
            Ok(())
        })
    }

    /// Evaluates the graph and returns the outputs asked for (all graph outputs by default;
    /// `node.port` names any node's output) as a dict of NumPy `float32` arrays of the
    /// port's values: `H x W` for scalars and masks, `H x W x 2` for vector and warp fields,
    /// `H x W x 4` for colour (linear RGBA) and tensors (xx, xy, yy).
    ///
    /// Inputs are given by name, as arrays or file paths: `g.run(image=photo, mask="m.png")`.
    /// An input not given keeps what it was given last; a required input must be given once
    /// (`g.run(**g.examples)` runs the graph on its example files). Arrays are
    /// `H x W` or `H x W x C` (C = 1 grey, 2 grey and alpha, 3 RGB, 4 RGBA) of `uint8`,
    /// `uint16` or `float32`. `encoding` says how their values are encoded: `"srgb"` or
    /// `"linear"`, for all of them or as a dict by input name. By default integer arrays are
    /// encoded as a file of the same samples would be read (sRGB for colour inputs, linear
    /// for masks), and float arrays are linear.
    ///
    /// `visualize` lists outputs (or is `True` for all) to return as `H x W x 3` `uint8`
    /// sRGB pictures instead: colour as it is, scalars through a colour map, vector fields
    /// and tensors as hue and brightness, what an 8-bit PNG of the output holds.
    ///
    /// Only the nodes that what changed affects run again; `report` says which ran.
    #[pyo3(signature = (*, outputs = None, encoding = None, visualize = None, **inputs))]
    fn run<'py>(
        &self,
        py: Python<'py>,
        outputs: Option<Vec<String>>,
        encoding: Option<Bound<'py, PyAny>>,
        visualize: Option<Bound<'py, PyAny>>,
        inputs: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let encodings = Encodings::from_py(encoding.as_ref())?;
        let mut given = Vec::new();
        for (name, value) in inputs.into_iter().flatten() {
            let name: String = name.extract()?;
            let what = format!("input `{name}`");
            let item = if value.is_none() {
                Given::Nothing
            } else if value.is_instance_of::<PyString>() || value.hasattr("__fspath__")? {
                if encodings.by_input.contains_key(&name) {
                    return Err(usage(format!(
                        "encoding of `{name}`: it is given as a file, which is decoded as the \
                         input node's `encoding` parameter says (set that instead)"
                    )));
                }
                Given::File(warpgraph_files::paths::absolute(
                    &value.extract::<PathBuf>()?,
                ))
            } else {
                let array = arrays::from_numpy(&value, &what)?;
                let encoding = encodings
                    .of(&name)
                    .or(array.is_float().then_some(Encoding::Linear));
                Given::Array(array, encoding)
            };
            given.push((name, item));
        }
        let visualize = Visualize::from_py(visualize.as_ref())?;
        let encoded: Vec<String> = encodings.by_input.into_keys().collect();
        let (produced, report) =
            self.with_state(py, move |s| s.run(outputs, given, &encoded, &visualize))?;
        let result = PyDict::new(py);
        for (name, value) in produced {
            match value {
                Produced::Values(image) => result.set_item(name, arrays::to_numpy(py, image)?)?,
                Produced::Picture { width, height, rgb } => {
                    result.set_item(name, arrays::rgb8_to_numpy(py, width, height, rgb)?)?
                }
            }
        }
        self.with_state(py, move |s| {
            s.report = Some(report);
            Ok(())
        })?;
        Ok(result)
    }

    /// Whether runs time each pass of a node on its own (`NodeRun.passes` in the report),
    /// each then a compute pass of its own; off by default.
    #[getter]
    fn time_passes(&self, py: Python<'_>) -> PyResult<bool> {
        self.with_state(py, |s| Ok(s.engine.pass_timings()))
    }

    #[setter]
    fn set_time_passes(&self, py: Python<'_>, on: bool) -> PyResult<()> {
        self.with_state(py, move |s| {
            s.engine.set_pass_timings(on);
            Ok(())
        })
    }

    /// What the last `run` did: the nodes that ran and why, and how long it took.
    #[getter]
    fn report(&self, py: Python<'_>) -> PyResult<Option<Report>> {
        self.with_state(py, |s| Ok(s.report.clone()))
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let name = self.name();
        self.with_state(py, move |s| {
            let graph = s.engine.graph();
            let names = |v: Vec<&str>| {
                if v.is_empty() {
                    "none".to_string()
                } else {
                    v.join(", ")
                }
            };
            Ok(format!(
                "<warpgraph.Graph {name}: inputs {}; outputs {}; parameters {}>",
                names(graph.inputs.iter().map(|i| i.name.as_str()).collect()),
                names(graph.outputs.iter().map(|o| o.name.as_str()).collect()),
                names(graph.parameters.iter().map(|p| p.name.as_str()).collect()),
            ))
        })
    }
}

impl State {
    fn run(
        &mut self,
        outputs: Option<Vec<String>>,
        given: Vec<(String, Given)>,
        encoded: &[String],
        visualize: &Visualize,
    ) -> Result<(Vec<(String, Produced)>, Report), Failure> {
        let engine = &mut self.engine;
        let input_names: Vec<String> = engine
            .graph()
            .inputs
            .iter()
            .map(|i| i.name.clone())
            .collect();
        if let Some(stray) = encoded.iter().find(|n| !input_names.contains(n)) {
            return Err(Failure::Usage(format!(
                "encoding: the graph has no input `{stray}` (its inputs: {})",
                input_names.join(", ")
            )));
        }
        // Every input is checked and converted before any is bound, so that a call that
        // fails changes nothing.
        let mut bindings = Vec::new();
        for (name, item) in given {
            if !input_names.contains(&name) {
                return Err(Failure::Usage(format!(
                    "the graph has no input `{name}` (its inputs: {})",
                    if input_names.is_empty() {
                        "none".to_string()
                    } else {
                        input_names.join(", ")
                    }
                )));
            }
            let decoder = engine.input_decoder(&name)?;
            let binding = match item {
                Given::File(path) => {
                    warpgraph_files::check_readable(&path, FileRole::Image)
                        .map_err(|e| Failure::Usage(format!("input `{name}`: {e}")))?;
                    Binding::File(path)
                }
                Given::Nothing => Binding::File(PathBuf::new()),
                Given::Array(array, encoding) => {
                    let digest = array.digest(encoding);
                    if self.arrays.get(&name) == Some(&digest) {
                        continue;
                    }
                    let image = decoder.from_samples(
                        array.width,
                        array.height,
                        array.channels,
                        array.samples,
                        encoding,
                    )?;
                    Binding::Image(Arc::new(image), digest)
                }
            };
            bindings.push((name, decoder.node().to_string(), binding));
        }
        for (name, node, binding) in bindings {
            match binding {
                Binding::File(path) => {
                    engine.provide_image(&node, None);
                    self.arrays.remove(&name);
                    engine.set_input_path(&name, &path)?;
                }
                Binding::Image(image, digest) => {
                    engine.provide_image(&node, Some(image));
                    self.arrays.insert(name, digest);
                }
            }
        }
        let missing: Vec<&str> = engine
            .graph()
            .inputs
            .iter()
            .filter(|i| !i.optional && !self.arrays.contains_key(&i.name))
            .filter(|i| {
                let path = engine
                    .graph()
                    .node(&i.node)
                    .and_then(|n| n.params.get("path"));
                !matches!(path, Some(Literal::Str(p)) if !p.is_empty())
            })
            .map(|i| i.name.as_str())
            .collect();
        if !missing.is_empty() {
            return Err(Failure::Usage(format!(
                "input `{}` is not given: pass it to run() as an array or a file path \
                 (`graph.examples` has the graph's example files)",
                missing.join("`, `")
            )));
        }
        let names = outputs.unwrap_or_else(|| {
            engine
                .graph()
                .outputs
                .iter()
                .map(|o| o.name.clone())
                .collect()
        });
        if let Visualize::Some(wanted) = visualize
            && let Some(stray) = wanted.iter().find(|w| !names.contains(w))
        {
            return Err(Failure::Usage(format!(
                "visualize: `{stray}` is not among the outputs asked for ({})",
                names.join(", ")
            )));
        }
        let mut ports = Vec::new();
        for name in &names {
            let (port, ty) =
                warpgraph_runtime::open::resolve_port(engine.graph(), engine.library(), name)
                    .map_err(Failure::Usage)?;
            ports.push((name.clone(), port, ty));
        }
        let request = Request {
            read: ports.iter().map(|(_, port, _)| port.clone()).collect(),
            ..Request::default()
        };
        let mut report = engine.evaluate(&request)?;
        let mut produced = Vec::new();
        let mut produced_later: Vec<PortRef> = ports.iter().map(|(_, p, _)| p.clone()).collect();
        for (name, port, ty) in ports {
            // A port asked for twice (by two names) is copied for all but the last.
            let asked_again = produced_later.iter().filter(|p| **p == port).count() > 1;
            produced_later.remove(0);
            let image = if asked_again {
                report.images.get(&port).cloned()
            } else {
                report.images.remove(&port)
            }
            .ok_or_else(|| EngineError::UnknownPort(port.clone()))?;
            let value = if visualize.wants(&name) {
                let rgb = image_io::display_rgb8(&image, ty, Encoding::Srgb);
                Produced::Picture {
                    width: image.width,
                    height: image.height,
                    rgb,
                }
            } else {
                Produced::Values(image)
            };
            produced.push((name, value));
        }
        Ok((produced, Report::from_engine(&report)))
    }
}

/// Checks a job without a GPU, as a client that hands work to other machines does: the
/// graph opens and is valid, every parameter value is accepted, every output exists.
/// Returns the port type of each output asked for (all graph outputs by default). Raises
/// what `Graph.open`, `set` and `run` would.
#[pyfunction]
#[pyo3(signature = (graph, *, outputs = None, params = None, nodes = Vec::new()))]
pub fn check(
    py: Python<'_>,
    graph: PathBuf,
    outputs: Option<Vec<String>>,
    params: Option<&Bound<'_, PyDict>>,
    nodes: Vec<PathBuf>,
) -> PyResult<Vec<(String, String)>> {
    let dirs = shared::node_dirs(&nodes).map_err(usage)?;
    let literals = literals(params)?;
    let checked = py.detach(move || {
        let library = shared::library(&dirs);
        let catalog = library.catalog();
        let opened =
            warpgraph_runtime::open::open_graph(&library, &graph).map_err(Failure::Invalid)?;
        let mut graph = opened.graph;
        for (target, value) in checked_values(&graph, catalog, &literals)? {
            edit::set_param(&mut graph, catalog, &target, value).map_err(EngineError::from)?;
        }
        let names =
            outputs.unwrap_or_else(|| graph.outputs.iter().map(|o| o.name.clone()).collect());
        names
            .into_iter()
            .map(|name| {
                let (_, ty) = warpgraph_runtime::open::resolve_port(&graph, &library, &name)
                    .map_err(Failure::Usage)?;
                Ok((name, info::type_name(ty)))
            })
            .collect::<Result<Vec<_>, Failure>>()
    });
    checked.map_err(|failure| failure.into_py(py))
}

/// `set`'s keyword arguments as graph-file literals, by parameter name.
pub fn literals(params: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<(String, Literal)>> {
    let mut literals = Vec::new();
    for (name, value) in params.into_iter().flatten() {
        let name: String = name.extract()?;
        let literal = info::literal(&value).map_err(|e| usage(format!("{name}: {e}")))?;
        literals.push((name, literal));
    }
    Ok(literals)
}

/// Every target of every named parameter with its value, each checked against the target's
/// type and range: nothing is set unless all are accepted.
pub fn checked_values(
    graph: &warpgraph_graph::Graph,
    catalog: &warpgraph_graph::Catalog,
    literals: &[(String, Literal)],
) -> Result<Vec<(warpgraph_graph::ParamRef, warpgraph_graph::ParamValue)>, EngineError> {
    let mut values = Vec::new();
    for (name, literal) in literals {
        for target in edit::resolve_name(graph, name)? {
            let kind = edit::param_kind(graph, catalog, &target)?;
            let value = kind
                .coerce(literal)
                .map_err(|e| edit::EditError::BadValue {
                    param: target.clone(),
                    message: e.to_string(),
                })?;
            values.push((target, value));
        }
    }
    Ok(values)
}

/// A `UserWarning` (what the command line prints as a warning or a note).
pub fn warn(py: Python<'_>, text: &str) -> PyResult<()> {
    let text = std::ffi::CString::new(text.replace('\0', " ")).unwrap_or_default();
    PyErr::warn(
        py,
        &py.get_type::<pyo3::exceptions::PyUserWarning>(),
        &text,
        1,
    )
}

/// Each input's example file, or the file its node reads when the graph file binds one.
fn examples(graph: &warpgraph_graph::Graph, base_dir: &Path) -> Vec<(String, PathBuf)> {
    graph
        .inputs
        .iter()
        .filter_map(|input| {
            let file = if input.example.is_empty() {
                match graph.node(&input.node)?.params.get("path")? {
                    Literal::Str(path) if !path.is_empty() => path.as_str(),
                    _ => return None,
                }
            } else {
                input.example.as_str()
            };
            let path = warpgraph_files::paths::resolve(base_dir, Path::new(file));
            Some((input.name.clone(), path))
        })
        .collect()
}

/// A dict of `items`, in their order (the graph file's).
fn ordered_dict<'py, T>(py: Python<'py>, items: Vec<(String, T)>) -> PyResult<Bound<'py, PyDict>>
where
    T: pyo3::PyClass + Into<PyClassInitializer<T>>,
{
    let dict = PyDict::new(py);
    for (name, item) in items {
        dict.set_item(name, Py::new(py, item)?)?;
    }
    Ok(dict)
}

/// The name a graph goes by: its file's stem.
pub fn graph_name(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// `run`'s `encoding` argument: one for all arrays, or one per input.
#[derive(Default)]
struct Encodings {
    all: Option<Encoding>,
    by_input: HashMap<String, Encoding>,
}

impl Encodings {
    fn from_py(value: Option<&Bound<'_, PyAny>>) -> PyResult<Encodings> {
        let Some(value) = value.filter(|v| !v.is_none()) else {
            return Ok(Encodings::default());
        };
        if let Ok(dict) = value.cast::<PyDict>() {
            let mut by_input = HashMap::new();
            for (name, encoding) in dict {
                let name: String = name.extract()?;
                by_input.insert(
                    name.clone(),
                    parse_encoding(
                        &encoding.extract::<String>()?,
                        &format!("encoding of `{name}`"),
                    )?,
                );
            }
            return Ok(Encodings {
                all: None,
                by_input,
            });
        }
        Ok(Encodings {
            all: Some(parse_encoding(&value.extract::<String>()?, "encoding")?),
            by_input: HashMap::new(),
        })
    }

    fn of(&self, input: &str) -> Option<Encoding> {
        self.by_input.get(input).copied().or(self.all)
    }
}

/// `"srgb"` or `"linear"`.
pub fn parse_encoding(text: &str, what: &str) -> PyResult<Encoding> {
    match text.to_ascii_lowercase().as_str() {
        "srgb" => Ok(Encoding::Srgb),
        "linear" => Ok(Encoding::Linear),
        _ => Err(usage(format!(
            "{what}: `{text}`: expected \"srgb\" or \"linear\""
        ))),
    }
}

/// `run`'s `visualize` argument: the outputs to return as pictures.
enum Visualize {
    None,
    All,
    Some(Vec<String>),
}

impl Visualize {
    fn from_py(value: Option<&Bound<'_, PyAny>>) -> PyResult<Visualize> {
        let Some(value) = value.filter(|v| !v.is_none()) else {
            return Ok(Visualize::None);
        };
        if let Ok(all) = value.extract::<bool>() {
            return Ok(if all { Visualize::All } else { Visualize::None });
        }
        if let Ok(one) = value.extract::<String>() {
            return Ok(Visualize::Some(vec![one]));
        }
        Ok(Visualize::Some(value.extract::<Vec<String>>()?))
    }

    fn wants(&self, output: &str) -> bool {
        match self {
            Visualize::None => false,
            Visualize::All => true,
            Visualize::Some(names) => names.iter().any(|n| n == output),
        }
    }
}
