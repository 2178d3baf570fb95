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
use crate::pass::{LevelOnePlacer, LevelOneRows, LevelZeroRows, PassSink};
use crate::storage::block::BlockFormat;
use crate::storage::{
    LevelOrder, PlainLevel, PlainTexture, StorageFormat, TextureFormat, TextureShape,
};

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
    let Some(top) = levels.first() else {
        return Err(Error::Parameter("a texture needs a level".into()));
    };
    let mut collected = Collected::new(format, orm.is_some(), (top.width, top.height));
    let y_sign = y_sign(y);
    for (k, level) in levels.iter().enumerate() {
        let (normal, roughness, worst) = encode(format, level, k, 0, y_sign, orm);
        collected.put(k, &normal.bytes, &roughness.bytes);
        collected.max_error = collected.max_error.max(worst);
    }
    Ok(collected.finish())
}

/// Rows of the export [`textures_of_chain`] holds at a time: a multiple of 4, so that BC
/// blocks never straddle two bands.
const BAND_ROWS: u32 = 64;

/// [`textures`] of [`super::export`]'s levels, exported, encoded and dropped band by band
/// (`BAND_ROWS` rows): the same bytes as `textures(&export(chain, base)?, ..)`, each band
/// encoded as the rows of the whole level would be (BC blocks a row of blocks at a time, the
/// last padded alike).
pub fn textures_of_chain(
    chain: &crate::mip::LeanChain,
    base: &super::BaseRoughness,
    format: TextureFormat,
    y: YConvention,
    orm: Option<&OrmLevels>,
) -> Result<RoughnessTextures> {
    let bands = Bands {
        chain,
        base,
        format,
        y,
        orm,
    };
    bands.textures(None)
}

/// The two textures' texel types and level sizes for a `level0`-sized map in `format`, the
/// second an ORM texture's where `orm`: what their files' headers say before the texels come.
pub fn shapes(format: TextureFormat, orm: bool, level0: (u32, u32)) -> [TextureShape; 2] {
    match format {
        TextureFormat::Plain(f) => [
            TextureShape::chain(f, 4, None, level0),
            TextureShape::chain(f, if orm { 4 } else { 1 }, None, level0),
        ],
        TextureFormat::Bc => {
            let shape = |block: BlockFormat| {
                TextureShape::chain(
                    StorageFormat::Rgba8Unorm,
                    block.channels() as u8,
                    Some(block),
                    level0,
                )
            };
            [shape(BlockFormat::Bc5), shape(second_block(orm))]
        }
    }
}

/// What the roughness layout's two textures are made from: the chain, the base and how they
/// are stored.
pub struct Bands<'a> {
    pub chain: &'a crate::mip::LeanChain,
    pub base: &'a super::BaseRoughness,
    pub format: TextureFormat,
    pub y: YConvention,
    pub orm: Option<&'a OrmLevels>,
}

impl Bands<'_> {
    /// Both textures whole ([`textures_of_chain`]), level 1 from `level_one` where the pass's
    /// [`LevelOneEncoder`] encoded it (its [`LevelOneEncoder::finish`]): what a bake whose two
    /// files hold their levels in different orders writes.
    pub fn textures(&self, level_one: Option<EncodedLevelOne>) -> Result<RoughnessTextures> {
        let mut collected =
            Collected::new(self.format, self.orm.is_some(), self.chain.level_dims(0));
        collected.max_error = self.encode(level_one, LevelOrder::FinestFirst, |k, band| {
            let Some((n, r)) = band else {
                return Err(Error::Parameter(
                    "level 1 went to the files, not to the textures made whole".into(),
                ));
            };
            collected.put(k, n, r);
            Ok(())
        })?;
        Ok(collected.finish())
    }

    /// Both textures made band by band (`BAND_ROWS` rows of the export at a time), the
    /// levels in `order`, each band's encoded bytes handed to `put` (level, normal texture's,
    /// second texture's; `None` for a level 1 the pass's encoder placed in the files itself)
    /// as soon as they are made: the textures are never held whole, so a `put` that writes
    /// them to files ([`shapes`] gives their headers) holds one band. Level 1 comes from
    /// `level_one` where the pass's [`LevelOneEncoder`] encoded it. Returns the largest
    /// roughness error; `put`'s error stops the export and is returned.
    pub fn encode(
        &self,
        mut level_one: Option<EncodedLevelOne>,
        order: LevelOrder,
        mut put: impl FnMut(usize, Option<(&[u8], &[u8])>) -> Result<()> + Send,
    ) -> Result<f64> {
        let y_sign = y_sign(self.y);
        let elsewhere = level_one.is_some();
        let mut worst = 0.0f64;
        // Each band is encoded while the one before is handed over (written, compressed).
        let mut pending: Option<(usize, EncodedLevelOne)> = None;
        let mut hand_over = |pending: Option<(usize, EncodedLevelOne)>| match pending {
            Some((k, EncodedLevelOne::Kept((normal, roughness, _)))) => {
                put(k, Some((&normal.bytes, &roughness.bytes)))
            }
            Some((k, EncodedLevelOne::Placed(_))) => put(k, None),
            None => Ok(()),
        };
        super::export_bands_from(self.chain, self.base, BAND_ROWS, elsewhere, order, |b| {
            // A band of no rows is level 1, encoded by the pass.
            let handed = (b.level.height == 0).then(|| level_one.take()).flatten();
            let (written, encoded) = rayon::join(
                || hand_over(pending.take()),
                || {
                    handed.unwrap_or_else(|| {
                        let offset = b.y as usize * b.level.width as usize;
                        EncodedLevelOne::Kept(encode(
                            self.format,
                            &b.level,
                            b.k,
                            offset,
                            y_sign,
                            self.orm,
                        ))
                    })
                },
            );
            written?;
            worst = worst.max(match &encoded {
                EncodedLevelOne::Kept(e) => e.2,
                EncodedLevelOne::Placed(worst) => *worst,
            });
            pending = Some((b.k, encoded));
            Ok(())
        })?;
        hand_over(pending)?;
        Ok(worst)
    }
}

/// The band `level` of level `k` (its rows from texel `offset` on) of both textures in `format`.
fn encode(
    format: TextureFormat,
    level: &Level,
    k: usize,
    offset: usize,
    y_sign: f32,
    orm: Option<&OrmLevels>,
) -> EncodedLevel {
    match format {
        TextureFormat::Plain(f) => plain_level(level, k, offset, f, y_sign, orm),
        TextureFormat::Bc => block_level(level, k, offset, y_sign, orm),
    }
}

/// One level of both textures, encoded, and its largest roughness error.
pub type EncodedLevel = (PlainLevel, PlainLevel, f64);

/// Level 1 of both textures, encoded from the pass's level-1 rows as they come (a
/// [`PassSink`] that takes level 1 and not level 0), so that the chain need not keep level 1
/// (eight moments a texel, a quarter of level 0's texels: 1 GiB in f64 at 8192^2). Each band
/// (8 rows, a multiple of 4: BC blocks never straddle two) is encoded as the whole level's
/// rows would be, on the thread that made it, and copied to its place: in the encoder's
/// level, or in the files where a [`LevelOnePlacer`] takes it ([`LevelOneEncoder::placing`]).
pub struct LevelOneEncoder<'a> {
    base: &'a super::BaseRoughness,
    fourth: Option<Vec<f64>>,
    format: TextureFormat,
    y_sign: f32,
    orm: Option<&'a OrmLevels>,
    placer: Option<&'a dyn LevelOnePlacer>,
    /// Level 1's size.
    size: (u32, u32),
    state: Mutex<LevelOneState>,
}

/// Level 1 as a [`LevelOneEncoder`] had it when the pass ended.
pub enum EncodedLevelOne {
    /// Both textures' level 1, held.
    Kept(EncodedLevel),
    /// Written by the encoder's placer; the largest roughness error.
    Placed(f64),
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
            placer: None,
            size: (
                crate::mip::level_size(level0.0, 1),
                crate::mip::level_size(level0.1, 1),
            ),
            state: Mutex::new(LevelOneState::default()),
        }
    }

    /// The encoder whose bands go to `placer` (into the files) instead of being kept.
    pub fn placing(self, placer: &'a dyn LevelOnePlacer) -> Self {
        Self {
            placer: Some(placer),
            ..self
        }
    }

    /// Level 1 encoded, where the pass handed every row of it (else `None`: the chain kept
    /// level 1, and [`textures_of_chain`] encodes it).
    pub fn finish(self) -> Option<EncodedLevelOne> {
        let state = self.state.into_inner().unwrap_or_else(|e| e.into_inner());
        let (w, h) = self.size;
        if state.rows != h || h == 0 {
            return None;
        }
        if self.placer.is_some() {
            return Some(EncodedLevelOne::Placed(state.max_error));
        }
        let level = |bytes| PlainLevel {
            width: w,
            height: h,
            bytes,
        };
        Some(EncodedLevelOne::Kept((
            level(state.normal),
            level(state.roughness),
            state.max_error,
        )))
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
        let (normal, roughness, worst) =
            encode(self.format, &band, 1, offset, self.y_sign, self.orm);
        // Rows a byte unit spans: one texel row uncompressed, one row of blocks in BC.
        let unit = match self.format {
            TextureFormat::Plain(_) => 1,
            TextureFormat::Bc => 4,
        };
        let (h, units) = (self.size.1, band.height.div_ceil(unit) as usize);
        let total_units = h.div_ceil(unit) as usize;
        let at_unit = (rows.first_row / unit) as usize;
        if let Some(placer) = self.placer {
            for (t, src) in [&normal.bytes, &roughness.bytes].into_iter().enumerate() {
                let per_unit = src.len() / units;
                placer.place(t, (at_unit * per_unit) as u64, src);
            }
        }
        let mut guard = self.state.lock().unwrap_or_else(|e| e.into_inner());
        let state = &mut *guard;
        if self.placer.is_none() {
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
        }
        state.rows += band.height;
        state.max_error = state.max_error.max(worst);
    }
}

/// Both textures collected whole, level by level, from [`Bands::encode`]'s bands.
struct Collected {
    shapes: [TextureShape; 2],
    levels: [Vec<Vec<u8>>; 2],
    max_error: f64,
}

impl Collected {
    fn new(format: TextureFormat, orm: bool, level0: (u32, u32)) -> Self {
        let shapes = shapes(format, orm, level0);
        let count = shapes[0].sizes.len();
        Self {
            shapes,
            levels: [vec![Vec::new(); count], vec![Vec::new(); count]],
            max_error: 0.0,
        }
    }

    fn put(&mut self, k: usize, normal: &[u8], roughness: &[u8]) {
        self.levels[0][k].extend_from_slice(normal);
        self.levels[1][k].extend_from_slice(roughness);
    }

    fn finish(self) -> RoughnessTextures {
        let [n, r] = self.levels;
        let [sn, sr] = self.shapes;
        RoughnessTextures {
            normal: PlainTexture::from_shape(sn, n),
            roughness: PlainTexture::from_shape(sr, r),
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
fn second_block(orm: bool) -> BlockFormat {
    if orm {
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
    let second = second_block(orm.is_some());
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
        .map_init(
            <(Vec<f32>, Vec<f32>)>::default,
            |(values, back), (y, (nrow, rrow))| {
                // A row's channels are gathered and converted a slice at a time.
                let span = y * w..(y + 1) * w;
                values.clear();
                for n in &level.normals[span.clone()] {
                    let [r, g, b] = [n[0], y_sign * n[1], n[2]].map(|v| 0.5 * v + 0.5);
                    values.extend_from_slice(&[r, g, b, 1.0]);
                }
                format.write_channels(values, nrow);
                values.clear();
                let roughness = &level.roughness[span.clone()];
                // The roughness's channel in each stored texel (G of an ORM texel).
                let at = match orm {
                    Some(o) => {
                        for (i, r) in span.zip(roughness) {
                            let (occlusion, metallic) =
                                (o.occlusion[k][offset + i], o.metallic[k][offset + i]);
                            values.extend_from_slice(&[occlusion, *r, metallic, 1.0]);
                        }
                        1
                    }
                    None => {
                        values.extend_from_slice(roughness);
                        0
                    }
                };
                format.write_channels(values, rrow);
                back.resize(values.len(), 0.0);
                format.read_channels(rrow, back);
                back.chunks_exact(channels)
                    .zip(roughness)
                    .map(|(stored, r)| (stored[at] as f64 - *r as f64).abs())
                    .fold(0.0f64, f64::max)
            },
        )
        .reduce(|| 0.0, f64::max);
    let dims = |bytes| PlainLevel {
        width: level.width,
        height: level.height,
        bytes,
    };
    (dims(nb), dims(rb), worst)
}
