//! Compute pipelines: one per pass of a node kind, kept by the engine (and by the pipeline
//! cache between runs, where the adapter has one); those an evaluation needs and the engine
//! lacks are built ahead, on several threads.

use std::num::NonZeroU64;
use std::panic::AssertUnwindSafe;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use warpgraph_graph::{Graph, NodeKind, PlannedNode, PortType};

use super::uniforms::uniform_binding_size;
use super::{Engine, EngineError};
use crate::gpu::GpuContext;
use crate::library::{BindingRole, PassProgram, resolve_params};
use crate::pool::wgpu_format;
use crate::shader;

pub(super) struct Pipeline {
    pub(super) pipeline: wgpu::ComputePipeline,
    pub(super) layout: wgpu::BindGroupLayout,
}

/// Which pipeline: the kind's name and revision, and the pass's index.
pub(super) type PipelineKey = (String, u64, usize);

impl Engine {
    /// The pipeline of pass `index` of `kind` (for node `node`, which an error names), built
    /// now if the engine has not built it yet.
    pub(super) fn pipeline(
        &mut self,
        node: &str,
        kind: &NodeKind,
        index: usize,
        pass: &PassProgram,
    ) -> Result<Arc<Pipeline>, EngineError> {
        let key = (kind.name.clone(), kind.revision, index);
        if let Some(p) = self.pipelines.get(&key) {
            return Ok(p.clone());
        }
        let p = Arc::new(build(
            &self.gpu,
            self.pipeline_store.cache(),
            node,
            kind,
            pass,
        )?);
        self.keep_pipeline(key, p.clone());
        Ok(p)
    }

    fn keep_pipeline(&mut self, key: PipelineKey, pipeline: Arc<Pipeline>) {
        // The pipeline cache file lists what it holds by this key: the same in every build.
        let (kind, revision, pass) = &key;
        let flags = [
            u8::from(self.gpu.uniform_level_reads),
            u8::from(self.gpu.hardware_bilinear),
        ];
        self.pipeline_store
            .created(warpgraph_graph::revision::revision([
                kind.as_bytes(),
                &revision.to_le_bytes()[..],
                &(*pass as u64).to_le_bytes()[..],
                &flags[..],
            ]));
        self.pipelines.insert(key, pipeline);
    }

    /// Builds the pipelines that the nodes of `plan` will take and the engine lacks, on as
    /// many threads as there are cores: building one compiles its shader for the device,
    /// about 10 ms on llvmpipe, and the first evaluation of `flow_warp` builds 23 (some 200 ms
    /// on one core). Nodes whose parameters make them identities are left out (they run
    /// nothing). A pipeline that fails is not kept: the recording builds it again, and
    /// reports the error for its node.
    pub(super) fn build_pipelines_ahead(&mut self, graph: &Graph, plan: &[PlannedNode]) {
        let mut jobs: Vec<(PipelineKey, String, Arc<NodeKind>, PassProgram)> = Vec::new();
        for planned in plan {
            let Some(node) = graph.node(&planned.id) else {
                continue;
            };
            let Some(kind) = self.library.kind(&node.kind).cloned() else {
                continue;
            };
            if kind.host.is_some()
                || kind
                    .identity
                    .as_ref()
                    .is_some_and(|i| i.holds(&resolve_params(&kind, node)))
            {
                continue;
            }
            let Some(program) = self.library.program(&kind.name).cloned() else {
                continue;
            };
            for (index, pass) in program.passes.iter().enumerate() {
                let key = (kind.name.clone(), kind.revision, index);
                if !self.pipelines.contains_key(&key) && !jobs.iter().any(|j| j.0 == key) {
                    jobs.push((key, planned.id.clone(), kind.clone(), pass.clone()));
                }
            }
        }
        let threads = std::thread::available_parallelism()
            .map_or(1, |n| n.get())
            .min(8)
            .min(jobs.len());
        if threads < 2 {
            return;
        }
        let next = AtomicUsize::new(0);
        let (gpu, cache) = (&self.gpu, self.pipeline_store.cache());
        let built: Vec<(usize, Pipeline)> = std::thread::scope(|scope| {
            let workers: Vec<_> = (0..threads)
                .map(|_| {
                    scope.spawn(|| {
                        let mut built = Vec::new();
                        loop {
                            let i = next.fetch_add(1, Ordering::Relaxed);
                            let Some((_, node, kind, pass)) = jobs.get(i) else {
                                return built;
                            };
                            // Building ahead only saves time: a build that fails or
                            // panics here is made again, in order, when its node runs,
                            // and reported there.
                            let attempt = std::panic::catch_unwind(AssertUnwindSafe(|| {
                                build(gpu, cache, node, kind, pass)
                            }));
                            if let Ok(Ok(p)) = attempt {
                                built.push((i, p));
                            }
                        }
                    })
                })
                .collect();
            workers
                .into_iter()
                .flat_map(|w| w.join().unwrap_or_default())
                .collect()
        });
        for (i, pipeline) in built {
            self.keep_pipeline(jobs[i].0.clone(), Arc::new(pipeline));
        }
    }
}

/// Builds the pipeline of `pass` of `kind` on `gpu`, through the pipeline `cache` if there
/// is one; an error names `node`.
fn build(
    gpu: &GpuContext,
    cache: Option<&wgpu::PipelineCache>,
    node: &str,
    kind: &NodeKind,
    pass: &PassProgram,
) -> Result<Pipeline, EngineError> {
    let device = &gpu.device;
    let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(&pass.label),
        source: wgpu::ShaderSource::Wgsl(shader::with_stored_formats(
            &pass.source.text,
            &gpu.formats.substitutions(),
        )),
    });
    let entries: Vec<wgpu::BindGroupLayoutEntry> = pass
        .bindings
        .iter()
        .map(|b| wgpu::BindGroupLayoutEntry {
            binding: b.binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: match &b.role {
                BindingRole::Read { .. } => wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Float {
                        filterable: gpu.hardware_bilinear,
                    },
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
                BindingRole::Write { texture } => wgpu::BindingType::StorageTexture {
                    access: wgpu::StorageTextureAccess::WriteOnly,
                    format: wgpu_format(
                        gpu.formats.stored(
                            kind.texture_type(texture)
                                .and_then(PortType::storage_format)
                                .expect("checked by the library"),
                        ),
                    ),
                    view_dimension: wgpu::TextureViewDimension::D2,
                },
                BindingRole::Sampler => wgpu::BindingType::Sampler(if gpu.hardware_bilinear {
                    wgpu::SamplerBindingType::Filtering
                } else {
                    wgpu::SamplerBindingType::NonFiltering
                }),
                BindingRole::Params(layout) | BindingRole::PassInfo(layout) => {
                    wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: NonZeroU64::new(uniform_binding_size(layout) as u64),
                    }
                }
            },
            count: None,
        })
        .collect();
    let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some(&pass.label),
        entries: &entries,
    });
    let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(&pass.label),
        bind_group_layouts: &[Some(&layout)],
        immediate_size: 0,
    });
    let mut constants: Vec<(&str, f64)> = pass
        .constants
        .iter()
        .map(|(k, v)| (k.as_str(), *v))
        .collect();
    if pass.reads_levels_uniformly && gpu.uniform_level_reads {
        constants.push((crate::library::UNIFORM_LEVEL_READS, 1.0));
    }
    if pass.may_filter_in_hardware && gpu.hardware_bilinear {
        constants.push((crate::library::HARDWARE_BILINEAR, 1.0));
    }
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(&pass.label),
        layout: Some(&pipeline_layout),
        module: &module,
        entry_point: Some(&pass.entry),
        compilation_options: wgpu::PipelineCompilationOptions {
            constants: &constants,
            ..Default::default()
        },
        cache,
    });
    if let Some(error) = pollster::block_on(scope.pop()) {
        return Err(EngineError::Pipeline {
            node: node.to_string(),
            kind: kind.name.clone(),
            message: error.to_string(),
        });
    }
    Ok(Pipeline { pipeline, layout })
}
