//! The LEAN G-buffer pass (`projection.wgsl`): samples the LEAN pair, moves the slope
//! distribution into the view plane and writes position, moments and lit diffuse.

use lean_shaders::Pass;

use super::geometry;
use super::{FrameUniforms, Recorder, Start, plain};
use crate::gpu::Gpu;
use crate::scene::Scene;
use crate::targets::{HDR, LeanTargets};

/// Every binding of the pass, for the test against the WGSL.
#[cfg(test)]
pub(crate) const SLOTS: &[super::Slot] = {
    use geometry::*;
    &[FRAME, OBJECT, MATERIAL, COLOR, LEAN1, LEAN2, SAMPLER]
};

pub(crate) struct Projection {
    pipeline: wgpu::RenderPipeline,
}

impl Projection {
    pub fn new(gpu: &Gpu, position_format: wgpu::TextureFormat) -> Self {
        let m = super::module(gpu, Pass::Projection);
        let targets = [plain(position_format), plain(HDR), plain(HDR)];
        Self {
            pipeline: super::geometry_pipeline(gpu, &m, ("vs_main", "fs_main"), &targets),
        }
    }

    /// Draw `scene` into the G-buffer of `t` (the diffuse target cleared to `background`).
    pub fn encode(
        &self,
        rec: &mut Recorder<'_>,
        scene: &Scene,
        u: &FrameUniforms,
        t: &LeanTargets,
        depth: &wgpu::TextureView,
        background: wgpu::Color,
    ) {
        let frame = geometry::frame_group(rec.gpu, &self.pipeline, u);
        let material = geometry::material_group(rec.gpu, &self.pipeline, &scene.material, u);
        rec.geometry(
            "projection",
            &self.pipeline,
            [&frame, &material],
            &scene.mesh,
            &[
                (&t.surface.view, Start::CLEAR),
                (&t.lean.view, Start::CLEAR),
                (&t.diffuse.view, Start::Clear(background)),
            ],
            depth,
        );
    }
}
