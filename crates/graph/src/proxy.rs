//! A proxy: a copy of a graph that computes the same thing at a fraction of the resolution,
//! for a quick first picture of a large image while the full evaluation runs (as Nuke and
//! Natron do).
//!
//! The copy lives beside the graph in one evaluation graph, each node `n` as `proxy/n` (`/`
//! never appears in a written id), so the engine caches and updates both incrementally and a
//! slider move re-runs the same few nodes in each. Image-input nodes are copied too and read
//! the same files; the engine hands a copy the image at the proxy's resolution. Parameters
//! given in pixels ([`ParamUnit::Pixels`]: a blur's sigma, the scale range of a scale
//! selection, a constant's size) are multiplied by the factor, so that the proxy is the same
//! computation on a smaller image, not a different one. Image-output nodes are not copied:
//! a proxy never writes a file.

use crate::catalog::Catalog;
use crate::graph::{Edge, Graph, Node, PortRef};
use crate::kind::HostKind;
use crate::param::{Literal, ParamKind, ParamUnit};

/// What a proxy node's id starts with.
pub const PREFIX: &str = "proxy/";

/// The id of node `id`'s proxy copy.
pub fn proxy_id(id: &str) -> String {
    format!("{PREFIX}{id}")
}

/// The port of `port`'s proxy copy.
pub fn proxy_port(port: &PortRef) -> PortRef {
    PortRef::new(proxy_id(&port.node), port.port.clone())
}

/// The node a proxy copy stands for, if `id` is one.
pub fn full_id(id: &str) -> Option<&str> {
    id.strip_prefix(PREFIX)
}

/// `graph` (without groups) with its proxy copy at `factor` (0 < factor < 1) of the
/// resolution added. Nodes of kinds the catalog does not know are copied as they are
/// (validation reports them on the graph itself).
pub fn with_proxy(graph: &Graph, catalog: &Catalog, factor: f64) -> Graph {
    let mut out = graph.clone();
    let copied = |node: &Node| {
        catalog
            .get(&node.kind)
            .is_none_or(|k| k.host != Some(HostKind::ImageOutput))
    };
    for node in graph.nodes.iter().filter(|n| copied(n)) {
        let mut copy = node.clone();
        copy.id = proxy_id(&node.id);
        if let Some(kind) = catalog.get(&node.kind) {
            for spec in &kind.params {
                if spec.unit != Some(ParamUnit::Pixels) {
                    continue;
                }
                let value = node
                    .params
                    .get(&spec.name)
                    .cloned()
                    .unwrap_or_else(|| spec.value.default_value().to_literal());
                if let Some(scaled) = scale_pixels(&spec.value, &value, factor) {
                    copy.params.insert(spec.name.clone(), scaled);
                }
            }
        }
        out.nodes.push(copy);
    }
    for edge in &graph.edges {
        let both_copied = [&edge.from.node, &edge.to.node]
            .iter()
            .all(|id| graph.node(id).is_some_and(copied));
        if both_copied {
            out.edges.push(Edge {
                from: proxy_port(&edge.from),
                to: proxy_port(&edge.to),
            });
        }
    }
    out
}

/// A length in pixels at `factor` of the resolution, kept within the parameter's range
/// (whole numbers rounded).
fn scale_pixels(kind: &ParamKind, value: &Literal, factor: f64) -> Option<Literal> {
    match (kind, value) {
        (ParamKind::Float { min, max, .. }, Literal::Float(v)) => Some(Literal::Float(
            (v * factor)
                .max(min.unwrap_or(f64::MIN))
                .min(max.unwrap_or(f64::MAX)),
        )),
        (ParamKind::Float { min, max, .. }, Literal::Int(v)) => Some(Literal::Float(
            (*v as f64 * factor)
                .max(min.unwrap_or(f64::MIN))
                .min(max.unwrap_or(f64::MAX)),
        )),
        (ParamKind::Int { min, max, .. }, Literal::Int(v)) => {
            let scaled = (*v as f64 * factor).round() as i64;
            Some(Literal::Int(
                scaled
                    .max(min.unwrap_or(i64::MIN))
                    .min(max.unwrap_or(i64::MAX)),
            ))
        }
        _ => None,
    }
}

/// The factor for a proxy of an image of `pixels` pixels: none at or below `above` pixels;
/// else the largest power of 1/2 that brings it to `target` pixels or fewer.
pub fn factor_for(pixels: u64, above: u64, target: u64) -> Option<f64> {
    if pixels <= above {
        return None;
    }
    let mut factor = 1.0;
    let mut reduced = pixels as f64;
    while reduced > target.max(1) as f64 && factor > 1.0 / 64.0 {
        factor *= 0.5;
        reduced *= 0.25;
    }
    (factor < 1.0).then_some(factor)
}
