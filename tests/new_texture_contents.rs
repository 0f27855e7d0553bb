//! Nothing reads a texel no pass wrote: a texture the pool hands out again holds what its
//! last user left, and new ones are not zero-filled by default ([`NewTextures`]). The `nan`
//! setting makes every texture a node is given a new one filled with NaN, so that a texel read
//! before any pass wrote it shows: every standard node kind gives, that way and by default,
//! exactly what it gives on zero-filled textures.

use std::path::PathBuf;
use std::sync::Arc;

use warpgraph_graph::StorageFormat;
use warpgraph_runtime::gpu::NewTextures;
use warpgraph_runtime::testing::{checkout, project_library};
use warpgraph_runtime::{AdapterRequest, Engine, GpuContext, ImageData, LibraryPaths, NodeLibrary};

use warpgraph_tests::{run_single_node, test_pattern};

/// A Vulkan device whose new textures hold what `new_textures` says.
fn device(new_textures: NewTextures) -> Option<Arc<GpuContext>> {
    let request = AdapterRequest {
        backends: Some("vulkan".into()),
        needs: project_library().needs(),
        new_textures: Some(new_textures),
        ..AdapterRequest::default()
    };
    GpuContext::new(&request)
        .map_err(|e| eprintln!("no Vulkan device: {e}"))
        .ok()
}

/// Whether new textures of every format hold `contents` on `gpu`: NaN needs a device that
/// renders to the format, leaving them unfilled a backend that allows it; llvmpipe through
/// Vulkan does both.
fn every_format_holds(gpu: &GpuContext, contents: NewTextures) -> bool {
    let all = StorageFormat::ALL
        .iter()
        .all(|f| gpu.new_texture_contents(gpu.formats.stored(*f)) == contents);
    assert!(
        all || !gpu.chosen.name.contains("llvmpipe"),
        "llvmpipe through Vulkan gives {contents:?} textures of every format"
    );
    all
}

/// A device whose new textures are NaN-filled and one whose are zero-filled; `None`, with a
/// note, where there is no Vulkan adapter or it cannot fill every float format with NaN.
fn nan_and_zero_devices() -> Option<(Arc<GpuContext>, Arc<GpuContext>)> {
    let (Some(nan), Some(zero)) = (device(NewTextures::Nan), device(NewTextures::Zero)) else {
        eprintln!("skipped: needs a Vulkan adapter");
        return None;
    };
    if !every_format_holds(&nan, NewTextures::Nan) {
        eprintln!(
            "skipped: {} cannot render to every float format",
            nan.chosen
        );
        return None;
    }
    Some((nan, zero))
}

/// Bit for bit, NaN matching NaN.
fn same_values(a: &ImageData, b: &ImageData) -> bool {
    (a.width, a.height, a.channels) == (b.width, b.height, b.channels)
        && a.pixels
            .iter()
            .zip(&b.pixels)
            .all(|(x, y)| x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan()))
}

#[test]
fn no_standard_node_kind_reads_a_texel_no_pass_wrote() {
    let Some((nan, zero)) = nan_and_zero_devices() else {
        return;
    };
    let library = project_library();
    let mut nan_engine = Engine::new(nan, library.clone());
    let mut zero_engine = Engine::new(zero, library.clone());
    // The default: textures as their memory holds them, where the backend allows it.
    let unfilled = device(NewTextures::default())
        .filter(|gpu| every_format_holds(gpu, NewTextures::Undefined));
    let mut unfilled_engine = unfilled.map(|gpu| Engine::new(gpu, library.clone()));
    // Every input fed the same smooth pattern, small enough for a software renderer and
    // large enough for pyramids of several levels.
    let image = test_pattern(96, 64);
    let mut checked = Vec::new();
    let mut failures = Vec::new();
    for kind in library.catalog().iter() {
        if kind.host.is_some() || kind.group.is_some() {
            continue;
        }
        let inputs: Vec<(&str, ImageData)> = kind
            .inputs
            .iter()
            .map(|port| (port.name.as_str(), image.clone()))
            .collect();
        let outputs: Vec<&str> = kind.outputs.iter().map(|o| o.name.as_str()).collect();
        let poisoned = run_single_node(&mut nan_engine, &kind.name, "", &inputs, &outputs);
        let zeroed = run_single_node(&mut zero_engine, &kind.name, "", &inputs, &outputs);
        for ((name, a), b) in outputs.iter().zip(&poisoned).zip(&zeroed) {
            if !same_values(a, b) {
                let nans = a.pixels.iter().filter(|v| v.is_nan()).count();
                failures.push(format!(
                    "{}.{name}: differs on NaN-filled textures ({nans} NaN values)",
                    kind.name
                ));
            }
        }
        if let Some(engine) = unfilled_engine.as_mut() {
            let left = run_single_node(engine, &kind.name, "", &inputs, &outputs);
            for ((name, a), b) in outputs.iter().zip(&left).zip(&zeroed) {
                if !same_values(a, b) {
                    failures.push(format!(
                        "{}.{name}: differs on unfilled textures",
                        kind.name
                    ));
                }
            }
        }
        checked.push(kind.name.clone());
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    // Every kind with GPU passes was run (36 kinds, of which 7 read files or write them and
    // 6 carry frames: host kinds).
    assert!(checked.len() >= 28, "only {checked:?}");
    eprintln!("{} kinds checked: {}", checked.len(), checked.join(", "));
}

const WRITES_HALF_RON: &str = r#"(
    name: "writes_half",
    category: "Test",
    inputs: [(name: "input", type: Color)],
    outputs: [
        (name: "color", type: Color, size: Like("input")),
        (name: "warp", type: Warp, size: Like("input")),
        (name: "scalar", type: Scalar, size: Like("input")),
    ],
    passes: [(shader: "writes_half.wgsl")],
)"#;

const WRITES_HALF_WGSL: &str = r#"// A broken node: it writes the even columns of its outputs only.
#include "lib/sampling.wgsl"

@group(0) @binding(0) var input: texture_2d<f32>;
@group(0) @binding(1) var color: texture_storage_2d<rgba32float, write>;
@group(0) @binding(2) var warp: texture_storage_2d<rg32float, write>;
@group(0) @binding(3) var scalar: texture_storage_2d<r32float, write>;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if !inside(id, textureDimensions(color)) || id.x % 2u == 1u {
        return;
    }
    let p = vec2<i32>(id.xy);
    let v = textureLoad(input, p, 0);
    textureStore(color, p, v);
    textureStore(warp, p, v);
    textureStore(scalar, p, v);
}
"#;

/// A library with the broken `writes_half` kind added from a folder, as a user adds one.
fn library_with_broken_node() -> (Arc<NodeLibrary>, PathBuf) {
    let dir = std::env::temp_dir().join(format!(
        "warpgraph-new-texture-contents-{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("writes_half.ron"), WRITES_HALF_RON).unwrap();
    std::fs::write(dir.join("writes_half.wgsl"), WRITES_HALF_WGSL).unwrap();
    let mut paths = LibraryPaths::project(&checkout());
    paths.add_node_dir(dir.clone());
    (Arc::new(NodeLibrary::load(&paths)), dir)
}

#[test]
fn the_nan_setting_shows_a_node_that_leaves_texels_unwritten() {
    let Some((nan, zero)) = nan_and_zero_devices() else {
        return;
    };
    let (library, dir) = library_with_broken_node();
    let image = test_pattern(16, 8);
    let inputs = [("input", image.clone())];
    let outputs = ["color", "warp", "scalar"];
    let read = |gpu: Arc<GpuContext>| {
        let mut engine = Engine::new(gpu, library.clone());
        run_single_node(&mut engine, "writes_half", "", &inputs, &outputs)
    };
    let poisoned = read(nan);
    let zeroed = read(zero);
    std::fs::remove_dir_all(&dir).unwrap();
    for ((name, poisoned), zeroed) in outputs.iter().zip(&poisoned).zip(&zeroed) {
        let c = poisoned.channels;
        for y in 0..image.height {
            for x in 0..image.width {
                let i = (y * image.width + x) as usize;
                let written = &image.pixels[i * 4..i * 4 + c];
                let (p, z) = (
                    &poisoned.pixels[i * c..(i + 1) * c],
                    &zeroed.pixels[i * c..(i + 1) * c],
                );
                if x % 2 == 0 {
                    assert_eq!((p, z), (written, written), "{name} ({x}, {y})");
                } else {
                    assert!(
                        p.iter().all(|v| v.is_nan()),
                        "{name} ({x}, {y}) was never written: NaN expected, got {p:?}"
                    );
                    assert!(
                        z.iter().all(|v| *v == 0.0),
                        "{name} ({x}, {y}): zeros expected, got {z:?}"
                    );
                }
            }
        }
    }
}
