//! The executor: evaluates the dirty part of a graph that the requested outputs need, in
//! topological order, submitted in parts that end where enough memory can be freed (one
//! part per node when a [`Progress`] watches it from another thread; see `record`). Node
//! outputs stay on the GPU between evaluations; temporaries come from and return to the
//! texture pool.

use std::borrow::Cow;
use std::collections::{BTreeMap, BTreeSet, HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use warpgraph_graph::edit;
use warpgraph_graph::plan::node_fingerprint;
use warpgraph_graph::validate::has_errors;
use warpgraph_graph::{
    Diagnostic, EditError, EvalState, Graph, HostKind, NodeKind, ParamRef, ParamValue, PortRef,
    PortType, RunReason, StorageFormat, validate,
};

use crate::gpu::GpuContext;
use crate::image_io::{ImageData, ImageError, LoadOptions};
use crate::library::{LibraryError, NodeLibrary};
use crate::pool::{GpuTexture, TextureDesc, TexturePool};

mod estimate;
mod history;
mod pipelines;
mod progress;
mod record;
mod timing;
mod transfer;
mod uniforms;
mod watch;

pub use progress::Progress;
pub use transfer::{InputDecoder, Sink, resolve_sinks};
pub use watch::GpuWatch;

use pipelines::{Pipeline, PipelineKey};
use timing::TimestampResources;

/// What to evaluate.
#[derive(Clone, Debug, Default)]
pub struct Request {
    /// Ports to bring up to date on the GPU (editor previews read them in place).
    pub ports: Vec<PortRef>,
    /// Ports to bring up to date and read back to the CPU.
    pub read: Vec<PortRef>,
    /// Also run the graph's image-output nodes that have a path, writing their files.
    pub sinks: bool,
    /// Reports how far the evaluation went and lets another thread cancel it between
    /// nodes; each node is then submitted and waited for on its own (see [`Progress`]).
    pub progress: Option<Arc<Progress>>,
    /// Evaluate the ports of the reduced-resolution copy of the graph instead
    /// ([`Engine::set_proxy`]; `warpgraph_graph::proxy`); read-backs keep the names asked
    /// for.
    pub proxy: bool,
}

/// One node that ran.
#[derive(Clone, Debug, PartialEq)]
pub struct NodeRun {
    /// The node's id.
    pub id: String,
    /// The node's kind.
    pub kind: String,
    /// Why it ran.
    pub reason: RunReason,
    /// Compute dispatches recorded for it.
    pub dispatches: u32,
    /// GPU time of its passes, where the adapter supports timestamp queries.
    pub gpu_ms: Option<f64>,
    /// Its parameters made it an identity: the input's texture was passed on, no pass ran
    /// (`warpgraph_graph::Identity`).
    pub passed_through: bool,
    /// Each pass of its manifest that dispatched, in order, timed on its own: only when
    /// [`Engine::set_pass_timings`] asks for it, else empty.
    pub passes: Vec<PassRun>,
}

/// One pass of a node's manifest, as it ran.
#[derive(Clone, Debug, PartialEq)]
pub struct PassRun {
    /// Its position in the manifest (from 1) and its entry point, as `3:pyramid_reduce`.
    pub name: String,
    /// Compute dispatches it took (a pyramid's `mip_chain` or a `repeat` takes several).
    pub dispatches: u32,
    /// Its GPU time, where the adapter supports timestamp queries.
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
    /// CPU time spent validating, planning, decoding inputs and recording commands (the
    /// waits for the GPU between the parts of an evaluation not counted).
    pub record_ms: f64,
    /// Wall time until the GPU finished and read-backs were mapped.
    pub total_ms: f64,
}

impl Report {
    /// The ids of the nodes that ran, in order.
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

/// Why an evaluation, or a change to the engine's graph or inputs, failed.
#[derive(Debug, thiserror::Error)]
pub enum EngineError {
    /// The graph has errors; holds them (warnings are left out).
    #[error("the graph is not valid:\n{}", list(.0))]
    Invalid(Vec<Diagnostic>),
    /// A requested port is not an output of a node in the graph being evaluated (optional
    /// graph inputs left unbound drop out of it, with their nodes).
    #[error("there is no output port `{0}`")]
    UnknownPort(PortRef),
    /// The graph has no named output of that name.
    #[error("there is no graph output `{0}`")]
    UnknownOutput(String),
    /// The name is neither a graph input nor the id of an image-input node.
    #[error("there is no graph input or image-input node `{0}`")]
    UnknownInput(String),
    /// An edit of the graph was refused.
    #[error(transparent)]
    Edit(#[from] EditError),
    /// A needed image-input node has no image: no `path` and none given from memory (or a
    /// previous-frame node has no `initial` input).
    #[error("node `{node}`: no image is bound (set its `path`{hint})")]
    UnboundInput {
        /// The node.
        node: String,
        /// Other ways to bind it, as words that end the message's parenthesis; may be empty.
        hint: String,
    },
    /// An image-input node's file could not be read, or an image-output node's not written.
    #[error("node `{node}`: {error}")]
    Image {
        /// The image-input or image-output node.
        node: String,
        /// What went wrong with the image.
        error: ImageError,
    },
    /// An image-output node would write a file this run reads, or one [`Engine::protect`] names.
    #[error("node `{node}`: refusing to overwrite {}, which this run reads", path.display())]
    WouldOverwriteInput {
        /// The image-output node.
        node: String,
        /// The file it would overwrite.
        path: PathBuf,
    },
    /// An image-output node's path leaves the output folder, which was not allowed.
    #[error(
        "node `{node}`: its path {escape}; image-output paths are relative to the output folder (allow others with --allow-outside-out-dir)"
    )]
    SinkOutside {
        /// The image-output node.
        node: String,
        /// The path and how it leaves.
        escape: warpgraph_files::paths::Escape,
    },
    /// Two image-output nodes would write the same file.
    #[error("node `{node}`: {} is written by node `{other}` too", path.display())]
    SameSinkFile {
        /// The node found second.
        node: String,
        /// The node found first.
        other: String,
        /// The file both would write.
        path: PathBuf,
    },
    /// A texture of a node would have a size the adapter cannot make: less than 1x1, a side
    /// beyond its limit, or a scale factor that is not positive.
    #[error("node `{node}`, texture `{texture}`: {message}")]
    Size {
        /// The node.
        node: String,
        /// The output or temporary.
        texture: String,
        /// What is wrong with the size.
        message: String,
    },
    /// wgpu refused to build the compute pipeline of one of a node's passes.
    #[error("node `{node}` (kind `{kind}`): cannot build the pipeline: {message}")]
    Pipeline {
        /// The node.
        node: String,
        /// The node's kind.
        kind: String,
        /// The error wgpu reported.
        message: String,
    },
    /// The request cannot be served as asked (a proxy evaluation of an engine without a
    /// proxy, a requested node that is not in the graph): the caller's mistake.
    #[error("cannot evaluate: {0}")]
    Request(String),
    /// wgpu reported an error (a validation or internal error, a failed wait or map).
    #[error("GPU error during evaluation: {0}")]
    Gpu(String),
    /// A bug of warpgraph's own: the evaluation panicked. The engine's outputs were
    /// dropped; the next evaluation starts afresh.
    #[error("internal error during evaluation (please report it): {0}")]
    Internal(String),
    /// The GPU did not finish within the timeout ([`Engine::set_gpu_timeout`]).
    #[error(
        "the GPU did not finish within {seconds} s (nodes in flight: {}); raise --timeout if the graph is just slow",
        nodes.join(", ")
    )]
    GpuTimeout {
        /// The timeout, in seconds.
        seconds: f64,
        /// The nodes with GPU work in the submission that did not finish.
        nodes: Vec<String>,
    },
    /// [`Progress::cancel`] stopped the evaluation; the nodes that had finished keep their
    /// outputs for the next one.
    #[error("evaluation cancelled after {completed} of {planned} node(s)")]
    Cancelled {
        /// Planned nodes that finished.
        completed: usize,
        /// Nodes the evaluation planned to run.
        planned: usize,
    },
    /// The GPU ran out of memory while the evaluation was recorded or ran; holds wgpu's error.
    #[error("the GPU ran out of memory during the evaluation ({0})")]
    OutOfMemory(String),
    /// A texture would take the engine's textures beyond the device budget of its pool; refused
    /// before it is created (nodes before it may have run; the evaluation keeps none).
    #[error(
        "the graph needs about {needed_mb} MB of GPU memory, more than this adapter's budget of {budget_mb} MB ({detail})"
    )]
    TooMuchMemory {
        /// What the evaluation's textures hold at their peak with no budget, in MiB (2^20
        /// bytes), rounded up: the same whatever the budget.
        needed_mb: u64,
        /// The budget, in MiB, rounded down.
        budget_mb: u64,
        /// Which node asks for what texture.
        detail: String,
    },
}

impl EngineError {
    /// Whether what the caller gave is at fault (the graph, a parameter, a port or input
    /// name, an input file or image, an output path) rather than the run itself (the GPU,
    /// memory, a time-out, an output that cannot be written): the command line's exit code 2
    /// against 1, the Python package's `UsageError` against the others.
    pub fn is_callers_fault(&self) -> bool {
        match self {
            EngineError::Invalid(_)
            | EngineError::Edit(_)
            | EngineError::UnknownPort(_)
            | EngineError::UnknownOutput(_)
            | EngineError::UnknownInput(_)
            | EngineError::UnboundInput { .. }
            | EngineError::WouldOverwriteInput { .. }
            | EngineError::SinkOutside { .. }
            | EngineError::SameSinkFile { .. }
            | EngineError::Size { .. }
            | EngineError::Request(_) => true,
            EngineError::Image { error, .. } => !matches!(error, ImageError::Write { .. }),
            EngineError::Pipeline { .. }
            | EngineError::Gpu(_)
            | EngineError::Internal(_)
            | EngineError::GpuTimeout { .. }
            | EngineError::Cancelled { .. }
            | EngineError::OutOfMemory(_)
            | EngineError::TooMuchMemory { .. } => false,
        }
    }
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
    /// The decoded file, the path it came from and the file's stamp when it was read.
    decoded: Option<(PathBuf, Arc<ImageData>, Option<FileStamp>)>,
    /// Bumped whenever `provided` changes or files are reloaded.
    revision: u64,
}

/// What tells that a file changed: its size and modification time.
pub(super) type FileStamp = (u64, std::time::SystemTime);

/// The stamp of the file at `path`, where the file system gives one (not for `builtin:`
/// files, which do not change).
pub(super) fn file_stamp(path: &Path) -> Option<FileStamp> {
    let meta = std::fs::metadata(path).ok()?;
    Some((meta.len(), meta.modified().ok()?))
}

/// How long an evaluation may keep the GPU busy before it is given up, by default: far
/// beyond any sane graph on a software renderer, short enough to end an endless shader.
pub const DEFAULT_GPU_TIMEOUT: Duration = Duration::from_secs(300);

/// A graph bound to a device, with every node's outputs cached on the GPU.
pub struct Engine {
    gpu: Arc<GpuContext>,
    library: Arc<NodeLibrary>,
    graph: Graph,
    /// Relative input paths in the graph are resolved against this folder (the graph
    /// file's).
    base_dir: PathBuf,
    /// Image-output nodes write inside this folder; `None`: the graph's folder.
    output_folder: Option<PathBuf>,
    allow_outside_output_folder: bool,
    /// Files no image-output node may write (the graph file, say), besides the inputs.
    protected: Vec<PathBuf>,
    state: EvalState,
    outputs: HashMap<String, BTreeMap<String, Arc<GpuTexture>>>,
    /// The textures each node took from the pool the last time it ran: what it is
    /// expected to take next time, so that the pool keeps, within an evaluation, only
    /// free textures a node still to come will take (see `record`).
    demand: HashMap<String, Vec<TextureDesc>>,
    /// The same by kind, from the node of that kind that ran last: the guess for a node
    /// that has not run yet (three blurs of one size take the same temporaries).
    kind_demand: HashMap<String, Vec<TextureDesc>>,
    /// Outputs that are another node's texture passed on (an identity node,
    /// [`warpgraph_graph::Identity`]): never written in place, never given to the pool.
    aliases: HashSet<PortRef>,
    /// The resolution of the graph's proxy copy ([`Engine::set_proxy`]), if it has one.
    proxy: Option<f64>,
    /// Each proxy image-input node's image: the full node's image it was made from and the
    /// reduced one.
    proxy_images: HashMap<String, (Arc<ImageData>, Arc<ImageData>)>,
    /// Transient outputs freed by the evaluation under way; marked in `state` again after it
    /// commits (a commit records a node afresh).
    freed_now: Vec<PortRef>,
    images: HashMap<String, ImageSlot>,
    pool: TexturePool,
    /// Reused textures taken for a node that must find zeros in them, cleared in the
    /// recording before its passes.
    to_clear: Vec<Arc<GpuTexture>>,
    pipelines: HashMap<PipelineKey, Arc<Pipeline>>,
    defaults: HashMap<(StorageFormat, [u64; 4]), Arc<GpuTexture>>,
    /// The buffer the evaluations' uniform blocks are written into, with its capacity.
    uniform_buffer: Option<(wgpu::Buffer, u64)>,
    timestamps: Vec<TimestampResources>,
    /// How long to wait for the GPU to finish an evaluation; `None` waits forever.
    gpu_timeout: Option<Duration>,
    /// What the engine is blocked on the GPU for, for a watchdog on another thread.
    watch: GpuWatch,
    /// Set when a wait for the GPU timed out: the device is then never dropped, since its
    /// teardown would wait for the very work that did not finish.
    wedged: std::sync::atomic::AtomicBool,
    /// Which nodes are expected to be edited between evaluations: the outputs an edit there
    /// would read again are kept ([`Engine::set_edit_sites`]).
    edit_sites: EditSites,
    /// The nodes (of the evaluated graph) whose settings changed, most recent first, at
    /// most [`EditSites::Recent`]'s limit.
    recent_edits: std::collections::VecDeque<String>,
    /// Whether each pass of a node is timed on its own ([`Engine::set_pass_timings`]).
    pass_timings: bool,
    load_options: LoadOptions,
    history: history::History,
    /// Each output port of a group node of the graph, with the port of the flattened graph
    /// (`warpgraph_graph::group`) that holds its data, as of the last evaluation.
    group_ports: HashMap<PortRef, PortRef>,
    /// Compiled pipelines kept between runs, where the adapter has a pipeline cache.
    pipeline_store: crate::pipeline_cache::PipelineStore,
}

impl Drop for Engine {
    fn drop(&mut self) {
        if self.wedged.load(std::sync::atomic::Ordering::SeqCst) {
            // The device's teardown would wait for the work that timed out: it is left to
            // the process's end instead. (Its other holders only drop their references.)
            std::mem::forget(Arc::clone(&self.gpu));
        }
    }
}

/// Which nodes an engine expects to be edited between evaluations
/// ([`Engine::set_edit_sites`]). What it keeps for the next evaluation is what an edit at
/// one of them would read again: bounded by the sites' inputs, whatever the graph's size.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum EditSites {
    /// No edit follows (a one-shot run): only what the request asks for, what is read
    /// after the evaluation and the image inputs are kept.
    None,
    /// Only these nodes of the graph change (a group node: the nodes it expands to): a
    /// batch's per-item inputs, the nodes a sweep sets.
    Nodes(BTreeSet<String>),
    /// The `limit` nodes edited most recently (least recently edited dropped first); until
    /// that many have been, the first nodes with parameters or files stand in.
    Recent {
        /// How many edit sites are kept at most.
        limit: usize,
    },
}

impl Default for EditSites {
    /// [`EditSites::Recent`], 32 nodes.
    fn default() -> Self {
        EditSites::Recent { limit: 32 }
    }
}

/// GPU memory held by an engine, by what holds it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MemoryStats {
    /// Node outputs kept for the next evaluation, and previous-frame values.
    pub live_bytes: u64,
    /// How many textures `live_bytes` counts.
    pub live_textures: usize,
    /// The texture pool's counters, free textures included.
    pub pool: crate::pool::PoolStats,
}

impl Engine {
    /// An engine with an empty graph on `gpu`, whose pool may take what
    /// [`GpuContext::memory_budget`] allows; the graph's folder is the current one.
    pub fn new(gpu: Arc<GpuContext>, library: Arc<NodeLibrary>) -> Engine {
        let pool = TexturePool::with_device_budget(gpu.memory_budget());
        let pipeline_store = crate::pipeline_cache::PipelineStore::open(&gpu);
        Engine {
            pipeline_store,
            gpu,
            library,
            graph: Graph::new(),
            base_dir: PathBuf::from("."),
            output_folder: None,
            allow_outside_output_folder: false,
            protected: Vec::new(),
            state: EvalState::new(),
            outputs: HashMap::new(),
            demand: HashMap::new(),
            kind_demand: HashMap::new(),
            aliases: HashSet::new(),
            freed_now: Vec::new(),
            proxy: None,
            proxy_images: HashMap::new(),
            images: HashMap::new(),
            pool,
            to_clear: Vec::new(),
            pipelines: HashMap::new(),
            defaults: HashMap::new(),
            uniform_buffer: None,
            timestamps: Vec::new(),
            gpu_timeout: Some(DEFAULT_GPU_TIMEOUT),
            watch: GpuWatch::default(),
            wedged: std::sync::atomic::AtomicBool::new(false),
            edit_sites: EditSites::default(),
            recent_edits: std::collections::VecDeque::new(),
            pass_timings: false,
            load_options: LoadOptions::default(),
            history: history::History::default(),
            group_ports: HashMap::new(),
        }
    }

    /// Replaces the graph. Nodes that keep their id, settings and inputs keep their outputs.
    /// Input paths resolve against `base_dir`; image-output nodes write there too unless
    /// [`Engine::set_output_folder`] says otherwise.
    pub fn set_graph(&mut self, graph: Graph, base_dir: &Path) {
        self.graph = graph;
        self.base_dir = base_dir.to_path_buf();
        self.drop_nodes_not_evaluated();
    }

    /// Drops what the engine holds for nodes the next evaluation will not have. The nodes
    /// groups expand to are kept under their flattened ids, proxy copies under theirs.
    fn drop_nodes_not_evaluated(&mut self) {
        // A graph whose groups cannot be expanded is evaluated as written (and refused).
        match self.evaluation_graph() {
            Ok(Some(flat)) => {
                let user = std::mem::replace(&mut self.graph, flat.graph);
                self.drop_removed_nodes();
                self.graph = user;
            }
            Ok(None) | Err(_) => self.drop_removed_nodes(),
        }
    }

    /// What an evaluation runs when it is not the graph itself (`None`): the graph with its
    /// groups expanded and its proxy copy beside it, with the port of that graph holding
    /// each group output. The error is why the groups cannot be expanded.
    fn evaluation_graph(&self) -> Result<Option<warpgraph_graph::group::Flat>, String> {
        let catalog = self.library.catalog();
        let grouped = warpgraph_graph::group::uses_groups(&self.graph, catalog);
        if !grouped && self.proxy.is_none() {
            return Ok(None);
        }
        let mut flat = if grouped {
            warpgraph_graph::group::flatten(&self.graph, catalog)?
        } else {
            warpgraph_graph::group::Flat {
                graph: self.graph.clone(),
                ports: HashMap::new(),
            }
        };
        if let Some(factor) = self.proxy {
            flat.graph = warpgraph_graph::proxy::with_proxy(&flat.graph, catalog, factor);
        }
        Ok(Some(flat))
    }

    /// The graph with its group nodes expanded (`warpgraph_graph::group::flatten`), what an
    /// evaluation runs; the graph itself when it uses no group or cannot be expanded (the
    /// evaluation then reports why).
    pub fn flat(&self) -> Cow<'_, Graph> {
        let catalog = self.library.catalog();
        if !warpgraph_graph::group::uses_groups(&self.graph, catalog) {
            return Cow::Borrowed(&self.graph);
        }
        match warpgraph_graph::group::flatten(&self.graph, catalog) {
            Ok(flat) => Cow::Owned(flat.graph),
            Err(_) => Cow::Borrowed(&self.graph),
        }
    }

    /// The kinds the graph's nodes resolve against: the library's and the graph's groups.
    pub fn catalog(&self) -> Cow<'_, warpgraph_graph::Catalog> {
        warpgraph_graph::group::scope(self.library.catalog(), &self.graph).catalog
    }

    /// The folder image-output nodes write in: their paths are relative to it and may not
    /// leave it (by `..`, an absolute path or a link) unless `allow_outside`.
    pub fn set_output_folder(&mut self, folder: &Path, allow_outside: bool) {
        self.output_folder = Some(folder.to_path_buf());
        self.allow_outside_output_folder = allow_outside;
    }

    /// A file image-output nodes must never write (the graph file, for one). Inputs are
    /// always protected.
    pub fn protect(&mut self, path: &Path) {
        self.protected.push(path.to_path_buf());
    }

    /// The graph as it is now, edits included.
    pub fn graph(&self) -> &Graph {
        &self.graph
    }

    /// Edits go straight to the graph: the next evaluation finds what changed by comparing
    /// each node's settings with those it last ran with.
    pub fn graph_mut(&mut self) -> &mut Graph {
        &mut self.graph
    }

    /// The folder relative input paths resolve against.
    pub fn base_dir(&self) -> &Path {
        &self.base_dir
    }

    /// The node library in use.
    pub fn library(&self) -> &Arc<NodeLibrary> {
        &self.library
    }

    /// The device the engine runs on.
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
        let catalog = self.catalog().into_owned();
        Ok(edit::set_param(&mut self.graph, &catalog, target, value)?)
    }

    /// Sets a parameter from text, by exposed name or as `node.param` (see
    /// [`edit::set_param_text`]).
    pub fn set_param_text(&mut self, name: &str, text: &str) -> Result<(), EngineError> {
        let catalog = self.catalog().into_owned();
        Ok(edit::set_param_text(&mut self.graph, &catalog, name, text)?)
    }

    /// Points a graph input at an image file.
    pub fn set_input_path(&mut self, input: &str, path: &Path) -> Result<(), EngineError> {
        let text = path.to_string_lossy();
        let catalog = self.catalog().into_owned();
        Ok(edit::bind_input(&mut self.graph, &catalog, input, &text)?)
    }

    /// Feeds an image-input node from memory instead of its file (editor, tests).
    pub fn set_image(&mut self, node: &str, image: ImageData) {
        self.provide_image(node, Some(Arc::new(image)));
    }

    /// Feeds an image-input node from a shared image, or back from its file with `None`.
    /// Providing the image it already has (the same `Arc`) changes nothing, so a caller can
    /// hand over its images before every evaluation and only the changed ones re-run.
    pub fn provide_image(&mut self, node: &str, image: Option<Arc<ImageData>>) {
        let slot = self.images.entry(node.to_string()).or_default();
        let same = match (&slot.provided, &image) {
            (Some(a), Some(b)) => Arc::ptr_eq(a, b),
            (None, None) => true,
            _ => false,
        };
        if !same {
            slot.provided = image;
            slot.revision += 1;
        }
    }

    /// Forgets decoded input files so that they are read again, and re-runs what depends
    /// on them.
    pub fn reload_inputs(&mut self) {
        for slot in self.images.values_mut() {
            slot.decoded = None;
            slot.revision += 1;
        }
    }

    /// Lets go of the pixels decoded from an image-input node's file; the file is read
    /// again if the node runs again.
    fn forget_decoded(&mut self, node: &str) {
        if let Some(slot) = self.images.get_mut(node) {
            slot.decoded = None;
        }
    }

    /// Forgets decoded input files that changed on disk since they were read (their size or
    /// modification time), so that they are read again and what depends on them re-runs.
    fn forget_changed_files(&mut self) {
        for slot in self.images.values_mut() {
            let changed =
                matches!(&slot.decoded, Some((path, _, stamp)) if file_stamp(path) != *stamp);
            if changed {
                slot.decoded = None;
                slot.revision += 1;
            }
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
        self.catalog()
            .get(&node.kind)?
            .output(&port.port)
            .map(|o| o.ty)
    }

    /// The GPU texture currently holding a port, if it was evaluated. A group node's output
    /// is the texture of the node inside that gives it.
    pub fn texture(&self, port: &PortRef) -> Option<&Arc<GpuTexture>> {
        let port = self.group_ports.get(port).unwrap_or(port);
        self.outputs.get(&port.node)?.get(&port.port)
    }

    /// The texture of a port's proxy copy ([`Engine::set_proxy`]), if it was evaluated.
    pub fn proxy_texture(&self, port: &PortRef) -> Option<&Arc<GpuTexture>> {
        let port = self.group_ports.get(port).unwrap_or(port);
        let proxy = warpgraph_graph::proxy::proxy_port(port);
        self.outputs.get(&proxy.node)?.get(&proxy.port)
    }

    /// Gives the graph a copy at `factor` (between 0 and 1, exclusive) of the resolution,
    /// evaluated by requests with [`Request::proxy`] beside the graph itself, each with its
    /// own cached outputs; `None` removes it. Parameters in pixels are scaled, image inputs
    /// reduced (a box filter), files are never written by it.
    pub fn set_proxy(&mut self, factor: Option<f64>) {
        let factor = factor.filter(|f| f.is_finite() && *f > 0.0 && *f < 1.0);
        if factor != self.proxy {
            // A copy at another resolution is another copy.
            self.proxy = None;
            self.drop_nodes_not_evaluated();
            self.proxy = factor;
        }
    }

    /// The resolution of the proxy copy, if there is one.
    pub fn proxy(&self) -> Option<f64> {
        self.proxy
    }

    /// How many pipelines this engine built, and how many of them its pipeline cache held.
    pub fn pipeline_counts(&self) -> crate::pipeline_cache::PipelineCounts {
        self.pipeline_store.counts()
    }

    /// The texture pool's counters.
    pub fn pool_stats(&self) -> crate::pool::PoolStats {
        self.pool.stats()
    }

    /// Drops the pool's free textures now, rather than after they stay unused for a while:
    /// for a caller that knows the sizes changed (an input replaced by a smaller one).
    pub fn trim_pool(&mut self) {
        self.pool.trim();
    }

    /// What the node outputs and the pool hold (a texture passed on by identity nodes
    /// counted once).
    pub fn memory_stats(&self) -> MemoryStats {
        let mut seen = HashSet::new();
        let live: Vec<&Arc<GpuTexture>> = self
            .outputs
            .values()
            .flat_map(|o| o.values())
            .filter(|t| seen.insert(t.id))
            .collect();
        let (held_bytes, held) = self.history.bytes();
        MemoryStats {
            live_bytes: live.iter().map(|t| t.desc.bytes()).sum::<u64>() + held_bytes,
            live_textures: live.len() + held,
            pool: self.pool.stats(),
        }
    }

    /// What the texture pool may hold: free bytes kept for reuse, evaluations a free
    /// texture survives unused, and the bytes all textures together may take.
    pub fn set_pool_budget(&mut self, budget: crate::pool::PoolBudget) {
        self.pool.set_budget(budget);
    }

    /// What the texture pool may hold now.
    pub fn pool_budget(&self) -> crate::pool::PoolBudget {
        self.pool.budget()
    }

    /// Which nodes may be edited before the next evaluation; the outputs an edit there
    /// would read again are kept, and every other output goes after its last reader (a
    /// later edit or request elsewhere runs the nodes that made it again, with the same
    /// values). The default, [`EditSites::Recent`], suits an editor or an interactive
    /// session; a one-shot run gives [`EditSites::None`], a batch the inputs its items feed.
    pub fn set_edit_sites(&mut self, sites: EditSites) {
        self.edit_sites = sites;
        self.recent_edits.clear();
    }

    /// Whether edits other than those [`EditSites::Nodes`] names may come: then the
    /// graph's declared outputs and the pixels decoded from input files are kept too.
    fn open_to_edits(&self) -> bool {
        matches!(self.edit_sites, EditSites::Recent { .. })
    }

    /// Notes the nodes `plan` runs because their settings changed, for [`EditSites::Recent`].
    fn note_edits(&mut self, plan: &warpgraph_graph::Plan) {
        let EditSites::Recent { limit } = self.edit_sites else {
            return;
        };
        for planned in &plan.run {
            if planned.reason == RunReason::SettingsChanged {
                self.recent_edits.retain(|id| *id != planned.id);
                self.recent_edits.push_front(planned.id.clone());
            }
        }
        self.recent_edits.truncate(limit);
    }

    /// The edit sites among the nodes of `graph` (the evaluated graph) now; `candidate`
    /// says whether a node could be one at all (it has parameters or reads a file).
    fn edit_site_test(&self, graph: &Graph, candidate: impl Fn(&str) -> bool) -> HashSet<String> {
        match &self.edit_sites {
            EditSites::None => HashSet::new(),
            EditSites::Nodes(nodes) => {
                // A named node stands for its proxy copy and, if it is a group, the nodes
                // it expands to (`group/inner`).
                let named = |id: &str| {
                    let id = warpgraph_graph::proxy::full_id(id).unwrap_or(id);
                    nodes.iter().any(|n| {
                        id == n
                            || id.strip_prefix(n.as_str()).is_some_and(|rest| {
                                rest.starts_with(warpgraph_graph::group::SEPARATOR)
                            })
                    })
                };
                graph
                    .nodes
                    .iter()
                    .filter(|n| named(&n.id))
                    .map(|n| n.id.clone())
                    .collect()
            }
            EditSites::Recent { limit } => {
                let mut sites: HashSet<String> = self
                    .recent_edits
                    .iter()
                    .filter(|id| graph.node(id).is_some())
                    .cloned()
                    .collect();
                // Until `limit` nodes have been edited, the first candidates stand in.
                for node in &graph.nodes {
                    if sites.len() >= *limit {
                        break;
                    }
                    if candidate(&node.id) {
                        sites.insert(node.id.clone());
                    }
                }
                sites
            }
        }
    }

    /// Whether the next evaluations time each pass of a node on its own
    /// ([`NodeRun::passes`]), not only the node: each pass then is a compute pass of its own
    /// with two timestamps (off by default).
    pub fn set_pass_timings(&mut self, on: bool) {
        self.pass_timings = on;
    }

    /// Whether each pass of a node is timed on its own ([`Engine::set_pass_timings`]).
    pub fn pass_timings(&self) -> bool {
        self.pass_timings
    }

    /// How long to wait for the GPU to finish an evaluation before giving up with
    /// [`EngineError::GpuTimeout`]; `None` waits forever.
    pub fn set_gpu_timeout(&mut self, timeout: Option<Duration>) {
        self.gpu_timeout = timeout;
    }

    /// A handle on what the engine is waiting on the GPU for: a supervising thread can tell
    /// from it that the engine is stuck past its timeout where its own wait cannot return
    /// (work run inside the submission, a device that blocks its teardown).
    pub fn gpu_watch(&self) -> GpuWatch {
        self.watch.clone()
    }

    /// Limits and policies for image files read by image-input nodes.
    pub fn load_options(&self) -> LoadOptions {
        self.load_options
    }

    /// Limits and policies for image files read by image-input nodes. The largest side is
    /// always capped at the adapter's texture limit.
    pub fn set_load_options(&mut self, options: LoadOptions) {
        self.load_options = options;
        self.reload_inputs();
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
                for (port, tex) in textures {
                    self.release_output(&id, &port, tex);
                }
            }
        }
        let graph = &self.graph;
        self.demand.retain(|id, _| {
            graph
                .node(warpgraph_graph::proxy::full_id(id).unwrap_or(id))
                .is_some()
        });
        self.images.retain(|id, _| graph.node(id).is_some());
        self.proxy_images.retain(|id, _| graph.node(id).is_some());
        let gone: Vec<String> = self
            .history
            .nodes()
            .filter(|id| self.graph.node(id).is_none())
            .collect();
        for id in gone {
            self.drop_history_of(&id);
        }
    }

    /// When a wait for the GPU begun now gives up: the engine's timeout from now.
    pub(super) fn deadline_from_now(&self) -> Option<Instant> {
        self.gpu_timeout.map(|limit| Instant::now() + limit)
    }

    /// Submits `commands`, watched: some drivers (lavapipe) run the work inside the call,
    /// where only a watchdog ([`GpuWatch`]) can see it overrun `deadline`.
    pub(super) fn submit_watched(
        &self,
        commands: wgpu::CommandBuffer,
        deadline: Option<Instant>,
        nodes: &[String],
    ) -> wgpu::SubmissionIndex {
        self.watch.arm(deadline, self.gpu_timeout, nodes);
        let submission = self.gpu.submit(commands);
        self.watch.disarm();
        submission
    }

    /// Waits for the GPU to finish `submission` (or all submitted work), until `deadline`
    /// (none: for ever), with `nodes`' work in flight. On a time-out the engine is marked
    /// wedged and the watch stays armed: whatever blocks on the device afterwards is the
    /// watchdog's to end.
    pub(super) fn wait_for_gpu(
        &self,
        submission: Option<wgpu::SubmissionIndex>,
        deadline: Option<Instant>,
        nodes: &[String],
    ) -> Result<(), EngineError> {
        // On OpenGL, waited for in short slices: there a wait holds the device's one context
        // for as long as it lasts, and any other thread using the device (the editor's
        // drawing, tests sharing it) gives up with a panic after a few seconds. Elsewhere in
        // one wait: every poll is a chance for wgpu-core's submission-index assertion to
        // trip when another thread (egui's renderer) polls the same device at that moment.
        let left = || deadline.map(|d| d.saturating_duration_since(Instant::now()));
        self.watch.arm(deadline, self.gpu_timeout, nodes);
        loop {
            let slice = match self.gpu.chosen.backend {
                wgpu::Backend::Gl => Duration::from_millis(10),
                _ => left().unwrap_or(Duration::from_secs(3600)),
            };
            match self.gpu.wait(submission.clone(), slice) {
                Ok(_) => {
                    self.watch.disarm();
                    return Ok(());
                }
                Err(wgpu::PollError::Timeout) => {
                    if left().is_some_and(|d| d.is_zero()) {
                        self.wedged.store(true, std::sync::atomic::Ordering::SeqCst);
                        return Err(EngineError::GpuTimeout {
                            seconds: self.gpu_timeout.map_or(0.0, |d| d.as_secs_f64()),
                            nodes: nodes.to_vec(),
                        });
                    }
                    std::thread::yield_now();
                }
                Err(e) => {
                    self.watch.disarm();
                    return Err(EngineError::Gpu(e.to_string()));
                }
            }
        }
    }

    fn kind_of(&self, node: &str) -> Option<Arc<NodeKind>> {
        let n = self.graph.node(node)?;
        self.library.kind(&n.kind).cloned()
    }

    fn is_image_input(&self, node: &warpgraph_graph::Node) -> bool {
        self.library
            .kind(&node.kind)
            .is_some_and(|k| k.host == Some(HostKind::ImageInput))
    }

    /// Image-input nodes with neither a provided image nor a path.
    pub(super) fn unbound_inputs(&self) -> Vec<String> {
        self.graph
            .nodes
            .iter()
            .filter(|n| {
                // A proxy copy is bound when the node it copies is.
                let image_node = warpgraph_graph::proxy::full_id(&n.id).unwrap_or(&n.id);
                self.is_image_input(n)
                    && self
                        .images
                        .get(image_node)
                        .is_none_or(|s| s.provided.is_none())
                    && n.params.get("path").is_none_or(
                        |p| matches!(p, warpgraph_graph::Literal::Str(s) if s.is_empty()),
                    )
            })
            .map(|n| n.id.clone())
            .collect()
    }

    /// Files read by the graph's image-input nodes.
    pub fn input_files(&self) -> Vec<PathBuf> {
        graph_input_files(&self.flat(), &self.library, &self.base_dir)
            .into_iter()
            .map(|(_, path)| path)
            .collect()
    }

    /// Evaluates what `request` needs and returns what ran.
    pub fn evaluate(&mut self, request: &Request) -> Result<Report, EngineError> {
        let span = tracing::info_span!("evaluate", nodes = self.graph.nodes.len());
        let _in_evaluation = span.enter();
        self.forget_changed_files();
        let result = self.evaluate_in_span(request);
        match &result {
            Ok(report) => tracing::info!(
                ran = report.ran.len(),
                total_ms = %format!("{:.1}", report.total_ms),
                record_ms = %format!("{:.1}", report.record_ms),
                gpu_ms = %report.gpu_ms().map_or("-".into(), |ms| format!("{ms:.1}")),
                "evaluated"
            ),
            Err(error) => {
                tracing::debug!(%error, "evaluation failed");
                self.break_history();
            }
        }
        result
    }

    fn evaluate_in_span(&mut self, request: &Request) -> Result<Report, EngineError> {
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
        if request.proxy && self.proxy.is_none() {
            return Err(EngineError::Request(
                "a proxy evaluation was asked for, but the engine has no proxy (set_proxy)"
                    .to_string(),
            ));
        }
        // Groups expand into their nodes, and the proxy copy joins them; the evaluation runs
        // that graph, and the ports asked for are those the group nodes' outputs stand for
        // (in the proxy copy, for a proxy request).
        let evaluated = self.evaluation_graph().map_err(|message| {
            EngineError::Invalid(vec![Diagnostic {
                severity: warpgraph_graph::Severity::Error,
                problem: warpgraph_graph::Problem::BadGroup {
                    group: String::new(),
                    message,
                },
            }])
        })?;
        let Some(warpgraph_graph::group::Flat { graph, ports }) = evaluated else {
            self.group_ports.clear();
            return self.evaluate_flat(request, started);
        };
        let mut flat_request = request.clone();
        for port in flat_request.ports.iter_mut().chain(&mut flat_request.read) {
            let flat_port = ports.get(port).cloned().unwrap_or_else(|| port.clone());
            *port = if request.proxy {
                warpgraph_graph::proxy::proxy_port(&flat_port)
            } else {
                flat_port
            };
        }
        flat_request.proxy = false;
        // A proxy never writes a file (its copy has no image-output nodes, and the graph's
        // own are not what it was asked for).
        flat_request.sinks &= !request.proxy;
        self.group_ports = ports;
        let user = std::mem::replace(&mut self.graph, graph);
        let result = self.evaluate_flat(&flat_request, started);
        self.graph = user;
        let mut report = result?;
        for (asked, flat_port) in request.read.iter().zip(&flat_request.read) {
            if asked != flat_port
                && let Some(image) = report.images.remove(flat_port)
            {
                report.images.insert(asked.clone(), image);
            }
        }
        Ok(report)
    }

    /// The ports an evaluation keeps whatever reads them: those the request asks for, the
    /// graph's declared outputs, those that image-output and previous-frame nodes read
    /// (after the evaluation), and the outputs of host nodes (the inputs everything reads,
    /// and the frames carried over).
    fn kept_ports(&self, request: &Request) -> HashSet<PortRef> {
        let catalog = self.library.catalog();
        let is_host = |id: &str| {
            self.graph
                .node(id)
                .and_then(|n| catalog.get(&n.kind))
                .is_none_or(|k| k.host.is_some())
        };
        let read_after = self
            .graph
            .edges
            .iter()
            .filter(|e| is_host(&e.to.node) || is_host(&e.from.node));
        request
            .ports
            .iter()
            .chain(&request.read)
            // A one-shot caller reads what it asked for; others may read any graph output.
            .chain(
                self.graph
                    .outputs
                    .iter()
                    .filter(|_| self.open_to_edits())
                    .map(|o| &o.port),
            )
            .chain(read_after.map(|e| &e.from))
            .cloned()
            .collect()
    }

    /// The outputs of `effective` this evaluation frees after their last use
    /// ([`warpgraph_graph::lifetime`]): all but the `kept` ports and those a likely edit
    /// of what the request needs would read again. Nodes the request does not need (a view
    /// not looked at) do not count: if one is asked for later, what it reads is made again.
    fn transient_ports(
        &self,
        effective: &Graph,
        plan: &warpgraph_graph::Plan,
        kept: &HashSet<PortRef>,
    ) -> BTreeSet<PortRef> {
        let catalog = self.library.catalog();
        let needed: HashSet<&str> = plan.needed.iter().map(String::as_str).collect();
        let mut cone = effective.clone();
        cone.nodes.retain(|n| needed.contains(n.id.as_str()));
        cone.edges.retain(|e| {
            needed.contains(e.from.node.as_str()) && needed.contains(e.to.node.as_str())
        });
        let kind = |id: &str| cone.node(id).and_then(|n| catalog.get(&n.kind));
        let sites = self.edit_site_test(&cone, |id| {
            kind(id).is_none_or(|k| k.host.is_some() || !k.params.is_empty())
        });
        warpgraph_graph::lifetime::transient_ports(
            &cone,
            |port| kept.contains(port),
            |id| {
                kind(id).map_or_else(Vec::new, |k| {
                    k.outputs.iter().map(|o| o.name.clone()).collect()
                })
            },
            |id| sites.contains(id),
        )
    }

    /// Marks in the planner's state the outputs this evaluation freed.
    fn mark_freed(&mut self) {
        for port in std::mem::take(&mut self.freed_now) {
            self.state.free_output(&port.node, &port.port);
        }
    }

    /// Evaluates a graph without groups (the engine's, or the one they expand to).
    fn evaluate_flat(
        &mut self,
        request: &Request,
        started: Instant,
    ) -> Result<Report, EngineError> {
        self.drop_removed_nodes();
        // Paths are checked before any GPU work, so a refused one costs nothing.
        let sink_files = if request.sinks {
            self.sinks()?
        } else {
            Vec::new()
        };

        // Optional graph inputs left unbound drop out, with their edges; delayed edges
        // (into previous-frame nodes) are not part of one evaluation.
        let unbound = self.unbound_inputs();
        let mut effective =
            warpgraph_graph::delay::within_frame(&self.graph, self.library.catalog());
        for id in &unbound {
            let input_node = warpgraph_graph::proxy::full_id(id).unwrap_or(id);
            if self
                .graph
                .inputs
                .iter()
                .any(|i| i.node == input_node && i.optional)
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
        // What previous-frame nodes carry to the next frame is brought up to date too.
        for (node, source) in
            warpgraph_graph::delay::delayed_sources(&self.graph, self.library.catalog())
        {
            if effective.node(&node).is_some() && effective.node(&source.node).is_some() {
                requested.push(source.node);
            }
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
                // A proxy image input follows the image of the node it copies.
                let image_node = warpgraph_graph::proxy::full_id(&n.id).unwrap_or(&n.id);
                let extra = self.images.get(image_node).map_or(0, |s| s.revision)
                    ^ self.history.revision(&n.id).rotate_left(32);
                (
                    n.id.clone(),
                    node_fingerprint(&effective, &n.id, revision, extra),
                )
            })
            .collect();
        let kept = self.kept_ports(request);
        let plan = self
            .state
            .plan_reading(&effective, &fingerprints, &requested, |p| kept.contains(p))
            .map_err(|e| EngineError::Request(e.to_string()))?;

        tracing::debug!(
            run = plan.run.len(),
            needed = plan.needed.len(),
            "planned: nodes whose inputs and settings are unchanged are reused"
        );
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
        self.gpu.take_escaped_errors();
        // Every kind of GPU error is caught around the recording and the submission. The
        // scopes are read before the recording's own result: when a command is invalid, the
        // submission fails too, and its error only says so; the scope has the cause.
        let out_of_memory = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let internal = device.push_error_scope(wgpu::ErrorFilter::Internal);
        let validation = device.push_error_scope(wgpu::ErrorFilter::Validation);
        self.note_edits(&plan);
        let transient = self.transient_ports(&effective, &plan, &kept);
        self.freed_now.clear();
        let recorded = self.record(&effective, &plan, request, &transient, started);
        let validation = pollster::block_on(validation.pop());
        let internal = pollster::block_on(internal.pop());
        let out_of_memory = pollster::block_on(out_of_memory.pop());
        let scoped = match (out_of_memory, validation, internal) {
            (Some(e), _, _) => Some(EngineError::OutOfMemory(e.to_string())),
            (None, Some(e), _) | (None, None, Some(e)) => Some(EngineError::Gpu(e.to_string())),
            (None, None, None) => self
                .gpu
                .take_escaped_errors()
                .into_iter()
                .next()
                .map(EngineError::Gpu),
        };
        if let Some(error) = scoped {
            // Outputs may be partly written: make sure everything that was planned runs
            // again.
            for planned in &plan.run {
                self.state.forget(&planned.id);
            }
            return Err(error);
        }
        // A refusal says what the graph needs, not what was held when the budget ran out
        // (which depends on the budget).
        let recorded = match recorded {
            Err(EngineError::TooMuchMemory {
                needed_mb,
                budget_mb,
                detail,
            }) => {
                let peak_mb = self
                    .texture_peak(&effective, &plan, &transient)
                    .div_ceil(1 << 20);
                Err(EngineError::TooMuchMemory {
                    needed_mb: needed_mb.max(peak_mb),
                    budget_mb,
                    detail,
                })
            }
            other => other,
        };
        let (mut report, readbacks, timestamp_count, sinks) = match recorded {
            Ok(r) => r,
            Err(error) => {
                // A cancelled evaluation keeps the nodes that finished (a prefix of the plan,
                // whose inputs all finished or were reused), so the next one resumes there.
                let kept = match &error {
                    EngineError::Cancelled { completed, .. } => *completed,
                    _ => 0,
                };
                let finished = warpgraph_graph::Plan {
                    run: plan.run[..kept].to_vec(),
                    needed: Vec::new(),
                };
                self.state.commit(&effective, &finished, &fingerprints);
                self.mark_freed();
                for planned in &plan.run[kept..] {
                    self.state.forget(&planned.id);
                }
                self.pool.end_evaluation();
                return Err(error);
            }
        };

        self.finish_readbacks(readbacks, &mut report)?;
        if timestamp_count > 0 {
            self.read_timestamps(&mut report, timestamp_count);
        }
        self.state.commit(&effective, &plan, &fingerprints);
        self.mark_freed();
        self.pool.end_evaluation();
        self.write_sinks(&sink_files, &sinks, &mut report)?;
        // Pipelines built by this evaluation are kept for the next run.
        self.pipeline_store.save();
        report.total_ms = started.elapsed().as_secs_f64() * 1e3;
        Ok(report)
    }
}

/// The files a graph's image-input nodes read, by node, relative paths resolved against
/// `base_dir`. Needs no GPU.
pub fn graph_input_files(
    graph: &Graph,
    library: &NodeLibrary,
    base_dir: &Path,
) -> Vec<(String, PathBuf)> {
    graph
        .nodes
        .iter()
        .filter(|n| {
            library
                .kind(&n.kind)
                .is_some_and(|k| k.host == Some(HostKind::ImageInput))
        })
        .filter_map(|n| match n.params.get("path") {
            Some(warpgraph_graph::Literal::Str(s)) if !s.is_empty() => Some((
                n.id.clone(),
                warpgraph_files::paths::resolve(base_dir, Path::new(s)),
            )),
            _ => None,
        })
        .collect()
}
