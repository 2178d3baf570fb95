//! Per-pass GPU timing with timestamp queries (two per pass: begin and end).

use crate::gpu::Gpu;

/// Timestamp slots for up to `capacity` passes.
pub struct Timer {
    set: Option<wgpu::QuerySet>,
    resolve: Option<wgpu::Buffer>,
    readback: Option<wgpu::Buffer>,
    names: Vec<String>,
    capacity: u32,
}

impl Timer {
    pub fn new(gpu: &Gpu, capacity: u32) -> Self {
        if !gpu.timestamps {
            return Self {
                set: None,
                resolve: None,
                readback: None,
                names: Vec::new(),
                capacity,
            };
        }
        let count = capacity * 2;
        let set = gpu.device.create_query_set(&wgpu::QuerySetDescriptor {
            label: Some("passes"),
            ty: wgpu::QueryType::Timestamp,
            count,
        });
        let size = count as u64 * 8;
        let resolve = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("timestamps"),
            size,
            usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let readback = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("timestamps readback"),
            size,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Self {
            set: Some(set),
            resolve: Some(resolve),
            readback: Some(readback),
            names: Vec::new(),
            capacity,
        }
    }

    /// Start a frame.
    pub fn reset(&mut self) {
        self.names.clear();
    }

    /// Timestamp writes for a render pass named `name`.
    pub fn render_pass(&mut self, name: &str) -> Option<wgpu::RenderPassTimestampWrites<'_>> {
        let i = self.slot(name)?;
        Some(wgpu::RenderPassTimestampWrites {
            query_set: self.set.as_ref()?,
            beginning_of_pass_write_index: Some(2 * i),
            end_of_pass_write_index: Some(2 * i + 1),
        })
    }

    /// Timestamp writes for a compute pass named `name`.
    pub fn compute_pass(&mut self, name: &str) -> Option<wgpu::ComputePassTimestampWrites<'_>> {
        let i = self.slot(name)?;
        Some(wgpu::ComputePassTimestampWrites {
            query_set: self.set.as_ref()?,
            beginning_of_pass_write_index: Some(2 * i),
            end_of_pass_write_index: Some(2 * i + 1),
        })
    }

    fn slot(&mut self, name: &str) -> Option<u32> {
        self.set.as_ref()?;
        let i = self.names.len() as u32;
        assert!(i < self.capacity, "more passes than timer slots");
        self.names.push(name.to_string());
        Some(i)
    }

    /// Record the copy of this frame's timestamps (call before submitting).
    pub fn resolve(&self, encoder: &mut wgpu::CommandEncoder) {
        if let (Some(set), Some(resolve), Some(readback)) =
            (&self.set, &self.resolve, &self.readback)
        {
            let n = self.names.len() as u32 * 2;
            if n > 0 {
                encoder.resolve_query_set(set, 0..n, resolve, 0);
                encoder.copy_buffer_to_buffer(resolve, 0, readback, 0, n as u64 * 8);
            }
        }
    }

    /// Per-pass milliseconds of the last submitted frame (empty without timestamp support).
    pub fn read(&self, gpu: &Gpu) -> Vec<(String, f64)> {
        let Some(readback) = &self.readback else {
            return Vec::new();
        };
        let n = self.names.len() * 2;
        if n == 0 {
            return Vec::new();
        }
        let slice = readback.slice(0..n as u64 * 8);
        slice.map_async(wgpu::MapMode::Read, |_| {});
        gpu.wait();
        let period = gpu.queue.get_timestamp_period() as f64;
        let data = slice.get_mapped_range().expect("mapped");
        let ticks: Vec<u64> = data
            .chunks_exact(8)
            .map(|c| u64::from_le_bytes(c.try_into().unwrap()))
            .collect();
        drop(data);
        readback.unmap();
        self.names
            .iter()
            .enumerate()
            .map(|(i, name)| {
                (
                    name.clone(),
                    ticks[2 * i + 1].saturating_sub(ticks[2 * i]) as f64 * period / 1e6,
                )
            })
            .collect()
    }
}
