//! Bake throughput against its own I/O: `cargo bench -p leanbake --bench bake_speed`.
//!
//! For 2048^2 and 4096^2 8-bit PNG normal maps (generated, multi-octave), it measures in one
//! run: decode only (read + PNG decode), write only (the bytes of two RGBA16F DDS files with
//! full chains, already in memory, written as the bake writes them: band by band, writeback
//! started after each band, renamed over the previous pair), and the full bake (`bake_file`),
//! so the cost of the LEAN work itself is `full - decode - write`. It also times
//! ImageMagick's DDS export of the same file when a real `convert` is on PATH, and the peak
//! resident memory of a full 4096^2 bake in a child process. Prints a Markdown table
//! (docs/BENCHMARKS.md quotes it).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

use lean_core::mip::{EdgeMode, Precision};
use lean_core::normal::DecodeOptions;
use lean_core::storage::{PackOptions, StorageFormat};

use lean_format::io::Sink;
use lean_format::{Container, Texture, dds};
use leanbake::atomic::Staged;
use leanbake::bake::{BakeOptions, Outputs, bake_file};

mod support;
use support::{interleaved, make_png, make_png_with_period, median, time};

fn peak_rss_kib() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    s.lines()
        .find(|l| l.starts_with("VmHWM:"))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()
}

fn real_imagemagick() -> bool {
    Command::new("convert")
        .arg("-version")
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).contains("ImageMagick"))
        .unwrap_or(false)
}

fn stages(png: &Path) {
    use lean_core::input::Samples;
    use lean_core::pass;
    use lean_core::validate::{CheckOptions, check_normals, check_raw};
    let runs = 5;
    let dir = tempfile::tempdir().unwrap();
    let opts = DecodeOptions::default();
    let load = time(runs, || {
        std::hint::black_box(lean_core::input::load(png).unwrap());
    });
    let streamed = time(runs, || {
        std::hint::black_box(
            pass::load_streaming(png, |_| (), &opts, Precision::F32, None).unwrap(),
        );
    });
    let (_, raw) = lean_core::input::load(png).unwrap();
    assert!(
        matches!(raw.samples, Samples::U8(_)),
        "the stage table is for 8-bit maps"
    );
    let level0 = time(runs, || {
        std::hint::black_box(pass::over_image(&raw, &opts, Precision::F32, None).unwrap());
    });
    let pass::Decoded { chain, stats, sums } =
        pass::decode(raw.clone(), &opts, EdgeMode::Wrap, Precision::F32, None).unwrap();
    let check = CheckOptions::default();
    let validate = time(runs, || {
        std::hint::black_box(check_raw(&raw, &check));
        std::hint::black_box(check_normals(&raw, &chain, &sums, &stats, &check));
    });
    let runs = if std::env::var_os("BAKE_SPEED_PACK_ONLY").is_some() {
        20
    } else {
        runs
    };
    let pack = time(runs, || {
        std::hint::black_box(
            StorageFormat::Rgba16F
                .pack_chain(&chain, &PackOptions::default())
                .unwrap(),
        );
    });
    let packed = StorageFormat::Rgba16F
        .pack_chain(&chain, &PackOptions::default())
        .unwrap();
    let write = time(runs, || {
        let mut s = Staged::new();
        for (name, t) in [("s1.dds", Texture::Lean1), ("s2.dds", Texture::Lean2)] {
            s.stage(&dir.path().join(name), |w| {
                Container::Dds.write(&packed, t, &Default::default(), w)
            })
            .unwrap();
        }
        s.commit().unwrap();
    });
    println!("| stage | ms |\n|---|---|");
    for (name, ms) in [
        ("read + PNG decode (whole image)", load),
        (
            "read + PNG decode streamed, with the level-0 pass (no packing)",
            streamed,
        ),
        ("level-0 pass alone (decode, count, level 1, curl)", level0),
        ("validation", validate),
        ("pack RGBA16F (whole chain in memory)", pack),
        ("write two DDS", write),
    ] {
        println!("| {name} | {ms:.0} |");
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    // Child mode: one full bake, then report this process's peak RSS.
    if let Some(i) = args.iter().position(|a| a == "--child-bake") {
        let input = PathBuf::from(&args[i + 1]);
        let dir = PathBuf::from(&args[i + 2]);
        let out = Outputs::pair(dir.join("m1.dds"), dir.join("m2.dds"));
        bake_file(&input, &out, &BakeOptions::default())
            .map_err(|f| f.error)
            .unwrap();
        println!("{}", peak_rss_kib().unwrap_or(0));
        return;
    }
    // Write the generated map only (for profiling one bake: `leanbake --json` on it).
    // `--period TEXELS` keeps a smaller map's detail a texel (default: the size).
    if let Some(i) = args.iter().position(|a| a == "--make-png") {
        let size: u32 = args[i + 1].parse().expect("--make-png SIZE PATH");
        let period = match args.iter().position(|a| a == "--period") {
            Some(p) => args[p + 1].parse().expect("--period TEXELS"),
            None => size,
        };
        make_png_with_period(Path::new(&args[i + 2]), size, period);
        return;
    }
    // Stage breakdown of one input: each stage timed alone (medians of 5).
    if let Some(i) = args.iter().position(|a| a == "--stages") {
        stages(Path::new(&args[i + 1]));
        return;
    }
    if args.iter().any(|a| a == "--list") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let runs = 9;
    println!(
        "| size | decode only (ms) | write only (ms) | full bake (ms) | LEAN work (ms) | full / (decode+write) | ratio, per round (min-max) | full MPix/s | ImageMagick DDS (ms) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for size in [2048u32, 4096] {
        let png = dir.path().join(format!("n{size}.png"));
        make_png(&png, size);
        let (_, raw) = lean_core::input::load(&png).unwrap();
        let chain = lean_core::pass::decode(
            raw,
            &DecodeOptions::default(),
            EdgeMode::Wrap,
            Precision::F32,
            None,
        )
        .unwrap()
        .chain;
        let packed = StorageFormat::Rgba16F
            .pack_chain(&chain, &PackOptions::default())
            .unwrap();
        drop(chain);
        let out = Outputs::pair(dir.path().join("w1.dds"), dir.path().join("w2.dds"));
        // The bytes of both files, then written the way the bake writes them: both files in
        // turn, a band at a time, writeback started after each band, renamed over the
        // previous pair. The baseline gets every I/O advantage the bake has.
        let bytes = |t| {
            let mut v = std::io::Cursor::new(Vec::new());
            Container::Dds
                .write(&packed, t, &Default::default(), &mut v)
                .unwrap();
            v.into_inner()
        };
        let (b1, b2) = (bytes(Texture::Lean1), bytes(Texture::Lean2));
        drop(packed);
        let mut decode = || {
            let (_, raw) = lean_core::input::load(&png).unwrap();
            std::hint::black_box(raw);
        };
        let mut write = || {
            let mut s = Staged::new();
            s.stage_pair(out.first(), out.textures()[1].as_path(), |w1, w2| {
                for (c1, c2) in b1.chunks(dds::BAND_BYTES).zip(b2.chunks(dds::BAND_BYTES)) {
                    w1.write_all(c1)?;
                    w2.write_all(c2)?;
                    w1.start_writeback()?;
                    w2.start_writeback()?;
                }
                Ok(())
            })
            .unwrap();
            s.commit().unwrap();
        };
        let bake_out = Outputs::pair(dir.path().join("b1.dds"), dir.path().join("b2.dds"));
        let mut full = || {
            bake_file(&png, &bake_out, &BakeOptions::default())
                .map_err(|f| f.error)
                .unwrap();
        };
        // The three in rounds: the ratio of each round, its median and range, say more on a
        // noisy machine than the ratio of three medians taken at different times.
        let [d, w, f] = interleaved(runs, &mut [&mut decode, &mut write, &mut full]);
        let ratios: Vec<f64> = (0..runs).map(|i| f[i] / (d[i] + w[i])).collect();
        let (lo, hi) = ratios
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(a, b), &r| (a.min(r), b.max(r)));
        let ratio = median(ratios);
        let (decode, write, full) = (median(d), median(w), median(f));
        let magick = if real_imagemagick() {
            let dst = dir.path().join("im.dds");
            format!(
                "{:.0}",
                time(3, || {
                    let ok = Command::new("convert")
                        .arg(&png)
                        .args([
                            "-define",
                            "dds:compression=none",
                            "-define",
                            &format!("dds:mipmaps={}", 32 - size.leading_zeros() - 1),
                        ])
                        .arg(&dst)
                        .status()
                        .unwrap()
                        .success();
                    assert!(ok);
                })
            )
        } else {
            "n/a (no ImageMagick)".into()
        };
        let mpix = (size as f64 * size as f64) / 1e6;
        println!(
            "| {size}x{size} | {decode:.0} | {write:.0} | {full:.0} | {:.0} | {:.2} | {ratio:.2} ({lo:.2}-{hi:.2}) | {:.1} | {magick} |",
            full - decode - write,
            full / (decode + write),
            mpix / (full / 1000.0)
        );
    }
    let png = dir.path().join("n4096.png");
    let exe = std::env::current_exe().unwrap();
    let out = Command::new(exe)
        .arg("--child-bake")
        .arg(&png)
        .arg(dir.path())
        .output()
        .unwrap();
    let kib: u64 = String::from_utf8_lossy(&out.stdout)
        .trim()
        .parse()
        .unwrap_or(0);
    println!(
        "\nPeak resident memory of one 4096x4096 RGBA16F bake (child process, VmHWM): {:.0} MiB",
        kib as f64 / 1024.0
    );
    // What first-touching fresh memory costs on this machine (a bake's outputs alone are
    // 358 MiB at 4096^2): a floor no in-memory pipeline avoids.
    let fresh = time(5, || {
        let mut v = vec![0u8; 358 << 20];
        for i in (0..v.len()).step_by(4096) {
            v[i] = 1;
        }
        std::hint::black_box(&v);
    });
    println!("Allocating and first touching 358 MiB (one thread): {fresh:.0} ms");
    println!("Threads: {} (rayon default)", rayon::current_num_threads());
}
