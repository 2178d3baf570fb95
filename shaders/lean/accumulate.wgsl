// accumulate.wgsl: adds one rendered sample image to running per-pixel sums of the colour
// and of its square (the reference's mean and standard error). A storage buffer, not
// blending: 32-bit float targets are not blendable everywhere, and 16-bit sums of hundreds
// of samples would lose the last bits that the standard error is made of.

@group(0) @binding(0) var sample_tex: texture_2d<f32>;
// Two entries a pixel, row-major: (sum r, g, b, 0), (sum r^2, g^2, b^2, 0).
@group(0) @binding(1) var<storage, read_write> sums: array<vec4<f32>>;

@compute @workgroup_size(8, 8)
fn cs_accumulate(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(sample_tex);
    if id.x >= size.x || id.y >= size.y {
        return;
    }
    let c = textureLoad(sample_tex, vec2<i32>(id.xy), 0).rgb;
    let i = 2u * (id.y * size.x + id.x);
    sums[i] += vec4<f32>(c, 0.0);
    sums[i + 1u] += vec4<f32>(c * c, 0.0);
}
