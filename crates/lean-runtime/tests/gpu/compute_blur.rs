//! The bilateral blur's compute variant, against the CPU reference.

use lean_runtime::renderer::Mode;

use crate::common::*;
use crate::scenes::constant_lean;
use crate::support::gpu;

#[test]
fn compute_blur_matches_the_cpu_reference() {
    let Some(gpu) = gpu() else { return };
    use lean_core::screen::{self, Image, Surface};
    let s = checker_scene(
        &gpu,
        0.6,
        1.3,
        &constant_lean([0.1, 0.0], [0.01, 0.02, 0.0]),
    );
    let (w, h) = (70u32, 50u32);
    let mut r = sharp_renderer(&gpu, w, h);
    r.render(&gpu, &s, Mode::Lbb).unwrap();
    let [pos, lean, diffuse] = r.gbuffer(&gpu).unwrap();
    let surf: Vec<Surface> = pos
        .iter()
        .map(|p| Surface {
            depth: -p[2],
            scatters: p[3] > 1.5,
        })
        .collect();
    let taps = screen::BlurTaps::new(3.0, 3);
    for dir in [[1.0f32, 0.0], [0.0, 1.0]] {
        let params = lean_shaders::uniforms::BlurParams {
            weights: [0.0; 4],
            direction: dir,
            sigma_px: taps.weight_sigma_px,
            step_px: taps.step_px,
            sensitivity: 10.0,
            half_taps: taps.half_taps,
            accumulate: 0,
            _pad: 0,
        };
        let (gl, gd, _) =
            lean_runtime::compute_blur::blur_pass(&gpu, w, h, [&lean, &diffuse, &pos], params);
        let step = (dir[0] as i64, dir[1] as i64);
        for (gpu_out, src) in [(&gl, &lean), (&gd, &diffuse)] {
            let img = Image {
                width: w as usize,
                height: h as usize,
                data: src.clone(),
            };
            let cpu = screen::bilateral_pass(&img, &surf, step, taps, 10.0);
            for i in 0..pos.len() {
                for c in 0..4 {
                    let (g, e) = (gpu_out[i][c], cpu.data[i][c]);
                    assert!(
                        (g - e).abs() < 2e-3 * e.abs().max(0.05),
                        "dir {dir:?} pixel {i} c{c}: GPU {g} vs CPU {e}"
                    );
                }
            }
        }
    }
}
