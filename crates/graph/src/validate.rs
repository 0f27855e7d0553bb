//! Graph validation: every problem of a graph against a catalog of node kinds, at once, each
//! naming the node, port or parameter it concerns.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::fmt;

use petgraph::graph::DiGraph;

use crate::catalog::Catalog;
use crate::graph::{GRAPH_VERSION, Graph, ParamRef, PortRef, is_valid_id};
use crate::kind::HostKind;
use crate::param::{ParamError, ParamKind, ParamValue};
use crate::types::PortType;

/// How much a problem matters.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Severity {
    /// Worth a look; the graph still runs.
    Warning,
    /// The graph cannot run.
    Error,
}

/// Which side of a node a port is on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Direction {
    /// An input port.
    Input,
    /// An output port.
    Output,
}

/// One thing wrong with a graph.
#[derive(Clone, Debug, PartialEq)]
pub enum Problem {
    /// The graph declares a version other than [`GRAPH_VERSION`].
    UnsupportedVersion {
        /// The version it declares.
        found: u32,
    },
    /// A node id is empty or uses characters other than ASCII letters, digits, `_` and `-`.
    InvalidNodeId {
        /// The id as written.
        node: String,
    },
    /// Two nodes share an id.
    DuplicateNode {
        /// The shared id.
        node: String,
    },
    /// A node's kind is not in the catalog.
    UnknownKind {
        /// The node's id.
        node: String,
        /// The kind name it gives.
        kind: String,
    },
    /// A group the graph defines cannot be used as a node kind.
    BadGroup {
        /// The group's name.
        group: String,
        /// Why.
        message: String,
    },
    /// A node's kind is one of the graph's groups that could not be made a kind
    /// ([`Problem::BadGroup`] says why).
    UnusableGroup {
        /// The node's id.
        node: String,
        /// The group's name.
        group: String,
        /// Why the group is not a kind.
        why: String,
    },
    /// The graph's groups expand to more than [`crate::group::MAX_EXPANDED_NODES`] nodes.
    TooManyNodes {
        /// What they expand to (saturated at `usize::MAX`).
        count: usize,
    },
    /// An edge, output or exposed parameter names a node that does not exist.
    UnknownNode {
        /// The id named.
        node: String,
        /// What names it, as a message prefix: an edge, a graph input or output, an exposed
        /// parameter or a frame.
        context: String,
    },
    /// An edge or a graph output names a port that the node's kind does not have.
    UnknownPort {
        /// The port named.
        port: PortRef,
        /// The side it was looked for on.
        direction: Direction,
        /// What names it, as a message prefix: an edge or a graph output.
        context: String,
    },
    /// An edge joins ports whose types do not connect (see [`PortType::connects_to`]).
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
    /// More than one edge feeds one input.
    MultipleWriters {
        /// The input port.
        to: PortRef,
        /// The output ports that feed it, in edge order.
        from: Vec<PortRef>,
    },
    /// The edges within one frame (delayed inputs do not count) form a cycle, or a node feeds
    /// itself.
    Cycle {
        /// The nodes on the cycle (one strongly connected set), in file order.
        nodes: Vec<String>,
    },
    /// A required input of a node has no edge.
    MissingInput {
        /// The input port.
        port: PortRef,
    },
    /// A required input is fed only by an optional graph input, which may stay unbound.
    RequiredFromOptional {
        /// The required input port.
        port: PortRef,
        /// The optional graph input whose node feeds it.
        input: String,
    },
    /// A node sets, or an exposed parameter targets, a parameter its kind does not declare.
    UnknownParam {
        /// The parameter named.
        param: ParamRef,
    },
    /// A node's parameter value is of the wrong type or out of range.
    BadParam {
        /// The parameter.
        param: ParamRef,
        /// Why the value is refused.
        error: ParamError,
    },
    /// Two parameters the kind orders (`ordered` in its manifest) set the other way round.
    ParamsOutOfOrder {
        /// The node's id.
        node: String,
        /// The parameter that may not exceed `high`.
        low: String,
        /// Its value on the node, set or default.
        low_value: f64,
        /// The parameter it may not exceed.
        high: String,
        /// Its value on the node, set or default.
        high_value: f64,
    },
    /// Two graph inputs, two graph outputs or two exposed parameters share a name.
    DuplicateName {
        /// Which list: `graph input`, `graph output` or `exposed parameter`.
        what: &'static str,
        /// The shared name.
        name: String,
    },
    /// A graph output's name is not a plain file name ([`crate::graph::output_name_problem`]):
    /// it would write outside the output folder.
    InvalidOutputName {
        /// The name as written.
        name: String,
        /// Why it is refused.
        why: &'static str,
    },
    /// A graph input names a node that is not an image-input node.
    InputNotImageSource {
        /// The graph input's name.
        input: String,
        /// The node it names.
        node: String,
        /// That node's kind.
        kind: String,
    },
    /// Targets of one exposed parameter have different types (or enums of different choices).
    ExposedTypeMismatch {
        /// The exposed parameter's name.
        name: String,
        /// Its first target whose kind is known.
        first: ParamRef,
        /// A target whose type differs from the first's.
        other: ParamRef,
    },
    /// Targets of one exposed parameter hold different values: a warning, since setting the
    /// parameter makes them agree.
    ExposedValuesDiffer {
        /// The exposed parameter's name.
        name: String,
        /// Its first target whose kind is known.
        first: ParamRef,
        /// A target whose value differs from the first's.
        other: ParamRef,
    },
}

impl Problem {
    /// How much the problem matters: a warning for [`Problem::ExposedValuesDiffer`], an error
    /// for every other problem.
    pub fn severity(&self) -> Severity {
        match self {
            Problem::ExposedValuesDiffer { .. } => Severity::Warning,
            _ => Severity::Error,
        }
    }

    /// The node the problem is pinned to, for editors that draw it there.
    pub fn node(&self) -> Option<&str> {
        match self {
            Problem::InvalidNodeId { node }
            | Problem::DuplicateNode { node }
            | Problem::UnknownKind { node, .. }
            | Problem::UnusableGroup { node, .. }
            | Problem::InputNotImageSource { node, .. }
            | Problem::ParamsOutOfOrder { node, .. } => Some(node),
            Problem::UnknownPort { port, .. }
            | Problem::MissingInput { port }
            | Problem::RequiredFromOptional { port, .. } => Some(&port.node),
            Problem::TypeMismatch { to, .. } | Problem::MultipleWriters { to, .. } => {
                Some(&to.node)
            }
            Problem::UnknownParam { param } | Problem::BadParam { param, .. } => Some(&param.node),
            Problem::Cycle { nodes } => nodes.first().map(String::as_str),
            _ => None,
        }
    }
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Problem::UnsupportedVersion { found } => write!(
                f,
                "graph version {found} is not supported (this build reads version {GRAPH_VERSION})"
            ),
            Problem::InvalidNodeId { node } => match node
                .chars()
                .enumerate()
                .find(|(_, c)| !(c.is_ascii_alphanumeric() || *c == '_' || *c == '-'))
            {
                None => write!(f, "a node has an empty id"),
                Some((i, c)) => write!(
                    f,
                    "node id {node:?}: character {} is {c:?}; ids may use only ASCII letters, digits, `_` and `-`",
                    i + 1
                ),
            },
            Problem::DuplicateNode { node } => write!(f, "node `{node}`: the id is used twice"),
            Problem::UnknownKind { node, kind } => {
                write!(f, "node `{node}`: unknown node kind `{kind}`")
            }
            Problem::BadGroup { group, message } => write!(f, "group `{group}`: {message}"),
            Problem::UnusableGroup { node, group, why } => {
                write!(f, "node `{node}`: group `{group}` cannot be used: {why}")
            }
            Problem::TooManyNodes { count } => match crate::group::expansion_problem(*count) {
                Some(why) => write!(f, "the graph is too large: {why}"),
                None => write!(f, "the graph is too large ({count} nodes once expanded)"),
            },
            Problem::UnknownNode { node, context } => {
                write!(f, "{context}: there is no node `{node}`")
            }
            Problem::UnknownPort {
                port,
                direction,
                context,
            } => {
                let d = match direction {
                    Direction::Input => "input",
                    Direction::Output => "output",
                };
                write!(
                    f,
                    "{context}: node `{}` has no {d} port `{}`",
                    port.node, port.port
                )
            }
            Problem::TypeMismatch {
                from,
                from_type,
                to,
                to_type,
            } => write!(
                f,
                "node `{}`, port `{}`: type mismatch: `{from}` gives {from_type} but `{to}` takes {to_type}",
                to.node, to.port
            ),
            Problem::MultipleWriters { to, from } => {
                let list: Vec<String> = from.iter().map(|p| format!("`{p}`")).collect();
                write!(
                    f,
                    "node `{}`, port `{}`: input has {} writers ({}); an input takes one edge",
                    to.node,
                    to.port,
                    from.len(),
                    list.join(", ")
                )
            }
            Problem::Cycle { nodes } => {
                let list: Vec<String> = nodes.iter().map(|n| format!("`{n}`")).collect();
                write!(f, "cycle through nodes {}", list.join(", "))
            }
            Problem::MissingInput { port } => write!(
                f,
                "node `{}`, port `{}`: required input is not connected",
                port.node, port.port
            ),
            Problem::RequiredFromOptional { port, input } => write!(
                f,
                "node `{}`, port `{}`: required input is fed only by the optional graph input `{input}`",
                port.node, port.port
            ),
            Problem::UnknownParam { param } => write!(
                f,
                "node `{}`: unknown parameter `{}`",
                param.node, param.param
            ),
            Problem::ParamsOutOfOrder {
                node,
                low,
                low_value,
                high,
                high_value,
            } => write!(
                f,
                "node `{node}`: `{low}` ({}) is greater than `{high}` ({}); it may not be",
                crate::param::format_number(*low_value),
                crate::param::format_number(*high_value)
            ),
            Problem::BadParam { param, error } => write!(
                f,
                "node `{}`, parameter `{}`: {error}",
                param.node, param.param
            ),
            Problem::DuplicateName { what, name } => {
                write!(f, "{what} `{name}` is declared twice")
            }
            Problem::InvalidOutputName { name, why } => {
                write!(f, "graph output {name:?}: not a valid output name: {why}")
            }
            Problem::InputNotImageSource { input, node, kind } => write!(
                f,
                "graph input `{input}`: node `{node}` is a `{kind}`, not an image-input node"
            ),
            Problem::ExposedTypeMismatch { name, first, other } => write!(
                f,
                "exposed parameter `{name}`: targets `{first}` and `{other}` have different types"
            ),
            Problem::ExposedValuesDiffer { name, first, other } => write!(
                f,
                "exposed parameter `{name}`: targets `{first}` and `{other}` hold different values"
            ),
        }
    }
}

/// A problem with its severity, as reported to users.
#[derive(Clone, Debug, PartialEq)]
pub struct Diagnostic {
    /// How much it matters.
    pub severity: Severity,
    /// What is wrong.
    pub problem: Problem,
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.severity {
            Severity::Error => write!(f, "error: {}", self.problem),
            Severity::Warning => write!(f, "warning: {}", self.problem),
        }
    }
}

/// Whether a list of diagnostics holds at least one error.
pub fn has_errors(diagnostics: &[Diagnostic]) -> bool {
    diagnostics.iter().any(|d| d.severity == Severity::Error)
}

/// Checks a graph against the node kinds of `catalog` and returns every problem found.
pub fn validate(graph: &Graph, catalog: &Catalog) -> Vec<Diagnostic> {
    // The graph's own groups are kinds for its nodes.
    validate_in_scope(graph, &crate::group::scope(catalog, graph))
}

/// [`validate`] against a scope already made for `graph` (its groups built once).
pub fn validate_in_scope(graph: &Graph, scoped: &crate::group::Scope<'_>) -> Vec<Diagnostic> {
    let mut problems = Vec::new();
    for (group, message) in &scoped.errors {
        problems.push(Problem::BadGroup {
            group: group.clone(),
            message: message.clone(),
        });
    }
    let catalog: &Catalog = &scoped.catalog;
    // Every lookup by id goes through this index, so validation stays linear in the size
    // of the graph (a search per edge made 50,000 nodes take most of a minute).
    let mut by_id: HashMap<&str, &crate::Node> = HashMap::with_capacity(graph.nodes.len());
    for node in &graph.nodes {
        by_id.entry(node.id.as_str()).or_insert(node);
    }
    let node_of = |id: &str| by_id.get(id).copied();
    let expanded = crate::group::expanded_node_count(graph, catalog);
    if expanded > crate::group::MAX_EXPANDED_NODES {
        problems.push(Problem::TooManyNodes { count: expanded });
    }
    if graph.version != GRAPH_VERSION {
        problems.push(Problem::UnsupportedVersion {
            found: graph.version,
        });
    }

    // Nodes, kinds and parameters.
    let mut ids = BTreeSet::new();
    for node in &graph.nodes {
        if !is_valid_id(&node.id) {
            problems.push(Problem::InvalidNodeId {
                node: node.id.clone(),
            });
        }
        if !ids.insert(node.id.as_str()) {
            problems.push(Problem::DuplicateNode {
                node: node.id.clone(),
            });
        }
        let Some(kind) = catalog.get(&node.kind) else {
            match scoped.errors.iter().find(|(group, _)| *group == node.kind) {
                Some((group, why)) => problems.push(Problem::UnusableGroup {
                    node: node.id.clone(),
                    group: group.clone(),
                    why: why.clone(),
                }),
                None => problems.push(Problem::UnknownKind {
                    node: node.id.clone(),
                    kind: node.kind.clone(),
                }),
            }
            continue;
        };
        let number = |name: &str| -> Option<f64> {
            let spec = kind.param(name)?;
            let value = match node.params.get(name) {
                Some(literal) => spec.value.coerce(literal).ok()?,
                None => spec.value.default_value(),
            };
            match value {
                ParamValue::Float(v) => Some(v),
                ParamValue::Int(v) => Some(v as f64),
                _ => None,
            }
        };
        for (low, high) in &kind.ordered {
            if let (Some(low_value), Some(high_value)) = (number(low), number(high))
                && low_value > high_value
            {
                problems.push(Problem::ParamsOutOfOrder {
                    node: node.id.clone(),
                    low: low.clone(),
                    low_value,
                    high: high.clone(),
                    high_value,
                });
            }
        }
        for (name, literal) in &node.params {
            let param = ParamRef::new(&node.id, name);
            match kind.param(name) {
                None => problems.push(Problem::UnknownParam { param }),
                Some(spec) => {
                    if let Err(error) = spec.value.coerce(literal) {
                        problems.push(Problem::BadParam { param, error });
                    }
                }
            }
        }
    }

    // Port types as far as nodes and kinds are known: `Ok(None)` when the node or its kind
    // is missing (reported elsewhere), `Err` when the kind has no such port.
    let port_type = |port: &PortRef, direction: Direction| -> Result<Option<PortType>, Direction> {
        let Some(kind) = node_of(&port.node).and_then(|n| catalog.get(&n.kind)) else {
            return Ok(None);
        };
        let ty = match direction {
            Direction::Input => kind.input(&port.port).map(|i| i.ty),
            Direction::Output => kind.output(&port.port).map(|o| o.ty),
        };
        ty.map(Some).ok_or(direction)
    };
    let unknown_port = |port: &PortRef, direction: Direction, context: &str| Problem::UnknownPort {
        port: port.clone(),
        direction,
        context: context.to_string(),
    };

    // Edges.
    let mut writers: BTreeMap<&PortRef, Vec<PortRef>> = BTreeMap::new();
    for edge in &graph.edges {
        let context = format!("edge `{} -> {}`", edge.from, edge.to);
        let mut endpoints_ok = true;
        for node in [&edge.from.node, &edge.to.node] {
            if node_of(node).is_none() {
                problems.push(Problem::UnknownNode {
                    node: node.clone(),
                    context: context.clone(),
                });
                endpoints_ok = false;
            }
        }
        if !endpoints_ok {
            continue;
        }
        let from = port_type(&edge.from, Direction::Output);
        let to = port_type(&edge.to, Direction::Input);
        if let Err(direction) = from {
            problems.push(unknown_port(&edge.from, direction, &context));
        }
        if let Err(direction) = to {
            problems.push(unknown_port(&edge.to, direction, &context));
        }
        if let (Ok(Some(from_type)), Ok(Some(to_type))) = (from, to)
            && !from_type.connects_to(to_type)
        {
            problems.push(Problem::TypeMismatch {
                from: edge.from.clone(),
                from_type,
                to: edge.to.clone(),
                to_type,
            });
        }
        writers.entry(&edge.to).or_default().push(edge.from.clone());
    }
    for (to, from) in &writers {
        if from.len() > 1 {
            problems.push(Problem::MultipleWriters {
                to: (*to).clone(),
                from: from.clone(),
            });
        }
    }

    // Graph inputs.
    let mut input_names = BTreeSet::new();
    let mut optional_sources: HashMap<&str, &str> = HashMap::new();
    for input in &graph.inputs {
        if !input_names.insert(input.name.as_str()) {
            problems.push(Problem::DuplicateName {
                what: "graph input",
                name: input.name.clone(),
            });
        }
        match node_of(&input.node) {
            None => problems.push(Problem::UnknownNode {
                node: input.node.clone(),
                context: format!("graph input `{}`", input.name),
            }),
            Some(node) => {
                if let Some(kind) = catalog.get(&node.kind)
                    && kind.host != Some(HostKind::ImageInput)
                {
                    problems.push(Problem::InputNotImageSource {
                        input: input.name.clone(),
                        node: node.id.clone(),
                        kind: node.kind.clone(),
                    });
                }
                if input.optional {
                    optional_sources.insert(node.id.as_str(), input.name.as_str());
                }
            }
        }
    }

    // Required inputs.
    for node in &graph.nodes {
        let Some(kind) = catalog.get(&node.kind) else {
            continue;
        };
        for port in kind.inputs.iter().filter(|p| !p.optional) {
            let port_ref = PortRef::new(&node.id, &port.name);
            match writers.get(&port_ref).and_then(|w| w.first()) {
                None => problems.push(Problem::MissingInput { port: port_ref }),
                Some(from) => {
                    if let Some(input) = optional_sources.get(from.node.as_str()) {
                        problems.push(Problem::RequiredFromOptional {
                            port: port_ref,
                            input: input.to_string(),
                        });
                    }
                }
            }
        }
    }

    // Graph outputs.
    let mut output_names = BTreeSet::new();
    for output in &graph.outputs {
        if !output_names.insert(output.name.as_str()) {
            problems.push(Problem::DuplicateName {
                what: "graph output",
                name: output.name.clone(),
            });
        }
        if let Some(why) = crate::graph::output_name_problem(&output.name) {
            problems.push(Problem::InvalidOutputName {
                name: output.name.clone(),
                why,
            });
        }
        let context = format!("graph output `{}`", output.name);
        if node_of(&output.port.node).is_none() {
            problems.push(Problem::UnknownNode {
                node: output.port.node.clone(),
                context,
            });
        } else if let Err(direction) = port_type(&output.port, Direction::Output) {
            problems.push(unknown_port(&output.port, direction, &context));
        }
    }

    // Exposed parameters.
    let mut exposed_names = BTreeSet::new();
    for exposed in &graph.parameters {
        if !exposed_names.insert(exposed.name.as_str()) {
            problems.push(Problem::DuplicateName {
                what: "exposed parameter",
                name: exposed.name.clone(),
            });
        }
        let mut first: Option<(&ParamRef, &ParamKind, ParamValue)> = None;
        for target in &exposed.targets {
            let Some(node) = node_of(&target.node) else {
                problems.push(Problem::UnknownNode {
                    node: target.node.clone(),
                    context: format!("exposed parameter `{}`", exposed.name),
                });
                continue;
            };
            let Some(kind) = catalog.get(&node.kind) else {
                continue;
            };
            let Some(spec) = kind.param(&target.param) else {
                problems.push(Problem::UnknownParam {
                    param: target.clone(),
                });
                continue;
            };
            let value = node
                .params
                .get(&target.param)
                .and_then(|l| spec.value.coerce(l).ok())
                .unwrap_or_else(|| spec.value.default_value());
            match &first {
                None => first = Some((target, &spec.value, value)),
                Some((first_ref, first_kind, first_value)) => {
                    if !same_param_type(first_kind, &spec.value) {
                        problems.push(Problem::ExposedTypeMismatch {
                            name: exposed.name.clone(),
                            first: (*first_ref).clone(),
                            other: target.clone(),
                        });
                    } else if *first_value != value {
                        problems.push(Problem::ExposedValuesDiffer {
                            name: exposed.name.clone(),
                            first: (*first_ref).clone(),
                            other: target.clone(),
                        });
                    }
                }
            }
        }
    }

    for frame in &graph.frames {
        for node in frame.nodes.iter().filter(|n| node_of(n).is_none()) {
            problems.push(Problem::UnknownNode {
                node: node.clone(),
                context: format!("frame `{}`", frame.label),
            });
        }
    }

    // A loop through a previous-frame node's `value` is a delay, not a cycle.
    problems.extend(find_cycles(&crate::delay::within_frame(graph, catalog)));

    let mut diagnostics: Vec<Diagnostic> = problems
        .into_iter()
        .map(|problem| Diagnostic {
            severity: problem.severity(),
            problem,
        })
        .collect();
    // Errors first, each group in the order found.
    diagnostics.sort_by_key(|d| std::cmp::Reverse(d.severity));
    diagnostics
}

fn same_param_type(a: &ParamKind, b: &ParamKind) -> bool {
    match (a, b) {
        (ParamKind::Enum { choices: x, .. }, ParamKind::Enum { choices: y, .. }) => x == y,
        _ => a.type_name() == b.type_name(),
    }
}

/// Every strongly connected component of more than one node, and every self-loop.
fn find_cycles(graph: &Graph) -> Vec<Problem> {
    let mut g = DiGraph::<&str, ()>::new();
    let mut index = HashMap::new();
    for node in &graph.nodes {
        index
            .entry(node.id.as_str())
            .or_insert_with(|| g.add_node(node.id.as_str()));
    }
    let mut self_loops = BTreeSet::new();
    for edge in &graph.edges {
        if let (Some(&a), Some(&b)) = (
            index.get(edge.from.node.as_str()),
            index.get(edge.to.node.as_str()),
        ) {
            if a == b {
                self_loops.insert(edge.from.node.clone());
            }
            g.add_edge(a, b, ());
        }
    }
    let order: HashMap<&str, usize> = graph
        .nodes
        .iter()
        .enumerate()
        .map(|(i, n)| (n.id.as_str(), i))
        .collect();
    let mut cycles: Vec<Problem> = petgraph::algo::tarjan_scc(&g)
        .into_iter()
        .filter(|scc| scc.len() > 1)
        .map(|scc| {
            let mut nodes: Vec<String> = scc.iter().map(|&i| g[i].to_string()).collect();
            nodes.sort_by_key(|n| order.get(n.as_str()).copied().unwrap_or(usize::MAX));
            Problem::Cycle { nodes }
        })
        .collect();
    cycles.extend(
        self_loops
            .into_iter()
            .map(|n| Problem::Cycle { nodes: vec![n] }),
    );
    cycles
}
