//! The node graph, drawn with egui-snarl. The document's graph is the truth: the snarl is
//! rebuilt from it whenever its structure changes, and every user action on the snarl becomes
//! a document edit (so it can be undone), checked first by the graph crate's edit functions,
//! which refuse mismatched types, second writers and cycles with a reason.
//!
//! Frames are painted in graph space behind the nodes, from the node rects snarl reported the
//! frame before; dragging a frame's label moves its nodes. Pins note where snarl draws them,
//! so that a refusal can be shown at the pin and tests can drag wires like a user.

use std::cell::RefCell;
use std::collections::{BTreeMap, HashMap};
use std::hash::{Hash, Hasher};
use std::rc::Rc;

use egui::emath::TSTransform;
use egui::{Color32, Pos2, Rect, Ui};
use egui_snarl::ui::{PinInfo, PinWireInfo, SnarlPin, SnarlStyle, SnarlViewer, SnarlWidget};
use egui_snarl::{InPin, NodeId, OutPin, Snarl};
use warpgraph_graph::{Catalog, Graph, PortRef, PortType, edit};

use crate::document::Document;

/// What the view asks the application to do, after it has drawn.
#[derive(Clone, Debug, PartialEq)]
pub enum ViewRequest {
    /// Show this port in the preview.
    Preview(PortRef),
    /// Say why an action was refused, at the pin where the wire was dropped if known, else
    /// at the pointer.
    Refused(String, Option<Pos2>),
    /// Select this node (its parameters go to the inspector).
    Select(String),
}

/// How a node fared in the last evaluation, for its header.
#[derive(Clone, Debug, Default)]
pub struct NodeStatus {
    pub ran: bool,
    pub gpu_ms: Option<f64>,
    pub errors: Vec<String>,
}

/// A node thumbnail to draw: egui's texture and its size in pixels.
pub type Thumbnail = (egui::TextureId, egui::Vec2);

pub struct GraphView {
    pub snarl: Snarl<String>,
    /// Thumbnails drawn under their nodes, by node id of the graph shown.
    thumbnails: HashMap<String, Thumbnail>,
    structure: u64,
    /// Node rects in graph space from the last frame, for drawing frames around groups and
    /// fitting the view.
    rects: HashMap<String, Rect>,
    /// Where each pin was drawn last frame (graph space), keyed by port and `true` for inputs.
    pins: HashMap<(PortRef, bool), Pos2>,
    /// Graph space to screen, as snarl last drew it.
    to_screen: TSTransform,
    /// The screen rect the graph was drawn in last.
    view_rect: Rect,
    /// The frame (index in the graph's frames) being dragged by its label.
    dragged_frame: Option<usize>,
    /// Fit the whole graph into the view once the node sizes are known.
    fit_requested: bool,
    pending_fit: Option<TSTransform>,
    /// Layout passes left (View > Arrange): a node's drawn width can depend on where it is
    /// (text wraps near the view's edge), so the layout is redone from the new sizes until
    /// it stops changing.
    arrange_passes: u8,
    /// The next fit shows everything, below the readable zoom if need be.
    fit_all: bool,
    id: egui::Id,
}

/// The colour of a port type's pins and wires, shared by the library panel.
pub fn type_colour(ty: PortType) -> Color32 {
    match ty {
        PortType::Color => Color32::from_rgb(230, 180, 60),
        PortType::Scalar => Color32::from_rgb(150, 150, 150),
        PortType::Vector => Color32::from_rgb(90, 170, 240),
        PortType::Tensor => Color32::from_rgb(200, 90, 220),
        PortType::Warp => Color32::from_rgb(90, 210, 140),
        PortType::Mask => Color32::from_rgb(240, 240, 240),
        PortType::Any => Color32::from_rgb(120, 120, 200),
    }
}

/// A hash of what the snarl shows: nodes, kinds, positions and edges (not parameters).
fn structure_of(graph: &Graph) -> u64 {
    let mut h = std::collections::hash_map::DefaultHasher::new();
    for n in &graph.nodes {
        n.id.hash(&mut h);
        n.kind.hash(&mut h);
        n.position.0.to_bits().hash(&mut h);
        n.position.1.to_bits().hash(&mut h);
    }
    for e in &graph.edges {
        e.hash(&mut h);
    }
    h.finish()
}

impl GraphView {
    pub fn new() -> GraphView {
        GraphView {
            thumbnails: HashMap::new(),
            snarl: Snarl::new(),
            structure: 0,
            rects: HashMap::new(),
            pins: HashMap::new(),
            to_screen: TSTransform::IDENTITY,
            view_rect: Rect::ZERO,
            dragged_frame: None,
            fit_requested: true,
            pending_fit: None,
            arrange_passes: 0,
            fit_all: false,
            id: egui::Id::new("warpgraph-graph"),
        }
    }

    /// Rebuilds the snarl if the graph's structure changed since it was built.
    pub fn sync(&mut self, graph: &Graph, catalog: &Catalog) {
        let structure = structure_of(graph);
        if structure == self.structure {
            return;
        }
        self.structure = structure;
        let mut snarl = Snarl::new();
        let mut ids: HashMap<&str, NodeId> = HashMap::new();
        for node in &graph.nodes {
            let id =
                snarl.insert_node(Pos2::new(node.position.0, node.position.1), node.id.clone());
            ids.insert(node.id.as_str(), id);
        }
        for e in &graph.edges {
            let (Some(&from), Some(&to)) =
                (ids.get(e.from.node.as_str()), ids.get(e.to.node.as_str()))
            else {
                continue;
            };
            let kind_of = |id: &str| graph.node(id).and_then(|n| catalog.get(&n.kind));
            let out_index = kind_of(&e.from.node)
                .and_then(|k| k.outputs.iter().position(|p| p.name == e.from.port));
            let in_index =
                kind_of(&e.to.node).and_then(|k| k.inputs.iter().position(|p| p.name == e.to.port));
            if let (Some(output), Some(input)) = (out_index, in_index) {
                snarl.connect(
                    egui_snarl::OutPinId { node: from, output },
                    egui_snarl::InPinId { node: to, input },
                );
            }
        }
        self.snarl = snarl;
    }

    /// The snarl id of a graph node.
    pub fn node_id(&self, id: &str) -> Option<NodeId> {
        self.snarl
            .node_ids()
            .find(|(_, n)| n.as_str() == id)
            .map(|(i, _)| i)
    }

    /// The screen position of a port's pin as last drawn (`input` picks the input side), so
    /// that a wire can be dragged to it.
    pub fn pin_position(&self, port: &PortRef, input: bool) -> Option<Pos2> {
        let pos = self.pins.get(&(port.clone(), input))?;
        Some(self.to_screen * *pos)
    }

    /// The graph-space point at the middle of the view, where new nodes go.
    pub fn centre(&self) -> Pos2 {
        self.to_screen.inverse() * self.view_rect.center()
    }

    /// Where a frame's label is on screen, as last drawn: dragging there moves the frame.
    pub fn frame_label_position(&self, graph: &Graph, frame: usize) -> Option<Pos2> {
        let strip = frame_label_strip(graph.frames.get(frame)?, &self.rects)?;
        Some(self.to_screen * (strip.left_center() + egui::vec2(FRAME_MARGIN, 0.0)))
    }

    /// Starts, continues or ends dragging a frame by its label: its nodes move together, the
    /// view stays put, and the document gets the new positions when the drag ends. Returns
    /// whether a frame is being dragged.
    fn drag_frames(&mut self, ui: &Ui, graph: &Graph) -> bool {
        let (pressed_at, down, delta, hover) = ui.input(|i| {
            (
                i.pointer
                    .primary_pressed()
                    .then(|| i.pointer.press_origin())
                    .flatten(),
                i.pointer.primary_down(),
                i.pointer.delta(),
                i.pointer.hover_pos(),
            )
        });
        let from_screen = self.to_screen.inverse();
        let over_node = |p: Pos2| self.rects.values().any(|r| r.contains(from_screen * p));
        let label_at = |p: Pos2| {
            graph.frames.iter().position(|f| {
                frame_label_strip(f, &self.rects).is_some_and(|s| s.contains(from_screen * p))
            })
        };
        if let Some(p) = pressed_at
            && self.view_rect.contains(p)
            && !over_node(p)
        {
            self.dragged_frame = label_at(p);
        }
        if !down {
            self.dragged_frame = None;
        }
        if let Some(p) = hover
            && self.dragged_frame.is_none()
            && self.view_rect.contains(p)
            && !over_node(p)
            && label_at(p).is_some()
        {
            ui.ctx().set_cursor_icon(egui::CursorIcon::Grab);
        }
        let Some(frame) = self.dragged_frame.and_then(|i| graph.frames.get(i)) else {
            return false;
        };
        ui.ctx().set_cursor_icon(egui::CursorIcon::Grabbing);
        let step = delta / self.to_screen.scaling;
        for id in &frame.nodes {
            if let Some(node) = self.node_id(id)
                && let Some(info) = self.snarl.get_node_info_mut(node)
            {
                info.pos += step;
            }
        }
        true
    }

    /// Asks to show the whole graph on the next frame (done when a graph is opened).
    pub fn request_fit(&mut self) {
        self.fit_requested = true;
        self.fit_all = false;
    }

    /// Fits the whole graph, however small its text gets (View > Fit whole graph).
    pub fn request_fit_all(&mut self) {
        self.fit_requested = true;
        self.fit_all = true;
    }

    /// Lays the graph out left to right without overlaps at the next frame (one undo step),
    /// then fits it.
    pub fn request_arrange(&mut self) {
        self.arrange_passes = 4;
    }

    /// Whether an arrangement is being settled (its passes are one undo step).
    pub fn is_arranging(&self) -> bool {
        self.arrange_passes > 0
    }

    /// Graph space to screen scale, as last drawn.
    pub fn zoom(&self) -> f32 {
        self.to_screen.scaling
    }

    /// Node rects as last drawn (graph space).
    pub fn node_rects(&self) -> &HashMap<String, Rect> {
        &self.rects
    }

    /// Where a graph-space point is on screen.
    pub fn to_screen(&self, graph: Pos2) -> Pos2 {
        self.to_screen * graph
    }

    /// The graph-space point under a screen point.
    pub fn to_graph(&self, screen: Pos2) -> Pos2 {
        self.to_screen.inverse() * screen
    }

    /// The graph nodes selected in the view.
    pub fn selected(&self, ctx: &egui::Context) -> Vec<String> {
        egui_snarl::ui::get_selected_nodes(self.id, ctx)
            .into_iter()
            .filter_map(|id| self.snarl.get_node(id).cloned())
            .collect()
    }

    /// The thumbnails to draw under their nodes from now on.
    pub fn set_thumbnails(&mut self, thumbnails: HashMap<String, Thumbnail>) {
        self.thumbnails = thumbnails;
    }

    /// Draws the graph and turns user actions into document edits.
    pub fn show(
        &mut self,
        ui: &mut Ui,
        doc: &mut Document,
        catalog: &Catalog,
        status: &BTreeMap<String, NodeStatus>,
        show_timings: bool,
        selected_node: Option<&str>,
    ) -> Vec<ViewRequest> {
        self.sync(&doc.graph, catalog);
        let view_rect = ui.available_rect_before_wrap();
        self.view_rect = view_rect;
        // While a frame is dragged the view must not pan with the pointer.
        let fit = if self.drag_frames(ui, &doc.graph) {
            Some(self.to_screen)
        } else {
            self.pending_fit.take()
        };
        let mut viewer = Viewer {
            thumbnails: &self.thumbnails,
            doc,
            catalog,
            status,
            show_timings,
            selected_node,
            requests: Vec::new(),
            previous_rects: std::mem::take(&mut self.rects),
            rects: HashMap::new(),
            pins: Rc::default(),
            fit,
            to_screen: self.to_screen,
        };
        let style = SnarlStyle {
            collapsible: Some(false),
            // Larger pins than the default: easier to hit, at every zoom.
            pin_size: Some(14.0),
            ..SnarlStyle::new()
        };
        let revision_before = viewer.doc.revision();
        // Node text never wraps: a node is as wide wherever it is drawn (near the view's
        // edge too), so that layouts made from drawn sizes hold.
        ui.style_mut().wrap_mode = Some(egui::TextWrapMode::Extend);
        SnarlWidget::new()
            .id(self.id)
            .style(style)
            .show(&mut self.snarl, &mut viewer, ui);
        let requests = std::mem::take(&mut viewer.requests);
        let edited = viewer.doc.revision() != revision_before;
        self.rects = std::mem::take(&mut viewer.rects);
        self.pins = viewer.pins.take();
        self.to_screen = viewer.to_screen;
        // Node sizes settle over the first frames a node is drawn: fit once they stop changing.
        if self.fit_requested && !self.rects.is_empty() && self.rects == viewer.previous_rects {
            self.fit_requested = false;
            let smallest = if self.fit_all { 0.2 } else { READABLE_ZOOM };
            self.pending_fit = fit_transform(&self.rects, view_rect, smallest);
            ui.ctx().request_repaint();
        }

        let sizes_settled = !self.rects.is_empty()
            && self.rects.len() == viewer.previous_rects.len()
            && self.rects.iter().all(|(id, r)| {
                viewer
                    .previous_rects
                    .get(id)
                    .is_some_and(|p| p.size() == r.size())
            });
        if self.arrange_passes > 0 && sizes_settled {
            let sizes = self
                .rects
                .iter()
                .map(|(id, r)| (id.clone(), r.size()))
                .collect();
            let positions = crate::layout::arrange(&doc.graph, &sizes);
            let unchanged = doc.graph.nodes.iter().all(|n| {
                positions
                    .get(&n.id)
                    .is_none_or(|p| (p.x, p.y) == n.position)
            });
            if unchanged {
                self.arrange_passes = 0;
                doc.end_coalescing();
                self.fit_requested = true;
            } else {
                self.arrange_passes -= 1;
                doc.edit_coalesced("arrange", |g| {
                    for node in &mut g.nodes {
                        if let Some(p) = positions.get(&node.id) {
                            node.position = (p.x, p.y);
                        }
                    }
                });
                // The snarl takes the new positions now, or they would read as node moves.
                self.sync(&doc.graph, catalog);
                if self.arrange_passes == 0 {
                    doc.end_coalescing();
                    self.fit_requested = true;
                }
            }
            ui.ctx().request_repaint();
        } else if self.arrange_passes > 0 {
            ui.ctx().request_repaint();
        }
        if !edited {
            self.detach_dropped_wires(ui, doc, catalog);
        }
        // Node moves land in the document when the drag ends, as one undoable step; a node
        // without wires dropped on a wire is inserted into it.
        let dragging = ui.input(|i| i.pointer.any_down());
        if !dragging {
            let moved: Vec<(String, (f32, f32))> = self
                .snarl
                .nodes_pos_ids()
                .filter(|(_, pos, id)| {
                    doc.graph
                        .node(id)
                        .is_some_and(|n| n.position != (pos.x, pos.y))
                })
                .map(|(_, pos, id)| (id.clone(), (pos.x, pos.y)))
                .collect();
            if !moved.is_empty() {
                let mut graph = doc.graph.clone();
                for (id, position) in &moved {
                    if let Some(node) = graph.node_mut(id) {
                        node.position = *position;
                    }
                }
                let mut inserted = false;
                if let [(id, _)] = moved.as_slice()
                    && let Some(with_node) = self.wire_under(&graph, catalog, id)
                {
                    graph = with_node;
                    inserted = true;
                }
                doc.edit(|g| *g = graph);
                // The snarl has the moves already; new wires need it rebuilt.
                if !inserted {
                    self.structure = structure_of(&doc.graph);
                }
            }
        }
        requests
    }

    /// Wires snarl dropped itself (an input dragged off with Ctrl) leave the document too;
    /// Alt- or Ctrl-clicking an input pin detaches its wire.
    fn detach_dropped_wires(&mut self, ui: &Ui, doc: &mut Document, catalog: &Catalog) {
        let port = |node: NodeId, index: usize, input: bool| -> Option<PortRef> {
            let id = self.snarl.get_node(node)?;
            let kind = catalog.get(&doc.graph.node(id)?.kind)?;
            let name = if input {
                &kind.inputs.get(index)?.name
            } else {
                &kind.outputs.get(index)?.name
            };
            Some(PortRef::new(id, name))
        };
        let shown: std::collections::HashSet<(PortRef, PortRef)> = self
            .snarl
            .wires()
            .filter_map(|(o, i)| {
                Some((port(o.node, o.output, false)?, port(i.node, i.input, true)?))
            })
            .collect();
        let mut gone: Vec<(PortRef, PortRef)> = doc
            .graph
            .edges
            .iter()
            .filter(|e| {
                // Only wires snarl can draw: both ends are ports of known kinds.
                self.pins.contains_key(&(e.from.clone(), false))
                    && self.pins.contains_key(&(e.to.clone(), true))
                    && !shown.contains(&(e.from.clone(), e.to.clone()))
            })
            .map(|e| (e.from.clone(), e.to.clone()))
            .collect();
        let (clicked, modifiers, pointer) = ui.input(|i| {
            (
                i.pointer.primary_clicked(),
                i.modifiers,
                i.pointer.interact_pos(),
            )
        });
        if clicked
            && (modifiers.alt || modifiers.command)
            && let Some(pointer) = pointer
        {
            let reach = 10.0;
            for ((port, input), at) in &self.pins {
                if *input && (self.to_screen * *at).distance(pointer) <= reach {
                    gone.extend(
                        doc.graph
                            .edges
                            .iter()
                            .filter(|e| &e.to == port)
                            .map(|e| (e.from.clone(), e.to.clone())),
                    );
                }
            }
        }
        if !gone.is_empty() {
            doc.edit(|g| {
                g.edges
                    .retain(|e| !gone.contains(&(e.from.clone(), e.to.clone())))
            });
        }
    }

    /// The graph with `node` inserted into the wire under it (graph space):
    /// only for a node without wires, with an input that takes the wire's type and an output
    /// its target takes.
    fn wire_under(&self, graph: &Graph, catalog: &Catalog, node: &str) -> Option<Graph> {
        if graph
            .edges
            .iter()
            .any(|e| e.from.node == node || e.to.node == node)
        {
            return None;
        }
        let (x, y) = graph.node(node)?.position;
        let size = self.rects.get(node)?.size();
        let rect = Rect::from_min_size(Pos2::new(x, y), size);
        let kind = catalog.get(&graph.node(node)?.kind)?;
        for e in &graph.edges {
            let (Some(a), Some(b)) = (
                self.pins.get(&(e.from.clone(), false)),
                self.pins.get(&(e.to.clone(), true)),
            ) else {
                continue;
            };
            if !wire_points(*a, *b).any(|p| rect.contains(p)) {
                continue;
            }
            for input in &kind.inputs {
                for output in &kind.outputs {
                    let mut g = graph.clone();
                    edit::disconnect(&mut g, &e.from, &e.to);
                    let into = PortRef::new(node, &input.name);
                    let out = PortRef::new(node, &output.name);
                    if edit::connect(&mut g, catalog, &e.from, &into).is_ok()
                        && edit::connect(&mut g, catalog, &out, &e.to).is_ok()
                    {
                        return Some(g);
                    }
                }
            }
        }
        None
    }
}

/// Points along a wire from an output pin at `a` to an input pin at `b`, drawn as a curve
/// leaving and entering horizontally.
fn wire_points(a: Pos2, b: Pos2) -> impl Iterator<Item = Pos2> {
    let d = ((b.x - a.x).abs() * 0.5).max(40.0);
    let (p1, p2) = (a + egui::vec2(d, 0.0), b - egui::vec2(d, 0.0));
    (0..=32).map(move |k| {
        let t = k as f32 / 32.0;
        let u = 1.0 - t;
        let v = a.to_vec2() * (u * u * u)
            + p1.to_vec2() * (3.0 * u * u * t)
            + p2.to_vec2() * (3.0 * u * t * t)
            + b.to_vec2() * (t * t * t);
        v.to_pos2()
    })
}

impl Default for GraphView {
    fn default() -> Self {
        GraphView::new()
    }
}

/// The transform that shows all of `rects` (graph space) in `view` (screen), with a margin,
/// within snarl's zoom range.
fn fit_transform(rects: &HashMap<String, Rect>, view: Rect, smallest: f32) -> Option<TSTransform> {
    let bounds = rects.values().copied().reduce(|a, b| a.union(b))?;
    let bounds = bounds.expand(40.0);
    if bounds.width() <= 0.0 || bounds.height() <= 0.0 || view.width() <= 0.0 {
        return None;
    }
    let scaling = (view.width() / bounds.width())
        .min(view.height() / bounds.height())
        .clamp(smallest, 2.0);
    // A graph too large to fit legibly starts at its inputs (the left), centred vertically
    // where it fits; the rest is a scroll away.
    let shown = bounds.size() * scaling;
    let x = if shown.x > view.width() {
        view.left() - bounds.left() * scaling
    } else {
        view.center().x - bounds.center().x * scaling
    };
    let y = if shown.y > view.height() {
        view.top() - bounds.top() * scaling
    } else {
        view.center().y - bounds.center().y * scaling
    };
    Some(TSTransform::new(egui::vec2(x, y), scaling))
}

/// The smallest zoom a fit uses: node text stays about 10 px high or more.
pub const READABLE_ZOOM: f32 = 0.8;

/// Space around a frame's nodes, and above them for its label (graph space).
const FRAME_MARGIN: f32 = 16.0;
const FRAME_LABEL_HEIGHT: f32 = 36.0;

/// The union of a frame's node rects (graph space), if any of them is drawn.
fn frame_bounds(frame: &warpgraph_graph::Frame, rects: &HashMap<String, Rect>) -> Option<Rect> {
    frame
        .nodes
        .iter()
        .filter_map(|id| rects.get(id).copied())
        .reduce(|a, b| a.union(b))
}

/// The strip above a frame's nodes that holds its label: dragging it moves the frame.
fn frame_label_strip(
    frame: &warpgraph_graph::Frame,
    rects: &HashMap<String, Rect>,
) -> Option<Rect> {
    let nodes = frame_bounds(frame, rects)?;
    Some(Rect::from_min_max(
        nodes.min - egui::vec2(FRAME_MARGIN, FRAME_LABEL_HEIGHT),
        egui::pos2(nodes.max.x + FRAME_MARGIN, nodes.min.y - 4.0),
    ))
}

/// Frames are drawn behind the nodes they group, from last frame's node rects, in graph
/// space: the label above, the comment (if any) below the nodes.
fn draw_frames(painter: &egui::Painter, graph: &Graph, rects: &HashMap<String, Rect>) {
    for frame in &graph.frames {
        let Some(nodes) = frame_bounds(frame, rects) else {
            continue;
        };
        let (r, g, b) = frame.color;
        let colour = Color32::from_rgb((r * 255.0) as u8, (g * 255.0) as u8, (b * 255.0) as u8);
        let comment = (!frame.comment.is_empty()).then(|| {
            painter.layout(
                frame.comment.clone(),
                egui::FontId::proportional(18.0),
                colour.gamma_multiply(1.4),
                nodes.width().max(160.0),
            )
        });
        let below = comment.as_ref().map_or(0.0, |c| c.size().y + 8.0);
        let outline = Rect::from_min_max(
            nodes.min - egui::vec2(FRAME_MARGIN, FRAME_LABEL_HEIGHT),
            nodes.max + egui::vec2(FRAME_MARGIN, FRAME_MARGIN + below),
        );
        painter.rect_filled(outline, 8.0, colour.gamma_multiply(0.25));
        painter.text(
            outline.left_top() + egui::vec2(8.0, 6.0),
            egui::Align2::LEFT_TOP,
            &frame.label,
            egui::FontId::proportional(22.0),
            colour,
        );
        if let Some(galley) = comment {
            let at = Pos2::new(nodes.left(), nodes.bottom() + 8.0);
            painter.galley(at, galley, colour);
        }
    }
}

struct Viewer<'a> {
    thumbnails: &'a HashMap<String, Thumbnail>,
    doc: &'a mut Document,
    catalog: &'a Catalog,
    status: &'a BTreeMap<String, NodeStatus>,
    /// Whether node headers show GPU times (off for reproducible screenshots).
    show_timings: bool,
    selected_node: Option<&'a str>,
    requests: Vec<ViewRequest>,
    /// Node rects of the last frame, to draw frames behind this frame's nodes.
    previous_rects: HashMap<String, Rect>,
    rects: HashMap<String, Rect>,
    pins: PinPositions,
    /// A transform to impose this frame (fitting the graph), if any.
    fit: Option<TSTransform>,
    to_screen: TSTransform,
}

/// Where pins were drawn this frame, in graph space, keyed by port and `true` for inputs.
type PinPositions = Rc<RefCell<HashMap<(PortRef, bool), Pos2>>>;

/// A pin that notes where snarl draws it, so the pin can be found on screen (to drag a wire
/// to it, or to show a refusal next to it).
struct TrackedPin {
    info: PinInfo,
    /// None for a pin of an unknown port (drawn, not tracked).
    key: Option<(PortRef, bool)>,
    positions: PinPositions,
}

impl Viewer<'_> {
    fn pin(&self, ty: Option<PortType>, key: Option<(PortRef, bool)>) -> TrackedPin {
        let info = match ty {
            Some(ty) => PinInfo::circle()
                .with_fill(type_colour(ty))
                .with_wire_color(type_colour(ty)),
            None => PinInfo::circle(),
        };
        TrackedPin {
            info,
            key,
            positions: self.pins.clone(),
        }
    }
}

impl SnarlPin for TrackedPin {
    fn draw(
        self,
        snarl_style: &SnarlStyle,
        style: &egui::Style,
        rect: Rect,
        painter: &egui::Painter,
    ) -> PinWireInfo {
        if let Some(key) = self.key {
            self.positions.borrow_mut().insert(key, rect.center());
        }
        SnarlPin::draw(self.info, snarl_style, style, rect, painter)
    }
}

impl Viewer<'_> {
    fn kind_of(&self, id: &str) -> Option<&std::sync::Arc<warpgraph_graph::NodeKind>> {
        self.doc
            .graph
            .node(id)
            .and_then(|n| self.catalog.get(&n.kind))
    }

    fn in_port(&self, snarl: &Snarl<String>, pin: &egui_snarl::InPinId) -> Option<PortRef> {
        let id = snarl.get_node(pin.node)?;
        let port = self.kind_of(id)?.inputs.get(pin.input)?;
        Some(PortRef::new(id, &port.name))
    }

    fn out_port(&self, snarl: &Snarl<String>, pin: &egui_snarl::OutPinId) -> Option<PortRef> {
        let id = snarl.get_node(pin.node)?;
        let port = self.kind_of(id)?.outputs.get(pin.output)?;
        Some(PortRef::new(id, &port.name))
    }
}

impl SnarlViewer<String> for Viewer<'_> {
    fn current_transform(&mut self, to_global: &mut TSTransform, _snarl: &mut Snarl<String>) {
        if let Some(fit) = self.fit.take() {
            *to_global = fit;
        }
        self.to_screen = *to_global;
    }

    fn draw_background(
        &mut self,
        background: Option<&egui_snarl::ui::BackgroundPattern>,
        viewport: &Rect,
        snarl_style: &SnarlStyle,
        style: &egui::Style,
        painter: &egui::Painter,
        _snarl: &Snarl<String>,
    ) {
        if let Some(background) = background {
            background.draw(viewport, snarl_style, style, painter);
        }
        draw_frames(painter, &self.doc.graph, &self.previous_rects);
    }

    fn has_footer(&mut self, node: &String) -> bool {
        self.thumbnails.contains_key(node)
    }

    fn show_footer(
        &mut self,
        node: NodeId,
        _inputs: &[InPin],
        _outputs: &[OutPin],
        ui: &mut Ui,
        snarl: &mut Snarl<String>,
    ) {
        let Some((texture, size)) = snarl.get_node(node).and_then(|id| self.thumbnails.get(id))
        else {
            return;
        };
        ui.add(egui::Image::new((*texture, *size)).corner_radius(2.0));
    }

    fn title(&mut self, node: &String) -> String {
        match self.doc.graph.node(node) {
            Some(n) => format!("{} ({})", n.id, n.kind),
            None => node.clone(),
        }
    }

    fn show_header(
        &mut self,
        node: NodeId,
        _inputs: &[InPin],
        _outputs: &[OutPin],
        ui: &mut Ui,
        snarl: &mut Snarl<String>,
    ) {
        let id = snarl[node].clone();
        let selected = self.selected_node == Some(id.as_str());
        let text = egui::RichText::new(&id).strong();
        let text = if selected {
            text.color(ui.visuals().selection.stroke.color)
        } else {
            text
        };
        let description = self
            .kind_of(&id)
            .map(|k| format!("{}: {}", k.name, k.description))
            .unwrap_or_default();
        let response = ui
            .add(egui::Label::new(text).sense(egui::Sense::click()))
            .on_hover_text(description);
        if let Some(kind) = self.doc.graph.node(&id).map(|n| n.kind.clone())
            && kind != id
        {
            ui.label(egui::RichText::new(kind).weak().small());
        }
        if response.clicked() {
            self.requests.push(ViewRequest::Select(id.clone()));
        }
        if self.kind_of(&id).is_none() {
            ui.colored_label(Color32::RED, "unknown kind");
        }
        if let Some(s) = self.status.get(&id) {
            if !s.errors.is_empty() {
                ui.colored_label(Color32::from_rgb(255, 90, 80), "error")
                    .on_hover_text(s.errors.join("\n"));
            }
            if s.ran {
                let label = match s.gpu_ms {
                    Some(ms) if self.show_timings => format!("ran {ms:.2} ms"),
                    _ => "ran".to_string(),
                };
                ui.colored_label(Color32::from_rgb(120, 220, 120), label)
                    .on_hover_text(
                        "Ran in the last evaluation (GPU time where the adapter has timestamps)",
                    );
            }
        }
    }

    fn inputs(&mut self, node: &String) -> usize {
        self.kind_of(node).map_or(0, |k| k.inputs.len())
    }

    fn outputs(&mut self, node: &String) -> usize {
        self.kind_of(node).map_or(0, |k| k.outputs.len())
    }

    #[allow(refining_impl_trait)]
    fn show_input(&mut self, pin: &InPin, ui: &mut Ui, snarl: &mut Snarl<String>) -> TrackedPin {
        let id = snarl[pin.id.node].clone();
        let Some(port) = self
            .kind_of(&id)
            .and_then(|k| k.inputs.get(pin.id.input))
            .cloned()
        else {
            return self.pin(None, None);
        };
        let label = if port.optional {
            format!("{} (optional)", port.name)
        } else {
            port.name.clone()
        };
        ui.label(label).on_hover_text(format!(
            "{}: {}\n{}",
            port.ty,
            port.ty.describe(),
            port.description
        ));
        self.pin(Some(port.ty), Some((PortRef::new(&id, &port.name), true)))
    }

    #[allow(refining_impl_trait)]
    fn show_output(&mut self, pin: &OutPin, ui: &mut Ui, snarl: &mut Snarl<String>) -> TrackedPin {
        let id = snarl[pin.id.node].clone();
        let Some(port) = self
            .kind_of(&id)
            .and_then(|k| k.outputs.get(pin.id.output))
            .cloned()
        else {
            return self.pin(None, None);
        };
        let response = ui
            .add(egui::Button::new(&port.name).small())
            .on_hover_text(format!(
                "{}: {}\nClick to preview",
                port.ty, port.description
            ));
        if response.clicked() {
            self.requests
                .push(ViewRequest::Preview(PortRef::new(&id, &port.name)));
            self.requests.push(ViewRequest::Select(id.clone()));
        }
        self.pin(Some(port.ty), Some((PortRef::new(&id, &port.name), false)))
    }

    fn final_node_rect(
        &mut self,
        node: NodeId,
        rect: Rect,
        _ui: &mut Ui,
        snarl: &mut Snarl<String>,
    ) {
        self.rects.insert(snarl[node].clone(), rect);
    }

    fn connect(&mut self, from: &OutPin, to: &InPin, snarl: &mut Snarl<String>) {
        let (Some(from), Some(to)) = (self.out_port(snarl, &from.id), self.in_port(snarl, &to.id))
        else {
            return;
        };
        let catalog = self.catalog;
        // Dropped on an occupied input, the new wire replaces the old one (one undo step).
        let result = self
            .doc
            .edit(|g| edit::connect_replacing(g, catalog, &from, &to));
        if let Err(e) = result {
            let at = self
                .pins
                .borrow()
                .get(&(to, true))
                .map(|p| self.to_screen * *p);
            self.requests.push(ViewRequest::Refused(e.to_string(), at));
        }
    }

    fn disconnect(&mut self, from: &OutPin, to: &InPin, snarl: &mut Snarl<String>) {
        if let (Some(from), Some(to)) =
            (self.out_port(snarl, &from.id), self.in_port(snarl, &to.id))
        {
            self.doc.edit(|g| edit::disconnect(g, &from, &to));
        }
    }

    fn drop_outputs(&mut self, pin: &OutPin, snarl: &mut Snarl<String>) {
        if let Some(from) = self.out_port(snarl, &pin.id) {
            self.doc.edit(|g| g.edges.retain(|e| e.from != from));
        }
    }

    fn drop_inputs(&mut self, pin: &InPin, snarl: &mut Snarl<String>) {
        if let Some(to) = self.in_port(snarl, &pin.id) {
            self.doc.edit(|g| g.edges.retain(|e| e.to != to));
        }
    }

    fn has_graph_menu(&mut self, _pos: Pos2, _snarl: &mut Snarl<String>) -> bool {
        true
    }

    fn show_graph_menu(&mut self, pos: Pos2, ui: &mut Ui, _snarl: &mut Snarl<String>) {
        ui.label("Add node");
        let mut categories: Vec<&str> = self.catalog.iter().map(|k| k.category.as_str()).collect();
        categories.sort();
        categories.dedup();
        for category in categories {
            ui.menu_button(
                if category.is_empty() {
                    "Other"
                } else {
                    category
                },
                |ui| {
                    for kind in self.catalog.iter().filter(|k| k.category == category) {
                        if ui
                            .button(&kind.name)
                            .on_hover_text(&kind.description)
                            .clicked()
                        {
                            let catalog = self.catalog;
                            let name = kind.name.clone();
                            // Under the pointer, or the nearest place covering no node.
                            let drawn: Vec<Rect> = self.previous_rects.values().copied().collect();
                            let at = crate::layout::free_place(
                                pos,
                                crate::layout::DEFAULT_NODE_SIZE,
                                &drawn,
                            );
                            if let Ok(id) = self
                                .doc
                                .edit(|g| edit::add_node(g, catalog, &name, (at.x, at.y)))
                            {
                                self.requests.push(ViewRequest::Select(id));
                            }
                            ui.close();
                        }
                    }
                },
            );
        }
    }

    fn has_node_menu(&mut self, _node: &String) -> bool {
        true
    }

    fn show_node_menu(
        &mut self,
        node: NodeId,
        _inputs: &[InPin],
        _outputs: &[OutPin],
        ui: &mut Ui,
        snarl: &mut Snarl<String>,
    ) {
        let id = snarl[node].clone();
        if let Some(kind) = self.kind_of(&id).cloned() {
            for output in &kind.outputs {
                if ui.button(format!("Preview {}", output.name)).clicked() {
                    self.requests
                        .push(ViewRequest::Preview(PortRef::new(&id, &output.name)));
                    ui.close();
                }
            }
        }
        if ui.button("Duplicate").clicked() {
            self.doc.edit(|g| {
                let part = edit::extract(g, std::slice::from_ref(&id));
                edit::insert(g, &part, (40.0, 40.0))
            });
            ui.close();
        }
        if ui.button("Delete").clicked() {
            self.doc
                .edit(|g| edit::delete(g, std::slice::from_ref(&id)));
            ui.close();
        }
    }
}
