//! What an evaluation needs in textures, whatever the budget: the figure a refusal gives.
//!
//! The pool refuses the first texture the budget has no room for, and what is held then
//! depends on the budget (a smaller one stops at an earlier texture). The estimate instead
//! follows the whole plan without making a texture: each planned node's outputs,
//! temporaries and pass scratch, from the rules the recording applies (`texture_desc`, the
//! pyramid and ping-pong helpers), on top of the outputs the engine holds, each transient
//! output let go after its last reader. It is what the textures would hold at their peak
//! with no budget at all, which the tests check against the pool's own peak.

use std::collections::{BTreeMap, BTreeSet, HashMap, HashSet};

use warpgraph_graph::{Graph, HostKind, ParamValue, Plan, PortRef};

use super::Engine;
use super::record::{
    last_use, pass_schedule, plan_positions, pyramid_level_desc, pyramid_rows_desc, pyramid_steps,
};
use crate::library::{BindingRole, KindProgram, resolve_params};
use crate::pool::TextureDesc;

impl Engine {
    /// The most bytes of textures an evaluation of `plan` over `graph` holds at once. A
    /// node whose sizes cannot be known without running (after an image input not read yet)
    /// is left out, so the figure is then a lower bound.
    pub(super) fn texture_peak(
        &self,
        graph: &Graph,
        plan: &Plan,
        transient: &BTreeSet<PortRef>,
    ) -> u64 {
        let position = plan_positions(plan);
        // What the nodes that do not run hold, each texture once (an identity node's
        // output is its input's texture).
        let mut descs: HashMap<PortRef, TextureDesc> = HashMap::new();
        let mut counted: HashSet<u64> = HashSet::new();
        let mut in_use: u64 = 0;
        for (node, outputs) in &self.outputs {
            if position.contains_key(node.as_str()) {
                continue;
            }
            for (port, texture) in outputs {
                descs.insert(PortRef::new(node, port), texture.desc);
                if counted.insert(texture.id) {
                    in_use += texture.desc.bytes();
                }
            }
        }
        // After which node each transient output goes: its last reader in the plan.
        let mut goes_after: HashMap<usize, Vec<PortRef>> = HashMap::new();
        for port in transient {
            if let Some(last) = last_use(graph, &position, port) {
                goes_after.entry(last).or_default().push(port.clone());
            }
        }
        // Ports whose bytes this estimate counts, and so takes off when they go.
        let mut owned: HashMap<PortRef, u64> = descs
            .iter()
            .filter(|(port, _)| transient.contains(*port))
            .map(|(port, desc)| (port.clone(), desc.bytes()))
            .collect();
        let mut peak = in_use;
        for (index, planned) in plan.run.iter().enumerate() {
            let (made, scratch) = self
                .node_textures(graph, &planned.id, &mut descs)
                .unwrap_or_default();
            for (port, desc) in &made {
                let port = PortRef::new(&planned.id, port);
                in_use += desc.bytes();
                owned.insert(port.clone(), desc.bytes());
                descs.insert(port, *desc);
            }
            let scratch_bytes: u64 = scratch.iter().map(TextureDesc::bytes).sum();
            peak = peak.max(in_use + scratch_bytes);
            for port in goes_after.remove(&index).unwrap_or_default() {
                in_use -= owned.remove(&port).unwrap_or(0);
            }
        }
        peak
    }

    /// The outputs a planned node makes (by port) and the scratch it takes while it runs
    /// (temporaries, pass scratch), from the sizes of its inputs in `descs`; an identity
    /// node's output goes straight into `descs`. `None` where a size is not known.
    #[allow(clippy::type_complexity)]
    fn node_textures(
        &self,
        graph: &Graph,
        id: &str,
        descs: &mut HashMap<PortRef, TextureDesc>,
    ) -> Option<(Vec<(String, TextureDesc)>, Vec<TextureDesc>)> {
        let node = graph.node(id)?;
        let kind = self.library.kind(&node.kind)?;
        let params = resolve_params(kind, node);
        let source_of = |descs: &HashMap<PortRef, TextureDesc>, input: &str| {
            graph
                .edges
                .iter()
                .find(|e| e.to.node == id && e.to.port == input)
                .and_then(|e| descs.get(&e.from).copied())
        };
        let mut made: Vec<(String, TextureDesc)> = Vec::new();
        let mut scratch: Vec<TextureDesc> = Vec::new();
        match kind.host {
            Some(HostKind::ImageInput) => {
                let output = kind.outputs.first()?;
                let format = output.ty.storage_format()?;
                made.push((
                    output.name.clone(),
                    self.input_desc(id, &output.name, format)?,
                ));
            }
            Some(HostKind::Previous) => {
                let output = &kind.outputs.first()?.name;
                let like = kind.inputs.iter().find_map(|i| source_of(descs, &i.name))?;
                made.push((output.clone(), like));
            }
            Some(HostKind::ImageOutput) => {}
            None => {
                let identity = kind
                    .identity
                    .as_ref()
                    .filter(|i| i.holds(&params))
                    .and_then(|i| source_of(descs, &i.input).filter(|d| d.levels == 1));
                if let (Some(desc), Some(output)) = (identity, kind.outputs.first()) {
                    // The input's texture passed on: no bytes of its own.
                    descs.insert(PortRef::new(id, &output.name), desc);
                    return Some((made, scratch));
                }
                let mut sizes: HashMap<String, TextureDesc> = HashMap::new();
                for input in &kind.inputs {
                    if let Some(desc) = source_of(descs, &input.name) {
                        sizes.insert(input.name.clone(), desc);
                    }
                }
                for (is_output, spec) in kind
                    .outputs
                    .iter()
                    .map(|s| (true, s))
                    .chain(kind.temporaries.iter().map(|s| (false, s)))
                {
                    let size_of = |name: &str| sizes.get(name).map(|d| (d.width, d.height));
                    // A size rule on a texture of unknown size: nothing to say.
                    match &spec.size {
                        Some(warpgraph_graph::SizeRule::Like(other))
                        | Some(warpgraph_graph::SizeRule::Scaled { like: other, .. }) => {
                            size_of(other)?;
                        }
                        _ => {}
                    }
                    let desc = self.texture_desc(id, spec, &params, size_of).ok()?;
                    sizes.insert(spec.name.clone(), desc);
                    if is_output {
                        made.push((spec.name.clone(), desc));
                    } else {
                        scratch.push(desc);
                    }
                }
                let program = self.library.program(&kind.name)?;
                scratch.extend(self.pass_scratch(program, &params, &sizes));
            }
        }
        Some((made, scratch))
    }

    /// The texture an image-input node's image takes: the one it has, else its image's (in
    /// `format`, the port's).
    fn input_desc(
        &self,
        id: &str,
        port: &str,
        format: warpgraph_graph::StorageFormat,
    ) -> Option<TextureDesc> {
        if let Some(texture) = self.outputs.get(id).and_then(|o| o.get(port)) {
            return Some(texture.desc);
        }
        if warpgraph_graph::proxy::full_id(id).is_some() {
            // A proxy's image is reduced; its size is known once it ran.
            return None;
        }
        let slot = self.images.get(id)?;
        let image = slot
            .provided
            .clone()
            .or_else(|| slot.decoded.as_ref().map(|(_, image, _)| image.clone()))?;
        Some(TextureDesc {
            width: image.width,
            height: image.height,
            format: self.gpu.formats.stored(format),
            levels: 1,
        })
    }

    /// The textures a node's passes take beside its outputs and temporaries, as the
    /// recording takes them: a ping-pong pass's spare, pyramid levels written by copy, the
    /// rows of separable pyramid steps.
    fn pass_scratch(
        &self,
        program: &KindProgram,
        params: &BTreeMap<String, ParamValue>,
        textures: &HashMap<String, TextureDesc>,
    ) -> Vec<TextureDesc> {
        let number = |num: &warpgraph_graph::Num| -> f64 {
            num.value(|name| params.get(name).and_then(ParamValue::as_f64).unwrap_or(0.0))
        };
        let mut levels_made: HashSet<(usize, u32)> = HashSet::new();
        let mut spares_made: HashSet<usize> = HashSet::new();
        let mut scratch = Vec::new();
        for (index, _) in pass_schedule(&program.passes, number) {
            let pass = &program.passes[index];
            let iterations = pass
                .repeat
                .as_ref()
                .map_or(1, |n| number(n).round().max(1.0) as u32);
            if let Some(chain) = pass.mip_chain.as_ref().and_then(|c| textures.get(c)) {
                for (level, read_level) in pyramid_steps(pass, chain.levels) {
                    if self.gpu.mip_chains_by_copy && levels_made.insert((index, level)) {
                        scratch.push(pyramid_level_desc(chain, level));
                    }
                    if pass.separable {
                        scratch.push(pyramid_rows_desc(chain, level, read_level));
                    }
                }
            } else if let Some((_, write)) = pass.ping_pong
                && iterations > 1
                && spares_made.insert(index)
                && let BindingRole::Write { texture } = &pass.bindings[write].role
                && let Some(desc) = textures.get(texture)
            {
                scratch.push(*desc);
            }
        }
        scratch
    }
}
