//! `warpgraph validate`, `nodes` and `info`.

use std::path::Path;

use warpgraph_graph::{NodeKind, SizeRule, StorageFormat};
use warpgraph_runtime::gpu::NewTextures;
use warpgraph_runtime::{LibraryPaths, Location};

use crate::CommonArgs;
use crate::error::CliError;
use crate::say::{say, say_warn};
use crate::session;

/// Everything `run` would refuse before starting the GPU: the graph, its input files and
/// where its image-output nodes would write.
pub fn validate(
    common: &CommonArgs,
    graph: &Path,
    out_dir: &Path,
    allow_outside_out_dir: bool,
) -> Result<(), CliError> {
    let library = session::library(common)?;
    let loaded = session::load_graph(&library, graph, &[], &[], &mut session::Problems::default())?;
    session::check_input_files(&loaded, &library)?;
    warpgraph_files::paths::creatable_folder(out_dir)
        .map_err(|why| CliError::usage(format!("--out-dir {}: {why}", out_dir.display())))?;
    let mut protected: Vec<std::path::PathBuf> = loaded
        .input_files(&library)
        .into_iter()
        .map(|(_, p)| p)
        .collect();
    protected.push(loaded.path.clone());
    warpgraph_runtime::engine::resolve_sinks(
        &loaded.graph,
        &library,
        out_dir,
        allow_outside_out_dir,
        &protected,
    )?;
    say!(
        "{}: valid ({} nodes, {} edges, {} inputs, {} outputs, {} exposed parameters)",
        graph.display(),
        loaded.graph.nodes.len(),
        loaded.graph.edges.len(),
        loaded.graph.inputs.len(),
        loaded.graph.outputs.len(),
        loaded.graph.parameters.len()
    );
    Ok(())
}

pub fn fmt(graphs: &[std::path::PathBuf], check: bool) -> Result<(), CliError> {
    let mut unformatted = Vec::new();
    for path in graphs {
        let text = warpgraph_files::read_text(path, warpgraph_files::FileRole::Graph)
            .map_err(|e| CliError::usage(e.to_string()))?;
        let graph = warpgraph_graph::Graph::from_ron(&text, path)
            .map_err(|e| CliError::usage(e.to_string()))?;
        let canonical = graph
            .to_ron()
            .map_err(|e| CliError::failure(format!("{}: {e}", path.display())))?;
        if canonical == text {
            continue;
        }
        if check {
            unformatted.push(path.display().to_string());
        } else {
            graph
                .save(path)
                .map_err(|e| CliError::failure(e.to_string()))?;
            say!("formatted {}", path.display());
        }
    }
    if unformatted.is_empty() {
        Ok(())
    } else {
        Err(CliError::failure("graph files not in canonical form").with_details(unformatted))
    }
}

pub fn nodes(common: &CommonArgs, only: Option<&str>) -> Result<(), CliError> {
    let library = session::library(common)?;
    let catalog = library.catalog();
    if let Some(name) = only {
        let kind = catalog.get(name).ok_or_else(|| {
            let why: Vec<String> = library
                .errors_for(name)
                .iter()
                .map(|e| e.to_string())
                .collect();
            CliError::usage(format!("there is no node kind `{name}`")).with_details(why)
        })?;
        print_kind(kind);
        return Ok(());
    }
    let mut categories: Vec<&str> = catalog.iter().map(|k| k.category.as_str()).collect();
    categories.sort();
    categories.dedup();
    for category in categories {
        say!(
            "{}",
            if category.is_empty() {
                "Other"
            } else {
                category
            }
        );
        for kind in catalog.iter().filter(|k| k.category == category) {
            say!("  {:20} {}", kind.name, first_sentence(&kind.description));
        }
        say!();
    }
    say!("`warpgraph nodes KIND` shows a kind's ports and parameters.");
    for e in library.errors() {
        say_warn!("warning: refused: {e}");
    }
    for (name, old, new) in library.overrides() {
        say_warn!(
            "note: node kind `{name}` from {} replaces {}",
            new.display(),
            old.display()
        );
    }
    Ok(())
}

/// The description up to the end of its first sentence, skipping the full stops of
/// abbreviations such as "Fig. 4" and "Eq. 6".
fn first_sentence(text: &str) -> &str {
    const ABBREVIATIONS: [&str; 6] = ["Fig", "Eq", "Sec", "al", "e.g", "i.e"];
    for (i, _) in text.match_indices(". ") {
        let word = text[..i].rsplit(' ').next().unwrap_or("");
        let next_is_capital = text[i + 2..].chars().next().is_some_and(char::is_uppercase);
        if next_is_capital && !ABBREVIATIONS.contains(&word) {
            return &text[..=i];
        }
    }
    text
}

fn print_kind(kind: &NodeKind) {
    say!(
        "{} ({})",
        kind.name,
        if kind.category.is_empty() {
            "Other"
        } else {
            &kind.category
        }
    );
    if !kind.description.is_empty() {
        say!("  {}", kind.description);
    }
    say!("  defined in {}", kind.origin.display());
    if !kind.inputs.is_empty() {
        say!("inputs:");
        for p in &kind.inputs {
            let optional = if p.optional { ", optional" } else { "" };
            say!("  {:16} {}{optional}  {}", p.name, p.ty, p.description);
        }
    }
    if !kind.outputs.is_empty() {
        say!("outputs:");
        for p in &kind.outputs {
            let size = match &p.size {
                Some(SizeRule::Like(other)) => format!("size of `{other}`"),
                Some(SizeRule::Scaled { like, factor }) => format!("size of `{like}` x {factor:?}"),
                Some(SizeRule::Fixed { width, height }) => format!("{width:?} x {height:?}"),
                None if kind.group.is_some() => "size made inside the group".to_string(),
                None => "size of the file".to_string(),
            };
            say!("  {:16} {} ({size})  {}", p.name, p.ty, p.description);
        }
    }
    if !kind.params.is_empty() {
        say!("parameters:");
        for p in &kind.params {
            say!("  {:16} {}  {}", p.name, p.value.summary(), p.description);
        }
    }
}

pub fn info(common: &CommonArgs) -> Result<(), CliError> {
    let library = session::library(common)?;
    say!("standard files: {}", Location::current().describe());
    say!(
        "node kinds: {}, looked up in (a later folder's kind replaces an earlier one's):",
        library.catalog().len()
    );
    for source in LibraryPaths::lookup(&common.node_dirs).1 {
        say!(
            "  {:18} {}{}",
            source.kind.label(),
            source.dir.display(),
            if source.present { "" } else { " (absent)" }
        );
    }
    for (name, old, new) in library.overrides() {
        say!(
            "  `{name}` of {} is replaced by {}",
            old.display(),
            new.display()
        );
    }
    for e in library.errors() {
        say!("  refused: {e}");
    }
    let gpu = session::gpu(common, &library)?;
    say!("adapters found (best first):");
    for c in &gpu.candidates {
        let mark = if c.name == gpu.chosen.name && c.backend == gpu.chosen.backend {
            "*"
        } else {
            " "
        };
        say!("  {mark} {c}");
        if let Some(reason) = &c.unusable {
            say!("      skipped: {reason}");
        }
    }
    say!("using: {}", gpu.chosen);
    say!("  because: {}", gpu.reason);
    say!(
        "  per-node GPU timing: {}",
        if gpu.timestamps {
            "yes (timestamp queries)"
        } else {
            "no (the adapter has no timestamp queries)"
        }
    );
    say!(
        "  bilinear reads: {}",
        if gpu.hardware_bilinear {
            "the device's filtering (it interpolates 32-bit floats exactly)"
        } else {
            "four texel reads in the shaders (the device does not filter 32-bit floats exactly, or WARPGRAPH_SHADER_BILINEAR is set)"
        }
    );
    say!("  new textures: {}", new_textures_phrase(&gpu));
    for (declared, stored) in gpu.formats.substitutions() {
        say!(
            "  {} textures are kept as {} (the adapter cannot write {} from compute shaders)",
            declared.wgsl_name(),
            stored.wgsl_name(),
            declared.wgsl_name()
        );
    }
    let limits = gpu.device.limits();
    say!(
        "  largest texture: {} pixels a side",
        limits.max_texture_dimension_2d
    );
    say!("override with --backend / WGPU_BACKEND and --adapter / WGPU_ADAPTER_NAME");
    Ok(())
}

/// What textures the pool makes hold before a pass writes them, on `gpu`, as `info` says it.
fn new_textures_phrase(gpu: &warpgraph_runtime::GpuContext) -> String {
    match gpu.new_textures {
        NewTextures::Zero => {
            "zero-filled before their first use (WARPGRAPH_NEW_TEXTURES=zero)".into()
        }
        NewTextures::Undefined if gpu.leaves_unfilled() => {
            "left as their memory holds them until a pass writes them (WARPGRAPH_NEW_TEXTURES=\
             zero fills them with zeros, nan with NaN)"
                .into()
        }
        NewTextures::Undefined => "zero-filled before their first use (this backend offers no \
                                   way to leave them unfilled)"
            .into(),
        NewTextures::Nan => {
            let zero_filled: Vec<&str> = StorageFormat::ALL
                .iter()
                .filter(|f| !gpu.can_render_to(gpu.formats.stored(**f)))
                .map(|f| f.wgsl_name())
                .collect();
            let setting = "filled with NaN, none handed out twice (WARPGRAPH_NEW_TEXTURES=nan: a \
                           node that reads a texel no pass wrote gives NaN)";
            if zero_filled.len() == StorageFormat::ALL.len() {
                "zero-filled before their first use (WARPGRAPH_NEW_TEXTURES=nan: the device \
                 cannot render to float textures, which filling them with NaN needs)"
                    .into()
            } else if zero_filled.is_empty() {
                setting.into()
            } else {
                format!(
                    "{setting}; {} ones zero-filled (the device cannot render to them)",
                    zero_filled.join(", ")
                )
            }
        }
    }
}
