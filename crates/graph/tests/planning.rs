//! Planning: what runs after each kind of change, without a GPU.

mod common;

use std::collections::HashMap;

use common::{DIAMOND, graph};
use warpgraph_graph::plan::node_fingerprint;
use warpgraph_graph::{EvalState, Graph, Literal, ParamRef, RunReason};

fn fingerprints(g: &Graph) -> HashMap<String, u64> {
    g.nodes
        .iter()
        .map(|n| (n.id.clone(), node_fingerprint(g, &n.id, 0, 0)))
        .collect()
}

/// Plans, "runs" and commits; returns the ids that ran.
fn evaluate(state: &mut EvalState, g: &Graph, requested: &[&str]) -> Vec<String> {
    let fp = fingerprints(g);
    let requested: Vec<String> = requested.iter().map(|s| s.to_string()).collect();
    let plan = state.plan(g, &fp, &requested).unwrap();
    state.commit(g, &plan, &fp);
    plan.run.into_iter().map(|n| n.id).collect()
}

#[test]
fn the_first_evaluation_runs_everything_needed_in_topological_order() {
    let g = graph(DIAMOND);
    let mut state = EvalState::new();
    assert_eq!(
        evaluate(&mut state, &g, &["mix"]),
        vec!["load", "a", "b", "c", "side", "mix"]
    );
}

#[test]
fn nothing_changed_runs_nothing() {
    let g = graph(DIAMOND);
    let mut state = EvalState::new();
    evaluate(&mut state, &g, &["mix"]);
    assert!(evaluate(&mut state, &g, &["mix"]).is_empty());
}

#[test]
fn a_parameter_change_reruns_the_node_and_its_downstream_only() {
    let mut g = graph(DIAMOND);
    let mut state = EvalState::new();
    evaluate(&mut state, &g, &["mix"]);
    g.set_param(&ParamRef::new("b", "sigma"), Literal::Float(7.0))
        .unwrap();
    let fp = fingerprints(&g);
    let plan = state.plan(&g, &fp, &["mix".to_string()]).unwrap();
    assert_eq!(plan.run_ids(), vec!["b", "c", "mix"]);
    assert_eq!(plan.run[0].reason, RunReason::SettingsChanged);
    assert_eq!(
        plan.run[1].reason,
        RunReason::InputChanged {
            port: "input".into()
        }
    );
    assert_eq!(
        plan.run[2].reason,
        RunReason::InputChanged { port: "a".into() }
    );
}

#[test]
fn requesting_one_output_leaves_an_unrelated_branch_alone() {
    let g = graph(DIAMOND);
    let mut state = EvalState::new();
    assert_eq!(
        evaluate(&mut state, &g, &["c"]),
        vec!["load", "a", "b", "c"]
    );
    // The side branch runs when it is first needed, and the chain does not run again.
    assert_eq!(evaluate(&mut state, &g, &["mix"]), vec!["side", "mix"]);
}

#[test]
fn a_node_that_was_not_requested_stays_stale_until_it_is() {
    let mut g = graph(DIAMOND);
    let mut state = EvalState::new();
    evaluate(&mut state, &g, &["mix"]);
    g.set_param(&ParamRef::new("a", "sigma"), Literal::Float(1.0))
        .unwrap();
    // Only `b` is requested: `c` and `mix` are stale but do not run.
    assert_eq!(evaluate(&mut state, &g, &["b"]), vec!["a", "b"]);
    // `c` reads a newer `b` than it was computed from, so it runs now.
    assert_eq!(evaluate(&mut state, &g, &["mix"]), vec!["c", "mix"]);
}

#[test]
fn rewiring_an_edge_reruns_its_consumer() {
    let mut g = graph(DIAMOND);
    let mut state = EvalState::new();
    evaluate(&mut state, &g, &["mix"]);
    let edge = g
        .edges
        .iter_mut()
        .find(|e| e.to.to_string() == "c.input")
        .unwrap();
    edge.from = "a.output".parse().unwrap();
    assert_eq!(evaluate(&mut state, &g, &["mix"]), vec!["c", "mix"]);
}

#[test]
fn forgetting_a_node_reruns_it_and_its_downstream() {
    let g = graph(DIAMOND);
    let mut state = EvalState::new();
    evaluate(&mut state, &g, &["mix"]);
    state.forget("side");
    assert_eq!(evaluate(&mut state, &g, &["mix"]), vec!["side", "mix"]);
}

#[test]
fn an_external_change_such_as_a_new_image_reruns_everything_downstream() {
    let g = graph(DIAMOND);
    let mut state = EvalState::new();
    evaluate(&mut state, &g, &["mix"]);
    let mut fp = fingerprints(&g);
    fp.insert("load".into(), node_fingerprint(&g, "load", 0, 1));
    let plan = state.plan(&g, &fp, &["mix".to_string()]).unwrap();
    assert_eq!(plan.run_ids(), vec!["load", "a", "b", "c", "side", "mix"]);
}

#[test]
fn requesting_an_unknown_node_is_an_error() {
    let g = graph(DIAMOND);
    let state = EvalState::new();
    assert!(
        state
            .plan(&g, &fingerprints(&g), &["nope".to_string()])
            .is_err()
    );
}
