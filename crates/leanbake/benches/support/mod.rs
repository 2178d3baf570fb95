//! What the bake benchmarks share: the generated normal map and interleaved timing.

// Each bench uses a part of it.
#![allow(dead_code)]

use std::path::Path;
use std::time::Instant;

/// The generated map: eight octaves of sines whose longest period is the map's size.
pub fn make_png(path: &Path, size: u32) {
    make_png_with_period(path, size, size);
}

/// The generated map with the octaves' longest period `period` texels, whatever the size: a
/// map of twice the side and the same period holds the same detail a texel, its top-left
/// quarter the smaller map itself (what a bake's scaling with size is measured on).
pub fn make_png_with_period(path: &Path, size: u32, period: u32) {
    let img = image::RgbImage::from_fn(size, size, |x, y| {
        let (u, v) = (x as f32 / period as f32, y as f32 / period as f32);
        let mut dx = 0.0f32;
        let mut dy = 0.0f32;
        for o in 0..8 {
            let f = (1 << o) as f32 * std::f32::consts::TAU;
            let a = 0.6 / (1.0 + o as f32);
            dx += a * (f * u + 1.7 * o as f32).cos() * (f * 0.7 * v).sin();
            dy += a * (f * v + 0.3 * o as f32).cos() * (f * 0.9 * u).sin();
        }
        let n = glam::Vec3::new(dx, dy, 1.0).normalize();
        image::Rgb([0, 1, 2].map(|c| ((n[c] * 0.5 + 0.5) * 255.0).round() as u8))
    });
    img.save(path).unwrap();
}

pub fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

/// Median of `runs` timed calls after a warm-up; with `BAKE_SPEED_VERBOSE` set, every sample
/// goes to stderr (the spread between runs on a shared VM is the number to quote beside it).
/// Every call starts from a quiet disk: `sync` (untimed) first, so that no sample pays for
/// the writeback the one before it started.
pub fn time<F: FnMut()>(runs: usize, mut f: F) -> f64 {
    let [samples] = interleaved(runs, &mut [&mut f]);
    median(samples)
}

/// Time the `stages` in rounds, each round running every stage once in turn (each after a
/// `sync`, after one warm-up round): a slow phase of the machine then lands on all stages of
/// a round alike, and per-round ratios between stages cancel it. Samples per stage, in ms.
pub fn interleaved<const N: usize>(
    runs: usize,
    stages: &mut [&mut dyn FnMut(); N],
) -> [Vec<f64>; N] {
    for f in stages.iter_mut() {
        f();
    }
    let mut samples: [Vec<f64>; N] = std::array::from_fn(|_| Vec::with_capacity(runs));
    for _ in 0..runs {
        for (f, out) in stages.iter_mut().zip(&mut samples) {
            // SAFETY: sync(2) takes no arguments and cannot fail.
            unsafe { libc::sync() };
            let t = Instant::now();
            f();
            out.push(t.elapsed().as_secs_f64() * 1000.0);
        }
    }
    if std::env::var_os("BAKE_SPEED_VERBOSE").is_some() {
        for s in &samples {
            let list: Vec<String> = s.iter().map(|s| format!("{s:.0}")).collect();
            eprintln!("samples (ms): {}", list.join(" "));
        }
    }
    samples
}
