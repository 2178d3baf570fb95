//! The MIP chain of LEAN moments (SPEC section 3).
//!
//! `B`, `M` and `N` are linear in texel averages, so a non-negative, normalised filter gives
//! the exact mean and second moment of the slopes under each footprint. The filter is an
//! area-weighted box: for an even size it is the exact 2x2 box; for an odd size each coarse
//! texel covers `w / floor(w/2)` fine texels and the texels it covers partly are weighted by
//! the covered fraction, so no row or column is dropped. Level `k+1` is filtered from level `k`
//! (level 0's moments are derived from the normals on the fly, never stored), rows in
//! parallel, each coarse texel summed in a fixed order, so the result does not depend on the
//! thread count. [`LeanChain::decode`] filters level 1 in the same pass that decodes the
//! image (`level_one`), and its level 0 stays the image.
//!
//! The footprints partition the level above exactly, so the edge mode does not change the MIP
//! values; it is recorded for the sampler the runtime uses and drives the height-map
//! conversion and analysis stencils.

use rayon::prelude::*;

use crate::error::Result;
use crate::input::{RawImage, Samples};
use crate::moments::{LeanTexel, Real, moments_of};
use crate::normal::{DecodeOptions, DecodeStats, NormalMap, Sample, Sampler, Tally};

mod level_one;
pub(crate) use level_one::{CURL_BAND, spread_sum};
pub use level_one::{CurlSums, LevelOneRows, LevelZeroRows, PassSink};
use level_one::{FirstPass, LevelSummary, first_pass};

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

    /// Texels `range` of the row (or level).
    pub(crate) fn slice(self, range: std::ops::Range<usize>) -> Self {
        match self {
            LevelRow::Normals(v) => LevelRow::Normals(&v[range]),
            LevelRow::F32(v) => LevelRow::F32(&v[range]),
            LevelRow::F64(v) => LevelRow::F64(&v[range]),
        }
    }
}

enum LevelData {
    F32(Vec<[f32; 8]>),
    F64(Vec<[f64; 8]>),
    /// Handed to a [`PassSink`] by the pass that filtered it, and not kept.
    Handed,
}

/// The panic of reading a level that was handed to a sink.
fn not_kept(k: usize) -> ! {
    panic!(
        "MIP level {k} was handed to the pass's sink and is not kept (see LeanChain::level_stored)"
    )
}

struct Level {
    width: u32,
    height: u32,
    data: LevelData,
}

/// A full chain: the level-0 normals plus every coarser level's moments.
pub struct LeanChain {
    normals: NormalMap,
    upper: Vec<Level>,
    edge: EdgeMode,
    precision: Precision,
    /// The curl test's sums over level 0, when the chain was built by [`LeanChain::decode`].
    level0_curl: Option<CurlSums>,
    /// What validation reads of level 1 where the pass handed level 1 to its sink.
    level1_summary: Option<LevelSummary>,
}

impl LeanChain {
    /// Filter the full chain from unit normals with `n.z > 0`.
    pub fn build(normals: &NormalMap, edge: EdgeMode, precision: Precision) -> Self {
        Self::from_normals(normals.clone(), edge, precision)
    }

    /// As [`LeanChain::build`], taking ownership of the normals (no copy).
    pub fn from_normals(normals: NormalMap, edge: EdgeMode, precision: Precision) -> Self {
        let (w, h) = (normals.width(), normals.height());
        let mut upper = Vec::new();
        if level_count(w, h) > 1 {
            let (dw, dh) = (level_size(w, 1), level_size(h, 1));
            let src = FromNormals(&normals);
            let data = match precision {
                Precision::F32 => LevelData::F32(downsample(w, h, dw, dh, &src)),
                Precision::F64 => LevelData::F64(downsample(w, h, dw, dh, &src)),
            };
            upper.push(Level {
                width: dw,
                height: dh,
                data,
            });
        }
        Self::finish(normals, upper, edge, precision, None, None)
    }

    /// Decode `raw` into normals and filter the chain, reading the image once before
    /// packing: level 1, the decode's counts and level 0's curl sums come from one pass
    /// (`mip/level_one.rs`). Level 0 stays the image, decoded again by whoever reads its rows.
    /// The normals, counts and levels are bit for bit those of [`crate::normal::decode_normals`]
    /// followed by [`LeanChain::from_normals`].
    pub fn decode(
        raw: RawImage,
        opts: &DecodeOptions,
        edge: EdgeMode,
        precision: Precision,
    ) -> Result<(Self, DecodeStats)> {
        Self::decode_with(raw, opts, edge, precision, None)
    }

    /// [`LeanChain::decode`], handing the decoded level-0 rows to `sink` as the pass goes.
    pub fn decode_with(
        raw: RawImage,
        opts: &DecodeOptions,
        edge: EdgeMode,
        precision: Precision,
        sink: Option<&dyn PassSink>,
    ) -> Result<(Self, DecodeStats)> {
        let sampler = Sampler::new(&raw, opts)?;
        let n = raw.width as usize * sampler.channels();
        let first = match &raw.samples {
            Samples::U8(v) => Self::first_level(&sampler, &raw, precision, sink, &|y| {
                Some(&v[y * n..(y + 1) * n])
            }),
            Samples::U16(v) => Self::first_level(&sampler, &raw, precision, sink, &|y| {
                Some(&v[y * n..(y + 1) * n])
            }),
            Samples::F32(v) => Self::first_level(&sampler, &raw, precision, sink, &|y| {
                Some(&v[y * n..(y + 1) * n])
            }),
        }
        .expect("a decoded image has every row");
        Ok(first.into_chain(raw, edge))
    }

    /// The pass over level 0 of [`LeanChain::decode_with`] for an image whose rows may still
    /// be arriving: `rows(y)` waits for row `y` (`None`: it never will). `header` gives the
    /// size and layout; its samples are not read.
    pub fn decode_rows<'r>(
        header: &RawImage,
        opts: &DecodeOptions,
        precision: Precision,
        sink: Option<&dyn PassSink>,
        rows: &(dyn Fn(usize) -> Option<&'r [u8]> + Sync),
    ) -> Result<Option<LevelOne>> {
        let sampler = Sampler::new(header, opts)?;
        Ok(Self::first_level(&sampler, header, precision, sink, rows))
    }

    fn first_level<'r, S: Sample + 'r>(
        sampler: &Sampler,
        raw: &RawImage,
        precision: Precision,
        sink: Option<&dyn PassSink>,
        rows: &(dyn Fn(usize) -> Option<&'r [S]> + Sync),
    ) -> Option<LevelOne> {
        let (w, h) = (raw.width, raw.height);
        let pass = match precision {
            Precision::F32 => {
                Pass::F32(first_pass(sampler, w, h, rows, sink, |r| LevelRow::F32(r))?)
            }
            Precision::F64 => {
                Pass::F64(first_pass(sampler, w, h, rows, sink, |r| LevelRow::F64(r))?)
            }
        };
        Some(LevelOne {
            sampler: sampler.clone(),
            precision,
            pass,
        })
    }

    /// Filter levels 2 and up from the levels in `upper`.
    fn finish(
        normals: NormalMap,
        mut upper: Vec<Level>,
        edge: EdgeMode,
        precision: Precision,
        level0_curl: Option<CurlSums>,
        level1_summary: Option<LevelSummary>,
    ) -> Self {
        let (w, h) = (normals.width(), normals.height());
        for k in upper.len() as u32 + 1..level_count(w, h) {
            let (sw, sh) = (level_size(w, k - 1), level_size(h, k - 1));
            let (dw, dh) = (level_size(w, k), level_size(h, k));
            let data = match &upper.last().expect("level 1 is filtered first").data {
                LevelData::F32(src) => {
                    LevelData::F32(downsample(sw, sh, dw, dh, &Stored(src, sw as usize)))
                }
                LevelData::F64(src) => {
                    LevelData::F64(downsample(sw, sh, dw, dh, &Stored(src, sw as usize)))
                }
                LevelData::Handed => unreachable!("the level above a handed level is kept"),
            };
            upper.push(Level {
                width: dw,
                height: dh,
                data,
            });
        }
        Self {
            normals,
            upper,
            edge,
            precision,
            level0_curl,
            level1_summary,
        }
    }

    /// The curl test's sums over level `k` where the pass over level 0 gathered them: level 0
    /// of a chain built by [`LeanChain::decode`], and level 1 where it was handed to the
    /// pass's sink. `None` elsewhere (read the level's rows).
    pub fn curl_sums(&self, k: usize) -> Option<CurlSums> {
        match k {
            0 => self.level0_curl,
            1 => self.level1_summary.as_ref().map(|s| s.curl),
            _ => None,
        }
    }

    /// Per row of level `k`, the sum of `1 - |N|^2` (the spread of the normals under each
    /// texel) where the level is not kept ([`LeanChain::level_stored`]); `None` elsewhere.
    pub fn spread_rows(&self, k: usize) -> Option<&[f64]> {
        (k == 1)
            .then_some(self.level1_summary.as_ref())
            .flatten()
            .map(|s| &s.spread_rows[..])
    }

    /// Whether level `k` is in the chain and its texels can be read ([`LeanChain::row`],
    /// [`LeanChain::texel`]): false beyond the last level, and for level 1 of a chain whose
    /// pass handed it to a sink that took it ([`PassSink::takes_level_one`]).
    pub fn level_stored(&self, k: usize) -> bool {
        k == 0
            || self
                .upper
                .get(k - 1)
                .is_some_and(|l| !matches!(l.data, LevelData::Handed))
    }

    /// Number of levels (level 0 included).
    pub fn level_count(&self) -> usize {
        self.upper.len() + 1
    }

    /// `(width, height)` of level `k`.
    pub fn level_dims(&self, k: usize) -> (u32, u32) {
        if k == 0 {
            (self.normals.width(), self.normals.height())
        } else {
            (self.upper[k - 1].width, self.upper[k - 1].height)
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
    /// for a level that is not kept ([`LeanChain::level_stored`]).
    pub fn row<'a>(&'a self, k: usize, y: u32, buf: &'a mut Vec<glam::Vec3>) -> LevelRow<'a> {
        if k == 0 {
            return LevelRow::Normals(self.normals.row(y, buf));
        }
        let l = &self.upper[k - 1];
        let w = l.width as usize;
        let (a, b) = (y as usize * w, (y as usize + 1) * w);
        match &l.data {
            LevelData::F32(v) => LevelRow::F32(&v[a..b]),
            LevelData::F64(v) => LevelRow::F64(&v[a..b]),
            LevelData::Handed => not_kept(k),
        }
    }

    /// Texel `(x, y)` of level `k` as f64, layout order.
    pub fn texel_f64(&self, k: usize, x: u32, y: u32) -> [f64; 8] {
        if k == 0 {
            return moments_of::<f64>(self.normals.get(x, y));
        }
        let l = &self.upper[k - 1];
        let i = y as usize * l.width as usize + x as usize;
        match &l.data {
            LevelData::F32(v) => v[i].map(|c| c as f64),
            LevelData::F64(v) => v[i],
            LevelData::Handed => not_kept(k),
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

/// Level 1 and what the pass over level 0 counted, waiting for the whole image
/// ([`LeanChain::decode_rows`], then [`LevelOne::into_chain`]).
pub struct LevelOne {
    sampler: Sampler,
    precision: Precision,
    pass: Pass,
}

enum Pass {
    F32(FirstPass<f32>),
    F64(FirstPass<f64>),
}

impl LevelOne {
    /// The chain of `raw` (the image whose rows the pass read) and its decode counts.
    pub fn into_chain(self, raw: RawImage, edge: EdgeMode) -> (LeanChain, DecodeStats) {
        let (w, h) = (raw.width, raw.height);
        let (upper, summary, tallies, curl, max_abs_slope) = match self.pass {
            Pass::F32(p) => upper_levels(p, w, h, LevelData::F32),
            Pass::F64(p) => upper_levels(p, w, h, LevelData::F64),
        };
        let stats = Tally::total(tallies);
        let normals = NormalMap::from_image(raw, self.sampler, max_abs_slope);
        let chain = LeanChain::finish(normals, upper, edge, self.precision, Some(curl), summary);
        (chain, stats)
    }
}

/// The levels a pass over the `w` x `h` level 0 filtered (`wrap` holds their data), and what
/// else it found.
fn upper_levels<T>(
    p: FirstPass<T>,
    w: u32,
    h: u32,
    wrap: fn(Vec<[T; 8]>) -> LevelData,
) -> (Vec<Level>, Option<LevelSummary>, Vec<Tally>, CurlSums, f32) {
    let level = |k, data| Level {
        width: level_size(w, k),
        height: level_size(h, k),
        data,
    };
    let mut upper = Vec::new();
    let mut summary = None;
    if let Some(v) = p.level1 {
        upper.push(level(1, wrap(v)));
    }
    if let Some((s, level2)) = p.handed {
        upper.push(level(1, LevelData::Handed));
        upper.push(level(2, wrap(level2)));
        summary = Some(s);
    }
    (upper, summary, p.tallies, p.curl, p.max_abs_slope)
}

/// The rows of the level a filter step reads.
trait FineRows<T>: Sync {
    /// Per-thread buffers.
    type Scratch: Default + Send;
    /// Row `y`, as moments in layout order.
    fn row<'a>(&'a self, y: usize, s: &'a mut Self::Scratch) -> &'a [[T; 8]];
}

/// A stored level (`.1` is its width).
struct Stored<'a, T>(&'a [[T; 8]], usize);

impl<T: Real> FineRows<T> for Stored<'_, T> {
    type Scratch = ();
    fn row<'a>(&'a self, y: usize, _: &'a mut ()) -> &'a [[T; 8]] {
        &self.0[y * self.1..(y + 1) * self.1]
    }
}

/// Level 0: the moments of the normals, row by row.
struct FromNormals<'a>(&'a NormalMap);

impl<T: Real> FineRows<T> for FromNormals<'_> {
    type Scratch = (Vec<glam::Vec3>, Vec<[T; 8]>);
    fn row<'a>(&'a self, y: usize, (ns, ms): &'a mut Self::Scratch) -> &'a [[T; 8]] {
        let row = self.0.row(y as u32, ns);
        ms.clear();
        ms.extend(row.iter().map(|&n| moments_of::<T>(n)));
        ms
    }
}

/// One level of the box filter over the fine rows `src`. Each coarse texel sums its fine
/// texels in a fixed order (rows, then columns), whatever the thread count.
fn downsample<T: Real>(sw: u32, sh: u32, dw: u32, dh: u32, src: &impl FineRows<T>) -> Vec<[T; 8]> {
    let (wx, wy) = (weights::<T>(sw, dw), weights::<T>(sh, dh));
    let half = (sw == 2 * dw).then(|| T::from_f64(0.5));
    let mut out = vec![[T::default(); 8]; dw as usize * dh as usize];
    // Each fine row is added into the coarse row as soon as it is read: one scratch serves.
    out.par_chunks_mut(dw as usize).enumerate().for_each_init(
        Default::default,
        |scratch, (oy, row)| {
            let (fy, wys) = &wy[oy];
            for (dy, &wyv) in wys.iter().enumerate() {
                level_one::add_row(row, src.row(fy + dy, scratch), wyv, &wx, half, dy == 0);
            }
        },
    );
    out
}

/// [`axis_weights`] in the chain's precision.
fn weights<T: Real>(src: u32, dst: u32) -> Vec<(usize, Vec<T>)> {
    axis_weights(src, dst)
        .into_iter()
        .map(|(f, w)| (f, w.into_iter().map(T::from_f64).collect()))
        .collect()
}
