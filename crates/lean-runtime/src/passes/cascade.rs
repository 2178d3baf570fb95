//! The sum-of-Gaussians cascade shared by every mode: an identity pass adds the profile's
//! unblurred share to the accumulators, then each Gaussian is a horizontal pass (source ->
//! tmp) and a vertical pass (tmp -> source for the next blur, its weighted result added to
//! the accumulators by blending). The blur itself (bilateral, or Jimenez's) is a
//! [`CascadeBlur`].

use super::{Recorder, Start};
use crate::gpu::Gpu;

/// One blur of the cascade on screen: its standard deviation in pixels and its accumulation
/// weights (the passes' form of a [`lean_core::profile::CascadeStep`], whose width is in
/// millimetres on the surface).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScreenBlur {
    /// Standard deviation of this blur in pixels (it widens the previous result).
    pub sigma_px: f32,
    /// RGB weights and the scalar weight for moments (mean of RGB).
    pub weights: [f32; 4],
}

/// Where a frame's blurs lay their kernels: on the surface (the camera's pixel rays and the
/// focus depth, `lean_core::screen::SurfaceMetric`) or in pixels.
#[derive(Debug, Clone, Copy)]
pub(crate) struct BlurMetric {
    pub surface: lean_core::screen::SurfaceMetric,
    pub follows_surface: bool,
}

impl BlurMetric {
    /// The uniforms' `kernel` (`KERNEL_*` in types.wgsl).
    pub fn kernel(&self) -> u32 {
        if self.follows_surface {
            lean_shaders::uniforms::KERNEL_SURFACE
        } else {
            lean_shaders::uniforms::KERNEL_SCREEN
        }
    }
}

/// One pass of the cascade, as the blur's parameters see it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct BlurPass {
    pub direction: [f32; 2],
    pub sigma_px: f32,
    /// RGB weights and the scalar weight for moments.
    pub weights: [f32; 4],
    /// Whether the pass adds its weighted result to the accumulators.
    pub accumulate: bool,
    /// Which targets the pass reads.
    pub reads: Reads,
}

/// The targets a pass of the cascade reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Reads {
    /// The source targets (the G-buffer or the lit colour, blurred so far).
    Source,
    /// The tmp targets (the horizontal pass's result).
    Tmp,
}

/// A separable blur bound to one frame's targets.
pub(crate) trait CascadeBlur {
    /// The horizontal pipeline (writes tmp) and the vertical one (writes the source and adds
    /// to the accumulators).
    fn pipelines(&self) -> [&wgpu::RenderPipeline; 2];
    /// The bind group of `pass` for `pipeline` (one of [`CascadeBlur::pipelines`]).
    fn group(&self, gpu: &Gpu, pipeline: &wgpu::RenderPipeline, pass: &BlurPass)
    -> wgpu::BindGroup;
}

/// The cascade's targets: each a list (the LEAN modes blur two targets at once).
pub(crate) struct CascadeTargets<'a> {
    pub source: &'a [&'a wgpu::TextureView],
    pub tmp: &'a [&'a wgpu::TextureView],
    pub acc: &'a [&'a wgpu::TextureView],
}

/// Record the identity pass and every blur of `steps`, limited to `rect`.
pub(crate) fn encode<'a>(
    rec: &mut Recorder<'_>,
    blur: &dyn CascadeBlur,
    (identity, steps): ([f32; 4], &[ScreenBlur]),
    t: &CascadeTargets<'a>,
    rect: Option<[u32; 4]>,
) {
    let [horizontal, vertical] = blur.pipelines();
    let with = |views: &[&'a wgpu::TextureView], start: Start| {
        views.iter().map(|v| (*v, start)).collect::<Vec<_>>()
    };
    let mut run = |name: &str,
                   pipeline: &wgpu::RenderPipeline,
                   pass: BlurPass,
                   targets: Vec<(&wgpu::TextureView, Start)>| {
        let group = blur.group(rec.gpu, pipeline, &pass);
        rec.fullscreen(name, pipeline, &group, &targets, rect);
    };
    run(
        "identity",
        vertical,
        BlurPass {
            direction: [1.0, 0.0],
            sigma_px: 0.0,
            weights: identity,
            accumulate: true,
            reads: Reads::Source,
        },
        [with(t.tmp, Start::CLEAR), with(t.acc, Start::CLEAR)].concat(),
    );
    for (i, s) in steps.iter().enumerate() {
        let pass = |direction, accumulate, reads| BlurPass {
            direction,
            sigma_px: s.sigma_px,
            weights: s.weights,
            accumulate,
            reads,
        };
        run(
            &format!("blur {} horizontal", i + 1),
            horizontal,
            pass([1.0, 0.0], false, Reads::Source),
            with(t.tmp, Start::CLEAR),
        );
        run(
            &format!("blur {} vertical", i + 1),
            vertical,
            pass([0.0, 1.0], true, Reads::Tmp),
            [with(t.source, Start::CLEAR), with(t.acc, Start::Keep)].concat(),
        );
    }
}
