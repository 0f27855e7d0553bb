//! The warpgraph graph model, with no GPU dependency: node-kind manifests, graph files,
//! validation and evaluation planning. Everything here runs and is tested without an adapter.

#![warn(missing_docs)]

pub mod catalog;
pub mod delay;
pub mod edit;
pub mod graph;
pub mod group;
pub mod kind;
pub mod lifetime;
pub mod param;
pub mod plan;
pub mod proxy;
pub mod revision;
mod ron_util;
pub mod types;
pub mod validate;

pub use catalog::Catalog;
pub use edit::EditError;
pub use graph::{
    Edge, ExposedParam, Frame, Graph, GraphFileError, GraphInput, GraphOutput, Node, ParamRef,
    PortRef,
};
pub use kind::{
    DELAYED_INPUT, HostKind, INITIAL_INPUT, Identity, InputPort, Levels, ManifestError, NodeKind,
    Num, PassGroup, PassSpec, SizeRule, TextureSpec,
};
pub use param::{Literal, ParamError, ParamKind, ParamSpec, ParamUnit, ParamValue};
pub use plan::{EvalState, Plan, PlannedNode, RunReason};
pub use ron_util::TextError;
pub use types::{PortType, StorageFormat};
pub use validate::{Diagnostic, Problem, Severity, validate};
