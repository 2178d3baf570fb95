//! What the pass over level 0 hands out while it runs, and to whom.

use glam::Vec3;

use crate::error::Result;
use crate::mip::LevelRow;

/// Decoded level-0 rows handed out by the pass over level 0 while it runs.
#[derive(Debug, Clone, Copy)]
pub struct LevelZeroRows<'a> {
    /// Texels per row (the width of level 0).
    pub width: u32,
    /// The first row of the band.
    pub first_row: u32,
    /// `normals.len() / width` whole rows of normals, row-major: bit for bit those of
    /// [`crate::normal::decode_normals`].
    pub normals: &'a [Vec3],
    /// Largest `|B.x|` or `|B.y|` of these rows (in f32).
    pub max_abs_slope: f32,
}

/// Rows of MIP level 1 handed out by the pass over level 0 as each band completes them, to a
/// sink that takes them ([`PassSink::takes_level_one`]).
#[derive(Debug, Clone, Copy)]
pub struct LevelOneRows<'a> {
    /// The size of level 0 (which precedes level 1 in a file).
    pub level0: (u32, u32),
    /// Texels per row (the width of level 1).
    pub width: u32,
    /// The first row of the band, in level 1.
    pub first_row: u32,
    /// Whole rows of level 1, row-major, in the chain's precision: bit for bit the rows a
    /// chain that keeps level 1 holds.
    pub moments: LevelRow<'a>,
}

/// Receives what the pass over level 0 produces while it runs: where the sink asks for them,
/// every row of level 0 exactly once and every row of level 1 exactly once; in bands of
/// whole rows, in no particular order, from any of the pass's threads. A bake packs and
/// writes them there, so that level 0 is decoded once, its packing overlaps the image
/// decoder, and level 1 (eight moments a texel: 128 MiB in f32 at 4096^2) is never stored.
/// A sink that fails keeps its error for its owner to collect: the pass does not stop.
pub trait PassSink: Sync {
    /// Whether the sink takes level 0 (the default). A sink that takes only level 1 spares
    /// the pass the copy of each band's normals.
    fn takes_level_zero(&self) -> bool {
        true
    }

    /// A band of level 0 (only when [`PassSink::takes_level_zero`]).
    fn rows(&self, rows: LevelZeroRows<'_>);

    /// Whether the sink takes level 1 too. The chain then does not keep level 1 where the
    /// pass can filter level 2 band by band (each level-2 row's level-1 rows inside one band,
    /// as for any even level-1 height): it keeps level 2 and what validation reads of level 1
    /// ([`crate::validate::PassSums`]), and
    /// [`crate::mip::LeanChain::first_stored`] is 2. Elsewhere the chain keeps
    /// level 1 and the sink gets no level-1 rows.
    fn takes_level_one(&self) -> bool {
        false
    }

    /// A band of level 1 (only when [`PassSink::takes_level_one`]).
    fn level_one(&self, _rows: LevelOneRows<'_>) {}
}

/// Where a sink that encodes level 1 puts each band instead of keeping it: at its place in
/// the textures' files, where their layout fixes level 1's offset before the pass (a DDS file
/// holds level 1 right after level 0). Like the sink, it runs on the pass's threads, in no
/// particular order, and keeps its first error for its owner.
pub trait LevelOnePlacer: Sync {
    /// Bytes of texture `texture`'s level 1 (0: the first texture), `offset` bytes into it.
    fn place(&self, texture: usize, offset: u64, bytes: &[u8]);
}

/// Where a sink sets bytes aside until after the pass, outside the bake's memory (a scratch
/// file: lean-format's `Spill`): written at offsets from the pass's threads, read back later.
pub trait Scratch: Sync {
    /// Write `bytes` at `offset`.
    fn write_at(&self, bytes: &[u8], offset: u64) -> Result<()>;
    /// Fill `buf` from `offset`.
    fn read_at(&self, buf: &mut [u8], offset: u64) -> Result<()>;
}
