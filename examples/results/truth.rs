//! The "What a viewer sees" section of docs/RESULTS.md: every filtering method's specular
//! against the supersampled reference over a distance sweep, on three scenes (the showcase,
//! the thesis's, and a torus with the grooved map that nothing was tuned on), over the
//! interior and the silhouette band, with shimmer and flicker under a drift
//! (`leansss::truth`), the reference's own error bound, and docs/results/truth.json.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use lean_runtime::gpu::Gpu;
use lean_runtime::reference::Sampling;
use lean_runtime::renderer::Settings;
use lean_runtime::scene::Stage;
use leansss::truth::{BAND_PX, Bench, DistanceTruth, Method, MethodTruth, Terms};
use plotters::prelude::*;

const COLORS: [RGBColor; 6] = [
    RGBColor(200, 60, 40),
    RGBColor(230, 150, 30),
    RGBColor(30, 90, 200),
    RGBColor(150, 150, 150),
    RGBColor(40, 150, 80),
    RGBColor(120, 60, 160),
];
/// The sweep's frame: small enough for lavapipe to render a 16 x 16-sample reference at
/// every distance and drift frame in minutes.
const SIZE: (u32, u32) = (512, 384);
const DRIFT: usize = 8;

/// One scene of the sweep.
struct SweepScene {
    key: &'static str,
    title: &'static str,
    stage: Stage,
    mesh: PathBuf,
    normal: PathBuf,
    color: PathBuf,
}

/// The sweep's scenes.
fn scenes(assets: &Path, thesis_mesh: &Path) -> [SweepScene; 3] {
    [
        SweepScene {
            key: "showcase",
            title: "Showcase: spot, the water map",
            stage: Stage::Showcase,
            mesh: assets.join("spot.obj"),
            normal: assets.join("water_normals.png"),
            color: assets.join("spot_texture.png"),
        },
        SweepScene {
            key: "thesis",
            title: "Thesis scene: the water map on the thesis's mesh",
            stage: Stage::Thesis,
            mesh: thesis_mesh.to_path_buf(),
            normal: assets.join("water_normals.png"),
            color: assets.join("Marble006_1K-JPG_Color.jpg"),
        },
        SweepScene {
            key: "grooves",
            title: "Not tuned on: the grooved map on a torus",
            stage: Stage::Showcase,
            mesh: assets.join("torus.obj"),
            normal: assets.join("grooves_normals.png"),
            color: assets.join("spot_texture.png"),
        },
    ]
}

/// One scene's measurements.
#[derive(serde::Serialize)]
struct SceneTruth {
    scene: &'static str,
    /// Specular alone, every method, over the distance sweep.
    sweep: Vec<DistanceTruth>,
    /// The lit frame (diffuse and specular, scattering off) at the same distances.
    lit: Vec<DistanceTruth>,
}

/// Measure, plot into `img_dir`, write truth.json there, and return the section's markdown.
pub fn section(
    gpu: &Gpu,
    assets: &Path,
    thesis_mesh: &Path,
    bake: &Path,
    img_dir: &Path,
) -> String {
    let scenes = scenes(assets, thesis_mesh);
    let mut s = String::new();
    let mut all = Vec::new();
    let mut bound = None;
    for scene in &scenes {
        let (sweep, lit) = sweep_scene(scene, bake, img_dir, &mut bound);
        let _ = plot_error(scene, &sweep, img_dir);
        all.push(SceneTruth {
            scene: scene.key,
            sweep,
            lit,
        });
    }
    let (n, n4, bound_rmse, bound_max) = bound.unwrap_or((0, 0, 0.0, 0.0));
    let _ = writeln!(
        s,
        "## What a viewer sees: image error against a supersampled reference\n\n\
         Each method's specular alone (SSS off, albedo and background black, so that only the \
         normal filtering differs) against the reference of the same frame: {n} jittered samples \
         a pixel over the pixel's square (a box filter), each shading its own point from the \
         bilinearly interpolated level-0 normal map with the same BRDF (`render --reference`, \
         docs/SHADERS.md \"reference\"). {}x{}, adapter {}. Methods: naive MIP-mapped normals and \
         Toksvig as engines ship them; the roughness layout (LEAN's variance baked into a \
         roughness map) with Tokuyoshi & Kaplanyan's curvature term as engines add it; the \
         thesis's LEAN (trilinear moments, `render --thesis-lean`); LEAN, the default path, with \
         the variance the pixel sees (SPEC section 9, docs/SHADERS.md \"The variance a pixel \
         sees\"); and, as a bound rather than a method to ship, LEAN's lobe given the \
         footprint's exact moments (up to {} x {} level-0 taps over the pixel's square, each \
         the interpolated surface's own slope, `PixelTerms::exact`): the error LEAN keeps above \
         it is its fetch's, the error both share is the single lobe's. RMSE over the object's interior (its coverage eroded by {BAND_PX} px) and over \
         the silhouette band (the rest), where coverage, which no normal filter fixes, \
         dominates; linear values clamped to the display's 0..1. Shimmer: the mean \
         frame-to-frame change over {DRIFT} frames of a 1/8-pixel camera drift, over the \
         reference's own (1 is the truth's motion). Flicker: the same change of the error (the \
         image minus the reference), over the reference's change (0 is none); its floor for an \
         8-bit image is the reference's own rounding's flicker, reported beside the targets. \
         Both over the interior. The lit frame: the same methods with the diffuse term and \
         the light as `render` draws them (scattering off, `lit_*.png` of `render \
         --reference`), against the reference's lit frame; the diffuse's shading normal comes \
         from each method's own fetch.\n",
        SIZE.0,
        SIZE.1,
        gpu.describe(),
        leansss::truth::EXACT_TAPS,
        leansss::truth::EXACT_TAPS,
    );
    let _ = writeln!(
        s,
        "The reference's own error: against {n4} samples a pixel at the showcase's first \
         distance, RMSE {bound_rmse:.1e}, largest difference {bound_max:.4}. The modes' 8-bit \
         output adds a floor of RMSE {:.4} (the reference's own 8-bit image against its float \
         mean). Every figure here is in `docs/results/truth.json`.\n",
        all[0].sweep.first().map_or(0.0, |t| t.quantisation.rmse)
    );
    for (scene, truth) in scenes.iter().zip(&all) {
        let _ = writeln!(s, "{}", scene_markdown(scene, &truth.sweep, &truth.lit));
    }
    let _ = plot_speed(&all[0].sweep, img_dir);
    let _ = writeln!(
        s,
        "![frame time against error](results/truth_speed.png)\n\n\
         The grooved torus at {} texels a pixel (specular; reference, Toksvig, roughness layout, \
         LEAN): ![reference](results/spec_grooves_reference.png) \
         ![Toksvig](results/spec_grooves_toksvig.png) \
         ![roughness](results/spec_grooves_roughness.png) ![LEAN](results/spec_grooves_lean.png)\n",
        all[2]
            .sweep
            .iter()
            .min_by(|a, b| {
                (a.texels_per_pixel - 6.0)
                    .abs()
                    .total_cmp(&(b.texels_per_pixel - 6.0).abs())
            })
            .map_or("-".to_string(), |t| format!("{:.1}", t.texels_per_pixel))
    );
    let _ = std::fs::write(
        img_dir.join("truth.json"),
        serde_json::to_string_pretty(&all).unwrap_or_default(),
    );
    s
}

/// The hidden flag that runs one point of the sweep in a child process:
/// `results --truth-point SCENE PX DIR [--bound]`. lavapipe (Mesa 22.3) keeps about 1.4 MB
/// for every draw of the reference's shader that a process makes (docs/SHADERS.md "Memory
/// over frames"), and a scene's sweep draws the mesh some 18 000 times: one process a point
/// keeps each under 4 GB.
pub const POINT_FLAG: &str = "--truth-point";

/// What a child process measured at one point.
#[derive(serde::Serialize, serde::Deserialize)]
struct Point {
    truth: DistanceTruth,
    /// The lit frame's (no drift: its error alone).
    lit: DistanceTruth,
    /// The reference's own error, `(samples, finer samples, RMSE, largest difference)`.
    bound: Option<(u32, u32, f64, f64)>,
}

/// The sweep of one scene: from the object twice the frame's height (magnified) down to
/// 64 px across, sqrt(2) steps, each point in its own process. Keeps the specular images at
/// the distance nearest 6 texels a pixel; the first scene's first point also bounds the
/// reference's own error.
fn sweep_scene(
    scene: &SweepScene,
    bake: &Path,
    img_dir: &Path,
    bound: &mut Option<(u32, u32, f64, f64)>,
) -> (Vec<DistanceTruth>, Vec<DistanceTruth>) {
    let mut sweep: Vec<DistanceTruth> = Vec::new();
    let mut lit: Vec<DistanceTruth> = Vec::new();
    let mut best: Option<(f64, PathBuf)> = None;
    let mut px = 2.0 * SIZE.1 as f64;
    let mut k = 0;
    while px >= 64.0 - 1e-9 {
        let dir = bake.join(format!("{}-{k}", scene.key));
        std::fs::create_dir_all(&dir).unwrap();
        let mut child = std::process::Command::new(std::env::current_exe().unwrap());
        child
            .args([POINT_FLAG, scene.key, &px.to_string()])
            .arg(&dir);
        if bound.is_none() {
            child.arg("--bound");
        }
        let status = child.status().expect("run the sweep's child process");
        assert!(
            status.success(),
            "{}: the point at {px} px failed",
            scene.key
        );
        let point: Point =
            serde_json::from_slice(&std::fs::read(dir.join("point.json")).unwrap()).unwrap();
        if point.bound.is_some() {
            *bound = point.bound;
        }
        let off = (point.truth.texels_per_pixel - 6.0).abs();
        if best.as_ref().is_none_or(|(o, _)| off < *o) {
            best = Some((off, dir.clone()));
        }
        sweep.push(point.truth);
        lit.push(point.lit);
        px /= std::f64::consts::SQRT_2;
        k += 1;
    }
    if let Some((_, dir)) = best {
        let key = scene.key;
        let names = std::iter::once("reference").chain(Method::ALL.iter().map(|m| m.name()));
        for name in names {
            std::fs::copy(
                dir.join(format!("spec_{name}.png")),
                img_dir.join(format!("spec_{key}_{name}.png")),
            )
            .unwrap();
        }
    }
    (sweep, lit)
}

/// The child process of [`POINT_FLAG`]: measure `scene` with the object `px` pixels across,
/// write `point.json` and the specular images into `dir`.
pub fn point_main(args: &[String]) -> Result<(), Box<dyn std::error::Error>> {
    let [key, px, dir, ..] = args else {
        return Err(format!("{POINT_FLAG} SCENE PX DIR [--bound]").into());
    };
    let (px, dir): (f64, PathBuf) = (px.parse()?, dir.into());
    let assets = Path::new(super::ROOT).join("examples/assets");
    let (thesis_mesh, _) = super::scenes::dressing(Stage::Thesis);
    let scene = scenes(&assets, &thesis_mesh)
        .into_iter()
        .find(|s| s.key == key)
        .ok_or_else(|| format!("no scene {key}"))?;
    let gpu = Gpu::new()?;
    let inputs = (&*scene.mesh, &*scene.normal, &*scene.color);
    let opts = leansss::bake::bake::BakeOptions::default();
    let mut bench = Bench::new(&gpu, inputs, &dir, &opts, SIZE, Settings::default())?;
    bench.set_stage(scene.stage);
    bench.set_terms(Terms::Specular);
    let tan = (bench.lean.fov_y as f64 / 2.0).tan();
    bench.set_distance((SIZE.1 as f64 / (px * tan)) as f32);
    let sampling = Sampling::default();
    let bound = args
        .iter()
        .any(|a| a == "--bound")
        .then(|| reference_bound(&gpu, &mut bench, &sampling));
    let m = bench.measure(&gpu, &sampling, DRIFT)?;
    m.reference
        .to_rgba8()
        .save(dir.join("spec_reference.png"))?;
    for f in &m.frames {
        f.image
            .save(dir.join(format!("spec_{}.png", f.method.name())))?;
    }
    bench.set_terms(Terms::Lit);
    let lit = bench.measure(&gpu, &sampling, 1)?.truth;
    let point = Point {
        truth: m.truth,
        lit,
        bound,
    };
    std::fs::write(dir.join("point.json"), serde_json::to_vec(&point)?)?;
    Ok(())
}

/// The reference at the current camera, `n x n` against `2n x 2n` samples a pixel.
fn reference_bound(gpu: &Gpu, bench: &mut Bench, sampling: &Sampling) -> (u32, u32, f64, f64) {
    let coarse = bench.reference(gpu, sampling).unwrap();
    let finer = Sampling {
        per_axis: 2 * sampling.per_axis,
        seed: sampling.seed + 1,
    };
    let fine = bench.reference(gpu, &finer).unwrap();
    let (mut sq, mut max) = (0.0f64, 0.0f64);
    for (a, b) in coarse.mean.iter().zip(&fine.mean) {
        for k in 0..3 {
            let d = (a[k].clamp(0.0, 1.0) - b[k].clamp(0.0, 1.0)) as f64;
            sq += d * d;
            max = max.max(d.abs());
        }
    }
    let rmse = (sq / (3 * coarse.mean.len()) as f64).sqrt();
    (coarse.samples, fine.samples, rmse, max)
}

/// The methods in table order.
const ORDER: [Method; 6] = [
    Method::Naive,
    Method::Toksvig,
    Method::Roughness,
    Method::LeanThesis,
    Method::Lean,
    Method::LeanExact,
];

fn get(t: &DistanceTruth, m: Method) -> &MethodTruth {
    t.methods.iter().find(|x| x.method == m.name()).unwrap()
}

fn header(what: &str) -> String {
    format!(
        "| object px | texels a pixel | {what}: naive | Toksvig | roughness | thesis LEAN | LEAN | LEAN, exact footprint |"
    )
}

fn scene_markdown(scene: &SweepScene, sweep: &[DistanceTruth], lit: &[DistanceTruth]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "### {}\n\n`{}`, `{}`. ![error against distance](results/truth_error_{}.png)\n",
        scene.title,
        scene.mesh.file_name().unwrap().to_string_lossy(),
        scene.normal.file_name().unwrap().to_string_lossy(),
        scene.key
    );
    let table =
        |s: &mut String, what: &str, f: &dyn Fn(&MethodTruth) -> f64| table_of(s, sweep, what, f);
    table(&mut s, "interior RMSE", &|m| m.interior.rmse);
    table(&mut s, "silhouette band RMSE", &|m| m.band.rmse);
    table(&mut s, "flicker", &|m| m.flicker.unwrap_or(f64::NAN));
    table(&mut s, "shimmer", &|m| m.shimmer.unwrap_or(f64::NAN));
    let _ = writeln!(s, "{}", targets(scene, sweep));
    table_of(&mut s, lit, "lit frame, interior RMSE", &|m| {
        m.interior.rmse
    });
    let _ = writeln!(
        s,
        "The lit frame from 3 texels a pixel, LEAN's interior RMSE over naive's: {}; over the \
         roughness layout's: {}.\n",
        lean_ratios(lit, &minified, Method::Naive, &|m| m.interior.rmse),
        lean_ratios(lit, &minified, Method::Roughness, &|m| m.interior.rmse)
    );
    s
}

/// One row a distance, one column a method.
fn table_of(s: &mut String, sweep: &[DistanceTruth], what: &str, f: &dyn Fn(&MethodTruth) -> f64) {
    let _ = writeln!(s, "{}\n|---|---|---|---|---|---|---|---|", header(what));
    for t in sweep {
        let cols: Vec<String> = ORDER
            .iter()
            .map(|m| format!("{:.4}", f(get(t, *m))))
            .collect();
        let _ = writeln!(
            s,
            "| {:.0} | {:.2} | {} |",
            t.object_px,
            t.texels_per_pixel,
            cols.join(" | ")
        );
    }
    let _ = writeln!(s);
}

/// Where a pixel covers 3 texels or more (the "minified").
fn minified(t: &DistanceTruth) -> bool {
    t.texels_per_pixel >= 3.0
}

/// LEAN's `f` over `over`'s at the points `pick` keeps, in sweep order ("-" for none).
fn lean_ratios(
    sweep: &[DistanceTruth],
    pick: &dyn Fn(&DistanceTruth) -> bool,
    over: Method,
    f: &dyn Fn(&MethodTruth) -> f64,
) -> String {
    ratio_list(sweep, pick, &|t| {
        f(get(t, Method::Lean)) / f(get(t, over)).max(1e-12)
    })
}

/// `ratio` at each point `pick` keeps, two decimals, in sweep order ("-" for none).
fn ratio_list(
    sweep: &[DistanceTruth],
    pick: &dyn Fn(&DistanceTruth) -> bool,
    ratio: &dyn Fn(&DistanceTruth) -> f64,
) -> String {
    let v: Vec<String> = sweep
        .iter()
        .filter(|t| pick(t))
        .map(|t| format!("{:.2}", ratio(t)))
        .collect();
    if v.is_empty() {
        "-".to_string()
    } else {
        v.join(", ")
    }
}

/// The targets, measured rather than assumed: LEAN's ratios over the others'.
fn targets(scene: &SweepScene, sweep: &[DistanceTruth]) -> String {
    let ratios =
        |pick: &dyn Fn(&DistanceTruth) -> bool, over: Method, f: &dyn Fn(&MethodTruth) -> f64| {
            lean_ratios(sweep, pick, over, f)
        };
    // The reference's own rounding's flicker over naive's.
    let floor_ratio = |t: &DistanceTruth| {
        let naive = get(t, Method::Naive).flicker.unwrap_or(f64::NAN);
        t.quantisation_flicker.unwrap_or(f64::NAN) / naive.max(1e-12)
    };
    let magnified = |t: &DistanceTruth| t.texels_per_pixel < 1.0;
    let rmse = |m: &MethodTruth| m.interior.rmse;
    let mut lines = vec![
        format!(
            "From 3 texels a pixel, LEAN's interior RMSE over naive's (target at most 0.5): {}",
            ratios(&minified, Method::Naive, &rmse)
        ),
        format!(
            "over the roughness layout's: {}; over Toksvig's: {}",
            ratios(&minified, Method::Roughness, &rmse),
            ratios(&minified, Method::Toksvig, &rmse)
        ),
        format!(
            "flicker over naive's (target at most 0.25): {}; shimmer over naive's: {}",
            ratios(&minified, Method::Naive, &|m| m.flicker.unwrap_or(f64::NAN)),
            ratios(&minified, Method::Naive, &|m| m.shimmer.unwrap_or(f64::NAN))
        ),
        format!(
            "the 8-bit floor of flicker (the reference's own rounding) over naive's flicker: {}",
            ratio_list(sweep, &minified, &floor_ratio)
        ),
        format!(
            "over the exact footprint's (the bound of any fetch): interior RMSE {}, flicker {}",
            ratios(&minified, Method::LeanExact, &rmse),
            ratios(&minified, Method::LeanExact, &|m| m
                .flicker
                .unwrap_or(f64::NAN))
        ),
    ];
    if sweep.iter().any(magnified) {
        lines.push(format!(
            "Magnified (under a texel a pixel), LEAN's interior RMSE over naive's (target at most 1.05): {}",
            ratios(&magnified, Method::Naive, &rmse)
        ));
    }
    let _ = scene;
    format!("{}.\n", lines.join(";\n"))
}

fn plot_error(
    scene: &SweepScene,
    sweep: &[DistanceTruth],
    dir: &Path,
) -> Result<(), Box<dyn std::error::Error>> {
    super::font::sans()?;
    let path = dir.join(format!("truth_error_{}.png", scene.key));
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
        .flat_map(|t| t.methods.iter().map(|m| m.interior.rmse))
        .fold(1e-4, f64::max)
        * 1.1;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!("{}: interior specular RMSE", scene.key),
            ("sans-serif", 18),
        )
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(56)
        .build_cartesian_2d((xmin..xmax).log_scale(), 0.0..ymax)?;
    chart
        .configure_mesh()
        .x_desc("texels a pixel")
        .y_desc("RMSE")
        .draw()?;
    for (m, color) in ORDER.iter().zip(COLORS.iter()) {
        chart
            .draw_series(LineSeries::new(
                sweep
                    .iter()
                    .map(|t| (t.texels_per_pixel, get(t, *m).interior.rmse)),
                color.stroke_width(2),
            ))?
            .label(m.name())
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
    Ok(())
}

/// Frame time against the error averaged over the showcase's sweep, per method.
fn plot_speed(sweep: &[DistanceTruth], dir: &Path) -> Result<(), Box<dyn std::error::Error>> {
    super::font::sans()?;
    let path = dir.join("truth_speed.png");
    let root = BitMapBackend::new(&path, (720, 420)).into_drawing_area();
    root.fill(&WHITE)?;
    let n = sweep.len().max(1) as f64;
    let points: Vec<(String, f64, f64)> = ORDER
        .iter()
        .map(|m| {
            (
                m.name().to_string(),
                sweep.iter().map(|t| get(t, *m).gpu_ms).sum::<f64>() / n,
                sweep.iter().map(|t| get(t, *m).interior.rmse).sum::<f64>() / n,
            )
        })
        .collect();
    let xmax = points.iter().map(|p| p.1).fold(1e-3, f64::max) * 1.2;
    let ymax = points.iter().map(|p| p.2).fold(1e-4, f64::max) * 1.2;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "showcase: frame time against image error",
            ("sans-serif", 18),
        )
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(56)
        .build_cartesian_2d(0.0..xmax, 0.0..ymax)?;
    chart
        .configure_mesh()
        .x_desc("frame GPU ms (mean over the sweep)")
        .y_desc("interior specular RMSE (mean over the sweep)")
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
