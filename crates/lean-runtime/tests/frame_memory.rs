//! A game loop renders for hours: the runtime's memory must not grow with frames. One test
//! in its own binary, so the resident set measured is this renderer's alone.

use glam::{Mat4, Vec3};
use lean_runtime::renderer::{Mode, Renderer, Settings};

#[path = "support/gpu.rs"]
mod support;
use support::gpu;
#[path = "support/scenes.rs"]
mod scenes;
use scenes::{constant_lean, flat_color, quad, scene};

/// Resident set size in KiB (Linux: `VmRSS` of `/proc/self/status`).
fn rss_kib() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .expect("VmRSS")
}

// Fails today on lavapipe (C: about 107 MiB, LBB several times that over 200 frames at
// 128x96, all of it allocated inside libvulkan_lvp.so: docs/SHADERS.md, "Memory over
// frames"); run it with --ignored while the cause is found.
#[cfg(target_os = "linux")]
#[test]
#[ignore = "the runtime's memory still grows with frames on lavapipe (issue 27, open)"]
fn rendering_frames_does_not_grow_memory() {
    let Some(gpu) = gpu() else { return };
    let scene = scene(
        &gpu,
        quad(),
        &constant_lean([0.0, 0.0], [0.01, 0.01, 0.0]),
        &flat_color([200, 150, 120, 255]),
        Mat4::from_translation(Vec3::new(0.0, 0.0, -2.5)),
    );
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
