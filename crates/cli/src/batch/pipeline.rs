//! The run: three threads joined by bounded queues, so that decoding the next item and
//! writing the last one overlap the GPU work while memory stays flat (at most two items
//! wait at each queue).
//!
//! - The reader reads each item's inputs, hashes them for the journal, skips the item if
//!   its outputs are up to date, and decodes it.
//! - This thread hands the images to the one engine, sets `frame` and `time`, evaluates
//!   and reads the outputs back.
//! - The writer encodes and writes them (each file atomically), then records them in the
//!   journal.
//!
//! Items are processed in order, one at a time on the GPU, which a temporal graph needs.
//! A failing item is reported and the others go on (`--fail-fast` stops). The first Ctrl-C
//! stops taking new items: the one on the GPU is finished and written whole.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::time::Instant;

use warpgraph_files::FileRole;
use warpgraph_files::cleanup;
use warpgraph_graph::{PortRef, PortType};
use warpgraph_runtime::engine::InputDecoder;
use warpgraph_runtime::image_io::{self, Encoding};
use warpgraph_runtime::{Engine, EngineError, ImageData, Request};

use super::items::Collection;
use super::journal::{self, Journal};
use super::progress::{Mode, Progress, Times};
use super::video::{VideoReader, VideoWriter};
use super::{BatchArgs, OutputTarget, Plan, Work, image_folders, output_key};
use crate::CommonArgs;
use crate::error::CliError;
use crate::say::say_err;
use crate::watchdog;

/// How many items may wait between two threads.
const QUEUE: usize = 2;

/// From the reader to the GPU.
enum Read {
    Ready {
        at: usize,
        images: Vec<Arc<ImageData>>,
        keys: Vec<Option<String>>,
        started: Instant,
        decode_ms: f64,
        /// Evaluated for the history of the frames after it only: up to date, not written.
        warm_up: bool,
    },
    Skip(usize),
    Failed(usize, String),
}

/// From the GPU to the writer.
struct Evaluated {
    at: usize,
    images: Vec<(ImageData, PortType)>,
    keys: Vec<Option<String>>,
    started: Instant,
    decode_ms: f64,
    evaluate_ms: f64,
}

struct Shared<'a> {
    plan: &'a Plan,
    args: &'a BatchArgs,
    progress: Arc<Progress>,
    /// Set when the batch must stop taking items: `--fail-fast`, or a failure of the GPU
    /// itself.
    stop: AtomicBool,
    /// Whether any item failed (a video output is then not put in place).
    any_failed: AtomicBool,
    /// The item on the GPU (`usize::MAX`: none), for the time-out watchdog to report.
    in_hand: AtomicUsize,
}

impl Shared<'_> {
    fn stopping(&self) -> bool {
        self.stop.load(Ordering::SeqCst) || cleanup::stop_requested()
    }

    fn fail(&self, at: usize, reason: &str) {
        let item = &self.plan.work[at].item;
        self.any_failed.store(true, Ordering::SeqCst);
        self.progress.failed(item.index(), &item.label, reason);
        if self.args.fail_fast {
            self.stop.store(true, Ordering::SeqCst);
        }
    }
}

pub fn run(
    mut engine: Engine,
    plan: Plan,
    args: &BatchArgs,
    common: &CommonArgs,
    graph_key: blake3::Hash,
) -> Result<(), CliError> {
    let has_video_output = plan
        .outputs
        .iter()
        .any(|o| matches!(o.target, OutputTarget::Video(_)));
    // A video is written whole every time: its frames cannot be skipped.
    let resumable = !has_video_output && !args.force;
    let journal = if resumable {
        Journal::load(image_folders(&plan.work).iter().map(PathBuf::as_path))
            .map_err(CliError::usage)?
    } else {
        Journal::default()
    };
    let decoders: Vec<InputDecoder> = plan
        .inputs
        .iter()
        .map(|i| engine.input_decoder(&i.node))
        .collect::<Result<_, _>>()?;
    let ports: Vec<PortRef> = plan.outputs.iter().map(|o| o.port.clone()).collect();
    let mut request = Request {
        ports: Vec::new(),
        read: Vec::new(),
        sinks: false,
        progress: None,
        proxy: false,
    };
    for port in &ports {
        if !request.read.contains(port) {
            request.read.push(port.clone());
        }
    }
    let types: Vec<PortType> = ports
        .iter()
        .map(|p| engine.port_type(p).expect("validated port"))
        .collect();
    let frame_params = FrameParams::check(&mut engine, &plan)?;
    // Frames that are up to date but re-run for a later frame's history compute the outputs
    // and read nothing back.
    let warm_request = Request {
        ports: ports.clone(),
        read: Vec::new(),
        sinks: false,
        progress: None,
        proxy: false,
    };
    let temporal = engine.carries_history() && frame_params.numbered(&plan);

    let shared = Shared {
        plan: &plan,
        args,
        progress: Arc::new(Progress::new(
            Mode::choose(args.json, common.quiet),
            plan.work.len(),
        )),
        stop: AtomicBool::new(false),
        any_failed: AtomicBool::new(false),
        in_hand: AtomicUsize::new(usize::MAX),
    };
    // A second Ctrl-C ends the process at once: the report still gets its summary.
    let progress = Arc::clone(&shared.progress);
    cleanup::last_words_on_signal(Some(Box::new(move |_| {
        progress.finish(true);
    })));
    cleanup::stop_gracefully(|_| {
        say_err!(
            "\nstopping after the item in hand (Ctrl-C again stops at once, writing nothing more)"
        );
    });
    let (read_tx, read_rx) = sync_channel::<Read>(QUEUE);
    let (done_tx, done_rx) = sync_channel::<Evaluated>(QUEUE);
    let mut fatal: Option<CliError> = None;
    // A GPU stuck past --timeout where the engine cannot return: the item in hand fails,
    // the summary is given, and the process ends.
    let on_timeout = |timeout: &EngineError| {
        let at = shared.in_hand.load(Ordering::SeqCst);
        if at != usize::MAX {
            shared.fail(at, &timeout.to_string());
        }
        shared.progress.finish(false);
    };
    let watch = engine.gpu_watch();
    let video_result = watchdog::guard(&watch, on_timeout, || {
        std::thread::scope(|scope| {
            let reader = scope.spawn(|| {
                read_all(
                    &shared, &decoders, &journal, graph_key, resumable, temporal, read_tx,
                )
            });
            let writer = scope.spawn(|| write_all(&shared, done_rx));
            for message in read_rx {
                // Stopping: what the reader has queued is dropped, failures included.
                if shared.stopping() {
                    break;
                }
                let (at, images, keys, started, decode_ms) = match message {
                    Read::Skip(at) => {
                        let item = &plan.work[at].item;
                        shared.progress.skipped(item.index(), &item.label);
                        continue;
                    }
                    Read::Failed(at, reason) => {
                        shared.fail(at, &reason);
                        continue;
                    }
                    Read::Ready {
                        at,
                        images,
                        keys,
                        started,
                        decode_ms,
                        warm_up,
                    } => {
                        if warm_up {
                            warm_up_item(
                                &mut engine,
                                &shared,
                                &frame_params,
                                &warm_request,
                                at,
                                images,
                            );
                            continue;
                        }
                        (at, images, keys, started, decode_ms)
                    }
                };
                let work = &plan.work[at];
                // Started when it reaches the GPU: the reader decodes items ahead.
                shared.progress.start(work.item.index(), &work.item.label);
                for (input, image) in plan.inputs.iter().zip(images) {
                    engine.provide_image(&input.node, Some(image));
                }
                shared.in_hand.store(at, Ordering::SeqCst);
                let evaluated = frame_params
                    .apply(&mut engine, &plan, work)
                    .and_then(|()| engine.evaluate(&request));
                shared.in_hand.store(usize::MAX, Ordering::SeqCst);
                let mut report = match evaluated {
                    Ok(report) => report,
                    Err(e @ (EngineError::GpuTimeout { .. } | EngineError::Gpu(_))) => {
                        // The device itself failed: later items would fail alike.
                        shared.fail(at, &e.to_string());
                        shared.stop.store(true, Ordering::SeqCst);
                        fatal = Some(CliError::from(e));
                        break;
                    }
                    Err(e) => {
                        shared.fail(at, &e.to_string());
                        continue;
                    }
                };
                // Each read-back moves to the writer; only a port written twice is copied.
                let images = ports
                    .iter()
                    .zip(&types)
                    .enumerate()
                    .map(|(i, (port, ty))| {
                        let image = if ports[i + 1..].contains(port) {
                            report.images.get(port).cloned()
                        } else {
                            report.images.remove(port)
                        };
                        (image.expect("read back"), *ty)
                    })
                    .collect();
                let evaluated = Evaluated {
                    at,
                    images,
                    keys,
                    started,
                    decode_ms,
                    evaluate_ms: report.total_ms,
                };
                if done_tx.send(evaluated).is_err() {
                    break;
                }
            }
            drop(done_tx);
            let _ = reader.join();
            writer
                .join()
                .unwrap_or_else(|_| Err("the writer thread failed".to_string()))
        })
    });
    let interrupted = cleanup::stop_requested();
    let summary = shared.progress.finish(interrupted);
    cleanup::last_words_on_signal(None);
    if let Err(e) = video_result {
        return Err(CliError::failure(e));
    }
    if let Some(fatal) = fatal {
        return Err(fatal);
    }
    if interrupted {
        return Err(CliError {
            code: cleanup::stop_exit_code().unwrap_or(130),
            message: "interrupted: every finished item is written whole; run the same command again to go on".into(),
            details: Vec::new(),
        });
    }
    if !summary.failed.is_empty() {
        return Err(CliError::failure(format!(
            "{} of {} items failed{}",
            summary.failed.len(),
            plan.work.len(),
            if shared.stop.load(Ordering::SeqCst) {
                " (--fail-fast: stopped at the first)"
            } else {
                ""
            }
        )));
    }
    Ok(())
}

/// The engine's frame, and the graph's `frame` and `time` parameters where it exposes
/// them: set for every item from its frame number, and the time in seconds since the first
/// frame.
struct FrameParams {
    frame: bool,
    time: bool,
}

impl FrameParams {
    fn check(engine: &mut Engine, plan: &Plan) -> Result<FrameParams, CliError> {
        let params = FrameParams {
            frame: engine.graph().exposed("frame").is_some(),
            time: engine.graph().exposed("time").is_some(),
        };
        if let Some(first) = plan.work.first() {
            params.apply(engine, plan, first).map_err(|e| {
                CliError::usage(format!(
                    "the graph's `frame` or `time` parameter cannot take a frame's value: {e}"
                ))
            })?;
        }
        Ok(params)
    }

    /// Whether the items are frames that follow one another (a numbered sequence or a
    /// video), whose previous-frame nodes carry values from one to the next (starting over
    /// after a gap or a failed item). Photographs of a folder do not.
    fn numbered(&self, plan: &Plan) -> bool {
        matches!(
            plan.collection,
            Collection::Video { .. } | Collection::Files { numbered: true, .. }
        )
    }

    fn apply(&self, engine: &mut Engine, plan: &Plan, work: &Work) -> Result<(), EngineError> {
        let frame = work.item.fields.frame;
        engine.set_frame(self.numbered(plan).then_some(frame))?;
        if self.frame {
            engine.set_param_text("frame", &frame.to_string())?;
        }
        if self.time {
            let rate = super::video::parse_rate(&plan.rate).unwrap_or(24.0);
            let seconds = (frame - plan.first_frame) as f64 / rate;
            engine.set_param_text("time", &format!("{seconds}"))?;
        }
        Ok(())
    }
}

/// Evaluates an up-to-date frame for the history of a later one, writing nothing; it was
/// reported up to date. If it fails, the later frames start over, as after any failure.
fn warm_up_item(
    engine: &mut Engine,
    shared: &Shared,
    frame_params: &FrameParams,
    request: &Request,
    at: usize,
    images: Vec<Arc<ImageData>>,
) {
    let plan = shared.plan;
    let work = &plan.work[at];
    for (input, image) in plan.inputs.iter().zip(images) {
        engine.provide_image(&input.node, Some(image));
    }
    let evaluated = frame_params
        .apply(engine, plan, work)
        .and_then(|()| engine.evaluate(request));
    if let Err(e) = evaluated {
        shared.progress.note(&format!(
            "{}: re-run for the history of the frames after it: {e}",
            work.item.label
        ));
    }
    shared.progress.skipped(work.item.index(), &work.item.label);
}

/// What the reader does with an item.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Fate {
    /// Up to date: neither read nor evaluated.
    Skip,
    /// Up to date, but a later frame of its run is not: evaluated, not written, so that
    /// the later frame gets the history a full run gives it.
    WarmUp,
    /// Read, evaluated and written.
    Do,
}

/// The frames of a video input, read in order (nothing for a batch of files).
struct Frames {
    video: Option<(VideoReader, i64)>,
}

impl Frames {
    fn open(plan: &Plan) -> Result<Frames, String> {
        let video = match &plan.collection {
            Collection::Video { path, info } => Some((VideoReader::open(path, info)?, 0)),
            Collection::Files { .. } => None,
        };
        Ok(Frames { video })
    }

    fn size(&self) -> Option<(u32, u32)> {
        self.video
            .as_ref()
            .map(|(r, _)| (r.info.width, r.info.height))
    }

    /// The video frame of `work`, frames before it passed over; `None` for files. An error
    /// ends the reading: the video cannot be read further.
    fn bytes_for(&mut self, work: &Work) -> Result<Option<Vec<u8>>, String> {
        let Some((reader, position)) = &mut self.video else {
            return Ok(None);
        };
        loop {
            match reader.next_frame()? {
                Some(bytes) => {
                    *position += 1;
                    if *position == work.item.fields.frame {
                        return Ok(Some(bytes));
                    }
                }
                None => {
                    return Err(format!(
                        "the video ended before frame {}",
                        work.item.fields.frame
                    ));
                }
            }
        }
    }
}

/// An item's inputs, read and hashed.
struct ItemContent<'a> {
    /// The graph, the inputs' names and content, and for a temporal graph the key of the
    /// frame before it in its run: what the item's outputs are made from.
    key: blake3::Hash,
    contents: Vec<(Option<&'a Path>, Vec<u8>)>,
}

fn read_content<'a>(
    plan: &Plan,
    work: &'a Work,
    frame_bytes: Option<Vec<u8>>,
    graph_key: blake3::Hash,
    history: Option<blake3::Hash>,
) -> Result<ItemContent<'a>, String> {
    let mut hasher = blake3::Hasher::new();
    hasher.update(graph_key.as_bytes());
    if let Some(before) = history {
        hasher.update(b"after");
        hasher.update(before.as_bytes());
    }
    let mut contents = Vec::new();
    let mut frame_bytes = frame_bytes;
    for (input, file) in plan.inputs.iter().zip(&work.inputs) {
        let bytes = match file {
            Some(path) => warpgraph_files::read_bytes(path, FileRole::Image)
                .map_err(|e| format!("input `{}`: {e}", input.name))?,
            None => frame_bytes.take().unwrap_or_default(),
        };
        hasher.update(input.name.as_bytes());
        hasher.update(blake3::hash(&bytes).as_bytes());
        contents.push((file.as_deref(), bytes));
    }
    Ok(ItemContent {
        key: hasher.finalize(),
        contents,
    })
}

/// The journal key of each of the item's outputs (`None` for a video output).
fn output_keys(plan: &Plan, work: &Work, item_key: &blake3::Hash) -> Vec<Option<String>> {
    plan.outputs
        .iter()
        .zip(&work.outputs)
        .map(|(spec, file)| file.as_ref().map(|f| output_key(item_key, spec, f)))
        .collect()
}

fn up_to_date(journal: &Journal, work: &Work, keys: &[Option<String>]) -> bool {
    work.outputs
        .iter()
        .zip(keys)
        .all(|(file, key)| matches!((file, key), (Some(f), Some(k)) if journal.is_done(f, k)))
}

fn decode(
    plan: &Plan,
    decoders: &[InputDecoder],
    contents: Vec<(Option<&Path>, Vec<u8>)>,
    frame_size: Option<(u32, u32)>,
) -> Result<Vec<Arc<ImageData>>, String> {
    let mut images = Vec::new();
    for ((input, decoder), (file, bytes)) in plan.inputs.iter().zip(decoders).zip(contents) {
        let image = match (file, frame_size) {
            (Some(path), _) => decoder.decode(path, &bytes).map_err(|e| e.to_string())?,
            (None, Some((width, height))) => {
                let values = bytes
                    .chunks_exact(2)
                    .map(|b| u16::from_le_bytes([b[0], b[1]]))
                    .collect();
                decoder
                    .from_rgb16(width, height, values)
                    .map_err(|e| format!("input `{}`: {e}", input.name))?
            }
            (None, None) => return Err(format!("input `{}`: no file", input.name)),
        };
        images.push(Arc::new(image));
    }
    Ok(images)
}

/// Where the runs of a temporal batch begin: its first item and the first after a missing
/// frame. A previous-frame node starts over there, so what an item's outputs are made from
/// goes back to the start of its run, and no further.
fn starts_a_run(plan: &Plan, at: usize) -> bool {
    at == 0 || plan.work[at].item.fields.frame != plan.work[at - 1].item.fields.frame + 1
}

/// For a temporal graph, each item's fate and keys, decided before any work from every
/// item's content (a video is decoded for it once more). Within a run, every item from the
/// first that is not up to date on is done, and the up-to-date ones before it are warmed
/// up: a changed frame changes the history of every later one. A failed read is reported
/// by the reader; the run starts over after it, as the engine's history does.
fn temporal_fates(
    shared: &Shared,
    journal: &Journal,
    graph_key: blake3::Hash,
) -> Result<Vec<(Fate, Option<blake3::Hash>)>, String> {
    let plan = shared.plan;
    let mut frames = Frames::open(plan)?;
    let mut fates: Vec<(Fate, Option<blake3::Hash>)> = Vec::with_capacity(plan.work.len());
    let mut history: Option<blake3::Hash> = None;
    let mut run_start = 0;
    let mut redoing = false;
    for (at, work) in plan.work.iter().enumerate() {
        if shared.stopping() {
            break;
        }
        if starts_a_run(plan, at) {
            history = None;
            run_start = at;
            redoing = false;
        }
        let bytes = frames.bytes_for(work)?;
        let Ok(content) = read_content(plan, work, bytes, graph_key, history) else {
            // The reader reads it again and reports why; the run starts over after it.
            fates.push((Fate::Do, None));
            history = None;
            run_start = at + 1;
            redoing = false;
            continue;
        };
        history = Some(content.key);
        let keys = output_keys(plan, work, &content.key);
        if !redoing && !up_to_date(journal, work, &keys) {
            redoing = true;
            for fate in &mut fates[run_start..at] {
                fate.0 = Fate::WarmUp;
            }
        }
        fates.push((
            if redoing { Fate::Do } else { Fate::Skip },
            Some(content.key),
        ));
    }
    Ok(fates)
}

/// The reader thread: every item of the plan in order, until the batch stops.
fn read_all(
    shared: &Shared,
    decoders: &[InputDecoder],
    journal: &Journal,
    graph_key: blake3::Hash,
    resumable: bool,
    temporal: bool,
    tx: SyncSender<Read>,
) {
    let plan = shared.plan;
    let fail_first = |e: String| {
        if !plan.work.is_empty() {
            let _ = tx.send(Read::Failed(0, e));
        }
    };
    // A temporal batch decides up front which items it redoes; another as it goes.
    let fates = if temporal && resumable {
        match temporal_fates(shared, journal, graph_key) {
            Ok(fates) => Some(fates),
            Err(e) => return fail_first(e),
        }
    } else {
        None
    };
    let mut frames = match Frames::open(plan) {
        Ok(frames) => frames,
        Err(e) => return fail_first(e),
    };
    let mut history: Option<blake3::Hash> = None;
    for (at, work) in plan.work.iter().enumerate() {
        if shared.stopping() {
            return;
        }
        let started = Instant::now();
        let bytes = match frames.bytes_for(work) {
            Ok(bytes) => bytes,
            Err(e) => {
                let _ = tx.send(Read::Failed(at, e));
                return;
            }
        };
        let planned = fates.as_ref().and_then(|f| f.get(at)).copied();
        if planned.is_some_and(|(fate, _)| fate == Fate::Skip) {
            if tx.send(Read::Skip(at)).is_err() {
                return;
            }
            continue;
        }
        if temporal && starts_a_run(plan, at) {
            history = None;
        }
        let read = read_content(plan, work, bytes, graph_key, history.filter(|_| temporal));
        let message = match read {
            Err(reason) => {
                history = None;
                Read::Failed(at, reason)
            }
            Ok(content) => {
                // The key decided up front, if any: the content hashed then is what the
                // journal must record, and what the later frames' keys were made from.
                let key = planned.and_then(|(_, key)| key).unwrap_or(content.key);
                history = Some(key);
                let keys = output_keys(plan, work, &key);
                let fate = match planned {
                    Some((fate, _)) => fate,
                    None if resumable && up_to_date(journal, work, &keys) => Fate::Skip,
                    None => Fate::Do,
                };
                if fate == Fate::Skip {
                    Read::Skip(at)
                } else {
                    match decode(plan, decoders, content.contents, frames.size()) {
                        Ok(images) => Read::Ready {
                            at,
                            images,
                            keys,
                            started,
                            decode_ms: started.elapsed().as_secs_f64() * 1e3,
                            warm_up: fate == Fate::WarmUp,
                        },
                        Err(reason) => Read::Failed(at, reason),
                    }
                }
            }
        };
        if tx.send(message).is_err() {
            return;
        }
    }
}

/// The writer thread: every evaluated item's files, then its journal lines. Returns the
/// fate of the video outputs, which are put in place only when every item reached them.
fn write_all(shared: &Shared, rx: Receiver<Evaluated>) -> Result<(), String> {
    let plan = shared.plan;
    let mut videos: Vec<Option<VideoWriter>> = plan.outputs.iter().map(|_| None).collect();
    let mut video_error: Option<String> = None;
    for evaluated in rx {
        let work = &plan.work[evaluated.at];
        let written_at = Instant::now();
        let mut written = Vec::new();
        let result = (|| -> Result<(), String> {
            for (o, (spec, file)) in plan.outputs.iter().zip(&work.outputs).enumerate() {
                let (image, ty) = &evaluated.images[o];
                match (file, &spec.target) {
                    // Folders were made (and probed) before any work.
                    (Some(path), _) => {
                        if let Some(why) = image_io::non_finite_warning(image) {
                            shared.progress.warn(&format!(
                                "warning: {}: {}: {why}",
                                work.item.label, spec.origin
                            ));
                        }
                        image_io::save_image(path, image, *ty, spec.options)
                            .map_err(|e| format!("{}: {e}", spec.origin))?;
                        written.push(path.display().to_string());
                    }
                    (None, OutputTarget::Video(target)) => {
                        if video_error.is_some() {
                            continue;
                        }
                        if videos[o].is_none() {
                            videos[o] = Some(
                                VideoWriter::create(target, image.width, image.height, &plan.rate)
                                    .map_err(|e| format!("{}: {e}", spec.origin))?,
                            );
                            if image.width % 2 == 1 || image.height % 2 == 1 {
                                shared.progress.note(&format!(
                                    "note: {}: {}x{} frames are padded to {}x{} (H.264 in 4:2:0 needs even sizes)",
                                    target.display(),
                                    image.width,
                                    image.height,
                                    image.width.next_multiple_of(2),
                                    image.height.next_multiple_of(2)
                                ));
                            }
                        }
                        let rgb = image_io::display_rgb8(image, *ty, Encoding::Srgb);
                        let writer = videos[o].as_mut().expect("created above");
                        if let Err(e) = writer.push(&rgb, image.width, image.height) {
                            video_error = Some(e.clone());
                            return Err(e);
                        }
                    }
                    (None, OutputTarget::Images(_)) => {}
                }
            }
            for (file, key) in work.outputs.iter().zip(&evaluated.keys) {
                if let (Some(file), Some(key)) = (file, key) {
                    journal::record(file, key, &work.item.label)?;
                }
            }
            Ok(())
        })();
        match result {
            Ok(()) => {
                let times = Times {
                    decode_ms: evaluated.decode_ms,
                    evaluate_ms: evaluated.evaluate_ms,
                    write_ms: written_at.elapsed().as_secs_f64() * 1e3,
                    latency_ms: evaluated.started.elapsed().as_secs_f64() * 1e3,
                };
                shared
                    .progress
                    .done(work.item.index(), &work.item.label, &written, times);
            }
            Err(reason) => shared.fail(evaluated.at, &reason),
        }
    }
    // Videos: whole or not at all.
    if let Some(e) = video_error {
        return Err(e);
    }
    let incomplete = shared.stopping() || shared.any_failed.load(Ordering::SeqCst);
    for (spec, writer) in plan.outputs.iter().zip(videos) {
        let (Some(writer), OutputTarget::Video(target)) = (writer, &spec.target) else {
            continue;
        };
        if incomplete {
            drop(writer);
            shared.progress.note(&format!(
                "{}: {} was not written, since not every frame reached it",
                spec.origin,
                target.display()
            ));
            continue;
        }
        writer
            .finish()
            .map_err(|e| format!("{}: {e}", spec.origin))?;
    }
    Ok(())
}
