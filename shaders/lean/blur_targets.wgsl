// blur_targets.wgsl: what the G-buffer blurs write (the LBB blur and the thesis's LCB
// control blur): the blurred LEAN and diffuse targets, and with them the cascade's
// weighted sums.

struct BlurTargets {
    @location(0) lean: vec4<f32>,
    @location(1) diffuse: vec4<f32>,
}

struct BlurAccumTargets {
    @location(0) lean: vec4<f32>,
    @location(1) diffuse: vec4<f32>,
    @location(2) accum_lean: vec4<f32>,
    @location(3) accum_diffuse: vec4<f32>,
}

// The blurred targets plus their contribution to the cascade: the LEAN moments weighted by
// the step's scalar weight `w.a`, the diffuse colour per channel by `w.rgb`.
fn blur_accumulated(lean: vec4<f32>, diffuse: vec4<f32>, w: vec4<f32>) -> BlurAccumTargets {
    return BlurAccumTargets(lean, diffuse, lean * w.a, vec4<f32>(diffuse.rgb * w.rgb, diffuse.a * w.a));
}
