//! Edits that need the node kinds to be checked: setting parameters by value or from text,
//! by exposed name or as `node.param`, and binding graph inputs to files.

use crate::catalog::Catalog;
use crate::graph::{Graph, ParamRef};
use crate::param::{ParamKind, ParamValue};

#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum EditError {
    #[error("there is no node `{0}`")]
    UnknownNode(String),
    #[error("node `{node}`: node kind `{kind}` is not available")]
    UnknownKind { node: String, kind: String },
    #[error("node `{node}` (kind `{kind}`) has no parameter `{param}`")]
    UnknownParam {
        node: String,
        kind: String,
        param: String,
    },
    #[error("`{0}` is neither an exposed parameter nor of the form `node.parameter`")]
    UnknownName(String),
    #[error("there is no graph input `{0}`")]
    UnknownInput(String),
    #[error("node `{}`, parameter `{}`: {message}", .param.node, .param.param)]
    BadValue { param: ParamRef, message: String },
}

/// The declaration of a node's parameter.
pub fn param_kind<'a>(
    graph: &Graph,
    catalog: &'a Catalog,
    target: &ParamRef,
) -> Result<&'a ParamKind, EditError> {
    let node = graph
        .node(&target.node)
        .ok_or_else(|| EditError::UnknownNode(target.node.clone()))?;
    let kind = catalog
        .get(&node.kind)
        .ok_or_else(|| EditError::UnknownKind {
            node: node.id.clone(),
            kind: node.kind.clone(),
        })?;
    kind.param(&target.param)
        .map(|p| &p.value)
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
