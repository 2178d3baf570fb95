//! The control version C's lighting: forward Blinn-Phong with the LEAN mean normal
//! (`forward.wgsl`). C's blur is [`super::jimenez`], its composite [`super::composite`].

use lean_shaders::Pass;

#[cfg(test)]
use super::Slot;
use super::geometry;
use super::{FrameUniforms, Recorder, Start, plain};
use crate::gpu::Gpu;
use crate::scene::Scene;
use crate::targets::{ControlTargets, HDR};

/// Every binding of the forward pass, for the test against the WGSL.
#[cfg(test)]
pub(crate) const SLOTS: &[Slot] = &[
    geometry::FRAME,
    geometry::OBJECT,
    geometry::MATERIAL,
    geometry::COLOR,
    geometry::LEAN1,
    geometry::LEAN2,
    geometry::SAMPLER,
];

/// Forward Blinn-Phong with the LEAN mean normal: lit colour, specular, linear depth.
pub(crate) struct Forward {
    pipeline: wgpu::RenderPipeline,
}

impl Forward {
    pub fn new(gpu: &Gpu, depth_format: wgpu::TextureFormat) -> Self {
        let m = super::module(gpu, Pass::Forward);
        let targets = [plain(HDR), plain(HDR), plain(depth_format)];
        Self {
            pipeline: super::geometry_pipeline(gpu, &m, ("vs_forward", "fs_forward"), &targets),
        }
    }

    pub fn encode(
        &self,
        rec: &mut Recorder<'_>,
        scene: &Scene,
        u: &FrameUniforms,
        t: &ControlTargets,
        depth: &wgpu::TextureView,
        background: wgpu::Color,
    ) {
        let frame = geometry::frame_group(rec.gpu, &self.pipeline, u);
        let material = geometry::material_group(rec.gpu, &self.pipeline, &scene.material, u);
        rec.geometry(
            "lighting",
            &self.pipeline,
            [&frame, &material],
            &scene.mesh,
            &[
                (&t.color.view, Start::Clear(background)),
                (&t.specular.view, Start::CLEAR),
                (&t.depth.view, Start::CLEAR),
            ],
            depth,
        );
    }
}
