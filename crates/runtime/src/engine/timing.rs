//! Per-node GPU time from timestamp queries written at each node's compute pass.

use super::{Engine, Report};

pub(super) struct TimestampResources {
    pub(super) query_set: wgpu::QuerySet,
    pub(super) resolve: wgpu::Buffer,
    pub(super) read: wgpu::Buffer,
    pub(super) capacity: u32,
}

impl Engine {
    pub(super) fn ensure_timestamps(&mut self, count: u32) {
        if self
            .timestamps
            .as_ref()
            .is_some_and(|t| t.capacity >= count)
        {
            return;
        }
        let capacity = count.next_power_of_two().max(16);
        let device = &self.gpu.device;
        let size = capacity as u64 * 8;
        self.timestamps = Some(TimestampResources {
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
        });
    }

    /// Fills in per-node GPU times. Timing is best effort: a failure leaves them empty.
    pub(super) fn read_timestamps(&self, report: &mut Report, count: u32) {
        let Some(t) = &self.timestamps else { return };
        let slice = t.read.slice(..count as u64 * 8);
        slice.map_async(wgpu::MapMode::Read, |_| {});
        if self
            .gpu
            .device
            .poll(wgpu::PollType::wait_indefinitely())
            .is_err()
        {
            return;
        }
        let period_ns = self.gpu.queue.get_timestamp_period() as f64;
        if let Ok(view) = slice.get_mapped_range() {
            let ticks: Vec<u64> = view
                .chunks_exact(8)
                .map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes")))
                .collect();
            let gpu_runs = report.ran.iter_mut().filter(|r| r.dispatches > 0);
            for (i, run) in gpu_runs.enumerate() {
                let (begin, end) = (ticks[2 * i], ticks[2 * i + 1]);
                if end >= begin && begin > 0 {
                    run.gpu_ms = Some((end - begin) as f64 * period_ns / 1e6);
                }
            }
        }
        t.read.unmap();
    }
}
