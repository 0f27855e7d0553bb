//! Graph files: saving what was loaded gives the same bytes, and load-save-load gives an
//! equal graph.

mod common;

use std::path::Path;

use common::{DIAMOND, graph};
use warpgraph_graph::{Edge, Graph, Literal, Node, ParamRef};

#[test]
fn load_save_load_gives_an_equal_graph() {
    let first = graph(DIAMOND);
    let text = first.to_ron().unwrap();
    let second = Graph::from_ron(&text, Path::new("saved.ron")).unwrap();
    assert_eq!(first, second);
}

#[test]
fn saving_a_file_warpgraph_wrote_gives_the_same_bytes() {
    let written = graph(DIAMOND).to_ron().unwrap();
    let rewritten = Graph::from_ron(&written, Path::new("saved.ron"))
        .unwrap()
        .to_ron()
        .unwrap();
    assert_eq!(written, rewritten);
}

#[test]
fn every_value_type_survives_a_round_trip() {
    let mut g = Graph::new();
    g.description = "all the literal types".into();
    let mut node = Node {
        id: "n".into(),
        kind: "mix".into(),
        position: (12.5, -3.0),
        params: Default::default(),
    };
    node.params.insert("f".into(), Literal::Float(0.1));
    node.params.insert("whole".into(), Literal::Float(2.0));
    node.params.insert("tiny".into(), Literal::Float(1e-7));
    node.params.insert("i".into(), Literal::Int(-4));
    node.params.insert("b".into(), Literal::Bool(true));
    node.params
        .insert("s".into(), Literal::Str("a \"quoted\" path/ü.png".into()));
    node.params
        .insert("v".into(), Literal::List(vec![0.25, 1.0, -2.0, 1e10]));
    g.nodes.push(node);
    g.edges.push(Edge {
        from: "a.out".parse().unwrap(),
        to: "n.a".parse().unwrap(),
    });
    g.parameters.push(warpgraph_graph::ExposedParam {
        name: "f".into(),
        targets: vec![ParamRef::new("n", "f")],
        description: String::new(),
    });
    let text = g.to_ron().unwrap();
    let back = Graph::from_ron(&text, Path::new("x.ron")).unwrap();
    assert_eq!(g, back, "{text}");
    // Floats keep their decimal point so that they are read back as floats.
    assert!(text.contains("\"whole\": 2.0"), "{text}");
    assert_eq!(back.to_ron().unwrap(), text);
}

#[test]
fn saved_files_are_written_atomically_and_read_back() {
    let dir = std::env::temp_dir().join(format!("warpgraph-graph-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("g.ron");
    let g = graph(DIAMOND);
    g.save(&path).unwrap();
    assert_eq!(Graph::load(&path).unwrap(), g);
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .filter(|n| n != "g.ron")
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn removing_a_node_removes_what_refers_to_it() {
    let mut g = graph(DIAMOND);
    g.remove_node("b");
    assert!(g.node("b").is_none());
    assert!(
        g.edges
            .iter()
            .all(|e| e.from.node != "b" && e.to.node != "b")
    );
    assert!(g.exposed("sigma").is_none());
}

#[test]
fn frames_with_comments_survive_a_round_trip_and_removing_a_node_updates_them() {
    let mut g = graph(DIAMOND);
    let ids: Vec<String> = g.nodes.iter().take(2).map(|n| n.id.clone()).collect();
    g.frames.push(warpgraph_graph::Frame {
        label: "first two".into(),
        nodes: ids.clone(),
        color: (0.2, 0.4, 0.6),
        comment: "a note\non two lines".into(),
    });
    g.frames.push(warpgraph_graph::Frame {
        label: "only the first".into(),
        nodes: vec![ids[0].clone()],
        color: (0.5, 0.5, 0.5),
        comment: String::new(),
    });
    let text = g.to_ron().unwrap();
    assert_eq!(
        text.matches("comment:").count(),
        1,
        "an empty comment is not written: {text}"
    );
    let back = Graph::from_ron(&text, Path::new("framed.ron")).unwrap();
    assert_eq!(back, g);

    g.remove_node(&ids[0]);
    assert_eq!(g.frames.len(), 1, "a frame left empty goes");
    assert_eq!(g.frames[0].nodes, [ids[1].clone()]);
}
