//! Every graph in graphs/ validates against the project's node kinds, and saving it back
//! gives an equal graph.

use std::path::Path;

use warpgraph_graph::{Graph, validate};
use warpgraph_runtime::{LibraryPaths, NodeLibrary, testing::checkout};

#[test]
fn every_shipped_graph_is_valid_and_round_trips() {
    let root = checkout();
    let library = NodeLibrary::load(&LibraryPaths::project(&root));
    let mut count = 0;
    for entry in std::fs::read_dir(root.join("graphs")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "ron") {
            continue;
        }
        count += 1;
        let graph = Graph::load(&path).unwrap_or_else(|e| panic!("{e}"));
        let diagnostics = validate(&graph, library.catalog());
        assert!(
            diagnostics.is_empty(),
            "{}:\n{}",
            path.display(),
            diagnostics
                .iter()
                .map(|d| d.to_string())
                .collect::<Vec<_>>()
                .join("\n")
        );
        let text = graph.to_ron().unwrap();
        assert_eq!(
            Graph::from_ron(&text, Path::new("saved.ron")).unwrap(),
            graph,
            "{}",
            path.display()
        );
        // Inputs the graph names exist, so the graph runs as shipped.
        for node in &graph.nodes {
            if let Some(warpgraph_graph::Literal::Str(p)) = node.params.get("path")
                && library
                    .kind(&node.kind)
                    .is_some_and(|k| k.host == Some(warpgraph_graph::HostKind::ImageInput))
                && !p.is_empty()
            {
                let file = path.parent().unwrap().join(p);
                assert!(
                    file.is_file(),
                    "{}: node `{}` reads missing {}",
                    path.display(),
                    node.id,
                    file.display()
                );
            }
        }
    }
    assert!(count >= 1);
}
