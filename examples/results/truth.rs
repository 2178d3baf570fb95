//! The "What a viewer sees" section of docs/RESULTS.md: every filtering method's specular
//! against the supersampled reference over a distance sweep, with shimmer under a drift
//! (`leansss::truth`), and the reference's own error bound.

use std::fmt::Write as _;
use std::path::Path;

use lean_runtime::gpu::Gpu;
use lean_runtime::reference::Sampling;
use lean_runtime::renderer::Settings;
use leansss::truth::{Bench, DistanceTruth, Method, Terms};
use plotters::prelude::*;

const FONT: &str = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";
const COLORS: [RGBColor; 4] = [
    RGBColor(200, 60, 40),
    RGBColor(230, 150, 30),
    RGBColor(30, 90, 200),
    RGBColor(40, 150, 80),
];
/// The sweep's frame: small enough for lavapipe to render a 16 x 16-sample reference at
/// every distance and drift frame in minutes.
const SIZE: (u32, u32) = (512, 384);
const DRIFT: usize = 8;

/// Measure, plot into `img_dir`, and return the section's markdown.
pub fn section(gpu: &Gpu, mesh: &Path, assets: &Path, bake: &Path, img_dir: &Path) -> String {
    let inputs = (
        mesh,
        &*assets.join("water_normals.png"),
        &*assets.join("Marble006_1K-JPG_Color.jpg"),
    );
    let opts = leansss::bake::bake::BakeOptions::default();
    let mut bench = Bench::new(gpu, inputs, bake, &opts, SIZE, Settings::default()).unwrap();
    let sampling = Sampling::default();
    let (h, tan) = (SIZE.1 as f64, (bench.lean.fov_y as f64 / 2.0).tan());

    // The reference's own error: the framing's distance, 16 x 16 against 32 x 32 samples.
    bench.set_terms(Terms::Specular);
    bench.set_distance(h as f32 / (h as f32 * tan as f32));
    let coarse = bench.reference(gpu, &sampling).unwrap();
    let fine = bench
        .reference(
            gpu,
            &Sampling {
                per_axis: 32,
                seed: 2,
            },
        )
        .unwrap();
    let (mut sq, mut max) = (0.0f64, 0.0f64);
    for (a, b) in coarse.mean.iter().zip(&fine.mean) {
        for k in 0..3 {
            let d = (a[k].clamp(0.0, 1.0) - b[k].clamp(0.0, 1.0)) as f64;
            sq += d * d;
            max = max.max(d.abs());
        }
    }
    let bound_rmse = (sq / (3 * coarse.mean.len()) as f64).sqrt();

    // From the object filling the frame's height down to 64 px across, sqrt(2) steps.
    let mut sweep: Vec<DistanceTruth> = Vec::new();
    let mut px = h;
    let mut images = None;
    while px >= 64.0 - 1e-9 {
        bench.set_distance((h / (px * tan)) as f32);
        let m = bench.measure(gpu, &sampling, DRIFT).unwrap();
        if images.is_none() {
            images = Some((m.reference.to_rgba8(), m.frames));
        }
        sweep.push(m.truth);
        px /= std::f64::consts::SQRT_2;
    }
    if let Some((reference, frames)) = images {
        reference.save(img_dir.join("spec_reference.png")).unwrap();
        for f in frames {
            f.image
                .save(img_dir.join(format!("spec_{}.png", f.method.name())))
                .unwrap();
        }
    }
    let plotted = plot(&sweep, img_dir).is_ok();
    markdown(
        gpu,
        &sweep,
        (coarse.samples, fine.samples, bound_rmse, max),
        plotted,
    )
}

fn markdown(
    gpu: &Gpu,
    sweep: &[DistanceTruth],
    (n, n4, bound_rmse, bound_max): (u32, u32, f64, f64),
    plotted: bool,
) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "## What a viewer sees: image error against a supersampled reference\n\n\
         Each method's specular alone (SSS off, albedo and background black, so that only the \
         normal filtering differs) against the reference of the same frame: {n} jittered samples \
         a pixel, each shading its own point from the level-0 normal map with the same BRDF \
         (`render --reference`, docs/SHADERS.md \"reference\"). {}x{}, adapter {}. Methods: naive \
         MIP-mapped normals, Toksvig, LEAN (the LCB/LBB lighting with the blur off), the \
         roughness layout (LEAN's variance baked into roughness). RMSE and mean relative error \
         (summed absolute difference over the summed reference) are over the object's pixels, \
         linear values clamped to the display's 0..1; shimmer is the mean frame-to-frame change \
         over {DRIFT} frames of a 1/8-pixel camera drift, over the reference's own change.\n",
        SIZE.0,
        SIZE.1,
        gpu.describe()
    );
    let _ = writeln!(
        s,
        "The reference's own error: against {n4} samples a pixel at the first distance, RMSE \
         {bound_rmse:.1e}, largest difference {bound_max:.4}. The modes' 8-bit output adds a \
         floor of RMSE {:.4} (the reference's own 8-bit image against its float mean).\n",
        sweep.first().map_or(0.0, |t| t.quantisation.rmse)
    );
    let _ = writeln!(
        s,
        "| object px | texels a pixel | naive RMSE | Toksvig | LEAN | roughness | naive mean rel. | Toksvig | LEAN | roughness | naive shimmer | Toksvig | LEAN | roughness |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for t in sweep {
        let col = |f: &dyn Fn(&leansss::truth::MethodTruth) -> f64| {
            t.methods
                .iter()
                .map(|m| format!("{:.4}", f(m)))
                .collect::<Vec<_>>()
                .join(" | ")
        };
        let _ = writeln!(
            s,
            "| {:.0} | {:.2} | {} | {} | {} |",
            t.object_px,
            t.texels_per_pixel,
            col(&|m| m.error.rmse),
            col(&|m| m.error.mean_relative),
            col(&|m| m.shimmer.unwrap_or(f64::NAN)),
        );
    }
    // The targets, measured rather than assumed.
    let past4: Vec<&DistanceTruth> = sweep.iter().filter(|t| t.texels_per_pixel > 4.0).collect();
    let ratio = |t: &DistanceTruth, f: &dyn Fn(&leansss::truth::MethodTruth) -> f64| {
        let get = |m: Method| f(t.methods.iter().find(|x| x.method == m.name()).unwrap());
        get(Method::Lean) / get(Method::Naive).max(1e-12)
    };
    let err: Vec<String> = past4
        .iter()
        .map(|t| format!("{:.2}", ratio(t, &|m| m.error.rmse)))
        .collect();
    let shim: Vec<String> = past4
        .iter()
        .map(|t| format!("{:.2}", ratio(t, &|m| m.shimmer.unwrap_or(f64::NAN))))
        .collect();
    let _ = writeln!(
        s,
        "\nTargets (issue 15), past 4 texels a pixel: LEAN's RMSE over naive's at most 0.5, \
         measured {}; LEAN's shimmer over naive's at most 0.25, measured {}.\n",
        if err.is_empty() {
            "(no distance past 4 texels)".to_string()
        } else {
            err.join(", ")
        },
        if shim.is_empty() {
            "-".to_string()
        } else {
            shim.join(", ")
        },
    );
    if plotted {
        let _ = writeln!(
            s,
            "![error against distance](results/truth_error.png) ![frame time against error](results/truth_speed.png)\n\n\
             Images at the first distance: ![reference](results/spec_reference.png) ![naive](results/spec_naive.png) ![Toksvig](results/spec_toksvig.png) ![LEAN](results/spec_lean.png) ![roughness](results/spec_roughness.png)\n"
        );
    }
    s
}

fn plot(sweep: &[DistanceTruth], dir: &Path) -> Result<(), Box<dyn std::error::Error>> {
    let bytes = std::fs::read(FONT)?;
    let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
    plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).map_err(|_| "font")?;
    let path = dir.join("truth_error.png");
    let root = BitMapBackend::new(&path, (720, 420)).into_drawing_area();
    root.fill(&WHITE)?;
    let xmax = sweep.iter().map(|t| t.texels_per_pixel).fold(1.0, f64::max) * 1.1;
    let xmin = sweep
        .iter()
        .map(|t| t.texels_per_pixel)
        .fold(xmax, f64::min)
        * 0.9;
    let ymax = sweep
        .iter()
        .flat_map(|t| t.methods.iter().map(|m| m.error.rmse))
        .fold(1e-4, f64::max)
        * 1.1;
    let mut chart = ChartBuilder::on(&root)
        .caption("specular RMSE against the reference", ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(56)
        .build_cartesian_2d((xmin..xmax).log_scale(), 0.0..ymax)?;
    chart
        .configure_mesh()
        .x_desc("texels a pixel")
        .y_desc("RMSE")
        .draw()?;
    for (k, color) in COLORS.iter().enumerate() {
        let name = Method::ALL[k].name();
        chart
            .draw_series(LineSeries::new(
                sweep
                    .iter()
                    .map(|t| (t.texels_per_pixel, t.methods[k].error.rmse)),
                color.stroke_width(2),
            ))?
            .label(name)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
            });
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    root.present()?;

    // Frame time against the error averaged over the sweep, per method.
    let path = dir.join("truth_speed.png");
    let root = BitMapBackend::new(&path, (720, 420)).into_drawing_area();
    root.fill(&WHITE)?;
    let n = sweep.len().max(1) as f64;
    let points: Vec<(String, f64, f64)> = (0..4)
        .map(|k| {
            (
                Method::ALL[k].name().to_string(),
                sweep.iter().map(|t| t.methods[k].gpu_ms).sum::<f64>() / n,
                sweep.iter().map(|t| t.methods[k].error.rmse).sum::<f64>() / n,
            )
        })
        .collect();
    let xmax = points.iter().map(|p| p.1).fold(1e-3, f64::max) * 1.2;
    let ymax = points.iter().map(|p| p.2).fold(1e-4, f64::max) * 1.2;
    let mut chart = ChartBuilder::on(&root)
        .caption("frame time against image error", ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(56)
        .build_cartesian_2d(0.0..xmax, 0.0..ymax)?;
    chart
        .configure_mesh()
        .x_desc("frame GPU ms (mean over the sweep)")
        .y_desc("specular RMSE (mean over the sweep)")
        .draw()?;
    for ((name, ms, err), color) in points.iter().zip(COLORS) {
        chart.draw_series(std::iter::once(Circle::new((*ms, *err), 6, color.filled())))?;
        chart.draw_series(std::iter::once(Text::new(
            name.clone(),
            (*ms, *err),
            ("sans-serif", 14),
        )))?;
    }
    root.present()?;
    Ok(())
}
