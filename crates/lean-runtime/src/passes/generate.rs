//! LEAN map generation on the GPU (`lean_generate.wgsl`): a normal map to a LEAN pair with its
//! full MIP chain, for normal maps made at run time. It agrees with `lean-core`'s bake (tested).

use lean_shaders::Pass;
use lean_shaders::uniforms::GenerateParams;
use wgpu::util::DeviceExt;

use super::{Slot, compute_pipeline, module};
use crate::gpu::Gpu;
use crate::readback;

pub(crate) const PARAMS: Slot = Slot::new(0, 0, "params");
/// Level 0's source: the normal map.
pub(crate) const NORMAL_MAP: Slot = Slot::new(0, 1, "normal_map");
/// A coarser level's source: the level above it.
pub(crate) const SRC_LEAN1: Slot = Slot::new(0, 2, "src_lean1");
pub(crate) const SRC_LEAN2: Slot = Slot::new(0, 3, "src_lean2");
pub(crate) const DST_LEAN1: Slot = Slot::new(0, 4, "dst_lean1");
pub(crate) const DST_LEAN2: Slot = Slot::new(0, 5, "dst_lean2");
/// Every binding of `lean_generate.wgsl` (checked against it in [`super::tests`]).
#[cfg(test)]
pub(crate) const SLOTS: &[Slot] = &[
    PARAMS, NORMAL_MAP, SRC_LEAN1, SRC_LEAN2, DST_LEAN1, DST_LEAN2,
];

/// A generated pair: per level `(width, height, lean1 texels, lean2 texels)`, linear floats.
pub type GeneratedLevels = Vec<(u32, u32, Vec<[f32; 4]>, Vec<[f32; 4]>)>;

fn storage_texture(gpu: &Gpu, label: &str, w: u32, h: u32, levels: u32) -> wgpu::Texture {
    gpu.device.create_texture(&crate::gpu::texture_2d(
        label,
        w,
        h,
        levels,
        wgpu::TextureFormat::Rgba32Float,
        wgpu::TextureUsages::STORAGE_BINDING
            | wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_SRC,
    ))
}

fn level_view(t: &wgpu::Texture, level: u32) -> wgpu::TextureView {
    t.create_view(&wgpu::TextureViewDescriptor {
        base_mip_level: level,
        mip_level_count: Some(1),
        ..Default::default()
    })
}

/// Generate the LEAN pair of an 8-bit normal map (unorm RGB, Y-up unless `y_down`).
pub fn generate(
    gpu: &Gpu,
    normal_map: &image::RgbaImage,
    y_down: bool,
    z_min: f32,
) -> GeneratedLevels {
    let (w, h) = normal_map.dimensions();
    let count = lean_core::mip::level_count(w, h);
    let module = module(gpu, Pass::LeanGenerate);
    let pipeline = |entry: &str| compute_pipeline(gpu, &module, entry);
    let (level0, down) = (pipeline("cs_base_level"), pipeline("cs_downsample"));
    let input = gpu.device.create_texture_with_data(
        &gpu.queue,
        &crate::gpu::texture_2d(
            "normal map",
            w,
            h,
            1,
            wgpu::TextureFormat::Rgba8Unorm,
            wgpu::TextureUsages::TEXTURE_BINDING,
        ),
        wgpu::util::TextureDataOrder::LayerMajor,
        normal_map.as_raw(),
    );
    let input_view = input.create_view(&Default::default());
    let (t1, t2) = (
        storage_texture(gpu, "lean1", w, h, count),
        storage_texture(gpu, "lean2", w, h, count),
    );
    let mut enc = gpu.device.create_command_encoder(&Default::default());
    for k in 0..count {
        let (dw, dh) = (
            lean_core::mip::level_size(w, k),
            lean_core::mip::level_size(h, k),
        );
        let (sw, sh) = if k == 0 {
            (w, h)
        } else {
            (
                lean_core::mip::level_size(w, k - 1),
                lean_core::mip::level_size(h, k - 1),
            )
        };
        let params = GenerateParams {
            src_size: [sw, sh],
            dst_size: [dw, dh],
            y_sign: if y_down { -1.0 } else { 1.0 },
            z_min,
            _pad: [0; 2],
        };
        let buf = gpu.uniform("generate", bytemuck::bytes_of(&params));
        let p = if k == 0 { &level0 } else { &down };
        let (d1, d2) = (level_view(&t1, k), level_view(&t2, k));
        let src = if k == 0 {
            None
        } else {
            Some((level_view(&t1, k - 1), level_view(&t2, k - 1)))
        };
        let view = wgpu::BindingResource::TextureView;
        let mut res = vec![
            PARAMS.bind(buf.as_entire_binding()),
            DST_LEAN1.bind(view(&d1)),
            DST_LEAN2.bind(view(&d2)),
        ];
        match &src {
            None => res.push(NORMAL_MAP.bind(view(&input_view))),
            Some((s1, s2)) => {
                res.push(SRC_LEAN1.bind(view(s1)));
                res.push(SRC_LEAN2.bind(view(s2)));
            }
        }
        let group = gpu.bind_group("generate", &p.get_bind_group_layout(0), &res);
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("lean_generate"),
            timestamp_writes: None,
        });
        pass.set_pipeline(p);
        pass.set_bind_group(0, &group, &[]);
        pass.dispatch_workgroups(dw.div_ceil(8), dh.div_ceil(8), 1);
    }
    gpu.queue.submit([enc.finish()]);
    (0..count)
        .map(|k| {
            let (dw, dh) = (
                lean_core::mip::level_size(w, k),
                lean_core::mip::level_size(h, k),
            );
            let read = |t: &wgpu::Texture| readback::read_rgba32f_level(gpu, t, k);
            (dw, dh, read(&t1), read(&t2))
        })
        .collect()
}
