// types.wgsl: structs shared by the passes. Each mirrors a #[repr(C)] Rust struct in
// crates/lean-shaders/src/uniforms.rs (sizes and offsets are checked by the tests).
// Conventions: view space is right-handed, the camera looks down -z, so a surface facing the
// camera has n.z > 0; "linear depth" is -view_pos.z. Lengths are in scene units.

// Per frame: camera and the one point light.
struct Frame {
    view: mat4x4<f32>,          // world -> view
    proj: mat4x4<f32>,          // view -> clip
    light_pos_view: vec4<f32>,  // xyz: light position in view space
    light_color: vec4<f32>,     // rgb: light intensity (radiance at distance 1)
    ambient: vec4<f32>,         // rgb: ambient light
    viewport: vec4<f32>,        // width, height, 1/width, 1/height (pixels)
    background: vec4<f32>,      // rgb: background colour (linear), written where nothing is drawn
}

// Per object.
struct Object {
    model_view: mat4x4<f32>,    // object -> view
    normal_view: mat4x4<f32>,   // inverse transpose of model_view (upper 3x3 used)
}

// Per material.
struct Material {
    specular_color: vec4<f32>,  // rgb: specular tint
    lean_scale: f32,            // sc of the thesis packing (1 for float storage)
    lean_unorm: u32,            // 1 when the LEAN textures are unorm-packed
    base_variance: f32,         // microfacet variance added at shading (0 when baked in)
    sss_mask: f32,              // 1: this material scatters (blurred); 0: it does not
    projection_mode: u32,       // 0: J Sigma J^T (correct); 1: thesis literal matrix multiply
    brdf_mode: u32,             // 0: thesis (density x Fresnel); 1: full microfacet
    f0: f32,                    // Fresnel reflectance at normal incidence
    phong_power: f32,           // Blinn-Phong exponent of the control version C
    texture_layout: u32,        // LAYOUT_LEAN, LAYOUT_CLEAN or LAYOUT_ROUGHNESS (functions.wgsl)
    normal_y_sign: f32,         // roughness layout: -1 for a DirectX-convention normal texture
    roughness_channel: u32,     // roughness layout: 0 roughness in R, 1 in G (an ORM texture)
    normal_filter: u32,         // FILTER_LEAN, FILTER_NAIVE or FILTER_TOKSVIG (projection.wgsl)
    lod_bias: f32,              // MIP level bias of the material's normal-map textures
    normal_from_xy: u32,        // 1: the first texture is BC5 sampled as it is (rebuild Z)
    slope_offset: f32,          // subtracted from the first texture's R and G (CLEAN in BC6H)
    moment_offset: f32,         // subtracted from its B (CLEAN in BC6H)
    pixel_footprint: u32,       // 1: moments fetched to match the pixel's footprint (SPEC 9)
    pixel_variance: f32,        // pixel filter variance k (px^2) of the smooth term; 0: none
    smooth_clamp: f32,          // the smooth term's clamp kappa (trace of a slope covariance)
    exact_taps: u32,            // > 0: the footprint's exact moments, at most this many taps an axis
}

// Where a blur's kernel lives (functions.wgsl, surface_scale): on the surface, each axis is
// scaled per pixel by how far a pixel spans there; in pixels, as the thesis had it.
const KERNEL_SCREEN: u32 = 0u;
const KERNEL_SURFACE: u32 = 1u;

// One separable bilateral blur pass (LBB).
struct BlurParams {
    weights: vec4<f32>,         // accumulation weights: rgb for colour, a for moments
    rays: vec4<f32>,            // the camera's pixel rays (functions.wgsl, view_ray)
    direction: vec2<f32>,       // (1, 0) horizontal or (0, 1) vertical
    sigma_px: f32,              // KERNEL_SCREEN: the weights' Gaussian width in pixels
    step_px: f32,               // KERNEL_SCREEN: distance between taps in pixels
    sensitivity: f32,           // depth weight exp(-0.5 (dz * sensitivity)^2)
    half_taps: u32,             // taps = 2 * half_taps + 1
    accumulate: u32,            // 1: also write weighted results to the accumulation targets
    kernel: u32,                // KERNEL_SCREEN or KERNEL_SURFACE
    blur_sigma_px: f32,         // the blur's standard deviation in pixels at the focus depth
    focus: f32,                 // the linear depth the profile's pixel scale holds at
    _pad0: u32,
    _pad1: u32,
}

// One separable pass of Jimenez's screen-space blur (C and LCB).
struct ControlBlurParams {
    weights: vec4<f32>,         // accumulation weights: rgb for colour, a for moments
    rays: vec4<f32>,            // the camera's pixel rays (functions.wgsl, view_ray)
    direction: vec2<f32>,       // (1, 0) or (0, 1)
    width_px: f32,              // sssStrength * gaussian width, in pixels at linear depth 1
    correction: f32,            // depth-difference lerp-back strength (Jimenez: 800)
    accumulate: u32,
    kernel: u32,                // KERNEL_SCREEN (step / depth) or KERNEL_SURFACE
    focus: f32,                 // the linear depth the profile's pixel scale holds at
    _pad0: u32,
}

// Difference image.
struct DiffParams {
    scale: f32,                 // multiplies |a - b|
    heat: u32,                  // 1: map the mean difference to a heat colour
    _pad0: u32,
    _pad1: u32,
}

// LEAN generation (compute): one MIP level.
struct GenerateParams {
    src_size: vec2<u32>,
    dst_size: vec2<u32>,
    y_sign: f32,                // -1 to convert a Y-down (DirectX) normal map
    z_min: f32,                 // normals are tilted back to z >= z_min
    _pad0: u32,
    _pad1: u32,
}
