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

// The material's moments over the pixel's footprint for the UV derivatives ddx, ddy (SPEC
// 9). Trilinear filtering's two shares: above level 0, pixel_footprint's taps (functions.wgsl)
// along the major axis at the level the minor axis picks, averaged (moments mix linearly);
// in level 0's share, level0_grid's taps over the footprint instead of one at the centre.
// With `Material.exact_taps`, the grid alone with up to that many taps an axis: the
// footprint's exact moments, a bound for measurement. The LOD bias scales the footprint.
// Returns the moments and the share of the map's variation the smooth term carries: what a
// grid of n x n taps misses of a box pixel's (1 / n^2 of it for a slope field linear across
// the pixel), in level 0's share.
struct FootprintSample {
    s: LeanSample,
    smooth_share: f32,
}

fn sample_material_footprint(uv: vec2<f32>, ddx: vec2<f32>, ddy: vec2<f32>) -> FootprintSample {
    let size = vec2<f32>(textureDimensions(lean2_tex, 0));
    let scale = exp2(material.lod_bias);
    let dx = ddx * scale;
    let dy = ddy * scale;
    var out: FootprintSample;
    if material.exact_taps > 0u {
        let n = level0_grid_taps(dx * size, dy * size, material.exact_taps);
        out.s = level0_grid(uv, dx, dy, n);
        out.smooth_share = smooth_share(1.0, n);
        return out;
    }
    let f = pixel_footprint(dx * size, dy * size);
    let w = level0_share(f.level);
    out.s.n = vec3<f32>(0.0);
    out.s.b = vec2<f32>(0.0);
    out.s.m = vec3<f32>(0.0);
    out.smooth_share = 0.0;
    if w > 0.0 {
        let n = level0_grid_taps(dx * size, dy * size, LEVEL0_GRID_TAPS);
        let g = level0_grid(uv, dx, dy, n);
        out.s.n = w * g.n;
        out.s.b = w * g.b;
        out.s.m = w * g.m;
        out.smooth_share = smooth_share(w, n);
    }
    if w < 1.0 {
        let level = max(f.level, 1.0);
        let step = f.axis * f.spacing / size;
        var t1 = vec4<f32>(0.0);
        var t2 = vec4<f32>(0.0);
        for (var i = 0u; i < f.taps; i++) {
            let p = uv + step * (f32(i) - 0.5 * f32(f.taps - 1u));
            t1 += textureSampleLevel(lean1_tex, material_sampler, p, level);
            t2 += textureSampleLevel(lean2_tex, material_sampler, p, level);
        }
        let a = decode_material(t1 / f32(f.taps), t2 / f32(f.taps));
        out.s.n += (1.0 - w) * a.n;
        out.s.b += (1.0 - w) * a.b;
        out.s.m += (1.0 - w) * a.m;
    }
    return out;
}

// The interpolated surface's moments over the pixel's box, the parallelogram of the UV
// derivatives ddx, ddy, as the reference's samples see them, by an n x n grid of level-0
// taps. A bilinear fetch of moments mixes four texels' `M_i = B_i B_i^T + C_i` (C_i a
// texel's own covariance: 0 for a map of normals, a pre-softened map's blur); the surface at
// that point has the interpolated `B B^T` and `sum w_i C_i`, not the spread between the B_i
// (functions.wgsl, bilinear_spread). Each tap therefore fetches the mean slope alone, and the
// own covariance, which changes as slowly as the map's softening, comes once, from the centre
// (its fetch less its spread less its mean's square). One tap at the centre with its spread
// off would subtract a quantity that changes from pixel to pixel with the texel grid, and
// the smooth term's derivatives of one tap's mean see the same beat.
fn level0_grid(uv: vec2<f32>, ddx: vec2<f32>, ddy: vec2<f32>, n: u32) -> LeanSample {
    let c = decode_material(
        textureSampleLevel(lean1_tex, material_sampler, uv, 0.0),
        textureSampleLevel(lean2_tex, material_sampler, uv, 0.0),
    );
    let q = level0_quad(uv);
    var s = c;
    s.m = c.m - bilinear_spread(q.x, q.y, q.w);
    if n == 1u {
        return s;
    }
    let own = s.m - vec3<f32>(c.b * c.b, c.b.x * c.b.y);
    var b = vec2<f32>(0.0);
    var bb = vec3<f32>(0.0);
    if n == 2u {
        // The default fetch's grid, unrolled (a loop costs lavapipe more than its fetches).
        let e = 0.25 * (ddx + ddy);
        let f = 0.25 * (ddx - ddy);
        let t0 = level0_slope(uv - e);
        let t1 = level0_slope(uv + f);
        let t2 = level0_slope(uv - f);
        let t3 = level0_slope(uv + e);
        s.b = 0.25 * (t0 + t1 + t2 + t3);
        // The diffuse's normal follows the grid's mean slope, for no fetch: the centre's
        // tilted by the slope's change (CLEAN's normal is (B, 1); the pair's level-0 normal
        // has slope B). On the grooved torus at 3.7 texels a pixel the lit interior's RMSE
        // falls from 0.0258 to 0.0172 (the exact bound's averaged normals: 0.0164).
        s.n = c.n + c.n.z * vec3<f32>(s.b - c.b, 0.0);
        let xx = vec4<f32>(t0.x, t1.x, t2.x, t3.x);
        let yy = vec4<f32>(t0.y, t1.y, t2.y, t3.y);
        s.m = 0.25 * vec3<f32>(dot(xx, xx), dot(yy, yy), dot(xx, yy)) + own;
        return s;
    }
    // Larger grids (the exact bound) fetch whole texels, so that the diffuse's shading
    // normal is the footprint's mean too, not the centre's.
    var normal = vec3<f32>(0.0);
    for (var j = 0u; j < n; j++) {
        for (var i = 0u; i < n; i++) {
            let at = (vec2<f32>(f32(i), f32(j)) + 0.5) / f32(n) - 0.5;
            let p = uv + ddx * at.x + ddy * at.y;
            let t = decode_material(
                textureSampleLevel(lean1_tex, material_sampler, p, 0.0),
                textureSampleLevel(lean2_tex, material_sampler, p, 0.0),
            );
            normal += t.n;
            b += t.b;
            bb += vec3<f32>(t.b * t.b, t.b.x * t.b.y);
        }
    }
    let k = 1.0 / f32(n * n);
    s.n = normal * k;
    s.b = b * k;
    s.m = bb * k + own;
    return s;
}

// The level-0 mean slope at uv, bilinearly interpolated: one fetch of the texture that
// holds it (the pair's second, whose X and Y alone make B; CLEAN's one).
fn level0_slope(uv: vec2<f32>) -> vec2<f32> {
    if material.texture_layout == LAYOUT_CLEAN {
        let t = textureSampleLevel(lean1_tex, material_sampler, uv, 0.0);
        return decode_material(t, t).b;
    }
    return decode_material(vec4<f32>(0.5), textureSampleLevel(lean2_tex, material_sampler, uv, 0.0)).b;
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
