//! The ground truth's two passes (`reference.wgsl`, `accumulate.wgsl`): one jittered sample of
//! every pixel shaded from the level-0 normal map, then added to the running sums.

use lean_shaders::Pass;

use super::geometry;
use super::{FrameUniforms, Recorder, Slot, Start, plain};
use crate::gpu::Gpu;
use crate::reference::LevelZero;
use crate::scene::Scene;
use crate::targets::Target;

pub(crate) const MATERIAL: Slot = Slot::new(1, 0, "material");
pub(crate) const COLOR: Slot = Slot::new(1, 1, "color_tex");
pub(crate) const NORMALS: Slot = Slot::new(1, 2, "normal_tex");
pub(crate) const SAMPLER: Slot = Slot::new(1, 3, "level0_sampler");
pub(crate) const SAMPLE: Slot = Slot::new(0, 0, "sample_tex");
pub(crate) const SUMS: Slot = Slot::new(0, 1, "sums");

/// Every binding of the shading module, for the test against the WGSL.
#[cfg(test)]
pub(crate) const SLOTS: &[Slot] = &[
    geometry::FRAME,
    geometry::OBJECT,
    MATERIAL,
    COLOR,
    NORMALS,
    SAMPLER,
];
/// Every binding of the accumulation module.
#[cfg(test)]
pub(crate) const ACCUMULATE_SLOTS: &[Slot] = &[SAMPLE, SUMS];

/// What one sample is drawn into: linear radiance, unclamped, in 32-bit floats where the
/// adapter renders them (GL ES needs an extension for it), else in half floats (a sample's
/// rounding, about 5e-4 of its value, averages down over the samples; the sums are f32).
pub(crate) fn sample_format(gpu: &Gpu) -> wgpu::TextureFormat {
    let f32s = wgpu::TextureFormat::Rgba32Float;
    let usages = gpu.adapter.get_texture_format_features(f32s).allowed_usages;
    if usages
        .contains(wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING)
    {
        f32s
    } else {
        wgpu::TextureFormat::Rgba16Float
    }
}

pub(crate) struct Reference {
    shade: wgpu::RenderPipeline,
    accumulate: wgpu::ComputePipeline,
    /// [`sample_format`].
    pub format: wgpu::TextureFormat,
}

impl Reference {
    pub fn new(gpu: &Gpu) -> Self {
        let m = super::module(gpu, Pass::Reference);
        let format = sample_format(gpu);
        let shade =
            super::geometry_pipeline(gpu, &m, ("vs_reference", "fs_reference"), &[plain(format)]);
        let m = super::module(gpu, Pass::Accumulate);
        let accumulate = gpu
            .device
            .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some("cs_accumulate"),
                layout: None,
                module: &m,
                entry_point: Some("cs_accumulate"),
                compilation_options: Default::default(),
                cache: None,
            });
        Self {
            shade,
            accumulate,
            format,
        }
    }

    /// Draw one sample of `scene` (its jitter is in `u`'s projection) into `target`, cleared
    /// to `background` where the mesh is not.
    #[allow(clippy::too_many_arguments)]
    pub fn encode_sample(
        &self,
        rec: &mut Recorder<'_>,
        scene: &Scene,
        u: &FrameUniforms,
        level0: &LevelZero,
        target: &Target,
        depth: &wgpu::TextureView,
        background: wgpu::Color,
    ) {
        let frame = geometry::frame_group(rec.gpu, &self.shade, u);
        let material = rec.gpu.bind_group(
            "reference material",
            &self.shade.get_bind_group_layout(MATERIAL.group),
            &[
                MATERIAL.bind(u.material.as_entire_binding()),
                COLOR.bind(wgpu::BindingResource::TextureView(&scene.material.color)),
                NORMALS.bind(wgpu::BindingResource::TextureView(&level0.normals)),
                SAMPLER.bind(wgpu::BindingResource::Sampler(&level0.sampler)),
            ],
        );
        rec.geometry(
            "reference sample",
            &self.shade,
            [&frame, &material],
            &scene.mesh,
            &[(&target.view, Start::Clear(background))],
            depth,
        );
    }

    /// Add `target` to `sums` (two `vec4<f32>` a pixel).
    pub fn encode_accumulate(&self, rec: &mut Recorder<'_>, target: &Target, sums: &wgpu::Buffer) {
        let g = rec.gpu.bind_group(
            "accumulate",
            &self.accumulate.get_bind_group_layout(SAMPLE.group),
            &[
                SAMPLE.bind(wgpu::BindingResource::TextureView(&target.view)),
                SUMS.bind(sums.as_entire_binding()),
            ],
        );
        let (w, h) = (target.texture.width(), target.texture.height());
        rec.compute(
            "accumulate",
            &self.accumulate,
            &g,
            (w.div_ceil(8), h.div_ceil(8)),
        );
    }
}
