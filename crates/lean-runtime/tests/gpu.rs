//! GPU passes against CPU references, on whatever adapter is present (lavapipe in CI).
//! Without an adapter these tests print a loud SKIPPED line, and fail when
//! LEANSSS_REQUIRE_GPU=1 (CI sets it).

// Pixel loops index several parallel buffers (positions, G-buffer, references).
#![allow(clippy::needless_range_loop)]

use glam::{DMat3, DVec2, DVec3, Mat4, Vec2, Vec3};
use lean_core::eval;
use lean_core::mip::EdgeMode;
use lean_core::profile::Profile;
use lean_core::storage::{PackedChain, StorageFormat};
use lean_runtime::gpu::Gpu;
use lean_runtime::material::Material;
use lean_runtime::mesh::Mesh;
use lean_runtime::renderer::{Mode, Renderer, Settings};
use lean_runtime::scene::Scene;

#[path = "support/gpu.rs"]
mod support;
use support::gpu;
#[path = "support/scenes.rs"]
mod scenes;
use scenes::{constant_lean, flat_color, quad, scene};

/// The 8x8 two-colour checker the blur tests render.
fn checker() -> image::RgbaImage {
    image::RgbaImage::from_fn(8, 8, |x, y| {
        if (x + y) % 2 == 0 {
            image::Rgba([230, 200, 180, 255])
        } else {
            image::Rgba([40, 60, 90, 255])
        }
    })
}

/// The model matrix of an object 2.5 in front of the camera, turned `angle` radians about
/// y and scaled by `scale`.
fn turned(angle: f32, scale: f32) -> Mat4 {
    Mat4::from_translation(Vec3::new(0.0, 0.0, -2.5))
        * Mat4::from_rotation_y(angle)
        * Mat4::from_scale(Vec3::splat(scale))
}

/// The checker on a quad turned by `angle` and scaled by `scale` (see [`turned`]).
fn checker_scene(gpu: &Gpu, angle: f32, scale: f32, lean: &PackedChain) -> Scene {
    scene(gpu, quad(), lean, &checker(), turned(angle, scale))
}

/// A renderer whose diffusion profile is the identity: no blur.
fn sharp_renderer(gpu: &Gpu, width: u32, height: u32) -> Renderer {
    Renderer::new(
        gpu,
        width,
        height,
        Settings {
            profile: Profile::identity(),
            ..Settings::default()
        },
    )
}

fn srgb_to_linear(c: u8) -> f64 {
    let c = c as f64 / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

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

/// The view-plane `(mu.x, mu.y, M.xx, M.yy, M.xy)` of a tangent-space lobe (mean slope `b`,
/// covariance `cov`, base variance `base`) on a surface of tangent frame `frame`.
fn view_plane_moments(frame: &DMat3, b: DVec2, cov: [f64; 3], base: f64) -> [f64; 5] {
    let (mu, sv) = eval::to_view_plane(frame, b, cov, base);
    [
        mu.x,
        mu.y,
        sv[0] + mu.x * mu.x,
        sv[1] + mu.y * mu.y,
        sv[2] + mu.x * mu.y,
    ]
}

/// Every covered pixel of a G-buffer holds the view-plane moments `want` (relative `tol`),
/// and the quad covers enough of them to mean something.
fn assert_gbuffer_is(gbuffer: &[Vec<[f32; 4]>; 3], want: [f64; 5], tol: f64, what: &str) {
    let [pos, lean, diffuse] = gbuffer;
    let mut covered = 0;
    for i in 0..pos.len() {
        if pos[i][3] < 0.5 {
            continue;
        }
        covered += 1;
        let got = [
            lean[i][0],
            lean[i][1],
            lean[i][2],
            lean[i][3],
            diffuse[i][3],
        ];
        for k in 0..5 {
            assert!(
                (got[k] as f64 - want[k]).abs() < tol * (1.0 + want[k].abs()),
                "{what} pixel {i} channel {k}: GPU {} vs CPU {}",
                got[k],
                want[k]
            );
        }
    }
    assert!(covered > 300, "{what}: quad covers {covered} pixels");
}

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
    let [pos, lean, diffuse] = r.gbuffer(&gpu).unwrap();
    let light = s.light_pos.as_dvec3();
    let mut checked = 0;
    for (i, px) in frame.image.pixels().enumerate() {
        if pos[i][3] < 0.5 {
            continue;
        }
        let p = DVec3::new(pos[i][0] as f64, pos[i][1] as f64, pos[i][2] as f64);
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

/// Render with `settings` and return the G-buffer positions and the diffuse accumulator.
fn blurred_diffuse(
    gpu: &Gpu,
    s: &Scene,
    size: (u32, u32),
    settings: Settings,
) -> (Vec<[f32; 4]>, Vec<[f32; 4]>) {
    let mut r = Renderer::new(gpu, size.0, size.1, settings);
    r.render(gpu, s, Mode::Lbb).unwrap();
    let [pos, _, diffuse] = r.gbuffer(gpu).unwrap();
    (pos, diffuse)
}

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
    let blur = |sensitivity: f32| {
        blurred_diffuse(
            &gpu,
            &s,
            size,
            Settings {
                profile: single.clone(),
                sss_strength: 40.0,
                sensitivity,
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
            if pos[i][3] > 0.5 && pos[j][3] > 0.5 && (pos[i][2] - pos[j][2]).abs() > 0.5 {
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
        "bleeding with sensitivity 10: {}",
        err(&sensitive)
    );
    assert!(
        err(&insensitive) > 2.0 * err(&sensitive).max(0.01),
        "insensitive blur should bleed: {}",
        err(&insensitive)
    );
}

#[test]
fn separable_blur_matches_a_brute_force_2d_gaussian_on_a_flat_plane() {
    let Some(gpu) = gpu() else { return };
    // A checker colour map on a plane facing the camera; one Gaussian of sigma 2 px, 13 taps
    // (1 px apart), against a brute-force 2D convolution of the unblurred diffuse with the
    // discrete Gaussian over the same support.
    let checker = checker();
    let model =
        Mat4::from_translation(Vec3::new(0.0, 0.0, -2.0)) * Mat4::from_scale(Vec3::splat(4.0));
    let s = scene(
        &gpu,
        quad(),
        &constant_lean([0.0, 0.0], [0.0, 0.0, 0.0]),
        &checker,
        model,
    );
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
        "separable vs brute force: worst relative error {worst}"
    );
}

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

#[test]
fn a_missing_or_mismatched_sidecar_is_a_clear_error_with_its_code() {
    let Some(gpu) = gpu() else { return };
    let dir = tempfile::tempdir().unwrap();
    let normal = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/assets/water_normals.png"
    );
    let color = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/assets/Marble006_1K-JPG_Color.jpg"
    );
    let out = leanbake::bake::Outputs::pair(dir.path().join("a.dds"), dir.path().join("b.dds"));
    leanbake::bake::bake_file(normal.as_ref(), &out, &Default::default())
        .map_err(|f| f.error)
        .unwrap();
    assert!(Material::load(&gpu, out.first(), color.as_ref()).is_ok());
    // Mismatch: the sidecar claims another size.
    // Resealed, as a tool that rewrites sidecars would: the loader's own size check is what
    // is tested, not the seal.
    let side = out.sidecar();
    let mut fields: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&side).unwrap()).unwrap();
    fields["width"] = 256.into();
    fields.as_object_mut().unwrap().remove("seal");
    fields["seal"] = lean_format::sidecar::seal(&fields).into();
    std::fs::write(&side, serde_json::to_vec_pretty(&fields).unwrap()).unwrap();
    // The bake's own codes come through (docs/VALIDATION.md: a texture that does not match
    // its sidecar is `torn`, no readable sidecar is `bad-sidecar`), with the file named.
    let e = Material::load(&gpu, out.first(), color.as_ref())
        .err()
        .expect("mismatch is an error");
    assert_eq!(e.code(), "torn", "{e}");
    let message = e.to_string();
    assert!(
        message.contains("a.dds") && message.contains("does not match"),
        "{message}"
    );
    std::fs::remove_file(&side).unwrap();
    let e = Material::load(&gpu, out.first(), color.as_ref())
        .err()
        .expect("missing is an error");
    assert_eq!(e.code(), "bad-sidecar", "{e}");
    assert!(e.to_string().contains("a.dds.json"), "{e}");
}

#[test]
fn lbb_cascade_matches_the_cpu_reference_pixel_by_pixel() {
    let Some(gpu) = gpu() else { return };
    use lean_core::screen::{self, Image, Surface};
    // A tilted, checker-coloured plane: depth varies across it, so the depth weights matter.
    let s = checker_scene(&gpu, 0.7, 1.4, &constant_lean([0.0, 0.0], [0.0, 0.0, 0.0]));
    let size = (48u32, 40u32);
    let sharp_settings = Settings {
        profile: Profile::identity(),
        ..Settings::default()
    };
    let (pos, sharp) = blurred_diffuse(&gpu, &s, size, sharp_settings);
    let settings = Settings {
        sss_strength: 8.0,
        ..Settings::default()
    };
    let (identity, steps) = lean_runtime::renderer::cascade(&settings);
    assert!(!steps.is_empty());
    let (_, gpu_blurred) = blurred_diffuse(&gpu, &s, size, settings.clone());
    let img = Image {
        width: size.0 as usize,
        height: size.1 as usize,
        data: sharp
            .iter()
            .map(|p| [p[0], p[1], p[2]])
            .collect::<Vec<[f32; 3]>>(),
    };
    let surf: Vec<Surface> = pos
        .iter()
        .map(|p| Surface {
            depth: -p[2],
            scatters: p[3] > 1.5,
        })
        .collect();
    let steps: Vec<(f32, [f32; 3])> = steps
        .iter()
        .map(|st| (st.sigma_px, [st.weights[0], st.weights[1], st.weights[2]]))
        .collect();
    let cpu = screen::cascade(
        &img,
        &surf,
        [identity[0], identity[1], identity[2]],
        &steps,
        settings.taps / 2,
        settings.sensitivity,
    );
    let mut worst = 0.0f32;
    for i in 0..pos.len() {
        if surf[i].scatters {
            for (g, c) in gpu_blurred[i].iter().zip(cpu.data[i]) {
                worst = worst.max((g - c).abs() / c.abs().max(0.02));
            }
        }
    }
    // RGBA16F targets between passes: a few half-float ulps per pass.
    assert!(
        worst < 0.01,
        "GPU vs CPU cascade: worst relative difference {worst}"
    );
}

#[test]
fn gpu_lean_generation_agrees_with_the_baker() {
    let Some(gpu) = gpu() else { return };
    use lean_core::input::{RawImage, Samples, SourceInfo};
    use lean_core::mip::{LeanChain, Precision};
    use lean_core::normal::{DecodeOptions, decode_normals};
    // An odd-sized 8-bit map with steep and grazing texels (37x21: odd weights at every level).
    let img = image::RgbaImage::from_fn(37, 21, |x, y| {
        let a = (x as f32 * 0.7).sin() * 0.9;
        let b = (y as f32 * 0.45).cos() * 0.9;
        let n = Vec3::new(a, b, if (x + y) % 7 == 0 { 0.02 } else { 0.6 }).normalize();
        image::Rgba([0, 1, 2, 3].map(|c| {
            if c == 3 {
                255
            } else {
                ((n[c] * 0.5 + 0.5) * 255.0).round() as u8
            }
        }))
    });
    for y_down in [false, true] {
        let generated =
            lean_runtime::generate::generate(&gpu, &img, y_down, lean_core::normal::DEFAULT_Z_MIN);
        let raw = RawImage {
            width: 37,
            height: 21,
            channels: 4,
            channel_names: vec![],
            samples: Samples::U8(img.as_raw().clone()),
            info: SourceInfo {
                container: "png",
                bit_depth: 8,
                ..Default::default()
            },
        };
        let opts = DecodeOptions {
            y: if y_down {
                lean_core::normal::YConvention::YDown
            } else {
                lean_core::normal::YConvention::YUp
            },
            ..Default::default()
        };
        let (normals, _) = decode_normals(&raw, &opts).unwrap();
        let chain = LeanChain::from_normals(normals, EdgeMode::Wrap, Precision::F64);
        assert_eq!(generated.len(), chain.level_count());
        for (k, (w, h, l1, l2)) in generated.iter().enumerate() {
            assert_eq!((*w, *h), chain.level_dims(k));
            for y in 0..*h {
                for x in 0..*w {
                    let t = chain.texel_f64(k, x, y);
                    let i = (y * w + x) as usize;
                    let got = [
                        l1[i][0], l1[i][1], l1[i][2], l1[i][3], l2[i][0], l2[i][1], l2[i][2],
                        l2[i][3],
                    ];
                    for c in 0..8 {
                        let tol = 1e-4 * (1.0 + t[c].abs());
                        assert!(
                            (got[c] as f64 - t[c]).abs() < tol,
                            "y_down {y_down} level {k} ({x},{y}) c{c}: GPU {} vs CPU {}",
                            got[c],
                            t[c]
                        );
                    }
                }
            }
        }
    }
}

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

#[test]
fn difference_pass_is_the_scaled_absolute_difference() {
    let Some(gpu) = gpu() else { return };
    let (w, h) = (16u32, 8u32);
    let a = image::RgbaImage::from_fn(w, h, |x, y| {
        image::Rgba([(x * 15) as u8, (y * 30) as u8, 128, 255])
    });
    let b = image::RgbaImage::from_fn(w, h, |x, y| {
        image::Rgba([(y * 20) as u8, (x * 10) as u8, 100, 255])
    });
    let mut r = Renderer::new(&gpu, w, h, Settings::default());
    let d = r.difference(&gpu, &a, &b, 2.0);
    for (i, px) in d.pixels().enumerate() {
        let (pa, pb) = (a.as_raw(), b.as_raw());
        for c in 0..3 {
            // Inputs are sRGB textures: the difference is taken in linear space, then scaled.
            let la = srgb_to_linear(pa[4 * i + c]);
            let lb = srgb_to_linear(pb[4 * i + c]);
            let want = ((la - lb).abs() * 2.0).min(1.0);
            // One step of output rounding plus the hardware sRGB decode (not exact on all GPUs).
            assert!(
                (px[c] as f64 / 255.0 - want).abs() <= 2.0 / 255.0,
                "pixel {i} c{c}: {} vs {want}",
                px[c]
            );
        }
    }
}

/// Write a 4x4 16-bit PNG normal map of one normal everywhere (Y flipped for a DirectX map).
fn constant_map(path: &std::path::Path, n: Vec3, y_down: bool) {
    let y = if y_down { -n.y } else { n.y };
    let code = |v: f32| ((0.5 * v + 0.5) * 65535.0).round() as u16;
    image::ImageBuffer::<image::Rgb<u16>, _>::from_pixel(
        4,
        4,
        image::Rgb([code(n.x), code(y), code(n.z)]),
    )
    .save(path)
    .unwrap();
}

/// Bake `input` with `opts` into `dir`, one DDS file a texture (`<name>.<role>.dds`, the
/// baker's batch naming).
fn bake_dds(
    input: &std::path::Path,
    dir: &std::path::Path,
    name: &str,
    opts: &leanbake::bake::BakeOptions,
) -> leanbake::bake::Outputs {
    let out = leanbake::bake::Outputs::in_dir(
        dir,
        std::path::Path::new(name),
        lean_format::Container::Dds,
        opts.roles(),
    );
    leanbake::bake::bake_file(input, &out, opts)
        .map_err(|f| f.error)
        .unwrap();
    out
}

/// The view-plane G-buffer of `material` on the tilted quad of the projection test.
fn gbuffer_of(gpu: &Gpu, material: Material, settings: Settings) -> [Vec<[f32; 4]>; 3] {
    let model = Mat4::from_translation(Vec3::new(0.0, 0.0, -3.0)) * Mat4::from_rotation_y(0.6);
    let mut s = scene(
        gpu,
        quad(),
        &constant_lean([0.0, 0.0], [0.0; 3]),
        &flat_color([200, 200, 200, 255]),
        model,
    );
    s.material = material;
    let mut r = Renderer::new(gpu, 64, 48, settings);
    r.render(gpu, &s, Mode::Lbb).unwrap();
    r.gbuffer(gpu).unwrap()
}

#[test]
fn every_layout_rebuilds_the_moments_the_cpu_twins_give() {
    use lean_core::layout::Layout;
    use lean_core::storage::TextureFormat;
    use leanbake::bake::{BakeOptions, RoughnessBase};
    let Some(gpu) = gpu() else { return };
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let color = d.join("color.png");
    flat_color([200, 200, 200, 255]).save(&color).unwrap();
    // One tilted normal everywhere: every level's footprint is that normal, so each layout's
    // stored lobe is known in closed form (CLEAN: the baked base power's variance; the
    // roughness layout: r^4 / 2 of its base roughness).
    let normal = Vec3::new(0.3, -0.2, 1.0).normalize();
    let slope = DVec2::new(
        normal.x as f64 / normal.z as f64,
        normal.y as f64 / normal.z as f64,
    );
    let orm = d.join("orm.png");
    image::RgbImage::from_pixel(4, 4, image::Rgb([255, 153, 0]))
        .save(&orm)
        .unwrap();
    let r_orm: f64 = 153.0 / 255.0;
    let settings = Settings {
        profile: Profile::identity(),
        ..Settings::default()
    };
    let renderer_base = 1.0 / (settings.specular_power as f64 + 2.0);
    let plain = |f: StorageFormat| TextureFormat::Plain(f);
    // (name, layout, format, base, --base-power, y-down, expected per-axis variance and base
    // the renderer adds, slope tolerance)
    type Case = (
        &'static str,
        Layout,
        TextureFormat,
        Option<RoughnessBase>,
        Option<f64>,
        bool,
        (f64, f64),
        f64,
    );
    let cases: Vec<Case> = vec![
        (
            "lean",
            Layout::Lean,
            plain(StorageFormat::Rgba16F),
            None,
            None,
            false,
            (0.0, renderer_base),
            2e-3,
        ),
        (
            "clean",
            Layout::Clean,
            plain(StorageFormat::Rgba16F),
            None,
            Some(50.0),
            false,
            (1.0 / 50.0, 0.0),
            2e-3,
        ),
        // BC6H: the offsets come off on load (a constant map's blocks are constant, so
        // within a few half-float steps).
        (
            "clean_bc",
            Layout::Clean,
            TextureFormat::Bc,
            None,
            Some(50.0),
            false,
            (1.0 / 50.0, 0.0),
            5e-3,
        ),
        (
            "clean32",
            Layout::Clean,
            plain(StorageFormat::Rgba32F),
            None,
            None,
            false,
            (0.0, renderer_base),
            2e-3,
        ),
        (
            "rough16f",
            Layout::Roughness,
            plain(StorageFormat::Rgba16F),
            Some(RoughnessBase::Constant(0.5)),
            None,
            false,
            (0.5f64.powi(4) / 2.0, 0.0),
            4e-3,
        ),
        (
            "rough8dx",
            Layout::Roughness,
            plain(StorageFormat::Rgba8Unorm),
            Some(RoughnessBase::Constant(0.4)),
            None,
            true,
            (0.4f64.powi(4) / 2.0, 0.0),
            2e-2,
        ),
        (
            "rough_orm",
            Layout::Roughness,
            plain(StorageFormat::Rgba32F),
            Some(RoughnessBase::Orm(orm.clone())),
            None,
            false,
            (r_orm.powi(4) / 2.0, 0.0),
            2e-3,
        ),
        (
            "rough_bc",
            Layout::Roughness,
            TextureFormat::Bc,
            Some(RoughnessBase::Constant(0.6)),
            None,
            false,
            (0.6f64.powi(4) / 2.0, 0.0),
            2e-2,
        ),
    ];
    let rot = DMat3::from_rotation_y(0.6);
    let frame = DMat3::from_cols(rot * DVec3::X, rot * DVec3::Y, rot * DVec3::Z);
    for (name, layout, format, base, base_power, y_down, (variance, base_added), tol) in cases {
        let input = d.join(format!("{name}.png"));
        constant_map(&input, normal, y_down);
        let opts = BakeOptions {
            layout,
            format,
            roughness: base,
            base_power,
            decode: lean_core::normal::DecodeOptions {
                y: if y_down {
                    lean_core::normal::YConvention::YDown
                } else {
                    lean_core::normal::YConvention::YUp
                },
                ..Default::default()
            },
            ..BakeOptions::default()
        };
        let out = bake_dds(&input, d, name, &opts);
        let material = Material::load(&gpu, out.first(), &color).unwrap();
        assert_eq!(material.layout, layout, "{name}");
        let gbuffer = gbuffer_of(&gpu, material, settings.clone());
        let want = view_plane_moments(&frame, slope, [variance, variance, 0.0], base_added);
        assert_gbuffer_is(&gbuffer, want, tol, name);
    }
}

/// Block-compressed bakes sampled as they are (what an engine does: the adapter's own BC
/// decoder, BC5's Z and BC6H's offsets undone in the shader after filtering) against the
/// same files decoded on the CPU (lean-core's decoders, undone per texel): the G-buffer's
/// view-plane moments agree, on a map whose normals vary across every block, for BC5 + BC4,
/// BC5 + a BC7 ORM texture and the CLEAN texture in BC6H.
#[test]
fn block_compressed_bakes_sampled_as_they_are_match_their_cpu_decoding() {
    use lean_core::layout::Layout;
    use lean_core::storage::TextureFormat;
    use lean_runtime::material::BlockUpload;
    use leanbake::bake::{BakeOptions, RoughnessBase};
    let Some(gpu) = gpu() else { return };
    if !gpu.block_compression {
        support::skip(&format!("{} samples no BC textures", gpu.info.name));
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let color = d.join("color.png");
    flat_color([200, 200, 200, 255]).save(&color).unwrap();
    let input = d.join("waves.png");
    image::ImageBuffer::<image::Rgb<u16>, _>::from_fn(32, 32, |x, y| {
        let (u, v) = (x as f32 / 32.0, y as f32 / 32.0);
        let n = Vec3::new(
            0.4 * (std::f32::consts::TAU * 2.0 * u).sin(),
            0.3 * (std::f32::consts::TAU * 3.0 * v).cos(),
            1.0,
        )
        .normalize();
        image::Rgb(
            n.to_array()
                .map(|c| ((0.5 * c + 0.5) * 65535.0).round() as u16),
        )
    })
    .save(&input)
    .unwrap();
    let orm = d.join("orm.png");
    image::RgbImage::from_fn(32, 32, |x, _| image::Rgb([255, (80 + 4 * x) as u8, 0]))
        .save(&orm)
        .unwrap();
    let settings = Settings {
        profile: Profile::identity(),
        ..Settings::default()
    };
    let cases = [
        (
            "bc5_bc4",
            Layout::Roughness,
            Some(RoughnessBase::Constant(0.4)),
        ),
        ("bc5_bc7", Layout::Roughness, Some(RoughnessBase::Orm(orm))),
        ("bc6h", Layout::Clean, None),
    ];
    for (name, layout, base) in cases {
        let opts = BakeOptions {
            layout,
            format: TextureFormat::Bc,
            roughness: base,
            ..BakeOptions::default()
        };
        let out = bake_dds(&input, d, name, &opts);
        let native = Material::load_with(&gpu, out.first(), &color, BlockUpload::Native).unwrap();
        assert_ne!(
            native.blocks,
            Default::default(),
            "{name}: sampled as blocks"
        );
        let decoded = Material::load_with(&gpu, out.first(), &color, BlockUpload::Decoded).unwrap();
        let [pos, a, _] = gbuffer_of(&gpu, native, settings.clone());
        let [_, b, _] = gbuffer_of(&gpu, decoded, settings.clone());
        let (mut worst, mut sum, mut n) = (0.0f32, 0.0f32, 0);
        for i in (0..pos.len()).filter(|&i| pos[i][3] >= 0.5) {
            for c in 0..4 {
                let e = (a[i][c] - b[i][c]).abs() / (1.0 + b[i][c].abs());
                (worst, sum, n) = (worst.max(e), sum + e, n + 1);
            }
        }
        let mean = sum / n as f32;
        eprintln!("{name}: relative difference mean {mean:.2e}, largest {worst:.2e}");
        // BC6H decodes to the same half floats either way. BC4/BC5/BC7 decoders may differ by
        // a code of their 8-bit palette (lavapipe's is integer), and the shader rebuilds
        // BC5's Z after filtering where the CPU path rebuilt it per texel: measured 3.2e-2 at
        // the quad's grazing far edge, 2.5e-3 on average.
        let (mean_tol, worst_tol) = if name == "bc6h" {
            (1e-6, 1e-3)
        } else {
            (5e-3, 5e-2)
        };
        assert!(
            mean < mean_tol && worst < worst_tol,
            "{name}: {mean} {worst}"
        );
    }
}

#[test]
fn ggx_and_the_geometric_term_match_their_cpu_twins() {
    use lean_core::ggx::{self, TK_KAPPA, TK_SIGMA2};
    use lean_runtime::evaluate::{GgxInput, ggx_terms};
    let Some(gpu) = gpu() else { return };
    // Roughness from mirror-like to fully rough, n.h from grazing to 1, derivatives from
    // none to past the clamp; the knobs at their defaults and elsewhere.
    let mut inputs = Vec::new();
    for r in [0.03f32, 0.1, 0.3, 0.6, 1.0] {
        for n_dot_h in [0.0f32, 0.2, 0.7, 0.95, 0.999, 1.0] {
            for (d, sigma2, kappa) in [
                (0.0f32, TK_SIGMA2 as f32, TK_KAPPA as f32),
                (0.05, TK_SIGMA2 as f32, TK_KAPPA as f32),
                (0.4, TK_SIGMA2 as f32, TK_KAPPA as f32),
                (3.0, TK_SIGMA2 as f32, TK_KAPPA as f32),
                (0.4, 0.5, 0.05),
            ] {
                inputs.push(GgxInput {
                    n_dot_h,
                    alpha2: r.powi(4),
                    dndx: [d, -0.5 * d, 0.2 * d],
                    dndy: [0.3 * d, d, 0.0],
                    sigma2,
                    kappa,
                });
            }
        }
    }
    let got = ggx_terms(&gpu, &inputs);
    assert_eq!(got.len(), inputs.len());
    let v3 = |a: [f32; 3]| DVec3::new(a[0] as f64, a[1] as f64, a[2] as f64);
    let close = |g: f32, w: f64, what: &str, x: &GgxInput| {
        // f32 arithmetic: the NDF near a mirror's peak (alpha^2 ~ 1e-6) divides by a
        // squared small number, so relative, not absolute.
        assert!(
            (g as f64 - w).abs() <= 2e-4 * w.abs() + 1e-6,
            "{what}: GPU {g} vs CPU {w} at {x:?}"
        );
    };
    for (x, g) in inputs.iter().zip(&got) {
        let (nh, a2) = (x.n_dot_h as f64, x.alpha2 as f64);
        let filtered =
            ggx::geometric_aa_alpha2(a2, v3(x.dndx), v3(x.dndy), x.sigma2 as f64, x.kappa as f64);
        close(g.ndf, ggx::ggx_ndf(nh, a2), "ndf", x);
        close(g.filtered_alpha2, filtered, "filtered alpha^2", x);
        close(
            g.filtered_ndf,
            ggx::ggx_ndf(nh, filtered),
            "filtered ndf",
            x,
        );
    }
}

/// A smooth, wrapping 64x64 normal map: slopes `0.4 sin` across and `0.3 cos` down, period 16
/// texels, so a pixel of the reference test spans texels of different normals.
fn wavy_normals() -> lean_core::normal::NormalMap {
    let k = std::f32::consts::TAU / 16.0;
    lean_core::normal::NormalMap::from_fn(64, 64, |x, y| {
        let (sx, sy) = (
            0.4 * (k * (x as f32 + 0.5)).sin(),
            0.3 * (k * (y as f32 + 0.5)).cos(),
        );
        Vec3::new(-sx, -sy, 1.0).normalize()
    })
}

/// The wrapping bilinear lookup of `map` at `uv` (texel centres at half-integers), renormalised.
fn bilinear(map: &lean_core::normal::NormalMap, uv: DVec2) -> DVec3 {
    let (w, h) = (map.width() as i64, map.height() as i64);
    let (tx, ty) = (uv.x * w as f64 - 0.5, uv.y * h as f64 - 0.5);
    let (x0, y0) = (tx.floor(), ty.floor());
    let (fx, fy) = (tx - x0, ty - y0);
    let at = |x: i64, y: i64| {
        map.get(x.rem_euclid(w) as u32, y.rem_euclid(h) as u32)
            .as_dvec3()
    };
    let (x0, y0) = (x0 as i64, y0 as i64);
    let top = at(x0, y0) * (1.0 - fx) + at(x0 + 1, y0) * fx;
    let bottom = at(x0, y0 + 1) * (1.0 - fx) + at(x0 + 1, y0 + 1) * fx;
    (top * (1.0 - fy) + bottom * fy).normalize()
}

/// The reference, pixel by pixel, against a float64 evaluation of the same samples: each
/// offset's ray meets the quad analytically, the level-0 map is read bilinearly, and the
/// point is lit with lean-core's lobe and Fresnel, in both BRDF modes (the thesis's density
/// x Fresnel, and the microfacet F D G / 4 (n.l)(n.v) with the light's falloff). The material's LEAN textures hold a
/// different, constant tilt: a reference that read them would miss by far. Silhouette pixels
/// (part quad, part background) check the jitter's direction and the pixel-centre convention.
#[test]
fn the_reference_is_the_float64_average_of_its_samples() {
    let Some(gpu) = gpu() else { return };
    for brdf_mode in [0u32, 1] {
        reference_matches_float64(&gpu, brdf_mode);
    }
}

fn reference_matches_float64(gpu: &Gpu, brdf_mode: u32) {
    use lean_runtime::reference::{LevelZero, Sampling};
    let angle = 0.5f32;
    // The microfacet specular falls off with the light's distance like the diffuse: a
    // brighter light on a darker albedo makes its highlight stand over the tolerance.
    let grey = if brdf_mode == 0 { 200 } else { 40 };
    let mut s = scene(
        gpu,
        quad(),
        &constant_lean([0.8, -0.6], [0.0, 0.0, 0.0]),
        &flat_color([grey, grey, grey, 255]),
        turned(angle, 1.0),
    );
    if brdf_mode == 1 {
        s.light_color *= 50.0;
    }
    let map = wavy_normals();
    let level0 = LevelZero::new(gpu, &map, EdgeMode::Wrap);
    let settings = Settings {
        brdf_mode,
        ..Settings::default()
    };
    let base = 1.0 / (settings.specular_power as f64 + 2.0);
    let background = settings.background;
    let (w, h) = (48u32, 36u32);
    let mut r = Renderer::new(gpu, w, h, settings);
    let sampling = Sampling {
        per_axis: 4,
        seed: 3,
    };
    let got = r.render_reference(gpu, &s, &level0, &sampling).unwrap();
    assert_eq!(got.samples, 16);

    let rot = DMat3::from_rotation_y(angle as f64);
    let frame = DMat3::from_cols(rot * DVec3::X, rot * DVec3::Y, rot * DVec3::Z);
    let centre = DVec3::new(0.0, 0.0, -2.5);
    let light = s.light_pos.as_dvec3();
    let albedo = srgb_to_linear(grey);
    let tan = (s.fov_y as f64 / 2.0).tan();
    let aspect = w as f64 / h as f64;
    // A sample's colour and its specular part.
    let shade = |sx: f64, sy: f64| -> ([f64; 3], f64) {
        let ndc = DVec2::new(2.0 * sx / w as f64 - 1.0, 1.0 - 2.0 * sy / h as f64);
        let dir = DVec3::new(ndc.x * tan * aspect, ndc.y * tan, -1.0);
        let t = centre.dot(frame.z_axis) / dir.dot(frame.z_axis);
        let p = dir * t;
        let local = frame.transpose() * (p - centre);
        if local.x.abs() > 1.0 || local.y.abs() > 1.0 {
            return ([background[0], background[1], background[2]], 0.0);
        }
        let n = bilinear(
            &map,
            DVec2::new((local.x + 1.0) / 2.0, (1.0 - local.y) / 2.0),
        );
        let slope = DVec2::new(n.x, n.y) / n.z;
        let (mu, cov) = eval::to_view_plane(&frame, slope, [0.0; 3], base);
        let lobe = eval::Lobe::from_covariance(mu, cov, 0.0);
        let (v, to_light) = ((-p).normalize(), light - p);
        let l = to_light.normalize();
        let hv = (l + v).normalize();
        let fresnel = eval::schlick(eval::THESIS_F0, v.dot(hv));
        let spec = if brdf_mode == 0 {
            if hv.z > 0.0 {
                lobe.density(DVec2::new(hv.x, hv.y) / hv.z) * fresnel
            } else {
                0.0
            }
        } else {
            // In the frame of the mean view-plane normal (t across the view's up), as
            // lighting.wgsl shades it, with the light's falloff.
            let nm = DVec3::new(lobe.mean.x, lobe.mean.y, 1.0).normalize();
            let (nl, nv) = (nm.dot(l), nm.dot(v));
            if nl <= 0.0 || nv <= 0.0 {
                0.0
            } else {
                let t = DVec3::Y.cross(nm).normalize();
                let b = nm.cross(t);
                let g = lobe.smith_g1(DVec3::new(l.dot(t), l.dot(b), nl))
                    * lobe.smith_g1(DVec3::new(v.dot(t), v.dot(b), nv));
                let d = eval::ndf_view(&lobe, hv);
                fresnel * d * g / (4.0 * nl * nv) * nl * s.light_color.x as f64
                    / to_light.length_squared()
            }
        };
        let nv = (frame * n).normalize();
        let diffuse = albedo
            * (s.ambient.x as f64
                + s.light_color.x as f64 * nv.dot(l).max(0.0) / to_light.length_squared());
        ([diffuse + spec; 3], spec)
    };
    let offsets = sampling.offsets();
    let (mut partial, mut covered) = (0, 0);
    let mut brightest = 0f64;
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            let mut want = [0f64; 3];
            let mut hits = 0;
            for o in &offsets {
                let (c, spec) = shade(x as f64 + 0.5 + o[0] as f64, y as f64 + 0.5 + o[1] as f64);
                brightest = brightest.max(spec);
                hits += (c[0] != background[0]) as usize;
                for k in 0..3 {
                    want[k] += c[k] / offsets.len() as f64;
                }
            }
            covered += (hits == offsets.len()) as usize;
            partial += (hits > 0 && hits < offsets.len()) as usize;
            for k in 0..3 {
                let g = got.mean[i][k] as f64;
                // f32 shading and the sampler's 8-bit bilinear weights (lavapipe).
                assert!(
                    (g - want[k]).abs() < 1e-2 * want[k] + 2e-3,
                    "BRDF mode {brdf_mode}, pixel ({x}, {y}) c{k}: GPU {g} vs CPU {} ({hits} of 16 samples on the quad)",
                    want[k]
                );
            }
        }
    }
    assert!(
        covered > 300 && partial > 20,
        "{covered} covered, {partial} on the silhouette"
    );
    // The highlight is on the quad, well over the tolerance: the BRDF is what is checked.
    eprintln!("BRDF mode {brdf_mode}: brightest specular sample {brightest:.3}");
    assert!(
        brightest > 0.2,
        "BRDF mode {brdf_mode}: specular peaks at {brightest}"
    );
    // The error estimate: none off the quad, some on the silhouette, where samples differ most.
    assert_eq!(got.std_error[0], [0.0; 3]);
    assert!(got.max_std_error() > 0.01);
}

/// The filters LEAN is compared with, against their definitions: a constant texel whose mean
/// normal is shortened to 0.9 and whose moments hold a covariance. Naive MIP mapping keeps
/// the normal's direction and drops the covariance; Toksvig replaces it by (1 - 0.9) / 0.9
/// isotropic; LEAN keeps the moments.
#[test]
fn naive_and_toksvig_filters_shade_the_mean_normal_as_defined() {
    use lean_runtime::renderer::NormalFilter;
    let Some(gpu) = gpu() else { return };
    let (b, cov) = ([0.2f32, -0.1], [0.03f32, 0.01, 0.005]);
    let mut lean = constant_lean(b, cov);
    let len = 0.9f32;
    for level in &mut lean.levels {
        for texel in level.lean1.chunks_exact_mut(16) {
            for c in 0..3 {
                let v = f32::from_le_bytes(texel[4 * c..4 * c + 4].try_into().unwrap());
                texel[4 * c..4 * c + 4].copy_from_slice(&(v * len).to_le_bytes());
            }
        }
    }
    let angle = 0.4f32;
    let model = Mat4::from_translation(Vec3::new(0.0, 0.0, -3.0)) * Mat4::from_rotation_y(angle);
    let rot = DMat3::from_rotation_y(angle as f64);
    let frame = DMat3::from_cols(rot * DVec3::X, rot * DVec3::Y, rot * DVec3::Z);
    let bd = DVec2::new(b[0] as f64, b[1] as f64);
    let toksvig = (1.0 - len as f64) / len as f64;
    for (filter, want_cov) in [
        (
            NormalFilter::Lean,
            [cov[0] as f64, cov[1] as f64, cov[2] as f64],
        ),
        (NormalFilter::Naive, [0.0; 3]),
        (NormalFilter::Toksvig, [toksvig, toksvig, 0.0]),
    ] {
        let s = scene(
            &gpu,
            quad(),
            &lean,
            &flat_color([200, 200, 200, 255]),
            model,
        );
        let settings = Settings {
            profile: Profile::identity(),
            normal_filter: filter,
            ..Settings::default()
        };
        let base = 1.0 / (settings.specular_power as f64 + 2.0);
        let mut r = Renderer::new(&gpu, 64, 48, settings);
        r.render(&gpu, &s, Mode::Lbb).unwrap();
        let want = view_plane_moments(&frame, bd, want_cov, base);
        assert_gbuffer_is(
            &r.gbuffer(&gpu).unwrap(),
            want,
            2e-3,
            &format!("{filter:?}"),
        );
    }
}

/// A 64x64 map's chain, packed to rgba32f. Slopes `amp sin` across with
/// `period` texels (a period of 2 alternates `+amp`, `-amp`).
fn striped_chain(period: f32, amp: f32) -> PackedChain {
    use lean_core::mip::{LeanChain, Precision};
    use lean_core::storage::PackOptions;
    let k = std::f32::consts::TAU / period;
    let map = lean_core::normal::NormalMap::from_fn(64, 64, |x, _| {
        let s = if period == 2.0 {
            if x % 2 == 0 { amp } else { -amp }
        } else {
            amp * (k * (x as f32 + 0.5)).sin()
        };
        Vec3::new(-s, 0.0, 1.0).normalize()
    });
    let chain = LeanChain::from_normals(map, EdgeMode::Wrap, Precision::F64);
    StorageFormat::Rgba32F
        .pack_chain(
            &chain,
            &PackOptions {
                scale: None,
                base_variance: 0.0,
            },
        )
        .unwrap()
}

/// Mean and largest absolute difference, in 8-bit codes, over the pixels both images cover.
fn code_difference(a: &image::RgbaImage, b: &image::RgbaImage, background: [u8; 3]) -> (f64, u8) {
    let (mut sum, mut n, mut max) = (0u64, 0u64, 0u8);
    for (p, q) in a.pixels().zip(b.pixels()) {
        if p.0[..3] == background || q.0[..3] == background {
            continue;
        }
        for c in 0..3 {
            let d = p[c].abs_diff(q[c]);
            sum += d as u64;
            n += 1;
            max = max.max(d);
        }
    }
    assert!(n > 300, "{n} channels covered");
    (sum as f64 / n as f64, max)
}

/// Where a pixel spans less than a texel of a smooth map, naive MIP mapping, Toksvig and
/// LEAN give one image (no level past 0 is read, and bilinear blending adds no variance
/// worth a code); where it spans many texels of alternating slopes, they part: naive
/// shades the flat mean with the sharp base lobe, LEAN the slopes' spread, Toksvig in
/// between. The reference's "methods agree at magnification" premise, and the filters doing
/// something at all.
#[test]
fn the_filters_agree_under_a_texel_and_part_over_many() {
    use lean_runtime::renderer::NormalFilter;
    let Some(gpu) = gpu() else { return };
    let background = [0.02f64, 0.02, 0.025];
    let bg8 = background.map(|c| (lean_core::srgb::from_linear(c) * 255.0).round() as u8);
    let render = |lean: &PackedChain, size: (u32, u32), filter: NormalFilter| {
        let s = scene(
            &gpu,
            quad(),
            lean,
            &flat_color([90, 90, 90, 255]),
            turned(0.3, 1.0),
        );
        let settings = Settings {
            profile: Profile::identity(),
            normal_filter: filter,
            ..Settings::default()
        };
        let mut r = Renderer::new(&gpu, size.0, size.1, settings);
        r.render(&gpu, &s, Mode::Lbb).unwrap().image
    };
    // 64 texels over about 190 pixels: a third of a texel a pixel.
    let smooth = striped_chain(32.0, 0.25);
    let lean = render(&smooth, (256, 192), NormalFilter::Lean);
    for filter in [NormalFilter::Naive, NormalFilter::Toksvig] {
        let (mean, max) = code_difference(&render(&smooth, (256, 192), filter), &lean, bg8);
        assert!(
            mean < 0.3 && max <= 3,
            "{filter:?} under a texel: mean {mean}, max {max}"
        );
    }
    // 64 texels over about 24 pixels: the pixels read level 1 and 2, whose mean normal is flat.
    let stripes = striped_chain(2.0, 0.4);
    let lean = render(&stripes, (32, 24), NormalFilter::Lean);
    let naive = code_difference(&render(&stripes, (32, 24), NormalFilter::Naive), &lean, bg8);
    let toksvig = code_difference(
        &render(&stripes, (32, 24), NormalFilter::Toksvig),
        &lean,
        bg8,
    );
    eprintln!("over many texels: naive {naive:?}, toksvig {toksvig:?} from LEAN");
    assert!(naive.0 > 3.0, "naive and LEAN should differ: {naive:?}");
    assert!(
        toksvig.0 < naive.0,
        "Toksvig sits between: {toksvig:?} vs {naive:?}"
    );
}

/// The LOD bias moves the fetch to another MIP level: period-2 stripes seen at about 2.7
/// texels a pixel read levels whose mean normal is flat; a bias of -4 reads level 0, whose
/// normals are tilted, so the naive filter's image changes, and a bias of 0 is the default.
#[test]
fn a_negative_lod_bias_reads_the_finer_levels() {
    use lean_runtime::renderer::NormalFilter;
    let Some(gpu) = gpu() else { return };
    let bg8 =
        [0.02f64, 0.02, 0.025].map(|c| (lean_core::srgb::from_linear(c) * 255.0).round() as u8);
    let stripes = striped_chain(2.0, 0.4);
    let render_chain = |chain: &PackedChain, settings: Settings| {
        let s = scene(
            &gpu,
            quad(),
            chain,
            &flat_color([90, 90, 90, 255]),
            turned(0.3, 1.0),
        );
        let mut r = Renderer::new(&gpu, 32, 24, settings);
        r.render(&gpu, &s, Mode::Lbb).unwrap().image
    };
    let render = |settings: Settings| render_chain(&stripes, settings);
    let naive = Settings {
        profile: Profile::identity(),
        normal_filter: NormalFilter::Naive,
        ..Settings::default()
    };
    let biased = |lod_bias: f32| {
        render(Settings {
            lod_bias,
            ..naive.clone()
        })
    };
    let default = render(naive.clone());
    let unbiased = biased(0.0);
    assert_eq!(code_difference(&default, &unbiased, bg8).1, 0);
    let finer = code_difference(&biased(-4.0), &unbiased, bg8);
    eprintln!("bias -4 against 0: {finer:?}");
    assert!(finer.0 > 3.0, "a -4 bias should read level 0: {finer:?}");
    // A bias past the chain reads level 0 alone: the image of the chain cut to level 0.
    let mut level0 = stripes.clone();
    level0.levels.truncate(1);
    let cut = render_chain(&level0, naive.clone());
    let (_, max) = code_difference(&biased(-16.0), &cut, bg8);
    assert_eq!(max, 0, "a -16 bias differs from the chain cut to level 0");
}

#[test]
fn the_pixel_footprint_and_smooth_term_match_their_cpu_twins() {
    use lean_core::pixel::{Footprint, smooth_variance};
    use lean_runtime::evaluate::{PixelInput, pixel_terms};
    let Some(gpu) = gpu() else { return };
    // Footprints from magnified to minified, square to 40:1 oblique, at several turns;
    // smooth terms under and past the clamp.
    let mut inputs = Vec::new();
    for minor in [0.3f32, 1.0, 2.5, 7.0, 30.0] {
        for ratio in [1.0f32, 1.7, 4.0, 12.0, 40.0] {
            for turn in [0.0f32, 0.4, 1.1, 2.7] {
                let (c, s) = (turn.cos(), turn.sin());
                let d = minor * ratio * 0.05;
                inputs.push(PixelInput {
                    ddx: [c * minor * ratio, s * minor * ratio],
                    ddy: [-s * minor, c * minor],
                    dmu_dx: [d, -0.3 * d],
                    dmu_dy: [0.2 * d, d],
                    k: 1.0 / 12.0,
                    kappa: 0.18,
                });
            }
        }
    }
    let got = pixel_terms(&gpu, &inputs);
    assert_eq!(got.len(), inputs.len());
    let v2 = |a: [f32; 2]| DVec2::new(a[0] as f64, a[1] as f64);
    for (x, g) in inputs.iter().zip(&got) {
        let f = Footprint::of(v2(x.ddx), v2(x.ddy));
        assert_eq!(g.taps, f.taps, "{x:?}: {g:?} vs {f:?}");
        assert!(
            (g.level as f64 - f.level).abs() < 1e-4,
            "{x:?}: {g:?} vs {f:?}"
        );
        let s = 2f64.powf(f.level);
        assert!(
            (g.spacing as f64 - f.spacing).abs() < 1e-4 * s.max(1.0),
            "{g:?} vs {f:?}"
        );
        // The axis is a direction: either sign.
        let dot = v2(g.axis).dot(f.axis).abs();
        assert!(dot > 1.0 - 1e-4 || ratio_of(x) < 1.0001, "{g:?} vs {f:?}");
        let want = smooth_variance(v2(x.dmu_dx), v2(x.dmu_dy), x.k as f64, x.kappa as f64);
        for k in 0..3 {
            assert!(
                (g.smooth[k] as f64 - want[k]).abs() <= 1e-5 * (want[0] + want[1]) + 1e-9,
                "{x:?}: {:?} vs {want:?}",
                g.smooth
            );
        }
    }
}

/// A footprint's major over minor axis length (1: square, its axis arbitrary).
fn ratio_of(x: &lean_runtime::evaluate::PixelInput) -> f64 {
    let (a, b) = (
        DVec2::new(x.ddx[0] as f64, x.ddx[1] as f64).length(),
        DVec2::new(x.ddy[0] as f64, x.ddy[1] as f64).length(),
    );
    a.max(b) / a.min(b)
}
