//! The warpgraph GPU runtime on wgpu: adapter and device, the node library (manifests and
//! WGSL checked with naga), the texture pool and the executor that evaluates graphs.

#![warn(missing_docs)]

pub mod bench;
pub mod engine;
pub mod filtering;
pub mod gpu;
pub mod image_io;
pub mod library;
pub mod logging;
pub mod open;
pub mod pipeline_cache;
pub mod pool;
pub mod shader;
pub mod standard;
pub mod testing;
pub mod unfilled;
pub mod visualize;

pub use engine::{EditSites, Engine, EngineError, GpuWatch, NodeRun, PassRun, Report, Request};
pub use gpu::{AdapterRequest, GpuContext, GpuError, LibraryNeeds};
pub use image_io::ImageData;
pub use library::{LibraryError, LibraryPaths, NodeLibrary, NodeSource, NodeSourceKind};

pub use standard::{
    Location, standard_folder, standard_graph, standard_graph_copy, standard_graph_named,
    standard_graphs, standard_root,
};
