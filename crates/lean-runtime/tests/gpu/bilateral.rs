//! The thesis's bilateral blur: constant images stay constant, depth steps stop it.

use glam::{Mat4, Vec2, Vec3};
use lean_core::profile::Profile;
use lean_runtime::mesh::Mesh;
use lean_runtime::renderer::{BlurSpace, Settings};

use crate::common::*;
use crate::scenes::{constant_lean, flat_color, quad, scene};
use crate::support::gpu;

#[test]
fn bilateral_blur_keeps_a_constant_image_constant() {
    let Some(gpu) = gpu() else { return };
    // Facing the camera, a far light: the lit diffuse is almost constant; the blur must not
    // move it (weights renormalised, no energy lost at the quad's edges).
    let model =
        Mat4::from_translation(Vec3::new(0.0, 0.0, -2.0)) * Mat4::from_scale(Vec3::splat(3.0));
    let mut s = scene(
        &gpu,
        quad(),
        &constant_lean([0.0, 0.0], [0.0, 0.0, 0.0]),
        &flat_color([180, 120, 90, 255]),
        model,
    );
    s.light_pos = Vec3::new(0.0, 0.0, 1000.0);
    s.light_color = Vec3::splat(1.0e6);
    let (pos, sharp) = blurred_diffuse(
        &gpu,
        &s,
        (48, 40),
        Settings {
            profile: Profile::identity(),
            ..Settings::default()
        },
    );
    let (_, blurred) = blurred_diffuse(
        &gpu,
        &s,
        (48, 40),
        Settings {
            sss_strength: 60.0,
            ..Settings::default()
        },
    );
    for i in 0..pos.len() {
        if pos[i][3] > 0.5 {
            for c in 0..3 {
                assert!(
                    (blurred[i][c] - sharp[i][c]).abs() < 2e-3 * sharp[i][c].max(0.1),
                    "pixel {i}: {} vs {}",
                    blurred[i][c],
                    sharp[i][c]
                );
            }
        }
    }
}

#[test]
fn bilateral_blur_does_not_bleed_across_a_depth_step_unless_insensitive() {
    let Some(gpu) = gpu() else { return };
    // Two quads side by side at depths 2 and 3; the light falloff makes their lit colours
    // differ, so bleeding shows as a colour change at the step.
    let near = [
        Vec3::new(-2.0, -1.0, -2.0),
        Vec3::new(0.0, -1.0, -2.0),
        Vec3::new(0.0, 1.0, -2.0),
        Vec3::new(-2.0, 1.0, -2.0),
    ];
    let far = [
        Vec3::new(0.0, -1.5, -3.0),
        Vec3::new(3.0, -1.5, -3.0),
        Vec3::new(3.0, 1.5, -3.0),
        Vec3::new(0.0, 1.5, -3.0),
    ];
    let p: Vec<Vec3> = near.iter().chain(far.iter()).copied().collect();
    let uv: Vec<Vec2> = (0..8)
        .map(|i| {
            [
                Vec2::new(0.0, 1.0),
                Vec2::new(1.0, 1.0),
                Vec2::new(1.0, 0.0),
                Vec2::new(0.0, 0.0),
            ][i % 4]
        })
        .collect();
    let mesh = Mesh::from_parts(
        p,
        Some(vec![Vec3::Z; 8]),
        Some(uv),
        vec![0, 1, 2, 0, 2, 3, 4, 5, 6, 4, 6, 7],
    )
    .unwrap();
    let mut s = scene(
        &gpu,
        mesh,
        &constant_lean([0.0, 0.0], [0.0, 0.0, 0.0]),
        &flat_color([200, 200, 200, 255]),
        Mat4::IDENTITY,
    );
    s.light_pos = Vec3::new(-1.0, 0.0, 0.0);
    // The near quad at the focus depth: its blur is as wide in both of the blurs' spaces.
    s.focus_depth = 2.0;
    let size = (64, 32);
    let (pos, sharp) = blurred_diffuse(
        &gpu,
        &s,
        size,
        Settings {
            profile: Profile::identity(),
            ..Settings::default()
        },
    );
    let single = Profile::single(0.01);
    for space in [BlurSpace::Screen, BlurSpace::Surface] {
        let blur = |sensitivity: f32| {
            blurred_diffuse(
                &gpu,
                &s,
                size,
                Settings {
                    profile: single.clone(),
                    sss_strength: 40.0,
                    sensitivity,
                    blur_space: space,
                    ..Settings::default()
                },
            )
            .1
        };
        let (sensitive, insensitive) = (blur(10.0), blur(0.0));
        let w = size.0 as usize;
        let mut edge = Vec::new();
        for y in 4..size.1 as usize - 4 {
            for x in 1..w - 1 {
                let (i, j) = (y * w + x, y * w + x + 1);
                if pos[i][3] > 0.5 && pos[j][3] > 0.5 && (pos[i][0] - pos[j][0]).abs() > 0.5 {
                    edge.push(i);
                }
            }
        }
        assert!(!edge.is_empty(), "found the depth step");
        let err = |img: &[[f32; 4]]| {
            edge.iter()
                .map(|&i| (img[i][0] - sharp[i][0]).abs() / sharp[i][0].max(1e-3))
                .fold(0.0f32, f32::max)
        };
        // The edge pixels keep their colour under the sensitive blur, and visibly change without
        // the depth weight (so the test can fail).
        assert!(
            err(&sensitive) < 0.06,
            "{space:?}: bleeding with sensitivity 10: {}",
            err(&sensitive)
        );
        assert!(
            err(&insensitive) > 2.0 * err(&sensitive).max(0.01),
            "{space:?}: insensitive blur should bleed: {}",
            err(&insensitive)
        );
    }
}
