//! Which outputs an evaluation frees after their last use, and how the planner brings a
//! freed one back: without a GPU.

mod common;

use std::collections::{BTreeSet, HashMap};

use common::{DIAMOND, graph};
use warpgraph_graph::lifetime::transient_ports;
use warpgraph_graph::plan::node_fingerprint;
use warpgraph_graph::{EvalState, Graph, Literal, ParamRef, PortRef, RunReason};

/// The shape of the flow-warp pipeline: a scale selection with parameters that outputs a
/// scale and a scale space, parameterless stages between it and a warp with parameters, and
/// a composition that also reads the photograph and a mask file. Kinds are not looked at.
const PIPELINE: &str = r#"(
    version: 1,
    nodes: [
        (id: "photo", kind: "k"),
        (id: "mask", kind: "k"),
        (id: "gradients", kind: "k"),
        (id: "select", kind: "k"),
        (id: "tensor", kind: "k"),
        (id: "coherence", kind: "k"),
        (id: "eigen", kind: "k"),
        (id: "warp", kind: "k"),
        (id: "compose", kind: "k"),
    ],
    edges: [
        (from: "photo.out", to: "gradients.in"),
        (from: "gradients.out", to: "select.in"),
        (from: "gradients.out", to: "tensor.in"),
        (from: "select.space", to: "tensor.space"),
        (from: "select.scale", to: "tensor.scale"),
        (from: "tensor.out", to: "coherence.in"),
        (from: "select.scale", to: "coherence.scale"),
        (from: "coherence.out", to: "eigen.in"),
        (from: "eigen.out", to: "warp.in"),
        (from: "select.scale", to: "warp.scale"),
        (from: "warp.out", to: "compose.warp"),
        (from: "photo.out", to: "compose.image"),
        (from: "mask.out", to: "compose.mask"),
    ],
)"#;

fn ports(id: &str) -> Vec<String> {
    match id {
        "select" => vec!["scale".into(), "space".into()],
        _ => vec!["out".into()],
    }
}

/// Files (photo, mask) and nodes with parameters (select, warp) are where edits happen.
fn is_edit_site(id: &str) -> bool {
    matches!(id, "photo" | "mask" | "select" | "warp")
}

fn transient(g: &Graph, keep: &[&str]) -> BTreeSet<String> {
    let keep: Vec<PortRef> = keep.iter().map(|p| p.parse().unwrap()).collect();
    transient_ports(g, |p| keep.contains(p), ports, is_edit_site)
        .into_iter()
        .map(|p| p.to_string())
        .collect()
}

fn set(ports: &[&str]) -> BTreeSet<String> {
    ports.iter().map(|p| p.to_string()).collect()
}

#[test]
fn outputs_only_the_next_stage_reads_are_transient() {
    let g = graph(PIPELINE);
    // The scale space, the tensor and the coherent tensor feed only parameterless stages
    // that nothing else re-runs; the gradients feed the scale selection (an edit there
    // needs them), the scale and the eigenvalue feed the warp, the warp feeds a composition
    // that a new mask re-runs, and the photograph feeds it too.
    assert_eq!(
        transient(&g, &["compose.out"]),
        set(&["select.space", "tensor.out", "coherence.out"])
    );
}

#[test]
fn ports_kept_are_never_transient() {
    let g = graph(PIPELINE);
    assert_eq!(
        transient(&g, &["compose.out", "tensor.out", "coherence.out"]),
        set(&["select.space"])
    );
}

#[test]
fn an_edit_site_downstream_keeps_its_inputs() {
    // With parameters on the coherence stage, a change there needs the tensor.
    let g = graph(PIPELINE);
    let found: BTreeSet<String> = transient_ports(
        &g,
        |p| p.node == "compose",
        ports,
        |id| is_edit_site(id) || id == "coherence",
    )
    .into_iter()
    .map(|p| p.to_string())
    .collect();
    assert_eq!(found, set(&["select.space", "coherence.out"]));
}

fn fingerprints(g: &Graph) -> HashMap<String, u64> {
    g.nodes
        .iter()
        .map(|n| (n.id.clone(), node_fingerprint(g, &n.id, 0, 0)))
        .collect()
}

fn run(state: &mut EvalState, g: &Graph, requested: &[&str]) -> Vec<(String, RunReason)> {
    let fp = fingerprints(g);
    let requested: Vec<String> = requested.iter().map(|s| s.to_string()).collect();
    let plan = state.plan(g, &fp, &requested).unwrap();
    state.commit(g, &plan, &fp);
    plan.run.into_iter().map(|n| (n.id, n.reason)).collect()
}

#[test]
fn a_freed_output_is_made_again_only_when_a_running_node_reads_it() {
    let mut g = graph(DIAMOND);
    let mut state = EvalState::new();
    run(&mut state, &g, &["mix"]);
    state.free_output("b", "output");
    // Nothing changed and nothing reads b's output: nothing runs.
    assert!(run(&mut state, &g, &["mix"]).is_empty());
    // c changes: it reads b's output, so b runs again; a (upstream of b) does not.
    g.set_param(&ParamRef::new("c", "sigma"), Literal::Float(5.0))
        .unwrap();
    assert_eq!(
        run(&mut state, &g, &["mix"]),
        vec![
            ("b".to_string(), RunReason::OutputsFreed),
            ("c".to_string(), RunReason::SettingsChanged),
            (
                "mix".to_string(),
                RunReason::InputChanged { port: "a".into() }
            ),
        ]
    );
    // b's values came out as before: it kept its generation, so a second look at what
    // reads it finds nothing to do.
    assert!(run(&mut state, &g, &["mix"]).is_empty());
}

#[test]
fn a_freed_output_asked_for_runs_with_the_freed_outputs_it_reads() {
    let g = graph(DIAMOND);
    let mut state = EvalState::new();
    run(&mut state, &g, &["mix"]);
    state.free_output("b", "output");
    state.free_output("a", "output");
    // Asking for b brings back b, and a, whose output b reads to run; nothing else.
    // (`plan` counts every output of a requested node as read.)
    assert_eq!(
        run(&mut state, &g, &["b"]),
        vec![
            ("a".to_string(), RunReason::OutputsFreed),
            ("b".to_string(), RunReason::OutputsFreed)
        ]
    );
    assert!(run(&mut state, &g, &["mix"]).is_empty());
}

#[test]
fn a_requested_node_runs_again_only_for_a_freed_port_that_is_read() {
    let g = graph(DIAMOND);
    let mut state = EvalState::new();
    run(&mut state, &g, &["mix"]);
    state.free_output("mix", "spare");
    let fp = fingerprints(&g);
    let requested = ["mix".to_string()];
    let plan = state
        .plan_reading(&g, &fp, &requested, |p| p.to_string() == "mix.output")
        .unwrap();
    assert!(plan.run.is_empty());
    let plan = state
        .plan_reading(&g, &fp, &requested, |p| p.to_string() == "mix.spare")
        .unwrap();
    assert_eq!(plan.run_ids(), ["mix"]);
}

/// `n0 -> n1 -> ... -> n{length-1}`, each node's output `out` read by the next one's `in`.
fn chain(length: usize) -> Graph {
    let mut g = Graph::new();
    for i in 0..length {
        g.nodes.push(warpgraph_graph::Node {
            id: format!("n{i}"),
            kind: "k".into(),
            position: (0.0, 0.0),
            params: Default::default(),
        });
        if i > 0 {
            g.edges.push(warpgraph_graph::Edge {
                from: PortRef::new(format!("n{}", i - 1), "out"),
                to: PortRef::new(format!("n{i}"), "in"),
            });
        }
    }
    g
}

#[test]
fn a_chain_of_ten_thousand_nodes_without_edit_sites_keeps_only_what_is_asked_for() {
    // Graphs of more than 4096 nodes once kept every output: 4.8 GB for 10,000 blurs.
    let g = chain(10_000);
    let last = PortRef::new("n9999", "out");
    let transient = transient_ports(&g, |p| *p == last, |_| vec!["out".into()], |_| false);
    assert_eq!(transient.len(), 9_999);
    assert!(!transient.contains(&last));
}

#[test]
fn a_long_chain_keeps_only_the_inputs_of_its_edit_sites() {
    let g = chain(10_000);
    let last = PortRef::new("n9999", "out");
    let sites = ["n10", "n5000", "n9000"];
    let transient = transient_ports(
        &g,
        |p| *p == last,
        |_| vec!["out".into()],
        |id| sites.contains(&id),
    );
    let kept: BTreeSet<String> = (0..9_999)
        .map(|i| PortRef::new(format!("n{i}"), "out"))
        .filter(|p| !transient.contains(p))
        .map(|p| p.to_string())
        .collect();
    // An edit at n10 re-runs n10 onward, reading n9; likewise n4999 and n8999.
    assert_eq!(kept, set(&["n9.out", "n4999.out", "n8999.out"]));
}
