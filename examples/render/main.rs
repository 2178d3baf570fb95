//! Render the example scene in the three modes of the thesis (C, LCB, LBB), headless:
//!
//! ```sh
//! cargo run --release --example render -- --out out/
//! ```
//!
//! The default scene (`--scene showcase`) is the public-domain spot cow with its own light
//! colour map and the shipped MIT/Apache water normal map, seen three-quarter from the front
//! and lit by one key light with little ambient, so that the highlight and the profile's red
//! scattering at the terminator show in every mode (`lean_runtime::scene::Stage`).
//! `--scene thesis` is the thesis's: the Newell teapot (read from ../shared/data, whose copy
//! has no verified licence and is not shipped; spot stands in without it), the CC0 black
//! marble colour map, its camera and light. Neither scene has a tone curve: linear radiance
//! is clamped to [0, 1] and stored as sRGB (exposure 1), so image errors are measured on the
//! values shown. Bakes the normal map with the project's own baker, renders each mode, and
//! writes
//! `c.png`, `lcb.png`, `lbb.png`, `diff_c_lbb.png`, `diff_lcb_lbb.png`, `mask.png` and
//! `timings.json` (medians over `--frames` frames after one warm-up frame). `--layout clean`
//! or `--layout roughness` bakes and renders the other layouts instead of the pair.
//!
//! `--reference` also writes `compare.png` (C | LCB | LBB | reference, labelled, with 4x
//! insets of a silhouette and the brightest highlight, and each mode's difference from the
//! reference) and renders the supersampled ground truth of the same frame (SSS off;
//! `--reference-samples N`: N x N jittered samples a pixel, default 16) as `reference.png`
//! and linear `reference.exr`, and every filtering method with SSS off (naive MIP-mapped
//! normals, Toksvig, LEAN, the thesis's LEAN, the roughness layout) as `spec_<method>.png` and
//! side by side, cropped to the object, as `spec_compare.png`, with their RMSE and mean
//! relative error (over the interior and the silhouette band) in `truth.json`
//! (`leansss::truth`). `--drift N` adds their
//! shimmer over N frames of a 1/8-pixel camera drift, relative to the reference's own;
//! `--sweep` measures from the object filling the frame down to 64 pixels across;
//! `--reference-check` renders the reference again with four times the samples and records
//! how far the two differ. `--distance`, `--background R,G,B` (sRGB) and `--size` set the
//! frame.

#[path = "../common/args.rs"]
mod args;
mod compare;
#[path = "../common/font.rs"]
mod font;
#[path = "../common/scenes.rs"]
mod scenes;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::{Parser, ValueEnum};
use lean_core::profile::Profile;
use lean_runtime::gpu::Gpu;
use lean_runtime::reference::{ReferenceImage, Sampling};
use lean_runtime::renderer::{BlurSpace, Mode, PixelTerms, Renderer, Settings};
use lean_runtime::scene::Stage;
use leansss::truth::{Bench, DistanceTruth, Method, Terms};
use serde::Serialize;

#[derive(Parser)]
#[command(about = "Render the leansss example scene in modes C, LCB and LBB")]
struct Args {
    /// Output folder.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// How the scene is posed, lit and dressed.
    #[arg(long, value_enum, default_value_t = SceneArg::Showcase)]
    scene: SceneArg,
    /// OBJ mesh (default: spot.obj; with --scene thesis the teapot from
    /// ../shared/data/models/teapot.obj when present).
    #[arg(long)]
    mesh: Option<PathBuf>,
    /// Normal map, baked to LEAN with leanbake first.
    #[arg(long)]
    normal: Option<PathBuf>,
    /// Colour map (default: spot's own; with --scene thesis the black marble).
    #[arg(long)]
    color: Option<PathBuf>,
    /// Render size WxH.
    #[arg(long, default_value = "1024x768")]
    size: String,
    #[arg(long, value_enum, default_value_t = ModeArg::All)]
    mode: ModeArg,
    #[arg(long, value_enum, default_value_t = ProfileArg::Skin)]
    profile: ProfileArg,
    /// Pixels per mm of the profile (thesis sssStrength; default: the thesis's 31.5 at a
    /// 768-pixel-high frame, scaled with the frame's height, so that the object's size in
    /// millimetres, and so how far light scatters across it, stays the same at every size).
    #[arg(long)]
    sss_strength: Option<f32>,
    /// Depth sensitivity of the bilateral blur.
    #[arg(long, default_value_t = 10.0)]
    sensitivity: f32,
    /// Frames timed per mode (after one warm-up frame).
    #[arg(long, default_value_t = 20)]
    frames: usize,
    /// Full microfacet BRDF instead of the thesis's.
    #[arg(long)]
    microfacet: bool,
    /// What the normal map is baked to: the LEAN pair, CLEAN's one texture, or the roughness
    /// layout's normal and roughness textures (its base roughness matches the renderer's
    /// base specular power). Every mode renders every layout.
    #[arg(long, value_enum, default_value_t = LayoutArg::Lean)]
    layout: LayoutArg,
    /// The bake's format, as `leanbake --format` takes it (rgba16f, rgba32f, rgba16, rgba8,
    /// bc: BC6H for --layout clean, BC5 + BC4 for --layout roughness).
    #[arg(long, default_value = "rgba16f")]
    format: String,
    /// Also render the supersampled ground truth (reference.png, reference.exr, truth.json).
    #[arg(long)]
    reference: bool,
    /// The reference's samples per pixel along each axis (N x N in all).
    #[arg(long, default_value_t = 16, value_parser = clap::value_parser!(u32).range(1..=64))]
    reference_samples: u32,
    /// Bound the reference's own error: render it again with 2N x 2N samples and record the
    /// difference in truth.json.
    #[arg(long, requires = "reference")]
    reference_check: bool,
    /// Camera distance from the object's centre (its radius is 1; default: the framing's 2.67).
    #[arg(long)]
    distance: Option<f32>,
    /// With --reference: measure shimmer over N frames of a 1/8-pixel camera drift.
    #[arg(long, default_value_t = 0, requires = "reference")]
    drift: usize,
    /// With --reference: measure every method from the object filling the frame down to 64
    /// pixels across (truth.json "sweep").
    #[arg(long, requires = "reference")]
    sweep: bool,
    /// MIP level bias of the normal-map fetches (negative: finer levels; 0 the hardware's).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    lod_bias: f32,
    /// Shade LEAN as the thesis does: the hardware's trilinear fetch of the moments, without
    /// the pixel's footprint and curvature terms (SPEC section 9).
    #[arg(long)]
    thesis_lean: bool,
    /// Lay the blurs' kernels as the thesis does: in pixels, isotropic on screen however the
    /// surface is tilted (LBB's a fixed width, C's and LCB's scaled by 1/depth), not in
    /// millimetres on the surface.
    #[arg(long)]
    thesis_blur: bool,
    /// Background colour, sRGB 0-1: R,G,B.
    #[arg(long, value_parser = args::parse_rgb)]
    background: Option<[f64; 3]>,
}

#[derive(Clone, Copy, ValueEnum, PartialEq)]
enum SceneArg {
    /// A light cow under a key light: highlight and scattering visible in every mode.
    Showcase,
    /// The thesis's teapot, dark marble, camera and light.
    Thesis,
}

#[derive(Clone, Copy, ValueEnum)]
enum LayoutArg {
    Lean,
    Clean,
    Roughness,
}

#[derive(Clone, Copy, ValueEnum, PartialEq)]
enum ModeArg {
    C,
    Lcb,
    Lbb,
    All,
}

#[derive(Clone, Copy, ValueEnum)]
enum ProfileArg {
    Skin,
    Marble,
}

#[derive(Serialize)]
struct PassTime {
    name: String,
    ms: f64,
}

#[derive(Serialize)]
struct ModeTimes {
    passes: Vec<PassTime>,
    total_ms: f64,
}

#[derive(Serialize)]
struct Timings {
    adapter: String,
    backend: String,
    width: u32,
    height: u32,
    frames: usize,
    modes: BTreeMap<String, ModeTimes>,
}

/// The reference's own accuracy, in truth.json.
#[derive(Serialize)]
struct ReferenceTruth {
    samples_per_pixel: u32,
    seed: u64,
    /// Standard error of the pixel means (linear radiance): mean and largest over every
    /// pixel's channels.
    std_error_mean: f32,
    std_error_max: f32,
    gpu_ms: f64,
    wall_ms: f64,
    /// The same frame with four times the samples (`--reference-check`).
    check: Option<ReferenceCheck>,
}

#[derive(Serialize)]
struct ReferenceCheck {
    samples_per_pixel: u32,
    /// Over every pixel's channels, linear radiance clamped to the display's [0, 1].
    rmse: f64,
    max_abs: f64,
    /// The largest difference in standard errors of the difference (both estimates'
    /// errors combined): about 4 or less where the errors are what the estimate says.
    max_sigmas: f64,
    wall_ms: f64,
}

#[derive(Serialize)]
struct Truth {
    adapter: String,
    width: u32,
    height: u32,
    /// The reference of the frame the modes drew, and its own accuracy.
    reference: ReferenceTruth,
    /// Every filtering method against it, SSS off: the frame as shown (lit_*.png) and its
    /// specular alone on black (spec_*.png), where only the filtering differs.
    lit: DistanceTruth,
    specular: DistanceTruth,
    /// `--sweep`: the specular at every distance.
    sweep: Vec<DistanceTruth>,
}

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

fn main() -> ExitCode {
    // SAFETY: the first statement of main: no other thread exists yet.
    unsafe { lean_runtime::gpu::quiet_headless_device_probe() };
    match run(Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // The runtime's errors carry a stable code (a bake's own where it is one), as
            // leanbake prints its own.
            match e.downcast_ref::<lean_runtime::Error>() {
                Some(r) => eprintln!("error[{}]: {r}", r.code()),
                None => eprintln!("error: {e}"),
            }
            ExitCode::from(1)
        }
    }
}

/// The bake of `layout`. The roughness layout carries its base in the roughness: the one
/// whose variance `r^4 / 2` is the renderer's base variance `1 / (s + 2)`.
fn bake_options(
    layout: LayoutArg,
    format: &str,
    specular_power: f64,
) -> Result<leansss::bake::bake::BakeOptions, String> {
    use leansss::bake::bake::BakeOptions;
    use leansss::core::names::Named;
    let format = leansss::core::storage::TextureFormat::from_name(format)
        .ok_or_else(|| format!("--format {format}: rgba16f, rgba32f, rgba16, rgba8 or bc"))?;
    let opts = match layout {
        LayoutArg::Lean => BakeOptions::default(),
        LayoutArg::Clean => BakeOptions {
            layout: leansss::core::layout::Layout::Clean,
            ..BakeOptions::default()
        },
        LayoutArg::Roughness => leansss::truth::roughness_options(specular_power),
    };
    Ok(BakeOptions { format, ..opts })
}

fn run(a: Args) -> Result<(), Box<dyn std::error::Error>> {
    let (w, h) = a
        .size
        .split_once('x')
        .and_then(|(w, h)| Some((w.parse::<u32>().ok()?, h.parse::<u32>().ok()?)))
        .ok_or("--size must be WxH, e.g. 1024x768")?;
    std::fs::create_dir_all(&a.out)?;
    let stage = match a.scene {
        SceneArg::Showcase => Stage::Showcase,
        SceneArg::Thesis => Stage::Thesis,
    };
    let (mesh_default, color_default) = scenes::dressing(stage);
    let (mesh_path, normal_path, color_path) = (
        a.mesh.clone().unwrap_or(mesh_default),
        a.normal
            .clone()
            .unwrap_or_else(|| Path::new(scenes::ASSETS).join("water_normals.png")),
        a.color.clone().unwrap_or(color_default),
    );

    let gpu = Gpu::new()?;
    eprintln!("adapter: {}", gpu.describe());
    let settings = Settings {
        sss_strength: a
            .sss_strength
            .unwrap_or(Settings::default().sss_strength * h as f32 / 768.0),
        sensitivity: a.sensitivity,
        profile: match a.profile {
            ProfileArg::Skin => Profile::skin(),
            ProfileArg::Marble => Profile::marble(6).profile,
        },
        brdf_mode: a.microfacet as u32,
        lod_bias: a.lod_bias,
        pixel: if a.thesis_lean {
            PixelTerms::THESIS
        } else {
            PixelTerms::default()
        },
        blur_space: if a.thesis_blur {
            BlurSpace::Screen
        } else {
            BlurSpace::Surface
        },
        background: match a.background {
            Some(c) => {
                let [r, g, b] = c.map(lean_core::srgb::to_linear);
                [r, g, b, 1.0]
            }
            None => Settings::default().background,
        },
        ..Settings::default()
    };
    // Bakes the normal map with the project's own baker into the output folder.
    let opts = bake_options(a.layout, &a.format, settings.specular_power as f64)?;
    let mut scene =
        leansss::scene_from_bake(&gpu, &mesh_path, &normal_path, &color_path, &a.out, &opts)?;
    scene.stage(stage);
    if let Some(d) = a.distance {
        scene.at_distance(d);
    }
    let mut renderer = Renderer::new(&gpu, w, h, settings.clone());
    let modes: Vec<Mode> = match a.mode {
        ModeArg::All => Mode::ALL.to_vec(),
        ModeArg::C => vec![Mode::C],
        ModeArg::Lcb => vec![Mode::Lcb],
        ModeArg::Lbb => vec![Mode::Lbb],
    };
    let mut images = BTreeMap::new();
    let mut times = BTreeMap::new();
    for mode in modes {
        let first = renderer.render(&gpu, &scene, mode)?; // warm-up
        let mut per_pass: Vec<Vec<f64>> = vec![Vec::new(); first.passes.len()];
        let mut totals = Vec::new();
        for _ in 0..a.frames {
            let f = renderer.render(&gpu, &scene, mode)?;
            for (i, (_, ms)) in f.passes.iter().enumerate() {
                per_pass[i].push(*ms);
            }
            totals.push(f.passes.iter().map(|p| p.1).sum());
        }
        let passes = first
            .passes
            .iter()
            .zip(per_pass)
            .map(|((name, _), v)| PassTime {
                name: name.clone(),
                ms: median(v),
            })
            .collect();
        times.insert(
            mode.name().to_string(),
            ModeTimes {
                passes,
                total_ms: median(totals),
            },
        );
        let file = a.out.join(format!("{}.png", mode.name().to_lowercase()));
        first.image.save(&file)?;
        eprintln!("wrote {}", file.display());
        if mode != Mode::C
            && let Some(mask) = renderer.mask(&gpu)
        {
            mask.save(a.out.join("mask.png"))?;
        }
        images.insert(mode, first.image);
    }
    for (x, y, name) in [
        (Mode::C, Mode::Lbb, "diff_c_lbb.png"),
        (Mode::Lcb, Mode::Lbb, "diff_lcb_lbb.png"),
    ] {
        if let (Some(ix), Some(iy)) = (images.get(&x), images.get(&y)) {
            renderer
                .difference(&gpu, ix, iy, 4.0)
                .save(a.out.join(name))?;
        }
    }
    if a.reference {
        let inputs = (
            mesh_path.as_path(),
            normal_path.as_path(),
            color_path.as_path(),
        );
        let mut bench = Bench::new(&gpu, inputs, &a.out, &opts, (w, h), settings)?;
        bench.set_stage(stage);
        bench.set_distance(scene.focus_depth);
        let truth = truth(&gpu, &mut bench, &a, &images)?;
        std::fs::write(
            a.out.join("truth.json"),
            serde_json::to_string_pretty(&truth)?,
        )?;
    }
    let timings = Timings {
        adapter: gpu.info.name.clone(),
        backend: format!("{:?}", gpu.info.backend),
        width: w,
        height: h,
        frames: a.frames,
        modes: times,
    };
    std::fs::write(
        a.out.join("timings.json"),
        serde_json::to_string_pretty(&timings)?,
    )?;
    if !gpu.timestamps {
        eprintln!("note: this adapter has no timestamp queries; timings.json holds no pass times");
    }
    Ok(())
}

/// The reference (and with `--reference-check` its 4x-samples twin) and every method at the
/// scene's distance (with `--sweep`, at every distance): reference.png, reference.exr,
/// spec_*.png and what truth.json holds.
fn truth(
    gpu: &Gpu,
    bench: &mut Bench,
    a: &Args,
    modes: &BTreeMap<Mode, image::RgbaImage>,
) -> Result<Truth, Box<dyn std::error::Error>> {
    let sampling = Sampling {
        per_axis: a.reference_samples,
        ..Sampling::default()
    };
    let t = Instant::now();
    bench.set_terms(Terms::Lit);
    let measured = bench.measure(gpu, &sampling, a.drift)?;
    let wall_ms = t.elapsed().as_secs_f64() * 1e3;
    let image = &measured.reference;
    image.to_rgba8().save(a.out.join("reference.png"))?;
    exr::prelude::write_rgb_file(
        a.out.join("reference.exr"),
        image.width as usize,
        image.height as usize,
        |x, y| {
            let c = image.mean[y * image.width as usize + x];
            (c[0], c[1], c[2])
        },
    )?;
    for f in &measured.frames {
        f.image
            .save(a.out.join(format!("lit_{}.png", f.method.name())))?;
    }
    eprintln!(
        "wrote reference.png, reference.exr, lit_*.png: {} samples a pixel, standard error mean {:.2e}, max {:.2e}",
        image.samples,
        image.mean_std_error(),
        image.max_std_error(),
    );
    print_distance("lit", &measured.truth);
    let shown = image.to_rgba8();
    let mut panels: Vec<(&str, &image::RgbaImage)> =
        modes.iter().map(|(m, img)| (m.name(), img)).collect();
    panels.push(("reference", &shown));
    let mask = leansss::truth::coverage(image, bench.renderer.settings.background);
    bench.set_terms(Terms::Specular);
    let spec = bench.measure(gpu, &sampling, a.drift)?;
    let spec_reference = spec.reference.to_rgba8();
    spec_reference.save(a.out.join("spec_reference.png"))?;
    for f in &spec.frames {
        f.image
            .save(a.out.join(format!("spec_{}.png", f.method.name())))?;
    }
    print_distance("specular", &spec.truth);
    // spec_compare.png: the reference, then LEAN beside what engines ship, then the rest.
    let object: Vec<bool> = bench
        .renderer
        .mask(gpu)
        .map(|m| m.pixels().map(|p| p[0] > 0).collect())
        .unwrap_or_else(|| leansss::truth::coverage(&spec.reference, [0.0, 0.0, 0.0, 1.0]));
    let mut strip: Vec<(&str, &image::RgbaImage)> = vec![("reference", &spec_reference)];
    for m in [
        Method::Lean,
        Method::Roughness,
        Method::Toksvig,
        Method::LeanThesis,
        Method::Naive,
    ] {
        if let Some(f) = spec.frames.iter().find(|f| f.method == m) {
            strip.push((m.label(), &f.image));
        }
    }
    compare::strip(&strip, &object).save(a.out.join("spec_compare.png"))?;
    // Each mode's specular alone (the bench renders with scattering off) for compare.png.
    let mut speculars = Vec::new();
    for mode in modes.keys() {
        speculars.push(bench.renderer.render(gpu, &bench.lean, *mode)?.image);
    }
    let mut spec_panels: Vec<&image::RgbaImage> = speculars.iter().collect();
    spec_panels.push(&spec_reference);
    compare::sheet(&panels, &spec_panels, &mask).save(a.out.join("compare.png"))?;
    eprintln!("wrote compare.png");
    bench.set_terms(Terms::Lit);
    let check = if a.reference_check {
        Some(check_reference(gpu, bench, &sampling, image)?)
    } else {
        None
    };
    let reference = ReferenceTruth {
        samples_per_pixel: image.samples,
        seed: sampling.seed,
        std_error_mean: image.mean_std_error(),
        std_error_max: image.max_std_error(),
        gpu_ms: image.gpu_ms,
        wall_ms,
        check,
    };
    let mut sweep = Vec::new();
    if a.sweep {
        // From the object filling the frame's height down to 64 pixels across, in steps of
        // sqrt(2) in size.
        let h = bench.renderer.height as f64;
        let tan = (bench.lean.fov_y as f64 / 2.0).tan();
        let mut px = h;
        bench.set_terms(Terms::Specular);
        while px >= 64.0 - 1e-9 {
            bench.set_distance((h / (px * tan)) as f32);
            let m = bench.measure(gpu, &sampling, a.drift)?;
            print_distance("specular", &m.truth);
            sweep.push(m.truth);
            px /= std::f64::consts::SQRT_2;
        }
    }
    Ok(Truth {
        adapter: gpu.info.name.clone(),
        width: bench.renderer.width,
        height: bench.renderer.height,
        reference,
        lit: measured.truth,
        specular: spec.truth,
        sweep,
    })
}

fn print_distance(terms: &str, t: &DistanceTruth) {
    eprintln!(
        "{terms} at distance {:.2} (object {:.0} px, {:.2} texels a pixel), 8-bit floor RMSE {:.4}:",
        t.distance, t.object_px, t.texels_per_pixel, t.quantisation.rmse
    );
    for m in &t.methods {
        let shimmer = match (m.shimmer, m.flicker) {
            (Some(s), Some(f)) => format!(", shimmer {s:.2}x, flicker {f:.2}x"),
            _ => String::new(),
        };
        eprintln!(
            "  {:11} RMSE {:.4} (interior {:.4}, silhouette band {:.4}), mean relative error {:.4}{shimmer}",
            m.method, m.error.rmse, m.interior.rmse, m.band.rmse, m.error.mean_relative
        );
    }
}

/// The reference again with four times the samples: how far the two differ.
fn check_reference(
    gpu: &Gpu,
    bench: &mut Bench,
    sampling: &Sampling,
    image: &ReferenceImage,
) -> Result<ReferenceCheck, Box<dyn std::error::Error>> {
    let finer = Sampling {
        per_axis: 2 * sampling.per_axis,
        seed: sampling.seed + 1,
    };
    let t = Instant::now();
    let fine = bench.reference(gpu, &finer)?;
    let wall_ms = t.elapsed().as_secs_f64() * 1e3;
    let (mut sq, mut max_abs, mut max_sigmas) = (0.0f64, 0.0f64, 0.0f64);
    for (i, (c, f)) in image.mean.iter().zip(&fine.mean).enumerate() {
        for k in 0..3 {
            let d = (c[k].clamp(0.0, 1.0) - f[k].clamp(0.0, 1.0)) as f64;
            sq += d * d;
            max_abs = max_abs.max(d.abs());
            let e = (image.std_error[i][k] as f64).hypot(fine.std_error[i][k] as f64);
            if e > 0.0 {
                max_sigmas = max_sigmas.max(d.abs() / e);
            }
        }
    }
    let rmse = (sq / (3 * image.mean.len()) as f64).sqrt();
    eprintln!(
        "reference check, {} against {} samples a pixel: RMSE {rmse:.2e}, max {max_abs:.2e}",
        image.samples, fine.samples
    );
    Ok(ReferenceCheck {
        samples_per_pixel: fine.samples,
        rmse,
        max_abs,
        max_sigmas,
        wall_ms,
    })
}
