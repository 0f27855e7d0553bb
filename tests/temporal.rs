//! Temporal coherence: previous-frame nodes in the engine, and `graphs/flow_warp_video.ron`
//! against per-frame processing (`graphs/flow_warp.ron`) on synthetic sequences whose
//! motion is known exactly.
//!
//! Flicker is the mean absolute difference between consecutive outputs after compensating
//! the known motion (the previous output resampled, in f64, where each pixel was), minus
//! the same for the inputs: what processing adds. Strength is the mean length of the
//! displacement. `cargo test --test temporal figures -- --ignored --nocapture` prints the
//! figures of docs/ALGORITHM-NOTES.md (560x360 crops of the photograph).

use std::path::Path;

use warpgraph_graph::{Graph, PortRef};
use warpgraph_runtime::testing::{checkout, project_engine};
use warpgraph_runtime::{Engine, ImageData, Request};
use warpgraph_tests::reference::bilinear;

/// How frame `t` sees the source: source = centre + R(t rotation) (x - frame centre) +
/// t shift.
#[derive(Clone, Copy)]
struct Motion {
    shift: [f64; 2],
    /// Radians a frame.
    rotation: f64,
}

impl Motion {
    fn source_of(&self, t: f64, x: [f64; 2], frame: [f64; 2], centre: [f64; 2]) -> [f64; 2] {
        let (s, c) = (self.rotation * t).sin_cos();
        let d = [x[0] - frame[0], x[1] - frame[1]];
        [
            centre[0] + c * d[0] - s * d[1] + self.shift[0] * t,
            centre[1] + s * d[0] + c * d[1] + self.shift[1] * t,
        ]
    }

    /// Where the source point seen at `x` in frame `t` was in frame `t - 1`.
    fn previous_position(
        &self,
        t: f64,
        x: [f64; 2],
        frame: [f64; 2],
        centre: [f64; 2],
    ) -> [f64; 2] {
        let s = self.source_of(t, x, frame, centre);
        let back = [
            s[0] - centre[0] - self.shift[0] * (t - 1.0),
            s[1] - centre[1] - self.shift[1] * (t - 1.0),
        ];
        let (sn, cs) = (-self.rotation * (t - 1.0)).sin_cos();
        [
            frame[0] + cs * back[0] - sn * back[1],
            frame[1] + sn * back[0] + cs * back[1],
        ]
    }
}

/// A deterministic normal deviate stream (xorshift and Box-Muller).
struct Noise(u64);

impl Noise {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        ((self.0 >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    fn normal(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// `count` frames of `width` x `height` seen in `source` under `motion`, with Gaussian noise
/// of `sigma` (linear units) added.
fn sequence(
    source: &ImageData,
    width: u32,
    height: u32,
    count: usize,
    motion: Motion,
    sigma: f64,
) -> Vec<ImageData> {
    let centre = [source.width as f64 / 2.0, source.height as f64 / 2.0];
    let frame = [width as f64 / 2.0, height as f64 / 2.0];
    let mut noise = Noise(0x9e37_79b9_7f4a_7c15);
    (0..count)
        .map(|t| {
            ImageData::from_fn(width, height, 4, |x, y| {
                let s = motion.source_of(t as f64, [x as f64 + 0.5, y as f64 + 0.5], frame, centre);
                let v = bilinear(source, s[0], s[1]);
                let mut n = || (sigma * noise.normal()) as f32;
                [v[0] + n(), v[1] + n(), v[2] + n(), 1.0]
            })
        })
        .collect()
}

fn shipped(name: &str) -> Engine {
    let path = checkout().join("graphs").join(name);
    let mut engine = project_engine();
    engine.set_graph(
        Graph::load(&path).expect("shipped graph"),
        path.parent().expect("folder"),
    );
    engine
}

/// Every frame through `graph`, as a sequence (consecutive frames): the results and the
/// displacements.
fn process(
    graph: &str,
    frames: &[ImageData],
    sets: &[(&str, &str)],
) -> Vec<(ImageData, ImageData)> {
    let mut engine = shipped(graph);
    for (name, value) in sets {
        engine.set_param_text(name, value).expect("parameter");
    }
    let result: PortRef = engine.output_port("result").unwrap();
    let displacement: PortRef = engine.output_port("displacement").unwrap();
    frames
        .iter()
        .enumerate()
        .map(|(t, frame)| {
            engine.set_frame(Some(t as i64)).unwrap();
            engine.set_image("image", frame.clone());
            let mut report = engine
                .evaluate(&Request {
                    read: vec![result.clone(), displacement.clone()],
                    ..Request::default()
                })
                .unwrap_or_else(|e| panic!("{graph}, frame {t}: {e}"));
            (
                report.images.remove(&result).unwrap(),
                report.images.remove(&displacement).unwrap(),
            )
        })
        .collect()
}

/// The mean of `difference(now, then)` over consecutive frames, `then` being the previous
/// frame resampled (f64 bilinear) where each pixel was, over pixels `margin` or more from
/// the border.
fn compensated_mean(
    frames: &[&ImageData],
    motion: Motion,
    centre: [f64; 2],
    margin: u32,
    difference: impl Fn([f32; 4], [f32; 4]) -> f64,
) -> f64 {
    let (w, h) = (frames[0].width, frames[0].height);
    let frame = [w as f64 / 2.0, h as f64 / 2.0];
    let mut sum = 0.0;
    let mut n = 0usize;
    for t in 1..frames.len() {
        for y in margin..h - margin {
            for x in margin..w - margin {
                let before = motion.previous_position(
                    t as f64,
                    [x as f64 + 0.5, y as f64 + 0.5],
                    frame,
                    centre,
                );
                sum += difference(
                    frames[t].get(x, y),
                    bilinear(frames[t - 1], before[0], before[1]),
                );
                n += 1;
            }
        }
    }
    sum / n as f64
}

/// Mean absolute difference between consecutive frames after motion compensation, over the
/// colour channels.
fn flicker(frames: &[&ImageData], motion: Motion, centre: [f64; 2], margin: u32) -> f64 {
    compensated_mean(frames, motion, centre, margin, |now, then| {
        (0..3).map(|c| (now[c] - then[c]).abs() as f64).sum::<f64>() / 3.0
    })
}

/// [`flicker`] of a displacement field: how much the warp itself jitters from frame to
/// frame beyond the motion (pixels).
fn jitter(fields: &[&ImageData], motion: Motion, centre: [f64; 2], margin: u32) -> f64 {
    compensated_mean(fields, motion, centre, margin, |now, then| {
        ((now[0] - then[0]) as f64).hypot((now[1] - then[1]) as f64)
    })
}

fn strength(displacements: &[&ImageData]) -> f64 {
    let mut sum = 0.0;
    let mut n = 0usize;
    for d in displacements {
        for p in d.pixels.chunks_exact(2) {
            sum += ((p[0] as f64).powi(2) + (p[1] as f64).powi(2)).sqrt();
            n += 1;
        }
    }
    sum / n as f64
}

struct Figures {
    input_flicker: f64,
    per_frame: f64,
    temporal: f64,
    per_frame_strength: f64,
    temporal_strength: f64,
    per_frame_jitter: f64,
    temporal_jitter: f64,
}

/// Per-frame and temporal processing with `sets` on both graphs, and `video_sets` on the
/// video graph too.
fn measure(
    frames: &[ImageData],
    motion: Motion,
    centre: [f64; 2],
    sets: &[(&str, &str)],
    video_sets: &[(&str, &str)],
) -> Figures {
    let margin = 12;
    let alone = process("flow_warp.ron", frames, sets);
    let all: Vec<(&str, &str)> = sets.iter().chain(video_sets).copied().collect();
    let coherent = process("flow_warp_video.ron", frames, &all);
    let inputs: Vec<&ImageData> = frames.iter().collect();
    let input_flicker = flicker(&inputs, motion, centre, margin);
    let of = |runs: &[(ImageData, ImageData)]| {
        let results: Vec<&ImageData> = runs.iter().map(|(r, _)| r).collect();
        let displacements: Vec<&ImageData> = runs.iter().map(|(_, d)| d).collect();
        (
            flicker(&results, motion, centre, margin) - input_flicker,
            strength(&displacements),
            jitter(&displacements, motion, centre, margin),
        )
    };
    let (per_frame, per_frame_strength, per_frame_jitter) = of(&alone);
    let (temporal, temporal_strength, temporal_jitter) = of(&coherent);
    Figures {
        input_flicker,
        per_frame,
        temporal,
        per_frame_strength,
        temporal_strength,
        per_frame_jitter,
        temporal_jitter,
    }
}

fn photograph() -> ImageData {
    warpgraph_runtime::image_io::load_image(
        &checkout().join("samples/coffee.png"),
        warpgraph_graph::PortType::Color,
        warpgraph_runtime::image_io::Encoding::Srgb,
    )
    .unwrap()
}

const DRIFT: Motion = Motion {
    shift: [0.37, 0.21],
    rotation: 0.1 * std::f64::consts::PI / 180.0,
};

fn report(what: &str, f: &Figures) {
    println!(
        "{what}: input flicker {:.5}; added flicker per-frame {:.5}, temporal {:.5} ({:.2}x); \
         mean displacement per-frame {:.4} px, temporal {:.4} px ({:+.1} %); \
         displacement jitter per-frame {:.4} px, temporal {:.4} px ({:.2}x)",
        f.input_flicker,
        f.per_frame,
        f.temporal,
        f.temporal / f.per_frame,
        f.per_frame_strength,
        f.temporal_strength,
        100.0 * (f.temporal_strength / f.per_frame_strength - 1.0),
        f.per_frame_jitter,
        f.temporal_jitter,
        f.temporal_jitter / f.per_frame_jitter
    );
}

/// The direction of the effect on a small drifting, rotating, noisy sequence: the video
/// graph flickers less than per-frame processing, and warps about as strongly.
#[test]
fn the_video_graph_flickers_less_than_per_frame_processing_at_the_same_strength() {
    let photo = photograph();
    let frames = sequence(&photo, 128, 96, 6, DRIFT, 0.002);
    let centre = [photo.width as f64 / 2.0, photo.height as f64 / 2.0];
    let f = measure(&frames, DRIFT, centre, &[("alpha", "-1")], &[]);
    report("128x96, 6 frames", &f);
    // Measured here: per-frame processing adds 0.00049 to the inputs' flicker, the video
    // graph -0.00014; the displacement jitters 0.146 px a frame alone, 0.059 px coherent;
    // the mean displacement differs by 0.2 %.
    assert!(
        f.per_frame > 0.0003,
        "per-frame processing adds flicker: {:.5}",
        f.per_frame
    );
    assert!(
        f.temporal < 0.5 * f.per_frame,
        "temporal {:.5} against per-frame {:.5}",
        f.temporal,
        f.per_frame
    );
    let jitter = f.temporal_jitter / f.per_frame_jitter;
    assert!(jitter < 0.5, "displacement jitter ratio {jitter}");
    let ratio = f.temporal_strength / f.per_frame_strength;
    assert!((0.97..=1.03).contains(&ratio), "strength ratio {ratio}");
}

/// The figures for the docs, at the photograph's size (slow on a CPU adapter).
#[test]
#[ignore = "prints the documented figures; minutes on llvmpipe"]
fn figures_at_full_size() {
    let photo = photograph();
    let centre = [photo.width as f64 / 2.0, photo.height as f64 / 2.0];
    let frames = sequence(&photo, 560, 360, 12, DRIFT, 0.002);
    let f = measure(&frames, DRIFT, centre, &[("alpha", "-1")], &[]);
    report("photograph, 560x360, 12 frames, drift and rotation", &f);
    for blend in ["0.5", "0.9"] {
        let f = measure(
            &frames,
            DRIFT,
            centre,
            &[("alpha", "-1")],
            &[("temporal", blend)],
        );
        report(&format!("  with temporal = {blend}"), &f);
    }
    let f = measure(&frames, DRIFT, centre, &[("alpha", "1")], &[]);
    report("  alpha = +1", &f);

    // The synthetic object under a light turning 3 degrees a frame: nothing moves, the
    // shading does.
    let mut object = shipped("synthetic_object.ron");
    let rendered = engine_output(&object, "rendered");
    let mut noise = Noise(7);
    let frames: Vec<ImageData> = (0..12)
        .map(|t| {
            let azimuth = (230.0 + 3.0 * t as f64).to_radians();
            let light = format!("{},{},0.65,0", 0.78 * azimuth.cos(), 0.78 * azimuth.sin());
            object.set_param_text("matcap.light", &light).unwrap();
            let mut image = warpgraph_tests::read_port(&mut object, &rendered);
            for (i, v) in image.pixels.iter_mut().enumerate() {
                if i % 4 != 3 {
                    *v += (0.002 * noise.normal()) as f32;
                }
            }
            image
        })
        .collect();
    let still = Motion {
        shift: [0.0, 0.0],
        rotation: 0.0,
    };
    let f = measure(&frames, still, [128.0, 96.0], &[("alpha", "-1")], &[]);
    report("synthetic object, 256x192, 12 frames, moving light", &f);
}

/// `docs/images/temporal_strip.png`: `cargo test --test temporal strip -- --ignored`.
#[test]
#[ignore = "writes the strip of the docs"]
fn strip_for_the_docs() {
    let frames = sequence(&photograph(), 560, 360, 10, DRIFT, 0.002);
    strip(&frames, &checkout().join("docs/images/temporal_strip.png"));
}

/// Four consecutive frames side by side (a crop): the inputs, the per-frame and the video
/// results, and how much each one's displacement changed from the frame before beyond the
/// motion (its length, grey, 1 px white).
fn strip(frames: &[ImageData], path: &Path) {
    let alone = process("flow_warp.ron", frames, &[("alpha", "-1")]);
    let coherent = process("flow_warp_video.ron", frames, &[("alpha", "-1")]);
    let (x0, y0, w, h) = (220u32, 110u32, 160u32, 120u32);
    let columns = 6..10;
    let photo = photograph();
    let centre = [photo.width as f64 / 2.0, photo.height as f64 / 2.0];
    let frame_centre = [frames[0].width as f64 / 2.0, frames[0].height as f64 / 2.0];
    let change = |now: &ImageData, then: &ImageData, t: usize, x: u32, y: u32| {
        let before = DRIFT.previous_position(
            t as f64,
            [x as f64 + 0.5, y as f64 + 0.5],
            frame_centre,
            centre,
        );
        let a = now.get(x, y);
        let b = bilinear(then, before[0], before[1]);
        let d = (a[0] - b[0]).hypot(a[1] - b[1]).min(1.0);
        [d, d, d, 1.0]
    };
    let rows = 5;
    let image = ImageData::from_fn(w * columns.len() as u32, h * rows, 4, |x, y| {
        let t = columns.start + (x / w) as usize;
        let (cx, cy) = (x0 + x % w, y0 + y % h);
        match y / h {
            0 => frames[t].get(cx, cy),
            1 => alone[t].0.get(cx, cy),
            2 => coherent[t].0.get(cx, cy),
            3 => change(&alone[t].1, &alone[t - 1].1, t, cx, cy),
            _ => change(&coherent[t].1, &coherent[t - 1].1, t, cx, cy),
        }
    });
    warpgraph_runtime::image_io::save_image(
        path,
        &image,
        warpgraph_graph::PortType::Color,
        warpgraph_runtime::image_io::SaveOptions::default(),
    )
    .unwrap();
    println!("wrote {}", path.display());
}

fn engine_output(engine: &Engine, name: &str) -> String {
    engine.output_port(name).unwrap().to_string()
}

/// A previous-frame node outputs its `initial` input on the first frame and after a jump,
/// and what its `value` held at the frame before otherwise; the loop it closes is accepted.
#[test]
fn a_previous_frame_node_delays_its_value_by_one_frame() {
    // accumulate = previous(accumulate) + image: a running sum over frames, closed through
    // previous_color (the only way a loop is allowed).
    let text = r#"(version: 1,
        nodes: [
            (id: "image", kind: "image_input"),
            (id: "before", kind: "previous_color"),
            (id: "zero", kind: "arithmetic", params: {"operation": "multiply"}),
            (id: "sum", kind: "arithmetic", params: {"operation": "add"}),
        ],
        edges: [
            (from: "image.image", to: "zero.a"),
            (from: "zero.output", to: "before.initial"),
            (from: "sum.output", to: "before.value"),
            (from: "before.output", to: "sum.a"),
            (from: "image.image", to: "sum.b"),
        ])"#;
    let graph = Graph::from_ron(text, Path::new("loop.ron")).unwrap();
    let library = warpgraph_runtime::testing::project_library();
    let problems = warpgraph_graph::validate(&graph, library.catalog());
    assert!(
        !warpgraph_graph::validate::has_errors(&problems),
        "a loop through a delay is valid: {problems:?}"
    );
    let mut engine = project_engine();
    engine.set_graph(graph, Path::new("."));
    let value = |v: f32| ImageData::from_fn(4, 3, 4, |_, _| [v, v, v, 1.0]);
    let sum_at = |engine: &mut Engine, frame: Option<i64>, v: f32| {
        engine.set_frame(frame).unwrap();
        engine.set_image("image", value(v));
        warpgraph_tests::read_port(engine, "sum.output").get(1, 1)[0]
    };
    assert_eq!(sum_at(&mut engine, Some(0), 1.0), 1.0);
    assert_eq!(sum_at(&mut engine, Some(1), 2.0), 3.0);
    assert_eq!(sum_at(&mut engine, Some(2), 4.0), 7.0);
    // The same frame again (an edit): the history stays that of frame 1.
    assert_eq!(sum_at(&mut engine, Some(2), 5.0), 8.0);
    assert_eq!(sum_at(&mut engine, Some(3), 1.0), 9.0);
    // A jump starts over from `initial`.
    assert_eq!(sum_at(&mut engine, Some(10), 1.0), 1.0);
    assert_eq!(sum_at(&mut engine, None, 2.0), 2.0);
    // A failed evaluation (its outputs may be partly written) carries nothing over.
    assert_eq!(sum_at(&mut engine, Some(20), 1.0), 1.0);
    engine.set_frame(Some(21)).unwrap();
    engine.provide_image("image", None);
    let failed = engine.evaluate(&Request {
        read: vec!["sum.output".parse().unwrap()],
        ..Request::default()
    });
    assert!(failed.is_err(), "no image: the evaluation fails");
    assert_eq!(sum_at(&mut engine, Some(22), 4.0), 4.0);
    // Without the delay the same loop is a cycle.
    let cyclic = text.replace("previous_color", "arithmetic");
    let graph = Graph::from_ron(&cyclic, Path::new("cycle.ron")).unwrap();
    let problems = warpgraph_graph::validate(&graph, library.catalog());
    assert!(
        problems
            .iter()
            .any(|d| matches!(d.problem, warpgraph_graph::Problem::Cycle { .. })),
        "{problems:?}"
    );
}

/// `optical_flow` finds a known sub-pixel translation of the photograph: current(x) =
/// previous(x + s), both resampled in f64 from the file, so the flow must be s.
#[test]
fn optical_flow_finds_a_known_translation() {
    let photo = photograph();
    let (w, h) = (160u32, 120u32);
    let shift = [1.5f64, -0.75f64];
    let origin = [200.0f64, 120.0f64];
    let view = |offset: [f64; 2]| {
        ImageData::from_fn(w, h, 4, |x, y| {
            bilinear(
                &photo,
                origin[0] + offset[0] + x as f64 + 0.5,
                origin[1] + offset[1] + y as f64 + 0.5,
            )
        })
    };
    let previous = view([0.0, 0.0]);
    let current = view(shift);
    let text = r#"(version: 1,
        nodes: [
            (id: "current", kind: "image_input"),
            (id: "previous", kind: "image_input"),
            (id: "motion", kind: "optical_flow"),
        ],
        edges: [
            (from: "current.image", to: "motion.current"),
            (from: "previous.image", to: "motion.previous"),
        ])"#;
    let flow = warpgraph_tests::run_graph(
        text,
        &[("current", current), ("previous", previous)],
        "motion.flow",
    );
    let margin = 16;
    let mut errors = Vec::new();
    let mut xs = Vec::new();
    let mut ys = Vec::new();
    for y in margin..h - margin {
        for x in margin..w - margin {
            let v = flow.get(x, y);
            xs.push(v[0] as f64);
            ys.push(v[1] as f64);
            errors.push((v[0] as f64 - shift[0]).hypot(v[1] as f64 - shift[1]));
        }
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let found = [median(&mut xs), median(&mut ys)];
    let median = median(&mut errors);
    println!(
        "median flow ({:.4}, {:.4}), median error {median:.4} px",
        found[0], found[1]
    );
    // Measured: median flow (1.504, -0.748), median error 0.042 px.
    assert!(
        (found[0] - shift[0]).abs() < 0.02 && (found[1] - shift[1]).abs() < 0.02,
        "median flow {found:?}, expected {shift:?}"
    );
    assert!(median < 0.06, "median error {median} px");
}
