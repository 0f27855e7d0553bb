//! Edits that need the node kinds to be checked: setting parameters by value or from text,
//! by exposed name or as `node.param`, and binding graph inputs to files.

use std::collections::{BTreeMap, BTreeSet, HashMap};

use crate::catalog::Catalog;
use crate::graph::{Edge, Graph, Node, ParamRef, PortRef, is_valid_id};
use crate::kind::NodeKind;
use crate::param::{Literal, ParamKind, ParamValue};
use crate::types::PortType;

/// Why an edit was refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum EditError {
    /// The edit names a node id the graph does not have.
    #[error("there is no node `{0}`")]
    UnknownNode(String),
    /// A node's kind (or the kind of a node to add) is not in the catalog.
    #[error("node `{node}`: node kind `{kind}` is not available")]
    UnknownKind {
        /// The node's id; empty when the node was to be added.
        node: String,
        /// The kind name that is missing.
        kind: String,
    },
    /// The node's kind declares no parameter of that name.
    #[error("node `{node}` (kind `{kind}`) has no parameter `{param}`")]
    UnknownParam {
        /// The node's id.
        node: String,
        /// The node's kind.
        kind: String,
        /// The parameter name asked for.
        param: String,
    },
    /// A parameter name is neither an exposed parameter of the graph nor `node.parameter`.
    #[error("`{0}` is neither an exposed parameter nor of the form `node.parameter`")]
    UnknownName(String),
    /// The graph has no input of that name.
    #[error("there is no graph input `{0}`")]
    UnknownInput(String),
    /// A value of the wrong type or out of range, or text that cannot be read as one.
    #[error("node `{}`, parameter `{}`: {message}", .param.node, .param.param)]
    BadValue {
        /// The parameter it was meant for.
        param: ParamRef,
        /// Why it was refused (a [`ParamError`](crate::param::ParamError) as text).
        message: String,
    },
    /// The node's kind has no such port in that direction.
    #[error("node `{}` has no {direction} port `{}`", .port.node, .port.port)]
    UnknownPort {
        /// The port asked for.
        port: PortRef,
        /// `input` or `output`.
        direction: &'static str,
    },
    /// The output's type cannot feed the input's (see [`PortType::connects_to`]).
    #[error("cannot connect `{from}` ({from_type}) to `{to}` ({to_type}): the types differ")]
    TypeMismatch {
        /// The output port.
        from: PortRef,
        /// The type it gives.
        from_type: PortType,
        /// The input port.
        to: PortRef,
        /// The type it takes.
        to_type: PortType,
    },
    /// The input already has an edge; an input takes one.
    #[error("`{to}` is already fed by `{by}`: an input takes one edge; disconnect it first")]
    InputTaken {
        /// The input port.
        to: PortRef,
        /// The output port that feeds it now.
        by: PortRef,
    },
    /// A selection cannot become a group, or a node cannot be ungrouped.
    #[error("{0}")]
    Group(String),
    /// The edge would close a cycle within one frame (one not through a delayed input).
    #[error("connecting `{from}` to `{to}` would close a cycle")]
    WouldCycle {
        /// The output port.
        from: PortRef,
        /// The input port.
        to: PortRef,
    },
}

/// A node of `graph` and the catalog's declaration of its kind.
fn node_and_kind<'g, 'c>(
    graph: &'g Graph,
    catalog: &'c Catalog,
    id: &str,
) -> Result<(&'g Node, &'c NodeKind), EditError> {
    let node = graph
        .node(id)
        .ok_or_else(|| EditError::UnknownNode(id.to_string()))?;
    let kind = catalog
        .get(&node.kind)
        .ok_or_else(|| EditError::UnknownKind {
            node: node.id.clone(),
            kind: node.kind.clone(),
        })?;
    Ok((node, kind))
}

/// The declaration of a node's parameter (a group node's among the graph's groups).
pub fn param_kind(
    graph: &Graph,
    catalog: &Catalog,
    target: &ParamRef,
) -> Result<ParamKind, EditError> {
    let scoped = crate::group::scope(catalog, graph);
    let (node, kind) = node_and_kind(graph, &scoped.catalog, &target.node)?;
    kind.param(&target.param)
        .map(|p| p.value.clone())
        .ok_or_else(|| EditError::UnknownParam {
            node: node.id.clone(),
            kind: node.kind.clone(),
            param: target.param.clone(),
        })
}

/// Sets a parameter after checking its type and range.
pub fn set_param(
    graph: &mut Graph,
    catalog: &Catalog,
    target: &ParamRef,
    value: ParamValue,
) -> Result<(), EditError> {
    let kind = param_kind(graph, catalog, target)?;
    kind.check(&value).map_err(|e| EditError::BadValue {
        param: target.clone(),
        message: e.to_string(),
    })?;
    graph
        .set_param(target, value.to_literal())
        .map_err(|_| EditError::UnknownNode(target.node.clone()))
}

/// The parameters a name refers to: an exposed parameter's targets, or `node.param`.
pub fn resolve_name(graph: &Graph, name: &str) -> Result<Vec<ParamRef>, EditError> {
    match graph.exposed(name) {
        Some(exposed) => Ok(exposed.targets.clone()),
        None => name
            .parse::<ParamRef>()
            .map(|t| vec![t])
            .map_err(|_| EditError::UnknownName(name.to_string())),
    }
}

/// Sets a parameter from text (`2.5`, `true`, `linear`, `1,0.5,0`, `#ff8800`) by exposed
/// name or as `node.param`. Nothing changes unless every target accepts the value.
pub fn set_param_text(
    graph: &mut Graph,
    catalog: &Catalog,
    name: &str,
    text: &str,
) -> Result<(), EditError> {
    let targets = resolve_name(graph, name)?;
    let mut values = Vec::new();
    for target in &targets {
        let kind = param_kind(graph, catalog, target)?;
        let value = kind.parse_text(text).map_err(|e| EditError::BadValue {
            param: target.clone(),
            message: e.to_string(),
        })?;
        values.push(value);
    }
    for (target, value) in targets.iter().zip(values) {
        set_param(graph, catalog, target, value)?;
    }
    Ok(())
}

/// Binds every graph input that has an example file to it: what a graph run with no input
/// given at all reads (the standard graphs' sample photograph and mask). Returns the inputs
/// that could not be bound, with why.
pub fn bind_examples(graph: &mut Graph, catalog: &Catalog) -> Vec<(String, EditError)> {
    let examples: Vec<(String, String)> = graph
        .inputs
        .iter()
        .filter(|i| !i.example.is_empty())
        .map(|i| (i.name.clone(), i.example.clone()))
        .collect();
    examples
        .into_iter()
        .filter_map(|(name, file)| {
            bind_input(graph, catalog, &name, &file)
                .err()
                .map(|e| (name, e))
        })
        .collect()
}

/// Points a graph input at a file: sets its image-input node's `path`.
pub fn bind_input(
    graph: &mut Graph,
    catalog: &Catalog,
    input: &str,
    path: &str,
) -> Result<(), EditError> {
    let node = graph
        .input(input)
        .map(|i| i.node.clone())
        .ok_or_else(|| EditError::UnknownInput(input.to_string()))?;
    set_param(
        graph,
        catalog,
        &ParamRef::new(node, "path"),
        ParamValue::Path(path.to_string()),
    )
}

/// Rewrites the paths that image-input nodes read, written relative to the folder `from`, so
/// that they name the same files from the folder `to` (a graph saved elsewhere). Paths that
/// image-output nodes write stay as they are: they belong to the new folder. Returns the
/// nodes whose path changed.
pub fn rebase_input_paths(
    graph: &mut Graph,
    catalog: &Catalog,
    from: &std::path::Path,
    to: &std::path::Path,
) -> Vec<String> {
    let mut changed = Vec::new();
    for node in &mut graph.nodes {
        let Some(kind) = catalog.get(&node.kind) else {
            continue;
        };
        if kind.host != Some(crate::kind::HostKind::ImageInput) {
            continue;
        }
        for spec in &kind.params {
            if !matches!(spec.value, ParamKind::Path { .. }) {
                continue;
            }
            let Some(Literal::Str(text)) = node.params.get(&spec.name) else {
                continue;
            };
            if text.is_empty() {
                continue;
            }
            let rebased = warpgraph_files::paths::rebase(std::path::Path::new(text), from, to);
            let rebased = rebased.to_string_lossy().into_owned();
            if &rebased != text {
                node.params.insert(spec.name.clone(), Literal::Str(rebased));
                changed.push(node.id.clone());
            }
        }
    }
    changed
}

fn port_type(
    graph: &Graph,
    catalog: &Catalog,
    port: &PortRef,
    input: bool,
) -> Result<PortType, EditError> {
    let (_, kind) = node_and_kind(graph, catalog, &port.node)?;
    let ty = if input {
        kind.input(&port.port).map(|p| p.ty)
    } else {
        kind.output(&port.port).map(|p| p.ty)
    };
    ty.ok_or_else(|| EditError::UnknownPort {
        port: port.clone(),
        direction: if input { "input" } else { "output" },
    })
}

/// Whether `start` reaches `target` along edges of one frame (delayed edges do not count),
/// so that an edge `target -> start` would close a cycle.
fn reaches(graph: &Graph, catalog: &Catalog, start: &str, target: &str) -> bool {
    let mut seen = BTreeSet::new();
    let mut stack = vec![start.to_string()];
    while let Some(id) = stack.pop() {
        if id == target {
            return true;
        }
        if seen.insert(id.clone()) {
            stack.extend(
                graph
                    .edges
                    .iter()
                    .filter(|e| e.from.node == id && !crate::delay::is_delayed(graph, catalog, e))
                    .map(|e| e.to.node.clone()),
            );
        }
    }
    false
}

/// Checks that `from -> to` may be added: both ports exist, their types match, the input is
/// free, and no cycle would result.
pub fn check_connect(
    graph: &Graph,
    catalog: &Catalog,
    from: &PortRef,
    to: &PortRef,
) -> Result<(), EditError> {
    let from_type = port_type(graph, catalog, from, false)?;
    let to_type = port_type(graph, catalog, to, true)?;
    if !from_type.connects_to(to_type) {
        return Err(EditError::TypeMismatch {
            from: from.clone(),
            from_type,
            to: to.clone(),
            to_type,
        });
    }
    if let Some(existing) = graph.edge_into(to) {
        return Err(EditError::InputTaken {
            to: to.clone(),
            by: existing.from.clone(),
        });
    }
    if !crate::delay::is_delayed_input(graph, catalog, to)
        && reaches(graph, catalog, &to.node, &from.node)
    {
        return Err(EditError::WouldCycle {
            from: from.clone(),
            to: to.clone(),
        });
    }
    Ok(())
}

/// Adds the edge `from -> to` after [`check_connect`].
pub fn connect(
    graph: &mut Graph,
    catalog: &Catalog,
    from: &PortRef,
    to: &PortRef,
) -> Result<(), EditError> {
    check_connect(graph, catalog, from, to)?;
    graph.edges.push(Edge {
        from: from.clone(),
        to: to.clone(),
    });
    Ok(())
}

/// Connects `from` to `to`, replacing the wire into `to` if there is one, as node editors do
/// when a wire is dropped on an occupied input. Returns the port that fed `to` before; on an
/// error the graph is left as it was.
pub fn connect_replacing(
    graph: &mut Graph,
    catalog: &Catalog,
    from: &PortRef,
    to: &PortRef,
) -> Result<Option<PortRef>, EditError> {
    let old = graph.edges.iter().position(|e| &e.to == to);
    let removed = old.map(|i| (i, graph.edges.remove(i)));
    match check_connect(graph, catalog, from, to) {
        Ok(()) => {
            graph.edges.push(Edge {
                from: from.clone(),
                to: to.clone(),
            });
            Ok(removed.map(|(_, e)| e.from))
        }
        Err(error) => {
            if let Some((i, edge)) = removed {
                graph.edges.insert(i, edge);
            }
            Err(error)
        }
    }
}

/// Removes the edge `from -> to`; returns whether there was one.
pub fn disconnect(graph: &mut Graph, from: &PortRef, to: &PortRef) -> bool {
    let before = graph.edges.len();
    graph.edges.retain(|e| !(&e.from == from && &e.to == to));
    graph.edges.len() != before
}

/// An id not used in `graph`, made from `base` (a kind name or an existing id).
pub fn unique_id(graph: &Graph, base: &str) -> String {
    let stem: String = base
        .trim_end_matches(|c: char| c.is_ascii_digit() || c == '_')
        .chars()
        .filter(|c| c.is_ascii_alphanumeric() || *c == '_' || *c == '-')
        .collect();
    let stem = if stem.is_empty() {
        "node".to_string()
    } else {
        stem
    };
    if graph.node(&stem).is_none() && is_valid_id(&stem) {
        return stem;
    }
    (2..)
        .map(|n| format!("{stem}_{n}"))
        .find(|id| graph.node(id).is_none())
        .expect("some number is free")
}

/// Adds a node of `kind` with its default parameters at `position`; returns its id.
pub fn add_node(
    graph: &mut Graph,
    catalog: &Catalog,
    kind: &str,
    position: (f32, f32),
) -> Result<String, EditError> {
    if catalog.get(kind).is_none() {
        return Err(EditError::UnknownKind {
            node: String::new(),
            kind: kind.to_string(),
        });
    }
    let id = unique_id(graph, kind);
    graph.nodes.push(Node {
        id: id.clone(),
        kind: kind.to_string(),
        position,
        params: BTreeMap::new(),
    });
    Ok(id)
}

/// The nodes `ids` with the edges among them, as a graph of their own (for the clipboard).
pub fn extract(graph: &Graph, ids: &[String]) -> Graph {
    let mut part = Graph::new();
    part.nodes = graph
        .nodes
        .iter()
        .filter(|n| ids.contains(&n.id))
        .cloned()
        .collect();
    part.edges = graph
        .edges
        .iter()
        .filter(|e| ids.contains(&e.from.node) && ids.contains(&e.to.node))
        .cloned()
        .collect();
    part
}

/// Adds the nodes and edges of `part` under fresh ids, moved by `offset`; returns the new ids.
pub fn insert(graph: &mut Graph, part: &Graph, offset: (f32, f32)) -> Vec<String> {
    let mut renamed: HashMap<String, String> = HashMap::new();
    let mut new_ids = Vec::new();
    for node in &part.nodes {
        let id = unique_id(graph, &node.id);
        renamed.insert(node.id.clone(), id.clone());
        graph.nodes.push(Node {
            id: id.clone(),
            kind: node.kind.clone(),
            position: (node.position.0 + offset.0, node.position.1 + offset.1),
            params: node.params.clone(),
        });
        new_ids.push(id);
    }
    for edge in &part.edges {
        if let (Some(a), Some(b)) = (renamed.get(&edge.from.node), renamed.get(&edge.to.node)) {
            graph.edges.push(Edge {
                from: PortRef::new(a, &edge.from.port),
                to: PortRef::new(b, &edge.to.port),
            });
        }
    }
    new_ids
}

/// Removes nodes with everything that refers to them.
pub fn delete(graph: &mut Graph, ids: &[String]) {
    for id in ids {
        graph.remove_node(id);
    }
}
