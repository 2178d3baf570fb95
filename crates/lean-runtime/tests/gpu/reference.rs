//! The supersampled ground truth, against a float64 average of its samples.

use glam::{DMat3, DVec2, DVec3, Vec3};
use lean_core::eval;
use lean_core::mip::EdgeMode;
use lean_runtime::gpu::Gpu;
use lean_runtime::renderer::{Renderer, Settings};

use crate::common::*;
use crate::scenes::{constant_lean, flat_color, quad, scene};
use crate::support::gpu;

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
