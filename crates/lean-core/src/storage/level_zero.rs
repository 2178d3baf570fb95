//! Level 0 packed before its chain exists. The pass over level 0 hands its decoded rows to a
//! [`crate::mip::LevelZeroSink`]; a bake quantises them there, so that level 0 (three quarters
//! of the chain) is decoded once and its packing overlaps the image decoder instead of
//! following the filtering.
//!
//! Only where level 0's codes do not depend on the whole map: the float formats (`sc = 1`)
//! and the unorm formats at a scale the caller gave. The auto scale is the map's largest
//! slope, known only once every row is decoded.

use super::{Codec, PackOptions, PackStats, RowScratch, StorageFormat, check_base_variance};
use crate::error::Result;
use crate::mip::{LevelRow, LevelZeroRows, Precision};

/// Quantises level-0 rows exactly as [`super::Packer`] does for the chain of the same map,
/// precision and options (the same codec), without the chain.
pub struct LevelZeroPacker {
    codec: Codec,
    /// The scale the caller asked for (checked against each band's slopes).
    scale: Option<f32>,
}

/// Reusable buffers of one packing thread (about 100 bytes a texel of a row).
#[derive(Default)]
pub struct PackScratch(RowScratch);

impl StorageFormat {
    /// A [`LevelZeroPacker`] for a chain of `precision` packed with `opts`; `None` where level
    /// 0's codes depend on the whole map (a unorm format without an explicit scale).
    pub fn level_zero_packer(
        self,
        opts: &PackOptions,
        precision: Precision,
    ) -> Result<Option<LevelZeroPacker>> {
        let bv = check_base_variance(opts)?;
        if !self.is_float() && opts.scale.is_none() {
            return Ok(None);
        }
        // What can be checked without the map, with the chain packer's own messages; the
        // slopes are checked band by band.
        let sc = self.scale_for(0.0, opts.scale, bv)?;
        Ok(Some(LevelZeroPacker {
            codec: Codec::new(self, sc, bv, precision),
            scale: opts.scale,
        }))
    }
}

impl LevelZeroPacker {
    pub fn format(&self) -> StorageFormat {
        self.codec.format
    }

    /// Bytes of one row of `width` texels in one texture.
    pub fn row_bytes(&self, width: u32) -> usize {
        width as usize * self.codec.format.bytes_per_texel()
    }

    /// Quantise `rows` into `lean1` and `lean2` (exactly its rows each, tightly packed): the
    /// bytes [`super::Packer::pack_rows`] gives for them. One row after the other: the pass
    /// already runs its bands in parallel. `None`, and nothing written, where the rows exceed
    /// what the format holds at this scale; the chain's [`StorageFormat::packer`] then refuses
    /// the map and says why.
    pub fn pack(
        &self,
        rows: LevelZeroRows<'_>,
        lean1: &mut [u8],
        lean2: &mut [u8],
        scratch: &mut PackScratch,
    ) -> Option<PackStats> {
        let c = &self.codec;
        c.format
            .scale_for(rows.max_abs_slope, self.scale, c.bv)
            .ok()?;
        let (w, row_bytes) = (rows.width as usize, self.row_bytes(rows.width));
        assert!(
            w > 0 && rows.normals.len() % w == 0,
            "LevelZeroPacker::pack: whole rows"
        );
        let n = rows.normals.len() / w;
        assert!(
            lean1.len() == n * row_bytes && lean2.len() == n * row_bytes,
            "LevelZeroPacker::pack: buffers must hold exactly {n} rows"
        );
        let mut st = PackStats::default();
        for ((row, r1), r2) in rows
            .normals
            .chunks_exact(w)
            .zip(lean1.chunks_exact_mut(row_bytes))
            .zip(lean2.chunks_exact_mut(row_bytes))
        {
            c.encode_row(LevelRow::Normals(row), r1, r2, &mut scratch.0, &mut st);
        }
        Some(st)
    }
}
