//! Shading functions run on the GPU at given inputs (`evaluate.wgsl`): the WGSL that engines
//! take, checked against its CPU twins on whatever adapter is present. The roughness
//! layout's (`lean_core::ggx`) and the pixel terms' (`lean_core::pixel`).

use lean_shaders::Pass;
use wgpu::util::DeviceExt;

use super::{Slot, compute_pipeline, module};
use crate::gpu::Gpu;

pub(crate) const INPUTS: Slot = Slot::new(0, 0, "eval_inputs");
pub(crate) const OUTPUTS: Slot = Slot::new(0, 1, "eval_outputs");
/// Every binding of `evaluate.wgsl` (checked against it in [`super::tests`]).
#[cfg(test)]
pub(crate) const SLOTS: &[Slot] = &[INPUTS, OUTPUTS];

/// One evaluation: `n.h`, `alpha^2`, the normal's screen-space derivatives and
/// Tokuyoshi & Kaplanyan's `sigma^2` and `kappa`.
#[derive(Debug, Clone, Copy)]
pub struct GgxInput {
    pub n_dot_h: f32,
    pub alpha2: f32,
    pub dndx: [f32; 3],
    pub dndy: [f32; 3],
    pub sigma2: f32,
    pub kappa: f32,
}

/// What the GPU computed for one [`GgxInput`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GgxOutput {
    /// `ggx_ndf(n.h, alpha^2)`.
    pub ndf: f32,
    /// `geometric_aa_alpha2(...)`.
    pub filtered_alpha2: f32,
    /// `ggx_ndf(n.h, filtered alpha^2)`.
    pub filtered_ndf: f32,
}

/// Evaluate every input with `cs_evaluate`, in order.
pub fn ggx_terms(gpu: &Gpu, inputs: &[GgxInput]) -> Vec<GgxOutput> {
    let packed: Vec<[f32; 12]> = inputs
        .iter()
        .map(|x| {
            let [dx, dy] = [x.dndx, x.dndy];
            [
                x.n_dot_h, x.alpha2, x.sigma2, x.kappa, dx[0], dx[1], dx[2], 0.0, dy[0], dy[1],
                dy[2], 0.0,
            ]
        })
        .collect();
    run(gpu, "cs_evaluate", &packed, 1)
        .iter()
        .map(|v| GgxOutput {
            ndf: v[0],
            filtered_alpha2: v[1],
            filtered_ndf: v[2],
        })
        .collect()
}

/// One evaluation of the pixel terms: a pixel's texel-space UV derivatives, and its
/// view-plane mean slope's derivatives with the smooth term's `k` and `kappa`.
#[derive(Debug, Clone, Copy)]
pub struct PixelInput {
    pub ddx: [f32; 2],
    pub ddy: [f32; 2],
    pub dmu_dx: [f32; 2],
    pub dmu_dy: [f32; 2],
    pub k: f32,
    pub kappa: f32,
    /// The exact grid's most taps an axis (`Material.exact_taps`).
    pub exact_taps: u32,
}

/// What the GPU computed for one [`PixelInput`]: `pixel_footprint`, `smooth_variance`,
/// `level0_grid_taps`, `level0_share` and `smooth_share`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PixelOutput {
    pub level: f32,
    pub axis: [f32; 2],
    pub spacing: f32,
    pub taps: u32,
    /// `[xx, yy, xy]`.
    pub smooth: [f32; 3],
    /// Level 0's grid taps an axis in the default fetch.
    pub grid_taps: u32,
    /// ... and in the exact bound's, up to [`PixelInput::exact_taps`].
    pub exact_grid_taps: u32,
    pub level0_share: f32,
    /// The smooth term's share of the map's variation for the default fetch.
    pub smooth_share: f32,
}

/// Evaluate every input with `cs_evaluate_pixel`, in order.
pub fn pixel_terms(gpu: &Gpu, inputs: &[PixelInput]) -> Vec<PixelOutput> {
    let packed: Vec<[f32; 12]> = inputs
        .iter()
        .map(|x| {
            [
                x.ddx[0],
                x.ddx[1],
                x.ddy[0],
                x.ddy[1],
                x.dmu_dx[0],
                x.dmu_dx[1],
                x.dmu_dy[0],
                x.dmu_dy[1],
                x.k,
                x.kappa,
                x.exact_taps as f32,
                0.0,
            ]
        })
        .collect();
    run(gpu, "cs_evaluate_pixel", &packed, 3)
        .chunks_exact(3)
        .map(|v| PixelOutput {
            level: v[0][0],
            axis: [v[0][1], v[0][2]],
            spacing: v[0][3],
            taps: v[1][0] as u32,
            smooth: [v[1][1], v[1][2], v[1][3]],
            grid_taps: v[2][0] as u32,
            exact_grid_taps: v[2][1] as u32,
            level0_share: v[2][2],
            smooth_share: v[2][3],
        })
        .collect()
}

/// Run `entry` of evaluate.wgsl over `inputs` (three vec4s each) and read back `per_input`
/// vec4s for each.
fn run(gpu: &Gpu, entry: &str, inputs: &[[f32; 12]], per_input: usize) -> Vec<[f32; 4]> {
    if inputs.is_empty() {
        return Vec::new();
    }
    let device = &gpu.device;
    let input = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("eval inputs"),
        contents: bytemuck::cast_slice(inputs),
        usage: wgpu::BufferUsages::STORAGE,
    });
    let size = (inputs.len() * per_input * 16) as u64;
    let output = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("eval outputs"),
        size,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let staging = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("eval readback"),
        size,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let module = module(gpu, Pass::Evaluate);
    let pipeline = compute_pipeline(gpu, &module, entry);
    let group = gpu.bind_group(
        "evaluate",
        &pipeline.get_bind_group_layout(0),
        &[
            INPUTS.bind(input.as_entire_binding()),
            OUTPUTS.bind(output.as_entire_binding()),
        ],
    );
    let mut enc = device.create_command_encoder(&Default::default());
    {
        let mut pass = enc.begin_compute_pass(&Default::default());
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &group, &[]);
        pass.dispatch_workgroups((inputs.len() as u32).div_ceil(64), 1, 1);
    }
    enc.copy_buffer_to_buffer(&output, 0, &staging, 0, size);
    gpu.queue.submit([enc.finish()]);
    let slice = staging.slice(..);
    slice.map_async(wgpu::MapMode::Read, |r| r.expect("map the readback buffer"));
    gpu.wait();
    let mapped = slice
        .get_mapped_range()
        .expect("the readback buffer is mapped");
    let values: Vec<f32> = bytemuck::cast_slice(&mapped).to_vec();
    values
        .chunks_exact(4)
        .map(|v| [v[0], v[1], v[2], v[3]])
        .collect()
}
