// composite.wgsl: the final image of the control version C: the blurred lit diffuse plus the
// unblurred specular, the background where nothing was drawn.

@group(0) @binding(0) var composite_color: texture_2d<f32>;
@group(0) @binding(1) var composite_specular: texture_2d<f32>;
@group(0) @binding(2) var composite_depth: texture_2d<f32>;
@group(0) @binding(3) var<uniform> composite_frame: Frame;

@fragment
fn fs_composite(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    let c = vec2<i32>(frag.xy);
    if textureLoad(composite_depth, c, 0).x <= 0.0 {
        return vec4<f32>(composite_frame.background.rgb, 1.0); // nothing drawn here
    }
    return vec4<f32>(textureLoad(composite_color, c, 0).rgb + textureLoad(composite_specular, c, 0).rgb, 1.0);
}
