//! Level 1 of a pair packed while the pass over level 0 filters it: the pass's [`PassSink`]
//! for the containers written after the pass (EXR, whose tiles are compressed in file
//! order; KTX2, whose levels go smallest first). Level 0 is packed from the chain then; but
//! level 1, kept as eight moments a texel (128 MiB in f32 at 4096^2), is packed band by band
//! instead, the form the writers need, and waits for its turn in a scratch file
//! ([`Spill`]: in the page cache, not in the bake's memory; 64 MiB for an rgba16f pair).

use std::sync::Mutex;

use lean_core::mip::LevelRow;
use lean_core::mip::level_size;
use lean_core::pass::{LevelOneRows, LevelZeroRows, PassSink};
use lean_core::storage::{EarlyPacker, KeptLevelOne, PackStats};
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
        let whole = whole_level_one(state.error, state.rows, height, "packed")?;
        Ok(whole.then(|| PackedLevelOne {
            spill: self.spill,
            row_bytes: state.row_bytes,
            height: height as usize,
            stats: state.stats,
        }))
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

/// What a level-1 store holds once the pass is over: its first write error; `false` where no
/// row came (the chain kept level 1), `true` for all `height` rows, an error for some.
fn whole_level_one(error: Option<Error>, rows: u64, height: u32, how: &str) -> Result<bool> {
    if let Some(e) = error {
        return Err(e);
    }
    match rows {
        0 => Ok(false),
        n if n == height as u64 => Ok(true),
        n => Err(Error::Unsupported(format!(
            "level 1 was not {how} whole ({n} of {height} rows)"
        ))),
    }
}

/// Level 1's moments as the pass filters it, for a pair whose codes cannot be made before the
/// pass is over (unorm at the map's own scale, which is its largest slope): the pass's
/// [`PassSink`] that takes level 1 and sets its rows aside in a scratch file ([`Spill`]: the
/// page cache, not the bake's memory; 128 MiB of f32 moments at 4096^2), so that the chain
/// need not hold them. Read back a row at a time as [`KeptLevelOne`].
pub struct LevelOneMomentsStore {
    spill: Spill,
    state: Mutex<MomentsState>,
}

#[derive(Default)]
struct MomentsState {
    /// Rows kept so far.
    rows: u64,
    /// Bytes of a row of moments.
    row_bytes: usize,
    /// The first write error; no band is written after it.
    error: Option<Error>,
}

/// Level 1's moments, kept whole in the store's scratch file (see [`LevelOneMomentsStore`]).
pub struct LevelOneMoments {
    spill: Spill,
    row_bytes: usize,
    /// The first read error: its row read as zeros, and the bake fails with it.
    error: Mutex<Option<Error>>,
}

impl LevelOneMomentsStore {
    /// A store whose scratch file is in `dir` (the outputs' folder).
    pub fn new(dir: &std::path::Path) -> Result<Self> {
        Ok(Self {
            spill: Spill::create_in(dir)?,
            state: Mutex::default(),
        })
    }

    /// After the pass: level 1's moments (`height` rows, the chain's level-1 height), or
    /// `None` where the chain kept level 1 and no row came. A band the scratch file refused
    /// is the error.
    pub fn finish(self, height: u32) -> Result<Option<LevelOneMoments>> {
        let state = self.state.into_inner().unwrap_or_else(|e| e.into_inner());
        let whole = whole_level_one(state.error, state.rows, height, "kept")?;
        Ok(whole.then(|| LevelOneMoments {
            spill: self.spill,
            row_bytes: state.row_bytes,
            error: Mutex::default(),
        }))
    }
}

impl PassSink for LevelOneMomentsStore {
    fn takes_level_zero(&self) -> bool {
        false
    }

    fn rows(&self, _rows: LevelZeroRows<'_>) {}

    fn takes_level_one(&self) -> bool {
        true
    }

    fn level_one(&self, rows: LevelOneRows<'_>) {
        let lock = || self.state.lock().unwrap_or_else(|e| e.into_inner());
        if lock().error.is_some() {
            return;
        }
        let bytes: Vec<u8> = match rows.moments {
            LevelRow::F32(v) => v.iter().flatten().flat_map(|c| c.to_le_bytes()).collect(),
            LevelRow::F64(v) => v.iter().flatten().flat_map(|c| c.to_le_bytes()).collect(),
            LevelRow::Normals(_) => unreachable!("level 1 is moments"),
        };
        let n = rows.moments.len() / rows.width as usize;
        let row_bytes = bytes.len() / n.max(1);
        let written = self
            .spill
            .write_at(&bytes, (rows.first_row as usize * row_bytes) as u64);
        let mut state = lock();
        match written {
            Ok(()) => {
                state.row_bytes = row_bytes;
                state.rows += n as u64;
            }
            Err(e) => {
                state.error.get_or_insert(e);
            }
        }
    }
}

impl LevelOneMoments {
    /// The first row that could not be read back, if any: the bake that packed from these
    /// moments fails with it.
    pub fn check(&self) -> Result<()> {
        match self.error.lock().unwrap_or_else(|e| e.into_inner()).take() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// Row `y`'s bytes, or zeros (the error kept) where the scratch file cannot give them.
    fn row_bytes_of(&self, y: u32, bytes: &mut Vec<u8>) {
        bytes.resize(self.row_bytes, 0);
        if let Err(e) = self.spill.read_at(bytes, y as u64 * self.row_bytes as u64) {
            bytes.fill(0);
            let mut error = self.error.lock().unwrap_or_else(|e| e.into_inner());
            error.get_or_insert(e);
        }
    }
}

impl KeptLevelOne for LevelOneMoments {
    fn row_f32(&self, y: u32, bytes: &mut Vec<u8>, out: &mut Vec<[f32; 8]>) {
        self.row_bytes_of(y, bytes);
        out.clear();
        out.extend(bytes.chunks_exact(32).map(|t| {
            std::array::from_fn(|c| f32::from_le_bytes(t[c * 4..c * 4 + 4].try_into().unwrap()))
        }));
    }

    fn row_f64(&self, y: u32, bytes: &mut Vec<u8>, out: &mut Vec<[f64; 8]>) {
        self.row_bytes_of(y, bytes);
        out.clear();
        out.extend(bytes.chunks_exact(64).map(|t| {
            std::array::from_fn(|c| f64::from_le_bytes(t[c * 8..c * 8 + 8].try_into().unwrap()))
        }));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lean_core::mip::LevelRow;

    /// A store fed `rows` rows of 3 texels of f32 moments (texel `x` of row `y` holds
    /// `y * 100 + x * 10 + c` in channel `c`), bands handed over last first.
    fn kept(dir: &std::path::Path, rows: u32) -> LevelOneMoments {
        let store = LevelOneMomentsStore::new(dir).unwrap();
        let texel = |y: u32, x: u32| std::array::from_fn(|c| (y * 100 + x * 10) as f32 + c as f32);
        for first in (0..rows).step_by(2).rev() {
            let band: Vec<[f32; 8]> = (first..(first + 2).min(rows))
                .flat_map(|y| (0..3).map(move |x| texel(y, x)))
                .collect();
            store.level_one(LevelOneRows {
                level0: (6, 2 * rows),
                width: 3,
                first_row: first,
                moments: LevelRow::F32(&band),
            });
        }
        store.finish(rows).unwrap().expect("every row was kept")
    }

    /// Rows kept out of order come back in the chain's values, a row at a time.
    #[test]
    fn kept_rows_read_back_as_they_were_handed() {
        let dir = tempfile::tempdir().unwrap();
        let kept = kept(dir.path(), 5);
        let (mut bytes, mut out) = (Vec::new(), Vec::new());
        for y in [4, 0, 2, 3, 1] {
            kept.row_f32(y, &mut bytes, &mut out);
            let expected: Vec<[f32; 8]> = (0..3)
                .map(|x| std::array::from_fn(|c| (y * 100 + x * 10) as f32 + c as f32))
                .collect();
            assert_eq!(out, expected, "row {y}");
        }
        kept.check().unwrap();
    }

    /// A row the scratch file cannot give back reads as zeros, and the store keeps the error,
    /// naming the outputs' folder, for the bake to fail with.
    #[test]
    fn a_row_that_cannot_be_read_back_fails_the_check() {
        let dir = tempfile::tempdir().unwrap();
        let kept = kept(dir.path(), 4);
        kept.spill.truncate_for_tests(2 * 96);
        let (mut bytes, mut out) = (Vec::new(), Vec::new());
        kept.row_f32(1, &mut bytes, &mut out);
        assert_eq!(out[2][7], 127.0, "a row before the cut reads as kept");
        kept.check().unwrap();
        kept.row_f32(3, &mut bytes, &mut out);
        assert_eq!(out, vec![[0.0; 8]; 3]);
        let e = kept.check().unwrap_err();
        let message = e.to_string();
        assert!(message.contains("scratch file of level 1"), "{message}");
        assert!(
            message.contains(&dir.path().display().to_string()),
            "{message}"
        );
    }
}
