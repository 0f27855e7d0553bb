//! The node graph, drawn with egui-snarl. The document's graph is the truth: the snarl is
//! rebuilt from it whenever its structure changes, and every user action on the snarl becomes
//! a document edit (so it can be undone), checked first by the graph crate's edit functions,
//! which refuse mismatched types, second writers and cycles with a reason.

use std::collections::{BTreeMap, HashMap};
use std::hash::{Hash, Hasher};

use egui::{Color32, Pos2, Rect, Ui};
use egui_snarl::ui::{PinInfo, SnarlStyle, SnarlViewer, SnarlWidget};
use egui_snarl::{InPin, NodeId, OutPin, Snarl};
use warpgraph_graph::{Catalog, Graph, PortRef, PortType, edit};

use crate::document::Document;

/// What the view asks the application to do, after it has drawn.
#[derive(Clone, Debug, PartialEq)]
pub enum ViewRequest {
    /// Show this port in the preview.
    Preview(PortRef),
    /// Say why an action was refused, near the pointer.
    Refused(String),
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

pub struct GraphView {
    pub snarl: Snarl<String>,
    structure: u64,
    /// Node rects on screen from the last frame, for drawing frames around groups.
    rects: HashMap<String, Rect>,
    id: egui::Id,
}

fn type_colour(ty: PortType) -> Color32 {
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
            snarl: Snarl::new(),
            structure: 0,
            rects: HashMap::new(),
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

    /// The graph nodes selected in the view.
    pub fn selected(&self, ctx: &egui::Context) -> Vec<String> {
        egui_snarl::ui::get_selected_nodes(self.id, ctx)
            .into_iter()
            .filter_map(|id| self.snarl.get_node(id).cloned())
            .collect()
    }

    /// Draws the graph and turns user actions into document edits.
    pub fn show(
        &mut self,
        ui: &mut Ui,
        doc: &mut Document,
        catalog: &Catalog,
        status: &BTreeMap<String, NodeStatus>,
        selected_node: Option<&str>,
    ) -> Vec<ViewRequest> {
        self.sync(&doc.graph, catalog);
        let mut viewer = Viewer {
            doc,
            catalog,
            status,
            selected_node,
            requests: Vec::new(),
            rects: HashMap::new(),
        };
        let style = SnarlStyle {
            collapsible: Some(false),
            ..SnarlStyle::new()
        };
        draw_frames(ui, &viewer.doc.graph, &self.rects);
        SnarlWidget::new()
            .id(self.id)
            .style(style)
            .show(&mut self.snarl, &mut viewer, ui);
        let requests = std::mem::take(&mut viewer.requests);
        self.rects = std::mem::take(&mut viewer.rects);

        // Node moves land in the document when the drag ends, as one undoable step.
        let dragging = ui.input(|i| i.pointer.any_down());
        if !dragging {
            let mut moved = doc.graph.clone();
            let mut changed = false;
            for (_, pos, id) in self.snarl.nodes_pos_ids() {
                if let Some(node) = moved.node_mut(id) {
                    let p = (pos.x, pos.y);
                    if node.position != p {
                        node.position = p;
                        changed = true;
                    }
                }
            }
            if changed {
                doc.replace(moved);
                self.structure = structure_of(&doc.graph);
            }
        }
        requests
    }
}

impl Default for GraphView {
    fn default() -> Self {
        GraphView::new()
    }
}

/// Frames are drawn behind the nodes they group, from last frame's node rects.
fn draw_frames(ui: &Ui, graph: &Graph, rects: &HashMap<String, Rect>) {
    let painter = ui.painter();
    for frame in &graph.frames {
        let mut bounds: Option<Rect> = None;
        for id in &frame.nodes {
            if let Some(r) = rects.get(id) {
                bounds = Some(bounds.map_or(*r, |b| b.union(*r)));
            }
        }
        let Some(b) = bounds else { continue };
        let b = b.expand2(egui::vec2(16.0, 28.0));
        let (r, g, bl) = frame.color;
        let colour = Color32::from_rgb((r * 255.0) as u8, (g * 255.0) as u8, (bl * 255.0) as u8);
        painter.rect_filled(b, 8.0, colour.gamma_multiply(0.25));
        painter.text(
            b.left_top() + egui::vec2(8.0, 4.0),
            egui::Align2::LEFT_TOP,
            &frame.label,
            egui::FontId::proportional(14.0),
            colour,
        );
    }
}

struct Viewer<'a> {
    doc: &'a mut Document,
    catalog: &'a Catalog,
    status: &'a BTreeMap<String, NodeStatus>,
    selected_node: Option<&'a str>,
    requests: Vec<ViewRequest>,
    rects: HashMap<String, Rect>,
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
        let response = ui.add(egui::Label::new(text).sense(egui::Sense::click()));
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
                    Some(ms) => format!("ran {ms:.2} ms"),
                    None => "ran".to_string(),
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
    fn show_input(&mut self, pin: &InPin, ui: &mut Ui, snarl: &mut Snarl<String>) -> PinInfo {
        let id = snarl[pin.id.node].clone();
        let Some(port) = self
            .kind_of(&id)
            .and_then(|k| k.inputs.get(pin.id.input))
            .cloned()
        else {
            return PinInfo::circle();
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
        PinInfo::circle()
            .with_fill(type_colour(port.ty))
            .with_wire_color(type_colour(port.ty))
    }

    #[allow(refining_impl_trait)]
    fn show_output(&mut self, pin: &OutPin, ui: &mut Ui, snarl: &mut Snarl<String>) -> PinInfo {
        let id = snarl[pin.id.node].clone();
        let Some(port) = self
            .kind_of(&id)
            .and_then(|k| k.outputs.get(pin.id.output))
            .cloned()
        else {
            return PinInfo::circle();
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
            self.requests.push(ViewRequest::Select(id));
        }
        PinInfo::circle()
            .with_fill(type_colour(port.ty))
            .with_wire_color(type_colour(port.ty))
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
        let result = self.doc.edit(|g| edit::connect(g, catalog, &from, &to));
        if let Err(e) = result {
            self.requests.push(ViewRequest::Refused(e.to_string()));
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
                            if let Ok(id) = self
                                .doc
                                .edit(|g| edit::add_node(g, catalog, &name, (pos.x, pos.y)))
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
