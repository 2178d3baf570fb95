//! The "Scattering against a surface reference" section of docs/RESULTS.md: C, LCB and LBB,
//! with their kernels on the surface and in pixels, on a flat patch at three tilts and on a
//! sphere and the teapot, against the diffusion profile applied on the surface
//! (`leansss::subsurface`), inside the outline and near it.

use std::fmt::Write as _;
use std::path::Path;

use lean_runtime::gpu::Gpu;
use lean_runtime::mesh::Mesh;
use lean_runtime::renderer::{BlurSpace, Mode, Renderer, Settings};
use leansss::subsurface::curved::CurvedBench;
use leansss::subsurface::{PatchBench, PatchView};

/// The frame, and the thesis's sssStrength scaled to its height (31.5 at 768 pixels), as the
/// render example does: the patch is then about 17 mm across.
const SIZE: (u32, u32) = (512, 384);
const TILTS_DEG: [f32; 5] = [0.0, 20.0, 45.0, 60.0, 70.0];
const SAMPLES: u32 = 8;

fn to_rgba8(view: &PatchView) -> image::RgbaImage {
    image::RgbaImage::from_fn(view.width, view.height, |x, y| {
        let c = view.mean[(y * view.width + x) as usize];
        let [r, g, b] = c.map(|v| {
            (lean_core::srgb::from_linear(v.clamp(0.0, 1.0) as f64) * 255.0).round() as u8
        });
        image::Rgba([r, g, b, 255])
    })
}

/// One mode's interior RMSE, interior mean relative error and edge RMSE.
type Errors = (f64, f64, f64);

/// Each mode's [`Errors`] by name.
fn by_mode(modes: &[leansss::subsurface::ModeScatter], name: &str) -> Errors {
    modes
        .iter()
        .find(|x| x.mode == name)
        .map_or((f64::NAN, f64::NAN, f64::NAN), |x| {
            (x.interior.rmse, x.interior.mean_relative, x.edge.rmse)
        })
}

/// The modes' rows for both kernel spaces: `(name, on the surface, in pixels)`.
fn rows(
    surface: &[leansss::subsurface::ModeScatter],
    pixels: &[leansss::subsurface::ModeScatter],
) -> Vec<(&'static str, Errors, Errors)> {
    surface
        .iter()
        .map(|m| {
            let name = if m.mode == leansss::subsurface::NONE {
                "no scattering"
            } else {
                m.mode
            };
            (name, by_mode(surface, m.mode), by_mode(pixels, m.mode))
        })
        .collect()
}

/// A sheet of half-size panels, one row per entry.
fn sheet(rows: &[Vec<image::RgbaImage>], (w, h): (u32, u32)) -> image::RgbaImage {
    let cols = rows.iter().map(Vec::len).max().unwrap_or(0) as u32;
    let mut out = image::RgbaImage::new(w / 2 * cols, h / 2 * rows.len() as u32);
    for (j, row) in rows.iter().enumerate() {
        for (i, p) in row.iter().enumerate() {
            let small =
                image::imageops::resize(p, w / 2, h / 2, image::imageops::FilterType::Triangle);
            image::imageops::replace(
                &mut out,
                &small,
                (i as u32 * w / 2) as i64,
                (j as u32 * h / 2) as i64,
            );
        }
    }
    out
}

/// The modes with the specular off in both kernel spaces against `reference`, and the
/// C and LBB frames (surface kernels) for the panels.
fn both_spaces(
    gpu: &Gpu,
    renderer: &mut Renderer,
    scene: &lean_runtime::scene::Scene,
    reference: &PatchView,
) -> [Vec<leansss::subsurface::ModeScatter>; 2] {
    let mut out = [Vec::new(), Vec::new()];
    for (k, space) in [BlurSpace::Surface, BlurSpace::Screen]
        .into_iter()
        .enumerate()
    {
        let saved = renderer.settings.clone();
        renderer.settings.blur_space = space;
        out[k] = leansss::subsurface::compare_modes(gpu, renderer, scene, reference).unwrap();
        renderer.settings = saved;
    }
    out
}

fn panels(
    gpu: &Gpu,
    renderer: &mut Renderer,
    scene: &lean_runtime::scene::Scene,
    reference: &PatchView,
) -> Vec<image::RgbaImage> {
    let saved = renderer.settings.clone();
    renderer.settings.specular_color = glam::Vec3::ZERO;
    let mut out: Vec<image::RgbaImage> = [Mode::C, Mode::Lbb]
        .into_iter()
        .map(|m| renderer.render(gpu, scene, m).unwrap().image)
        .collect();
    renderer.settings = saved;
    out.push(to_rgba8(reference));
    out
}

/// The largest and root-mean-square difference of two views.
fn view_difference(a: &PatchView, b: &PatchView) -> (f64, f64) {
    let (mut sq, mut max, mut n) = (0.0f64, 0.0f64, 0usize);
    for (a, b) in a.mean.iter().zip(&b.mean) {
        for k in 0..3 {
            let d = (a[k].clamp(0.0, 1.0) - b[k].clamp(0.0, 1.0)) as f64;
            sq += d * d;
            max = max.max(d.abs());
            n += 1;
        }
    }
    ((sq / n as f64).sqrt(), max)
}

/// Measure, write docs/results/sss_patch.png and sss_curved.png, and return the section's
/// markdown.
pub fn section(gpu: &Gpu, assets: &Path, bake: &Path, img_dir: &Path) -> String {
    let (normal, color) = (
        assets.join("water_normals.png"),
        assets.join("spot_texture.png"),
    );
    let settings = Settings {
        sss_strength: Settings::default().sss_strength * SIZE.1 as f32 / 768.0,
        ..Settings::default()
    };
    let mut renderer = Renderer::new(gpu, SIZE.0, SIZE.1, settings.clone());
    let mut table = String::new();
    let mut bound = String::new();
    let mut patch_panels = Vec::new();
    let mut cpu_ms = Vec::new();
    // Each blur's interior RMSE over no scattering's, per tilt, in both spaces.
    let mut shares = [Vec::new(), Vec::new()];
    for tilt in TILTS_DEG {
        let bench = PatchBench::new(gpu, &normal, &color, bake, tilt.to_radians()).unwrap();
        let t = std::time::Instant::now();
        let reference = bench.reference(&settings, SIZE, SAMPLES);
        cpu_ms.push(t.elapsed().as_secs_f64() * 1e3);
        let [surface, pixels] = both_spaces(gpu, &mut renderer, &bench.scene, &reference);
        for (k, modes) in [&surface, &pixels].into_iter().enumerate() {
            let none = by_mode(modes, leansss::subsurface::NONE).0;
            shares[k].push(format!(
                "{tilt:.0} degrees: C {:.2}, LBB {:.2}",
                by_mode(modes, "C").0 / none,
                by_mode(modes, "LBB").0 / none
            ));
        }
        for (name, on, px) in rows(&surface, &pixels) {
            let _ = writeln!(
                table,
                "| {tilt:.0} | {name} | {:.4} | {:.4} | {:.3} | {:.4} | {:.4} |",
                on.0, px.0, on.1, on.2, px.2
            );
        }
        if tilt == 45.0 {
            let fine = bench.reference(&settings, SIZE, 2 * SAMPLES);
            let (rmse, max) = view_difference(&reference, &fine);
            let _ = write!(
                bound,
                "{SAMPLES}x{SAMPLES} against {}x{} samples a pixel at 45 degrees: RMSE {rmse:.1e}, largest difference {max:.1e}",
                2 * SAMPLES,
                2 * SAMPLES,
            );
            patch_panels = panels(gpu, &mut renderer, &bench.scene, &reference);
        }
    }
    sheet(&[patch_panels], SIZE)
        .save(img_dir.join("sss_patch.png"))
        .unwrap();
    let widest = settings.profile.widest_sigma() * settings.sss_strength as f64;

    let mut doc = String::new();
    let _ = writeln!(doc, "## Scattering against a surface reference\n");
    let _ = writeln!(
        doc,
        "The screen-space blurs against the diffusion profile applied where it is defined: on a flat square patch (`leansss::subsurface`), the water normal map and spot's light colour map with its dark patches (steps in albedo for the light to cross), one light up and to the left, specular off, {w}x{h}, sssStrength {:.2} (the thesis's 31.5 at 768 rows, scaled), the d'Eon skin profile (widest Gaussian {widest:.0} px). The reference lights every level-0 texel with its own normal, convolves that light with the whole profile (all six Gaussians, each integrated exactly over every texel) in millimetres on the surface, and views the result with {SAMPLES}x{SAMPLES} samples a pixel; the patch tilts back by 0 to 70 degrees, so that the screen's metric and the surface's part ever more. Its own error: {bound}; its CPU time {:.1} s a tilt (2 cores).\n",
        settings.sss_strength,
        cpu_ms.iter().sum::<f64>() / cpu_ms.len() as f64 / 1e3,
        w = SIZE.0,
        h = SIZE.1,
    );
    let _ = writeln!(
        doc,
        "What it can represent: light scattering along a flat surface, exactly for a sum of Gaussians. What it cannot: curvature (the next table's reference), light from beyond the patch (none enters at its edge, and what scatters out is lost, while the screen-space blurs renormalise over the pixels they keep), shadows and occlusion (the renderer has none either).\n"
    );
    let _ = writeln!(
        doc,
        "Each mode twice: with its kernels laid in millimetres on the surface (the default: scaled per pixel and axis by how far a pixel spans on the surface, docs/SHADERS.md, `blur`) and in pixels, isotropic on screen, as the thesis had them (`render --thesis-blur`). On the screen a tilted patch is compressed by the cosine of its tilt along one axis (a third at 70 degrees): kernels in pixels blur across that axis up to three times too far on the surface. Inside the patch, each blur's RMSE over that of no scattering at all (what is left of doing nothing), with kernels on the surface: {}; in pixels: {}.\n",
        shares[0].join("; "),
        shares[1].join("; ")
    );
    let _ = writeln!(
        doc,
        "| tilt (deg) | mode | interior RMSE, surface kernels | interior RMSE, pixel kernels | interior mean relative, surface | edge RMSE, surface | edge RMSE, pixels |\n|---|---|---|---|---|---|---|\n{table}"
    );
    let _ = writeln!(
        doc,
        "Interior: at least {} px inside the patch's outline; edge: 1-{} px inside it. Linear radiance of the displayed (0-1) values; mean relative = summed absolute difference over summed reference. *No scattering* is C's lighting unblurred: the error of doing nothing, against which a blur's is worth reading. With the specular off, C and LCB blur the same lit diffuse with the same kernel, so they coincide here; they differ in what LEAN does to the specular. At the edge, the reference loses the light that scatters off the patch (the skin profile's red reaches {widest:.0} px), where the screen-space blurs renormalise over the object's pixels: the edge rows measure that difference in what is computed, not a defect of either.\n\n![C, LBB and the surface reference at 45 degrees](results/sss_patch.png)\n\n*C | LBB | surface reference, tilted 45 degrees (half size).*\n",
        leansss::subsurface::INTERIOR_PX,
        leansss::subsurface::EDGE_PX
    );
    doc.push_str(&curved(
        gpu,
        &mut renderer,
        (&normal, &color),
        bake,
        img_dir,
    ));
    doc
}

/// The curved objects: the sphere always, the teapot where ../shared/data has it.
const CURVED_SAMPLES: u32 = 3;

fn curved(
    gpu: &Gpu,
    renderer: &mut Renderer,
    maps: (&Path, &Path),
    bake: &Path,
    img_dir: &Path,
) -> String {
    let teapot = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/models/teapot.obj");
    let mut objects = vec![("sphere", Mesh::sphere(48), 3.9f32)];
    if let Ok(mesh) = Mesh::load_obj(&teapot) {
        objects.push(("teapot", mesh, 2.5));
    }
    let settings = renderer.settings.clone();
    let (mut table, mut bound, mut timing) = (String::new(), Vec::new(), Vec::new());
    let mut panel_rows = Vec::new();
    let mut claims = Vec::new();
    for (name, mesh, distance) in objects {
        let bench = CurvedBench::new(gpu, mesh, maps, bake, distance).unwrap();
        let t = std::time::Instant::now();
        let reference = bench.reference(&settings, SIZE, CURVED_SAMPLES, 1);
        timing.push(format!("{name} {:.1} s", t.elapsed().as_secs_f64()));
        if name == "sphere" {
            for (what, finer) in [
                (
                    format!(
                        "{0}x{0} samples a pixel against {1}x{1}",
                        CURVED_SAMPLES,
                        2 * CURVED_SAMPLES
                    ),
                    bench.reference(&settings, SIZE, 2 * CURVED_SAMPLES, 1),
                ),
                (
                    "one light point a texel against 2x2".to_string(),
                    bench.reference(&settings, SIZE, CURVED_SAMPLES, 2),
                ),
            ] {
                let (rmse, max) = view_difference(&reference, &finer);
                bound.push(format!("{what}: RMSE {rmse:.1e}, largest {max:.1e}"));
            }
        }
        let [surface, pixels] = both_spaces(gpu, renderer, &bench.scene, &reference);
        let (c, lbb) = (by_mode(&surface, "C"), by_mode(&surface, "LBB"));
        claims.push(format!(
            "{name}: interior LBB {:.4} against C {:.4}, band LBB {:.4} against C {:.4}",
            lbb.0, c.0, lbb.2, c.2
        ));
        for (mode, on, px) in rows(&surface, &pixels) {
            let _ = writeln!(
                table,
                "| {name} | {mode} | {:.4} | {:.4} | {:.4} | {:.4} |",
                on.0, on.2, px.0, px.2
            );
        }
        panel_rows.push(panels(gpu, renderer, &bench.scene, &reference));
    }
    sheet(&panel_rows, SIZE)
        .save(img_dir.join("sss_curved.png"))
        .unwrap();
    format!(
        "### On curved objects\n\nThe same light, profile and frame on a sphere (`Mesh::sphere(48)`, the camera 3.9 radii from its centre) and on the thesis's teapot (2.5 radii; UVs generated, tiling the maps twice), against the profile applied between points of the mesh's surface over straight-line distance (`leansss::subsurface::curved`): every texel a triangle covers in UV space is a point of the surface, lit with its own normal and standing for its share of the triangle's area; each Gaussian sums those points' light, gathered into cubes a third of its width, out to 4 standard deviations; a CPU rasteriser finds the surface point each of {CURVED_SAMPLES}x{CURVED_SAMPLES} samples a pixel sees. Straight-line distance is an approximation it states: light diffuses along the surface (geodesic distance, which a chord shortens by under 1% at a quarter of the radius) and through thin parts (which it gives). Without scattering it is the GPU's supersampled frame of the sphere to 8e-4 (`without_scattering_the_curved_reference_is_the_gpus_supersampled_frame`), and on the flat patch it is the patch's exact reference to an RMSE of 3e-4 (`on_a_flat_patch_the_curved_reference_is_the_patchs`). Its own error on the sphere: {}. CPU time: {} (2 cores).\n\nInterior: at least {} px inside the outline; band: 1-{} px inside it, where the screen-space blurs meet what they do not see (the background, the far side of a limb, the body behind the handle). With kernels on the surface: {}.\n\n| object | mode | interior RMSE, surface kernels | band RMSE, surface | interior RMSE, pixel kernels | band RMSE, pixels |\n|---|---|---|---|---|---|\n{table}\n![C, LBB and the surface reference on the sphere and the teapot](results/sss_curved.png)\n\n*C | LBB | surface reference, surface kernels (half size).*\n",
        bound.join("; "),
        timing.join(", "),
        leansss::subsurface::INTERIOR_PX,
        leansss::subsurface::EDGE_PX,
        claims.join("; "),
    )
}
