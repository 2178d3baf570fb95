// blur_compute.wgsl: the bilateral blur of blur.wgsl as a compute shader with
// workgroup-shared tiles: each workgroup loads a 64-pixel line segment plus its apron into
// shared memory once, and every tap reads from there. One dispatch per direction; the
// accumulation is explicit (accum_out = accum_in + weight * result) since storage textures
// cannot blend.

const TILE: u32 = 64u;
const APRON: u32 = 48u;          // largest half_taps * step_px supported, in pixels

@group(0) @binding(0) var<uniform> params: BlurParams;
@group(0) @binding(1) var src_lean: texture_2d<f32>;
@group(0) @binding(2) var src_diffuse: texture_2d<f32>;
@group(0) @binding(3) var surface_tex: texture_2d<f32>;
@group(0) @binding(4) var dst_lean: texture_storage_2d<rgba16float, write>;
@group(0) @binding(5) var dst_diffuse: texture_storage_2d<rgba16float, write>;
@group(0) @binding(6) var accum_lean_in: texture_2d<f32>;
@group(0) @binding(7) var accum_diffuse_in: texture_2d<f32>;
@group(0) @binding(8) var accum_lean_out: texture_storage_2d<rgba16float, write>;
@group(0) @binding(9) var accum_diffuse_out: texture_storage_2d<rgba16float, write>;

var<workgroup> tile_lean: array<vec4<f32>, 160>;
var<workgroup> tile_diffuse: array<vec4<f32>, 160>;
var<workgroup> tile_pos: array<vec2<f32>, 160>;   // linear depth, mask

@compute @workgroup_size(64, 1, 1)
fn cs_blur(@builtin(workgroup_id) wg: vec3<u32>, @builtin(local_invocation_index) li: u32) {
    let size = vec2<i32>(textureDimensions(surface_tex));
    let horizontal = params.direction.x > 0.5;
    // Workgroup wg covers TILE pixels of one line: (x0 .. x0+TILE) in line `line`.
    let line = i32(wg.y);
    let x0 = i32(wg.x * TILE);
    let along = select(size.y, size.x, horizontal);
    // Fill the tile and its apron (TILE + 2 * APRON = 160 entries, 64 threads: 3 rounds).
    for (var r = 0u; r < 3u; r++) {
        let slot = li + r * TILE;
        if slot < TILE + 2u * APRON {
            let a = clamp(x0 + i32(slot) - i32(APRON), 0, along - 1);
            let q = select(vec2<i32>(line, a), vec2<i32>(a, line), horizontal);
            let p = textureLoad(surface_tex, q, 0);
            tile_lean[slot] = textureLoad(src_lean, q, 0);
            tile_diffuse[slot] = textureLoad(src_diffuse, q, 0);
            tile_pos[slot] = p.xw;
        }
    }
    workgroupBarrier();
    let a = x0 + i32(li);
    let other = select(size.x, size.y, horizontal);
    if a >= along || line >= other {
        return;
    }
    let q = select(vec2<i32>(line, a), vec2<i32>(a, line), horizontal);
    let centre_slot = i32(li + APRON);
    let centre = tile_pos[centre_slot];
    var lean = tile_lean[centre_slot];
    var diffuse = tile_diffuse[centre_slot];
    if centre.y > 1.5 {
        // The taps as in blur.wgsl: the uniform's in pixels, this pixel's on the surface.
        var taps = vec3<f32>(params.step_px, params.sigma_px, 1.0);
        var slope = 0.0;
        if params.kernel == KERNEL_SURFACE {
            let g = textureLoad(surface_tex, q, 0).yz;
            let frag = vec2<f32>(q) + 0.5;
            let scale = surface_scale(frag, centre.x, g, params.direction, params.rays, params.focus);
            taps = local_taps(params.blur_sigma_px * scale, params.half_taps);
            slope = dot(g, params.direction);
        }
        var sl = vec4<f32>(0.0);
        var sd = vec4<f32>(0.0);
        var wsum = 0.0;
        let h = select(0, i32(params.half_taps), taps.y > 0.0);
        for (var k = -h; k <= h; k++) {
            let o = clamp(i32(round(f32(k) * taps.x)), -i32(APRON), i32(APRON));
            let d = f32(o);
            // Taps beyond the image edge clamp to it, like the fragment version.
            let t = clamp(a + o, 0, along - 1);
            let s = centre_slot + t - a;
            let p = tile_pos[s];
            if p.y <= 1.5 {
                continue;
            }
            let dz = (p.x - centre.x - f32(t - a) * slope) * params.sensitivity;
            let w = select(gauss(d, taps.y), taps.z, k == 0) * exp(-0.5 * dz * dz);
            sl += w * tile_lean[s];
            sd += w * tile_diffuse[s];
            wsum += w;
        }
        lean = sl / wsum;
        diffuse = sd / wsum;
    }
    textureStore(dst_lean, q, lean);
    textureStore(dst_diffuse, q, diffuse);
    if params.accumulate == 1u {
        let w = params.weights;
        textureStore(accum_lean_out, q, textureLoad(accum_lean_in, q, 0) + lean * w.a);
        textureStore(accum_diffuse_out, q, textureLoad(accum_diffuse_in, q, 0) + vec4<f32>(diffuse.rgb * w.rgb, diffuse.a * w.a));
    }
}
