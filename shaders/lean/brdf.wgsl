// brdf.wgsl: the final lighting pass (thesis section 8.1.3). Rebuilds the view-plane lobe from
// the blurred mean slope and second moments (base variance was added in the projection),
// evaluates LEAN specular (lighting.wgsl, `specular`) and adds the blurred diffuse.

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<uniform> material: Material;
@group(0) @binding(2) var surface_tex: texture_2d<f32>;
@group(0) @binding(3) var lean_tex: texture_2d<f32>;
@group(0) @binding(4) var diffuse_tex: texture_2d<f32>;

@fragment
fn fs_brdf(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    let c = vec2<i32>(frag.xy);
    let p = textureLoad(surface_tex, c, 0);
    let lean = textureLoad(lean_tex, c, 0);
    let diffuse = textureLoad(diffuse_tex, c, 0);
    if p.w < 0.5 {
        return vec4<f32>(frame.background.rgb, 1.0);
    }
    // The point the pixel centre sees, from its depth (projection.wgsl stores no position).
    let view_pos = p.x * view_ray(frag.xy, pixel_rays(frame.proj, frame.viewport));
    let spec = specular(view_pos, lean.xy, vec3<f32>(lean.z, lean.w, diffuse.a));
    return vec4<f32>(diffuse.rgb + spec, 1.0);
}
