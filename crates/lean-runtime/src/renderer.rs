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
//!
//! This module holds the modes, their targets and the order of their passes; each pass (its
//! pipelines, bindings and recording) is a module of `crate::passes`.

use glam::{Mat4, Vec3};
use lean_core::profile::Profile;
use lean_core::screen::SurfaceMetric;
use lean_shaders::uniforms;

use crate::Result;
use crate::gpu::Gpu;
use crate::passes::blur::Bilateral;
use crate::passes::brdf::Brdf;
pub use crate::passes::cascade::ScreenBlur;
use crate::passes::cascade::{self, BlurMetric, CascadeTargets};
use crate::passes::composite::Composite;
use crate::passes::diff::Diff;
use crate::passes::forward::Forward;
use crate::passes::jimenez::{Jimenez, Kernel};
use crate::passes::projection::Projection;
use crate::passes::reference::Reference;
use crate::passes::{FrameUniforms, Recorder};
use crate::readback;
use crate::reference::{LevelZero, ReferenceImage, Sampling};
use crate::scene::Scene;
use crate::targets::{ControlTargets, DEPTH, LeanTargets, OUTPUT, Target};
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
    /// How the LEAN modes filter the normal map: LEAN, or a filter it is compared with.
    pub normal_filter: NormalFilter,
    /// The camera's sub-pixel shift, in pixels (x right, y down): a slow drift frame by frame
    /// for measuring shimmer.
    pub pixel_offset: [f32; 2],
    /// MIP level bias of the normal-map textures' fetches (0: the hardware's choice).
    pub lod_bias: f32,
    /// What the LEAN lobe adds for the pixel it shades (SPEC section 9).
    pub pixel: PixelTerms,
    /// Where the blurs of every mode lay their kernels.
    pub blur_space: BlurSpace,
}

/// Where the screen-space blurs lay their kernels (`lean_core::screen::KernelSpace`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BlurSpace {
    /// In millimetres on the surface: each axis scaled per pixel by how far a pixel spans
    /// there (from the depth gradient and the view ray), depth steps judged from the
    /// surface's plane. Facing the camera it is the thesis's kernel.
    #[default]
    Surface,
    /// The thesis's: LBB's kernel a fixed number of pixels, C's and LCB's scaled by
    /// 1/depth, isotropic on screen however the surface is tilted.
    Screen,
}

/// SPEC section 9, the variance a pixel sees, in the projection pass (projection.wgsl):
/// [`PixelTerms::default`] is the default LEAN path, [`PixelTerms::THESIS`] the thesis's LEAN
/// without them. The roughness layout takes `filter_variance` and `clamp` for its
/// Tokuyoshi & Kaplanyan term; naive and Toksvig take nothing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PixelTerms {
    /// Fetch the moments at the level whose filter matches the pixel's footprint, and take
    /// away the spread bilinear mixing of level-0 texels invents.
    pub footprint: bool,
    /// The pixel filter's variance `k` (px^2 per axis) of the smooth (curvature) term; 0: none.
    pub filter_variance: f32,
    /// The smooth term's clamp `kappa` on its trace.
    pub clamp: f32,
    /// Above 0 (with `footprint`): the footprint's exact moments instead of the matched
    /// fetch, an n x n grid of taps over the pixel's box with n at most this (the bound of
    /// what any fetch could give a single lobe, for measurement; up to `n^2 + 4` fetches).
    pub exact_taps: u32,
}

impl PixelTerms {
    /// The thesis's LEAN: the hardware's trilinear fetch, no smooth term.
    pub const THESIS: Self = Self {
        footprint: false,
        filter_variance: 0.0,
        clamp: 0.0,
        exact_taps: 0,
    };

    /// The default path with the footprint's exact moments, at most `taps` an axis.
    pub fn exact(taps: u32) -> Self {
        Self {
            exact_taps: taps,
            ..Self::default()
        }
    }
}

impl Default for PixelTerms {
    /// A box pixel (`k = 1/12`, the filter of `render --reference`), Tokuyoshi & Kaplanyan's
    /// clamp 0.18.
    fn default() -> Self {
        Self {
            footprint: true,
            filter_variance: lean_core::pixel::BOX_PIXEL_VARIANCE as f32,
            clamp: lean_core::pixel::SMOOTH_CLAMP as f32,
            exact_taps: 0,
        }
    }
}

/// How the projection filters a LEAN pair's normals (projection.wgsl, `normal_filter`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum NormalFilter {
    /// The moments: mean slope and covariance.
    #[default]
    Lean = 0,
    /// The MIP-filtered normal's direction with the base lobe only.
    Naive = 1,
    /// Toksvig 2005: its direction, and the variance `(1 - |N|) / |N|` of its shortening.
    Toksvig = 2,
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
            normal_filter: NormalFilter::Lean,
            pixel_offset: [0.0, 0.0],
            lod_bias: 0.0,
            pixel: PixelTerms::default(),
            blur_space: BlurSpace::default(),
        }
    }
}

/// The cascade for the settings ([`lean_core::profile::Profile::cascade`], whose steps are
/// in millimetres, at a pixel of
/// `1 / sss_strength` mm, at most `max_blurs` blurs), in the passes' form: (identity
/// weights, blurs), each weight vector RGB plus their mean for the moments.
pub fn cascade(settings: &Settings) -> ([f32; 4], Vec<ScreenBlur>) {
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
        .map(|st| ScreenBlur {
            sigma_px: (st.width_mm * settings.sss_strength as f64) as f32,
            weights: w4(st.weights),
        })
        .collect();
    (w4(c.identity), steps)
}

/// A rendered frame.
pub struct Frame {
    pub image: image::RgbaImage,
    /// Per-pass GPU milliseconds, in pass order (empty without timestamp support).
    pub passes: Vec<(String, f64)>,
}

/// Every pass's pipelines, built once.
struct Passes {
    projection: Projection,
    bilateral: Bilateral,
    jimenez_gbuffer: Jimenez,
    brdf: Brdf,
    forward: Forward,
    jimenez_color: Jimenez,
    composite: Composite,
    diff: Diff,
}

/// Renders scenes at one size.
pub struct Renderer {
    pub width: u32,
    pub height: u32,
    pub settings: Settings,
    position_format: wgpu::TextureFormat,
    passes: Passes,
    depth: Target,
    output: Target,
    output_format: wgpu::TextureFormat,
    /// Screen rectangle the blurs run in this frame: the object's projected bounding box
    /// (pixels outside it do not scatter), so blur cost follows the object's coverage.
    blur_rect: Option<[u32; 4]>,
    lean: Option<LeanTargets>,
    control: Option<ControlTargets>,
    /// The ground truth's pipelines, built on first use.
    reference: Option<Reference>,
    timer: Timer,
    /// The cascade of the settings it was fitted for: fitting a profile to the pixel scale
    /// costs milliseconds of CPU, so a frame refits only when the settings change.
    cascade: Option<FittedCascade>,
}

/// A cascade ([`cascade`]) and the settings it was fitted for.
struct FittedCascade {
    inputs: CascadeInputs,
    identity: [f32; 4],
    steps: Vec<ScreenBlur>,
}

/// What [`cascade`] reads of the settings.
#[derive(Debug, Clone, PartialEq)]
struct CascadeInputs {
    profile: Profile,
    sss_strength: f32,
    max_blurs: usize,
}

impl CascadeInputs {
    fn of(s: &Settings) -> Self {
        Self {
            profile: s.profile.clone(),
            sss_strength: s.sss_strength,
            max_blurs: s.max_blurs,
        }
    }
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
        let passes = Passes {
            projection: Projection::new(gpu, position_format),
            bilateral: Bilateral::new(gpu),
            jimenez_gbuffer: Jimenez::gbuffer(gpu),
            brdf: Brdf::new(gpu, format),
            // C's linear depth is in the position format.
            forward: Forward::new(gpu, position_format),
            jimenez_color: Jimenez::color(gpu),
            composite: Composite::new(gpu, format),
            diff: Diff::new(gpu),
        };
        Self {
            width,
            height,
            position_format,
            depth: Target::new(gpu, "depth", width, height, DEPTH),
            output: Target::new(gpu, "output", width, height, format),
            output_format: format,
            blur_rect: None,
            lean: None,
            control: None,
            reference: None,
            timer: Timer::new(gpu, 64),
            cascade: None,
            passes,
            settings,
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
        let lean = self
            .lean
            .as_ref()
            .map_or(0, |_| px * LeanTargets::bytes_per_pixel(pos));
        let control = self
            .control
            .as_ref()
            .map_or(0, |_| px * ControlTargets::bytes_per_pixel(pos));
        lean + control
    }

    /// The frame's uniforms, the projection shifted so that each pixel centre sees the scene
    /// at `jitter` pixels from it (x right, y down; zero for the modes' frames), plus the
    /// camera's drift.
    fn frame_uniform(&self, scene: &Scene, jitter: [f32; 2]) -> uniforms::Frame {
        let (w, h) = (self.width as f32, self.height as f32);
        let o = self.settings.pixel_offset;
        let jitter = [jitter[0] + o[0], jitter[1] + o[1]];
        let shift =
            Mat4::from_translation(Vec3::new(-2.0 * jitter[0] / w, 2.0 * jitter[1] / h, 0.0));
        let proj = shift * Mat4::perspective_rh(scene.fov_y, w / h, scene.near, scene.far);
        uniforms::Frame {
            view: scene.view.to_cols_array_2d(),
            proj: proj.to_cols_array_2d(),
            light_pos_view: scene
                .view
                .transform_point3(scene.light_pos)
                .extend(1.0)
                .into(),
            light_color: scene.light_color.extend(0.0).into(),
            ambient: scene.ambient.extend(0.0).into(),
            viewport: [w, h, 1.0 / w, 1.0 / h],
            background: self.settings.background.map(|c| c as f32),
        }
    }

    /// The base variance the renderer adds at shading: the Blinn-Phong exponent's, unless
    /// the material carries its base already.
    fn added_base_variance(&self, scene: &Scene) -> f32 {
        if scene.material.base_baked {
            0.0
        } else {
            self.base_variance()
        }
    }

    /// The base lobe's variance, `1 / (s + 2)` of the settings' exponent.
    fn base_variance(&self) -> f32 {
        1.0 / (self.settings.specular_power + 2.0)
    }

    fn material_uniform(&self, scene: &Scene, base_variance: f32) -> uniforms::Material {
        let s = &self.settings;
        let m = &scene.material;
        uniforms::Material {
            specular_color: s.specular_color.extend(1.0).into(),
            lean_scale: m.scale,
            lean_unorm: m.unorm as u32,
            base_variance,
            sss_mask: 1.0,
            projection_mode: s.projection_mode,
            brdf_mode: s.brdf_mode,
            f0: uniforms::thesis::F0,
            phong_power: s.specular_power,
            texture_layout: match m.layout {
                lean_core::layout::Layout::Lean => 0,
                lean_core::layout::Layout::Clean => 1,
                lean_core::layout::Layout::Roughness => 2,
            },
            normal_y_sign: m.normal_y_sign,
            roughness_channel: m.roughness_channel,
            normal_filter: s.normal_filter as u32,
            lod_bias: s.lod_bias,
            normal_from_xy: m.blocks.normal_from_xy as u32,
            slope_offset: m.blocks.slope_offset,
            moment_offset: m.blocks.moment_offset,
            pixel_footprint: s.pixel.footprint as u32,
            pixel_variance: s.pixel.filter_variance,
            smooth_clamp: s.pixel.clamp,
            exact_taps: s.pixel.exact_taps,
        }
    }

    fn object_uniform(scene: &Scene) -> uniforms::Object {
        let model_view = scene.view * scene.model;
        uniforms::Object {
            model_view: model_view.to_cols_array_2d(),
            normal_view: model_view.inverse().transpose().to_cols_array_2d(),
        }
    }

    fn buffers(
        gpu: &Gpu,
        frame: &uniforms::Frame,
        object: &uniforms::Object,
        material: &uniforms::Material,
    ) -> FrameUniforms {
        FrameUniforms {
            frame: gpu.uniform("frame", bytemuck::bytes_of(frame)),
            object: gpu.uniform("object", bytemuck::bytes_of(object)),
            material: gpu.uniform("material", bytemuck::bytes_of(material)),
        }
    }

    /// The buffers of a modes' frame of `scene` whose frame uniform is `frame`.
    fn uniforms(&self, gpu: &Gpu, scene: &Scene, frame: &uniforms::Frame) -> FrameUniforms {
        let material = self.material_uniform(scene, self.added_base_variance(scene));
        Self::buffers(gpu, frame, &Self::object_uniform(scene), &material)
    }

    /// The supersampled ground truth of the frame [`Renderer::render`] draws (SSS off):
    /// `sampling.per_axis^2` jittered samples a pixel, each point shaded from `level0` (the
    /// normal map before any filtering) with the settings' BRDF and the scene's light; the
    /// material's textures other than its colour are not read. The base lobe is the
    /// material's baked one where it has a measured variance, else the settings' exponent's.
    pub fn render_reference(
        &mut self,
        gpu: &Gpu,
        scene: &Scene,
        level0: &LevelZero,
        sampling: &Sampling,
    ) -> Result<ReferenceImage> {
        let (w, h) = (self.width, self.height);
        let base = if scene.material.baked_variance > 0.0 {
            scene.material.baked_variance as f32
        } else {
            self.base_variance()
        };
        let material = self.material_uniform(scene, base);
        let object = Self::object_uniform(scene);
        let format = self
            .reference
            .get_or_insert_with(|| Reference::new(gpu))
            .format;
        let target = Target::new(gpu, "reference sample", w, h, format);
        let sums = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("reference sums"),
            size: w as u64 * h as u64 * 32,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let offsets = sampling.offsets();
        let background = self.background();
        let mut gpu_ms = 0.0;
        // Batches of samples per submission: two timed passes each, within the timer's slots.
        for batch in offsets.chunks(16) {
            let uniforms: Vec<FrameUniforms> = batch
                .iter()
                .map(|&jitter| {
                    let frame = self.frame_uniform(scene, jitter);
                    Self::buffers(gpu, &frame, &object, &material)
                })
                .collect();
            let pass = self.reference.as_ref().expect("built above");
            let mut rec = Recorder::new(gpu, &mut self.timer);
            for u in &uniforms {
                pass.encode_sample(
                    &mut rec,
                    scene,
                    u,
                    level0,
                    &target,
                    &self.depth.view,
                    background,
                );
                pass.encode_accumulate(&mut rec, &target, &sums);
            }
            gpu_ms += rec.submit().iter().map(|p| p.1).sum::<f64>();
        }
        let values = readback::read_buffer_rgba32f(gpu, &sums);
        let mut image = ReferenceImage::from_sums(w, h, offsets.len() as u32, &values);
        image.gpu_ms = gpu_ms;
        Ok(image)
    }

    /// Render one frame of `scene` in `mode` and read it back.
    pub fn render(&mut self, gpu: &Gpu, scene: &Scene, mode: Mode) -> Result<Frame> {
        let output = self.output.view.clone();
        let passes = self.encode_frame(gpu, scene, mode, &output);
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
        self.encode_frame(gpu, scene, mode, view)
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

    fn encode_frame(
        &mut self,
        gpu: &Gpu,
        scene: &Scene,
        mode: Mode,
        out: &wgpu::TextureView,
    ) -> Vec<(String, f64)> {
        self.blur_rect = self.screen_rect(scene);
        let size = (self.width, self.height);
        // One frame uniform: the passes' buffer, and the rays the blurs' kernels follow.
        let frame = self.frame_uniform(scene, [0.0, 0.0]);
        let u = self.uniforms(gpu, scene, &frame);
        let background = self.background();
        let inputs = CascadeInputs::of(&self.settings);
        if self.cascade.as_ref().is_none_or(|c| c.inputs != inputs) {
            let (identity, steps) = cascade(&self.settings);
            self.cascade = Some(FittedCascade {
                inputs,
                identity,
                steps,
            });
        }
        let fitted = self.cascade.as_ref().expect("fitted above");
        let cascade = (fitted.identity, fitted.steps.as_slice());
        let metric = BlurMetric {
            surface: SurfaceMetric::of_projection(frame.proj, size, scene.focus_depth),
            follows_surface: self.settings.blur_space == BlurSpace::Surface,
        };
        let kernel = Kernel {
            metric,
            correction: self.settings.correction,
        };
        let (passes, rect, depth) = (&self.passes, self.blur_rect, &self.depth.view);
        let mut rec = Recorder::new(gpu, &mut self.timer);
        match mode {
            Mode::C => {
                let t = self
                    .control
                    .get_or_insert_with(|| ControlTargets::new(gpu, size, self.position_format));
                passes
                    .forward
                    .encode(&mut rec, scene, &u, t, depth, background);
                let targets = CascadeTargets {
                    source: &[&t.color.view],
                    tmp: &[&t.tmp.view],
                    acc: &[&t.acc.view],
                };
                let blur = passes.jimenez_color.bind_color(t, kernel);
                cascade::encode(&mut rec, &blur, cascade, &targets, rect);
                passes.composite.encode(&mut rec, &u, t, out);
            }
            Mode::Lcb | Mode::Lbb => {
                let t = self
                    .lean
                    .get_or_insert_with(|| LeanTargets::new(gpu, size, self.position_format));
                passes
                    .projection
                    .encode(&mut rec, scene, &u, t, depth, background);
                let targets = CascadeTargets {
                    source: &[&t.lean.view, &t.diffuse.view],
                    tmp: &[&t.tmp_lean.view, &t.tmp_diffuse.view],
                    acc: &[&t.acc_lean.view, &t.acc_diffuse.view],
                };
                if mode == Mode::Lbb {
                    let s = &self.settings;
                    let blur = passes.bilateral.bind(t, (s.taps, s.sensitivity), metric);
                    cascade::encode(&mut rec, &blur, cascade, &targets, rect);
                } else {
                    let blur = passes.jimenez_gbuffer.bind_gbuffer(t, kernel);
                    cascade::encode(&mut rec, &blur, cascade, &targets, rect);
                }
                passes.brdf.encode(&mut rec, &u, t, out);
            }
        }
        rec.submit()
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

    /// |a - b| x scale of two rendered images (same size as the renderer).
    pub fn difference(
        &mut self,
        gpu: &Gpu,
        a: &image::RgbaImage,
        b: &image::RgbaImage,
        scale: f32,
    ) -> image::RgbaImage {
        self.passes.diff.run(gpu, &mut self.timer, a, b, scale)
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
            (Some(l), _) => (&l.surface.texture, 3, 0.5),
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
    /// (r) with its screen gradient (g, b), and the blur accumulator, for tests.
    pub fn control_buffers(&self, gpu: &Gpu) -> Option<[Vec<[f32; 4]>; 3]> {
        let c = self.control.as_ref()?;
        let depth = self.read_position_format(gpu, &c.depth.texture);
        Some([
            readback::read_rgba16f(gpu, &c.color.texture),
            depth,
            readback::read_rgba16f(gpu, &c.acc.texture),
        ])
    }

    /// Raw G-buffer of the last LEAN frame, for tests: the surface target (linear depth, its
    /// screen gradient, flags: 0 background, 1 + the SSS mask), and the accumulated lean and
    /// diffuse targets.
    pub fn gbuffer(&self, gpu: &Gpu) -> Option<[Vec<[f32; 4]>; 3]> {
        let l = self.lean.as_ref()?;
        let surface = self.read_position_format(gpu, &l.surface.texture);
        Some([
            surface,
            readback::read_rgba16f(gpu, &l.acc_lean.texture),
            readback::read_rgba16f(gpu, &l.acc_diffuse.texture),
        ])
    }
}
