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

/// Mesa's lavapipe before 23.1 compiles a shader again at every bind of a pipeline whose
/// uniforms it inlines, and never frees the copies (docs/SHADERS.md, "Memory over frames";
/// `cargo run --release -p lean-runtime --example driver_memory stored` reproduces it with
/// no leansss code). This test measures the runtime, not that driver: given
/// `LEANSSS_LAVAPIPE_ICD` (an ICD file of a newer lavapipe: `.ci/run` unpacks Mesa 25's), it
/// runs on that driver; on an older lavapipe it skips loudly, and fails under CI.
fn leaking_lavapipe(driver_info: &str) -> bool {
    let Some(version) = driver_info.strip_prefix("Mesa ") else {
        return false;
    };
    let mut parts = version.split(|c: char| !c.is_ascii_digit());
    let major: u32 = parts.next().and_then(|p| p.parse().ok()).unwrap_or(0);
    let minor: u32 = parts.next().and_then(|p| p.parse().ok()).unwrap_or(0);
    (major, minor) < (23, 1)
}

#[cfg(target_os = "linux")]
#[test]
fn rendering_frames_does_not_grow_memory() {
    // SAFETY: the first statements of this binary's one test: no other thread reads the
    // environment, and the Vulkan loader reads it when the instance is made, below.
    unsafe {
        lean_runtime::gpu::quiet_headless_device_probe();
        if let Some(icd) = std::env::var_os("LEANSSS_LAVAPIPE_ICD") {
            std::env::set_var("VK_ICD_FILENAMES", icd);
        }
    }
    let Some(gpu) = gpu() else { return };
    let driver = gpu.adapter.get_info().driver_info;
    if leaking_lavapipe(&driver) {
        support::skip(&format!(
            "{driver}: this lavapipe leaks a shader copy at every bind (set LEANSSS_LAVAPIPE_ICD to a newer one's ICD file, as .ci/run does)"
        ));
        return;
    }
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
