//! The control's final image (`composite.wgsl`): the blurred lit colour plus
//! the unblurred specular, the background where nothing was drawn.

use lean_shaders::Pass;

use super::{FrameUniforms, Recorder, Slot, Start, plain};
use crate::gpu::Gpu;
use crate::targets::ControlTargets;

pub(crate) const COLOR: Slot = Slot::new(0, 0, "composite_color");
pub(crate) const SPECULAR: Slot = Slot::new(0, 1, "composite_specular");
pub(crate) const DEPTH: Slot = Slot::new(0, 2, "composite_depth");
pub(crate) const FRAME: Slot = Slot::new(0, 3, "composite_frame");

/// Every binding of the pass, for the test against the WGSL.
#[cfg(test)]
pub(crate) const SLOTS: &[Slot] = &[COLOR, SPECULAR, DEPTH, FRAME];

pub(crate) struct Composite {
    pipeline: wgpu::RenderPipeline,
}

impl Composite {
    pub fn new(gpu: &Gpu, output: wgpu::TextureFormat) -> Self {
        let m = super::module(gpu, Pass::Composite);
        Self {
            pipeline: super::fullscreen_pipeline(gpu, &m, "fs_composite", &[plain(output)]),
        }
    }

    pub fn encode(
        &self,
        rec: &mut Recorder<'_>,
        u: &FrameUniforms,
        t: &ControlTargets,
        out: &wgpu::TextureView,
    ) {
        let g = rec.gpu.bind_group(
            "composite",
            &self.pipeline.get_bind_group_layout(COLOR.group),
            &[
                COLOR.bind(wgpu::BindingResource::TextureView(&t.acc.view)),
                SPECULAR.bind(wgpu::BindingResource::TextureView(&t.specular.view)),
                DEPTH.bind(wgpu::BindingResource::TextureView(&t.depth.view)),
                FRAME.bind(u.frame.as_entire_binding()),
            ],
        );
        rec.fullscreen(
            "composite",
            &self.pipeline,
            &g,
            &[(out, Start::CLEAR)],
            None,
        );
    }
}
