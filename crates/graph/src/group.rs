//! Groups: a graph used as a node kind.
//!
//! A group is a graph whose named inputs, outputs and exposed parameters become the ports and
//! parameters of a node. It is defined in the `groups` of the graph that uses it (the editor's
//! "collapse into group") or in a `*.graph.ron` file of a node folder (a reusable kind in the
//! library). Validation and editing see a group node as one node of a kind built here
//! ([`group_kind`]); evaluation runs the graph [`flatten`] makes, in which every group node is
//! replaced by its nodes, under ids `group/inner`, wired to what fed and read the group node.
//!
//! Kinds resolve lexically: a graph sees the library's kinds, the groups of the graphs it is
//! nested in, and its own ([`scope`]).

use std::borrow::Cow;
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::catalog::Catalog;
use crate::graph::{Edge, ExposedParam, Graph, GraphOutput, ParamRef, PortRef, is_valid_id};
use crate::kind::{HostKind, InputPort, Levels, NodeKind, TextureSpec};
use crate::param::{Literal, ParamKind, ParamSpec};
use crate::validate::{Severity, validate};

/// Joins a group node's id and an inner node's id in a flattened graph (`warp/coherence`).
/// Graph files may not use it in ids, so a flattened id never collides with a written one.
pub const SEPARATOR: char = '/';

/// How deeply groups may nest; deeper nesting is refused (a group file using itself through
/// another one would otherwise never end).
pub const MAX_DEPTH: usize = 16;

/// How deeply group definitions may nest inside one file (`groups` inside a group's graph):
/// each level is validated as a kind of the level around it, so the cost doubles per level.
pub const MAX_NESTING: usize = 8;

/// The most nodes a graph may have once its groups are expanded. Groups multiply: a file of a
/// few kilobytes, each of 15 groups using the next one 4 times, expands to 4^15 nodes, so the
/// count is bounded where it is known (each group kind carries its own, see
/// [`GroupDef::expanded_nodes`]), before anything is expanded.
pub const MAX_EXPANDED_NODES: usize = 100_000;

/// The category group kinds are listed under.
pub const CATEGORY: &str = "groups";

/// What a group kind runs.
#[derive(Clone, Debug, PartialEq)]
pub struct GroupDef {
    /// The graph, with its named inputs, outputs and exposed parameters.
    pub graph: Graph,
    /// The folder its relative input paths are written from: a group file's folder. `None`
    /// for a group defined inside a graph, whose paths are relative to that graph's folder.
    pub folder: Option<PathBuf>,
    /// How many nodes one node of this kind expands to ([`expanded_node_count`] of its
    /// graph): set by [`group_kind`], which refuses a group beyond [`MAX_EXPANDED_NODES`].
    pub expanded_nodes: usize,
}

impl GroupDef {
    /// A definition not yet made a kind ([`group_kind`] counts its nodes).
    pub fn new(graph: Graph, folder: Option<PathBuf>) -> GroupDef {
        GroupDef {
            graph,
            folder,
            expanded_nodes: 0,
        }
    }
}

/// How many nodes `graph` has once every group node is expanded (nodes of kinds `catalog`
/// does not know count one), saturating: linear in the graph, since each group kind
/// carries its own count.
pub fn expanded_node_count(graph: &Graph, catalog: &Catalog) -> usize {
    graph
        .nodes
        .iter()
        .map(|n| {
            catalog
                .get(&n.kind)
                .and_then(|k| k.group.as_ref())
                .map_or(1, |def| def.expanded_nodes.max(1))
        })
        .fold(0usize, usize::saturating_add)
}

/// The problem with a graph of `count` expanded nodes, if it has more than
/// [`MAX_EXPANDED_NODES`].
pub fn expansion_problem(count: usize) -> Option<String> {
    (count > MAX_EXPANDED_NODES).then(|| {
        format!(
            "its groups expand to {} nodes, more than the {MAX_EXPANDED_NODES} a graph may have",
            if count == usize::MAX {
                "too many".to_string()
            } else {
                count.to_string()
            }
        )
    })
}

/// The catalog a graph's nodes resolve against: `catalog` and the graph's own groups.
pub struct Scope<'c> {
    /// The kinds, groups included.
    pub catalog: Cow<'c, Catalog>,
    /// Groups that could not be made kinds, with why.
    pub errors: Vec<(String, String)>,
}

/// `catalog` extended by the groups `graph` defines. A group may use another group of the
/// same graph; one that uses itself, directly or not, is refused.
pub fn scope<'c>(catalog: &'c Catalog, graph: &Graph) -> Scope<'c> {
    if graph.groups.is_empty() {
        return Scope {
            catalog: Cow::Borrowed(catalog),
            errors: Vec::new(),
        };
    }
    let mut extended = catalog.clone();
    let mut errors = Vec::new();
    if nesting(graph, MAX_NESTING + 1) > MAX_NESTING {
        for name in graph.groups.keys() {
            errors.push((
                name.clone(),
                format!("group definitions are nested more than {MAX_NESTING} deep"),
            ));
        }
        return Scope {
            catalog: Cow::Owned(extended),
            errors,
        };
    }
    let mut defs = Vec::new();
    for (name, inner) in &graph.groups {
        if catalog.get(name).is_some() {
            errors.push((
                name.clone(),
                format!("the name `{name}` is already a node kind's"),
            ));
        } else {
            let def = GroupDef::new(inner.clone(), None);
            defs.push((name.clone(), def, PathBuf::new()));
        }
    }
    errors.extend(
        build_groups(&mut extended, defs)
            .into_iter()
            .map(|(name, _, why)| (name, why)),
    );
    Scope {
        catalog: Cow::Owned(extended),
        errors,
    }
}

/// Adds the groups `defs` (name, definition, file it came from) to `catalog` as kinds. A
/// group is built once every group it uses is, so groups may use each other in any order;
/// a pass that builds none ends it, and what is left (a circle, an invalid graph) is
/// returned with why.
pub fn build_groups(
    catalog: &mut Catalog,
    defs: Vec<(String, GroupDef, PathBuf)>,
) -> Vec<(String, PathBuf, String)> {
    let mut pending: Vec<(String, GroupDef, PathBuf, String)> = defs
        .into_iter()
        .map(|(name, def, origin)| (name, def, origin, String::new()))
        .collect();
    loop {
        let before = pending.len();
        let mut left = Vec::new();
        for (name, def, origin, _) in pending {
            match group_kind(&name, def.clone(), catalog, &origin) {
                Ok(kind) => {
                    catalog.insert(kind);
                }
                Err(why) => left.push((name, def, origin, why)),
            }
        }
        pending = left;
        if pending.is_empty() || pending.len() == before {
            break;
        }
    }
    let uses: BTreeMap<&str, Vec<&str>> = pending
        .iter()
        .map(|(name, def, _, _)| {
            let used = def
                .graph
                .nodes
                .iter()
                .map(|n| n.kind.as_str())
                .filter(|k| !def.graph.groups.contains_key(*k))
                .filter(|k| pending.iter().any(|(other, ..)| other == k))
                .collect();
            (name.as_str(), used)
        })
        .collect();
    // Say why in terms of groups where it is one: a circle, or a group that failed.
    let reasons: Vec<Option<String>> = pending
        .iter()
        .map(|(name, ..)| match circle_through(name, &uses) {
            Some(path) => Some(format!(
                "it uses itself ({}); a group cannot contain itself",
                path.join(" -> ")
            )),
            None => uses
                .get(name.as_str())
                .and_then(|used| used.first())
                .map(|used| format!("it uses group `{used}`, which cannot be used")),
        })
        .collect();
    // Groups that fail on their own come first: they are the cause of the rest.
    let mut failed: Vec<_> = pending.into_iter().zip(reasons).collect();
    failed.sort_by_key(|(_, reason)| reason.is_some());
    failed
        .into_iter()
        .map(|((name, _, origin, why), reason)| (name, origin, reason.unwrap_or(why)))
        .collect()
}

/// The shortest path of group uses from `start` back to itself, if there is one.
fn circle_through(start: &str, uses: &BTreeMap<&str, Vec<&str>>) -> Option<Vec<String>> {
    let mut came_from: BTreeMap<&str, &str> = BTreeMap::new();
    let mut queue = std::collections::VecDeque::from([start]);
    while let Some(at) = queue.pop_front() {
        for &next in uses.get(at).into_iter().flatten() {
            if next == start {
                let mut path = vec![start.to_string()];
                let mut back = at;
                let mut middle = Vec::new();
                while back != start {
                    middle.push(back.to_string());
                    back = came_from[back];
                }
                path.extend(middle.into_iter().rev());
                path.push(start.to_string());
                return Some(path);
            }
            if next != start && !came_from.contains_key(next) {
                came_from.insert(next, at);
                queue.push_back(next);
            }
        }
    }
    None
}

/// How deeply `graph.groups` nest, counted up to `limit` (so a hostile file costs no more).
fn nesting(graph: &Graph, limit: usize) -> usize {
    if graph.groups.is_empty() || limit == 0 {
        return 0;
    }
    1 + graph
        .groups
        .values()
        .map(|g| nesting(g, limit - 1))
        .max()
        .unwrap_or(0)
}

/// The node kind of a group named `name`: its named inputs as input ports (of the type their
/// image-input node gives), its named outputs as output ports, its exposed parameters as
/// parameters (defaulting to what the nodes inside hold). The graph must validate against
/// `catalog`; `origin` is the file it came from, if any.
pub fn group_kind(
    name: &str,
    def: GroupDef,
    catalog: &Catalog,
    origin: &Path,
) -> Result<NodeKind, String> {
    if !is_valid_id(name) {
        return Err(format!(
            "the group name `{name}` may use only letters, digits, `_` and `-`"
        ));
    }
    let graph = &def.graph;
    // One scope for validation and for the types below (validating nested groups twice
    // would double the cost at every level).
    let inner = scope(catalog, graph);
    let errors: Vec<String> = crate::validate::validate_in_scope(graph, &inner)
        .into_iter()
        .filter(|d| d.severity == Severity::Error)
        .map(|d| d.problem.to_string())
        .collect();
    if !errors.is_empty() {
        let shown = errors
            .iter()
            .take(3)
            .cloned()
            .collect::<Vec<_>>()
            .join("; ");
        let more = match errors.len() {
            n if n > 3 => format!(" (and {} more)", n - 3),
            _ => String::new(),
        };
        return Err(format!("its graph is not valid: {shown}{more}"));
    }
    // Files are written only where the user's run checks them: at the top of the graph it
    // runs. A group may be used many times, and from a library, so one inside would write
    // one file from many places, out of sight of those checks.
    if let Some(sink) = graph.nodes.iter().find(|n| {
        inner
            .catalog
            .get(&n.kind)
            .is_some_and(|k| k.host == Some(HostKind::ImageOutput))
    }) {
        return Err(format!(
            "node `{}` is an image-output node, and a group cannot write files: make what it \
             writes a group output, and write that from the graph using the group",
            sink.id
        ));
    }
    let expanded_nodes = expanded_node_count(graph, &inner.catalog);
    if let Some(why) = expansion_problem(expanded_nodes) {
        return Err(why);
    }
    let kind_of = |node: &str| {
        graph
            .node(node)
            .and_then(|n| inner.catalog.get(&n.kind))
            .cloned()
    };

    let mut inputs = Vec::new();
    for input in &graph.inputs {
        let ty = kind_of(&input.node)
            .and_then(|k| k.outputs.first().map(|o| o.ty))
            .ok_or_else(|| format!("input `{}` has no type", input.name))?;
        inputs.push(InputPort {
            name: input.name.clone(),
            ty,
            optional: input.optional,
            default: [0.0; 4],
            description: input.description.clone(),
        });
    }
    let mut outputs = Vec::new();
    for output in &graph.outputs {
        let ty = kind_of(&output.port.node)
            .and_then(|k| k.output(&output.port.port).map(|o| o.ty))
            .ok_or_else(|| format!("output `{}` has no type", output.name))?;
        outputs.push(TextureSpec {
            name: output.name.clone(),
            ty,
            size: None,
            levels: Levels::default(),
            description: output.description.clone(),
        });
    }
    let mut params = Vec::new();
    for exposed in &graph.parameters {
        let Some(target) = exposed.targets.first() else {
            continue;
        };
        let spec = kind_of(&target.node)
            .and_then(|k| k.param(&target.param).cloned())
            .ok_or_else(|| format!("parameter `{}` has no type", exposed.name))?;
        let held = graph
            .node(&target.node)
            .and_then(|n| n.params.get(&target.param))
            .and_then(|literal| spec.value.coerce(literal).ok())
            .unwrap_or_else(|| spec.value.default_value());
        let description = if exposed.description.is_empty() {
            spec.description.clone()
        } else {
            exposed.description.clone()
        };
        params.push(ParamSpec {
            name: exposed.name.clone(),
            value: spec.value.with_default(&held),
            description,
            unit: spec.unit,
        });
    }
    let mut names = BTreeSet::new();
    for port in inputs
        .iter()
        .map(|p| &p.name)
        .chain(outputs.iter().map(|p| &p.name))
    {
        if !names.insert(port) {
            return Err(format!("the port name `{port}` is used twice"));
        }
    }

    let text = graph.to_ron().unwrap_or_default();
    let folder = def
        .folder
        .as_ref()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_default();
    let revision = crate::revision::revision([text.as_bytes(), folder.as_bytes()]);
    Ok(NodeKind {
        name: name.to_string(),
        category: CATEGORY.to_string(),
        description: graph.description.clone(),
        inputs,
        outputs,
        params,
        temporaries: Vec::new(),
        passes: Vec::new(),
        host: None,
        ordered: Vec::new(),
        identity: None,
        writes_before_reads: false,
        origin: origin.to_path_buf(),
        group: Some(Arc::new(GroupDef {
            expanded_nodes,
            ..def
        })),
        revision,
    })
}

/// A graph with every group node replaced by the nodes of its group.
#[derive(Clone, Debug)]
pub struct Flat {
    /// The graph: only kinds with passes or host kinds, group nodes' ids as prefixes.
    pub graph: Graph,
    /// Each output port of a group node of the graph that was flattened, with the port of
    /// the flat graph that holds its data.
    pub ports: HashMap<PortRef, PortRef>,
}

impl Flat {
    /// Where the data of `port` (a port of the graph that was flattened) is in the flat graph.
    pub fn port(&self, port: &PortRef) -> PortRef {
        self.ports
            .get(port)
            .cloned()
            .unwrap_or_else(|| port.clone())
    }
}

/// Whether a graph uses groups at all, so that it needs [`flatten`].
pub fn uses_groups(graph: &Graph, catalog: &Catalog) -> bool {
    !graph.groups.is_empty()
        || graph
            .nodes
            .iter()
            .any(|n| catalog.get(&n.kind).is_some_and(|k| k.group.is_some()))
}

/// `graph` with its group nodes expanded, recursively. The graph should validate; what
/// cannot be expanded (a group that is not a kind, nesting deeper than [`MAX_DEPTH`]) is an
/// error naming the group.
pub fn flatten(graph: &Graph, catalog: &Catalog) -> Result<Flat, String> {
    let scoped = scope(catalog, graph);
    if let Some((name, why)) = scoped.errors.first() {
        return Err(format!("group `{name}`: {why}"));
    }
    if let Some(why) = expansion_problem(expanded_node_count(graph, &scoped.catalog)) {
        return Err(why);
    }
    flatten_in(graph, &scoped.catalog, 0)
}

fn flatten_in(graph: &Graph, catalog: &Catalog, depth: usize) -> Result<Flat, String> {
    if depth > MAX_DEPTH {
        return Err(format!("groups are nested more than {MAX_DEPTH} deep"));
    }
    let mut flat = Graph {
        description: graph.description.clone(),
        inputs: graph.inputs.clone(),
        ..Graph::new()
    };
    flat.version = graph.version;
    // Group output -> flat port; (group, input) -> the flat image-input node standing for it,
    // and whether the input is optional; (group, parameter) -> flat targets.
    let mut ports: HashMap<PortRef, PortRef> = HashMap::new();
    let mut group_inputs: HashMap<(String, String), (String, bool)> = HashMap::new();
    let mut group_params: HashMap<(String, String), Vec<ParamRef>> = HashMap::new();

    for node in &graph.nodes {
        let Some(def) = catalog.get(&node.kind).and_then(|k| k.group.clone()) else {
            flat.nodes.push(node.clone());
            continue;
        };
        let group = &node.id;
        let nested = scope(catalog, &def.graph);
        if let Some((name, why)) = nested.errors.first() {
            return Err(format!("node `{group}`: group `{name}`: {why}"));
        }
        let mut inner = flatten_in(&def.graph, &nested.catalog, depth + 1)
            .map_err(|why| format!("node `{group}` (group `{}`): {why}", node.kind))?
            .graph;
        for (name, literal) in &node.params {
            let exposed = inner.exposed(name).cloned().ok_or_else(|| {
                format!(
                    "node `{group}`: group `{}` has no parameter `{name}`",
                    node.kind
                )
            })?;
            for target in &exposed.targets {
                inner.set_param(target, literal.clone())?;
            }
        }
        if let Some(folder) = &def.folder {
            resolve_input_paths(&mut inner, catalog, folder);
        }
        let prefixed = |id: &str| format!("{group}{SEPARATOR}{id}");
        let prefix_port = |p: &PortRef| PortRef::new(prefixed(&p.node), &p.port);
        for mut inner_node in inner.nodes {
            inner_node.id = prefixed(&inner_node.id);
            flat.nodes.push(inner_node);
        }
        flat.edges.extend(inner.edges.iter().map(|e| Edge {
            from: prefix_port(&e.from),
            to: prefix_port(&e.to),
        }));
        for output in &inner.outputs {
            ports.insert(PortRef::new(group, &output.name), prefix_port(&output.port));
        }
        for input in &inner.inputs {
            group_inputs.insert(
                (group.clone(), input.name.clone()),
                (prefixed(&input.node), input.optional),
            );
        }
        for exposed in &inner.parameters {
            group_params.insert(
                (group.clone(), exposed.name.clone()),
                exposed
                    .targets
                    .iter()
                    .map(|t| ParamRef::new(prefixed(&t.node), &t.param))
                    .collect(),
            );
        }
    }
    // A group's own inputs are not the flat graph's (only `graph.inputs` are): they are
    // image-input nodes fed by whatever feeds the group node's port.
    let map_from = |p: &PortRef| ports.get(p).cloned().unwrap_or_else(|| p.clone());
    let mut fed: HashMap<String, PortRef> = HashMap::new();
    for edge in &graph.edges {
        let from = map_from(&edge.from);
        match group_inputs.get(&(edge.to.node.clone(), edge.to.port.clone())) {
            Some((input_node, _)) => {
                fed.insert(input_node.clone(), from);
            }
            None => flat.edges.push(Edge {
                from,
                to: edge.to.clone(),
            }),
        }
    }
    // Image-input nodes standing for a group's inputs go: a fed one is replaced by what
    // feeds it, an optional unfed one is removed with its edges (what it fed reads as
    // unconnected). A required unfed one stays and reads its own file, as validation asked
    // for a connection already.
    let mut removed: BTreeSet<String> = BTreeSet::new();
    for (input_node, optional) in group_inputs.values() {
        if fed.contains_key(input_node) || *optional {
            removed.insert(input_node.clone());
        }
    }
    // A group input may be fed by another group's input (nested): follow the chain.
    let resolve = |port: &PortRef| -> Option<PortRef> {
        let mut port = port.clone();
        for _ in 0..=graph.nodes.len() {
            match fed.get(&port.node) {
                Some(source) => port = source.clone(),
                None if removed.contains(&port.node) => return None,
                None => return Some(port),
            }
        }
        None
    };
    let edges = std::mem::take(&mut flat.edges);
    for edge in edges {
        if removed.contains(&edge.to.node) {
            continue;
        }
        if let Some(from) = resolve(&edge.from) {
            flat.edges.push(Edge { from, to: edge.to });
        }
    }
    flat.nodes.retain(|n| !removed.contains(&n.id));
    let mut resolved_ports = HashMap::new();
    for (outer, inner) in ports {
        if let Some(port) = resolve(&inner) {
            resolved_ports.insert(outer, port);
        }
    }

    for output in &graph.outputs {
        let port = resolved_ports
            .get(&output.port)
            .cloned()
            .or_else(|| resolve(&output.port));
        if let Some(port) = port {
            flat.outputs.push(GraphOutput {
                port,
                ..output.clone()
            });
        }
    }
    for exposed in &graph.parameters {
        let mut targets = Vec::new();
        for target in &exposed.targets {
            match group_params.get(&(target.node.clone(), target.param.clone())) {
                Some(inner) => targets.extend(inner.iter().cloned()),
                None => targets.push(target.clone()),
            }
        }
        flat.parameters.push(ExposedParam {
            targets,
            ..exposed.clone()
        });
    }
    Ok(Flat {
        graph: flat,
        ports: resolved_ports,
    })
}

/// Makes the relative paths image-input nodes read absolute from `folder` (a group file's),
/// so that they name the same files from the graph the group is used in.
fn resolve_input_paths(graph: &mut Graph, catalog: &Catalog, folder: &Path) {
    for node in &mut graph.nodes {
        let is_input = catalog
            .get(&node.kind)
            .is_some_and(|k| k.host == Some(HostKind::ImageInput));
        if !is_input {
            continue;
        }
        let kind = catalog.get(&node.kind).cloned();
        for spec in kind.iter().flat_map(|k| &k.params) {
            if !matches!(spec.value, ParamKind::Path { .. }) {
                continue;
            }
            if let Some(Literal::Str(text)) = node.params.get(&spec.name)
                && !text.is_empty()
            {
                let resolved = warpgraph_files::paths::resolve(folder, Path::new(text));
                node.params.insert(
                    spec.name.clone(),
                    Literal::Str(resolved.to_string_lossy().into_owned()),
                );
            }
        }
    }
}

/// The group node ids of `graph` whose kind is `name`.
pub fn instances<'g>(graph: &'g Graph, name: &str) -> impl Iterator<Item = &'g str> {
    graph
        .nodes
        .iter()
        .filter(move |n| n.kind == name)
        .map(|n| n.id.as_str())
}

/// Replaces the nodes `ids` of `graph` by one node of a new group holding them; returns the
/// new node's id. Edges entering the selection become the group's inputs (one per source
/// port, through an image-input node of the port's type), ports read outside it become its
/// outputs, and every parameter of the nodes inside is exposed (as `param`, or `node_param`
/// where two nodes share a name), so the group node can be tuned from outside and computes
/// what the nodes did. The group is defined in `graph.groups` under a fresh name. Refused,
/// with the graph unchanged, when a selected node is a graph input, a port type has no
/// input kind, or the result would not validate where the graph did.
pub fn collapse(
    graph: &mut Graph,
    catalog: &Catalog,
    ids: &[String],
) -> Result<String, crate::EditError> {
    use crate::EditError::Group as Refused;
    let scoped = scope(catalog, graph);
    let catalog: &Catalog = &scoped.catalog;
    let selected: BTreeSet<&str> = ids.iter().map(String::as_str).collect();
    if selected.is_empty() {
        return Err(Refused("select the nodes to group first".into()));
    }
    for id in &selected {
        if graph.node(id).is_none() {
            return Err(crate::EditError::UnknownNode(id.to_string()));
        }
        if let Some(input) = graph.inputs.iter().find(|i| i.node == *id) {
            return Err(Refused(format!(
                "node `{id}` is the graph input `{}`: graph inputs stay outside groups",
                input.name
            )));
        }
    }
    let errors_before = error_count(graph, catalog);
    let inside = |id: &str| selected.contains(id);
    let output_type = |port: &PortRef| {
        graph
            .node(&port.node)
            .and_then(|n| catalog.get(&n.kind))
            .and_then(|k| k.output(&port.port).map(|o| o.ty))
    };

    let mut inner = Graph::new();
    inner.nodes = graph
        .nodes
        .iter()
        .filter(|n| inside(&n.id))
        .cloned()
        .collect();
    inner.edges = graph
        .edges
        .iter()
        .filter(|e| inside(&e.from.node) && inside(&e.to.node))
        .cloned()
        .collect();
    let (cx, cy) = centroid(inner.nodes.iter().map(|n| n.position));
    let left = inner
        .nodes
        .iter()
        .map(|n| n.position.0)
        .fold(f32::INFINITY, f32::min);

    let group_name = unique_kind_name(graph, catalog, "group");
    let group_id = crate::edit::unique_id(graph, &group_name);
    let mut outer_edges: Vec<Edge> = Vec::new();

    // Inputs: one per outside port feeding the selection.
    let mut input_of: BTreeMap<PortRef, String> = BTreeMap::new();
    let entering: Vec<&Edge> = graph
        .edges
        .iter()
        .filter(|e| !inside(&e.from.node) && inside(&e.to.node))
        .collect();
    for edge in &entering {
        if !input_of.contains_key(&edge.from) {
            let ty = output_type(&edge.from)
                .ok_or_else(|| Refused(format!("the type of `{}` is not known", edge.from)))?;
            let input_kind = catalog
                .iter()
                .find(|k| {
                    k.host == Some(HostKind::ImageInput)
                        && k.outputs.first().is_some_and(|o| o.ty == ty)
                })
                .ok_or_else(|| {
                    Refused(format!(
                        "`{}` gives a {ty}, and no image-input kind gives one to stand for it",
                        edge.from
                    ))
                })?;
            let shared = entering
                .iter()
                .filter(|e| e.to.port == edge.to.port && e.from != edge.from)
                .count();
            let base = if shared == 0 {
                edge.to.port.clone()
            } else {
                format!("{}_{}", edge.to.node, edge.to.port)
            };
            let name = unique_name(&base, |n| {
                inner.input(n).is_some() || inner.node(n).is_some()
            });
            inner.nodes.push(crate::Node {
                id: name.clone(),
                kind: input_kind.name.clone(),
                position: (
                    left - 300.0,
                    graph.node(&edge.to.node).map_or(cy, |n| n.position.1),
                ),
                params: BTreeMap::new(),
            });
            // Optional when everything it feeds is: an unbound optional graph input
            // upstream then leaves those inputs unconnected, as it did before.
            let optional = entering.iter().filter(|e| e.from == edge.from).all(|e| {
                graph
                    .node(&e.to.node)
                    .and_then(|n| catalog.get(&n.kind))
                    .and_then(|k| k.input(&e.to.port))
                    .is_some_and(|p| p.optional)
            });
            inner.inputs.push(crate::GraphInput {
                name: name.clone(),
                node: name.clone(),
                optional,
                description: String::new(),
                example: String::new(),
            });
            outer_edges.push(Edge {
                from: edge.from.clone(),
                to: PortRef::new(&group_id, &name),
            });
            input_of.insert(edge.from.clone(), name);
        }
        let input = &input_of[&edge.from];
        let port = catalog
            .get(&inner.node(input).expect("just added").kind)
            .and_then(|k| k.outputs.first().map(|o| o.name.clone()))
            .unwrap_or_default();
        inner.edges.push(Edge {
            from: PortRef::new(input, port),
            to: edge.to.clone(),
        });
    }

    // Outputs: one per port inside read outside (by an edge or a graph output).
    let read_outside: Vec<PortRef> = graph
        .edges
        .iter()
        .filter(|e| inside(&e.from.node) && !inside(&e.to.node))
        .map(|e| e.from.clone())
        .chain(
            graph
                .outputs
                .iter()
                .filter(|o| inside(&o.port.node))
                .map(|o| o.port.clone()),
        )
        .collect();
    let mut output_of: BTreeMap<PortRef, String> = BTreeMap::new();
    for port in read_outside {
        if output_of.contains_key(&port) {
            continue;
        }
        let shared = output_of.keys().any(|p| p.port == port.port)
            || graph.edges.iter().any(|e| {
                inside(&e.from.node)
                    && !inside(&e.to.node)
                    && e.from.port == port.port
                    && e.from != port
            });
        let base = if shared {
            format!("{}_{}", port.node, port.port)
        } else {
            port.port.clone()
        };
        let name = unique_name(&base, |n| {
            inner.output(n).is_some() || inner.input(n).is_some()
        });
        inner.outputs.push(GraphOutput {
            name: name.clone(),
            port: port.clone(),
            description: String::new(),
        });
        output_of.insert(port, name);
    }
    for edge in &graph.edges {
        if inside(&edge.from.node) && !inside(&edge.to.node) {
            outer_edges.push(Edge {
                from: PortRef::new(&group_id, &output_of[&edge.from]),
                to: edge.to.clone(),
            });
        }
    }

    // Parameters: every parameter of the nodes inside.
    let mut exposed_as: BTreeMap<ParamRef, String> = BTreeMap::new();
    let specs: Vec<(String, String)> = inner
        .nodes
        .iter()
        .filter(|n| inside(&n.id))
        .flat_map(|n| {
            catalog
                .get(&n.kind)
                .map(|k| {
                    k.params
                        .iter()
                        .map(|p| (n.id.clone(), p.name.clone()))
                        .collect::<Vec<_>>()
                })
                .unwrap_or_default()
        })
        .collect();
    for (node, param) in &specs {
        let shared = specs.iter().filter(|(_, p)| p == param).count() > 1;
        let base = if shared {
            format!("{node}_{param}")
        } else {
            param.clone()
        };
        let name = unique_name(&base, |n| inner.exposed(n).is_some());
        let target = ParamRef::new(node, param);
        inner.parameters.push(ExposedParam {
            name: name.clone(),
            targets: vec![target.clone()],
            description: String::new(),
        });
        exposed_as.insert(target, name);
    }

    let mut result = graph.clone();
    let outputs_before = result.outputs.clone();
    let parameters_before = result.parameters.clone();
    for id in &selected {
        result.remove_node(id);
    }
    result.nodes.push(crate::Node {
        id: group_id.clone(),
        kind: group_name.clone(),
        position: (cx, cy),
        params: BTreeMap::new(),
    });
    result.edges.extend(outer_edges);
    // The graph's outputs and exposed parameters that named nodes inside now name the group.
    result.outputs = outputs_before
        .into_iter()
        .map(|mut o| {
            if let Some(name) = output_of.get(&o.port) {
                o.port = PortRef::new(&group_id, name);
            }
            o
        })
        .collect();
    result.parameters = parameters_before
        .into_iter()
        .map(|mut p| {
            for target in &mut p.targets {
                if let Some(name) = exposed_as.get(target) {
                    *target = ParamRef::new(&group_id, name);
                }
            }
            p
        })
        .collect();
    result.groups.insert(group_name, inner);

    if error_count(&result, catalog) > errors_before {
        let why = validate(&result, catalog)
            .into_iter()
            .find(|d| d.severity == Severity::Error)
            .map(|d| d.problem.to_string())
            .unwrap_or_default();
        return Err(Refused(format!("these nodes cannot form a group: {why}")));
    }
    *graph = result;
    Ok(group_id)
}

/// Replaces the group node `id` by the nodes of its group, wired as the group node was,
/// the values it set applied to the nodes inside; returns the ids of the nodes put back.
/// The group's definition goes from `graph.groups` once no node uses it.
pub fn ungroup(
    graph: &mut Graph,
    catalog: &Catalog,
    id: &str,
) -> Result<Vec<String>, crate::EditError> {
    use crate::EditError::Group as Refused;
    let scoped = scope(catalog, graph);
    let node = graph
        .node(id)
        .cloned()
        .ok_or_else(|| crate::EditError::UnknownNode(id.to_string()))?;
    let def = scoped
        .catalog
        .get(&node.kind)
        .and_then(|k| k.group.clone())
        .ok_or_else(|| Refused(format!("node `{id}` is not a group")))?;
    let mut inner = def.graph.clone();
    for (name, literal) in &node.params {
        let exposed = inner
            .exposed(name)
            .cloned()
            .ok_or_else(|| Refused(format!("group `{}` has no parameter `{name}`", node.kind)))?;
        for target in &exposed.targets {
            inner.set_param(target, literal.clone()).map_err(Refused)?;
        }
    }
    let inner_scope = scope(&scoped.catalog, &inner);
    if let Some(folder) = &def.folder {
        resolve_input_paths(&mut inner, &inner_scope.catalog, folder);
    }
    for (name, nested) in &inner.groups {
        if let Some(existing) = graph.groups.get(name)
            && existing != nested
        {
            return Err(Refused(format!(
                "the group inside defines `{name}`, which this graph defines otherwise"
            )));
        }
    }

    let mut result = graph.clone();
    result.remove_node(id);
    let input_nodes: BTreeMap<&str, &str> = inner
        .inputs
        .iter()
        .map(|i| (i.node.as_str(), i.name.as_str()))
        .collect();
    // What feeds each of the group's inputs outside.
    let feeding: BTreeMap<&str, PortRef> = graph
        .edges
        .iter()
        .filter(|e| e.to.node == id)
        .map(|e| (e.to.port.as_str(), e.from.clone()))
        .collect();
    let replaced = |inner_node: &str| {
        input_nodes
            .get(inner_node)
            .and_then(|input| feeding.get(input))
    };
    let (cx, cy) = centroid(
        inner
            .nodes
            .iter()
            .filter(|n| replaced(&n.id).is_none())
            .map(|n| n.position),
    );
    let (dx, dy) = (node.position.0 - cx, node.position.1 - cy);
    let mut renamed: BTreeMap<String, String> = BTreeMap::new();
    let mut new_ids = Vec::new();
    for inner_node in &inner.nodes {
        if replaced(&inner_node.id).is_some() {
            continue;
        }
        let new_id = crate::edit::unique_id(&result, &inner_node.id);
        renamed.insert(inner_node.id.clone(), new_id.clone());
        result.nodes.push(crate::Node {
            id: new_id.clone(),
            position: (inner_node.position.0 + dx, inner_node.position.1 + dy),
            ..inner_node.clone()
        });
        new_ids.push(new_id);
    }
    let outside = |port: &PortRef| -> PortRef {
        match replaced(&port.node) {
            Some(source) => source.clone(),
            None => PortRef::new(&renamed[&port.node], &port.port),
        }
    };
    for edge in &inner.edges {
        result.edges.push(Edge {
            from: outside(&edge.from),
            to: outside(&edge.to),
        });
    }
    let output_port = |name: &str| inner.output(name).map(|o| outside(&o.port));
    for edge in graph.edges.iter().filter(|e| e.from.node == id) {
        if let Some(from) = output_port(&edge.from.port) {
            result.edges.push(Edge {
                from,
                to: edge.to.clone(),
            });
        }
    }
    for output in &graph.outputs {
        if output.port.node == id
            && let Some(port) = output_port(&output.port.port)
        {
            result.outputs.push(GraphOutput {
                port,
                ..output.clone()
            });
        }
    }
    for exposed in &graph.parameters {
        let targets: Vec<ParamRef> = exposed
            .targets
            .iter()
            .flat_map(|t| {
                if t.node != id {
                    return vec![t.clone()];
                }
                inner
                    .exposed(&t.param)
                    .map(|e| {
                        // A target on an input node that the wire from outside replaced
                        // goes with that node.
                        e.targets
                            .iter()
                            .filter_map(|t| {
                                renamed.get(&t.node).map(|n| ParamRef::new(n, &t.param))
                            })
                            .collect()
                    })
                    .unwrap_or_default()
            })
            .collect();
        if let Some(kept) = result
            .parameters
            .iter_mut()
            .find(|p| p.name == exposed.name)
        {
            kept.targets = targets;
        } else if !targets.is_empty() {
            result.parameters.push(ExposedParam {
                targets,
                ..exposed.clone()
            });
        }
    }
    for (name, nested) in inner.groups {
        result.groups.entry(name).or_insert(nested);
    }
    if instances(&result, &node.kind).next().is_none() {
        result.groups.remove(&node.kind);
    }
    *graph = result;
    Ok(new_ids)
}

fn error_count(graph: &Graph, catalog: &Catalog) -> usize {
    validate(graph, catalog)
        .iter()
        .filter(|d| d.severity == Severity::Error)
        .count()
}

fn centroid(points: impl Iterator<Item = (f32, f32)>) -> (f32, f32) {
    let (mut x, mut y, mut n) = (0.0, 0.0, 0usize);
    for p in points {
        x += p.0;
        y += p.1;
        n += 1;
    }
    match n {
        0 => (0.0, 0.0),
        n => (x / n as f32, y / n as f32),
    }
}

fn unique_name(base: &str, taken: impl Fn(&str) -> bool) -> String {
    if !taken(base) {
        return base.to_string();
    }
    (2..)
        .map(|n| format!("{base}_{n}"))
        .find(|n| !taken(n))
        .expect("some number is free")
}

/// A group name no kind and no group of `graph` has.
pub fn unique_kind_name(graph: &Graph, catalog: &Catalog, base: &str) -> String {
    unique_name(base, |n| {
        catalog.get(n).is_some() || graph.groups.contains_key(n)
    })
}
