//! The engine on a thread of its own, so that the window keeps drawing while it evaluates.
//!
//! The UI hands over [`Job`]s (the whole state to evaluate: graph, painted maps, what to show)
//! and read requests; only the newest job counts: one waiting is replaced by a newer one,
//! and one running is cancelled at its next node boundary ([`Progress`]). After each
//! evaluation the thread converts the shown port into the preview texture itself, before it
//! can start the next one (which may overwrite the engine's textures in place), then sends an
//! [`Outcome`] and wakes the UI.

use std::collections::{BTreeMap, VecDeque};
use std::path::PathBuf;
use std::sync::mpsc;
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;

use warpgraph_graph::{Graph, PortRef};
use warpgraph_runtime::engine::{MemoryStats, Progress};
use warpgraph_runtime::image_io::ImageData;
use warpgraph_runtime::{Engine, EngineError, GpuContext, NodeLibrary, NodeRun, Request};

use crate::display::Display;

/// What to show in the preview once a job is evaluated.
#[derive(Clone, Debug, PartialEq)]
pub struct Show {
    /// A colour port: the previewed port itself or the view node picturing it.
    pub shown: PortRef,
    /// The graph's input image, left of `split`, for before/after.
    pub before: Option<PortRef>,
    pub split: f32,
    /// A mask laid over the picture (the map being painted).
    pub overlay: Option<PortRef>,
    pub inspect: crate::display::Inspect,
}

/// When a job first shows a reduced-resolution evaluation (a proxy), then the full one: for
/// inputs larger than `above_pixels`, at the largest power of 1/2 that brings them to
/// `target_pixels` or fewer (`warpgraph_graph::proxy`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ProxyPolicy {
    pub above_pixels: u64,
    pub target_pixels: u64,
}

impl Default for ProxyPolicy {
    /// Above a megapixel, a proxy of at most a quarter of one: on a software renderer it
    /// takes a tenth of the full evaluation or less.
    fn default() -> Self {
        ProxyPolicy {
            above_pixels: 1 << 20,
            target_pixels: 1 << 18,
        }
    }
}

/// How wide a node thumbnail is, at most, in pixels.
pub const THUMBNAIL_WIDTH: u32 = 160;

/// Node thumbnails by node (flattened id): each a small picture of a colour port, converted
/// on the GPU after every evaluation. Shared with the UI, which draws them in the nodes.
pub type Thumbnails = Arc<Mutex<BTreeMap<String, Display>>>;

/// Everything one evaluation needs; the thread keeps its engine equal to the last job's.
pub struct Job {
    pub graph: Graph,
    pub base_dir: PathBuf,
    pub library: Arc<NodeLibrary>,
    /// Painted maps handed to image-input nodes; `None` gives a node its file back.
    pub maps: Vec<(String, Option<Arc<ImageData>>)>,
    /// Read input files again (one was rebound or changed on disk).
    pub reload_inputs: bool,
    /// Ports to bring up to date.
    pub ports: Vec<PortRef>,
    /// Node thumbnails wanted: (node, the colour port that pictures its first output).
    pub thumbnails: Vec<(String, PortRef)>,
    pub show: Option<Show>,
    /// Show a proxy first on large inputs; `None`: never.
    pub proxy: Option<ProxyPolicy>,
}

/// Why a port's values are read back.
#[derive(Clone, Debug, PartialEq)]
pub enum ReadPurpose {
    /// The values under the cursor.
    Probe,
    /// Written to a file (the path) as the port type says.
    Export(PathBuf),
    /// The map a first brush stroke on this image-input node starts from.
    PaintBase(String),
}

/// What the thread reports.
pub enum Outcome {
    /// The preview now shows the job's proxy, at `factor` of the resolution; the full
    /// evaluation follows (as `Evaluated` or `Failed`).
    Proxy {
        job: u64,
        factor: f64,
        wall_ms: f64,
    },
    Evaluated {
        job: u64,
        ran: Vec<NodeRun>,
        wall_ms: f64,
        /// The texture the preview was made from (its id in the engine's pool).
        shown_texture: Option<u64>,
        /// Width and height of each requested port.
        sizes: BTreeMap<PortRef, (u32, u32)>,
        /// GPU memory the engine holds after it.
        memory: MemoryStats,
    },
    Failed {
        job: u64,
        error: EngineError,
    },
    Read {
        port: PortRef,
        purpose: ReadPurpose,
        result: Result<ImageData, String>,
    },
}

/// How far the running evaluation is.
#[derive(Clone, Debug, PartialEq)]
pub struct Running {
    pub job: u64,
    pub done: usize,
    pub total: usize,
    pub current: String,
}

#[derive(Default)]
struct Queue {
    job: Option<(u64, Job)>,
    reads: VecDeque<(PortRef, ReadPurpose)>,
    /// The job or read running, its progress, and whether it is a read (which a newer job
    /// does not cancel: an export or a probe must not be lost to a slider move).
    running: Option<(u64, Arc<Progress>, bool)>,
    shutdown: bool,
}

struct Shared {
    queue: Mutex<Queue>,
    wake: Condvar,
}

/// The UI's handle on the evaluation thread.
pub struct Evaluator {
    shared: Arc<Shared>,
    outcomes: mpsc::Receiver<Outcome>,
    thread: Option<JoinHandle<()>>,
    thumbnails: Thumbnails,
    last_job: u64,
    /// The newest job an outcome arrived for.
    last_answered: u64,
    reads_pending: usize,
}

impl Evaluator {
    /// Starts the thread with an engine on `gpu`. `display` (shared with the UI, which draws
    /// its texture) is updated by the thread after each evaluation; `wake` is called when an
    /// outcome is ready.
    pub fn start(
        gpu: Arc<GpuContext>,
        library: Arc<NodeLibrary>,
        display: Option<(Arc<Mutex<Display>>, egui_wgpu::RenderState)>,
        wake: impl Fn() + Send + 'static,
    ) -> Evaluator {
        let shared = Arc::new(Shared {
            queue: Mutex::new(Queue::default()),
            wake: Condvar::new(),
        });
        let (send, outcomes) = mpsc::channel();
        let thread_shared = shared.clone();
        let thumbnails: Thumbnails = Arc::default();
        let thread_thumbnails = thumbnails.clone();
        let thread = std::thread::Builder::new()
            .name("warpgraph evaluation".into())
            .spawn(move || {
                let worker = Worker {
                    engine: Engine::new(gpu, library),
                    display,
                    thumbnails: thread_thumbnails,
                    shared: thread_shared,
                    send,
                    wake: Box::new(wake),
                    applied: 0,
                    last_sizes: BTreeMap::new(),
                    last_inputs: None,
                };
                worker.run();
            })
            .expect("the evaluation thread starts");
        Evaluator {
            shared,
            outcomes,
            thread: Some(thread),
            thumbnails,
            last_job: 0,
            last_answered: 0,
            reads_pending: 0,
        }
    }

    /// The node thumbnails, as the last evaluation left them.
    pub fn thumbnails(&self) -> &Thumbnails {
        &self.thumbnails
    }

    /// Hands over a job; a waiting one is dropped and a running one cancelled. Returns its
    /// number.
    pub fn submit(&mut self, job: Job) -> u64 {
        self.last_job += 1;
        let mut queue = self.lock();
        queue.job = Some((self.last_job, job));
        if let Some((_, progress, false)) = &queue.running {
            progress.cancel();
        }
        drop(queue);
        self.shared.wake.notify_all();
        self.last_job
    }

    /// Asks for a port's values, read after any job waiting.
    pub fn read(&mut self, port: PortRef, purpose: ReadPurpose) {
        self.reads_pending += 1;
        self.lock().reads.push_back((port, purpose));
        self.shared.wake.notify_all();
    }

    /// Stops what runs and drops what waits (Esc).
    pub fn cancel(&mut self) {
        let dropped = {
            let mut queue = self.lock();
            if let Some((_, progress, _)) = &queue.running {
                progress.cancel();
            }
            queue.job.take().is_some()
        };
        if dropped {
            // Nothing will answer it: the UI is no longer waiting for it.
            self.last_answered = self.last_job;
        }
    }

    /// The outcomes that arrived since the last call, in order.
    pub fn outcomes(&mut self) -> Vec<Outcome> {
        let outcomes: Vec<Outcome> = self.outcomes.try_iter().collect();
        for outcome in &outcomes {
            match outcome {
                Outcome::Evaluated { job, .. } | Outcome::Failed { job, .. } => {
                    self.last_answered = self.last_answered.max(*job);
                }
                Outcome::Read { .. } => self.reads_pending = self.reads_pending.saturating_sub(1),
                Outcome::Proxy { .. } => {}
            }
        }
        outcomes
    }

    /// The running evaluation, if any.
    pub fn running(&self) -> Option<Running> {
        let queue = self.lock();
        let (job, progress, _) = queue.running.as_ref()?;
        let (done, total, current) = progress.snapshot();
        Some(Running {
            job: *job,
            done,
            total,
            current,
        })
    }

    /// Whether the newest job or a read is still unanswered.
    pub fn is_busy(&self) -> bool {
        self.last_answered < self.last_job || self.reads_pending > 0
    }

    /// The number of the newest job handed over.
    pub fn last_job(&self) -> u64 {
        self.last_job
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Queue> {
        self.shared
            .queue
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
    }
}

impl Drop for Evaluator {
    fn drop(&mut self) {
        {
            let mut queue = self.lock();
            queue.shutdown = true;
            queue.job = None;
            if let Some((_, progress, _)) = &queue.running {
                progress.cancel();
            }
        }
        self.shared.wake.notify_all();
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

enum Work {
    Evaluate(u64, Box<Job>, Arc<Progress>),
    Read(PortRef, ReadPurpose, Arc<Progress>),
}

struct Worker {
    engine: Engine,
    display: Option<(Arc<Mutex<Display>>, egui_wgpu::RenderState)>,
    thumbnails: Thumbnails,
    shared: Arc<Shared>,
    send: mpsc::Sender<Outcome>,
    wake: Box<dyn Fn() + Send>,
    /// The last job applied to the engine.
    applied: u64,
    /// The sizes the last evaluation gave its ports.
    last_sizes: BTreeMap<PortRef, (u32, u32)>,
    /// What the last full evaluation that finished was given: its graph and painted maps
    /// (by address). A job with the same needs no proxy: only what is shown changed.
    last_inputs: Option<JobInputs>,
}

/// What the editor is told when a piece of work panicked: the job failed, or the read did
/// (`failed`), with the panic's message.
fn panic_outcome(
    failed: Result<(PortRef, ReadPurpose), u64>,
    panic: &(dyn std::any::Any + Send),
) -> Outcome {
    let why = panic
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic".to_string());
    tracing::error!("the evaluation panicked: {why}");
    match failed {
        Err(job) => Outcome::Failed {
            job,
            error: EngineError::Internal(why),
        },
        Ok((port, purpose)) => Outcome::Read {
            port,
            purpose,
            result: Err(format!("internal error (please report it): {why}")),
        },
    }
}

/// A job's graph and its painted maps (node, map address).
type JobInputs = (Graph, Vec<(String, Option<usize>)>);

/// The painted maps of a job, by node and address, to tell whether they changed.
fn map_identities(maps: &[(String, Option<Arc<ImageData>>)]) -> Vec<(String, Option<usize>)> {
    maps.iter()
        .map(|(node, map)| (node.clone(), map.as_ref().map(|m| Arc::as_ptr(m) as usize)))
        .collect()
}

impl Worker {
    fn run(mut self) {
        while let Some(work) = self.next() {
            let outcome = self.guarded(work);
            self.shared
                .queue
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .running = None;
            if self.send.send(outcome).is_err() {
                return;
            }
            (self.wake)();
        }
    }

    /// Does one piece of work. A panic (a bug) fails that piece only: the engine drops its
    /// outputs, the editor is told, and the next job starts afresh; otherwise the editor
    /// would wait for ever for an outcome, its spinner turning.
    fn guarded(&mut self, work: Work) -> Outcome {
        let failed = match &work {
            Work::Evaluate(job, ..) => Err(*job),
            Work::Read(port, purpose, _) => Ok((port.clone(), purpose.clone())),
        };
        let done = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| match work {
            Work::Evaluate(job, content, progress) => self.evaluate(job, *content, progress),
            Work::Read(port, purpose, progress) => self.read(port, purpose, progress),
        }));
        done.unwrap_or_else(|panic| {
            self.engine.invalidate_all();
            self.last_inputs = None;
            panic_outcome(failed, panic.as_ref())
        })
    }

    /// Waits for work: the newest job first, then reads.
    fn next(&mut self) -> Option<Work> {
        let mut queue = self.shared.queue.lock().unwrap_or_else(|p| p.into_inner());
        loop {
            if queue.shutdown {
                return None;
            }
            let progress = Arc::new(Progress::new());
            if let Some((job, content)) = queue.job.take() {
                queue.running = Some((job, progress.clone(), false));
                return Some(Work::Evaluate(job, Box::new(content), progress));
            }
            if let Some((port, purpose)) = queue.reads.pop_front() {
                queue.running = Some((self.applied, progress.clone(), true));
                return Some(Work::Read(port, purpose, progress));
            }
            queue = self
                .shared
                .wake
                .wait(queue)
                .unwrap_or_else(|p| p.into_inner());
        }
    }

    fn evaluate(&mut self, job: u64, content: Job, progress: Arc<Progress>) -> Outcome {
        let started = std::time::Instant::now();
        self.applied = job;
        let inputs = (content.graph.clone(), map_identities(&content.maps));
        let inputs_unchanged = !content.reload_inputs && self.last_inputs.as_ref() == Some(&inputs);
        self.last_inputs = None;
        if !Arc::ptr_eq(self.engine.library(), &content.library) {
            self.engine.set_library(content.library);
        }
        self.engine.set_graph(content.graph, &content.base_dir);
        for (node, map) in content.maps {
            self.engine.provide_image(&node, map);
        }
        if content.reload_inputs {
            self.engine.reload_inputs();
        }
        // Same graph, same maps: what is asked for is (nearly) all computed, so the full
        // picture comes at once and a proxy would only flash (the proxy copy stays as it is).
        if !inputs_unchanged
            && let Err(error) = self.proxy_first(
                job,
                content.proxy,
                content.show.as_ref(),
                &progress,
                started,
            )
        {
            return Outcome::Failed { job, error };
        }
        let report = match self.engine.evaluate(&Request {
            ports: content.ports.clone(),
            progress: Some(progress),
            ..Request::default()
        }) {
            Ok(report) => report,
            Err(error) => return Outcome::Failed { job, error },
        };
        let sizes: BTreeMap<PortRef, (u32, u32)> = content
            .ports
            .iter()
            .filter_map(|p| {
                let t = self.engine.texture(p)?;
                Some((p.clone(), (t.desc.width, t.desc.height)))
            })
            .collect();
        // Textures of the old sizes will not be asked for again (a large image replaced by a
        // smaller one): free them now rather than after they idle a while.
        if sizes
            .iter()
            .any(|(p, s)| self.last_sizes.get(p).is_some_and(|old| old != s))
        {
            self.engine.trim_pool();
        }
        self.last_sizes = sizes.clone();
        self.last_inputs = Some(inputs);
        let shown_texture = content.show.as_ref().and_then(|show| self.show(show));
        self.update_thumbnails(&content.thumbnails);
        Outcome::Evaluated {
            job,
            ran: report.ran,
            wall_ms: started.elapsed().as_secs_f64() * 1e3,
            shown_texture,
            sizes,
            memory: self.engine.memory_stats(),
        }
    }

    /// On large inputs, evaluates the shown ports' proxy first and shows it (announced by
    /// `Outcome::Proxy`). Nothing is shown when the proxy ran nothing (what is asked for is
    /// already computed: the full picture follows at once).
    fn proxy_first(
        &mut self,
        job: u64,
        policy: Option<ProxyPolicy>,
        show: Option<&Show>,
        progress: &Arc<Progress>,
        started: std::time::Instant,
    ) -> Result<(), EngineError> {
        let factor = policy.and_then(|policy| {
            let largest = self
                .engine
                .input_sizes()
                .into_iter()
                .map(|(_, (w, h))| w as u64 * h as u64)
                .max()?;
            warpgraph_graph::proxy::factor_for(largest, policy.above_pixels, policy.target_pixels)
        });
        self.engine.set_proxy(factor);
        let (Some(factor), Some(show)) = (factor, show) else {
            return Ok(());
        };
        let ports: Vec<PortRef> = std::iter::once(&show.shown)
            .chain(&show.before)
            .chain(&show.overlay)
            .cloned()
            .collect();
        let report = self.engine.evaluate(&Request {
            ports,
            progress: Some(progress.clone()),
            proxy: true,
            ..Request::default()
        })?;
        if report.ran.is_empty() {
            return Ok(());
        }
        let Some(proxied) = self.engine.proxy_texture(&show.shown) else {
            return Ok(());
        };
        // Drawn at the size of the full picture, so that the view does not jump.
        let size = self.last_sizes.get(&show.shown).copied().unwrap_or((
            ((proxied.desc.width as f64 / factor).round() as u32).max(1),
            ((proxied.desc.height as f64 / factor).round() as u32).max(1),
        ));
        self.present(show, true, Some(size));
        let outcome = Outcome::Proxy {
            job,
            factor,
            wall_ms: started.elapsed().as_secs_f64() * 1e3,
        };
        if self.send.send(outcome).is_ok() {
            (self.wake)();
        }
        Ok(())
    }

    /// Converts each wanted thumbnail's port into its small picture; drops the others.
    fn update_thumbnails(&self, wanted: &[(String, PortRef)]) {
        let Some((display, render_state)) = &self.display else {
            return;
        };
        let mut thumbnails = self.thumbnails.lock().unwrap_or_else(|p| p.into_inner());
        thumbnails.retain(|node, display| {
            let keep = wanted.iter().any(|(n, _)| n == node);
            if !keep {
                display.release(render_state);
            }
            keep
        });
        for (node, port) in wanted {
            let Some(texture) = self.engine.texture(port).cloned() else {
                continue;
            };
            let (w, h) = (texture.desc.width, texture.desc.height);
            let width = w.min(THUMBNAIL_WIDTH);
            let height = ((h as f64 * width as f64 / w as f64).round() as u32).max(1);
            if !thumbnails.contains_key(node) {
                let sibling = display
                    .lock()
                    .unwrap_or_else(|p| p.into_inner())
                    .sibling(&self.engine.gpu().device);
                thumbnails.insert(node.clone(), sibling);
            }
            if let Some(display) = thumbnails.get_mut(node) {
                display.update(
                    self.engine.gpu(),
                    render_state,
                    &texture,
                    &crate::display::Sources {
                        size: Some((width, height)),
                        ..Default::default()
                    },
                );
            }
        }
    }

    /// Converts the shown port into the preview texture; returns the shown texture's id.
    fn show(&self, show: &Show) -> Option<u64> {
        self.present(show, false, None)
    }

    /// Converts the shown port (of the proxy copy, with `proxy`) into the preview texture,
    /// with its before/after and overlay, drawn at `size` (else its own); returns the shown
    /// texture's id.
    fn present(&self, show: &Show, proxy: bool, size: Option<(u32, u32)>) -> Option<u64> {
        let texture = |port: &PortRef| {
            if proxy {
                self.engine.proxy_texture(port).cloned()
            } else {
                self.engine.texture(port).cloned()
            }
        };
        let shown = texture(&show.shown)?;
        let before = show.before.as_ref().and_then(texture);
        let overlay = show.overlay.as_ref().and_then(texture);
        if let Some((display, render_state)) = &self.display {
            let mut display = display.lock().unwrap_or_else(|p| p.into_inner());
            display.update(
                self.engine.gpu(),
                render_state,
                &shown,
                &crate::display::Sources {
                    before: before.as_deref(),
                    split: show.split,
                    overlay: overlay.as_deref(),
                    inspect: show.inspect,
                    size,
                },
            );
        }
        Some(shown.id)
    }

    fn read(&mut self, port: PortRef, purpose: ReadPurpose, progress: Arc<Progress>) -> Outcome {
        let result = self
            .engine
            .evaluate(&Request {
                read: vec![port.clone()],
                progress: Some(progress),
                ..Request::default()
            })
            .map_err(|e| e.to_string())
            .and_then(|mut report| {
                report
                    .images
                    .remove(&port)
                    .ok_or_else(|| format!("{port} gave no values"))
            });
        Outcome::Read {
            port,
            purpose,
            result,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panic_becomes_the_failure_of_its_job_or_read_with_its_message() {
        let panic = std::panic::catch_unwind(|| panic!("boom {}", 1)).unwrap_err();
        match panic_outcome(Err(7), panic.as_ref()) {
            Outcome::Failed {
                job: 7,
                error: EngineError::Internal(why),
            } => assert_eq!(why, "boom 1"),
            _ => panic!("not a failed job 7"),
        }
        let panic = std::panic::catch_unwind(|| panic!("static")).unwrap_err();
        let port = PortRef::new("blur", "output");
        match panic_outcome(Ok((port.clone(), ReadPurpose::Probe)), panic.as_ref()) {
            Outcome::Read {
                port: read,
                result: Err(why),
                ..
            } => {
                assert_eq!(read, port);
                assert!(why.contains("static"), "{why}");
            }
            _ => panic!("not a failed read"),
        }
    }
}
