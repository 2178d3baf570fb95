//! The first filter step fused with decoding: one pass over the image's rows yields MIP level 1,
//! the decode's counts and the curl test's sums for level 0, and hands the decoded rows to a
//! [`LevelZeroSink`] (a bake packs and writes them there), so level 0 (the largest level by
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

use super::{level_size, weights};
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
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (checked just above).
            return unsafe { self.add_rows_avx2(row, below) };
        }
        self.add_rows_body(row, below)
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

/// Receives level 0 while the pass over it decodes: every row exactly once, in bands of whole
/// rows, in no particular order, from any of the pass's threads. A bake packs level 0 here, so
/// that level 0 is decoded once and its packing overlaps the image decoder. A sink that fails
/// keeps its error for its owner to collect: the pass does not stop.
pub trait LevelZeroSink: Sync {
    fn rows(&self, rows: LevelZeroRows<'_>);
}

/// What the pass over level 0 found.
pub(crate) struct FirstPass<T> {
    /// Level 1, row-major; `None` for a 1x1 map (a chain of one level).
    level1: Option<Vec<[T; 8]>>,
    /// Decode counts per fine row, in row order.
    tallies: Vec<Tally>,
    /// The curl test's sums over level 0.
    curl: CurlSums,
    /// Largest `|B.x|` or `|B.y|` at level 0 (in f32).
    max_abs_slope: f32,
}

impl<T> FirstPass<T> {
    /// Level 1 (wrapped by `level`), the tallies, the curl sums and the largest slope.
    pub fn into_parts<L>(
        self,
        level: impl FnOnce(Vec<[T; 8]>) -> L,
    ) -> (Option<L>, Vec<Tally>, CurlSums, f32) {
        (
            self.level1.map(level),
            self.tallies,
            self.curl,
            self.max_abs_slope,
        )
    }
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
}

/// `moments[i] = moments_of(normals[i])` and `slopes[i]` its `B` in f32 (exact for an f32
/// chain; for f64, the correctly rounded f32 quotient, i.e. `n.x / n.z` in f32).
fn derive<T: Real>(normals: &[Vec3], moments: &mut Vec<[T; 8]>, slopes: &mut Vec<[f32; 2]>) {
    moments.clear();
    moments.extend(normals.iter().map(|&n| moments_of::<T>(n)));
    slopes.clear();
    slopes.extend(
        moments
            .iter()
            .map(|m| [m[4].to_f64() as f32, m[5].to_f64() as f32]),
    );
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

/// Filter level 1 from the `w` x `h` image whose fine row `y` has the samples `rows(y)`
/// (which may wait for a decoder to reach it), decoding with `sampler` and handing the decoded
/// rows to `sink`. `None` when `rows` reports a row that will never come (its decoder failed).
pub(crate) fn first_pass<'r, T: Real, S: Sample + 'r>(
    sampler: &Sampler,
    w: u32,
    h: u32,
    rows: &(dyn Fn(usize) -> Option<&'r [S]> + Sync),
    sink: Option<&dyn LevelZeroSink>,
) -> Option<FirstPass<T>> {
    let (sw, sh) = (w as usize, h as usize);
    let keep = sink.is_some();
    // Hand the band's own rows to the sink.
    let hand_over = |s: &mut Scratch<T>, first_row: usize, max_abs_slope: f32| {
        if let Some(sink) = sink.filter(|_| !s.band.is_empty()) {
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

    let mut level1 = vec![[T::default(); 8]; dw * dh];
    // Bands are handed out in row order, each to the next free thread (`par_bridge`): the rows
    // arrive in that order from a streaming decoder. Splitting the range in halves instead
    // would park one thread on the second half's rows until the decoder got there.
    type Band = Option<(Vec<Tally>, CurlSums, f32)>;
    let mut bands: Vec<(usize, Band)> = level1
        .chunks_mut(dw * BAND)
        .enumerate()
        .par_bridge()
        .map_init(Scratch::<T>::default, |s, (b, out)| {
            let mut run = || -> Band {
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
                Some((tallies, curl, max_abs_slope))
            };
            (b, run())
        })
        .collect();
    bands.sort_unstable_by_key(|(b, _)| *b);
    let mut tallies = Vec::with_capacity(sh);
    let mut curl = CurlSums::default();
    let mut max_abs_slope = 0.0f32;
    for (_, band) in bands {
        let (t, c, m) = band?;
        tallies.extend(t);
        curl = curl.merge(c);
        max_abs_slope = max_abs_slope.max(m);
    }
    debug_assert_eq!(tallies.len(), sh, "every fine row counted once");
    Some(FirstPass {
        level1: Some(level1),
        tallies,
        curl,
        max_abs_slope,
    })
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
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked just above).
        return unsafe { add_row_avx2(acc, fine, wyv, wx, half, first) };
    }
    add_row_body(acc, fine, wyv, wx, half, first)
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
