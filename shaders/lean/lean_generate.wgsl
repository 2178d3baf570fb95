// lean_generate.wgsl: the thesis's first pass (its figure 19) on the GPU, for normal maps made
// at run time: a normal map to level 0 of the LEAN pair, then each MIP level by the same
// area-weighted box as lean-core's baker (crates/lean-core/src/mip.rs, `axis_weights`), so
// the two agree. Output is linear float (lean1 = N, M.xy; lean2 = B, M.xx, M.yy).

@group(0) @binding(0) var<uniform> params: GenerateParams;
@group(0) @binding(1) var normal_map: texture_2d<f32>;
@group(0) @binding(2) var src_lean1: texture_2d<f32>;
@group(0) @binding(3) var src_lean2: texture_2d<f32>;
@group(0) @binding(4) var dst_lean1: texture_storage_2d<rgba32float, write>;
@group(0) @binding(5) var dst_lean2: texture_storage_2d<rgba32float, write>;

// The repairs of lean-core's decoder: non-finite or zero vectors become (0, 0, 1); normals
// below z_min are tilted back to it, keeping the direction of xy.
fn repair(v: vec3<f32>) -> vec3<f32> {
    let len2 = dot(v, v);
    // NaN fails every comparison, so it lands in the first branch too.
    if !(len2 > 1e-12) || !(len2 < 1e30) {
        return vec3<f32>(0.0, 0.0, 1.0);
    }
    let n = v * inverseSqrt(len2);
    if n.z >= params.z_min {
        return n;
    }
    let l = length(n.xy);
    if l < 1e-12 {
        return vec3<f32>(0.0, 0.0, 1.0);
    }
    return vec3<f32>(n.xy * (sqrt(1.0 - params.z_min * params.z_min) / l), params.z_min);
}

@compute @workgroup_size(8, 8, 1)
fn cs_base_level(@builtin(global_invocation_id) id: vec3<u32>) {
    if any(id.xy >= params.dst_size) {
        return;
    }
    let c = textureLoad(normal_map, vec2<i32>(id.xy), 0).rgb;
    let n = repair(vec3<f32>(2.0 * c.x - 1.0, (2.0 * c.y - 1.0) * params.y_sign, 2.0 * c.z - 1.0));
    let b = n.xy / n.z;
    textureStore(dst_lean1, vec2<i32>(id.xy), vec4<f32>(n, b.x * b.y));
    textureStore(dst_lean2, vec2<i32>(id.xy), vec4<f32>(b, b.x * b.x, b.y * b.y));
}

// First fine texel and up to three weights of coarse texel i (SPEC: odd sizes weight the
// partly covered texels, no row or column dropped).
struct AxisWeights {
    first: u32,
    w: vec3<f32>,
}

fn axis_weights(src: u32, dst: u32, i: u32) -> AxisWeights {
    let lo = i * src;
    let hi = (i + 1u) * src;
    let first = lo / dst;
    var out: AxisWeights;
    out.first = first;
    out.w = vec3<f32>(0.0);
    for (var k = 0u; k < 3u; k++) {
        let j = first + k;
        let a = max(lo, j * dst);
        let b = min(hi, (j + 1u) * dst);
        if b > a && j < src {
            out.w[k] = f32(b - a) / f32(src);
        }
    }
    return out;
}

@compute @workgroup_size(8, 8, 1)
fn cs_downsample(@builtin(global_invocation_id) id: vec3<u32>) {
    if any(id.xy >= params.dst_size) {
        return;
    }
    let wx = axis_weights(params.src_size.x, params.dst_size.x, id.x);
    let wy = axis_weights(params.src_size.y, params.dst_size.y, id.y);
    var a1 = vec4<f32>(0.0);
    var a2 = vec4<f32>(0.0);
    for (var dy = 0u; dy < 3u; dy++) {
        for (var dx = 0u; dx < 3u; dx++) {
            let w = wx.w[dx] * wy.w[dy];
            if w > 0.0 {
                let q = vec2<i32>(vec2<u32>(wx.first + dx, wy.first + dy));
                a1 += w * textureLoad(src_lean1, q, 0);
                a2 += w * textureLoad(src_lean2, q, 0);
            }
        }
    }
    textureStore(dst_lean1, vec2<i32>(id.xy), a1);
    textureStore(dst_lean2, vec2<i32>(id.xy), a2);
}
