//! The proxy copy of a graph: the same computation at a fraction of the resolution.

mod common;

use common::{DIAMOND, catalog, graph};
use warpgraph_graph::proxy::{factor_for, full_id, proxy_id, proxy_port, with_proxy};
use warpgraph_graph::{Literal, PortRef};

const WITH_SINK: &str = r#"(
    version: 1,
    nodes: [
        (id: "load", kind: "load", params: {"path": "in.png"}),
        (id: "wide", kind: "box", params: {"radius": 24}),
        (id: "save", kind: "save", params: {"path": "out.png"}),
    ],
    edges: [
        (from: "load.image", to: "wide.input"),
        (from: "wide.output", to: "save.image"),
    ],
)"#;

#[test]
fn every_node_is_copied_and_wired_like_the_original() {
    let g = graph(DIAMOND);
    let proxied = with_proxy(&g, &catalog(), 0.25);
    // The graph itself is untouched, its copy beside it.
    assert_eq!(&proxied.nodes[..g.nodes.len()], &g.nodes[..]);
    assert_eq!(proxied.nodes.len(), 2 * g.nodes.len());
    for node in &g.nodes {
        let copy = proxied.node(&proxy_id(&node.id)).expect("copied");
        assert_eq!(copy.kind, node.kind);
        assert_eq!(full_id(&copy.id), Some(node.id.as_str()));
    }
    for edge in &g.edges {
        assert!(
            proxied
                .edges
                .iter()
                .any(|e| e.from == proxy_port(&edge.from) && e.to == proxy_port(&edge.to)),
            "{} -> {} has no copy",
            edge.from,
            edge.to
        );
    }
    assert_eq!(proxied.edges.len(), 2 * g.edges.len());
    // The copy's input reads the same file.
    assert_eq!(
        proxied.node("proxy/load").unwrap().params.get("path"),
        Some(&Literal::Str("in.png".into()))
    );
}

#[test]
fn lengths_in_pixels_shrink_with_the_resolution_within_their_range() {
    let proxied = with_proxy(&graph(DIAMOND), &catalog(), 0.25);
    let sigma = |id: &str| proxied.node(id).unwrap().params.get("sigma").cloned();
    // Set on the node: 3 px becomes 0.75; left at its default of 2 px: 0.5.
    assert_eq!(sigma("b"), Some(Literal::Float(3.0)));
    assert_eq!(sigma("proxy/b"), Some(Literal::Float(0.75)));
    assert_eq!(sigma("a"), None);
    assert_eq!(sigma("proxy/a"), Some(Literal::Float(0.5)));
    // Parameters not in pixels stay as they are (the mix's amount has no unit).
    let mix = proxied.node("proxy/mix").unwrap();
    assert!(mix.params.is_empty());
    // Whole numbers are rounded, and never go below the parameter's minimum.
    let radius = |factor: f64| {
        with_proxy(&graph(WITH_SINK), &catalog(), factor)
            .node("proxy/wide")
            .unwrap()
            .params
            .get("radius")
            .cloned()
    };
    assert_eq!(radius(0.25), Some(Literal::Int(6)));
    assert_eq!(radius(0.1), Some(Literal::Int(2)));
    assert_eq!(radius(1.0 / 64.0), Some(Literal::Int(1)));
}

#[test]
fn a_proxy_never_writes_a_file() {
    let proxied = with_proxy(&graph(WITH_SINK), &catalog(), 0.5);
    assert!(proxied.node("proxy/save").is_none());
    assert!(proxied.node("save").is_some());
    assert!(
        !proxied
            .edges
            .iter()
            .any(|e| e.to == PortRef::new("proxy/save", "image"))
    );
}

#[test]
fn the_factor_halves_until_the_image_is_small_enough() {
    // 1600x1200 (1.92 Mpx), a proxy above 1 Mpx of at most 0.25 Mpx: a quarter a side.
    assert_eq!(factor_for(1600 * 1200, 1 << 20, 1 << 18), Some(0.25));
    // 1200x1000 is above 1 Mpx; half a side gives 0.3 Mpx, a quarter 0.075.
    assert_eq!(factor_for(1200 * 1000, 1 << 20, 300_000), Some(0.5));
    // Small images have none.
    assert_eq!(factor_for(600 * 400, 1 << 20, 1 << 18), None);
}
