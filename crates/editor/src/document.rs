//! The open graph: its file, whether it changed since it was saved, and undo/redo.
//!
//! Every edit goes through [`Document::edit`], which keeps a snapshot of the graph before the
//! edit (graphs are small, so whole snapshots are simpler and safer than inverse
//! operations). Continuous edits such as a slider drag share one snapshot: they pass the same
//! coalescing key until [`Document::end_coalescing`].

use std::path::{Path, PathBuf};

use warpgraph_graph::{Graph, GraphFileError};

/// How many snapshots undo keeps.
const UNDO_DEPTH: usize = 200;

pub struct Document {
    pub graph: Graph,
    pub path: Option<PathBuf>,
    /// The graph as it is on disk, to tell whether there are unsaved changes.
    saved: Graph,
    undo: Vec<Graph>,
    redo: Vec<Graph>,
    coalescing: Option<String>,
    /// Bumped by every change of `graph`, so that views know when to refresh.
    revision: u64,
}

impl Document {
    pub fn new(graph: Graph, path: Option<PathBuf>) -> Document {
        Document {
            saved: graph.clone(),
            graph,
            path,
            undo: Vec::new(),
            redo: Vec::new(),
            coalescing: None,
            revision: 1,
        }
    }

    pub fn open(path: &Path) -> Result<Document, GraphFileError> {
        Ok(Document::new(Graph::load(path)?, Some(path.to_path_buf())))
    }

    /// Writes the graph atomically to `path`, which becomes the document's file.
    pub fn save_as(&mut self, path: &Path) -> Result<(), GraphFileError> {
        self.graph.save(path)?;
        self.saved = self.graph.clone();
        self.path = Some(path.to_path_buf());
        Ok(())
    }

    pub fn is_modified(&self) -> bool {
        self.graph != self.saved
    }

    pub fn revision(&self) -> u64 {
        self.revision
    }

    /// The folder relative paths in the graph are resolved against.
    pub fn base_dir(&self) -> PathBuf {
        self.path
            .as_ref()
            .and_then(|p| p.parent())
            .filter(|p| !p.as_os_str().is_empty())
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from("."))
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
            self.undo.push(before);
            if self.undo.len() > UNDO_DEPTH {
                self.undo.remove(0);
            }
            self.redo.clear();
            self.revision += 1;
        }
        result
    }

    /// Replaces the whole graph as one undoable step (used when node positions change after a
    /// drag, which the graph view reports as a new graph).
    pub fn replace(&mut self, graph: Graph) {
        self.edit(|g| *g = graph);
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
                self.redo.push(std::mem::replace(&mut self.graph, previous));
                self.revision += 1;
                true
            }
            None => false,
        }
    }

    pub fn redo(&mut self) -> bool {
        self.coalescing = None;
        match self.redo.pop() {
            Some(next) => {
                self.undo.push(std::mem::replace(&mut self.graph, next));
                self.revision += 1;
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
    fn an_edit_that_changes_nothing_is_not_recorded() {
        let mut d = doc();
        d.edit(|_| ());
        assert!(!d.can_undo());
    }
}
