//! Uniform blocks: node parameters and pass information laid out as naga reflected them.

use std::collections::BTreeMap;

use warpgraph_graph::{NodeKind, ParamKind, ParamValue};

use crate::shader::{UniformLayout, UniformType};

use super::record::BoundResource;

/// Uniform bindings are sized in whole 16-byte rows, as WGSL's uniform layout rules expect.
pub(super) fn uniform_binding_size(layout: &UniformLayout) -> u32 {
    layout.size.max(4).div_ceil(16) * 16
}

pub(super) fn push_uniform(arena: &mut Vec<u8>, block: &[u8], alignment: u32) -> BoundResource {
    let offset = (arena.len() as u32).div_ceil(alignment) * alignment;
    arena.resize(offset as usize, 0);
    arena.extend_from_slice(block);
    BoundResource::Uniform {
        offset,
        size: block.len() as u32,
    }
}

pub(super) fn write_member(block: &mut [u8], offset: u32, ty: UniformType, values: &[f64]) {
    let o = offset as usize;
    let put = |block: &mut [u8], i: usize, bytes: [u8; 4]| {
        block[o + 4 * i..o + 4 * i + 4].copy_from_slice(&bytes)
    };
    match ty {
        UniformType::F32 | UniformType::Vec2F32 | UniformType::Vec4F32 => {
            for (i, v) in values.iter().enumerate() {
                put(block, i, (*v as f32).to_le_bytes());
            }
        }
        UniformType::I32 => put(block, 0, (values[0] as i32).to_le_bytes()),
        UniformType::U32 => put(block, 0, (values[0].max(0.0) as u32).to_le_bytes()),
    }
}

pub(super) fn params_block(
    layout: &UniformLayout,
    kind: &NodeKind,
    params: &BTreeMap<String, ParamValue>,
) -> Vec<u8> {
    let mut block = vec![0u8; uniform_binding_size(layout) as usize];
    for m in &layout.members {
        let (Some(ty), Some(value)) = (m.ty, params.get(&m.name)) else {
            continue;
        };
        let values: Vec<f64> = match value {
            ParamValue::Float(v) => vec![*v],
            ParamValue::Int(v) => vec![*v as f64],
            ParamValue::Bool(v) => vec![if *v { 1.0 } else { 0.0 }],
            ParamValue::Enum(v) => {
                let index = match kind.param(&m.name).map(|p| &p.value) {
                    Some(ParamKind::Enum { choices, .. }) => {
                        choices.iter().position(|c| c == v).unwrap_or(0)
                    }
                    _ => 0,
                };
                vec![index as f64]
            }
            ParamValue::Vec2(v) => v.to_vec(),
            ParamValue::Vec4(v) | ParamValue::Color(v) => v.to_vec(),
            ParamValue::Path(_) => continue,
        };
        write_member(&mut block, m.offset, ty, &values);
    }
    block
}

pub(super) struct PassInfoValues {
    pub(super) iteration: u32,
    pub(super) iterations: u32,
    pub(super) group_iteration: u32,
    pub(super) level: u32,
    pub(super) levels: u32,
    pub(super) connected: u32,
}

pub(super) fn pass_info_block(layout: &UniformLayout, info: &PassInfoValues) -> Vec<u8> {
    let mut block = vec![0u8; uniform_binding_size(layout) as usize];
    for m in &layout.members {
        let v = match m.name.as_str() {
            "iteration" => info.iteration,
            "iterations" => info.iterations,
            "group_iteration" => info.group_iteration,
            "level" => info.level,
            "levels" => info.levels,
            "connected" => info.connected,
            _ => continue,
        };
        write_member(&mut block, m.offset, UniformType::U32, &[v as f64]);
    }
    block
}
