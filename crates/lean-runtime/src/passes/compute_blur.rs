//! The compute variant of the bilateral blur (`blur_compute.wgsl`) run standalone, beside the
//! fragment variant the renderer uses: one pass in one direction over given G-buffer targets,
//! timed with GPU timestamps. Used to check it against the CPU reference and to measure which
//! variant is faster on an adapter (`cargo run --release --example blur_variants`).

use lean_shaders::Pass;
use lean_shaders::uniforms::BlurParams;
use wgpu::util::DeviceExt;

use super::{Slot, compute_pipeline, module};
use crate::gpu::Gpu;
use crate::readback;
use crate::timing::Timer;

pub(crate) const PARAMS: Slot = Slot::new(0, 0, "params");
/// The inputs the blur reads, in binding order.
const SOURCES: [Slot; 3] = [
    Slot::new(0, 1, "src_lean"),
    Slot::new(0, 2, "src_diffuse"),
    Slot::new(0, 3, "surface_tex"),
];
/// What it writes and accumulates, in binding order.
const TARGETS: [Slot; 6] = [
    Slot::new(0, 4, "dst_lean"),
    Slot::new(0, 5, "dst_diffuse"),
    Slot::new(0, 6, "accum_lean_in"),
    Slot::new(0, 7, "accum_diffuse_in"),
    Slot::new(0, 8, "accum_lean_out"),
    Slot::new(0, 9, "accum_diffuse_out"),
];
/// Every binding of `blur_compute.wgsl` (checked against it in [`super::tests`]).
#[cfg(test)]
pub(crate) const SLOTS: &[Slot] = &[
    PARAMS, SOURCES[0], SOURCES[1], SOURCES[2], TARGETS[0], TARGETS[1], TARGETS[2], TARGETS[3],
    TARGETS[4], TARGETS[5],
];

/// Largest blur reach (half_taps * step_px) the compute variant's tile apron holds, in pixels.
pub const APRON: f32 = 48.0;

fn texture(
    gpu: &Gpu,
    label: &str,
    w: u32,
    h: u32,
    format: wgpu::TextureFormat,
    data: Option<&[u8]>,
) -> wgpu::Texture {
    let desc = crate::gpu::texture_2d(
        label,
        w,
        h,
        1,
        format,
        wgpu::TextureUsages::STORAGE_BINDING
            | wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_SRC
            | wgpu::TextureUsages::RENDER_ATTACHMENT,
    );
    match data {
        Some(d) => gpu.device.create_texture_with_data(
            &gpu.queue,
            &desc,
            wgpu::util::TextureDataOrder::LayerMajor,
            d,
        ),
        None => gpu.device.create_texture(&desc),
    }
}

fn halves(px: &[[f32; 4]]) -> Vec<u8> {
    px.iter()
        .flat_map(|p| p.iter().flat_map(|v| half::f16::from_f32(*v).to_le_bytes()))
        .collect()
}

/// One horizontal (`dir = (1, 0)`) or vertical blur of `lean` and `diffuse` (RGBA16F values)
/// on the surface target `surface` (RGBA32F: linear depth, its gradient, flags), by the compute
/// shader. Returns the blurred targets
/// and the pass's GPU time in ms (0 without timestamps).
pub fn blur_pass(
    gpu: &Gpu,
    w: u32,
    h: u32,
    inputs: [&[[f32; 4]]; 3],
    params: BlurParams,
) -> (Vec<[f32; 4]>, Vec<[f32; 4]>, f64) {
    let [lean, diffuse, surface] = inputs;
    let f16 = wgpu::TextureFormat::Rgba16Float;
    let pos_bytes: Vec<u8> = surface
        .iter()
        .flat_map(|p| p.iter().flat_map(|v| v.to_le_bytes()))
        .collect();
    let src_lean = texture(gpu, "src lean", w, h, f16, Some(&halves(lean)));
    let src_diffuse = texture(gpu, "src diffuse", w, h, f16, Some(&halves(diffuse)));
    let pos = gpu.device.create_texture_with_data(
        &gpu.queue,
        &crate::gpu::texture_2d(
            "surface",
            w,
            h,
            1,
            wgpu::TextureFormat::Rgba32Float,
            wgpu::TextureUsages::TEXTURE_BINDING,
        ),
        wgpu::util::TextureDataOrder::LayerMajor,
        &pos_bytes,
    );
    let [
        dst_lean,
        dst_diffuse,
        acc_in_l,
        acc_in_d,
        acc_out_l,
        acc_out_d,
    ] = [
        "dst lean",
        "dst diffuse",
        "acc in l",
        "acc in d",
        "acc out l",
        "acc out d",
    ]
    .map(|l| texture(gpu, l, w, h, f16, None));
    let module = module(gpu, Pass::BlurCompute);
    let pipeline = compute_pipeline(gpu, &module, "cs_blur");
    let buf = gpu.uniform("params", bytemuck::bytes_of(&params));
    let v = |t: &wgpu::Texture| t.create_view(&Default::default());
    let views = [
        v(&src_lean),
        v(&src_diffuse),
        v(&pos),
        v(&dst_lean),
        v(&dst_diffuse),
        v(&acc_in_l),
        v(&acc_in_d),
        v(&acc_out_l),
        v(&acc_out_d),
    ];
    let mut res = vec![PARAMS.bind(buf.as_entire_binding())];
    res.extend(
        SOURCES
            .iter()
            .chain(&TARGETS)
            .zip(&views)
            .map(|(slot, view)| slot.bind(wgpu::BindingResource::TextureView(view))),
    );
    let group = gpu.bind_group("cs_blur", &pipeline.get_bind_group_layout(0), &res);
    let mut timer = Timer::new(gpu, 1);
    let mut enc = gpu.device.create_command_encoder(&Default::default());
    {
        let tw = timer.compute_pass("compute blur");
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("cs_blur"),
            timestamp_writes: tw,
        });
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &group, &[]);
        let horizontal = params.direction[0] > 0.5;
        let (along, lines) = if horizontal { (w, h) } else { (h, w) };
        pass.dispatch_workgroups(along.div_ceil(64), lines, 1);
    }
    timer.resolve(&mut enc);
    gpu.queue.submit([enc.finish()]);
    let ms = timer.read(gpu).first().map_or(0.0, |p| p.1);
    (
        readback::read_rgba16f(gpu, &dst_lean),
        readback::read_rgba16f(gpu, &dst_diffuse),
        ms,
    )
}
