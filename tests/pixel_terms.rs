//! SPEC section 9 in the picture: the default LEAN path (the pixel's footprint and curvature)
//! against the supersampled reference (`render --reference`'s ground truth) on a mesh and
//! maps the terms were not tuned on: the generated torus, curved both ways, carrying the
//! grooved map minified (anisotropic detail under every pixel), the water map minified
//! (isotropic detail) and a smooth bump map magnified (a texel over several pixels). Errors are over the object's interior.

use std::path::{Path, PathBuf};

use glam::Vec3;
use lean_runtime::reference::Sampling;
use lean_runtime::renderer::Settings;
use lean_runtime::scene::Stage;
use leansss::truth::{Bench, DistanceTruth, MethodTruth, Terms};

#[path = "../crates/lean-runtime/tests/support/gpu.rs"]
mod support;
use support::gpu;

fn assets() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/assets")
}

/// A smooth 32 x 32 bump map (8-bit, Y up), period 16 texels: magnified on the torus.
fn bumps(dir: &Path) -> PathBuf {
    let path = dir.join("bumps.png");
    image::RgbImage::from_fn(32, 32, |x, y| {
        let k = std::f64::consts::TAU / 16.0;
        let (fx, fy) = (k * (x as f64 + 0.5), k * (y as f64 + 0.5));
        let sx = 1.5 * k * fx.cos() * fy.cos();
        let sy = -1.5 * k * fx.sin() * fy.sin();
        let n = Vec3::new(-sx as f32, sy as f32, 1.0).normalize();
        image::Rgb([n.x, n.y, n.z].map(|c| ((c * 0.5 + 0.5) * 255.0).round() as u8))
    })
    .save(&path)
    .unwrap();
    path
}

fn measure(normal: &Path, distance: f32) -> Option<DistanceTruth> {
    measure_at(normal, distance, (192, 144), Terms::Specular, 1)
}

/// One camera's figures; `drift > 1` frames of `render --drift` add shimmer and flicker.
fn measure_at(
    normal: &Path,
    distance: f32,
    size: (u32, u32),
    terms: Terms,
    drift: usize,
) -> Option<DistanceTruth> {
    let gpu = gpu()?;
    let dir = tempfile::tempdir().unwrap();
    let color = assets().join("spot_texture.png");
    let inputs = (&*assets().join("torus.obj"), normal, &*color);
    let mut bench = Bench::new(
        &gpu,
        inputs,
        dir.path(),
        &Default::default(),
        size,
        Settings::default(),
    )
    .unwrap();
    bench.set_stage(Stage::Showcase);
    bench.set_distance(distance);
    bench.set_terms(terms);
    let sampling = Sampling {
        per_axis: 6,
        ..Sampling::default()
    };
    Some(bench.measure(&gpu, &sampling, drift).unwrap().truth)
}

fn method<'t>(t: &'t DistanceTruth, name: &str) -> &'t MethodTruth {
    t.methods.iter().find(|m| m.method == name).unwrap()
}

fn interior_rmse(t: &DistanceTruth, name: &str) -> f64 {
    method(t, name).interior.rmse
}

/// The point's footprint and every method's interior RMSE, on stderr.
fn report(t: &DistanceTruth) {
    let all: Vec<String> = t
        .methods
        .iter()
        .map(|m| format!("{} {:.4}", m.method, m.interior.rmse))
        .collect();
    eprintln!(
        "{:.2} texels a pixel: {}",
        t.texels_per_pixel,
        all.join(", ")
    );
}

#[test]
fn minified_grooves_lean_beats_every_other_filter() {
    let Some(t) = measure(&assets().join("grooves_normals.png"), 3.0) else {
        return;
    };
    let r = |m| interior_rmse(&t, m);
    report(&t);
    assert!(
        t.texels_per_pixel > 3.0,
        "{} texels a pixel",
        t.texels_per_pixel
    );
    assert!(r("lean") < 0.5 * r("naive"));
    assert!(r("lean") < 0.85 * r("toksvig"));
    assert!(r("lean") < 0.85 * r("roughness"));
    assert!(r("lean") < r("lean_thesis"));
}

/// The diffuse's shading normal is the footprint's too: where trilinear filtering reads level
/// 0 (about 4.5 texels a pixel on the torus's near side), the normal of the grid's mean slope,
/// not the centre tap's. The lit frame against the reference's.
#[test]
fn minified_grooves_lean_lights_the_footprints_mean_normal() {
    let grooves = assets().join("grooves_normals.png");
    let Some(t) = measure_at(&grooves, 2.0, (256, 192), Terms::Lit, 1) else {
        return;
    };
    let r = |m| interior_rmse(&t, m);
    report(&t);
    assert!(
        (3.0..6.0).contains(&t.texels_per_pixel),
        "{} texels a pixel",
        t.texels_per_pixel
    );
    // The exact footprint's bound averages 16 x 16 taps' normals.
    assert!(r("lean") < 1.15 * r("lean_exact"));
    assert!(r("lean") < 0.7 * r("naive"));
}

#[test]
fn minified_isotropic_detail_lean_halves_naives_error() {
    let Some(t) = measure(&assets().join("water_normals.png"), 3.0) else {
        return;
    };
    let r = |m| interior_rmse(&t, m);
    report(&t);
    assert!(
        t.texels_per_pixel > 3.0,
        "{} texels a pixel",
        t.texels_per_pixel
    );
    assert!(r("lean") < 0.5 * r("naive"));
    assert!(r("lean") < r("toksvig") && r("lean") < r("roughness"));
    assert!(r("lean") < r("lean_thesis"));
}

#[test]
fn magnified_bumps_lean_is_no_worse_than_naive() {
    let dir = tempfile::tempdir().unwrap();
    let Some(t) = measure(&bumps(dir.path()), 3.0) else {
        return;
    };
    let r = |m| interior_rmse(&t, m);
    report(&t);
    assert!(
        t.texels_per_pixel < 1.0,
        "{} texels a pixel",
        t.texels_per_pixel
    );
    assert!(r("lean") <= 1.05 * r("naive"));
    // The thesis's LEAN counts the mixing between texels as roughness.
    assert!(r("lean") < 0.8 * r("lean_thesis"));
}

/// Under a drift of the camera (a 1/8 pixel a frame), minified isotropic detail: LEAN's
/// flicker (its error's frame-to-frame change) is the single lobe's, within 1.15x of the lobe
/// given the footprint's exact moments, and well under naive MIP-mapping's, whose lobe jumps
/// as texels cross the pixel. The exact footprint bounds every fetch: what flicker is left
/// is the reference's detail under the pixel that one lobe cannot hold (docs/RESULTS.md).
#[test]
fn minified_isotropic_detail_lean_flickers_as_little_as_the_exact_footprint() {
    let water = assets().join("water_normals.png");
    let Some(t) = measure_at(&water, 3.0, (192, 144), Terms::Specular, 8) else {
        return;
    };
    let flicker = |m| method(&t, m).flicker.expect("a drift measures flicker");
    eprintln!(
        "{:.2} texels a pixel, flicker: naive {:.3}, thesis LEAN {:.3}, LEAN {:.3}, exact {:.3}, 8-bit floor {:.3}",
        t.texels_per_pixel,
        flicker("naive"),
        flicker("lean_thesis"),
        flicker("lean"),
        flicker("lean_exact"),
        t.quantisation_flicker.unwrap_or(f64::NAN),
    );
    assert!(
        t.texels_per_pixel > 3.0,
        "{} texels a pixel",
        t.texels_per_pixel
    );
    assert!(flicker("lean") < 1.15 * flicker("lean_exact"));
    assert!(flicker("lean") < 0.6 * flicker("naive"));
}
