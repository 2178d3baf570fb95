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
    // A block-compressed texture sampled as it is: BC6H's offsets come off after filtering
    // (they are linear), and BC5 holds a normal's X and Y, whose Z is rebuilt as engines do.
    let raw = textureSampleBias(lean1_tex, material_sampler, uv, material.lod_bias);
    let offset = vec3<f32>(vec2<f32>(material.slope_offset), material.moment_offset);
    var t1 = vec4<f32>(raw.xyz - offset, raw.w);
    let xy = 2.0 * t1.xy - 1.0;
    t1.z = select(t1.z, 0.5 * sqrt(max(1.0 - dot(xy, xy), 0.0)) + 0.5, material.normal_from_xy == 1u);
    return layout_sample(
        t1,
        textureSampleBias(lean2_tex, material_sampler, uv, material.lod_bias),
        material.lean_scale,
        material.lean_unorm == 1u,
        material.texture_layout,
        material.normal_y_sign,
        material.roughness_channel,
    );
}
