//! A minimal wgpu program, with no leansss code in it, for the resident-set growth that
//! `tests/frame_memory.rs` finds on lavapipe (docs/SHADERS.md, "Memory over frames"): one
//! quad drawn into an RGBA16F target, 200 frames after a warm-up, the growth of `VmRSS`
//! printed per fragment shader.
//!
//!   cargo run --release -p lean-runtime --example driver_memory [SHADER...] [FLAGS]
//!
//! Shaders (each samples an RGBA16F texture with a mip chain, or none, and writes one
//! colour): `constant`; `sample` (the sample alone); `frame` (the tangent frame
//! interpolated from the vertices, alone); `rotate` (the sample turned by the frame);
//! `bias` (the same through `textureSampleBias` with a uniform bias); `light` (plus
//! normalised Blinn-Phong with a uniform power); `branches` (two textures decoded through
//! the shape of `layout_sample`: an early return into a branchy unpack, then a nested
//! if/else, on uniform values); `inlined` (most of the shader under a branch on a uniform,
//! not taken); `opaque` (the same, its condition through a texel); `stored` (a uniform stored
//! into an array indexed per pixel and used five times). Flags: `--f32` (RGBA32F texels,
//! filtered), `--rewrite` (the uniforms written every frame), `--fresh` (a new uniform buffer
//! and bind group every frame, as the runtime makes them).
//!
//! On Mesa 22.3.6's lavapipe `stored` grows about 68 MiB over 200 frames and every other
//! shader 0 KiB: that driver inlines a uniform stored and used that often, compiling the
//! shader again at every bind and never freeing the copy; on Mesa 25.0.7 `stored` grows
//! 0 KiB too (docs/SHADERS.md, "Memory over frames").

use std::time::Instant;

const SIZE: (u32, u32) = (128, 96);
const FRAMES: usize = 200;
const WARM_UP: usize = 30;
/// The uniform buffer's contents: LOD bias, power, light, the branch choices, scale.
const PARAMS: [f32; 8] = [-0.5, 64.0, 0.3, 0.2, 0.0, 0.0, 1.0, 0.0];

const SHADER: &str = r#"
struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) tangent: vec4<f32>,
    @location(3) uv: vec2<f32>,
}
struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) tangent: vec4<f32>,
    @location(2) uv: vec2<f32>,
}
@group(0) @binding(0) var tex: texture_2d<f32>;
@group(0) @binding(1) var samp: sampler;
struct Params {
    bias: f32,
    power: f32,
    light: vec2<f32>,
    choice: u32,
    packed: u32,
    scale: f32,
    _pad: f32,
}
@group(0) @binding(2) var<uniform> params: Params;
@group(0) @binding(3) var tex2: texture_2d<f32>;

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    out.clip = vec4<f32>(v.position.xy, 0.5, 1.0);
    out.normal = v.normal;
    out.tangent = v.tangent;
    out.uv = v.uv;
    return out;
}

fn frame(in: VertexOut, front: bool) -> mat3x3<f32> {
    let side = select(-1.0, 1.0, front);
    let n = normalize(in.normal) * side;
    let t = normalize(in.tangent.xyz - n * dot(n, in.tangent.xyz));
    let b = cross(n, t) * in.tangent.w;
    return mat3x3<f32>(t, b, n);
}

@fragment
fn fs_rotate(in: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    let f = frame(in, front);
    let s = textureSample(tex, samp, in.uv).xyz;
    let n = normalize(f[0] * s.x + f[1] * s.y + f[2] * max(s.z, 1e-4));
    return vec4<f32>(n * 0.5 + 0.5, 1.0);
}

@fragment
fn fs_bias(in: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    let f = frame(in, front);
    let s = textureSampleBias(tex, samp, in.uv, params.bias).xyz;
    let n = normalize(f[0] * s.x + f[1] * s.y + f[2] * max(s.z, 1e-4));
    return vec4<f32>(n * 0.5 + 0.5, 1.0);
}

@fragment
fn fs_light(in: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    let f = frame(in, front);
    let s = textureSampleBias(tex, samp, in.uv, params.bias).xyz;
    let n = normalize(f[0] * s.x + f[1] * s.y + f[2] * max(s.z, 1e-4));
    let l = normalize(vec3<f32>(params.light, 1.0));
    let h = normalize(l + vec3<f32>(0.0, 0.0, 1.0));
    let spec = pow(max(dot(n, h), 0.0), params.power) * max(dot(n, l), 0.0);
    return vec4<f32>(vec3<f32>(spec), 1.0);
}

struct Texel {
    n: vec3<f32>,
    b: vec2<f32>,
    m: vec3<f32>,
}

fn unpack(t1: vec4<f32>, t2: vec4<f32>, sc: f32, packed: bool) -> Texel {
    var s: Texel;
    if packed {
        s.n = vec3<f32>(2.0 * t1.xy - 1.0, t1.z);
        s.b = (2.0 * t2.xy - 1.0) * sc;
        s.m = vec3<f32>(t2.z, t2.w, 2.0 * t1.w - 1.0) * (sc * sc);
    } else {
        s.n = t1.xyz;
        s.b = t2.xy;
        s.m = vec3<f32>(t2.z, t2.w, t1.w);
    }
    return s;
}

// An early return of a struct built under a branch, then a nested if/else: the shape that
// grows memory per frame (each half alone does not).
fn decode(t: vec4<f32>, t2: vec4<f32>, sc: f32, packed: bool, choice: u32) -> Texel {
    if choice == 0u {
        return unpack(t, t2, sc, packed);
    }
    var s: Texel;
    var v: f32;
    if choice == 1u {
        s.b = t.xy;
        v = max(t.z - 0.5 * dot(s.b, s.b), 0.0);
        s.n = vec3<f32>(s.b, 1.0);
    } else {
        let n = 2.0 * t.xyz - 1.0;
        s.b = n.xy / max(n.z, 1e-4);
        v = 0.5 * t2.x * t2.x * t2.x * t2.x;
        s.n = n;
    }
    s.m = vec3<f32>(v + s.b.x * s.b.x, v + s.b.y * s.b.y, s.b.x * s.b.y);
    return s;
}

@fragment
fn fs_branches(in: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    let f = frame(in, front);
    let t = textureSampleBias(tex, samp, in.uv, params.bias);
    let t2 = textureSampleBias(tex2, samp, in.uv, params.bias);
    let s = decode(t, t2, params.scale, params.packed == 1u, params.choice);
    let n = normalize(f[2] + s.n * 0.001);
    return vec4<f32>(n * 0.5 + 0.5, 1.0);
}

@fragment
fn fs_sample(in: VertexOut) -> @location(0) vec4<f32> {
    let s = textureSample(tex, samp, in.uv).xyz;
    return vec4<f32>(normalize(s + vec3<f32>(0.0, 0.0, 1e-4)) * 0.5 + 0.5, 1.0);
}

@fragment
fn fs_frame(in: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    let f = frame(in, front);
    return vec4<f32>((f[0] + f[1] + f[2]) * 0.25 + 0.5, 1.0);
}

// Most of the shader under a branch on a uniform that is not taken: what Mesa 22.3's
// lavapipe inlines (the uniform's value folded in, the dead branch dropped) and compiles
// again every time the pipeline is bound, never freeing the variant, when inlining removes
// at least half of the shader's SSA values.
fn heavy(c: vec4<f32>) -> vec4<f32> {
    return sin(c * 1.7 + c.yzwx) * cos(c.zwxy - 0.3) + sqrt(abs(c.wxyz)) * 0.25;
}

@fragment
fn fs_inlined(in: VertexOut) -> @location(0) vec4<f32> {
    var c = textureSample(tex, samp, in.uv);
    if params.choice == 7u {
        c = heavy(heavy(heavy(heavy(heavy(heavy(heavy(heavy(c))))))));
    }
    return c;
}

// The same shader with the branch's condition read through a texel of a 1x1 texture, which
// the driver cannot fold: nothing to inline.
@fragment
fn fs_opaque(in: VertexOut) -> @location(0) vec4<f32> {
    var c = textureSample(tex, samp, in.uv);
    let choice = params.choice + u32(textureLoad(tex2, vec2<i32>(0), 0).w * 0.0);
    if choice == 7u {
        c = heavy(heavy(heavy(heavy(heavy(heavy(heavy(heavy(c))))))));
    }
    return c;
}

// A uniform's value stored into function memory the compiler cannot turn into values (an
// array indexed per pixel) and used at least five times: Mesa 22.3's lavapipe then inlines the
// uniform whatever it saves, and so compiles the shader again at every bind.
@fragment
fn fs_stored(in: VertexOut) -> @location(0) vec4<f32> {
    var table: array<f32, 4>;
    let s = params.scale;
    table[0] = s;
    table[1] = params.bias;
    table[2] = params.power;
    table[3] = params.light.x;
    let pick = table[u32(in.uv.x * 3.99)];
    var c = heavy(heavy(textureSample(tex, samp, in.uv) * s));
    c = c * s + vec4<f32>(s * pick, s, s * s, 1.0);
    return c;
}

@fragment
fn fs_constant(in: VertexOut) -> @location(0) vec4<f32> {
    return vec4<f32>(0.5, 0.25, 0.125, 1.0);
}
"#;

/// Resident set size in KiB (Linux: `VmRSS` of `/proc/self/status`).
fn rss_kib() -> i64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("VmRSS:"))
                .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        })
        .unwrap_or(-1)
}

fn main() {
    // Keep Mesa's device-select layer from probing for Wayland (two stray `error:` lines).
    if std::env::var_os("XDG_RUNTIME_DIR").is_none()
        && std::env::var_os("NODEVICE_SELECT").is_none()
    {
        // SAFETY: no other thread exists yet.
        unsafe { std::env::set_var("NODEVICE_SELECT", "1") };
    }
    let mut variants: Vec<String> = std::env::args().skip(1).collect();
    let f32_texels = variants.iter().any(|v| v == "--f32");
    let rewrite = variants.iter().any(|v| v == "--rewrite");
    let fresh_buffers = variants.iter().any(|v| v == "--fresh");
    variants.retain(|v| !v.starts_with("--"));
    let variants: Vec<&str> = if variants.is_empty() {
        vec![
            "constant", "sample", "frame", "rotate", "bias", "light", "branches", "inlined",
            "opaque", "stored",
        ]
    } else {
        variants.iter().map(String::as_str).collect()
    };
    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let adapter = pollster::block_on(instance.request_adapter(&Default::default()))
        .expect("a Vulkan adapter (lavapipe: apt-get install mesa-vulkan-drivers libvulkan1)");
    let info = adapter.get_info();
    let required_features = if f32_texels {
        wgpu::Features::FLOAT32_FILTERABLE
    } else {
        wgpu::Features::empty()
    };
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        required_features,
        ..Default::default()
    }))
    .expect("a device");
    println!(
        "adapter: {} ({}, {:?})",
        info.name, info.driver_info, info.backend
    );

    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("driver_memory"),
        source: wgpu::ShaderSource::Wgsl(SHADER.into()),
    });
    let texture = mip_texture(&device, &queue, 64, f32_texels);
    let view = texture.create_view(&Default::default());
    let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
        address_mode_u: wgpu::AddressMode::Repeat,
        address_mode_v: wgpu::AddressMode::Repeat,
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        mipmap_filter: wgpu::MipmapFilterMode::Linear,
        ..Default::default()
    });
    let target = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("target"),
        size: wgpu::Extent3d {
            width: SIZE.0,
            height: SIZE.1,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba16Float,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
        view_formats: &[],
    });
    let target_view = target.create_view(&Default::default());
    let vertices = quad_vertices();
    let vertex_buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("quad"),
        size: std::mem::size_of_val(&vertices) as u64,
        usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    queue.write_buffer(&vertex_buffer, 0, bytemuck::cast_slice(&vertices));

    let params = uniform_buffer(&device, &queue);

    println!("variant   KiB grown over {FRAMES} frames (after {WARM_UP})   ms a frame");
    for variant in variants {
        let entry = format!("fs_{variant}");
        let pipeline = pipeline(&device, &module, &entry);
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: None,
            layout: &pipeline.get_bind_group_layout(0),
            entries: &bindings(&entry, &view, &sampler, &params),
        });
        let draw = || {
            if rewrite {
                queue.write_buffer(&params, 0, bytemuck::cast_slice(&PARAMS));
            }
            // A uniform buffer and bind group made for this frame, as many renderers do.
            let fresh = fresh_buffers.then(|| {
                let buffer = uniform_buffer(&device, &queue);
                let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: None,
                    layout: &pipeline.get_bind_group_layout(0),
                    entries: &bindings(&entry, &view, &sampler, &buffer),
                });
                (buffer, group)
            });
            let bind_group = fresh.as_ref().map_or(&bind_group, |(_, g)| g);
            let mut encoder = device.create_command_encoder(&Default::default());
            {
                let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: None,
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view: &target_view,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                            store: wgpu::StoreOp::Store,
                        },
                    })],
                    ..Default::default()
                });
                pass.set_pipeline(&pipeline);
                pass.set_bind_group(0, bind_group, &[]);
                pass.set_vertex_buffer(0, vertex_buffer.slice(..));
                pass.draw(0..6, 0..1);
            }
            queue.submit([encoder.finish()]);
            device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
        };
        for _ in 0..WARM_UP {
            draw();
        }
        let before = rss_kib();
        let start = Instant::now();
        for _ in 0..FRAMES {
            draw();
        }
        let ms = start.elapsed().as_secs_f64() * 1e3 / FRAMES as f64;
        println!("{variant:<9} {:>8}   {ms:>28.2}", rss_kib() - before);
    }
}

fn uniform_buffer(device: &wgpu::Device, queue: &wgpu::Queue) -> wgpu::Buffer {
    let params = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("params"),
        size: 32,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    queue.write_buffer(&params, 0, bytemuck::cast_slice(&PARAMS));
    params
}

/// The bindings each variant's shader uses: a binding a shader does not use is not in its
/// derived layout.
fn bindings<'a>(
    entry: &str,
    view: &'a wgpu::TextureView,
    sampler: &'a wgpu::Sampler,
    params: &'a wgpu::Buffer,
) -> Vec<wgpu::BindGroupEntry<'a>> {
    // (texture and sampler, uniforms, second texture)
    let (samples, uniform, second) = match entry {
        "fs_branches" | "fs_opaque" => (true, true, true),
        "fs_inlined" | "fs_stored" => (true, true, false),
        "fs_bias" | "fs_light" => (true, true, false),
        "fs_rotate" | "fs_sample" => (true, false, false),
        _ => (false, false, false),
    };
    let texture = |binding| wgpu::BindGroupEntry {
        binding,
        resource: wgpu::BindingResource::TextureView(view),
    };
    let mut entries = Vec::new();
    if samples {
        entries.push(texture(0));
        entries.push(wgpu::BindGroupEntry {
            binding: 1,
            resource: wgpu::BindingResource::Sampler(sampler),
        });
    }
    if uniform {
        entries.push(wgpu::BindGroupEntry {
            binding: 2,
            resource: params.as_entire_binding(),
        });
    }
    if second {
        entries.push(texture(3));
    }
    entries
}

fn pipeline(device: &wgpu::Device, module: &wgpu::ShaderModule, fs: &str) -> wgpu::RenderPipeline {
    let attributes =
        wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x4, 3 => Float32x2];
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(fs),
        layout: None,
        vertex: wgpu::VertexState {
            module,
            entry_point: Some("vs_main"),
            compilation_options: Default::default(),
            buffers: &[Some(wgpu::VertexBufferLayout {
                array_stride: 12 * 4,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &attributes,
            })],
        },
        primitive: wgpu::PrimitiveState::default(),
        depth_stencil: None,
        multisample: wgpu::MultisampleState::default(),
        fragment: Some(wgpu::FragmentState {
            module,
            entry_point: Some(fs),
            compilation_options: Default::default(),
            targets: &[Some(wgpu::TextureFormat::Rgba16Float.into())],
        }),
        multiview_mask: None,
        cache: None,
    })
}

/// Two triangles covering the middle of the target: position, normal, tangent, uv.
fn quad_vertices() -> [[f32; 12]; 6] {
    let corner = |x: f32, y: f32| {
        [
            x * 0.8,
            y * 0.8,
            0.0,
            0.0,
            0.0,
            1.0,
            1.0,
            0.0,
            0.0,
            1.0,
            x * 4.0,
            y * 4.0,
        ]
    };
    let (a, b, c, d) = (
        corner(-1.0, -1.0),
        corner(1.0, -1.0),
        corner(1.0, 1.0),
        corner(-1.0, 1.0),
    );
    [a, b, c, a, c, d]
}

/// A `size`^2 RGBA16F texture with its full chain, each level a uniform tilted normal.
fn mip_texture(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    size: u32,
    f32_texels: bool,
) -> wgpu::Texture {
    let levels = size.ilog2() + 1;
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("normals"),
        size: wgpu::Extent3d {
            width: size,
            height: size,
            depth_or_array_layers: 1,
        },
        mip_level_count: levels,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: if f32_texels {
            wgpu::TextureFormat::Rgba32Float
        } else {
            wgpu::TextureFormat::Rgba16Float
        },
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    for level in 0..levels {
        let side = (size >> level).max(1);
        let texel = [0.1f32, -0.2, 0.97, 1.0];
        let data: Vec<u8> = if f32_texels {
            (0..side * side)
                .flat_map(|_| texel)
                .flat_map(f32::to_le_bytes)
                .collect()
        } else {
            (0..side * side)
                .flat_map(|_| texel.map(half::f16::from_f32))
                .flat_map(half::f16::to_le_bytes)
                .collect()
        };
        queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &texture,
                mip_level: level,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            &data,
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(side * if f32_texels { 16 } else { 8 }),
                rows_per_image: None,
            },
            wgpu::Extent3d {
                width: side,
                height: side,
                depth_or_array_layers: 1,
            },
        );
    }
    texture
}
