//! Quantising a filtered chain into the pair's bytes: [`Packer`] band by band (for writers
//! that stream) or whole ([`PackedChain`]), with what quantisation cost ([`PackStats`]).

use rayon::prelude::*;

use super::codec::Codec;
use super::{MAX_REPORTED_POWER, StorageFormat, rgba16f};
use crate::error::{Error, Param, Result};
use crate::mip::{LeanChain, LevelRow, Precision};

/// The base variance of `opts`, refused unless finite and non-negative.
pub(super) fn check_base_variance(opts: &PackOptions) -> Result<f64> {
    let bv = opts.base_variance;
    if !(bv.is_finite() && bv >= 0.0) {
        return Err(Error::invalid(
            Param::BaseVariance,
            format!("{bv} must be finite and non-negative"),
        ));
    }
    Ok(bv)
}

/// Options for [`StorageFormat::pack_chain`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PackOptions {
    /// Unorm `sc`; `None` picks [`StorageFormat::auto_scale`]. Float formats refuse any but 1.
    pub scale: Option<f32>,
    /// Base (microfacet) variance to bake into `M.xx` and `M.yy`; 0 stores pure moments.
    pub base_variance: f64,
}

/// One quantised level of both textures (tightly packed rows, little-endian channels).
#[derive(Debug, Clone, PartialEq)]
pub struct PackedLevel {
    pub width: u32,
    pub height: u32,
    pub lean1: Vec<u8>,
    pub lean2: Vec<u8>,
}

/// A quantised chain plus what quantisation cost.
#[derive(Debug, Clone, PartialEq)]
pub struct PackedChain {
    pub format: StorageFormat,
    /// The `sc` of the thesis packing (1 for float formats).
    pub scale: f32,
    pub levels: Vec<PackedLevel>,
    /// Largest |entry| of (stored covariance - float covariance) over all texels and levels.
    pub max_cov_error: f64,
    /// Largest base specular power this stored chain supports: `1 / max_cov_error`, capped.
    pub max_power: f64,
    /// Texels whose stored moments were nudged to keep the covariance PSD.
    pub psd_fixes: u64,
}

impl PackedChain {
    /// What quantising the chain cost.
    pub fn stats(&self) -> PackStats {
        PackStats {
            max_cov_error: self.max_cov_error,
            psd_fixes: self.psd_fixes,
        }
    }
}

/// Quantises a chain band by band, for writers that stream (DDS) rather than hold the whole
/// packed chain; [`StorageFormat::pack_chain`] is the same work all at once.
pub struct Packer<'a> {
    pub(super) chain: &'a LeanChain,
    pub(super) scale: f32,
    pub(super) codec: Codec,
    /// Where level 1 waits when the chain does not hold it ([`Packer::with_level_one`]).
    pub(super) level_one: Option<&'a dyn KeptLevelOne>,
}

/// Level 1's moments kept outside the chain while the pass ran (a sink that took them:
/// [`crate::pass::PassSink::takes_level_one`]), read back a row at a time, bit for bit the
/// rows the chain would have held, in its precision. A row that cannot be read comes back
/// as zeros; the keeper keeps the error for its owner, who fails the bake with it.
pub trait KeptLevelOne: Sync {
    /// Row `y`, into `out` (resized to the row) for a chain filtered in f32; `bytes` is the
    /// caller's room for the row as stored, kept from row to row.
    fn row_f32(&self, y: u32, bytes: &mut Vec<u8>, out: &mut Vec<[f32; 8]>);
    /// Row `y`, into `out` (resized to the row) for a chain filtered in f64.
    fn row_f64(&self, y: u32, bytes: &mut Vec<u8>, out: &mut Vec<[f64; 8]>);
}

impl<'a> Packer<'a> {
    /// This packer, taking level 1's rows from `kept` (for a chain that handed level 1 to
    /// the pass's sink, whose codes could not be made before the pass: unorm at the map's
    /// own scale).
    pub fn with_level_one<'b>(&self, kept: &'b dyn KeptLevelOne) -> Packer<'b>
    where
        'a: 'b,
    {
        Packer {
            chain: self.chain,
            scale: self.scale,
            codec: self.codec.clone(),
            level_one: Some(kept),
        }
    }
}

impl Packer<'_> {
    pub fn format(&self) -> StorageFormat {
        self.codec.format
    }

    /// The `sc` of the thesis packing (1 for float formats).
    pub fn scale(&self) -> f32 {
        self.scale
    }

    /// The chain being packed.
    pub fn chain(&self) -> &LeanChain {
        self.chain
    }

    /// Bytes of one row of level `k` in one texture.
    pub fn row_bytes(&self, k: usize) -> usize {
        self.chain.level_dims(k).0 as usize * self.codec.format.bytes_per_texel()
    }

    /// Quantise the whole chain, every level in memory.
    pub fn pack_all(&self) -> PackedChain {
        let mut stats = PackStats::default();
        let levels = (0..self.chain.level_count())
            .map(|k| {
                let (w, h) = self.chain.level_dims(k);
                let bytes = self.row_bytes(k) * h as usize;
                let (mut lean1, mut lean2) = (vec![0u8; bytes], vec![0u8; bytes]);
                stats = stats.merge(self.pack_rows(k, 0..h, &mut lean1, &mut lean2));
                PackedLevel {
                    width: w,
                    height: h,
                    lean1,
                    lean2,
                }
            })
            .collect();
        PackedChain {
            format: self.format(),
            scale: self.scale,
            levels,
            max_cov_error: stats.max_cov_error,
            max_power: stats.max_power(),
            psd_fixes: stats.psd_fixes,
        }
    }

    /// Quantise rows `rows` of level `k` into `lean1` and `lean2` (tightly packed, exactly
    /// `rows.len()` rows each), rows in parallel. A row's bytes do not depend on the band it
    /// is packed in, nor on the thread count.
    pub fn pack_rows(
        &self,
        k: usize,
        rows: std::ops::Range<u32>,
        lean1: &mut [u8],
        lean2: &mut [u8],
    ) -> PackStats {
        let row_bytes = self.row_bytes(k);
        let n = rows.len();
        assert!(
            lean1.len() == n * row_bytes && lean2.len() == n * row_bytes,
            "pack_rows: buffers must hold exactly {n} rows"
        );
        lean1
            .par_chunks_mut(row_bytes)
            .zip(lean2.par_chunks_mut(row_bytes))
            .enumerate()
            .fold(
                || {
                    (
                        RowScratch::default(),
                        RowBufs::default(),
                        PackStats::default(),
                    )
                },
                |(mut scratch, mut buf, mut st), (i, (r1, r2))| {
                    let y = rows.start + i as u32;
                    let row = match self.level_one {
                        Some(kept) if k == 1 => match self.chain.precision() {
                            Precision::F32 => {
                                kept.row_f32(y, &mut buf.bytes, &mut buf.f32s);
                                LevelRow::F32(&buf.f32s)
                            }
                            Precision::F64 => {
                                kept.row_f64(y, &mut buf.bytes, &mut buf.f64s);
                                LevelRow::F64(&buf.f64s)
                            }
                        },
                        _ => self.chain.row(k, y, &mut buf.normals),
                    };
                    self.codec.encode_row(row, r1, r2, &mut scratch, &mut st);
                    (scratch, buf, st)
                },
            )
            .map(|(_, _, st)| st)
            .reduce(PackStats::default, PackStats::merge)
    }
}

/// A thread's row buffers: level 0's decoded normals, or a kept level 1's moments (and their
/// bytes as stored).
#[derive(Default)]
struct RowBufs {
    normals: Vec<glam::Vec3>,
    bytes: Vec<u8>,
    f32s: Vec<[f32; 8]>,
    f64s: Vec<[f64; 8]>,
}

/// What quantising some texels cost.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PackStats {
    /// Largest |entry| of (stored covariance - float covariance).
    pub max_cov_error: f64,
    /// Texels whose stored M differs from plain rounding (the PSD repair).
    pub psd_fixes: u64,
}

impl PackStats {
    /// Both sets of texels together.
    pub fn merge(self, o: Self) -> Self {
        Self {
            max_cov_error: self.max_cov_error.max(o.max_cov_error),
            psd_fixes: self.psd_fixes + o.psd_fixes,
        }
    }

    /// The largest base specular power these texels support: `1 / max_cov_error`, capped.
    pub fn max_power(&self) -> f64 {
        if self.max_cov_error > 0.0 {
            (1.0 / self.max_cov_error).min(MAX_REPORTED_POWER)
        } else {
            MAX_REPORTED_POWER
        }
    }
}

/// Per-thread buffers of the packer, reused from row to row.
#[derive(Default)]
pub(super) struct RowScratch {
    /// Normalised channel values, 8 per texel.
    pub(super) t: Vec<f32>,
    /// The float chain's covariance (xx, yy, xy) per texel, base variance included (empty at
    /// level 0, where it is known exactly).
    pub(super) truth: Vec<[f64; 3]>,
    pub(super) codes: Vec<u32>,
    /// What the codes decode to (normalised).
    pub(super) dec: Vec<f32>,
    pub(super) half: rgba16f::HalfScratch,
}
