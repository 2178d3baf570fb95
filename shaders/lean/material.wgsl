// material.wgsl: the material's bindings (group 1) of the two mesh passes, projection.wgsl
// and forward.wgsl: its uniforms, the colour texture, the layout's two textures (the LEAN
// pair, or another layout's: functions.wgsl, layout_sample) and their sampler.

@group(1) @binding(0) var<uniform> material: Material;
@group(1) @binding(1) var color_tex: texture_2d<f32>;
@group(1) @binding(2) var lean1_tex: texture_2d<f32>;
@group(1) @binding(3) var lean2_tex: texture_2d<f32>;
@group(1) @binding(4) var material_sampler: sampler;

// The material's filtered texel at uv as LEAN moments, whatever its layout. The LOD bias
// moves the MIP level the footprint picks (negative: a finer level, less of the filter's
// own blur in the moments, more aliasing; docs/RESULTS.md measures both).
fn sample_material(uv: vec2<f32>) -> LeanSample {
    return layout_sample(
        textureSampleBias(lean1_tex, material_sampler, uv, material.lod_bias),
        textureSampleBias(lean2_tex, material_sampler, uv, material.lod_bias),
        material.lean_scale,
        material.lean_unorm == 1u,
        material.texture_layout,
        material.normal_y_sign,
        material.roughness_channel,
    );
}
