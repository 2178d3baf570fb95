//! The bilateral blur's compute variant, against the CPU reference.

use lean_runtime::renderer::Mode;

use crate::common::*;
use crate::scenes::constant_lean;
use crate::support::gpu;

#[test]
fn compute_blur_matches_the_cpu_reference() {
    let Some(gpu) = gpu() else { return };
    use lean_core::screen::{self, Bilateral, Image, KernelSpace};
    use lean_runtime::renderer::BlurSpace;
    let s = checker_scene(
        &gpu,
        0.6,
        1.3,
        &constant_lean([0.1, 0.0], [0.01, 0.02, 0.0]),
    );
    let (w, h) = (70u32, 50u32);
    let mut r = sharp_renderer(&gpu, w, h);
    r.render(&gpu, &s, Mode::Lbb).unwrap();
    let [surface, lean, diffuse] = r.gbuffer(&gpu).unwrap();
    let surf = surfaces(&surface);
    let blur = Bilateral {
        sigma_px: 3.0,
        half_taps: 3,
        sensitivity: 10.0,
    };
    let taps = screen::BlurTaps::new(blur.sigma_px, blur.half_taps);
    for space in [BlurSpace::Screen, BlurSpace::Surface] {
        let kernel = kernel_space(space, &s, (w, h));
        let (rays, focus, kind) = match kernel {
            KernelSpace::Screen => ([0.0; 4], 0.0, lean_shaders::uniforms::KERNEL_SCREEN),
            KernelSpace::Surface(m) => (m.rays, m.focus, lean_shaders::uniforms::KERNEL_SURFACE),
        };
        for dir in [[1.0f32, 0.0], [0.0, 1.0]] {
            let params = lean_shaders::uniforms::BlurParams {
                weights: [0.0; 4],
                rays,
                direction: dir,
                sigma_px: taps.weight_sigma_px,
                step_px: taps.step_px,
                sensitivity: blur.sensitivity,
                half_taps: taps.half_taps,
                accumulate: 0,
                kernel: kind,
                blur_sigma_px: blur.sigma_px,
                focus,
                _pad: [0; 2],
            };
            let (gl, gd, _) = lean_runtime::compute_blur::blur_pass(
                &gpu,
                w,
                h,
                [&lean, &diffuse, &surface],
                params,
            );
            let step = (dir[0] as i64, dir[1] as i64);
            for (gpu_out, src) in [(&gl, &lean), (&gd, &diffuse)] {
                let img = Image {
                    width: w as usize,
                    height: h as usize,
                    data: src.clone(),
                };
                let cpu = screen::bilateral_pass(&img, &surf, step, blur, kernel);
                for i in 0..surf.len() {
                    for c in 0..4 {
                        let (g, e) = (gpu_out[i][c], cpu.data[i][c]);
                        assert!(
                            (g - e).abs() < 2e-3 * e.abs().max(0.05),
                            "{space:?} dir {dir:?} pixel {i} c{c}: GPU {g} vs CPU {e}"
                        );
                    }
                }
            }
        }
    }
}
