//! Regenerate docs/RESULTS.md and docs/results/*.png:
//!
//! ```sh
//! cargo run --release --example results [-- --background R,G,B]
//! ```
//!
//! Renders the thesis scene (the Newell teapot from ../shared/data when present, else the
//! shipped spot) in C, LCB and LBB, then measures: the halo (colour deviation from the
//! background in a ring just outside the silhouette), the bleed (how far pixels just inside
//! the silhouette, and in thin parts, moved toward the background colour compared with the
//! same mode rendered without SSS), on the background `--background` gives (sRGB 0-1,
//! default pure green, where a mix with the grey-black marble is plain), the per-pass GPU
//! times with the LBB/C ratio, how the blur cost follows the number of SSS pixels, and
//! (truth.rs) every normal filter's image error and shimmer against the supersampled
//! reference over a distance sweep, and (scatter.rs) C, LCB and LBB against a surface-space
//! scattering reference.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use glam::{Mat4, Vec3};
use lean_core::profile::Profile;
use lean_runtime::gpu::Gpu;
use lean_runtime::renderer::{BlurSpace, Frame, Mode, PixelTerms, Renderer, Settings};
use lean_runtime::scene::Scene;

#[path = "../common/args.rs"]
mod args;
#[path = "../common/font.rs"]
mod font;
mod scatter;
#[path = "../common/scenes.rs"]
mod scenes;
mod truth;

/// Regenerate docs/RESULTS.md.
#[derive(clap::Parser)]
struct Args {
    /// The background halo and bleed are measured on, sRGB 0-1: R,G,B.
    #[arg(long, value_parser = args::parse_rgb, default_value = "0,1,0")]
    background: [f64; 3],
}

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// Interleaved rounds of the three modes the per-pass times are medians over.
const TIMING_ROUNDS: usize = 3;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

/// The ratios of paired rounds' frame times (`.0` of each, `on` over `off`), sorted. Each
/// round's two frames run back to back: their ratio shares whatever else the CPU adapter was
/// doing, and the median of the rounds' ratios is the figure.
fn paired_ratios(on: &[(f64, f64)], off: &[(f64, f64)]) -> Vec<f64> {
    let mut r: Vec<f64> = on
        .iter()
        .zip(off)
        .map(|(a, b)| a.0 / b.0.max(1e-9))
        .collect();
    r.sort_by(f64::total_cmp);
    r
}

/// Shortest of the horizontal and vertical mask runs through each pixel (0 outside).
fn thickness(mask: &[bool], w: usize, h: usize) -> Vec<usize> {
    let mut out = vec![0usize; w * h];
    let run = |idx: &dyn Fn(usize) -> usize, n: usize, out: &mut Vec<usize>| {
        let mut start = 0;
        while start < n {
            if !mask[idx(start)] {
                start += 1;
                continue;
            }
            let mut end = start;
            while end < n && mask[idx(end)] {
                end += 1;
            }
            for k in start..end {
                let i = idx(k);
                out[i] = if out[i] == 0 {
                    end - start
                } else {
                    out[i].min(end - start)
                };
            }
            start = end;
        }
    };
    for y in 0..h {
        run(&|x| y * w + x, w, &mut out);
    }
    for x in 0..w {
        run(&|y| y * w + x, h, &mut out);
    }
    out
}

fn rgb(img: &image::RgbaImage, i: usize) -> [f64; 3] {
    let p = img.as_raw();
    [0, 1, 2].map(|c| p[4 * i + c] as f64 / 255.0)
}

struct Metrics {
    halo: f64,
    bleed_edge: f64,
    bleed_thin: f64,
}

/// RGB distance scaled to 0-1 (the root mean square over the channels).
fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>() / 3.0).sqrt()
}

/// How far `c` moved from `sharp` toward `bg`, on the same scale as [`dist`]; `None` where
/// the two colours are too close to tell a move toward the background from any other.
fn toward(c: [f64; 3], sharp: [f64; 3], bg: [f64; 3]) -> Option<f64> {
    let span = dist(bg, sharp);
    if span < 0.02 {
        return None;
    }
    let along = (0..3)
        .map(|k| (c[k] - sharp[k]) * (bg[k] - sharp[k]))
        .sum::<f64>();
    Some((along / 3.0 / span).max(0.0))
}

/// Halo: over the ring 1..=4 px outside the silhouette, the mean distance from the background
/// colour `bg` (object colour spread outward). Bleed: over pixels 1..=3 px inside (all, and
/// those in parts thinner than 24 px), how far each moved toward the background against the
/// same mode rendered without SSS (background colour pulled inward). sRGB values, 0-1.
fn metrics(
    img: &image::RgbaImage,
    sharp: &image::RgbaImage,
    mask: &[bool],
    (w, h): (usize, usize),
    bg: [f64; 3],
) -> Metrics {
    let outside = leansss::truth::edge_distance(mask, w, h, false);
    let inside = leansss::truth::edge_distance(mask, w, h, true);
    let thick = thickness(mask, w, h);
    let (mut halo, mut nh) = (0.0, 0usize);
    let (mut be, mut ne, mut bt, mut nt) = (0.0, 0usize, 0.0, 0usize);
    for i in 0..w * h {
        if !mask[i] && (1..=4).contains(&outside[i]) {
            halo += dist(rgb(img, i), bg);
            nh += 1;
        }
        if mask[i]
            && (1..=3).contains(&inside[i])
            && let Some(f) = toward(rgb(img, i), rgb(sharp, i), bg)
        {
            be += f;
            ne += 1;
            if thick[i] <= 24 {
                bt += f;
                nt += 1;
            }
        }
    }
    let avg = |s: f64, n: usize| if n > 0 { s / n as f64 } else { 0.0 };
    Metrics {
        halo: avg(halo, nh),
        bleed_edge: avg(be, ne),
        bleed_thin: avg(bt, nt),
    }
}

fn timed(
    gpu: &Gpu,
    r: &mut Renderer,
    scene: &Scene,
    mode: Mode,
    frames: usize,
) -> (Frame, Vec<(String, f64)>) {
    let first = r.render(gpu, scene, mode).unwrap();
    let mut per: Vec<Vec<f64>> = vec![Vec::new(); first.passes.len()];
    for _ in 0..frames {
        let f = r.render(gpu, scene, mode).unwrap();
        for (i, p) in f.passes.iter().enumerate() {
            per[i].push(p.1);
        }
    }
    let med = first
        .passes
        .iter()
        .zip(per)
        .map(|((n, _), v)| (n.clone(), if v.is_empty() { 0.0 } else { median(v) }))
        .collect();
    (first, med)
}

/// Rounds of the kernel-space comparison: the CPU adapter's frame times swing by 10% from
/// round to round, so a handful of rounds leaves the median ratio a few percent off.
const SPACE_ROUNDS: usize = 10;

fn main() {
    // SAFETY: the first statement of main: no other thread exists yet.
    unsafe { lean_runtime::gpu::quiet_headless_device_probe() };
    let argv: Vec<String> = std::env::args().collect();
    if argv.get(1).map(String::as_str) == Some(truth::POINT_FLAG) {
        if let Err(e) = truth::point_main(&argv[2..]) {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
        return;
    }
    let args = <Args as clap::Parser>::parse();
    let out_docs = PathBuf::from(ROOT).join("docs");
    let img_dir = out_docs.join("results");
    std::fs::create_dir_all(&img_dir).unwrap();
    let (mesh, color) = scenes::dressing(lean_runtime::scene::Stage::Thesis);
    let assets = Path::new(ROOT).join("examples/assets");
    let (w, h, frames) = (1024u32, 768u32, 10usize);
    let gpu = Gpu::new().expect("a GPU adapter (lavapipe: apt-get install mesa-vulkan-drivers)");
    let bake = tempdir();
    let mut scene = leansss::scene_from_normal_map(
        &gpu,
        &mesh,
        &assets.join("water_normals.png"),
        &color,
        &bake,
    )
    .unwrap();
    let settings = Settings::default();
    let mut r = Renderer::new(&gpu, w, h, settings.clone());
    // Halo and bleed are measured on the background given.
    let [br, bgg, bb] = args.background.map(lean_core::srgb::to_linear);
    let bg_settings = Settings {
        background: [br, bgg, bb, 1.0],
        ..settings.clone()
    };
    let mut bg_r = Renderer::new(&gpu, w, h, bg_settings.clone());
    let mut sharp_r = Renderer::new(
        &gpu,
        w,
        h,
        Settings {
            profile: Profile::identity(),
            ..bg_settings
        },
    );

    // Per-pass times: each pass's median over interleaved rounds of the three modes (one
    // mode's frames measured in a block swing with whatever else the CPU adapter does).
    let mut frames_by_mode = BTreeMap::new();
    let mut rounds: BTreeMap<Mode, Vec<Vec<(String, f64)>>> = BTreeMap::new();
    for _ in 0..TIMING_ROUNDS {
        for mode in Mode::ALL {
            let (f, t) = timed(&gpu, &mut r, &scene, mode, frames);
            frames_by_mode.insert(mode, f);
            rounds.entry(mode).or_default().push(t);
        }
    }
    let times: BTreeMap<Mode, Vec<(String, f64)>> = rounds
        .into_iter()
        .map(|(mode, per_round)| {
            let passes = per_round[0]
                .iter()
                .enumerate()
                .map(|(i, (name, _))| {
                    (
                        name.clone(),
                        median(per_round.iter().map(|t| t[i].1).collect()),
                    )
                })
                .collect();
            (mode, passes)
        })
        .collect();
    r.render(&gpu, &scene, Mode::Lbb).unwrap();
    let mask_img = r.mask(&gpu).unwrap();
    let mask: Vec<bool> = mask_img.as_raw().iter().map(|&v| v > 127).collect();
    mask_img.save(img_dir.join("mask.png")).unwrap();
    let bg_arg = args.background.map(|c| c.to_string()).join(",");
    let mut table = String::new();
    let _ = writeln!(
        table,
        "Measured on renders with the background `--background {}` (sRGB); distances are RGB root mean squares of sRGB values in 0-1.\n",
        bg_arg
    );
    let _ = writeln!(
        table,
        "| mode | halo: distance from the background in the ring 1-4 px outside | bleed: move toward the background 1-3 px inside | bleed in thin parts (< 24 px) |"
    );
    let _ = writeln!(table, "|---|---|---|---|");
    for mode in Mode::ALL {
        let f = &frames_by_mode[&mode];
        let sharp = sharp_r.render(&gpu, &scene, mode).unwrap().image;
        let on_bg = bg_r.render(&gpu, &scene, mode).unwrap().image;
        let m = metrics(
            &on_bg,
            &sharp,
            &mask,
            (w as usize, h as usize),
            args.background,
        );
        let _ = writeln!(
            table,
            "| {} | {:.4} | {:.4} | {:.4} |",
            mode.name(),
            m.halo,
            m.bleed_edge,
            m.bleed_thin
        );
        f.image
            .save(img_dir.join(format!("{}.png", mode.name().to_lowercase())))
            .unwrap();
    }
    for (a, b, name) in [
        (Mode::C, Mode::Lbb, "diff_c_lbb.png"),
        (Mode::Lcb, Mode::Lbb, "diff_lcb_lbb.png"),
    ] {
        r.difference(
            &gpu,
            &frames_by_mode[&a].image,
            &frames_by_mode[&b].image,
            4.0,
        )
        .save(img_dir.join(name))
        .unwrap();
    }

    // Per-pass times.
    let total = |m: Mode| times[&m].iter().map(|p| p.1).sum::<f64>();
    let mut passes = String::new();
    for mode in Mode::ALL {
        let _ = writeln!(
            passes,
            "\n**{}** (total {:.2} ms)\n\n| pass | ms |\n|---|---|",
            mode.name(),
            total(mode)
        );
        for (n, ms) in &times[&mode] {
            let _ = writeln!(passes, "| {n} | {ms:.3} |");
        }
    }

    // What the pixel terms (SPEC 9) cost: LBB with and without them, each round's two back
    // to back, the median of the rounds' ratios (as the kernels' cost below).
    let (mut with, mut without) = (Vec::new(), Vec::new());
    for _ in 0..SPACE_ROUNDS {
        for (terms, out) in [
            (PixelTerms::default(), &mut with),
            (PixelTerms::THESIS, &mut without),
        ] {
            r.settings.pixel = terms;
            let (_, t) = timed(&gpu, &mut r, &scene, Mode::Lbb, frames);
            let projection = t.iter().find(|p| p.0 == "projection").map_or(0.0, |p| p.1);
            out.push((t.iter().map(|p| p.1).sum::<f64>(), projection));
        }
    }
    r.settings.pixel = PixelTerms::default();
    let med = |v: &[(f64, f64)], k: usize| {
        median(v.iter().map(|p| if k == 0 { p.0 } else { p.1 }).collect())
    };
    let pixel_ratios = paired_ratios(&with, &without);
    let pixel_cost = format!(
        "LBB frame with the pixel terms over without: **{:.3}** (range over rounds {:.2}-{:.2}; {:.2} ms against {:.2} ms; the projection pass {:.2} ms against {:.2} ms); the median of {SPACE_ROUNDS} rounds' ratios, each round {frames} frames each way back to back, same run; times are medians.\n",
        median(pixel_ratios.clone()),
        pixel_ratios[0],
        pixel_ratios[pixel_ratios.len() - 1],
        med(&with, 0),
        med(&without, 0),
        med(&with, 1),
        med(&without, 1),
    );

    // What laying the kernels on the surface costs: each mode with the surface's kernels and
    // the thesis's pixel kernels, interleaved rounds of the same run, medians of the frame
    // and of its blur passes.
    let mut space_cost = String::from(
        "| mode | frame, surface kernels / pixel kernels | range over rounds | frame (ms) | blur passes (ms) |\n|---|---|---|---|---|\n",
    );
    for mode in Mode::ALL {
        let (mut on, mut off) = (Vec::new(), Vec::new());
        for _ in 0..SPACE_ROUNDS {
            for (space, out) in [(BlurSpace::Surface, &mut on), (BlurSpace::Screen, &mut off)] {
                r.settings.blur_space = space;
                let (_, t) = timed(&gpu, &mut r, &scene, mode, frames);
                let blur: f64 = t
                    .iter()
                    .filter(|p| p.0.starts_with("blur"))
                    .map(|p| p.1)
                    .sum();
                out.push((t.iter().map(|p| p.1).sum::<f64>(), blur));
            }
        }
        r.settings.blur_space = BlurSpace::Surface;
        let ratios = paired_ratios(&on, &off);
        let _ = writeln!(
            space_cost,
            "| {} | **{:.3}** | {:.2}-{:.2} | {:.2} / {:.2} | {:.2} / {:.2} |",
            mode.name(),
            median(ratios.clone()),
            ratios[0],
            ratios[ratios.len() - 1],
            med(&on, 0),
            med(&off, 0),
            med(&on, 1),
            med(&off, 1),
        );
    }

    // Blur cost against SSS pixels: the object large and small on screen.
    let blur_ms = |t: &[(String, f64)]| {
        t.iter()
            .filter(|p| p.0.starts_with("blur") || p.0 == "identity")
            .map(|p| p.1)
            .sum::<f64>()
    };
    let mut cost = String::from(
        "| object scale | SSS pixels | LBB blur passes (ms) | ms per 100k SSS pixels |\n|---|---|---|---|\n",
    );
    let base_model = scene.model;
    for scale in [1.0f32, 0.5, 0.25] {
        scene.model = Mat4::from_scale(Vec3::splat(scale)) * base_model;
        let (_, t) = timed(&gpu, &mut r, &scene, Mode::Lbb, frames);
        let px = r
            .mask(&gpu)
            .unwrap()
            .as_raw()
            .iter()
            .filter(|&&v| v > 127)
            .count();
        let ms = blur_ms(&t);
        let _ = writeln!(
            cost,
            "| {scale} | {px} | {ms:.2} | {:.3} |",
            ms / (px.max(1) as f64 / 1e5)
        );
    }
    scene.model = base_model;

    let ratio = total(Mode::Lbb) / total(Mode::C).max(1e-9);
    let mut doc = String::new();
    let _ = writeln!(doc, "# Results: C, LCB and LBB\n");
    let _ = writeln!(
        doc,
        "Generated by `cargo run --release --example results -- --background {bg_arg}` (examples/results/); do not edit by hand.\n"
    );
    let _ = writeln!(
        doc,
        "* Adapter: **{}**; {}x{}, medians over {frames} frames after a warm-up frame.",
        gpu.describe(),
        w,
        h
    );
    let _ = writeln!(
        doc,
        "* Scene: `{}`, `examples/assets/Marble006_1K-JPG_Color.jpg`, `examples/assets/water_normals.png` baked by leanbake (RGBA16F), d'Eon skin profile, sssStrength {}, sensitivity {}, {} taps, at most {} blurs.",
        mesh.file_name().unwrap().to_string_lossy(),
        settings.sss_strength,
        settings.sensitivity,
        settings.taps,
        settings.max_blurs
    );
    if !gpu.timestamps {
        let _ = writeln!(
            doc,
            "* This adapter has no timestamp queries: the timing tables are empty."
        );
    }
    let _ = writeln!(
        doc,
        "\n![C](results/c.png) ![LCB](results/lcb.png) ![LBB](results/lbb.png)\n\nDifferences (x4): ![C - LBB](results/diff_c_lbb.png) ![LCB - LBB](results/diff_lcb_lbb.png); coverage: ![mask](results/mask.png)\n"
    );
    let _ = writeln!(doc, "## Halo and bleed\n\n{table}");
    let _ = writeln!(
        doc,
        "## Per-pass GPU times\n\nLBB / C = **{ratio:.2}** (same run, same adapter; each pass the median of {TIMING_ROUNDS} interleaved rounds of the three modes, each round the median of {frames} frames). The thesis measured about 3.7x on a GTX 770 (4.8 ms against 1.3 ms).{}\n{passes}",
        if gpu.info.device_type == wgpu::DeviceType::Cpu {
            " This adapter is a CPU rasteriser: only the ratio means anything, absolute times are CPU times."
        } else {
            ""
        }
    );
    let _ = writeln!(doc, "## What the pixel terms cost\n\n{pixel_cost}");
    let _ = writeln!(
        doc,
        "## What kernels on the surface cost\n\nEach mode with its blurs' kernels laid on the surface (the default) and in pixels (the thesis's, `render --thesis-blur`): {SPACE_ROUNDS} rounds of {frames} frames each way, same run, the frame above; the ratio is the median of the rounds' ratios (each round's two frames back to back), the times are medians. The surface's kernels cost a depth gradient written with the G-buffer and, per pixel and pass, the kernel's scale and (LBB) its taps.\n\n{space_cost}"
    );
    let _ = writeln!(
        doc,
        "## Blur cost follows the number of SSS pixels\n\nThe blurs run only inside the object's projected bounding box (a scissor rectangle) and return at once for pixels that do not scatter, so their cost follows the object's screen coverage, above a fixed cost per pass:\n\n{cost}"
    );
    let _ = writeln!(
        doc,
        "{}",
        truth::section(&gpu, &assets, &mesh, &bake, &img_dir)
    );
    let _ = writeln!(doc, "{}", scatter::section(&gpu, &assets, &bake, &img_dir));
    std::fs::write(out_docs.join("RESULTS.md"), doc).unwrap();
    println!("wrote docs/RESULTS.md and docs/results/*.png (LBB/C = {ratio:.2})");
}

fn tempdir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("leansss-results-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}
