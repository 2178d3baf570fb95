//! The surface scattering reference (`leansss::subsurface`) against what it must agree with:
//! without scattering, the GPU's supersampled reference of the same frame (a different code
//! path: the mesh rasterised, shaded per sample in WGSL); with one Gaussian on a patch facing
//! the camera, the control mode, whose screen-space blur is then the surface's.

use std::path::Path;

use glam::Vec3;
use lean_core::profile::Profile;
use lean_runtime::mesh::Mesh;
use lean_runtime::reference::Sampling;
use lean_runtime::renderer::{BlurSpace, Mode, Renderer, Settings};
use leansss::subsurface::PatchBench;
use leansss::subsurface::curved::CurvedBench;
use leansss::truth::{edge_distance, image_error, linear};

#[path = "../crates/lean-runtime/tests/support/gpu.rs"]
mod support;
use support::gpu;

/// A smooth 64x64 bump map (8-bit, Y up): slopes of a product of sines, period 32 texels.
fn bumps(dir: &Path) -> std::path::PathBuf {
    let path = dir.join("bumps.png");
    let img = image::RgbImage::from_fn(64, 64, |x, y| {
        let k = std::f64::consts::TAU / 32.0;
        let (fx, fy) = (k * (x as f64 + 0.5), k * (y as f64 + 0.5));
        // Height 0.8 sin(kx) cos(ky) texels, y up the image: slopes in texel units.
        let sx = 0.8 * k * fx.cos() * fy.cos();
        let sy = 0.8 * k * fx.sin() * fy.sin();
        let n = Vec3::new(-sx as f32, -sy as f32, 1.0).normalize();
        image::Rgb([n.x, n.y, n.z].map(|c| ((c * 0.5 + 0.5) * 255.0).round() as u8))
    });
    img.save(&path).unwrap();
    path
}

fn color(dir: &Path, f: impl Fn(u32, u32) -> [u8; 3]) -> std::path::PathBuf {
    let path = dir.join("color.png");
    image::RgbaImage::from_fn(64, 64, |x, y| {
        let [r, g, b] = f(x, y);
        image::Rgba([r, g, b, 255])
    })
    .save(&path)
    .unwrap();
    path
}

/// `cpu` (a reference seen with 4x4 samples a pixel) against the GPU's supersampled frame of
/// `scene` without scattering, 2 px or more inside the outline (where the two sample a
/// pixel's coverage differently): the largest and the mean difference, and the pixels
/// compared.
fn against_the_gpus_frame(
    gpu: &lean_runtime::gpu::Gpu,
    scene: &lean_runtime::scene::Scene,
    normal: &Path,
    settings: &Settings,
    cpu: &leansss::subsurface::PatchView,
) -> (f32, f64, usize) {
    let size = (cpu.width, cpu.height);
    let level0 = leansss::reference_level0(gpu, normal, &Default::default()).unwrap();
    let mut r = Renderer::new(gpu, size.0, size.1, settings.clone());
    let sampling = Sampling {
        per_axis: 4,
        ..Sampling::default()
    };
    let gpu_ref = r.render_reference(gpu, scene, &level0, &sampling).unwrap();
    let inside: Vec<bool> = cpu.coverage.iter().map(|&c| c >= 1.0).collect();
    let depth = edge_distance(&inside, size.0 as usize, size.1 as usize, true);
    let mask: Vec<bool> = depth.iter().map(|&d| d >= 2).collect();
    let n = mask.iter().filter(|&&m| m).count();
    let (mut max, mut sum) = (0.0f32, 0.0f64);
    for i in (0..mask.len()).filter(|&i| mask[i]) {
        for k in 0..3 {
            let d = (cpu.mean[i][k] - gpu_ref.mean[i][k]).abs();
            max = max.max(d);
            sum += d as f64;
        }
    }
    (max, sum / (3 * n.max(1)) as f64, n)
}

#[test]
fn without_scattering_the_surface_reference_is_the_gpus_supersampled_frame() {
    let Some(gpu) = gpu() else { return };
    let dir = tempfile::tempdir().unwrap();
    let normal = bumps(dir.path());
    let color = color(dir.path(), |_, _| [200, 160, 140]);
    let size = (160, 120);
    let settings = Settings {
        profile: Profile::identity(),
        specular_color: Vec3::ZERO,
        ..Settings::default()
    };
    for tilt_deg in [0.0f32, 50.0] {
        let bench =
            PatchBench::new(&gpu, &normal, &color, dir.path(), tilt_deg.to_radians()).unwrap();
        let cpu = bench.reference(&settings, size, 4);
        let (max, mean, n) = against_the_gpus_frame(&gpu, &bench.scene, &normal, &settings, &cpu);
        assert!(n > 3000, "the patch covers {n} pixels");
        eprintln!("tilt {tilt_deg}: {n} px, max |cpu - gpu| {max:.2e}, mean {mean:.2e}");
        assert!(
            max < 6e-3 && mean < 6e-4,
            "tilt {tilt_deg}: max {max}, mean {mean}"
        );
    }
}

#[test]
fn facing_the_camera_the_control_modes_blur_is_the_surfaces() {
    // One Gaussian of 3 pixels at the focus depth across a step in albedo: on a patch facing
    // the camera, a millimetre on the surface is `sss_strength` pixels, so C's blur and the
    // surface reference spread the step alike; the unscattered frame differs from both.
    let Some(gpu) = gpu() else { return };
    let dir = tempfile::tempdir().unwrap();
    let normal = bumps(dir.path());
    let color = color(dir.path(), |x, _| {
        if x < 32 {
            [230, 220, 210]
        } else {
            [40, 40, 40]
        }
    });
    let size = (200, 150);
    let sss_strength = 20.0f32;
    let sigma_mm = 3.0 / sss_strength as f64;
    let settings = Settings {
        profile: Profile::single(sigma_mm * sigma_mm),
        sss_strength,
        specular_color: Vec3::ZERO,
        ..Settings::default()
    };
    let bench = PatchBench::new(&gpu, &normal, &color, dir.path(), 0.0).unwrap();
    let reference = bench.reference(&settings, size, 4);
    let sharp = bench.reference(
        &Settings {
            profile: Profile::identity(),
            ..settings.clone()
        },
        size,
        4,
    );
    let mut r = Renderer::new(&gpu, size.0, size.1, settings.clone());
    let c = linear(&r.render(&gpu, &bench.scene, Mode::C).unwrap().image);
    let inside: Vec<bool> = reference.coverage.iter().map(|&v| v >= 1.0).collect();
    let depth = edge_distance(&inside, size.0 as usize, size.1 as usize, true);
    let interior: Vec<bool> = depth.iter().map(|&d| d >= 12).collect();
    let shown = |v: &[[f32; 3]]| -> Vec<[f32; 3]> {
        v.iter().map(|c| c.map(|x| x.clamp(0.0, 1.0))).collect()
    };
    let against_reference = image_error(&c, &shown(&reference.mean), &interior);
    let against_sharp = image_error(&c, &shown(&sharp.mean), &interior);
    eprintln!(
        "C against the surface reference {against_reference:?}, against no scattering {against_sharp:?}"
    );
    assert!(
        against_reference.rmse < 0.01,
        "C against the reference: {against_reference:?}"
    );
    assert!(
        against_sharp.rmse > 3.0 * against_reference.rmse,
        "the step's blur is not what tells them apart: {against_sharp:?}"
    );
}

#[test]
fn on_a_steep_patch_the_blurs_follow_the_surface() {
    // Tilted back 70 degrees, the patch is a third as tall on screen as on the surface. With
    // the kernels laid on the surface, C's and LBB's interior error stays near what it is
    // facing the camera (a tenth of doing nothing); with the thesis's kernels in pixels they
    // scatter up to three times too far across the tilt.
    let Some(gpu) = gpu() else { return };
    let assets = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/assets");
    let dir = tempfile::tempdir().unwrap();
    let size = (512, 384);
    let tilt = 70f32.to_radians();
    let bench = PatchBench::new(
        &gpu,
        &assets.join("water_normals.png"),
        &assets.join("spot_texture.png"),
        dir.path(),
        tilt,
    )
    .unwrap();
    let base = Settings {
        sss_strength: Settings::default().sss_strength * size.1 as f32 / 768.0,
        ..Settings::default()
    };
    let reference = bench.reference(&base, size, 4);
    let mut shares = Vec::new();
    for space in [BlurSpace::Surface, BlurSpace::Screen] {
        let mut r = Renderer::new(
            &gpu,
            size.0,
            size.1,
            Settings {
                blur_space: space,
                ..base.clone()
            },
        );
        let m = leansss::subsurface::compare(&gpu, &mut r, &bench, &reference, tilt).unwrap();
        let interior = |name: &str| {
            m.modes
                .iter()
                .find(|x| x.mode == name)
                .map(|x| x.interior.rmse)
                .unwrap()
        };
        let none = interior(leansss::subsurface::NONE);
        shares.push((space, interior("C") / none, interior("LBB") / none));
    }
    eprintln!("interior RMSE over no scattering's: {shares:?}");
    let [(_, c, lbb), (_, c_px, lbb_px)] = [shares[0], shares[1]];
    assert!(c <= 0.12 && lbb <= 0.12, "on the surface: C {c}, LBB {lbb}");
    assert!(
        c_px > 1.5 * c && lbb_px > 2.0 * lbb,
        "in pixels: C {c_px}, LBB {lbb_px}"
    );
}

#[test]
fn without_scattering_the_curved_reference_is_the_gpus_supersampled_frame() {
    // The curved reference's own rasteriser, surface frames and lighting, against the GPU's
    // supersampled frame of the same sphere (the mesh rasterised, each sample shaded in WGSL):
    // with the identity profile each sample sees the light entering where it lands.
    let Some(gpu) = gpu() else { return };
    let dir = tempfile::tempdir().unwrap();
    let normal = bumps(dir.path());
    let color = color(dir.path(), |_, _| [200, 160, 140]);
    let size = (160, 120);
    let settings = Settings {
        profile: Profile::identity(),
        specular_color: Vec3::ZERO,
        ..Settings::default()
    };
    let bench =
        CurvedBench::new(&gpu, Mesh::sphere(24), (&normal, &color), dir.path(), 3.9).unwrap();
    let cpu = bench.reference(&settings, size, 4, 1);
    let (max, mean, n) = against_the_gpus_frame(&gpu, &bench.scene, &normal, &settings, &cpu);
    assert!(n > 1500, "the sphere covers {n} pixels");
    eprintln!("sphere: {n} px, max |cpu - gpu| {max:.2e}, mean {mean:.2e}");
    assert!(max < 6e-3 && mean < 6e-4, "max {max}, mean {mean}");
}

#[test]
fn on_a_sphere_lbb_scatters_closer_to_the_surface_than_c() {
    // The thesis's claim for LBB (no background or far surface bleeding in), judged against
    // the profile applied on the sphere's surface: no worse than C inside, better near the
    // outline, and both far better than no scattering.
    let Some(gpu) = gpu() else { return };
    let assets = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/assets");
    let dir = tempfile::tempdir().unwrap();
    let size = (384, 288);
    let bench = CurvedBench::new(
        &gpu,
        Mesh::sphere(32),
        (
            &assets.join("water_normals.png"),
            &assets.join("spot_texture.png"),
        ),
        dir.path(),
        3.9,
    )
    .unwrap();
    let settings = Settings {
        sss_strength: Settings::default().sss_strength * size.1 as f32 / 768.0,
        ..Settings::default()
    };
    let reference = bench.reference(&settings, size, 2, 1);
    let mut r = Renderer::new(&gpu, size.0, size.1, settings);
    let modes = leansss::subsurface::compare_modes(&gpu, &mut r, &bench.scene, &reference).unwrap();
    let get = |name: &str| modes.iter().find(|m| m.mode == name).unwrap();
    let (c, lbb, none) = (get("C"), get("LBB"), get(leansss::subsurface::NONE));
    eprintln!(
        "interior RMSE: C {:.4} LBB {:.4} none {:.4}; band: C {:.4} LBB {:.4} none {:.4}",
        c.interior.rmse,
        lbb.interior.rmse,
        none.interior.rmse,
        c.edge.rmse,
        lbb.edge.rmse,
        none.edge.rmse
    );
    assert!(lbb.interior.rmse <= c.interior.rmse);
    assert!(lbb.edge.rmse < c.edge.rmse);
    for m in [c, lbb] {
        assert!(m.interior.rmse < 0.3 * none.interior.rmse);
        assert!(m.edge.rmse < 0.6 * none.edge.rmse);
    }
}

#[test]
fn on_a_flat_patch_the_curved_reference_is_the_patchs() {
    // Two computations of the same scattering: the patch's, exact on the texel grid (each
    // Gaussian integrated over every texel, separably), and the curved one's, over 3D
    // distance between surface points gathered into cubes. On the tilted patch they must
    // agree where the edge's missing light does not reach.
    let Some(gpu) = gpu() else { return };
    let assets = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/assets");
    let dir = tempfile::tempdir().unwrap();
    let size = (256, 192);
    let patch = PatchBench::new(
        &gpu,
        &assets.join("water_normals.png"),
        &assets.join("spot_texture.png"),
        dir.path(),
        45f32.to_radians(),
    )
    .unwrap();
    let settings = Settings {
        sss_strength: Settings::default().sss_strength * size.1 as f32 / 768.0,
        ..Settings::default()
    };
    let exact = patch.reference(&settings, size, 3);
    let curved = CurvedBench {
        scene: patch.scene,
        mesh: patch.mesh,
        normals: patch.normals,
        albedo: patch.albedo,
    };
    let clustered = curved.reference(&settings, size, 3, 2);
    let inside: Vec<bool> = exact.coverage.iter().map(|&c| c >= 1.0).collect();
    let depth = edge_distance(&inside, size.0 as usize, size.1 as usize, true);
    let mask: Vec<bool> = depth.iter().map(|&d| d >= 4).collect();
    let shown = |v: &[[f32; 3]]| -> Vec<[f32; 3]> { v.to_vec() };
    let e = image_error(&shown(&clustered.mean), &shown(&exact.mean), &mask);
    eprintln!("curved against the patch's reference: {e:?}");
    assert!(e.rmse < 1e-3 && e.mean_relative < 2e-3, "{e:?}");
}
