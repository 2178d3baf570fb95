// geometry.wgsl: what the two geometry passes (projection for the LEAN modes, control's
// forward pass for C) share: the per-frame and per-object bindings, the vertex layout, the
// transform to view space and the per-pixel tangent frame.

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<uniform> object: Object;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) tangent: vec4<f32>,    // xyz tangent, w handedness (+-1)
    @location(3) uv: vec2<f32>,
}

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) view_pos: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) tangent: vec4<f32>,
    @location(3) uv: vec2<f32>,
}

fn to_view(v: VertexIn) -> VertexOut {
    let p = object.model_view * vec4<f32>(v.position, 1.0);
    var out: VertexOut;
    out.clip = frame.proj * p;
    out.view_pos = p.xyz;
    out.normal = (object.normal_view * vec4<f32>(v.normal, 0.0)).xyz;
    out.tangent = vec4<f32>((object.model_view * vec4<f32>(v.tangent.xyz, 0.0)).xyz, v.tangent.w);
    out.uv = v.uv;
    return out;
}

// Orthonormal tangent frame (t, b, n) in view space, Gram-Schmidt after interpolation; back
// faces flip the normal. tangent.w is mikktspace's sign for UVs with v pointing down the image
// (wgpu's convention); the normal map's +Y points up the image (OpenGL), i.e. toward -v.
fn tangent_frame(in: VertexOut, front: bool) -> mat3x3<f32> {
    var n = normalize(in.normal);
    if !front {
        n = -n;
    }
    let t = normalize(in.tangent.xyz - n * dot(n, in.tangent.xyz));
    let b = -cross(n, t) * select(-1.0, 1.0, in.tangent.w >= 0.0);
    return mat3x3<f32>(t, b, n);
}
