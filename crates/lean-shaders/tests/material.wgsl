// The body of a fragment shader an engine's material would be, without its import line (the
// tests prepend naga_oil's `#import` or WESL's `import`): sample the pair, build the lobe in
// the view plane, shade with it and with the roughness layout's GGX and curvature term, and
// weigh a blur tap.
@group(2) @binding(0) var lean1: texture_2d<f32>;
@group(2) @binding(1) var lean2: texture_2d<f32>;
@group(2) @binding(2) var lean_sampler: sampler;

struct VertexOutput {
    @builtin(position) position: vec4<f32>,
    @location(0) uv: vec2<f32>,
    @location(1) tangent: vec3<f32>,
    @location(2) bitangent: vec3<f32>,
    @location(3) normal: vec3<f32>,
    @location(4) half_vector: vec3<f32>,
}

@fragment
fn fragment(in: VertexOutput) -> @location(0) vec4<f32> {
    let s = lean_unpack(
        textureSample(lean1, lean_sampler, in.uv),
        textureSample(lean2, lean_sampler, in.uv),
        1.0,
        false,
    );
    let cov = s.m - vec3<f32>(s.b.x * s.b.x, s.b.y * s.b.y, s.b.x * s.b.y);
    let view = to_view_plane(in.tangent, in.bitangent, in.normal, s.b, cov, 1.0 / 64.0);
    let lobe = lobe_from_moments(view.mu, view.m, 0.0);
    let lean = lobe_ndf_view(lobe, normalize(in.half_vector));
    let alpha2 = geometric_aa_alpha2(0.25, dpdx(in.normal), dpdy(in.normal), 0.25, 0.18);
    let ggx = ggx_ndf(dot(normalize(in.normal), normalize(in.half_vector)), alpha2);
    return vec4<f32>(lean, ggx, gauss(1.0, 2.0), 1.0);
}
