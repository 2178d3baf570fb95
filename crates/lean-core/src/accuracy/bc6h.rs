//! The BC6H study: ways of storing the moments in BC6H blocks that the baker does not
//! offer, measured beside the one it does (`clean-bc`: `(B.x + c, B.y + c, m + d)` in
//! unsigned BC6H, [`crate::clean`]), so that the choice and its failure are on record
//! (docs/FORMATS.md, "Block compression"):
//!
//! * `clean-bc6h-signed`: `(B.x, B.y, m)` as they are, in signed BC6H (the project's own
//!   encoder, [`crate::storage::block::bc6h`]): what the issue first proposed.
//! * `clean-bc6h-variance`: `(B.x + c, B.y + c, v + e)` with the per-axis variance
//!   `v = m - |B|^2 / 2` stored after the cancellation, as the roughness layout stores it.
//!   It does not filter linearly: a bilinear or trilinear fetch averages `v` and misses the
//!   spread of `B` between the fetched texels, which [`quad_deficit`] measures.
//! * `lean-bc6h`: the pair's moments, `(B.x + c, B.y + c, 0)` and
//!   `(M.xx + e, M.yy + f, M.xy + g)`, two unsigned BC6H textures (2 bytes a texel; the
//!   pair's mean normal `N`, which the diffuse term reads, would need a third).
//!
//! The unsigned variants offset every channel as `clean-bc` does: a channel that may be
//! negative by twice its largest magnitude, the others by their largest value, so that each
//! lies within an octave or two, where BC6H's palette is nearly uniform. Every variant is
//! evaluated at texel centres, where filtering plays no part.

use glam::DVec2;
use half::f16;
use rayon::prelude::*;

use crate::eval::Lobe;
use crate::mip::LeanChain;
use crate::storage::block::{BlockFormat, bc6h};

/// A BC6H storage of the study.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Bc6hVariant {
    CleanSigned,
    CleanVariance,
    LeanPair,
}

impl Bc6hVariant {
    pub const ALL: [Bc6hVariant; 3] = [
        Bc6hVariant::CleanSigned,
        Bc6hVariant::CleanVariance,
        Bc6hVariant::LeanPair,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Bc6hVariant::CleanSigned => "clean-bc6h-signed",
            Bc6hVariant::CleanVariance => "clean-bc6h-variance",
            Bc6hVariant::LeanPair => "lean-bc6h",
        }
    }

    /// Bytes a texel of its textures: one BC6H block (16 bytes) per 16 texels each.
    pub fn bytes_per_texel(self) -> f64 {
        match self {
            Bc6hVariant::LeanPair => 2.0,
            _ => 1.0,
        }
    }
}

/// One variant's blocks for every level of a chain, and what storing cost.
pub struct Bc6hStudy {
    pub variant: Bc6hVariant,
    /// Per level: its size and one or two textures' blocks.
    levels: Vec<(u32, u32, Vec<Vec<u8>>)>,
    /// Per texture and channel, what was added so that unsigned BC6H holds the value.
    offsets: [[f64; 3]; 2],
    /// Largest |stored - exact| per-axis variance (for the pair, the largest entry of the
    /// covariance's error), over every texel and level.
    pub max_variance_error: f64,
}

/// The values a variant stores for one texel, before any offset: the moments of `t`
/// (`LeanChain::texel_f64`).
fn channels(variant: Bc6hVariant, t: [f64; 8]) -> [[f64; 3]; 2] {
    let (b, m) = ([t[4], t[5]], (t[6] + t[7]) / 2.0);
    let v = m - (b[0] * b[0] + b[1] * b[1]) / 2.0;
    match variant {
        Bc6hVariant::CleanSigned => [[b[0], b[1], m], [0.0; 3]],
        Bc6hVariant::CleanVariance => [[b[0], b[1], v], [0.0; 3]],
        Bc6hVariant::LeanPair => [[b[0], b[1], 0.0], [t[6], t[7], t[3]]],
    }
}

/// Which channels may be negative (the slopes, `M.xy`).
fn signed(variant: Bc6hVariant) -> [[bool; 3]; 2] {
    match variant {
        Bc6hVariant::LeanPair => [[true, true, false], [false, false, true]],
        _ => [[true, true, false], [false; 3]],
    }
}

/// The values `variant` stores for every texel of level `k`, row-major, before any offset
/// (a row of the chain at a time: level 0's normals are decoded once).
fn level_channels(chain: &LeanChain, k: usize, variant: Bc6hVariant) -> Vec<[[f64; 3]; 2]> {
    let (w, h) = chain.level_dims(k);
    (0..h)
        .into_par_iter()
        .map_init(Vec::new, |buf, y| {
            let row = chain.row(k, y, buf);
            (0..w as usize)
                .map(|x| channels(variant, row.texel_f64(x)))
                .collect::<Vec<_>>()
        })
        .flatten()
        .collect()
}

/// The mean slope and covariance `(xx, yy, xy)` a variant's stored values give, the offsets
/// taken off (`second` unread where the variant has one texture).
fn covariance(variant: Bc6hVariant, first: [f64; 3], second: [f64; 3]) -> (DVec2, [f64; 3]) {
    let b = DVec2::new(first[0], first[1]);
    let cov = match variant {
        Bc6hVariant::CleanSigned => {
            let v = first[2] - b.length_squared() / 2.0;
            [v, v, 0.0]
        }
        Bc6hVariant::CleanVariance => [first[2], first[2], 0.0],
        Bc6hVariant::LeanPair => [
            second[0] - b.x * b.x,
            second[1] - b.y * b.y,
            second[2] - b.x * b.y,
        ],
    };
    (b, cov)
}

impl Bc6hStudy {
    /// Encode every level of `chain` in `variant`.
    pub fn encode(chain: &LeanChain, variant: Bc6hVariant) -> Self {
        let mut largest = [[0.0f64; 3]; 2];
        for k in 0..chain.level_count() {
            for c in level_channels(chain, k, variant) {
                for i in 0..2 {
                    for ch in 0..3 {
                        largest[i][ch] = largest[i][ch].max(c[i][ch].abs());
                    }
                }
            }
        }
        let sign = signed(variant);
        let offsets: [[f64; 3]; 2] = std::array::from_fn(|i| {
            std::array::from_fn(|ch| match variant {
                Bc6hVariant::CleanSigned => 0.0,
                _ => {
                    let reach = if sign[i][ch] { 2.0 } else { 1.0 };
                    f16::from_f64(reach * largest[i][ch]).to_f64()
                }
            })
        });
        let count = if variant == Bc6hVariant::LeanPair {
            2
        } else {
            1
        };
        let mut study = Self {
            variant,
            levels: Vec::new(),
            offsets,
            max_variance_error: 0.0,
        };
        for k in 0..chain.level_count() {
            let (w, h) = chain.level_dims(k);
            let values = level_channels(chain, k, variant);
            let textures: Vec<Vec<u8>> = (0..count)
                .map(|i| {
                    let flat: Vec<f32> = values
                        .iter()
                        .flat_map(|v| (0..3).map(move |ch| (v[i][ch] + offsets[i][ch]) as f32))
                        .collect();
                    match variant {
                        Bc6hVariant::CleanSigned => bc6h::encode_level(w, h, &flat),
                        _ => BlockFormat::Bc6h.encode(w, h, &flat),
                    }
                })
                .collect();
            // Each texture decoded once, texel by texel against the exact channels.
            let decoded: Vec<Vec<f32>> = textures
                .iter()
                .map(|t| match variant {
                    Bc6hVariant::CleanSigned => bc6h::decode_level(w, h, t),
                    _ => BlockFormat::Bc6h.decode(w, h, t),
                })
                .collect();
            let stored = |i: usize, t: usize| -> [f64; 3] {
                match decoded.get(i) {
                    Some(d) => std::array::from_fn(|ch| d[t * 3 + ch] as f64 - offsets[i][ch]),
                    None => [0.0; 3],
                }
            };
            let err = (0..values.len())
                .into_par_iter()
                .map(|t| {
                    let (_, got) = covariance(variant, stored(0, t), stored(1, t));
                    let (_, exact) = covariance(variant, values[t][0], values[t][1]);
                    (0..3)
                        .map(|i| (got[i] - exact[i]).abs())
                        .fold(0.0, f64::max)
                })
                .reduce(|| 0.0, f64::max);
            study.max_variance_error = study.max_variance_error.max(err);
            study.levels.push((w, h, textures));
        }
        study
    }

    /// The stored `B` and covariance `(xx, yy, xy)` of texel `(x, y)` of level `k`.
    fn moments(&self, k: usize, x: u32, y: u32) -> (DVec2, [f64; 3]) {
        let (w, _, textures) = &self.levels[k];
        let read = |i: usize| -> [f64; 3] {
            let Some(t) = textures.get(i) else {
                return [0.0; 3];
            };
            let v = match self.variant {
                Bc6hVariant::CleanSigned => bc6h::decode_texel(*w, t, x, y),
                _ => {
                    let d = BlockFormat::Bc6h.decode_texel(*w, t, x, y);
                    [d[0], d[1], d[2]]
                }
            };
            std::array::from_fn(|ch| v[ch] as f64 - self.offsets[i][ch])
        };
        covariance(self.variant, read(0), read(1))
    }

    /// The lobe a shader would build from texel `(x, y)` of level `k`, base variance `v`.
    pub fn lobe(&self, k: usize, x: u32, y: u32, v: f64) -> Lobe {
        let (b, cov) = self.moments(k, x, y);
        Lobe::from_covariance(b, cov, v)
    }

    /// The largest base specular power the stored covariance supports, capped as the
    /// pair's is.
    pub fn max_power(&self) -> f64 {
        crate::storage::PackStats {
            max_cov_error: self.max_variance_error,
            psd_fixes: 0,
        }
        .max_power()
    }
}

/// What storing the variance after the cancellation costs under filtering: at the centre of
/// the 2x2 quad of level `k` whose first texel is `(x, y)`, where a bilinear fetch weighs
/// four texels alike, the exact per-axis variance of the four footprints together against
/// the average of their variances (what a filtered `clean-bc6h-variance` texel holds,
/// before compression). The difference is half the spread of `B` over the quad, never
/// negative; returned relative to the exact variance plus `base_variance`, `None` where the
/// quad would leave the level.
pub fn quad_deficit(
    chain: &LeanChain,
    k: usize,
    (x, y): (u32, u32),
    base_variance: f64,
) -> Option<f64> {
    let (w, h) = chain.level_dims(k);
    if x + 1 >= w || y + 1 >= h {
        return None;
    }
    let quad =
        [(x, y), (x + 1, y), (x, y + 1), (x + 1, y + 1)].map(|(qx, qy)| chain.texel_f64(k, qx, qy));
    let mean = |i: usize| quad.iter().map(|t| t[i]).sum::<f64>() / 4.0;
    let (bx, by, m) = (mean(4), mean(5), (mean(6) + mean(7)) / 2.0);
    let exact = m - (bx * bx + by * by) / 2.0;
    let averaged = quad
        .iter()
        .map(|t| (t[6] + t[7]) / 2.0 - (t[4] * t[4] + t[5] * t[5]) / 2.0)
        .sum::<f64>()
        / 4.0;
    Some((exact - averaged) / (exact + base_variance))
}
