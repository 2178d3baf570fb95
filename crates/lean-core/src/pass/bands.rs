//! The bands of the pass over level 0. Coarse rows go in bands, one band per task, handed out
//! in row order. A band reads its fine rows once, in order, and adds each into the coarse rows
//! it covers, so every coarse texel sums its fine texels in the order
//! [`crate::mip::LeanChain::from_normals`] does (rows, then columns): the two give the same
//! bits. Every fine row is counted by the band that owns it (the first one to cover it), so the
//! counts, summed in row order, are those of [`crate::normal::decode_normals`].

use glam::Vec3;
use rayon::prelude::*;

use super::sink::{LevelOneRows, LevelZeroRows, PassSink};
use crate::mip::{LevelRow, filter::add_row, filter::weights, level_count, level_size};
use crate::moments::{Real, moments_of};
use crate::normal::{Sample, Sampler, Tally};
use crate::validate::sums::{CurlSums, LevelSums, PassSums, curl_of_rows, slope_of, spread_sum};

/// Coarse rows per task.
const BAND: usize = 8;

/// What the bands found.
pub(super) struct Filtered<T> {
    /// The first coarse level the chain keeps, row-major: level 1, or level 2 where level 1
    /// went to the sink (`(2, level 2)`); `None` for a 1x1 map (a chain of one level).
    pub first: Option<(usize, Vec<[T; 8]>)>,
    /// Decode counts per fine row, in row order.
    pub tallies: Vec<Tally>,
    /// What the checks read of levels 0 and 1.
    pub sums: PassSums,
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

/// The band's share of a [`LevelSums`]: the curl sums of its own pairs of rows, its rows'
/// spreads, and its first and last rows' slopes for the pairs that straddle bands.
struct BandSummary {
    curl_rows: Vec<CurlSums>,
    spread_rows: Vec<f64>,
    first: Vec<[f32; 2]>,
    last: Vec<[f32; 2]>,
}

/// Whether the pass over level 0 of a `w` x `h` map hands level 1 to a sink that takes it
/// ([`PassSink::takes_level_one`]): where there is a level 2 and each level-2 row's level-1
/// rows lie in one band. Elsewhere the chain keeps level 1 (memory estimates ask this too).
pub fn hands_level_one(w: u32, h: u32) -> bool {
    let (h1, h2) = (level_size(h, 1), level_size(h, 2));
    level_count(w, h) > 2
        && crate::mip::axis_weights(h1, h2)
            .iter()
            .all(|(f, ws)| f / BAND == (f + ws.len() - 1) / BAND)
}

/// One filter step of the pass: `src` rows of `sw` texels to `dw` x `dh`.
struct Step<T> {
    dw: usize,
    dh: usize,
    wx: Vec<(usize, Vec<T>)>,
    wy: Vec<(usize, Vec<T>)>,
    /// The x weight where the width halves exactly (every coarse texel is two fine texels),
    /// the fast case of [`add_row`].
    half: Option<T>,
}

impl<T: Real> Step<T> {
    fn new(sw: u32, sh: u32, dw: u32, dh: u32) -> Self {
        Self {
            dw: dw as usize,
            dh: dh as usize,
            wx: weights(sw, dw),
            wy: weights(sh, dh),
            half: (sw == 2 * dw).then(|| T::from_f64(0.5)),
        }
    }

    /// The last fine row under coarse row `oy`.
    fn last(&self, oy: usize) -> usize {
        self.wy[oy].0 + self.wy[oy].1.len() - 1
    }
}

/// What every band of one pass shares.
struct Bands<'p, 'r, T, S> {
    sampler: &'p Sampler,
    width: u32,
    height: u32,
    rows: &'p (dyn Fn(usize) -> Option<&'r [S]> + Sync),
    sink: Option<&'p dyn PassSink>,
    /// Whether the sink takes level 0.
    keep: bool,
    as_row: for<'a> fn(&'a [[T; 8]]) -> LevelRow<'a>,
    /// Level 0 to level 1.
    one: Step<T>,
    /// Level 1 to level 2, filtered in the pass where level 1 goes to the sink.
    two: Step<T>,
}

/// Filter level 1 from the `w` x `h` image whose fine row `y` has the samples `rows(y)`
/// (which may wait for a decoder to reach it), decoding with `sampler` and handing the decoded
/// rows to `sink`; where the sink takes level 1, hand it level 1 too and filter level 2 in
/// the pass instead of storing level 1 (`as_row` wraps level-1 rows for it). `None` when
/// `rows` reports a row that will never come (its decoder failed).
pub(super) fn run<'r, T: Real, S: Sample + 'r>(
    sampler: &Sampler,
    w: u32,
    h: u32,
    rows: &(dyn Fn(usize) -> Option<&'r [S]> + Sync),
    sink: Option<&dyn PassSink>,
    as_row: for<'a> fn(&'a [[T; 8]]) -> LevelRow<'a>,
) -> Option<Filtered<T>> {
    let (l1, l2) = (
        (level_size(w, 1), level_size(h, 1)),
        (level_size(w, 2), level_size(h, 2)),
    );
    let pass = Bands {
        sampler,
        width: w,
        height: h,
        rows,
        sink,
        keep: sink.is_some_and(|s| s.takes_level_zero()),
        as_row,
        one: Step::new(w, h, l1.0, l1.1),
        two: Step::new(l1.0, l1.1, l2.0, l2.1),
    };
    if w == 1 && h == 1 {
        return pass.single_texel();
    }
    let (dw, dh) = (pass.one.dw, pass.one.dh);
    let bands = dh.div_ceil(BAND);
    let hand_level_one = hands_level_one(w, h) && sink.is_some_and(|s| s.takes_level_one());

    let mut level1 = (!hand_level_one).then(|| vec![[T::default(); 8]; dw * dh]);
    let mut level2 = hand_level_one.then(|| vec![[T::default(); 8]; pass.two.dw * pass.two.dh]);
    // Each band's slice of the levels it writes.
    let l1_bands: Vec<Option<&mut [[T; 8]]>> = match &mut level1 {
        Some(v) => v.chunks_mut(dw * BAND).map(Some).collect(),
        None => (0..bands).map(|_| None).collect(),
    };
    let l2_bands = match level2.as_deref_mut() {
        Some(level2) => split_level_two(level2, &pass.two.wy, pass.two.dw, bands),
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
            (b, pass.band(b, s, out1, out2))
        })
        .collect();
    let Gathered {
        tallies,
        curl,
        max_abs_slope,
        summary,
    } = gather(outs)?;
    debug_assert_eq!(tallies.len(), h as usize, "every fine row counted once");
    debug_assert_eq!(
        summary.is_some(),
        level2.is_some(),
        "level 1 summed where handed"
    );
    debug_assert!(summary.as_ref().is_none_or(|s| s.spread_rows.len() == dh));
    let first = match (level1, level2) {
        (Some(level1), _) => Some((1, level1)),
        (None, Some(level2)) => Some((2, level2)),
        (None, None) => unreachable!("a map larger than 1x1 has level 1"),
    };
    Some(Filtered {
        first,
        tallies,
        sums: PassSums {
            level0_curl: Some(curl),
            level1: summary,
        },
        max_abs_slope,
    })
}

impl<'r, T: Real, S: Sample + 'r> Bands<'_, 'r, T, S> {
    /// A 1x1 map: a chain of one level.
    fn single_texel(&self) -> Option<Filtered<T>> {
        let mut s = Scratch::<T>::default();
        let mut t = Tally::default();
        let max_abs_slope = s.read(self.sampler, (self.rows)(0)?, 1, Some(&mut t), self.keep);
        self.hand_over(&mut s, 0, max_abs_slope);
        Some(Filtered {
            first: None,
            tallies: vec![t],
            sums: PassSums {
                level0_curl: Some(CurlSums::default()),
                level1: None,
            },
            max_abs_slope,
        })
    }

    /// Hand the band's own decoded rows (`s.band`, from `first_row`) to the sink.
    fn hand_over(&self, s: &mut Scratch<T>, first_row: usize, max_abs_slope: f32) {
        if let Some(sink) = self.sink.filter(|_| self.keep && !s.band.is_empty()) {
            sink.rows(LevelZeroRows {
                width: self.width,
                first_row: first_row as u32,
                normals: &s.band,
                max_abs_slope,
            });
            s.band.clear();
        }
    }

    /// Band `b`: coarse rows `b * BAND..` of level 1, into `out1` (where level 1 is kept) or
    /// handed to the sink with level 2's rows of the band filtered into `out2`. `None` when a
    /// row never came.
    fn band(
        &self,
        b: usize,
        s: &mut Scratch<T>,
        out1: Option<&mut [[T; 8]]>,
        out2: Option<Level2Rows<'_, T>>,
    ) -> Option<BandOut> {
        let one = &self.one;
        let (sw, dw) = (self.width as usize, one.dw);
        let (oy0, oy1) = (b * BAND, (b * BAND + BAND).min(one.dh));
        let (fine_lo, fine_hi) = (one.wy[oy0].0, one.last(oy1 - 1));
        // The fine rows this band counts: those no earlier coarse row covers.
        let own_lo = if oy0 == 0 { 0 } else { one.last(oy0 - 1) + 1 };
        let mut tallies = Vec::with_capacity(fine_hi + 1 - own_lo);
        let mut curl = CurlSums::default();
        let mut have_above = false;
        let mut max_abs_slope = 0.0f32;
        // A band that failed midway (a lost row) leaves its rows behind.
        s.band.clear();
        // The band's level-1 rows: in level 1, or in the scratch where it is handed over (the
        // first fine row of each coarse row assigns, so no clearing).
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
            s.read(self.sampler, (self.rows)(own_lo - 1)?, sw, None, false);
            std::mem::swap(&mut s.slopes, &mut s.above);
            have_above = true;
        }
        for y in fine_lo..=fine_hi {
            let px = (self.rows)(y)?;
            if y >= own_lo {
                tallies.push(Tally::default());
                let m = s.read(self.sampler, px, sw, tallies.last_mut(), self.keep);
                max_abs_slope = max_abs_slope.max(m);
                if have_above {
                    curl.add_rows(&s.above, &s.slopes);
                }
            } else {
                s.read(self.sampler, px, sw, None, false);
            }
            std::mem::swap(&mut s.slopes, &mut s.above);
            have_above = true;
            for oy in oy0..oy1 {
                let (fy, wys) = &one.wy[oy];
                if y < *fy || y > one.last(oy) {
                    continue;
                }
                let acc = &mut out[(oy - oy0) * dw..(oy - oy0 + 1) * dw];
                add_row(acc, &s.moments, wys[y - fy], &one.wx, one.half, y == *fy);
            }
        }
        self.hand_over(s, own_lo, max_abs_slope);
        let level1 = match (self.sink, out2) {
            (Some(sink), Some(out2)) => Some(self.hand_level_one(sink, oy0, out, out2, s)),
            _ => None,
        };
        s.coarse = coarse;
        Some(BandOut {
            tallies,
            curl,
            max_abs_slope,
            level1,
        })
    }

    /// Hand the band's level-1 rows `out` (from row `oy0`) to the sink, filter the band's
    /// level-2 rows from them (in `downsample`'s order) and sum what the checks read of them.
    fn hand_level_one(
        &self,
        sink: &dyn PassSink,
        oy0: usize,
        out: &[[T; 8]],
        out2: Level2Rows<'_, T>,
        s: &mut Scratch<T>,
    ) -> BandSummary {
        let (dw, two) = (self.one.dw, &self.two);
        sink.level_one(LevelOneRows {
            level0: (self.width, self.height),
            width: dw as u32,
            first_row: oy0 as u32,
            moments: (self.as_row)(out),
        });
        for (i, acc) in out2.texels.chunks_exact_mut(two.dw).enumerate() {
            let (fy, wys) = &two.wy[out2.first + i];
            for (dy, &wyv) in wys.iter().enumerate() {
                let at = (fy + dy - oy0) * dw;
                add_row(acc, &out[at..at + dw], wyv, &two.wx, two.half, dy == 0);
            }
        }
        summarise(out, dw, s)
    }
}

/// What the bands found, put together in row order.
struct Gathered {
    /// The counts of every fine row.
    tallies: Vec<Tally>,
    /// The curl sums of level 0.
    curl: CurlSums,
    max_abs_slope: f32,
    /// Where level 1 was handed over, its summary.
    summary: Option<LevelSums>,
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
        LevelSums {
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
