//! The sums the input checks read of a level: the curl test's ([`CurlSums`]) and the softness
//! test's spread. The checks sum a stored level's rows here; the pass over level 0
//! (`crate::pass`) sums the levels it does not keep in the same order, with the same
//! functions, and hands the result over as [`PassSums`], so both give the same bits.

use crate::moments::Real;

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

/// Rows of level 1 summed in bands of this many, the bands then summed in order: the order
/// the curl test sums a stored level in (`validate::curl_sums`), so that a level handed to a
/// sink gives the same bits.
pub(crate) const CURL_BAND: usize = 32;

/// The curl sums of a level from its rows' sums (`rows[y]`: the pairs of rows `y` and
/// `y + 1`), added up in [`CURL_BAND`] bands as the curl test adds a stored level.
pub(crate) fn curl_of_rows(rows: &[CurlSums]) -> CurlSums {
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
pub(crate) struct LevelSums {
    /// The curl test's sums over the level, in the order a stored level gives them.
    pub curl: CurlSums,
    /// [`spread_sum`] of each row, in row order.
    pub spread_rows: Vec<f64>,
}

/// A texel's mean slope `B` in f32, as the curl test reads it.
pub(crate) fn slope_of<T: Real>(m: &[T; 8]) -> [f32; 2] {
    [m[4].to_f64() as f32, m[5].to_f64() as f32]
}

/// What the pass over level 0 summed for the checks: the curl test over level 0, and where
/// level 1 went to the pass's sink and is not kept, the curl test and the spread of level 1.
/// [`PassSums::default`] holds nothing: the checks read every level's rows.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PassSums {
    pub(crate) level0_curl: Option<CurlSums>,
    pub(crate) level1: Option<LevelSums>,
}

impl PassSums {
    /// The curl test's sums over level `k`, where the pass gathered them.
    pub fn curl(&self, k: usize) -> Option<CurlSums> {
        match k {
            0 => self.level0_curl,
            1 => self.level1.as_ref().map(|s| s.curl),
            _ => None,
        }
    }

    /// Per row of level `k`, the sum of `1 - |N|^2` (the spread of the normals under each
    /// texel), where the pass gathered it (a level not kept).
    pub fn spread_rows(&self, k: usize) -> Option<&[f64]> {
        (k == 1)
            .then_some(self.level1.as_ref())
            .flatten()
            .map(|s| &s.spread_rows[..])
    }
}
