//! Validation: each kind of problem is found, named by node and port, and all are reported
//! together.

mod common;

use common::{DIAMOND, catalog, graph};
use warpgraph_graph::validate::{Direction, has_errors};
use warpgraph_graph::{Graph, GraphFileError, ParamError, Problem, Severity, validate};

fn problems(text: &str) -> Vec<Problem> {
    validate(&graph(text), &catalog())
        .into_iter()
        .map(|d| d.problem)
        .collect()
}

#[test]
fn a_valid_graph_has_no_diagnostics() {
    assert_eq!(validate(&graph(DIAMOND), &catalog()), vec![]);
}

#[test]
fn unknown_kind_is_reported_with_its_node() {
    let p = problems(r#"(version: 1, nodes: [(id: "x", kind: "nope")])"#);
    assert_eq!(
        p,
        vec![Problem::UnknownKind {
            node: "x".into(),
            kind: "nope".into()
        }]
    );
    assert_eq!(p[0].to_string(), "node `x`: unknown node kind `nope`");
}

#[test]
fn unknown_ports_are_reported_per_direction() {
    let p = problems(
        r#"(version: 1,
            nodes: [(id: "load", kind: "load"), (id: "b", kind: "blur")],
            edges: [(from: "load.picture", to: "b.input"), (from: "load.image", to: "b.inptu")],
        )"#,
    );
    assert!(p.iter().any(|p| matches!(p,
        Problem::UnknownPort { port, direction: Direction::Output, .. } if port.to_string() == "load.picture")));
    assert!(p.iter().any(|p| matches!(p,
        Problem::UnknownPort { port, direction: Direction::Input, .. } if port.to_string() == "b.inptu")));
    // The edge with a bad source still counts as b.input's writer: no second error for it.
    assert_eq!(p.len(), 2, "{p:?}");
}

#[test]
fn edges_to_missing_nodes_are_reported() {
    let p = problems(
        r#"(version: 1, nodes: [(id: "b", kind: "blur")], edges: [(from: "ghost.image", to: "b.input")])"#,
    );
    assert!(p.contains(&Problem::UnknownNode {
        node: "ghost".into(),
        context: "edge `ghost.image -> b.input`".into()
    }));
}

#[test]
fn type_mismatch_names_both_ports_and_types() {
    let p = problems(
        r#"(version: 1,
            nodes: [(id: "load", kind: "load"), (id: "l", kind: "luma"), (id: "b", kind: "blur")],
            edges: [(from: "load.image", to: "l.input"), (from: "l.output", to: "b.input")],
        )"#,
    );
    assert_eq!(p.len(), 1, "{p:?}");
    assert_eq!(
        p[0].to_string(),
        "node `b`, port `input`: type mismatch: `l.output` gives Scalar but `b.input` takes Color"
    );
}

#[test]
fn two_writers_on_one_input_are_refused() {
    let p = problems(
        r#"(version: 1,
            nodes: [(id: "l1", kind: "load"), (id: "l2", kind: "load"), (id: "b", kind: "blur")],
            edges: [(from: "l1.image", to: "b.input"), (from: "l2.image", to: "b.input")],
        )"#,
    );
    assert_eq!(p.len(), 1, "{p:?}");
    assert!(
        matches!(&p[0], Problem::MultipleWriters { to, from } if to.to_string() == "b.input" && from.len() == 2)
    );
}

#[test]
fn cycles_are_found_with_their_nodes() {
    let p = problems(
        r#"(version: 1,
            nodes: [(id: "load", kind: "load"), (id: "a", kind: "blur"), (id: "b", kind: "blur"),
                    (id: "m", kind: "mix")],
            edges: [(from: "load.image", to: "m.a"), (from: "b.output", to: "m.b"),
                    (from: "m.output", to: "a.input"), (from: "a.output", to: "b.input")],
        )"#,
    );
    assert_eq!(
        p,
        vec![Problem::Cycle {
            nodes: vec!["a".into(), "b".into(), "m".into()]
        }]
    );
}

#[test]
fn a_self_loop_is_a_cycle() {
    let p = problems(
        r#"(version: 1, nodes: [(id: "a", kind: "blur")], edges: [(from: "a.output", to: "a.input")])"#,
    );
    assert_eq!(
        p,
        vec![Problem::Cycle {
            nodes: vec!["a".into()]
        }]
    );
}

#[test]
fn required_inputs_must_be_connected_but_optional_ones_need_not() {
    let p = problems(
        r#"(version: 1,
            nodes: [(id: "load", kind: "load"), (id: "m", kind: "mix")],
            edges: [(from: "load.image", to: "m.a")],
        )"#,
    );
    assert_eq!(
        p,
        vec![Problem::MissingInput {
            port: "m.b".parse().unwrap()
        }]
    );
}

#[test]
fn parameter_errors_name_node_and_parameter() {
    let p = problems(
        r#"(version: 1,
            nodes: [
                (id: "load", kind: "load"),
                (id: "m", kind: "mix", params: {
                    "amount": 1.5, "mode": "cubic", "steps": 2.5, "invert": 1,
                    "tint": [1.0, 2.0], "colour": 1.0,
                }),
            ],
            edges: [(from: "load.image", to: "m.a"), (from: "load.image", to: "m.b")],
        )"#,
    );
    let find = |name: &str| {
        p.iter()
            .find_map(|p| match p {
                Problem::BadParam { param, error } if param.param == name => Some(error.clone()),
                _ => None,
            })
            .unwrap_or_else(|| panic!("no problem for {name} in {p:?}"))
    };
    assert!(matches!(find("amount"), ParamError::OutOfRange { .. }));
    assert!(matches!(find("mode"), ParamError::UnknownChoice { .. }));
    assert!(matches!(
        find("steps"),
        ParamError::WrongType {
            expected: "int",
            ..
        }
    ));
    assert!(matches!(
        find("invert"),
        ParamError::WrongType {
            expected: "bool",
            ..
        }
    ));
    assert!(matches!(
        find("tint"),
        ParamError::WrongType {
            expected: "colour",
            ..
        }
    ));
    assert!(p.contains(&Problem::UnknownParam {
        param: "m.colour".parse().unwrap()
    }));
    assert_eq!(p.len(), 6, "{p:?}");
    let amount = p
        .iter()
        .find(|p| matches!(p, Problem::BadParam { param, .. } if param.param == "amount"))
        .unwrap();
    assert_eq!(
        amount.to_string(),
        "node `m`, parameter `amount`: value 1.5 is outside the allowed range [0.0, 1.0]"
    );
}

#[test]
fn integers_are_accepted_where_floats_are_expected() {
    let p = problems(
        r#"(version: 1,
            nodes: [(id: "load", kind: "load"), (id: "b", kind: "blur", params: {"sigma": 3})],
            edges: [(from: "load.image", to: "b.input")],
        )"#,
    );
    assert_eq!(p, vec![]);
}

#[test]
fn every_problem_is_reported_at_once() {
    let p = problems(
        r#"(version: 1,
            nodes: [
                (id: "load", kind: "load"),
                (id: "x", kind: "nope"),
                (id: "b", kind: "blur", params: {"sigma": -1.0}),
                (id: "l", kind: "luma"),
                (id: "b", kind: "blur"),
            ],
            edges: [(from: "l.output", to: "b.input")],
        )"#,
    );
    assert!(p.iter().any(|p| matches!(p, Problem::UnknownKind { .. })));
    assert!(p.iter().any(|p| matches!(p, Problem::BadParam { .. })));
    assert!(p.iter().any(|p| matches!(p, Problem::TypeMismatch { .. })));
    assert!(p.iter().any(|p| matches!(p, Problem::DuplicateNode { .. })));
    assert!(
        p.iter()
            .any(|p| matches!(p, Problem::MissingInput { port } if port.to_string() == "l.input"))
    );
}

#[test]
fn graph_inputs_outputs_and_exposed_parameters_are_checked() {
    let p = problems(
        r#"(version: 1,
            nodes: [(id: "load", kind: "load"), (id: "b", kind: "blur"), (id: "m", kind: "mix")],
            edges: [(from: "load.image", to: "b.input"), (from: "load.image", to: "m.a"),
                    (from: "b.output", to: "m.b")],
            inputs: [(name: "image", node: "b"), (name: "image", node: "load")],
            outputs: [(name: "result", port: "b.nothing"), (name: "gone", port: "ghost.output")],
            parameters: [
                (name: "amount", targets: ["m.amount", "b.sigma"]),
                (name: "missing", targets: ["b.radius"]),
            ],
        )"#,
    );
    assert!(p.contains(&Problem::InputNotImageSource {
        input: "image".into(),
        node: "b".into(),
        kind: "blur".into()
    }));
    assert!(p.contains(&Problem::DuplicateName {
        what: "graph input",
        name: "image".into()
    }));
    assert!(p.iter().any(|p| matches!(p,
        Problem::UnknownPort { port, context, .. } if port.to_string() == "b.nothing" && context == "graph output `result`")));
    assert!(
        p.iter()
            .any(|p| matches!(p, Problem::UnknownNode { node, .. } if node == "ghost"))
    );
    assert!(
        !p.iter()
            .any(|p| matches!(p, Problem::ExposedTypeMismatch { .. }))
    );
    assert!(p.contains(&Problem::UnknownParam {
        param: "b.radius".parse().unwrap()
    }));
}

#[test]
fn exposed_targets_of_different_types_are_refused_and_differing_values_warned() {
    let diags = validate(
        &graph(
            r#"(version: 1,
                nodes: [(id: "load", kind: "load"), (id: "a", kind: "blur"),
                        (id: "b", kind: "blur", params: {"sigma": 5.0}), (id: "m", kind: "mix")],
                edges: [(from: "load.image", to: "a.input"), (from: "a.output", to: "b.input"),
                        (from: "load.image", to: "m.a"), (from: "b.output", to: "m.b")],
                parameters: [
                    (name: "sigma", targets: ["a.sigma", "b.sigma"]),
                    (name: "odd", targets: ["a.sigma", "m.mode"]),
                ],
            )"#,
        ),
        &catalog(),
    );
    assert!(has_errors(&diags));
    assert!(diags.iter().any(|d| d.severity == Severity::Error
        && matches!(&d.problem, Problem::ExposedTypeMismatch { name, .. } if name == "odd")));
    assert!(diags.iter().any(|d| d.severity == Severity::Warning
        && matches!(&d.problem, Problem::ExposedValuesDiffer { name, .. } if name == "sigma")));
}

#[test]
fn a_required_input_fed_by_an_optional_graph_input_is_refused() {
    let p = problems(
        r#"(version: 1,
            nodes: [(id: "load", kind: "load"), (id: "b", kind: "blur")],
            edges: [(from: "load.image", to: "b.input")],
            inputs: [(name: "image", node: "load", optional: true)],
        )"#,
    );
    assert_eq!(
        p,
        vec![Problem::RequiredFromOptional {
            port: "b.input".parse().unwrap(),
            input: "image".into()
        }]
    );
}

#[test]
fn malformed_ron_reports_line_and_column() {
    let text = "(\n    version: 1,\n    nodes: [\n        (id: \"a\" kind: \"blur\"),\n    ],\n)";
    let err = Graph::from_ron(text, std::path::Path::new("broken.ron")).unwrap_err();
    match &err {
        GraphFileError::Syntax { source, .. } => {
            assert_eq!(source.line, 4);
            assert!(source.column > 10, "{source:?}");
        }
        other => panic!("expected a syntax error, got {other:?}"),
    }
    assert!(
        err.to_string().starts_with("broken.ron: line 4, column"),
        "{err}"
    );
}

#[test]
fn unknown_fields_are_syntax_errors() {
    let err = Graph::from_ron(
        r#"(version: 1, nodes: [(id: "a", kind: "blur", colour: 3)])"#,
        std::path::Path::new("g.ron"),
    )
    .unwrap_err();
    assert!(err.to_string().contains("colour"), "{err}");
}

#[test]
fn another_version_is_refused_by_number() {
    let err = Graph::from_ron(
        r#"(version: 7, nodes: [], future_field: 1)"#,
        std::path::Path::new("g.ron"),
    )
    .unwrap_err();
    assert!(
        matches!(err, GraphFileError::Version { found: 7, .. }),
        "{err}"
    );
}

#[test]
fn a_slider_span_outside_the_allowed_range_is_refused_naming_the_parameter() {
    let manifest = |slider: &str| {
        format!(
            r#"(name: "amp", inputs: [(name: "input", type: Color)],
                outputs: [(name: "output", type: Color, size: Like("input"))],
                params: [(name: "alpha", value: Float(default: 0.0, min: -8.0, max: 8.0{slider}))],
                passes: [(shader: "amp.wgsl")])"#
        )
    };
    let ok = warpgraph_graph::NodeKind::from_ron(
        &manifest(", slider: (-2.0, 2.0)"),
        std::path::Path::new("amp.ron"),
    )
    .expect("a slider inside the range is fine");
    assert_eq!(ok.params[0].value.slider_range(), Some((-2.0, 2.0)));
    for bad in [", slider: (-9.0, 2.0)", ", slider: (2.0, -2.0)"] {
        let err =
            warpgraph_graph::NodeKind::from_ron(&manifest(bad), std::path::Path::new("amp.ron"))
                .expect_err(bad)
                .to_string();
        assert!(
            err.contains("amp.ron") && err.contains("parameter `alpha`") && err.contains("slider"),
            "{err}"
        );
    }
    let unbounded = warpgraph_graph::NodeKind::from_ron(
        &manifest("").replace(", min: -8.0, max: 8.0", ""),
        std::path::Path::new("amp.ron"),
    )
    .unwrap();
    assert_eq!(
        unbounded.params[0].value.slider_range(),
        None,
        "no range, no slider: a drag value"
    );
}

#[test]
fn an_invalid_node_id_names_the_offending_character() {
    let diagnostics = validate(
        &graph(r#"(version: 1, nodes: [(id: "my blur", kind: "blur"), (id: "", kind: "blur")])"#),
        &catalog(),
    );
    let text: Vec<String> = diagnostics.iter().map(|d| d.to_string()).collect();
    assert!(
        text.iter()
            .any(|t| t.contains(r#"node id "my blur": character 3 is ' '"#)),
        "{text:?}"
    );
    assert!(
        text.iter().any(|t| t.contains("a node has an empty id")),
        "{text:?}"
    );
}

#[test]
fn a_float_beyond_f32_is_not_finite_and_huge_bounds_print_briefly() {
    let p = problems(r#"(version: 1, nodes: [(id: "a", kind: "blur", params: {"sigma": 1e300})])"#);
    assert!(
        p.iter().any(|p| matches!(
            p,
            Problem::BadParam {
                error: ParamError::NotFinite,
                ..
            }
        )),
        "{p:?}"
    );
    let p = problems(r#"(version: 1, nodes: [(id: "a", kind: "blur", params: {"sigma": 1e30})])"#);
    let text: Vec<String> = p.iter().map(|p| p.to_string()).collect();
    assert!(
        text.iter().any(|t| t.contains("value 1e30 is outside")),
        "{text:?}"
    );
}

#[test]
fn pass_groups_must_fit_the_pass_list_and_not_nest_and_chains_down_need_a_chain() {
    let manifest = |passes: &str| {
        format!(
            r#"(name: "g", category: "Test", inputs: [(name: "input", type: Color)],
                outputs: [(name: "output", type: Color, size: Like("input"), levels: Full)],
                params: [(name: "n", value: Int(default: 2, min: 1, max: 8)), (name: "big", value: Int(default: 2, min: 1))],
                passes: [{passes}])"#
        )
    };
    let refusal = |passes: &str| {
        warpgraph_graph::NodeKind::from_ron(&manifest(passes), std::path::Path::new("g.ron"))
            .err()
            .map(|e| e.message)
    };
    let pass = r#"(shader: "g.wgsl")"#;
    let grouped = |n: &str, repeat: &str| {
        format!(r#"(shader: "g.wgsl", group: (passes: {n}, repeat: {repeat}))"#)
    };
    assert_eq!(
        refusal(&format!("{}, {pass}", grouped("2", "Param(\"n\")"))),
        None
    );
    let cases = [
        (
            format!("{}, {pass}", grouped("3", "Const(2.0)")),
            "it must hold from 1 to the 2 passes",
        ),
        (
            format!("{}, {pass}", grouped("0", "Const(2.0)")),
            "it must hold from 1",
        ),
        (
            format!(
                "{}, {}, {pass}",
                grouped("3", "Const(2.0)"),
                grouped("1", "Const(2.0)")
            ),
            "groups do not nest",
        ),
        (
            grouped("1", "Param(\"nothing\")"),
            "unknown parameter `nothing`",
        ),
        (grouped("1", "Param(\"big\")"), "no `max`"),
        (grouped("1", "Const(100000.0)"), "must be from 0 to 4096"),
        (
            grouped("1", "Affine(param: \"n\", times: 2.0, plus: 1.0)"),
            "not an affine expression",
        ),
        (
            r#"(shader: "g.wgsl", coarse_to_fine: true)"#.to_string(),
            "`coarse_to_fine` but no `mip_chain`",
        ),
    ];
    for (passes, expected) in cases {
        let message = refusal(&passes).unwrap_or_else(|| panic!("accepted: {passes}"));
        assert!(message.contains(expected), "{passes}: {message}");
    }
}

#[test]
fn affine_sizes_read_a_numeric_parameter() {
    let manifest = |param: &str| {
        format!(
            r#"(name: "g", category: "Test", inputs: [(name: "input", type: Color)],
                outputs: [(name: "output", type: Color, size: Fixed(width: Affine(param: "{param}", times: 2.0, plus: 1.0), height: Const(1.0)))],
                params: [(name: "r", value: Int(default: 2, min: 0, max: 8)), (name: "name", value: Bool(default: false))],
                passes: [(shader: "g.wgsl")])"#
        )
    };
    let refusal = |param: &str| {
        warpgraph_graph::NodeKind::from_ron(&manifest(param), std::path::Path::new("g.ron"))
            .err()
            .map(|e| e.message)
    };
    assert_eq!(refusal("r"), None);
    let message = refusal("name").expect("a boolean parameter is refused");
    assert!(message.contains("rather than a number"), "{message}");
    let message = refusal("nothing").expect("an unknown parameter is refused");
    assert!(message.contains("unknown parameter `nothing`"), "{message}");
}

/// Names a graph output may not take: each once became a path outside the output folder
/// (`OUT_DIR/NAME.png`), or reached the terminal raw.
const BAD_OUTPUT_NAMES: &[&str] = &[
    "/abs/victim/precious",
    "../../escape",
    "..",
    ".",
    "",
    "sub/name",
    "back\\slash",
    "C:drive",
    "\u{1b}]0;TITLE\u{7}",
    "new\nline",
];

fn with_output_named(name: &str) -> Graph {
    let mut g = graph(DIAMOND);
    g.outputs.push(warpgraph_graph::GraphOutput {
        name: name.into(),
        port: warpgraph_graph::PortRef::new("mix", "output"),
        description: String::new(),
    });
    g
}

#[test]
fn an_output_name_that_is_not_a_plain_file_name_is_refused_by_validation() {
    for name in BAD_OUTPUT_NAMES {
        let p: Vec<Problem> = validate(&with_output_named(name), &catalog())
            .into_iter()
            .map(|d| d.problem)
            .collect();
        assert!(
            p.iter()
                .any(|p| matches!(p, Problem::InvalidOutputName { name: n, .. } if n == name)),
            "{name:?}: {p:?}"
        );
    }
    for fine in ["final", "flow view", "é", "result.v2", "-dash"] {
        assert_eq!(
            validate(&with_output_named(fine), &catalog()),
            vec![],
            "{fine:?}"
        );
    }
}

#[test]
fn a_graph_file_with_such_an_output_name_does_not_load() {
    for name in BAD_OUTPUT_NAMES {
        let text = with_output_named(name).to_ron().unwrap();
        let error = Graph::from_ron(&text, std::path::Path::new("evil.ron")).unwrap_err();
        assert!(
            matches!(&error, GraphFileError::OutputName { name: n, .. } if n == name),
            "{name:?}: {error}"
        );
        let message = error.to_string();
        assert!(message.starts_with("evil.ron: graph output "), "{message}");
        assert!(
            !message.chars().any(|c| c.is_control()),
            "the name is quoted, not written raw: {message:?}"
        );
    }
    // Inside a group too: the group's outputs are ports, but a group copied out to a file
    // of its own would be a graph like any other.
    let mut outer = graph(DIAMOND);
    outer.groups.insert("g".into(), with_output_named("../x"));
    let error =
        Graph::from_ron(&outer.to_ron().unwrap(), std::path::Path::new("evil.ron")).unwrap_err();
    assert!(
        matches!(error, GraphFileError::OutputName { .. }),
        "{error}"
    );
}
