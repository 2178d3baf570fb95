// diff.wgsl: absolute per-pixel difference of two images, scaled, optionally as a heat map.

@group(0) @binding(0) var<uniform> params: DiffParams;
@group(0) @binding(1) var image_a: texture_2d<f32>;
@group(0) @binding(2) var image_b: texture_2d<f32>;

fn heat(x: f32) -> vec3<f32> {
    // black -> blue -> red -> yellow -> white
    let t = clamp(x, 0.0, 1.0);
    return clamp(vec3<f32>(3.0 * t - 1.0, 3.0 * t - 2.0, select(3.0 * t, 3.0 - 3.0 * t + 3.0 * max(t - 0.67, 0.0) * 3.0, t > 0.33)), vec3<f32>(0.0), vec3<f32>(1.0));
}

@fragment
fn fs_diff(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    let c = vec2<i32>(frag.xy);
    let d = abs(textureLoad(image_a, c, 0).rgb - textureLoad(image_b, c, 0).rgb) * params.scale;
    if params.heat == 1u {
        return vec4<f32>(heat((d.r + d.g + d.b) / 3.0), 1.0);
    }
    return vec4<f32>(d, 1.0);
}
