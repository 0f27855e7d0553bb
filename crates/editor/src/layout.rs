//! Laying graphs out: left to right in topological layers, and free places for new nodes.

use std::collections::{BTreeMap, HashMap};

use egui::{Pos2, Rect, Vec2};
use petgraph::graph::{DiGraph, NodeIndex};
use warpgraph_graph::Graph;

/// Space between layers and between nodes of a layer (graph space).
const LAYER_GAP: f32 = 60.0;
const NODE_GAP: f32 = 24.0;
/// The size assumed for a node not drawn yet.
pub const DEFAULT_NODE_SIZE: Vec2 = Vec2::new(170.0, 90.0);

/// New positions for every node: each in the layer after its deepest input (longest path
/// from a source), layers left to right, nodes of a layer top to bottom ordered by where
/// their inputs are (the mean position of their sources, to keep wires short and
/// uncrossed), none overlapping. `sizes` are the drawn sizes; missing ones are assumed.
/// Delayed edges (into previous-frame nodes) are left out, so cycles through them do not
/// matter; a node on a true cycle keeps layer 0.
pub fn arrange(graph: &Graph, sizes: &HashMap<String, Vec2>) -> BTreeMap<String, Pos2> {
    let mut dag: DiGraph<&str, ()> = DiGraph::new();
    let index: HashMap<&str, NodeIndex> = graph
        .nodes
        .iter()
        .map(|n| (n.id.as_str(), dag.add_node(n.id.as_str())))
        .collect();
    for e in &graph.edges {
        if let (Some(&a), Some(&b)) = (
            index.get(e.from.node.as_str()),
            index.get(e.to.node.as_str()),
        ) && a != b
        {
            dag.update_edge(a, b, ());
        }
    }
    // A previous-frame node's input closes a loop: drop edges until the rest is acyclic.
    let order = loop {
        match petgraph::algo::toposort(&dag, None) {
            Ok(order) => break order,
            Err(cycle) => {
                let node = cycle.node_id();
                let edge = dag
                    .edges_directed(node, petgraph::Direction::Incoming)
                    .next()
                    .map(|e| petgraph::visit::EdgeRef::id(&e));
                match edge {
                    Some(edge) => {
                        dag.remove_edge(edge);
                    }
                    None => break dag.node_indices().collect(),
                }
            }
        }
    };
    let mut layer: HashMap<NodeIndex, usize> = HashMap::new();
    for &n in &order {
        let l = dag
            .neighbors_directed(n, petgraph::Direction::Incoming)
            .filter_map(|p| layer.get(&p))
            .map(|l| l + 1)
            .max()
            .unwrap_or(0);
        layer.insert(n, l);
    }
    // A source (a file input, a parameter map) sits just before its first consumer rather
    // than with all the other sources on the far left: it stays beside the stage it feeds.
    for &n in order.iter().rev() {
        let has_inputs = dag
            .neighbors_directed(n, petgraph::Direction::Incoming)
            .next()
            .is_some();
        let first_use = dag
            .neighbors_directed(n, petgraph::Direction::Outgoing)
            .filter_map(|c| layer.get(&c))
            .min()
            .copied();
        if !has_inputs && let Some(first) = first_use {
            layer.insert(n, first.saturating_sub(1));
        }
    }
    let layers = layer.values().max().map_or(0, |m| m + 1);
    let size_of = |id: &str| sizes.get(id).copied().unwrap_or(DEFAULT_NODE_SIZE);

    // Within a layer: by the mean vertical rank of the sources already placed, then by the
    // order in the file (stable for graphs without edges).
    let file_order: HashMap<&str, usize> = graph
        .nodes
        .iter()
        .enumerate()
        .map(|(i, n)| (n.id.as_str(), i))
        .collect();
    let mut rank: HashMap<NodeIndex, f32> = HashMap::new();
    let mut columns: Vec<Vec<NodeIndex>> = vec![Vec::new(); layers];
    for (&n, &l) in &layer {
        columns[l].push(n);
    }
    for column in &mut columns {
        let key = |n: &NodeIndex| {
            let sources: Vec<f32> = dag
                .neighbors_directed(*n, petgraph::Direction::Incoming)
                .filter_map(|p| rank.get(&p).copied())
                .collect();
            let mean = if sources.is_empty() {
                f32::MAX
            } else {
                sources.iter().sum::<f32>() / sources.len() as f32
            };
            (mean, file_order[dag[*n]])
        };
        column.sort_by(|a, b| {
            let (ka, kb) = (key(a), key(b));
            ka.0.total_cmp(&kb.0).then(ka.1.cmp(&kb.1))
        });
        for (i, n) in column.iter().enumerate() {
            rank.insert(*n, i as f32);
        }
    }

    // Columns as wide as their widest node, each centred vertically on the tallest column.
    let heights: Vec<f32> = columns
        .iter()
        .map(|c| {
            c.iter().map(|n| size_of(dag[*n]).y).sum::<f32>()
                + NODE_GAP * c.len().saturating_sub(1) as f32
        })
        .collect();
    let tallest = heights.iter().copied().fold(0.0, f32::max);
    let mut positions = BTreeMap::new();
    let mut x = 0.0;
    for (column, height) in columns.iter().zip(&heights) {
        let width = column
            .iter()
            .map(|n| size_of(dag[*n]).x)
            .fold(0.0, f32::max);
        let mut y = (tallest - height) / 2.0;
        for n in column {
            let id = dag[*n];
            positions.insert(id.to_string(), Pos2::new(x, y));
            y += size_of(id).y + NODE_GAP;
        }
        x += width + LAYER_GAP;
    }
    positions
}

/// Where a node of `size` goes near `wanted` without covering a drawn node: `wanted` itself
/// if free, else the nearest free place found below or to the right of it.
pub fn free_place(wanted: Pos2, size: Vec2, drawn: &[Rect]) -> Pos2 {
    let fits = |at: Pos2| {
        let rect = Rect::from_min_size(at, size).expand(NODE_GAP / 2.0);
        !drawn.iter().any(|r| r.intersects(rect))
    };
    if fits(wanted) {
        return wanted;
    }
    // Rings of growing distance, nearest first.
    let step = NODE_GAP;
    for ring in 1..200 {
        let d = ring as f32 * step;
        let mut candidates: Vec<Pos2> = Vec::new();
        for k in 0..=ring {
            let t = k as f32 * step;
            candidates.push(wanted + Vec2::new(t, d));
            candidates.push(wanted + Vec2::new(d, t));
        }
        candidates.sort_by(|a, b| (*a - wanted).length().total_cmp(&(*b - wanted).length()));
        if let Some(&at) = candidates.iter().find(|&&c| fits(c)) {
            return at;
        }
    }
    wanted
}

/// Pairs of drawn nodes that overlap.
pub fn overlaps(rects: &HashMap<String, Rect>) -> Vec<(String, String)> {
    let mut ids: Vec<&String> = rects.keys().collect();
    ids.sort();
    let mut out = Vec::new();
    for (i, a) in ids.iter().enumerate() {
        for b in &ids[i + 1..] {
            if rects[*a].intersects(rects[*b]) {
                out.push(((*a).clone(), (*b).clone()));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chain_with_branch() -> Graph {
        let text = r#"(version: 1, nodes: [
            (id: "a", kind: "k"), (id: "b", kind: "k"), (id: "c", kind: "k"), (id: "d", kind: "k")],
            edges: [(from: "a.o", to: "b.i"), (from: "a.o", to: "c.i"), (from: "b.o", to: "d.i"),
                    (from: "c.o", to: "d.j")])"#;
        Graph::from_ron(text, std::path::Path::new("t.ron")).unwrap()
    }

    #[test]
    fn layers_follow_the_longest_path_and_nothing_overlaps() {
        let g = chain_with_branch();
        let p = arrange(&g, &HashMap::new());
        assert!(p["a"].x < p["b"].x && p["b"].x == p["c"].x && p["c"].x < p["d"].x);
        let rects: HashMap<String, Rect> = p
            .iter()
            .map(|(id, at)| (id.clone(), Rect::from_min_size(*at, DEFAULT_NODE_SIZE)))
            .collect();
        assert!(overlaps(&rects).is_empty(), "{:?}", overlaps(&rects));
    }

    #[test]
    fn a_source_sits_just_before_the_node_it_feeds() {
        let text = r#"(version: 1, nodes: [
            (id: "a", kind: "k"), (id: "b", kind: "k"), (id: "c", kind: "k"), (id: "map", kind: "k")],
            edges: [(from: "a.o", to: "b.i"), (from: "b.o", to: "c.i"), (from: "map.o", to: "c.j")])"#;
        let g = Graph::from_ron(text, std::path::Path::new("t.ron")).unwrap();
        let p = arrange(&g, &HashMap::new());
        assert_eq!(p["map"].x, p["b"].x);
        assert!(p["a"].x < p["map"].x);
    }

    #[test]
    fn a_cycle_through_a_delayed_edge_still_lays_out() {
        let text = r#"(version: 1, nodes: [(id: "a", kind: "k"), (id: "b", kind: "k")],
            edges: [(from: "a.o", to: "b.i"), (from: "b.o", to: "a.i")])"#;
        let g = Graph::from_ron(text, std::path::Path::new("t.ron")).unwrap();
        let p = arrange(&g, &HashMap::new());
        assert_eq!(p.len(), 2);
        assert_ne!(p["a"], p["b"]);
    }

    #[test]
    fn a_new_node_goes_where_asked_when_free_and_beside_a_node_it_would_cover() {
        let drawn = [Rect::from_min_size(
            Pos2::new(0.0, 0.0),
            Vec2::new(100.0, 50.0),
        )];
        let free = Pos2::new(500.0, 500.0);
        assert_eq!(free_place(free, DEFAULT_NODE_SIZE, &drawn), free);
        let placed = free_place(Pos2::new(10.0, 10.0), DEFAULT_NODE_SIZE, &drawn);
        let rect = Rect::from_min_size(placed, DEFAULT_NODE_SIZE);
        assert!(!rect.intersects(drawn[0]), "{placed:?}");
        assert!(
            (placed - Pos2::new(10.0, 10.0)).length() < 200.0,
            "{placed:?}"
        );
    }
}
