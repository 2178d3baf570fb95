// material.wgsl: the material's bindings (group 1) of the two mesh passes, projection.wgsl
// and forward.wgsl: its uniforms, the colour texture, the layout's two textures (the LEAN
// pair, or another layout's: functions.wgsl, layout_sample) and their sampler.

@group(1) @binding(0) var<uniform> material: Material;
@group(1) @binding(1) var color_tex: texture_2d<f32>;
@group(1) @binding(2) var lean1_tex: texture_2d<f32>;
@group(1) @binding(3) var lean2_tex: texture_2d<f32>;
@group(1) @binding(4) var material_sampler: sampler;

// The material's filtered texel at uv as LEAN moments, whatever its layout.
fn sample_material(uv: vec2<f32>) -> LeanSample {
    return layout_sample(
        textureSample(lean1_tex, material_sampler, uv),
        textureSample(lean2_tex, material_sampler, uv),
        material.lean_scale,
        material.lean_unorm == 1u,
        material.texture_layout,
        material.normal_y_sign,
        material.roughness_channel,
    );
}
