//! The roughness layout's two textures from the export's levels: what an engine's
//! metallic-roughness material samples.
//!
//! The normal texture stores `0.5 n + 0.5` in RGB and 1 in A, in every texel type: engines
//! sample normal maps as `2 t - 1` whether the texture is unorm or float (Bevy, three.js,
//! Filament, glTF), so one encoding serves all. Its Y follows the input's convention, so an
//! engine that read the input map reads this one the same way. The roughness texture stores
//! `r` in its one channel; where the base came from glTF's occlusion-roughness-metallic
//! texture, an ORM texture takes its place: the occlusion (R) and metallic (B) box-filtered
//! like every other channel, G the roughness of the level, A 1.

use std::sync::Mutex;

use rayon::prelude::*;

use super::{Level, filter_levels_f32};
use crate::error::{Error, Result};
use crate::input::RawImage;
use crate::normal::YConvention;
use crate::pass::{LevelOneRows, LevelZeroRows, PassSink};
use crate::storage::block::BlockFormat;
use crate::storage::{PlainLevel, PlainTexture, StorageFormat, TextureFormat};

/// The two textures and what storing the roughness cost.
#[derive(Debug, Clone, PartialEq)]
pub struct RoughnessTextures {
    pub normal: PlainTexture,
    /// The one-channel roughness texture, or the ORM texture where an [`OrmLevels`] was given.
    pub roughness: PlainTexture,
    /// Largest |stored roughness - exported roughness| over every texel and level.
    pub max_error: f64,
}

/// The occlusion and metallic of an ORM texture at every level, box-filtered with the
/// chain's weights in f64 ([`filter_levels_f32`]), kept as the f32 the textures store,
/// row-major, level 0 first.
#[derive(Debug, Clone, PartialEq)]
pub struct OrmLevels {
    pub occlusion: Vec<Vec<f32>>,
    pub metallic: Vec<Vec<f32>>,
}

impl OrmLevels {
    /// R (occlusion) and B (metallic) of an ORM image with three or four channels, every
    /// level filtered. Refuses fewer channels, and values outside 0..=1 (NaN included),
    /// naming the texel.
    pub fn from_image(image: &RawImage) -> Result<Self> {
        if image.channels < 3 {
            return Err(Error::input(
                "bad-orm",
                format!(
                    "an ORM texture has occlusion, roughness and metallic in R, G and B; this image has {} channel(s)",
                    image.channels
                ),
            ));
        }
        let channel = |c: usize, what: &str| -> Result<Vec<Vec<f32>>> {
            let mut values = Vec::with_capacity(image.texels());
            for i in 0..image.texels() {
                let v = image.sample(i, c);
                if !(0.0..=1.0).contains(&v) {
                    let (x, y) = (i % image.width as usize, i / image.width as usize);
                    return Err(Error::input(
                        "bad-orm",
                        format!("{what} {v} at texel ({x}, {y}) is not between 0 and 1"),
                    ));
                }
                values.push(v as f64);
            }
            Ok(filter_levels_f32(values, image.width, image.height))
        };
        Ok(Self {
            occlusion: channel(0, "occlusion")?,
            metallic: channel(2, "metallic")?,
        })
    }
}

/// Encode `levels` in `format` (four channels for the normal; for the roughness one, or the
/// ORM texture's four where `orm` is given), the normal's Y in convention `y`. Block
/// compression stores the normal's X and Y in BC5, the roughness in BC4 and an ORM texture in
/// BC7.
pub fn textures(
    levels: &[Level],
    format: TextureFormat,
    y: YConvention,
    orm: Option<&OrmLevels>,
) -> Result<RoughnessTextures> {
    let mut packer = Packer::new(format, y, orm);
    for (k, level) in levels.iter().enumerate() {
        packer.band(k, 0, level, true);
    }
    Ok(packer.finish())
}

/// Rows of the export [`textures_of_chain`] holds at a time: a multiple of 4, so that BC
/// blocks never straddle two bands.
const BAND_ROWS: u32 = 64;

/// [`textures`] of [`super::export`]'s levels, exported, encoded and dropped band by band
/// ([`BAND_ROWS`] rows): the bake's path, which holds one band of the export at a time. The
/// same bytes as `textures(&export(chain, base)?, ..)`: each band is encoded as the rows of
/// the whole level would be (BC blocks a row of blocks at a time, the last padded alike).
pub fn textures_of_chain(
    chain: &crate::mip::LeanChain,
    base: &super::BaseRoughness,
    format: TextureFormat,
    y: YConvention,
    orm: Option<&OrmLevels>,
) -> Result<RoughnessTextures> {
    textures_with_level_one(chain, base, format, y, orm, None)
}

/// [`textures_of_chain`] of a chain whose level 1 went to the pass's sink, a
/// [`LevelOneEncoder`], which encoded it (`level_one`: its [`LevelOneEncoder::finish`]);
/// with `None`, [`textures_of_chain`].
pub fn textures_with_level_one(
    chain: &crate::mip::LeanChain,
    base: &super::BaseRoughness,
    format: TextureFormat,
    y: YConvention,
    orm: Option<&OrmLevels>,
    mut level_one: Option<EncodedLevel>,
) -> Result<RoughnessTextures> {
    let mut packer = Packer::new(format, y, orm);
    let elsewhere = level_one.is_some();
    super::export_bands_from(chain, base, BAND_ROWS, elsewhere, |b| {
        packer.band(b.k, b.y, &b.level, b.last);
        if b.k == 0
            && b.last
            && let Some((normal, roughness, worst)) = level_one.take()
        {
            packer.normal.push(normal);
            packer.roughness.push(roughness);
            packer.max_error = packer.max_error.max(worst);
        }
    })?;
    Ok(packer.finish())
}

/// One level of both textures, encoded, and its largest roughness error.
pub type EncodedLevel = (PlainLevel, PlainLevel, f64);

/// Level 1 of both textures, encoded from the pass's level-1 rows as they come (a
/// [`PassSink`] that takes level 1 and not level 0), so that the chain need not keep level 1
/// (eight moments a texel, a quarter of level 0's texels: 1 GiB in f64 at 8192^2). Each band
/// (8 rows, a multiple of 4: BC blocks never straddle two) is encoded as the whole level's
/// rows would be, on the thread that made it, and copied to its place.
pub struct LevelOneEncoder<'a> {
    base: &'a super::BaseRoughness,
    fourth: Option<Vec<f64>>,
    format: TextureFormat,
    y_sign: f32,
    orm: Option<&'a OrmLevels>,
    /// Level 1's size.
    size: (u32, u32),
    state: Mutex<LevelOneState>,
}

#[derive(Default)]
struct LevelOneState {
    normal: Vec<u8>,
    roughness: Vec<u8>,
    rows: u32,
    max_error: f64,
}

impl<'a> LevelOneEncoder<'a> {
    /// The encoder of level 1 of a `level0`-sized map's textures.
    pub fn new(
        level0: (u32, u32),
        base: &'a super::BaseRoughness,
        format: TextureFormat,
        y: YConvention,
        orm: Option<&'a OrmLevels>,
    ) -> Self {
        Self {
            base,
            fourth: super::fourth_at_level_one(base),
            format,
            y_sign: y_sign(y),
            orm,
            size: (
                crate::mip::level_size(level0.0, 1),
                crate::mip::level_size(level0.1, 1),
            ),
            state: Mutex::new(LevelOneState::default()),
        }
    }

    /// Level 1 encoded, where the pass handed every row of it (else `None`: the chain kept
    /// level 1, and [`textures_of_chain`] encodes it).
    pub fn finish(self) -> Option<EncodedLevel> {
        let state = self.state.into_inner().unwrap_or_else(|e| e.into_inner());
        let (w, h) = self.size;
        (state.rows == h && h > 0).then(|| {
            let level = |bytes| PlainLevel {
                width: w,
                height: h,
                bytes,
            };
            (level(state.normal), level(state.roughness), state.max_error)
        })
    }
}

impl PassSink for LevelOneEncoder<'_> {
    fn takes_level_zero(&self) -> bool {
        false
    }

    fn rows(&self, _rows: LevelZeroRows<'_>) {}

    fn takes_level_one(&self) -> bool {
        true
    }

    fn level_one(&self, rows: LevelOneRows<'_>) {
        let band = super::level_one_rows(&rows, self.base, self.fourth.as_ref());
        let offset = rows.first_row as usize * band.width as usize;
        let (normal, roughness, worst) = match self.format {
            TextureFormat::Plain(f) => plain_level(&band, 1, offset, f, self.y_sign, self.orm),
            TextureFormat::Bc => block_level(&band, 1, offset, self.y_sign, self.orm),
        };
        // Rows a byte unit spans: one texel row uncompressed, one row of blocks in BC.
        let unit = match self.format {
            TextureFormat::Plain(_) => 1,
            TextureFormat::Bc => 4,
        };
        let (h, units) = (self.size.1, band.height.div_ceil(unit) as usize);
        let total_units = h.div_ceil(unit) as usize;
        let at_unit = (rows.first_row / unit) as usize;
        let mut guard = self.state.lock().unwrap_or_else(|e| e.into_inner());
        let state = &mut *guard;
        for (dst, src) in [
            (&mut state.normal, &normal.bytes),
            (&mut state.roughness, &roughness.bytes),
        ] {
            let per_unit = src.len() / units;
            if dst.is_empty() {
                *dst = vec![0; per_unit * total_units];
            }
            dst[at_unit * per_unit..][..src.len()].copy_from_slice(src);
        }
        state.rows += band.height;
        state.max_error = state.max_error.max(worst);
    }
}

/// The two textures, built band by band.
struct Packer<'a> {
    format: TextureFormat,
    y_sign: f32,
    orm: Option<&'a OrmLevels>,
    normal: Vec<PlainLevel>,
    roughness: Vec<PlainLevel>,
    max_error: f64,
    /// The level being built: its rows so far and both textures' bytes.
    rows: u32,
    normal_bytes: Vec<u8>,
    roughness_bytes: Vec<u8>,
}

impl<'a> Packer<'a> {
    fn new(format: TextureFormat, y: YConvention, orm: Option<&'a OrmLevels>) -> Self {
        Self {
            format,
            y_sign: y_sign(y),
            orm,
            normal: Vec::new(),
            roughness: Vec::new(),
            max_error: 0.0,
            rows: 0,
            normal_bytes: Vec::new(),
            roughness_bytes: Vec::new(),
        }
    }

    /// Encode the rows `band` of level `k` from row `y` (the level's last rows if `last`).
    fn band(&mut self, k: usize, y: u32, band: &Level, last: bool) {
        let offset = y as usize * band.width as usize;
        let (normal, roughness, worst) = match self.format {
            TextureFormat::Plain(f) => plain_level(band, k, offset, f, self.y_sign, self.orm),
            TextureFormat::Bc => block_level(band, k, offset, self.y_sign, self.orm),
        };
        self.max_error = self.max_error.max(worst);
        if self.rows == 0 && last {
            // A level in one band: its bytes as they are.
            self.normal.push(normal);
            self.roughness.push(roughness);
            return;
        }
        self.rows += band.height;
        self.normal_bytes.extend_from_slice(&normal.bytes);
        self.roughness_bytes.extend_from_slice(&roughness.bytes);
        if last {
            let level = |bytes| PlainLevel {
                width: band.width,
                height: self.rows,
                bytes,
            };
            self.normal
                .push(level(std::mem::take(&mut self.normal_bytes)));
            self.roughness
                .push(level(std::mem::take(&mut self.roughness_bytes)));
            self.rows = 0;
        }
    }

    fn finish(self) -> RoughnessTextures {
        let (normal, roughness) = match self.format {
            TextureFormat::Plain(format) => (
                PlainTexture {
                    format,
                    channels: 4,
                    block: None,
                    levels: self.normal,
                },
                PlainTexture {
                    format,
                    channels: if self.orm.is_some() { 4 } else { 1 },
                    block: None,
                    levels: self.roughness,
                },
            ),
            TextureFormat::Bc => {
                let texture = |block: BlockFormat, levels| PlainTexture {
                    format: StorageFormat::Rgba8Unorm,
                    channels: block.channels() as u8,
                    block: Some(block),
                    levels,
                };
                (
                    texture(BlockFormat::Bc5, self.normal),
                    texture(second_block(self.orm), self.roughness),
                )
            }
        };
        RoughnessTextures {
            normal,
            roughness,
            max_error: self.max_error,
        }
    }
}

/// The sign the normal's stored Y takes in convention `y`.
fn y_sign(y: YConvention) -> f32 {
    match y {
        YConvention::YUp => 1.0,
        YConvention::YDown => -1.0,
    }
}

/// Bytes a texel of the two textures costs in `format`: the normal texture's four channels and
/// the roughness texture's one, or a BC5 and a BC4 block for every 16 texels.
pub fn bytes_per_texel(format: TextureFormat) -> f64 {
    match format {
        TextureFormat::Plain(f) => 5.0 * f.channel_bytes() as f64,
        TextureFormat::Bc => {
            (BlockFormat::Bc5.block_bytes() + BlockFormat::Bc4.block_bytes()) as f64 / 16.0
        }
    }
}

/// The second texture's block format: BC7 for an ORM texture, BC4 for roughness alone.
fn second_block(orm: Option<&OrmLevels>) -> BlockFormat {
    if orm.is_some() {
        BlockFormat::Bc7
    } else {
        BlockFormat::Bc4
    }
}

/// Level `k` (or the band of its rows from texel `offset` on) in BC5 normals (`0.5 n + 0.5` of X and Y) and BC4 roughness, or a BC7 ORM
/// texture (occlusion, roughness, metallic, 1) where `orm` is given; the largest roughness
/// error measured on the decoded blocks.
fn block_level(
    level: &Level,
    k: usize,
    offset: usize,
    y_sign: f32,
    orm: Option<&OrmLevels>,
) -> (PlainLevel, PlainLevel, f64) {
    let second = second_block(orm);
    let (w, h) = (level.width, level.height);
    let xy: Vec<f32> = level
        .normals
        .iter()
        .flat_map(|n| [0.5 * n[0] + 0.5, 0.5 * y_sign * n[1] + 0.5])
        .collect();
    let values: Vec<f32> = match orm {
        Some(o) => (0..level.roughness.len())
            .flat_map(|i| {
                let (ao, m) = (o.occlusion[k][offset + i], o.metallic[k][offset + i]);
                [ao, level.roughness[i], m, 1.0]
            })
            .collect(),
        None => level.roughness.clone(),
    };
    let (nb, rb) = rayon::join(
        || BlockFormat::Bc5.encode(w, h, &xy),
        || second.encode(w, h, &values),
    );
    let c = second.channels();
    let at = if orm.is_some() { 1 } else { 0 };
    let stored = second.decode(w, h, &rb);
    let worst = stored
        .chunks_exact(c)
        .zip(&level.roughness)
        .map(|(s, r)| (s[at] as f64 - *r as f64).abs())
        .fold(0.0, f64::max);
    let dims = |bytes| PlainLevel {
        width: w,
        height: h,
        bytes,
    };
    (dims(nb), dims(rb), worst)
}

/// Level `k` (or the band of its rows from texel `offset` on) uncompressed in `format`: the normal's four channels and the roughness's one (or
/// the ORM texture's four); the largest roughness error of the stored values.
fn plain_level(
    level: &Level,
    k: usize,
    offset: usize,
    format: StorageFormat,
    y_sign: f32,
    orm: Option<&OrmLevels>,
) -> (PlainLevel, PlainLevel, f64) {
    let cb = format.channel_bytes();
    let channels = if orm.is_some() { 4 } else { 1 };
    let w = level.width as usize;
    let n = w * level.height as usize;
    let (mut nb, mut rb) = (vec![0u8; n * 4 * cb], vec![0u8; n * channels * cb]);
    let worst = nb
        .par_chunks_mut(w * 4 * cb)
        .zip(rb.par_chunks_mut(w * channels * cb))
        .enumerate()
        .map(|(y, (nrow, rrow))| {
            let span = y * w..(y + 1) * w;
            for (t, n) in nrow
                .chunks_exact_mut(4 * cb)
                .zip(&level.normals[span.clone()])
            {
                for (c, v) in [n[0], y_sign * n[1], n[2]].into_iter().enumerate() {
                    format.write_channel(0.5 * v + 0.5, &mut t[c * cb..]);
                }
                format.write_channel(1.0, &mut t[3 * cb..]);
            }
            let mut worst = 0.0f64;
            for (t, i) in rrow.chunks_exact_mut(channels * cb).zip(span) {
                let r = level.roughness[i];
                let at = match orm {
                    Some(o) => {
                        format.write_channel(o.occlusion[k][offset + i], t);
                        format.write_channel(o.metallic[k][offset + i], &mut t[2 * cb..]);
                        format.write_channel(1.0, &mut t[3 * cb..]);
                        cb
                    }
                    None => 0,
                };
                format.write_channel(r, &mut t[at..]);
                let stored = format.channel_value(&t[at..]);
                worst = worst.max((stored as f64 - r as f64).abs());
            }
            worst
        })
        .reduce(|| 0.0, f64::max);
    let dims = |bytes| PlainLevel {
        width: level.width,
        height: level.height,
        bytes,
    };
    (dims(nb), dims(rb), worst)
}
