//! The first filter step fused with decoding: one pass over the image's rows yields MIP level 1,
//! the decode's counts and the curl test's sums for level 0, and hands the decoded rows to a
//! [`PassSink`] (a bake packs and writes them there), so level 0 (the largest level by
//! far) is decoded once.
//!
//! Coarse rows go in bands, one band per task, handed out in row order. A band reads its fine
//! rows once, in order, and adds each into the coarse rows it covers, so every coarse texel
//! sums its fine texels in the order [`super::LeanChain::from_normals`] does (rows, then
//! columns): the two give the same bits. Every fine row is counted by the band that owns it
//! (the first one to cover it), so the counts, summed in row order, are those of
//! [`crate::normal::decode_normals`].

use glam::Vec3;
use rayon::prelude::*;

use super::{LevelRow, level_size, weights};
use crate::moments::{Real, moments_of};
use crate::normal::{Sample, Sampler, Tally};

/// Coarse rows per task.
const BAND: usize = 8;

/// Sums of the curl test over one level's mean slopes `B`: for each texel with a neighbour
/// below and to the right, `p = -(Bx(below) - Bx)` and `q = By(right) - By`, and the sums of
/// `p`, `q`, `p^2`, `q^2` and `p q`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CurlSums {
    pairs: u64,
    s: [f64; 5],
}

impl CurlSums {
    /// Add the texels of `row` against `below` (`[Bx, By]` per texel, rows of equal length).
    pub fn add_rows(&mut self, row: &[[f32; 2]], below: &[[f32; 2]]) {
        crate::simd::dispatch!(
            avx2 => self.add_rows_avx2(row, below),
            self.add_rows_body(row, below),
        )
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn add_rows_avx2(&mut self, row: &[[f32; 2]], below: &[[f32; 2]]) {
        self.add_rows_body(row, below)
    }

    /// The row's sums go in 4 lanes each (independent adds that vectorise), then into the
    /// totals.
    #[inline(always)]
    fn add_rows_body(&mut self, row: &[[f32; 2]], below: &[[f32; 2]]) {
        const L: usize = 4;
        let pairs = row.len().saturating_sub(1).min(below.len());
        let pq = |x: usize| {
            let p_row = -(below[x][0] - row[x][0]) as f64;
            let q_col = (row[x + 1][1] - row[x][1]) as f64;
            (p_row, q_col)
        };
        // One accumulator array per sum, lane `l` taking the pairs `x = l mod 4`.
        let (mut sp, mut sq, mut spp, mut sqq, mut spq) =
            ([0.0f64; L], [0.0; L], [0.0; L], [0.0; L], [0.0; L]);
        let full = pairs / L * L;
        for x0 in (0..full).step_by(L) {
            let (mut p, mut q) = ([0.0f64; L], [0.0f64; L]);
            for l in 0..L {
                (p[l], q[l]) = pq(x0 + l);
            }
            for l in 0..L {
                sp[l] += p[l];
                sq[l] += q[l];
                spp[l] += p[l] * p[l];
                sqq[l] += q[l] * q[l];
                spq[l] += p[l] * q[l];
            }
        }
        for x in full..pairs {
            let (p, q) = pq(x);
            sp[0] += p;
            sq[0] += q;
            spp[0] += p * p;
            sqq[0] += q * q;
            spq[0] += p * q;
        }
        for (total, lanes) in self.s.iter_mut().zip([sp, sq, spp, sqq, spq]) {
            *total += (lanes[0] + lanes[1]) + (lanes[2] + lanes[3]);
        }
        self.pairs += pairs as u64;
    }

    /// Both sets of pairs.
    pub fn merge(self, o: Self) -> Self {
        Self {
            pairs: self.pairs + o.pairs,
            s: std::array::from_fn(|i| self.s[i] + o.s[i]),
        }
    }

    /// The correlation of `p` and `q`; `None` without pairs or when either is flat.
    pub fn correlation(&self) -> Option<f64> {
        if self.pairs == 0 {
            return None;
        }
        let n = self.pairs as f64;
        let (mp, mq) = (self.s[0] / n, self.s[1] / n);
        let vp = self.s[2] / n - mp * mp;
        let vq = self.s[3] / n - mq * mq;
        let cov = self.s[4] / n - mp * mq;
        if vp <= 1e-12 || vq <= 1e-12 {
            return None;
        }
        Some(cov / (vp * vq).sqrt())
    }
}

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
    /// ([`super::LeanChain::curl_sums`], [`super::LeanChain::spread_rows`]), and
    /// [`super::LeanChain::level_stored`] is false for level 1. Elsewhere the chain keeps
    /// level 1 and the sink gets no level-1 rows.
    fn takes_level_one(&self) -> bool {
        false
    }

    /// A band of level 1 (only when [`PassSink::takes_level_one`]).
    fn level_one(&self, _rows: LevelOneRows<'_>) {}
}

/// Rows of level 1 summed in bands of this many, the bands then summed in order: the order
/// the curl test sums a stored level in (`validate::curl_sums`), so that a level handed to a
/// sink gives the same bits.
pub(crate) const CURL_BAND: usize = 32;

/// The curl sums of a level from its rows' sums (`rows[y]`: the pairs of rows `y` and
/// `y + 1`), added up in [`CURL_BAND`] bands as the curl test adds a stored level.
fn curl_of_rows(rows: &[CurlSums]) -> CurlSums {
    rows.chunks(CURL_BAND)
        .map(|band| band.iter().fold(CurlSums::default(), |a, &r| a.merge(r)))
        .fold(CurlSums::default(), CurlSums::merge)
}

/// The sum over a row of `1 - |N|^2` (the spread of the normals under each texel), in 4
/// lanes (no chain of dependent adds). The softness test sums these per row, rows in order.
pub(crate) fn spread_sum<T: Real>(row: &[[T; 8]]) -> f64 {
    let spread = |t: &[T; 8]| {
        let t = t.map(Real::to_f64);
        1.0 - (t[0] * t[0] + t[1] * t[1] + t[2] * t[2])
    };
    let mut lanes = [0.0f64; 4];
    let mut quads = row.chunks_exact(4);
    for q in &mut quads {
        for (l, t) in lanes.iter_mut().zip(q) {
            *l += spread(t);
        }
    }
    let rest: f64 = quads.remainder().iter().map(spread).sum();
    (lanes[0] + lanes[1]) + (lanes[2] + lanes[3]) + rest
}

/// What validation reads of a level the chain does not keep (level 1 handed to a sink).
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct LevelSummary {
    /// The curl test's sums over the level, in the order a stored level gives them.
    pub curl: CurlSums,
    /// [`spread_sum`] of each row, in row order.
    pub spread_rows: Vec<f64>,
}

/// What the pass over level 0 found.
pub(crate) struct FirstPass<T> {
    /// Level 1, row-major; `None` for a 1x1 map (a chain of one level) and where level 1 was
    /// handed to the sink (then `handed` holds what the chain keeps instead).
    pub level1: Option<Vec<[T; 8]>>,
    /// Where level 1 went to the sink: its summary and level 2, filtered in the pass.
    pub handed: Option<(LevelSummary, Vec<[T; 8]>)>,
    /// Decode counts per fine row, in row order.
    pub tallies: Vec<Tally>,
    /// The curl test's sums over level 0.
    pub curl: CurlSums,
    /// Largest `|B.x|` or `|B.y|` at level 0 (in f32).
    pub max_abs_slope: f32,
}

/// Per-task buffers.
#[derive(Default)]
struct Scratch<T> {
    normals: Vec<Vec3>,
    /// The band's own rows, one after the other, for the level-0 sink.
    band: Vec<Vec3>,
    moments: Vec<[T; 8]>,
    slopes: Vec<[f32; 2]>,
    above: Vec<[f32; 2]>,
    /// The band's level-1 rows where level 1 is not stored.
    coarse: Vec<[T; 8]>,
}

/// `moments[i] = moments_of(normals[i])` and `slopes[i]` its `B` in f32 (exact for an f32
/// chain; for f64, the correctly rounded f32 quotient, i.e. `n.x / n.z` in f32).
fn derive<T: Real>(normals: &[Vec3], moments: &mut Vec<[T; 8]>, slopes: &mut Vec<[f32; 2]>) {
    moments.clear();
    moments.extend(normals.iter().map(|&n| moments_of::<T>(n)));
    slopes.clear();
    slopes.extend(moments.iter().map(slope_of));
}

/// A texel's mean slope `B` in f32, as the curl test reads it.
fn slope_of<T: Real>(m: &[T; 8]) -> [f32; 2] {
    [m[4].to_f64() as f32, m[5].to_f64() as f32]
}

impl<T: Real> Scratch<T> {
    /// Decode fine row `px` into normals (appended to the band when `keep`), moments and
    /// slopes (counted into `tally` if given) and return the row's largest slope component (0
    /// when not counted).
    fn read<S: Sample>(
        &mut self,
        sampler: &Sampler,
        px: &[S],
        w: usize,
        tally: Option<&mut Tally>,
        keep: bool,
    ) -> f32 {
        let normals = if keep {
            let n = self.band.len();
            self.band.resize(n + w, Vec3::Z);
            &mut self.band[n..]
        } else {
            self.normals.resize(w, Vec3::Z);
            &mut self.normals[..]
        };
        let counted = tally.is_some();
        match tally {
            Some(t) => sampler.decode_row::<S, true>(px, normals, t),
            None => sampler.decode_row::<S, false>(px, normals, &mut Tally::default()),
        }
        derive(normals, &mut self.moments, &mut self.slopes);
        if !counted {
            return 0.0;
        }
        // In 8 lanes: a chain of dependent `max` per texel would cost more than the loop.
        let mut lanes = [0.0f32; 8];
        let mut groups = self.slopes.chunks_exact(4);
        for g in &mut groups {
            for (l, b) in lanes.chunks_exact_mut(2).zip(g) {
                l[0] = l[0].max(b[0].abs());
                l[1] = l[1].max(b[1].abs());
            }
        }
        let rest = groups
            .remainder()
            .iter()
            .flat_map(|b| [b[0].abs(), b[1].abs()]);
        lanes.into_iter().chain(rest).fold(0.0f32, f32::max)
    }
}

/// What one band of the pass found.
struct BandOut {
    /// Counts of the fine rows the band owns, in order.
    tallies: Vec<Tally>,
    curl: CurlSums,
    max_abs_slope: f32,
    /// Where level 1 is handed to the sink: what validation needs of the band's level-1 rows.
    level1: Option<BandSummary>,
}

/// The band's share of a [`LevelSummary`]: the curl sums of its own pairs of rows, its rows'
/// spreads, and its first and last rows' slopes for the pairs that straddle bands.
struct BandSummary {
    curl_rows: Vec<CurlSums>,
    spread_rows: Vec<f64>,
    first: Vec<[f32; 2]>,
    last: Vec<[f32; 2]>,
}

/// Filter level 1 from the `w` x `h` image whose fine row `y` has the samples `rows(y)`
/// (which may wait for a decoder to reach it), decoding with `sampler` and handing the decoded
/// rows to `sink`; where the sink takes level 1, hand it level 1 too and filter level 2 in
/// the pass instead of storing level 1 (`as_row` wraps level-1 rows for it). `None` when
/// `rows` reports a row that will never come (its decoder failed).
pub(crate) fn first_pass<'r, T: Real, S: Sample + 'r>(
    sampler: &Sampler,
    w: u32,
    h: u32,
    rows: &(dyn Fn(usize) -> Option<&'r [S]> + Sync),
    sink: Option<&dyn PassSink>,
    as_row: for<'a> fn(&'a [[T; 8]]) -> LevelRow<'a>,
) -> Option<FirstPass<T>> {
    let (sw, sh) = (w as usize, h as usize);
    let keep = sink.is_some_and(|s| s.takes_level_zero());
    // Hand the band's own rows to the sink.
    let hand_over = |s: &mut Scratch<T>, first_row: usize, max_abs_slope: f32| {
        if let Some(sink) = sink.filter(|_| keep && !s.band.is_empty()) {
            sink.rows(LevelZeroRows {
                width: w,
                first_row: first_row as u32,
                normals: &s.band,
                max_abs_slope,
            });
            s.band.clear();
        }
    };
    if w == 1 && h == 1 {
        let mut s = Scratch::<T>::default();
        let mut t = Tally::default();
        let max_abs_slope = s.read(sampler, rows(0)?, 1, Some(&mut t), keep);
        hand_over(&mut s, 0, max_abs_slope);
        return Some(FirstPass {
            level1: None,
            handed: None,
            tallies: vec![t],
            curl: CurlSums::default(),
            max_abs_slope,
        });
    }
    let (dw, dh) = (level_size(w, 1) as usize, level_size(h, 1) as usize);
    let (wx, wy) = (weights::<T>(w, dw as u32), weights::<T>(h, dh as u32));
    let last = |oy: usize| wy[oy].0 + wy[oy].1.len() - 1;
    // An even width: every coarse texel is two fine texels of weight 1/2.
    let half = (sw == 2 * dw).then(|| T::from_f64(0.5));
    let bands = dh.div_ceil(BAND);

    // Level 2 from level 1 (used where level 1 is handed over): band `b` filters the level-2
    // rows whose level-1 rows all lie in it.
    let (dw2, dh2) = (level_size(w, 2) as usize, level_size(h, 2) as usize);
    let (wx2, wy2) = (
        weights::<T>(dw as u32, dw2 as u32),
        weights::<T>(dh as u32, dh2 as u32),
    );
    let half2 = (dw == 2 * dw2).then(|| T::from_f64(0.5));
    let fits = wy2
        .iter()
        .all(|(f, ws)| f / BAND == (f + ws.len() - 1) / BAND);
    let hand_level_one =
        fits && super::level_count(w, h) > 2 && sink.is_some_and(|s| s.takes_level_one());

    let mut level1 = (!hand_level_one).then(|| vec![[T::default(); 8]; dw * dh]);
    let mut level2 = hand_level_one.then(|| vec![[T::default(); 8]; dw2 * dh2]);
    // Each band's slice of the levels it writes.
    let l1_bands: Vec<Option<&mut [[T; 8]]>> = match &mut level1 {
        Some(v) => v.chunks_mut(dw * BAND).map(Some).collect(),
        None => (0..bands).map(|_| None).collect(),
    };
    let l2_bands = match level2.as_deref_mut() {
        Some(level2) => split_level_two(level2, &wy2, dw2, bands),
        None => (0..bands).map(|_| None).collect(),
    };

    // Bands are handed out in row order, each to the next free thread (`par_bridge`): the rows
    // arrive in that order from a streaming decoder. Splitting the range in halves instead
    // would park one thread on the second half's rows until the decoder got there.
    let outs: Vec<(usize, Option<BandOut>)> = l1_bands
        .into_iter()
        .zip(l2_bands)
        .enumerate()
        .par_bridge()
        .map_init(Scratch::<T>::default, |s, (b, (out1, out2))| {
            let run = || -> Option<BandOut> {
                let (oy0, oy1) = (b * BAND, (b * BAND + BAND).min(dh));
                let (fine_lo, fine_hi) = (wy[oy0].0, last(oy1 - 1));
                // The fine rows this band counts: those no earlier coarse row covers.
                let own_lo = if oy0 == 0 { 0 } else { last(oy0 - 1) + 1 };
                let mut tallies = Vec::with_capacity(fine_hi + 1 - own_lo);
                let mut curl = CurlSums::default();
                let mut have_above = false;
                let mut max_abs_slope = 0.0f32;
                // A band that failed midway (a lost row) leaves its rows behind.
                s.band.clear();
                // The band's level-1 rows: in level 1, or in the scratch where it is handed
                // over (the first fine row of each coarse row assigns, so no clearing).
                let mut coarse = std::mem::take(&mut s.coarse);
                let out: &mut [[T; 8]] = match out1 {
                    Some(out) => out,
                    None => {
                        coarse.resize((oy1 - oy0) * dw, [T::default(); 8]);
                        &mut coarse
                    }
                };
                if own_lo > 0 && fine_lo == own_lo {
                    // The curl pair (own_lo - 1, own_lo) needs the row above this band.
                    s.read(sampler, rows(own_lo - 1)?, sw, None, false);
                    std::mem::swap(&mut s.slopes, &mut s.above);
                    have_above = true;
                }
                for y in fine_lo..=fine_hi {
                    let px = rows(y)?;
                    if y >= own_lo {
                        tallies.push(Tally::default());
                        let m = s.read(sampler, px, sw, tallies.last_mut(), keep);
                        max_abs_slope = max_abs_slope.max(m);
                        if have_above {
                            curl.add_rows(&s.above, &s.slopes);
                        }
                    } else {
                        s.read(sampler, px, sw, None, false);
                    }
                    std::mem::swap(&mut s.slopes, &mut s.above);
                    have_above = true;
                    for oy in oy0..oy1 {
                        let (fy, wys) = &wy[oy];
                        if y < *fy || y > last(oy) {
                            continue;
                        }
                        let wyv = wys[y - fy];
                        let acc = &mut out[(oy - oy0) * dw..(oy - oy0 + 1) * dw];
                        add_row(acc, &s.moments, wyv, &wx, half, y == *fy);
                    }
                }
                hand_over(s, own_lo, max_abs_slope);
                let level1 = match (sink, out2) {
                    (
                        Some(sink),
                        Some(Level2Rows {
                            first: r0,
                            texels: out2,
                        }),
                    ) => {
                        sink.level_one(LevelOneRows {
                            level0: (w, h),
                            width: dw as u32,
                            first_row: oy0 as u32,
                            moments: as_row(out),
                        });
                        // Level 2's rows of this band, in `downsample`'s order.
                        for (i, acc) in out2.chunks_exact_mut(dw2).enumerate() {
                            let (fy, wys) = &wy2[r0 + i];
                            for (dy, &wyv) in wys.iter().enumerate() {
                                let at = (fy + dy - oy0) * dw;
                                add_row(acc, &out[at..at + dw], wyv, &wx2, half2, dy == 0);
                            }
                        }
                        Some(summarise(out, dw, s))
                    }
                    _ => None,
                };
                s.coarse = coarse;
                Some(BandOut {
                    tallies,
                    curl,
                    max_abs_slope,
                    level1,
                })
            };
            (b, run())
        })
        .collect();
    let Gathered {
        tallies,
        curl,
        max_abs_slope,
        summary,
    } = gather(outs)?;
    debug_assert_eq!(tallies.len(), sh, "every fine row counted once");
    let handed = level2.map(|level2| {
        let summary = summary.expect("every band summarised level 1");
        debug_assert_eq!(summary.spread_rows.len(), dh, "every level-1 row");
        (summary, level2)
    });
    Some(FirstPass {
        level1,
        handed,
        tallies,
        curl,
        max_abs_slope,
    })
}

/// What the bands found, put together in row order.
struct Gathered {
    /// The counts of every fine row.
    tallies: Vec<Tally>,
    /// The curl sums of level 0.
    curl: CurlSums,
    max_abs_slope: f32,
    /// Where level 1 was handed over, its summary.
    summary: Option<LevelSummary>,
}

/// Put the bands' findings together in row order; `None` when a band lost a row.
fn gather(mut outs: Vec<(usize, Option<BandOut>)>) -> Option<Gathered> {
    outs.sort_unstable_by_key(|(b, _)| *b);
    let mut tallies = Vec::new();
    let mut curl = CurlSums::default();
    let mut max_abs_slope = 0.0f32;
    let (mut curl_rows, mut spread_rows) = (Vec::new(), Vec::new());
    let mut above: Option<Vec<[f32; 2]>> = None;
    for (_, band) in outs {
        let band = band?;
        tallies.extend(band.tallies);
        curl = curl.merge(band.curl);
        max_abs_slope = max_abs_slope.max(band.max_abs_slope);
        if let Some(l1) = band.level1 {
            // The pair of the previous band's last row and this band's first.
            if let Some(above) = above.take() {
                let mut pair = CurlSums::default();
                pair.add_rows(&above, &l1.first);
                curl_rows.push(pair);
            }
            curl_rows.extend(l1.curl_rows);
            spread_rows.extend(l1.spread_rows);
            above = Some(l1.last);
        }
    }
    let summary = above.is_some().then(|| {
        debug_assert_eq!(curl_rows.len() + 1, spread_rows.len(), "every pair of rows");
        LevelSummary {
            curl: curl_of_rows(&curl_rows),
            spread_rows,
        }
    });
    Some(Gathered {
        tallies,
        curl,
        max_abs_slope,
        summary,
    })
}

/// Band `b`'s rows of level 2, where level 1 is handed over: its first row and the texels.
struct Level2Rows<'a, T> {
    first: usize,
    texels: &'a mut [[T; 8]],
}

/// Split level 2 (`dw2` texels a row, `wy2` its weights over level 1) among the pass's
/// `bands`: band `b` gets the rows whose level-1 rows start in it (they all lie in it).
fn split_level_two<'a, T>(
    mut rest: &'a mut [[T; 8]],
    wy2: &[(usize, Vec<T>)],
    dw2: usize,
    bands: usize,
) -> Vec<Option<Level2Rows<'a, T>>> {
    let mut r0 = 0;
    let out = (0..bands)
        .map(|b| {
            let n = wy2[r0..].iter().take_while(|(f, _)| f / BAND == b).count();
            let (mine, after) = std::mem::take(&mut rest).split_at_mut(n * dw2);
            let rows = Level2Rows {
                first: r0,
                texels: mine,
            };
            (rest, r0) = (after, r0 + n);
            Some(rows)
        })
        .collect();
    debug_assert_eq!(r0, wy2.len(), "every level-2 row in a band");
    out
}

/// The band's share of the summary of level 1, from its rows `out` (`dw` texels each).
fn summarise<T: Real>(out: &[[T; 8]], dw: usize, s: &mut Scratch<T>) -> BandSummary {
    let slopes = |row: &[[T; 8]], v: &mut Vec<[f32; 2]>| {
        v.clear();
        v.extend(row.iter().map(slope_of));
    };
    let mut curl_rows = Vec::with_capacity(out.len() / dw);
    let mut rows = out.chunks_exact(dw);
    let first = rows.next().expect("a band has a row");
    slopes(first, &mut s.above);
    let first_slopes = s.above.clone();
    for row in rows {
        slopes(row, &mut s.slopes);
        let mut pair = CurlSums::default();
        pair.add_rows(&s.above, &s.slopes);
        curl_rows.push(pair);
        std::mem::swap(&mut s.slopes, &mut s.above);
    }
    BandSummary {
        curl_rows,
        spread_rows: out.chunks_exact(dw).map(spread_sum).collect(),
        first: first_slopes,
        last: s.above.clone(),
    }
}

/// `acc += wyv * (the x-filtered fine row)`, term by term in the order of the general filter:
/// `acc = acc + (wyv * wx) * t` for each fine texel `t` left to right, starting from zero when
/// `first` (the coarse row's first fine row). `half` is the x weight when the width is even
/// (every coarse texel is two fine texels), the fast case.
///
/// The first row assigns rather than adds to what is there: the level's fresh memory is then
/// first touched by a write. (Reading it first maps the kernel's shared zero page, and the
/// write that follows copies it and flushes the other core's TLB: 20% of a 4096^2 bake.)
pub(super) fn add_row<T: Real>(
    acc: &mut [[T; 8]],
    fine: &[[T; 8]],
    wyv: T,
    wx: &[(usize, Vec<T>)],
    half: Option<T>,
    first: bool,
) {
    crate::simd::dispatch!(
        avx2 => add_row_avx2(acc, fine, wyv, wx, half, first),
        add_row_body(acc, fine, wyv, wx, half, first),
    )
}

/// [`add_row_body`] for AVX2: a texel's 8 f32 moments are one register (same operations,
/// same bits).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn add_row_avx2<T: Real>(
    acc: &mut [[T; 8]],
    fine: &[[T; 8]],
    wyv: T,
    wx: &[(usize, Vec<T>)],
    half: Option<T>,
    first: bool,
) {
    add_row_body(acc, fine, wyv, wx, half, first)
}

#[inline(always)]
fn add_row_body<T: Real>(
    acc: &mut [[T; 8]],
    fine: &[[T; 8]],
    wyv: T,
    wx: &[(usize, Vec<T>)],
    half: Option<T>,
    first: bool,
) {
    let add = |a: &mut [T; 8], start: [T; 8], w: T, t: &[T; 8]| {
        *a = std::array::from_fn(|c| start[c] + w * t[c]);
    };
    let zero = [T::default(); 8];
    match half {
        Some(h) => {
            let w = wyv * h;
            for (a, pair) in acc.iter_mut().zip(fine.chunks_exact(2)) {
                let start = if first { zero } else { *a };
                add(a, start, w, &pair[0]);
                let start = *a;
                add(a, start, w, &pair[1]);
            }
        }
        None => {
            for (a, (fx, wxs)) in acc.iter_mut().zip(wx) {
                for (dx, &wxv) in wxs.iter().enumerate() {
                    let start = if first && dx == 0 { zero } else { *a };
                    add(a, start, wyv * wxv, &fine[fx + dx]);
                }
            }
        }
    }
}
