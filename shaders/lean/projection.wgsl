// projection.wgsl: the G-buffer pass of the thesis (its section 8.1.1), corrected.
// Samples the material's textures (any layout: material.wgsl, sample_material) with hardware
// MIP filtering, rebuilds N, B, M, moves the slope distribution into the view plane (SPEC
// 7.1, J Sigma J^T; the thesis's literal matrix multiply is projection_mode 1), and writes:
//   location 0  surface    linear depth, its screen gradient d/dx, d/dy (the triangle's own,
//                          so a silhouette cannot corrupt it: the blurs lay their kernels
//                          on the surface with it); w = 0 background, 1 + sss_mask geometry.
//                          The view-space position is depth * view_ray (functions.wgsl).
//   location 1  lean       view-plane mean slope mu.xy, second moments M.xx, M.yy
//   location 2  diffuse    lit diffuse colour rgb (ambient + diffuse, as the thesis found it
//                          must be lit here), second moment M.xy in a
// The normal is not stored: it follows from mu (n ~ (mu, 1)).

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    return to_view(v);
}

struct GBuffer {
    @location(0) surface: vec4<f32>,
    @location(1) lean: vec4<f32>,
    @location(2) diffuse: vec4<f32>,
}

// The filters LEAN is compared with (docs/RESULTS.md, "Image error"), from the pair's MIP-
// filtered mean normal N: naive MIP mapping shades its direction with the base lobe only;
// Toksvig (2005) adds the isotropic slope variance (1 - |N|) / |N| of its shortening.
const FILTER_LEAN: u32 = 0u;
const FILTER_NAIVE: u32 = 1u;
const FILTER_TOKSVIG: u32 = 2u;

fn normal_filter(s: LeanSample, kind: u32) -> LeanSample {
    if kind == FILTER_LEAN {
        return s;
    }
    let len = max(length(s.n), 1e-6);
    var out: LeanSample;
    out.n = s.n / len;
    out.b = out.n.xy / max(out.n.z, Z_EPS);
    var v = 0.0;
    if kind == FILTER_TOKSVIG {
        v = (1.0 - min(len, 1.0)) / len;
    }
    out.m = vec3<f32>(v + out.b.x * out.b.x, v + out.b.y * out.b.y, out.b.x * out.b.y);
    return out;
}

@fragment
fn fs_main(in: VertexOut, @builtin(front_facing) front: bool) -> GBuffer {
    let frame_tbn = tangent_frame(in, front);
    let t = frame_tbn[0];
    let b = frame_tbn[1];
    let n = frame_tbn[2];
    // Derivatives before any branch: they need uniform control flow.
    let duv_dx = dpdxFine(in.uv);
    let duv_dy = dpdyFine(in.uv);
    let depth = -in.view_pos.z;
    let depth_gradient = vec2<f32>(dpdxFine(depth), dpdyFine(depth));

    let albedo = textureSample(color_tex, material_sampler, in.uv).rgb;
    // SPEC 9 applies to the moment layouts under LEAN filtering; the filters LEAN is compared
    // with, and the roughness layout, sample as engines do.
    let moments = material.normal_filter == FILTER_LEAN && material.texture_layout != LAYOUT_ROUGHNESS;
    let footprint = moments && material.pixel_footprint == 1u;
    var s: LeanSample;
    var map_share = 0.0;
    if footprint {
        let fs = sample_material_footprint(in.uv, duv_dx, duv_dy);
        s = fs.s;
        map_share = fs.smooth_share;
    } else {
        s = normal_filter(sample_material(in.uv), material.normal_filter);
    }
    var cov_t = vec3<f32>(s.m.x - s.b.x * s.b.x, s.m.y - s.b.y * s.b.y, s.m.z - s.b.x * s.b.y);
    // Shading normal of the mean bump for the diffuse term (and the roughness layout's
    // curvature term).
    let nb = normalize(t * s.n.x + b * s.n.y + n * max(s.n.z, 1e-4));

    // The derivatives below sit in branches on uniforms only (uniform control flow), so the
    // methods that use none of them pay for none.
    if material.texture_layout == LAYOUT_ROUGHNESS && material.normal_filter == FILTER_LEAN && material.pixel_variance > 0.0 {
        // Tokuyoshi & Kaplanyan 2019, as engines add it to a roughness map: isotropic, from
        // the shading normal's derivatives (alpha^2 = 2 variance).
        let v = 0.5 * (geometric_aa_alpha2(0.0, dpdxFine(nb), dpdyFine(nb), material.pixel_variance, material.smooth_clamp));
        cov_t += vec3<f32>(v, v, 0.0);
    }

    var vm: ViewMoments;
    if material.projection_mode == 1u {
        // Thesis compatibility: B and M multiplied by the view matrix as if they were
        // directions (not a transform of a distribution; kept to reproduce the thesis).
        let v3 = mat3x3<f32>(frame.view[0].xyz, frame.view[1].xyz, frame.view[2].xyz);
        vm.mu = (v3 * vec3<f32>(s.b, 1.0)).xy;
        let m3 = v3 * s.m;
        vm.m = vec3<f32>(m3.x + material.base_variance, m3.y + material.base_variance, m3.z);
    } else {
        vm = to_view_plane(t, b, n, s.b, cov_t, material.base_variance);
    }
    if moments && material.pixel_variance > 0.0 {
        // The mesh's curvature (and the share of the map's variation the fetch's taps miss)
        // across the pixel: SPEC 9's Sigma_smooth in the view plane, written with the moments
        // so that the blurs and the BRDF pass see the total. A variance share: the mean's
        // change scaled by its square root.
        let map = sqrt(map_share);
        let dmu_dx = view_slope_change(t, b, n, s.b, dpdxFine(t), dpdxFine(b), dpdxFine(n), dpdxFine(s.b) * map);
        let dmu_dy = view_slope_change(t, b, n, s.b, dpdyFine(t), dpdyFine(b), dpdyFine(n), dpdyFine(s.b) * map);
        vm.m += smooth_variance(dmu_dx, dmu_dy, material.pixel_variance, material.smooth_clamp);
    }

    var out: GBuffer;
    out.surface = vec4<f32>(depth, depth_gradient, 1.0 + material.sss_mask);
    out.lean = vec4<f32>(vm.mu, vm.m.x, vm.m.y);
    out.diffuse = vec4<f32>(lit_diffuse(albedo, nb, in.view_pos), vm.m.z);
    return out;
}
