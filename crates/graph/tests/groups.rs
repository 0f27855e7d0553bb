//! Groups: graphs used as node kinds, validated as one node, flattened for evaluation, made
//! from a selection and taken apart again.

mod common;

use std::collections::BTreeSet;

use common::{DIAMOND, catalog, graph};
use warpgraph_graph::group::{self, GroupDef};
use warpgraph_graph::validate::has_errors;
use warpgraph_graph::{Graph, Literal, ParamValue, PortRef, PortType, Problem, validate};

/// A graph that blurs twice inside a group `soften` defined in the file, exposing the
/// second blur's sigma as `strength` (held at 4 inside).
const WITH_GROUP: &str = r#"(
    version: 1,
    nodes: [
        (id: "load", kind: "load", params: {"path": "in.png"}),
        (id: "soft", kind: "soften", params: {"strength": 7.0}),
        (id: "after", kind: "blur"),
    ],
    edges: [
        (from: "load.image", to: "soft.image"),
        (from: "soft.result", to: "after.input"),
    ],
    outputs: [(name: "out", port: "after.output"), (name: "soft", port: "soft.result")],
    groups: {
        "soften": (
            version: 1,
            description: "two blurs",
            nodes: [
                (id: "in", kind: "load"),
                (id: "first", kind: "blur"),
                (id: "second", kind: "blur", params: {"sigma": 4.0}),
            ],
            edges: [
                (from: "in.image", to: "first.input"),
                (from: "first.output", to: "second.input"),
            ],
            inputs: [(name: "image", node: "in")],
            outputs: [(name: "result", port: "second.output")],
            parameters: [(name: "strength", targets: ["second.sigma"])],
        ),
    },
)"#;

fn edge_set(graph: &Graph) -> BTreeSet<(String, String)> {
    graph
        .edges
        .iter()
        .map(|e| (e.from.to_string(), e.to.to_string()))
        .collect()
}

#[test]
fn a_group_defined_in_the_graph_is_a_node_kind_with_its_ports_and_parameters() {
    let g = graph(WITH_GROUP);
    assert_eq!(validate(&g, &catalog()), vec![]);
    let base = catalog();
    let scoped = group::scope(&base, &g);
    assert!(scoped.errors.is_empty());
    let kind = scoped.catalog.get("soften").expect("the group is a kind");
    assert_eq!(kind.category, group::CATEGORY);
    assert_eq!(kind.description, "two blurs");
    assert_eq!(kind.inputs.len(), 1);
    assert_eq!(
        (kind.inputs[0].name.as_str(), kind.inputs[0].ty),
        ("image", PortType::Color)
    );
    assert_eq!(
        (kind.outputs[0].name.as_str(), kind.outputs[0].ty),
        ("result", PortType::Color)
    );
    let strength = kind.param("strength").expect("exposed parameter");
    assert_eq!(
        strength.value.default_value(),
        ParamValue::Float(4.0),
        "defaults to the value inside"
    );
    // The range is the inner parameter's: blur's sigma allows at most 100.
    let mut bad = g.clone();
    bad.node_mut("soft")
        .unwrap()
        .params
        .insert("strength".into(), Literal::Float(500.0));
    assert!(has_errors(&validate(&bad, &catalog())));
}

#[test]
fn flattening_puts_the_groups_nodes_in_its_place_under_prefixed_ids() {
    let g = graph(WITH_GROUP);
    let flat = group::flatten(&g, &catalog()).expect("flattens");
    let ids: Vec<&str> = flat.graph.nodes.iter().map(|n| n.id.as_str()).collect();
    assert_eq!(ids, ["load", "soft/first", "soft/second", "after"]);
    assert_eq!(
        edge_set(&flat.graph),
        [
            ("load.image", "soft/first.input"),
            ("soft/first.output", "soft/second.input"),
            ("soft/second.output", "after.input"),
        ]
        .iter()
        .map(|(a, b)| (a.to_string(), b.to_string()))
        .collect()
    );
    // The value set on the group node reaches the node inside.
    assert_eq!(
        flat.graph.node("soft/second").unwrap().params["sigma"],
        Literal::Float(7.0)
    );
    assert_eq!(
        flat.port(&PortRef::new("soft", "result")),
        PortRef::new("soft/second", "output")
    );
    assert_eq!(
        flat.graph.output("soft").unwrap().port,
        PortRef::new("soft/second", "output")
    );
    assert!(flat.graph.groups.is_empty());
    // The flat graph is for evaluation only: its ids could not be written in a file.
    assert!(
        validate(&flat.graph, &catalog())
            .iter()
            .all(|d| matches!(&d.problem, Problem::InvalidNodeId { node } if node.contains('/')))
    );
}

#[test]
fn groups_nest_and_flatten_recursively() {
    let mut g = graph(WITH_GROUP);
    // `twice` runs `soften` (defined beside it) twice in a row.
    let twice = graph(
        r#"(
        version: 1,
        nodes: [
            (id: "in", kind: "load"),
            (id: "a", kind: "soften"),
            (id: "b", kind: "soften", params: {"strength": 1.5}),
        ],
        edges: [(from: "in.image", to: "a.image"), (from: "a.result", to: "b.image")],
        inputs: [(name: "image", node: "in")],
        outputs: [(name: "result", port: "b.result")],
    )"#,
    );
    g.groups.insert("twice".into(), twice);
    g.node_mut("soft").unwrap().kind = "twice".into();
    g.node_mut("soft").unwrap().params.clear();
    assert_eq!(validate(&g, &catalog()), vec![]);
    let flat = group::flatten(&g, &catalog()).expect("flattens");
    let ids: Vec<&str> = flat.graph.nodes.iter().map(|n| n.id.as_str()).collect();
    assert_eq!(
        ids,
        [
            "load",
            "soft/a/first",
            "soft/a/second",
            "soft/b/first",
            "soft/b/second",
            "after"
        ]
    );
    assert!(edge_set(&flat.graph).contains(&(
        "soft/a/second.output".to_string(),
        "soft/b/first.input".to_string()
    )));
    assert_eq!(
        flat.graph.node("soft/b/second").unwrap().params["sigma"],
        Literal::Float(1.5)
    );
    assert_eq!(
        flat.port(&PortRef::new("soft", "result")),
        PortRef::new("soft/b/second", "output")
    );
}

#[test]
fn a_group_that_uses_itself_is_refused() {
    let mut g = graph(WITH_GROUP);
    let soften = g.groups.get_mut("soften").unwrap();
    soften.node_mut("first").unwrap().kind = "soften".into();
    let problems: Vec<Problem> = validate(&g, &catalog())
        .into_iter()
        .map(|d| d.problem)
        .collect();
    assert!(
        matches!(&problems[0], Problem::BadGroup { group, .. } if group == "soften"),
        "{problems:?}"
    );
    assert!(group::flatten(&g, &catalog()).is_err());
}

#[test]
fn a_group_may_not_take_a_kinds_name() {
    let mut g = graph(WITH_GROUP);
    let soften = g.groups.remove("soften").unwrap();
    g.groups.insert("blur".into(), soften);
    let text: Vec<String> = validate(&g, &catalog())
        .iter()
        .map(|d| d.to_string())
        .collect();
    assert!(
        text.iter()
            .any(|t| t.contains("group `blur`") && t.contains("already")),
        "{text:?}"
    );
}

#[test]
fn an_unconnected_optional_group_input_drops_out() {
    let mut g = graph(WITH_GROUP);
    g.groups.get_mut("soften").unwrap().inputs[0].optional = true;
    g.edges.retain(|e| e.to.node != "soft");
    // `first` requires its input, so the group graph itself is refused.
    assert!(has_errors(&validate(&g, &catalog())));
    // An optional input may feed only optional inputs: mix's mask.
    let mut g = graph(WITH_GROUP);
    let soften = g.groups.get_mut("soften").unwrap();
    *soften = graph(
        r#"(
        version: 1,
        nodes: [(id: "m", kind: "load_mask"), (id: "a", kind: "load", params: {"path": "x.png"}),
                (id: "mx", kind: "mix")],
        edges: [(from: "m.image", to: "mx.mask"), (from: "a.image", to: "mx.a"),
                (from: "a.image", to: "mx.b")],
        inputs: [(name: "image", node: "m", optional: true)],
        outputs: [(name: "result", port: "mx.output")],
    )"#,
    );
    g.node_mut("soft").unwrap().params.clear();
    g.edges.retain(|e| e.to.node != "soft");
    assert_eq!(validate(&g, &catalog()), vec![]);
    let flat = group::flatten(&g, &catalog()).expect("flattens");
    assert!(
        flat.graph.node("soft/m").is_none(),
        "the unfed input is gone"
    );
    assert!(
        !flat.graph.edges.iter().any(|e| e.from.node == "soft/m"),
        "with its edges"
    );
}

#[test]
fn a_graph_with_groups_saves_and_loads_back_the_same() {
    let g = graph(WITH_GROUP);
    let text = g.to_ron().unwrap();
    assert!(text.contains("groups:"));
    let back = Graph::from_ron(&text, std::path::Path::new("x.ron")).unwrap();
    assert_eq!(back, g);
    assert_eq!(back.to_ron().unwrap(), text);
}

#[test]
fn a_group_file_resolves_its_input_paths_from_its_own_folder() {
    let mut inner = graph(
        r#"(
        version: 1,
        nodes: [(id: "tex", kind: "load", params: {"path": "textures/noise.png"}),
                (id: "b", kind: "blur")],
        edges: [(from: "tex.image", to: "b.input")],
        outputs: [(name: "result", port: "b.output")],
    )"#,
    );
    inner.description = "a blurred texture".into();
    let def = GroupDef::new(inner, Some("/library/groups".into()));
    let mut catalog = catalog();
    let kind = group::group_kind("noise", def, &catalog, std::path::Path::new("x.graph.ron"))
        .expect("a kind");
    assert!(kind.inputs.is_empty());
    catalog.insert(kind);
    let user = graph(r#"(version: 1, nodes: [(id: "n", kind: "noise")])"#);
    let flat = group::flatten(&user, &catalog).unwrap();
    assert_eq!(
        flat.graph.node("n/tex").unwrap().params["path"],
        Literal::Str("/library/groups/textures/noise.png".into())
    );
}

/// The nodes of a flat graph under their ids inside the group, with kinds and values.
fn without_prefix(graph: &Graph, prefix: &str) -> BTreeSet<String> {
    graph
        .nodes
        .iter()
        .map(|n| {
            let id = n.id.strip_prefix(prefix).unwrap_or(&n.id);
            format!("{id} {} {:?}", n.kind, n.params)
        })
        .collect()
}

#[test]
fn collapsing_a_selection_keeps_what_the_graph_computes() {
    let original = graph(DIAMOND);
    let mut g = original.clone();
    let ids: Vec<String> = ["a", "b", "c"].iter().map(|s| s.to_string()).collect();
    let node = group::collapse(&mut g, &catalog(), &ids).expect("collapses");
    assert_eq!(node, "group");
    assert_eq!(validate(&g, &catalog()), vec![]);
    assert!(g.node("a").is_none() && g.node("group").is_some());
    let def = &g.groups["group"];
    assert_eq!(def.inputs.len(), 1);
    assert_eq!(
        def.outputs.len(),
        1,
        "c.output is read by mix and by `chain`"
    );
    // sigma is shared by the three blurs, so each is exposed under its node.
    let exposed: Vec<&str> = def.parameters.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(exposed, ["a_sigma", "b_sigma", "c_sigma"]);
    // The graph's exposed `sigma` now sets the group's.
    assert_eq!(
        g.exposed("sigma").unwrap().targets[0].to_string(),
        "group.b_sigma"
    );
    assert_eq!(g.output("chain").unwrap().port.node, "group");

    // Flattened, it is the original graph with the selection under `group/`.
    let flat = group::flatten(&g, &catalog()).unwrap();
    assert_eq!(
        without_prefix(&flat.graph, "group/"),
        without_prefix(&original, "")
    );
    let renamed: BTreeSet<(String, String)> = edge_set(&flat.graph)
        .into_iter()
        .map(|(a, b)| (a.replace("group/", ""), b.replace("group/", "")))
        .collect();
    assert_eq!(renamed, edge_set(&original));
    assert_eq!(
        flat.graph.output("chain").unwrap().port.to_string(),
        "group/c.output"
    );
    assert_eq!(
        flat.graph.exposed("sigma").unwrap().targets[0].to_string(),
        "group/b.sigma"
    );
}

#[test]
fn group_then_ungroup_gives_the_graph_back() {
    let original = graph(DIAMOND);
    for selection in [
        vec!["a", "b", "c"],
        vec!["b"],
        vec!["side", "mix"],
        vec!["a", "side"],
    ] {
        let mut g = original.clone();
        let ids: Vec<String> = selection.iter().map(|s| s.to_string()).collect();
        let node = group::collapse(&mut g, &catalog(), &ids).expect("collapses");
        let back = group::ungroup(&mut g, &catalog(), &node).expect("ungroups");
        assert_eq!(back.len(), selection.len());
        assert!(g.groups.is_empty(), "the unused definition goes");
        assert_eq!(
            without_prefix(&g, ""),
            without_prefix(&original, ""),
            "{selection:?}"
        );
        assert_eq!(edge_set(&g), edge_set(&original), "{selection:?}");
        for n in &original.nodes {
            let p = g.node(&n.id).unwrap().position;
            assert!(
                (p.0 - n.position.0).abs() < 1e-3 && (p.1 - n.position.1).abs() < 1e-3,
                "{selection:?}: {} moved",
                n.id
            );
        }
        let outputs: BTreeSet<String> = g
            .outputs
            .iter()
            .map(|o| format!("{} {}", o.name, o.port))
            .collect();
        let expected: BTreeSet<String> = original
            .outputs
            .iter()
            .map(|o| format!("{} {}", o.name, o.port))
            .collect();
        assert_eq!(outputs, expected);
        assert_eq!(g.parameters, original.parameters);
        assert_eq!(validate(&g, &catalog()), vec![]);
    }
}

#[test]
fn ungrouping_applies_the_values_set_on_the_group_node() {
    let mut g = graph(WITH_GROUP);
    let ids = group::ungroup(&mut g, &catalog(), "soft").expect("ungroups");
    assert_eq!(ids, ["first", "second"]);
    assert_eq!(
        g.node("second").unwrap().params["sigma"],
        Literal::Float(7.0)
    );
    assert!(edge_set(&g).contains(&("load.image".into(), "first.input".into())));
    assert!(edge_set(&g).contains(&("second.output".into(), "after.input".into())));
    assert_eq!(g.output("soft").unwrap().port.to_string(), "second.output");
    assert!(g.groups.is_empty());
    assert_eq!(validate(&g, &catalog()), vec![]);
}

#[test]
fn a_graph_input_cannot_go_into_a_group() {
    let mut g = graph(DIAMOND);
    g.inputs.push(warpgraph_graph::GraphInput {
        name: "image".into(),
        node: "load".into(),
        optional: false,
        description: String::new(),
        example: String::new(),
    });
    let before = g.clone();
    let error = group::collapse(&mut g, &catalog(), &["load".into(), "a".into()]).unwrap_err();
    assert!(error.to_string().contains("graph input `image`"), "{error}");
    assert_eq!(g, before, "a refused collapse leaves the graph as it was");
}

#[test]
fn group_definitions_nested_too_deep_are_refused() {
    // Forty levels, each a group defined inside the one before: refused before any is
    // validated (each level validates the one inside twice).
    let mut g = graph(WITH_GROUP);
    for _ in 0..40 {
        let mut outer = graph(WITH_GROUP);
        outer
            .groups
            .get_mut("soften")
            .unwrap()
            .groups
            .insert("inner".into(), g);
        g = outer;
    }
    let problems = validate(&g, &catalog());
    assert!(
        problems
            .iter()
            .any(|d| d.to_string().contains("nested more than")),
        "{problems:?}"
    );
    assert!(group::flatten(&g, &catalog()).is_err());
}

/// Groups `g1` .. `g{levels}`, each using the next `fan` times in a chain; the last is one
/// blur. `fan^(levels-1)` blurs once expanded, from a file of a few kilobytes.
fn nested_chain(levels: usize, fan: usize) -> Graph {
    let mut groups = String::new();
    for level in 1..=levels {
        let (nodes, edges, out) = if level == levels {
            (
                r#"(id: "in", kind: "load"), (id: "b", kind: "blur")"#.to_string(),
                r#"(from: "in.image", to: "b.input")"#.to_string(),
                "b.output".to_string(),
            )
        } else {
            let mut nodes = vec![r#"(id: "in", kind: "load")"#.to_string()];
            let mut edges = Vec::new();
            let mut previous = "in.image".to_string();
            for i in 0..fan {
                nodes.push(format!(r#"(id: "n{i}", kind: "g{}")"#, level + 1));
                edges.push(format!(r#"(from: "{previous}", to: "n{i}.image")"#));
                previous = format!("n{i}.out");
            }
            (nodes.join(", "), edges.join(", "), previous)
        };
        groups.push_str(&format!(
            r#""g{level}": (version: 1, nodes: [{nodes}], edges: [{edges}],
                inputs: [(name: "image", node: "in")], outputs: [(name: "out", port: "{out}")]),"#
        ));
    }
    graph(&format!(
        r#"(version: 1,
            nodes: [(id: "load", kind: "load", params: {{"path": "in.png"}}), (id: "top", kind: "g1")],
            edges: [(from: "load.image", to: "top.image")],
            outputs: [(name: "result", port: "top.out")],
            groups: {{ {groups} }})"#
    ))
}

#[test]
fn groups_that_multiply_beyond_the_node_limit_are_refused_before_expanding() {
    // 15 levels of 4 uses: 4^14 (2.7e8) blurs. Validation and flattening once took a
    // minute and grew without end; now both stop at the group that crosses the limit.
    let g = nested_chain(15, 4);
    let started = std::time::Instant::now();
    let text: Vec<String> = validate(&g, &catalog())
        .iter()
        .map(|d| d.to_string())
        .collect();
    assert!(
        text.iter()
            .any(|t| t.contains("expand to") && t.contains(&group::MAX_EXPANDED_NODES.to_string())),
        "{text:?}"
    );
    assert!(
        text.iter()
            .any(|t| t.contains("node `top`: group `g1` cannot be used")),
        "the node using the group says why, not `unknown node kind`: {text:?}"
    );
    let error = group::flatten(&g, &catalog()).unwrap_err();
    assert!(error.contains("expand to"), "{error}");
    assert!(started.elapsed() < std::time::Duration::from_secs(30));
}

#[test]
fn a_graph_whose_groups_stay_under_the_limit_counts_its_expanded_nodes() {
    // 4^6 = 4096 blurs (and a load per group instance, replaced when flattened).
    let g = nested_chain(7, 4);
    assert!(!has_errors(&validate(&g, &catalog())));
    let base = catalog();
    let scoped = group::scope(&base, &g);
    let counted = group::expanded_node_count(&g, &scoped.catalog);
    let flat = group::flatten(&g, &catalog()).expect("flattens");
    let blurs = flat.graph.nodes.iter().filter(|n| n.kind == "blur").count();
    assert_eq!(blurs, 4096);
    // The count is an upper bound: group inputs fed from outside are not kept.
    assert!(counted >= flat.graph.nodes.len(), "{counted}");
    assert_eq!(counted, 1 + (4096 * 2 + (1 + 4 + 16 + 64 + 256 + 1024)));
}

#[test]
fn many_uses_of_groups_under_the_limit_are_refused_at_the_top() {
    // Each group alone is small; the graph using one 30 times is not.
    let g = nested_chain(7, 4);
    let mut text = g.to_ron().unwrap();
    let tops: Vec<String> = (0..30)
        .map(|i| format!(r#"(id: "top{i}", kind: "g1"),"#))
        .collect();
    text = text.replacen("nodes: [", &format!("nodes: [{}", tops.join("")), 1);
    let g = graph(&text);
    let problems: Vec<Problem> = validate(&g, &catalog())
        .into_iter()
        .map(|d| d.problem)
        .collect();
    assert!(
        problems
            .iter()
            .any(|p| matches!(p, Problem::TooManyNodes { count } if *count > 30 * 4096)),
        "{problems:?}"
    );
    assert!(group::flatten(&g, &catalog()).is_err());
}

#[test]
fn a_group_using_itself_is_reported_as_a_circle_not_an_unknown_kind() {
    let mut g = graph(WITH_GROUP);
    g.groups
        .get_mut("soften")
        .unwrap()
        .node_mut("first")
        .unwrap()
        .kind = "soften".into();
    let text: Vec<String> = validate(&g, &catalog())
        .iter()
        .map(|d| d.to_string())
        .collect();
    assert!(
        text.iter()
            .any(|t| t.contains("group `soften`: it uses itself (soften -> soften)")),
        "{text:?}"
    );
    assert!(
        !text.iter().any(|t| t.contains("unknown node kind")),
        "{text:?}"
    );
}

#[test]
fn groups_using_each_other_in_a_circle_name_it() {
    let g = nested_chain(3, 1);
    let mut text = g.to_ron().unwrap();
    // g3 uses g1: g1 -> g2 -> g3 -> g1.
    text = text.replace(r#"kind: "blur""#, r#"kind: "g1""#);
    text = text.replace(r#"to: "b.input""#, r#"to: "b.image""#);
    text = text.replace(r#"port: "b.output""#, r#"port: "b.out""#);
    let text: Vec<String> = validate(&graph(&text), &catalog())
        .iter()
        .map(|d| d.to_string())
        .collect();
    assert!(
        text.iter()
            .any(|t| t.contains("group `g2`: it uses itself (g2 -> g3 -> g1 -> g2)")),
        "{text:?}"
    );
}

#[test]
fn an_image_output_node_inside_a_group_is_refused() {
    // It was neither checked (an absolute path passed) nor written.
    let mut g = graph(WITH_GROUP);
    let soften = g.groups.get_mut("soften").unwrap();
    soften.nodes.push(warpgraph_graph::Node {
        id: "keep".into(),
        kind: "save".into(),
        position: (0.0, 0.0),
        params: [(
            "path".to_string(),
            Literal::Str("/abs/elsewhere.png".into()),
        )]
        .into(),
    });
    soften.edges.push(warpgraph_graph::Edge {
        from: PortRef::new("first", "output"),
        to: PortRef::new("keep", "image"),
    });
    let text: Vec<String> = validate(&g, &catalog())
        .iter()
        .map(|d| d.to_string())
        .collect();
    assert!(
        text.iter()
            .any(|t| t.contains("group `soften`")
                && t.contains("node `keep` is an image-output node")),
        "{text:?}"
    );
    assert!(group::flatten(&g, &catalog()).is_err());
}

#[test]
fn a_selection_holding_an_image_output_node_is_not_collapsed() {
    let mut g = graph(DIAMOND);
    g.nodes.push(warpgraph_graph::Node {
        id: "keep".into(),
        kind: "save".into(),
        position: (0.0, 0.0),
        params: [("path".to_string(), Literal::Str("a.png".into()))].into(),
    });
    g.edges.push(warpgraph_graph::Edge {
        from: PortRef::new("a", "output"),
        to: PortRef::new("keep", "image"),
    });
    let before = g.clone();
    let error = group::collapse(&mut g, &catalog(), &["a".into(), "keep".into()]).unwrap_err();
    assert!(error.to_string().contains("image-output"), "{error}");
    assert_eq!(g, before);
}

#[test]
fn ungrouping_a_group_exposing_a_parameter_of_an_input_wired_from_outside() {
    // The group exposes `path` of its own input node, which the wire from outside replaces
    // when ungrouped: this panicked (an index into the renamed nodes).
    let mut g = graph(WITH_GROUP);
    g.groups
        .get_mut("soften")
        .unwrap()
        .parameters
        .push(warpgraph_graph::ExposedParam {
            name: "file".into(),
            targets: vec![warpgraph_graph::ParamRef::new("in", "path")],
            description: String::new(),
        });
    g.parameters.push(warpgraph_graph::ExposedParam {
        name: "file".into(),
        targets: vec![warpgraph_graph::ParamRef::new("soft", "file")],
        description: String::new(),
    });
    assert!(!has_errors(&validate(&g, &catalog())));
    let ids = group::ungroup(&mut g, &catalog(), "soft").expect("ungroups");
    assert_eq!(ids, ["first", "second"]);
    assert!(edge_set(&g).contains(&("load.image".into(), "first.input".into())));
    assert!(
        g.exposed("file").is_none(),
        "the parameter's only target went with the input node"
    );
    assert!(!has_errors(&validate(&g, &catalog())));
}
