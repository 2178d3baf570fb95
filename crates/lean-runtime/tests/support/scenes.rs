//! Small scenes the runtime's GPU tests render: a constant LEAN chain, a unit quad, a flat
//! colour, and a scene of them in front of the camera.
#![allow(dead_code)] // each test binary uses its own part

use glam::{Mat4, Vec2, Vec3};
use lean_core::mip::EdgeMode;
use lean_core::storage::{PackedChain, PackedLevel, StorageFormat};
use lean_runtime::gpu::Gpu;
use lean_runtime::material::Material;
use lean_runtime::mesh::Mesh;
use lean_runtime::scene::{Scene, upload_mesh};

/// A constant LEAN texture (rgba32f, 4x4 with its chain) of mean slope `b`, covariance `cov`.
pub fn constant_lean(b: [f32; 2], cov: [f32; 3]) -> PackedChain {
    let n = Vec3::new(b[0], b[1], 1.0).normalize();
    let m = [
        cov[0] + b[0] * b[0],
        cov[1] + b[1] * b[1],
        cov[2] + b[0] * b[1],
    ];
    let t1 = [n.x, n.y, n.z, m[2]];
    let t2 = [b[0], b[1], m[0], m[1]];
    let bytes = |t: [f32; 4], count: usize| -> Vec<u8> {
        (0..count)
            .flat_map(|_| t.iter().flat_map(|v| v.to_le_bytes()))
            .collect()
    };
    let levels = [4u32, 2, 1]
        .iter()
        .map(|&s| PackedLevel {
            width: s,
            height: s,
            lean1: bytes(t1, (s * s) as usize),
            lean2: bytes(t2, (s * s) as usize),
        })
        .collect();
    PackedChain {
        format: StorageFormat::Rgba32F,
        scale: 1.0,
        levels,
        max_cov_error: 0.0,
        max_power: 1e6,
        psd_fixes: 0,
    }
}

/// A unit quad in the xy plane facing +z, uv along x and y.
pub fn quad() -> Mesh {
    let p = vec![
        Vec3::new(-1.0, -1.0, 0.0),
        Vec3::new(1.0, -1.0, 0.0),
        Vec3::new(1.0, 1.0, 0.0),
        Vec3::new(-1.0, 1.0, 0.0),
    ];
    let uv = vec![
        Vec2::new(0.0, 1.0),
        Vec2::new(1.0, 1.0),
        Vec2::new(1.0, 0.0),
        Vec2::new(0.0, 0.0),
    ];
    Mesh::from_parts(p, Some(vec![Vec3::Z; 4]), Some(uv), vec![0, 1, 2, 0, 2, 3]).unwrap()
}

pub fn flat_color(c: [u8; 4]) -> image::RgbaImage {
    image::RgbaImage::from_pixel(4, 4, image::Rgba(c))
}

pub fn scene(
    gpu: &Gpu,
    mesh: Mesh,
    lean: &PackedChain,
    color: &image::RgbaImage,
    model: Mat4,
) -> Scene {
    Scene {
        mesh: upload_mesh(gpu, &mesh),
        material: Material::from_packed(gpu, lean, 0.0, EdgeMode::Clamp, color),
        model,
        view: Mat4::IDENTITY,
        fov_y: 50f32.to_radians(),
        near: 0.1,
        far: 20.0,
        light_pos: Vec3::new(0.5, 0.8, 1.0),
        light_color: Vec3::splat(4.0),
        ambient: Vec3::splat(0.2),
        focus_depth: 3.0,
    }
}
