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
