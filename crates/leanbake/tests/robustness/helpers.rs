//! What the robustness tests share: running a bake, listing a folder, making inputs.

use std::ffi::OsStr;
use std::path::{Path, PathBuf};

use crate::common::*;

pub fn os(s: &str) -> &OsStr {
    s.as_ref()
}

/// Bake `input` to `l1`, `l2` with extra flags (read as linear whatever its colour tag:
/// half the real maps carry one).
pub fn bake(input: &Path, l1: &Path, l2: &Path, extra: &[&str]) -> Output {
    let mut args: Vec<&OsStr> = vec![
        input.as_os_str(),
        os("-o"),
        l1.as_os_str(),
        l2.as_os_str(),
        os("--assume-linear"),
    ];
    args.extend(extra.iter().map(|s| os(s)));
    leanbake(&args)
}

/// Every entry of a folder, sorted.
pub fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// The entries that are neither lock files nor outputs a test made.
pub fn non_lock_entries(dir: &Path) -> Vec<String> {
    entries(dir)
        .into_iter()
        .filter(|n| !n.starts_with(leanbake::lock::LOCK_PREFIX))
        .collect()
}

/// A 8-bit RGB normal-map PNG of `n` x `n` texels, different for each `seed`.
pub fn noise_png(path: &Path, n: u32, seed: u32) {
    let img = image::RgbImage::from_fn(n, n, |x, y| {
        let h = (x.wrapping_mul(73856093) ^ y.wrapping_mul(19349663) ^ seed.wrapping_mul(83492791))
            .wrapping_mul(2654435761);
        let dx = ((h >> 8) & 63) as u8;
        let dy = ((h >> 16) & 63) as u8;
        image::Rgb([96 + dx, 96 + dy, 250])
    });
    img.save(path).unwrap();
}

pub fn which(tool: &str) -> Option<PathBuf> {
    std::env::var_os("PATH")?
        .to_str()?
        .split(':')
        .map(|p| Path::new(p).join(tool))
        .find(|p| p.is_file())
}

/// CRC-32 (ISO 3309, as PNG uses), bit by bit: the test's own, independent of crc32fast.
pub fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in bytes {
        crc ^= b as u32;
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ 0xEDB8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

/// A PNG chunk: length, type, data, CRC.
pub fn png_chunk(png: &mut Vec<u8>, kind: &[u8], data: &[u8]) {
    png.extend_from_slice(&(data.len() as u32).to_be_bytes());
    let start = png.len();
    png.extend_from_slice(kind);
    png.extend_from_slice(data);
    let crc = crc32fast::hash(&png[start..]);
    png.extend_from_slice(&crc.to_be_bytes());
}
