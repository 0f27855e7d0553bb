//! The editor application: menus, panels, shortcuts, and the loop that keeps the engine's
//! graph equal to the document's and evaluates what the preview needs.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::SystemTime;

use egui::{Color32, Key, KeyboardShortcut, Modifiers, Pos2, Ui};
use warpgraph_graph::{
    Edge, Frame, Graph, HostKind, Literal, Node, ParamRef, PortRef, PortType, edit, validate,
};
use warpgraph_runtime::image_io::{self, Encoding, ImageData, SaveOptions};
use warpgraph_runtime::{Engine, EngineError, GpuContext, LibraryPaths, NodeLibrary, Request};

use crate::display::Display;
use crate::document::Document;
use crate::graph_view::{GraphView, NodeStatus, ViewRequest};
use crate::inspector::param_widget;

/// How long the reason for a refused action stays on screen.
const REFUSAL_SECONDS: f64 = 4.0;

/// The node the editor adds to the engine's graph to picture a non-colour port.
pub const PREVIEW_NODE: &str = "editor_preview_view";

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
    Quit,
}

/// The preview's view of its image.
#[derive(Clone, Debug)]
struct PreviewView {
    zoom: f32,
    offset: egui::Vec2,
    fit: bool,
    split: Option<f32>,
}

impl Default for PreviewView {
    fn default() -> Self {
        PreviewView {
            zoom: 1.0,
            offset: egui::Vec2::ZERO,
            fit: true,
            split: None,
        }
    }
}

/// Painting a map (mask, alpha map, gamma map) on the preview.
#[derive(Clone, Debug)]
struct Brush {
    target: Option<String>,
    radius_px: f32,
    strength: f32,
    erase: bool,
}

impl Default for Brush {
    fn default() -> Self {
        Brush {
            target: None,
            radius_px: 24.0,
            strength: 0.5,
            erase: false,
        }
    }
}

/// Files the library was read from and when they last changed.
struct Watch {
    stamps: Vec<(PathBuf, Option<SystemTime>)>,
    last_check: f64,
}

fn stamps(files: Vec<PathBuf>) -> Vec<(PathBuf, Option<SystemTime>)> {
    files
        .into_iter()
        .map(|f| {
            let t = std::fs::metadata(&f).and_then(|m| m.modified()).ok();
            (f, t)
        })
        .collect()
}

pub struct EditorApp {
    gpu: Arc<GpuContext>,
    render_state: Option<egui_wgpu::RenderState>,
    paths: LibraryPaths,
    library: Arc<NodeLibrary>,
    engine: Engine,
    pub doc: Document,
    view: GraphView,
    display: Option<Display>,
    selected: Option<String>,
    preview: Option<PortRef>,
    preview_view: PreviewView,
    status: BTreeMap<String, NodeStatus>,
    /// Ids of the nodes the last evaluation ran.
    pub last_ran: Vec<String>,
    /// Counts evaluations that ran something, for tests and the status bar.
    pub evaluations: u64,
    synced: Option<(u64, Option<PortRef>)>,
    needs_eval: bool,
    pub log: Vec<LogLine>,
    refusal: Option<(String, Pos2, f64)>,
    dialog: egui_file_dialog::FileDialog,
    dialog_purpose: Option<DialogPurpose>,
    pending: Option<Pending>,
    recent: Vec<PathBuf>,
    watch: Watch,
    brush: Brush,
    library_filter: String,
    clipboard: Option<Graph>,
    hovered_value: Option<(u32, u32, [f32; 4])>,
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
}

fn recent_file() -> Option<PathBuf> {
    let base = std::env::var_os("XDG_CONFIG_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".config")))?;
    Some(base.join("warpgraph").join("recent.txt"))
}

fn load_recent() -> Vec<PathBuf> {
    recent_file()
        .and_then(|f| std::fs::read_to_string(f).ok())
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
    /// showing `graph` if given.
    pub fn new(
        cc: &eframe::CreationContext<'_>,
        gpu: Arc<GpuContext>,
        paths: LibraryPaths,
        graph: Option<&Path>,
    ) -> EditorApp {
        let library = Arc::new(NodeLibrary::load(&paths));
        let engine = Engine::new(gpu.clone(), library.clone());
        let display = cc
            .wgpu_render_state
            .as_ref()
            .map(|rs| Display::new(&rs.device));
        let (display, display_error) = match display {
            Some(Ok(d)) => (Some(d), None),
            Some(Err(e)) => (None, Some(e)),
            None => (None, None),
        };
        let mut app = EditorApp {
            gpu,
            render_state: cc.wgpu_render_state.clone(),
            watch: Watch {
                stamps: stamps(library.watched_files()),
                last_check: 0.0,
            },
            paths,
            library,
            engine,
            doc: Document::new(Graph::new(), None),
            view: GraphView::new(),
            display,
            selected: None,
            preview: None,
            preview_view: PreviewView::default(),
            status: BTreeMap::new(),
            last_ran: Vec::new(),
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
            recent: load_recent(),
            brush: Brush::default(),
            library_filter: String::new(),
            clipboard: None,
            hovered_value: None,
            title: String::new(),
            quit_confirmed: false,
            after_save: None,
            frames_open: false,
            library_focus: None,
            painted_before: Vec::new(),
            preview_image_rect: None,
            show_timings: true,
        };
        if let Some(e) = display_error {
            app.log(LogLevel::Error, e);
        }
        for e in app.library.errors().to_vec() {
            app.log(LogLevel::Warning, format!("node library: {e}"));
        }
        if let Some(path) = graph {
            app.open(path);
        }
        app
    }

    pub fn engine(&self) -> &Engine {
        &self.engine
    }

    pub fn preview_port(&self) -> Option<&PortRef> {
        self.preview.as_ref()
    }

    pub fn selected_node(&self) -> Option<&str> {
        self.selected.as_deref()
    }

    /// Where the previewed image is on screen (its visible part), as last drawn.
    pub fn preview_image_rect(&self) -> Option<egui::Rect> {
        self.preview_image_rect
    }

    /// The map painted for an image-input node, if any.
    pub fn painted_map(&self, node: &str) -> Option<&ImageData> {
        self.doc.maps().get(node).map(|m| &**m)
    }

    /// Where a port's pin is on screen (`input` picks the input side), as last drawn.
    pub fn pin_position(&self, port: &PortRef, input: bool) -> Option<Pos2> {
        self.view.pin_position(port, input)
    }

    pub fn status_of(&self, node: &str) -> Option<&NodeStatus> {
        self.status.get(node)
    }

    /// The texture the preview shows (after any view node).
    pub fn shown_texture_id(&self) -> Option<u64> {
        let port = self.shown_port()?;
        self.engine.texture(&port).map(|t| t.id)
    }

    fn log(&mut self, level: LogLevel, text: impl Into<String>) {
        let text = text.into();
        match level {
            LogLevel::Error => log::error!("{text}"),
            LogLevel::Warning => log::warn!("{text}"),
            LogLevel::Info => log::info!("{text}"),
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
                for d in validate(&doc.graph, self.library.catalog()) {
                    self.log(LogLevel::Warning, format!("{}: {d}", path.display()));
                }
                self.doc = doc;
                self.selected = None;
                self.preview = self.doc.graph.outputs.first().map(|o| o.port.clone());
                self.preview_view = PreviewView::default();
                self.status.clear();
                self.needs_eval = true;
                self.view.request_fit();
                self.remember(path);
                self.log(LogLevel::Info, format!("opened {}", path.display()));
            }
            Err(e) => self.log(LogLevel::Error, e.to_string()),
        }
    }

    fn remember(&mut self, path: &Path) {
        let path = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
        self.recent.retain(|p| p != &path);
        self.recent.insert(0, path);
        self.recent.truncate(10);
        if let Some(file) = recent_file() {
            let text: String = self
                .recent
                .iter()
                .map(|p| format!("{}\n", p.display()))
                .collect();
            if let Some(dir) = file.parent() {
                let _ = std::fs::create_dir_all(dir);
            }
            let _ = warpgraph_graph::atomic_write(&file, text.as_bytes());
        }
    }

    /// Saves to the document's file, or asks for one.
    pub fn save(&mut self) {
        match self.doc.path.clone() {
            Some(path) => self.save_as(&path),
            None => self.open_dialog(DialogPurpose::SaveAs),
        }
    }

    pub fn save_as(&mut self, path: &Path) {
        match self.doc.save_as(path) {
            Ok(()) => {
                self.remember(path);
                self.log(LogLevel::Info, format!("saved {}", path.display()));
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
            && self.doc.graph.node(&port.node).is_none()
        {
            self.preview = None;
        }
    }

    /// Sets a node's parameter as the UI does (one undo step per drag).
    pub fn set_param(&mut self, target: &ParamRef, value: warpgraph_graph::ParamValue) {
        let catalog = self.library.catalog().clone();
        let key = target.to_string();
        let result = self
            .doc
            .edit_coalesced(&key, |g| edit::set_param(g, &catalog, target, value));
        if let Err(e) = result {
            self.log(LogLevel::Error, e.to_string());
        }
    }

    /// Asks to connect two ports, as dragging a wire does; a refusal is reported.
    pub fn connect(&mut self, from: &PortRef, to: &PortRef) -> Result<(), String> {
        let catalog = self.library.catalog().clone();
        self.doc
            .edit(|g| edit::connect(g, &catalog, from, to))
            .map_err(|e| e.to_string())
    }

    pub fn select(&mut self, node: Option<&str>) {
        self.selected = node.map(str::to_string);
    }

    pub fn set_preview(&mut self, port: Option<PortRef>) {
        self.preview = port;
        self.needs_eval = true;
    }

    fn open_dialog(&mut self, purpose: DialogPurpose) {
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
        match self.engine.port_type(port)? {
            PortType::Color => Some(port.clone()),
            _ => Some(PortRef::new(PREVIEW_NODE, "output")),
        }
    }

    /// The document's graph plus the preview's view node.
    fn engine_graph(&self) -> Graph {
        let mut g = self.doc.graph.clone();
        let Some(port) = &self.preview else { return g };
        let Some(node) = g.node(&port.node) else {
            return g;
        };
        let Some(kind) = self.library.kind(&node.kind) else {
            return g;
        };
        let Some(ty) = kind.output(&port.port).map(|o| o.ty) else {
            return g;
        };
        let (view_kind, input) = match ty {
            PortType::Scalar | PortType::Mask => ("scalar_view", "value"),
            PortType::Tensor => ("tensor_view", "tensor"),
            PortType::Vector => ("vector_view", "vectors"),
            PortType::Warp => ("warp_view", "warp"),
            PortType::Color | PortType::Any => return g,
        };
        if self.library.kind(view_kind).is_none() {
            return g;
        }
        g.nodes.push(Node {
            id: PREVIEW_NODE.into(),
            kind: view_kind.into(),
            position: (0.0, 0.0),
            params: BTreeMap::new(),
        });
        g.edges.push(Edge {
            from: port.clone(),
            to: PortRef::new(PREVIEW_NODE, input),
        });
        if ty == PortType::Warp
            && let Some(image) = self.input_image_port()
        {
            g.edges.push(Edge {
                from: image,
                to: PortRef::new(PREVIEW_NODE, "background"),
            });
        }
        g
    }

    /// The colour output of the graph's first image input, for before/after and backgrounds.
    fn input_image_port(&self) -> Option<PortRef> {
        self.doc.graph.inputs.iter().find_map(|input| {
            let node = self.doc.graph.node(&input.node)?;
            let kind = self.library.kind(&node.kind)?;
            let out = kind.outputs.first()?;
            (out.ty == PortType::Color).then(|| PortRef::new(&node.id, &out.name))
        })
    }

    /// Brings the engine's graph up to date and evaluates what the preview needs.
    pub fn evaluate(&mut self) {
        let key = (self.doc.revision(), self.preview.clone());
        if self.synced.as_ref() == Some(&key) && !self.needs_eval {
            return;
        }
        self.synced = Some(key);
        self.needs_eval = false;
        self.engine
            .set_graph(self.engine_graph(), &self.doc.base_dir());
        // Painted maps feed their nodes; undoing a whole map gives the node its file back.
        // Handing over an unchanged map re-runs nothing.
        for node in &self.doc.graph.nodes {
            let map = self.doc.maps().get(&node.id).cloned();
            if map.is_some() || self.painted_before.contains(&node.id) {
                self.engine.provide_image(&node.id, map);
            }
        }
        self.painted_before = self.doc.maps().keys().cloned().collect();
        let mut ports: Vec<PortRef> = self.shown_port().into_iter().collect();
        if self.preview_view.split.is_some()
            && let Some(p) = self.input_image_port()
        {
            ports.push(p);
        }
        // With nothing to preview, bring the graph outputs up to date.
        if ports.is_empty() {
            ports = self
                .doc
                .graph
                .outputs
                .iter()
                .map(|o| o.port.clone())
                .collect();
        }
        self.status
            .retain(|id, _| self.doc.graph.node(id).is_some());
        for s in self.status.values_mut() {
            s.errors.clear();
        }
        self.library_errors_to_status();
        if ports.is_empty() {
            return;
        }
        match self.engine.evaluate(&Request {
            ports,
            ..Request::default()
        }) {
            Ok(report) => {
                // Node headers show the last evaluation that ran something.
                if !report.ran.is_empty() {
                    self.evaluations += 1;
                    self.last_ran = report.ran.iter().map(|r| r.id.clone()).collect();
                    for s in self.status.values_mut() {
                        s.ran = false;
                        s.gpu_ms = None;
                    }
                }
                for run in &report.ran {
                    let s = self.status.entry(run.id.clone()).or_default();
                    s.ran = true;
                    s.gpu_ms = run.gpu_ms;
                }
                self.refresh_display();
            }
            Err(EngineError::Invalid(diagnostics)) => {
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
            Err(e) => {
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

    fn library_errors_to_status(&mut self) {
        for node in &self.doc.graph.nodes {
            let errors = self.library.errors_for(&node.kind);
            if !errors.is_empty() {
                let s = self.status.entry(node.id.clone()).or_default();
                s.errors.extend(errors.iter().map(|e| e.to_string()));
            }
        }
    }

    fn refresh_display(&mut self) {
        let shown = self
            .shown_port()
            .and_then(|p| self.engine.texture(&p).cloned());
        let before = self
            .preview_view
            .split
            .and_then(|_| self.input_image_port())
            .and_then(|p| self.engine.texture(&p).cloned());
        let (Some(display), Some(rs), Some(shown)) =
            (self.display.as_mut(), self.render_state.as_ref(), shown)
        else {
            return;
        };
        display.update(
            &self.gpu,
            rs,
            &shown,
            before.as_deref(),
            self.preview_view.split.unwrap_or(0.0),
        );
    }

    /// Reloads the node library when one of its files changed; kinds that now fail keep
    /// their last good version and show the error on their nodes.
    pub fn check_library(&mut self, now: f64, force: bool) {
        if !force && now - self.watch.last_check < 0.5 {
            return;
        }
        self.watch.last_check = now;
        let current = stamps(self.watch.stamps.iter().map(|(p, _)| p.clone()).collect());
        if !force && current == self.watch.stamps {
            return;
        }
        let reloaded = NodeLibrary::load(&self.paths).keep_last_good(&self.library);
        for e in reloaded.errors() {
            self.log(LogLevel::Error, format!("reload: {e}"));
        }
        self.library = Arc::new(reloaded);
        self.engine.set_library(self.library.clone());
        self.watch.stamps = stamps(self.library.watched_files());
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
        let catalog = self.library.catalog().clone();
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
        self.engine.reload_inputs();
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
            Pending::Quit => self.quit_confirmed = true,
        }
    }

    fn copy_selection(&mut self, ctx: &egui::Context) {
        let ids = self.selection(ctx);
        if ids.is_empty() {
            return;
        }
        let part = edit::extract(&self.doc.graph, &ids);
        if let Ok(text) = part.to_ron() {
            ctx.copy_text(text);
        }
        self.clipboard = Some(part);
    }

    fn paste(&mut self, text: Option<&str>) {
        let part = text
            .and_then(|t| Graph::from_ron(t, Path::new("clipboard")).ok())
            .or_else(|| self.clipboard.clone());
        if let Some(part) = part {
            let ids = self.doc.edit(|g| edit::insert(g, &part, (40.0, 40.0)));
            self.selected = ids.first().cloned();
        }
    }

    fn selection(&self, ctx: &egui::Context) -> Vec<String> {
        let mut ids = self.view.selected(ctx);
        if ids.is_empty()
            && let Some(s) = &self.selected
        {
            ids.push(s.clone());
        }
        ids
    }

    fn shortcuts(&mut self, ctx: &egui::Context) {
        let command = Modifiers::COMMAND;
        let pressed = |ctx: &egui::Context, m: Modifiers, k: Key| {
            ctx.input_mut(|i| i.consume_shortcut(&KeyboardShortcut::new(m, k)))
        };
        if pressed(ctx, command | Modifiers::SHIFT, Key::Z) || pressed(ctx, command, Key::Y) {
            self.redo();
        }
        if pressed(ctx, command, Key::Z) {
            self.undo();
        }
        if pressed(ctx, command, Key::S) {
            self.save();
        }
        if pressed(ctx, command, Key::O) {
            self.request(Pending::Open(None));
        }
        if pressed(ctx, command, Key::D) {
            let ids = self.selection(ctx);
            let new = self.doc.edit(|g| {
                let part = edit::extract(g, &ids);
                edit::insert(g, &part, (40.0, 40.0))
            });
            self.selected = new.first().cloned();
        }
        if ctx.memory(|m| m.focused().is_none()) {
            if pressed(ctx, Modifiers::NONE, Key::Home) {
                self.view.request_fit();
            }
            if pressed(ctx, Modifiers::NONE, Key::Delete) {
                let ids = self.selection(ctx);
                self.doc.edit(|g| edit::delete(g, &ids));
                self.after_structural_change();
            }
            let events = ctx.input(|i| i.events.clone());
            for event in events {
                match event {
                    egui::Event::Copy => self.copy_selection(ctx),
                    egui::Event::Paste(text) => self.paste(Some(&text)),
                    _ => {}
                }
            }
        }
    }

    fn menu_bar(&mut self, ui: &mut Ui) {
        egui::MenuBar::new().ui(ui, |ui| {
            ui.menu_button("File", |ui| {
                if ui.button("New").clicked() {
                    self.request(Pending::New);
                    ui.close();
                }
                if ui.button("Open…").clicked() {
                    self.request(Pending::Open(None));
                    ui.close();
                }
                ui.menu_button("Open recent", |ui| {
                    for path in self.recent.clone() {
                        if ui.button(path.display().to_string()).clicked() {
                            self.request(Pending::Open(Some(path)));
                            ui.close();
                        }
                    }
                });
                if ui.button("Save").clicked() {
                    self.save();
                    ui.close();
                }
                if ui.button("Save as…").clicked() {
                    self.open_dialog(DialogPurpose::SaveAs);
                    ui.close();
                }
                ui.separator();
                for input in self.doc.graph.inputs.clone() {
                    if ui.button(format!("Load input `{}`…", input.name)).clicked() {
                        self.open_dialog(DialogPurpose::BindInput(input.name.clone()));
                        ui.close();
                    }
                }
                if ui.button("Export preview…").clicked() {
                    self.open_dialog(DialogPurpose::ExportPreview);
                    ui.close();
                }
                for node in self.doc.maps().keys().cloned().collect::<Vec<_>>() {
                    if ui.button(format!("Save painted `{node}`…")).clicked() {
                        self.open_dialog(DialogPurpose::ExportMap(node));
                        ui.close();
                    }
                }
                ui.separator();
                if ui.button("Quit").clicked() {
                    self.request(Pending::Quit);
                    ui.close();
                }
            });
            ui.menu_button("Edit", |ui| {
                if ui
                    .add_enabled(self.doc.can_undo(), egui::Button::new("Undo"))
                    .clicked()
                {
                    self.undo();
                    ui.close();
                }
                if ui
                    .add_enabled(self.doc.can_redo(), egui::Button::new("Redo"))
                    .clicked()
                {
                    self.redo();
                    ui.close();
                }
                ui.separator();
                let ctx = ui.ctx().clone();
                if ui.button("Copy").clicked() {
                    self.copy_selection(&ctx);
                    ui.close();
                }
                if ui.button("Paste").clicked() {
                    self.paste(None);
                    ui.close();
                }
                if ui.button("Duplicate").clicked() {
                    let ids = self.selection(&ctx);
                    self.doc.edit(|g| {
                        let part = edit::extract(g, &ids);
                        edit::insert(g, &part, (40.0, 40.0))
                    });
                    ui.close();
                }
                if ui.button("Delete").clicked() {
                    let ids = self.selection(&ctx);
                    self.doc.edit(|g| edit::delete(g, &ids));
                    self.after_structural_change();
                    ui.close();
                }
                if ui.button("Frame selection").clicked() {
                    let ids = self.selection(&ctx);
                    self.group_into_frame(ids, false);
                    ui.close();
                }
                if ui.button("Comment on selection").clicked() {
                    let ids = self.selection(&ctx);
                    self.group_into_frame(ids, true);
                    ui.close();
                }
                if ui.button("Reload node library").clicked() {
                    self.check_library(0.0, true);
                    ui.close();
                }
            });
            ui.menu_button("View", |ui| {
                if ui.button("Fit graph (Home)").clicked() {
                    self.view.request_fit();
                    ui.close();
                }
                if ui.button("Fit preview").clicked() {
                    self.preview_view.fit = true;
                    ui.close();
                }
                ui.checkbox(&mut self.show_timings, "GPU times on nodes");
            });
        });
    }

    /// Groups nodes into a new frame (with a comment to fill in if `comment`), one undo step;
    /// its label, colour and comment are then edited in the inspector.
    pub fn group_into_frame(&mut self, ids: Vec<String>, comment: bool) {
        if ids.is_empty() {
            self.log(LogLevel::Warning, "select the nodes to group first");
            return;
        }
        let label = if comment { "comment" } else { "group" };
        self.doc.edit(|g| {
            g.frames.push(Frame {
                label: label.into(),
                nodes: ids,
                color: if comment {
                    (0.75, 0.65, 0.3)
                } else {
                    (0.35, 0.45, 0.6)
                },
                comment: if comment {
                    "Write a note here.".into()
                } else {
                    String::new()
                },
            })
        });
        self.frames_open = true;
    }

    /// Frames' labels, colours and comments; text edits coalesce into one undo step while
    /// the field has focus.
    fn frames_section(&mut self, ui: &mut Ui) {
        if self.doc.graph.frames.is_empty() {
            return;
        }
        let header = egui::CollapsingHeader::new("Frames and comments")
            .id_salt("frames")
            .open(self.frames_open.then_some(true));
        self.frames_open = false;
        header.show(ui, |ui| {
            let mut remove = None;
            for (i, frame) in self.doc.graph.frames.clone().into_iter().enumerate() {
                ui.push_id(("frame", i), |ui| {
                    ui.horizontal(|ui| {
                        let mut label = frame.label.clone();
                        if ui
                            .add(egui::TextEdit::singleline(&mut label).desired_width(140.0))
                            .changed()
                        {
                            self.doc.edit_coalesced(&format!("frame{i}.label"), |g| {
                                g.frames[i].label = label;
                            });
                        }
                        let (r, g, b) = frame.color;
                        let mut srgb = [r, g, b].map(|c| (c.clamp(0.0, 1.0) * 255.0).round() as u8);
                        if ui.color_edit_button_srgb(&mut srgb).changed() {
                            let colour = srgb.map(|c| c as f32 / 255.0);
                            self.doc.edit_coalesced(&format!("frame{i}.color"), |g| {
                                g.frames[i].color = (colour[0], colour[1], colour[2]);
                            });
                        }
                        if ui.small_button("remove").clicked() {
                            remove = Some(i);
                        }
                    });
                    let mut comment = frame.comment.clone();
                    if ui
                        .add(
                            egui::TextEdit::multiline(&mut comment)
                                .desired_rows(1)
                                .hint_text("comment"),
                        )
                        .changed()
                    {
                        self.doc.edit_coalesced(&format!("frame{i}.comment"), |g| {
                            g.frames[i].comment = comment;
                        });
                    }
                    ui.label(egui::RichText::new(frame.nodes.join(", ")).weak().small());
                });
            }
            if let Some(i) = remove {
                self.doc.edit(|g| {
                    g.frames.remove(i);
                });
            }
        });
    }

    fn library_panel(&mut self, ui: &mut Ui) {
        // The kind last pointed at is described at the bottom of the panel, which is always
        // there so that pointing at a kind does not move the list under the pointer.
        let focus = self
            .library_focus
            .as_deref()
            .and_then(|name| self.library.kind(name))
            .cloned();
        egui::Panel::bottom("library_details")
            .resizable(true)
            .min_size(260.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical()
                    .id_salt("library_details")
                    .show(ui, |ui| match &focus {
                        Some(kind) => describe_kind(ui, kind),
                        None => {
                            ui.weak("Point at a node kind to see its ports and parameters; click it to add it.");
                        }
                    });
            });
        let heading = ui.heading("Nodes");
        // The heading names the search field for screen readers (and tests).
        ui.add(egui::TextEdit::singleline(&mut self.library_filter).hint_text("search"))
            .labelled_by(heading.id);
        let filter = self.library_filter.to_lowercase();
        let mut categories: Vec<String> = self
            .library
            .catalog()
            .iter()
            .map(|k| k.category.clone())
            .collect();
        categories.sort();
        categories.dedup();
        egui::ScrollArea::vertical()
            .id_salt("library")
            .show(ui, |ui| {
                for category in categories {
                    let kinds: Vec<_> = self
                        .library
                        .catalog()
                        .iter()
                        .filter(|k| k.category == category)
                        .filter(|k| {
                            filter.is_empty()
                                || k.name.contains(&filter)
                                || k.description.to_lowercase().contains(&filter)
                        })
                        .cloned()
                        .collect();
                    if kinds.is_empty() {
                        continue;
                    }
                    let mut header = egui::CollapsingHeader::new(if category.is_empty() {
                        "Other"
                    } else {
                        &category
                    });
                    if !filter.is_empty() {
                        // While searching, every category with a match is open.
                        header = header.open(Some(true));
                    }
                    header.show(ui, |ui| {
                        for kind in kinds {
                            let response = ui.button(&kind.name);
                            if response.hovered() {
                                self.library_focus = Some(kind.name.clone());
                            }
                            if response.clicked() {
                                let catalog = self.library.catalog().clone();
                                let pos = (40.0 * self.doc.graph.nodes.len() as f32 % 600.0, 300.0);
                                if let Ok(id) = self
                                    .doc
                                    .edit(|g| edit::add_node(g, &catalog, &kind.name, pos))
                                {
                                    self.selected = Some(id);
                                }
                            }
                        }
                    });
                }
            });
    }

    fn inspector_panel(&mut self, ui: &mut Ui) {
        egui::ScrollArea::vertical()
            .id_salt("inspector")
            .show(ui, |ui| {
                ui.heading("Parameters");
                for exposed in self.doc.graph.parameters.clone() {
                    let Some(target) = exposed.targets.first() else {
                        continue;
                    };
                    let Some(node) = self.doc.graph.node(&target.node) else {
                        continue;
                    };
                    let Some(spec) = self
                        .library
                        .kind(&node.kind)
                        .and_then(|k| k.param(&target.param))
                        .cloned()
                    else {
                        continue;
                    };
                    let value = node
                        .params
                        .get(&target.param)
                        .and_then(|l| spec.value.coerce(l).ok())
                        .unwrap_or_else(|| spec.value.default_value());
                    let mut shown = spec.clone();
                    shown.name = exposed.name.clone();
                    let response = ui.scope(|ui| {
                        param_widget(
                            ui,
                            egui::Id::new(("exposed", &exposed.name)),
                            &shown,
                            &value,
                        )
                    });
                    response.response.on_hover_text(&exposed.description);
                    if let Some(v) = response.inner {
                        for t in &exposed.targets {
                            self.set_param(t, v.clone());
                        }
                    }
                }
                ui.separator();
                self.frames_section(ui);
                let Some(id) = self.selected.clone() else {
                    ui.label("Select a node to edit its parameters.");
                    return;
                };
                let Some(node) = self.doc.graph.node(&id).cloned() else {
                    return;
                };
                ui.label(egui::RichText::new(format!("{} ({})", node.id, node.kind)).strong());
                let Some(kind) = self.library.kind(&node.kind).cloned() else {
                    ui.colored_label(Color32::RED, "unknown node kind");
                    return;
                };
                if !kind.description.is_empty() {
                    ui.label(&kind.description);
                }
                for spec in &kind.params {
                    let value = node
                        .params
                        .get(&spec.name)
                        .and_then(|l| spec.value.coerce(l).ok())
                        .unwrap_or_else(|| spec.value.default_value());
                    let response = ui.scope(|ui| {
                        param_widget(ui, egui::Id::new(("param", &id, &spec.name)), spec, &value)
                    });
                    response.response.on_hover_text(&spec.description);
                    if let Some(v) = response.inner {
                        self.set_param(&ParamRef::new(&id, &spec.name), v);
                    }
                }
                if kind.host == Some(HostKind::ImageInput) {
                    if ui.button("Load file…").clicked()
                        && let Some(input) = self.doc.graph.inputs.iter().find(|i| i.node == id)
                    {
                        self.open_dialog(DialogPurpose::BindInput(input.name.clone()));
                    }
                    let paintable = kind
                        .outputs
                        .first()
                        .is_some_and(|o| matches!(o.ty, PortType::Mask | PortType::Scalar));
                    if paintable && ui.button("Paint on the preview").clicked() {
                        self.brush.target = Some(id.clone());
                    }
                }
                if let Some(s) = self.status.get(&id) {
                    for e in &s.errors {
                        ui.colored_label(Color32::from_rgb(255, 110, 100), e);
                    }
                }
            });
    }

    fn preview_panel(&mut self, ui: &mut Ui) {
        self.preview_image_rect = None;
        ui.horizontal(|ui| {
            let label = self
                .preview
                .as_ref()
                .map_or("nothing".to_string(), |p| p.to_string());
            ui.label(format!("Preview: {label}"));
            if ui.button("Fit").clicked() {
                self.preview_view.fit = true;
            }
            if ui.button("1:1").clicked() {
                self.preview_view.fit = false;
                self.preview_view.zoom = 1.0;
                self.preview_view.offset = egui::Vec2::ZERO;
            }
            let mut split = self.preview_view.split.is_some();
            if ui.checkbox(&mut split, "before/after").changed() {
                self.preview_view.split = split.then_some(0.5);
                self.needs_eval = true;
            }
            if let Some(s) = &mut self.preview_view.split
                && ui
                    .add(egui::Slider::new(s, 0.0..=1.0).text("split"))
                    .changed()
            {
                self.needs_eval = true;
            }
        });
        if let Some(target) = self.brush.target.clone() {
            ui.horizontal_wrapped(|ui| {
                ui.label(format!("Painting `{target}`"));
                ui.add(egui::Slider::new(&mut self.brush.radius_px, 1.0..=200.0).text("size"));
                ui.add(egui::Slider::new(&mut self.brush.strength, 0.0..=1.0).text("strength"));
                ui.checkbox(&mut self.brush.erase, "erase");
                if ui.button("Done").clicked() {
                    self.brush.target = None;
                }
            });
        }
        let (Some(display), Some(_)) = (self.display.as_ref(), self.preview.as_ref()) else {
            ui.label("Click an output port to preview it.");
            return;
        };
        let Some(texture) = display.texture_id() else {
            return;
        };
        let (w, h) = display.size();
        let image_size = egui::vec2(w as f32, h as f32);
        let available = ui.available_size();
        let (rect, response) = ui.allocate_exact_size(available, egui::Sense::click_and_drag());
        if self.preview_view.fit {
            let z = (rect.width() / image_size.x)
                .min(rect.height() / image_size.y)
                .max(0.01);
            self.preview_view.zoom = z;
            self.preview_view.offset = egui::Vec2::ZERO;
        }
        if response.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0 {
                self.preview_view.fit = false;
                self.preview_view.zoom =
                    (self.preview_view.zoom * (1.0 + scroll * 0.002)).clamp(0.02, 64.0);
            }
        }
        let painting = self.brush.target.is_some();
        if response.dragged() && !painting {
            self.preview_view.fit = false;
            self.preview_view.offset += response.drag_delta();
        }
        let shown = image_size * self.preview_view.zoom;
        let image_rect =
            egui::Rect::from_center_size(rect.center() + self.preview_view.offset, shown);
        self.preview_image_rect = Some(image_rect.intersect(rect));
        ui.painter().with_clip_rect(rect).image(
            texture,
            image_rect,
            egui::Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0)),
            Color32::WHITE,
        );
        // The value under the cursor is shown while the cursor is over the image.
        let over_image = response.hover_pos().is_some_and(|p| image_rect.contains(p));
        if !over_image {
            self.hovered_value = None;
        }
        if let Some(pointer) = response.hover_pos() {
            let uv = (pointer - image_rect.min) / shown;
            if (0.0..1.0).contains(&uv.x) && (0.0..1.0).contains(&uv.y) {
                let (px, py) = ((uv.x * w as f32) as u32, (uv.y * h as f32) as u32);
                if self
                    .hovered_value
                    .is_none_or(|(x, y, _)| (x, y) != (px, py))
                    && let Some(port) = self.preview.clone()
                    && let Some(t) = self.engine.texture(&port)
                {
                    // The raw value, read at the same relative position of the port's own texture.
                    let (tx, ty) = (
                        (uv.x * t.desc.width as f32) as u32,
                        (uv.y * t.desc.height as f32) as u32,
                    );
                    if let Some(v) = self.engine.read_texel(&port, tx, ty) {
                        self.hovered_value = Some((px, py, v));
                    }
                }
                if painting && response.dragged() {
                    self.paint(uv);
                }
            }
        }
        if let Some((x, y, v)) = self.hovered_value {
            ui.painter().text(
                rect.left_bottom() + egui::vec2(6.0, -6.0),
                egui::Align2::LEFT_BOTTOM,
                format!(
                    "({x}, {y}): {:.4} {:.4} {:.4} {:.4}",
                    v[0], v[1], v[2], v[3]
                ),
                egui::FontId::monospace(12.0),
                Color32::WHITE,
            );
        }
    }

    /// One brush dab at relative position `uv` of the map being painted.
    fn paint(&mut self, uv: egui::Vec2) {
        let Some(target) = self.brush.target.clone() else {
            return;
        };
        let size = self
            .input_image_port()
            .and_then(|p| {
                self.engine
                    .texture(&p)
                    .map(|t| (t.desc.width, t.desc.height))
            })
            .unwrap_or((256, 256));
        let blank = move || ImageData::from_fn(size.0, size.1, 1, |_, _| [1.0, 0.0, 0.0, 0.0]);
        let start = (!self.doc.maps().contains_key(&target))
            .then(|| self.map_to_paint_on(&target))
            .flatten();
        let radius = self.brush.radius_px.max(1.0);
        let amount = if self.brush.erase {
            -self.brush.strength
        } else {
            self.brush.strength
        };
        self.doc.paint(
            &format!("paint.{target}"),
            &target,
            || start.unwrap_or_else(blank),
            |map| dab(map, uv, radius, amount),
        );
        self.needs_eval = true;
    }

    /// What a first stroke on `node` starts from: the image it now outputs (from its file);
    /// `None` when it outputs nothing yet.
    fn map_to_paint_on(&mut self, node: &str) -> Option<ImageData> {
        let port = self
            .doc
            .graph
            .node(node)
            .and_then(|n| self.library.kind(&n.kind))
            .and_then(|k| k.outputs.first())
            .map(|o| PortRef::new(node, &o.name))?;
        self.engine.texture(&port)?;
        let mut report = self
            .engine
            .evaluate(&Request {
                read: vec![port.clone()],
                ..Request::default()
            })
            .ok()?;
        report.images.remove(&port)
    }

    fn log_panel(&mut self, ui: &mut Ui) {
        egui::ScrollArea::vertical()
            .id_salt("log")
            .stick_to_bottom(true)
            .show(ui, |ui| {
                for line in &self.log {
                    let colour = match line.level {
                        LogLevel::Info => ui.visuals().text_color(),
                        LogLevel::Warning => Color32::from_rgb(240, 200, 80),
                        LogLevel::Error => Color32::from_rgb(255, 110, 100),
                    };
                    ui.colored_label(colour, &line.text);
                }
            });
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

    /// Writes the preview to a file: an OpenEXR file gets the port's raw values, any other
    /// format the picture shown (the colour map, LIC or grid of a non-colour port).
    pub fn export_preview(&mut self, path: &Path) {
        let raw = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("exr"));
        let port = if raw {
            self.preview.clone()
        } else {
            self.shown_port()
        };
        let Some(port) = port else {
            self.log(LogLevel::Warning, "nothing is previewed to export");
            return;
        };
        let ty = self.engine.port_type(&port).unwrap_or(PortType::Color);
        match self.engine.evaluate(&Request {
            read: vec![port.clone()],
            ..Request::default()
        }) {
            Ok(report) => {
                let Some(image) = report.images.get(&port) else {
                    self.log(LogLevel::Error, format!("{port} gave no image to export"));
                    return;
                };
                match image_io::save_image(path, image, ty, SaveOptions::default()) {
                    Ok(()) => self.log(
                        LogLevel::Info,
                        format!("exported {port} to {}", path.display()),
                    ),
                    Err(e) => self.log(LogLevel::Error, e.to_string()),
                }
            }
            Err(e) => self.log(LogLevel::Error, e.to_string()),
        }
    }

    fn export_map(&mut self, node: &str, path: &Path) {
        let Some(map) = self.doc.maps().get(node).cloned() else {
            return;
        };
        let options = SaveOptions {
            bits: 16,
            encoding: Encoding::Linear,
        };
        match image_io::save_image(path, &map, PortType::Mask, options) {
            Ok(()) => {
                let catalog = self.library.catalog().clone();
                let text = path.to_string_lossy().into_owned();
                let target = ParamRef::new(node, "path");
                let _ = self.doc.edit(|g| {
                    edit::set_param(
                        g,
                        &catalog,
                        &target,
                        warpgraph_graph::ParamValue::Path(text),
                    )
                });
                self.doc.map_saved(node);
                self.log(
                    LogLevel::Info,
                    format!("saved the painted `{node}` to {}", path.display()),
                );
            }
            Err(e) => self.log(LogLevel::Error, e.to_string()),
        }
    }

    fn refusal_toast(&mut self, ctx: &egui::Context) {
        let Some((text, pos, since)) = self.refusal.clone() else {
            return;
        };
        let now = ctx.input(|i| i.time);
        if now - since > REFUSAL_SECONDS {
            self.refusal = None;
            return;
        }
        egui::Area::new(egui::Id::new("refusal"))
            .fixed_pos(pos + egui::vec2(12.0, 12.0))
            .order(egui::Order::Tooltip)
            .show(ctx, |ui| {
                egui::Frame::popup(ui.style()).show(ui, |ui| {
                    ui.colored_label(Color32::from_rgb(255, 120, 100), text);
                });
            });
        // Wake up to take it down; no busy repainting meanwhile.
        ctx.request_repaint_after(std::time::Duration::from_secs_f64(
            (REFUSAL_SECONDS - (now - since)).max(0.0),
        ));
    }

    /// One frame of the whole UI.
    pub fn frame(&mut self, ui: &mut Ui) {
        let ctx = ui.ctx().clone();
        let now = ctx.input(|i| i.time);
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
        if ctx.input(|i| !i.pointer.any_down()) && ctx.memory(|m| m.focused().is_none()) {
            self.doc.end_coalescing();
        }

        egui::Panel::top("menu").show(ui, |ui| self.menu_bar(ui));
        egui::Panel::bottom("log")
            .resizable(true)
            .default_size(110.0)
            .show(ui, |ui| {
                let gpu = match self.last_ran.len() {
                    0 => "nothing ran yet".to_string(),
                    n => format!(
                        "last evaluation ran {n} node(s): {}",
                        self.last_ran.join(", ")
                    ),
                };
                ui.label(format!("{} | {gpu}", self.gpu.chosen.name));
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
        let requests = egui::CentralPanel::default()
            .show(ui, |ui| {
                let status = if self.show_timings {
                    self.status.clone()
                } else {
                    self.status
                        .iter()
                        .map(|(k, v)| {
                            (
                                k.clone(),
                                NodeStatus {
                                    gpu_ms: None,
                                    ..v.clone()
                                },
                            )
                        })
                        .collect()
                };
                self.view.show(
                    ui,
                    &mut self.doc,
                    self.library.catalog(),
                    &status,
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
        self.dialogs(&ctx);
        self.evaluate();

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

/// A node kind's description, ports (with their types' colours) and parameters (type, range,
/// default), for the library panel.
fn describe_kind(ui: &mut Ui, kind: &warpgraph_graph::NodeKind) {
    ui.label(egui::RichText::new(&kind.name).strong());
    if !kind.description.is_empty() {
        ui.label(&kind.description);
    }
    let port_line = |ui: &mut Ui, direction: &str, name: &str, ty: PortType, note: &str| {
        ui.horizontal_wrapped(|ui| {
            let (dot, _) = ui.allocate_exact_size(egui::vec2(10.0, 10.0), egui::Sense::hover());
            ui.painter()
                .circle_filled(dot.center(), 4.0, crate::graph_view::type_colour(ty));
            ui.label(egui::RichText::new(format!("{direction} {name}: {ty}")).monospace());
            if !note.is_empty() {
                ui.label(egui::RichText::new(note).weak());
            }
        });
    };
    for p in &kind.inputs {
        let note = if p.optional {
            format!("(optional) {}", p.description)
        } else {
            p.description.clone()
        };
        port_line(ui, "in ", &p.name, p.ty, &note);
    }
    for p in &kind.outputs {
        port_line(ui, "out", &p.name, p.ty, &p.description);
    }
    for p in &kind.params {
        ui.horizontal_wrapped(|ui| {
            ui.label(egui::RichText::new(format!("{}: {}", p.name, p.value.summary())).monospace());
            if !p.description.is_empty() {
                ui.label(egui::RichText::new(&p.description).weak());
            }
        });
    }
}

/// One brush dab centred at relative position `uv` of `map`: adds `amount` (negative
/// erases) with a smooth fall-off to the edge of `radius` pixels.
fn dab(map: &mut ImageData, uv: egui::Vec2, radius: f32, amount: f32) {
    let (cx, cy) = (uv.x * map.width as f32, uv.y * map.height as f32);
    let (x0, x1) = (
        ((cx - radius).floor().max(0.0)) as u32,
        ((cx + radius).ceil().max(0.0) as u32).min(map.width),
    );
    let (y0, y1) = (
        ((cy - radius).floor().max(0.0)) as u32,
        ((cy + radius).ceil().max(0.0) as u32).min(map.height),
    );
    for y in y0..y1 {
        for x in x0..x1 {
            let d = ((x as f32 + 0.5 - cx).powi(2) + (y as f32 + 0.5 - cy).powi(2)).sqrt() / radius;
            if d < 1.0 {
                let falloff = 1.0 - d * d;
                let i = map.index(x, y);
                map.pixels[i] = (map.pixels[i] + amount * falloff * 0.2).clamp(0.0, 1.0);
            }
        }
    }
}

impl eframe::App for EditorApp {
    fn ui(&mut self, ui: &mut Ui, _frame: &mut eframe::Frame) {
        self.frame(ui);
    }
}
