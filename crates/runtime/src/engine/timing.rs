//! Per-node GPU time from timestamp queries written at each node's compute passes, and with
//! [`Engine::set_pass_timings`] per pass of its manifest. A query set holds at most
//! [`wgpu::QUERY_SET_MAX_QUERIES`] timestamps, two per node (or pass), so graphs of more
//! use several sets.

use super::{Engine, Report};

pub(super) struct TimestampResources {
    pub(super) query_set: wgpu::QuerySet,
    pub(super) resolve: wgpu::Buffer,
    pub(super) read: wgpu::Buffer,
    pub(super) capacity: u32,
}

/// Queries in one set.
const SET_SIZE: u32 = wgpu::QUERY_SET_MAX_QUERIES;

/// The set and the index in it of timestamp `i` of an evaluation.
pub(super) fn slot(i: u32) -> (usize, u32) {
    ((i / SET_SIZE) as usize, i % SET_SIZE)
}

impl Engine {
    /// Makes sure `count` timestamps fit, in as many sets as that takes.
    pub(super) fn ensure_timestamps(&mut self, count: u32) {
        let sets = count.div_ceil(SET_SIZE) as usize;
        let last_capacity = count - (sets as u32 - 1) * SET_SIZE;
        for index in 0..sets {
            let needed = if index + 1 == sets {
                last_capacity
            } else {
                SET_SIZE
            };
            if self
                .timestamps
                .get(index)
                .is_some_and(|t| t.capacity >= needed)
            {
                continue;
            }
            let capacity = needed.next_power_of_two().clamp(16, SET_SIZE);
            let device = &self.gpu.device;
            let size = capacity as u64 * 8;
            let resources = TimestampResources {
                query_set: device.create_query_set(&wgpu::QuerySetDescriptor {
                    label: Some("warpgraph node timings"),
                    ty: wgpu::QueryType::Timestamp,
                    count: capacity,
                }),
                resolve: device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("warpgraph timestamp resolve"),
                    size,
                    usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                    mapped_at_creation: false,
                }),
                read: device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("warpgraph timestamp read"),
                    size,
                    usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                    mapped_at_creation: false,
                }),
                capacity,
            };
            if index < self.timestamps.len() {
                self.timestamps[index] = resources;
            } else {
                self.timestamps.push(resources);
            }
        }
    }

    /// Resolves the first `count` timestamps into their read buffers.
    pub(super) fn resolve_timestamps(&self, encoder: &mut wgpu::CommandEncoder, count: u32) {
        let mut left = count;
        for t in &self.timestamps {
            if left == 0 {
                break;
            }
            let n = left.min(SET_SIZE);
            encoder.resolve_query_set(&t.query_set, 0..n, &t.resolve, 0);
            encoder.copy_buffer_to_buffer(&t.resolve, 0, &t.read, 0, n as u64 * 8);
            left -= n;
        }
    }

    /// Fills in per-node GPU times. Timing is best effort: a failure leaves them empty.
    pub(super) fn read_timestamps(&self, report: &mut Report, count: u32) {
        let mut ticks: Vec<u64> = Vec::with_capacity(count as usize);
        let mut left = count;
        let mut mapped = Vec::new();
        for t in &self.timestamps {
            if left == 0 {
                break;
            }
            let n = left.min(SET_SIZE);
            let slice = t.read.slice(..n as u64 * 8);
            slice.map_async(wgpu::MapMode::Read, |_| {});
            mapped.push((t, n));
            left -= n;
        }
        if self
            .wait_for_gpu(None, self.deadline_from_now(), &[])
            .is_err()
        {
            return;
        }
        for (t, n) in mapped {
            if let Ok(view) = t.read.slice(..n as u64 * 8).get_mapped_range() {
                ticks.extend(
                    view.chunks_exact(8)
                        .map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes"))),
                );
            }
            t.read.unmap();
        }
        if ticks.len() != count as usize {
            return;
        }
        let period_ns = self.gpu.queue.get_timestamp_period() as f64;
        let span_ms = |span: usize| {
            let (begin, end) = (ticks[2 * span], ticks[2 * span + 1]);
            (end >= begin && begin > 0).then(|| (end - begin) as f64 * period_ns / 1e6)
        };
        // Each node with dispatches has a pair of timestamps, or one a pass when its passes
        // were timed, in recording order.
        let mut span = 0;
        for run in report.ran.iter_mut().filter(|r| r.dispatches > 0) {
            if run.passes.is_empty() {
                run.gpu_ms = span_ms(span);
                span += 1;
                continue;
            }
            for pass in &mut run.passes {
                pass.gpu_ms = span_ms(span);
                span += 1;
            }
            // From the start of the first pass to the end of the last.
            let (begin, end) = (ticks[2 * (span - run.passes.len())], ticks[2 * span - 1]);
            if end >= begin && begin > 0 {
                run.gpu_ms = Some((end - begin) as f64 * period_ns / 1e6);
            }
        }
    }
}
