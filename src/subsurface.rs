//! Scattering against a surface reference: the screen-space blurs of C, LCB and LBB against
//! the diffusion profile applied in the surface's own metric. This module holds the flat
//! patch's exact reference; [`curved`] holds the one on any mesh.
//!
//! The reference is defined where it can be computed exactly: a flat square patch
//! ([`Mesh::square`]) seen at a tilt. On a plane, geodesic distance is Euclidean and the
//! texture grid is an isometric map of the surface, so the profile's 2D convolution in
//! millimetres on the surface is a convolution on the level-0 texel grid
//! ([`lean_core::profile::surface::scatter`]). The light entering each texel is the modes'
//! lit diffuse (albedo x (ambient + light n.l / d^2), `lighting.wgsl`) at its centre with
//! the level-0 normal: no MIP filtering, no LEAN moments, no screen. The scattered field is
//! then seen through the camera with `n x n` samples a pixel. What it cannot represent:
//! curvature (on a curved surface the profile's distance is geodesic and light also crosses
//! thin parts: [`curved`]), light from beyond the patch (none enters from its edge; what scatters out is
//! lost), occlusion and shadows (the renderer has none either), and the specular (off in both:
//! scattering is what is judged). Millimetres are the modes' own: `sss_strength` pixels a
//! millimetre at the focus depth, so a patch at that depth facing the camera is blurred at the
//! same scale in both.

use std::path::Path;

use glam::{Mat4, Vec3, Vec4Swizzles};
use lean_core::normal::NormalMap;
use lean_core::profile::Profile;
use lean_core::screen::Image;
use lean_core::srgb;
use lean_runtime::gpu::Gpu;
use lean_runtime::mesh::Mesh;
use lean_runtime::renderer::{Mode, Renderer, Settings};
use lean_runtime::scene::Scene;

use crate::truth::{ImageError, image_error, linear};
use crate::{bake, runtime};

pub mod curved;

/// The patch ([`Mesh::square`]) at `tilt` radians about the x axis (its top edge away from the camera), the
/// camera in front at the distance where the untilted patch fills 70% of the frame's height,
/// one light up and to the left of the camera, little ambient.
pub fn patch_scene(
    gpu: &Gpu,
    patch: Mesh,
    material: runtime::material::Material,
    tilt: f32,
) -> Scene {
    let mut scene = Scene::framing(gpu, patch, material);
    scene.model = Mat4::from_rotation_x(-tilt) * scene.model;
    // framing scales the square (half-diagonal sqrt 2) to radius 1: its side is sqrt 2.
    let side = std::f32::consts::SQRT_2;
    let distance = side / (0.7 * 2.0 * (scene.fov_y / 2.0).tan());
    let eye = Vec3::new(0.0, 0.0, distance);
    scene.view = Mat4::look_at_rh(eye, Vec3::ZERO, Vec3::Y);
    scene.focus_depth = distance;
    scene.light_pos = Vec3::new(-1.2, 1.4, 2.4);
    scene.light_color = Vec3::splat(7.0);
    scene.ambient = Vec3::splat(0.04);
    scene
}

/// The patch's frame in world space: where its texel `(u, v)` lies and which way it faces.
struct Frame {
    model: Mat4,
    tangent: Vec3,
    bitangent: Vec3,
    normal: Vec3,
    /// World length of the patch's side.
    side: f32,
}

impl Frame {
    /// The frame of `scene`'s square patch, the tangent frame as `geometry.wgsl` builds it
    /// from the mesh's (mikktspace) tangent.
    fn of(scene: &Scene, mesh: &Mesh) -> Self {
        let v = mesh.vertices[0];
        let n = scene
            .model
            .transform_vector3(Vec3::from(v.normal))
            .normalize();
        let t = scene
            .model
            .transform_vector3(Vec3::from_slice(&v.tangent[..3]))
            .normalize();
        let t = (t - n * n.dot(t)).normalize();
        let sign = if v.tangent[3] >= 0.0 { 1.0 } else { -1.0 };
        let b = -n.cross(t) * sign;
        Self {
            model: scene.model,
            tangent: t,
            bitangent: b,
            normal: n,
            side: 2.0 * scene.model.transform_vector3(Vec3::X).length(),
        }
    }

    /// World position of texture coordinate `(u, v)` (0..1, v down the image).
    fn position(&self, u: f32, v: f32) -> Vec3 {
        self.model
            .transform_point3(Vec3::new(2.0 * u - 1.0, 1.0 - 2.0 * v, 0.0))
    }
}

/// Millimetres a world unit at the scene's focus depth, for a frame `height` pixels high:
/// the modes blur `sss_strength` pixels for each millimetre there.
pub fn mm_per_unit(scene: &Scene, height: u32, sss_strength: f32) -> f64 {
    let px_per_unit =
        height as f64 / (2.0 * scene.focus_depth as f64 * (scene.fov_y as f64 / 2.0).tan());
    px_per_unit / sss_strength as f64
}

/// The colour map as linear albedo on a `w` x `h` grid: each cell the mean of the colour
/// texels whose centres fall in it (the nearest one where none do).
pub fn albedo_grid(color: &image::RgbaImage, w: usize, h: usize) -> Vec<[f64; 3]> {
    let (cw, ch) = (color.width() as usize, color.height() as usize);
    let lin: Vec<[f64; 3]> = color
        .pixels()
        .map(|p| [0, 1, 2].map(|c| srgb::to_linear(p[c] as f64 / 255.0)))
        .collect();
    let span = |i: usize, n: usize, cn: usize| {
        // Colour texels k with (k + 0.5) / cn in [i / n, (i + 1) / n).
        let lo = ((i * cn) as f64 / n as f64 - 0.5).ceil().max(0.0) as usize;
        let hi = (((i + 1) * cn) as f64 / n as f64 - 0.5).ceil() as usize;
        if hi > lo {
            lo..hi.min(cn)
        } else {
            let k = (((i as f64 + 0.5) * cn as f64 / n as f64) as usize).min(cn - 1);
            k..k + 1
        }
    };
    let mut out = Vec::with_capacity(w * h);
    for y in 0..h {
        let ys = span(y, h, ch);
        for x in 0..w {
            let xs = span(x, w, cw);
            let mut sum = [0.0; 3];
            let mut count = 0.0;
            for cy in ys.clone() {
                for cx in xs.clone() {
                    let c = lin[cy * cw + cx];
                    for k in 0..3 {
                        sum[k] += c[k];
                    }
                    count += 1.0;
                }
            }
            out.push(sum.map(|s| s / count));
        }
    }
    out
}

/// The light entering each level-0 texel of the patch (radiance before scattering): the lit
/// diffuse at its centre, shaded with its own normal.
pub fn entering_light(
    scene: &Scene,
    mesh: &Mesh,
    normals: &NormalMap,
    albedo: &[[f64; 3]],
) -> Image<3> {
    let frame = Frame::of(scene, mesh);
    let (w, h) = (normals.width() as usize, normals.height() as usize);
    let data = normals.data();
    let mut out = Vec::with_capacity(w * h);
    for y in 0..h {
        for x in 0..w {
            let (u, v) = ((x as f32 + 0.5) / w as f32, (y as f32 + 0.5) / h as f32);
            let p = frame.position(u, v);
            let nt = data[y * w + x];
            let n = (frame.tangent * nt.x + frame.bitangent * nt.y + frame.normal * nt.z.max(1e-4))
                .normalize();
            out.push(entering(scene, p, n, albedo[y * w + x]));
        }
    }
    Image {
        width: w,
        height: h,
        data: out,
    }
}

/// The light entering the surface at world point `p` of shading normal `n` and linear albedo
/// `a` (radiance before scattering): the modes' lit diffuse, albedo x (ambient + light n.l /
/// d^2) (`lighting.wgsl`).
pub(crate) fn entering(scene: &Scene, p: Vec3, n: Vec3, a: [f64; 3]) -> [f32; 3] {
    let to_light = scene.light_pos - p;
    let d2 = to_light.length_squared().max(1e-8);
    let lit = n.dot(to_light / d2.sqrt()).max(0.0) / d2;
    [0, 1, 2].map(|c| {
        (a[c] * (scene.ambient[c] as f64 + scene.light_color[c] as f64 * lit as f64)) as f32
    })
}

/// A scattered (or any) field on the patch seen through the camera.
pub struct PatchView {
    pub width: u32,
    pub height: u32,
    /// Linear radiance per pixel (the background where no sample met the patch).
    pub mean: Vec<[f32; 3]>,
    /// The share of each pixel's samples on the patch.
    pub coverage: Vec<f32>,
}

/// `field` (one value a texel of the patch, bilinear between texel centres) seen from
/// `scene`'s camera at `size` with `per_axis` x `per_axis` samples a pixel on a regular grid;
/// samples that miss the patch see `background` (linear).
pub fn view(
    scene: &Scene,
    mesh: &Mesh,
    field: &Image<3>,
    size: (u32, u32),
    per_axis: u32,
    background: [f64; 4],
) -> PatchView {
    let frame = Frame::of(scene, mesh);
    let (w, h) = size;
    let inv_view = scene.view.inverse();
    let eye = inv_view.transform_point3(Vec3::ZERO);
    let tan = (scene.fov_y / 2.0).tan();
    let aspect = w as f32 / h as f32;
    let origin = frame.model.transform_point3(Vec3::ZERO);
    let inv_model = frame.model.inverse();
    let n = per_axis.max(1);
    let mut mean = Vec::with_capacity((w * h) as usize);
    let mut coverage = Vec::with_capacity((w * h) as usize);
    for py in 0..h {
        for px in 0..w {
            let mut sum = [0.0f64; 3];
            let mut hits = 0u32;
            for j in 0..n {
                for i in 0..n {
                    let sx = px as f32 + (i as f32 + 0.5) / n as f32;
                    let sy = py as f32 + (j as f32 + 0.5) / n as f32;
                    let ndc = (2.0 * sx / w as f32 - 1.0, 1.0 - 2.0 * sy / h as f32);
                    let dir_view = Vec3::new(ndc.0 * tan * aspect, ndc.1 * tan, -1.0);
                    let dir = (inv_view * dir_view.extend(0.0)).xyz();
                    let hit = match intersect(eye, dir, origin, frame.normal) {
                        Some(t) => inv_model.transform_point3(eye + dir * t),
                        None => Vec3::splat(f32::INFINITY),
                    };
                    let c = if hit.x.abs() <= 1.0 && hit.y.abs() <= 1.0 {
                        hits += 1;
                        bilinear(field, 0.5 * (hit.x + 1.0), 0.5 * (1.0 - hit.y)).map(f64::from)
                    } else {
                        [background[0], background[1], background[2]]
                    };
                    for k in 0..3 {
                        sum[k] += c[k];
                    }
                }
            }
            let count = (n * n) as f64;
            mean.push(sum.map(|s| (s / count) as f32));
            coverage.push(hits as f32 / count as f32);
        }
    }
    PatchView {
        width: w,
        height: h,
        mean,
        coverage,
    }
}

fn intersect(eye: Vec3, dir: Vec3, origin: Vec3, normal: Vec3) -> Option<f32> {
    let denom = dir.dot(normal);
    if denom.abs() < 1e-9 {
        return None;
    }
    let t = (origin - eye).dot(normal) / denom;
    (t > 0.0).then_some(t)
}

/// `field` at texture coordinate `(u, v)`, bilinear between texel centres, clamped at edges.
fn bilinear(field: &Image<3>, u: f32, v: f32) -> [f32; 3] {
    let (w, h) = (field.width, field.height);
    let x = (u * w as f32 - 0.5).clamp(0.0, (w - 1) as f32);
    let y = (v * h as f32 - 0.5).clamp(0.0, (h - 1) as f32);
    let (x0, y0) = (x.floor() as usize, y.floor() as usize);
    let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
    let (fx, fy) = (x - x0 as f32, y - y0 as f32);
    let at = |x: usize, y: usize| field.data[y * w + x];
    [0, 1, 2].map(|c| {
        let top = at(x0, y0)[c] * (1.0 - fx) + at(x1, y0)[c] * fx;
        let bottom = at(x0, y1)[c] * (1.0 - fx) + at(x1, y1)[c] * fx;
        top * (1.0 - fy) + bottom * fy
    })
}

/// Everything the comparison needs: the patch scene, its mesh, the level-0 normals and the
/// albedo on their grid.
pub struct PatchBench {
    pub scene: Scene,
    pub mesh: Mesh,
    pub normals: NormalMap,
    pub albedo: Vec<[f64; 3]>,
}

/// What both references and the modes draw from a normal map and a colour map: the baked
/// material the modes render, the level-0 normals and the albedo on their grid the
/// references light.
pub(crate) struct Maps {
    pub material: runtime::material::Material,
    pub normals: NormalMap,
    pub albedo: Vec<[f64; 3]>,
}

impl Maps {
    /// Bake `normal` with the default options into `bake_dir` and read both maps.
    pub fn bake(gpu: &Gpu, normal: &Path, color: &Path, bake_dir: &Path) -> runtime::Result<Self> {
        let opts = bake::bake::BakeOptions::default();
        let material = crate::material_from_bake(gpu, normal, color, bake_dir, &opts)?;
        let prepared = bake::bake::prepare(normal, &opts, &mut Default::default(), None)
            .map_err(|f| runtime::Error::Bake(f.error))?;
        let normals = prepared.chain.normals().clone();
        let color = image::open(color)
            .map_err(|e| runtime::Error::Asset(format!("{}: {e}", color.display())))?
            .to_rgba8();
        let albedo = albedo_grid(&color, normals.width() as usize, normals.height() as usize);
        Ok(Self {
            material,
            normals,
            albedo,
        })
    }
}

impl PatchBench {
    /// Bake `normal` (default options) into `bake_dir` and pose the patch at `tilt` radians.
    pub fn new(
        gpu: &Gpu,
        normal: &Path,
        color: &Path,
        bake_dir: &Path,
        tilt: f32,
    ) -> runtime::Result<Self> {
        let Maps {
            material,
            normals,
            albedo,
        } = Maps::bake(gpu, normal, color, bake_dir)?;
        let mesh = Mesh::square(8);
        Ok(Self {
            scene: patch_scene(gpu, mesh.clone(), material, tilt),
            mesh,
            normals,
            albedo,
        })
    }

    /// The reference of `settings`' scattering for a `size` frame: the profile applied on the
    /// surface to the light entering it, seen with `per_axis^2` samples a pixel.
    pub fn reference(&self, settings: &Settings, size: (u32, u32), per_axis: u32) -> PatchView {
        let light = entering_light(&self.scene, &self.mesh, &self.normals, &self.albedo);
        let frame = Frame::of(&self.scene, &self.mesh);
        let mm = mm_per_unit(&self.scene, size.1, settings.sss_strength);
        let texel_mm = [
            frame.side as f64 * mm / light.width as f64,
            frame.side as f64 * mm / light.height as f64,
        ];
        let scattered = lean_core::profile::surface::scatter(&settings.profile, &light, texel_mm);
        view(
            &self.scene,
            &self.mesh,
            &scattered,
            size,
            per_axis,
            settings.background,
        )
    }
}

/// One mode's error against the surface reference, by region.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ModeScatter {
    pub mode: &'static str,
    /// Pixels at least `interior_px` inside the patch's outline.
    pub interior: ImageError,
    /// Pixels 1..=`edge_px` inside it.
    pub edge: ImageError,
}

/// The comparison at one tilt.
#[derive(Debug, Clone, serde::Serialize)]
pub struct TiltScatter {
    pub tilt_deg: f64,
    pub interior_px: u32,
    pub edge_px: u32,
    /// The profile's widest standard deviation on the screen at the focus depth.
    pub widest_sigma_px: f64,
    pub modes: Vec<ModeScatter>,
}

/// The row of [`compare`] without any scattering.
pub const NONE: &str = "none";

/// Pixels inside the outline at least this far from it count as interior, and those this
/// near as edge.
pub const INTERIOR_PX: u32 = 24;
pub const EDGE_PX: u32 = 6;

/// C, LCB and LBB with the specular off against `reference`, inside and near the outline,
/// and the frame without scattering ([`NONE`]). `renderer`'s settings are the modes' (their
/// specular colour is set to black here).
pub fn compare(
    gpu: &Gpu,
    renderer: &mut Renderer,
    bench: &PatchBench,
    reference: &PatchView,
    tilt: f32,
) -> runtime::Result<TiltScatter> {
    let modes = compare_modes(gpu, renderer, &bench.scene, reference)?;
    Ok(TiltScatter {
        tilt_deg: (tilt as f64).to_degrees(),
        interior_px: INTERIOR_PX,
        edge_px: EDGE_PX,
        widest_sigma_px: renderer.settings.profile.widest_sigma()
            * renderer.settings.sss_strength as f64,
        modes,
    })
}

/// [`compare`] for any scene: each mode's error against `reference` (of the same frame)
/// inside the outline the reference's full coverage draws, at least [`INTERIOR_PX`] from it
/// and within [`EDGE_PX`] of it.
pub fn compare_modes(
    gpu: &Gpu,
    renderer: &mut Renderer,
    scene: &Scene,
    reference: &PatchView,
) -> runtime::Result<Vec<ModeScatter>> {
    renderer.settings.specular_color = Vec3::ZERO;
    let (w, h) = (reference.width as usize, reference.height as usize);
    let inside: Vec<bool> = reference.coverage.iter().map(|&c| c >= 1.0).collect();
    let depth = crate::truth::edge_distance(&inside, w, h, true);
    let interior: Vec<bool> = depth.iter().map(|&d| d >= INTERIOR_PX).collect();
    let edge: Vec<bool> = depth.iter().map(|&d| (1..=EDGE_PX).contains(&d)).collect();
    // The reference as shown: clamped to the display's range, as the modes are.
    let shown: Vec<[f32; 3]> = reference
        .mean
        .iter()
        .map(|c| c.map(|v| v.clamp(0.0, 1.0)))
        .collect();
    let mut modes = Vec::new();
    let mut measure = |name: &'static str, image: &image::RgbaImage| {
        let image = linear(image);
        modes.push(ModeScatter {
            mode: name,
            interior: image_error(&image, &shown, &interior),
            edge: image_error(&image, &shown, &edge),
        });
    };
    for mode in Mode::ALL {
        measure(mode.name(), &renderer.render(gpu, scene, mode)?.image);
    }
    // No scattering at all (C's lighting unblurred): what the blurs are worth.
    let profile = std::mem::replace(&mut renderer.settings.profile, Profile::identity());
    let unblurred = renderer.render(gpu, scene, Mode::C);
    renderer.settings.profile = profile;
    measure(NONE, &unblurred?.image);
    Ok(modes)
}
