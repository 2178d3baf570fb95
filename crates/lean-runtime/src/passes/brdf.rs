//! The LEAN BRDF pass (`brdf.wgsl`): specular from the blurred moments plus the blurred
//! diffuse, into the output.

use lean_shaders::Pass;

use super::{FrameUniforms, Recorder, Slot, Start, plain};
use crate::gpu::Gpu;
use crate::targets::LeanTargets;

pub(crate) const FRAME: Slot = Slot::new(0, 0, "frame");
pub(crate) const MATERIAL: Slot = Slot::new(0, 1, "material");
pub(crate) const SURFACE: Slot = Slot::new(0, 2, "surface_tex");
pub(crate) const LEAN: Slot = Slot::new(0, 3, "lean_tex");
pub(crate) const DIFFUSE: Slot = Slot::new(0, 4, "diffuse_tex");

/// Every binding of the pass, for the test against the WGSL.
#[cfg(test)]
pub(crate) const SLOTS: &[Slot] = &[FRAME, MATERIAL, SURFACE, LEAN, DIFFUSE];

pub(crate) struct Brdf {
    pipeline: wgpu::RenderPipeline,
}

impl Brdf {
    pub fn new(gpu: &Gpu, output: wgpu::TextureFormat) -> Self {
        let m = super::module(gpu, Pass::Brdf);
        Self {
            pipeline: super::fullscreen_pipeline(gpu, &m, "fs_brdf", &[plain(output)]),
        }
    }

    /// Shade from the accumulators of `t` into `out`.
    pub fn encode(
        &self,
        rec: &mut Recorder<'_>,
        u: &FrameUniforms,
        t: &LeanTargets,
        out: &wgpu::TextureView,
    ) {
        let g = rec.gpu.bind_group(
            "brdf",
            &self.pipeline.get_bind_group_layout(FRAME.group),
            &[
                FRAME.bind(u.frame.as_entire_binding()),
                MATERIAL.bind(u.material.as_entire_binding()),
                SURFACE.bind(wgpu::BindingResource::TextureView(&t.surface.view)),
                LEAN.bind(wgpu::BindingResource::TextureView(&t.acc_lean.view)),
                DIFFUSE.bind(wgpu::BindingResource::TextureView(&t.acc_diffuse.view)),
            ],
        );
        rec.fullscreen("brdf", &self.pipeline, &g, &[(out, Start::CLEAR)], None);
    }
}
