//! The node menu opened with Tab (or Shift+A) at the pointer: type to filter the library,
//! Enter or a click adds the kind there.

use egui::Pos2;
use warpgraph_graph::edit;

use super::EditorApp;

/// How many matching kinds the menu lists.
const SHOWN: usize = 12;

/// The open menu: where it was opened (screen and graph space) and what was typed.
pub(super) struct NodeSearch {
    screen: Pos2,
    graph: Pos2,
    text: String,
    /// Focus the text field on the first frame only.
    opened: bool,
}

impl EditorApp {
    pub(super) fn open_node_search(&mut self, ctx: &egui::Context) {
        let screen = ctx
            .input(|i| i.pointer.latest_pos())
            .unwrap_or_else(|| ctx.content_rect().center());
        self.node_search = Some(NodeSearch {
            screen,
            graph: self.view.to_graph(screen),
            text: String::new(),
            opened: true,
        });
    }

    /// Adds a node of `kind` at `at` (graph space), or the nearest place covering no node,
    /// and selects it: one undo step.
    pub fn add_kind_at(&mut self, kind: &str, at: Pos2) -> Option<String> {
        let drawn: Vec<egui::Rect> = self.view.node_rects().values().copied().collect();
        let at = crate::layout::free_place(at, crate::layout::DEFAULT_NODE_SIZE, &drawn);
        let catalog = self.catalog().clone();
        let id = self
            .doc
            .edit(|g| edit::add_node(g, &catalog, kind, (at.x, at.y)))
            .ok()?;
        self.selected = Some(id.clone());
        Some(id)
    }

    /// The kinds matching what was typed: names first, then descriptions.
    pub fn matching_kinds(&self, text: &str) -> Vec<String> {
        let text = text.to_lowercase();
        let mut by_name = Vec::new();
        let mut by_words = Vec::new();
        for kind in self.catalog().iter() {
            if kind.name.to_lowercase().contains(&text) {
                by_name.push(kind.name.clone());
            } else if kind.description.to_lowercase().contains(&text)
                || kind.category.to_lowercase().contains(&text)
            {
                by_words.push(kind.name.clone());
            }
        }
        by_name.sort();
        by_words.sort();
        by_name.extend(by_words);
        by_name
    }

    pub(super) fn node_search_menu(&mut self, ctx: &egui::Context) {
        let Some(search) = self.node_search.as_mut() else {
            return;
        };
        let first_frame = std::mem::take(&mut search.opened);
        let (screen, graph) = (search.screen, search.graph);
        let mut text = search.text.clone();
        let mut chosen = None;
        let mut close = false;
        egui::Area::new(egui::Id::new("node-search"))
            .fixed_pos(screen)
            .order(egui::Order::Foreground)
            .show(ctx, |ui| {
                egui::Frame::popup(ui.style()).show(ui, |ui| {
                    ui.set_width(260.0);
                    let field = ui.add(
                        egui::TextEdit::singleline(&mut text)
                            .hint_text("search node kinds")
                            .desired_width(f32::INFINITY),
                    );
                    if first_frame {
                        field.request_focus();
                    }
                    let matches = self.matching_kinds(&text);
                    for name in matches.iter().take(SHOWN) {
                        let description = self
                            .catalog()
                            .get(name)
                            .map(|k| k.description.clone())
                            .unwrap_or_default();
                        if ui.button(name).on_hover_text(description).clicked() {
                            chosen = Some(name.clone());
                        }
                    }
                    if matches.len() > SHOWN {
                        ui.weak(format!("{} more: type to narrow", matches.len() - SHOWN));
                    }
                    if ui.input(|i| i.key_pressed(egui::Key::Enter)) {
                        chosen = matches.first().cloned();
                    }
                    if ui.input(|i| i.key_pressed(egui::Key::Escape)) {
                        close = true;
                    }
                    // A click elsewhere closes it.
                    if !first_frame
                        && ui.input(|i| i.pointer.any_click())
                        && !ui.ui_contains_pointer()
                    {
                        close = true;
                    }
                });
            });
        if let Some(search) = self.node_search.as_mut() {
            search.text = text;
        }
        if let Some(kind) = chosen {
            self.add_kind_at(&kind, graph);
            close = true;
        }
        if close {
            self.node_search = None;
        }
    }
}
