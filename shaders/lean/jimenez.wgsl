// jimenez.wgsl: Jimenez et al.'s screen-space blur (2009), the control's: the step scaled by
// 1/depth, taps across a large depth difference lerped back to the centre colour, the fixed
// 7-tap kernel. On the lit colour it is C's blur; on the LEAN G-buffer targets, LCB's. With
// KERNEL_SURFACE the step is scaled per axis by how far a pixel spans on the surface (the
// same as 1/depth facing the camera, shorter across a tilt), and the depth difference is taken
// from the centre's plane, so that a slope is not lerped back as if it were a step.

@group(0) @binding(0) var<uniform> blur: ControlBlurParams;
@group(0) @binding(1) var blur_src0: texture_2d<f32>;
@group(0) @binding(2) var blur_src1: texture_2d<f32>;
@group(0) @binding(3) var blur_depth: texture_2d<f32>;
@group(0) @binding(4) var blur_sampler: sampler;

// The symmetric 7-tap kernel by distance from the centre tap (weights 0.006, 0.061, 0.242,
// 0.382, 0.242, ...; offsets -1 .. 1). Vectors, not constant arrays: HLSL exports of a
// constant array become an array-valued constructor function that glslang rejects.
const JIMENEZ_W = vec4<f32>(0.382, 0.242, 0.061, 0.006);
const JIMENEZ_O = vec4<f32>(0.0, 0.3333, 0.6667, 1.0);

// Linear depth, its screen gradient and SSS strength of a pixel. C's depth target and the
// G-buffer's surface target both hold depth and gradient (x, yz); the strength is the
// colour's alpha for C and the surface's flags for LCB.
struct DepthMask {
    depth: f32,
    gradient: vec2<f32>,
    mask: f32,
}

fn depth_mask(q: vec2<i32>, gbuffer: bool) -> DepthMask {
    let d = textureLoad(blur_depth, q, 0);
    if gbuffer {
        return DepthMask(d.x, d.yz, select(0.0, 1.0, d.w > 1.5));
    }
    return DepthMask(d.x, d.yz, textureLoad(blur_src0, q, 0).a);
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
    // The closer the pixel, the wider the blur: step scaled by 1 / depth (in pixels), or by
    // the surface's span along the axis, relative to the focus depth's.
    var reach = 1.0 / centre.depth;
    var slope = vec2<f32>(0.0);
    if blur.kernel == KERNEL_SURFACE {
        reach = surface_scale(frag, centre.depth, centre.gradient, blur.direction, blur.rays, blur.focus) / blur.focus;
        slope = centre.gradient;
    }
    let step = blur.direction * (centre.mask * blur.width_px * reach);
    var acc_a = a_m * JIMENEZ_W[0];
    var acc_b = b_m * JIMENEZ_W[0];
    for (var i = 0; i < 7; i++) {
        if i == 3 {
            continue;
        }
        let d = abs(i - 3);
        let offset = frag + (f32(sign(i - 3)) * JIMENEZ_O[d]) * step;
        let uv = offset / size;
        var a = textureSampleLevel(blur_src0, blur_sampler, uv, 0.0);
        var b = textureSampleLevel(blur_src1, blur_sampler, uv, 0.0);
        let q = clamp(vec2<i32>(offset), vec2<i32>(0), vec2<i32>(size) - 1);
        let tap = depth_mask(q, gbuffer);
        // A large depth difference (from the centre's plane, on the surface) lerps the tap
        // back to the centre value.
        let planar = dot(vec2<f32>(q) + 0.5 - frag, slope);
        let s = min(0.0125 * blur.correction * abs(tap.depth - centre.depth - planar), 1.0);
        a = mix(a, a_m, s);
        b = mix(b, b_m, s);
        acc_a += JIMENEZ_W[d] * a;
        acc_b += JIMENEZ_W[d] * b;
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
