// control.wgsl: the control version C of the thesis (Jimenez et al. 2009): forward lighting
// with Blinn-Phong specular, then Jimenez's screen-space blur of the lit colour (step scaled
// by 1/depth, taps across a large depth difference lerped back to the centre colour, the
// fixed 7-tap kernel), then a composite that adds the specular back. The same blur on the
// LEAN G-buffer targets is the LCB version.
// The normal comes from lean1's mean normal (the MIP-filtered normal map), so C needs no
// texture beyond what LEAN already has.

@group(1) @binding(0) var<uniform> material: Material;
@group(1) @binding(1) var color_tex: texture_2d<f32>;
@group(1) @binding(2) var lean1_tex: texture_2d<f32>;
@group(1) @binding(4) var material_sampler: sampler;

@vertex
fn vs_forward(v: VertexIn) -> VertexOut {
    return to_view(v);
}

struct ForwardOut {
    @location(0) color: vec4<f32>,     // lit diffuse rgb, a = SSS strength (mask)
    @location(1) specular: vec4<f32>,  // rgb specular, added after the blur
    @location(2) depth: vec4<f32>,     // r = linear depth (0 for background)
}

@fragment
fn fs_forward(in: VertexOut, @builtin(front_facing) front: bool) -> ForwardOut {
    let frame_tbn = tangent_frame(in, front);
    let t = frame_tbn[0];
    let b = frame_tbn[1];
    let n = frame_tbn[2];
    let s = lean_unpack(textureSample(lean1_tex, material_sampler, in.uv), vec4<f32>(0.5), material.lean_scale, material.lean_unorm == 1u);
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
    out.depth = vec4<f32>(-in.view_pos.z, 0.0, 0.0, 1.0);
    return out;
}

// --- Jimenez's blur -------------------------------------------------------------------------

@group(0) @binding(0) var<uniform> blur: ControlBlurParams;
@group(0) @binding(1) var blur_src0: texture_2d<f32>;
@group(0) @binding(2) var blur_src1: texture_2d<f32>;
@group(0) @binding(3) var blur_depth: texture_2d<f32>;
@group(0) @binding(4) var blur_sampler: sampler;

const JIMENEZ_W = array<f32, 7>(0.006, 0.061, 0.242, 0.382, 0.242, 0.061, 0.006);
const JIMENEZ_O = array<f32, 7>(-1.0, -0.6667, -0.3333, 0.0, 0.3333, 0.6667, 1.0);

// Linear depth and SSS strength of a pixel. For C the depth target holds depth in r and the
// colour's alpha the strength; for LCB the G-buffer position holds both (z, w).
struct DepthMask {
    depth: f32,
    mask: f32,
}

fn depth_mask(q: vec2<i32>, gbuffer: bool) -> DepthMask {
    let d = textureLoad(blur_depth, q, 0);
    if gbuffer {
        return DepthMask(-d.z, select(0.0, 1.0, d.w > 1.5));
    }
    return DepthMask(d.x, textureLoad(blur_src0, q, 0).a);
}

struct Pair {
    a: vec4<f32>,
    b: vec4<f32>,
}

fn jimenez(frag: vec2<f32>, gbuffer: bool) -> Pair {
    let size = vec2<f32>(textureDimensions(blur_depth));
    let c = vec2<i32>(frag);
    let centre = depth_mask(c, gbuffer);
    let a_m = textureLoad(blur_src0, c, 0);
    let b_m = textureLoad(blur_src1, c, 0);
    if centre.mask <= 0.0 || centre.depth <= 0.0 {
        return Pair(a_m, b_m);
    }
    // The closer the pixel, the wider the blur: step scaled by 1 / depth (in pixels).
    let step = blur.direction * (centre.mask * blur.width_px / centre.depth);
    var acc_a = a_m * JIMENEZ_W[3];
    var acc_b = b_m * JIMENEZ_W[3];
    for (var i = 0; i < 7; i++) {
        if i == 3 {
            continue;
        }
        let offset = frag + JIMENEZ_O[i] * step;
        let uv = offset / size;
        var a = textureSampleLevel(blur_src0, blur_sampler, uv, 0.0);
        var b = textureSampleLevel(blur_src1, blur_sampler, uv, 0.0);
        let q = clamp(vec2<i32>(offset), vec2<i32>(0), vec2<i32>(size) - 1);
        let tap = depth_mask(q, gbuffer);
        // A large depth difference lerps the tap back to the centre value.
        let s = min(0.0125 * blur.correction * abs(centre.depth - tap.depth), 1.0);
        a = mix(a, a_m, s);
        b = mix(b, b_m, s);
        acc_a += JIMENEZ_W[i] * a;
        acc_b += JIMENEZ_W[i] * b;
    }
    if !gbuffer {
        acc_a.a = a_m.a; // keep the SSS strength
    }
    return Pair(acc_a, acc_b);
}

struct ColorOut {
    @location(0) color: vec4<f32>,
}

struct ColorAccumOut {
    @location(0) color: vec4<f32>,
    @location(1) accum: vec4<f32>,
}

@fragment
fn fs_blur_color(@builtin(position) frag: vec4<f32>) -> ColorOut {
    return ColorOut(jimenez(frag.xy, false).a);
}

@fragment
fn fs_blur_color_accumulate(@builtin(position) frag: vec4<f32>) -> ColorAccumOut {
    let r = jimenez(frag.xy, false).a;
    return ColorAccumOut(r, vec4<f32>(r.rgb * blur.weights.rgb, 0.0));
}

@fragment
fn fs_blur_gbuffer(@builtin(position) frag: vec4<f32>) -> BlurTargets {
    let r = jimenez(frag.xy, true);
    return BlurTargets(r.a, r.b);
}

@fragment
fn fs_blur_gbuffer_accumulate(@builtin(position) frag: vec4<f32>) -> BlurAccumTargets {
    let r = jimenez(frag.xy, true);
    return blur_accumulated(r.a, r.b, blur.weights);
}

// --- Composite (C): blurred diffuse + specular ----------------------------------------------

@group(0) @binding(0) var composite_color: texture_2d<f32>;
@group(0) @binding(1) var composite_specular: texture_2d<f32>;
@group(0) @binding(2) var composite_depth: texture_2d<f32>;
@group(0) @binding(3) var<uniform> composite_frame: Frame;

@fragment
fn fs_composite(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    let c = vec2<i32>(frag.xy);
    if textureLoad(composite_depth, c, 0).x <= 0.0 {
        return vec4<f32>(composite_frame.background.rgb, 1.0); // nothing drawn here
    }
    return vec4<f32>(textureLoad(composite_color, c, 0).rgb + textureLoad(composite_specular, c, 0).rgb, 1.0);
}
