// material.wgsl: the material's bindings (group 1) of the two mesh passes, projection.wgsl
// and forward.wgsl: its uniforms, the colour texture, the LEAN pair and their sampler.

@group(1) @binding(0) var<uniform> material: Material;
@group(1) @binding(1) var color_tex: texture_2d<f32>;
@group(1) @binding(2) var lean1_tex: texture_2d<f32>;
@group(1) @binding(3) var lean2_tex: texture_2d<f32>;
@group(1) @binding(4) var material_sampler: sampler;
