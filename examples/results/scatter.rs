//! The "Scattering against a surface reference" section of docs/RESULTS.md: C, LCB and LBB
//! on a flat patch at three tilts against the diffusion profile applied on the surface
//! (`leansss::subsurface`), inside the patch and near its outline.

use std::fmt::Write as _;
use std::path::Path;

use lean_runtime::gpu::Gpu;
use lean_runtime::renderer::{Mode, Renderer, Settings};
use leansss::subsurface::{PatchBench, PatchView};

/// The frame, and the thesis's sssStrength scaled to its height (31.5 at 768 pixels), as the
/// render example does: the patch is then about 17 mm across.
const SIZE: (u32, u32) = (512, 384);
const TILTS_DEG: [f32; 3] = [0.0, 45.0, 70.0];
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

/// Measure, write docs/results/sss_patch.png, and return the section's markdown.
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
    let mut rows = String::new();
    let mut bound = String::new();
    let mut panels = Vec::new();
    let mut widest = 0.0;
    let mut cpu_ms = Vec::new();
    // Each blur's interior RMSE over no scattering's, per tilt.
    let mut shares = Vec::new();
    for tilt in TILTS_DEG {
        let bench = PatchBench::new(gpu, &normal, &color, bake, tilt.to_radians()).unwrap();
        let t = std::time::Instant::now();
        let reference = bench.reference(&settings, SIZE, SAMPLES);
        cpu_ms.push(t.elapsed().as_secs_f64() * 1e3);
        let m =
            leansss::subsurface::compare(gpu, &mut renderer, &bench, &reference, tilt.to_radians())
                .unwrap();
        widest = m.widest_sigma_px;
        let interior = |name: &str| {
            m.modes
                .iter()
                .find(|x| x.mode == name)
                .map_or(f64::NAN, |x| x.interior.rmse)
        };
        let none = interior(leansss::subsurface::NONE);
        shares.push(format!(
            "{tilt:.0} degrees: C {:.2}, LBB {:.2}",
            interior("C") / none,
            interior("LBB") / none
        ));
        for mode in &m.modes {
            let name = if mode.mode == leansss::subsurface::NONE {
                "no scattering"
            } else {
                mode.mode
            };
            let _ = writeln!(
                rows,
                "| {tilt:.0} | {name} | {:.4} | {:.3} | {:.4} | {:.3} |",
                mode.interior.rmse,
                mode.interior.mean_relative,
                mode.edge.rmse,
                mode.edge.mean_relative
            );
        }
        if tilt == 45.0 {
            // The reference's own sampling error: twice the samples along each axis.
            let fine = bench.reference(&settings, SIZE, 2 * SAMPLES);
            let (mut sq, mut max, mut n) = (0.0f64, 0.0f64, 0usize);
            for (a, b) in reference.mean.iter().zip(&fine.mean) {
                for k in 0..3 {
                    let d = (a[k].clamp(0.0, 1.0) - b[k].clamp(0.0, 1.0)) as f64;
                    sq += d * d;
                    max = max.max(d.abs());
                    n += 1;
                }
            }
            let _ = write!(
                bound,
                "{}x{} against {}x{} samples a pixel at 45 degrees: RMSE {:.1e}, largest difference {:.1e}",
                SAMPLES,
                SAMPLES,
                2 * SAMPLES,
                2 * SAMPLES,
                (sq / n as f64).sqrt(),
                max
            );
            renderer.settings.specular_color = glam::Vec3::ZERO;
            for mode in [Mode::C, Mode::Lbb] {
                panels.push(renderer.render(gpu, &bench.scene, mode).unwrap().image);
            }
            panels.push(to_rgba8(&reference));
        }
        renderer.settings = settings.clone();
    }
    let (w, h) = SIZE;
    let mut sheet = image::RgbaImage::new(w / 2 * 3, h / 2);
    for (i, p) in panels.iter().enumerate() {
        let small = image::imageops::resize(p, w / 2, h / 2, image::imageops::FilterType::Triangle);
        image::imageops::replace(&mut sheet, &small, (i as u32 * w / 2) as i64, 0);
    }
    sheet.save(img_dir.join("sss_patch.png")).unwrap();

    let mut doc = String::new();
    let _ = writeln!(doc, "## Scattering against a surface reference\n");
    let _ = writeln!(
        doc,
        "The screen-space blurs against the diffusion profile applied where it is defined: on a flat square patch (`leansss::subsurface`), the water normal map and spot's light colour map with its dark patches (steps in albedo for the light to cross), one light up and to the left, specular off, {w}x{h}, sssStrength {:.2} (the thesis's 31.5 at 768 rows, scaled), the d'Eon skin profile (widest Gaussian {widest:.0} px). The reference lights every level-0 texel with its own normal, convolves that light with the whole profile (all six Gaussians, each integrated exactly over every texel) in millimetres on the surface, and views the result with {SAMPLES}x{SAMPLES} samples a pixel; the patch tilts back by 0, 45 and 70 degrees, so that the screen's metric and the surface's part ever more. Its own error: {bound}; its CPU time {:.1} s a tilt (2 cores).\n",
        settings.sss_strength,
        cpu_ms.iter().sum::<f64>() / cpu_ms.len() as f64 / 1e3,
    );
    let _ = writeln!(
        doc,
        "What it can represent: light scattering along a flat surface, exactly for a sum of Gaussians. What it cannot: curvature (geodesic against screen distance on a curved object, light through thin parts), light from beyond the patch (none enters at its edge, and what scatters out is lost, while the screen-space blurs renormalise over the pixels they keep), shadows and occlusion (the renderer has none either).\n"
    );
    let _ = writeln!(
        doc,
        "Inside the patch, each blur's RMSE over that of no scattering at all (what is left of doing nothing): {}. On the screen a tilted patch is compressed by the cosine of its tilt along one axis (a third at 70 degrees) while the blurs stay isotropic in pixels, so they blur across that axis up to three times too far on the surface.\n",
        shares.join("; ")
    );
    let _ = writeln!(
        doc,
        "| tilt (deg) | mode | interior RMSE | interior mean relative | edge RMSE | edge mean relative |\n|---|---|---|---|---|---|\n{rows}"
    );
    let _ = writeln!(
        doc,
        "Interior: at least {} px inside the patch's outline; edge: 1-{} px inside it. Linear radiance of the displayed (0-1) values; mean relative = summed absolute difference over summed reference. *No scattering* is C's lighting unblurred: the error of doing nothing, against which a blur's is worth reading. With the specular off, C and LCB blur the same lit diffuse with the same kernel, so they coincide here; they differ in what LEAN does to the specular. At the edge, the reference loses the light that scatters off the patch (the skin profile's red reaches {widest:.0} px), where the screen-space blurs renormalise over the object's pixels: the edge rows measure that difference in what is computed, not a defect of either.\n\n![C, LBB and the surface reference at 45 degrees](results/sss_patch.png)\n\n*C | LBB | surface reference, tilted 45 degrees (half size).*\n",
        leansss::subsurface::INTERIOR_PX,
        leansss::subsurface::EDGE_PX
    );
    doc
}
