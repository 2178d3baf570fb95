//! The sum-of-Gaussians cascade: the separable blur against brute force, LBB against the CPU reference.

use glam::{Mat4, Vec3};
use lean_core::profile::Profile;
use lean_runtime::renderer::{BlurSpace, Settings};

use crate::common::*;
use crate::scenes::{constant_lean, quad, scene};
use crate::support::gpu;

#[test]
fn separable_blur_matches_a_brute_force_2d_gaussian_on_a_flat_plane() {
    let Some(gpu) = gpu() else { return };
    // A checker colour map on a plane facing the camera; one Gaussian of sigma 2 px, 13 taps
    // (1 px apart), against a brute-force 2D convolution of the unblurred diffuse with the
    // discrete Gaussian over the same support.
    // The plane lies at the focus depth, where both of the blurs' spaces give the profile's
    // width in pixels.
    let checker = checker();
    let model =
        Mat4::from_translation(Vec3::new(0.0, 0.0, -2.0)) * Mat4::from_scale(Vec3::splat(4.0));
    let mut s = scene(
        &gpu,
        quad(),
        &constant_lean([0.0, 0.0], [0.0, 0.0, 0.0]),
        &checker,
        model,
    );
    s.focus_depth = 2.0;
    let size = (40usize, 36usize);
    let (pos, sharp) = blurred_diffuse(
        &gpu,
        &s,
        (size.0 as u32, size.1 as u32),
        Settings {
            profile: Profile::identity(),
            ..Settings::default()
        },
    );
    for space in [BlurSpace::Screen, BlurSpace::Surface] {
        let sigma_mm = 0.05f64; // x sss_strength 40 = 2 px
        let single = Profile::single(sigma_mm * sigma_mm);
        let (_, blurred) = blurred_diffuse(
            &gpu,
            &s,
            (size.0 as u32, size.1 as u32),
            Settings {
                profile: single,
                sss_strength: 40.0,
                taps: 13,
                sensitivity: 0.0,
                blur_space: space,
                ..Settings::default()
            },
        );
        let sigma = 2.0f64;
        let mut worst = 0.0f64;
        for y in 8..size.1 - 8 {
            for x in 8..size.0 - 8 {
                let i = y * size.0 + x;
                assert!(pos[i][3] > 0.5);
                let (mut acc, mut wsum) = (0.0f64, 0.0f64);
                for dy in -6i64..=6 {
                    for dx in -6i64..=6 {
                        let w = (-((dx * dx + dy * dy) as f64) / (2.0 * sigma * sigma)).exp();
                        let j = ((y as i64 + dy) as usize) * size.0 + (x as i64 + dx) as usize;
                        acc += w * sharp[j][0] as f64;
                        wsum += w;
                    }
                }
                let want = acc / wsum;
                worst = worst.max((blurred[i][0] as f64 - want).abs() / want.max(0.01));
            }
        }
        assert!(
            worst < 0.01,
            "{space:?}: separable vs brute force: worst relative error {worst}"
        );
    }
}

#[test]
fn lbb_cascade_matches_the_cpu_reference_pixel_by_pixel() {
    let Some(gpu) = gpu() else { return };
    use lean_core::screen::{self, Image};
    // A tilted, checker-coloured plane: depth varies across it, so the depth weights matter,
    // and so does the kernel's scale on the surface.
    let s = checker_scene(&gpu, 0.7, 1.4, &constant_lean([0.0, 0.0], [0.0, 0.0, 0.0]));
    let size = (48u32, 40u32);
    let sharp_settings = Settings {
        profile: Profile::identity(),
        ..Settings::default()
    };
    let (surface, sharp) = blurred_diffuse(&gpu, &s, size, sharp_settings);
    let surf = surfaces(&surface);
    let img = Image {
        width: size.0 as usize,
        height: size.1 as usize,
        data: sharp
            .iter()
            .map(|p| [p[0], p[1], p[2]])
            .collect::<Vec<[f32; 3]>>(),
    };
    let mut results = Vec::new();
    for space in [BlurSpace::Screen, BlurSpace::Surface] {
        let settings = Settings {
            sss_strength: 8.0,
            blur_space: space,
            ..Settings::default()
        };
        let (identity, steps) = lean_runtime::renderer::cascade(&settings);
        assert!(!steps.is_empty());
        let (_, gpu_blurred) = blurred_diffuse(&gpu, &s, size, settings.clone());
        let steps: Vec<(f32, [f32; 3])> = steps
            .iter()
            .map(|st| (st.sigma_px, [st.weights[0], st.weights[1], st.weights[2]]))
            .collect();
        let cpu = screen::cascade(
            &img,
            &surf,
            [identity[0], identity[1], identity[2]],
            &steps,
            (settings.taps / 2, settings.sensitivity),
            kernel_space(space, &s, size),
        );
        let mut worst = 0.0f32;
        for i in 0..surf.len() {
            if surf[i].scatters {
                for (g, c) in gpu_blurred[i].iter().zip(cpu.data[i]) {
                    worst = worst.max((g - c).abs() / c.abs().max(0.02));
                }
            }
        }
        // RGBA16F targets between passes: a few half-float ulps per pass.
        assert!(
            worst < 0.01,
            "{space:?}: GPU vs CPU cascade: worst relative difference {worst}"
        );
        results.push(cpu);
    }
    // The plane is turned 0.7 rad about y: on the surface the horizontal kernel is shorter,
    // so the two spaces must give different frames.
    let differ = results[0]
        .data
        .iter()
        .zip(&results[1].data)
        .filter(|(a, b)| (a[0] - b[0]).abs() > 1e-3)
        .count();
    assert!(
        differ > 100,
        "only {differ} pixels differ between the spaces"
    );
}
