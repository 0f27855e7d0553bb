//! The editor's panels and menus: the node library, the inspector (parameters and frames),
//! the log, the menu bar and the keyboard shortcuts.

use std::path::Path;

use egui::{Color32, Key, KeyboardShortcut, Modifiers, Ui};
use warpgraph_graph::{Frame, Graph, HostKind, ParamRef, PortType, edit};

use super::{DialogPurpose, EditorApp, LogLevel, Pending, REFUSAL_SECONDS};
use crate::evaluator::ProxyPolicy;
use crate::graph_view::type_colour;
use crate::inspector::param_widget;

/// The keyboard and pointer gestures, for the Help menu (Ctrl is Cmd on macOS).
const SHORTCUTS: &[(&str, &str)] = &[
    ("Ctrl+O / Ctrl+S", "open / save"),
    ("Ctrl+Z", "undo"),
    ("Ctrl+Shift+Z, Ctrl+Y", "redo"),
    ("Ctrl+C / Ctrl+V", "copy / paste the selected nodes"),
    ("Ctrl+D", "duplicate the selected nodes"),
    ("Delete, Backspace", "delete the selected nodes"),
    ("Home", "fit the graph in view, at a readable zoom"),
    ("Shift+Home", "fit the whole graph, however small"),
    ("L", "arrange the graph left to right"),
    ("Ctrl+G / Ctrl+Alt+G", "group the selected nodes / ungroup"),
    ("I / U", "open the selected group / leave it"),
    (
        "Tab or Shift+A",
        "search node kinds and add one at the pointer",
    ),
    ("drag a pin", "connect (refusals say why at the pin)"),
    ("drag a frame's label", "move the frame's nodes"),
    ("right-click the graph", "add a node"),
    ("click an output", "preview it"),
    ("wheel / drag on the preview", "zoom / pan"),
    (
        "drag the preview's round handle",
        "move the before/after line",
    ),
    ("drop a file", "open a graph or bind an input"),
];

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
                .circle_filled(dot.center(), 4.0, type_colour(ty));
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

impl EditorApp {
    pub(super) fn copy_selection(&mut self, ctx: &egui::Context) {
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

    pub(super) fn paste(&mut self, text: Option<&str>) {
        let part = text
            .and_then(|t| Graph::from_ron(t, Path::new("clipboard")).ok())
            .or_else(|| self.clipboard.clone());
        if let Some(part) = part {
            let ids = self.doc.edit(|g| edit::insert(g, &part, (40.0, 40.0)));
            self.selected = ids.first().cloned();
        }
    }

    pub(super) fn selection(&self, ctx: &egui::Context) -> Vec<String> {
        let mut ids = self.view.selected(ctx);
        if ids.is_empty()
            && let Some(s) = &self.selected
        {
            ids.push(s.clone());
        }
        ids
    }

    pub(super) fn shortcuts(&mut self, ctx: &egui::Context) {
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
        if self.is_evaluating()
            && self.node_search.is_none()
            && pressed(ctx, Modifiers::NONE, Key::Escape)
        {
            self.cancel_evaluation();
        }
        if ctx.memory(|m| m.focused().is_none()) {
            if pressed(ctx, Modifiers::SHIFT, Key::Home) {
                self.view.request_fit_all();
            }
            if pressed(ctx, Modifiers::NONE, Key::Home) {
                self.view.request_fit();
            }
            if pressed(ctx, Modifiers::NONE, Key::L) {
                self.view.request_arrange();
            }
            if pressed(ctx, command | Modifiers::ALT, Key::G) {
                self.ungroup_selected();
            }
            if pressed(ctx, command, Key::G) {
                let ids = self.selection(ctx);
                self.group_selection(ids);
            }
            if pressed(ctx, Modifiers::NONE, Key::I) {
                self.enter_group();
            }
            if pressed(ctx, Modifiers::NONE, Key::U) {
                self.leave_group();
            }
            if pressed(ctx, Modifiers::NONE, Key::Tab) || pressed(ctx, Modifiers::SHIFT, Key::A) {
                self.open_node_search(ctx);
            }
            if pressed(ctx, Modifiers::NONE, Key::Delete)
                || pressed(ctx, Modifiers::NONE, Key::Backspace)
            {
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

    pub(super) fn menu_bar(&mut self, ui: &mut Ui) {
        egui::MenuBar::new().ui(ui, |ui| {
            ui.menu_button("File", |ui| {
                if ui.button("New").clicked() {
                    self.request(Pending::New);
                    ui.close();
                }
                ui.menu_button("New from standard graph", |ui| {
                    for (name, _) in warpgraph_runtime::standard_graphs() {
                        if ui.button(&name).clicked() {
                            self.request(Pending::NewFrom(name));
                            ui.close();
                        }
                    }
                });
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
                if ui
                    .button("New node kind…")
                    .on_hover_text("A manifest and a shader from a template, in your node folder")
                    .clicked()
                {
                    self.new_kind_name = Some(String::new());
                    ui.close();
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
            ui.menu_button("Group", |ui| {
                let ctx = ui.ctx().clone();
                let is_group = self
                    .selected
                    .as_deref()
                    .and_then(|id| self.doc.graph.node(id))
                    .and_then(|n| self.catalog().get(&n.kind))
                    .is_some_and(|k| k.group.is_some());
                if ui
                    .button("Group selection")
                    .on_hover_text("Ctrl+G: the selected nodes become one group node, with their outside wires as its inputs and outputs and their parameters exposed")
                    .clicked()
                {
                    let ids = self.selection(&ctx);
                    self.group_selection(ids);
                    ui.close();
                }
                if ui
                    .add_enabled(is_group, egui::Button::new("Ungroup"))
                    .on_hover_text("Ctrl+Alt+G: the group node's nodes back in its place")
                    .clicked()
                {
                    self.ungroup_selected();
                    ui.close();
                }
                if ui
                    .add_enabled(is_group, egui::Button::new("Open group"))
                    .on_hover_text("I: edit the graph inside the selected group node")
                    .clicked()
                {
                    self.enter_group();
                    ui.close();
                }
                if ui
                    .add_enabled(self.doc.scope().next().is_some(), egui::Button::new("Leave group"))
                    .on_hover_text("U: back to the graph around it")
                    .clicked()
                {
                    self.leave_group();
                    ui.close();
                }
                ui.separator();
                if ui
                    .add_enabled(is_group, egui::Button::new("Save group as node kind"))
                    .on_hover_text("Writes the group to your node folder as NAME.graph.ron: a node kind every graph can use")
                    .clicked()
                {
                    self.save_group_as_kind();
                    ui.close();
                }
            });
            ui.menu_button("View", |ui| {
                if ui.button("Arrange graph (L)").clicked() {
                    self.view.request_arrange();
                    ui.close();
                }
                if ui.button("Fit graph (Home)").clicked() {
                    self.view.request_fit();
                    ui.close();
                }
                if ui.button("Fit whole graph (Shift+Home)").clicked() {
                    self.view.request_fit_all();
                    ui.close();
                }
                if ui.button("Fit preview").clicked() {
                    self.preview_view.fit = true;
                    ui.close();
                }
                ui.checkbox(&mut self.show_timings, "GPU times on nodes");
                let mut proxy_first = self.proxy.is_some();
                if ui
                    .checkbox(&mut proxy_first, "Proxy first on large images")
                    .on_hover_text(
                        "Above a megapixel, show a reduced-resolution evaluation first, then the full one",
                    )
                    .changed()
                {
                    self.proxy = proxy_first.then(ProxyPolicy::default);
                }
            });
            ui.menu_button("Help", |ui| {
                egui::Grid::new("shortcuts").striped(true).show(ui, |ui| {
                    for (keys, what) in SHORTCUTS {
                        ui.label(egui::RichText::new(*keys).monospace());
                        ui.label(*what);
                        ui.end_row();
                    }
                });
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
    pub(super) fn frames_section(&mut self, ui: &mut Ui) {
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

    pub(super) fn library_panel(&mut self, ui: &mut Ui) {
        // The kind last pointed at is described at the bottom of the panel, which is always
        // there so that pointing at a kind does not move the list under the pointer.
        let focus = self
            .library_focus
            .as_deref()
            .and_then(|name| self.catalog().get(name))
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
        let mut categories: Vec<String> =
            self.catalog().iter().map(|k| k.category.clone()).collect();
        categories.sort();
        categories.dedup();
        egui::ScrollArea::vertical()
            .id_salt("library")
            .show(ui, |ui| {
                for category in categories {
                    let kinds: Vec<_> = self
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
                                // New nodes land in the middle of what the graph view shows.
                                let centre = self.view.centre();
                                self.add_kind_at(&kind.name, centre);
                            }
                        }
                    });
                }
            });
    }

    pub(super) fn inspector_panel(&mut self, ui: &mut Ui) {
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
                        .catalog()
                        .get(&node.kind)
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
                let Some(kind) = self.catalog().get(&node.kind).cloned() else {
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
                if !kind.outputs.is_empty() {
                    let mut on = self.has_thumbnail(&id);
                    if ui
                        .checkbox(&mut on, "Thumbnail in the graph")
                        .on_hover_text("A small picture of the node's first output under it, updated after each evaluation")
                        .changed()
                    {
                        self.set_thumbnail(&id, on);
                    }
                }
                if kind.group.is_none()
                    && ui
                        .button("Edit code")
                        .on_hover_text("The kind's WGSL and manifest in the code panel")
                        .clicked()
                {
                    self.open_code(&node.kind);
                }
                if let Some(s) = self.status.get(&id) {
                    for e in &s.errors {
                        ui.colored_label(Color32::from_rgb(255, 110, 100), e);
                    }
                }
            });
    }

    pub(super) fn log_panel(&mut self, ui: &mut Ui) {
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

    pub(super) fn refusal_toast(&mut self, ctx: &egui::Context) {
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
}
