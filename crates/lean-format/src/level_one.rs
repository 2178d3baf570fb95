//! Level 1 of a pair taken from the pass while it filters level 0: the pass's [`PassSink`]
//! for the containers written after the pass (EXR, whose tiles are compressed in file
//! order; KTX2, whose levels go smallest first). Level 0 is packed from the chain then; but
//! level 1, kept as eight moments a texel (128 MiB in f32 at 4096^2), is packed band by band
//! instead, and kept in the form its writer needs: EXR ZIP tiles compressed as their rows
//! come ([`crate::exr`]'s collector: 73% of the packed bytes at 4096^2), else packed (64 MiB
//! for an rgba16f pair). zstd is not applied here: it takes level 1 to 86% of its bytes
//! (its averages' low bits are noise), for 6% more time on a pass it slows.

use std::sync::Mutex;

use lean_core::mip::level_size;
use lean_core::pass::{LevelOneRows, LevelZeroRows, PassSink};
use lean_core::storage::{EarlyPacker, PackStats};
use lean_core::{Error, Result};

use crate::band::BandPool;
use crate::exr::level_one::{CompressedLevelOne, TileRows};

/// Packs level 1 of both textures as the pass filters it (see the module docs).
pub struct LevelOneStore {
    packer: EarlyPacker,
    pool: BandPool,
    form: Form,
    state: Mutex<PackedLevelOne>,
}

/// What the store makes of the packed bands.
enum Form {
    Packed,
    ExrTiles(TileRows),
}

/// Level 1 as the store holds it after the pass.
pub enum LevelOne {
    /// Packed rows.
    Packed(PackedLevelOne),
    /// Both EXR files' ZIP tiles.
    ExrTiles(CompressedLevelOne),
}

impl LevelOne {
    /// The packed rows, where the store kept them packed.
    pub fn packed(&self) -> Option<&PackedLevelOne> {
        match self {
            LevelOne::Packed(p) => Some(p),
            LevelOne::ExrTiles(_) => None,
        }
    }

    /// What packing level 1 cost.
    pub fn stats(&self) -> PackStats {
        match self {
            LevelOne::Packed(p) => p.stats,
            LevelOne::ExrTiles(t) => t.stats,
        }
    }
}

/// Level 1 of both textures, packed: rows of `row_bytes`, one after the other.
#[derive(Default)]
pub struct PackedLevelOne {
    pub lean1: Vec<u8>,
    pub lean2: Vec<u8>,
    pub row_bytes: usize,
    pub stats: PackStats,
    /// Rows packed so far.
    rows: u64,
}

impl PackedLevelOne {
    /// Rows `first..first + n` of both textures.
    pub fn rows(&self, first: usize, n: usize) -> (&[u8], &[u8]) {
        let span = first * self.row_bytes..(first + n) * self.row_bytes;
        (&self.lean1[span.clone()], &self.lean2[span])
    }
}

impl LevelOneStore {
    /// A store that keeps level 1 packed.
    pub fn new(packer: EarlyPacker) -> Self {
        Self::with_form(packer, Form::Packed)
    }

    /// A store for an EXR pair with ZIP tiles of a `level0`-sized map: level 1's tiles
    /// compressed as their rows come.
    pub fn exr_zip(packer: EarlyPacker, level0: (u32, u32)) -> Result<Self> {
        let size = (level_size(level0.0, 1), level_size(level0.1, 1));
        let tiles = crate::exr::pair_tiles(packer.format(), level0)?;
        let sample = packer.format().bytes_per_texel() / 4;
        Ok(Self::with_form(
            packer,
            Form::ExrTiles(TileRows::new(tiles, size, sample)),
        ))
    }

    fn with_form(packer: EarlyPacker, form: Form) -> Self {
        Self {
            packer,
            pool: BandPool::default(),
            form,
            state: Mutex::default(),
        }
    }

    /// After the pass: level 1, where the pass handed it over (`height` rows, the chain's
    /// level-1 height); `None` where the chain kept level 1 and no row came.
    pub fn finish(self, height: u32) -> Result<Option<LevelOne>> {
        let packed = self.state.into_inner().unwrap_or_else(|e| e.into_inner());
        let rows = packed.rows;
        let whole = match rows {
            0 => return Ok(None),
            n if n == height as u64 => true,
            _ => false,
        };
        let held = match self.form {
            Form::Packed => whole.then_some(LevelOne::Packed(packed)),
            Form::ExrTiles(t) => t.finish(packed.stats).map(LevelOne::ExrTiles),
        };
        match held {
            Some(held) if whole => Ok(Some(held)),
            _ => Err(Error::Unsupported(format!(
                "level 1 was not packed whole ({rows} of {height} rows)"
            ))),
        }
    }
}

impl PassSink for LevelOneStore {
    fn takes_level_zero(&self) -> bool {
        false
    }

    fn rows(&self, _rows: LevelZeroRows<'_>) {}

    fn takes_level_one(&self) -> bool {
        true
    }

    fn level_one(&self, rows: LevelOneRows<'_>) {
        let row_bytes = self.packer.row_bytes(rows.width);
        let n = rows.moments.len() / rows.width as usize;
        let first = rows.first_row as usize;
        let height = level_size(rows.level0.1, 1) as usize;
        let mut band = self.pool.take(n * row_bytes);
        let stats =
            self.packer
                .pack_level_one(rows, &mut band.lean1, &mut band.lean2, &mut band.scratch);
        match &self.form {
            Form::Packed => {}
            Form::ExrTiles(t) => t.add(first, [&band.lean1, &band.lean2]),
        }
        {
            let mut state = self.state.lock().unwrap_or_else(|e| e.into_inner());
            if let Form::Packed = self.form {
                if state.lean1.is_empty() {
                    // The first band sizes the level (zeroed by the allocator: pages are
                    // touched as bands land).
                    let bytes = height * row_bytes;
                    state.lean1 = vec![0; bytes];
                    state.lean2 = vec![0; bytes];
                }
                let at = first * row_bytes..(first + n) * row_bytes;
                state.lean1[at.clone()].copy_from_slice(&band.lean1);
                state.lean2[at].copy_from_slice(&band.lean2);
            }
            state.row_bytes = row_bytes;
            state.stats = state.stats.merge(stats);
            state.rows += n as u64;
        }
        self.pool.give(band);
    }
}
