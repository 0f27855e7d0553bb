//! The editor application: its state, files, undo, and the loop that keeps the engine's
//! graph equal to the document's and evaluates what the preview needs.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use egui::{Pos2, Ui};
use warpgraph_graph::{
    Catalog, Edge, Graph, Literal, Node, ParamRef, PortRef, PortType, edit, group, validate,
};
use warpgraph_runtime::image_io::ImageData;
use warpgraph_runtime::{EngineError, GpuContext, LibraryPaths, NodeLibrary};

mod code;
mod node_search;
mod panels;
mod preview;

use crate::display::Display;
use crate::document::Document;
use crate::evaluator::{Evaluator, Job, Outcome, ProxyPolicy, Running, Show};
use crate::graph_view::{GraphView, NodeStatus, ViewRequest};
use preview::{Brush, PreviewView};

/// How long the reason for a refused action stays on screen.
const REFUSAL_SECONDS: f64 = 4.0;

/// The node the editor adds to the engine's graph to picture a non-colour port.
pub const PREVIEW_NODE: &str = "editor_preview_view";
/// The id stem of the view nodes that picture non-colour thumbnails.
pub const THUMBNAIL_NODE: &str = "editor_thumbnail_view_";

/// The view kind, and its input, that pictures a port type in colour; `None` for colour.
fn view_of(ty: PortType) -> Option<(&'static str, &'static str)> {
    match ty {
        PortType::Scalar | PortType::Mask => Some(("scalar_view", "value")),
        PortType::Tensor => Some(("tensor_view", "tensor")),
        PortType::Vector => Some(("vector_view", "vectors")),
        PortType::Warp => Some(("warp_view", "warp")),
        PortType::Color | PortType::Any => None,
    }
}

/// The colour port that shows `port`: itself, or the output of the view node `view` beside
/// it (inside the same group).
fn shown_by(port: &PortRef, ty: PortType, view: &str) -> PortRef {
    if view_of(ty).is_none() {
        return port.clone();
    }
    match port.node.rsplit_once(group::SEPARATOR) {
        Some((groups, _)) => PortRef::new(format!("{groups}{}{view}", group::SEPARATOR), "output"),
        None => PortRef::new(view, "output"),
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LogLevel {
    Info,
    Warning,
    Error,
}

#[derive(Clone, Debug)]
pub struct LogLine {
    pub level: LogLevel,
    pub text: String,
}

/// What a file dialog was opened for.
#[derive(Clone, Debug, PartialEq)]
enum DialogPurpose {
    Open,
    SaveAs,
    BindInput(String),
    ExportPreview,
    ExportMap(String),
}

/// An action waiting for the user to decide about unsaved changes.
#[derive(Clone, Debug, PartialEq)]
enum Pending {
    Open(Option<PathBuf>),
    New,
    /// An untitled copy of a standard graph, by name.
    NewFrom(String),
    Quit,
}

pub struct EditorApp {
    gpu: Arc<GpuContext>,
    paths: LibraryPaths,
    library: Arc<NodeLibrary>,
    /// The kinds the nodes being edited resolve against, and those of the file's graph.
    catalogs: Catalogs,
    /// The engine, on its own thread.
    evaluator: Evaluator,
    pub doc: Document,
    view: GraphView,
    /// The preview texture, written by the evaluation thread and drawn by the UI.
    display: Option<Arc<Mutex<Display>>>,
    /// The id of the engine texture the preview was last made from.
    shown_texture: Option<u64>,
    /// Sizes of the ports the last evaluation brought up to date.
    port_sizes: BTreeMap<PortRef, (u32, u32)>,
    /// Input files are read again at the next evaluation.
    reload_inputs: bool,
    /// A read of the previewed port's values is on its way (for the cursor probe).
    probe_asked: Option<(u64, PortRef)>,
    /// Brush dabs waiting for the map they paint on (read from the engine).
    waiting_dabs: Vec<egui::Vec2>,
    /// Where the stroke being painted put its last dab.
    last_dab: Option<egui::Vec2>,
    selected: Option<String>,
    preview: Option<PortRef>,
    preview_view: PreviewView,
    status: BTreeMap<String, NodeStatus>,
    /// Ids of the nodes the last evaluation ran.
    pub last_ran: Vec<String>,
    /// How long the last evaluation that ran something took: wall clock, and the sum of its
    /// nodes' GPU times where the adapter has timestamps (milliseconds).
    last_timing: Option<(f64, Option<f64>)>,
    /// Counts evaluations that ran something: the previewed values read for the cursor are
    /// good until it changes.
    evaluations: u64,
    synced: Option<(u64, Option<PortRef>)>,
    needs_eval: bool,
    pub log: Vec<LogLine>,
    refusal: Option<(String, Pos2, f64)>,
    dialog: egui_file_dialog::FileDialog,
    dialog_purpose: Option<DialogPurpose>,
    pending: Option<Pending>,
    recent: Vec<PathBuf>,
    /// The file the recent list is kept in.
    recent_list: Option<PathBuf>,
    /// File events in the library's folders.
    watch: crate::watch::LibraryWatch,
    /// When the library was last reloaded (egui time), to let a burst of events settle.
    last_reload: f64,
    /// A change seen too soon after a reload, reloaded at a later frame.
    pending_reload: bool,
    brush: Brush,
    library_filter: String,
    clipboard: Option<Graph>,
    /// The previewed port's raw values, read back the first time the cursor asks after an
    /// evaluation (tagged with `evaluations` and the port), so moving the cursor reads nothing.
    port_values: Option<(u64, PortRef, ImageData)>,
    /// The first channel's finite minimum and maximum of `port_values`, for the colour bar
    /// (computed once when the values arrive, not every frame).
    port_range: Option<(f32, f32)>,
    title: String,
    /// Set when the user confirmed quitting.
    quit_confirmed: bool,
    /// What to do once the save dialog (opened by the unsaved-changes prompt) has saved.
    after_save: Option<Pending>,
    /// Open the frames section on the next frame (after a frame was made).
    frames_open: bool,
    /// The node kind the library panel describes (the last one pointed at).
    library_focus: Option<String>,
    /// Nodes the engine was last handed a painted map for.
    painted_before: Vec<String>,
    /// Where the previewed image is on screen (its visible part), as last drawn.
    preview_image_rect: Option<egui::Rect>,
    /// Show per-node GPU times in node headers (off for reproducible screenshots).
    pub show_timings: bool,
    /// On large inputs, preview a reduced-resolution evaluation first (View menu); the
    /// policy says when and how small.
    pub proxy: Option<ProxyPolicy>,
    /// The resolution the preview shows while the full evaluation runs, after a proxy.
    proxy_shown: Option<f64>,
    /// How many proxies the preview has shown, for tests and the log.
    pub proxies_shown: usize,
    /// Pointer releases and what follows them, in frames of their own.
    input_order: InputOrder,
    /// Frame times while evaluations run, and the delay from an edit to its picture.
    pub timing: FrameClock,
    /// GPU memory the engine held after the last evaluation.
    pub gpu_memory: Option<warpgraph_runtime::engine::MemoryStats>,
    /// The node menu opened with Tab at the pointer.
    node_search: Option<node_search::NodeSearch>,
    /// The file of a node kind open in the code panel.
    pub code: Option<code::CodeEditor>,
    /// The name typed for File > New node kind, while its window is open.
    new_kind_name: Option<String>,
    /// Nodes (flattened ids) that show a thumbnail of their first output.
    thumbnails: std::collections::BTreeSet<String>,
}

/// The library's kinds extended by the groups the document defines (`warpgraph_graph::group`),
/// cached per document revision and library.
struct Catalogs {
    /// The document state they were made for.
    key: (u64, u64),
    /// The library they were made from, kept so that a reloaded library is never taken for
    /// it (a freed one's address could be reused).
    library: Arc<NodeLibrary>,
    /// For the graph being edited: the library, the enclosing graphs' groups and its own.
    current: Arc<Catalog>,
    /// For the file's graph, which is evaluated.
    root: Arc<Catalog>,
}

impl Catalogs {
    fn of(library: &Arc<NodeLibrary>, doc: &Document) -> Catalogs {
        let root = Arc::new(
            group::scope(library.catalog(), &doc.root())
                .catalog
                .into_owned(),
        );
        let mut current = library.catalog().clone();
        for graph in doc.enclosing_graphs().chain([&doc.graph]) {
            current = group::scope(&current, graph).catalog.into_owned();
        }
        Catalogs {
            key: (doc.identity(), doc.revision()),
            library: library.clone(),
            current: Arc::new(current),
            root,
        }
    }
}

/// The graph defining the node of a flattened id (`a/b/node`: inside the group of `b`, in
/// the group of `a`), and the node's id there.
fn group_graph_of<'g>(root: &'g mut Graph, flat: &str) -> Option<(&'g mut Graph, String)> {
    let path: Vec<&str> = flat.split(group::SEPARATOR).collect();
    let (last, groups) = path.split_last()?;
    let mut graph = root;
    for id in groups {
        let kind = graph.node(id)?.kind.clone();
        graph = graph.groups.get_mut(&kind)?;
    }
    Some((graph, last.to_string()))
}

/// The groups of the graphs around a group (`graph`) that it uses, directly or not.
fn group_kinds_used(graph: &Graph, current: &Graph, root: &Graph) -> Vec<(String, Graph)> {
    let mut found: Vec<(String, Graph)> = Vec::new();
    let mut queue: Vec<Graph> = vec![graph.clone()];
    while let Some(g) = queue.pop() {
        for node in &g.nodes {
            if g.groups.contains_key(&node.kind) || found.iter().any(|(n, _)| *n == node.kind) {
                continue;
            }
            let def = current
                .groups
                .get(&node.kind)
                .or_else(|| root.groups.get(&node.kind));
            if let Some(def) = def {
                found.push((node.kind.clone(), def.clone()));
                queue.push(def.clone());
            }
        }
    }
    found
}

/// How smooth the window stays while the engine works: the gaps between frames drawn while
/// an evaluation is on its way, and how long an edit takes to show. Logged with `-v`.
#[derive(Debug, Default)]
pub struct FrameClock {
    last_frame: Option<std::time::Instant>,
    /// Gaps between frames (milliseconds) during the current evaluation.
    gaps: Vec<f64>,
    /// When each job was handed over.
    submitted: BTreeMap<u64, std::time::Instant>,
    /// The last finished evaluation: edit to picture (ms), frames drawn meanwhile, their
    /// median and longest gap (ms).
    pub last: Option<EvaluationTiming>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EvaluationTiming {
    pub edit_to_picture_ms: f64,
    pub frames: usize,
    pub median_gap_ms: f64,
    pub longest_gap_ms: f64,
}

impl FrameClock {
    fn frame(&mut self, busy: bool) {
        let now = std::time::Instant::now();
        if busy && let Some(last) = self.last_frame {
            self.gaps.push((now - last).as_secs_f64() * 1e3);
        }
        self.last_frame = Some(now);
    }

    fn submitted(&mut self, job: u64) {
        self.submitted.insert(job, std::time::Instant::now());
    }

    /// Milliseconds since `job` was handed over, while it is unfinished.
    fn since_submitted(&self, job: u64) -> Option<f64> {
        Some(self.submitted.get(&job)?.elapsed().as_secs_f64() * 1e3)
    }

    /// The evaluation of `job` ended (earlier jobs it superseded end with it).
    fn finished(&mut self, job: u64) {
        let Some(&started) = self.submitted.get(&job) else {
            return;
        };
        self.submitted.retain(|&j, _| j > job);
        let mut gaps = std::mem::take(&mut self.gaps);
        gaps.sort_by(f64::total_cmp);
        let timing = EvaluationTiming {
            edit_to_picture_ms: started.elapsed().as_secs_f64() * 1e3,
            frames: gaps.len(),
            median_gap_ms: gaps.get(gaps.len() / 2).copied().unwrap_or(0.0),
            longest_gap_ms: gaps.last().copied().unwrap_or(0.0),
        };
        tracing::info!(
            edit_to_picture_ms = %format!("{:.0}", timing.edit_to_picture_ms),
            frames = timing.frames,
            median_frame_gap_ms = %format!("{:.1}", timing.median_gap_ms),
            longest_frame_gap_ms = %format!("{:.1}", timing.longest_gap_ms),
            "picture updated"
        );
        self.last = Some(timing);
    }
}

/// Where the recent-files list is kept: `recent.txt` in the platform's configuration
/// folder for warpgraph (`$XDG_CONFIG_HOME/warpgraph`, else `~/.config/warpgraph`, on
/// Linux).
pub fn default_recent_list() -> Option<PathBuf> {
    directories::ProjectDirs::from("", "", "warpgraph")
        .map(|dirs| dirs.config_dir().join("recent.txt"))
}

fn load_recent(list: Option<&Path>) -> Vec<PathBuf> {
    list.and_then(|f| warpgraph_files::read_text(f, warpgraph_files::FileRole::Settings).ok())
        .map(|t| {
            t.lines()
                .filter(|l| !l.is_empty())
                .map(PathBuf::from)
                .collect()
        })
        .unwrap_or_default()
}

impl EditorApp {
    /// An editor on `gpu` (the device egui renders with too), with node kinds from `paths`,
    /// showing `graph` if given, keeping its recent files in `recent_list` (none: not kept).
    pub fn new(
        cc: &eframe::CreationContext<'_>,
        gpu: Arc<GpuContext>,
        paths: LibraryPaths,
        graph: Option<&Path>,
        recent_list: Option<PathBuf>,
    ) -> EditorApp {
        let library = Arc::new(NodeLibrary::load(&paths));
        let display = cc
            .wgpu_render_state
            .as_ref()
            .map(|rs| Display::new(&rs.device));
        let (display, display_error) = match display {
            Some(Ok(d)) => (Some(Arc::new(Mutex::new(d))), None),
            Some(Err(e)) => (None, Some(e)),
            None => (None, None),
        };
        let folders: Vec<PathBuf> = paths
            .node_dirs
            .iter()
            .chain(&paths.shader_roots)
            .cloned()
            .collect();
        let ctx = cc.egui_ctx.clone();
        let (watch, watch_problems) =
            crate::watch::LibraryWatch::start(&folders, move || ctx.request_repaint());
        let ctx = cc.egui_ctx.clone();
        let evaluator = Evaluator::start(
            gpu.clone(),
            library.clone(),
            display.clone().zip(cc.wgpu_render_state.clone()),
            move || ctx.request_repaint(),
        );
        let mut app = EditorApp {
            gpu,
            watch,
            last_reload: f64::NEG_INFINITY,
            pending_reload: false,
            catalogs: Catalogs::of(&library, &Document::new(Graph::new(), None)),
            paths,
            library,
            evaluator,
            doc: Document::new(Graph::new(), None),
            view: GraphView::new(),
            display,
            shown_texture: None,
            port_sizes: BTreeMap::new(),
            reload_inputs: false,
            probe_asked: None,
            waiting_dabs: Vec::new(),
            last_dab: None,
            selected: None,
            preview: None,
            preview_view: PreviewView::default(),
            status: BTreeMap::new(),
            last_ran: Vec::new(),
            last_timing: None,
            evaluations: 0,
            synced: None,
            needs_eval: true,
            log: Vec::new(),
            refusal: None,
            dialog: egui_file_dialog::FileDialog::new()
                .add_file_filter_extensions("Graphs", vec!["ron"])
                .add_file_filter_extensions(
                    "Images",
                    vec!["png", "jpg", "jpeg", "tif", "tiff", "exr"],
                ),
            dialog_purpose: None,
            pending: None,
            recent: load_recent(recent_list.as_deref()),
            recent_list,
            brush: Brush::default(),
            library_filter: String::new(),
            clipboard: None,
            port_values: None,
            port_range: None,
            title: String::new(),
            quit_confirmed: false,
            after_save: None,
            frames_open: false,
            library_focus: None,
            painted_before: Vec::new(),
            preview_image_rect: None,
            show_timings: true,
            proxy: Some(ProxyPolicy::default()),
            proxy_shown: None,
            proxies_shown: 0,
            input_order: InputOrder::default(),
            timing: FrameClock::default(),
            node_search: None,
            code: None,
            new_kind_name: None,
            thumbnails: Default::default(),
            gpu_memory: None,
        };
        if let Some(e) = display_error {
            app.log(LogLevel::Error, e);
        }
        for problem in watch_problems {
            app.log(LogLevel::Warning, problem);
        }
        for e in app.library.errors().to_vec() {
            app.log(LogLevel::Warning, format!("node library: {e}"));
        }
        if let Some(path) = graph {
            match warpgraph_runtime::standard_graph_named(path).filter(|_| !path.is_file()) {
                Some((name, _)) => app.open_standard(&name),
                None => app.open(path),
            }
        }
        app
    }

    /// The recent files, newest first.
    pub fn recent_files(&self) -> &[PathBuf] {
        &self.recent
    }

    /// The node library the editor shows and evaluates with.
    /// The kinds of the graph being edited (the library's and the document's groups).
    pub fn catalog(&self) -> &Catalog {
        &self.catalogs.current
    }

    fn refresh_catalogs(&mut self) {
        let key = (self.doc.identity(), self.doc.revision());
        if self.catalogs.key != key || !Arc::ptr_eq(&self.catalogs.library, &self.library) {
            self.catalogs = Catalogs::of(&self.library, &self.doc);
        }
    }

    /// Collapses the selected nodes into a group node (one undo step).
    pub fn group_selection(&mut self, ids: Vec<String>) {
        let catalog = self.catalog().clone();
        match self.doc.edit(|g| group::collapse(g, &catalog, &ids)) {
            Ok(node) => {
                self.refresh_catalogs();
                self.selected = Some(node.clone());
                // A preview of a port now inside follows it to the group's output.
                let prefix = self.scope_prefix();
                let kind = self.doc.graph.node(&node).map(|n| n.kind.clone());
                if let (Some(port), Some(kind)) = (self.preview.clone(), kind)
                    && let Some(local) = port.node.strip_prefix(&prefix)
                    && let Some(output) = self.doc.graph.groups.get(&kind).and_then(|def| {
                        def.outputs
                            .iter()
                            .find(|o| o.port == PortRef::new(local, &port.port))
                    })
                {
                    let name = output.name.clone();
                    self.set_preview(Some(PortRef::new(&node, name)));
                }
                self.log(
                    LogLevel::Info,
                    format!("grouped {} nodes into `{node}`", ids.len()),
                );
                self.after_structural_change();
            }
            Err(e) => self.log(LogLevel::Error, e.to_string()),
        }
    }

    /// Puts the selected group node's nodes back in its place (one undo step).
    pub fn ungroup_selected(&mut self) {
        let Some(node) = self.selected.clone() else {
            return self.log(LogLevel::Warning, "select a group node to ungroup");
        };
        let catalog = self.catalog().clone();
        // A preview of the group's output follows it to the port inside.
        let prefix = self.scope_prefix();
        let inner = self.preview.as_ref().and_then(|port| {
            let local = port.node.strip_prefix(&prefix)?;
            if local != node {
                return None;
            }
            let kind = &self.doc.graph.node(&node)?.kind;
            let def = self.doc.graph.groups.get(kind)?;
            def.output(&port.port).map(|o| o.port.clone())
        });
        match self.doc.edit(|g| group::ungroup(g, &catalog, &node)) {
            Ok(ids) => {
                self.refresh_catalogs();
                self.selected = None;
                if let Some(inner) = inner
                    && ids.contains(&inner.node)
                {
                    self.set_preview(Some(inner));
                }
                self.log(
                    LogLevel::Info,
                    format!("ungrouped `{node}` into {}", ids.join(", ")),
                );
                self.after_structural_change();
            }
            Err(e) => self.log(LogLevel::Error, e.to_string()),
        }
    }

    /// Opens the selected group node to edit the graph inside.
    pub fn enter_group(&mut self) {
        let Some(node) = self.selected.clone() else {
            return self.log(LogLevel::Warning, "select a group node to open");
        };
        if self.doc.enter(&node) {
            self.refresh_catalogs();
            self.selected = None;
            self.view.request_fit();
        } else {
            let why = match self.catalog().get(
                &self
                    .doc
                    .graph
                    .node(&node)
                    .map(|n| n.kind.clone())
                    .unwrap_or_default(),
            ) {
                Some(kind) if kind.group.is_some() => format!(
                    "`{node}` is a group of the library: open {} to edit it",
                    kind.origin.display()
                ),
                _ => format!("`{node}` is not a group"),
            };
            self.log(LogLevel::Warning, why);
        }
    }

    /// Back to the graph around the group being edited.
    pub fn leave_group(&mut self) {
        let left = self.doc.scope().last().map(|(_, node)| node.to_string());
        if self.doc.leave() {
            self.refresh_catalogs();
            self.selected = left;
            self.view.request_fit();
        }
    }

    /// Saves the selected group node's group as a kind of the user's node folder, so that
    /// every graph can use it; the library reloads with it.
    pub fn save_group_as_kind(&mut self) {
        let Some(node) = self.selected.clone() else {
            return self.log(
                LogLevel::Warning,
                "select a group node to save as a node kind",
            );
        };
        let Some(kind) = self.doc.graph.node(&node).map(|n| n.kind.clone()) else {
            return;
        };
        let Some(mut graph) = self.doc.graph.groups.get(&kind).cloned() else {
            return self.log(
                LogLevel::Warning,
                format!("`{node}` is not a group of this graph"),
            );
        };
        // The groups it uses from the graphs around it go with it.
        let around = self.doc.root();
        for used in group_kinds_used(&graph, &self.doc.graph, &around) {
            graph.groups.entry(used.0).or_insert(used.1);
        }
        let Some(folder) = warpgraph_runtime::library::user_node_dir() else {
            return self.log(
                LogLevel::Error,
                "there is no user data folder to save node kinds in",
            );
        };
        let path = folder.join(format!(
            "{kind}{}",
            warpgraph_graph::catalog::GROUP_FILE_SUFFIX
        ));
        if path.exists() {
            return self.log(
                LogLevel::Error,
                format!("{} exists: rename the group first", path.display()),
            );
        }
        // Input paths are rewritten for the folder the file goes to.
        let catalog = self.catalog().clone();
        edit::rebase_input_paths(&mut graph, &catalog, &self.doc.base_dir(), &folder);
        let saved = warpgraph_files::paths::creatable_folder(&folder)
            .map_err(|e| e.to_string())
            .and_then(|()| std::fs::create_dir_all(&folder).map_err(|e| e.to_string()))
            .and_then(|()| graph.save(&path).map_err(|e| e.to_string()));
        match saved {
            Ok(()) => {
                if !self.paths.node_dirs.contains(&folder) {
                    self.paths.add_node_dir(folder);
                }
                self.log(
                    LogLevel::Info,
                    format!(
                        "saved the group `{kind}` as a node kind: {}",
                        path.display()
                    ),
                );
                self.check_library(f64::INFINITY, true);
            }
            Err(e) => self.log(LogLevel::Error, format!("{}: {e}", path.display())),
        }
    }

    pub fn library(&self) -> &Arc<NodeLibrary> {
        &self.library
    }

    /// Whether an evaluation or a read is still on its way.
    pub fn is_evaluating(&self) -> bool {
        self.evaluator.is_busy()
    }

    /// How far the running evaluation is.
    pub fn running(&self) -> Option<Running> {
        self.evaluator.running()
    }

    pub fn preview_port(&self) -> Option<&PortRef> {
        self.preview.as_ref()
    }

    /// Where the previewed image is on screen (its visible part), as last drawn.
    pub fn preview_image_rect(&self) -> Option<egui::Rect> {
        self.preview_image_rect
    }

    /// The map painted for an image-input node, if any.
    pub fn painted_map(&self, node: &str) -> Option<&ImageData> {
        self.doc.maps().get(node).map(|m| &**m)
    }

    /// Where a frame's label is on screen, as last drawn.
    pub fn frame_label_position(&self, frame: usize) -> Option<Pos2> {
        self.view.frame_label_position(&self.doc.graph, frame)
    }

    /// Fits the whole graph in view, below the readable zoom if need be (Shift+Home).
    pub fn fit_whole_graph(&mut self) {
        self.view.request_fit_all();
    }

    /// Lays the graph out left to right at the next frame (Edit > Arrange).
    pub fn arrange(&mut self) {
        self.view.request_arrange();
    }

    /// Where a graph-space point is on screen, as last drawn.
    pub fn graph_to_screen(&self, p: Pos2) -> Pos2 {
        self.view.to_screen(p)
    }

    /// The graph view's zoom, as last drawn.
    pub fn graph_zoom(&self) -> f32 {
        self.view.zoom()
    }

    /// The nodes' rects as last drawn, in graph space.
    pub fn node_rects(&self) -> &std::collections::HashMap<String, egui::Rect> {
        self.view.node_rects()
    }

    /// Where a port's pin is on screen (`input` picks the input side), as last drawn.
    pub fn pin_position(&self, port: &PortRef, input: bool) -> Option<Pos2> {
        self.view.pin_position(port, input)
    }

    pub fn status_of(&self, node: &str) -> Option<&NodeStatus> {
        self.status.get(node)
    }

    /// The texture the preview shows (after any view node).
    /// The preview picture as converted for the screen (width, height, sRGB RGBA8 rows),
    /// read back from the GPU.
    pub fn displayed_pixels(&self) -> Option<(u32, u32, Vec<u8>)> {
        let display = self
            .display
            .as_ref()?
            .lock()
            .unwrap_or_else(|p| p.into_inner());
        let (w, h) = display.size();
        Some((w, h, display.read_pixels(&self.gpu)?))
    }

    pub fn shown_texture_id(&self) -> Option<u64> {
        self.shown_texture
    }

    fn log(&mut self, level: LogLevel, text: impl Into<String>) {
        let text = text.into();
        match level {
            LogLevel::Error => tracing::error!("{text}"),
            LogLevel::Warning => tracing::warn!("{text}"),
            LogLevel::Info => tracing::info!("{text}"),
        }
        self.log.push(LogLine { level, text });
        if self.log.len() > 500 {
            self.log.remove(0);
        }
    }

    /// Opens a graph file; problems go to the log, never a panic.
    pub fn open(&mut self, path: &Path) {
        match Document::open(path) {
            Ok(doc) => {
                self.show(doc, &path.display().to_string());
                self.remember(path);
                self.log(LogLevel::Info, format!("opened {}", path.display()));
            }
            Err(e) => self.log(LogLevel::Error, e.to_string()),
        }
    }

    /// Opens an untitled copy of the standard graph `name`, on its sample files: saving
    /// asks where, and the shipped file is never written.
    pub fn open_standard(&mut self, name: &str) {
        let mut graph = match warpgraph_runtime::standard_graph_copy(name, &self.library) {
            Ok(g) => g,
            Err(e) => return self.log(LogLevel::Error, e),
        };
        for (input, e) in edit::bind_examples(&mut graph, self.catalog()) {
            self.log(LogLevel::Warning, format!("{name}: input `{input}`: {e}"));
        }
        self.show(Document::new(graph, None), name);
        self.log(
            LogLevel::Info,
            format!("opened an untitled copy of the standard graph `{name}`"),
        );
    }

    /// Makes `doc` the document shown; `name` is how warnings name it.
    fn show(&mut self, doc: Document, name: &str) {
        for d in validate(&doc.graph, self.catalog()) {
            self.log(LogLevel::Warning, format!("{name}: {d}"));
        }
        self.doc = doc;
        self.refresh_catalogs();
        self.selected = None;
        self.preview = self.doc.graph.outputs.first().map(|o| o.port.clone());
        self.preview_view = PreviewView::default();
        self.status.clear();
        self.needs_eval = true;
        self.view.request_fit();
    }

    fn remember(&mut self, path: &Path) {
        let path = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
        self.recent.retain(|p| p != &path);
        self.recent.insert(0, path);
        self.recent.truncate(10);
        if let Some(file) = &self.recent_list {
            let text: String = self
                .recent
                .iter()
                .map(|p| format!("{}\n", p.display()))
                .collect();
            if let Some(dir) = file.parent() {
                let _ = std::fs::create_dir_all(dir);
            }
            // Losing the recent list is no reason to bother the user.
            let _ = warpgraph_files::write_atomic(file, text.as_bytes());
        }
    }

    /// Saves to the document's file, or asks for one.
    pub fn save(&mut self) {
        match self.doc.path.clone() {
            Some(path) => self.save_as(&path),
            None => self.open_dialog(DialogPurpose::SaveAs),
        }
    }

    /// Saves to `path`; input paths written relative to the graph's folder are rewritten to
    /// name the same files from the new one.
    pub fn save_as(&mut self, path: &Path) {
        let catalog = self.catalogs.root.clone();
        match self.doc.save_as(path, &catalog) {
            Ok(rebased) => {
                self.remember(path);
                self.log(LogLevel::Info, format!("saved {}", path.display()));
                if !rebased.is_empty() {
                    self.log(
                        LogLevel::Info,
                        format!(
                            "input paths rewritten for the new folder: {}",
                            rebased.join(", ")
                        ),
                    );
                }
            }
            Err(e) => self.log(LogLevel::Error, e.to_string()),
        }
    }

    pub fn undo(&mut self) {
        if self.doc.undo() {
            self.after_structural_change();
        }
    }

    pub fn redo(&mut self) {
        if self.doc.redo() {
            self.after_structural_change();
        }
    }

    fn after_structural_change(&mut self) {
        if let Some(id) = &self.selected
            && self.doc.graph.node(id).is_none()
        {
            self.selected = None;
        }
        if let Some(port) = &self.preview
            && self.port_type(port).is_none()
        {
            self.preview = None;
        }
    }

    /// Sets a node's parameter as the UI does (one undo step per drag).
    pub fn set_param(&mut self, target: &ParamRef, value: warpgraph_graph::ParamValue) {
        let catalog = self.catalog().clone();
        let key = target.to_string();
        let result = self
            .doc
            .edit_coalesced(&key, |g| edit::set_param(g, &catalog, target, value));
        if let Err(e) = result {
            self.log(LogLevel::Error, e.to_string());
        }
    }

    /// The node the inspector shows.
    pub fn selected_node(&self) -> Option<&str> {
        self.selected.as_deref()
    }

    pub fn select(&mut self, node: Option<&str>) {
        self.selected = node.map(str::to_string);
    }

    /// The flattened-id prefix of the nodes of the graph being edited: empty at the file's
    /// level, `group_node/` inside a group.
    fn scope_prefix(&self) -> String {
        self.doc
            .scope()
            .map(|(_, node)| format!("{node}{}", group::SEPARATOR))
            .collect()
    }

    /// The statuses of the nodes of the graph being edited: a group node's gathers those of
    /// the nodes inside it (ran if one ran, their GPU time summed, their errors).
    fn scoped_status(&self) -> BTreeMap<String, NodeStatus> {
        let prefix = self.scope_prefix();
        let mut scoped: BTreeMap<String, NodeStatus> = BTreeMap::new();
        for (id, status) in &self.status {
            let Some(local) = id.strip_prefix(&prefix) else {
                continue;
            };
            let (node, inside) = match local.split_once(group::SEPARATOR) {
                Some((node, rest)) => (node, Some(rest)),
                None => (local, None),
            };
            let s = scoped.entry(node.to_string()).or_default();
            s.ran |= status.ran;
            if status.ran {
                s.gpu_ms = match (s.gpu_ms, status.gpu_ms) {
                    (Some(a), Some(b)) => Some(a + b),
                    (a, b) => a.or(b),
                };
            }
            s.errors.extend(status.errors.iter().map(|e| match inside {
                Some(rest) => format!("inside, `{rest}`: {e}"),
                None => e.clone(),
            }));
        }
        scoped
    }

    /// Shows or hides the thumbnail of node `node` of the graph being edited.
    pub fn set_thumbnail(&mut self, node: &str, on: bool) {
        let flat = format!("{}{node}", self.scope_prefix());
        let changed = if on {
            self.thumbnails.insert(flat)
        } else {
            self.thumbnails.remove(&flat)
        };
        self.needs_eval |= changed;
    }

    /// Whether node `node` of the graph being edited shows a thumbnail.
    pub fn has_thumbnail(&self, node: &str) -> bool {
        self.thumbnails
            .contains(&format!("{}{node}", self.scope_prefix()))
    }

    /// The thumbnail of node `node` of the graph being edited, as converted (width, height,
    /// sRGB RGBA8 rows), read back from the GPU.
    pub fn thumbnail_pixels(&self, node: &str) -> Option<(u32, u32, Vec<u8>)> {
        let flat = format!("{}{node}", self.scope_prefix());
        let thumbnails = self
            .evaluator
            .thumbnails()
            .lock()
            .unwrap_or_else(|p| p.into_inner());
        let display = thumbnails.get(&flat)?;
        let (w, h) = display.size();
        Some((w, h, display.read_pixels(&self.gpu)?))
    }

    /// The thumbnails of the nodes of the graph being edited, by their ids there.
    fn scoped_thumbnails(&self) -> std::collections::HashMap<String, crate::graph_view::Thumbnail> {
        let prefix = self.scope_prefix();
        let thumbnails = self
            .evaluator
            .thumbnails()
            .lock()
            .unwrap_or_else(|p| p.into_inner());
        thumbnails
            .iter()
            .filter(|(id, _)| self.thumbnails.contains(*id))
            .filter_map(|(id, display)| {
                let local = id.strip_prefix(&prefix)?;
                if local.contains(group::SEPARATOR) {
                    return None;
                }
                let (w, h) = display.size();
                Some((
                    local.to_string(),
                    (display.texture_id()?, egui::vec2(w as f32, h as f32)),
                ))
            })
            .collect()
    }

    /// The status drawn on node `node` of the graph being edited.
    pub fn shown_status(&self, node: &str) -> Option<NodeStatus> {
        self.scoped_status().remove(node)
    }

    /// Shows `port` of the graph being edited (inside an open group, under its flattened id).
    pub fn set_preview(&mut self, port: Option<PortRef>) {
        let prefix = self.scope_prefix();
        self.preview = port.map(|p| PortRef::new(format!("{prefix}{}", p.node), p.port));
        self.needs_eval = true;
    }

    fn open_dialog(&mut self, purpose: DialogPurpose) {
        // Beside the graph, under its name, showing the files the purpose wants.
        let config = self.dialog.config_mut();
        config.opening_mode = egui_file_dialog::OpeningMode::AlwaysInitialDir;
        config.initial_directory = warpgraph_files::paths::absolute(&self.doc.base_dir());
        let (filter, name) = match &purpose {
            DialogPurpose::Open => ("Graphs", String::new()),
            DialogPurpose::SaveAs => (
                "Graphs",
                self.doc
                    .path
                    .as_deref()
                    .and_then(Path::file_name)
                    .map_or("untitled.ron".to_string(), |n| {
                        n.to_string_lossy().into_owned()
                    }),
            ),
            DialogPurpose::BindInput(_) => ("Images", String::new()),
            DialogPurpose::ExportPreview => (
                "Images",
                self.preview
                    .as_ref()
                    .map_or("preview.png".to_string(), |p| {
                        format!("{}_{}.png", p.node, p.port)
                    }),
            ),
            DialogPurpose::ExportMap(node) => ("Images", format!("{node}.png")),
        };
        config.default_file_filter = Some(filter.to_string());
        config.default_file_name = name;
        match purpose {
            DialogPurpose::SaveAs | DialogPurpose::ExportPreview | DialogPurpose::ExportMap(_) => {
                self.dialog.save_file()
            }
            _ => self.dialog.pick_file(),
        }
        self.dialog_purpose = Some(purpose);
    }

    /// The port whose texture the preview shows: the previewed port itself for colour, or
    /// the view node that pictures it.
    fn shown_port(&self) -> Option<PortRef> {
        let port = self.preview.as_ref()?;
        Some(shown_by(port, self.port_type(port)?, PREVIEW_NODE))
    }

    /// The kind of a node of the file's graph, named by its flattened id (`group_node/node`
    /// for one inside a group).
    fn flat_kind(&self, flat: &str) -> Option<Arc<warpgraph_graph::NodeKind>> {
        let root = self.doc.root();
        let path: Vec<&str> = flat.split(group::SEPARATOR).collect();
        let (last, groups) = path.split_last()?;
        // Called every frame (probe, colour bar): a node of the file's graph needs no walk.
        if groups.is_empty() {
            return self.catalogs.root.get(&root.node(last)?.kind).cloned();
        }
        let mut graph: &Graph = &root;
        let mut catalog = (*self.catalogs.root).clone();
        for id in groups {
            let kind = graph.node(id)?.kind.clone();
            graph = graph.groups.get(&kind)?;
            catalog = group::scope(&catalog, graph).catalog.into_owned();
        }
        catalog.get(&graph.node(last)?.kind).cloned()
    }

    /// The type of an output port of the file's graph (the preview's ports are its own, also
    /// while a group is open).
    fn port_type(&self, port: &PortRef) -> Option<PortType> {
        Some(self.flat_kind(&port.node)?.output(&port.port)?.ty)
    }

    /// The thumbnails to make: each node's first output, and the colour port picturing it.
    fn thumbnail_ports(&self) -> Vec<(String, PortRef, PortRef)> {
        self.thumbnails
            .iter()
            .enumerate()
            .filter_map(|(i, node)| {
                let output = self.flat_kind(node)?.outputs.first()?.clone();
                let port = PortRef::new(node, &output.name);
                let shown = shown_by(&port, output.ty, &format!("{THUMBNAIL_NODE}{i}"));
                Some((node.clone(), port, shown))
            })
            .collect()
    }

    /// The document's graph, with the groups being edited, plus the view nodes that picture
    /// the preview and the thumbnails.
    fn engine_graph(&self) -> Graph {
        let mut g = self.doc.root().into_owned();
        if let Some(port) = &self.preview
            && let Some(ty) = self.port_type(port)
        {
            let mut params = BTreeMap::new();
            if let Some((low, high)) = self.preview_view.map_range {
                params.insert("auto_range".to_string(), Literal::Bool(false));
                params.insert("low".to_string(), Literal::Float(f64::from(low)));
                params.insert("high".to_string(), Literal::Float(f64::from(high)));
            }
            // The distorted grid is drawn over the input image (at the file's level).
            let background = (ty == PortType::Warp && !port.node.contains(group::SEPARATOR))
                .then(|| self.input_image_port())
                .flatten();
            self.add_view(&mut g, port, ty, PREVIEW_NODE, params, background);
        }
        for (i, (_, port, _)) in self.thumbnail_ports().into_iter().enumerate() {
            if let Some(ty) = self.port_type(&port) {
                let id = format!("{THUMBNAIL_NODE}{i}");
                self.add_view(&mut g, &port, ty, &id, BTreeMap::new(), None);
            }
        }
        g
    }

    /// Adds a view node `id` picturing `port` (a flattened id: the node goes inside the group
    /// that holds the port's node) when its type is not a colour.
    fn add_view(
        &self,
        g: &mut Graph,
        port: &PortRef,
        ty: PortType,
        id: &str,
        params: BTreeMap<String, Literal>,
        background: Option<PortRef>,
    ) {
        let Some((view_kind, input)) = view_of(ty) else {
            return;
        };
        if self.catalog().get(view_kind).is_none() {
            return;
        }
        let scalar_params = if view_kind == "scalar_view" {
            params
        } else {
            BTreeMap::new()
        };
        let (host, local) = match port.node.rsplit_once(group::SEPARATOR) {
            Some(_) => match group_graph_of(g, &port.node) {
                Some(found) => found,
                None => return,
            },
            None => (g, port.node.clone()),
        };
        host.nodes.push(Node {
            id: id.into(),
            kind: view_kind.into(),
            position: (0.0, 0.0),
            params: scalar_params,
        });
        host.edges.push(Edge {
            from: PortRef::new(local, &port.port),
            to: PortRef::new(id, input),
        });
        if let Some(image) = background {
            host.edges.push(Edge {
                from: image,
                to: PortRef::new(id, "background"),
            });
        }
    }

    /// The port a painted map's node outputs (its first), in the file's graph.
    fn painted_output(&self, node: &str) -> Option<PortRef> {
        let root = self.doc.root();
        let n = root.node(node)?;
        // An input with neither a painted map nor a file gives nothing to lay over.
        let has_file = matches!(n.params.get("path"), Some(Literal::Str(p)) if !p.is_empty());
        if !has_file && !self.doc.maps().contains_key(node) {
            return None;
        }
        let kind = self.catalogs.root.get(&n.kind)?;
        let out = kind.outputs.first()?;
        matches!(out.ty, PortType::Mask | PortType::Scalar).then(|| PortRef::new(node, &out.name))
    }

    /// The colour output of the graph's first image input, for before/after and backgrounds.
    fn input_image_port(&self) -> Option<PortRef> {
        let root = self.doc.root();
        root.inputs.iter().find_map(|input| {
            let node = root.node(&input.node)?;
            let kind = self.catalogs.root.get(&node.kind)?;
            let out = kind.outputs.first()?;
            (out.ty == PortType::Color).then(|| PortRef::new(&node.id, &out.name))
        })
    }

    /// Hands the evaluation thread what the preview needs, when the document or the preview
    /// changed; never waits for it.
    pub fn evaluate(&mut self) {
        let key = (self.doc.revision(), self.preview.clone());
        if self.synced.as_ref() == Some(&key) && !self.needs_eval {
            return;
        }
        self.synced = Some(key);
        self.needs_eval = false;
        // Painted maps feed their nodes; undoing a whole map gives the node its file back.
        // Handing over an unchanged map re-runs nothing.
        let mut maps = Vec::new();
        let root = self.doc.root();
        for node in &root.nodes {
            let map = self.doc.maps().get(&node.id).cloned();
            if map.is_some() || self.painted_before.contains(&node.id) {
                maps.push((node.id.clone(), map));
            }
        }
        self.painted_before = self.doc.maps().keys().cloned().collect();
        let before = self
            .preview_view
            .split
            .and_then(|_| self.input_image_port());
        // While a map is painted, it is laid over the picture (unless the picture is it).
        let overlay = self
            .brush
            .target
            .as_deref()
            .filter(|_| self.preview_view.show_mask)
            .and_then(|node| self.painted_output(node))
            .filter(|port| self.preview.as_ref() != Some(port));
        let show = self.shown_port().map(|shown| Show {
            shown,
            before: before.clone(),
            split: self.preview_view.split.unwrap_or(0.0),
            overlay: overlay.clone(),
            inspect: self.preview_view.inspect,
        });
        let mut ports: Vec<PortRef> = show.iter().map(|s| s.shown.clone()).collect();
        ports.extend(before);
        ports.extend(overlay);
        // With nothing to preview, bring the graph outputs up to date.
        if ports.is_empty() {
            ports = root.outputs.iter().map(|o| o.port.clone()).collect();
        }
        // The image input's size is what a brush paints at.
        if let Some(image) = self.input_image_port()
            && !ports.contains(&image)
        {
            ports.push(image);
        }
        self.thumbnails.retain(|id| {
            let top = id.split(group::SEPARATOR).next().unwrap_or(id);
            root.node(top).is_some()
        });
        // Statuses are keyed by the ids the engine reports: inside groups, `group/node`.
        self.status.retain(|id, _| {
            let top = id.split(group::SEPARATOR).next().unwrap_or(id);
            root.node(top).is_some()
        });
        for s in self.status.values_mut() {
            s.errors.clear();
        }
        self.library_errors_to_status();
        if ports.is_empty() {
            return;
        }
        let thumbnails: Vec<(String, PortRef)> = self
            .thumbnail_ports()
            .into_iter()
            .map(|(node, _, shown)| (node, shown))
            .collect();
        ports.extend(thumbnails.iter().map(|(_, shown)| shown.clone()));
        let job = self.evaluator.submit(Job {
            thumbnails,
            graph: self.engine_graph(),
            base_dir: self.doc.base_dir(),
            library: self.library.clone(),
            maps,
            reload_inputs: std::mem::take(&mut self.reload_inputs),
            ports,
            show,
            proxy: self.proxy,
        });
        self.timing.submitted(job);
    }

    /// Takes in what the evaluation thread finished: the preview, node states, read values.
    fn receive(&mut self) {
        for outcome in self.evaluator.outcomes() {
            match outcome {
                Outcome::Proxy {
                    job,
                    factor,
                    wall_ms,
                } => {
                    if job == self.evaluator.last_job() {
                        let edit_to_proxy_ms = self.timing.since_submitted(job).unwrap_or(wall_ms);
                        tracing::info!(
                            job,
                            factor,
                            edit_to_proxy_ms = %format!("{edit_to_proxy_ms:.0}"),
                            "proxy shown"
                        );
                        self.proxy_shown = Some(factor);
                        self.proxies_shown += 1;
                    }
                }
                Outcome::Evaluated {
                    job,
                    ran,
                    wall_ms,
                    shown_texture,
                    sizes,
                    memory,
                } => {
                    self.gpu_memory = Some(memory);
                    self.proxy_shown = None;
                    self.timing.finished(job);
                    self.port_sizes = sizes;
                    self.shown_texture = shown_texture;
                    // Node headers show the last evaluation that ran something.
                    if !ran.is_empty() {
                        self.evaluations += 1;
                        self.last_ran = ran.iter().map(|r| r.id.clone()).collect();
                        let gpu: Option<f64> = ran.iter().map(|r| r.gpu_ms).sum();
                        self.last_timing = Some((wall_ms, gpu));
                        for s in self.status.values_mut() {
                            s.ran = false;
                            s.gpu_ms = None;
                        }
                    }
                    for run in &ran {
                        let s = self.status.entry(run.id.clone()).or_default();
                        s.ran = true;
                        s.gpu_ms = run.gpu_ms;
                    }
                }
                Outcome::Failed { job, error } => {
                    // A newer job superseded this one: nothing to say.
                    if job < self.evaluator.last_job() {
                        continue;
                    }
                    self.timing.finished(job);
                    self.evaluation_failed(error);
                }
                Outcome::Read {
                    port,
                    purpose,
                    result,
                } => self.values_read(port, purpose, result),
            }
        }
    }

    fn evaluation_failed(&mut self, error: EngineError) {
        match error {
            EngineError::Invalid(diagnostics) => {
                for d in diagnostics {
                    if let Some(node) = d.problem.node() {
                        self.status
                            .entry(node.to_string())
                            .or_default()
                            .errors
                            .push(d.problem.to_string());
                    } else {
                        self.log(LogLevel::Error, d.to_string());
                    }
                }
            }
            EngineError::Cancelled { .. } => {
                self.log(LogLevel::Info, error.to_string());
            }
            e => {
                let message = e.to_string();
                let node = match &e {
                    EngineError::UnboundInput { node, .. }
                    | EngineError::Image { node, .. }
                    | EngineError::Size { node, .. }
                    | EngineError::Pipeline { node, .. }
                    | EngineError::WouldOverwriteInput { node, .. } => Some(node.clone()),
                    _ => None,
                };
                if let Some(node) = node {
                    self.status
                        .entry(node)
                        .or_default()
                        .errors
                        .push(message.clone());
                }
                self.log(LogLevel::Error, message);
            }
        }
    }

    /// Stops the running evaluation (Esc); the preview keeps its last picture.
    pub fn cancel_evaluation(&mut self) {
        if self.evaluator.is_busy() {
            self.evaluator.cancel();
        }
    }

    fn library_errors_to_status(&mut self) {
        let prefix = self.scope_prefix();
        for node in &self.doc.graph.nodes {
            let errors = self.library.errors_for(&node.kind);
            if !errors.is_empty() {
                let s = self
                    .status
                    .entry(format!("{prefix}{}", node.id))
                    .or_default();
                s.errors.extend(errors.iter().map(|e| e.to_string()));
            }
        }
    }

    /// Reloads the node library when one of its files changed; kinds that now fail keep
    /// their last good version and show the error on their nodes.
    pub fn check_library(&mut self, now: f64, force: bool) {
        if !force {
            // An editor's save is several events: the first reloads, the rest within a
            // tenth of a second wait for the next frame after it.
            if now - self.last_reload < 0.1 {
                self.pending_reload |= self.watch.take_changed();
                return;
            }
            if !(std::mem::take(&mut self.pending_reload) || self.watch.take_changed()) {
                return;
            }
        }
        self.last_reload = now;
        let reloaded = NodeLibrary::load(&self.paths).keep_last_good(&self.library);
        for e in reloaded.errors() {
            self.log(LogLevel::Error, format!("reload: {e}"));
        }
        self.library = Arc::new(reloaded);
        self.needs_eval = true;
        self.log(LogLevel::Info, "node library reloaded");
    }

    fn handle_dropped_files(&mut self, ctx: &egui::Context) {
        let dropped: Vec<PathBuf> = ctx.input(|i| {
            i.raw
                .dropped_files
                .iter()
                .map(|f| f.path().to_path_buf())
                .collect()
        });
        for path in dropped {
            if path.extension().is_some_and(|e| e == "ron") {
                self.request(Pending::Open(Some(path)));
                continue;
            }
            let name = path
                .file_stem()
                .map(|s| s.to_string_lossy().to_lowercase())
                .unwrap_or_default();
            // A file named like a graph input binds to it; otherwise to the first input.
            let input = self
                .doc
                .graph
                .inputs
                .iter()
                .find(|i| name.contains(&i.name))
                .or_else(|| self.doc.graph.inputs.first())
                .map(|i| i.name.clone());
            match input {
                Some(input) => self.bind_input(&input, &path),
                None => self.log(
                    LogLevel::Warning,
                    "this graph has no input to bind the dropped file to",
                ),
            }
        }
    }

    /// Binds a graph input to a file (one undo step).
    pub fn bind_input(&mut self, input: &str, path: &Path) {
        let catalog = self.catalog().clone();
        let text = path.to_string_lossy().into_owned();
        let node = self.doc.graph.input(input).map(|i| i.node.clone());
        match self.doc.edit_with_maps(|g, maps| {
            if let Some(node) = &node {
                maps.remove(node);
            }
            edit::bind_input(g, &catalog, input, &text)
        }) {
            Ok(()) => self.log(
                LogLevel::Info,
                format!("input `{input}` = {}", path.display()),
            ),
            Err(e) => self.log(LogLevel::Error, e.to_string()),
        }
        self.reload_inputs = true;
        self.needs_eval = true;
    }

    /// Runs `pending` now, or asks first when there are unsaved changes.
    fn request(&mut self, pending: Pending) {
        if self.doc.is_modified() {
            self.pending = Some(pending);
        } else {
            self.carry_out(pending);
        }
    }

    fn carry_out(&mut self, pending: Pending) {
        match pending {
            Pending::Open(Some(path)) => self.open(&path),
            Pending::Open(None) => self.open_dialog(DialogPurpose::Open),
            Pending::New => {
                self.doc = Document::new(Graph::new(), None);
                self.preview = None;
                self.selected = None;
            }
            Pending::NewFrom(name) => self.open_standard(&name),
            Pending::Quit => self.quit_confirmed = true,
        }
    }

    fn dialogs(&mut self, ctx: &egui::Context) {
        self.dialog.update(ctx);
        if let Some(path) = self.dialog.take_picked() {
            match self.dialog_purpose.take() {
                Some(DialogPurpose::Open) => self.open(&path),
                Some(DialogPurpose::SaveAs) => {
                    self.save_as(&path);
                    // "Save" in the unsaved-changes prompt of an untitled graph ends here.
                    if let Some(pending) = self.after_save.take()
                        && self.doc.path.as_deref() == Some(path.as_path())
                    {
                        self.carry_out(pending);
                    }
                }
                Some(DialogPurpose::BindInput(input)) => self.bind_input(&input, &path),
                Some(DialogPurpose::ExportPreview) => self.export_preview(&path),
                Some(DialogPurpose::ExportMap(node)) => self.export_map(&node, &path),
                None => {}
            }
        }
        if matches!(
            self.dialog.state(),
            egui_file_dialog::DialogState::Cancelled
        ) {
            self.dialog_purpose = None;
            self.after_save = None;
        }
        if let Some(pending) = self.pending.clone() {
            let mut decided = None;
            let unsaved_maps: Vec<String> = self
                .doc
                .maps()
                .keys()
                .filter(|n| self.doc.map_is_unsaved(n))
                .cloned()
                .collect();
            egui::Modal::new(egui::Id::new("unsaved")).show(ctx, |ui| {
                ui.label("The graph has unsaved changes.");
                if !unsaved_maps.is_empty() {
                    ui.label(format!(
                        "Painted maps not written to a file (File > Save painted): {}. \
                         Saving the graph does not write them.",
                        unsaved_maps.join(", ")
                    ));
                }
                ui.horizontal(|ui| {
                    if ui.button("Save").clicked() {
                        decided = Some(true);
                    }
                    if ui.button("Discard").clicked() {
                        decided = Some(false);
                    }
                    if ui.button("Cancel").clicked() {
                        self.pending = None;
                    }
                });
            });
            if let Some(save) = decided {
                self.pending = None;
                if !save {
                    self.carry_out(pending);
                } else if self.doc.path.is_some() {
                    self.save();
                    // Go on only if the graph was written; a failure is in the log.
                    if !self.doc.graph_is_modified() {
                        self.carry_out(pending);
                    }
                } else {
                    self.after_save = Some(pending);
                    self.open_dialog(DialogPurpose::SaveAs);
                }
            }
        }
    }

    /// One frame of the whole UI.
    pub fn frame(&mut self, ui: &mut Ui) {
        let ctx = ui.ctx().clone();
        let now = ctx.input(|i| i.time);
        self.timing.frame(self.evaluator.is_busy());
        self.receive();
        self.check_library(now, false);
        self.handle_dropped_files(&ctx);
        self.shortcuts(&ctx);
        if ctx.input(|i| i.viewport().close_requested())
            && !self.quit_confirmed
            && self.doc.is_modified()
        {
            ctx.send_viewport_cmd(egui::ViewportCommand::CancelClose);
            self.pending = Some(Pending::Quit);
        }
        if self.quit_confirmed {
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        }
        // A drag is one undo step, and so is typing into one field.
        if ctx.input(|i| !i.pointer.any_down())
            && ctx.memory(|m| m.focused().is_none())
            && !self.view.is_arranging()
        {
            self.doc.end_coalescing();
        }

        self.refresh_catalogs();
        egui::Panel::top("menu").show(ui, |ui| self.menu_bar(ui));
        egui::Panel::bottom("log")
            .resizable(true)
            .default_size(110.0)
            .show(ui, |ui| {
                let timing = match self.last_timing {
                    Some((wall, gpu)) if self.show_timings => {
                        let gpu = gpu.map_or(String::new(), |g| format!(", GPU {g:.1} ms"));
                        format!(" in {wall:.0} ms{gpu}")
                    }
                    _ => String::new(),
                };
                let gpu = match self.last_ran.len() {
                    0 => "nothing ran yet".to_string(),
                    n => format!(
                        "last evaluation ran {n} node(s){timing}: {}",
                        self.last_ran.join(", ")
                    ),
                };
                ui.horizontal(|ui| match self.evaluator.running() {
                    Some(running) => {
                        ui.add(egui::Spinner::new());
                        let fraction = running.done as f32 / running.total.max(1) as f32;
                        ui.add(
                            egui::ProgressBar::new(fraction)
                                .desired_width(160.0)
                                .text(format!("{} / {} nodes", running.done, running.total)),
                        );
                        ui.label(format!("running `{}` (Esc cancels)", running.current));
                        if let Some(factor) = self.proxy_shown {
                            ui.label(format!(
                                "| preview at 1/{:.0} resolution until this finishes",
                                1.0 / factor
                            ));
                        }
                    }
                    None => {
                        let memory = match self.gpu_memory {
                            Some(m) if self.show_timings => format!(
                                " | GPU memory {:.0} MB",
                                m.pool.allocated_bytes as f64 / 1e6
                            ),
                            _ => String::new(),
                        };
                        ui.label(format!("{} | {gpu}{memory}", self.gpu.chosen.name));
                    }
                });
                self.log_panel(ui);
            });
        egui::Panel::left("library")
            .resizable(true)
            .default_size(220.0)
            .show(ui, |ui| self.library_panel(ui));
        egui::Panel::right("inspector")
            .resizable(true)
            .default_size(460.0)
            .show(ui, |ui| {
                // The preview on top, the parameters below it.
                let height = (ui.available_height() * 0.55).max(160.0);
                ui.allocate_ui(egui::vec2(ui.available_width(), height), |ui| {
                    ui.set_min_height(height);
                    self.preview_panel(ui);
                });
                ui.separator();
                self.inspector_panel(ui);
            });
        let selected = self.selected.clone();
        if let Some((group, node)) = self.doc.scope().last() {
            let path: Vec<String> = self
                .doc
                .scope()
                .map(|(g, n)| format!("{n} ({g})"))
                .collect();
            let (group, node) = (group.to_string(), node.to_string());
            let mut leave = false;
            egui::Panel::top("group_path").show(ui, |ui| {
                ui.horizontal(|ui| {
                    leave = ui
                        .button("Leave group")
                        .on_hover_text("U: back to the graph around it")
                        .clicked();
                    ui.label(format!(
                        "Editing group `{group}` of node `{node}`: {}",
                        path.join(" > ")
                    ));
                });
            });
            if leave {
                self.leave_group();
            }
        }
        let status = self.scoped_status();
        self.view.set_thumbnails(self.scoped_thumbnails());
        let requests = egui::CentralPanel::default()
            .show(ui, |ui| {
                self.view.show(
                    ui,
                    &mut self.doc,
                    &self.catalogs.current,
                    &status,
                    self.show_timings,
                    selected.as_deref(),
                )
            })
            .inner;
        for request in requests {
            match request {
                ViewRequest::Preview(port) => self.set_preview(Some(port)),
                ViewRequest::Select(id) => self.selected = Some(id),
                ViewRequest::Refused(text, at) => {
                    let pointer = ctx.input(|i| i.pointer.latest_pos());
                    let pos = at.or(pointer).unwrap_or_default();
                    self.log(LogLevel::Warning, text.clone());
                    self.refusal = Some((text, pos, now));
                }
            }
        }
        self.after_structural_change();
        self.refusal_toast(&ctx);
        self.node_search_menu(&ctx);
        self.dialogs(&ctx);
        self.code_window(&ctx);
        self.new_kind_window(&ctx);
        self.evaluate();
        // The progress bar moves while the thread works; its outcome wakes the UI at once.
        if self.input_order.is_holding() {
            ctx.request_repaint();
        } else if self.pending_reload {
            ctx.request_repaint_after(std::time::Duration::from_millis(100));
        } else if self.evaluator.is_busy() {
            ctx.request_repaint_after(std::time::Duration::from_millis(50));
        }

        let title = self.doc.title();
        if title != self.title {
            ctx.send_viewport_cmd(egui::ViewportCommand::Title(title.clone()));
            self.title = title;
        }
    }

    /// The literal stored for a node's parameter, for tests.
    pub fn param_literal(&self, target: &ParamRef) -> Option<&Literal> {
        self.doc.graph.node(&target.node)?.params.get(&target.param)
    }
}

impl eframe::App for EditorApp {
    fn ui(&mut self, ui: &mut Ui, _frame: &mut eframe::Frame) {
        self.frame(ui);
    }

    fn raw_input_hook(&mut self, _ctx: &egui::Context, raw_input: &mut egui::RawInput) {
        self.input_order.split(raw_input);
    }
}

/// Keeps a pointer release and what follows it in separate frames.
///
/// egui reads a frame's pointer state once: when a slow frame gathers a button release and
/// later moves, a widget being dragged sees the later position as where the drag ended (a
/// slider jumps to where the pointer went after the click). Events after a release are held
/// back to the next frame, so every widget reads the pointer as it was when it was drawn.
#[derive(Default)]
pub struct InputOrder {
    held: Vec<egui::Event>,
}

impl InputOrder {
    pub fn split(&mut self, raw_input: &mut egui::RawInput) {
        let mut events = std::mem::take(&mut self.held);
        events.append(&mut raw_input.events);
        let release = events
            .iter()
            .position(|e| matches!(e, egui::Event::PointerButton { pressed: false, .. }));
        if let Some(at) = release
            && at + 1 < events.len()
        {
            self.held = events.split_off(at + 1);
        }
        raw_input.events = events;
    }

    /// Whether events wait for the next frame (which must then come at once).
    pub fn is_holding(&self) -> bool {
        !self.held.is_empty()
    }
}
