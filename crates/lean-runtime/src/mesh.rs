//! Meshes: UVs with v pointing down the image (wgpu's convention; OBJ's v is flipped on
//! load). OBJ via tobj, normals when missing (area-weighted), a generated parameterisation
//! when UVs are missing, and tangents by mikktspace (bevy_mikktspace).
//!
//! Generated UVs: a spherical projection about the bounding-box centre, `u = atan2(z, x) /
//! 2 pi + 0.5`, `v = acos(y / |p|) / pi`, each scaled by `UV_TILES` so a tiling texture keeps
//! its texel size on a unit-radius object. It has a seam and pole distortion, which a tiling
//! marble and normal map hide well enough for the thesis scene (the shared teapot has no UVs).

use std::path::Path;

use bytemuck::{Pod, Zeroable};
use glam::{Vec2, Vec3};

use crate::{Error, Result};

/// How many times a tiling texture repeats around a generated parameterisation.
pub const UV_TILES: f32 = 2.0;

/// One vertex as the projection and control passes read it.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, PartialEq)]
pub struct Vertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
    pub tangent: [f32; 4],
    pub uv: [f32; 2],
}

/// An indexed triangle mesh.
#[derive(Debug, Clone)]
pub struct Mesh {
    pub vertices: Vec<Vertex>,
    pub indices: Vec<u32>,
    /// True when the UVs were generated.
    pub generated_uvs: bool,
}

impl Mesh {
    /// Load the first model of an OBJ file.
    pub fn load_obj(path: &Path) -> Result<Self> {
        let (models, _) = tobj::load_obj(
            path,
            &tobj::LoadOptions {
                triangulate: true,
                single_index: true,
                ..Default::default()
            },
        )
        .map_err(|e| Error::Asset(format!("{}: cannot load OBJ: {e}", path.display())))?;
        let m = models
            .into_iter()
            .next()
            .ok_or_else(|| Error::Asset(format!("{}: no model in OBJ", path.display())))?
            .mesh;
        let positions: Vec<Vec3> = m
            .positions
            .chunks_exact(3)
            .map(|p| Vec3::new(p[0], p[1], p[2]))
            .collect();
        let normals = (!m.normals.is_empty()).then(|| {
            m.normals
                .chunks_exact(3)
                .map(|n| Vec3::new(n[0], n[1], n[2]))
                .collect()
        });
        // OBJ UVs have v pointing up; wgpu samples with v pointing down the image.
        let uvs = (!m.texcoords.is_empty()).then(|| {
            m.texcoords
                .chunks_exact(2)
                .map(|t| Vec2::new(t[0], 1.0 - t[1]))
                .collect()
        });
        Self::from_parts(positions, normals, uvs, m.indices)
            .map_err(|e| Error::Asset(format!("{}: {e}", path.display())))
    }

    /// A flat square, side 2 (x and y in -1..1, z = 0), facing +z, UVs 0..1 with u along +x
    /// and v down the image (along -y): the patch the surface scattering reference is
    /// defined on (`leansss::subsurface`). `cells` x `cells` quads.
    pub fn square(cells: u32) -> Self {
        let n = cells.max(1);
        let mut positions = Vec::new();
        let mut uvs = Vec::new();
        for j in 0..=n {
            for i in 0..=n {
                let (u, v) = (i as f32 / n as f32, j as f32 / n as f32);
                positions.push(Vec3::new(2.0 * u - 1.0, 1.0 - 2.0 * v, 0.0));
                uvs.push(Vec2::new(u, v));
            }
        }
        let mut indices = Vec::new();
        for j in 0..n {
            for i in 0..n {
                let a = j * (n + 1) + i;
                let (b, c, d) = (a + 1, a + n + 1, a + n + 2);
                // Counter-clockwise seen from +z (y up): a (top left), c (below), b (right).
                indices.extend_from_slice(&[a, c, b, b, c, d]);
            }
        }
        let normals = vec![Vec3::Z; positions.len()];
        Self::from_parts(positions, Some(normals), Some(uvs), indices)
            .expect("a square is a valid mesh")
    }

    /// A unit sphere of `rings` rings from pole to pole and `2 rings` segments around, with
    /// its own parameterisation (u around from -x towards -z, v from the north pole down, one
    /// column of vertices doubled at the seam): the curved object the surface scattering
    /// reference is judged on (`leansss::subsurface::curved`).
    pub fn sphere(rings: u32) -> Self {
        let rings = rings.max(2);
        let segments = 2 * rings;
        let mut positions = Vec::new();
        let mut uvs = Vec::new();
        for j in 0..=rings {
            let theta = std::f32::consts::PI * j as f32 / rings as f32;
            for i in 0..=segments {
                let phi = std::f32::consts::TAU * i as f32 / segments as f32;
                positions.push(Vec3::new(
                    -theta.sin() * phi.cos(),
                    theta.cos(),
                    -theta.sin() * phi.sin(),
                ));
                uvs.push(Vec2::new(
                    i as f32 / segments as f32,
                    j as f32 / rings as f32,
                ));
            }
        }
        let mut indices = Vec::new();
        let row = segments + 1;
        for j in 0..rings {
            for i in 0..segments {
                let a = j * row + i;
                let (b, c, d) = (a + 1, a + row, a + row + 1);
                // Counter-clockwise seen from outside; no triangles of zero area at the poles.
                if j > 0 {
                    indices.extend_from_slice(&[a, b, c]);
                }
                if j + 1 < rings {
                    indices.extend_from_slice(&[b, d, c]);
                }
            }
        }
        let normals = positions.iter().map(|p| p.normalize()).collect();
        Self::from_parts(positions, Some(normals), Some(uvs), indices)
            .expect("a sphere is a valid mesh")
    }

    /// Build from positions and indices; missing normals and UVs are generated, tangents
    /// always come from mikktspace.
    pub fn from_parts(
        positions: Vec<Vec3>,
        normals: Option<Vec<Vec3>>,
        uvs: Option<Vec<Vec2>>,
        indices: Vec<u32>,
    ) -> std::result::Result<Self, String> {
        if positions.is_empty() || indices.len() < 3 || !indices.len().is_multiple_of(3) {
            return Err("mesh has no triangles".into());
        }
        if indices.iter().any(|&i| i as usize >= positions.len()) {
            return Err("index out of range".into());
        }
        let normals = normals.unwrap_or_else(|| area_weighted_normals(&positions, &indices));
        let generated_uvs = uvs.is_none();
        let uvs = uvs.unwrap_or_else(|| spherical_uvs(&positions));
        let mut vertices: Vec<Vertex> = (0..positions.len())
            .map(|i| Vertex {
                position: positions[i].into(),
                normal: normals[i].normalize_or(Vec3::Y).into(),
                tangent: [1.0, 0.0, 0.0, 1.0],
                uv: uvs[i].into(),
            })
            .collect();
        let mut geo = MikkGeometry {
            vertices: &mut vertices,
            indices: &indices,
        };
        // Degenerate UVs (e.g. at generated poles) leave the default tangent in place.
        let _ = bevy_mikktspace::generate_tangents(&mut geo);
        for v in &mut vertices {
            let t = Vec3::from_slice(&v.tangent[..3]);
            if !t.is_finite() || t.length_squared() < 1e-12 {
                let n = Vec3::from(v.normal);
                let fallback = n.any_orthonormal_vector();
                v.tangent = [fallback.x, fallback.y, fallback.z, 1.0];
            }
        }
        Ok(Self {
            vertices,
            indices,
            generated_uvs,
        })
    }

    /// Centre and radius of the bounding sphere (of the bounding box).
    pub fn bounds(&self) -> (Vec3, f32) {
        let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
        for v in &self.vertices {
            lo = lo.min(v.position.into());
            hi = hi.max(v.position.into());
        }
        ((lo + hi) * 0.5, (hi - lo).length() * 0.5)
    }
}

fn area_weighted_normals(p: &[Vec3], idx: &[u32]) -> Vec<Vec3> {
    let mut n = vec![Vec3::ZERO; p.len()];
    for t in idx.chunks_exact(3) {
        let (a, b, c) = (p[t[0] as usize], p[t[1] as usize], p[t[2] as usize]);
        let face = (b - a).cross(c - a); // length = 2 x area: area weighting for free
        for &i in t {
            n[i as usize] += face;
        }
    }
    n.into_iter().map(|v| v.normalize_or(Vec3::Y)).collect()
}

fn spherical_uvs(p: &[Vec3]) -> Vec<Vec2> {
    let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
    for &v in p {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    let c = (lo + hi) * 0.5;
    p.iter()
        .map(|&v| {
            let d = (v - c).normalize_or(Vec3::Y);
            let u = d.z.atan2(d.x) / std::f32::consts::TAU + 0.5;
            let w = d.y.clamp(-1.0, 1.0).acos() / std::f32::consts::PI;
            Vec2::new(u, w) * UV_TILES
        })
        .collect()
}

struct MikkGeometry<'a> {
    vertices: &'a mut [Vertex],
    indices: &'a [u32],
}

impl bevy_mikktspace::Geometry for MikkGeometry<'_> {
    fn num_faces(&self) -> usize {
        self.indices.len() / 3
    }
    fn num_vertices_of_face(&self, _face: usize) -> usize {
        3
    }
    fn position(&self, face: usize, vert: usize) -> [f32; 3] {
        self.vertices[self.indices[face * 3 + vert] as usize].position
    }
    fn normal(&self, face: usize, vert: usize) -> [f32; 3] {
        self.vertices[self.indices[face * 3 + vert] as usize].normal
    }
    fn tex_coord(&self, face: usize, vert: usize) -> [f32; 2] {
        self.vertices[self.indices[face * 3 + vert] as usize].uv
    }
    fn set_tangent(&mut self, t: Option<bevy_mikktspace::TangentSpace>, face: usize, vert: usize) {
        if let Some(t) = t {
            let i = self.indices[face * 3 + vert] as usize;
            let tan = t.tangent();
            self.vertices[i].tangent = [
                tan[0],
                tan[1],
                tan[2],
                if t.is_orientation_preserving() {
                    1.0
                } else {
                    -1.0
                },
            ];
        }
    }
}
