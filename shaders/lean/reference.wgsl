// reference.wgsl: the supersampled ground truth of a frame (docs/RESULTS.md, "Ground truth").
// The runtime draws the mesh once per sub-pixel sample, the projection jittered by the
// sample's offset; each fragment shades its own point from the level-0 normal map with an
// explicit LOD 0 fetch: no MIP filtering, no LEAN moments, no blur. The point's microfacet
// lobe is the base lobe around its own normal, moved into the view plane and lit by the
// modes' BRDF (lighting.wgsl), so the reference and the modes differ only in filtering.
// accumulate.wgsl sums the samples.

@group(1) @binding(0) var<uniform> material: Material;
@group(1) @binding(1) var color_tex: texture_2d<f32>;
@group(1) @binding(2) var normal_tex: texture_2d<f32>;     // unit tangent-space normals, level 0 only
@group(1) @binding(3) var level0_sampler: sampler;

@vertex
fn vs_reference(v: VertexIn) -> VertexOut {
    return to_view(v);
}

@fragment
fn fs_reference(in: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    let tbn = tangent_frame(in, front);
    let albedo = textureSampleLevel(color_tex, level0_sampler, in.uv, 0.0).rgb;
    // Bilinear between level-0 texels (the surface the map describes), renormalised.
    let nt = normalize(textureSampleLevel(normal_tex, level0_sampler, in.uv, 0.0).xyz);
    let z = max(nt.z, Z_EPS);
    let vm = to_view_plane(tbn[0], tbn[1], tbn[2], nt.xy / z, vec3<f32>(0.0), material.base_variance);
    let n = normalize(tbn[0] * nt.x + tbn[1] * nt.y + tbn[2] * z);
    let c = lit_diffuse(albedo, n, in.view_pos) + specular(in.view_pos, vm.mu, vm.m);
    return vec4<f32>(c, 1.0);
}
