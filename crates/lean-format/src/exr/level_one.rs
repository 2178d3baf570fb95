//! Level 1 of an EXR pair compressed as the pass makes it: each row of level-1 tiles is cut
//! and ZIP-compressed as soon as all its rows have come (in whatever order the pass's bands
//! finish), and only the compressed tiles wait for their turn in the files (about half the
//! packed level's bytes). The tiles are those [`super::write_pair_streamed`] would make from
//! the packed rows: the same bytes.

use std::collections::HashMap;
use std::ops::Range;
use std::sync::Mutex;

use exr::meta::TileIndices;
use lean_core::storage::PackStats;
use rayon::prelude::*;

use super::{Rows, TILE, band_tiles, zip};

/// Collects level 1's rows into rows of tiles and compresses each when it is complete.
pub(crate) struct TileRows {
    /// Every tile of the files, in file order (both files share it).
    tiles: Vec<TileIndices>,
    /// Per row of level-1 tiles, its tiles' indices in `tiles`.
    rows_of: Vec<Range<usize>>,
    width: usize,
    height: usize,
    row_bytes: usize,
    bytes_per_sample: usize,
    state: Mutex<State>,
}

#[derive(Default)]
struct State {
    /// Rows of tiles under way: both files' rows so far, and how many have come.
    open: HashMap<usize, ([Vec<u8>; 2], usize)>,
    /// Both files' compressed tiles: (index in file order, bytes).
    done: [Vec<(usize, Vec<u8>)>; 2],
}

/// Level 1's compressed tiles of both files, and what packing it cost.
pub struct CompressedLevelOne {
    /// Per file, by index in file order (level 1's tiles are consecutive).
    chunks: [Vec<(usize, Vec<u8>)>; 2],
    pub stats: PackStats,
}

impl CompressedLevelOne {
    /// File `f`'s compressed tiles `range` (indices in file order).
    pub(crate) fn tiles(&self, f: usize, range: Range<usize>) -> &[(usize, Vec<u8>)] {
        let chunks = &self.chunks[f];
        let first = chunks.first().map_or(0, |c| c.0);
        let at = range.start.saturating_sub(first).min(chunks.len());
        let end = (range.end.saturating_sub(first)).min(chunks.len());
        &chunks[at..end]
    }
}

impl TileRows {
    /// The collector of level 1 (`width` x `height`) of files whose tiles are `tiles`, texels
    /// of four samples of `bytes_per_sample`.
    pub fn new(
        tiles: Vec<TileIndices>,
        (width, height): (u32, u32),
        bytes_per_sample: usize,
    ) -> Self {
        let mut rows_of: Vec<Range<usize>> = vec![0..0; (height as usize).div_ceil(TILE)];
        for (i, t) in tiles.iter().enumerate() {
            if t.location.level_index.x() == 1 {
                let r = &mut rows_of[t.location.tile_index.y()];
                *r = if r.start == r.end {
                    i..i + 1
                } else {
                    r.start..i + 1
                };
            }
        }
        Self {
            tiles,
            rows_of,
            width: width as usize,
            height: height as usize,
            row_bytes: width as usize * 4 * bytes_per_sample,
            bytes_per_sample,
            state: Mutex::default(),
        }
    }

    /// Rows `first..first + n` of both files (packed, `row_bytes` each): copied into their
    /// rows of tiles, and each row of tiles they complete compressed.
    pub fn add(&self, first: usize, bands: [&[u8]; 2]) {
        let n = bands[0].len() / self.row_bytes;
        let mut complete = Vec::new();
        {
            let mut state = self.lock();
            for r in first / TILE..(first + n).div_ceil(TILE) {
                let y0 = r * TILE;
                let h = TILE.min(self.height - y0);
                let (bytes, count) = state.open.entry(r).or_insert_with(|| {
                    let empty = vec![0u8; h * self.row_bytes];
                    ([empty.clone(), empty], 0)
                });
                // The band's rows inside this row of tiles.
                let (from, to) = (first.max(y0), (first + n).min(y0 + h));
                for (dst, src) in bytes.iter_mut().zip(bands) {
                    let span = (from - first) * self.row_bytes..(to - first) * self.row_bytes;
                    dst[(from - y0) * self.row_bytes..][..span.len()].copy_from_slice(&src[span]);
                }
                *count += to - from;
                if *count == h {
                    complete.push((r, state.open.remove(&r).expect("just filled").0));
                }
            }
        }
        for (r, bytes) in complete {
            let compressed = bytes.each_ref().map(|b| self.compress(r, b));
            let mut state = self.lock();
            for (done, c) in state.done.iter_mut().zip(compressed) {
                done.extend(c);
            }
        }
    }

    /// Row of tiles `r` of one file (its packed rows), compressed.
    fn compress(&self, r: usize, bytes: &[u8]) -> Vec<(usize, Vec<u8>)> {
        let rows = Rows {
            bytes,
            row_bytes: self.row_bytes,
            width: self.width,
            y0: r * TILE,
            height: TILE.min(self.height - r * TILE),
        };
        band_tiles(
            &self.tiles,
            self.rows_of[r].clone(),
            &rows,
            (4, self.bytes_per_sample),
        )
        .into_par_iter()
        .map(|(index, _, block)| {
            let mut bytes = zip::compress(&block.data);
            // Held until level 1's turn: without the compressor's worst-case capacity.
            bytes.shrink_to_fit();
            (index, bytes)
        })
        .collect()
    }

    /// After the pass: every tile compressed, in file order; `None` where a row is missing.
    pub fn finish(self, stats: PackStats) -> Option<CompressedLevelOne> {
        let state = self.state.into_inner().unwrap_or_else(|e| e.into_inner());
        let expected: usize = self.rows_of.iter().map(|r| r.len()).sum();
        let mut chunks = state.done;
        for c in &mut chunks {
            c.sort_unstable_by_key(|(index, _)| *index);
        }
        (state.open.is_empty() && chunks.iter().all(|c| c.len() == expected))
            .then_some(CompressedLevelOne { chunks, stats })
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }
}
