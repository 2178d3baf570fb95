//! The control's blur (Jimenez), against the CPU reference.

use lean_core::profile::Profile;
use lean_runtime::renderer::{Mode, Renderer, Settings};

use crate::common::*;
use crate::scenes::constant_lean;
use crate::support::gpu;

#[test]
fn control_blur_matches_the_cpu_reference() {
    let Some(gpu) = gpu() else { return };
    use lean_core::screen::{self, Image};
    let s = checker_scene(&gpu, 0.5, 1.2, &constant_lean([0.0, 0.0], [0.0, 0.0, 0.0]));
    let (w, h) = (64u32, 48u32);
    let mut sharp = sharp_renderer(&gpu, w, h);
    sharp.render(&gpu, &s, Mode::C).unwrap();
    let [color, depth, _] = sharp.control_buffers(&gpu).unwrap();
    let sigma_mm = 0.08f64;
    let settings = Settings {
        sss_strength: 31.5,
        profile: Profile::single(sigma_mm * sigma_mm),
        ..Settings::default()
    };
    let (_, steps) = lean_runtime::renderer::cascade(&settings);
    let mut blurred = Renderer::new(&gpu, w, h, settings.clone());
    blurred.render(&gpu, &s, Mode::C).unwrap();
    let [_, _, acc] = blurred.control_buffers(&gpu).unwrap();
    // The renderer's Jimenez width: sigma at the focus depth / 0.349 (the kernel's spread).
    let width = steps[0].sigma_px * s.focus_depth / 0.349;
    let d: Vec<f32> = depth.iter().map(|p| p[0]).collect();
    let img = Image {
        width: w as usize,
        height: h as usize,
        data: color.clone(),
    };
    let hpass = screen::jimenez_pass(&img, &d, (1.0, 0.0), width, settings.correction);
    let vpass = screen::jimenez_pass(&hpass, &d, (0.0, 1.0), width, settings.correction);
    let mut checked = 0;
    for i in 0..d.len() {
        if d[i] > 0.0 && color[i][3] > 0.0 {
            for c in 0..3 {
                let (g, e) = (acc[i][c], vpass.data[i][c]);
                // Hardware bilinear weights are quantised (8 bits on most GPUs) and targets are
                // RGBA16F: allow ~1.5%.
                assert!(
                    (g - e).abs() < 0.015 * e.abs().max(0.05),
                    "pixel {i} c{c}: GPU {g} vs CPU {e}"
                );
            }
            checked += 1;
        }
    }
    assert!(checked > 300);
}
