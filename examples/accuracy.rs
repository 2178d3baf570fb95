//! Regenerate docs/ACCURACY.md and docs/accuracy/*.png:
//!
//! ```sh
//! cargo run --release --example accuracy
//! ```
//!
//! 1. `leanbake analyze` on real maps from ../shared/data and on generated hard cases: error
//!    per MIP level per method, plotted, and a speed-against-error plot.
//! 2. The SSS cascade (separable Gaussians, as the shaders run it) against a brute-force 2D
//!    convolution of the full profile on a flat plane, for skin and marble: error against taps
//!    and number of Gaussians, with CPU timings; the Gaussians the fitter keeps per pixel size.
//!
//! Plots need a TrueType font for their labels: DejaVuSans from Debian's fonts-dejavu-core
//! (/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf); without it the tables are still written.

// Channel loops index three parallel arrays; indices read clearer than zips here.
#![allow(clippy::needless_range_loop)]

#[path = "common/font.rs"]
mod font;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use lean_core::accuracy::Method;
use lean_core::profile::Profile;
use lean_core::screen::{self, Image, Surface};
use leanbake::analyze::{AnalyzeReport, analyze};
use leanbake::bake::BakeOptions;
use plotters::prelude::*;

/// The report keys of the compared methods, in report order.
fn methods() -> [&'static str; Method::ALL.len()] {
    Method::ALL.map(Method::name)
}

const ROOT: &str = env!("CARGO_MANIFEST_DIR");
const BASE_POWER: f64 = 256.0;

fn shared(rel: &str) -> PathBuf {
    Path::new(ROOT).join("../shared/data").join(rel)
}

/// Generated hard cases, written as 16-bit PNGs so they go through the same path as real maps.
fn generated(dir: &Path) -> Vec<(String, PathBuf)> {
    let mut out = Vec::new();
    let mut seed = 7u64;
    let mut normal = move || {
        let mut u = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        let (a, b) = (u(), u());
        (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
    };
    let write = |name: &str, size: u32, f: &mut dyn FnMut(u32, u32) -> [f64; 3]| {
        let img = image::ImageBuffer::<image::Rgb<u16>, Vec<u16>>::from_fn(size, size, |x, y| {
            let n = f(x, y);
            let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            image::Rgb(n.map(|c| ((c / l * 0.5 + 0.5) * 65535.0).round() as u16))
        });
        let p = dir.join(format!("{name}.png"));
        img.save(&p).unwrap();
        (name.to_string(), p)
    };
    out.push(write("gaussian-slopes-0.3", 256, &mut |_, _| {
        [normal() * 0.3, normal() * 0.3, 1.0]
    }));
    out.push(write("checkerboard-0.8", 256, &mut |x, y| {
        if (x + y) % 2 == 0 {
            [0.8, 0.0, 1.0]
        } else {
            [-0.8, 0.0, 1.0]
        }
    }));
    out.push(write("grazing-stripes", 128, &mut |x, _| {
        if x % 2 == 0 {
            [0.99, 0.0, 0.1]
        } else {
            [-0.99, 0.0, 0.1]
        }
    }));
    out
}

fn level_table(r: &AnalyzeReport) -> String {
    let mut s = String::from("| level | size |");
    for m in methods() {
        let _ = write!(s, " {m} |");
    }
    s.push_str("\n|---|---|");
    for _ in methods() {
        s.push_str("---|");
    }
    s.push('\n');
    for l in &r.levels {
        let _ = write!(s, "| {} | {}x{} |", l.level, l.size[0], l.size[1]);
        for m in methods() {
            let e = l.methods[m];
            let _ = write!(s, " {:.3} / {:.3} |", e.mean, e.p99);
        }
        s.push('\n');
    }
    s
}

const COLORS: [RGBColor; Method::ALL.len()] = [
    RGBColor(200, 60, 40),
    RGBColor(230, 150, 30),
    RGBColor(30, 90, 200),
    RGBColor(40, 160, 200),
    RGBColor(60, 160, 60),
    RGBColor(140, 60, 160),
    RGBColor(90, 90, 90),
    RGBColor(150, 150, 150),
    RGBColor(120, 40, 20),
    RGBColor(200, 90, 140),
    RGBColor(150, 120, 40),
    RGBColor(20, 120, 110),
    RGBColor(170, 170, 30),
    RGBColor(0, 0, 0),
    RGBColor(255, 0, 200),
    RGBColor(0, 200, 120),
    RGBColor(120, 120, 255),
    RGBColor(255, 140, 0),
];

fn plot_levels(
    r: &AnalyzeReport,
    title: &str,
    path: &Path,
) -> Result<(), Box<dyn std::error::Error>> {
    let root = BitMapBackend::new(path, (720, 420)).into_drawing_area();
    root.fill(&WHITE)?;
    let max_level = r.levels.len() as f64 - 1.0;
    let ymax = r
        .levels
        .iter()
        .flat_map(|l| l.methods.values().map(|e| e.mean))
        .fold(0.0f64, f64::max)
        .max(1e-3)
        * 1.1;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(56)
        .build_cartesian_2d(0.0..max_level.max(1.0), 0.0..ymax)?;
    chart
        .configure_mesh()
        .x_desc("MIP level")
        .y_desc("mean relative L2 error")
        .draw()?;
    for (m, color) in methods().iter().zip(COLORS) {
        chart
            .draw_series(LineSeries::new(
                r.levels
                    .iter()
                    .map(|l| (l.level as f64, l.methods[*m].mean)),
                color.stroke_width(2),
            ))?
            .label(*m)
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

/// What `clean-bc6h-variance` misses under bilinear filtering, per level (mean / p99 of the
/// relative deficit at the sampled quads' centres, `lean_core::accuracy::quad_deficit`).
fn deficit_line(doc: &mut String, r: &AnalyzeReport) {
    let cells: Vec<String> = r
        .levels
        .iter()
        .filter(|l| l.size[0] > 1 && l.size[1] > 1)
        .map(|l| {
            let d = l.variance_filter_deficit;
            format!("{} {:.3} / {:.3}", l.level, d.mean, d.p99)
        })
        .collect();
    let _ = writeln!(
        doc,
        "The variance stored after the cancellation (`clean-bc6h-variance`) under bilinear filtering: the share of the exact variance (plus the base variance) that averaging four texels' variances misses, mean / p99 per level: {}.\n",
        cells.join("; ")
    );
}

/// Bytes per texel against error over the real maps, per bake output (layout and format).
#[derive(Default)]
struct SizeTable {
    /// Per method: per level bucket (1, 2, 3, 4, 5+), the per-map means.
    errors: std::collections::BTreeMap<String, [Vec<f64>; 5]>,
    bytes: std::collections::BTreeMap<String, f64>,
    maps: usize,
}

/// The bake outputs `leanbake` writes, smallest first.
const SIZE_ROWS: [(&str, &str); 16] = [
    ("clean-bc", "clean, bc (BC6H, slopes offset)"),
    (
        "clean-bc6h-signed",
        "study: clean in signed BC6H (not offered)",
    ),
    (
        "clean-bc6h-variance",
        "study: clean's variance in BC6H (not offered)",
    ),
    ("roughness-bc", "roughness, bc (BC5 + BC4)"),
    (
        "lean-bc6h",
        "study: the pair's moments in 2 BC6H (not offered)",
    ),
    ("roughness-bc-orm", "roughness, bc with --orm (BC5 + BC7)"),
    ("roughness-unorm8", "roughness, rgba8 (+ r8)"),
    ("clean-f16", "clean, rgba16f"),
    ("lean-unorm8", "lean, rgba8"),
    ("roughness-f16", "roughness, rgba16f (+ r16f)"),
    ("roughness-unorm16", "roughness, rgba16 (+ r16)"),
    ("lean-f16", "lean, rgba16f"),
    ("lean-unorm16", "lean, rgba16"),
    ("clean-f32", "clean, rgba32f"),
    ("roughness-f32", "roughness, rgba32f (+ r32f)"),
    ("lean-f32", "lean, rgba32f"),
];

impl SizeTable {
    fn add(&mut self, r: &AnalyzeReport) {
        self.maps += 1;
        for (m, _) in SIZE_ROWS {
            self.bytes.insert(m.into(), r.timing[m].bytes_per_texel);
            let row = self.errors.entry(m.into()).or_default();
            let mut buckets: [Vec<f64>; 5] = Default::default();
            for l in &r.levels[1..] {
                buckets[(l.level - 1).min(4)].push(l.methods[m].mean);
            }
            for (b, e) in buckets.iter().enumerate() {
                if !e.is_empty() {
                    row[b].push(e.iter().sum::<f64>() / e.len() as f64);
                }
            }
        }
    }

    fn mean(v: &[f64]) -> f64 {
        v.iter().sum::<f64>() / v.len().max(1) as f64
    }

    fn write(&self, doc: &mut String, plot: Option<&Path>) {
        if self.maps == 0 {
            return;
        }
        let _ = writeln!(
            doc,
            "## Size against error\n\nMean error per MIP level over the {} real maps above (each map's level mean, averaged over the maps; levels 5 and coarser pooled), s = {BASE_POWER}, against the bytes per texel of each bake output (all its textures; the roughness layout's is the normal texture's four channels and the roughness texture's one, or a 16-byte BC5 and an 8-byte BC4 block per 16 texels; BC6H and BC7 blocks are 16 bytes). Level 0 is exact in every float format and left out.\n\n| bake output | bytes / texel | level 1 | level 2 | level 3 | level 4 | levels 5+ | levels 1+ |\n|---|---|---|---|---|---|---|---|",
            self.maps
        );
        let mut points = Vec::new();
        for (m, label) in SIZE_ROWS {
            let row = &self.errors[m];
            let all: Vec<f64> = row.iter().flatten().copied().collect();
            let cells: Vec<String> = row
                .iter()
                .map(|b| format!("{:.3}", Self::mean(b)))
                .collect();
            let _ = writeln!(
                doc,
                "| {label} | {} | {} | {:.3} |",
                self.bytes[m],
                cells.join(" | "),
                Self::mean(&all)
            );
            points.push((m.to_string(), self.bytes[m], Self::mean(&all)));
        }
        doc.push('\n');
        if let Some(path) = plot {
            plot_size_error(&points, path).unwrap();
            let _ = writeln!(doc, "![size against error](accuracy/size_error.png)\n");
        }
    }
}

/// Mean error over levels >= 1 and the real maps against bytes per texel, one point per bake
/// output.
fn plot_size_error(
    points: &[(String, f64, f64)],
    path: &Path,
) -> Result<(), Box<dyn std::error::Error>> {
    let root = BitMapBackend::new(path, (720, 420)).into_drawing_area();
    root.fill(&WHITE)?;
    let ymax = points.iter().map(|p| p.2).fold(0.0f64, f64::max) * 1.2;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!("size against error (real maps, s = {BASE_POWER})"),
            ("sans-serif", 18),
        )
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(56)
        .build_cartesian_2d(0.0..36.0, 0.0..ymax)?;
    chart
        .configure_mesh()
        .x_desc("bytes per texel")
        .y_desc("mean error, levels >= 1")
        .draw()?;
    for (i, (name, bytes, err)) in points.iter().enumerate() {
        let color = COLORS[Method::ALL
            .iter()
            .position(|m| m.name() == name)
            .expect("a method")];
        // Outputs of one size share a column: their labels stack downwards.
        let rank = points[..i].iter().filter(|p| p.1 == *bytes).count();
        chart.draw_series(std::iter::once(Circle::new(
            (*bytes, *err),
            6,
            color.filled(),
        )))?;
        chart.draw_series(std::iter::once(Text::new(
            name.clone(),
            (*bytes + 0.4, *err + ymax * (0.06 - 0.05 * rank as f64)),
            ("sans-serif", 13).into_font().color(&color),
        )))?;
    }
    root.present()?;
    Ok(())
}

/// Mean error over levels >= 1 against bytes per texel, one point per method.
fn plot_speed_error(
    points: &[(String, f64, f64, f64)],
    path: &Path,
) -> Result<(), Box<dyn std::error::Error>> {
    let root = BitMapBackend::new(path, (720, 420)).into_drawing_area();
    root.fill(&WHITE)?;
    let ymax = points.iter().map(|p| p.2).fold(0.0f64, f64::max) * 1.2;
    let xmax = points.iter().map(|p| p.3).fold(0.0f64, f64::max) * 1.15;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "speed against error (NormalTangentTest, s = 256)",
            ("sans-serif", 18),
        )
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(56)
        .build_cartesian_2d(0.0..xmax, 0.0..ymax)?;
    chart
        .configure_mesh()
        .x_desc("bake cost (ms per megapixel)")
        .y_desc("mean error, levels >= 1")
        .draw()?;
    for ((name, _bytes, err, ms), color) in points.iter().zip(COLORS) {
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

/// `erf` to 1.2e-7 (Numerical Recipes' Chebyshev fit of `erfc`).
fn erf(x: f64) -> f64 {
    let t = 1.0 / (1.0 + 0.5 * x.abs());
    let poly = -x * x - 1.26551223
        + t * (1.00002368
            + t * (0.37409196
                + t * (0.09678418
                    + t * (-0.18628806
                        + t * (0.27886187
                            + t * (-1.13520398
                                + t * (1.48851587 + t * (-0.82215223 + t * 0.17087277))))))));
    let erfc = t * poly.exp();
    if x >= 0.0 { 1.0 - erfc } else { erfc - 1.0 }
}

/// The reference: the image as piecewise-constant pixels convolved with the continuous
/// profile, sampled at pixel centres. Each Gaussian is separable, so its exact 2D convolution
/// is two 1D ones, with each pixel's weight the Gaussian's mass over that pixel (`erf`
/// differences), out to 5 standard deviations (mass lost: 6e-7), clamped to the edge as the
/// runtime clamps; the Gaussians' results are summed with their weights. A Gaussian under
/// half a pixel is the identity, as in the profile the cascade runs
/// (`Profile::for_pixel_scale`).
fn brute_force(img: &Image<3>, profile: &Profile, pixel_mm: f64) -> Image<3> {
    let (w, h) = (img.width as i64, img.height as i64);
    let mut out = vec![[0.0f64; 3]; img.data.len()];
    let at = |x: i64, y: i64| (y.clamp(0, h - 1) * w + x.clamp(0, w - 1)) as usize;
    for g in &profile.gaussians {
        let s = g.variance.sqrt() / pixel_mm;
        let kernel: Vec<f64> = if s < 0.5 {
            vec![1.0]
        } else {
            let r = (5.0 * s).ceil() as i64;
            let mass = |d: f64| 0.5 * (1.0 + erf(d / (s * std::f64::consts::SQRT_2)));
            let k: Vec<f64> = (-r..=r)
                .map(|d| mass(d as f64 + 0.5) - mass(d as f64 - 0.5))
                .collect();
            let sum: f64 = k.iter().sum();
            k.iter().map(|v| v / sum).collect()
        };
        let r = (kernel.len() / 2) as i64;
        let blur = |src: &dyn Fn(i64, i64) -> [f64; 3], dir: (i64, i64)| -> Vec<[f64; 3]> {
            (0..h)
                .flat_map(|y| (0..w).map(move |x| (x, y)))
                .map(|(x, y)| {
                    let mut acc = [0.0f64; 3];
                    for (i, k) in kernel.iter().enumerate() {
                        let o = i as i64 - r;
                        let p = src(x + o * dir.0, y + o * dir.1);
                        for c in 0..3 {
                            acc[c] += k * p[c];
                        }
                    }
                    acc
                })
                .collect()
        };
        let rows = blur(&|x, y| img.data[at(x, y)].map(|v| v as f64), (1, 0));
        let both = blur(&|x, y| rows[at(x, y)], (0, 1));
        for (o, b) in out.iter_mut().zip(both) {
            for c in 0..3 {
                o[c] += g.weights[c] * b[c];
            }
        }
    }
    Image {
        width: img.width,
        height: img.height,
        data: out.iter().map(|p| p.map(|v| v as f32)).collect(),
    }
}

/// Relative L2 distance of `a` from `b`, over the pixels at least `margin` from every edge.
fn rel_l2(a: &Image<3>, b: &Image<3>, margin: usize) -> f64 {
    let (mut num, mut den) = (0.0f64, 0.0f64);
    for y in margin..a.height - margin {
        for x in margin..a.width - margin {
            let i = y * a.width + x;
            for c in 0..3 {
                num += (a.data[i][c] as f64 - b.data[i][c] as f64).powi(2);
                den += (b.data[i][c] as f64).powi(2);
            }
        }
    }
    (num / den).sqrt()
}

fn sss_section(out: &mut String) {
    let (w, h) = (480usize, 480usize);
    let img = Image {
        width: w,
        height: h,
        data: (0..w * h)
            .map(|i| {
                if ((i % w) / 6 + (i / w) / 6) % 2 == 0 {
                    [0.9, 0.7, 0.6]
                } else {
                    [0.1, 0.15, 0.3]
                }
            })
            .collect::<Vec<[f32; 3]>>(),
    };
    let surf = vec![
        Surface {
            depth: 1.0,
            scatters: true
        };
        w * h
    ];
    let _ = writeln!(
        out,
        "\n## Subsurface scattering: separable cascade against brute force\n"
    );
    let _ = writeln!(
        out,
        "A 480x480 checker (6-pixel squares) on a flat plane facing the camera, convolved (a) exactly with the profile the cascade runs (`Profile::for_pixel_scale` of the budget: each Gaussian's mass over each pixel, separably, to 5 standard deviations) and (b) by the separable cascade the shaders run (`lean_core::screen::cascade`, a CPU twin of `blur.wgsl`, tested against the GPU in `crates/lean-runtime/tests/gpu.rs`). Error: relative L2, over the whole image and over the interior (pixels at least 3 standard deviations of the whole profile from every edge, at most 200), where the edges' clamping does not reach. Times: this CPU, single-threaded, release build.\n\nWhat was wrong before (the errors plateaued near 2% for skin and rose and fell with the taps for marble): (1) each tap was weighted for the unrounded distance `k step` it stood for, not the whole-pixel offset it sampled (at 9 taps a 0.68-pixel blur put the weights of 0.51 and 1.02 pixels both on pixel 1), and the 3-sigma truncation shrank each blur's variance by 2.7%: blurs now sample whole pixels at least one apart and weigh them by their offsets, with a width that gives the taps exactly the blur's variance (`lean_core::screen::BlurTaps`, the shaders likewise); (2) the test image was 96 pixels wide against skin's widest blur of 73 pixels, so most of it was edge, where clamping each blur to the edge differs from clamping the whole kernel once: the image is now 480 pixels wide and the interior is reported; (3) the old reference point-sampled the Gaussians and normalised only their sum, giving the narrow ones a few percent too much weight: it now integrates each over the pixel.\n"
    );
    for (name, profile, pixel_mm) in [
        ("skin (d'Eon)", Profile::skin(), 1.0 / 31.5),
        (
            "marble (6 Gaussians fitted to Jensen's dipole)",
            Profile::marble(6).profile,
            0.5,
        ),
    ] {
        let _ = writeln!(
            out,
            "### {name}, {pixel_mm:.4} mm per pixel\n\n| Gaussians kept (budget) | taps | blurs | error (image) | error (interior) | cascade ms |\n|---|---|---|---|---|---|"
        );
        for budget in [0.0, 0.02, 0.1] {
            // The cascade the runtime runs, without its limit on the number of blurs.
            let c = profile.cascade(pixel_mm, budget, usize::MAX);
            let identity = c.identity.map(|w| w as f32);
            let steps: Vec<(f32, [f32; 3])> = c
                .steps
                .iter()
                .map(|st| {
                    (
                        (st.width_mm / pixel_mm) as f32,
                        st.weights.map(|v| v as f32),
                    )
                })
                .collect();
            let kept = steps.len() + c.identity.iter().any(|&w| w != 0.0) as usize;
            let reference = brute_force(
                &img,
                &profile.for_pixel_scale(pixel_mm, budget).profile,
                pixel_mm,
            );
            let total_px = profile.widest_sigma().max(0.0) / pixel_mm;
            let margin = ((3.0 * total_px).ceil() as usize).min(200);
            for taps in [3u32, 5, 7, 9, 13, 17, 25] {
                let t = Instant::now();
                let got = screen::cascade(&img, &surf, identity, &steps, taps / 2, 0.0);
                let ms = t.elapsed().as_secs_f64() * 1000.0;
                let _ = writeln!(
                    out,
                    "| {kept} ({budget}) | {taps} | {} | {:.4} | {:.4} | {ms:.1} |",
                    steps.len(),
                    rel_l2(&got, &reference, 0),
                    rel_l2(&got, &reference, margin)
                );
            }
        }
        let _ = writeln!(out);
    }
    let _ = writeln!(
        out,
        "### Gaussians the fitter keeps per pixel size (budget 0.02)\n\n| mm per pixel | skin: Gaussians (blurs) | marble: Gaussians (blurs) |\n|---|---|---|"
    );
    let marble = Profile::marble(6).profile;
    for px in [0.005, 0.01, 0.03, 0.1, 0.3, 1.0, 3.0] {
        let (s, m) = (
            Profile::skin().for_pixel_scale(px, 0.02),
            marble.for_pixel_scale(px, 0.02),
        );
        let _ = writeln!(
            out,
            "| {px} | {} ({}) | {} ({}) |",
            s.profile.gaussians.len(),
            s.profile.cascade_widths().len(),
            m.profile.gaussians.len(),
            m.profile.cascade_widths().len()
        );
    }
    let _ = writeln!(
        out,
        "\n### Marble: Gaussians fitted to the dipole\n\nJensen et al. 2001's dipole with their marble parameters, 0-60 mm, fitted by `lean_core::profile::fit_sequence`: variances shared by RGB, weights per channel non-negative and summing to 1 (the profile conserves energy), minimising the 2D error. Each count grows from the one before, so the error never rises with the count (a greedy merge of an over-complete grid before this fitter gave 0.4946, 0.4998 and 0.1589 for 2, 3 and 4 Gaussians). Errors, largest over RGB: *2D*, the relative L2 distance of the kernels, `int (R - F)^2 r dr`, what the image differs by and what the pixel-scale budget above measures; *r R(r)*, the relative L2 distance of `r R(r)`, which weighs what a blur spreads far from the centre.\n\n| Gaussians | 2D error | r R(r) error |\n|---|---|---|"
    );
    for (k, f) in Profile::marble_fits(8).iter().enumerate() {
        let _ = writeln!(
            out,
            "| {} | {:.4} | {:.4} |",
            k + 1,
            f.area_error,
            f.radial_error
        );
    }
}

fn main() {
    let docs = Path::new(ROOT).join("docs");
    let plots = docs.join("accuracy");
    std::fs::create_dir_all(&plots).unwrap();
    let can_plot = font::sans().is_ok();
    let tmp = std::env::temp_dir().join(format!("leansss-accuracy-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    let mut inputs: Vec<(String, PathBuf)> = [
        "normal_maps/NormalTangentTest_Normal.png",
        "normal_maps/water_normals.png",
        "normal_maps/ScratchedGold-Normal.png",
        "normal_maps/scifi_1_normal.png",
        "normal_maps/Ground054_1K-JPG_NormalGL.jpg",
        "pairs/bevy_parallax_cube/cube_normal.png",
    ]
    .iter()
    .map(|f| {
        (
            Path::new(f)
                .file_stem()
                .unwrap()
                .to_string_lossy()
                .into_owned(),
            shared(f),
        )
    })
    .collect();
    // The real maps come first; the size table is over them alone.
    let real_maps = inputs.len();
    inputs.extend(generated(&tmp));
    let opts = BakeOptions {
        assume_linear: true,
        ..BakeOptions::default()
    };
    let mut doc = String::new();
    let _ = writeln!(
        doc,
        "# Accuracy: speed against error\n\nGenerated by `cargo run --release --example accuracy` (examples/accuracy.rs) on the development machine (2 cores, no GPU); do not edit by hand.\n"
    );
    let _ = writeln!(
        doc,
        "Each cell: mean / 99th percentile over the sampled texels of the per-texel relative L2 error between the method's slope density and the ground truth (the mixture of the footprint's base lobes, SPEC section 5), base power s = {BASE_POWER}. The grid, the sampling and the methods are documented in `crates/lean-core/src/accuracy.rs` (32x32 half-vector slopes centred on the mixture mean, +-4 mixture standard deviations; where that grid holds under half of the mixture's mass, as for footprints of far-apart grazing lobes, the exact integral in closed form instead; at most 1024 texels per level and 2048 base texels per footprint). Against a mixture of K base lobes, a lobe at least as wide as the base lobe has an error of at most sqrt(K + 1): the naive lobe between two grazing spikes scores sqrt(3) = 1.732.\n"
    );
    let mut speed_points = Vec::new();
    let mut sizes = SizeTable::default();
    for (i, (name, path)) in inputs.iter().enumerate() {
        let t = Instant::now();
        let r = match analyze(path, &opts, BASE_POWER, 0.05, 512) {
            Ok(r) => r,
            Err(f) => {
                let _ = writeln!(doc, "## {name}\n\nnot analysed: {}\n", f.error);
                continue;
            }
        };
        let secs = t.elapsed().as_secs_f64();
        let _ = writeln!(
            doc,
            "## {name}\n\nAnalysed in {secs:.1} s. Recommended bake output (at most 0.05 above the best candidate at every level, `leanbake analyze`): **{}**. Largest supported base power: {}.\n",
            r.recommendation
                .as_ref()
                .and_then(|r| Some(format!(
                    "--layout {} --format {}",
                    r.layout.as_deref()?,
                    r.format.as_deref()?
                )))
                .unwrap_or("none".into()),
            methods()
                .iter()
                .filter_map(|m| r.timing[*m]
                    .max_supported_power
                    .map(|p| format!("{m} {p:.0}")))
                .collect::<Vec<_>>()
                .join(", ")
        );
        if can_plot {
            let file = plots.join(format!("{name}.png"));
            plot_levels(
                &r,
                &format!("{name}: error per MIP level (s = {BASE_POWER})"),
                &file,
            )
            .unwrap();
            let _ = writeln!(doc, "![{name}](accuracy/{name}.png)\n");
        }
        doc.push_str(&level_table(&r));
        doc.push('\n');
        deficit_line(&mut doc, &r);
        if i < real_maps {
            sizes.add(&r);
        }
        if name == "NormalTangentTest_Normal" {
            for m in methods() {
                let errs: Vec<f64> = r.levels[1..].iter().map(|l| l.methods[m].mean).collect();
                speed_points.push((
                    m.to_string(),
                    r.timing[m].bytes_per_texel,
                    errs.iter().sum::<f64>() / errs.len() as f64,
                    r.timing[m].bake_ms_per_mpix,
                ));
            }
            let _ = writeln!(
                doc,
                "Costs on this map:\n\n| method | bake ms / MPix | bytes / texel | CPU ns / evaluation | s_max |\n|---|---|---|---|---|"
            );
            for m in methods() {
                let c = &r.timing[m];
                let _ = writeln!(
                    doc,
                    "| {m} | {:.1} | {} | {:.1} | {} |",
                    c.bake_ms_per_mpix,
                    c.bytes_per_texel,
                    c.eval_ns,
                    c.max_supported_power
                        .map_or("-".into(), |p| format!("{p:.0}"))
                );
            }
            doc.push('\n');
        }
    }
    if can_plot && !speed_points.is_empty() {
        plot_speed_error(&speed_points, &plots.join("speed_error.png")).unwrap();
        let _ = writeln!(
            doc,
            "## Speed against error\n\n![speed against error](accuracy/speed_error.png)\n"
        );
    }
    sizes.write(
        &mut doc,
        can_plot.then(|| plots.join("size_error.png")).as_deref(),
    );
    sss_section(&mut doc);
    let _ = writeln!(
        doc,
        "\n## What this means for an artist\n\n* **rgba16f (the default)** matches float32 to the third digit on every map here at s = 256, at half the memory: pick it unless memory is tight.\n* **rgba8** quantises slopes to 1/255 of the map's largest slope: its `s_max` (printed per map above and in every bake's sidecar) is small for maps with steep texels, and its error is large at s = 256. Use it only for rough materials (low s) on gentle maps.\n* **rgba16** (unorm) sits between: exact enough, but rgba16f is as large and better behaved.\n* **clean** (`--layout clean`: one RGBA texture, half the bytes of the pair in the same precision; rgba16f or rgba32f) is LEAN where a footprint's slopes spread alike in x and y, and loses where they do not (scratches, ridges, brushed patterns): it keeps only the mean of the two variances and no correlation.\n* **clean in BC6H** (`--layout clean --format bc`, 1 byte a texel) is the smallest output and the worst here (0.49 over levels 1 and up, `s_max` 0 to 20 on the real maps): BC6H gives a block's three channels one palette index per texel, which slopes varying in x and y cannot share, and `m - |B|^2/2` cancels on top; `leanbake analyze` rejects it on every real map. The study rows (signed BC6H, the variance stored after the cancellation, the pair in two BC6H textures) are what else was tried (docs/FORMATS.md, \"Block compression\"): none comes near the roughness layout's BC5 + BC4 at 1.5 bytes, which is the block-compressed output to ship.\n* **The roughness layout** (`--layout roughness`: a normal map and a roughness map for metallic-roughness engines) has CLEAN's isotropic lobe, with the base roughness `(2/s)^(1/4)` folded in; in rgba8 plus r8 it is 5 bytes a texel, the smallest uncompressed output here (bc: 1.5), and its 8-bit normals cost little at these slopes. Where a map's footprints are anisotropic it loses what CLEAN loses; `leanbake analyze` weighs exactly that against the bytes and says which to bake.\n* LEAN matters most at the middle MIP levels of maps whose slopes vary within a footprint (the generated Gaussian-slope map, ScratchedGold's scratches): there naive filtering and Toksvig lose the highlight's width or shape. At the coarsest levels of mostly flat maps with rare steep features (NormalTangentTest, the cube), one Gaussian cannot represent a spike plus a wide tail, and this L2 metric can favour naive filtering; the highlight there is tiny on screen."
    );
    std::fs::write(docs.join("ACCURACY.md"), doc).unwrap();
    let _ = std::fs::remove_dir_all(&tmp);
    println!(
        "wrote docs/ACCURACY.md{}",
        if can_plot {
            " and docs/accuracy/*.png"
        } else {
            " (no font: no plots)"
        }
    );
}
