//! The roughness export (SPEC section 8): for engines that shade a normal map plus a perceptual
//! roughness map (glTF metallic-roughness, Bevy, three.js, Filament, Godot, Unreal), the normal
//! and the roughness each MIP level needs, from the chain's exact moments.
//!
//! At level `k`, with `Sigma = M - B B^T` (diagonal clamped at 0):
//! `var = (Sigma.xx + Sigma.yy) / 2`, `alpha^2 = E[r_base^4] + 2 var` (Beckmann's
//! `alpha^2 = 2 sigma^2`), `r = clamp(alpha^(1/2), 0, 1)` and `n = normalize(B.x, B.y, 1)`, the
//! normal LEAN's lobe is centred on. `E[r_base^4]` is the base roughness's fourth power under
//! the texel's footprint, box-filtered with the chain's own weights ([`crate::mip::axis_weights`]).
//! Level 0 has no variance of its own, so `r_0 = r_base` there exactly.
//!
//! Everything is computed in f64 from the chain's texels; the results are f32. The fourth root
//! is steep near 0: the chain's rounding of `M - B^2`, a few ulps of `M`, becomes up to
//! `(16 eps M)^(1/4)` of roughness where the base roughness is 0 and the footprint flat: 0.03
//! for an f32 chain at slopes near 1, 2e-4 for an f64 chain. Filter the chain in f64
//! ([`crate::mip::Precision::F64`]) for this export; where the base roughness is 0.2 or more
//! the bound is under 1e-4 either way (tests/roughness.rs checks it).

mod textures;
pub use textures::{
    Bands, EncodedLevel, EncodedLevelOne, LevelOneEncoder, OrmLevels, RoughnessTextures,
    bytes_per_texel, shapes, textures, textures_of_chain,
};

use crate::error::{Error, Param, Result};
use crate::input::RawImage;
use crate::mip::{LeanChain, LevelRow, axis_weights, level_size};
use crate::moments::moments_of;
use crate::storage::LevelOrder;
use rayon::prelude::*;

/// The roughness of the surface before any normal variance: one value, or one per texel of
/// level 0.
#[derive(Debug, Clone, PartialEq)]
pub enum BaseRoughness {
    /// The same perceptual roughness everywhere (0 to 1).
    Constant(f32),
    /// A perceptual roughness per texel (0 to 1), the size of the normal map.
    Map(RoughnessMap),
}

/// Perceptual roughness per texel, row-major, top row first.
#[derive(Debug, Clone, PartialEq)]
pub struct RoughnessMap {
    width: u32,
    height: u32,
    values: Vec<f32>,
}

impl RoughnessMap {
    /// A `width` x `height` map; every value must be in 0..=1 (NaN is refused).
    pub fn new(width: u32, height: u32, values: Vec<f32>) -> Result<Self> {
        if values.len() != width as usize * height as usize {
            return Err(Error::Parameter(format!(
                "a {width}x{height} roughness map needs {} values, not {}",
                width as usize * height as usize,
                values.len()
            )));
        }
        if let Some((i, v)) = values
            .iter()
            .enumerate()
            .find(|(_, v)| !(0.0..=1.0).contains(*v))
        {
            let (x, y) = (i % width as usize, i / width as usize);
            return Err(Error::input(
                "bad-roughness",
                format!("{v} at texel ({x}, {y}) is not a roughness between 0 and 1"),
            ));
        }
        Ok(Self {
            width,
            height,
            values,
        })
    }

    /// The roughness in a decoded image: its one channel (grey, grey plus alpha, or a
    /// one-channel EXR), or G where it has three or four (glTF's occlusion-roughness-metallic
    /// convention, roughness in G). Unorm samples are read as stored (roughness maps are
    /// data, not colour). Refuses values out of 0..=1, NaN included, naming the texel.
    pub fn from_image(image: &RawImage) -> Result<Self> {
        let channel = if image.channels >= 3 { 1 } else { 0 };
        let values = (0..image.texels())
            .map(|i| image.sample(i, channel))
            .collect();
        Self::new(image.width, image.height, values)
    }

    pub fn width(&self) -> u32 {
        self.width
    }

    pub fn height(&self) -> u32 {
        self.height
    }

    pub fn values(&self) -> &[f32] {
        &self.values
    }
}

/// One MIP level of the export.
#[derive(Debug, Clone, PartialEq)]
pub struct Level {
    pub width: u32,
    pub height: u32,
    /// Unit normals `normalize(B.x, B.y, 1)`, row-major, in the chain's Y convention (Y-up).
    pub normals: Vec<[f32; 3]>,
    /// Perceptual roughness, 0 to 1, row-major.
    pub roughness: Vec<f32>,
}

/// The normal and roughness of every level of `chain` (SPEC section 8). The chain must hold
/// every level (a chain whose level 1 went to the pass's sink does not: see
/// [`LeanChain::first_stored`]), and no base variance is in its moments (the chain never holds
/// one; it is added at packing). Refuses a base roughness out of 0..=1 or a roughness map of
/// another size than level 0.
pub fn export(chain: &LeanChain, base: &BaseRoughness) -> Result<Vec<Level>> {
    let mut out = Vec::with_capacity(chain.level_count());
    // Bands as tall as any level: one band a level.
    export_bands(chain, base, u32::MAX, |band| out.push(band.level))?;
    Ok(out)
}

/// A band of rows of one level of the export, as [`export_bands`] hands it over.
pub struct Band {
    /// The level.
    pub k: usize,
    /// Its first row in the level.
    pub y: u32,
    /// Its rows (`level.height` of them).
    pub level: Level,
    /// Whether it is the level's last.
    pub last: bool,
}

/// [`export`] in bands of `rows` rows (the last band of a level may have fewer), level by
/// level, finest first, each handed to `take` as soon as it is computed: a caller that
/// encodes and drops each band holds one band of the export, not a level's worth. The same
/// checks and values as [`export`].
pub fn export_bands(
    chain: &LeanChain,
    base: &BaseRoughness,
    rows: u32,
    mut take: impl FnMut(Band),
) -> Result<()> {
    export_bands_from(chain, base, rows, false, LevelOrder::FinestFirst, |b| {
        take(b);
        Ok(())
    })
}

/// [`export_bands`] with the levels in `order`, where `level_one_elsewhere` says that a chain
/// without level 1 (its level 1 went to the pass's sink, a [`LevelOneEncoder`]) is expected:
/// level 1 is then handed over, at its turn, as one band of no rows. `take`'s error stops
/// the export and is returned.
pub(crate) fn export_bands_from(
    chain: &LeanChain,
    base: &BaseRoughness,
    rows: u32,
    level_one_elsewhere: bool,
    order: LevelOrder,
    mut take: impl FnMut(Band) -> Result<()>,
) -> Result<()> {
    let rows = rows.max(1);
    let (w, h) = chain.level_dims(0);
    match base {
        BaseRoughness::Constant(r) if !(0.0..=1.0).contains(r) => {
            return Err(Error::invalid(
                Param::BaseRoughness,
                format!("{r} is not a roughness between 0 and 1"),
            ));
        }
        BaseRoughness::Map(m) if (m.width, m.height) != (w, h) => {
            return Err(Error::input(
                "size-mismatch",
                format!(
                    "the roughness map is {}x{} and the normal map {w}x{h}: they must be the same size",
                    m.width, m.height
                ),
            ));
        }
        _ => {}
    }
    let skip_one = chain.first_stored() != 1 && chain.level_count() > 1;
    if skip_one && !level_one_elsewhere {
        return Err(Error::Parameter(
            "the chain does not hold MIP level 1 (it went to the pass's sink)".into(),
        ));
    }
    let count = chain.level_count();
    let mut fourths = Fourths::new(chain, base, order);
    for k in order.levels(count) {
        let (lw, lh) = chain.level_dims(k);
        if skip_one && k == 1 {
            take(Band {
                k,
                y: 0,
                level: Level {
                    width: lw,
                    height: 0,
                    normals: Vec::new(),
                    roughness: Vec::new(),
                },
                last: true,
            })?;
            fourths.next(chain, k);
            continue;
        }
        let fourth = fourths.at(k);
        let mut y = 0;
        while y < lh {
            let end = y.saturating_add(rows).min(lh);
            take(Band {
                k,
                y,
                level: export_rows(chain, base, fourth, k, y..end),
                last: end == lh,
            })?;
            y = end;
        }
        fourths.next(chain, k);
    }
    Ok(())
}

/// A roughness map's fourth powers, filtered like the moments level by level (each level's
/// from the one before), as the export needs them. Finest first, each level's is made from the
/// one before, which is then dropped (two levels at a time); coarsest first, levels 1 and up
/// are made first and kept (a third of level 0's), and level 0's is made again at its turn.
struct Fourths<'a> {
    map: Option<&'a RoughnessMap>,
    order: LevelOrder,
    /// Finest first: the current level's. Coarsest first: every level's from 1 up.
    levels: Vec<Option<Vec<f64>>>,
}

impl<'a> Fourths<'a> {
    fn new(chain: &LeanChain, base: &'a BaseRoughness, order: LevelOrder) -> Self {
        let map = match base {
            BaseRoughness::Map(m) => Some(m),
            BaseRoughness::Constant(_) => None,
        };
        let count = chain.level_count();
        let mut levels = vec![None; count];
        if let Some(m) = map {
            let mut f = level_zero_fourths(m);
            if order == LevelOrder::CoarsestFirst {
                // Level 0's are made again at its turn (the last); the others are kept.
                for (k, slot) in levels.iter_mut().enumerate().take(count - 1) {
                    let next = filter_to_next(chain, &f, k);
                    if k > 0 {
                        *slot = Some(f);
                    }
                    f = next;
                }
                levels[count - 1] = Some(f);
            } else {
                levels[0] = Some(f);
            }
        }
        Self { map, order, levels }
    }

    /// Level `k`'s fourth powers (a map's).
    fn at(&mut self, k: usize) -> Option<&Vec<f64>> {
        let m = self.map?;
        if k == 0 && self.levels[0].is_none() {
            self.levels[0] = Some(level_zero_fourths(m));
        }
        self.levels[k].as_ref()
    }

    /// Level `k` is exported: finest first, the next level's are made from its; either way
    /// its own are dropped.
    fn next(&mut self, chain: &LeanChain, k: usize) {
        let Some(f) = self.levels[k].take() else {
            return;
        };
        if self.order == LevelOrder::FinestFirst && k + 1 < chain.level_count() {
            self.levels[k + 1] = Some(filter_to_next(chain, &f, k));
        }
    }
}

/// A roughness map's fourth powers at level 0, in f64.
fn level_zero_fourths(m: &RoughnessMap) -> Vec<f64> {
    m.values.iter().map(|&r| (r as f64).powi(4)).collect()
}

/// Level `k`'s values box-filtered to level `k + 1`.
fn filter_to_next(chain: &LeanChain, f: &[f64], k: usize) -> Vec<f64> {
    let (sw, sh) = chain.level_dims(k);
    let (dw, dh) = chain.level_dims(k + 1);
    box_filter(f, sw, sh, dw, dh)
}

/// Rows `rows` of level `k` of the export (a band, as a [`Level`] of that many rows), with
/// `fourth` the base's fourth powers at that level (a map's).
fn export_rows(
    chain: &LeanChain,
    base: &BaseRoughness,
    fourth: Option<&Vec<f64>>,
    k: usize,
    rows: std::ops::Range<u32>,
) -> Level {
    let (lw, _) = chain.level_dims(k);
    let lh = rows.len() as u32;
    // Rows in parallel, each read as a whole row (level 0 decoded once per row), written
    // in place.
    let n = lw as usize * lh as usize;
    let (mut normals, mut roughness) = (vec![[0.0f32; 3]; n], vec![0.0f32; n]);
    normals
        .par_chunks_mut(lw as usize)
        .zip(roughness.par_chunks_mut(lw as usize))
        .enumerate()
        .for_each_init(Vec::new, |buf, (band_y, (normals, roughness))| {
            let y = rows.start as usize + band_y;
            let row = chain.row(k, y as u32, buf);
            for x in 0..lw as usize {
                let t = match row {
                    LevelRow::Normals(v) => moments_of::<f64>(v[x]),
                    LevelRow::F32(v) => v[x].map(|c| c as f64),
                    LevelRow::F64(v) => v[x],
                };
                let base4 = base_fourth(base, fourth, y * lw as usize + x);
                (normals[x], roughness[x]) = texel(t, k, base4);
            }
        });
    Level {
        width: lw,
        height: lh,
        normals,
        roughness,
    }
}

/// The base's fourth powers at level 1 (a map's: box-filtered from level 0's as
/// [`export_bands`] filters them), for a [`LevelOneEncoder`].
pub(crate) fn fourth_at_level_one(base: &BaseRoughness) -> Option<Vec<f64>> {
    let BaseRoughness::Map(m) = base else {
        return None;
    };
    let (w, h) = (m.width, m.height);
    let fourth: Vec<f64> = m.values.iter().map(|&r| (r as f64).powi(4)).collect();
    Some(box_filter(
        &fourth,
        w,
        h,
        level_size(w, 1),
        level_size(h, 1),
    ))
}

/// A band of level 1 of the export from the pass's level-1 rows, as [`export_bands`] gives it
/// from a chain that keeps level 1, `fourth` the base's fourth powers at level 1.
pub(crate) fn level_one_rows(
    rows: &crate::pass::LevelOneRows<'_>,
    base: &BaseRoughness,
    fourth: Option<&Vec<f64>>,
) -> Level {
    let w = rows.width as usize;
    let n = rows.moments.len();
    let (mut normals, mut roughness) = (vec![[0.0f32; 3]; n], vec![0.0f32; n]);
    normals
        .par_chunks_mut(w)
        .zip(roughness.par_chunks_mut(w))
        .enumerate()
        .for_each(|(band_y, (normals, roughness))| {
            let y = rows.first_row as usize + band_y;
            for x in 0..w {
                let t = rows.moments.texel_f64(band_y * w + x);
                (normals[x], roughness[x]) = texel(t, 1, base_fourth(base, fourth, y * w + x));
            }
        });
    Level {
        width: rows.width,
        height: (n / w) as u32,
        normals,
        roughness,
    }
}

/// The base's fourth power at texel `i` of a level, from that level's `fourth` (a map's).
fn base_fourth(base: &BaseRoughness, fourth: Option<&Vec<f64>>, i: usize) -> f64 {
    match (fourth, base) {
        (Some(f), _) => f[i],
        (None, BaseRoughness::Constant(r)) => (*r as f64).powi(4),
        (None, BaseRoughness::Map(_)) => unreachable!("a map's fourth powers are kept"),
    }
}

/// The normal and roughness of a texel of level `k` with moments `t` and base `base4`.
fn texel(t: [f64; 8], k: usize, base4: f64) -> ([f32; 3], f32) {
    let (bx, by) = (t[4], t[5]);
    // Level 0 is one normal: no variance (its f32 moments would leave rounding).
    let var = if k == 0 {
        0.0
    } else {
        ((t[6] - bx * bx).max(0.0) + (t[7] - by * by).max(0.0)) / 2.0
    };
    let len = (bx * bx + by * by + 1.0).sqrt();
    (
        [(bx / len) as f32, (by / len) as f32, (1.0 / len) as f32],
        perceptual_roughness(base4, var) as f32,
    )
}

/// `clamp((E[r^4] + 2 var)^(1/4), 0, 1)`: the perceptual roughness whose `alpha^2` is the base
/// roughness's plus the footprint's slope variance per axis (Beckmann's `alpha^2 = 2 sigma^2`).
pub fn perceptual_roughness(base_fourth: f64, variance: f64) -> f64 {
    (base_fourth + 2.0 * variance)
        .max(0.0)
        .sqrt()
        .sqrt()
        .min(1.0)
}

/// The lobe a shader rebuilds from a roughness-layout texel (the normal decoded from
/// `0.5 n + 0.5`, Y-up; the roughness `r`): isotropic, centred on the normal's slope, per-axis
/// variance `r^4 / 2` (the inverse of [`perceptual_roughness`]; the base roughness is in `r`,
/// so no base variance is added). The CPU twin of functions.wgsl's `layout_sample`.
pub fn texel_lobe(normal: [f64; 3], r: f64) -> crate::eval::Lobe {
    let z = normal[2].max(1e-6);
    crate::eval::Lobe::from_covariance(
        glam::DVec2::new(normal[0] / z, normal[1] / z),
        [0.0; 3],
        r.powi(4) / 2.0,
    )
}

/// Every level of a scalar map of `width` x `height` (row-major, level 0 first), each
/// box-filtered from the one above with the chain's weights: the channels an ORM texture
/// carries through unchanged in meaning (occlusion, metallic).
pub fn filter_levels(values: Vec<f64>, width: u32, height: u32) -> Vec<Vec<f64>> {
    let count = crate::mip::level_count(width, height);
    let mut out = vec![values];
    for k in 1..count {
        let (sw, sh) = (level_size(width, k - 1), level_size(height, k - 1));
        let (dw, dh) = (level_size(width, k), level_size(height, k));
        let next = box_filter(out.last().expect("level 0"), sw, sh, dw, dh);
        out.push(next);
    }
    out
}

/// [`filter_levels`] with each level kept as f32 once the next is filtered from it in f64: the
/// same values as `filter_levels(..)` cast to f32, holding one f64 level at a time.
pub fn filter_levels_f32(values: Vec<f64>, width: u32, height: u32) -> Vec<Vec<f32>> {
    let count = crate::mip::level_count(width, height);
    let mut out = Vec::with_capacity(count as usize);
    let mut current = values;
    for k in 1..=count {
        let next = (k < count).then(|| {
            let (sw, sh) = (level_size(width, k - 1), level_size(height, k - 1));
            let (dw, dh) = (level_size(width, k), level_size(height, k));
            box_filter(&current, sw, sh, dw, dh)
        });
        out.push(current.iter().map(|&v| v as f32).collect());
        match next {
            Some(next) => current = next,
            None => break,
        }
    }
    out
}

/// One box-filter step of a scalar level (`sw` x `sh` to `dw` x `dh`), with the chain's weights.
fn box_filter(src: &[f64], sw: u32, sh: u32, dw: u32, dh: u32) -> Vec<f64> {
    let (wx, wy) = (axis_weights(sw, dw), axis_weights(sh, dh));
    let mut out = Vec::with_capacity(dw as usize * dh as usize);
    for (fy, wys) in &wy {
        for (fx, wxs) in &wx {
            let mut acc = 0.0;
            for (dy, wyv) in wys.iter().enumerate() {
                let row = &src[(fy + dy) * sw as usize..];
                for (dx, wxv) in wxs.iter().enumerate() {
                    acc += wyv * wxv * row[fx + dx];
                }
            }
            out.push(acc);
        }
    }
    out
}
