// evaluate.wgsl: the roughness layout's shading functions (functions.wgsl: ggx_ndf,
// geometric_aa_alpha2) evaluated at given inputs, one invocation each. The runtime's tests run
// it against the CPU twins (lean_core::ggx); an engine can run it to check its own port.
//   input.a = (n.h, alpha^2, sigma^2, kappa), input.b.xyz = dn/dx, input.c.xyz = dn/dy
//   output  = (D(n.h, alpha^2), filtered alpha^2, D(n.h, filtered alpha^2), 0)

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
