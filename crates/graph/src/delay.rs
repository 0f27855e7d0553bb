//! Delays: how a graph carries a value from one frame to the next. The `value` input of a
//! [`HostKind::Previous`] node is read one frame late, so an edge into it may close a loop
//! (a recursive filter over frames) while the graph that one evaluation runs, with those
//! edges left out, stays acyclic. Validation, editing and planning all see delayed edges
//! through here.

use crate::catalog::Catalog;
use crate::graph::{Edge, Graph, PortRef};
use crate::kind::{DELAYED_INPUT, HostKind};

/// Whether `edge` feeds a delayed input.
pub fn is_delayed(graph: &Graph, catalog: &Catalog, edge: &Edge) -> bool {
    is_delayed_input(graph, catalog, &edge.to)
}

/// Whether `port` is the `value` input of a previous-frame node.
pub fn is_delayed_input(graph: &Graph, catalog: &Catalog, port: &PortRef) -> bool {
    port.port == DELAYED_INPUT
        && graph
            .node(&port.node)
            .and_then(|n| catalog.get(&n.kind))
            .is_some_and(|k| k.host == Some(HostKind::Previous))
}

/// The graph one evaluation runs: every delayed edge left out.
pub fn within_frame(graph: &Graph, catalog: &Catalog) -> Graph {
    let mut within = graph.clone();
    within.edges.retain(|e| !is_delayed(graph, catalog, e));
    within
}

/// Each previous-frame node with the port its `value` comes from.
pub fn delayed_sources(graph: &Graph, catalog: &Catalog) -> Vec<(String, PortRef)> {
    graph
        .edges
        .iter()
        .filter(|e| is_delayed(graph, catalog, e))
        .map(|e| (e.to.node.clone(), e.from.clone()))
        .collect()
}
