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
    use lean_runtime::renderer::BlurSpace;
    let s = checker_scene(&gpu, 0.5, 1.2, &constant_lean([0.0, 0.0], [0.0, 0.0, 0.0]));
    let (w, h) = (64u32, 48u32);
    let mut sharp = sharp_renderer(&gpu, w, h);
    sharp.render(&gpu, &s, Mode::C).unwrap();
    let [color, depth, _] = sharp.control_buffers(&gpu).unwrap();
    let surf = control_surfaces(&depth);
    let img = Image {
        width: w as usize,
        height: h as usize,
        data: color.clone(),
    };
    for space in [BlurSpace::Screen, BlurSpace::Surface] {
        let sigma_mm = 0.08f64;
        let settings = Settings {
            sss_strength: 31.5,
            profile: Profile::single(sigma_mm * sigma_mm),
            blur_space: space,
            ..Settings::default()
        };
        let (_, steps) = lean_runtime::renderer::cascade(&settings);
        let mut blurred = Renderer::new(&gpu, w, h, settings.clone());
        blurred.render(&gpu, &s, Mode::C).unwrap();
        let [_, _, acc] = blurred.control_buffers(&gpu).unwrap();
        // The renderer's Jimenez width: sigma at the focus depth / 0.349 (the kernel's spread).
        let width = (
            steps[0].sigma_px * s.focus_depth / 0.349,
            settings.correction,
        );
        let kernel = kernel_space(space, &s, (w, h));
        let hpass = screen::jimenez_pass(&img, &surf, (1.0, 0.0), width, kernel);
        let vpass = screen::jimenez_pass(&hpass, &surf, (0.0, 1.0), width, kernel);
        let mut checked = 0;
        for i in 0..surf.len() {
            if surf[i].scatters && color[i][3] > 0.0 {
                for c in 0..3 {
                    let (g, e) = (acc[i][c], vpass.data[i][c]);
                    // Hardware bilinear weights are quantised (8 bits on most GPUs) and
                    // targets are RGBA16F: allow ~1.5%.
                    assert!(
                        (g - e).abs() < 0.015 * e.abs().max(0.05),
                        "{space:?} pixel {i} c{c}: GPU {g} vs CPU {e}"
                    );
                }
                checked += 1;
            }
        }
        assert!(checked > 300);
    }
}
