//! `#[repr(C)]` Rust mirrors of the WGSL uniform structs in `shaders/lean/types.wgsl`. The
//! tests compare their sizes and field offsets with naga's layout of the WGSL structs.

use bytemuck::{Pod, Zeroable};

/// Per frame: camera and the one point light (`Frame` in WGSL).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct Frame {
    pub view: [[f32; 4]; 4],
    pub proj: [[f32; 4]; 4],
    pub light_pos_view: [f32; 4],
    pub light_color: [f32; 4],
    pub ambient: [f32; 4],
    pub viewport: [f32; 4],
    pub background: [f32; 4],
}

/// Per object (`Object`).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct Object {
    pub model_view: [[f32; 4]; 4],
    pub normal_view: [[f32; 4]; 4],
}

/// Per material (`Material`).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct Material {
    pub specular_color: [f32; 4],
    pub lean_scale: f32,
    pub lean_unorm: u32,
    pub base_variance: f32,
    pub sss_mask: f32,
    pub projection_mode: u32,
    pub brdf_mode: u32,
    pub f0: f32,
    pub phong_power: f32,
    /// 0 the LEAN pair, 1 CLEAN, 2 the roughness layout (`LAYOUT_*` in functions.wgsl).
    pub texture_layout: u32,
    /// The roughness layout's normal Y sign: -1 for a DirectX-convention texture.
    pub normal_y_sign: f32,
    /// The roughness layout's roughness channel: 0 R, 1 G (an ORM texture).
    pub roughness_channel: u32,
    /// How the projection filters the normal map (`FILTER_*` in projection.wgsl): 0 LEAN,
    /// 1 naive MIP-mapped normals, 2 Toksvig.
    pub normal_filter: u32,
    /// MIP level bias of the normal-map textures' fetches (0: the hardware's choice).
    pub lod_bias: f32,
    /// 1 where the first texture is BC5 sampled as it is: the shader rebuilds Z.
    pub normal_from_xy: u32,
    /// Subtracted from the first texture's R and G (the CLEAN texture in BC6H).
    pub slope_offset: f32,
    /// Subtracted from its B.
    pub moment_offset: f32,
    /// 1: the moments are fetched to match the pixel's footprint (SPEC section 9).
    pub pixel_footprint: u32,
    /// The pixel filter's variance `k` (px^2 per axis) of the smooth term; 0: none.
    pub pixel_variance: f32,
    /// The smooth term's clamp `kappa` (trace of a slope covariance).
    pub smooth_clamp: f32,
    /// Above 0: the footprint's exact moments, at most this many taps an axis (a bound for
    /// measurement: `sample_material_footprint`'s `level0_grid` in material.wgsl).
    pub exact_taps: u32,
}

/// Where a blur's kernel lives (`KERNEL_*` in types.wgsl): in pixels, as the thesis had it.
pub const KERNEL_SCREEN: u32 = 0;
/// In millimetres on the surface: each axis scaled per pixel by how far a pixel spans there.
pub const KERNEL_SURFACE: u32 = 1;

/// One separable bilateral blur pass (`BlurParams`).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct BlurParams {
    pub weights: [f32; 4],
    /// The camera's pixel rays: `(p.x rays[0] + rays[2], p.y rays[1] + rays[3], -1)` at pixel
    /// position `p` (`lean_core::screen::SurfaceMetric`).
    pub rays: [f32; 4],
    pub direction: [f32; 2],
    /// `KERNEL_SCREEN`: the weights' Gaussian width (`lean_core::screen::BlurTaps`).
    pub sigma_px: f32,
    /// `KERNEL_SCREEN`: the distance between taps.
    pub step_px: f32,
    pub sensitivity: f32,
    pub half_taps: u32,
    pub accumulate: u32,
    /// `KERNEL_SCREEN` or `KERNEL_SURFACE`.
    pub kernel: u32,
    /// The blur's standard deviation in pixels at the focus depth, facing the camera.
    pub blur_sigma_px: f32,
    /// The linear depth the profile's pixel scale holds at.
    pub focus: f32,
    pub _pad: [u32; 2],
}

/// One pass of Jimenez's blur (`ControlBlurParams`).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct ControlBlurParams {
    pub weights: [f32; 4],
    /// The camera's pixel rays, as in [`BlurParams`].
    pub rays: [f32; 4],
    pub direction: [f32; 2],
    pub width_px: f32,
    pub correction: f32,
    pub accumulate: u32,
    /// `KERNEL_SCREEN` (the step scaled by 1/depth) or `KERNEL_SURFACE`.
    pub kernel: u32,
    pub focus: f32,
    pub _pad: u32,
}

/// Difference image (`DiffParams`).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct DiffParams {
    pub scale: f32,
    pub heat: u32,
    pub _pad: [u32; 2],
}

/// One level of LEAN generation (`GenerateParams`).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct GenerateParams {
    pub src_size: [u32; 2],
    pub dst_size: [u32; 2],
    pub y_sign: f32,
    pub z_min: f32,
    pub _pad: [u32; 2],
}

/// Thesis parameters (SPEC section 7).
pub mod thesis {
    /// `sssStrength`.
    pub const SSS_STRENGTH: f32 = 31.5;
    /// Depth sensitivity of the bilateral weight.
    pub const SENSITIVITY: f32 = 10.0;
    /// Blurs in the cascade.
    pub const BLURS: usize = 4;
    /// Taps per direction.
    pub const TAPS: u32 = 7;
    /// Fresnel reflectance at normal incidence.
    pub const F0: f32 = 0.028;
}
