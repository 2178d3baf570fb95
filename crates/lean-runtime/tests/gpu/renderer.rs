//! The renderer as a whole: repeatable frames, odd sizes, settings, targets per mode.

use glam::{Mat4, Vec3};
use lean_runtime::renderer::{Mode, Renderer, Settings};

use crate::common::*;
use crate::scenes::{constant_lean, flat_color, quad, scene};
use crate::support::gpu;

#[test]
fn renders_repeat_exactly_and_odd_sizes_work() {
    let Some(gpu) = gpu() else { return };
    let s = scene(
        &gpu,
        quad(),
        &constant_lean([0.1, 0.0], [0.01, 0.01, 0.0]),
        &flat_color([150, 100, 80, 255]),
        Mat4::from_translation(Vec3::new(0.0, 0.0, -3.0)),
    );
    for size in [(1u32, 1u32), (37, 5), (5, 37), (63, 47)] {
        let mut r = Renderer::new(&gpu, size.0, size.1, Settings::default());
        for mode in Mode::ALL {
            let a = r.render(&gpu, &s, mode).unwrap();
            let b = r.render(&gpu, &s, mode).unwrap();
            assert_eq!((a.image.width(), a.image.height()), size);
            assert!(a.image == b.image, "{mode:?} at {size:?} not repeatable");
            if gpu.timestamps {
                assert!(!a.passes.is_empty() && a.passes.iter().all(|p| p.1 >= 0.0));
            }
        }
    }
}

/// The renderer fits the diffusion cascade once per settings, not once per frame: changing
/// `settings` between frames must still give exactly a fresh renderer's image.
#[test]
fn changed_settings_take_effect_on_the_next_frame() {
    let Some(gpu) = gpu() else { return };
    let s = checker_scene(
        &gpu,
        0.3,
        1.0,
        &constant_lean([0.0, 0.0], [0.01, 0.01, 0.0]),
    );
    let wider = |settings: &Settings| Settings {
        sss_strength: settings.sss_strength * 3.0,
        max_blurs: 2,
        ..settings.clone()
    };
    for mode in Mode::ALL {
        let mut r = Renderer::new(&gpu, 48, 40, Settings::default());
        let before = r.render(&gpu, &s, mode).unwrap().image;
        r.settings = wider(&r.settings);
        let after = r.render(&gpu, &s, mode).unwrap().image;
        let mut fresh = Renderer::new(&gpu, 48, 40, wider(&Settings::default()));
        let want = fresh.render(&gpu, &s, mode).unwrap().image;
        assert!(
            after == want,
            "{mode:?}: the changed settings were not used"
        );
        assert!(
            before != after,
            "{mode:?}: the settings change shows in the image"
        );
    }
}

#[test]
fn only_the_targets_a_mode_needs_are_allocated() {
    let Some(gpu) = gpu() else { return };
    let s = scene(
        &gpu,
        quad(),
        &constant_lean([0.0, 0.0], [0.0, 0.0, 0.0]),
        &flat_color([100, 100, 100, 255]),
        Mat4::from_translation(Vec3::new(0.0, 0.0, -3.0)),
    );
    let mut r = Renderer::new(&gpu, 32, 32, Settings::default());
    assert_eq!(r.target_bytes(), 0);
    let c = r.render(&gpu, &s, Mode::C).unwrap();
    let c_only = r.target_bytes();
    let lbb = r.render(&gpu, &s, Mode::Lbb).unwrap();
    assert!(c_only > 0 && r.target_bytes() > c_only);
    // Outside the object (and outside the blurs' screen rectangle) every mode shows the
    // background colour.
    let bg = Settings::default().background;
    for img in [&c.image, &lbb.image] {
        let px = img.get_pixel(0, 0);
        for k in 0..3 {
            assert!(
                (srgb_to_linear(px[k]) - bg[k]).abs() < 0.003,
                "{px:?} vs {bg:?}"
            );
        }
    }
}
