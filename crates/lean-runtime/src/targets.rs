//! The render targets of the pipeline: each mode allocates only its own, on first use.

use crate::gpu::Gpu;

/// Lit colour, G-buffer moments and the cascade's ping-pong targets.
pub(crate) const HDR: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;
/// What [`crate::renderer::Renderer::render`] reads back.
pub(crate) const OUTPUT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
pub(crate) const DEPTH: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// A texture the passes render into and read from, with its view.
pub(crate) struct Target {
    pub texture: wgpu::Texture,
    pub view: wgpu::TextureView,
}

impl Target {
    pub fn new(gpu: &Gpu, label: &str, w: u32, h: u32, format: wgpu::TextureFormat) -> Self {
        let texture = gpu.device.create_texture(&crate::gpu::texture_2d(
            label,
            w,
            h,
            1,
            format,
            wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_SRC,
        ));
        let view = texture.create_view(&Default::default());
        Self { texture, view }
    }
}

/// Targets of the LEAN modes: surface (depth, gradient, flags), the two blurred G-buffer targets (also the ping
/// targets of the cascade), tmp and accumulators.
pub(crate) struct LeanTargets {
    /// Linear depth, its screen gradient, flags (projection.wgsl).
    pub surface: Target,
    pub lean: Target,
    pub diffuse: Target,
    pub tmp_lean: Target,
    pub tmp_diffuse: Target,
    pub acc_lean: Target,
    pub acc_diffuse: Target,
}

impl LeanTargets {
    pub fn new(gpu: &Gpu, (w, h): (u32, u32), position: wgpu::TextureFormat) -> Self {
        Self {
            surface: Target::new(gpu, "g.surface", w, h, position),
            lean: Target::new(gpu, "g.lean", w, h, HDR),
            diffuse: Target::new(gpu, "g.diffuse", w, h, HDR),
            tmp_lean: Target::new(gpu, "tmp.lean", w, h, HDR),
            tmp_diffuse: Target::new(gpu, "tmp.diffuse", w, h, HDR),
            acc_lean: Target::new(gpu, "acc.lean", w, h, HDR),
            acc_diffuse: Target::new(gpu, "acc.diffuse", w, h, HDR),
        }
    }

    /// Bytes a texel: the surface target and six HDR targets.
    pub fn bytes_per_pixel(position_bytes: u64) -> u64 {
        position_bytes + 6 * 8
    }
}

/// Targets of the control mode.
pub(crate) struct ControlTargets {
    pub color: Target,
    pub specular: Target,
    /// Linear depth and its screen gradient, in the position format.
    pub depth: Target,
    pub tmp: Target,
    pub acc: Target,
}

impl ControlTargets {
    pub fn new(gpu: &Gpu, (w, h): (u32, u32), position: wgpu::TextureFormat) -> Self {
        Self {
            color: Target::new(gpu, "c.color", w, h, HDR),
            specular: Target::new(gpu, "c.specular", w, h, HDR),
            depth: Target::new(gpu, "c.depth", w, h, position),
            tmp: Target::new(gpu, "c.tmp", w, h, HDR),
            acc: Target::new(gpu, "c.acc", w, h, HDR),
        }
    }

    /// Bytes a texel: the depth target and four HDR targets.
    pub fn bytes_per_pixel(position_bytes: u64) -> u64 {
        position_bytes + 4 * 8
    }
}
