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

#[path = "../common/font.rs"]
mod font;
mod sss;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use lean_core::accuracy::Method;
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
        "# Accuracy: speed against error\n\nGenerated by `cargo run --release --example accuracy` (examples/accuracy/) on the development machine (2 cores, no GPU); do not edit by hand.\n"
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
    sss::sss_section(&mut doc);
    let _ = writeln!(
        doc,
        "\n## What this means for an artist\n\n* **rgba16f (the default)** matches float32 to the third digit on every map here at s = 256, at half the memory: pick it unless memory is tight.\n* **rgba8** quantises slopes to 1/255 of the map's largest slope: its `s_max` (printed per map above and in every bake's sidecar) is small for maps with steep texels, and its error is large at s = 256. Use it only for rough materials (low s) on gentle maps.\n* **rgba16** (unorm) sits between: exact enough, but rgba16f is as large and better behaved.\n* **clean** (`--layout clean`: one RGBA texture, half the bytes of the pair in the same precision; rgba16f or rgba32f) is LEAN where a footprint's slopes spread alike in x and y, and loses where they do not (scratches, ridges, brushed patterns): it keeps only the mean of the two variances and no correlation.\n* **clean in BC6H** (`--layout clean --format bc`, 1 byte a texel) is the smallest output and the worst here (0.50 over levels 1 and up, `s_max` 0 to 24 on the real maps): BC6H gives a block's three channels one palette index per texel, which slopes varying in x and y cannot share, and `m - |B|^2/2` cancels on top; `leanbake analyze` rejects it on every real map. The study rows (signed BC6H, the variance stored after the cancellation, the pair in two BC6H textures) are what else was tried (docs/FORMATS.md, \"Block compression\"): none comes near the roughness layout's BC5 + BC4 at 1.5 bytes, which is the block-compressed output to ship.\n* **The roughness layout** (`--layout roughness`: a normal map and a roughness map for metallic-roughness engines) has CLEAN's isotropic lobe, with the base roughness `(2/s)^(1/4)` folded in; in rgba8 plus r8 it is 5 bytes a texel, the smallest uncompressed output here (bc: 1.5), and its 8-bit normals cost little at these slopes. Where a map's footprints are anisotropic it loses what CLEAN loses; `leanbake analyze` weighs exactly that against the bytes and says which to bake.\n* LEAN matters most at the middle MIP levels of maps whose slopes vary within a footprint (the generated Gaussian-slope map, ScratchedGold's scratches): there naive filtering and Toksvig lose the highlight's width or shape. At the coarsest levels of mostly flat maps with rare steep features (NormalTangentTest, the cube), one Gaussian cannot represent a spike plus a wide tail, and this L2 metric can favour naive filtering; the highlight there is tiny on screen."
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
