//! The surface reference on a curved object: the diffusion profile applied between points of
//! a mesh's surface, over the straight-line distance between them, seen through the camera.
//!
//! Where the flat patch's reference ([`super::PatchBench`]) is exact, this one is stated as an
//! approximation of its own: on a curved surface light diffuses along the surface (geodesic
//! distance) and through thin parts, and straight-line distance gives the second and
//! shortens the first by a chord's ratio (under 1% at a quarter of the radius). What it does:
//!
//! 1. **Light entering the surface.** Every texel of the level-0 normal map that a triangle
//!    covers in UV space (`per_texel^2` points each, at sub-texel centres) is a point of the
//!    surface: its position by the triangle's barycentrics, the light entering it lit as the
//!    modes light their diffuse (the same as the patch's, with the interpolated tangent frame
//!    and the texel's normal), and the area of the surface it stands for (the triangle's world
//!    area over its UV area in texels). A triangle mapped to the same texels as another
//!    (tiled or mirrored UVs) gets points of its own.
//! 2. **Scattering.** Each Gaussian of the profile is a normalised 2D Gaussian of the
//!    straight-line distance in millimetres, summed over the points' light times area. For a
//!    Gaussian of standard deviation `s`, the points are first gathered into cubes of `s / 3`
//!    (their light and area summed, at their area-weighted centroid: the error of moving a
//!    point by at most `s / 6` is under 1% of the Gaussian), and the sum stops at `4 s` (the
//!    tail beyond holds 0.03% of the weight). Nothing is lost off an edge: on a closed object
//!    all the light that enters comes out somewhere.
//! 3. **The view.** A CPU rasteriser finds what each of `n x n` samples a pixel sees (nearest
//!    triangle, perspective-correct barycentrics; the modes' meshes are the same triangles),
//!    and the scattered light is evaluated at that point of the surface.
//!
//! What it cannot represent: occlusion and shadows (the renderer has none either), light
//! carried farther than straight lines through the interior, and the specular (off in both).

use std::collections::HashMap;
use std::path::Path;

use glam::{DMat4, DVec3, Mat4, Vec3};
use lean_core::normal::NormalMap;
use lean_core::profile::Profile;
use rayon::prelude::*;

use super::{Maps, PatchView};
use crate::runtime;
use crate::runtime::gpu::Gpu;
use crate::runtime::mesh::Mesh;
use crate::runtime::renderer::Settings;
use crate::runtime::scene::Scene;

/// A mesh scene with what its reference needs: the level-0 normals, the albedo on their grid.
pub struct CurvedBench {
    pub scene: Scene,
    pub mesh: Mesh,
    pub normals: NormalMap,
    pub albedo: Vec<[f64; 3]>,
}

/// One point of the surface: where it is (world), the light entering it, the area it stands
/// for (world units squared).
#[derive(Debug, Clone, Copy)]
struct SurfacePoint {
    pos: DVec3,
    light: [f64; 3],
    area: f64,
}

impl CurvedBench {
    /// Bake `normal` (default options) into `bake_dir`, frame `mesh` (scaled to a bounding
    /// radius of 1) with the camera `distance` from its centre (the blurs' focus depth), the
    /// light up and to the left of the camera, as the patch's.
    pub fn new(
        gpu: &Gpu,
        mesh: Mesh,
        (normal, color): (&Path, &Path),
        bake_dir: &Path,
        distance: f32,
    ) -> runtime::Result<Self> {
        let Maps {
            material,
            normals,
            albedo,
        } = Maps::bake(gpu, normal, color, bake_dir)?;
        let mut scene = Scene::framing(gpu, mesh.clone(), material);
        scene.view = Mat4::look_at_rh(Vec3::new(0.0, 0.0, distance), Vec3::ZERO, Vec3::Y);
        scene.focus_depth = distance;
        scene.light_pos = Vec3::new(-1.6, 1.9, distance);
        scene.light_color = Vec3::splat(9.0);
        scene.ambient = Vec3::splat(0.04);
        Ok(Self {
            scene,
            mesh,
            normals,
            albedo,
        })
    }

    /// The reference of `settings`' scattering for a `size` frame, seen with `per_axis^2`
    /// samples a pixel, the light entering at `per_texel^2` points a texel.
    pub fn reference(
        &self,
        settings: &Settings,
        size: (u32, u32),
        per_axis: u32,
        per_texel: u32,
    ) -> PatchView {
        let mm = super::mm_per_unit(&self.scene, size.1, settings.sss_strength);
        let triangles = self.triangles();
        let points: Vec<SurfacePoint> = self
            .surface_points(&triangles, per_texel)
            .into_iter()
            .map(|p| SurfacePoint {
                pos: p.pos * mm,
                area: p.area * mm * mm,
                ..p
            })
            .collect();
        let scatter = Scatter::new(&settings.profile, &points);
        let hits = visible_points(&self.scene, &self.mesh, size, per_axis);
        let seen: Vec<Option<[f64; 3]>> = hits
            .par_iter()
            .map(|h| {
                h.map(|(t, b)| {
                    let tri = &triangles[t as usize];
                    let mut c = scatter.at(tri.at(b).0 * mm);
                    if scatter.delta != [0.0; 3] {
                        let own = self.shade_at(tri, b);
                        for k in 0..3 {
                            c[k] += scatter.delta[k] * own[k];
                        }
                    }
                    c
                })
            })
            .collect();
        let (w, h) = (size.0 as usize, size.1 as usize);
        let n = per_axis.max(1) as usize;
        let bg = settings.background;
        let mut mean = Vec::with_capacity(w * h);
        let mut coverage = Vec::with_capacity(w * h);
        for py in 0..h {
            for px in 0..w {
                let (mut sum, mut hit) = ([0.0f64; 3], 0usize);
                for j in 0..n {
                    for i in 0..n {
                        let s = (py * n + j) * w * n + px * n + i;
                        let c = match seen[s] {
                            Some(c) => {
                                hit += 1;
                                c
                            }
                            None => [bg[0], bg[1], bg[2]],
                        };
                        for k in 0..3 {
                            sum[k] += c[k];
                        }
                    }
                }
                mean.push(sum.map(|v| (v / (n * n) as f64) as f32));
                coverage.push(hit as f32 / (n * n) as f32);
            }
        }
        PatchView {
            width: size.0,
            height: size.1,
            mean,
            coverage,
        }
    }

    /// The triangles of the mesh in world space.
    fn triangles(&self) -> Vec<WorldTriangle> {
        let model = self.scene.model.as_dmat4();
        let normal_matrix = model.inverse().transpose();
        let verts = &self.mesh.vertices;
        self.mesh
            .indices
            .chunks_exact(3)
            .map(|tri| {
                let v = [0, 1, 2].map(|k| verts[tri[k] as usize]);
                WorldTriangle {
                    pos: v.map(|v| model.transform_point3(DVec3::from(v.position.map(f64::from)))),
                    nrm: v.map(|v| {
                        normal_matrix
                            .transform_vector3(DVec3::from(v.normal.map(f64::from)))
                            .normalize_or_zero()
                    }),
                    tan: v.map(|v| {
                        model.transform_vector3(DVec3::new(
                            v.tangent[0] as f64,
                            v.tangent[1] as f64,
                            v.tangent[2] as f64,
                        ))
                    }),
                    sign: v.map(|v| v.tangent[3] as f64),
                    uv: v.map(|v| [v.uv[0] as f64, v.uv[1] as f64]),
                }
            })
            .collect()
    }

    /// The light entering the surface at `p` with tangent frame `frame` and the map's
    /// tangent-space normal `nt` over albedo `albedo`.
    fn shade(&self, p: DVec3, frame: [DVec3; 3], nt: DVec3, albedo: [f64; 3]) -> [f64; 3] {
        let [t, b, n] = frame;
        let shading = (t * nt.x + b * nt.y + n * nt.z.max(1e-4)).normalize_or_zero();
        super::entering(&self.scene, p.as_vec3(), shading.as_vec3(), albedo).map(f64::from)
    }

    /// The light entering the surface where `tri` is at barycentrics `b`, with the level-0
    /// normals and the albedo interpolated bilinearly between texel centres (wrapping), as the
    /// GPU's supersampled reference fetches them: what a point sees without scattering.
    fn shade_at(&self, tri: &WorldTriangle, b: [f64; 3]) -> [f64; 3] {
        let (p, frame) = tri.at(b);
        let uv = [0, 1].map(|k| tri.uv[0][k] * b[0] + tri.uv[1][k] * b[1] + tri.uv[2][k] * b[2]);
        let (w, h) = (self.normals.width() as i64, self.normals.height() as i64);
        let (x, y) = (uv[0] * w as f64 - 0.5, uv[1] * h as f64 - 0.5);
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let data = self.normals.data();
        let mut nt = DVec3::ZERO;
        let mut albedo = [0.0; 3];
        for (dx, dy, wgt) in [
            (0, 0, (1.0 - fx) * (1.0 - fy)),
            (1, 0, fx * (1.0 - fy)),
            (0, 1, (1.0 - fx) * fy),
            (1, 1, fx * fy),
        ] {
            let i = (y0 as i64 + dy).rem_euclid(h) as usize * w as usize
                + (x0 as i64 + dx).rem_euclid(w) as usize;
            nt += data[i].as_dvec3() * wgt;
            for (a, t) in albedo.iter_mut().zip(self.albedo[i]) {
                *a += t * wgt;
            }
        }
        self.shade(p, frame, nt.normalize_or_zero(), albedo)
    }

    /// The surface's points ([`SurfacePoint`]) in world units: `per_texel^2` a texel each
    /// triangle covers in UV space.
    fn surface_points(&self, triangles: &[WorldTriangle], per_texel: u32) -> Vec<SurfacePoint> {
        let (tw, th) = (
            self.normals.width() as usize,
            self.normals.height() as usize,
        );
        let data = self.normals.data();
        let s = per_texel.max(1) as usize;
        triangles
            .par_iter()
            .flat_map_iter(|tri| {
                // UVs in texels (v down the image); the triangle's areas in texels and world.
                let uv = tri.uv.map(|p| [p[0] * tw as f64, p[1] * th as f64]);
                let uv_area = edge(uv[0], uv[1], uv[2]);
                let pos = tri.pos;
                let world_area = 0.5 * (pos[1] - pos[0]).cross(pos[2] - pos[0]).length();
                let mut out = Vec::new();
                if uv_area.abs() < 1e-12 || world_area <= 0.0 {
                    return out;
                }
                let point_area = world_area / (uv_area.abs() * 0.5) / (s * s) as f64;
                let lo = [0, 1].map(|k| uv.iter().map(|p| p[k]).fold(f64::INFINITY, f64::min));
                let hi = [0, 1].map(|k| uv.iter().map(|p| p[k]).fold(f64::NEG_INFINITY, f64::max));
                let sub = |c: f64, k: usize| c + (k as f64 + 0.5) / s as f64;
                for ty in (lo[1].floor() as i64)..=(hi[1].floor() as i64) {
                    for tx in (lo[0].floor() as i64)..=(hi[0].floor() as i64) {
                        let texel = ty.rem_euclid(th as i64) as usize * tw
                            + tx.rem_euclid(tw as i64) as usize;
                        for j in 0..s {
                            for i in 0..s {
                                let q = [sub(tx as f64, i), sub(ty as f64, j)];
                                let Some(b) = barycentric(uv, q, uv_area) else {
                                    continue;
                                };
                                let (p, frame) = tri.at(b);
                                out.push(SurfacePoint {
                                    pos: p,
                                    light: self.shade(
                                        p,
                                        frame,
                                        data[texel].as_dvec3(),
                                        self.albedo[texel],
                                    ),
                                    area: point_area,
                                });
                            }
                        }
                    }
                }
                out
            })
            .collect()
    }
}

/// One triangle of the mesh in world space, with what the passes interpolate across it.
struct WorldTriangle {
    pos: [DVec3; 3],
    nrm: [DVec3; 3],
    tan: [DVec3; 3],
    sign: [f64; 3],
    /// UVs (v down the image).
    uv: [[f64; 2]; 3],
}

impl WorldTriangle {
    /// The point at barycentrics `b` and its tangent frame (t, b, n) as `geometry.wgsl`
    /// builds it: the interpolated normal, the tangent made orthogonal to it, the bitangent
    /// by the handedness.
    fn at(&self, b: [f64; 3]) -> (DVec3, [DVec3; 3]) {
        let lerp = |v: [DVec3; 3]| v[0] * b[0] + v[1] * b[1] + v[2] * b[2];
        let n = lerp(self.nrm).normalize_or_zero();
        let t = lerp(self.tan);
        let t = (t - n * n.dot(t)).normalize_or_zero();
        let w = self.sign[0] * b[0] + self.sign[1] * b[1] + self.sign[2] * b[2];
        let bt = -n.cross(t) * if w >= 0.0 { 1.0 } else { -1.0 };
        (lerp(self.pos), [t, bt, n])
    }
}

/// Twice the signed area of triangle `a b c`.
fn edge(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// The barycentrics of `q` in triangle `t` (twice signed area `area`), where it lies inside:
/// on an edge it belongs to one of the two triangles that share it (the top-left rule), so no
/// point is counted twice or dropped.
fn barycentric(t: [[f64; 2]; 3], q: [f64; 2], area: f64) -> Option<[f64; 3]> {
    let s = area.signum();
    let w = [
        edge(t[1], t[2], q) * s,
        edge(t[2], t[0], q) * s,
        edge(t[0], t[1], q) * s,
    ];
    let owns = |k: usize| {
        // Edge k runs from vertex k+1 to k+2; a point on it belongs here when the edge is a
        // top or left one (in the triangle's own orientation).
        let (a, b) = (t[(k + 1) % 3], t[(k + 2) % 3]);
        let (dx, dy) = ((b[0] - a[0]) * s, (b[1] - a[1]) * s);
        (dy == 0.0 && dx < 0.0) || dy > 0.0
    };
    for (k, &wk) in w.iter().enumerate() {
        if wk < 0.0 || (wk == 0.0 && !owns(k)) {
            return None;
        }
    }
    let sum = w[0] + w[1] + w[2];
    Some(w.map(|x| x / sum))
}

/// The profile's Gaussians over straight-line distance (millimetres), the points gathered per
/// Gaussian into cubes a third of its standard deviation wide.
struct Scatter {
    gaussians: Vec<Clustered>,
    /// The weights of the profile's Gaussians of variance 0: the light the point itself
    /// takes in.
    delta: [f64; 3],
}

struct Clustered {
    weights: [f64; 3],
    variance: f64,
    reach: f64,
    /// Cubes `reach` wide, each holding its clusters: centroid and light times area.
    bins: HashMap<[i64; 3], Vec<(DVec3, [f64; 3])>>,
}

impl Scatter {
    fn new(profile: &Profile, points: &[SurfacePoint]) -> Self {
        let gaussians = profile
            .gaussians
            .iter()
            .filter(|g| g.variance > 0.0 && g.weights.iter().any(|&w| w != 0.0))
            .map(|g| {
                let sigma = g.variance.sqrt();
                let cell = sigma / 3.0;
                let reach = 4.0 * sigma;
                let key = |p: DVec3, size: f64| (p / size).floor().as_i64vec3().to_array();
                let mut cells: HashMap<[i64; 3], (DVec3, [f64; 3], f64)> = HashMap::new();
                for p in points {
                    let e = cells
                        .entry(key(p.pos, cell))
                        .or_insert((DVec3::ZERO, [0.0; 3], 0.0));
                    e.0 += p.pos * p.area;
                    for k in 0..3 {
                        e.1[k] += p.light[k] * p.area;
                    }
                    e.2 += p.area;
                }
                let mut bins: HashMap<[i64; 3], Vec<(DVec3, [f64; 3])>> = HashMap::new();
                for (sum, light, area) in cells.into_values() {
                    let c = sum / area;
                    bins.entry(key(c, reach)).or_default().push((c, light));
                }
                Clustered {
                    weights: g.weights,
                    variance: g.variance,
                    reach,
                    bins,
                }
            })
            .collect();
        let mut delta = [0.0; 3];
        for g in profile.gaussians.iter().filter(|g| g.variance <= 0.0) {
            for (d, w) in delta.iter_mut().zip(g.weights) {
                *d += w;
            }
        }
        Self { gaussians, delta }
    }

    /// The scattered light at `p` (millimetres).
    fn at(&self, p: DVec3) -> [f64; 3] {
        let mut out = [0.0; 3];
        for g in &self.gaussians {
            let b = (p / g.reach).floor().as_i64vec3();
            let mut sum = [0.0; 3];
            let r2 = g.reach * g.reach;
            for dz in -1..=1 {
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        let k = [b.x + dx, b.y + dy, b.z + dz];
                        let Some(list) = g.bins.get(&k) else { continue };
                        for (c, light) in list {
                            let d2 = (*c - p).length_squared();
                            if d2 < r2 {
                                let wgt = (-0.5 * d2 / g.variance).exp();
                                for k in 0..3 {
                                    sum[k] += wgt * light[k];
                                }
                            }
                        }
                    }
                }
            }
            let norm = 1.0 / (std::f64::consts::TAU * g.variance);
            for k in 0..3 {
                out[k] += g.weights[k] * norm * sum[k];
            }
        }
        out
    }
}

/// What each of `n x n` samples a pixel of a `size` frame sees of `mesh` in `scene` (the
/// nearest triangle and the perspective-correct barycentrics of the point), row-major on the
/// `w n x h n` sample grid (sample `i, j` of pixel `x, y` at `x + (i + 0.5) / n,
/// y + (j + 0.5) / n`).
fn visible_points(
    scene: &Scene,
    mesh: &Mesh,
    size: (u32, u32),
    n: u32,
) -> Vec<Option<(u32, [f64; 3])>> {
    let n = n.max(1) as usize;
    let (gw, gh) = (size.0 as usize * n, size.1 as usize * n);
    let model_view: DMat4 = scene.view.as_dmat4() * scene.model.as_dmat4();
    let tan = (scene.fov_y as f64 / 2.0).tan();
    let aspect = size.0 as f64 / size.1 as f64;
    let view: Vec<DVec3> = mesh
        .vertices
        .iter()
        .map(|v| model_view.transform_point3(DVec3::from(v.position.map(f64::from))))
        .collect();
    // Sample-grid coordinates of a view-space point.
    let screen = |p: DVec3| {
        let (x, y) = (p.x / -p.z / (tan * aspect), p.y / -p.z / tan);
        [(x + 1.0) * 0.5 * gw as f64, (1.0 - y) * 0.5 * gh as f64]
    };
    let mut depth = vec![f64::INFINITY; gw * gh];
    let mut hit: Vec<Option<(u32, [f64; 3])>> = vec![None; gw * gh];
    for (t, tri) in mesh.indices.chunks_exact(3).enumerate() {
        let i = [0, 1, 2].map(|k| tri[k] as usize);
        let vp = i.map(|k| view[k]);
        if vp.iter().any(|p| p.z > -scene.near as f64) {
            continue;
        }
        let sp = vp.map(screen);
        let area = edge(sp[0], sp[1], sp[2]);
        if area.abs() < 1e-12 {
            continue;
        }
        let lo = [0, 1].map(|k| sp.iter().map(|p| p[k]).fold(f64::INFINITY, f64::min));
        let hi = [0, 1].map(|k| sp.iter().map(|p| p[k]).fold(f64::NEG_INFINITY, f64::max));
        let x0 = (lo[0] - 0.5).ceil().max(0.0) as usize;
        let y0 = (lo[1] - 0.5).ceil().max(0.0) as usize;
        let x1 = ((hi[0] - 0.5).floor() as i64).min(gw as i64 - 1);
        let y1 = ((hi[1] - 0.5).floor() as i64).min(gh as i64 - 1);
        if x1 < x0 as i64 || y1 < y0 as i64 {
            continue;
        }
        let inv_w = vp.map(|p| 1.0 / -p.z);
        for y in y0..=y1 as usize {
            for x in x0..=x1 as usize {
                let Some(l) = barycentric(sp, [x as f64 + 0.5, y as f64 + 0.5], area) else {
                    continue;
                };
                // Perspective-correct: barycentrics over depth, renormalised.
                let q = [l[0] * inv_w[0], l[1] * inv_w[1], l[2] * inv_w[2]];
                let sum = q[0] + q[1] + q[2];
                let d = 1.0 / sum;
                let s = y * gw + x;
                if d < depth[s] {
                    depth[s] = d;
                    hit[s] = Some((t as u32, q.map(|v| v / sum)));
                }
            }
        }
    }
    hit
}
