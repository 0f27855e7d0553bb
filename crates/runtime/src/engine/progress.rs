//! Watching an evaluation from another thread, and stopping it between nodes.
//!
//! An evaluation given a [`Progress`] submits each node's GPU work on its own and waits for
//! it before the next, so that a user interface sharing the device gets the queue between
//! nodes, the counts say how far it went, and [`Progress::cancel`] takes effect at the next
//! node boundary. Without one, an evaluation is submitted in fewer, larger parts (the
//! fastest; see `record`).

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// Shared between the evaluating thread and its watchers.
#[derive(Debug, Default)]
pub struct Progress {
    cancelled: AtomicBool,
    done: AtomicUsize,
    total: AtomicUsize,
    current: Mutex<String>,
}

impl Progress {
    /// Nothing done, nothing cancelled.
    pub fn new() -> Progress {
        Progress::default()
    }

    /// Asks the evaluation to stop at the next node boundary; it then fails with
    /// [`super::EngineError::Cancelled`], keeping the nodes that finished.
    pub fn cancel(&self) {
        self.cancelled.store(true, Ordering::Release);
    }

    /// Whether [`Progress::cancel`] was called.
    pub fn is_cancelled(&self) -> bool {
        self.cancelled.load(Ordering::Acquire)
    }

    /// Nodes finished and nodes planned to run.
    pub fn counts(&self) -> (usize, usize) {
        (
            self.done.load(Ordering::Acquire),
            self.total.load(Ordering::Acquire),
        )
    }

    /// The node being prepared or run, if any.
    pub fn current(&self) -> String {
        self.current.lock().map(|c| c.clone()).unwrap_or_default()
    }

    /// Nodes finished, nodes planned and the node being run, read together (a node
    /// boundary changes the first and the last at once).
    pub fn snapshot(&self) -> (usize, usize, String) {
        let current = self.current.lock();
        let (done, total) = self.counts();
        (done, total, current.map(|c| c.clone()).unwrap_or_default())
    }

    pub(super) fn start(&self, total: usize) {
        self.total.store(total, Ordering::Release);
        self.done.store(0, Ordering::Release);
    }

    pub(super) fn working_on(&self, node: &str) {
        if let Ok(mut current) = self.current.lock() {
            node.clone_into(&mut current);
        }
    }

    pub(super) fn finished(&self, nodes: usize) {
        self.done.store(nodes, Ordering::Release);
    }

    /// `nodes` finished, and `next` (if any) is the node run now.
    pub(super) fn advance(&self, nodes: usize, next: Option<&str>) {
        let current = self.current.lock();
        self.done.store(nodes, Ordering::Release);
        if let (Ok(mut current), Some(next)) = (current, next) {
            next.clone_into(&mut current);
        }
    }
}
