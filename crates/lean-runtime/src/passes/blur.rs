//! The thesis's bilateral blur (`blur.wgsl`): Gaussian taps weighted by depth difference,
//! on both G-buffer targets at once (LBB).

use lean_shaders::Pass;
use lean_shaders::uniforms::BlurParams;

use super::cascade::{BlurMetric, BlurPass, CascadeBlur, Reads};
use super::{Slot, additive, plain};
use crate::gpu::Gpu;
use crate::targets::{HDR, LeanTargets};

pub(crate) const PARAMS: Slot = Slot::new(0, 0, "params");
pub(crate) const SRC_LEAN: Slot = Slot::new(0, 1, "src_lean");
pub(crate) const SRC_DIFFUSE: Slot = Slot::new(0, 2, "src_diffuse");
pub(crate) const SURFACE: Slot = Slot::new(0, 3, "surface_tex");

/// Every binding of the pass, for the test against the WGSL.
#[cfg(test)]
pub(crate) const SLOTS: &[Slot] = &[PARAMS, SRC_LEAN, SRC_DIFFUSE, SURFACE];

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
    pub fn bind<'a>(
        &'a self,
        t: &'a LeanTargets,
        (taps, sensitivity): (u32, f32),
        metric: BlurMetric,
    ) -> Bound<'a> {
        Bound {
            pass: self,
            t,
            half_taps: taps / 2,
            sensitivity,
            metric,
        }
    }
}

/// [`Bilateral`] on one frame's targets.
pub(crate) struct Bound<'a> {
    pass: &'a Bilateral,
    t: &'a LeanTargets,
    half_taps: u32,
    sensitivity: f32,
    metric: BlurMetric,
}

impl CascadeBlur for Bound<'_> {
    fn pipelines(&self) -> [&wgpu::RenderPipeline; 2] {
        [&self.pass.horizontal, &self.pass.vertical]
    }

    fn group(&self, gpu: &Gpu, pipeline: &wgpu::RenderPipeline, p: &BlurPass) -> wgpu::BindGroup {
        // Taps reach three standard deviations, weighted to the blur's variance
        // (lean_core::screen::BlurTaps); an identity pass has none. On the surface the
        // shader builds them per pixel from the blur's width.
        let taps = lean_core::screen::BlurTaps::new(p.sigma_px, self.half_taps);
        let m = self.metric;
        let params = BlurParams {
            weights: p.weights,
            rays: m.surface.rays,
            direction: p.direction,
            sigma_px: taps.weight_sigma_px,
            step_px: taps.step_px,
            sensitivity: self.sensitivity,
            half_taps: taps.half_taps,
            accumulate: p.accumulate as u32,
            kernel: m.kernel(),
            blur_sigma_px: p.sigma_px,
            focus: m.surface.focus,
            _pad: [0; 2],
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
                SURFACE.bind(wgpu::BindingResource::TextureView(&t.surface.view)),
            ],
        )
    }
}
