// material.wgsl: the material's bindings (group 1) of the two mesh passes, projection.wgsl
// and forward.wgsl: its uniforms, the colour texture, the layout's two textures (the LEAN
// pair, or another layout's: functions.wgsl, layout_sample) and their sampler.

@group(1) @binding(0) var<uniform> material: Material;
@group(1) @binding(1) var color_tex: texture_2d<f32>;
@group(1) @binding(2) var lean1_tex: texture_2d<f32>;
@group(1) @binding(3) var lean2_tex: texture_2d<f32>;
@group(1) @binding(4) var material_sampler: sampler;

// The two raw texels as LEAN moments. A block-compressed texture sampled as it is: BC6H's
// offsets come off after filtering (they are linear), and BC5 holds a normal's X and Y, whose
// Z is rebuilt as engines do.
fn decode_material(raw1: vec4<f32>, raw2: vec4<f32>) -> LeanSample {
    let offset = vec3<f32>(vec2<f32>(material.slope_offset), material.moment_offset);
    var t1 = vec4<f32>(raw1.xyz - offset, raw1.w);
    let xy = 2.0 * t1.xy - 1.0;
    t1.z = select(t1.z, 0.5 * sqrt(max(1.0 - dot(xy, xy), 0.0)) + 0.5, material.normal_from_xy == 1u);
    return layout_sample(
        t1,
        raw2,
        material.lean_scale,
        material.lean_unorm == 1u,
        material.texture_layout,
        material.normal_y_sign,
        material.roughness_channel,
    );
}

// The material's filtered texel at uv as LEAN moments, whatever its layout. The LOD bias
// moves the MIP level the footprint picks (negative: a finer level, less of the filter's
// own blur in the moments, more aliasing; docs/RESULTS.md measures both).
fn sample_material(uv: vec2<f32>) -> LeanSample {
    return decode_material(
        textureSampleBias(lean1_tex, material_sampler, uv, material.lod_bias),
        textureSampleBias(lean2_tex, material_sampler, uv, material.lod_bias),
    );
}

// The material's moments over the pixel's footprint (functions.wgsl, pixel_footprint) for
// the UV derivatives ddx, ddy: the taps along its major axis at the level its minor axis
// picks, averaged (moments mix linearly). The LOD bias scales the footprint. Returns the
// moments and the level read.
struct FootprintSample {
    s: LeanSample,
    level: f32,
}

fn sample_material_footprint(uv: vec2<f32>, ddx: vec2<f32>, ddy: vec2<f32>) -> FootprintSample {
    let size = vec2<f32>(textureDimensions(lean2_tex, 0));
    let scale = exp2(material.lod_bias);
    let f = pixel_footprint(ddx * size * scale, ddy * size * scale);
    let step = f.axis * f.spacing / size;
    var t1 = vec4<f32>(0.0);
    var t2 = vec4<f32>(0.0);
    for (var i = 0u; i < f.taps; i++) {
        let p = uv + step * (f32(i) - 0.5 * f32(f.taps - 1u));
        t1 += textureSampleLevel(lean1_tex, material_sampler, p, f.level);
        t2 += textureSampleLevel(lean2_tex, material_sampler, p, f.level);
    }
    var out: FootprintSample;
    out.s = decode_material(t1 / f32(f.taps), t2 / f32(f.taps));
    out.level = f.level;
    return out;
}

// The mean slopes of the four level-0 texels that bilinear filtering at uv mixes, in
// textureGather's order, and their bilinear weights: x holds the slopes' x, y their y, and
// the weights come back in w. Moment layouts only (the pair and CLEAN), whose mean slope is
// stored linearly.
struct Level0Quad {
    x: vec4<f32>,
    y: vec4<f32>,
    w: vec4<f32>,
}

fn level0_quad(uv: vec2<f32>) -> Level0Quad {
    var q: Level0Quad;
    if material.texture_layout == LAYOUT_CLEAN {
        q.x = textureGather(0, lean1_tex, material_sampler, uv) - material.slope_offset;
        q.y = textureGather(1, lean1_tex, material_sampler, uv) - material.slope_offset;
    } else {
        q.x = textureGather(0, lean2_tex, material_sampler, uv);
        q.y = textureGather(1, lean2_tex, material_sampler, uv);
        if material.lean_unorm == 1u {
            q.x = (2.0 * q.x - 1.0) * material.lean_scale;
            q.y = (2.0 * q.y - 1.0) * material.lean_scale;
        }
    }
    // Gather order: (u0, v1), (u1, v1), (u1, v0), (u0, v0).
    let size = vec2<f32>(textureDimensions(lean2_tex, 0));
    let f = fract(uv * size - 0.5);
    q.w = vec4<f32>((1.0 - f.x) * f.y, f.x * f.y, f.x * (1.0 - f.y), (1.0 - f.x) * (1.0 - f.y));
    return q;
}
