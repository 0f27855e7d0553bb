//! The node library: node kinds read from manifest folders, each pass's WGSL parsed,
//! validated and checked against its manifest. A kind whose shaders do not match its
//! manifest is refused with the file, line and port at fault; the others stay usable.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use warpgraph_graph::catalog::manifest_files;
use warpgraph_graph::{
    Catalog, Graph, ManifestError, NodeKind, Num, ParamKind, PassGroup, StorageFormat,
};

use crate::gpu::LibraryNeeds;
use crate::shader::{
    self, GlobalKind, ParsedShader, ShaderError, ShaderSource, UniformLayout, UniformType,
};

/// Where node kinds and shaders are looked up.
#[derive(Clone, Debug, Default)]
pub struct LibraryPaths {
    /// Folders of `*.ron` manifests, in order; a later folder may replace a kind.
    pub node_dirs: Vec<PathBuf>,
    /// Folders searched for a pass's shader and for `#include`s, after the manifest's own
    /// folder and its sibling `shaders/`.
    pub shader_roots: Vec<PathBuf>,
}

/// Where a folder of node kinds in the lookup comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NodeSourceKind {
    /// The standard library ([`crate::standard_root`]).
    Standard,
    /// The per-user folder: `nodes/` in the platform's data folder.
    User,
    /// An entry of `$WARPGRAPH_NODES`.
    Environment,
    /// A `--nodes` folder.
    Flag,
}

impl NodeSourceKind {
    /// How listings name the source (`standard library`, `user folder`, `$WARPGRAPH_NODES`,
    /// `--nodes`).
    pub fn label(self) -> &'static str {
        match self {
            NodeSourceKind::Standard => "standard library",
            NodeSourceKind::User => "user folder",
            NodeSourceKind::Environment => "$WARPGRAPH_NODES",
            NodeSourceKind::Flag => "--nodes",
        }
    }
}

/// One folder of the lookup.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NodeSource {
    /// Where the folder comes from.
    pub kind: NodeSourceKind,
    /// The folder.
    pub dir: PathBuf,
    /// Whether it exists; an absent user folder is skipped, any other is an error.
    pub present: bool,
}

/// The per-user folder of node kinds (`~/.local/share/warpgraph/nodes` on Linux), where
/// the platform has a home folder.
pub fn user_node_dir() -> Option<PathBuf> {
    directories::ProjectDirs::from("", "", "warpgraph").map(|d| d.data_dir().join("nodes"))
}

impl LibraryPaths {
    /// The project's own `nodes/` and `shaders/` under `root`.
    pub fn project(root: &Path) -> Self {
        LibraryPaths {
            node_dirs: vec![warpgraph_files::paths::resolve(root, Path::new("nodes"))],
            shader_roots: vec![warpgraph_files::paths::resolve(root, Path::new("shaders"))],
        }
    }

    /// The folders node kinds are looked up in, in loading order (a later folder's kind
    /// replaces an earlier one of the same name): the standard library, the per-user
    /// folder, each entry of `$WARPGRAPH_NODES` (a path list), then each `--nodes` folder.
    /// Every folder is listed; only present ones are in the returned paths.
    pub fn lookup(flag_dirs: &[PathBuf]) -> (LibraryPaths, Vec<NodeSource>) {
        let mut paths = LibraryPaths::project(&crate::standard_root());
        let mut sources = vec![NodeSource {
            kind: NodeSourceKind::Standard,
            dir: paths.node_dirs[0].clone(),
            present: true,
        }];
        let mut add = |kind, dir: PathBuf| {
            let present = warpgraph_files::builtin::is_builtin(&dir) || dir.is_dir();
            if present {
                paths.add_node_dir(dir.clone());
            }
            sources.push(NodeSource { kind, dir, present });
        };
        if let Some(dir) = user_node_dir() {
            add(NodeSourceKind::User, dir);
        }
        if let Some(list) = std::env::var_os("WARPGRAPH_NODES") {
            for dir in std::env::split_paths(&list).filter(|d| !d.as_os_str().is_empty()) {
                add(NodeSourceKind::Environment, dir);
            }
        }
        for dir in flag_dirs {
            add(NodeSourceKind::Flag, dir.clone());
        }
        (paths, sources)
    }

    /// Adds a user's folder of node kinds (manifests, with their WGSL beside them or in a
    /// sibling `shaders/`).
    pub fn add_node_dir(&mut self, dir: PathBuf) {
        self.node_dirs.push(dir);
    }
}

/// An `override` the engine sets, not the manifest: true on devices that read wrong values
/// from a texture level that varies between neighbouring pixels
/// ([`crate::GpuContext::uniform_level_reads`]). `shaders/lib/scale_space.wgsl` declares it.
pub const UNIFORM_LEVEL_READS: &str = "uniform_level_reads";

/// An `override` the engine sets, not the manifest: true on devices whose bilinear filtering
/// of 32-bit floats is exact enough to replace the shaders' own interpolation
/// ([`crate::GpuContext::hardware_bilinear`]). `shaders/lib/sampling.wgsl` declares it.
pub const HARDWARE_BILINEAR: &str = "hardware_bilinear";

/// The one sampler a node shader may declare, `shaders/lib/sampling.wgsl`'s: the engine binds
/// it to its bilinear sampler (a nearest one where [`HARDWARE_BILINEAR`] is off).
pub const BILINEAR_SAMPLER: &str = "bilinear_sampler";

/// The members a `pass_info` uniform may declare, all `u32`.
pub const PASS_INFO_FIELDS: [&str; 6] = [
    "iteration",
    "iterations",
    "group_iteration",
    "level",
    "levels",
    "connected",
];

/// What a binding of a pass is bound to.
#[derive(Clone, Debug, PartialEq)]
pub enum BindingRole {
    /// A texture read with `textureLoad` (an input, output or temporary of the node).
    Read {
        /// The texture's name in the manifest.
        texture: String,
    },
    /// A storage texture written by the pass (an output or temporary).
    Write {
        /// The texture's name in the manifest.
        texture: String,
    },
    /// The node's parameters.
    Params(UniformLayout),
    /// The pass's iteration, level and connected-inputs mask.
    PassInfo(UniformLayout),
    /// The engine's bilinear sampler ([`BILINEAR_SAMPLER`]).
    Sampler,
}

/// One binding of a pass's entry point, with what it is bound to.
#[derive(Clone, Debug)]
pub struct PassBinding {
    /// Its `@binding` number (node shaders use `@group(0)` only).
    pub binding: u32,
    /// The WGSL variable's name.
    pub var: String,
    /// What it is bound to.
    pub role: BindingRole,
}

/// A pass ready to be turned into a pipeline.
#[derive(Clone, Debug)]
pub struct PassProgram {
    /// Labels the wgpu objects: `kind/pass-index:entry`.
    pub label: String,
    /// The shader with its includes spliced in.
    pub source: Arc<ShaderSource>,
    /// The WGSL entry point.
    pub entry: String,
    /// The entry point's `@workgroup_size`: x, y and z.
    pub workgroup_size: [u32; 3],
    /// The bindings the entry point uses, sorted by binding number.
    pub bindings: Vec<PassBinding>,
    /// Values for the shader's `override` constants, from the manifest.
    pub constants: Vec<(String, f64)>,
    /// Whether the shader declares [`UNIFORM_LEVEL_READS`], which the engine sets for the
    /// device.
    pub reads_levels_uniformly: bool,
    /// Whether the shader declares [`HARDWARE_BILINEAR`], which the engine sets for the
    /// device.
    pub may_filter_in_hardware: bool,
    /// How many times the pass runs, from the manifest; `None`: once.
    pub repeat: Option<Num>,
    /// Indices into `bindings` of the read and write bindings that alternate.
    pub ping_pong: Option<(usize, usize)>,
    /// The texture whose pyramid the pass builds, one run per level after the first.
    pub mip_chain: Option<String>,
    /// With `mip_chain`: the pass goes down the pyramid, reading level `l + 1`, writing `l`.
    pub coarse_to_fine: bool,
    /// With `mip_chain`: each level in two 1-D dispatches through a scratch texture
    /// ([`warpgraph_graph::PassSpec::separable`]).
    pub separable: bool,
    /// The group of passes this pass starts, which runs several times over.
    pub group: Option<PassGroup>,
}

/// The checked passes of one node kind.
#[derive(Clone, Debug)]
pub struct KindProgram {
    /// The passes, in the manifest's order.
    pub passes: Vec<PassProgram>,
}

/// Why a manifest or its shaders were refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum LibraryError {
    /// A manifest or a node folder could not be read, or a manifest is wrong on its own.
    #[error("{0}")]
    Manifest(ManifestError),
    /// A pass's shader cannot be read, is invalid WGSL, or does not match the manifest.
    #[error("{error} (node kind `{kind}`)")]
    Shader {
        /// The node kind whose pass it is.
        kind: String,
        /// What is wrong, located in the WGSL file (or the manifest).
        error: ShaderError,
    },
    /// A group file (`*.graph.ron`) cannot be read, or its graph cannot be a node kind.
    #[error("{error}")]
    Group {
        /// The kind the file would define.
        kind: String,
        /// The file and why.
        error: ManifestError,
    },
}

impl LibraryError {
    /// The node kind a shader or group error belongs to; `None` for a manifest error.
    pub fn kind(&self) -> Option<&str> {
        match self {
            LibraryError::Manifest(_) => None,
            LibraryError::Shader { kind, .. } | LibraryError::Group { kind, .. } => Some(kind),
        }
    }

    /// The file at fault.
    pub fn file(&self) -> &Path {
        match self {
            LibraryError::Manifest(error) | LibraryError::Group { error, .. } => &error.file,
            LibraryError::Shader { error, .. } => &error.file,
        }
    }
}

/// Node kinds with their compiled-for-use passes.
#[derive(Clone, Debug, Default)]
pub struct NodeLibrary {
    catalog: Catalog,
    programs: HashMap<String, Arc<KindProgram>>,
    errors: Vec<LibraryError>,
    overrides: Vec<(String, PathBuf, PathBuf)>,
    paths: LibraryPaths,
}

impl NodeLibrary {
    /// Reads every manifest and shader. Never fails as a whole: refused kinds are listed in
    /// [`NodeLibrary::errors`] and absent from the catalog.
    pub fn load(paths: &LibraryPaths) -> NodeLibrary {
        let mut library = NodeLibrary {
            paths: paths.clone(),
            ..NodeLibrary::default()
        };
        let mut shaders: HashMap<PathBuf, Result<Arc<ParsedShader>, ShaderError>> = HashMap::new();
        for dir in &paths.node_dirs {
            let mut manifest_errors = Vec::new();
            for file in manifest_files(dir, &mut manifest_errors) {
                let loaded = warpgraph_graph::catalog::read_manifest(&file)
                    .and_then(|text| NodeKind::from_ron(&text, &file).map(|k| (k, text)));
                let (mut kind, text) = match loaded {
                    Ok(k) => k,
                    Err(e) => {
                        library.errors.push(LibraryError::Manifest(e));
                        continue;
                    }
                };
                match build_program(&kind, paths, &mut shaders) {
                    Ok((program, shader_texts)) => {
                        // Stored in batch journals: the same in every build.
                        kind.revision = warpgraph_graph::revision::revision(
                            std::iter::once(text.as_bytes())
                                .chain(shader_texts.iter().map(String::as_bytes)),
                        );
                        let name = kind.name.clone();
                        if let Some(old) = library.catalog.insert(kind) {
                            library.overrides.push((
                                name.clone(),
                                old.origin.clone(),
                                file.clone(),
                            ));
                        }
                        library.programs.insert(name, Arc::new(program));
                    }
                    Err(errors) => library.errors.extend(errors.into_iter().map(|error| {
                        LibraryError::Shader {
                            kind: kind.name.clone(),
                            error,
                        }
                    })),
                }
            }
            library
                .errors
                .extend(manifest_errors.into_iter().map(LibraryError::Manifest));
        }
        library.load_groups();
        library
    }

    /// Adds the group files of every node folder as kinds, after the manifests (groups are
    /// made of them). A group may use another group; those that use each other in a circle
    /// never build and are refused, like groups whose graphs are not valid.
    fn load_groups(&mut self) {
        let mut pending: Vec<(String, PathBuf, Graph)> = Vec::new();
        for dir in &self.paths.node_dirs {
            for file in warpgraph_graph::catalog::group_files(dir) {
                let Some(name) = warpgraph_graph::catalog::group_name(&file) else {
                    continue;
                };
                match Graph::load(&file) {
                    Ok(graph) => {
                        // A later folder's group replaces an earlier one of the same name.
                        if let Some(earlier) = pending.iter().position(|(n, ..)| *n == name) {
                            let (_, old, _) = pending.remove(earlier);
                            self.overrides.push((name.clone(), old, file.clone()));
                        }
                        pending.push((name, file, graph));
                    }
                    Err(e) => self.errors.push(LibraryError::Group {
                        kind: name,
                        error: ManifestError {
                            file: file.clone(),
                            message: warpgraph_graph::catalog::strip_path_prefix(
                                &e.to_string(),
                                &file,
                            ),
                        },
                    }),
                }
            }
        }
        let defs = pending
            .into_iter()
            .map(|(name, file, graph)| {
                let def = warpgraph_graph::group::GroupDef::new(
                    graph,
                    Some(warpgraph_files::paths::folder_of(&file)),
                );
                (name, def, file)
            })
            .collect();
        // A group replacing a manifest kind of the same name is an override too.
        let before: HashMap<String, PathBuf> = self
            .catalog
            .iter()
            .map(|k| (k.name.clone(), k.origin.clone()))
            .collect();
        let refused = warpgraph_graph::group::build_groups(&mut self.catalog, defs);
        for kind in self.catalog.iter().filter(|k| k.group.is_some()) {
            if let Some(old) = before.get(&kind.name)
                && *old != kind.origin
            {
                self.overrides
                    .push((kind.name.clone(), old.clone(), kind.origin.clone()));
            }
        }
        for (name, file, why) in refused {
            self.errors.push(LibraryError::Group {
                error: ManifestError {
                    file,
                    message: format!("group `{name}`: {why}"),
                },
                kind: name,
            });
        }
    }

    /// The most bindings of each kind, and the largest workgroup, of any pass: what a
    /// device must offer to run every kind.
    pub fn needs(&self) -> LibraryNeeds {
        let mut needs = LibraryNeeds::default();
        for pass in self.programs.values().flat_map(|p| &p.passes) {
            let count = |f: fn(&BindingRole) -> bool| {
                pass.bindings.iter().filter(|b| f(&b.role)).count() as u32
            };
            needs.storage_textures = needs
                .storage_textures
                .max(count(|r| matches!(r, BindingRole::Write { .. })));
            needs.sampled_textures = needs
                .sampled_textures
                .max(count(|r| matches!(r, BindingRole::Read { .. })));
            needs.uniform_buffers = needs.uniform_buffers.max(count(|r| {
                matches!(r, BindingRole::Params(_) | BindingRole::PassInfo(_))
            }));
            let [x, y, z] = pass.workgroup_size;
            needs.workgroup_invocations = needs.workgroup_invocations.max(x * y * z);
            for (most, size) in needs.workgroup_size.iter_mut().zip([x, y, z]) {
                *most = (*most).max(size);
            }
        }
        needs
    }

    /// Errors about node folders themselves (missing, not a folder, unreadable).
    pub fn folder_errors(&self) -> impl Iterator<Item = &LibraryError> {
        self.errors.iter().filter(|e| match e {
            LibraryError::Manifest(m) => self.paths.node_dirs.contains(&m.file),
            _ => false,
        })
    }

    /// The kinds that loaded.
    pub fn catalog(&self) -> &Catalog {
        &self.catalog
    }

    /// The kind of that name, if it loaded.
    pub fn kind(&self, name: &str) -> Option<&Arc<NodeKind>> {
        self.catalog.get(name)
    }

    /// Whether `kind` is one of the standard library's, which the tests check never read a
    /// texel no pass wrote; a kind of a user's folder gets textures that read as zeros,
    /// unless its manifest says `writes_before_reads`.
    pub fn is_standard(&self, kind: &NodeKind) -> bool {
        // The folder as `LibraryPaths::lookup` spells it, which the kinds' origins follow.
        let standard = LibraryPaths::project(&crate::standard_root());
        standard
            .node_dirs
            .iter()
            .any(|dir| kind.origin.starts_with(dir))
    }

    /// The passes of the kind of that name, if it loaded.
    pub fn program(&self, kind: &str) -> Option<&Arc<KindProgram>> {
        self.programs.get(kind)
    }

    /// Manifests and shaders that were refused.
    pub fn errors(&self) -> &[LibraryError] {
        &self.errors
    }

    /// Why the kind `name` was refused, if it was.
    pub fn errors_for(&self, name: &str) -> Vec<&LibraryError> {
        self.errors
            .iter()
            .filter(|e| match e {
                LibraryError::Shader { kind, .. } | LibraryError::Group { kind, .. } => {
                    kind == name
                }
                LibraryError::Manifest(m) => m.message.contains(&format!("`{name}`")),
            })
            .collect()
    }

    /// Kinds replaced by a later folder: (name, replaced manifest, replacing manifest).
    pub fn overrides(&self) -> &[(String, PathBuf, PathBuf)] {
        &self.overrides
    }

    /// The folders the library was read from.
    pub fn paths(&self) -> &LibraryPaths {
        &self.paths
    }

    /// A reloaded library in which every kind that failed to load keeps its last good
    /// version from `previous`, so that graphs using it go on running while its files are
    /// being edited. The new errors are kept, so that they can be shown.
    pub fn keep_last_good(mut self, previous: &NodeLibrary) -> NodeLibrary {
        let failed: Vec<String> = self
            .errors
            .iter()
            .filter_map(|e| e.kind().map(str::to_string))
            .collect();
        for name in failed {
            if self.catalog.get(&name).is_some() {
                continue;
            }
            let Some(kind) = previous.catalog.get(&name) else {
                continue;
            };
            if kind.group.is_some() {
                self.catalog.insert((**kind).clone());
            } else if let Some(program) = previous.programs.get(&name) {
                self.catalog.insert((**kind).clone());
                self.programs.insert(name, program.clone());
            }
        }
        self
    }

    /// Every file the library was read from (manifests and shaders with their includes), for
    /// watching them.
    pub fn watched_files(&self) -> Vec<PathBuf> {
        let mut files: Vec<PathBuf> = Vec::new();
        for dir in &self.paths.node_dirs {
            files.extend(manifest_files(dir, &mut Vec::new()));
            files.extend(warpgraph_graph::catalog::group_files(dir));
        }
        for program in self.programs.values() {
            for pass in &program.passes {
                files.extend(pass.source.files.iter().cloned());
            }
        }
        for error in &self.errors {
            files.push(error.file().to_path_buf());
        }
        files.sort();
        files.dedup();
        files
    }
}

/// Where a pass's shader file is: beside the manifest, in a sibling `shaders/`, or in a root;
/// never outside those folders.
fn find_shader(name: &str, manifest: &Path, paths: &LibraryPaths) -> Option<PathBuf> {
    shader::find_in_roots(name, None, &include_roots(manifest, paths))
        // `nodes/../shaders/x.wgsl` reads better as `shaders/x.wgsl` in messages.
        .map(|p| p.canonicalize().unwrap_or(p))
}

/// The shader include roots for a manifest: its own folder's `shaders/` sibling, then the
/// configured roots.
fn include_roots(manifest: &Path, paths: &LibraryPaths) -> Vec<PathBuf> {
    let dir = manifest.parent().unwrap_or(Path::new("."));
    let mut roots = vec![dir.to_path_buf(), dir.join("..").join("shaders")];
    roots.extend(paths.shader_roots.iter().cloned());
    roots
}

fn naga_format(format: StorageFormat) -> naga::StorageFormat {
    match format {
        StorageFormat::R32Float => naga::StorageFormat::R32Float,
        StorageFormat::Rg32Float => naga::StorageFormat::Rg32Float,
        StorageFormat::Rgba32Float => naga::StorageFormat::Rgba32Float,
    }
}

fn format_name(format: naga::StorageFormat) -> String {
    format!("{format:?}").to_ascii_lowercase()
}

/// Whether a uniform member of type `ty` can hold parameter `kind`.
fn uniform_fits(kind: &ParamKind, ty: UniformType) -> bool {
    match kind {
        ParamKind::Float { .. } => ty == UniformType::F32,
        ParamKind::Int { min, .. } => {
            ty == UniformType::I32 || (ty == UniformType::U32 && min.is_some_and(|m| m >= 0))
        }
        ParamKind::Bool { .. } | ParamKind::Enum { .. } => ty == UniformType::U32,
        ParamKind::Vec2 { .. } => ty == UniformType::Vec2F32,
        ParamKind::Vec4 { .. } | ParamKind::Color { .. } => ty == UniformType::Vec4F32,
        ParamKind::Path { .. } => false,
    }
}

fn wgsl_type_for(kind: &ParamKind) -> &'static str {
    match kind {
        ParamKind::Float { .. } => "f32",
        ParamKind::Int { .. } => "i32",
        ParamKind::Bool { .. } | ParamKind::Enum { .. } => "u32",
        ParamKind::Vec2 { .. } => "vec2<f32>",
        ParamKind::Vec4 { .. } | ParamKind::Color { .. } => "vec4<f32>",
        ParamKind::Path { .. } => "(none: paths do not reach shaders)",
    }
}

type ShaderCache = HashMap<PathBuf, Result<Arc<ParsedShader>, ShaderError>>;

/// Checks every pass of a kind against its shaders; returns the program and the shader
/// texts (for the revision), or every problem found.
fn build_program(
    kind: &NodeKind,
    paths: &LibraryPaths,
    cache: &mut ShaderCache,
) -> Result<(KindProgram, Vec<String>), Vec<ShaderError>> {
    let mut errors = Vec::new();
    let mut passes = Vec::new();
    let mut texts = Vec::new();
    let mut written: Vec<String> = Vec::new();
    let manifest_error = |message: String| ShaderError {
        file: kind.origin.clone(),
        line: 0,
        column: 0,
        message,
    };
    for (index, pass) in kind.passes.iter().enumerate() {
        let what = format!("pass {} (`{}`)", index + 1, pass.entry);
        let Some(path) = find_shader(&pass.shader, &kind.origin, paths) else {
            errors.push(manifest_error(format!(
                "{what}: cannot find the shader `{}` beside the manifest or in a shader folder",
                pass.shader
            )));
            continue;
        };
        let parsed = cache
            .entry(path.clone())
            .or_insert_with(|| {
                ShaderSource::load(&path, &include_roots(&kind.origin, paths))
                    .and_then(shader::parse)
                    .map(Arc::new)
            })
            .clone();
        let parsed = match parsed {
            Ok(p) => p,
            Err(e) => {
                // Several passes may share the broken file: report it once.
                if !errors.contains(&e) {
                    errors.push(e);
                }
                continue;
            }
        };
        texts.push(parsed.source.text.clone());
        let source = &parsed.source;
        let Some(reflection) = parsed.reflect(&pass.entry) else {
            let entries: Vec<String> = parsed
                .module
                .entry_points
                .iter()
                .filter(|e| e.stage == naga::ShaderStage::Compute)
                .map(|e| format!("`{}`", e.name))
                .collect();
            errors.push(ShaderError {
                file: path.clone(),
                line: 0,
                column: 0,
                message: format!(
                    "{what}: no compute entry point `{}` (found: {})",
                    pass.entry,
                    if entries.is_empty() {
                        "none".to_string()
                    } else {
                        entries.join(", ")
                    }
                ),
            });
            continue;
        };
        let overrides = parsed.override_names();
        for name in pass.constants.keys() {
            if !overrides.contains(name) {
                errors.push(manifest_error(format!(
                    "{what}: the constant `{name}` is not an `override` of {}",
                    path.display()
                )));
            }
        }
        let mut bindings = Vec::new();
        for global in &reflection.globals {
            let at = |message: String| source.error_at(global.span, format!("{what}: {message}"));
            if global.group != 0 {
                errors.push(at(format!(
                    "binding `{}` is in group {}; node shaders use group 0 only",
                    global.name, global.group
                )));
                continue;
            }
            let texture = pass.bind.get(&global.name).unwrap_or(&global.name).clone();
            let role = match &global.kind {
                GlobalKind::Uniform(layout) if global.name == "params" => {
                    for m in &layout.members {
                        match kind.param(&m.name) {
                            None => errors.push(at(format!(
                                "`params.{}` is not a parameter of node kind `{}`",
                                m.name, kind.name
                            ))),
                            Some(spec) if !m.ty.is_some_and(|t| uniform_fits(&spec.value, t)) => {
                                errors.push(at(format!(
                                    "`params.{}` is {} but parameter `{}` is {} and needs {}",
                                    m.name,
                                    m.type_text,
                                    m.name,
                                    spec.value.type_name(),
                                    wgsl_type_for(&spec.value)
                                )))
                            }
                            Some(_) => {}
                        }
                    }
                    BindingRole::Params(layout.clone())
                }
                GlobalKind::Uniform(layout) if global.name == "pass_info" => {
                    for m in &layout.members {
                        if !PASS_INFO_FIELDS.contains(&m.name.as_str())
                            || m.ty != Some(UniformType::U32)
                        {
                            errors.push(at(format!(
                                "`pass_info.{}: {}` is not one of the u32 fields {}",
                                m.name,
                                m.type_text,
                                PASS_INFO_FIELDS.join(", ")
                            )));
                        }
                    }
                    BindingRole::PassInfo(layout.clone())
                }
                GlobalKind::Uniform(_) => {
                    errors.push(at(format!(
                        "uniform `{}` must be named `params` (parameters) or `pass_info`",
                        global.name
                    )));
                    continue;
                }
                GlobalKind::SampledTexture => match kind.texture_type(&texture) {
                    Some(_) => BindingRole::Read { texture },
                    None => {
                        errors.push(at(unknown_texture(kind, &global.name, &texture)));
                        continue;
                    }
                },
                GlobalKind::StorageTexture { format, write_only } => {
                    let target = kind.output(&texture).or_else(|| kind.temporary(&texture));
                    match target {
                        None if kind.input(&texture).is_some() => errors.push(at(format!(
                            "binding `{}` writes `{texture}`, which is an input port; passes write outputs and temporaries",
                            global.name
                        ))),
                        None => errors.push(at(unknown_texture(kind, &global.name, &texture))),
                        Some(spec) => {
                            let expected = spec.ty.storage_format().map(naga_format);
                            if Some(*format) != expected {
                                errors.push(at(format!(
                                    "binding `{}` is a {} storage texture but `{texture}` is a {} port stored as {}",
                                    global.name,
                                    format_name(*format),
                                    spec.ty,
                                    expected.map(format_name).unwrap_or_default()
                                )));
                            }
                            if !write_only {
                                errors.push(at(format!(
                                    "storage texture `{}` must be `write`-only; read textures as texture_2d<f32>",
                                    global.name
                                )));
                            }
                        }
                    }
                    written.push(texture.clone());
                    BindingRole::Write { texture }
                }
                GlobalKind::Sampler if global.name == BILINEAR_SAMPLER => BindingRole::Sampler,
                GlobalKind::Sampler => {
                    errors.push(at(format!(
                        "sampler `{}` is not the engine's: read textures with textureLoad or `sample_bilinear` (lib/sampling.wgsl), whose `{BILINEAR_SAMPLER}` the engine binds",
                        global.name
                    )));
                    continue;
                }
                GlobalKind::Unsupported(what_type) => {
                    errors.push(at(format!(
                        "binding `{}` has an unsupported type {what_type}; use texture_2d<f32>, texture_storage_2d<FORMAT, write> or a `params`/`pass_info` uniform",
                        global.name
                    )));
                    continue;
                }
            };
            bindings.push(PassBinding {
                binding: global.binding,
                var: global.name.clone(),
                role,
            });
        }
        for var in pass.bind.keys() {
            if !reflection.globals.iter().any(|g| &g.name == var) {
                errors.push(manifest_error(format!(
                    "{what}: `bind` maps `{var}`, which entry point `{}` of {} does not use",
                    pass.entry,
                    path.display()
                )));
            }
        }
        if !bindings
            .iter()
            .any(|b| matches!(b.role, BindingRole::Write { .. }))
        {
            errors.push(manifest_error(format!(
                "{what}: entry point `{}` writes no storage texture",
                pass.entry
            )));
        }
        let ping_pong = match &pass.ping_pong {
            None => None,
            Some((read_var, write_var)) => {
                let find = |var: &str| bindings.iter().position(|b| b.var == var);
                match (find(read_var), find(write_var)) {
                    (Some(r), Some(w)) => match (&bindings[r].role, &bindings[w].role) {
                        (BindingRole::Read { texture: a }, BindingRole::Write { texture: b })
                            if a != b && kind.texture_type(a) == kind.texture_type(b) =>
                        {
                            Some((r, w))
                        }
                        _ => {
                            errors.push(manifest_error(format!(
                                "{what}: `ping_pong` needs a read and a write binding of two different textures of one type, got `{read_var}` and `{write_var}`"
                            )));
                            None
                        }
                    },
                    _ => {
                        errors.push(manifest_error(format!(
                            "{what}: `ping_pong` names `{read_var}` and `{write_var}`, which entry point `{}` does not both use",
                            pass.entry
                        )));
                        None
                    }
                }
            }
        };
        if let Some(chain) = &pass.mip_chain {
            let reads = bindings
                .iter()
                .any(|b| matches!(&b.role, BindingRole::Read { texture } if texture == chain));
            let writes = bindings
                .iter()
                .any(|b| matches!(&b.role, BindingRole::Write { texture } if texture == chain));
            if !(reads && writes) {
                errors.push(manifest_error(format!(
                    "{what}: `mip_chain: \"{chain}\"` needs the pass to both read and write `{chain}`"
                )));
            }
        }
        passes.push(PassProgram {
            label: format!("{}/{}:{}", kind.name, index + 1, pass.entry),
            source: Arc::new(parsed.source.clone()),
            entry: pass.entry.clone(),
            workgroup_size: reflection.workgroup_size,
            bindings,
            constants: pass
                .constants
                .iter()
                .map(|(k, v)| (k.clone(), *v))
                .collect(),
            reads_levels_uniformly: overrides.iter().any(|o| o == UNIFORM_LEVEL_READS),
            may_filter_in_hardware: overrides.iter().any(|o| o == HARDWARE_BILINEAR),
            repeat: pass.repeat.clone(),
            ping_pong,
            mip_chain: pass.mip_chain.clone(),
            coarse_to_fine: pass.coarse_to_fine,
            separable: pass.separable,
            group: pass.group.clone(),
        });
    }
    // Only meaningful when every pass could be read: a broken shader already has its error.
    let all_passes_read = passes.len() == kind.passes.len();
    for output in kind.outputs.iter().filter(|_| all_passes_read) {
        if kind.host.is_none() && !written.contains(&output.name) {
            errors.push(manifest_error(format!(
                "output `{}` is never written by any pass",
                output.name
            )));
        }
    }
    if errors.is_empty() {
        Ok((KindProgram { passes }, texts))
    } else {
        Err(errors)
    }
}

fn unknown_texture(kind: &NodeKind, var: &str, texture: &str) -> String {
    let names: Vec<String> = kind
        .inputs
        .iter()
        .map(|p| format!("`{}`", p.name))
        .chain(kind.outputs.iter().map(|p| format!("`{}`", p.name)))
        .chain(kind.temporaries.iter().map(|p| format!("`{}`", p.name)))
        .collect();
    let via = if var == texture {
        String::new()
    } else {
        format!(" (bound to `{texture}`)")
    };
    format!(
        "binding `{var}`{via} names no port or temporary of node kind `{}` (it has {})",
        kind.name,
        names.join(", ")
    )
}

/// Parameter values resolved for a node: defaults filled in, literals coerced.
pub fn resolve_params(
    kind: &NodeKind,
    node: &warpgraph_graph::Node,
) -> BTreeMap<String, warpgraph_graph::ParamValue> {
    kind.params
        .iter()
        .map(|spec| {
            let value = node
                .params
                .get(&spec.name)
                .and_then(|l| spec.value.coerce(l).ok())
                .unwrap_or_else(|| spec.value.default_value());
            (spec.name.clone(), value)
        })
        .collect()
}
