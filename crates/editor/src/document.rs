//! The open graph and the maps painted on it: its file, whether it changed since it was
//! saved, and undo/redo.
//!
//! Every edit goes through [`Document::edit`] (or [`Document::paint`] for a brush stroke),
//! which keeps a snapshot of the state before the edit (graphs are small and painted maps
//! are shared until written, so whole snapshots are simpler and safer than inverse
//! operations). Continuous edits such as a slider drag or a stroke share one snapshot: they
//! pass the same coalescing key until [`Document::end_coalescing`].

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use warpgraph_files::paths;
use warpgraph_graph::{Catalog, Graph, GraphFileError, edit};
use warpgraph_runtime::image_io::ImageData;

/// Maps painted with the brush, keyed by the image-input node they feed. Shared, so that a
/// snapshot costs nothing until a stroke writes to the map (copy on write).
pub type PaintedMaps = BTreeMap<String, Arc<ImageData>>;

/// What undo restores.
struct Snapshot {
    graph: Graph,
    maps: PaintedMaps,
    scope: Vec<Enclosing>,
}

/// A graph whose group is being edited: the group's kind name, the node it was entered
/// through, and the graph itself (its own copy of the group is stale until the group is left).
#[derive(Clone, Debug, PartialEq)]
pub struct Enclosing {
    pub group: String,
    pub node: String,
    pub graph: Graph,
}

fn same_maps(a: &PaintedMaps, b: &PaintedMaps) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|((ka, va), (kb, vb))| ka == kb && Arc::ptr_eq(va, vb))
}

/// How many snapshots undo keeps.
const UNDO_DEPTH: usize = 200;

pub struct Document {
    /// The graph being edited: the file's, or the group entered last.
    pub graph: Graph,
    /// The graphs enclosing it, outermost first; empty at the file's level.
    scope: Vec<Enclosing>,
    pub path: Option<PathBuf>,
    maps: PaintedMaps,
    /// The graph as it is on disk, to tell whether there are unsaved changes.
    saved: Graph,
    /// The maps as last written to their files.
    saved_maps: PaintedMaps,
    undo: Vec<Snapshot>,
    redo: Vec<Snapshot>,
    coalescing: Option<String>,
    /// Bumped by every change of `graph`, so that views know when to refresh.
    revision: u64,
    /// Unique to this document in the process, so that a view keyed on the revision
    /// tells two documents apart.
    identity: u64,
}

static NEXT_IDENTITY: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);

impl Document {
    pub fn new(graph: Graph, path: Option<PathBuf>) -> Document {
        Document {
            saved: graph.clone(),
            graph,
            scope: Vec::new(),
            path,
            maps: PaintedMaps::new(),
            saved_maps: PaintedMaps::new(),
            undo: Vec::new(),
            redo: Vec::new(),
            coalescing: None,
            revision: 1,
            identity: NEXT_IDENTITY.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
        }
    }

    pub fn open(path: &Path) -> Result<Document, GraphFileError> {
        Ok(Document::new(Graph::load(path)?, Some(path.to_path_buf())))
    }

    /// Writes the graph atomically to `path`, which becomes the document's file. Saved to
    /// another folder, the paths image-input nodes read relative to the old one are
    /// rewritten to name the same files from the new one, in the undo history too (the
    /// document's folder changes for every state). Returns the nodes rewritten.
    pub fn save_as(
        &mut self,
        path: &Path,
        catalog: &Catalog,
    ) -> Result<Vec<String>, GraphFileError> {
        // The whole file is saved, whatever group is open.
        let entered: Vec<String> = self.scope.iter().map(|e| e.node.clone()).collect();
        while self.leave() {}
        let from = paths::normalize(&paths::absolute(&self.base_dir()));
        let to = paths::normalize(&paths::absolute(&paths::folder_of(path)));
        let mut graph = self.graph.clone();
        let moved = from != to;
        let rebased = if moved {
            edit::rebase_input_paths(&mut graph, catalog, &from, &to)
        } else {
            Vec::new()
        };
        graph.save(path)?;
        if moved {
            for snapshot in self.undo.iter_mut().chain(&mut self.redo) {
                edit::rebase_input_paths(&mut snapshot.graph, catalog, &from, &to);
            }
        }
        if !rebased.is_empty() {
            self.graph = graph;
            self.revision += 1;
        }
        self.saved = self.graph.clone();
        self.path = Some(path.to_path_buf());
        for node in entered {
            self.enter(&node);
        }
        Ok(rebased)
    }

    /// The file's graph, with the groups being edited written back into it: what is saved
    /// and evaluated.
    pub fn root(&self) -> std::borrow::Cow<'_, Graph> {
        if self.scope.is_empty() {
            return std::borrow::Cow::Borrowed(&self.graph);
        }
        let mut graph = self.graph.clone();
        for enclosing in self.scope.iter().rev() {
            let mut outer = enclosing.graph.clone();
            outer.groups.insert(enclosing.group.clone(), graph);
            graph = outer;
        }
        std::borrow::Cow::Owned(graph)
    }

    /// The groups entered, outermost first, as (group, node entered through).
    pub fn scope(&self) -> impl Iterator<Item = (&str, &str)> {
        self.scope
            .iter()
            .map(|e| (e.group.as_str(), e.node.as_str()))
    }

    /// The graphs enclosing the one being edited, outermost first.
    pub fn enclosing_graphs(&self) -> impl Iterator<Item = &Graph> {
        self.scope.iter().map(|e| &e.graph)
    }

    /// Opens the group node `node` of the graph being edited, if its kind is a group this
    /// graph defines (a library group is a file of its own, edited there). Not an undo step.
    pub fn enter(&mut self, node: &str) -> bool {
        let Some(kind) = self.graph.node(node).map(|n| n.kind.clone()) else {
            return false;
        };
        let Some(inner) = self.graph.groups.get(&kind).cloned() else {
            return false;
        };
        let outer = std::mem::replace(&mut self.graph, inner);
        self.scope.push(Enclosing {
            group: kind,
            node: node.to_string(),
            graph: outer,
        });
        self.coalescing = None;
        self.revision += 1;
        true
    }

    /// Back to the enclosing graph, the group's edits written into it. Not an undo step.
    pub fn leave(&mut self) -> bool {
        let Some(enclosing) = self.scope.pop() else {
            return false;
        };
        let inner = std::mem::replace(&mut self.graph, enclosing.graph);
        self.graph.groups.insert(enclosing.group, inner);
        self.coalescing = None;
        self.revision += 1;
        true
    }

    /// Whether the graph differs from its file, or a map was painted and not written.
    pub fn is_modified(&self) -> bool {
        self.graph_is_modified() || !same_maps(&self.maps, &self.saved_maps)
    }

    /// Whether the graph itself differs from its file.
    pub fn graph_is_modified(&self) -> bool {
        *self.root() != self.saved
    }

    /// Whether the map painted for `node` differs from what was last written of it.
    pub fn map_is_unsaved(&self, node: &str) -> bool {
        match (self.maps.get(node), self.saved_maps.get(node)) {
            (Some(a), Some(b)) => !Arc::ptr_eq(a, b),
            (None, None) => false,
            _ => true,
        }
    }

    pub fn maps(&self) -> &PaintedMaps {
        &self.maps
    }

    /// Notes that the map painted for `node` was written to its file.
    pub fn map_saved(&mut self, node: &str) {
        match self.maps.get(node) {
            Some(map) => self.saved_maps.insert(node.to_string(), map.clone()),
            None => self.saved_maps.remove(node),
        };
    }

    /// Applies an edit to the graph and the painted maps together, as one undo step (binding
    /// an input to a file drops what was painted for it).
    pub fn edit_with_maps<R>(&mut self, f: impl FnOnce(&mut Graph, &mut PaintedMaps) -> R) -> R {
        self.coalescing = None;
        let before = self.snapshot();
        let result = f(&mut self.graph, &mut self.maps);
        if self.graph != before.graph || !same_maps(&self.maps, &before.maps) {
            self.push_undo(before);
            self.revision += 1;
        }
        result
    }

    /// One dab of a stroke on the map painted for `node` (made by `new` if there is none yet):
    /// dabs with the same `key`, until [`Document::end_coalescing`], undo as one.
    pub fn paint(
        &mut self,
        key: &str,
        node: &str,
        new: impl FnOnce() -> ImageData,
        dab: impl FnOnce(&mut ImageData),
    ) {
        if self.coalescing.as_deref() != Some(key) {
            self.record();
            self.coalescing = Some(key.to_string());
        }
        let map = self
            .maps
            .entry(node.to_string())
            .or_insert_with(|| Arc::new(new()));
        dab(Arc::make_mut(map));
        self.revision += 1;
    }

    pub fn revision(&self) -> u64 {
        self.revision
    }

    /// Which document this is (see [`Document::revision`] for which state of it).
    pub fn identity(&self) -> u64 {
        self.identity
    }

    /// The folder relative paths in the graph are resolved against.
    pub fn base_dir(&self) -> PathBuf {
        self.path
            .as_deref()
            .map_or_else(|| PathBuf::from("."), paths::folder_of)
    }

    /// "name.ron" with a mark when modified, for the window title.
    pub fn title(&self) -> String {
        let name = self
            .path
            .as_ref()
            .and_then(|p| p.file_name())
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "untitled".to_string());
        if self.is_modified() {
            format!("{name} (modified) - warpgraph")
        } else {
            format!("{name} - warpgraph")
        }
    }

    /// Applies an edit. Nothing is recorded if the edit leaves the graph as it was.
    pub fn edit<R>(&mut self, f: impl FnOnce(&mut Graph) -> R) -> R {
        self.coalescing = None;
        self.apply(f)
    }

    /// Applies one step of a continuous edit: steps with the same `key`, until
    /// [`Document::end_coalescing`] or another edit, undo as one.
    pub fn edit_coalesced<R>(&mut self, key: &str, f: impl FnOnce(&mut Graph) -> R) -> R {
        if self.coalescing.as_deref() == Some(key) {
            let before = self.graph.clone();
            let result = f(&mut self.graph);
            if self.graph != before {
                self.revision += 1;
            }
            return result;
        }
        let result = self.apply(f);
        self.coalescing = Some(key.to_string());
        result
    }

    pub fn end_coalescing(&mut self) {
        self.coalescing = None;
    }

    fn apply<R>(&mut self, f: impl FnOnce(&mut Graph) -> R) -> R {
        let before = self.graph.clone();
        let result = f(&mut self.graph);
        if self.graph != before {
            self.push_undo(Snapshot {
                graph: before,
                maps: self.maps.clone(),
                scope: self.scope.clone(),
            });
            self.revision += 1;
        }
        result
    }

    /// Records the present state as an undo step, before a change.
    fn record(&mut self) {
        self.push_undo(self.snapshot());
    }

    fn push_undo(&mut self, snapshot: Snapshot) {
        self.undo.push(snapshot);
        if self.undo.len() > UNDO_DEPTH {
            self.undo.remove(0);
        }
        self.redo.clear();
    }

    fn snapshot(&self) -> Snapshot {
        Snapshot {
            graph: self.graph.clone(),
            maps: self.maps.clone(),
            scope: self.scope.clone(),
        }
    }

    fn restore(&mut self, snapshot: Snapshot) -> Snapshot {
        let current = self.snapshot();
        self.graph = snapshot.graph;
        self.maps = snapshot.maps;
        self.scope = snapshot.scope;
        self.revision += 1;
        current
    }

    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }

    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }

    pub fn undo(&mut self) -> bool {
        self.coalescing = None;
        match self.undo.pop() {
            Some(previous) => {
                let current = self.restore(previous);
                self.redo.push(current);
                true
            }
            None => false,
        }
    }

    pub fn redo(&mut self) -> bool {
        self.coalescing = None;
        match self.redo.pop() {
            Some(next) => {
                let current = self.restore(next);
                self.undo.push(current);
                true
            }
            None => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use warpgraph_graph::{Literal, Node, ParamRef};

    fn doc() -> Document {
        let mut g = Graph::new();
        g.nodes.push(Node {
            id: "a".into(),
            kind: "blur".into(),
            position: (0.0, 0.0),
            params: Default::default(),
        });
        Document::new(g, None)
    }

    #[test]
    fn undo_and_redo_restore_each_state() {
        let mut d = doc();
        let original = d.graph.clone();
        d.edit(|g| {
            g.set_param(&ParamRef::new("a", "sigma"), Literal::Float(2.0))
                .unwrap()
        });
        let edited = d.graph.clone();
        assert!(d.is_modified());
        assert!(d.undo());
        assert_eq!(d.graph, original);
        assert!(!d.is_modified());
        assert!(d.redo());
        assert_eq!(d.graph, edited);
        assert!(!d.redo());
    }

    #[test]
    fn a_continuous_edit_undoes_in_one_step() {
        let mut d = doc();
        let original = d.graph.clone();
        for v in 1..10 {
            d.edit_coalesced("a.sigma", |g| {
                g.set_param(&ParamRef::new("a", "sigma"), Literal::Float(v as f64))
                    .unwrap()
            });
        }
        d.end_coalescing();
        d.edit_coalesced("a.sigma", |g| {
            g.set_param(&ParamRef::new("a", "sigma"), Literal::Float(20.0))
                .unwrap()
        });
        assert!(d.undo());
        assert_eq!(
            d.graph.node("a").unwrap().params["sigma"],
            Literal::Float(9.0)
        );
        assert!(d.undo());
        assert_eq!(d.graph, original);
    }

    #[test]
    fn a_stroke_undoes_in_one_step_and_leaves_the_earlier_map_untouched() {
        let mut d = doc();
        let blank = || ImageData::from_fn(4, 4, 1, |_, _| [1.0, 0.0, 0.0, 0.0]);
        d.paint("stroke", "a", blank, |m| m.pixels[0] = 0.5);
        d.end_coalescing();
        let after_first = d.maps()["a"].clone();
        for i in 1..4 {
            d.paint("stroke", "a", blank, |m| m.pixels[i] = 0.0);
        }
        assert!(d.is_modified(), "a painted map is an unsaved change");
        assert_eq!(d.maps()["a"].pixels[..4], [0.5, 0.0, 0.0, 0.0]);
        assert_eq!(
            after_first.pixels[..4],
            [0.5, 1.0, 1.0, 1.0],
            "copy on write"
        );
        assert!(d.undo());
        assert!(Arc::ptr_eq(&d.maps()["a"], &after_first));
        assert!(d.undo());
        assert!(d.maps().is_empty());
        assert!(!d.is_modified());
        assert!(d.redo());
        assert_eq!(d.maps()["a"].pixels[..2], [0.5, 1.0]);
        d.map_saved("a");
        assert!(!d.is_modified(), "written maps are saved");
    }

    #[test]
    fn an_edit_that_changes_nothing_is_not_recorded() {
        let mut d = doc();
        d.edit(|_| ());
        assert!(!d.can_undo());
    }
}
