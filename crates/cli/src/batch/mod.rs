//! `warpgraph batch`: one graph over many images, a numbered sequence or a video, with one
//! engine for the whole run.
//!
//! - [`items`]: which input names the collection, and every item's files.
//! - Planning (here): every item's input and output files, checked before the GPU starts:
//!   no output over any input, the graph or a journal, no two items on one file, folders
//!   that can be made.
//! - [`pipeline`]: decoding of the next item and writing of the last one on worker threads
//!   around the GPU work, through bounded queues.
//! - [`journal`]: what is finished, so that a rerun skips it.
//! - [`progress`]: the bar, the lines or the JSON events.
//! - [`video`]: video files through `ffmpeg`.

mod items;
mod journal;
mod pipeline;
mod progress;
mod video;

use std::collections::{BTreeSet, HashMap};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use clap::Args;
use warpgraph_cli::pattern::{self, FrameRange, Shard, Template};
use warpgraph_graph::PortRef;
use warpgraph_runtime::Engine;
use warpgraph_runtime::image_io::{self, Encoding, SaveOptions};

use crate::error::CliError;
use crate::say::say_warn;
use crate::session::{self, Problems, cli_path, split_assignment};
use crate::{CommonArgs, EngineArgs};
use items::{Collection, Item, Spec};

#[derive(Args, Debug)]
pub struct BatchArgs {
    /// The graph: a file, or the name of a standard graph (`warpgraph graphs` lists them).
    pub graph: PathBuf,
    /// Bind a graph input. One input names the items: a glob (`'photos/*.jpg'`), a folder,
    /// a list file (`@list.txt`, one path per line), a numbered sequence
    /// (`'shot/%04d.exr'`) or a video (.mp4, .mov, .mkv). The others name one file for
    /// every item, or a file per item by template: `'masks/{stem}.png'` ({stem}, {name},
    /// {ext}, {parent}, {index}, {frame}, %04d).
    #[arg(long = "input", value_name = "NAME=SPEC", required = true)]
    pub inputs: Vec<String>,
    /// Write a graph output (or `node.port`) for every item, by template
    /// (`result='out/{stem}_sharp.png'`, `'out/%04d.png'`), or into one video
    /// (`result=out.mp4`). Without it: OUT_DIR/NAME/{stem}.png for every graph output.
    #[arg(long = "output", value_name = "NAME=TEMPLATE")]
    pub outputs: Vec<String>,
    /// Set an exposed parameter (`alpha=-1`) or a node's (`blur.sigma=3`); may be repeated.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub sets: Vec<String>,
    /// Where outputs go when no --output is given.
    #[arg(long, value_name = "DIR", default_value = "out")]
    pub out_dir: PathBuf,
    /// Bits per channel of PNG and TIFF outputs (8 or 16).
    #[arg(long, value_name = "BITS", default_value_t = 8, value_parser = warpgraph_cli::parse::parse_bits)]
    pub bits: u8,
    /// Only these frames of a sequence or video: FIRST-LAST (inclusive), FIRST-, -LAST.
    #[arg(long, value_name = "RANGE", value_parser = pattern::parse_frames)]
    pub frames: Option<FrameRange>,
    /// Frames a second of a video written from images, and of the `time` parameter (a
    /// video input's own rate is used when there is one).
    #[arg(long, value_name = "RATE", default_value = "24")]
    pub fps: String,
    /// Process only the K-th of N slices of the items (K from 1): a contiguous,
    /// deterministic slice, so that N tasks of an array job cover every item once.
    #[arg(long, value_name = "K/N", value_parser = pattern::parse_shard)]
    pub shard: Option<Shard>,
    /// Redo items whose outputs are up to date.
    #[arg(long)]
    pub force: bool,
    /// Stop at the first item that fails (by default the others go on).
    #[arg(long)]
    pub fail_fast: bool,
    /// One JSON event per line on standard output (start, done, skipped, failed, summary)
    /// instead of the progress bar.
    #[arg(long)]
    pub json: bool,
    /// List the items and the files they would write; run nothing.
    #[arg(long)]
    pub dry_run: bool,
    #[command(flatten)]
    pub engine: EngineArgs,
}

/// Where one output of every item goes.
#[derive(Clone, Debug)]
enum OutputTarget {
    Images(Template),
    Video(PathBuf),
}

#[derive(Clone, Debug)]
struct OutputSpec {
    /// For messages and keys: `--output result`, `graph output result`.
    origin: String,
    port: PortRef,
    target: OutputTarget,
    options: SaveOptions,
}

/// A graph input fed per item.
#[derive(Clone, Debug)]
struct ItemInput {
    name: String,
    /// The image-input node it feeds.
    node: String,
    /// `None`: the collection's own file (or video frame).
    template: Option<Template>,
}

/// One item with every file it reads and writes.
#[derive(Clone, Debug)]
pub(crate) struct Work {
    item: Item,
    /// Per input of [`Plan::inputs`]: the file (for a video's frame, `None` for the
    /// collection's input).
    inputs: Vec<Option<PathBuf>>,
    /// Per output of [`Plan::outputs`]: the image file (`None` for a video output).
    outputs: Vec<Option<PathBuf>>,
}

/// Everything decided before the GPU starts.
pub(crate) struct Plan {
    collection: Collection,
    inputs: Vec<ItemInput>,
    outputs: Vec<OutputSpec>,
    work: Vec<Work>,
    /// Items in the whole collection (all shards).
    total_items: usize,
    /// Frames a second: the video input's, or --fps.
    rate: String,
    first_frame: i64,
}

pub fn batch(common: &CommonArgs, args: &BatchArgs) -> Result<(), CliError> {
    let library = session::library(common)?;
    let mut problems = Problems::default();

    // Which input is the collection; the others are shared files or templates.
    let mut primary: Option<(String, String)> = None;
    let mut shared: Vec<String> = Vec::new();
    let mut per_item: Vec<(String, Template)> = Vec::new();
    let mut sequences: Vec<(String, String, Template)> = Vec::new();
    for input in &args.inputs {
        let (name, spec) = match split_assignment(input, "--input") {
            Ok(pair) => pair,
            Err(e) => {
                problems.push(e.message);
                continue;
            }
        };
        match items::classify(spec) {
            Ok(Spec::Collection) => {
                if let Some((other, _)) = &primary {
                    problems.push(format!(
                        "--input {name}: `{other}` already names the items; give the other inputs \
                         one file or a template such as '{{stem}}.png'"
                    ));
                } else {
                    primary = Some((name.to_string(), spec.to_string()));
                }
            }
            Ok(Spec::Sequence(t)) => sequences.push((name.to_string(), spec.to_string(), t)),
            Ok(Spec::PerItem(t)) => per_item.push((name.to_string(), t)),
            Ok(Spec::Shared(path)) => shared.push(format!("{name}={}", path.display())),
            Err(e) => problems.push(format!("--input {name}: {e}")),
        }
    }
    // A sequence is the collection unless another input is; then it is filled per frame.
    for (name, spec, template) in sequences {
        if primary.is_none() {
            primary = Some((name, spec));
        } else {
            per_item.push((name, template));
        }
    }
    let loaded = session::load_graph_with(
        &library,
        &args.graph,
        &shared,
        &args.sets,
        false,
        &mut problems,
    )?;
    let Some((primary_name, primary_spec)) = primary else {
        problems.push(
            "no --input names the items: give one a glob ('photos/*.jpg'), a folder, a list \
             file (@list.txt), a numbered sequence ('shot/%04d.png') or a video",
        );
        return Err(problems.finish().expect_err("a problem was pushed"));
    };
    let mut inputs = Vec::new();
    for (name, template) in std::iter::once((primary_name.clone(), None))
        .chain(per_item.into_iter().map(|(n, t)| (n, Some(t))))
    {
        match loaded.graph.input(&name) {
            Some(input) => inputs.push(ItemInput {
                node: input.node.clone(),
                name,
                template,
            }),
            None => problems.push(format!(
                "--input {name}: the graph has no input `{name}` (its inputs: {})",
                session::input_names(&loaded.graph)
            )),
        }
    }
    let given: BTreeSet<&str> = args
        .inputs
        .iter()
        .filter_map(|i| i.split_once('=').map(|(n, _)| n))
        .collect();
    for input in &loaded.graph.inputs {
        let bound = loaded.graph.node(&input.node).is_some_and(|n| {
            matches!(n.params.get("path"), Some(warpgraph_graph::Literal::Str(s)) if !s.is_empty())
        });
        if !input.optional && !bound && !given.contains(input.name.as_str()) {
            problems.push(format!(
                "graph input `{}` is not given: pass --input {}=FILE (one file) or a template",
                input.name, input.name
            ));
        }
    }
    let collection = match items::collect(&primary_spec, args.frames) {
        Ok(c) => Some(c),
        Err(e) => {
            problems.push(format!("--input {primary_name}: {e}"));
            None
        }
    };
    let Some(collection) = collection else {
        return Err(problems.finish().expect_err("a problem was pushed"));
    };
    let outputs = output_specs(args, &loaded, &library, &collection, &mut problems);
    problems.finish()?;

    let plan = plan(args, collection, inputs, outputs, &loaded, &library)?;
    if args.dry_run {
        print_dry_run(&plan, args.json);
        return Ok(());
    }

    let gpu = session::gpu(common, &library)?;
    let mut engine = Engine::new(gpu, library.clone());
    args.engine.apply(&mut engine);
    engine.set_graph(loaded.graph.clone(), &loaded.base_dir);
    // Between items only the inputs they feed change: what the rest reads is kept, the
    // outputs of everything downstream of them go after their last reader.
    engine.set_edit_sites(warpgraph_runtime::EditSites::Nodes(
        plan.inputs.iter().map(|i| i.node.clone()).collect(),
    ));
    engine.protect(&loaded.path);
    // Shared inputs: decoded once, here, so that a bad one is refused before the first
    // item; the same image is handed over for every item, so it is uploaded once and what
    // depends only on it runs once.
    let mut shared_hashes = Vec::new();
    for (name, file) in shared.iter().filter_map(|s| s.split_once('=')) {
        let decoder = engine.input_decoder(name)?;
        let path = Path::new(file);
        let bytes = warpgraph_files::read_bytes(path, warpgraph_files::FileRole::Image)
            .map_err(|e| CliError::usage(format!("--input {name}: {e}")))?;
        let image = decoder
            .decode(path, &bytes)
            .map_err(|e| CliError::usage(format!("--input {name}: {e}")))?;
        engine.provide_image(decoder.node(), Some(Arc::new(image)));
        shared_hashes.push((name.to_string(), blake3::hash(&bytes)));
    }
    let graph_key = graph_key(&loaded.graph, &plan, &library, &shared_hashes);
    pipeline::run(engine, plan, args, common, graph_key)
}

/// The `--output` specs, or every graph output in OUT_DIR.
fn output_specs(
    args: &BatchArgs,
    loaded: &session::LoadedGraph,
    library: &warpgraph_runtime::NodeLibrary,
    collection: &Collection,
    problems: &mut Problems,
) -> Vec<OutputSpec> {
    let options = SaveOptions {
        bits: args.bits,
        encoding: Encoding::Srgb,
    };
    if args.outputs.is_empty() {
        let name = match collection {
            Collection::Video { .. } => "%06d.png",
            Collection::Files { .. } => "{stem}.png",
        };
        return loaded
            .graph
            .outputs
            .iter()
            .map(|output| {
                let dir = args.out_dir.join(&output.name);
                // The folder's own braces and percent signs are not placeholders.
                let escaped = dir
                    .to_string_lossy()
                    .replace('{', "{{")
                    .replace('}', "}}")
                    .replace('%', "%%");
                OutputSpec {
                    origin: format!("graph output `{}`", output.name),
                    port: output.port.clone(),
                    target: OutputTarget::Images(
                        Template::parse(&format!("{escaped}/{name}")).expect("a valid template"),
                    ),
                    options,
                }
            })
            .collect();
    }
    let mut specs = Vec::new();
    for output in &args.outputs {
        let resolved = split_assignment(output, "--output").and_then(|(name, text)| {
            let port = crate::run::resolve_port(&loaded.graph, library, name)?;
            let target = if items::is_video(Path::new(text)) {
                OutputTarget::Video(cli_path(text))
            } else {
                OutputTarget::Images(Template::parse(text).map_err(CliError::usage)?)
            };
            Ok(OutputSpec {
                origin: format!("--output {name}"),
                port,
                target,
                options,
            })
        });
        match resolved {
            Ok(spec) => specs.push(spec),
            Err(e) => problems.push(format!("--output {output}: {}", e.message)),
        }
    }
    if specs.is_empty() && problems.0.is_empty() {
        problems.push(format!(
            "{} has no graph outputs: name what to write with --output NODE.PORT=TEMPLATE",
            args.graph.display()
        ));
    }
    specs
}

/// Every item's files, checked: problems are listed together (the first few per kind).
fn plan(
    args: &BatchArgs,
    collection: Collection,
    inputs: Vec<ItemInput>,
    outputs: Vec<OutputSpec>,
    loaded: &session::LoadedGraph,
    library: &warpgraph_runtime::NodeLibrary,
) -> Result<Plan, CliError> {
    use warpgraph_files::paths::{creatable_folder, identity};
    let all_items = collection.items(args.frames);
    let total_items = all_items.len();
    let gaps = collection.gaps();
    if !gaps.is_empty() {
        say_warn!(
            "warning: the sequence has no frame {}{}",
            gaps.iter()
                .take(10)
                .map(i64::to_string)
                .collect::<Vec<_>>()
                .join(", "),
            if gaps.len() > 10 { ", ..." } else { "" }
        );
    }
    let rate = match &collection {
        Collection::Video { info, .. } => info.rate.clone(),
        Collection::Files { .. } => args.fps.clone(),
    };
    if video::parse_rate(&rate).is_none() {
        return Err(CliError::usage(format!(
            "--fps {rate}: expected frames a second, e.g. 24 or 30000/1001"
        )));
    }
    if all_items.is_empty() {
        let frames = match &collection {
            Collection::Video { info, .. } => format!(" (the video has {} frames)", info.frames),
            Collection::Files { .. } => String::new(),
        };
        return Err(CliError::usage(format!(
            "no item is in the --frames range{frames}"
        )));
    }
    let mut problems: Vec<String> = Vec::new();
    let single = total_items == 1;
    for spec in &outputs {
        if let OutputTarget::Video(target) = &spec.target {
            if args.shard.is_some() {
                problems.push(format!(
                    "{}: with --shard, every shard would write the whole video {}; write \
                     numbered images (`out/%06d.png`) and join them, or run one batch",
                    spec.origin,
                    target.display()
                ));
            }
            if let Err(e) = video::check_encoder(target) {
                problems.push(format!("{}: {e}", spec.origin));
            }
        }
        let OutputTarget::Images(t) = &spec.target else {
            continue;
        };
        let sample = t.render(&all_items[0].fields);
        if sample.is_empty() || sample.ends_with(['/', std::path::MAIN_SEPARATOR]) {
            problems.push(format!(
                "{}: the template names a folder, not a file (e.g. `out/{{stem}}.png`)",
                spec.origin
            ));
        } else if !t.varies() && !single {
            problems.push(format!(
                "{}: every item would write the same file; put {{stem}}, {{index}} or %04d in its name",
                spec.origin
            ));
        } else if !image_io::is_supported_output(Path::new(&sample)) {
            problems.push(format!(
                "{}: {sample} has an unsupported file type (use .png, .jpg, .tif or .exr, or .mp4, .mov, .mkv for a video)",
                spec.origin
            ));
        }
    }
    if !problems.is_empty() {
        return Err(CliError::usage("some outputs cannot be written").with_details(problems));
    }

    let mut work: Vec<Work> = all_items
        .into_iter()
        .map(|item| Work {
            inputs: inputs
                .iter()
                .map(|input| match &input.template {
                    Some(t) => Some(cli_path(&t.render(&item.fields))),
                    None => item.file.clone(),
                })
                .collect(),
            outputs: outputs
                .iter()
                .map(|spec| match &spec.target {
                    OutputTarget::Images(t) => Some(cli_path(&t.render(&item.fields))),
                    OutputTarget::Video(_) => None,
                })
                .collect(),
            item,
        })
        .collect();

    // What must not be written: every file any item reads (whatever the shard), the graph,
    // the shared inputs and the journals.
    let mut protected: HashMap<PathBuf, String> = HashMap::new();
    protected.insert(identity(&loaded.path), "the graph".to_string());
    for (node, file) in loaded.input_files(library) {
        protected.insert(identity(&file), format!("read by node `{node}`"));
    }
    for w in &work {
        for (input, file) in inputs.iter().zip(&w.inputs) {
            if let Some(file) = file {
                protected
                    .entry(identity(file))
                    .or_insert_with(|| format!("input `{}` of {}", input.name, w.item.label));
            }
        }
    }
    match &collection {
        Collection::Video { path, .. } => {
            protected.insert(identity(path), "the video read".to_string());
        }
        Collection::Files { outside_range, .. } => {
            for file in outside_range {
                protected.insert(
                    identity(file),
                    "a frame of the sequence read (outside --frames)".to_string(),
                );
            }
        }
    }
    // Output file -> (what writes it, the item it belongs to).
    let mut written: HashMap<PathBuf, (String, Option<usize>)> = HashMap::new();
    let mut folders: BTreeSet<PathBuf> = BTreeSet::new();
    let mut refuse = |problem: String| {
        if problems.len() < 20 {
            problems.push(problem);
        } else if problems.len() == 20 {
            problems.push("... and more".to_string());
        }
    };
    let video_targets = outputs.iter().filter_map(|s| match &s.target {
        OutputTarget::Video(p) => Some((s.origin.clone(), None, p.clone())),
        OutputTarget::Images(_) => None,
    });
    let image_targets = work.iter().flat_map(|w| {
        outputs.iter().zip(&w.outputs).filter_map(|(spec, file)| {
            file.as_ref().map(|f| {
                (
                    format!("{} of {}", spec.origin, w.item.label),
                    Some(w.item.index()),
                    f.clone(),
                )
            })
        })
    });
    for (origin, item, file) in video_targets.chain(image_targets) {
        let id = identity(&file);
        let shown = file.display();
        if let Some(what) = protected.get(&id) {
            refuse(format!("{origin}: refusing to overwrite {shown}, {what}"));
        } else if id.iter().any(|c| c == journal::JOURNAL_NAME) {
            refuse(format!(
                "{origin}: {shown}: `{}` is the name of the batch's journal",
                journal::JOURNAL_NAME
            ));
        } else if let Some((other, other_item)) = written.get(&id) {
            let hint = if item.is_some() && other_item.is_some() && item != *other_item {
                " (tell the items apart with {parent} or {index})"
            } else {
                ""
            };
            refuse(format!("{origin}: {shown} is written by {other} too{hint}"));
        } else if warpgraph_files::builtin::is_builtin(&file) {
            refuse(format!(
                "{origin}: {shown} is a built-in file: built-in files are read-only"
            ));
        } else {
            if let Ok(meta) = std::fs::metadata(&file)
                && !meta.is_file()
            {
                refuse(format!(
                    "{origin}: {shown} exists and is not a regular file"
                ));
            }
            let folder = file.parent().map(Path::to_path_buf).unwrap_or_default();
            if folders.insert(folder.clone())
                && let Err(why) = creatable_folder(&folder)
            {
                refuse(format!("{origin}: {why}"));
            }
            written.insert(id, (origin, item));
        }
    }
    if !problems.is_empty() {
        return Err(CliError::usage("some outputs cannot be written").with_details(problems));
    }
    let first_frame = work.first().map_or(0, |w| w.item.fields.frame);
    if let Some(shard) = args.shard {
        let range = shard.slice(work.len());
        work = work.drain(range).collect();
    }
    if !args.dry_run {
        let mut needed = image_folders(&work);
        for spec in &outputs {
            if let OutputTarget::Video(target) = &spec.target
                && let Some(folder) = target.parent()
            {
                needed.insert(folder.to_path_buf());
            }
        }
        make_folders(&needed)?;
        // A batch killed outright (SIGKILL, the machine lost) leaves the temporary of the
        // write it was in: a rerun removes those its host's ended processes left.
        for folder in &needed {
            warpgraph_files::remove_orphaned_temporaries(folder);
        }
    }
    Ok(Plan {
        collection,
        inputs,
        outputs,
        work,
        total_items,
        rate,
        first_frame,
    })
}

/// The folders the image outputs of `work` go in (where their journals are).
fn image_folders(work: &[Work]) -> BTreeSet<PathBuf> {
    work.iter()
        .flat_map(|w| w.outputs.iter().flatten())
        .filter_map(|f| f.parent().map(Path::to_path_buf))
        .collect()
}

/// Creates the output folders and checks that files can be made in each, the last check
/// before the GPU starts: a folder that cannot be made or written (permissions, a read-only
/// or pseudo file system) is refused with the folders made so far removed again, so a
/// refused batch leaves nothing behind.
fn make_folders(folders: &BTreeSet<PathBuf>) -> Result<(), CliError> {
    let mut made: Vec<PathBuf> = Vec::new();
    let mut failure = None;
    for folder in folders {
        // The folders this one needs that do not exist yet, outermost first.
        let mut missing: Vec<PathBuf> = folder
            .ancestors()
            .take_while(|a| !a.as_os_str().is_empty() && !a.exists())
            .map(Path::to_path_buf)
            .collect();
        missing.reverse();
        let result = missing
            .iter()
            .try_for_each(|m| {
                std::fs::create_dir(m)
                    .map(|()| made.push(m.clone()))
                    .map_err(|e| format!("cannot create the folder {}: {e}", m.display()))
            })
            .and_then(|()| {
                warpgraph_files::probe_writable(folder).map_err(|e| {
                    let why = match e {
                        warpgraph_files::FileError::Io { source, .. } => source.to_string(),
                        other => other.to_string(),
                    };
                    format!("cannot write in the folder {}: {why}", folder.display())
                })
            });
        if let Err(e) = result {
            failure = Some(e);
            break;
        }
    }
    let Some(failure) = failure else {
        return Ok(());
    };
    for folder in made.iter().rev() {
        let _ = std::fs::remove_dir(folder);
    }
    Err(CliError::usage("some outputs cannot be written").with_details([failure]))
}

fn print_dry_run(plan: &Plan, json: bool) {
    use crate::say::say;
    for w in &plan.work {
        let outputs: Vec<String> = plan
            .outputs
            .iter()
            .zip(&w.outputs)
            .map(|(spec, file)| match (file, &spec.target) {
                (Some(f), _) => f.display().to_string(),
                (None, OutputTarget::Video(v)) => {
                    format!("{} (frame {})", v.display(), w.item.fields.frame)
                }
                (None, OutputTarget::Images(_)) => String::new(),
            })
            .collect();
        if json {
            let inputs: serde_json::Map<String, serde_json::Value> = plan
                .inputs
                .iter()
                .zip(&w.inputs)
                .map(|(i, f)| {
                    (
                        i.name.clone(),
                        f.as_ref()
                            .map_or(serde_json::Value::String(w.item.label.clone()), |f| {
                                serde_json::Value::String(f.display().to_string())
                            }),
                    )
                })
                .collect();
            say!(
                "{}",
                serde_json::json!({
                    "event": "planned", "index": w.item.index(), "frame": w.item.fields.frame, "item": w.item.label,
                    "inputs": inputs, "outputs": outputs,
                })
            );
        } else {
            say!(
                "{:>6}  {}  ->  {}",
                w.item.index(),
                w.item.label,
                outputs.join(", ")
            );
        }
    }
    if !json {
        say!(
            "{} of {} items (dry run: nothing was read or written)",
            plan.work.len(),
            plan.total_items
        );
    }
}

/// What decides every output apart from the items' own inputs: the program's version, the
/// graph with its parameters (the per-item inputs' paths left out), the revisions of the
/// kinds it uses, and the shared inputs' content.
fn graph_key(
    graph: &warpgraph_graph::Graph,
    plan: &Plan,
    library: &warpgraph_runtime::NodeLibrary,
    shared: &[(String, blake3::Hash)],
) -> blake3::Hash {
    let mut graph = graph.clone();
    for input in &plan.inputs {
        if let Some(node) = graph.node_mut(&input.node) {
            node.params.remove("path");
        }
    }
    for input in &graph.inputs.clone() {
        if shared.iter().any(|(n, _)| *n == input.name)
            && let Some(node) = graph.node_mut(&input.node)
        {
            node.params.remove("path");
        }
    }
    let mut hasher = blake3::Hasher::new();
    hasher.update(env!("CARGO_PKG_VERSION").as_bytes());
    hasher.update(graph.to_ron().unwrap_or_default().as_bytes());
    let kinds: BTreeSet<&str> = graph.nodes.iter().map(|n| n.kind.as_str()).collect();
    for kind in kinds {
        let revision = library.kind(kind).map_or(0, |k| k.revision);
        hasher.update(kind.as_bytes());
        hasher.update(&revision.to_le_bytes());
    }
    for (name, hash) in shared {
        hasher.update(name.as_bytes());
        hasher.update(hash.as_bytes());
    }
    hasher.finalize()
}

/// The key of one output of one item.
fn output_key(item_key: &blake3::Hash, spec: &OutputSpec, file: &Path) -> String {
    let mut hasher = blake3::Hasher::new();
    hasher.update(item_key.as_bytes());
    hasher.update(spec.port.to_string().as_bytes());
    hasher.update(&[spec.options.bits]);
    hasher.update(format!("{:?}", spec.options.encoding).as_bytes());
    hasher.update(
        file.extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default()
            .as_bytes(),
    );
    hasher.finalize().to_hex().to_string()
}
