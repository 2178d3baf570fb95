//! Level 1 of a pair packed while the pass over level 0 filters it: the pass's [`PassSink`]
//! for the containers written after the pass (EXR, whose tiles are compressed in file
//! order; KTX2, whose levels go smallest first). Level 0 is packed from the chain then; but
//! level 1, kept as eight moments a texel (128 MiB in f32 at 4096^2), is packed band by band
//! instead, the form the writers need, and waits for its turn in a scratch file
//! ([`Spill`]: in the page cache, not in the bake's memory; 64 MiB for an rgba16f pair).

use std::sync::Mutex;

use lean_core::mip::level_size;
use lean_core::pass::{LevelOneRows, LevelZeroRows, PassSink};
use lean_core::storage::{EarlyPacker, PackStats};
use lean_core::{Error, Result};

use crate::band::BandPool;
use crate::spill::Spill;

/// Packs level 1 of both textures as the pass filters it (see the module docs).
pub struct LevelOneStore {
    packer: EarlyPacker,
    pool: BandPool,
    spill: Spill,
    state: Mutex<State>,
}

#[derive(Default)]
struct State {
    stats: PackStats,
    /// Rows packed so far.
    rows: u64,
    /// Bytes of a row of one texture.
    row_bytes: usize,
    /// The first write error; no band is written after it.
    error: Option<Error>,
}

/// Level 1 of both textures, packed: rows of `row_bytes`, one after the other, lean1's then
/// lean2's, in the store's scratch file.
pub struct PackedLevelOne {
    spill: Spill,
    pub row_bytes: usize,
    /// Rows of level 1.
    height: usize,
    pub stats: PackStats,
}

impl PackedLevelOne {
    /// Rows `first..first + n` of both textures, into `lean1` and `lean2` (resized to fit).
    pub fn read_rows(
        &self,
        first: usize,
        n: usize,
        (lean1, lean2): (&mut Vec<u8>, &mut Vec<u8>),
    ) -> Result<()> {
        let len = n * self.row_bytes;
        let at = (first * self.row_bytes) as u64;
        let second = (self.height * self.row_bytes) as u64;
        lean1.resize(len, 0);
        lean2.resize(len, 0);
        self.spill.read_at(lean1, at)?;
        self.spill.read_at(lean2, second + at)
    }
}

impl LevelOneStore {
    /// A store whose scratch file is in `dir` (the outputs' folder).
    pub fn new(packer: EarlyPacker, dir: &std::path::Path) -> Result<Self> {
        Ok(Self {
            packer,
            pool: BandPool::default(),
            spill: Spill::create_in(dir)?,
            state: Mutex::default(),
        })
    }

    /// After the pass: level 1 packed, where the pass handed it over (`height` rows, the
    /// chain's level-1 height); `None` where the chain kept level 1 and no row came. A band
    /// the scratch file refused is the error.
    pub fn finish(self, height: u32) -> Result<Option<PackedLevelOne>> {
        let state = self.state.into_inner().unwrap_or_else(|e| e.into_inner());
        if let Some(e) = state.error {
            return Err(e);
        }
        match state.rows {
            0 => Ok(None),
            n if n == height as u64 => Ok(Some(PackedLevelOne {
                spill: self.spill,
                row_bytes: state.row_bytes,
                height: height as usize,
                stats: state.stats,
            })),
            n => Err(Error::Unsupported(format!(
                "level 1 was not packed whole ({n} of {height} rows)"
            ))),
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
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
        if self.lock().error.is_some() {
            return;
        }
        let row_bytes = self.packer.row_bytes(rows.width);
        let n = rows.moments.len() / rows.width as usize;
        let at = (rows.first_row as usize * row_bytes) as u64;
        let second = (level_size(rows.level0.1, 1) as usize * row_bytes) as u64;
        let mut band = self.pool.take(n * row_bytes);
        let stats =
            self.packer
                .pack_level_one(rows, &mut band.lean1, &mut band.lean2, &mut band.scratch);
        let written = self
            .spill
            .write_at(&band.lean1, at)
            .and_then(|()| self.spill.write_at(&band.lean2, second + at));
        self.pool.give(band);
        let mut state = self.lock();
        match written {
            Ok(()) => {
                state.row_bytes = row_bytes;
                state.stats = state.stats.merge(stats);
                state.rows += n as u64;
            }
            Err(e) => {
                state.error.get_or_insert(e);
            }
        }
    }
}
