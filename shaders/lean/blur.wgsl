// blur.wgsl: the separable depth-aware bilateral blur of the thesis (section 8.1.2), on the
// two G-buffer targets the BRDF needs (lean: mu.xy, M.xx, M.yy; diffuse: rgb, M.xy). Taps
// at the whole-pixel offsets round(k * step) (k = -half_taps..half_taps) along `direction`;
// weight = Gaussian of the offset sampled (its width set so the taps have the blur's
// variance: lean_core::screen::BlurTaps) times a Gaussian of the linear-depth difference
// (sensitivity); taps on pixels that do not scatter are dropped and the weights of the kept
// taps renormalised (no colour shift at edges). Pixels that do not scatter pass through
// unchanged. The kernel is laid in millimetres on the surface (KERNEL_SURFACE: per pixel and
// axis, from the depth gradient and the view ray) or, as the thesis had it, in pixels.
// The vertical pass also adds its result, weighted, to two accumulation targets (additive
// blending): the sum-of-Gaussians cascade of Jimenez, with per-Gaussian RGB weights.

@group(0) @binding(0) var<uniform> params: BlurParams;
@group(0) @binding(1) var src_lean: texture_2d<f32>;
@group(0) @binding(2) var src_diffuse: texture_2d<f32>;
@group(0) @binding(3) var surface_tex: texture_2d<f32>;

struct Blurred {
    lean: vec4<f32>,
    diffuse: vec4<f32>,
}

// The G-buffer's surface target: linear depth, its screen gradient, flags (projection.wgsl).
fn scatters(p: vec4<f32>) -> bool {
    return p.w > 1.5;
}

fn blur_at(frag: vec2<f32>) -> Blurred {
    let size = vec2<i32>(textureDimensions(surface_tex));
    let c = vec2<i32>(frag);
    let centre = textureLoad(surface_tex, c, 0);
    var out: Blurred;
    out.lean = textureLoad(src_lean, c, 0);
    out.diffuse = textureLoad(src_diffuse, c, 0);
    if !scatters(centre) {
        return out;
    }
    let zc = centre.x;
    // In pixels (the thesis's) the taps are the uniform's; on the surface they are this
    // pixel's, and a tap's depth is compared with the centre's plane, not its depth.
    // (step, the weights' width, the centre tap's weight)
    var taps = vec3<f32>(params.step_px, params.sigma_px, 1.0);
    var slope = 0.0;
    if params.kernel == KERNEL_SURFACE {
        let scale = surface_scale(frag, zc, centre.yz, params.direction, params.rays, params.focus);
        taps = local_taps(params.blur_sigma_px * scale, params.half_taps);
        slope = dot(centre.yz, params.direction);
    }
    var sum_lean = vec4<f32>(0.0);
    var sum_diffuse = vec4<f32>(0.0);
    var wsum = 0.0;
    let h = select(0, i32(params.half_taps), taps.y > 0.0);
    for (var k = -h; k <= h; k++) {
        let d = round(f32(k) * taps.x);
        let q = clamp(c + vec2<i32>(d * params.direction), vec2<i32>(0), size - 1);
        let p = textureLoad(surface_tex, q, 0);
        if !scatters(p) {
            continue;
        }
        let along = dot(vec2<f32>(q - c), params.direction);
        let dz = (p.x - zc - along * slope) * params.sensitivity;
        let w = select(gauss(d, taps.y), taps.z, k == 0) * exp(-0.5 * dz * dz);
        sum_lean += w * textureLoad(src_lean, q, 0);
        sum_diffuse += w * textureLoad(src_diffuse, q, 0);
        wsum += w;
    }
    // The centre tap always counts (distance 0, depth difference 0): wsum >= 1.
    out.lean = sum_lean / wsum;
    out.diffuse = sum_diffuse / wsum;
    return out;
}

@fragment
fn fs_blur(@builtin(position) frag: vec4<f32>) -> BlurTargets {
    let r = blur_at(frag.xy);
    return BlurTargets(r.lean, r.diffuse);
}

@fragment
fn fs_blur_accumulate(@builtin(position) frag: vec4<f32>) -> BlurAccumTargets {
    let r = blur_at(frag.xy);
    return blur_accumulated(r.lean, r.diffuse, params.weights);
}
