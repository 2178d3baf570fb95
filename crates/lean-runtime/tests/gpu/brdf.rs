//! The BRDF pass: LEAN specular from a G-buffer, against the CPU lobe.

use glam::{DVec2, Mat4, Vec3};
use lean_core::eval;
use lean_runtime::renderer::Mode;

use crate::common::*;
use crate::scenes::{constant_lean, flat_color, quad, scene};
use crate::support::gpu;

#[test]
fn brdf_output_matches_the_cpu_lobe_evaluated_on_the_gbuffer() {
    let Some(gpu) = gpu() else { return };
    let model = Mat4::from_translation(Vec3::new(0.0, 0.0, -2.5)) * Mat4::from_rotation_x(-0.4);
    let s = scene(
        &gpu,
        quad(),
        &constant_lean([0.05, 0.1], [0.01, 0.02, -0.003]),
        &flat_color([128, 128, 128, 255]),
        model,
    );
    let mut r = sharp_renderer(&gpu, 64, 48);
    let frame = r.render(&gpu, &s, Mode::Lbb).unwrap();
    let [surface, lean, diffuse] = r.gbuffer(&gpu).unwrap();
    let light = s.light_pos.as_dvec3();
    let mut checked = 0;
    for (i, px) in frame.image.pixels().enumerate() {
        if surface[i][3] < 0.5 {
            continue;
        }
        // The G-buffer stores depth only: the BRDF pass rebuilds the point from the pixel's
        // ray, which must be where that ray meets the quad's plane.
        let p = plane_point(&s, (64, 48), (i % 64, i / 64));
        let lobe = eval::Lobe::from_moments(
            DVec2::new(lean[i][0] as f64, lean[i][1] as f64),
            [lean[i][2] as f64, lean[i][3] as f64, diffuse[i][3] as f64],
            0.0,
        );
        let v = (-p).normalize();
        let l = (light - p).normalize();
        let h = (l + v).normalize();
        let spec =
            lobe.density(DVec2::new(h.x, h.y) / h.z) * eval::schlick(eval::THESIS_F0, v.dot(h));
        for c in 0..3 {
            let want = (diffuse[i][c] as f64 + spec).clamp(0.0, 1.0);
            let got = srgb_to_linear(px[c]);
            // 8-bit sRGB output: one step is at most ~1% of the value.
            assert!(
                (got - want).abs() < 0.01 * want.max(0.05) + 0.003,
                "pixel {i} c{c}: GPU {got} vs CPU {want}"
            );
        }
        checked += 1;
    }
    assert!(checked > 300);
}
