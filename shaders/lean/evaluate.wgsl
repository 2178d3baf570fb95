// evaluate.wgsl: shading functions of functions.wgsl evaluated at given inputs, one
// invocation each. The runtime's tests run them against their CPU twins; an engine can run
// them to check its own port.
// cs_evaluate, the roughness layout's (ggx_ndf, geometric_aa_alpha2; lean_core::ggx):
//   input.a = (n.h, alpha^2, sigma^2, kappa), input.b.xyz = dn/dx, input.c.xyz = dn/dy
//   output  = (D(n.h, alpha^2), filtered alpha^2, D(n.h, filtered alpha^2), 0)
// cs_evaluate_pixel, the pixel terms' (pixel_footprint, smooth_variance; lean_core::pixel):
//   input.a = (ddx.xy, ddy.xy) in texels, input.b = (dmu/dx.xy, dmu/dy.xy),
//   input.c.xyz = (k, kappa, the exact grid's most taps an axis)
//   output[3i] = (level, axis.xy, spacing), output[3i + 1] = (taps, Sigma_smooth xx, yy, xy),
//   output[3i + 2] = (level-0 grid taps: default, exact; level0_share(level),
//                     smooth_share(level0_share(level), default grid taps))

struct EvalInput {
    a: vec4<f32>,
    b: vec4<f32>,
    c: vec4<f32>,
}

@group(0) @binding(0) var<storage, read> eval_inputs: array<EvalInput>;
@group(0) @binding(1) var<storage, read_write> eval_outputs: array<vec4<f32>>;

@compute @workgroup_size(64)
fn cs_evaluate(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= arrayLength(&eval_inputs) {
        return;
    }
    let x = eval_inputs[i];
    let filtered = geometric_aa_alpha2(x.a.y, x.b.xyz, x.c.xyz, x.a.z, x.a.w);
    eval_outputs[i] = vec4<f32>(ggx_ndf(x.a.x, x.a.y), filtered, ggx_ndf(x.a.x, filtered), 0.0);
}

@compute @workgroup_size(64)
fn cs_evaluate_pixel(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= arrayLength(&eval_inputs) {
        return;
    }
    let x = eval_inputs[i];
    let f = pixel_footprint(x.a.xy, x.a.zw);
    let c = smooth_variance(x.b.xy, x.b.zw, x.c.x, x.c.y);
    eval_outputs[3u * i] = vec4<f32>(f.level, f.axis, f.spacing);
    eval_outputs[3u * i + 1u] = vec4<f32>(f32(f.taps), c);
    let grid = level0_grid_taps(x.a.xy, x.a.zw, LEVEL0_GRID_TAPS);
    let exact = level0_grid_taps(x.a.xy, x.a.zw, u32(x.c.z));
    let w = level0_share(f.level);
    eval_outputs[3u * i + 2u] = vec4<f32>(f32(grid), f32(exact), w, smooth_share(w, grid));
}
