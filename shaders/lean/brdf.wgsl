// brdf.wgsl: the final lighting pass (thesis section 8.1.3). Rebuilds the view-plane lobe from
// the blurred mean slope and second moments (base variance was added in the projection),
// evaluates LEAN specular with Schlick Fresnel, and adds the blurred diffuse.
// brdf_mode 0 (thesis): density x Fresnel x specular colour, no G, no light falloff.
// brdf_mode 1 (microfacet): F D G / (4 (n.l)(n.v)) (n.l) x light / d^2 x specular colour.

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<uniform> material: Material;
@group(0) @binding(2) var position_tex: texture_2d<f32>;
@group(0) @binding(3) var lean_tex: texture_2d<f32>;
@group(0) @binding(4) var diffuse_tex: texture_2d<f32>;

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

@fragment
fn fs_brdf(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    let c = vec2<i32>(frag.xy);
    let p = textureLoad(position_tex, c, 0);
    let lean = textureLoad(lean_tex, c, 0);
    let diffuse = textureLoad(diffuse_tex, c, 0);
    if p.w < 0.5 {
        return vec4<f32>(frame.background.rgb, 1.0);
    }
    let spec = specular(p.xyz, lean.xy, vec3<f32>(lean.z, lean.w, diffuse.a));
    return vec4<f32>(diffuse.rgb + spec, 1.0);
}
