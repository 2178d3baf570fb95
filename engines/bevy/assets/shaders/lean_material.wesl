// lean_material.wesl: the fragment shader of `LeanPair`, the StandardMaterial extension in
// src/material.rs, for Bevy 0.20 (WESL). It shades a directional light with the LEAN lobe of
// the pair (SPEC 7.1: the tangent-space moments moved into the view plane, the view-space
// NDF, Schlick's Fresnel) plus Lambert diffuse of the base colour. Put it at
// assets/shaders/lean_material.wesl and `lean-shaders export --target wesl --out
// assets/shaders` beside it (assets/shaders/leansss/lean.wesl), where the import below finds it.
import bevy_pbr::render::forward_io::VertexOutput;
import package::shaders::leansss::lean::{lean_unpack, lobe_from_moments, lobe_ndf_view, to_view_plane, schlick};

// `LeanParams` in src/material.rs, field for field.
struct LeanParams {
    base_color: vec4<f32>,
    // Towards the light, world space; w: its intensity.
    light: vec4<f32>,
    // The camera's position, world space.
    camera: vec4<f32>,
    // The camera's rotation, world to view (its view matrix without the translation).
    view_from_world: mat3x3<f32>,
    // The sidecar's `scale`, and 1/s of the base power unless baked (`base_variance_baked`).
    scale: f32,
    base_variance: f32,
    f0: f32,
    // 1 for a unorm pair (`format` rgba8, rgba16).
    packed: u32,
}

@group(constants::MATERIAL_BIND_GROUP) @binding(100) var lean1: texture_2d<f32>;
@group(constants::MATERIAL_BIND_GROUP) @binding(101) var lean_sampler: sampler;
@group(constants::MATERIAL_BIND_GROUP) @binding(102) var lean2: texture_2d<f32>;
@group(constants::MATERIAL_BIND_GROUP) @binding(103) var<uniform> lean: LeanParams;

@fragment
fn fragment(in: VertexOutput) -> @location(0) vec4<f32> {
    let s = lean_unpack(
        textureSample(lean1, lean_sampler, in.uv),
        textureSample(lean2, lean_sampler, in.uv),
        lean.scale,
        lean.packed != 0u,
    );
    let cov = s.m - vec3<f32>(s.b.x * s.b.x, s.b.y * s.b.y, s.b.x * s.b.y);
    // The mesh's tangent frame, then the view's: the lobe lives in the view plane.
    let n_w = normalize(in.world_normal);
    let t_w = normalize(in.world_tangent.xyz);
    let b_w = cross(n_w, t_w) * in.world_tangent.w;
    let r = lean.view_from_world;
    let view = to_view_plane(r * t_w, r * b_w, r * n_w, s.b, cov, lean.base_variance);
    let lobe = lobe_from_moments(view.mu, view.m, 0.0);
    let v_w = normalize(lean.camera.xyz - in.world_position.xyz);
    let l_w = normalize(lean.light.xyz);
    let h = normalize(r * (v_w + l_w));
    // D F / (4 n.v) is the microfacet BRDF times n.l, with the masking left out.
    let n_v = normalize(vec3<f32>(lobe.mean, 1.0));
    let nv = max(dot(n_v, r * v_w), 1e-4);
    let lit = select(0.0, 1.0, dot(n_v, r * l_w) > 0.0);
    let spec = lit * schlick(lean.f0, dot(r * v_w, h)) * lobe_ndf_view(lobe, h) / (4.0 * nv);
    let diffuse = lean.base_color.rgb * max(dot(n_w, l_w), 0.0) / 3.14159265;
    return vec4<f32>((diffuse + vec3<f32>(spec)) * lean.light.w, lean.base_color.a);
}
