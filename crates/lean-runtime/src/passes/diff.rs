//! The absolute difference of two images, scaled (`diff.wgsl`).

use lean_shaders::Pass;
use lean_shaders::uniforms::DiffParams;
use wgpu::util::DeviceExt;

use super::{Recorder, Slot, Start, plain};
use crate::gpu::Gpu;
use crate::readback;
use crate::targets::{OUTPUT, Target};
use crate::timing::Timer;

pub(crate) const PARAMS: Slot = Slot::new(0, 0, "params");
pub(crate) const IMAGE_A: Slot = Slot::new(0, 1, "image_a");
pub(crate) const IMAGE_B: Slot = Slot::new(0, 2, "image_b");

/// Every binding of the pass, for the test against the WGSL.
#[cfg(test)]
pub(crate) const SLOTS: &[Slot] = &[PARAMS, IMAGE_A, IMAGE_B];

const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

pub(crate) struct Diff {
    pipeline: wgpu::RenderPipeline,
}

impl Diff {
    pub fn new(gpu: &Gpu) -> Self {
        let m = super::module(gpu, Pass::Diff);
        Self {
            pipeline: super::fullscreen_pipeline(gpu, &m, "fs_diff", &[plain(FORMAT)]),
        }
    }

    /// |a - b| x `scale` of two sRGB images of one size.
    pub fn run(
        &self,
        gpu: &Gpu,
        timer: &mut Timer,
        a: &image::RgbaImage,
        b: &image::RgbaImage,
        scale: f32,
    ) -> image::RgbaImage {
        let upload = |img: &image::RgbaImage| {
            let tex = gpu.device.create_texture_with_data(
                &gpu.queue,
                &crate::gpu::texture_2d(
                    "diff input",
                    img.width(),
                    img.height(),
                    1,
                    OUTPUT,
                    wgpu::TextureUsages::TEXTURE_BINDING,
                ),
                wgpu::util::TextureDataOrder::LayerMajor,
                img.as_raw(),
            );
            tex.create_view(&Default::default())
        };
        let (va, vb) = (upload(a), upload(b));
        let out = Target::new(gpu, "diff", a.width(), a.height(), FORMAT);
        let params = DiffParams {
            scale,
            heat: 0,
            _pad: [0; 2],
        };
        let buf = gpu.uniform("diff", bytemuck::bytes_of(&params));
        let g = gpu.bind_group(
            "diff",
            &self.pipeline.get_bind_group_layout(PARAMS.group),
            &[
                PARAMS.bind(buf.as_entire_binding()),
                IMAGE_A.bind(wgpu::BindingResource::TextureView(&va)),
                IMAGE_B.bind(wgpu::BindingResource::TextureView(&vb)),
            ],
        );
        let mut rec = Recorder::new(gpu, timer);
        rec.fullscreen(
            "diff",
            &self.pipeline,
            &g,
            &[(&out.view, Start::CLEAR)],
            None,
        );
        rec.submit();
        let bytes = readback::read_texture(gpu, &out.texture, 4);
        image::RgbaImage::from_raw(a.width(), a.height(), bytes).expect("size matches")
    }
}
