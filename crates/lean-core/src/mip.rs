//! The MIP chain of LEAN moments (SPEC section 3).
//!
//! `B`, `M` and `N` are linear in texel averages, so a non-negative, normalised filter gives
//! the exact mean and second moment of the slopes under each footprint. The filter is an
//! area-weighted box: for an even size it is the exact 2x2 box; for an odd size each coarse
//! texel covers `w / floor(w/2)` fine texels and the texels it covers partly are weighted by
//! the covered fraction, so no row or column is dropped. Level `k+1` is filtered from level `k`
//! (level 0's moments are derived from the normals on the fly, never stored), rows in
//! parallel, each coarse texel summed in a fixed order, so the result does not depend on the
//! thread count. A chain made by the pass over level 0 ([`crate::pass`]) starts from the
//! level the pass filtered (level 1, or level 2 where level 1 went to the pass's sink), and its
//! level 0 stays the image.
//!
//! The footprints partition the level above exactly, so the edge mode does not change the MIP
//! values; it is recorded for the sampler the runtime uses and drives the height-map
//! conversion and analysis stencils.

use crate::moments::{LeanTexel, moments_of};
use crate::normal::NormalMap;

pub(crate) mod filter;
use filter::{FromNormals, Stored, downsample};

/// What lies beyond a texture's edge.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum EdgeMode {
    /// Tiling texture (the default).
    #[default]
    Wrap,
    /// The edge texel repeats.
    Clamp,
}

crate::named!(EdgeMode, "edge mode", [EdgeMode::Wrap => "wrap", EdgeMode::Clamp => "clamp"]);

/// Precision the chain is filtered and held in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Precision {
    #[default]
    F32,
    F64,
}

crate::named!(Precision, "precision", [Precision::F32 => "f32", Precision::F64 => "f64"]);

/// GPU MIP size rule: `max(1, floor(size / 2^level))`.
pub fn level_size(size: u32, level: u32) -> u32 {
    (size.checked_shr(level).unwrap_or(0)).max(1)
}

/// Number of levels in a full chain down to 1x1.
pub fn level_count(width: u32, height: u32) -> u32 {
    32 - width.max(height).max(1).leading_zeros()
}

/// Weights of the fine texels under each coarse texel along one axis: `(first, weights)`.
///
/// Coarse texel `i` covers `[i*s/d, (i+1)*s/d)` in fine texels; in units of `1/d` that is
/// `[i*s, (i+1)*s)` and fine texel `j` covers `[j*d, (j+1)*d)`, so overlaps are integers and
/// the weights are exact rationals `overlap / s`.
pub fn axis_weights(src: u32, dst: u32) -> Vec<(usize, Vec<f64>)> {
    let (s, d) = (src as u64, dst as u64);
    (0..d)
        .map(|i| {
            let (lo, hi) = (i * s, (i + 1) * s);
            let first = lo / d;
            let last = (hi - 1) / d;
            let w = (first..=last)
                .map(|j| {
                    let overlap = hi.min((j + 1) * d) - lo.max(j * d);
                    overlap as f64 / s as f64
                })
                .collect();
            (first as usize, w)
        })
        .collect()
}

/// A row of a chain level, borrowed (see [`LeanChain::row`]).
#[derive(Debug, Clone, Copy)]
pub enum LevelRow<'a> {
    /// Level 0: unit normals (their moments are [`moments_of`] them).
    Normals(&'a [glam::Vec3]),
    /// A coarser level filtered in f32, layout order.
    F32(&'a [[f32; 8]]),
    /// A coarser level filtered in f64, layout order.
    F64(&'a [[f64; 8]]),
}

impl LevelRow<'_> {
    /// Texels in the row (or level).
    pub fn len(&self) -> usize {
        match self {
            LevelRow::Normals(v) => v.len(),
            LevelRow::F32(v) => v.len(),
            LevelRow::F64(v) => v.len(),
        }
    }

    /// True when there are no texels.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Every texel as f64 moments, in order: [`LevelRow::texel_f64`] of each, with the
    /// row's kind matched once rather than per texel.
    pub fn for_each_f64(&self, mut f: impl FnMut([f64; 8])) {
        match self {
            LevelRow::Normals(v) => v.iter().for_each(|n| f(moments_of::<f64>(*n))),
            LevelRow::F32(v) => v.iter().for_each(|t| f(t.map(|c| c as f64))),
            LevelRow::F64(v) => v.iter().for_each(|t| f(*t)),
        }
    }

    /// Texel `x` as f64 moments, layout order (as [`LeanChain::texel_f64`] gives it).
    pub fn texel_f64(&self, x: usize) -> [f64; 8] {
        match self {
            LevelRow::Normals(v) => moments_of::<f64>(v[x]),
            LevelRow::F32(v) => v[x].map(|c| c as f64),
            LevelRow::F64(v) => v[x],
        }
    }

    /// Texels `range` of the row (or level).
    pub(crate) fn slice(self, range: std::ops::Range<usize>) -> Self {
        match self {
            LevelRow::Normals(v) => LevelRow::Normals(&v[range]),
            LevelRow::F32(v) => LevelRow::F32(&v[range]),
            LevelRow::F64(v) => LevelRow::F64(&v[range]),
        }
    }
}

/// A coarse level's texels, in the chain's precision.
pub(crate) enum LevelData {
    F32(Vec<[f32; 8]>),
    F64(Vec<[f64; 8]>),
}

struct Level {
    width: u32,
    height: u32,
    data: LevelData,
}

/// A full chain: the level-0 normals plus the moments of every coarser level it keeps (all
/// of them, or all but level 1 where the pass over level 0 handed level 1 to its sink:
/// [`LeanChain::first_stored`]).
pub struct LeanChain {
    normals: NormalMap,
    /// The first coarse level held in `upper` (1, or 2).
    first_stored: usize,
    /// Levels `first_stored..`, in order.
    upper: Vec<Level>,
    edge: EdgeMode,
    precision: Precision,
}

impl LeanChain {
    /// Filter the full chain from unit normals with `n.z > 0`.
    pub fn build(normals: &NormalMap, edge: EdgeMode, precision: Precision) -> Self {
        Self::from_normals(normals.clone(), edge, precision)
    }

    /// As [`LeanChain::build`], taking ownership of the normals (no copy).
    pub fn from_normals(normals: NormalMap, edge: EdgeMode, precision: Precision) -> Self {
        let (w, h) = (normals.width(), normals.height());
        let first = (level_count(w, h) > 1).then(|| {
            let (dw, dh) = (level_size(w, 1), level_size(h, 1));
            let src = FromNormals(&normals);
            let data = match precision {
                Precision::F32 => LevelData::F32(downsample(w, h, dw, dh, &src)),
                Precision::F64 => LevelData::F64(downsample(w, h, dw, dh, &src)),
            };
            (1, data)
        });
        Self::from_first_level(normals, first, edge, precision)
    }

    /// The chain whose first kept coarse level is `first` (`(k, texels)`; `None` for a 1x1
    /// map): the levels after it are filtered from it.
    pub(crate) fn from_first_level(
        normals: NormalMap,
        first: Option<(usize, LevelData)>,
        edge: EdgeMode,
        precision: Precision,
    ) -> Self {
        let (w, h) = (normals.width(), normals.height());
        let mut upper = Vec::new();
        let first_stored = first.as_ref().map_or(1, |(k, _)| *k);
        if let Some((k, data)) = first {
            let k = k as u32;
            upper.push(Level {
                width: level_size(w, k),
                height: level_size(h, k),
                data,
            });
        }
        for k in first_stored as u32 + upper.len() as u32..level_count(w, h) {
            let above = upper.last().expect("the first coarse level is given");
            let (sw, sh) = (above.width, above.height);
            let (dw, dh) = (level_size(w, k), level_size(h, k));
            let data = match &above.data {
                LevelData::F32(src) => {
                    LevelData::F32(downsample(sw, sh, dw, dh, &Stored(src, sw as usize)))
                }
                LevelData::F64(src) => {
                    LevelData::F64(downsample(sw, sh, dw, dh, &Stored(src, sw as usize)))
                }
            };
            upper.push(Level {
                width: dw,
                height: dh,
                data,
            });
        }
        Self {
            normals,
            first_stored,
            upper,
            edge,
            precision,
        }
    }

    /// The first coarse level whose texels the chain holds: 1, or 2 where the pass over level 0
    /// handed level 1 to a sink that took it ([`crate::pass::PassSink::takes_level_one`]).
    /// Levels 0 and `first_stored()..` can be read ([`LeanChain::row`], [`LeanChain::texel`]);
    /// reading a level in between is a bug, and panics.
    pub fn first_stored(&self) -> usize {
        self.first_stored
    }

    /// The held level `k` (`k >= 1`).
    fn coarse(&self, k: usize) -> &Level {
        assert!(
            k >= self.first_stored,
            "MIP level {k} went to the pass's sink and is not kept (LeanChain::first_stored is {})",
            self.first_stored
        );
        &self.upper[k - self.first_stored]
    }

    /// Number of levels (level 0 included).
    pub fn level_count(&self) -> usize {
        level_count(self.normals.width(), self.normals.height()) as usize
    }

    /// `(width, height)` of level `k`.
    pub fn level_dims(&self, k: usize) -> (u32, u32) {
        if k == 0 {
            (self.normals.width(), self.normals.height())
        } else {
            let (w, h) = (self.normals.width(), self.normals.height());
            (level_size(w, k as u32), level_size(h, k as u32))
        }
    }

    /// The level-0 normals.
    pub fn normals(&self) -> &NormalMap {
        &self.normals
    }

    pub fn edge(&self) -> EdgeMode {
        self.edge
    }

    pub fn precision(&self) -> Precision {
        self.precision
    }

    /// Row `y` of level `k`: normals at level 0 (borrowed, or decoded into `buf` when the
    /// map holds its image), moments in the chain's precision above (`buf` unused). Panics
    /// for a level that is not kept ([`LeanChain::first_stored`]).
    pub fn row<'a>(&'a self, k: usize, y: u32, buf: &'a mut Vec<glam::Vec3>) -> LevelRow<'a> {
        if k == 0 {
            return LevelRow::Normals(self.normals.row(y, buf));
        }
        let l = self.coarse(k);
        let w = l.width as usize;
        let (a, b) = (y as usize * w, (y as usize + 1) * w);
        match &l.data {
            LevelData::F32(v) => LevelRow::F32(&v[a..b]),
            LevelData::F64(v) => LevelRow::F64(&v[a..b]),
        }
    }

    /// Texel `(x, y)` of level `k` as f64, layout order.
    pub fn texel_f64(&self, k: usize, x: u32, y: u32) -> [f64; 8] {
        if k == 0 {
            return moments_of::<f64>(self.normals.get(x, y));
        }
        let l = self.coarse(k);
        let i = y as usize * l.width as usize + x as usize;
        match &l.data {
            LevelData::F32(v) => v[i].map(|c| c as f64),
            LevelData::F64(v) => v[i],
        }
    }

    /// Texel `(x, y)` of level `k`.
    pub fn texel(&self, k: usize, x: u32, y: u32) -> LeanTexel {
        if k == 0 {
            return LeanTexel::from_normal(self.normals.get(x, y));
        }
        LeanTexel::from_array(self.texel_f64(k, x, y).map(|c| c as f32))
    }

    /// Row `y` of level `k`, written into `out` (cleared first).
    pub fn row_into(&self, k: usize, y: u32, out: &mut Vec<LeanTexel>) {
        out.clear();
        let (w, _) = self.level_dims(k);
        out.extend((0..w).map(|x| self.texel(k, x, y)));
    }
}
