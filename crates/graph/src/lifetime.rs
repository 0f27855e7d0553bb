//! Which node outputs an evaluation keeps, and which it frees once the nodes reading them
//! have run.
//!
//! Outputs are the cache that makes the next update incremental, but at 1600x1200 each
//! full-resolution tensor is 30 MB, and a pipeline holds many that only the next stage reads.
//! The policy: keep what the request asks for, what is read after the evaluation (files
//! written, previous-frame copies), and every output that a likely edit would need without
//! re-running the node that made it. Likely edits are changes at an **edit site**: a node
//! with parameters (a slider moved) or one that reads a file (an input replaced or painted).
//! Such an edit re-runs the edit site and what lies downstream; a reader R of port P needs
//! P's value without P's node re-running exactly when some edit site is upstream of R (or R
//! itself) but not upstream of P's node. Every other output is **transient**: no parameter
//! or input change can re-run its readers without re-running its node first.
//!
//! A structural edit (a new wire, a node added) or a newly requested port may still need a
//! freed output; the planner then runs its node again ([`crate::RunReason::OutputsFreed`]),
//! which gives the same values, so nothing downstream re-runs for it.

use std::collections::{BTreeSet, HashMap};

use crate::graph::{Graph, PortRef};

/// The output ports of `graph` (an acyclic evaluation graph) that an evaluation may free
/// once their readers have run. `keep` marks ports kept whatever reads them (those asked
/// for, the graph's declared outputs, those read after the evaluation); `ports` gives a
/// node's output ports; `is_edit_site` says which nodes a likely edit changes.
///
/// The analysis costs the node count times the edit sites' (over 64): with none (a one-shot
/// run) every port not kept is transient, and callers keep the sites few
/// (`Engine::set_edit_sites`), so that any graph is analysed and what it keeps is bounded
/// by what the sites read.
pub fn transient_ports<'g>(
    graph: &'g Graph,
    keep: impl Fn(&PortRef) -> bool,
    ports: impl Fn(&str) -> Vec<String>,
    is_edit_site: impl Fn(&str) -> bool,
) -> BTreeSet<PortRef> {
    let index: HashMap<&'g str, usize> = graph
        .nodes
        .iter()
        .enumerate()
        .map(|(i, node)| (node.id.as_str(), i))
        .collect();
    let sites: Vec<usize> = (0..graph.nodes.len())
        .filter(|&i| is_edit_site(&graph.nodes[i].id))
        .collect();
    let upstream_sites = upstream_site_sets(graph, &index, &sites);
    let words = sites.len().div_ceil(64);
    // Whether an edit site is upstream of (or is) `reader` but not upstream of `producer`.
    let edit_reaches_reader_alone = |reader: usize, producer: usize| {
        (0..words).any(|w| upstream_sites[reader][w] & !upstream_sites[producer][w] != 0)
    };
    let mut transient = BTreeSet::new();
    for (p, node) in graph.nodes.iter().enumerate() {
        for port in ports(&node.id) {
            let port = PortRef::new(node.id.clone(), port);
            if keep(&port) {
                continue;
            }
            let needed_by_an_edit = graph.edges.iter().any(|e| {
                e.from == port
                    && index
                        .get(e.to.node.as_str())
                        .is_none_or(|&r| edit_reaches_reader_alone(r, p))
            });
            if !needed_by_an_edit {
                transient.insert(port);
            }
        }
    }
    transient
}

/// For each node, the bit set of the edit sites (bit `k` for `sites[k]`) upstream of it,
/// itself included.
fn upstream_site_sets(
    graph: &Graph,
    index: &HashMap<&str, usize>,
    sites: &[usize],
) -> Vec<Vec<u64>> {
    let n = graph.nodes.len();
    let words = sites.len().div_ceil(64);
    let mut sources: Vec<Vec<usize>> = vec![Vec::new(); n];
    let mut indegree = vec![0usize; n];
    let mut readers: Vec<Vec<usize>> = vec![Vec::new(); n];
    for edge in &graph.edges {
        if let (Some(&from), Some(&to)) = (
            index.get(edge.from.node.as_str()),
            index.get(edge.to.node.as_str()),
        ) {
            sources[to].push(from);
            readers[from].push(to);
            indegree[to] += 1;
        }
    }
    let mut sets = vec![vec![0u64; words]; n];
    for (k, &site) in sites.iter().enumerate() {
        sets[site][k / 64] |= 1 << (k % 64);
    }
    if words == 0 {
        return sets;
    }
    // Kahn's order: a node's sources are complete before it is. Nodes on a cycle (which an
    // evaluation graph has not) keep only themselves and what reached them.
    let mut ready: Vec<usize> = (0..n).filter(|&i| indegree[i] == 0).collect();
    while let Some(i) = ready.pop() {
        for &s in &sources[i] {
            if s != i {
                let (from, to) = if s < i {
                    let (low, high) = sets.split_at_mut(i);
                    (&low[s], &mut high[0])
                } else {
                    let (low, high) = sets.split_at_mut(s);
                    (&high[0], &mut low[i])
                };
                for (word, bits) in to.iter_mut().zip(from) {
                    *word |= bits;
                }
            }
        }
        for &r in &readers[i] {
            indegree[r] -= 1;
            if indegree[r] == 0 {
                ready.push(r);
            }
        }
    }
    sets
}
