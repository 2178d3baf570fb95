//! The projection pass: moments into the view plane, against the CPU reference.

use glam::{DMat3, DVec2, DVec3, Mat4, Vec3};
use lean_core::profile::Profile;
use lean_runtime::renderer::{Mode, Renderer, Settings};

use crate::common::*;
use crate::scenes::{constant_lean, flat_color, quad, scene};
use crate::support::gpu;

#[test]
fn projection_moves_moments_into_the_view_plane_like_the_cpu_reference() {
    let Some(gpu) = gpu() else { return };
    let (b, cov) = ([0.15f32, -0.1], [0.02f32, 0.01, 0.004]);
    let angle = 0.6f32;
    let model = Mat4::from_translation(Vec3::new(0.0, 0.0, -3.0)) * Mat4::from_rotation_y(angle);
    let s = scene(
        &gpu,
        quad(),
        &constant_lean(b, cov),
        &flat_color([200, 200, 200, 255]),
        model,
    );
    let settings = Settings {
        profile: Profile::identity(),
        ..Settings::default()
    };
    let base = 1.0 / (settings.specular_power as f64 + 2.0);
    let mut r = Renderer::new(&gpu, 64, 48, settings);
    r.render(&gpu, &s, Mode::Lbb).unwrap();
    let gbuffer = r.gbuffer(&gpu).unwrap();
    // The quad's tangent frame in view space: rotation about y.
    let rot = DMat3::from_rotation_y(angle as f64);
    let frame = DMat3::from_cols(rot * DVec3::X, rot * DVec3::Y, rot * DVec3::Z);
    let want = view_plane_moments(
        &frame,
        DVec2::new(b[0] as f64, b[1] as f64),
        [cov[0] as f64, cov[1] as f64, cov[2] as f64],
        base,
    );
    assert_gbuffer_is(&gbuffer, want, 2e-3, "constant lean");
}

#[test]
fn the_surface_targets_hold_depth_and_its_screen_gradient() {
    // A quad tilted about both axes: its depth along the pixel rays, and that depth's change
    // from one pixel centre to the next, follow from the plane alone. The LEAN G-buffer's
    // surface target and the control's depth target must both hold them (the blurs lay their
    // kernels on the surface with them, and the BRDF pass rebuilds the point from the depth).
    let Some(gpu) = gpu() else { return };
    let model = Mat4::from_translation(Vec3::new(0.1, -0.1, -3.0))
        * Mat4::from_rotation_y(0.7)
        * Mat4::from_rotation_x(-0.9);
    let s = scene(
        &gpu,
        quad(),
        &constant_lean([0.0, 0.0], [0.0, 0.0, 0.0]),
        &flat_color([200, 200, 200, 255]),
        model,
    );
    let size = (64u32, 48u32);
    let mut r = sharp_renderer(&gpu, size.0, size.1);
    r.render(&gpu, &s, Mode::Lbb).unwrap();
    let [surface, _, _] = r.gbuffer(&gpu).unwrap();
    r.render(&gpu, &s, Mode::C).unwrap();
    let [_, depth, _] = r.control_buffers(&gpu).unwrap();
    let analytic_depth = |x: f64, y: f64| plane_depth(&s, size, (x, y));
    let mut checked = 0;
    for (i, (g, c)) in surface.iter().zip(&depth).enumerate() {
        let (x, y) = ((i % 64) as f64 + 0.5, (i / 64) as f64 + 0.5);
        if g[3] < 0.5 {
            assert_eq!(c[0], 0.0, "pixel {i}: C drew where LEAN did not");
            continue;
        }
        let d = analytic_depth(x, y);
        // dpdxFine is the difference across the pixel's 2x2 quad (WGSL: from the even pixel
        // to the odd one), and the plane's depth is not linear in screen space: compare with
        // that difference of the analytic depth.
        let quad_step = |i: usize| {
            if i.is_multiple_of(2) {
                (0.0, 1.0)
            } else {
                (-1.0, 0.0)
            }
        };
        let (ax, ay) = (quad_step(i % 64), quad_step(i / 64));
        let want = [
            analytic_depth(x + ax.1, y) - analytic_depth(x + ax.0, y),
            analytic_depth(x, y + ay.1) - analytic_depth(x, y + ay.0),
        ];
        for (name, t) in [("LEAN surface", g), ("C depth", c)] {
            assert!(
                (t[0] as f64 - d).abs() < 1e-4 * d,
                "{name} pixel {i}: depth {} vs {d}",
                t[0]
            );
            for k in 0..2 {
                assert!(
                    (t[1 + k] as f64 - want[k]).abs() < 2e-3 * want[k].abs() + 2e-6,
                    "{name} pixel {i}: gradient {k} {} vs {}",
                    t[1 + k],
                    want[k]
                );
            }
        }
        checked += 1;
    }
    assert!(checked > 500, "{checked} pixels checked");
}
