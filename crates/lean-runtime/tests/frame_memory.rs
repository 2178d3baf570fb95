//! A game loop renders for hours: the runtime's memory must not grow with frames. One test
//! in its own binary, so the resident set measured is this renderer's alone.

use glam::{Mat4, Vec2, Vec3};
use lean_core::mip::EdgeMode;
use lean_core::storage::{PackedChain, PackedLevel, StorageFormat};
use lean_runtime::material::Material;
use lean_runtime::mesh::Mesh;
use lean_runtime::renderer::{Mode, Renderer, Settings};
use lean_runtime::scene::{Scene, upload_mesh};

#[path = "support/gpu.rs"]
mod support;
use support::gpu;

/// Resident set size in KiB (Linux: `VmRSS` of `/proc/self/status`).
fn rss_kib() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .expect("VmRSS")
}

fn flat_lean() -> PackedChain {
    let texel = |t: [f32; 4], n: u32| -> Vec<u8> {
        (0..n * n)
            .flat_map(|_| t.iter().flat_map(|v| v.to_le_bytes()))
            .collect()
    };
    PackedChain {
        format: StorageFormat::Rgba32F,
        scale: 1.0,
        levels: [4u32, 2, 1]
            .iter()
            .map(|&s| PackedLevel {
                width: s,
                height: s,
                lean1: texel([0.0, 0.0, 1.0, 0.0], s),
                lean2: texel([0.0, 0.0, 0.01, 0.01], s),
            })
            .collect(),
        max_cov_error: 0.0,
        max_power: 1e6,
        psd_fixes: 0,
    }
}

// Fails today on lavapipe (C: about 107 MiB, LBB several times that over 200 frames at
// 128x96, all of it allocated inside libvulkan_lvp.so: docs/SHADERS.md, "Memory over
// frames"); run it with --ignored while the cause is found.
#[cfg(target_os = "linux")]
#[test]
#[ignore = "the runtime's memory still grows with frames on lavapipe (issue 27, open)"]
fn rendering_frames_does_not_grow_memory() {
    let Some(gpu) = gpu() else { return };
    let quad = Mesh::from_parts(
        vec![
            Vec3::new(-1.0, -1.0, 0.0),
            Vec3::new(1.0, -1.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(-1.0, 1.0, 0.0),
        ],
        Some(vec![Vec3::Z; 4]),
        Some(vec![
            Vec2::new(0.0, 1.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(0.0, 0.0),
        ]),
        vec![0, 1, 2, 0, 2, 3],
    )
    .unwrap();
    let color = image::RgbaImage::from_pixel(4, 4, image::Rgba([200, 150, 120, 255]));
    let scene = Scene {
        mesh: upload_mesh(&gpu, &quad),
        material: Material::from_packed(&gpu, &flat_lean(), 0.0, EdgeMode::Clamp, &color),
        model: Mat4::from_translation(Vec3::new(0.0, 0.0, -2.5)),
        view: Mat4::IDENTITY,
        fov_y: 50f32.to_radians(),
        near: 0.1,
        far: 20.0,
        light_pos: Vec3::new(0.5, 0.8, 1.0),
        light_color: Vec3::splat(4.0),
        ambient: Vec3::splat(0.2),
        focus_depth: 3.0,
    };
    let mut renderer = Renderer::new(&gpu, 128, 96, Settings::default());
    for mode in [Mode::C, Mode::Lbb] {
        // Warm up: pipelines, targets, allocator pools reach their working size.
        for _ in 0..30 {
            renderer.render(&gpu, &scene, mode).unwrap();
        }
        let before = rss_kib();
        for _ in 0..200 {
            renderer.render(&gpu, &scene, mode).unwrap();
        }
        let grown = rss_kib() as i64 - before as i64;
        eprintln!("{mode:?}: resident set grew {grown} KiB over 200 frames");
        assert!(
            grown < 16 << 10,
            "{mode:?}: resident set grew {grown} KiB over 200 frames"
        );
    }
}
