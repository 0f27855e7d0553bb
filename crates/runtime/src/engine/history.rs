//! State across evaluations: what previous-frame nodes (`HostKind::Previous`) output. When
//! the frame advances by one, each such node keeps a copy of what its `value` input held
//! in the evaluation just done, and outputs it during the next frame; any other change of
//! frame (a jump, a rewind, no frame at all) forgets it, and the node outputs its `initial`
//! input instead. The copies are the engine's own textures (outputs are rewritten in place
//! by the next evaluation), taken from the pool and counted in its budget.

use std::collections::HashMap;
use std::sync::Arc;

use warpgraph_graph::delay;

use super::{Engine, EngineError};
use crate::pool::GpuTexture;

/// What the previous-frame nodes hold.
#[derive(Default)]
pub(super) struct History {
    /// The frame of the last evaluation, as the caller said.
    frame: Option<i64>,
    /// Per previous-frame node, its `value` at that frame.
    held: HashMap<String, Arc<GpuTexture>>,
    /// Bumped per node whenever what it holds changes, so that it and what depends on it
    /// re-run.
    revisions: HashMap<String, u64>,
}

impl History {
    pub(super) fn revision(&self, node: &str) -> u64 {
        self.revisions.get(node).copied().unwrap_or(0)
    }

    pub(super) fn held(&self, node: &str) -> Option<&Arc<GpuTexture>> {
        self.held.get(node)
    }

    pub(super) fn bytes(&self) -> (u64, usize) {
        (
            self.held.values().map(|t| t.desc.bytes()).sum(),
            self.held.len(),
        )
    }

    pub(super) fn nodes(&self) -> impl Iterator<Item = String> + '_ {
        self.held.keys().cloned()
    }
}

impl Engine {
    /// Whether the graph has previous-frame nodes (inside groups too): each frame's outputs
    /// then depend on the frames before it.
    pub fn carries_history(&self) -> bool {
        !delay::delayed_sources(&self.flat(), self.library.catalog()).is_empty()
    }

    /// Says which frame the next evaluation is. The frame after the last one (n + 1 after
    /// n) carries the previous-frame nodes' values over; the same frame changes nothing
    /// (an edit re-evaluated); anything else starts over from their `initial` inputs.
    pub fn set_frame(&mut self, frame: Option<i64>) -> Result<(), EngineError> {
        let last = self.history.frame;
        if frame == last && frame.is_some() {
            return Ok(());
        }
        let consecutive = matches!((last, frame), (Some(a), Some(b)) if b == a + 1);
        if consecutive {
            self.carry_history()?;
        } else {
            self.forget_history();
        }
        self.history.frame = frame;
        Ok(())
    }

    /// Copies each previous-frame node's `value`, as the last evaluation left it, into the
    /// texture the node outputs from during the next frame.
    fn carry_history(&mut self) -> Result<(), EngineError> {
        // Previous-frame nodes inside groups carry their values too.
        let sources = delay::delayed_sources(&self.flat(), self.library.catalog());
        let mut encoder = self
            .gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("warpgraph frame history"),
            });
        let mut copies = 0;
        let mut kept: Vec<String> = Vec::new();
        for (node, source) in sources {
            let Some(from) = self
                .outputs
                .get(&source.node)
                .and_then(|o| o.get(&source.port))
                .cloned()
            else {
                continue;
            };
            let reusable = self
                .history
                .held
                .get(&node)
                .filter(|t| t.desc == from.desc)
                .cloned();
            let to = match reusable {
                Some(t) => t,
                None => {
                    if let Some(old) = self.history.held.remove(&node) {
                        self.pool.release(old);
                    }
                    self.acquire(from.desc, &format!("{node} history"), &node)?
                }
            };
            super::record::record_copy(&mut encoder, &from, &to);
            copies += 1;
            self.history.held.insert(node.clone(), to);
            *self.history.revisions.entry(node.clone()).or_default() += 1;
            kept.push(node);
        }
        // Nodes whose value was not computed have nothing to carry.
        let dropped: Vec<String> = self
            .history
            .held
            .keys()
            .filter(|n| !kept.contains(n))
            .cloned()
            .collect();
        for node in dropped {
            self.drop_history_of(&node);
        }
        if copies > 0 {
            self.gpu.submit(encoder.finish());
        }
        Ok(())
    }

    /// After a failed evaluation, whose outputs may be partly written: nothing of it is
    /// carried to the next frame, which starts over from the `initial` inputs.
    pub(super) fn break_history(&mut self) {
        self.forget_history();
        self.history.frame = None;
    }

    /// Forgets every previous-frame node's value.
    fn forget_history(&mut self) {
        let nodes: Vec<String> = self.history.held.keys().cloned().collect();
        for node in nodes {
            self.drop_history_of(&node);
        }
    }

    pub(super) fn drop_history_of(&mut self, node: &str) {
        if let Some(texture) = self.history.held.remove(node) {
            self.pool.release(texture);
        }
        *self.history.revisions.entry(node.to_string()).or_default() += 1;
    }
}
