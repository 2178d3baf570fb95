//! The CLEAN layout's one texture: `(B.x, B.y, m, 1)` per texel, every level of the exact
//! chain, in a float type (half or float), or `(B.x + c, B.y + c, m + d)` in unsigned BC6H
//! blocks, `c` a slope offset that makes the slopes positive and `d` a moment offset that
//! keeps `m` out of the range near 0 where half floats crowd (the unorm types are refused,
//! docs/FORMATS.md says why).
//!
//! Storing rounds `B` and `m` separately, so the per-axis variance a shader rebuilds,
//! `m - |B|^2 / 2`, carries their rounding magnified by the cancellation, as the pair's
//! `M - B^2` does: the error is measured against the f64 chain and reported as the pair's is
//! (`max_cov_error`, and `s_max` from it). Where rounding leaves the stored variance negative
//! (a nearly flat footprint), `m` is raised to the nearest value that keeps it at least 0
//! (the pair's PSD repair, counted in `psd_fixes`). Blocks cannot be nudged texel by texel:
//! there `psd_fixes` counts the texels whose decoded variance is negative, which every
//! reader clamps to 0 (the shader pack's `layout_sample`, [`CleanTexel::variance`]).

use std::sync::Mutex;

use half::f16;
use rayon::prelude::*;

use super::CleanTexel;
use crate::error::{Error, Param, Result};
use crate::mip::{LeanChain, LevelRow};
use crate::names::Named;
use crate::pass::{LevelOneRows, LevelZeroRows, PassSink, Scratch};
use crate::storage::block::{Bc6hQuality, BlockFormat};
use crate::storage::{
    LevelOrder, PackStats, PlainTexture, StorageFormat, TextureFormat, TextureShape,
};

/// The texture and what storing it cost.
#[derive(Debug, Clone, PartialEq)]
pub struct CleanTexture {
    pub texture: PlainTexture,
    /// Largest |stored - exact| per-axis variance over every texel and level
    /// (`max_cov_error`), and the texels whose `m` was raised (`psd_fixes`).
    pub stats: PackStats,
    /// What a reader subtracts from the first two channels to get `B`: 0 in the float
    /// formats; in BC6H, which holds no negative values, twice the largest |B| of the chain.
    pub slope_offset: f64,
    /// What a reader subtracts from the third channel to get `m`: 0 in the float formats;
    /// in BC6H the largest `m` of the chain (base variance included).
    pub moment_offset: f64,
}

/// How a CLEAN texture stores its texels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CleanStorage {
    /// Half or float channels.
    Float(StorageFormat),
    /// Unsigned BC6H blocks with a slope offset.
    Bc6h,
}

/// The storage of a CLEAN texture in `format`: half, float or BC6H. Unorm would need the
/// pair's packing scale for `B` and a second one for `m`, and its 8 bits cancel worse than
/// half's 11 (not offered).
pub fn check_format(format: TextureFormat) -> Result<CleanStorage> {
    match format {
        TextureFormat::Plain(f) if f.is_float() => Ok(CleanStorage::Float(f)),
        TextureFormat::Plain(f) => Err(Error::invalid(
            Param::Format,
            format!(
                "{} is a unorm type; the clean layout stores signed slopes and their unbounded second moment in rgba16f, rgba32f or bc (BC6H)",
                f.name()
            ),
        )),
        TextureFormat::Bc => Ok(CleanStorage::Bc6h),
    }
}

/// Every level of `chain` as a CLEAN texture in `format` (half, float or BC6H:
/// [`check_format`]), `base_variance` added to `m` (a base specular power baked in, as the
/// pair's `PackOptions::base_variance` adds it to `M.xx` and `M.yy`).
pub fn texture(
    chain: &LeanChain,
    format: TextureFormat,
    base_variance: f64,
) -> Result<CleanTexture> {
    texture_with(chain, format, base_variance, None)
}

/// [`texture`], with level 1 from `level_one` where the chain's went to the pass's sink, a
/// [`CleanLevelOne`], which packed it or set aside the moments BC6H reads
/// ([`HandedLevelOne`]).
pub fn texture_with(
    chain: &LeanChain,
    format: TextureFormat,
    base_variance: f64,
    level_one: Option<HandedLevelOne<'_>>,
) -> Result<CleanTexture> {
    let bands = CleanBands::new(chain, format, base_variance, level_one)?;
    let shape = bands.shape();
    let (slope_offset, moment_offset) = bands.offsets();
    let mut levels: Vec<Vec<u8>> = vec![Vec::new(); shape.sizes.len()];
    let stats = bands.encode(LevelOrder::FinestFirst, |k, bytes| {
        levels[k].extend_from_slice(bytes);
        Ok(())
    })?;
    Ok(CleanTexture {
        texture: PlainTexture::from_shape(shape, levels),
        stats,
        slope_offset,
        moment_offset,
    })
}

/// A thread's room for a row: level 0's decoded normals, or kept moments read back.
#[derive(Default)]
struct RowBufs {
    normals: Vec<glam::Vec3>,
    bytes: Vec<u8>,
}

/// Rows of a level [`CleanBands::encode`] makes at a time: a multiple of 4 (BC6H's blocks).
const BAND_ROWS: u32 = 64;

/// A CLEAN texture made band by band: its storage, and in BC6H the offsets, found before the
/// first block (they take a pass over the whole chain), so that a file's header can carry them
/// before its texels.
pub struct CleanBands<'a> {
    chain: &'a LeanChain,
    /// Level 1 packed by the pass (half or float), handed over in its turn.
    packed: Option<(PackedLevelOne<'a>, PackStats)>,
    /// Level 1's moments kept by the pass (BC6H), read in place of the chain's.
    moments: Option<LevelOneMoments<'a>>,
    /// The first error reading them back from a scratch (their texels read as 0 after it).
    read_error: Mutex<Option<Error>>,
    storage: CleanStorage,
    base_variance: f64,
    /// The slope and moment offsets ([`CleanTexture::slope_offset`], `moment_offset`).
    offsets: (f64, f64),
    /// The BC6H encoder's search ([`CleanBands::bc6h_quality`]).
    quality: Bc6hQuality,
}

impl<'a> CleanBands<'a> {
    /// The texture of `chain` in `format` ([`texture`]'s checks), its offsets found; level 1
    /// from `level_one` where the pass handed it to a [`CleanLevelOne`] (the chain then does
    /// not hold it). Refuses a handed level of the other storage's kind.
    pub fn new(
        chain: &'a LeanChain,
        format: TextureFormat,
        base_variance: f64,
        level_one: Option<HandedLevelOne<'a>>,
    ) -> Result<Self> {
        let storage = check_format(format)?;
        if !(base_variance.is_finite() && base_variance >= 0.0) {
            return Err(Error::invalid(
                Param::BaseVariance,
                format!("{base_variance} must be a finite variance, 0 or more"),
            ));
        }
        let (packed, moments) = match (level_one, storage) {
            (None, _) => (None, None),
            (Some(HandedLevelOne::Packed(level, st)), CleanStorage::Float(_)) => {
                (Some((level, st)), None)
            }
            (Some(HandedLevelOne::Moments(m)), CleanStorage::Bc6h) => (None, Some(m)),
            (Some(_), _) => {
                return Err(Error::Parameter(
                    "level 1 was handed over for another storage than the texture's".into(),
                ));
            }
        };
        let mut bands = Self {
            chain,
            packed,
            moments,
            read_error: Mutex::new(None),
            storage,
            base_variance,
            offsets: (0.0, 0.0),
            quality: Bc6hQuality::default(),
        };
        if storage == CleanStorage::Bc6h {
            bands.offsets = bands.bc6h_offsets();
            bands.check_reads()?;
        }
        Ok(bands)
    }

    /// BC6H's blocks encoded at `quality` (the float formats ignore it).
    pub fn bc6h_quality(self, quality: Bc6hQuality) -> Self {
        Self { quality, ..self }
    }

    /// The texture's texel type and level sizes.
    pub fn shape(&self) -> TextureShape {
        let level0 = self.chain.level_dims(0);
        match self.storage {
            CleanStorage::Float(f) => TextureShape::chain(f, 4, None, level0),
            CleanStorage::Bc6h => {
                let block = BlockFormat::Bc6h;
                TextureShape::chain(block.source_format(), 3, Some(block), level0)
            }
        }
    }

    /// What a reader subtracts from the slopes and from `m`: 0 and 0 in half or float.
    pub fn offsets(&self) -> (f64, f64) {
        self.offsets
    }

    /// Every level in `order`, `BAND_ROWS` rows at a time, each band's bytes handed to `put`
    /// as soon as they are made (level 1 whole where the pass packed it). Returns what storing
    /// cost; `put`'s error stops it.
    pub fn encode(
        mut self,
        order: LevelOrder,
        mut put: impl FnMut(usize, &[u8]) -> Result<()> + Send,
    ) -> Result<PackStats> {
        let mut stats = PackStats::default();
        // Each band is made while the one before is handed over (written, compressed).
        let mut pending: Option<(usize, Vec<u8>)> = None;
        let mut hand_over = |pending: Option<(usize, Vec<u8>)>| match pending {
            Some((k, bytes)) => put(k, &bytes),
            None => Ok(()),
        };
        for k in order.levels(self.chain.level_count()) {
            let mut handed = if k == 1 { self.packed.take() } else { None };
            let h = self.chain.level_dims(k).1;
            let rows = BAND_ROWS;
            for rows in (0..h.div_ceil(rows)).map(|b| b * rows..((b + 1) * rows).min(h)) {
                let (written, made) = rayon::join(
                    || hand_over(pending.take()),
                    || -> Result<(Vec<u8>, PackStats)> {
                        match (&mut handed, self.storage) {
                            // Its stats count once, with its first band.
                            (Some((level, level_stats)), _) => {
                                Ok((level.band(rows)?, std::mem::take(level_stats)))
                            }
                            (None, CleanStorage::Float(f)) => Ok(self.float_rows(f, k, rows)),
                            (None, CleanStorage::Bc6h) => Ok(self.bc6h_rows(k, rows)),
                        }
                    },
                );
                written?;
                let (bytes, band_stats) = made?;
                stats = stats.merge(band_stats);
                pending = Some((k, bytes));
            }
        }
        // A band made of moments that could not be read back fails the texture (which the
        // caller then does not keep).
        self.check_reads()?;
        hand_over(pending)?;
        Ok(stats)
    }

    /// Visit row `y` of level `k` texel by texel: level 1 from the pass's kept moments where
    /// it has them, else from the chain (`buf` for level 0's decoded normals and the kept
    /// moments' bytes). A row the scratch cannot give reads as 0, and its error is kept.
    fn for_each_texel(&self, k: usize, y: u32, buf: &mut RowBufs, mut f: impl FnMut(CleanTexel)) {
        match (&self.moments, k) {
            (Some(m), 1) => {
                if let Err(e) = m.row(y, &mut buf.bytes, &mut f) {
                    let mut error = self.read_error.lock().unwrap_or_else(|e| e.into_inner());
                    error.get_or_insert(e);
                }
            }
            _ => {
                let row = self.chain.row(k, y, &mut buf.normals);
                (0..row.len()).for_each(|x| f(CleanTexel::from_moments(row.texel_f64(x))));
            }
        }
    }

    /// The first error reading the kept moments back.
    fn check_reads(&self) -> Result<()> {
        match self
            .read_error
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .take()
        {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// Rows `rows` of level `k` in half or float.
    fn float_rows(
        &self,
        format: StorageFormat,
        k: usize,
        rows: std::ops::Range<u32>,
    ) -> (Vec<u8>, PackStats) {
        let w = self.chain.level_dims(k).0;
        let row_bytes = row_bytes(format, w);
        let mut bytes = vec![0u8; row_bytes * rows.len()];
        let stats = bytes
            .par_chunks_mut(row_bytes)
            .enumerate()
            .map_init(<(Vec<_>, RowChannels)>::default, |(buf, half), (i, row)| {
                // A row at a time: level 0's normals are decoded once per row, not per texel.
                let y = rows.start + i as u32;
                pack_row(
                    format,
                    self.base_variance,
                    self.chain.row(k, y, buf),
                    row,
                    half,
                )
            })
            .reduce(PackStats::default, PackStats::merge);
        (bytes, stats)
    }

    /// Rows `rows` (starting on a multiple of 4) of level `k` in BC6H, a row of blocks at a
    /// time, each decoded again to measure what it cost.
    fn bc6h_rows(&self, k: usize, rows: std::ops::Range<u32>) -> (Vec<u8>, PackStats) {
        let (offset, moment_offset) = self.offsets;
        let block = BlockFormat::Bc6h;
        let (w, h) = self.chain.level_dims(k);
        let bands: Vec<(Vec<u8>, PackStats)> = (rows.start / 4..rows.end.div_ceil(4))
            .into_par_iter()
            .map_init(RowBufs::default, |buf, band| {
                let rows = (h - band * 4).min(4);
                let mut values = Vec::with_capacity(w as usize * rows as usize * 3);
                let mut exact = Vec::with_capacity(w as usize * rows as usize);
                for y in band * 4..band * 4 + rows {
                    self.for_each_texel(k, y, buf, |t| {
                        let m = t.m + self.base_variance;
                        values.extend([
                            (t.b[0] + offset) as f32,
                            (t.b[1] + offset) as f32,
                            (m + moment_offset) as f32,
                        ]);
                        exact.push(m - (t.b[0] * t.b[0] + t.b[1] * t.b[1]) / 2.0);
                    });
                }
                let bytes = block.encode_with(self.quality, w, rows, &values);
                let decoded = block.decode(w, rows, &bytes);
                let mut st = PackStats::default();
                for (d, e) in decoded.chunks_exact(3).zip(&exact) {
                    let b = [d[0] as f64 - offset, d[1] as f64 - offset];
                    let m = d[2] as f64 - moment_offset;
                    let variance = m - (b[0] * b[0] + b[1] * b[1]) / 2.0;
                    st.max_cov_error = st.max_cov_error.max((variance - e).abs());
                    st.psd_fixes += (variance < 0.0) as u64;
                }
                (bytes, st)
            })
            .collect();
        let mut bytes = Vec::with_capacity(bands.iter().map(|b| b.0.len()).sum());
        let mut stats = PackStats::default();
        for (b, st) in bands {
            bytes.extend(b);
            stats = stats.merge(st);
        }
        (bytes, stats)
    }
}

/// Level 1 of a CLEAN texture from the pass's level-1 rows as they come (a [`PassSink`] that
/// takes level 1 and not level 0), so that the chain need not keep level 1's eight moments a
/// texel, set aside in a [`Scratch`] until its turn: packed in half or float; in BC6H, whose
/// offsets need every level before its first block, the four moments CLEAN reads, half the
/// chain's ([`HandedLevelOne`]).
pub struct CleanLevelOne<'a> {
    storage: CleanStorage,
    base_variance: f64,
    /// Level 1's size.
    size: (u32, u32),
    scratch: &'a dyn Scratch,
    state: Mutex<LevelOneState>,
}

/// What a [`CleanLevelOne`] holds as the bands come.
#[derive(Default)]
struct LevelOneState {
    /// BC6H's moments are in the scratch, in f64 (`Some(true)`) or f32.
    wide: Option<bool>,
    stats: PackStats,
    rows: u32,
    /// The scratch's first error.
    error: Option<Error>,
}

/// Level 1 as a [`CleanLevelOne`] had it at the end of the pass, for [`CleanBands::new`].
pub enum HandedLevelOne<'a> {
    /// Packed in half or float, and what storing it cost.
    Packed(PackedLevelOne<'a>, PackStats),
    /// B and the diagonal second moments (BC6H).
    Moments(LevelOneMoments<'a>),
}

/// Level 1 packed in half or float, in a scratch: rows of `row_bytes`.
pub struct PackedLevelOne<'a> {
    scratch: &'a dyn Scratch,
    row_bytes: usize,
}

impl PackedLevelOne<'_> {
    /// Rows `rows`, read back.
    fn band(&self, rows: std::ops::Range<u32>) -> Result<Vec<u8>> {
        let mut bytes = vec![0u8; rows.len() * self.row_bytes];
        self.scratch
            .read_at(&mut bytes, (rows.start as usize * self.row_bytes) as u64)?;
        Ok(bytes)
    }
}

/// Level 1's `B.x, B.y, M.xx, M.yy` in the chain's precision, bit for bit what the chain
/// would hold (so the texture's bytes are those of a chain that kept level 1), row-major and
/// little-endian in a scratch.
pub struct LevelOneMoments<'a> {
    width: u32,
    /// f64 (else f32).
    wide: bool,
    scratch: &'a dyn Scratch,
}

impl LevelOneMoments<'_> {
    /// Row `y`'s texels, as [`CleanTexel::from_moments`] reads the chain's (`bytes`: room for
    /// the row read back).
    fn row(&self, y: u32, bytes: &mut Vec<u8>, mut f: impl FnMut(CleanTexel)) -> Result<()> {
        let w = self.width as usize;
        let size = if self.wide { 8 } else { 4 };
        bytes.resize(w * 4 * size, 0);
        self.scratch
            .read_at(bytes, (y as usize * w * 4 * size) as u64)?;
        for t in bytes.chunks_exact(4 * size) {
            let c = |i: usize| {
                let b = &t[i * size..(i + 1) * size];
                if self.wide {
                    f64::from_le_bytes(b.try_into().expect("eight bytes"))
                } else {
                    f32::from_le_bytes(b.try_into().expect("four bytes")) as f64
                }
            };
            f(CleanTexel {
                b: [c(0), c(1)],
                m: (c(2) + c(3)) / 2.0,
            });
        }
        Ok(())
    }
}

impl<'a> CleanLevelOne<'a> {
    /// The keeper of level 1 of a `level0`-sized map's texture in `format` (half, float or
    /// BC6H; `None` for the formats [`check_format`] refuses), which sets it aside in
    /// `scratch`.
    pub fn new(
        level0: (u32, u32),
        format: TextureFormat,
        base_variance: f64,
        scratch: &'a dyn Scratch,
    ) -> Option<Self> {
        let storage = check_format(format).ok()?;
        Some(Self {
            storage,
            base_variance,
            size: (
                crate::mip::level_size(level0.0, 1),
                crate::mip::level_size(level0.1, 1),
            ),
            scratch,
            state: Mutex::default(),
        })
    }

    /// Level 1 as kept, where the pass handed every row of it (`None`: it did not); the
    /// scratch's first error.
    pub fn finish(self) -> Result<Option<HandedLevelOne<'a>>> {
        let state = self.state.into_inner().unwrap_or_else(|e| e.into_inner());
        if let Some(e) = state.error {
            return Err(e);
        }
        let (width, height) = self.size;
        if state.rows != height || height == 0 {
            return Ok(None);
        }
        let scratch = self.scratch;
        Ok(Some(match self.storage {
            CleanStorage::Float(f) => HandedLevelOne::Packed(
                PackedLevelOne {
                    scratch,
                    row_bytes: row_bytes(f, width),
                },
                state.stats,
            ),
            CleanStorage::Bc6h => HandedLevelOne::Moments(LevelOneMoments {
                width,
                wide: state.wide.expect("the first band says the precision"),
                scratch,
            }),
        }))
    }

    /// Set a band's four moments aside, at `at` texels into the level.
    fn keep(&self, rows: LevelRow<'_>, at: usize) {
        fn four<T: Copy>(t: &[T; 8]) -> [T; 4] {
            [t[4], t[5], t[6], t[7]]
        }
        let n = (rows.len() / self.size.0 as usize) as u32;
        let (bytes, wide): (Vec<u8>, bool) = match rows {
            LevelRow::F32(src) => (
                src.iter()
                    .flat_map(four)
                    .flat_map(f32::to_le_bytes)
                    .collect(),
                false,
            ),
            LevelRow::F64(src) => (
                src.iter()
                    .flat_map(four)
                    .flat_map(f64::to_le_bytes)
                    .collect(),
                true,
            ),
            LevelRow::Normals(_) => unreachable!("level 1 is moments"),
        };
        let size = if wide { 8 } else { 4 };
        let written = self.scratch.write_at(&bytes, (at * 4 * size) as u64);
        let mut state = self.state.lock().unwrap_or_else(|e| e.into_inner());
        state.wide = Some(wide);
        match written {
            Ok(()) => state.rows += n,
            Err(e) => {
                state.error.get_or_insert(e);
            }
        }
    }
}

impl PassSink for CleanLevelOne<'_> {
    fn takes_level_zero(&self) -> bool {
        false
    }

    fn rows(&self, _rows: LevelZeroRows<'_>) {}

    fn takes_level_one(&self) -> bool {
        true
    }

    fn level_one(&self, rows: LevelOneRows<'_>) {
        let w = rows.width as usize;
        let format = match self.storage {
            CleanStorage::Float(f) => f,
            CleanStorage::Bc6h => {
                return self.keep(rows.moments, rows.first_row as usize * w);
            }
        };
        let row_bytes = row_bytes(format, rows.width);
        let n = rows.moments.len() / w;
        let mut band = vec![0u8; n * row_bytes];
        let stats = band
            .par_chunks_mut(row_bytes)
            .enumerate()
            .map_init(RowChannels::default, |half, (y, row)| {
                let moments = rows.moments.slice(y * w..(y + 1) * w);
                pack_row(format, self.base_variance, moments, row, half)
            })
            .reduce(PackStats::default, PackStats::merge);
        let at = rows.first_row as usize * row_bytes;
        let written = self.scratch.write_at(&band, at as u64);
        let mut state = self.state.lock().unwrap_or_else(|e| e.into_inner());
        if let Err(e) = written {
            state.error.get_or_insert(e);
            return;
        }
        state.stats = state.stats.merge(stats);
        state.rows += n as u32;
    }
}

/// Bytes of a row of `width` texels in half or float.
fn row_bytes(format: StorageFormat, width: u32) -> usize {
    width as usize * 4 * format.channel_bytes()
}

/// One row of a level in half or float from its moments, into `row`; what storing it cost.
/// The row's channels `(B.x, B.y, m, 1)` are rounded and read back a slice at a time, and a
/// texel whose stored variance `m - |B|^2 / 2` rounding left negative has its `m` raised a
/// code at a time until it is not.
fn pack_row(
    format: StorageFormat,
    base_variance: f64,
    moments: LevelRow,
    row: &mut [u8],
    s: &mut RowChannels,
) -> PackStats {
    s.values.clear();
    s.exact.clear();
    moments.for_each_f64(|t| {
        let texel = CleanTexel::from_moments(t);
        let m = texel.m + base_variance;
        let [bx, by] = texel.b;
        s.values
            .extend_from_slice(&[bx as f32, by as f32, m as f32, 1.0]);
        s.exact.push(m - (bx * bx + by * by) / 2.0);
    });
    format.write_channels(&s.values, row);
    s.back.resize(s.values.len(), 0.0);
    format.read_channels(row, &mut s.back);
    let cb = format.channel_bytes();
    let mut st = PackStats::default();
    for ((exact, t), back) in s
        .exact
        .iter()
        .zip(row.chunks_exact_mut(4 * cb))
        .zip(s.back.chunks_exact(4))
    {
        let half_b2 = ((back[0] as f64).powi(2) + (back[1] as f64).powi(2)) / 2.0;
        let mut stored = back[2] as f64;
        st.psd_fixes += (stored < half_b2) as u64;
        while stored < half_b2 {
            step_up(format, &mut t[2 * cb..]);
            stored = format.channel_value(&t[2 * cb..]) as f64;
        }
        st.max_cov_error = st.max_cov_error.max((stored - half_b2 - exact).abs());
    }
    st
}

/// A row's channels on their way to storage, kept per thread between rows.
#[derive(Default)]
struct RowChannels {
    values: Vec<f32>,
    exact: Vec<f64>,
    back: Vec<f32>,
}

impl CleanBands<'_> {
    /// BC6H's offsets: `c` twice the chain's largest |B| and `d` its largest `m`. BC6H
    /// interpolates the bit patterns of half floats, so its palette is roughly logarithmic, and
    /// one block's three channels share each texel's index: a slope straddling 0, or an `m`
    /// spanning decades near 0, would bend that shared line and cost the other channels. Offset
    /// (`(B.x + c, B.y + c, m + d)`), every slope lies in `[c/2, 3c/2]` and every `m` in
    /// `[d, 2d]`, where the palette is nearly uniform. The offsets are linear: a filtered texel
    /// minus them is the filtered moments.
    fn bc6h_offsets(&self) -> (f64, f64) {
        let (largest_b, largest_m) = (0..self.chain.level_count())
            .into_par_iter()
            .map_init(RowBufs::default, |buf, k| {
                let (mut b, mut m) = (0.0f64, 0.0f64);
                for y in 0..self.chain.level_dims(k).1 {
                    self.for_each_texel(k, y, buf, |t| {
                        b = b.max(t.b[0].abs()).max(t.b[1].abs());
                        m = m.max(t.m + self.base_variance);
                    });
                }
                (b, m)
            })
            .reduce(|| (0.0, 0.0), |a, b| (a.0.max(b.0), a.1.max(b.1)));
        // Rounded to half so that they are exact in every reader's arithmetic.
        (
            f16::from_f64(2.0 * largest_b).to_f64(),
            f16::from_f64(largest_m).to_f64(),
        )
    }
}

/// Replace a stored non-negative float channel by the next larger value of its type.
fn step_up(format: StorageFormat, channel: &mut [u8]) {
    match format {
        StorageFormat::Rgba16F => {
            let v = f16::from_le_bytes([channel[0], channel[1]]);
            channel[..2].copy_from_slice(&f16::from_bits(v.to_bits() + 1).to_le_bytes());
        }
        StorageFormat::Rgba32F => {
            let v = f32::from_le_bytes(channel[..4].try_into().expect("four bytes"));
            channel[..4].copy_from_slice(&v.next_up().to_le_bytes());
        }
        _ => unreachable!("a float format"),
    }
}

impl CleanTexture {
    /// Texel `(x, y)` of level `k` as stored, the offsets taken off.
    pub fn texel(&self, k: usize, x: u32, y: u32) -> CleanTexel {
        let c = self.texture.texel(k, x, y).map(f64::from);
        CleanTexel::from_channels([
            c[0] - self.slope_offset,
            c[1] - self.slope_offset,
            c[2] - self.moment_offset,
            1.0,
        ])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    /// A texel at a time, as the row would be stored by hand: each channel written, read
    /// back, and `m` raised while the variance it leaves is negative.
    fn pack_row_by_texel(
        format: StorageFormat,
        base_variance: f64,
        moments: LevelRow,
        row: &mut [u8],
    ) -> PackStats {
        let cb = format.channel_bytes();
        let mut st = PackStats::default();
        for (x, t) in row.chunks_exact_mut(4 * cb).enumerate() {
            let texel = CleanTexel::from_moments(moments.texel_f64(x));
            let m = texel.m + base_variance;
            let exact = m - (texel.b[0] * texel.b[0] + texel.b[1] * texel.b[1]) / 2.0;
            let (variance, fixed) = store(format, texel.b, m, t);
            st.max_cov_error = st.max_cov_error.max((variance - exact).abs());
            st.psd_fixes += fixed as u64;
        }
        st
    }

    /// Write one texel `(b, m, 1)` into `t` and return the per-axis variance it stores, raising
    /// the stored `m` where rounding left that variance negative (then `true`).
    fn store(format: StorageFormat, b: [f64; 2], m: f64, t: &mut [u8]) -> (f64, bool) {
        let cb = format.channel_bytes();
        for (c, v) in [b[0], b[1], m, 1.0].into_iter().enumerate() {
            format.write_channel(v as f32, &mut t[c * cb..]);
        }
        let read = |c: usize, t: &[u8]| format.channel_value(&t[c * cb..]) as f64;
        let half_b2 = (read(0, t).powi(2) + read(1, t).powi(2)) / 2.0;
        let mut fixed = false;
        while read(2, t) < half_b2 {
            step_up(format, &mut t[2 * cb..]);
            fixed = true;
        }
        (read(2, t) - half_b2, fixed)
    }

    /// Rows of the hard cases, in every kind a chain row comes in: exact-zero variance (which
    /// rounding leaves negative about half the time, so `m` is raised), tiny and large
    /// variances, slopes from 0 to the largest a half holds squared, either sign; level 0's
    /// normals down to grazing.
    fn rows() -> (Vec<[f64; 8]>, Vec<[f32; 8]>, Vec<Vec3>) {
        let mut f64s = Vec::new();
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut uniform = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for i in 0..20_000 {
            let scale = [0.0, 1e-4, 0.03, 1.0, 7.0, 150.0][i % 6];
            let (bx, by) = (
                scale * (2.0 * uniform() - 1.0),
                scale * (2.0 * uniform() - 1.0),
            );
            let var = [0.0, 1e-12, 1e-7, 1e-3, 0.5, 30.0][(i / 6) % 6] * uniform();
            let m = (bx * bx + by * by) / 2.0 + var;
            f64s.push([0.0, 0.0, 1.0, bx * by, bx, by, m + 0.1 * var, m - 0.1 * var]);
        }
        let f32s = f64s.iter().map(|t| t.map(|c| c as f32)).collect();
        let normals = (0..4000)
            .map(|i| {
                let a = i as f32 * 0.37;
                let z = [1.0, 0.5, 0.05, 1e-3, 1e-5][i % 5];
                Vec3::new(a.cos(), a.sin(), z).normalize()
            })
            .collect();
        (f64s, f32s, normals)
    }

    #[test]
    fn rows_are_the_bytes_and_costs_of_texel_by_texel_stores() {
        let (f64s, f32s, normals) = rows();
        let mut scratch = RowChannels::default();
        let mut raised = 0;
        for (f, base_variance) in [
            (StorageFormat::Rgba16F, 0.0),
            (StorageFormat::Rgba16F, 1.0 / 64.0),
            (StorageFormat::Rgba32F, 0.0),
        ] {
            for (kind, moments) in [
                ("f64", LevelRow::F64(&f64s)),
                ("f32", LevelRow::F32(&f32s)),
                ("normals", LevelRow::Normals(&normals)),
            ] {
                let n = moments.len() * f.bytes_per_texel();
                let (mut by_row, mut by_texel) = (vec![0u8; n], vec![0u8; n]);
                let a = pack_row(f, base_variance, moments, &mut by_row, &mut scratch);
                let b = pack_row_by_texel(f, base_variance, moments, &mut by_texel);
                assert!(by_row == by_texel, "{f:?} {kind}: other bytes");
                assert_eq!(a.psd_fixes, b.psd_fixes, "{f:?} {kind}");
                let bits = |s: PackStats| s.max_cov_error.to_bits();
                assert_eq!(bits(a), bits(b), "{f:?} {kind}");
                raised += a.psd_fixes;
            }
        }
        assert!(raised > 1000, "the cases raise m: {raised}");
    }
}
