// lighting.wgsl: the light's two terms, shared by the LEAN passes (projection.wgsl's lit
// diffuse, brdf.wgsl's specular) and the ground truth (reference.wgsl), so that the reference
// shades with the very BRDF the modes do and differs from them only in how it filters.
// Uses the `frame` and `material` uniforms of the pass that includes it.

// The lit diffuse colour for a shading normal (view space).
fn lit_diffuse(albedo: vec3<f32>, n: vec3<f32>, pos: vec3<f32>) -> vec3<f32> {
    let to_light = frame.light_pos_view.xyz - pos;
    let d2 = max(dot(to_light, to_light), 1e-8);
    let intensity = max(dot(n, to_light * inverseSqrt(d2)), 0.0);
    return albedo * (frame.ambient.rgb + frame.light_color.rgb * intensity / d2);
}

// Specular of a view-plane lobe (mean slope mu, second moments m) at view position pos.
// brdf_mode 0 (thesis): density x Fresnel x specular colour, no G, no light falloff.
// brdf_mode 1 (microfacet): F D G / (4 (n.l)(n.v)) (n.l) x light / d^2 x specular colour.
fn specular(pos: vec3<f32>, mu: vec2<f32>, m: vec3<f32>) -> vec3<f32> {
    let lobe = lobe_from_moments(mu, m, 0.0);
    let v = normalize(-pos);
    let to_light = frame.light_pos_view.xyz - pos;
    let d2 = max(dot(to_light, to_light), 1e-8);
    let l = to_light * inverseSqrt(d2);
    let h = normalize(l + v);
    let f = schlick(material.f0, dot(v, h));
    if material.brdf_mode == 0u {
        if h.z <= 0.0 {
            return vec3<f32>(0.0);
        }
        return vec3<f32>(lobe_density(lobe, h.xy / max(h.z, Z_EPS)) * f) * material.specular_color.rgb;
    }
    let n = normalize(vec3<f32>(lobe.mean, 1.0));
    let nl = dot(n, l);
    let nv = dot(n, v);
    if nl <= 0.0 || nv <= 0.0 {
        return vec3<f32>(0.0);
    }
    // Smith masking in the frame of n (approximation: the view-plane covariance is used).
    let t = normalize(cross(vec3<f32>(0.0, 1.0, 0.0), n));
    let b = cross(n, t);
    let g = smith_g1(lobe, vec3<f32>(dot(l, t), dot(l, b), nl)) * smith_g1(lobe, vec3<f32>(dot(v, t), dot(v, b), nv));
    let d = lobe_ndf_view(lobe, h);
    let brdf = f * d * g / (4.0 * max(nl, Z_EPS) * max(nv, Z_EPS));
    return brdf * nl * frame.light_color.rgb / d2 * material.specular_color.rgb;
}
