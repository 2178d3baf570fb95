//! The BC6H encoder's searches, time against error: `cargo bench -p leanbake --bench
//! bc6h_quality`.
//!
//! Bakes a generated 4096^2 normal map (bake_speed's) in the clean layout with each
//! `--bc6h-quality`, in rounds with the searches alternating, beside the default bake (the
//! LEAN pair in RGBA16F DDS) and the clean layout in RGBA16F, the texels the blocks are made
//! from. Error: level 0's RMSE against the RGBA16F bake (the blocks decoded, their offsets
//! taken off), over the three stored channels `(B.x, B.y, m)`. Prints a Markdown table
//! (docs/BENCHMARKS.md quotes it).

use std::path::Path;

use lean_core::layout::Layout;
use lean_core::names::Named;
use lean_core::storage::TextureFormat;
use lean_core::storage::block::Bc6hQuality;
use leanbake::bake::{BakeOptions, Outputs, bake_file};

mod support;
use support::{interleaved, make_png, median};

/// Level 0 of a clean texture as `(B.x, B.y, m)` per texel, offsets taken off.
fn level0(path: &Path) -> Vec<[f64; 3]> {
    let t = lean_format::read_texture(path).unwrap();
    let (w, h, bytes) = &t.levels[0];
    let values: Vec<f64> = match t.block {
        Some(block) => block
            .decode(*w, *h, bytes)
            .into_iter()
            .map(f64::from)
            .collect(),
        None => {
            let cb = t.format.channel_bytes();
            bytes
                .chunks_exact(cb)
                .map(|c| t.format.channel_value(c) as f64)
                .collect()
        }
    };
    let side = lean_format::sidecar::Sidecar::read(&lean_format::sidecar::path_for(path))
        .expect("the bake's sidecar");
    let (c, d) = (
        side.slope_offset.unwrap_or(0.0),
        side.moment_offset.unwrap_or(0.0),
    );
    values
        .chunks_exact(t.channels as usize)
        .map(|v| [v[0] - c, v[1] - c, v[2] - d])
        .collect()
}

fn main() {
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let png = d.join("n4096.png");
    make_png(&png, 4096);
    let clean = |format: TextureFormat, quality: Option<Bc6hQuality>| BakeOptions {
        layout: Layout::Clean,
        format,
        bc6h_quality: quality,
        ..BakeOptions::default()
    };
    let float = d.join("float.dds");
    let bake = |opts: &BakeOptions, out: &Outputs| {
        bake_file(&png, out, opts).map_err(|f| f.error).unwrap();
    };
    let mut default = || {
        let out = Outputs::pair(d.join("a.dds"), d.join("b.dds"));
        bake(&BakeOptions::default(), &out)
    };
    let mut half = || {
        let opts = clean(TextureFormat::Plain(Default::default()), None);
        bake(&opts, &Outputs::new(vec![float.clone()]))
    };
    let blocks = |q: Bc6hQuality| {
        move || {
            let out = Outputs::new(vec![d.join(format!("{}.dds", q.name()))]);
            bake(&clean(TextureFormat::Bc, Some(q)), &out)
        }
    };
    let [mut q0, mut q1, mut q2, mut q3] = Bc6hQuality::ALL.map(blocks);
    let rounds = 3;
    let samples = interleaved(
        rounds,
        &mut [&mut default, &mut half, &mut q0, &mut q1, &mut q2, &mut q3],
    );
    let names = [
        "default bake (lean pair, RGBA16F DDS)".to_string(),
        "clean, RGBA16F".into(),
    ]
    .into_iter()
    .chain(
        Bc6hQuality::ALL
            .iter()
            .map(|q| format!("clean, BC6H `--bc6h-quality {}`", q.name())),
    );
    let want = level0(&float);
    let default_ms = median(samples[0].clone());
    println!(
        "| bake | median ms | against the default bake | level 0 RMSE against RGBA16F |\n|---|---|---|---|"
    );
    for (i, (name, s)) in names.zip(&samples).enumerate() {
        let ms = median(s.clone());
        let error = match i {
            0 | 1 => "".to_string(),
            _ => {
                let q = Bc6hQuality::ALL[i - 2];
                let got = level0(&d.join(format!("{}.dds", q.name())));
                let se: f64 = want
                    .iter()
                    .zip(&got)
                    .map(|(w, g)| (0..3).map(|c| (g[c] - w[c]).powi(2)).sum::<f64>())
                    .sum();
                format!("{:.3e}", (se / (3 * want.len()) as f64).sqrt())
            }
        };
        println!("| {name} | {ms:.0} | {:.2}x | {error} |", ms / default_ms);
    }
    println!(
        "\nThreads: {} (rayon default); {rounds} rounds.",
        rayon::current_num_threads()
    );
}
