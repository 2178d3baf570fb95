//! Jimenez's screen-space blur (`jimenez.wgsl`): C's on the lit colour, LCB's on the LEAN
//! G-buffer.

use lean_shaders::Pass;
use lean_shaders::uniforms::ControlBlurParams;

use super::cascade::{BlurMetric, BlurPass, CascadeBlur, Reads};
use super::{Slot, additive, plain};
use crate::gpu::Gpu;
use crate::targets::{ControlTargets, HDR, LeanTargets};

pub(crate) const BLUR_PARAMS: Slot = Slot::new(0, 0, "blur");
/// The blurred targets: the lit colour twice (C), or the two G-buffer targets (LCB).
pub(crate) const BLUR_SRC0: Slot = Slot::new(0, 1, "blur_src0");
pub(crate) const BLUR_SRC1: Slot = Slot::new(0, 2, "blur_src1");
/// Linear depth (C) or the G-buffer position (LCB, depth in z).
pub(crate) const BLUR_DEPTH: Slot = Slot::new(0, 3, "blur_depth");
pub(crate) const BLUR_SAMPLER: Slot = Slot::new(0, 4, "blur_sampler");

/// Every binding of the blur, for the test against the WGSL.
#[cfg(test)]
pub(crate) const SLOTS: &[Slot] = &[BLUR_PARAMS, BLUR_SRC0, BLUR_SRC1, BLUR_DEPTH, BLUR_SAMPLER];

/// Jimenez's 7-tap separable blur with its depth-difference correction, in the two forms
/// the modes need: one colour target (C) or both G-buffer targets (LCB).
pub(crate) struct Jimenez {
    horizontal: wgpu::RenderPipeline,
    vertical: wgpu::RenderPipeline,
    linear: wgpu::Sampler,
}

impl Jimenez {
    /// The colour form (C).
    pub fn color(gpu: &Gpu) -> Self {
        Self::new(
            gpu,
            ("fs_blur_color", "fs_blur_color_accumulate"),
            &[plain(HDR)],
            &[plain(HDR), additive(HDR)],
        )
    }

    /// The G-buffer form (LCB).
    pub fn gbuffer(gpu: &Gpu) -> Self {
        Self::new(
            gpu,
            ("fs_blur_gbuffer", "fs_blur_gbuffer_accumulate"),
            &[plain(HDR), plain(HDR)],
            &[plain(HDR), plain(HDR), additive(HDR), additive(HDR)],
        )
    }

    fn new(
        gpu: &Gpu,
        (h, v): (&str, &str),
        h_targets: &[Option<wgpu::ColorTargetState>],
        v_targets: &[Option<wgpu::ColorTargetState>],
    ) -> Self {
        let m = super::module(gpu, Pass::Jimenez);
        Self {
            horizontal: super::fullscreen_pipeline(gpu, &m, h, h_targets),
            vertical: super::fullscreen_pipeline(gpu, &m, v, v_targets),
            linear: gpu.device.create_sampler(&wgpu::SamplerDescriptor {
                mag_filter: wgpu::FilterMode::Linear,
                min_filter: wgpu::FilterMode::Linear,
                address_mode_u: wgpu::AddressMode::ClampToEdge,
                address_mode_v: wgpu::AddressMode::ClampToEdge,
                ..Default::default()
            }),
        }
    }

    /// The colour form on C's targets.
    pub fn bind_color<'a>(&'a self, t: &'a ControlTargets, k: Kernel) -> Bound<'a> {
        Bound {
            pass: self,
            sources: [[&t.color.view; 2], [&t.tmp.view; 2]],
            depth: &t.depth.view,
            k,
        }
    }

    /// The G-buffer form on LCB's targets.
    pub fn bind_gbuffer<'a>(&'a self, t: &'a LeanTargets, k: Kernel) -> Bound<'a> {
        Bound {
            pass: self,
            sources: [
                [&t.lean.view, &t.diffuse.view],
                [&t.tmp_lean.view, &t.tmp_diffuse.view],
            ],
            depth: &t.surface.view,
            k,
        }
    }
}

/// What scales Jimenez's kernel: where it lies (the focus depth the profile's pixel size
/// refers to, the camera's rays), and the depth-difference correction.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Kernel {
    pub metric: BlurMetric,
    pub correction: f32,
}

impl Kernel {
    /// The parameters of one pass matching a Gaussian of `sigma_px` pixels at the focus
    /// depth: the 7-tap kernel's standard deviation is ~0.35 of its reach, and the reach
    /// scales with 1/depth.
    fn params(self, p: &BlurPass) -> ControlBlurParams {
        let m = self.metric;
        ControlBlurParams {
            weights: p.weights,
            rays: m.surface.rays,
            direction: p.direction,
            width_px: p.sigma_px * m.surface.focus / 0.349,
            correction: self.correction,
            accumulate: p.accumulate as u32,
            kernel: m.kernel(),
            focus: m.surface.focus,
            _pad: 0,
        }
    }
}

/// [`Jimenez`] on one frame's targets.
pub(crate) struct Bound<'a> {
    pass: &'a Jimenez,
    /// The two sources read from the source targets, and from tmp.
    sources: [[&'a wgpu::TextureView; 2]; 2],
    depth: &'a wgpu::TextureView,
    k: Kernel,
}

impl CascadeBlur for Bound<'_> {
    fn pipelines(&self) -> [&wgpu::RenderPipeline; 2] {
        [&self.pass.horizontal, &self.pass.vertical]
    }

    fn group(&self, gpu: &Gpu, pipeline: &wgpu::RenderPipeline, p: &BlurPass) -> wgpu::BindGroup {
        let buf = gpu.uniform("blur params", bytemuck::bytes_of(&self.k.params(p)));
        let [src0, src1] = self.sources[(p.reads == Reads::Tmp) as usize];
        gpu.bind_group(
            "jimenez",
            &pipeline.get_bind_group_layout(BLUR_PARAMS.group),
            &[
                BLUR_PARAMS.bind(buf.as_entire_binding()),
                BLUR_SRC0.bind(wgpu::BindingResource::TextureView(src0)),
                BLUR_SRC1.bind(wgpu::BindingResource::TextureView(src1)),
                BLUR_DEPTH.bind(wgpu::BindingResource::TextureView(self.depth)),
                BLUR_SAMPLER.bind(wgpu::BindingResource::Sampler(&self.pass.linear)),
            ],
        )
    }
}
