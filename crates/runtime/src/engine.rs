//! The executor: evaluates the dirty part of a graph that the requested outputs need, in
//! topological order, in one command encoder and one submit. Node outputs stay on the GPU
//! between evaluations; temporaries come from and return to the texture pool.

use std::collections::{BTreeMap, HashMap};
use std::num::NonZeroU64;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use warpgraph_graph::edit;
use warpgraph_graph::plan::node_fingerprint;
use warpgraph_graph::validate::has_errors;
use warpgraph_graph::{
    Diagnostic, EditError, EvalState, Graph, HostKind, Levels, NodeKind, Num, ParamKind, ParamRef,
    ParamValue, PortRef, PortType, RunReason, SizeRule, StorageFormat, validate,
};

use crate::gpu::GpuContext;
use crate::image_io::{self, Encoding, ImageData, ImageError, SaveOptions};
use crate::library::{
    BindingRole, KindProgram, LibraryError, NodeLibrary, PassProgram, resolve_params,
};
use crate::pool::{GpuTexture, TextureDesc, TexturePool, full_chain_levels, wgpu_format};
use crate::shader::{UniformLayout, UniformType};

/// What to evaluate.
#[derive(Clone, Debug, Default)]
pub struct Request {
    /// Ports to bring up to date on the GPU (editor previews read them in place).
    pub ports: Vec<PortRef>,
    /// Ports to bring up to date and read back to the CPU.
    pub read: Vec<PortRef>,
    /// Also run the graph's image-output nodes that have a path, writing their files.
    pub sinks: bool,
}

/// One node that ran.
#[derive(Clone, Debug, PartialEq)]
pub struct NodeRun {
    pub id: String,
    pub kind: String,
    pub reason: RunReason,
    /// Compute dispatches recorded for it.
    pub dispatches: u32,
    /// GPU time of its passes, where the adapter supports timestamp queries.
    pub gpu_ms: Option<f64>,
}

/// What an evaluation did.
#[derive(Clone, Debug, Default)]
pub struct Report {
    /// The nodes that ran, in the order they ran.
    pub ran: Vec<NodeRun>,
    /// The ports asked for in [`Request::read`].
    pub images: BTreeMap<PortRef, ImageData>,
    /// Files written by image-output nodes.
    pub written: Vec<PathBuf>,
    /// CPU time spent validating, planning, decoding inputs and recording commands.
    pub record_ms: f64,
    /// Wall time until the GPU finished and read-backs were mapped.
    pub total_ms: f64,
}

impl Report {
    pub fn ran_ids(&self) -> Vec<&str> {
        self.ran.iter().map(|r| r.id.as_str()).collect()
    }

    /// The sum of per-node GPU times, when every GPU node has one.
    pub fn gpu_ms(&self) -> Option<f64> {
        let timed: Vec<f64> = self
            .ran
            .iter()
            .filter(|r| r.dispatches > 0)
            .filter_map(|r| r.gpu_ms)
            .collect();
        let gpu_nodes = self.ran.iter().filter(|r| r.dispatches > 0).count();
        (gpu_nodes > 0 && timed.len() == gpu_nodes).then(|| timed.iter().sum())
    }
}

#[derive(Debug, thiserror::Error)]
pub enum EngineError {
    #[error("the graph is not valid:\n{}", list(.0))]
    Invalid(Vec<Diagnostic>),
    #[error("there is no output port `{0}`")]
    UnknownPort(PortRef),
    #[error("there is no graph output `{0}`")]
    UnknownOutput(String),
    #[error(transparent)]
    Edit(#[from] EditError),
    #[error("node `{node}`: no image is bound (set its `path`{hint})")]
    UnboundInput { node: String, hint: String },
    #[error("node `{node}`: {error}")]
    Image { node: String, error: ImageError },
    #[error("node `{node}`: refusing to write {}: it is an input of this graph", path.display())]
    WouldOverwriteInput { node: String, path: PathBuf },
    #[error("node `{node}`, texture `{texture}`: {message}")]
    Size {
        node: String,
        texture: String,
        message: String,
    },
    #[error("node `{node}` (kind `{kind}`): cannot build the pipeline: {message}")]
    Pipeline {
        node: String,
        kind: String,
        message: String,
    },
    #[error("GPU error during evaluation: {0}")]
    Gpu(String),
}

fn list(diagnostics: &[Diagnostic]) -> String {
    diagnostics
        .iter()
        .map(|d| format!("  {d}"))
        .collect::<Vec<_>>()
        .join("\n")
}

/// The image an image-input node provides.
#[derive(Default)]
struct ImageSlot {
    /// Set by [`Engine::set_image`]; wins over the node's `path`.
    provided: Option<Arc<ImageData>>,
    /// The decoded file and the path it came from.
    decoded: Option<(PathBuf, Arc<ImageData>)>,
    /// Bumped whenever `provided` changes or files are reloaded.
    revision: u64,
}

struct Pipeline {
    pipeline: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
}

/// Which view of a texture a binding uses.
#[derive(Clone, Copy)]
enum View {
    AllLevels,
    Level(u32),
}

enum BoundResource {
    Texture(Arc<GpuTexture>, View),
    /// Offset into this evaluation's uniform arena and the binding size.
    Uniform {
        offset: u32,
        size: u32,
    },
}

struct Dispatch {
    pipeline: Arc<Pipeline>,
    label: String,
    entries: Vec<(u32, BoundResource)>,
    workgroups: [u32; 3],
}

/// One dispatch of a pass: its iteration, its mip level, and the bindings whose texture or
/// view differs from the default (ping-pong and pyramid passes).
type PassStep = (u32, u32, HashMap<usize, (Arc<GpuTexture>, View)>);

/// An image to copy into a node's output, in recording order: the texture may have served
/// as an earlier node's temporary in the same submission, so a queue write (which runs
/// before the whole submission) would be overwritten.
struct Upload {
    texture: Arc<GpuTexture>,
    staging: wgpu::Buffer,
    padded_row: u32,
}

/// What one planned node records, in order.
enum Step {
    Dispatches(NodeCommands),
    Upload(Upload),
}

struct NodeCommands {
    index_in_report: usize,
    dispatches: Vec<Dispatch>,
}

struct Readback {
    port: PortRef,
    buffer: wgpu::Buffer,
    desc: TextureDesc,
    padded_row: u32,
}

struct TimestampResources {
    query_set: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    read: wgpu::Buffer,
    capacity: u32,
}

/// A graph bound to a device, with every node's outputs cached on the GPU.
pub struct Engine {
    gpu: Arc<GpuContext>,
    library: Arc<NodeLibrary>,
    graph: Graph,
    /// Relative paths in the graph are resolved against this folder (the graph file's).
    base_dir: PathBuf,
    state: EvalState,
    outputs: HashMap<String, BTreeMap<String, Arc<GpuTexture>>>,
    images: HashMap<String, ImageSlot>,
    pool: TexturePool,
    pipelines: HashMap<(String, u64, usize), Arc<Pipeline>>,
    defaults: HashMap<(StorageFormat, [u64; 4]), Arc<GpuTexture>>,
    uniform_buffer: Option<(wgpu::Buffer, u64)>,
    timestamps: Option<TimestampResources>,
}

impl Engine {
    pub fn new(gpu: Arc<GpuContext>, library: Arc<NodeLibrary>) -> Engine {
        Engine {
            gpu,
            library,
            graph: Graph::new(),
            base_dir: PathBuf::from("."),
            state: EvalState::new(),
            outputs: HashMap::new(),
            images: HashMap::new(),
            pool: TexturePool::default(),
            pipelines: HashMap::new(),
            defaults: HashMap::new(),
            uniform_buffer: None,
            timestamps: None,
        }
    }

    /// Replaces the graph. Nodes that keep their id, settings and inputs keep their outputs.
    pub fn set_graph(&mut self, graph: Graph, base_dir: &Path) {
        self.graph = graph;
        self.base_dir = base_dir.to_path_buf();
        self.drop_removed_nodes();
    }

    pub fn graph(&self) -> &Graph {
        &self.graph
    }

    /// Edits go straight to the graph: the next evaluation finds what changed by comparing
    /// each node's settings with those it last ran with.
    pub fn graph_mut(&mut self) -> &mut Graph {
        &mut self.graph
    }

    pub fn base_dir(&self) -> &Path {
        &self.base_dir
    }

    pub fn library(&self) -> &Arc<NodeLibrary> {
        &self.library
    }

    pub fn gpu(&self) -> &Arc<GpuContext> {
        &self.gpu
    }

    /// Swaps in a reloaded library; nodes whose kind changed re-run at the next evaluation.
    pub fn set_library(&mut self, library: Arc<NodeLibrary>) {
        self.library = library;
        let current: HashMap<&str, u64> = self
            .library
            .catalog()
            .iter()
            .map(|k| (k.name.as_str(), k.revision))
            .collect();
        self.pipelines
            .retain(|(kind, revision, _), _| current.get(kind.as_str()) == Some(revision));
    }

    /// Sets a node's parameter after checking its type and range.
    pub fn set_param(&mut self, target: &ParamRef, value: ParamValue) -> Result<(), EngineError> {
        Ok(edit::set_param(
            &mut self.graph,
            self.library.catalog(),
            target,
            value,
        )?)
    }

    /// Sets a parameter from text, by exposed name or as `node.param` (see
    /// [`edit::set_param_text`]).
    pub fn set_param_text(&mut self, name: &str, text: &str) -> Result<(), EngineError> {
        Ok(edit::set_param_text(
            &mut self.graph,
            self.library.catalog(),
            name,
            text,
        )?)
    }

    /// Points a graph input at an image file.
    pub fn set_input_path(&mut self, input: &str, path: &Path) -> Result<(), EngineError> {
        let text = path.to_string_lossy();
        Ok(edit::bind_input(
            &mut self.graph,
            self.library.catalog(),
            input,
            &text,
        )?)
    }

    /// Feeds an image-input node from memory instead of its file (editor, tests).
    pub fn set_image(&mut self, node: &str, image: ImageData) {
        let slot = self.images.entry(node.to_string()).or_default();
        slot.provided = Some(Arc::new(image));
        slot.revision += 1;
    }

    /// Forgets decoded input files so that they are read again, and re-runs what depends
    /// on them.
    pub fn reload_inputs(&mut self) {
        for slot in self.images.values_mut() {
            slot.decoded = None;
            slot.revision += 1;
        }
    }

    /// Forgets every cached output: the next evaluation runs every needed node.
    pub fn invalidate_all(&mut self) {
        self.state.forget_all();
    }

    /// The port a graph output names.
    pub fn output_port(&self, name: &str) -> Result<PortRef, EngineError> {
        self.graph
            .output(name)
            .map(|o| o.port.clone())
            .ok_or_else(|| EngineError::UnknownOutput(name.to_string()))
    }

    /// The type of an output port.
    pub fn port_type(&self, port: &PortRef) -> Option<PortType> {
        let node = self.graph.node(&port.node)?;
        self.library
            .kind(&node.kind)?
            .output(&port.port)
            .map(|o| o.ty)
    }

    /// The GPU texture currently holding a port, if it was evaluated.
    pub fn texture(&self, port: &PortRef) -> Option<&Arc<GpuTexture>> {
        self.outputs.get(&port.node)?.get(&port.port)
    }

    pub fn pool_stats(&self) -> crate::pool::PoolStats {
        self.pool.stats()
    }

    /// Validates the graph against the library: every problem, errors first.
    pub fn validate(&self) -> Vec<Diagnostic> {
        validate(&self.graph, self.library.catalog())
    }

    /// The library's complaints about the kinds this graph uses.
    pub fn library_errors_for_graph(&self) -> Vec<&LibraryError> {
        let mut errors = Vec::new();
        for node in &self.graph.nodes {
            if self.library.kind(&node.kind).is_none() {
                for e in self.library.errors_for(&node.kind) {
                    if !errors.contains(&e) {
                        errors.push(e);
                    }
                }
            }
        }
        errors
    }

    fn drop_removed_nodes(&mut self) {
        self.state.retain_nodes(&self.graph);
        let graph = &self.graph;
        let removed: Vec<String> = self
            .outputs
            .keys()
            .filter(|id| graph.node(id).is_none())
            .cloned()
            .collect();
        for id in removed {
            if let Some(textures) = self.outputs.remove(&id) {
                for tex in textures.into_values() {
                    self.pool.release(tex);
                }
            }
        }
        self.images.retain(|id, _| graph.node(id).is_some());
    }

    fn kind_of(&self, node: &str) -> Option<Arc<NodeKind>> {
        let n = self.graph.node(node)?;
        self.library.kind(&n.kind).cloned()
    }

    fn resolve_path(&self, text: &str) -> PathBuf {
        let p = Path::new(text);
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            self.base_dir.join(p)
        }
    }

    /// Image-input nodes with neither a provided image nor a path.
    fn unbound_inputs(&self) -> Vec<String> {
        self.graph
            .nodes
            .iter()
            .filter(|n| {
                self.library
                    .kind(&n.kind)
                    .is_some_and(|k| k.host == Some(HostKind::ImageInput))
                    && self.images.get(&n.id).is_none_or(|s| s.provided.is_none())
                    && n.params.get("path").is_none_or(
                        |p| matches!(p, warpgraph_graph::Literal::Str(s) if s.is_empty()),
                    )
            })
            .map(|n| n.id.clone())
            .collect()
    }

    /// Files read by the graph's image-input nodes.
    pub fn input_files(&self) -> Vec<PathBuf> {
        self.graph
            .nodes
            .iter()
            .filter(|n| {
                self.library
                    .kind(&n.kind)
                    .is_some_and(|k| k.host == Some(HostKind::ImageInput))
            })
            .filter_map(|n| match n.params.get("path") {
                Some(warpgraph_graph::Literal::Str(s)) if !s.is_empty() => {
                    Some(self.resolve_path(s))
                }
                _ => None,
            })
            .collect()
    }

    /// Evaluates what `request` needs and returns what ran.
    pub fn evaluate(&mut self, request: &Request) -> Result<Report, EngineError> {
        let started = Instant::now();
        let diagnostics = self.validate();
        if has_errors(&diagnostics) {
            return Err(EngineError::Invalid(
                diagnostics
                    .into_iter()
                    .filter(|d| d.severity == warpgraph_graph::Severity::Error)
                    .collect(),
            ));
        }
        self.drop_removed_nodes();

        // Optional graph inputs left unbound drop out, with their edges.
        let unbound = self.unbound_inputs();
        let mut effective = self.graph.clone();
        for id in &unbound {
            if self
                .graph
                .inputs
                .iter()
                .any(|i| &i.node == id && i.optional)
            {
                effective.remove_node(id);
            }
        }

        let mut requested: Vec<String> = Vec::new();
        for port in request.ports.iter().chain(&request.read) {
            let exists = effective.node(&port.node).is_some() && self.port_type(port).is_some();
            if !exists {
                return Err(EngineError::UnknownPort(port.clone()));
            }
            requested.push(port.node.clone());
        }
        if request.sinks {
            for node in &effective.nodes {
                let is_sink = self
                    .library
                    .kind(&node.kind)
                    .is_some_and(|k| k.host == Some(HostKind::ImageOutput));
                let has_path = matches!(node.params.get("path"), Some(warpgraph_graph::Literal::Str(s)) if !s.is_empty());
                if is_sink && has_path {
                    requested.push(node.id.clone());
                }
            }
        }

        let fingerprints: HashMap<String, u64> = effective
            .nodes
            .iter()
            .map(|n| {
                let revision = self.library.kind(&n.kind).map_or(0, |k| k.revision);
                let extra = self.images.get(&n.id).map_or(0, |s| s.revision);
                (
                    n.id.clone(),
                    node_fingerprint(&effective, &n.id, revision, extra),
                )
            })
            .collect();
        let plan = self
            .state
            .plan(&effective, &fingerprints, &requested)
            .map_err(|e| EngineError::Gpu(e.to_string()))?;

        for id in &plan.needed {
            if unbound.contains(id) {
                let hint = match self.graph.inputs.iter().find(|i| &i.node == id) {
                    Some(input) => format!(", or pass `--input {}=FILE`", input.name),
                    None => String::new(),
                };
                return Err(EngineError::UnboundInput {
                    node: id.clone(),
                    hint,
                });
            }
        }

        let device = self.gpu.device.clone();
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let recorded = self.record(&effective, &plan, request, started);
        let gpu_error = pollster::block_on(scope.pop());
        let (mut report, readbacks, timestamp_count, sinks) = recorded?;
        if let Some(error) = gpu_error {
            // Outputs may be partly written: make sure everything that ran runs again.
            for run in &report.ran {
                self.state.forget(&run.id);
            }
            return Err(EngineError::Gpu(error.to_string()));
        }

        self.finish_readbacks(readbacks, &mut report)?;
        if timestamp_count > 0 {
            self.read_timestamps(&mut report, timestamp_count);
        }
        self.state.commit(&effective, &plan, &fingerprints);
        self.write_sinks(&sinks, &mut report)?;
        report.total_ms = started.elapsed().as_secs_f64() * 1e3;
        Ok(report)
    }

    /// Records and submits the plan. Returns the report so far, the pending read-backs, how
    /// many timestamps were written, and the sinks to write with their input ports.
    #[allow(clippy::type_complexity)]
    fn record(
        &mut self,
        graph: &Graph,
        plan: &warpgraph_graph::Plan,
        request: &Request,
        started: Instant,
    ) -> Result<(Report, Vec<Readback>, u32, Vec<(String, PortRef)>), EngineError> {
        let mut report = Report::default();
        let mut uniforms: Vec<u8> = Vec::new();
        let alignment = self
            .gpu
            .device
            .limits()
            .min_uniform_buffer_offset_alignment
            .max(16);
        let mut steps: Vec<Step> = Vec::new();
        let mut sinks = Vec::new();
        let mut sink_ports: Vec<PortRef> = Vec::new();

        for planned in &plan.run {
            let kind = self
                .kind_of(&planned.id)
                .expect("validated graph: every kind exists");
            let node = graph.node(&planned.id).expect("planned node exists");
            let params = resolve_params(&kind, node);
            report.ran.push(NodeRun {
                id: planned.id.clone(),
                kind: kind.name.clone(),
                reason: planned.reason.clone(),
                dispatches: 0,
                gpu_ms: None,
            });
            match kind.host {
                Some(HostKind::ImageInput) => steps.push(Step::Upload(self.upload_image(
                    &planned.id,
                    &kind,
                    &params,
                )?)),
                Some(HostKind::ImageOutput) => {
                    if let Some(edge) = graph.edges.iter().find(|e| e.to.node == planned.id) {
                        sinks.push((planned.id.clone(), edge.from.clone()));
                        sink_ports.push(edge.from.clone());
                    }
                }
                None => {
                    let program = self
                        .library
                        .program(&kind.name)
                        .cloned()
                        .expect("every kind in the catalog has a program");
                    let dispatches = self.plan_node(
                        graph,
                        &planned.id,
                        &kind,
                        &program,
                        &params,
                        &mut uniforms,
                        alignment,
                    )?;
                    report.ran.last_mut().expect("just pushed").dispatches =
                        dispatches.len() as u32;
                    steps.push(Step::Dispatches(NodeCommands {
                        index_in_report: report.ran.len() - 1,
                        dispatches,
                    }));
                }
            }
        }

        let device = self.gpu.device.clone();
        let queue = self.gpu.queue.clone();
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("warpgraph evaluation"),
        });

        if !uniforms.is_empty() {
            let needed = uniforms.len() as u64;
            if self
                .uniform_buffer
                .as_ref()
                .is_none_or(|(_, cap)| *cap < needed)
            {
                let capacity = needed.next_power_of_two().max(4096);
                let buffer = device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("warpgraph uniforms"),
                    size: capacity,
                    usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                });
                self.uniform_buffer = Some((buffer, capacity));
            }
            let (buffer, _) = self.uniform_buffer.as_ref().expect("just created");
            queue.write_buffer(buffer, 0, &uniforms);
        }

        let gpu_nodes = steps
            .iter()
            .filter(|s| matches!(s, Step::Dispatches(_)))
            .count() as u32;
        let timed_nodes = if self.gpu.timestamps { gpu_nodes } else { 0 };
        if timed_nodes > 0 {
            self.ensure_timestamps(timed_nodes * 2);
        }
        let mut i = 0;
        for step in &steps {
            let node = match step {
                Step::Upload(upload) => {
                    record_upload(&mut encoder, upload);
                    continue;
                }
                Step::Dispatches(node) => node,
            };
            let timestamp_writes = self
                .timestamps
                .as_ref()
                .filter(|_| timed_nodes > 0)
                .map(|t| wgpu::ComputePassTimestampWrites {
                    query_set: &t.query_set,
                    beginning_of_pass_write_index: Some(2 * i as u32),
                    end_of_pass_write_index: Some(2 * i as u32 + 1),
                });
            let label = &report.ran[node.index_in_report].id;
            let bind_groups: Vec<wgpu::BindGroup> =
                node.dispatches.iter().map(|d| self.bind_group(d)).collect();
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some(label),
                timestamp_writes,
            });
            for (dispatch, bind_group) in node.dispatches.iter().zip(&bind_groups) {
                pass.set_pipeline(&dispatch.pipeline.pipeline);
                pass.set_bind_group(0, bind_group, &[]);
                let [x, y, z] = dispatch.workgroups;
                pass.dispatch_workgroups(x, y, z);
            }
            i += 1;
        }

        let mut readbacks = Vec::new();
        let mut read_ports: Vec<PortRef> = request.read.clone();
        for port in sink_ports {
            if !read_ports.contains(&port) {
                read_ports.push(port);
            }
        }
        for port in read_ports {
            let texture = self
                .outputs
                .get(&port.node)
                .and_then(|o| o.get(&port.port))
                .cloned();
            let Some(texture) = texture else {
                return Err(EngineError::UnknownPort(port));
            };
            readbacks.push(self.copy_for_readback(&mut encoder, &port, &texture));
        }

        if timed_nodes > 0 {
            let t = self.timestamps.as_ref().expect("ensured");
            let count = timed_nodes * 2;
            encoder.resolve_query_set(&t.query_set, 0..count, &t.resolve, 0);
            encoder.copy_buffer_to_buffer(&t.resolve, 0, &t.read, 0, count as u64 * 8);
        }
        report.record_ms = started.elapsed().as_secs_f64() * 1e3;
        if report.ran.is_empty() && readbacks.is_empty() {
            // Nothing changed and nothing to read: no GPU work at all.
            return Ok((report, readbacks, 0, sinks));
        }
        let submission = queue.submit([encoder.finish()]);
        device
            .poll(wgpu::PollType::Wait {
                submission_index: Some(submission),
                timeout: None,
            })
            .map_err(|e| EngineError::Gpu(e.to_string()))?;
        Ok((report, readbacks, timed_nodes * 2, sinks))
    }

    /// Decodes (if needed) an image-input node's image and stages it for its output.
    fn upload_image(
        &mut self,
        id: &str,
        kind: &NodeKind,
        params: &BTreeMap<String, ParamValue>,
    ) -> Result<Upload, EngineError> {
        let output = kind
            .outputs
            .first()
            .expect("image-input kinds have an output");
        let format = output
            .ty
            .storage_format()
            .expect("outputs have a concrete type");
        let slot = self.images.entry(id.to_string()).or_default();
        let image = match &slot.provided {
            Some(image) => image.clone(),
            None => {
                let path_text = match params.get("path") {
                    Some(ParamValue::Path(p)) => p.clone(),
                    _ => String::new(),
                };
                let p = Path::new(&path_text);
                let path = if p.is_absolute() {
                    p.to_path_buf()
                } else {
                    self.base_dir.join(p)
                };
                match &slot.decoded {
                    Some((decoded_path, image)) if *decoded_path == path => image.clone(),
                    _ => {
                        let encoding = match params.get("encoding") {
                            Some(ParamValue::Enum(e)) if e == "linear" => Encoding::Linear,
                            Some(ParamValue::Enum(_)) => Encoding::Srgb,
                            _ if output.ty == PortType::Color => Encoding::Srgb,
                            _ => Encoding::Linear,
                        };
                        let image =
                            Arc::new(image_io::load_image(&path, output.ty, encoding).map_err(
                                |error| EngineError::Image {
                                    node: id.to_string(),
                                    error,
                                },
                            )?);
                        slot.decoded = Some((path, image.clone()));
                        image
                    }
                }
            }
        };
        let max = self.gpu.device.limits().max_texture_dimension_2d;
        if image.width > max || image.height > max || image.width == 0 || image.height == 0 {
            return Err(EngineError::Size {
                node: id.to_string(),
                texture: output.name.clone(),
                message: format!(
                    "the image is {}x{}; this adapter takes 1 to {max} pixels a side",
                    image.width, image.height
                ),
            });
        }
        let desc = TextureDesc {
            width: image.width,
            height: image.height,
            format,
            levels: 1,
        };
        let texture = self.output_texture(id, &output.name, desc);
        let data = if image.channels == format.channels() {
            image.pixels.clone()
        } else {
            image.with_channels(format.channels()).pixels
        };
        let row = image.width * 4 * format.channels() as u32;
        let padded_row =
            row.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let staging = self.gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(&format!("upload {id}")),
            size: padded_row as u64 * image.height as u64,
            usage: wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: true,
        });
        let bytes = bytes_of(&data);
        {
            let mut mapped = staging
                .slice(..)
                .get_mapped_range_mut()
                .map_err(|e| EngineError::Gpu(format!("cannot stage the image of `{id}`: {e}")))?;
            if padded_row == row {
                mapped.copy_from_slice(bytes);
            } else {
                let mut padded = vec![0u8; padded_row as usize * image.height as usize];
                for y in 0..image.height as usize {
                    let (src, dst) = (y * row as usize, y * padded_row as usize);
                    padded[dst..dst + row as usize]
                        .copy_from_slice(&bytes[src..src + row as usize]);
                }
                mapped.copy_from_slice(&padded);
            }
        }
        staging.unmap();
        Ok(Upload {
            texture,
            staging,
            padded_row,
        })
    }

    /// The texture for a node's output, reused when its description is unchanged.
    fn output_texture(&mut self, node: &str, port: &str, desc: TextureDesc) -> Arc<GpuTexture> {
        let outputs = self.outputs.entry(node.to_string()).or_default();
        if let Some(existing) = outputs.get(port) {
            if existing.desc == desc {
                return existing.clone();
            }
            let old = outputs.remove(port).expect("present");
            self.pool.release(old);
        }
        let label = format!("{node}.{port}");
        let texture = self.pool.acquire(&self.gpu.device, desc, &label);
        self.outputs
            .get_mut(node)
            .expect("inserted above")
            .insert(port.to_string(), texture.clone());
        texture
    }

    /// A 1x1 texture holding an unconnected optional input's default value.
    fn default_texture(&mut self, format: StorageFormat, value: [f64; 4]) -> Arc<GpuTexture> {
        let key = (format, value.map(f64::to_bits));
        if let Some(t) = self.defaults.get(&key) {
            return t.clone();
        }
        let desc = TextureDesc {
            width: 1,
            height: 1,
            format,
            levels: 1,
        };
        let texture = Arc::new(GpuTexture::new(&self.gpu.device, desc, "default input"));
        let data: Vec<f32> = value
            .iter()
            .take(format.channels())
            .map(|v| *v as f32)
            .collect();
        self.gpu.queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &texture.texture,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            bytes_of(&data),
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(4 * format.channels() as u32),
                rows_per_image: Some(1),
            },
            wgpu::Extent3d {
                width: 1,
                height: 1,
                depth_or_array_layers: 1,
            },
        );
        self.defaults.insert(key, texture.clone());
        texture
    }

    fn pipeline(
        &mut self,
        node: &str,
        kind: &NodeKind,
        index: usize,
        pass: &PassProgram,
    ) -> Result<Arc<Pipeline>, EngineError> {
        let key = (kind.name.clone(), kind.revision, index);
        if let Some(p) = self.pipelines.get(&key) {
            return Ok(p.clone());
        }
        let device = &self.gpu.device;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(&pass.label),
            source: wgpu::ShaderSource::Wgsl(pass.source.text.as_str().into()),
        });
        let entries: Vec<wgpu::BindGroupLayoutEntry> = pass
            .bindings
            .iter()
            .map(|b| wgpu::BindGroupLayoutEntry {
                binding: b.binding,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: match &b.role {
                    BindingRole::Read { .. } => wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: false },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    BindingRole::Write { texture } => wgpu::BindingType::StorageTexture {
                        access: wgpu::StorageTextureAccess::WriteOnly,
                        format: wgpu_format(
                            kind.texture_type(texture)
                                .and_then(PortType::storage_format)
                                .expect("checked by the library"),
                        ),
                        view_dimension: wgpu::TextureViewDimension::D2,
                    },
                    BindingRole::Params(layout) | BindingRole::PassInfo(layout) => {
                        wgpu::BindingType::Buffer {
                            ty: wgpu::BufferBindingType::Uniform,
                            has_dynamic_offset: false,
                            min_binding_size: NonZeroU64::new(uniform_binding_size(layout) as u64),
                        }
                    }
                },
                count: None,
            })
            .collect();
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some(&pass.label),
            entries: &entries,
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some(&pass.label),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let constants: Vec<(&str, f64)> = pass
            .constants
            .iter()
            .map(|(k, v)| (k.as_str(), *v))
            .collect();
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(&pass.label),
            layout: Some(&pipeline_layout),
            module: &module,
            entry_point: Some(&pass.entry),
            compilation_options: wgpu::PipelineCompilationOptions {
                constants: &constants,
                ..Default::default()
            },
            cache: None,
        });
        if let Some(error) = pollster::block_on(scope.pop()) {
            return Err(EngineError::Pipeline {
                node: node.to_string(),
                kind: kind.name.clone(),
                message: error.to_string(),
            });
        }
        let p = Arc::new(Pipeline { pipeline, layout });
        self.pipelines.insert(key, p.clone());
        Ok(p)
    }

    /// Allocates a node's outputs and temporaries and plans its dispatches; uniform data is
    /// appended to `uniforms`.
    #[allow(clippy::too_many_arguments)]
    fn plan_node(
        &mut self,
        graph: &Graph,
        id: &str,
        kind: &NodeKind,
        program: &KindProgram,
        params: &BTreeMap<String, ParamValue>,
        uniforms: &mut Vec<u8>,
        alignment: u32,
    ) -> Result<Vec<Dispatch>, EngineError> {
        // Textures by name: inputs first (upstream outputs or defaults).
        let mut textures: HashMap<String, Arc<GpuTexture>> = HashMap::new();
        let mut connected_mask = 0u32;
        for (i, input) in kind.inputs.iter().enumerate() {
            let source = graph
                .edges
                .iter()
                .find(|e| e.to.node == id && e.to.port == input.name)
                .and_then(|e| self.outputs.get(&e.from.node)?.get(&e.from.port).cloned());
            let texture = match source {
                Some(t) => {
                    connected_mask |= 1 << i;
                    t
                }
                None => {
                    let format = input
                        .ty
                        .storage_format()
                        .expect("shader inputs have a concrete type");
                    self.default_texture(format, input.default)
                }
            };
            textures.insert(input.name.clone(), texture);
        }
        let number = |num: &Num| -> f64 {
            match num {
                Num::Const(v) => *v,
                Num::Param(name) => params.get(name).and_then(ParamValue::as_f64).unwrap_or(0.0),
            }
        };
        // A node whose kind changed may hold textures for ports it no longer has.
        if let Some(outputs) = self.outputs.get_mut(id) {
            let stale: Vec<String> = outputs
                .keys()
                .filter(|port| kind.output(port).is_none())
                .cloned()
                .collect();
            for port in stale {
                let texture = outputs.remove(&port).expect("listed");
                self.pool.release(texture);
            }
        }
        let max = self.gpu.device.limits().max_texture_dimension_2d;
        let mut temporaries = Vec::new();
        for (is_output, spec) in kind
            .outputs
            .iter()
            .map(|s| (true, s))
            .chain(kind.temporaries.iter().map(|s| (false, s)))
        {
            let size_err = |message: String| EngineError::Size {
                node: id.to_string(),
                texture: spec.name.clone(),
                message,
            };
            let like = |name: &str| textures.get(name).map(|t| (t.desc.width, t.desc.height));
            let (w, h) = match spec
                .size
                .as_ref()
                .expect("shader textures have a size rule")
            {
                SizeRule::Like(other) => like(other).expect("checked by the manifest"),
                SizeRule::Scaled {
                    like: other,
                    factor,
                } => {
                    let (w, h) = like(other).expect("checked by the manifest");
                    let f = number(factor);
                    if !(f.is_finite() && f > 0.0) {
                        return Err(size_err(format!("the scale factor {f} must be positive")));
                    }
                    (
                        ((w as f64 * f).round() as u32).max(1),
                        ((h as f64 * f).round() as u32).max(1),
                    )
                }
                SizeRule::Fixed { width, height } => {
                    let (w, h) = (number(width).round(), number(height).round());
                    if w < 1.0 || h < 1.0 {
                        return Err(size_err(format!("the size {w}x{h} must be at least 1x1")));
                    }
                    (w.min(u32::MAX as f64) as u32, h.min(u32::MAX as f64) as u32)
                }
            };
            if w > max || h > max {
                return Err(size_err(format!(
                    "{w}x{h} exceeds this adapter's limit of {max} pixels a side"
                )));
            }
            let full = full_chain_levels(w, h);
            let levels = match &spec.levels {
                Levels::Single => 1,
                Levels::Count(n) => (number(n).round().max(1.0) as u32).min(full),
                Levels::Full => full,
            };
            let desc = TextureDesc {
                width: w,
                height: h,
                format: spec.ty.storage_format().expect("checked by the manifest"),
                levels,
            };
            let texture = if is_output {
                self.output_texture(id, &spec.name, desc)
            } else {
                let t = self.pool.acquire(
                    &self.gpu.device,
                    desc,
                    &format!("{id} temporary {}", spec.name),
                );
                temporaries.push(t.clone());
                t
            };
            textures.insert(spec.name.clone(), texture);
        }

        let mut dispatches = Vec::new();
        for (index, pass) in program.passes.iter().enumerate() {
            let pipeline = self.pipeline(id, kind, index, pass)?;
            let iterations = pass
                .repeat
                .as_ref()
                .map_or(1, |n| number(n).round().max(1.0) as u32);
            let mut steps: Vec<PassStep> = Vec::new();
            if let Some(chain) = &pass.mip_chain {
                let tex = textures[chain].clone();
                for level in 1..tex.desc.levels {
                    let mut views = HashMap::new();
                    for (bi, b) in pass.bindings.iter().enumerate() {
                        match &b.role {
                            BindingRole::Read { texture } if texture == chain => {
                                views.insert(bi, (tex.clone(), View::Level(level - 1)));
                            }
                            BindingRole::Write { texture } if texture == chain => {
                                views.insert(bi, (tex.clone(), View::Level(level)));
                            }
                            _ => {}
                        }
                    }
                    steps.push((0, level, views));
                }
            } else if let Some((read_b, write_b)) = pass.ping_pong {
                let read_tex = match &pass.bindings[read_b].role {
                    BindingRole::Read { texture } => textures[texture].clone(),
                    _ => unreachable!("checked by the library"),
                };
                let write_tex = match &pass.bindings[write_b].role {
                    BindingRole::Write { texture } => textures[texture].clone(),
                    _ => unreachable!("checked by the library"),
                };
                let spare = if iterations > 1 {
                    let t = self.pool.acquire(
                        &self.gpu.device,
                        write_tex.desc,
                        &format!("{id} ping-pong"),
                    );
                    temporaries.push(t.clone());
                    Some(t)
                } else {
                    None
                };
                let mut previous = read_tex;
                for i in 0..iterations {
                    // The last iteration lands on the real target.
                    let target = if (iterations - 1 - i) % 2 == 0 {
                        write_tex.clone()
                    } else {
                        spare.clone().expect("more than one iteration")
                    };
                    let mut views = HashMap::new();
                    views.insert(read_b, (previous.clone(), View::AllLevels));
                    views.insert(write_b, (target.clone(), View::Level(0)));
                    steps.push((i, 0, views));
                    previous = target;
                }
            } else {
                for i in 0..iterations {
                    steps.push((i, 0, HashMap::new()));
                }
            }
            let levels = pass
                .mip_chain
                .as_ref()
                .map_or(1, |c| textures[c].desc.levels);
            for (iteration, level, overrides) in steps {
                let mut entries = Vec::new();
                let mut size = None;
                for (bi, binding) in pass.bindings.iter().enumerate() {
                    let resource = match &binding.role {
                        BindingRole::Read { texture } => {
                            let (t, v) = overrides
                                .get(&bi)
                                .cloned()
                                .unwrap_or_else(|| (textures[texture].clone(), View::AllLevels));
                            BoundResource::Texture(t, v)
                        }
                        BindingRole::Write { texture } => {
                            let (t, v) = overrides
                                .get(&bi)
                                .cloned()
                                .unwrap_or_else(|| (textures[texture].clone(), View::Level(0)));
                            if size.is_none() {
                                let l = match v {
                                    View::Level(l) => l,
                                    View::AllLevels => 0,
                                };
                                size = Some(t.desc.level_size(l));
                            }
                            BoundResource::Texture(t, v)
                        }
                        BindingRole::Params(layout) => {
                            let block = params_block(layout, kind, params);
                            push_uniform(uniforms, &block, alignment)
                        }
                        BindingRole::PassInfo(layout) => {
                            let info = PassInfoValues {
                                iteration,
                                iterations,
                                level,
                                levels,
                                connected: connected_mask,
                            };
                            push_uniform(uniforms, &pass_info_block(layout, &info), alignment)
                        }
                    };
                    entries.push((binding.binding, resource));
                }
                let (w, h) = size.expect("every pass writes a texture");
                let [wx, wy, _] = pass.workgroup_size;
                dispatches.push(Dispatch {
                    pipeline: pipeline.clone(),
                    label: pass.label.clone(),
                    entries,
                    workgroups: [w.div_ceil(wx.max(1)), h.div_ceil(wy.max(1)), 1],
                });
            }
        }
        // Temporaries are free for later nodes: the GPU runs passes in recording order.
        for t in temporaries {
            self.pool.release(t);
        }
        Ok(dispatches)
    }

    fn bind_group(&self, dispatch: &Dispatch) -> wgpu::BindGroup {
        let buffer = self.uniform_buffer.as_ref().map(|(b, _)| b);
        let entries: Vec<wgpu::BindGroupEntry> = dispatch
            .entries
            .iter()
            .map(|(binding, resource)| wgpu::BindGroupEntry {
                binding: *binding,
                resource: match resource {
                    BoundResource::Texture(t, View::AllLevels) => {
                        wgpu::BindingResource::TextureView(&t.all_levels)
                    }
                    BoundResource::Texture(t, View::Level(l)) => {
                        wgpu::BindingResource::TextureView(&t.level_views[*l as usize])
                    }
                    BoundResource::Uniform { offset, size } => {
                        wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                            buffer: buffer.expect("uniform data was written"),
                            offset: *offset as u64,
                            size: NonZeroU64::new(*size as u64),
                        })
                    }
                },
            })
            .collect();
        self.gpu
            .device
            .create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some(&dispatch.label),
                layout: &dispatch.pipeline.layout,
                entries: &entries,
            })
    }

    fn copy_for_readback(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        port: &PortRef,
        texture: &GpuTexture,
    ) -> Readback {
        let desc = texture.desc;
        let row = desc.width * 4 * desc.format.channels() as u32;
        let padded_row =
            row.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let buffer = self.gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(&format!("read back {port}")),
            size: padded_row as u64 * desc.height as u64,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &texture.texture,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(padded_row),
                    rows_per_image: Some(desc.height),
                },
            },
            wgpu::Extent3d {
                width: desc.width,
                height: desc.height,
                depth_or_array_layers: 1,
            },
        );
        Readback {
            port: port.clone(),
            buffer,
            desc,
            padded_row,
        }
    }

    fn finish_readbacks(
        &self,
        readbacks: Vec<Readback>,
        report: &mut Report,
    ) -> Result<(), EngineError> {
        if readbacks.is_empty() {
            return Ok(());
        }
        for rb in &readbacks {
            rb.buffer.slice(..).map_async(wgpu::MapMode::Read, |_| {});
        }
        self.gpu
            .device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| EngineError::Gpu(e.to_string()))?;
        for rb in readbacks {
            let channels = rb.desc.format.channels();
            let row = rb.desc.width as usize * channels * 4;
            let mut pixels =
                Vec::with_capacity(rb.desc.width as usize * rb.desc.height as usize * channels);
            {
                let view = rb.buffer.slice(..).get_mapped_range().map_err(|e| {
                    EngineError::Gpu(format!("cannot map the read-back of {}: {e}", rb.port))
                })?;
                for y in 0..rb.desc.height as usize {
                    let start = y * rb.padded_row as usize;
                    pixels.extend(
                        view[start..start + row]
                            .chunks_exact(4)
                            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
                    );
                }
            }
            rb.buffer.unmap();
            report.images.insert(
                rb.port,
                ImageData {
                    width: rb.desc.width,
                    height: rb.desc.height,
                    channels,
                    pixels,
                },
            );
        }
        Ok(())
    }

    fn ensure_timestamps(&mut self, count: u32) {
        if self
            .timestamps
            .as_ref()
            .is_some_and(|t| t.capacity >= count)
        {
            return;
        }
        let capacity = count.next_power_of_two().max(16);
        let device = &self.gpu.device;
        let size = capacity as u64 * 8;
        self.timestamps = Some(TimestampResources {
            query_set: device.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some("warpgraph node timings"),
                ty: wgpu::QueryType::Timestamp,
                count: capacity,
            }),
            resolve: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("warpgraph timestamp resolve"),
                size,
                usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            }),
            read: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("warpgraph timestamp read"),
                size,
                usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                mapped_at_creation: false,
            }),
            capacity,
        });
    }

    /// Fills in per-node GPU times. Timing is best effort: a failure leaves them empty.
    fn read_timestamps(&self, report: &mut Report, count: u32) {
        let Some(t) = &self.timestamps else { return };
        let slice = t.read.slice(..count as u64 * 8);
        slice.map_async(wgpu::MapMode::Read, |_| {});
        if self
            .gpu
            .device
            .poll(wgpu::PollType::wait_indefinitely())
            .is_err()
        {
            return;
        }
        let period_ns = self.gpu.queue.get_timestamp_period() as f64;
        if let Ok(view) = slice.get_mapped_range() {
            let ticks: Vec<u64> = view
                .chunks_exact(8)
                .map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes")))
                .collect();
            let gpu_runs = report.ran.iter_mut().filter(|r| r.dispatches > 0);
            for (i, run) in gpu_runs.enumerate() {
                let (begin, end) = (ticks[2 * i], ticks[2 * i + 1]);
                if end >= begin && begin > 0 {
                    run.gpu_ms = Some((end - begin) as f64 * period_ns / 1e6);
                }
            }
        }
        t.read.unmap();
    }

    fn write_sinks(
        &self,
        sinks: &[(String, PortRef)],
        report: &mut Report,
    ) -> Result<(), EngineError> {
        let inputs: Vec<PathBuf> = self
            .input_files()
            .iter()
            .map(|p| canonical_or_self(p))
            .collect();
        for (node_id, port) in sinks {
            let node = self.graph.node(node_id).expect("sink exists");
            let kind = self.library.kind(&node.kind).expect("validated");
            let params = resolve_params(kind, node);
            let Some(ParamValue::Path(text)) = params.get("path") else {
                continue;
            };
            let path = self.resolve_path(text);
            if inputs.contains(&canonical_or_self(&path)) {
                return Err(EngineError::WouldOverwriteInput {
                    node: node_id.clone(),
                    path,
                });
            }
            let bits = match params.get("bits") {
                Some(ParamValue::Enum(b)) if b == "16" => 16,
                _ => 8,
            };
            let encoding = match params.get("encoding") {
                Some(ParamValue::Enum(e)) if e == "linear" => Encoding::Linear,
                _ => Encoding::Srgb,
            };
            let image = report.images.get(port).expect("sink inputs are read back");
            let ty = self.port_type(port).unwrap_or(PortType::Color);
            image_io::save_image(&path, image, ty, SaveOptions { bits, encoding }).map_err(
                |error| EngineError::Image {
                    node: node_id.clone(),
                    error,
                },
            )?;
            report.written.push(path);
        }
        Ok(())
    }
}

fn record_upload(encoder: &mut wgpu::CommandEncoder, upload: &Upload) {
    let desc = upload.texture.desc;
    encoder.copy_buffer_to_texture(
        wgpu::TexelCopyBufferInfo {
            buffer: &upload.staging,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(upload.padded_row),
                rows_per_image: Some(desc.height),
            },
        },
        wgpu::TexelCopyTextureInfo {
            texture: &upload.texture.texture,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        wgpu::Extent3d {
            width: desc.width,
            height: desc.height,
            depth_or_array_layers: 1,
        },
    );
}

/// The canonical form of a path, or the path itself if it does not exist yet.
pub fn canonical_or_self(path: &Path) -> PathBuf {
    path.canonicalize().unwrap_or_else(|_| path.to_path_buf())
}

fn bytes_of(data: &[f32]) -> &[u8] {
    // SAFETY: f32 has no padding and any byte pattern is a valid u8; the slice covers the
    // same memory.
    unsafe { std::slice::from_raw_parts(data.as_ptr().cast::<u8>(), size_of_val(data)) }
}

/// Uniform bindings are sized in whole 16-byte rows, as WGSL's uniform layout rules expect.
fn uniform_binding_size(layout: &UniformLayout) -> u32 {
    layout.size.max(4).div_ceil(16) * 16
}

fn push_uniform(arena: &mut Vec<u8>, block: &[u8], alignment: u32) -> BoundResource {
    let offset = (arena.len() as u32).div_ceil(alignment) * alignment;
    arena.resize(offset as usize, 0);
    arena.extend_from_slice(block);
    BoundResource::Uniform {
        offset,
        size: block.len() as u32,
    }
}

fn write_member(block: &mut [u8], offset: u32, ty: UniformType, values: &[f64]) {
    let o = offset as usize;
    let put = |block: &mut [u8], i: usize, bytes: [u8; 4]| {
        block[o + 4 * i..o + 4 * i + 4].copy_from_slice(&bytes)
    };
    match ty {
        UniformType::F32 | UniformType::Vec2F32 | UniformType::Vec4F32 => {
            for (i, v) in values.iter().enumerate() {
                put(block, i, (*v as f32).to_le_bytes());
            }
        }
        UniformType::I32 => put(block, 0, (values[0] as i32).to_le_bytes()),
        UniformType::U32 => put(block, 0, (values[0].max(0.0) as u32).to_le_bytes()),
    }
}

fn params_block(
    layout: &UniformLayout,
    kind: &NodeKind,
    params: &BTreeMap<String, ParamValue>,
) -> Vec<u8> {
    let mut block = vec![0u8; uniform_binding_size(layout) as usize];
    for m in &layout.members {
        let (Some(ty), Some(value)) = (m.ty, params.get(&m.name)) else {
            continue;
        };
        let values: Vec<f64> = match value {
            ParamValue::Float(v) => vec![*v],
            ParamValue::Int(v) => vec![*v as f64],
            ParamValue::Bool(v) => vec![if *v { 1.0 } else { 0.0 }],
            ParamValue::Enum(v) => {
                let index = match kind.param(&m.name).map(|p| &p.value) {
                    Some(ParamKind::Enum { choices, .. }) => {
                        choices.iter().position(|c| c == v).unwrap_or(0)
                    }
                    _ => 0,
                };
                vec![index as f64]
            }
            ParamValue::Vec2(v) => v.to_vec(),
            ParamValue::Vec4(v) | ParamValue::Color(v) => v.to_vec(),
            ParamValue::Path(_) => continue,
        };
        write_member(&mut block, m.offset, ty, &values);
    }
    block
}

struct PassInfoValues {
    iteration: u32,
    iterations: u32,
    level: u32,
    levels: u32,
    connected: u32,
}

fn pass_info_block(layout: &UniformLayout, info: &PassInfoValues) -> Vec<u8> {
    let mut block = vec![0u8; uniform_binding_size(layout) as usize];
    for m in &layout.members {
        let v = match m.name.as_str() {
            "iteration" => info.iteration,
            "iterations" => info.iterations,
            "level" => info.level,
            "levels" => info.levels,
            "connected" => info.connected,
            _ => continue,
        };
        write_member(&mut block, m.offset, UniformType::U32, &[v as f64]);
    }
    block
}
