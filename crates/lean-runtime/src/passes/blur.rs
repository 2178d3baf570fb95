//! The thesis's bilateral blur (`blur.wgsl`): Gaussian taps weighted by depth difference,
//! on both G-buffer targets at once (LBB).

use lean_shaders::Pass;
use lean_shaders::uniforms::BlurParams;

use super::cascade::{BlurPass, CascadeBlur, Reads};
use super::{Slot, additive, plain};
use crate::gpu::Gpu;
use crate::targets::{HDR, LeanTargets};

pub(crate) const PARAMS: Slot = Slot::new(0, 0, "params");
pub(crate) const SRC_LEAN: Slot = Slot::new(0, 1, "src_lean");
pub(crate) const SRC_DIFFUSE: Slot = Slot::new(0, 2, "src_diffuse");
pub(crate) const POSITION: Slot = Slot::new(0, 3, "position_tex");

/// Every binding of the pass, for the test against the WGSL.
#[cfg(test)]
pub(crate) const SLOTS: &[Slot] = &[PARAMS, SRC_LEAN, SRC_DIFFUSE, POSITION];

pub(crate) struct Bilateral {
    horizontal: wgpu::RenderPipeline,
    vertical: wgpu::RenderPipeline,
}

impl Bilateral {
    pub fn new(gpu: &Gpu) -> Self {
        let m = super::module(gpu, Pass::Blur);
        Self {
            horizontal: super::fullscreen_pipeline(gpu, &m, "fs_blur", &[plain(HDR), plain(HDR)]),
            vertical: super::fullscreen_pipeline(
                gpu,
                &m,
                "fs_blur_accumulate",
                &[plain(HDR), plain(HDR), additive(HDR), additive(HDR)],
            ),
        }
    }

    /// This blur on one frame's G-buffer.
    pub fn bind<'a>(&'a self, t: &'a LeanTargets, taps: u32, sensitivity: f32) -> Bound<'a> {
        Bound {
            pass: self,
            t,
            half_taps: taps / 2,
            sensitivity,
        }
    }
}

/// [`Bilateral`] on one frame's targets.
pub(crate) struct Bound<'a> {
    pass: &'a Bilateral,
    t: &'a LeanTargets,
    half_taps: u32,
    sensitivity: f32,
}

impl CascadeBlur for Bound<'_> {
    fn pipelines(&self) -> [&wgpu::RenderPipeline; 2] {
        [&self.pass.horizontal, &self.pass.vertical]
    }

    fn group(&self, gpu: &Gpu, pipeline: &wgpu::RenderPipeline, p: &BlurPass) -> wgpu::BindGroup {
        // Taps reach three standard deviations, weighted to the blur's variance
        // (lean_core::screen::BlurTaps); an identity pass has none.
        let taps = lean_core::screen::BlurTaps::new(p.sigma_px, self.half_taps);
        let params = BlurParams {
            weights: p.weights,
            direction: p.direction,
            sigma_px: taps.weight_sigma_px,
            step_px: taps.step_px,
            sensitivity: self.sensitivity,
            half_taps: taps.half_taps,
            accumulate: p.accumulate as u32,
            _pad: 0,
        };
        let buf = gpu.uniform("blur params", bytemuck::bytes_of(&params));
        let t = self.t;
        let (lean, diffuse) = match p.reads {
            Reads::Source => (&t.lean.view, &t.diffuse.view),
            Reads::Tmp => (&t.tmp_lean.view, &t.tmp_diffuse.view),
        };
        gpu.bind_group(
            "blur",
            &pipeline.get_bind_group_layout(PARAMS.group),
            &[
                PARAMS.bind(buf.as_entire_binding()),
                SRC_LEAN.bind(wgpu::BindingResource::TextureView(lean)),
                SRC_DIFFUSE.bind(wgpu::BindingResource::TextureView(diffuse)),
                POSITION.bind(wgpu::BindingResource::TextureView(&t.position.view)),
            ],
        )
    }
}
