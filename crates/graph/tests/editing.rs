//! Structural edits as an editor makes them: connections refused for the right reason, and
//! copy, paste and delete keeping the graph valid.

mod common;

use common::{DIAMOND, catalog, graph};
use warpgraph_graph::edit::{self, EditError};
use warpgraph_graph::{PortRef, validate};

fn port(s: &str) -> PortRef {
    s.parse().unwrap()
}

#[test]
fn a_connection_of_mismatched_types_is_refused() {
    let mut g = graph(
        r#"(version: 1, nodes: [(id: "load", kind: "load"), (id: "l", kind: "luma"), (id: "b", kind: "blur")],
        edges: [(from: "load.image", to: "l.input")])"#,
    );
    let err = edit::connect(&mut g, &catalog(), &port("l.output"), &port("b.input")).unwrap_err();
    assert!(matches!(err, EditError::TypeMismatch { .. }), "{err}");
    assert_eq!(
        err.to_string(),
        "cannot connect `l.output` (Scalar) to `b.input` (Color): the types differ"
    );
}

#[test]
fn a_second_writer_on_an_input_is_refused() {
    let mut g = graph(DIAMOND);
    let err = edit::connect(&mut g, &catalog(), &port("load.image"), &port("c.input")).unwrap_err();
    assert_eq!(
        err,
        EditError::InputTaken {
            to: port("c.input"),
            by: port("b.output")
        }
    );
}

#[test]
fn a_connection_that_would_close_a_cycle_is_refused() {
    let mut g = graph(DIAMOND);
    edit::disconnect(&mut g, &port("load.image"), &port("a.input"));
    let err = edit::connect(&mut g, &catalog(), &port("c.output"), &port("a.input")).unwrap_err();
    assert!(matches!(err, EditError::WouldCycle { .. }), "{err}");
    edit::connect(&mut g, &catalog(), &port("load.image"), &port("a.input")).unwrap();
    assert!(validate(&g, &catalog()).is_empty());
}

#[test]
fn copy_and_paste_give_fresh_ids_and_keep_inner_edges() {
    let mut g = graph(DIAMOND);
    let part = edit::extract(&g, &["a".to_string(), "b".to_string()]);
    assert_eq!(part.edges.len(), 1);
    let ids = edit::insert(&mut g, &part, (30.0, 30.0));
    assert_eq!(ids, vec!["a_2".to_string(), "b_2".to_string()]);
    assert!(
        g.edges
            .iter()
            .any(|e| e.from == port("a_2.output") && e.to == port("b_2.input"))
    );
    assert_eq!(g.node("a_2").unwrap().params, g.node("a").unwrap().params);
}

#[test]
fn added_nodes_get_unique_ids_and_deleting_removes_their_edges() {
    let mut g = graph(DIAMOND);
    let id = edit::add_node(&mut g, &catalog(), "blur", (0.0, 0.0)).unwrap();
    assert_eq!(id, "blur");
    let id2 = edit::add_node(&mut g, &catalog(), "blur", (0.0, 0.0)).unwrap();
    assert_eq!(id2, "blur_2");
    edit::delete(&mut g, &["side".to_string()]);
    assert!(
        g.edges
            .iter()
            .all(|e| e.from.node != "side" && e.to.node != "side")
    );
}
