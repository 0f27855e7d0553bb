//! Timing helpers shared by `warpgraph bench` and the runtime's benchmark target. Every
//! figure covers GPU work up to completion: [`Engine::evaluate`] waits for its submission.

use crate::engine::{Engine, EngineError, Request};
use crate::image_io::ImageData;

/// Summary of repeated timings, in milliseconds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Timing {
    /// The median of the samples (the mean of the middle two for an even count); NaN for none.
    pub median_ms: f64,
    /// The fastest sample; NaN for none.
    pub min_ms: f64,
    /// The slowest sample; NaN for none.
    pub max_ms: f64,
    /// How many samples there were.
    pub samples: usize,
}

impl Timing {
    /// Summarises samples given in milliseconds, in any order.
    pub fn from_samples(samples: &[f64]) -> Timing {
        let mut sorted = samples.to_vec();
        sorted.sort_by(f64::total_cmp);
        let n = sorted.len();
        let median_ms = if n == 0 {
            f64::NAN
        } else if n % 2 == 1 {
            sorted[n / 2]
        } else {
            0.5 * (sorted[n / 2 - 1] + sorted[n / 2])
        };
        Timing {
            median_ms,
            min_ms: sorted.first().copied().unwrap_or(f64::NAN),
            max_ms: sorted.last().copied().unwrap_or(f64::NAN),
            samples: n,
        }
    }
}

/// A full evaluation timed `repeat` times: every cached output is forgotten before each.
/// Returns the timing and the number of nodes one evaluation ran. One untimed evaluation
/// first builds pipelines and fills the texture pool.
pub fn time_full(
    engine: &mut Engine,
    request: &Request,
    repeat: usize,
) -> Result<(Timing, usize), EngineError> {
    engine.invalidate_all();
    engine.evaluate(request)?;
    let mut samples = Vec::with_capacity(repeat);
    let mut nodes = 0;
    for _ in 0..repeat.max(1) {
        engine.invalidate_all();
        let report = engine.evaluate(request)?;
        nodes = report.ran.len();
        samples.push(report.total_ms);
    }
    Ok((Timing::from_samples(&samples), nodes))
}

/// Full evaluations and re-evaluations after a parameter change (what dragging a slider
/// costs), taken in turn: on a machine whose speed drifts (a shared or software adapter moves
/// by a third within minutes), each re-evaluation runs beside the full evaluation it is
/// compared with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interleaved {
    /// The full evaluations.
    pub full: Timing,
    /// Nodes one full evaluation ran.
    pub full_nodes: usize,
    /// The re-evaluations after a change of the parameter.
    pub update: Timing,
    /// Nodes one re-evaluation ran.
    pub update_nodes: usize,
    /// The median, over the rounds, of a re-evaluation's time over the full evaluation's
    /// just before it.
    pub update_ratio_median: f64,
    /// The largest of those ratios.
    pub update_ratio_max: f64,
}

/// `repeat` rounds of a full evaluation (every cached output forgotten) followed by a
/// re-evaluation after the parameter `name` moves to the next of `values`. One untimed round
/// first builds pipelines and fills the texture pool.
pub fn time_full_and_update(
    engine: &mut Engine,
    request: &Request,
    name: &str,
    values: &[String],
    repeat: usize,
) -> Result<Interleaved, EngineError> {
    engine.set_param_text(name, &values[0])?;
    engine.invalidate_all();
    engine.evaluate(request)?;
    engine.set_param_text(name, &values[1 % values.len()])?;
    engine.evaluate(request)?;
    let (mut full, mut update, mut ratio) = (Vec::new(), Vec::new(), Vec::new());
    let (mut full_nodes, mut update_nodes) = (0, 0);
    for i in 0..repeat.max(1) {
        engine.invalidate_all();
        let report = engine.evaluate(request)?;
        full_nodes = report.ran.len();
        full.push(report.total_ms);
        engine.set_param_text(name, &values[i % values.len()])?;
        let report = engine.evaluate(request)?;
        update_nodes = report.ran.len();
        update.push(report.total_ms);
        ratio.push(report.total_ms / full[i]);
    }
    let ratio = Timing::from_samples(&ratio);
    Ok(Interleaved {
        full: Timing::from_samples(&full),
        full_nodes,
        update: Timing::from_samples(&update),
        update_nodes,
        update_ratio_median: ratio.median_ms,
        update_ratio_max: ratio.max_ms,
    })
}

/// Resamples an image to `width` x `height` on the CPU with a box filter (shrinking) or
/// bilinear interpolation (enlarging), for benchmarks at sizes other than the file's.
pub fn resample(image: &ImageData, width: u32, height: u32) -> ImageData {
    let sx = image.width as f64 / width as f64;
    let sy = image.height as f64 / height as f64;
    let c = image.channels;
    ImageData::from_fn(width, height, c, |x, y| {
        let mut acc = [0.0f64; 4];
        // Sample the footprint on a small grid: exact enough for a benchmark input.
        let n = 2;
        for j in 0..n {
            for i in 0..n {
                let fx = ((x as f64 + (i as f64 + 0.5) / n as f64) * sx - 0.5).max(0.0);
                let fy = ((y as f64 + (j as f64 + 0.5) / n as f64) * sy - 0.5).max(0.0);
                let (x0, y0) = (fx.floor() as i64, fy.floor() as i64);
                let (tx, ty) = (fx - x0 as f64, fy - y0 as f64);
                let p = |dx: i64, dy: i64| image.get_clamped(x0 + dx, y0 + dy);
                let (a, b, cc, d) = (p(0, 0), p(1, 0), p(0, 1), p(1, 1));
                for k in 0..c {
                    let top = a[k] as f64 * (1.0 - tx) + b[k] as f64 * tx;
                    let bottom = cc[k] as f64 * (1.0 - tx) + d[k] as f64 * tx;
                    acc[k] += top * (1.0 - ty) + bottom * ty;
                }
            }
        }
        let mut out = [0.0f32; 4];
        for k in 0..c {
            out[k] = (acc[k] / (n * n) as f64) as f32;
        }
        out
    })
}
