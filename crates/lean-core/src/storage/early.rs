//! Levels 0 and 1 packed before their chain exists. The pass over level 0 hands its decoded
//! rows, and the level-1 rows it filters, to a [`crate::pass::PassSink`]; a bake quantises
//! them there, so that level 0 (three quarters of the chain) is decoded once, its packing
//! overlaps the image decoder instead of following the filtering, and level 1 need not be
//! stored.
//!
//! Only where the codes do not depend on the whole map: the float formats (`sc = 1`) and the
//! unorm formats at a scale the caller gave. The auto scale is the map's largest slope, known
//! only once every row is decoded.

use super::{Codec, PackOptions, PackStats, RowScratch, StorageFormat, check_base_variance};
use crate::error::Result;
use crate::mip::{LevelRow, Precision};
use crate::pass::{LevelOneRows, LevelZeroRows};

/// Quantises level-0 and level-1 rows exactly as [`super::Packer`] does for the chain of the
/// same map, precision and options (the same codec), without the chain.
pub struct EarlyPacker {
    codec: Codec,
    /// The scale the caller asked for (checked against each band's slopes).
    scale: Option<f32>,
}

/// Reusable buffers of one packing thread (about 100 bytes a texel of a row).
#[derive(Default)]
pub struct PackScratch(RowScratch);

impl StorageFormat {
    /// Whether level 0's codes can be made before the whole map is decoded: a float format,
    /// or a unorm format at a scale the caller gave (`scale`). Where this holds,
    /// [`Self::early_packer`] gives a packer (or an error in the options).
    pub fn packs_early(self, scale: Option<f32>) -> bool {
        self.is_float() || scale.is_some()
    }

    /// A [`EarlyPacker`] for a chain of `precision` packed with `opts`; `None` where level
    /// 0's codes depend on the whole map (a unorm format without an explicit scale).
    pub fn early_packer(
        self,
        opts: &PackOptions,
        precision: Precision,
    ) -> Result<Option<EarlyPacker>> {
        let bv = check_base_variance(opts)?;
        if !self.packs_early(opts.scale) {
            return Ok(None);
        }
        // What can be checked without the map, with the chain packer's own messages; the
        // slopes are checked band by band.
        let sc = self.scale_for(0.0, opts.scale, bv)?;
        Ok(Some(EarlyPacker {
            codec: Codec::new(self, sc, bv, precision),
            scale: opts.scale,
        }))
    }
}

impl EarlyPacker {
    pub fn format(&self) -> StorageFormat {
        self.codec.format
    }

    /// The packing scale: [`super::Packer::scale`] of the chain this packer's rows belong to.
    pub fn scale(&self) -> f32 {
        self.codec.sc as f32
    }

    /// Bytes of one row of `width` texels in one texture.
    pub fn row_bytes(&self, width: u32) -> usize {
        width as usize * self.codec.format.bytes_per_texel()
    }

    /// Quantise `rows` into `lean1` and `lean2` (exactly its rows each, tightly packed): the
    /// bytes [`super::Packer::pack_rows`] gives for them. `None`, and nothing written, where
    /// the rows exceed what the format holds at this scale; the chain's
    /// [`StorageFormat::packer`] then refuses the map and says why.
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
        Some(self.encode_band(
            LevelRow::Normals(rows.normals),
            rows.width,
            lean1,
            lean2,
            scratch,
        ))
    }

    /// Quantise level-1 `rows` into `lean1` and `lean2` (exactly its rows each): the bytes
    /// [`super::Packer::pack_rows`] gives for them. Level 1 averages level 0, so level 0's
    /// range check ([`EarlyPacker::pack`]) covers it.
    pub fn pack_level_one(
        &self,
        rows: LevelOneRows<'_>,
        lean1: &mut [u8],
        lean2: &mut [u8],
        scratch: &mut PackScratch,
    ) -> PackStats {
        assert!(
            !matches!(rows.moments, LevelRow::Normals(_)),
            "EarlyPacker::pack_level_one: level-1 moments"
        );
        self.encode_band(rows.moments, rows.width, lean1, lean2, scratch)
    }

    /// Encode the whole rows of `band` (`width` texels each) into `lean1` and `lean2`, which
    /// hold exactly that many rows, one row after the other (the pass already runs its bands
    /// in parallel).
    fn encode_band(
        &self,
        band: LevelRow<'_>,
        width: u32,
        lean1: &mut [u8],
        lean2: &mut [u8],
        scratch: &mut PackScratch,
    ) -> PackStats {
        let (w, row_bytes) = (width as usize, self.row_bytes(width));
        let n = band.len() / w.max(1);
        assert!(w > 0 && band.len() == n * w, "EarlyPacker: whole rows");
        assert!(
            lean1.len() == n * row_bytes && lean2.len() == n * row_bytes,
            "EarlyPacker: buffers must hold exactly {n} rows"
        );
        let mut st = PackStats::default();
        for (y, (r1, r2)) in lean1
            .chunks_exact_mut(row_bytes)
            .zip(lean2.chunks_exact_mut(row_bytes))
            .enumerate()
        {
            let row = band.slice(y * w..(y + 1) * w);
            self.codec.encode_row(row, r1, r2, &mut scratch.0, &mut st);
        }
        st
    }
}
