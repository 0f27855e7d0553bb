//! Recording: outputs and temporaries allocated, dispatches planned and encoded for each
//! planned node (their pipelines: `pipelines`).

use std::collections::{BTreeMap, BTreeSet, HashMap, HashSet};
use std::num::NonZeroU64;
use std::sync::Arc;
use std::time::Instant;

use warpgraph_graph::{
    Graph, HostKind, Levels, NodeKind, Num, ParamValue, PortRef, SizeRule, StorageFormat,
};

use super::pipelines::Pipeline;
use super::transfer::{Readback, bytes_of, record_upload};
use super::uniforms::{PassInfoValues, params_block, pass_info_block, push_uniform};
use super::{Engine, EngineError, NodeRun, PassRun, Report, Request};
use crate::gpu::NewTextures;
use crate::library::{BindingRole, KindProgram, PassProgram, resolve_params};
use crate::pool::{Contents, GpuTexture, TextureDesc, full_chain_levels};

/// Which view of a texture a binding uses.
#[derive(Clone, Copy)]
pub(super) enum View {
    AllLevels,
    Level(u32),
}

pub(super) enum BoundResource {
    Texture(Arc<GpuTexture>, View),
    /// The device's bilinear sampler.
    Sampler,
    /// Offset into this evaluation's uniform arena and the binding size.
    Uniform {
        offset: u32,
        size: u32,
    },
}

pub(super) struct Dispatch {
    pub(super) pipeline: Arc<Pipeline>,
    pub(super) label: String,
    pub(super) entries: Vec<(u32, BoundResource)>,
    pub(super) workgroups: [u32; 3],
    /// A copy recorded after the dispatch, outside any compute pass.
    pub(super) copy_after: Option<LevelCopy>,
}

/// A pyramid level written into a texture of its own, copied into its place in the chain
/// ([`crate::GpuContext::mip_chains_by_copy`]).
pub(super) struct LevelCopy {
    pub(super) from: Arc<GpuTexture>,
    pub(super) to: Arc<GpuTexture>,
    pub(super) level: u32,
}

/// One dispatch of a pass: its iteration, its mip level, the bindings whose texture or
/// view differs from the default (ping-pong and pyramid passes), and the copy after it.
pub(super) type PassStep = (
    u32,
    u32,
    HashMap<usize, (Arc<GpuTexture>, View)>,
    Option<LevelCopy>,
);

/// The nodes a time-out names among `nodes`, whose work did not finish: those with
/// dispatches (an upload or a copy is not what takes long), or all of them if none has.
fn nodes_in_flight(report: &Report, nodes: &[String]) -> Vec<String> {
    let dispatching: Vec<String> = nodes
        .iter()
        .filter(|id| report.ran.iter().any(|r| &r.id == *id && r.dispatches > 0))
        .cloned()
        .collect();
    if dispatching.is_empty() {
        nodes.to_vec()
    } else {
        dispatching
    }
}

/// Records a copy of level 0 of `from` into `to` (of the same size and format).
pub(super) fn record_copy(encoder: &mut wgpu::CommandEncoder, from: &GpuTexture, to: &GpuTexture) {
    encoder.copy_texture_to_texture(
        from.texture.as_image_copy(),
        to.texture.as_image_copy(),
        wgpu::Extent3d {
            width: from.desc.width,
            height: from.desc.height,
            depth_or_array_layers: 1,
        },
    );
}

impl Engine {
    /// Records and submits the plan in parts: a part ends after a node that leaves at least
    /// [`PoolBudget::part_bytes`](crate::pool::PoolBudget::part_bytes) of free textures or
    /// staging buffers (or after every node, when a [`Progress`](super::Progress) watches);
    /// it is submitted, and the part before it is waited for before the next node is
    /// recorded (on a CPU adapter, the part itself). So a texture freed after its last
    /// reader (a temporary, a transient output) leaves memory once the GPU is done with it,
    /// rather than when the whole evaluation is; with one part in flight while the next is
    /// recorded, a GPU is rarely idle. Small images make one part. Returns the report so
    /// far, the pending read-backs, how many timestamps were written, and the sinks to write
    /// with their input ports.
    #[allow(clippy::type_complexity)]
    pub(super) fn record(
        &mut self,
        graph: &Graph,
        plan: &warpgraph_graph::Plan,
        request: &Request,
        transient: &BTreeSet<PortRef>,
        started: Instant,
    ) -> Result<(Report, Vec<Readback>, u32, Vec<(String, PortRef)>), EngineError> {
        let mut report = Report::default();
        self.recycle_outputs_to_be_rewritten(graph, plan);
        let mut release_after = self.transient_releases(graph, plan, transient);
        let alignment = self
            .gpu
            .device
            .limits()
            .min_uniform_buffer_offset_alignment
            .max(16);
        // This evaluation's uniform blocks, at the offsets their bind groups use.
        let mut uniforms: Vec<u8> = Vec::new();
        let mut sinks = Vec::new();
        let mut sink_ports: Vec<PortRef> = Vec::new();
        let progress = request.progress.clone();
        let planned_count = plan.run.len();
        if let Some(p) = &progress {
            p.start(planned_count);
        }
        // The pipelines the nodes lack, built together on every core rather than one at a
        // time as each node is recorded.
        self.build_pipelines_ahead(graph, &plan.run);
        // Image-output nodes write their files only once the whole evaluation finished: a
        // cancelled one keeps no node from the first of them on.
        let first_sink = plan
            .run
            .iter()
            .position(|planned| {
                self.kind_of(&planned.id)
                    .is_some_and(|k| k.host == Some(HostKind::ImageOutput))
            })
            .unwrap_or(planned_count);
        let cancelled = |completed: usize| EngineError::Cancelled {
            completed: completed.min(first_sink),
            planned: planned_count,
        };
        // Two timestamps a node with GPU work, at most one such node per planned node, or
        // with pass timings two a pass of its manifest.
        let timed = self.gpu.timestamps && planned_count > 0;
        if timed {
            let spans: usize = plan
                .run
                .iter()
                .map(|planned| match self.kind_of(&planned.id) {
                    Some(kind) if self.pass_timings => self
                        .library
                        .program(&kind.name)
                        .map_or(1, |program| program.passes.len().max(1)),
                    _ => 1,
                })
                .sum();
            self.ensure_timestamps(spans as u32 * 2);
        }
        let mut timestamps_used: u32 = 0;
        // Left by an evaluation that failed half-way: those textures went back to the pool.
        self.to_clear.clear();
        let deadline = self.deadline_from_now();
        let device = self.gpu.device.clone();
        // The nodes recorded since the last submission, and the part submitted last, not yet
        // waited for, with its nodes.
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("warpgraph evaluation"),
        });
        let mut part: Vec<String> = Vec::new();
        // Bytes of the staging buffers the part holds, freed with it.
        let mut part_staging: u64 = 0;
        // The pool's count of dropped bytes when the part began.
        let mut part_evicted_from = self.pool.evicted_bytes();
        let mut in_flight: Option<(wgpu::SubmissionIndex, Vec<String>)> = None;
        // Time spent submitting and waiting for the GPU between parts, which is not
        // recording.
        let mut waited_ms = 0.0;

        for (index, planned) in plan.run.iter().enumerate() {
            if let Some(p) = &progress {
                // Decoding inputs and building pipelines take time too: stop before them.
                if p.is_cancelled() {
                    return Err(cancelled(index));
                }
                p.working_on(&planned.id);
            }
            let kind = self
                .kind_of(&planned.id)
                .expect("validated graph: every kind exists");
            let node = graph.node(&planned.id).expect("planned node exists");
            let span = tracing::debug_span!("node", id = %planned.id, kind = %kind.name);
            let _in_node = span.enter();
            let params = resolve_params(&kind, node);
            // What it takes this time replaces what it took last time.
            self.demand.insert(planned.id.clone(), Vec::new());
            report.ran.push(NodeRun {
                id: planned.id.clone(),
                kind: kind.name.clone(),
                reason: planned.reason.clone(),
                dispatches: 0,
                gpu_ms: None,
                passed_through: false,
                passes: Vec::new(),
            });
            let mut has_commands = false;
            match kind.host {
                Some(HostKind::ImageInput) => {
                    tracing::debug!(reason = ?planned.reason, "image uploaded");
                    let upload = self.upload_image(&planned.id, &kind, &params)?;
                    record_upload(&mut encoder, &upload);
                    part_staging += upload.staging.size();
                    has_commands = true;
                }
                Some(HostKind::Previous) => {
                    // A whole texture copied into another of its size.
                    let (from, to) = self.previous_frame_step(graph, &planned.id, &kind)?;
                    record_copy(&mut encoder, &from, &to);
                    has_commands = true;
                    tracing::debug!(
                        reason = ?planned.reason,
                        carried = self.history.held(&planned.id).is_some(),
                        "previous frame"
                    );
                }
                Some(HostKind::ImageOutput) => {
                    if let Some(edge) = graph.edges.iter().find(|e| e.to.node == planned.id) {
                        sinks.push((planned.id.clone(), edge.from.clone()));
                        sink_ports.push(edge.from.clone());
                    }
                }
                None => {
                    if let Some(input) = self.identity_input(graph, &planned.id, &kind, &params) {
                        tracing::debug!(reason = ?planned.reason, "identity: input passed on");
                        self.alias_output(&planned.id, &kind, input);
                        report.ran.last_mut().expect("just pushed").passed_through = true;
                    } else {
                        let program = self
                            .library
                            .program(&kind.name)
                            .cloned()
                            .expect("every kind in the catalog has a program");
                        let first_uniform = uniforms.len();
                        let dispatches = self.plan_node(
                            graph,
                            &planned.id,
                            &kind,
                            &program,
                            &params,
                            &mut uniforms,
                            alignment,
                        )?;
                        report.ran.last_mut().expect("just pushed").dispatches =
                            dispatches.len() as u32;
                        tracing::debug!(
                            reason = ?planned.reason,
                            dispatches = dispatches.len(),
                            "recorded"
                        );
                        // Reused textures a user's kind must find zeroed, before its passes.
                        for texture in std::mem::take(&mut self.to_clear) {
                            encoder.clear_texture(
                                &texture.texture,
                                &wgpu::ImageSubresourceRange::default(),
                            );
                        }
                        let uniform_buffer = self.stage_uniforms(&mut uniforms, first_uniform);
                        let spans = self.record_dispatches(
                            &mut encoder,
                            &planned.id,
                            &dispatches,
                            uniform_buffer.as_ref(),
                            timed.then_some(timestamps_used),
                        );
                        if timed {
                            timestamps_used += 2 * spans.len() as u32;
                        }
                        if self.pass_timings {
                            report.ran.last_mut().expect("just pushed").passes = spans;
                        }
                        has_commands = true;
                    }
                }
            }
            if let Some(taken) = self.demand.get(&planned.id).filter(|t| !t.is_empty()) {
                self.kind_demand.insert(kind.name.clone(), taken.clone());
            }
            for port in release_after.remove(&index).unwrap_or_default() {
                self.free_transient(&port);
            }
            if has_commands {
                part.push(planned.id.clone());
            }
            // A part ends after each node when watched (so that the counts are true and a
            // cancel stops at this boundary), else when ending it frees enough: its free
            // textures and staging, and the textures the pool dropped meanwhile, which the
            // part's commands keep alive until they are done. (Before those were counted,
            // `flow_warp` at analysis scale 16 on a CPU adapter held 3.2 GB beyond the
            // pool's count, 7.39 GB resident for a 4.18 GB peak.)
            let evicted_meanwhile = self.pool.evicted_bytes() - part_evicted_from;
            let part_ends = progress.is_some()
                || self.pool.free_bytes() + part_staging + evicted_meanwhile
                    >= self.pool.budget().part_bytes;
            if part_ends && !part.is_empty() {
                let finished = std::mem::replace(
                    &mut encoder,
                    device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
                        label: Some("warpgraph evaluation"),
                    }),
                );
                let submitting = Instant::now();
                let named = nodes_in_flight(&report, &part);
                let submission = self.submit_watched(finished.finish(), deadline, &named);
                // Some drivers (lavapipe) run the work inside the submit call.
                waited_ms += submitting.elapsed().as_secs_f64() * 1e3;
                let submitted = (submission, std::mem::take(&mut part));
                part_staging = 0;
                part_evicted_from = self.pool.evicted_bytes();
                // On a CPU adapter the part is waited for at once: its work runs on the
                // same cores (lavapipe runs it inside the submit call), and the textures
                // it frees leave the process's memory only once it is done, rather than
                // beside the next part's. On a GPU one part stays in flight while the
                // next is recorded.
                let waited = if progress.is_some() || self.gpu.runs_on_host() {
                    Some(submitted)
                } else {
                    in_flight.replace(submitted)
                };
                if let Some((submission, nodes)) = waited {
                    let waiting = Instant::now();
                    self.wait_for_gpu(
                        Some(submission),
                        deadline,
                        &nodes_in_flight(&report, &nodes),
                    )?;
                    waited_ms += waiting.elapsed().as_secs_f64() * 1e3;
                    // Free textures no node still to come will take go now: the GPU is
                    // done with them, or will be with the part in flight. (After the last
                    // node, the pool's budget decides what waits for the next evaluation.)
                    if index + 1 < planned_count {
                        let wanted = self.expected_demand(graph, &plan.run[index + 1..]);
                        self.pool.keep_free_for(&wanted);
                    }
                }
            }
            if let Some(p) = &progress {
                let next = plan.run.get(index + 1).map(|n| n.id.as_str());
                p.advance(index + 1, next);
                if p.is_cancelled() {
                    return Err(cancelled(index + 1));
                }
            }
        }

        // Timestamps end the last part; read-backs follow it (`finish_readbacks`).
        let mut readbacks = Vec::new();
        let mut read_ports: Vec<PortRef> = request.read.clone();
        for port in sink_ports {
            if !read_ports.contains(&port) {
                read_ports.push(port);
            }
        }
        for port in read_ports {
            let texture = self
                .outputs
                .get(&port.node)
                .and_then(|o| o.get(&port.port))
                .cloned();
            let Some(texture) = texture else {
                return Err(EngineError::UnknownPort(port));
            };
            readbacks.push(self.readback_of(&port, texture));
        }
        if timestamps_used > 0 {
            self.resolve_timestamps(&mut encoder, timestamps_used);
        }
        report.record_ms = started.elapsed().as_secs_f64() * 1e3 - waited_ms;
        if report.ran.is_empty() && timestamps_used == 0 {
            // Nothing changed: no GPU work at all (read-backs have their own submissions).
            return Ok((report, readbacks, 0, sinks));
        }
        let mut nodes = in_flight.map(|(_, nodes)| nodes).unwrap_or_default();
        nodes.extend(part);
        let named = nodes_in_flight(&report, &nodes);
        let submission = self.submit_watched(encoder.finish(), deadline, &named);
        self.wait_for_gpu(Some(submission), deadline, &named)?;
        if let Some(p) = &progress {
            p.finished(planned_count);
        }
        Ok((report, readbacks, timestamps_used, sinks))
    }

    /// The textures `nodes` are expected to take from the pool: what each took the last
    /// time it ran, or else what the last node of its kind took.
    fn expected_demand(
        &self,
        graph: &Graph,
        nodes: &[warpgraph_graph::PlannedNode],
    ) -> Vec<TextureDesc> {
        nodes
            .iter()
            .filter_map(|later| {
                self.demand.get(&later.id).or_else(|| {
                    let kind = &graph.node(&later.id)?.kind;
                    self.kind_demand.get(kind)
                })
            })
            .flatten()
            .copied()
            .collect()
    }

    /// Writes the uniform blocks a node appended to the evaluation's `arena` (from `first`)
    /// into the engine's uniform buffer, kept from one evaluation to the next and grown when
    /// the arena outgrows it (bind groups made before keep the old one). The queue writes
    /// them before the submission that runs the node. Returns the buffer its bind groups
    /// use, if it has uniforms.
    fn stage_uniforms(&mut self, arena: &mut Vec<u8>, first: usize) -> Option<wgpu::Buffer> {
        if arena.len() == first {
            return None;
        }
        // Queue writes go in multiples of 4 bytes; every node's blocks start on one.
        arena.resize(arena.len().next_multiple_of(4), 0);
        let needed = arena.len() as u64;
        if self
            .uniform_buffer
            .as_ref()
            .is_none_or(|(_, capacity)| *capacity < needed)
        {
            let capacity = needed.next_power_of_two().max(4096);
            let buffer = self.gpu.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("warpgraph uniforms"),
                size: capacity,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            self.uniform_buffer = Some((buffer, capacity));
        }
        let (buffer, _) = self.uniform_buffer.as_ref().expect("made above");
        self.gpu
            .queue
            .write_buffer(buffer, first as u64, &arena[first..]);
        Some(buffer.clone())
    }

    /// Records one node's dispatches in compute passes timed from timestamp `timestamps`
    /// on (when timed): one span for the whole node, or with pass timings one for each pass
    /// of its manifest (its consecutive dispatches, which share a label), each span timed by
    /// a pair of timestamps. A span takes several compute passes where copies come between
    /// its dispatches, the first timing its start and the last its end. Returns the spans,
    /// in order, each with its dispatch count.
    fn record_dispatches(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        label: &str,
        dispatches: &[Dispatch],
        uniform_buffer: Option<&wgpu::Buffer>,
        timestamps: Option<u32>,
    ) -> Vec<PassRun> {
        let bind_groups: Vec<wgpu::BindGroup> = dispatches
            .iter()
            .map(|d| self.bind_group(d, uniform_buffer))
            .collect();
        // Where each span ends; none without dispatches (such a node is not timed).
        let span_ends: Vec<usize> = (1..=dispatches.len())
            .filter(|&k| {
                k == dispatches.len()
                    || (self.pass_timings && dispatches[k].label != dispatches[k - 1].label)
            })
            .collect();
        let mut spans = Vec::with_capacity(span_ends.len());
        let mut start = 0;
        for (span, &span_end) in span_ends.iter().enumerate() {
            let first_timestamp = timestamps.map(|first| first + 2 * span as u32);
            // Two timestamps a span at an even index; a set holds an even number, so both
            // land in one set.
            let query = first_timestamp.and_then(|first| {
                let (set, index) = super::timing::slot(first);
                self.timestamps.get(set).map(|t| (&t.query_set, index))
            });
            let segment_ends: Vec<usize> = (start..span_end)
                .filter(|&k| dispatches[k].copy_after.is_some() || k + 1 == span_end)
                .map(|k| k + 1)
                .collect();
            let mut segment_start = start;
            for (s, &segment_end) in segment_ends.iter().enumerate() {
                let timestamp_writes =
                    query.map(|(query_set, index)| wgpu::ComputePassTimestampWrites {
                        query_set,
                        beginning_of_pass_write_index: (s == 0).then_some(index),
                        end_of_pass_write_index: (s + 1 == segment_ends.len()).then_some(index + 1),
                    });
                let timestamp_writes = timestamp_writes.filter(|t| {
                    t.beginning_of_pass_write_index.is_some() || t.end_of_pass_write_index.is_some()
                });
                let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some(label),
                    timestamp_writes,
                });
                for (dispatch, bind_group) in dispatches[segment_start..segment_end]
                    .iter()
                    .zip(&bind_groups[segment_start..segment_end])
                {
                    pass.set_pipeline(&dispatch.pipeline.pipeline);
                    pass.set_bind_group(0, bind_group, &[]);
                    let [x, y, z] = dispatch.workgroups;
                    pass.dispatch_workgroups(x, y, z);
                }
                drop(pass);
                if let Some(copy) = &dispatches[segment_end - 1].copy_after {
                    record_level_copy(encoder, copy);
                }
                segment_start = segment_end;
            }
            // Labels read `kind/N:entry`: the pass is `N:entry`.
            let pass = dispatches.get(start).map_or("", |d| {
                d.label
                    .split_once('/')
                    .map_or(d.label.as_str(), |(_, pass)| pass)
            });
            spans.push(PassRun {
                name: pass.to_string(),
                dispatches: (span_end - start) as u32,
                gpu_ms: None,
            });
            start = span_end;
        }
        spans
    }

    /// The texture for a node's output, reused when its description is unchanged.
    /// A previous-frame node's output: what it holds from the last frame, if that has the
    /// size of its `initial` input now, else `initial` itself.
    fn previous_frame_step(
        &mut self,
        graph: &Graph,
        id: &str,
        kind: &NodeKind,
    ) -> Result<(Arc<GpuTexture>, Arc<GpuTexture>), EngineError> {
        let initial = graph
            .edges
            .iter()
            .find(|e| e.to.node == id && e.to.port == warpgraph_graph::INITIAL_INPUT)
            .and_then(|e| self.outputs.get(&e.from.node)?.get(&e.from.port).cloned())
            .ok_or_else(|| EngineError::UnboundInput {
                node: id.to_string(),
                hint: format!(
                    ", or connect its `{}` input",
                    warpgraph_graph::INITIAL_INPUT
                ),
            })?;
        let from = self
            .history
            .held(id)
            .filter(|held| held.desc == initial.desc)
            .cloned()
            .unwrap_or(initial);
        let output = kind
            .outputs
            .first()
            .expect("a previous-frame kind has an output");
        let to = self.output_texture(id, &output.name, from.desc)?;
        Ok((from, to))
    }

    pub(super) fn output_texture(
        &mut self,
        node: &str,
        port: &str,
        desc: TextureDesc,
    ) -> Result<Arc<GpuTexture>, EngineError> {
        let key = PortRef::new(node, port);
        let outputs = self.outputs.entry(node.to_string()).or_default();
        if let Some(existing) = outputs.get(port) {
            if existing.desc == desc && !self.aliases.contains(&key) {
                return Ok(existing.clone());
            }
            let old = outputs.remove(port).expect("present");
            self.release_output(node, port, old);
        }
        let label = format!("{node}.{port}");
        let texture = self.acquire(desc, &label, node)?;
        self.outputs
            .get_mut(node)
            .expect("inserted above")
            .insert(port.to_string(), texture.clone());
        Ok(texture)
    }

    /// The outputs that nodes about to run again hold from an earlier evaluation, of a
    /// description that a node before theirs is expected to take, go back to the pool before
    /// the first node runs, for that node to take rather than a new texture being made
    /// while the old output waits to be rewritten: nothing reads them before their node
    /// writes again (what reads them runs after it). A bench's repeated evaluations of
    /// flow_warp at 1600x1200 peaked 290 MB before (the scale space beside the last
    /// evaluation's outputs), 230 MB since. The others are rewritten in place, as is an
    /// output held elsewhere too (the previous-frame history, a display, an identity node
    /// passing it on).
    fn recycle_outputs_to_be_rewritten(&mut self, graph: &Graph, plan: &warpgraph_graph::Plan) {
        // Descriptions the nodes before the current one are expected to take.
        let mut taken_before: HashSet<TextureDesc> = HashSet::new();
        for (index, planned) in plan.run.iter().enumerate() {
            if let Some(outputs) = self.outputs.get_mut(&planned.id) {
                let recycled: Vec<(String, Arc<GpuTexture>)> = outputs
                    .extract_if(.., |_, texture| {
                        Arc::strong_count(texture) == 1 && taken_before.contains(&texture.desc)
                    })
                    .collect();
                for (port, texture) in recycled {
                    self.release_output(&planned.id, &port, texture);
                }
            }
            taken_before.extend(self.expected_demand(graph, &plan.run[index..=index]));
        }
    }

    /// When each transient output ([`warpgraph_graph::lifetime`]) goes: after the last
    /// planned node that writes or reads it, by index in the plan. Those held from earlier
    /// evaluations that no planned node touches go at once.
    fn transient_releases(
        &mut self,
        graph: &Graph,
        plan: &warpgraph_graph::Plan,
        transient: &BTreeSet<PortRef>,
    ) -> HashMap<usize, Vec<PortRef>> {
        let position = plan_positions(plan);
        let mut after: HashMap<usize, Vec<PortRef>> = HashMap::new();
        let mut now = Vec::new();
        for port in transient {
            let writer = position.get(port.node.as_str()).copied();
            let held = self
                .outputs
                .get(&port.node)
                .is_some_and(|o| o.contains_key(&port.port));
            if writer.is_none() && !held {
                continue;
            }
            match last_use(graph, &position, port) {
                Some(i) => after.entry(i).or_default().push(port.clone()),
                None => now.push(port.clone()),
            }
        }
        for port in now {
            self.free_transient(&port);
        }
        after
    }

    /// Frees a transient output after its last use in this evaluation: the texture goes
    /// back to the pool (later nodes of the same evaluation may reuse it: the GPU runs
    /// passes in recording order) and the planner learns that it is gone.
    pub(super) fn free_transient(&mut self, port: &PortRef) {
        let Some(texture) = self
            .outputs
            .get_mut(&port.node)
            .and_then(|o| o.remove(&port.port))
        else {
            return;
        };
        self.release_output(&port.node, &port.port, texture);
        self.state.free_output(&port.node, &port.port);
        self.freed_now.push(port.clone());
    }

    /// Gives up the textures node `id` holds for ports its kind no longer has (it changed).
    fn drop_stale_outputs(&mut self, id: &str, kind: &NodeKind) {
        let Some(outputs) = self.outputs.get_mut(id) else {
            return;
        };
        let stale: Vec<String> = outputs
            .keys()
            .filter(|port| kind.output(port).is_none())
            .cloned()
            .collect();
        for port in stale {
            let texture = self
                .outputs
                .get_mut(id)
                .and_then(|o| o.remove(&port))
                .expect("listed");
            self.release_output(id, &port, texture);
        }
    }

    /// Gives up a node's output texture: back to the pool, unless it is another node's
    /// texture passed on by an identity node.
    pub(super) fn release_output(&mut self, node: &str, port: &str, texture: Arc<GpuTexture>) {
        if !self.aliases.remove(&PortRef::new(node, port)) {
            self.pool.release(texture);
        }
    }

    /// The input texture an identity node passes on as its output, if its parameters make
    /// it one and the input is a plain (one-level) texture.
    fn identity_input(
        &self,
        graph: &Graph,
        id: &str,
        kind: &NodeKind,
        params: &BTreeMap<String, ParamValue>,
    ) -> Option<Arc<GpuTexture>> {
        let identity = kind.identity.as_ref()?;
        if !identity.holds(params) {
            return None;
        }
        let edge = graph
            .edges
            .iter()
            .find(|e| e.to.node == id && e.to.port == identity.input)?;
        let texture = self.outputs.get(&edge.from.node)?.get(&edge.from.port)?;
        (texture.desc.levels == 1).then(|| texture.clone())
    }

    /// Makes `texture` (an input's) the output of identity node `id`.
    fn alias_output(&mut self, id: &str, kind: &NodeKind, texture: Arc<GpuTexture>) {
        let port = kind.outputs[0].name.clone();
        let outputs = self.outputs.entry(id.to_string()).or_default();
        let old = outputs.insert(port.clone(), texture);
        if let Some(old) = old {
            self.release_output(id, &port, old);
        }
        self.drop_stale_outputs(id, kind);
        self.aliases.insert(PortRef::new(id, &port));
    }

    /// A texture from the pool, or the error that says the device budget has no room for it
    /// (before the texture is created).
    pub(super) fn acquire(
        &mut self,
        desc: TextureDesc,
        label: &str,
        node: &str,
    ) -> Result<Arc<GpuTexture>, EngineError> {
        self.demand.entry(node.to_string()).or_default().push(desc);
        // A kind of a user's own may read what no pass wrote: it gets zeros, not what the
        // memory or the texture's last user left, unless it says it writes first.
        // (Host kinds write whole textures: an upload, a copy.)
        let wanted = match self.kind_of(node) {
            Some(kind)
                if kind.host.is_none()
                    && !kind.writes_before_reads
                    && !self.library.is_standard(&kind) =>
            {
                Contents::Zeros
            }
            _ => Contents::Any,
        };
        let acquired = self
            .pool
            .acquire(&self.gpu, desc, label, wanted)
            .map_err(|over| EngineError::TooMuchMemory {
                needed_mb: (over.allocated + over.needed).div_ceil(1 << 20),
                budget_mb: over.budget >> 20,
                detail: format!(
                    "node `{node}` asks for a {}x{} {:?} texture of {} MB; see --gpu-memory",
                    desc.width,
                    desc.height,
                    desc.format,
                    over.needed.div_ceil(1 << 20)
                ),
            })?;
        if acquired.to_clear {
            self.to_clear.push(acquired.texture.clone());
        }
        Ok(acquired.texture)
    }

    /// A 1x1 texture holding an unconnected optional input's default value.
    pub(super) fn default_texture(
        &mut self,
        format: StorageFormat,
        value: [f64; 4],
    ) -> Arc<GpuTexture> {
        let format = self.gpu.formats.stored(format);
        let key = (format, value.map(f64::to_bits));
        if let Some(t) = self.defaults.get(&key) {
            return t.clone();
        }
        let desc = TextureDesc {
            width: 1,
            height: 1,
            format,
            levels: 1,
        };
        // Written whole at once below, which wgpu takes as its first contents.
        let texture = Arc::new(GpuTexture::new(
            &self.gpu,
            desc,
            "default input",
            NewTextures::Zero,
        ));
        let data: Vec<f32> = value
            .iter()
            .take(format.channels())
            .map(|v| *v as f32)
            .collect();
        self.gpu.queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &texture.texture,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            bytes_of(&data),
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(4 * format.channels() as u32),
                rows_per_image: Some(1),
            },
            wgpu::Extent3d {
                width: 1,
                height: 1,
                depth_or_array_layers: 1,
            },
        );
        self.defaults.insert(key, texture.clone());
        texture
    }

    /// The size, format and levels of texture `spec` (an output or a temporary) of node
    /// `id`, whose `Like` rules read the sizes of the node's other textures from `size_of`.
    pub(super) fn texture_desc(
        &self,
        id: &str,
        spec: &warpgraph_graph::TextureSpec,
        params: &BTreeMap<String, ParamValue>,
        size_of: impl Fn(&str) -> Option<(u32, u32)>,
    ) -> Result<TextureDesc, EngineError> {
        let number = |num: &Num| -> f64 {
            num.value(|name| params.get(name).and_then(ParamValue::as_f64).unwrap_or(0.0))
        };
        let max = self.gpu.device.limits().max_texture_dimension_2d;
        let size_err = |message: String| EngineError::Size {
            node: id.to_string(),
            texture: spec.name.clone(),
            message,
        };
        let (w, h) = match spec
            .size
            .as_ref()
            .expect("shader textures have a size rule")
        {
            SizeRule::Like(other) => size_of(other).expect("checked by the manifest"),
            SizeRule::Scaled {
                like: other,
                factor,
            } => {
                let (w, h) = size_of(other).expect("checked by the manifest");
                let f = number(factor);
                if !(f.is_finite() && f > 0.0) {
                    return Err(size_err(format!("the scale factor {f} must be positive")));
                }
                (
                    ((w as f64 * f).round() as u32).max(1),
                    ((h as f64 * f).round() as u32).max(1),
                )
            }
            SizeRule::Fixed { width, height } => {
                let (w, h) = (number(width).round(), number(height).round());
                if w < 1.0 || h < 1.0 {
                    return Err(size_err(format!("the size {w}x{h} must be at least 1x1")));
                }
                (w.min(u32::MAX as f64) as u32, h.min(u32::MAX as f64) as u32)
            }
        };
        if w > max || h > max {
            return Err(size_err(format!(
                "{w}x{h} exceeds this adapter's limit of {max} pixels a side"
            )));
        }
        let full = full_chain_levels(w, h);
        let levels = match &spec.levels {
            Levels::Single => 1,
            Levels::Count(n) => (number(n).round().max(1.0) as u32).min(full),
            Levels::Full => full,
        };
        Ok(TextureDesc {
            width: w,
            height: h,
            format: self
                .gpu
                .formats
                .stored(spec.ty.storage_format().expect("checked by the manifest")),
            levels,
        })
    }

    /// Allocates a node's outputs and temporaries and plans its dispatches; uniform data is
    /// appended to `uniforms`.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn plan_node(
        &mut self,
        graph: &Graph,
        id: &str,
        kind: &NodeKind,
        program: &KindProgram,
        params: &BTreeMap<String, ParamValue>,
        uniforms: &mut Vec<u8>,
        alignment: u32,
    ) -> Result<Vec<Dispatch>, EngineError> {
        // Textures by name: inputs first (upstream outputs or defaults).
        let mut textures: HashMap<String, Arc<GpuTexture>> = HashMap::new();
        let mut connected_mask = 0u32;
        for (i, input) in kind.inputs.iter().enumerate() {
            let source = graph
                .edges
                .iter()
                .find(|e| e.to.node == id && e.to.port == input.name)
                .and_then(|e| self.outputs.get(&e.from.node)?.get(&e.from.port).cloned());
            let texture = match source {
                Some(t) => {
                    connected_mask |= 1 << i;
                    t
                }
                None => {
                    let format = input
                        .ty
                        .storage_format()
                        .expect("shader inputs have a concrete type");
                    self.default_texture(format, input.default)
                }
            };
            textures.insert(input.name.clone(), texture);
        }
        let number = |num: &Num| -> f64 {
            num.value(|name| params.get(name).and_then(ParamValue::as_f64).unwrap_or(0.0))
        };
        self.drop_stale_outputs(id, kind);
        let mut temporaries = Vec::new();
        for (is_output, spec) in kind
            .outputs
            .iter()
            .map(|s| (true, s))
            .chain(kind.temporaries.iter().map(|s| (false, s)))
        {
            let desc = self.texture_desc(id, spec, params, |name| {
                textures.get(name).map(|t| (t.desc.width, t.desc.height))
            })?;
            let texture = if is_output {
                self.output_texture(id, &spec.name, desc)?
            } else {
                let t = self.acquire(desc, &format!("{id} temporary {}", spec.name), id)?;
                temporaries.push(t.clone());
                t
            };
            textures.insert(spec.name.clone(), texture);
        }

        let mut dispatches = Vec::new();
        // Made once per pass (and level) however many times a group runs the pass: a
        // ping-pong pass's spare texture, and the pyramid levels written by copy.
        let mut spares: HashMap<usize, Arc<GpuTexture>> = HashMap::new();
        let mut level_targets: HashMap<(usize, u32), Arc<GpuTexture>> = HashMap::new();
        for (index, group_iteration) in pass_schedule(&program.passes, number) {
            let pass = &program.passes[index];
            let pipeline = self.pipeline(id, kind, index, pass)?;
            let iterations = pass
                .repeat
                .as_ref()
                .map_or(1, |n| number(n).round().max(1.0) as u32);
            let mut steps: Vec<PassStep> = Vec::new();
            if let Some(chain) = &pass.mip_chain {
                let tex = textures[chain].clone();
                // (level written, level read): up the pyramid from level 1, or down it from
                // the level below the coarsest.
                let levels = pyramid_steps(pass, tex.desc.levels);
                for (level, read_level) in levels {
                    // Where the level is written: in place, or into a texture of its own that
                    // is then copied into place.
                    let (target, copy) = if self.gpu.mip_chains_by_copy {
                        let scratch = match level_targets.get(&(index, level)) {
                            Some(t) => t.clone(),
                            None => {
                                let desc = pyramid_level_desc(&tex.desc, level);
                                let t =
                                    self.acquire(desc, &format!("{id} pyramid level {level}"), id)?;
                                temporaries.push(t.clone());
                                level_targets.insert((index, level), t.clone());
                                t
                            }
                        };
                        let copy = LevelCopy {
                            from: scratch.clone(),
                            to: tex.clone(),
                            level,
                        };
                        ((scratch, View::Level(0)), Some(copy))
                    } else {
                        ((tex.clone(), View::Level(level)), None)
                    };
                    let chain_views =
                        |read: (Arc<GpuTexture>, View), write: (Arc<GpuTexture>, View)| {
                            let mut views = HashMap::new();
                            for (bi, b) in pass.bindings.iter().enumerate() {
                                match &b.role {
                                    BindingRole::Read { texture } if texture == chain => {
                                        views.insert(bi, read.clone());
                                    }
                                    BindingRole::Write { texture } if texture == chain => {
                                        views.insert(bi, write.clone());
                                    }
                                    _ => {}
                                }
                            }
                            views
                        };
                    let finer = (tex.clone(), View::Level(read_level));
                    if pass.separable {
                        // Along x into a scratch texture of the coarse width and the fine
                        // height, then along y from it into the level.
                        let desc = pyramid_rows_desc(&tex.desc, level, read_level);
                        let rows = self.acquire(desc, &format!("{id} pyramid rows {level}"), id)?;
                        temporaries.push(rows.clone());
                        let scratch = (rows.clone(), View::Level(0));
                        steps.push((0, level, chain_views(finer, scratch.clone()), None));
                        steps.push((1, level, chain_views(scratch, target), copy));
                    } else {
                        steps.push((0, level, chain_views(finer, target), copy));
                    }
                }
            } else if let Some((read_b, write_b)) = pass.ping_pong {
                let read_tex = match &pass.bindings[read_b].role {
                    BindingRole::Read { texture } => textures[texture].clone(),
                    _ => unreachable!("checked by the library"),
                };
                let write_tex = match &pass.bindings[write_b].role {
                    BindingRole::Write { texture } => textures[texture].clone(),
                    _ => unreachable!("checked by the library"),
                };
                let spare = match spares.get(&index) {
                    _ if iterations <= 1 => None,
                    Some(t) => Some(t.clone()),
                    None => {
                        let t = self.acquire(write_tex.desc, &format!("{id} ping-pong"), id)?;
                        temporaries.push(t.clone());
                        spares.insert(index, t.clone());
                        Some(t)
                    }
                };
                let mut previous = read_tex;
                for i in 0..iterations {
                    // The last iteration lands on the real target.
                    let target = if (iterations - 1 - i).is_multiple_of(2) {
                        write_tex.clone()
                    } else {
                        spare.clone().expect("more than one iteration")
                    };
                    let mut views = HashMap::new();
                    views.insert(read_b, (previous.clone(), View::AllLevels));
                    views.insert(write_b, (target.clone(), View::Level(0)));
                    steps.push((i, 0, views, None));
                    previous = target;
                }
            } else {
                for i in 0..iterations {
                    steps.push((i, 0, HashMap::new(), None));
                }
            }
            let levels = pass
                .mip_chain
                .as_ref()
                .map_or(1, |c| textures[c].desc.levels);
            for (iteration, level, overrides, copy_after) in steps {
                let mut entries = Vec::new();
                let mut size = None;
                for (bi, binding) in pass.bindings.iter().enumerate() {
                    let resource = match &binding.role {
                        BindingRole::Read { texture } => {
                            let (t, v) = overrides
                                .get(&bi)
                                .cloned()
                                .unwrap_or_else(|| (textures[texture].clone(), View::AllLevels));
                            BoundResource::Texture(t, v)
                        }
                        BindingRole::Write { texture } => {
                            let (t, v) = overrides
                                .get(&bi)
                                .cloned()
                                .unwrap_or_else(|| (textures[texture].clone(), View::Level(0)));
                            if size.is_none() {
                                let l = match v {
                                    View::Level(l) => l,
                                    View::AllLevels => 0,
                                };
                                size = Some(t.desc.level_size(l));
                            }
                            BoundResource::Texture(t, v)
                        }
                        BindingRole::Sampler => BoundResource::Sampler,
                        BindingRole::Params(layout) => {
                            let block = params_block(layout, kind, params);
                            push_uniform(uniforms, &block, alignment)
                        }
                        BindingRole::PassInfo(layout) => {
                            let info = PassInfoValues {
                                iteration,
                                iterations,
                                group_iteration,
                                level,
                                levels,
                                connected: connected_mask,
                            };
                            push_uniform(uniforms, &pass_info_block(layout, &info), alignment)
                        }
                    };
                    entries.push((binding.binding, resource));
                }
                let (w, h) = size.expect("every pass writes a texture");
                let [wx, wy, _] = pass.workgroup_size;
                dispatches.push(Dispatch {
                    pipeline: pipeline.clone(),
                    label: pass.label.clone(),
                    entries,
                    workgroups: [w.div_ceil(wx.max(1)), h.div_ceil(wy.max(1)), 1],
                    copy_after,
                });
            }
        }
        // Temporaries are free for later nodes: the GPU runs passes in recording order.
        for t in temporaries {
            self.pool.release(t);
        }
        Ok(dispatches)
    }

    pub(super) fn bind_group(
        &self,
        dispatch: &Dispatch,
        buffer: Option<&wgpu::Buffer>,
    ) -> wgpu::BindGroup {
        let entries: Vec<wgpu::BindGroupEntry> = dispatch
            .entries
            .iter()
            .map(|(binding, resource)| wgpu::BindGroupEntry {
                binding: *binding,
                resource: match resource {
                    BoundResource::Texture(t, View::AllLevels) => {
                        wgpu::BindingResource::TextureView(&t.all_levels)
                    }
                    BoundResource::Texture(t, View::Level(l)) => {
                        wgpu::BindingResource::TextureView(&t.level_views[*l as usize])
                    }
                    BoundResource::Sampler => {
                        wgpu::BindingResource::Sampler(&self.gpu.bilinear_sampler)
                    }
                    BoundResource::Uniform { offset, size } => {
                        wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                            buffer: buffer.expect("uniform data was written"),
                            offset: *offset as u64,
                            size: NonZeroU64::new(*size as u64),
                        })
                    }
                },
            })
            .collect();
        self.gpu
            .device
            .create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some(&dispatch.label),
                layout: &dispatch.pipeline.layout,
                entries: &entries,
            })
    }
}

/// Each planned node's index in the plan.
pub(super) fn plan_positions(plan: &warpgraph_graph::Plan) -> HashMap<&str, usize> {
    plan.run
        .iter()
        .enumerate()
        .map(|(i, p)| (p.id.as_str(), i))
        .collect()
}

/// The index of the last planned node that writes or reads `port`, if one does.
pub(super) fn last_use(
    graph: &Graph,
    position: &HashMap<&str, usize>,
    port: &PortRef,
) -> Option<usize> {
    graph
        .edges
        .iter()
        .filter(|e| e.from == *port)
        .filter_map(|e| position.get(e.to.node.as_str()).copied())
        .chain(position.get(port.node.as_str()).copied())
        .max()
}

/// (level written, level read) of each step of a pyramid pass over `levels` levels: up the
/// pyramid from level 1, or down it from the level below the coarsest.
pub(super) fn pyramid_steps(pass: &PassProgram, levels: u32) -> Vec<(u32, u32)> {
    if pass.coarse_to_fine {
        (0..levels.saturating_sub(1))
            .rev()
            .map(|l| (l, l + 1))
            .collect()
    } else {
        (1..levels).map(|l| (l, l - 1)).collect()
    }
}

/// The texture a pyramid level is written into before its copy into the chain `chain`
/// ([`crate::GpuContext::mip_chains_by_copy`]).
pub(super) fn pyramid_level_desc(chain: &TextureDesc, level: u32) -> TextureDesc {
    let (width, height) = chain.level_size(level);
    TextureDesc {
        width,
        height,
        format: chain.format,
        levels: 1,
    }
}

/// The scratch of a separable pyramid step: the coarse level's width, the fine level's
/// height.
pub(super) fn pyramid_rows_desc(chain: &TextureDesc, level: u32, read_level: u32) -> TextureDesc {
    let (width, _) = chain.level_size(level);
    let (_, height) = chain.level_size(read_level);
    TextureDesc {
        width,
        height,
        format: chain.format,
        levels: 1,
    }
}

/// The order a node's passes run in, each with the round of its group (0 outside one):
/// every pass once, in order, except a group's passes, which run as a block `repeat` times.
pub(super) fn pass_schedule(
    passes: &[PassProgram],
    number: impl Fn(&Num) -> f64,
) -> Vec<(usize, u32)> {
    let mut order = Vec::new();
    let mut first = 0;
    while first < passes.len() {
        match &passes[first].group {
            Some(group) => {
                let rounds = number(&group.repeat).round().max(1.0) as u32;
                let end = (first + group.passes as usize).clamp(first + 1, passes.len());
                for round in 0..rounds {
                    order.extend((first..end).map(|pass| (pass, round)));
                }
                first = end;
            }
            None => {
                order.push((first, 0));
                first += 1;
            }
        }
    }
    order
}

/// Copies a pyramid level from the texture it was written into to its place in the chain.
fn record_level_copy(encoder: &mut wgpu::CommandEncoder, copy: &LevelCopy) {
    let (width, height) = copy.to.desc.level_size(copy.level);
    encoder.copy_texture_to_texture(
        wgpu::TexelCopyTextureInfo {
            texture: &copy.from.texture,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        wgpu::TexelCopyTextureInfo {
            texture: &copy.to.texture,
            mip_level: copy.level,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
    );
}
