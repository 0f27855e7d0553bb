//! Evaluation planning: which nodes must run, in which order, for a set of requested nodes.
//!
//! Each node's last run is recorded with a fingerprint of its settings (kind and revision,
//! parameters, incoming edges) and the generation of every input it read. A node runs when
//! its outputs were never computed, when its fingerprint changed, or when an input now comes
//! from a different generation (its upstream node ran since). So a change re-runs the changed
//! node and what lies downstream of it, only as far as the requested nodes need, and an
//! evaluation with nothing changed runs nothing.

use std::collections::hash_map::DefaultHasher;
use std::collections::{BTreeMap, BTreeSet, HashMap, VecDeque};
use std::hash::{Hash, Hasher};

use crate::graph::Graph;

/// Why a node is in a plan.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum RunReason {
    /// Its outputs do not exist yet (first evaluation, new node, or invalidated).
    NotComputed,
    /// Its kind, parameters or incoming edges changed.
    SettingsChanged,
    /// The node feeding this input port produced new data.
    InputChanged {
        /// The input port whose data is new.
        port: String,
    },
    /// Nothing changed, but its outputs were freed after their last use
    /// ([`EvalState::free_output`]) and a node that runs, or the request, needs them again.
    /// They come out as before, so the node keeps its generation.
    OutputsFreed,
}

/// A node that runs in a plan, and why.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PlannedNode {
    /// The node's id.
    pub id: String,
    /// Why it runs (the first reason found).
    pub reason: RunReason,
}

/// The nodes to run, in topological order, and every node the request depends on.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Plan {
    /// The nodes that run, in topological order.
    pub run: Vec<PlannedNode>,
    /// All nodes the requested ones depend on (themselves included), in topological order.
    pub needed: Vec<String>,
}

impl Plan {
    /// Whether the node `id` runs in this plan.
    pub fn runs(&self, id: &str) -> bool {
        self.run.iter().any(|n| n.id == id)
    }

    /// The ids of the nodes that run, in order.
    pub fn run_ids(&self) -> Vec<&str> {
        self.run.iter().map(|n| n.id.as_str()).collect()
    }
}

/// Why a plan cannot be made.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// A requested id names no node of the graph.
    #[error("requested node `{0}` does not exist")]
    UnknownNode(String),
    /// The requested nodes and their ancestors hold a cycle; the id is a node it leaves
    /// unordered (on the cycle or downstream of it).
    #[error("the graph has a cycle through node `{0}`")]
    Cycle(String),
}

#[derive(Clone, Debug)]
struct NodeRecord {
    fingerprint: u64,
    generation: u64,
    /// Input port -> (source node, source generation it was computed from).
    inputs: BTreeMap<String, (String, u64)>,
    /// Its output ports computed, then freed to save memory.
    freed: BTreeSet<String>,
}

/// What the last evaluations computed, per node.
#[derive(Clone, Debug, Default)]
pub struct EvalState {
    records: HashMap<String, NodeRecord>,
    next_generation: u64,
}

/// Hashes what decides a node's result apart from its inputs' data: its kind and the kind's
/// revision, its parameters, which ports feed it, and `extra` (e.g. the revision of an image
/// loaded into an input node).
pub fn node_fingerprint(graph: &Graph, id: &str, kind_revision: u64, extra: u64) -> u64 {
    let mut h = DefaultHasher::new();
    if let Some(node) = graph.node(id) {
        node.kind.hash(&mut h);
        kind_revision.hash(&mut h);
        for (name, value) in &node.params {
            name.hash(&mut h);
            value.to_string().hash(&mut h);
        }
        let mut incoming: Vec<(&str, &str, &str)> = graph
            .edges
            .iter()
            .filter(|e| e.to.node == id)
            .map(|e| {
                (
                    e.to.port.as_str(),
                    e.from.node.as_str(),
                    e.from.port.as_str(),
                )
            })
            .collect();
        incoming.sort();
        incoming.hash(&mut h);
    }
    extra.hash(&mut h);
    h.finish()
}

impl EvalState {
    /// A state with nothing computed: every node runs at the first plan.
    pub fn new() -> Self {
        EvalState::default()
    }

    /// Plans the evaluation of `requested` nodes. `fingerprints` holds every node's current
    /// fingerprint (see [`node_fingerprint`]). Every output of a requested node counts as
    /// read: see [`EvalState::plan_reading`].
    pub fn plan(
        &self,
        graph: &Graph,
        fingerprints: &HashMap<String, u64>,
        requested: &[String],
    ) -> Result<Plan, PlanError> {
        self.plan_reading(graph, fingerprints, requested, |port| {
            requested.contains(&port.node)
        })
    }

    /// Plans the evaluation of `requested` nodes, of which the caller reads the ports `read`
    /// marks: a freed one of those runs its node again.
    pub fn plan_reading(
        &self,
        graph: &Graph,
        fingerprints: &HashMap<String, u64>,
        requested: &[String],
        read: impl Fn(&crate::graph::PortRef) -> bool,
    ) -> Result<Plan, PlanError> {
        let needed = needed_in_order(graph, requested)?;
        let mut will_run: BTreeSet<&str> = BTreeSet::new();
        let mut reasons: HashMap<&str, RunReason> = HashMap::new();
        for id in &needed {
            let reason = match self.records.get(id) {
                None => Some(RunReason::NotComputed),
                Some(record) if Some(&record.fingerprint) != fingerprints.get(id) => {
                    Some(RunReason::SettingsChanged)
                }
                Some(record) => graph
                    .edges
                    .iter()
                    .filter(|e| &e.to.node == id)
                    .find(|e| {
                        will_run.contains(e.from.node.as_str())
                            || record
                                .inputs
                                .get(&e.to.port)
                                .is_none_or(|(src, generation)| {
                                    src != &e.from.node || self.generation(src) != Some(*generation)
                                })
                    })
                    .map(|e| RunReason::InputChanged {
                        port: e.to.port.clone(),
                    }),
            };
            if let Some(reason) = reason {
                will_run.insert(id);
                reasons.insert(id, reason);
            }
        }
        // Consumers before producers: a node whose outputs were freed runs again when the
        // request or a node that runs reads them.
        for id in needed.iter().rev() {
            let Some(freed) = self.records.get(id).map(|r| &r.freed) else {
                continue;
            };
            if freed.is_empty() || will_run.contains(id.as_str()) {
                continue;
            }
            let read = freed
                .iter()
                .any(|port| read(&crate::graph::PortRef::new(id.clone(), port.clone())))
                || graph.edges.iter().any(|e| {
                    &e.from.node == id
                        && freed.contains(&e.from.port)
                        && will_run.contains(e.to.node.as_str())
                });
            if read {
                will_run.insert(id);
                reasons.insert(id, RunReason::OutputsFreed);
            }
        }
        let run = needed
            .iter()
            .filter_map(|id| {
                Some(PlannedNode {
                    id: id.clone(),
                    reason: reasons.remove(id.as_str())?,
                })
            })
            .collect();
        Ok(Plan { run, needed })
    }

    /// Records that a plan ran to completion.
    pub fn commit(&mut self, graph: &Graph, plan: &Plan, fingerprints: &HashMap<String, u64>) {
        for planned in &plan.run {
            if planned.reason == RunReason::OutputsFreed
                && let Some(record) = self.records.get_mut(&planned.id)
            {
                record.freed.clear();
                continue;
            }
            self.next_generation += 1;
            let generation = self.next_generation;
            let inputs = graph
                .edges
                .iter()
                .filter(|e| e.to.node == planned.id)
                .map(|e| {
                    let source_generation = self.generation(&e.from.node).unwrap_or(0);
                    (e.to.port.clone(), (e.from.node.clone(), source_generation))
                })
                .collect();
            self.records.insert(
                planned.id.clone(),
                NodeRecord {
                    fingerprint: fingerprints.get(&planned.id).copied().unwrap_or(0),
                    generation,
                    inputs,
                    freed: BTreeSet::new(),
                },
            );
        }
    }

    /// The generation of a node's current outputs, if it has any.
    pub fn generation(&self, id: &str) -> Option<u64> {
        self.records.get(id).map(|r| r.generation)
    }

    /// Forgets a node's outputs, so that it and everything downstream re-run.
    pub fn forget(&mut self, id: &str) {
        self.records.remove(id);
    }

    /// Records that a node's output `port` was freed (its data is as it was, but gone): the
    /// node runs again, as [`RunReason::OutputsFreed`], when the port is read.
    pub fn free_output(&mut self, id: &str, port: &str) {
        if let Some(record) = self.records.get_mut(id) {
            record.freed.insert(port.to_string());
        }
    }

    /// Forgets every node.
    pub fn forget_all(&mut self) {
        self.records.clear();
    }

    /// Drops records of nodes that are no longer in the graph.
    pub fn retain_nodes(&mut self, graph: &Graph) {
        self.records.retain(|id, _| graph.node(id).is_some());
    }
}

/// The requested nodes and all their ancestors, in a topological order that follows the
/// file's node order where the edges leave a choice.
fn needed_in_order(graph: &Graph, requested: &[String]) -> Result<Vec<String>, PlanError> {
    let position: HashMap<&str, usize> = graph
        .nodes
        .iter()
        .enumerate()
        .map(|(i, n)| (n.id.as_str(), i))
        .collect();
    let mut needed: BTreeSet<usize> = BTreeSet::new();
    let mut queue: VecDeque<&str> = VecDeque::new();
    for id in requested {
        let &i = position
            .get(id.as_str())
            .ok_or_else(|| PlanError::UnknownNode(id.clone()))?;
        if needed.insert(i) {
            queue.push_back(&graph.nodes[i].id);
        }
    }
    while let Some(id) = queue.pop_front() {
        for edge in graph.edges.iter().filter(|e| e.to.node == id) {
            if let Some(&i) = position.get(edge.from.node.as_str())
                && needed.insert(i)
            {
                queue.push_back(&graph.nodes[i].id);
            }
        }
    }
    // Kahn's algorithm over the needed nodes, always taking the earliest ready node.
    let mut indegree: BTreeMap<usize, usize> = needed.iter().map(|&i| (i, 0)).collect();
    let mut successors: BTreeMap<usize, Vec<usize>> = BTreeMap::new();
    for edge in &graph.edges {
        if let (Some(&a), Some(&b)) = (
            position.get(edge.from.node.as_str()),
            position.get(edge.to.node.as_str()),
        ) && needed.contains(&a)
            && needed.contains(&b)
        {
            *indegree.get_mut(&b).expect("needed node") += 1;
            successors.entry(a).or_default().push(b);
        }
    }
    let mut ready: BTreeSet<usize> = indegree
        .iter()
        .filter(|(_, d)| **d == 0)
        .map(|(i, _)| *i)
        .collect();
    let mut order = Vec::with_capacity(needed.len());
    while let Some(i) = ready.pop_first() {
        order.push(graph.nodes[i].id.clone());
        for &j in successors.get(&i).map(Vec::as_slice).unwrap_or(&[]) {
            let d = indegree.get_mut(&j).expect("needed node");
            *d -= 1;
            if *d == 0 {
                ready.insert(j);
            }
        }
    }
    if order.len() < needed.len() {
        let stuck = indegree
            .iter()
            .find(|(_, d)| **d > 0)
            .map(|(i, _)| graph.nodes[*i].id.clone())
            .unwrap_or_default();
        return Err(PlanError::Cycle(stuck));
    }
    Ok(order)
}

/// How reports say why a node ran: `not computed yet`, `input `image` changed`.
impl std::fmt::Display for RunReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RunReason::NotComputed => f.write_str("not computed yet"),
            RunReason::SettingsChanged => f.write_str("settings changed"),
            RunReason::InputChanged { port } => write!(f, "input `{port}` changed"),
            RunReason::OutputsFreed => f.write_str("outputs freed after use, needed again"),
        }
    }
}
