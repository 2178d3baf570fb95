// forward.wgsl: the lighting of the control version C of the thesis (Jimenez et al. 2009):
// forward Blinn-Phong, writing the lit diffuse colour (which jimenez.wgsl blurs), the
// specular (which composite.wgsl adds back after the blur) and the linear depth.
// The normal comes from lean1's mean normal (the MIP-filtered normal map), so C needs no
// texture beyond what LEAN already has (lean2, declared in material.wgsl, goes unused).

@vertex
fn vs_forward(v: VertexIn) -> VertexOut {
    return to_view(v);
}

struct ForwardOut {
    @location(0) color: vec4<f32>,     // lit diffuse rgb, a = SSS strength (mask)
    @location(1) specular: vec4<f32>,  // rgb specular, added after the blur
    @location(2) depth: vec4<f32>,     // r = linear depth (0 for background), gb its gradient
}

@fragment
fn fs_forward(in: VertexOut, @builtin(front_facing) front: bool) -> ForwardOut {
    // Derivatives before any branch: they need uniform control flow.
    let depth = -in.view_pos.z;
    let depth_gradient = vec2<f32>(dpdxFine(depth), dpdyFine(depth));
    let duv_dx = dpdxFine(in.uv);
    let duv_dy = dpdyFine(in.uv);
    let frame_tbn = tangent_frame(in, front);
    let t = frame_tbn[0];
    let b = frame_tbn[1];
    let n = frame_tbn[2];
    // The mean normal over the pixel's footprint where the LEAN path fetches so (SPEC 9): a
    // tilted surface's isotropic trilinear fetch would blur the normals the light sees.
    var s: LeanSample;
    if material.pixel_footprint == 1u && material.texture_layout != LAYOUT_ROUGHNESS {
        s = sample_material_footprint(in.uv, duv_dx, duv_dy).s;
    } else {
        s = sample_material(in.uv);
    }
    let nb = normalize(t * s.n.x + b * s.n.y + n * max(s.n.z, 1e-4));
    let albedo = textureSample(color_tex, material_sampler, in.uv).rgb;
    let to_light = frame.light_pos_view.xyz - in.view_pos;
    let d2 = max(dot(to_light, to_light), 1e-8);
    let l = to_light * inverseSqrt(d2);
    let v = normalize(-in.view_pos);
    let h = normalize(l + v);
    let nl = max(dot(nb, l), 0.0);
    let radiance = frame.light_color.rgb / d2;
    let diffuse = albedo * (frame.ambient.rgb + radiance * nl);
    // Normalised Blinn-Phong with Schlick Fresnel.
    let power = material.phong_power;
    let spec = (power + 8.0) / (8.0 * PI) * pow(max(dot(nb, h), 0.0), power) * schlick(material.f0, dot(v, h)) * nl;
    var out: ForwardOut;
    out.color = vec4<f32>(diffuse, material.sss_mask);
    out.specular = vec4<f32>(spec * radiance * material.specular_color.rgb, 1.0);
    out.depth = vec4<f32>(depth, depth_gradient, 1.0);
    return out;
}
