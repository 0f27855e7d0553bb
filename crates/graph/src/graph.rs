//! The graph document: what a `.ron` graph file holds, loaded and saved deterministically.

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::param::Literal;
use crate::ron_util::{self, TextError};

/// The only graph file version this build reads and writes.
pub const GRAPH_VERSION: u32 = 1;

/// A node graph as stored in a file. Node order, edge order and every list keep the order
/// they were written in; parameters are sorted by name. So saving a loaded file gives the
/// same bytes back, and any edit changes only the lines it touches.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Graph {
    /// The file format version; [`GRAPH_VERSION`] in every graph that loads.
    pub version: u32,
    /// What the graph does, for listings and help.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub description: String,
    /// The nodes, in file order, which also orders evaluation where the edges leave a choice.
    #[serde(default)]
    pub nodes: Vec<Node>,
    /// The connections between ports.
    #[serde(default)]
    pub edges: Vec<Edge>,
    /// Named image inputs, each bound to an image-input node whose `path` it sets.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub inputs: Vec<GraphInput>,
    /// Named outputs: ports a caller asks for by name.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub outputs: Vec<GraphOutput>,
    /// Parameters set by name without knowing which node holds them.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub parameters: Vec<ExposedParam>,
    /// Labelled groups of nodes, drawn as frames by the editor.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub frames: Vec<Frame>,
    /// Graphs used as node kinds by this graph, by kind name (`crate::group`): a node of
    /// kind `name` runs that graph, its named inputs, outputs and exposed parameters being
    /// the node's ports and parameters.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub groups: BTreeMap<String, Graph>,
}

/// A labelled group of nodes (a frame or comment in the editor); it changes no result.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Frame {
    /// The title drawn on the frame.
    pub label: String,
    /// The ids of the grouped nodes.
    pub nodes: Vec<String>,
    /// sRGB colour of the frame, components in [0, 1].
    #[serde(default = "default_frame_colour")]
    pub color: (f32, f32, f32),
    /// A note shown under the grouped nodes.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub comment: String,
}

fn default_frame_colour() -> (f32, f32, f32) {
    (0.35, 0.45, 0.6)
}

/// A node of a graph: an instance of a node kind with its own parameter values.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Node {
    /// The node's id, which edges and references use; unique in a valid graph.
    pub id: String,
    /// The name of the node's kind in the catalog.
    pub kind: String,
    /// Where the editor draws the node.
    #[serde(default)]
    pub position: (f32, f32),
    /// Values that differ from (or restate) the kind's defaults.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub params: BTreeMap<String, Literal>,
}

/// A connection from an output port to an input port.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Edge {
    /// The output port that gives the data.
    pub from: PortRef,
    /// The input port that receives it.
    pub to: PortRef,
}

/// A named image input of a graph, which a caller binds to a file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GraphInput {
    /// The name a caller binds a file to.
    pub name: String,
    /// An image-input node; the input sets its `path`.
    pub node: String,
    /// An optional input may stay unbound: the node then feeds nothing, and the inputs it is
    /// connected to behave as unconnected.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub optional: bool,
    /// What the input expects, for help text.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub description: String,
    /// The file bound when the graph runs as its own example, with no input given at all
    /// (`warpgraph run flow_warp`); relative to the graph's folder. Empty: none.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub example: String,
}

/// A named output of a graph: a port a caller asks for by name.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GraphOutput {
    /// The name a caller asks for.
    pub name: String,
    /// The output port it gives.
    pub port: PortRef,
    /// What the output holds, for help text.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub description: String,
}

/// A parameter exposed under a graph-level name. Setting it sets every target; the targets
/// must share one type.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExposedParam {
    /// The graph-level name.
    pub name: String,
    /// The node parameters it sets.
    pub targets: Vec<ParamRef>,
    /// What the parameter does, for help text.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub description: String,
}

/// `node.port`, the way graph files and command lines name a port.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct PortRef {
    /// The node's id.
    pub node: String,
    /// The port's name.
    pub port: String,
}

/// `node.param`, the way graph files and command lines name a node's parameter.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ParamRef {
    /// The node's id.
    pub node: String,
    /// The parameter's name.
    pub param: String,
}

/// Node ids, port and parameter names: letters, digits, `_` and `-`.
pub fn is_valid_id(id: &str) -> bool {
    !id.is_empty()
        && id
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

/// Why `name` cannot name a graph output, if it cannot. An output's name becomes a file name
/// (`OUT_DIR/NAME.png`, a batch's `OUT_DIR/NAME/`), so it must be one name inside the folder:
/// not empty, not `.` or `..`, without a path separator (`/`, `\`), a drive or stream colon,
/// or a control character (which would also reach the terminal raw in messages).
pub fn output_name_problem(name: &str) -> Option<&'static str> {
    if name.is_empty() {
        Some("it is empty")
    } else if name == "." || name == ".." {
        Some("`.` and `..` name folders, not files")
    } else if name.contains(['/', '\\']) {
        Some("it contains a path separator; an output name is a file name, not a path")
    } else if name.contains(':') {
        Some("it contains `:`, a drive or stream separator on Windows")
    } else if name.chars().any(char::is_control) {
        Some("it contains a control character")
    } else {
        None
    }
}

fn split_dotted(text: &str) -> Option<(String, String)> {
    let (a, b) = text.split_once('.')?;
    (is_valid_id(a) && is_valid_id(b)).then(|| (a.to_string(), b.to_string()))
}

impl PortRef {
    /// Port `port` of node `node`.
    pub fn new(node: impl Into<String>, port: impl Into<String>) -> Self {
        PortRef {
            node: node.into(),
            port: port.into(),
        }
    }
}

impl ParamRef {
    /// Parameter `param` of node `node`.
    pub fn new(node: impl Into<String>, param: impl Into<String>) -> Self {
        ParamRef {
            node: node.into(),
            param: param.into(),
        }
    }
}

impl FromStr for PortRef {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        split_dotted(s)
            .map(|(node, port)| PortRef { node, port })
            .ok_or_else(|| format!("`{s}` is not of the form `node.port`"))
    }
}

impl FromStr for ParamRef {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        split_dotted(s)
            .map(|(node, param)| ParamRef { node, param })
            .ok_or_else(|| format!("`{s}` is not of the form `node.parameter`"))
    }
}

impl fmt::Display for PortRef {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}.{}", self.node, self.port)
    }
}

impl fmt::Display for ParamRef {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}.{}", self.node, self.param)
    }
}

macro_rules! serde_as_string {
    ($ty:ty) => {
        impl Serialize for $ty {
            fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.collect_str(self)
            }
        }
        impl<'de> Deserialize<'de> for $ty {
            fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                let text = String::deserialize(d)?;
                text.parse().map_err(serde::de::Error::custom)
            }
        }
    };
}
serde_as_string!(PortRef);
serde_as_string!(ParamRef);

/// Why a graph file could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum GraphFileError {
    /// The file could not be read or written.
    #[error(transparent)]
    File(#[from] warpgraph_files::FileError),
    /// The text is not a valid graph: bad RON, a field of the wrong shape, or an unknown field.
    #[error("{}: {source}", path.display())]
    Syntax {
        /// The graph file.
        path: PathBuf,
        /// Where and why reading failed.
        #[source]
        source: TextError,
    },
    /// The file declares a version other than [`GRAPH_VERSION`].
    #[error("{}: graph file version {found} is not supported (this build reads version {GRAPH_VERSION})", path.display())]
    Version {
        /// The graph file.
        path: PathBuf,
        /// The version the file declares.
        found: u32,
    },
    /// A graph output's name (at any group depth) is not a plain file name
    /// ([`output_name_problem`]).
    #[error("{}: graph output {name:?}: not a valid output name: {why}", path.display())]
    OutputName {
        /// The graph file.
        path: PathBuf,
        /// The name as written.
        name: String,
        /// Why it is refused.
        why: &'static str,
    },
    /// The graph could not be written as RON.
    #[error("{}: cannot serialise the graph: {message}", path.display())]
    Serialize {
        /// The file it was to be saved to.
        path: PathBuf,
        /// What RON reported.
        message: String,
    },
}

/// Only the version, read leniently first so that a file from another version gets a clear
/// message rather than an error about a field this version does not know.
#[derive(Deserialize)]
struct VersionProbe {
    version: Option<u32>,
}

impl Graph {
    /// An empty graph of the current version.
    pub fn new() -> Self {
        Graph {
            version: GRAPH_VERSION,
            description: String::new(),
            nodes: Vec::new(),
            edges: Vec::new(),
            inputs: Vec::new(),
            outputs: Vec::new(),
            parameters: Vec::new(),
            frames: Vec::new(),
            groups: BTreeMap::new(),
        }
    }

    /// Parses a graph from RON text; `path` only labels errors.
    pub fn from_ron(text: &str, path: &Path) -> Result<Graph, GraphFileError> {
        let syntax = |source| GraphFileError::Syntax {
            path: path.to_path_buf(),
            source,
        };
        if let Ok(VersionProbe {
            version: Some(found),
        }) = ron_util::from_str::<VersionProbe>(text)
            && found != GRAPH_VERSION
        {
            return Err(GraphFileError::Version {
                path: path.to_path_buf(),
                found,
            });
        }
        let graph: Graph = ron_util::from_str(text).map_err(syntax)?;
        if let Some((name, why)) = graph.first_bad_output_name() {
            return Err(GraphFileError::OutputName {
                path: path.to_path_buf(),
                name: name.to_string(),
                why,
            });
        }
        Ok(graph)
    }

    /// The first output name, here or in a group at any depth, that
    /// [`output_name_problem`] refuses, with why.
    pub fn first_bad_output_name(&self) -> Option<(&str, &'static str)> {
        self.outputs
            .iter()
            .find_map(|o| output_name_problem(&o.name).map(|why| (o.name.as_str(), why)))
            .or_else(|| self.groups.values().find_map(Graph::first_bad_output_name))
    }

    /// The graph as RON text, laid out as [`Graph::save`] writes it.
    pub fn to_ron(&self) -> Result<String, ron::Error> {
        ron_util::to_string(self)
    }

    /// Reads and parses a graph file; a `builtin:` path reads a shipped one.
    pub fn load(path: &Path) -> Result<Graph, GraphFileError> {
        let text = warpgraph_files::read_text(path, warpgraph_files::FileRole::Graph)?;
        Graph::from_ron(&text, path)
    }

    /// Writes the graph atomically: to a temporary file beside `path`, then renamed over it,
    /// so a crash never leaves half a graph behind.
    pub fn save(&self, path: &Path) -> Result<(), GraphFileError> {
        let text = self.to_ron().map_err(|e| GraphFileError::Serialize {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        Ok(warpgraph_files::write_atomic(path, text.as_bytes())?)
    }

    /// The node of that id.
    pub fn node(&self, id: &str) -> Option<&Node> {
        self.nodes.iter().find(|n| n.id == id)
    }

    /// The node of that id, to change.
    pub fn node_mut(&mut self, id: &str) -> Option<&mut Node> {
        self.nodes.iter_mut().find(|n| n.id == id)
    }

    /// The edge feeding an input port, if any (the first, should a broken file have two).
    pub fn edge_into(&self, to: &PortRef) -> Option<&Edge> {
        self.edges.iter().find(|e| &e.to == to)
    }

    /// The named output of that name.
    pub fn output(&self, name: &str) -> Option<&GraphOutput> {
        self.outputs.iter().find(|o| o.name == name)
    }

    /// The named input of that name.
    pub fn input(&self, name: &str) -> Option<&GraphInput> {
        self.inputs.iter().find(|i| i.name == name)
    }

    /// The exposed parameter of that name.
    pub fn exposed(&self, name: &str) -> Option<&ExposedParam> {
        self.parameters.iter().find(|p| p.name == name)
    }

    /// Sets a parameter literal on a node. Type and range are checked by validation.
    pub fn set_param(&mut self, target: &ParamRef, value: Literal) -> Result<(), String> {
        let node = self
            .node_mut(&target.node)
            .ok_or_else(|| format!("there is no node `{}`", target.node))?;
        node.params.insert(target.param.clone(), value);
        Ok(())
    }

    /// Removes a node with every edge, input, output and exposed target that refers to it.
    pub fn remove_node(&mut self, id: &str) {
        self.nodes.retain(|n| n.id != id);
        self.edges.retain(|e| e.from.node != id && e.to.node != id);
        self.inputs.retain(|i| i.node != id);
        self.outputs.retain(|o| o.port.node != id);
        for p in &mut self.parameters {
            p.targets.retain(|t| t.node != id);
        }
        self.parameters.retain(|p| !p.targets.is_empty());
        for frame in &mut self.frames {
            frame.nodes.retain(|n| n != id);
        }
        self.frames.retain(|f| !f.nodes.is_empty());
    }
}

impl Default for Graph {
    fn default() -> Self {
        Graph::new()
    }
}
