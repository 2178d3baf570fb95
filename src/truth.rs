//! What a viewer sees (issue 15): each way of filtering the normal map, rendered with SSS
//! off, against the supersampled reference of the same frame
//! ([`runtime::renderer::Renderer::render_reference`]), as image error and as shimmer under
//! a slow sub-pixel drift of the camera. The render and results examples drive it.

use std::path::Path;

use lean_core::srgb;
use lean_runtime::gpu::Gpu;
use lean_runtime::mesh::Mesh;
use lean_runtime::reference::{LevelZero, ReferenceImage, Sampling};
use lean_runtime::renderer::{Mode, NormalFilter, PixelTerms, Renderer, Settings};
use lean_runtime::scene::Scene;

use crate::{bake, runtime};

/// A way of filtering the normal map that the image is judged on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// MIP-mapped normals shaded with the base lobe only.
    Naive,
    /// Toksvig 2005: the MIP-mapped normal's shortening as isotropic variance.
    Toksvig,
    /// The LEAN pair's moments (the LCB/LBB lighting with the blur off), with the pixel's
    /// terms of SPEC section 9 as the settings give them (the default path).
    Lean,
    /// The thesis's LEAN: the same moments fetched by the hardware's trilinear filter, with
    /// no pixel terms ([`PixelTerms::THESIS`]).
    LeanThesis,
    /// The roughness layout (SPEC section 8): LEAN's variance baked into the roughness.
    Roughness,
    /// LEAN's lobe given the footprint's exact moments ([`PixelTerms::exact`], at most
    /// [`EXACT_TAPS`] taps an axis, as many as the reference's samples): not a method to
    /// ship but the bound of any fetch. What LEAN's error keeps above it is the fetch's;
    /// what it shares with it, the single lobe's.
    LeanExact,
}

/// The most taps an axis of [`Method::LeanExact`]'s fetch: the reference's 16 x 16 samples.
pub const EXACT_TAPS: u32 = 16;

impl Method {
    pub const ALL: [Method; 6] = [
        Method::Naive,
        Method::Toksvig,
        Method::Lean,
        Method::LeanThesis,
        Method::Roughness,
        Method::LeanExact,
    ];

    /// The name a figure labels it with.
    pub fn label(self) -> &'static str {
        match self {
            Method::Naive => "naive",
            Method::Toksvig => "Toksvig",
            Method::Lean => "LEAN",
            Method::LeanThesis => "thesis LEAN",
            Method::Roughness => "roughness layout",
            Method::LeanExact => "LEAN, exact footprint",
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Method::Naive => "naive",
            Method::Toksvig => "toksvig",
            Method::Lean => "lean",
            Method::LeanThesis => "lean_thesis",
            Method::Roughness => "roughness",
            Method::LeanExact => "lean_exact",
        }
    }
}

/// The roughness-layout bake whose base roughness is the renderer's base lobe: variance
/// `r^4 / 2 = 1 / (s + 2)` for the Blinn-Phong exponent `s`.
pub fn roughness_options(specular_power: f64) -> bake::bake::BakeOptions {
    use bake::bake::{BakeOptions, RoughnessBase};
    let base = (2.0 / (specular_power + 2.0)).powf(0.25) as f32;
    BakeOptions {
        layout: lean_core::layout::Layout::Roughness,
        roughness: Some(RoughnessBase::Constant(base)),
        precision: lean_core::mip::Precision::F64,
        ..BakeOptions::default()
    }
}

/// A linear RGB image, row-major.
pub type Linear = Vec<[f32; 3]>;

/// An 8-bit sRGB image (what the modes write) as linear values.
pub fn linear(image: &image::RgbaImage) -> Linear {
    image
        .pixels()
        .map(|p| [0, 1, 2].map(|c| srgb::to_linear(p[c] as f64 / 255.0) as f32))
        .collect()
}

/// The reference as a display shows it: its mean clamped to [0, 1].
pub fn displayed(reference: &ReferenceImage) -> Linear {
    reference
        .mean
        .iter()
        .map(|c| c.map(|v| v.clamp(0.0, 1.0)))
        .collect()
}

/// The pixels the object touches in the reference (any of its samples): where its mean is
/// not the background's.
pub fn coverage(reference: &ReferenceImage, background: [f64; 4]) -> Vec<bool> {
    reference
        .mean
        .iter()
        .map(|c| (0..3).any(|k| (c[k] as f64 - background[k]).abs() > 1e-5))
        .collect()
}

/// Error of an image against the reference over the covered pixels.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ImageError {
    /// Root mean square difference over the covered pixels' channels (linear, 0..1).
    pub rmse: f64,
    /// Mean relative error: the summed absolute difference over the summed reference.
    pub mean_relative: f64,
}

/// `image` against `truth` (both linear) over `mask`.
pub fn image_error(image: &[[f32; 3]], truth: &[[f32; 3]], mask: &[bool]) -> ImageError {
    let (mut sq, mut abs, mut sum, mut n) = (0.0f64, 0.0f64, 0.0f64, 0usize);
    for ((a, b), _) in image.iter().zip(truth).zip(mask).filter(|(_, m)| **m) {
        for k in 0..3 {
            let d = a[k] as f64 - b[k] as f64;
            sq += d * d;
            abs += d.abs();
            sum += b[k] as f64;
            n += 1;
        }
    }
    ImageError {
        rmse: if n > 0 { (sq / n as f64).sqrt() } else { 0.0 },
        mean_relative: if sum > 0.0 { abs / sum } else { 0.0 },
    }
}

/// City-block distance (in pixels) from each pixel where `mask` is `want` to the nearest
/// where it is not (0 at the others): for `want = true`, how deep inside the outline.
pub fn edge_distance(mask: &[bool], w: usize, h: usize, want: bool) -> Vec<u32> {
    let inf = u32::MAX / 2;
    let mut d: Vec<u32> = mask
        .iter()
        .map(|&m| if m == want { inf } else { 0 })
        .collect();
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            if x > 0 {
                d[i] = d[i].min(d[i - 1] + 1);
            }
            if y > 0 {
                d[i] = d[i].min(d[i - w] + 1);
            }
        }
    }
    for y in (0..h).rev() {
        for x in (0..w).rev() {
            let i = y * w + x;
            if x + 1 < w {
                d[i] = d[i].min(d[i + 1] + 1);
            }
            if y + 1 < h {
                d[i] = d[i].min(d[i + w] + 1);
            }
        }
    }
    d
}

/// The pixelwise difference `a - b` of two images of one size.
fn difference(a: &Linear, b: &Linear) -> Linear {
    a.iter()
        .zip(b)
        .map(|(a, b)| [0, 1, 2].map(|k| a[k] - b[k]))
        .collect()
}

/// Mean absolute change of the covered pixels' channels from one frame to the next.
pub fn frame_change(frames: &[Linear], mask: &[bool]) -> f64 {
    let (mut total, mut n) = (0.0f64, 0usize);
    for pair in frames.windows(2) {
        for ((a, b), _) in pair[0].iter().zip(&pair[1]).zip(mask).filter(|(_, m)| **m) {
            for k in 0..3 {
                total += (a[k] as f64 - b[k] as f64).abs();
                n += 1;
            }
        }
    }
    if n > 0 { total / n as f64 } else { 0.0 }
}

/// The mean footprint of a pixel in texels along one axis: the square root of the texels
/// the mesh's front-facing triangles cover over the pixels they project to (occlusion
/// ignored), for a `texture` of that size in texels.
pub fn texels_per_pixel(mesh: &Mesh, scene: &Scene, size: (u32, u32), texture: (u32, u32)) -> f64 {
    let (w, h) = (size.0 as f64, size.1 as f64);
    let proj = glam::Mat4::perspective_rh(scene.fov_y, (w / h) as f32, scene.near, scene.far);
    let clip = proj * scene.view * scene.model;
    let (mut texels, mut pixels) = (0.0f64, 0.0f64);
    for tri in mesh.indices.chunks_exact(3) {
        let v = [tri[0], tri[1], tri[2]].map(|i| mesh.vertices[i as usize]);
        let px = v.map(|v| {
            let c = clip * glam::Vec3::from(v.position).extend(1.0);
            glam::DVec2::new((c.x / c.w) as f64 * 0.5 * w, -(c.y / c.w) as f64 * 0.5 * h)
        });
        // Counter-clockwise on screen (y down: negative cross) is front-facing.
        let screen = -(px[1] - px[0]).perp_dot(px[2] - px[0]) / 2.0;
        if screen <= 0.0 {
            continue;
        }
        let uv = v.map(|v| glam::DVec2::new(v.uv[0] as f64, v.uv[1] as f64));
        let area = (uv[1] - uv[0]).perp_dot(uv[2] - uv[0]).abs() / 2.0;
        texels += area * texture.0 as f64 * texture.1 as f64;
        pixels += screen;
    }
    if pixels > 0.0 {
        (texels / pixels).sqrt()
    } else {
        0.0
    }
}

/// Which terms of the lighting the images hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Terms {
    /// Ambient, diffuse and specular, on the settings' background: the frame as shown.
    Lit,
    /// Specular only, on black (albedo and background black): where the methods differ,
    /// without the colour's, the silhouettes' and the diffuse's error they share.
    Specular,
}

/// The scenes and renderer every method is measured with: the LEAN bake (naive, Toksvig and
/// LEAN read it), the roughness layout's, the level-0 normals, one renderer with SSS off.
pub struct Bench {
    pub lean: Scene,
    pub roughness: Scene,
    pub level0: LevelZero,
    pub renderer: Renderer,
    /// The mesh, for [`texels_per_pixel`].
    pub mesh: Mesh,
    /// The normal map's size.
    pub texture: (u32, u32),
    /// The colour map and a black one, with the settings' background ([`Bench::set_terms`]).
    color: wgpu::TextureView,
    black: wgpu::TextureView,
    background: [f64; 4],
}

/// One method's image of a frame and its GPU time.
pub struct MethodFrame {
    pub method: Method,
    pub image: image::RgbaImage,
    pub gpu_ms: f64,
}

impl Bench {
    /// Bake `normal` as a LEAN pair with `opts` and in the roughness layout matched to the
    /// settings' base lobe, into `bake_dir`; `settings` with the profile set to the identity
    /// (no scattering).
    pub fn new(
        gpu: &Gpu,
        (mesh, normal, color): (&Path, &Path, &Path),
        bake_dir: &Path,
        opts: &bake::bake::BakeOptions,
        size: (u32, u32),
        settings: Settings,
    ) -> runtime::Result<Self> {
        let rough_opts = roughness_options(settings.specular_power as f64);
        let lean_dir = bake_dir.join("truth-lean");
        let rough_dir = bake_dir.join("truth-roughness");
        for d in [&lean_dir, &rough_dir] {
            std::fs::create_dir_all(d).map_err(|e| runtime::Error::Asset(e.to_string()))?;
        }
        let lean = crate::scene_from_bake(gpu, mesh, normal, color, &lean_dir, opts)?;
        let roughness = crate::scene_from_bake(gpu, mesh, normal, color, &rough_dir, &rough_opts)?;
        let level0 = crate::reference_level0(gpu, normal, opts)?;
        let texture = (level0.width, level0.height);
        let settings = Settings {
            profile: lean_core::profile::Profile::identity(),
            ..settings
        };
        let black = image::RgbaImage::from_pixel(1, 1, image::Rgba([0, 0, 0, 255]));
        Ok(Self {
            color: lean.material.color.clone(),
            black: runtime::material::color_texture(gpu, &black),
            background: settings.background,
            lean,
            roughness,
            level0,
            renderer: Renderer::new(gpu, size.0, size.1, settings),
            mesh: Mesh::load_obj(mesh)?,
            texture,
        })
    }

    /// Render the lighting's `terms` from now on.
    pub fn set_terms(&mut self, terms: Terms) {
        let (color, background) = match terms {
            Terms::Lit => (&self.color, self.background),
            Terms::Specular => (&self.black, [0.0, 0.0, 0.0, 1.0]),
        };
        self.lean.material.color = color.clone();
        self.roughness.material.color = color.clone();
        self.renderer.settings.background = background;
    }

    /// Pose both scenes as `stage` does ([`Scene::stage`]).
    pub fn set_stage(&mut self, stage: runtime::scene::Stage) {
        self.lean.stage(stage);
        self.roughness.stage(stage);
    }

    /// Move both scenes' camera ([`Scene::at_distance`]).
    pub fn set_distance(&mut self, distance: f32) {
        self.lean.at_distance(distance);
        self.roughness.at_distance(distance);
    }

    /// Every method's image of the current frame (LBB with the blur off).
    pub fn methods(&mut self, gpu: &Gpu) -> runtime::Result<Vec<MethodFrame>> {
        let mut out = Vec::new();
        let pixel = self.renderer.settings.pixel;
        for method in Method::ALL {
            let (scene, filter) = match method {
                Method::Naive => (&self.lean, NormalFilter::Naive),
                Method::Toksvig => (&self.lean, NormalFilter::Toksvig),
                Method::Lean | Method::LeanThesis | Method::LeanExact => {
                    (&self.lean, NormalFilter::Lean)
                }
                Method::Roughness => (&self.roughness, NormalFilter::Lean),
            };
            self.renderer.settings.normal_filter = filter;
            self.renderer.settings.pixel = match method {
                Method::LeanThesis => PixelTerms::THESIS,
                Method::LeanExact => PixelTerms {
                    exact_taps: EXACT_TAPS,
                    ..pixel
                },
                _ => pixel,
            };
            self.renderer.render(gpu, scene, Mode::Lbb)?; // warm-up
            let frame = self.renderer.render(gpu, scene, Mode::Lbb)?;
            out.push(MethodFrame {
                method,
                image: frame.image,
                gpu_ms: frame.passes.iter().map(|p| p.1).sum(),
            });
        }
        self.renderer.settings.normal_filter = NormalFilter::Lean;
        self.renderer.settings.pixel = pixel;
        Ok(out)
    }

    /// The reference of the current frame.
    pub fn reference(&mut self, gpu: &Gpu, sampling: &Sampling) -> runtime::Result<ReferenceImage> {
        self.renderer
            .render_reference(gpu, &self.lean, &self.level0, sampling)
    }

    /// The camera's sub-pixel shift (for the drift).
    pub fn set_pixel_offset(&mut self, offset: [f32; 2]) {
        self.renderer.settings.pixel_offset = offset;
    }
}

/// One method's figures at one camera distance.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct MethodTruth {
    /// [`Method::name`].
    pub method: String,
    /// Over every pixel the object touches.
    #[serde(flatten)]
    pub error: ImageError,
    /// Over its interior: the coverage eroded by [`BAND_PX`] pixels, where no normal filter
    /// has silhouette coverage to get wrong.
    pub interior: ImageError,
    /// Over the silhouette band: the covered pixels within [`BAND_PX`] of the outline.
    pub band: ImageError,
    /// Mean frame-to-frame change under the drift over the reference's own (1: as steady as
    /// the truth); absent without a drift.
    pub shimmer: Option<f64>,
    /// Mean frame-to-frame change of the error (the image minus the reference) under the
    /// drift, over the reference's own change: the flicker a viewer sees that the truth does
    /// not have (0: none). Shimmer cannot go below the truth's own motion; this can.
    pub flicker: Option<f64>,
    /// GPU time of the frame (0 without timestamps).
    pub gpu_ms: f64,
}

/// Width of the silhouette band, in pixels, that [`MethodTruth::interior`] leaves out.
pub const BAND_PX: u32 = 2;

/// Every method at one camera distance.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct DistanceTruth {
    /// Camera to object centre (the object's radius is 1).
    pub distance: f32,
    /// The object's projected diameter in pixels.
    pub object_px: f64,
    /// Mean texels per pixel along an axis ([`texels_per_pixel`]).
    pub texels_per_pixel: f64,
    /// The reference's own mean frame-to-frame change under the drift.
    pub reference_change: Option<f64>,
    /// The reference's 8-bit image against its float mean: the floor every 8-bit method's
    /// error sits on.
    pub quantisation: ImageError,
    /// The flicker of the reference's own 8-bit image under the drift (its rounding's
    /// frame-to-frame change over the reference's change): the floor of every 8-bit
    /// method's [`MethodTruth::flicker`]. Absent without a drift.
    #[serde(default)]
    pub quantisation_flicker: Option<f64>,
    pub methods: Vec<MethodTruth>,
}

/// What [`Bench::measure`] rendered and found.
pub struct Measured {
    pub truth: DistanceTruth,
    pub reference: ReferenceImage,
    pub frames: Vec<MethodFrame>,
}

/// Camera drift of frame `t`: 1/8 pixel a frame, to the right.
pub fn drift_offset(t: usize) -> [f32; 2] {
    [t as f32 / 8.0, 0.0]
}

impl Bench {
    /// The reference and every method at the current camera, their error, and with
    /// `drift > 1` frames of [`drift_offset`] their shimmer against the reference's.
    pub fn measure(
        &mut self,
        gpu: &Gpu,
        sampling: &Sampling,
        drift: usize,
    ) -> runtime::Result<Measured> {
        self.set_pixel_offset([0.0, 0.0]);
        let reference = self.reference(gpu, sampling)?;
        let frames = self.methods(gpu)?;
        // The object's pixels: its geometry at the pixel centres, or any reference sample.
        let centres = self.renderer.mask(gpu).expect("a LEAN frame was drawn");
        let mask: Vec<bool> = coverage(&reference, self.renderer.settings.background)
            .into_iter()
            .zip(centres.pixels())
            .map(|(any, c)| any || c[0] > 0)
            .collect();
        let truth_img = displayed(&reference);
        let reference_8bit = linear(&reference.to_rgba8());
        let quantisation = image_error(&reference_8bit, &truth_img, &mask);
        let (cols, rows) = (self.renderer.width as usize, self.renderer.height as usize);
        let depth = edge_distance(&mask, cols, rows, true);
        let interior: Vec<bool> = depth.iter().map(|&d| d > BAND_PX).collect();
        let band: Vec<bool> = mask.iter().zip(&interior).map(|(&m, &i)| m && !i).collect();
        let images: Vec<Linear> = frames.iter().map(|f| linear(&f.image)).collect();
        let mut methods: Vec<MethodTruth> = frames
            .iter()
            .zip(&images)
            .map(|(f, image)| MethodTruth {
                method: f.method.name().to_string(),
                error: image_error(image, &truth_img, &mask),
                interior: image_error(image, &truth_img, &interior),
                band: image_error(image, &truth_img, &band),
                shimmer: None,
                flicker: None,
                gpu_ms: f.gpu_ms,
            })
            .collect();
        let mut reference_change = None;
        let mut quantisation_flicker = None;
        if drift > 1 {
            let mut refs = vec![truth_img.clone()];
            let mut rounded = vec![reference_8bit.clone()];
            let mut per_method: Vec<Vec<Linear>> = images.into_iter().map(|i| vec![i]).collect();
            for t in 1..drift {
                self.set_pixel_offset(drift_offset(t));
                let r = self.reference(gpu, sampling)?;
                refs.push(displayed(&r));
                rounded.push(linear(&r.to_rgba8()));
                for (k, f) in self.methods(gpu)?.iter().enumerate() {
                    per_method[k].push(linear(&f.image));
                }
            }
            self.set_pixel_offset([0.0, 0.0]);
            // Shimmer over the interior too: the silhouette's own crawl is the same for all.
            let base = frame_change(&refs, &interior);
            reference_change = Some(base);
            let base = base.max(1e-12);
            // Flicker: how much a sequence's error against the reference moves between frames.
            let flicker = |seq: &[Linear]| {
                let errors: Vec<Linear> = seq
                    .iter()
                    .zip(&refs)
                    .map(|(a, r)| difference(a, r))
                    .collect();
                frame_change(&errors, &interior) / base
            };
            quantisation_flicker = Some(flicker(&rounded));
            for (m, seq) in methods.iter_mut().zip(&per_method) {
                m.shimmer = Some(frame_change(seq, &interior) / base);
                m.flicker = Some(flicker(seq));
            }
        }
        let (w, h) = (self.renderer.width, self.renderer.height);
        let distance = self.lean.focus_depth;
        let truth = DistanceTruth {
            distance,
            object_px: h as f64 / (distance as f64 * (self.lean.fov_y as f64 / 2.0).tan()),
            texels_per_pixel: texels_per_pixel(&self.mesh, &self.lean, (w, h), self.texture),
            reference_change,
            quantisation,
            quantisation_flicker,
            methods,
        };
        Ok(Measured {
            truth,
            reference,
            frames,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn image_error_is_rmse_and_relative_l1_over_the_mask() {
        let truth = vec![[0.5f32; 3], [0.25; 3], [0.0; 3]];
        let image = vec![[0.6f32; 3], [0.25; 3], [0.9; 3]];
        // The third pixel is masked out.
        let e = image_error(&image, &truth, &[true, true, false]);
        assert!((e.rmse - (0.01f64 * 3.0 / 6.0).sqrt()).abs() < 1e-6);
        assert!((e.mean_relative - 0.3 / 2.25).abs() < 1e-6);
    }

    #[test]
    fn frame_change_averages_consecutive_differences() {
        let frames = vec![vec![[0.0f32; 3]], vec![[0.2; 3]], vec![[0.1; 3]]];
        assert!((frame_change(&frames, &[true]) - 0.15).abs() < 1e-6);
        assert_eq!(frame_change(&frames, &[false]), 0.0);
    }

    #[test]
    fn an_8bit_image_reads_back_as_the_linear_values_it_encodes() {
        let img = image::RgbaImage::from_pixel(1, 1, image::Rgba([255, 188, 0, 255]));
        let l = linear(&img);
        assert!((l[0][0] - 1.0).abs() < 1e-6);
        assert!((l[0][1] - 0.5).abs() < 3e-3);
        assert_eq!(l[0][2], 0.0);
    }
}
