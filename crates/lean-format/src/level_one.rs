//! Level 1 of a pair packed while the pass over level 0 filters it: the pass's [`PassSink`]
//! for the containers written after the pass (EXR, whose tiles are compressed in file
//! order; KTX2, whose levels go smallest first). Level 0 is packed from the chain then; but
//! level 1, kept as eight moments a texel (128 MiB in f32 at 4096^2), is kept packed
//! instead (64 MiB for an rgba16f pair), the form the writers need anyway.

use std::sync::Mutex;

use lean_core::mip::level_size;
use lean_core::pass::{LevelOneRows, LevelZeroRows, PassSink};
use lean_core::storage::{EarlyPacker, PackStats};
use lean_core::{Error, Result};

use crate::band::BandPool;

/// Packs level 1 of both textures as the pass filters it (see the module docs).
pub struct LevelOneStore {
    packer: EarlyPacker,
    pool: BandPool,
    state: Mutex<PackedLevelOne>,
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
    pub fn new(packer: EarlyPacker) -> Self {
        Self {
            packer,
            pool: BandPool::default(),
            state: Mutex::default(),
        }
    }

    /// After the pass: level 1 packed, where the pass handed it over (`height` rows, the
    /// chain's level-1 height); `None` where the chain kept level 1 and no row came.
    pub fn finish(self, height: u32) -> Result<Option<PackedLevelOne>> {
        let packed = self.state.into_inner().unwrap_or_else(|e| e.into_inner());
        match packed.rows {
            0 => Ok(None),
            n if n == height as u64 => Ok(Some(packed)),
            n => Err(Error::Unsupported(format!(
                "level 1 was not packed whole ({n} of {height} rows)"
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
        let mut band = self.pool.take(n * row_bytes);
        let stats =
            self.packer
                .pack_level_one(rows, &mut band.lean1, &mut band.lean2, &mut band.scratch);
        {
            let mut state = self.state.lock().unwrap_or_else(|e| e.into_inner());
            if state.lean1.is_empty() {
                // The first band sizes the level (zeroed by the allocator: pages are touched
                // as bands land).
                let bytes = level_size(rows.level0.1, 1) as usize * row_bytes;
                state.lean1 = vec![0; bytes];
                state.lean2 = vec![0; bytes];
                state.row_bytes = row_bytes;
            }
            let at = rows.first_row as usize * row_bytes..(rows.first_row as usize + n) * row_bytes;
            state.lean1[at.clone()].copy_from_slice(&band.lean1);
            state.lean2[at].copy_from_slice(&band.lean2);
            state.stats = state.stats.merge(stats);
            state.rows += n as u64;
        }
        self.pool.give(band);
    }
}
