//! The thesis pipeline on wgpu, in three modes (SPEC section 7):
//!
//! * **C**: forward Blinn-Phong -> Jimenez blur cascade on the lit colour -> composite.
//! * **LCB**: LEAN G-buffer -> Jimenez blur cascade on the G-buffer -> LEAN BRDF.
//! * **LBB**: LEAN G-buffer -> bilateral blur cascade on the G-buffer -> LEAN BRDF.
//!
//! Each mode allocates only its own targets. The cascade: an "identity" pass adds the
//! profile's unblurred share to the accumulators, then every Gaussian is a horizontal pass
//! (source -> tmp) and a vertical pass (tmp -> source for the next blur, plus the weighted
//! result added to the accumulators by blending). Every pass is timed with GPU timestamps.

use glam::{Mat4, Vec3};
use lean_core::profile::Profile;
use lean_shaders::Pass;
use lean_shaders::uniforms::{self, BlurParams, ControlBlurParams, DiffParams};
use wgpu::util::DeviceExt;

use crate::Result;
use crate::gpu::Gpu;
use crate::mesh::Vertex;
use crate::readback;
use crate::scene::Scene;
use crate::timing::Timer;

/// Rendering mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Mode {
    /// Control: Jimenez 2009 screen-space SSS on the lit colour.
    C,
    /// LEAN G-buffer with the control's blur.
    Lcb,
    /// LEAN G-buffer with the bilateral blur.
    Lbb,
}

impl Mode {
    pub const ALL: [Mode; 3] = [Mode::C, Mode::Lcb, Mode::Lbb];

    pub fn name(self) -> &'static str {
        match self {
            Mode::C => "C",
            Mode::Lcb => "LCB",
            Mode::Lbb => "LBB",
        }
    }
}

/// Parameters of the SSS and shading (thesis defaults).
#[derive(Debug, Clone)]
pub struct Settings {
    /// Pixels per millimetre of the profile at the reference depth (thesis `sssStrength`).
    pub sss_strength: f32,
    /// Depth sensitivity of the bilateral weight (per scene unit).
    pub sensitivity: f32,
    /// Taps per direction (odd).
    pub taps: u32,
    /// Most blurs in the cascade (the thesis uses 4).
    pub max_blurs: usize,
    /// The diffusion profile (variances in mm^2).
    pub profile: Profile,
    /// Jimenez's depth-difference correction (C and LCB).
    pub correction: f32,
    /// Base Blinn-Phong exponent (base variance `1/(s+2)`, thesis convention).
    pub specular_power: f32,
    /// 0: thesis BRDF; 1: full microfacet.
    pub brdf_mode: u32,
    /// 0: correct view-plane transform; 1: thesis literal multiply.
    pub projection_mode: u32,
    pub specular_color: Vec3,
    /// Clear colour of the background (linear).
    pub background: [f64; 4],
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            sss_strength: uniforms::thesis::SSS_STRENGTH,
            sensitivity: uniforms::thesis::SENSITIVITY,
            taps: uniforms::thesis::TAPS,
            max_blurs: uniforms::thesis::BLURS,
            profile: Profile::skin(),
            correction: 800.0,
            specular_power: 64.0,
            brdf_mode: 0,
            projection_mode: 0,
            specular_color: Vec3::splat(1.0),
            background: [0.02, 0.02, 0.025, 1.0],
        }
    }
}

/// One blur of the cascade: screen-space standard deviation and accumulation weights.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CascadeStep {
    /// Standard deviation of this blur in pixels (it widens the previous result).
    pub sigma_px: f32,
    /// RGB weights and the scalar weight for moments (mean of RGB).
    pub weights: [f32; 4],
}

/// The cascade for the settings ([`lean_core::profile::Profile::cascade`] at a pixel of
/// `1 / sss_strength` mm, at most `max_blurs` blurs), in the passes' form: (identity
/// weights, blurs), each weight vector RGB plus their mean for the moments.
pub fn cascade(settings: &Settings) -> ([f32; 4], Vec<CascadeStep>) {
    let pixel_mm = 1.0 / settings.sss_strength as f64;
    let c = settings.profile.cascade(pixel_mm, 0.05, settings.max_blurs);
    let w4 = |w: [f64; 3]| {
        [
            w[0] as f32,
            w[1] as f32,
            w[2] as f32,
            ((w[0] + w[1] + w[2]) / 3.0) as f32,
        ]
    };
    let steps = c
        .steps
        .iter()
        .map(|st| CascadeStep {
            sigma_px: (st.width_mm * settings.sss_strength as f64) as f32,
            weights: w4(st.weights),
        })
        .collect();
    (w4(c.identity), steps)
}

/// Builds the bind group of one cascade pass from (pipeline, direction, sigma_px, weights,
/// accumulate, read from the tmp targets).
type PassGroup<'a> =
    dyn Fn(&wgpu::RenderPipeline, [f32; 2], f32, [f32; 4], bool, bool) -> wgpu::BindGroup + 'a;

/// Parameters of one Jimenez blur pass matching a Gaussian of `sigma` pixels at depth `focus`:
/// the 7-tap kernel's standard deviation is ~0.35 of its reach, and the reach scales with
/// 1/depth.
fn jimenez_params(
    dir: [f32; 2],
    sigma: f32,
    weights: [f32; 4],
    accumulate: bool,
    focus: f32,
    correction: f32,
) -> ControlBlurParams {
    ControlBlurParams {
        weights,
        direction: dir,
        width_px: sigma * focus / 0.349,
        correction,
        accumulate: accumulate as u32,
        _pad: [0; 3],
    }
}

/// A rendered frame.
pub struct Frame {
    pub image: image::RgbaImage,
    /// Per-pass GPU milliseconds, in pass order (empty without timestamp support).
    pub passes: Vec<(String, f64)>,
}

const HDR: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;
const OUTPUT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
const DEPTH: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

struct Target {
    texture: wgpu::Texture,
    view: wgpu::TextureView,
}

fn target(gpu: &Gpu, label: &str, w: u32, h: u32, format: wgpu::TextureFormat) -> Target {
    let texture = gpu.device.create_texture(&crate::gpu::texture_2d(
        label,
        w,
        h,
        1,
        format,
        wgpu::TextureUsages::RENDER_ATTACHMENT
            | wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_SRC,
    ));
    let view = texture.create_view(&Default::default());
    Target { texture, view }
}

/// Targets of the LEAN modes: position, the two blurred G-buffer targets (also the ping
/// targets of the cascade), tmp and accumulators.
struct LeanTargets {
    position: Target,
    lean: Target,
    diffuse: Target,
    tmp_lean: Target,
    tmp_diffuse: Target,
    acc_lean: Target,
    acc_diffuse: Target,
}

/// Targets of the control mode.
struct ControlTargets {
    color: Target,
    specular: Target,
    depth: Target,
    tmp: Target,
    acc: Target,
}

struct Pipelines {
    projection: wgpu::RenderPipeline,
    blur_h: wgpu::RenderPipeline,
    blur_v: wgpu::RenderPipeline,
    brdf: wgpu::RenderPipeline,
    forward: wgpu::RenderPipeline,
    jimenez_color_h: wgpu::RenderPipeline,
    jimenez_color_v: wgpu::RenderPipeline,
    jimenez_gbuffer_h: wgpu::RenderPipeline,
    jimenez_gbuffer_v: wgpu::RenderPipeline,
    composite: wgpu::RenderPipeline,
    diff: wgpu::RenderPipeline,
}

/// Renders scenes at one size.
pub struct Renderer {
    pub width: u32,
    pub height: u32,
    pub settings: Settings,
    position_format: wgpu::TextureFormat,
    pipelines: Pipelines,
    depth: Target,
    output: Target,
    output_format: wgpu::TextureFormat,
    /// Where the final pass writes during [`Renderer::render_into`].
    target_override: Option<wgpu::TextureView>,
    /// Screen rectangle the blurs run in this frame: the object's projected bounding box
    /// (pixels outside it do not scatter), so blur cost follows the object's coverage.
    blur_rect: Option<[u32; 4]>,
    lean: Option<LeanTargets>,
    control: Option<ControlTargets>,
    linear: wgpu::Sampler,
    timer: Timer,
}

fn module(gpu: &Gpu, pass: Pass) -> wgpu::ShaderModule {
    gpu.device
        .create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(pass.name()),
            source: wgpu::ShaderSource::Wgsl(pass.source().into()),
        })
}

fn additive(format: wgpu::TextureFormat) -> Option<wgpu::ColorTargetState> {
    let add = wgpu::BlendComponent {
        src_factor: wgpu::BlendFactor::One,
        dst_factor: wgpu::BlendFactor::One,
        operation: wgpu::BlendOperation::Add,
    };
    Some(wgpu::ColorTargetState {
        format,
        blend: Some(wgpu::BlendState {
            color: add,
            alpha: add,
        }),
        write_mask: wgpu::ColorWrites::ALL,
    })
}

fn plain(format: wgpu::TextureFormat) -> Option<wgpu::ColorTargetState> {
    Some(format.into())
}

fn fullscreen_pipeline(
    gpu: &Gpu,
    m: &wgpu::ShaderModule,
    entry: &str,
    targets: &[Option<wgpu::ColorTargetState>],
) -> wgpu::RenderPipeline {
    gpu.device
        .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(entry),
            layout: None,
            vertex: wgpu::VertexState {
                module: m,
                entry_point: Some("vs_fullscreen"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: None,
            multisample: wgpu::MultisampleState::default(),
            fragment: Some(wgpu::FragmentState {
                module: m,
                entry_point: Some(entry),
                compilation_options: Default::default(),
                targets,
            }),
            multiview_mask: None,
            cache: None,
        })
}

fn geometry_pipeline(
    gpu: &Gpu,
    m: &wgpu::ShaderModule,
    vs: &str,
    fs: &str,
    targets: &[Option<wgpu::ColorTargetState>],
) -> wgpu::RenderPipeline {
    let attributes =
        wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x4, 3 => Float32x2];
    gpu.device
        .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(fs),
            layout: None,
            vertex: wgpu::VertexState {
                module: m,
                entry_point: Some(vs),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: std::mem::size_of::<Vertex>() as u64,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &attributes,
                })],
            },
            // The shared teapot is not closed: draw both sides (the shaders flip back faces).
            primitive: wgpu::PrimitiveState {
                cull_mode: None,
                ..Default::default()
            },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: DEPTH,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: wgpu::MultisampleState::default(),
            fragment: Some(wgpu::FragmentState {
                module: m,
                entry_point: Some(fs),
                compilation_options: Default::default(),
                targets,
            }),
            multiview_mask: None,
            cache: None,
        })
}

/// The uniform buffers of one frame.
struct FrameUniforms<'a> {
    frame: &'a wgpu::Buffer,
    object: &'a wgpu::Buffer,
    material: &'a wgpu::Buffer,
}

impl Renderer {
    /// Build every pipeline; targets are allocated on first use of a mode.
    pub fn new(gpu: &Gpu, width: u32, height: u32, settings: Settings) -> Self {
        Self::with_output_format(gpu, width, height, settings, OUTPUT)
    }

    /// As [`Renderer::new`], with the final passes writing `format` (a window surface's
    /// format, for [`Renderer::render_into`]). `Rgba8UnormSrgb` or `Bgra8UnormSrgb` for
    /// [`Renderer::render`]'s readback.
    pub fn with_output_format(
        gpu: &Gpu,
        width: u32,
        height: u32,
        settings: Settings,
        format: wgpu::TextureFormat,
    ) -> Self {
        let position_format = if gpu.float32_filterable {
            wgpu::TextureFormat::Rgba32Float
        } else {
            wgpu::TextureFormat::Rgba16Float
        };
        let control_depth = position_format;
        let projection = module(gpu, Pass::Projection);
        let blur = module(gpu, Pass::Blur);
        let brdf = module(gpu, Pass::Brdf);
        let control = module(gpu, Pass::Control);
        let diff = module(gpu, Pass::Diff);
        let pipelines = Pipelines {
            projection: geometry_pipeline(
                gpu,
                &projection,
                "vs_main",
                "fs_main",
                &[plain(position_format), plain(HDR), plain(HDR)],
            ),
            blur_h: fullscreen_pipeline(gpu, &blur, "fs_blur", &[plain(HDR), plain(HDR)]),
            blur_v: fullscreen_pipeline(
                gpu,
                &blur,
                "fs_blur_accumulate",
                &[plain(HDR), plain(HDR), additive(HDR), additive(HDR)],
            ),
            brdf: fullscreen_pipeline(gpu, &brdf, "fs_brdf", &[plain(format)]),
            forward: geometry_pipeline(
                gpu,
                &control,
                "vs_forward",
                "fs_forward",
                &[plain(HDR), plain(HDR), plain(control_depth)],
            ),
            jimenez_color_h: fullscreen_pipeline(gpu, &control, "fs_blur_color", &[plain(HDR)]),
            jimenez_color_v: fullscreen_pipeline(
                gpu,
                &control,
                "fs_blur_color_accumulate",
                &[plain(HDR), additive(HDR)],
            ),
            jimenez_gbuffer_h: fullscreen_pipeline(
                gpu,
                &control,
                "fs_blur_gbuffer",
                &[plain(HDR), plain(HDR)],
            ),
            jimenez_gbuffer_v: fullscreen_pipeline(
                gpu,
                &control,
                "fs_blur_gbuffer_accumulate",
                &[plain(HDR), plain(HDR), additive(HDR), additive(HDR)],
            ),
            composite: fullscreen_pipeline(gpu, &control, "fs_composite", &[plain(format)]),
            diff: fullscreen_pipeline(
                gpu,
                &diff,
                "fs_diff",
                &[plain(wgpu::TextureFormat::Rgba8Unorm)],
            ),
        };
        let sampler = |filter| {
            gpu.device.create_sampler(&wgpu::SamplerDescriptor {
                mag_filter: filter,
                min_filter: filter,
                address_mode_u: wgpu::AddressMode::ClampToEdge,
                address_mode_v: wgpu::AddressMode::ClampToEdge,
                ..Default::default()
            })
        };
        Self {
            width,
            height,
            position_format,
            depth: target(gpu, "depth", width, height, DEPTH),
            output: target(gpu, "output", width, height, format),
            output_format: format,
            target_override: None,
            blur_rect: None,
            lean: None,
            control: None,
            linear: sampler(wgpu::FilterMode::Linear),
            timer: Timer::new(gpu, 64),
            pipelines,
            settings,
        }
    }

    fn lean_targets(&mut self, gpu: &Gpu) {
        if self.lean.is_none() {
            let (w, h) = (self.width, self.height);
            self.lean = Some(LeanTargets {
                position: target(gpu, "g.position", w, h, self.position_format),
                lean: target(gpu, "g.lean", w, h, HDR),
                diffuse: target(gpu, "g.diffuse", w, h, HDR),
                tmp_lean: target(gpu, "tmp.lean", w, h, HDR),
                tmp_diffuse: target(gpu, "tmp.diffuse", w, h, HDR),
                acc_lean: target(gpu, "acc.lean", w, h, HDR),
                acc_diffuse: target(gpu, "acc.diffuse", w, h, HDR),
            });
        }
    }

    fn control_targets(&mut self, gpu: &Gpu) {
        if self.control.is_none() {
            let (w, h) = (self.width, self.height);
            self.control = Some(ControlTargets {
                color: target(gpu, "c.color", w, h, HDR),
                specular: target(gpu, "c.specular", w, h, HDR),
                depth: target(gpu, "c.depth", w, h, self.position_format),
                tmp: target(gpu, "c.tmp", w, h, HDR),
                acc: target(gpu, "c.acc", w, h, HDR),
            });
        }
    }

    /// Bytes of G-buffer and cascade targets allocated so far (for "only what a mode needs").
    pub fn target_bytes(&self) -> u64 {
        let px = self.width as u64 * self.height as u64;
        let pos = if self.position_format == wgpu::TextureFormat::Rgba32Float {
            16
        } else {
            8
        };
        let lean = self.lean.as_ref().map_or(0, |_| px * (pos + 6 * 8));
        let control = self.control.as_ref().map_or(0, |_| px * (pos + 4 * 8));
        lean + control
    }

    fn uniforms(&self, gpu: &Gpu, scene: &Scene) -> (wgpu::Buffer, wgpu::Buffer, wgpu::Buffer) {
        let aspect = self.width as f32 / self.height as f32;
        let proj = Mat4::perspective_rh(scene.fov_y, aspect, scene.near, scene.far);
        let model_view = scene.view * scene.model;
        let frame = uniforms::Frame {
            view: scene.view.to_cols_array_2d(),
            proj: proj.to_cols_array_2d(),
            light_pos_view: scene
                .view
                .transform_point3(scene.light_pos)
                .extend(1.0)
                .into(),
            light_color: scene.light_color.extend(0.0).into(),
            ambient: scene.ambient.extend(0.0).into(),
            viewport: [
                self.width as f32,
                self.height as f32,
                1.0 / self.width as f32,
                1.0 / self.height as f32,
            ],
            background: self.settings.background.map(|c| c as f32),
        };
        let object = uniforms::Object {
            model_view: model_view.to_cols_array_2d(),
            normal_view: model_view.inverse().transpose().to_cols_array_2d(),
        };
        let s = &self.settings;
        let m = &scene.material;
        let base = if m.baked_variance > 0.0 {
            0.0
        } else {
            1.0 / (s.specular_power + 2.0)
        };
        let material = uniforms::Material {
            specular_color: s.specular_color.extend(1.0).into(),
            lean_scale: m.scale,
            lean_unorm: m.unorm as u32,
            base_variance: base,
            sss_mask: 1.0,
            projection_mode: s.projection_mode,
            brdf_mode: s.brdf_mode,
            f0: uniforms::thesis::F0,
            phong_power: s.specular_power,
        };
        (
            gpu.uniform("frame", bytemuck::bytes_of(&frame)),
            gpu.uniform("object", bytemuck::bytes_of(&object)),
            gpu.uniform("material", bytemuck::bytes_of(&material)),
        )
    }

    /// Render one frame of `scene` in `mode` and read it back.
    pub fn render(&mut self, gpu: &Gpu, scene: &Scene, mode: Mode) -> Result<Frame> {
        let passes = self.encode_frame(gpu, scene, mode);
        let mut bytes = readback::read_texture(gpu, &self.output.texture, 4);
        if matches!(
            self.output_format,
            wgpu::TextureFormat::Bgra8UnormSrgb | wgpu::TextureFormat::Bgra8Unorm
        ) {
            for px in bytes.chunks_exact_mut(4) {
                px.swap(0, 2);
            }
        }
        let image =
            image::RgbaImage::from_raw(self.width, self.height, bytes).expect("size matches");
        Ok(Frame { image, passes })
    }

    /// Render one frame into `view` (e.g. a window's surface texture, of this renderer's
    /// output format and size); returns the per-pass times.
    pub fn render_into(
        &mut self,
        gpu: &Gpu,
        scene: &Scene,
        mode: Mode,
        view: &wgpu::TextureView,
    ) -> Vec<(String, f64)> {
        self.target_override = Some(view.clone());
        let passes = self.encode_frame(gpu, scene, mode);
        self.target_override = None;
        passes
    }

    /// The object's bounding box projected to the screen, in pixels (`None`: whole screen).
    fn screen_rect(&self, scene: &Scene) -> Option<[u32; 4]> {
        let aspect = self.width as f32 / self.height as f32;
        let clip = Mat4::perspective_rh(scene.fov_y, aspect, scene.near, scene.far)
            * scene.view
            * scene.model;
        let (lo, hi) = (scene.mesh.lo, scene.mesh.hi);
        let (mut min, mut max) = (glam::Vec2::splat(f32::MAX), glam::Vec2::splat(f32::MIN));
        for i in 0..8 {
            let p = Vec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            );
            let c = clip * p.extend(1.0);
            if c.w <= 1e-6 {
                return None; // a corner behind the camera: no safe bound
            }
            let ndc = glam::Vec2::new(c.x, c.y) / c.w;
            min = min.min(ndc);
            max = max.max(ndc);
        }
        // NDC to pixels (y down), one pixel of margin for rasterisation rounding.
        let (w, h) = (self.width as f32, self.height as f32);
        let x0 = (((min.x + 1.0) * 0.5 * w).floor() - 1.0).clamp(0.0, w);
        let x1 = (((max.x + 1.0) * 0.5 * w).ceil() + 1.0).clamp(0.0, w);
        let y0 = (((1.0 - max.y) * 0.5 * h).floor() - 1.0).clamp(0.0, h);
        let y1 = (((1.0 - min.y) * 0.5 * h).ceil() + 1.0).clamp(0.0, h);
        Some([
            x0 as u32,
            y0 as u32,
            (x1 - x0).max(0.0) as u32,
            (y1 - y0).max(0.0) as u32,
        ])
    }

    fn encode_frame(&mut self, gpu: &Gpu, scene: &Scene, mode: Mode) -> Vec<(String, f64)> {
        self.blur_rect = self.screen_rect(scene);
        match mode {
            Mode::C => self.control_targets(gpu),
            _ => self.lean_targets(gpu),
        }
        let (frame, object, material) = self.uniforms(gpu, scene);
        let u = FrameUniforms {
            frame: &frame,
            object: &object,
            material: &material,
        };
        self.timer.reset();
        let mut enc = gpu.device.create_command_encoder(&Default::default());
        match mode {
            Mode::C => self.encode_control(gpu, &mut enc, scene, &u),
            Mode::Lcb | Mode::Lbb => self.encode_lean(gpu, &mut enc, scene, &u, mode),
        }
        self.timer.resolve(&mut enc);
        gpu.queue.submit([enc.finish()]);
        self.timer.read(gpu)
    }

    /// Draw the object with a geometry pass's `pipeline` into `targets` (each cleared to its
    /// colour), with the frame and material groups bound; `with_lean2` binds the second LEAN
    /// texture (the projection pass reads both, the forward pass only lean1).
    #[allow(clippy::too_many_arguments)]
    fn draw_geometry(
        &mut self,
        gpu: &Gpu,
        enc: &mut wgpu::CommandEncoder,
        scene: &Scene,
        u: &FrameUniforms<'_>,
        name: &str,
        pipeline: &wgpu::RenderPipeline,
        with_lean2: bool,
        targets: &[(&wgpu::TextureView, wgpu::Color)],
    ) {
        let bg0 = &Self::frame_group(gpu, pipeline, u.frame, u.object);
        let bg1 = &self.material_group(gpu, pipeline, scene, u.material, with_lean2);
        let attachments: Vec<Option<wgpu::RenderPassColorAttachment>> = targets
            .iter()
            .map(|(v, c)| {
                Some(wgpu::RenderPassColorAttachment {
                    view: v,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(*c),
                        store: wgpu::StoreOp::Store,
                    },
                })
            })
            .collect();
        let depth_view = &self.depth.view;
        let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some(name),
            color_attachments: &attachments,
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: depth_view,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: self.timer.render_pass(name),
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, bg0, &[]);
        pass.set_bind_group(1, bg1, &[]);
        pass.set_vertex_buffer(0, scene.mesh.vertices.slice(..));
        pass.set_index_buffer(scene.mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(0..scene.mesh.index_count, 0, 0..1);
    }

    /// A fullscreen pass into `targets` (cleared to 0 unless `load` is set for them).
    fn fullscreen(
        &mut self,
        enc: &mut wgpu::CommandEncoder,
        name: &str,
        pipeline: &wgpu::RenderPipeline,
        bind: &wgpu::BindGroup,
        targets: &[(&wgpu::TextureView, bool)],
        scissor: Option<[u32; 4]>,
    ) {
        let attachments: Vec<Option<wgpu::RenderPassColorAttachment>> = targets
            .iter()
            .map(|(v, load)| {
                Some(wgpu::RenderPassColorAttachment {
                    view: v,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: if *load {
                            wgpu::LoadOp::Load
                        } else {
                            wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT)
                        },
                        store: wgpu::StoreOp::Store,
                    },
                })
            })
            .collect();
        let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some(name),
            color_attachments: &attachments,
            depth_stencil_attachment: None,
            timestamp_writes: self.timer.render_pass(name),
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, bind, &[]);
        if let Some([x, y, w, h]) = scissor {
            pass.set_scissor_rect(x, y, w, h);
        }
        pass.draw(0..3, 0..1);
    }

    fn material_group(
        &self,
        gpu: &Gpu,
        pipeline: &wgpu::RenderPipeline,
        scene: &Scene,
        material_buf: &wgpu::Buffer,
        with_lean2: bool,
    ) -> wgpu::BindGroup {
        let m = &scene.material;
        let mut res = vec![
            (0, material_buf.as_entire_binding()),
            (1, wgpu::BindingResource::TextureView(&m.color)),
            (2, wgpu::BindingResource::TextureView(&m.lean1)),
            (4, wgpu::BindingResource::Sampler(&m.sampler)),
        ];
        if with_lean2 {
            res.push((3, wgpu::BindingResource::TextureView(&m.lean2)));
        }
        gpu.bind_group("material", &pipeline.get_bind_group_layout(1), &res)
    }

    fn frame_group(
        gpu: &Gpu,
        pipeline: &wgpu::RenderPipeline,
        frame: &wgpu::Buffer,
        object: &wgpu::Buffer,
    ) -> wgpu::BindGroup {
        gpu.bind_group(
            "frame",
            &pipeline.get_bind_group_layout(0),
            &[
                (0, frame.as_entire_binding()),
                (1, object.as_entire_binding()),
            ],
        )
    }

    fn background(&self) -> wgpu::Color {
        let b = self.settings.background;
        wgpu::Color {
            r: b[0],
            g: b[1],
            b: b[2],
            a: b[3],
        }
    }

    /// The sum-of-Gaussians cascade shared by every mode: an identity pass adds the profile's
    /// unblurred share to the accumulators, then each Gaussian is a horizontal pass (source ->
    /// tmp) and a vertical pass (tmp -> source, adding its weighted result to the
    /// accumulators). `group(pipeline, direction, sigma_px, weights, accumulate, from_tmp)`
    /// builds a pass's bind group; `targets` are [source, tmp, accumulators].
    fn encode_cascade(
        &mut self,
        enc: &mut wgpu::CommandEncoder,
        (ph, pv): (&wgpu::RenderPipeline, &wgpu::RenderPipeline),
        (identity, steps): ([f32; 4], &[CascadeStep]),
        group: &PassGroup<'_>,
        [source, tmp, acc]: [&[&wgpu::TextureView]; 3],
    ) {
        let with = |views: &[&wgpu::TextureView], load: bool| {
            views
                .iter()
                .map(|v| ((*v).clone(), load))
                .collect::<Vec<_>>()
        };
        let run = |me: &mut Self,
                   enc: &mut wgpu::CommandEncoder,
                   name: &str,
                   pipeline: &wgpu::RenderPipeline,
                   g: &wgpu::BindGroup,
                   targets: Vec<(wgpu::TextureView, bool)>| {
            let refs: Vec<(&wgpu::TextureView, bool)> =
                targets.iter().map(|(t, l)| (t, *l)).collect();
            let rect = me.blur_rect;
            me.fullscreen(enc, name, pipeline, g, &refs, rect);
        };
        let identity_targets = [with(tmp, false), with(acc, false)].concat();
        run(
            self,
            enc,
            "identity",
            pv,
            &group(pv, [1.0, 0.0], 0.0, identity, true, false),
            identity_targets,
        );
        for (i, s) in steps.iter().enumerate() {
            run(
                self,
                enc,
                &format!("blur {} horizontal", i + 1),
                ph,
                &group(ph, [1.0, 0.0], s.sigma_px, s.weights, false, false),
                with(tmp, false),
            );
            let v_targets = [with(source, false), with(acc, true)].concat();
            run(
                self,
                enc,
                &format!("blur {} vertical", i + 1),
                pv,
                &group(pv, [0.0, 1.0], s.sigma_px, s.weights, true, true),
                v_targets,
            );
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn encode_lean(
        &mut self,
        gpu: &Gpu,
        enc: &mut wgpu::CommandEncoder,
        scene: &Scene,
        u: &FrameUniforms<'_>,
        mode: Mode,
    ) {
        let t = self.lean.take().expect("allocated");
        let clear = wgpu::Color::TRANSPARENT;
        let projection = self.pipelines.projection.clone();
        let background = self.background();
        self.draw_geometry(
            gpu,
            enc,
            scene,
            u,
            "projection",
            &projection,
            true,
            &[
                (&t.position.view, clear),
                (&t.lean.view, clear),
                (&t.diffuse.view, background),
            ],
        );
        let (frame, material) = (u.frame, u.material);

        let (identity, steps) = cascade(&self.settings);
        let half_taps = self.settings.taps / 2;
        let lbb = mode == Mode::Lbb;
        let focus = scene.focus_depth;
        let (linear, sensitivity, correction) = (
            self.linear.clone(),
            self.settings.sensitivity,
            self.settings.correction,
        );
        let make_group = |pipeline: &wgpu::RenderPipeline,
                          params: &[u8],
                          src_lean: &wgpu::TextureView,
                          src_diffuse: &wgpu::TextureView| {
            let buf = gpu.uniform("blur params", params);
            let mut res = vec![
                (0, buf.as_entire_binding()),
                (1, wgpu::BindingResource::TextureView(src_lean)),
                (2, wgpu::BindingResource::TextureView(src_diffuse)),
                (3, wgpu::BindingResource::TextureView(&t.position.view)),
            ];
            if !lbb {
                res.push((4, wgpu::BindingResource::Sampler(&linear)));
            }
            gpu.bind_group("blur", &pipeline.get_bind_group_layout(0), &res)
        };
        let (ph, pv) = if lbb {
            (self.pipelines.blur_h.clone(), self.pipelines.blur_v.clone())
        } else {
            (
                self.pipelines.jimenez_gbuffer_h.clone(),
                self.pipelines.jimenez_gbuffer_v.clone(),
            )
        };
        let params = |dir: [f32; 2], sigma: f32, weights: [f32; 4], accumulate: bool| -> Vec<u8> {
            if lbb {
                let p = BlurParams {
                    weights,
                    direction: dir,
                    sigma_px: sigma,
                    step_px: if half_taps > 0 {
                        3.0 * sigma / half_taps as f32
                    } else {
                        0.0
                    },
                    sensitivity,
                    half_taps: if sigma > 0.0 { half_taps } else { 0 },
                    accumulate: accumulate as u32,
                    _pad: 0,
                };
                bytemuck::bytes_of(&p).to_vec()
            } else {
                let p = jimenez_params(dir, sigma, weights, accumulate, focus, correction);
                bytemuck::bytes_of(&p).to_vec()
            }
        };
        let group = |pipeline: &wgpu::RenderPipeline,
                     dir: [f32; 2],
                     sigma: f32,
                     weights: [f32; 4],
                     accumulate: bool,
                     from_tmp: bool| {
            let (l, d) = if from_tmp {
                (&t.tmp_lean.view, &t.tmp_diffuse.view)
            } else {
                (&t.lean.view, &t.diffuse.view)
            };
            make_group(pipeline, &params(dir, sigma, weights, accumulate), l, d)
        };
        self.encode_cascade(
            enc,
            (&ph, &pv),
            (identity, &steps),
            &group,
            [
                &[&t.lean.view, &t.diffuse.view],
                &[&t.tmp_lean.view, &t.tmp_diffuse.view],
                &[&t.acc_lean.view, &t.acc_diffuse.view],
            ],
        );
        let brdf = self.pipelines.brdf.clone();
        let g = gpu.bind_group(
            "brdf",
            &brdf.get_bind_group_layout(0),
            &[
                (0, frame.as_entire_binding()),
                (1, material.as_entire_binding()),
                (2, wgpu::BindingResource::TextureView(&t.position.view)),
                (3, wgpu::BindingResource::TextureView(&t.acc_lean.view)),
                (4, wgpu::BindingResource::TextureView(&t.acc_diffuse.view)),
            ],
        );
        let out = self
            .target_override
            .clone()
            .unwrap_or_else(|| self.output.view.clone());
        self.fullscreen(enc, "brdf", &brdf, &g, &[(&out, false)], None);
        self.lean = Some(t);
    }

    fn encode_control(
        &mut self,
        gpu: &Gpu,
        enc: &mut wgpu::CommandEncoder,
        scene: &Scene,
        u: &FrameUniforms<'_>,
    ) {
        let t = self.control.take().expect("allocated");
        let forward = self.pipelines.forward.clone();
        let clear = wgpu::Color::TRANSPARENT;
        let background = self.background();
        self.draw_geometry(
            gpu,
            enc,
            scene,
            u,
            "lighting",
            &forward,
            false,
            &[
                (&t.color.view, background),
                (&t.specular.view, clear),
                (&t.depth.view, clear),
            ],
        );
        let frame = u.frame;
        let (identity, steps) = cascade(&self.settings);
        let focus = scene.focus_depth;
        let (linear, correction) = (self.linear.clone(), self.settings.correction);
        let make_group =
            |pipeline: &wgpu::RenderPipeline, p: ControlBlurParams, src: &wgpu::TextureView| {
                let buf = gpu.uniform("blur params", bytemuck::bytes_of(&p));
                // The shared Jimenez kernel reads a second source; C has only colour.
                gpu.bind_group(
                    "jimenez",
                    &pipeline.get_bind_group_layout(0),
                    &[
                        (0, buf.as_entire_binding()),
                        (1, wgpu::BindingResource::TextureView(src)),
                        (2, wgpu::BindingResource::TextureView(src)),
                        (3, wgpu::BindingResource::TextureView(&t.depth.view)),
                        (4, wgpu::BindingResource::Sampler(&linear)),
                    ],
                )
            };
        let p = |dir: [f32; 2], sigma: f32, weights: [f32; 4], acc: bool| {
            jimenez_params(dir, sigma, weights, acc, focus, correction)
        };
        let (ph, pv) = (
            self.pipelines.jimenez_color_h.clone(),
            self.pipelines.jimenez_color_v.clone(),
        );
        let group = |pipeline: &wgpu::RenderPipeline,
                     dir: [f32; 2],
                     sigma: f32,
                     weights: [f32; 4],
                     accumulate: bool,
                     from_tmp: bool| {
            make_group(
                pipeline,
                p(dir, sigma, weights, accumulate),
                if from_tmp { &t.tmp.view } else { &t.color.view },
            )
        };
        self.encode_cascade(
            enc,
            (&ph, &pv),
            (identity, &steps),
            &group,
            [&[&t.color.view], &[&t.tmp.view], &[&t.acc.view]],
        );
        let composite = self.pipelines.composite.clone();
        let g = gpu.bind_group(
            "composite",
            &composite.get_bind_group_layout(0),
            &[
                (0, wgpu::BindingResource::TextureView(&t.acc.view)),
                (1, wgpu::BindingResource::TextureView(&t.specular.view)),
                (2, wgpu::BindingResource::TextureView(&t.depth.view)),
                (3, frame.as_entire_binding()),
            ],
        );
        let out = self
            .target_override
            .clone()
            .unwrap_or_else(|| self.output.view.clone());
        self.fullscreen(enc, "composite", &composite, &g, &[(&out, false)], None);
        self.control = Some(t);
    }

    /// |a - b| x scale of two rendered images (same size as the renderer).
    pub fn difference(
        &mut self,
        gpu: &Gpu,
        a: &image::RgbaImage,
        b: &image::RgbaImage,
        scale: f32,
    ) -> image::RgbaImage {
        let upload = |img: &image::RgbaImage| {
            let tex = gpu.device.create_texture_with_data(
                &gpu.queue,
                &crate::gpu::texture_2d(
                    "diff input",
                    img.width(),
                    img.height(),
                    1,
                    OUTPUT,
                    wgpu::TextureUsages::TEXTURE_BINDING,
                ),
                wgpu::util::TextureDataOrder::LayerMajor,
                img.as_raw(),
            );
            tex.create_view(&Default::default())
        };
        let (va, vb) = (upload(a), upload(b));
        let out = target(
            gpu,
            "diff",
            self.width,
            self.height,
            wgpu::TextureFormat::Rgba8Unorm,
        );
        let params = DiffParams {
            scale,
            heat: 0,
            _pad: [0; 2],
        };
        let buf = gpu.uniform("diff", bytemuck::bytes_of(&params));
        let diff = self.pipelines.diff.clone();
        let g = gpu.bind_group(
            "diff",
            &diff.get_bind_group_layout(0),
            &[
                (0, buf.as_entire_binding()),
                (1, wgpu::BindingResource::TextureView(&va)),
                (2, wgpu::BindingResource::TextureView(&vb)),
            ],
        );
        self.timer.reset();
        let mut enc = gpu.device.create_command_encoder(&Default::default());
        self.fullscreen(&mut enc, "diff", &diff, &g, &[(&out.view, false)], None);
        gpu.queue.submit([enc.finish()]);
        let bytes = readback::read_texture(gpu, &out.texture, 4);
        image::RgbaImage::from_raw(self.width, self.height, bytes).expect("size matches")
    }

    /// Read a target of the position format (G-buffer position, control depth).
    fn read_position_format(&self, gpu: &Gpu, texture: &wgpu::Texture) -> Vec<[f32; 4]> {
        if self.position_format == wgpu::TextureFormat::Rgba32Float {
            readback::read_rgba32f(gpu, texture)
        } else {
            readback::read_rgba16f(gpu, texture)
        }
    }

    /// Object coverage of the last LEAN or control frame: white where geometry was drawn
    /// (LEAN: position.w > 0.5; C: linear depth > 0).
    pub fn mask(&self, gpu: &Gpu) -> Option<image::GrayImage> {
        let (tex, channel, threshold) = match (&self.lean, &self.control) {
            (Some(l), _) => (&l.position.texture, 3, 0.5),
            (None, Some(c)) => (&c.depth.texture, 0, 0.0),
            _ => return None,
        };
        let covered: Vec<u8> = self
            .read_position_format(gpu, tex)
            .iter()
            .map(|p| if p[channel] > threshold { 255 } else { 0 })
            .collect();
        image::GrayImage::from_raw(self.width, self.height, covered)
    }

    /// Raw targets of the last control (C) frame: lit colour (a = SSS strength), linear depth
    /// (in r) and the blur accumulator, for tests.
    pub fn control_buffers(&self, gpu: &Gpu) -> Option<[Vec<[f32; 4]>; 3]> {
        let c = self.control.as_ref()?;
        let depth = self.read_position_format(gpu, &c.depth.texture);
        Some([
            readback::read_rgba16f(gpu, &c.color.texture),
            depth,
            readback::read_rgba16f(gpu, &c.acc.texture),
        ])
    }

    /// Raw G-buffer (position, lean, diffuse) of the last LEAN frame, for tests.
    pub fn gbuffer(&self, gpu: &Gpu) -> Option<[Vec<[f32; 4]>; 3]> {
        let l = self.lean.as_ref()?;
        let pos = self.read_position_format(gpu, &l.position.texture);
        Some([
            pos,
            readback::read_rgba16f(gpu, &l.acc_lean.texture),
            readback::read_rgba16f(gpu, &l.acc_diffuse.texture),
        ])
    }
}
