// functions.wgsl: the LEAN math of SPEC sections 2-4 and 7.1. Each function has a CPU twin in
// crates/lean-core/src/eval.rs with the same guards and constants; the runtime tests compare
// them pixel by pixel.

const PI: f32 = 3.14159265358979;
const DET_EPS: f32 = 1e-12;
const MIN_VARIANCE: f32 = 1e-6;
const Z_EPS: f32 = 1e-4;
const VIEW_MZ_MIN: f32 = 0.05;

// A LEAN texel unpacked: mean normal, mean slope, second moments (xx, yy, xy).
struct LeanSample {
    n: vec3<f32>,
    b: vec2<f32>,
    m: vec3<f32>,
}

// A guarded 2D Gaussian over slopes.
struct Lobe {
    mean: vec2<f32>,
    cov: vec3<f32>,             // xx, yy, xy (base variance included)
    det: f32,
}

// lean1 = (N.x, N.y, N.z, M.xy), lean2 = (B.x, B.y, M.xx, M.yy); unorm maps use the thesis
// packing with scale sc.
fn lean_unpack(t1: vec4<f32>, t2: vec4<f32>, sc: f32, packed: bool) -> LeanSample {
    var s: LeanSample;
    if packed {
        s.n = vec3<f32>(2.0 * t1.xy - 1.0, t1.z);
        s.b = (2.0 * t2.xy - 1.0) * sc;
        s.m = vec3<f32>(t2.z, t2.w, 2.0 * t1.w - 1.0) * (sc * sc);
    } else {
        s.n = t1.xyz;
        s.b = t2.xy;
        s.m = vec3<f32>(t2.z, t2.w, t1.w);
    }
    return s;
}

// Which textures a material's two bindings hold (Material.texture_layout, docs/FORMATS.md "Layouts").
const LAYOUT_LEAN: u32 = 0u;        // the pair: lean1, lean2
const LAYOUT_CLEAN: u32 = 1u;       // (B.x, B.y, m, 1) in both bindings
const LAYOUT_ROUGHNESS: u32 = 2u;   // 0.5 n + 0.5, and the roughness (R, or G of an ORM texture)

// Any layout's filtered texel as LEAN moments, so every pass after it (the view-plane move,
// the blurs, the BRDF) is the pair's. CLEAN's per-axis variance is m - |B|^2 / 2; the
// roughness layout's is r^4 / 2 (Beckmann's alpha^2 = 2 sigma^2 with alpha = r^2, the base
// roughness folded in), its normal's Y flipped by y_sign for a DirectX-convention texture.
// CPU twins: lean_core::clean::CleanTexel::lobe and lean_core::roughness::texel_lobe.
fn layout_sample(t1: vec4<f32>, t2: vec4<f32>, sc: f32, packed: bool, texture_layout: u32, y_sign: f32, rough_channel: u32) -> LeanSample {
    if texture_layout == LAYOUT_LEAN {
        return lean_unpack(t1, t2, sc, packed);
    }
    var s: LeanSample;
    var v: f32;
    if texture_layout == LAYOUT_CLEAN {
        s.b = t1.xy;
        v = max(t1.z - 0.5 * dot(s.b, s.b), 0.0);
        s.n = vec3<f32>(s.b, 1.0);
    } else {
        let n = vec3<f32>(2.0 * t1.x - 1.0, y_sign * (2.0 * t1.y - 1.0), 2.0 * t1.z - 1.0);
        s.b = n.xy / max(n.z, Z_EPS);
        let r = select(t2.x, t2.y, rough_channel == 1u);
        v = 0.5 * r * r * r * r;
        s.n = n;
    }
    s.m = vec3<f32>(v + s.b.x * s.b.x, v + s.b.y * s.b.y, s.b.x * s.b.y);
    return s;
}

// Covariance plus base variance, with the guards: negative variances clamp to 0, a
// degenerate determinant falls back to the isotropic base lobe.
fn lobe_from_covariance(mean: vec2<f32>, cov: vec3<f32>, base_variance: f32) -> Lobe {
    let base = max(base_variance, 0.0);
    var l: Lobe;
    l.mean = mean;
    l.cov = vec3<f32>(max(cov.x, 0.0) + base, max(cov.y, 0.0) + base, cov.z);
    l.det = l.cov.x * l.cov.y - l.cov.z * l.cov.z;
    if !(l.det > DET_EPS) {
        let v = max(base, MIN_VARIANCE);
        l.cov = vec3<f32>(v, v, 0.0);
        l.det = v * v;
    }
    return l;
}

fn lobe_from_moments(b: vec2<f32>, m: vec3<f32>, base_variance: f32) -> Lobe {
    let cov = vec3<f32>(m.x - b.x * b.x, m.y - b.y * b.y, m.z - b.x * b.y);
    return lobe_from_covariance(b, cov, base_variance);
}

// Slope-space density P(s) (normalised over the slope plane; paper errata: 2 pi).
fn lobe_density(l: Lobe, s: vec2<f32>) -> f32 {
    let d = s - l.mean;
    let e = (d.x * d.x * l.cov.y + d.y * d.y * l.cov.x - 2.0 * d.x * d.y * l.cov.z) / l.det;
    return exp(-0.5 * e) / (2.0 * PI * sqrt(l.det));
}

// NDF in the lobe's own frame: P(h.xy / h.z) / h.z^4.
fn lobe_ndf(l: Lobe, h: vec3<f32>) -> f32 {
    if h.z <= 0.0 {
        return 0.0;
    }
    let hz = max(h.z, Z_EPS);
    return lobe_density(l, h.xy / hz) / (hz * hz * hz * hz);
}

// View-space NDF of a view-plane lobe (SPEC 7.1): P_v(h.xy/h.z) / (h.z^3 (h . n)), n the
// direction of the mean view slope.
fn lobe_ndf_view(l: Lobe, h: vec3<f32>) -> f32 {
    if h.z <= 0.0 {
        return 0.0;
    }
    let n = normalize(vec3<f32>(l.mean, 1.0));
    let hn = dot(h, n);
    if hn <= 0.0 {
        return 0.0;
    }
    let hz = max(h.z, Z_EPS);
    return lobe_density(l, h.xy / hz) / (hz * hz * hz * max(hn, Z_EPS));
}

// The roughness layout as an engine shades it (CPU twins in lean_core::ggx): the GGX NDF with
// alpha^2 = r^4 from the baked perceptual roughness r.
fn ggx_ndf(n_dot_h: f32, alpha2: f32) -> f32 {
    if n_dot_h <= 0.0 {
        return 0.0;
    }
    let d = n_dot_h * n_dot_h * (alpha2 - 1.0) + 1.0;
    return alpha2 / (PI * d * d);
}

// Tokuyoshi & Kaplanyan 2019: alpha^2 widened by the shading normal's variance over the pixel
// footprint, from its screen-space derivatives (dpdx/dpdy of the normal in a fragment shader):
// sigma2 the pixel filter's variance (0.25 px^2 by default), kappa the clamp (0.18). The
// baked roughness carries the normal map's variance; this adds the mesh's curvature.
fn geometric_aa_alpha2(alpha2: f32, dndx: vec3<f32>, dndy: vec3<f32>, sigma2: f32, kappa: f32) -> f32 {
    let variance = sigma2 * (dot(dndx, dndx) + dot(dndy, dndy));
    return clamp(alpha2 + min(2.0 * variance, kappa), 0.0, 1.0);
}

fn schlick(f0: f32, v_dot_h: f32) -> f32 {
    let c = pow(1.0 - clamp(v_dot_h, 0.0, 1.0), 5.0);
    return f0 + (1.0 - f0) * c;
}

// Smith masking for a Gaussian slope distribution along w (frame: z = macro normal), Walter
// et al.'s rational approximation; the mean slope offset is ignored.
fn smith_g1(l: Lobe, w: vec3<f32>) -> f32 {
    if w.z <= 0.0 {
        return 0.0;
    }
    let tan_t = sqrt(max(1.0 - w.z * w.z, 0.0)) / w.z;
    if tan_t < 1e-6 {
        return 1.0;
    }
    let r2 = dot(w.xy, w.xy);
    let var_w = (w.x * w.x * l.cov.x + w.y * w.y * l.cov.y + 2.0 * w.x * w.y * l.cov.z) / max(r2, 1e-12);
    let a = 1.0 / (sqrt(2.0 * var_w) * tan_t);
    if a >= 1.6 {
        return 1.0;
    }
    let lambda = (1.0 - 1.259 * a + 0.396 * a * a) / (3.535 * a + 2.181 * a * a);
    return 1.0 / (1.0 + lambda);
}

fn guard_z(z: f32) -> f32 {
    if abs(z) >= VIEW_MZ_MIN {
        return z;
    }
    return select(-VIEW_MZ_MIN, VIEW_MZ_MIN, z >= 0.0);
}

// A slope distribution moved into the view plane: mean mu_v and second moments M_v.
struct ViewMoments {
    mu: vec2<f32>,
    m: vec3<f32>,               // xx, yy, xy
}

// SPEC 7.1: mu_v = s(B), Sigma_v = J (Sigma_t + base I) J^T, M_v = Sigma_v + mu mu^T, with
// (t, b, n) the pixel's tangent frame in view space.
fn to_view_plane(t: vec3<f32>, b: vec3<f32>, n: vec3<f32>, mean: vec2<f32>, cov_t: vec3<f32>, base_variance: f32) -> ViewMoments {
    let m = t * mean.x + b * mean.y + n;
    let mz = guard_z(m.z);
    let mu = m.xy / mz;
    let j1 = (t.xy - mu * t.z) / mz;
    let j2 = (b.xy - mu * b.z) / mz;
    let sxx = max(cov_t.x, 0.0) + base_variance;
    let syy = max(cov_t.y, 0.0) + base_variance;
    let sxy = cov_t.z;
    let rx = vec2<f32>(j1.x, j2.x);
    let ry = vec2<f32>(j1.y, j2.y);
    let vxx = rx.x * rx.x * sxx + rx.y * rx.y * syy + 2.0 * rx.x * rx.y * sxy;
    let vyy = ry.x * ry.x * sxx + ry.y * ry.y * syy + 2.0 * ry.x * ry.y * sxy;
    let vxy = rx.x * ry.x * sxx + rx.y * ry.y * syy + (rx.x * ry.y + rx.y * ry.x) * sxy;
    var out: ViewMoments;
    out.mu = mu;
    out.m = vec3<f32>(vxx + mu.x * mu.x, vyy + mu.y * mu.y, vxy + mu.x * mu.y);
    return out;
}

// SPEC section 9: the variance a pixel sees. CPU twins in lean_core::pixel.

// The footprint of a pixel in texture space, as a fetch that matches it (CPU twin:
// lean_core::pixel::Footprint). A box pixel's footprint has covariance
// K = (ddx ddx^T + ddy ddy^T) / 12 (in texels^2, ddx and ddy the texel-space derivatives).
// Bilinear filtering at a level of texel size s mixes the texel's own content, a box of s,
// with a tent of s: spatial variance s^2 / 4 per axis. So the level is the one with
// s^2 / 4 = K's minor eigenvalue, and `taps` samples spaced `spacing` along the major axis
// (variance spacing^2 (taps^2 - 1) / 12) add the rest; taps never leave a gap wider than a
// texel, and past FOOTPRINT_MAX_TAPS the level coarsens instead. Magnified, one tap.
const FOOTPRINT_MAX_TAPS: u32 = 8u;

struct Footprint {
    level: f32,                 // log2 s (below 0: level 0, magnified)
    axis: vec2<f32>,            // the major axis, unit, in texels
    spacing: f32,               // between taps, in texels
    taps: u32,
}

fn pixel_footprint(ddx: vec2<f32>, ddy: vec2<f32>) -> Footprint {
    let kxx = (ddx.x * ddx.x + ddy.x * ddy.x) / 12.0;
    let kyy = (ddx.y * ddx.y + ddy.y * ddy.y) / 12.0;
    let kxy = (ddx.x * ddx.y + ddy.x * ddy.y) / 12.0;
    let half_trace = 0.5 * (kxx + kyy);
    let d = sqrt(max(0.25 * (kxx - kyy) * (kxx - kyy) + kxy * kxy, 0.0));
    let major = half_trace + d;
    let minor = max(half_trace - d, 0.0);
    var f: Footprint;
    f.axis = vec2<f32>(1.0, 0.0);
    if abs(kxy) > 1e-20 {
        f.axis = normalize(vec2<f32>(major - kyy, kxy));
    } else if kyy > kxx {
        f.axis = vec2<f32>(0.0, 1.0);
    }
    var s = max(2.0 * sqrt(minor), 1e-6);
    let extra = major - minor;
    // The fewest taps no more than s apart: spacing^2 (taps^2 - 1) / 12 = extra.
    let needed = ceil(sqrt(12.0 * extra / (s * s) + 1.0) - 1e-4);
    f.taps = u32(clamp(needed, 1.0, f32(FOOTPRINT_MAX_TAPS)));
    let n2 = f32(f.taps * f.taps);
    if f.taps == 1u {
        f.spacing = 0.0;
    } else {
        f.spacing = sqrt(12.0 * extra / (n2 - 1.0));
        if f.spacing > s {
            // Too long for the taps: the level coarsens until they reach, spacing = s, and
            // s^2 / 4 + s^2 (taps^2 - 1) / 12 = major.
            s = sqrt(12.0 * major / (n2 + 2.0));
            f.spacing = s;
        }
    }
    f.level = log2(s);
    if f.level <= 0.0 {
        // Level 0 holds no spread of its own: one fetch, whose bilinear spread comes off, and
        // the smooth term carries the map's variation over the whole footprint
        // (projection.wgsl).
        f.taps = 1u;
        f.spacing = 0.0;
    }
    return f;
}

// The share of level 0 in a footprint fetch at `level` (trilinear's weight), which
// material.wgsl's level0_grid fetches.
fn level0_share(level: f32) -> f32 {
    return 1.0 - clamp(level, 0.0, 1.0);
}

// Taps an axis of a level-0 grid over a footprint whose texel-space derivatives are ddx, ddy:
// the fewest no more than half a texel apart along its longer edge, at most `max_taps`.
// LEVEL0_GRID_TAPS in level 0's share of the default fetch (CPU twin:
// lean_core::pixel::level0_grid_taps).
const LEVEL0_GRID_TAPS: u32 = 2u;

fn level0_grid_taps(ddx: vec2<f32>, ddy: vec2<f32>, max_taps: u32) -> u32 {
    let edge = max(length(ddx), length(ddy));
    return u32(clamp(ceil(2.0 * edge), 1.0, f32(max_taps)));
}

// The share of the map's variation the smooth term carries for a fetch whose level-0 share
// is `level0` read by an n x n grid: what the grid misses of a box pixel's variance, 1 / n^2
// of it for a slope field linear across the pixel (CPU twin: lean_core::pixel::smooth_share).
fn smooth_share(level0: f32, n: u32) -> f32 {
    return level0 / f32(n * n);
}

// The spread bilinear filtering adds by mixing four texels of means (x[i], y[i]) with
// weights w: sum w m m^T - (sum w m)(sum w m)^T, as (xx, yy, xy).
fn bilinear_spread(x: vec4<f32>, y: vec4<f32>, w: vec4<f32>) -> vec3<f32> {
    let mx = dot(w, x);
    let my = dot(w, y);
    let dx = x - mx;
    let dy = y - my;
    return vec3<f32>(dot(w, dx * dx), dot(w, dy * dy), dot(w, dx * dy));
}

// The change of the view-plane mean slope mu = m.xy / m.z, m = t b_x + b b_y + n, for changes
// dt, db, dn of the frame and dmean of the tangent-space mean slope (to first order).
fn view_slope_change(t: vec3<f32>, b: vec3<f32>, n: vec3<f32>, mean: vec2<f32>, dt: vec3<f32>, db: vec3<f32>, dn: vec3<f32>, dmean: vec2<f32>) -> vec2<f32> {
    let m = t * mean.x + b * mean.y + n;
    let mz = guard_z(m.z);
    let dm = dt * mean.x + db * mean.y + dn + t * dmean.x + b * dmean.y;
    return (dm.xy - (m.xy / mz) * dm.z) / mz;
}

// Sigma_smooth = k (d mu/dx d mu/dx^T + d mu/dy d mu/dy^T) for a pixel filter of variance k
// (px^2 per axis), its trace clamped to kappa so that a silhouette or a depth step, where the
// derivatives jump, cannot blow a lobe up. As (xx, yy, xy).
fn smooth_variance(dmu_dx: vec2<f32>, dmu_dy: vec2<f32>, k: f32, kappa: f32) -> vec3<f32> {
    let c = k * vec3<f32>(
        dmu_dx.x * dmu_dx.x + dmu_dy.x * dmu_dy.x,
        dmu_dx.y * dmu_dx.y + dmu_dy.y * dmu_dy.y,
        dmu_dx.x * dmu_dx.y + dmu_dy.x * dmu_dy.y,
    );
    let trace = c.x + c.y;
    if trace > kappa {
        return c * (kappa / trace);
    }
    return c;
}

// Gaussian weight of a tap at distance x (unnormalised: weights are renormalised anyway).
fn gauss(x: f32, sigma: f32) -> f32 {
    return exp(-0.5 * x * x / max(sigma * sigma, 1e-12));
}

// The view-space ray through pixel position p (pixel centres at +0.5, y down) at linear depth
// 1: a surface point is depth * view_ray (lean_core::screen::SurfaceMetric).
fn view_ray(p: vec2<f32>, rays: vec4<f32>) -> vec3<f32> {
    return vec3<f32>(p * rays.xy + rays.zw, -1.0);
}

// The rays of a projection on a viewport (width, height, ...): clip = proj * view gives
// x / depth = (ndc.x + proj[2][0]) / proj[0][0] with ndc.x = 2 p.x / width - 1, and y alike
// with ndc.y = 1 - 2 p.y / height; this holds under any sub-pixel shift of the projection.
fn pixel_rays(proj: mat4x4<f32>, viewport: vec4<f32>) -> vec4<f32> {
    return vec4<f32>(
        2.0 / (viewport.x * proj[0][0]),
        -2.0 / (viewport.y * proj[1][1]),
        (proj[2][0] - 1.0) / proj[0][0],
        (proj[2][1] + 1.0) / proj[1][1],
    );
}

// How much wider than on a surface facing the camera at the focus depth a kernel along `axis`
// is at pixel position p of a surface at `depth` whose depth changes by `gradient` a pixel:
// the focus surface's pixel step spans focus |axis . rays.xy| world units, this one's
// |d(depth view_ray)/d axis| (0 where the surface is edge-on; SurfaceMetric::scale).
fn surface_scale(p: vec2<f32>, depth: f32, gradient: vec2<f32>, axis: vec2<f32>, rays: vec4<f32>, focus: f32) -> f32 {
    let span = length(dot(gradient, axis) * view_ray(p, rays) + depth * vec3<f32>(axis * rays.xy, 0.0));
    let focus_span = focus * abs(dot(axis, rays.xy));
    return select(0.0, focus_span / span, span > 0.0);
}

// The taps of a blur of `sigma` pixels, built per pixel where the kernel follows the surface
// (lean_core::screen::BlurTaps::local): (step between taps, the weights' width, the centre
// tap's weight). The taps are a whole number of pixels apart (evenly spaced, at least three
// standard deviations of reach) and weigh exp(-o^2 / 2 sigma^2); the centre's weight,
// (q / sigma^2) - m for their mass m and second moment q, gives the taps the variance sigma^2
// exactly (positive: that reach leaves the others' spread above sigma^2). At most 0.1 px: no
// blur (width 0).
fn local_taps(sigma: f32, half_taps: u32) -> vec3<f32> {
    if half_taps == 0u || !(sigma > 0.1) {
        return vec3<f32>(0.0, 0.0, 1.0);
    }
    let step = max(ceil(3.0 * sigma / f32(half_taps)), 1.0);
    var moment = 0.0;
    var mass = 0.0;
    for (var k = 1u; k <= half_taps; k++) {
        let o = round(f32(k) * step);
        let g = exp(-0.5 * o * o / (sigma * sigma));
        moment += 2.0 * g * o * o;
        mass += 2.0 * g;
    }
    return vec3<f32>(step, sigma, max(moment / (sigma * sigma) - mass, 0.0));
}
