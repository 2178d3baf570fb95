//! The two bind groups of the geometry passes ([`super::projection`], the control's forward
//! lighting): group 0 the frame and object (`geometry.wgsl`), group 1 the material.

use super::{FrameUniforms, Slot};
use crate::gpu::Gpu;
use crate::material::Material;

pub(crate) const FRAME: Slot = Slot::new(0, 0, "frame");
pub(crate) const OBJECT: Slot = Slot::new(0, 1, "object");
pub(crate) const MATERIAL: Slot = Slot::new(1, 0, "material");
pub(crate) const COLOR: Slot = Slot::new(1, 1, "color_tex");
pub(crate) const LEAN1: Slot = Slot::new(1, 2, "lean1_tex");
/// The second texture: both passes read it (the roughness layout's normal needs its
/// roughness texture beside it to give a lobe, and `layout_sample` reads both).
pub(crate) const LEAN2: Slot = Slot::new(1, 3, "lean2_tex");
pub(crate) const SAMPLER: Slot = Slot::new(1, 4, "material_sampler");

/// Group 0: the frame and object uniforms.
pub(crate) fn frame_group(
    gpu: &Gpu,
    pipeline: &wgpu::RenderPipeline,
    u: &FrameUniforms,
) -> wgpu::BindGroup {
    gpu.bind_group(
        "frame",
        &pipeline.get_bind_group_layout(FRAME.group),
        &[
            FRAME.bind(u.frame.as_entire_binding()),
            OBJECT.bind(u.object.as_entire_binding()),
        ],
    )
}

/// Group 1: the material's uniforms and textures.
pub(crate) fn material_group(
    gpu: &Gpu,
    pipeline: &wgpu::RenderPipeline,
    material: &Material,
    u: &FrameUniforms,
) -> wgpu::BindGroup {
    gpu.bind_group(
        "material",
        &pipeline.get_bind_group_layout(MATERIAL.group),
        &[
            MATERIAL.bind(u.material.as_entire_binding()),
            COLOR.bind(wgpu::BindingResource::TextureView(&material.color)),
            LEAN1.bind(wgpu::BindingResource::TextureView(&material.lean1)),
            SAMPLER.bind(wgpu::BindingResource::Sampler(&material.sampler)),
            LEAN2.bind(wgpu::BindingResource::TextureView(&material.lean2)),
        ],
    )
}
