//! The CLEAN layout's one texture: `(B.x, B.y, m, 1)` per texel, every level of the exact
//! chain, in a float type (half or float; the unorm types and block compression are refused,
//! docs/FORMATS.md says why).
//!
//! Storing rounds `B` and `m` separately, so the per-axis variance a shader rebuilds,
//! `m - |B|^2 / 2`, carries their rounding magnified by the cancellation, as the pair's
//! `M - B^2` does: the error is measured against the f64 chain and reported as the pair's is
//! (`max_cov_error`, and `s_max` from it). Where rounding leaves the stored variance negative
//! (a nearly flat footprint), `m` is raised to the nearest value that keeps it at least 0
//! (the pair's PSD repair, counted in `psd_fixes`).

use half::f16;
use rayon::prelude::*;

use super::CleanTexel;
use crate::error::{Error, Param, Result};
use crate::mip::LeanChain;
use crate::names::Named;
use crate::storage::{PackStats, PlainLevel, PlainTexture, StorageFormat, TextureFormat};

/// The texture and what storing it cost.
#[derive(Debug, Clone, PartialEq)]
pub struct CleanTexture {
    pub texture: PlainTexture,
    /// Largest |stored - exact| per-axis variance over every texel and level
    /// (`max_cov_error`), and the texels whose `m` was raised (`psd_fixes`).
    pub stats: PackStats,
}

/// The storage format of a CLEAN texture in `format`: half or float. Unorm would need the
/// pair's packing scale for `B` and a second one for `m`, and its 8 bits cancel worse than
/// half's 11 (not offered); block compression would need BC6H, whose error the baker cannot
/// measure yet.
pub fn check_format(format: TextureFormat) -> Result<StorageFormat> {
    match format {
        TextureFormat::Plain(f) if f.is_float() => Ok(f),
        TextureFormat::Plain(f) => Err(Error::invalid(
            Param::Format,
            format!(
                "{} is a unorm type; the clean layout stores signed slopes and their unbounded second moment in rgba16f or rgba32f",
                f.name()
            ),
        )),
        TextureFormat::Bc => Err(Error::invalid(
            Param::Format,
            "bc applies to the roughness layout only: the clean texture would need BC6H, in which m - |B|^2/2 cancels, and the baker cannot measure BC6H yet",
        )),
    }
}

/// Every level of `chain` as a CLEAN texture in `format` (half or float: [`check_format`]),
/// `base_variance` added to `m` (a base specular power baked in, as the pair's
/// `PackOptions::base_variance` adds it to `M.xx` and `M.yy`).
pub fn texture(
    chain: &LeanChain,
    format: TextureFormat,
    base_variance: f64,
) -> Result<CleanTexture> {
    let format = check_format(format)?;
    if !(base_variance.is_finite() && base_variance >= 0.0) {
        return Err(Error::invalid(
            Param::BaseVariance,
            format!("{base_variance} must be a finite variance, 0 or more"),
        ));
    }
    let cb = format.channel_bytes();
    let mut stats = PackStats::default();
    let mut levels = Vec::with_capacity(chain.level_count());
    for k in 0..chain.level_count() {
        let (w, h) = chain.level_dims(k);
        let row_bytes = w as usize * 4 * cb;
        let mut bytes = vec![0u8; row_bytes * h as usize];
        let level_stats = bytes
            .par_chunks_mut(row_bytes)
            .enumerate()
            .map_init(Vec::new, |buf, (y, row)| {
                let mut st = PackStats::default();
                // A row at a time: level 0's normals are decoded once per row, not per texel.
                let moments = chain.row(k, y as u32, buf);
                for (x, t) in row.chunks_exact_mut(4 * cb).enumerate() {
                    let texel = CleanTexel::from_moments(moments.texel_f64(x));
                    let m = texel.m + base_variance;
                    let exact = m - (texel.b[0] * texel.b[0] + texel.b[1] * texel.b[1]) / 2.0;
                    let (variance, fixed) = store(format, texel.b, m, t);
                    st.max_cov_error = st.max_cov_error.max((variance - exact).abs());
                    st.psd_fixes += fixed as u64;
                }
                st
            })
            .reduce(PackStats::default, PackStats::merge);
        stats = stats.merge(level_stats);
        levels.push(PlainLevel {
            width: w,
            height: h,
            bytes,
        });
    }
    Ok(CleanTexture {
        texture: PlainTexture {
            format,
            channels: 4,
            block: None,
            levels,
        },
        stats,
    })
}

/// Write one texel `(b, m, 1)` into `t` and return the per-axis variance it stores, raising
/// the stored `m` where rounding left that variance negative (then `true`).
fn store(format: StorageFormat, b: [f64; 2], m: f64, t: &mut [u8]) -> (f64, bool) {
    let cb = format.channel_bytes();
    for (c, v) in [b[0], b[1], m, 1.0].into_iter().enumerate() {
        format.write_channel(v as f32, &mut t[c * cb..]);
    }
    let read = |c: usize, t: &[u8]| format.channel_value(&t[c * cb..]) as f64;
    let half_b2 = (read(0, t).powi(2) + read(1, t).powi(2)) / 2.0;
    let mut fixed = false;
    while read(2, t) < half_b2 {
        step_up(format, &mut t[2 * cb..]);
        fixed = true;
    }
    (read(2, t) - half_b2, fixed)
}

/// Replace a stored non-negative float channel by the next larger value of its type.
fn step_up(format: StorageFormat, channel: &mut [u8]) {
    match format {
        StorageFormat::Rgba16F => {
            let v = f16::from_le_bytes([channel[0], channel[1]]);
            channel[..2].copy_from_slice(&f16::from_bits(v.to_bits() + 1).to_le_bytes());
        }
        StorageFormat::Rgba32F => {
            let v = f32::from_le_bytes(channel[..4].try_into().expect("four bytes"));
            channel[..4].copy_from_slice(&v.next_up().to_le_bytes());
        }
        _ => unreachable!("checked: a float format"),
    }
}
