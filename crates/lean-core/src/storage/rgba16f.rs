//! The RGBA16F row encoder: the default format and the bake's hot loop.
//!
//! A block of texels is held channel-major (one slice per channel) so that every step is a
//! plain loop over slices: the half conversions run on whole channels (F16C where the CPU has
//! it), and the PSD repair is branch-free arithmetic on codes. Texels whose determinant
//! stays negative after that go to the nearest-PSD repair: above level 0 four at a time
//! through its first bound's lanes (`psd::first_bound`, AVX2 and F16C), and what those do not
//! settle, with level 0's few, one at a time ([`fix_texel`]).

use half::f16;
use half::slice::HalfFloatSliceExt;

use super::level0_memo::level0_cached;
use super::psd::{FirstBound, HalfCodes, fix_texel, search};
use super::{BX, BY, Codec, MXX, MXY, MYY, PackStats, covariance};
use crate::mip::LevelRow;
use crate::moments::moments_of;

/// Texels per block: the scratch (about 100 bytes a texel) stays in the L2 cache.
const BLOCK: usize = 512;

/// Largest finite half: the nudge loop never steps into Inf either.
const HALF_MAX: u16 = 0x7bff;

/// Reused buffers of one thread's blocks. `t`, `h` and `d` are channel-major: channel `c` of
/// texel `i` is at `c * m + i` for a block of `m` texels.
#[derive(Default, Clone)]
pub(super) struct HalfScratch {
    /// Values to store, per channel.
    t: Vec<f32>,
    /// Their codes (the repair edits the M channels).
    h: Vec<f16>,
    /// What `h` decodes to.
    d: Vec<f32>,
    /// The M codes of plain rounding (M.xy, M.xx, M.yy), to count what the repair changed.
    nearest: Vec<f16>,
    /// Decoded `B.x^2`, `B.y^2`, `B.x B.y`, their nearest halves, and those decoded.
    sq: Vec<f32>,
    sq_h: Vec<f16>,
    sq_back: Vec<f32>,
    /// The float chain's covariance per texel (levels above 0).
    truth: Vec<[f64; 3]>,
    /// Each texel's covariance error (NaN: to repair).
    err: Vec<f64>,
    /// The texels to repair.
    pending: Vec<usize>,
}

impl Codec {
    /// Quantise one row to RGBA16F (see the module documentation).
    pub(super) fn encode_half_row(
        &self,
        row: LevelRow<'_>,
        out1: &mut [u8],
        out2: &mut [u8],
        s: &mut HalfScratch,
        st: &mut PackStats,
    ) {
        crate::simd::dispatch!(
            avx2_f16c => self.encode_half_row_avx2(row, out1, out2, s, st),
            self.encode_half_row_body::<Portable>(row, out1, out2, s, st),
        )
    }

    /// [`Codec::encode_half_row_body`] compiled for AVX2 with F16C conversions inlined: the
    /// same operations (no FMA contraction; F16C rounds to nearest even as `half` does), so
    /// the same bits, on 256-bit registers. The fill (level 0's moments, the covariance of
    /// the levels above) is compiled in too.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,f16c")]
    fn encode_half_row_avx2(
        &self,
        row: LevelRow<'_>,
        out1: &mut [u8],
        out2: &mut [u8],
        s: &mut HalfScratch,
        st: &mut PackStats,
    ) {
        self.encode_half_row_body::<f16c::F16c>(row, out1, out2, s, st)
    }

    #[inline(always)]
    fn encode_half_row_body<C: Convert>(
        &self,
        row: LevelRow<'_>,
        out1: &mut [u8],
        out2: &mut [u8],
        s: &mut HalfScratch,
        st: &mut PackStats,
    ) {
        let n = row.len();
        let level_zero = matches!(row, LevelRow::Normals(_));
        for start in (0..n).step_by(BLOCK) {
            let m = BLOCK.min(n - start);
            let range = start..start + m;
            self.fill(row, range.clone(), s);
            let bytes = range.start * 8..range.end * 8;
            encode_block::<C>(
                m,
                level_zero,
                self,
                &mut out1[bytes.clone()],
                &mut out2[bytes],
                s,
                st,
            );
        }
    }

    /// The values of texels `range` of `row`, channel-major into `s.t`, and (above level 0)
    /// their float covariance into `s.truth`.
    #[inline(always)]
    fn fill(&self, row: LevelRow<'_>, range: std::ops::Range<usize>, s: &mut HalfScratch) {
        let m = range.len();
        s.t.resize(8 * m, 0.0);
        s.truth.clear();
        if let (LevelRow::Normals(ns), false) = (row, self.f64_moments) {
            // Level 0 of an f32 chain: `moments_of::<f32>` plus the base variance in f32, as
            // the generic visitor computes them, written per channel.
            let bv = self.bv as f32;
            let ns = &ns[range];
            let mut t = s.t.chunks_exact_mut(m);
            let mut next = || t.next().expect("8 channels");
            let (nx, ny, nz, mxy) = (next(), next(), next(), next());
            let (bx, by, mxx, myy) = (next(), next(), next(), next());
            for (i, &n) in ns.iter().enumerate() {
                let v = moments_of::<f32>(n);
                (nx[i], ny[i], nz[i], mxy[i]) = (v[0], v[1], v[2], v[MXY]);
                (bx[i], by[i]) = (v[BX], v[BY]);
                (mxx[i], myy[i]) = (v[MXX] + bv, v[MYY] + bv);
            }
            return;
        }
        if let LevelRow::F32(vs) = row {
            // A coarser level of an f32 chain: the generic visitor's values (the base variance
            // added in f64) and covariance, written per channel.
            let (bv, vs) = (self.bv, &vs[range]);
            s.truth
                .extend(vs.iter().map(|v| covariance(&v.map(f64::from), bv)));
            for (c, t) in s.t.chunks_exact_mut(m).enumerate() {
                if c == MXX || c == MYY {
                    for (t, v) in t.iter_mut().zip(vs) {
                        *t = (v[c] as f64 + bv) as f32;
                    }
                } else {
                    for (t, v) in t.iter_mut().zip(vs) {
                        *t = v[c];
                    }
                }
            }
            return;
        }
        let HalfScratch { t, truth, .. } = s;
        self.texels(row, range, |i, v, cov| {
            for (c, x) in v.into_iter().enumerate() {
                t[c * m + i] = x as f32;
            }
            truth.extend(cov);
        });
    }
}

/// Half conversions of whole slices (of equal length), and the PSD repair's first bound
/// on four texels where the CPU has the lanes for it.
trait Convert {
    fn to_half(src: &[f32], dst: &mut [f16]);
    fn to_f32(src: &[f16], dst: &mut [f32]);
    /// Four texels' decoded B.x, B.y and float covariance (xx, yy, xy, four each): what
    /// [`fix_texel`]'s first bound finds of each (here: nothing, `fix_texel` does it all).
    fn first_bound(_bx: [f64; 4], _by: [f64; 4], _truth: [[f64; 4]; 3]) -> [FirstBound; 4] {
        [FirstBound::Unknown; 4]
    }
}

/// The `half` crate's slice conversions (F16C when the CPU has it, chosen per call).
struct Portable;

impl Convert for Portable {
    fn to_half(src: &[f32], dst: &mut [f16]) {
        dst.convert_from_f32_slice(src);
    }
    fn to_f32(src: &[f16], dst: &mut [f32]) {
        src.convert_to_f32_slice(dst);
    }
}

#[cfg(target_arch = "x86_64")]
mod f16c {
    use std::arch::x86_64::{
        __m128i, _MM_FROUND_TO_NEAREST_INT, _mm_loadu_si128, _mm_storeu_si128, _mm256_cvtph_ps,
        _mm256_cvtps_ph, _mm256_loadu_ps, _mm256_storeu_ps,
    };

    use half::f16;

    use crate::storage::psd::{FirstBound, first_bound};

    /// F16C conversions, 8 values per instruction, inlined into their AVX2 caller.
    pub(super) struct F16c;

    impl super::Convert for F16c {
        #[inline(always)]
        fn first_bound(bx: [f64; 4], by: [f64; 4], truth: [[f64; 4]; 3]) -> [FirstBound; 4] {
            // SAFETY: as in `to_half`.
            unsafe { first_bound::settle(bx, by, truth) }
        }

        #[inline(always)]
        fn to_half(src: &[f32], dst: &mut [f16]) {
            assert_eq!(src.len(), dst.len());
            let mut s = src.chunks_exact(8);
            let mut d = dst.chunks_exact_mut(8);
            for (s, d) in (&mut s).zip(&mut d) {
                // SAFETY: only reached from `encode_half_row_avx2`, compiled with F16C and AVX2
                // (which its caller checked); both chunks hold exactly 8 values.
                unsafe {
                    let h =
                        _mm256_cvtps_ph::<_MM_FROUND_TO_NEAREST_INT>(_mm256_loadu_ps(s.as_ptr()));
                    _mm_storeu_si128(d.as_mut_ptr().cast::<__m128i>(), h);
                }
            }
            for (s, d) in s.remainder().iter().zip(d.into_remainder()) {
                *d = f16::from_f32(*s);
            }
        }

        #[inline(always)]
        fn to_f32(src: &[f16], dst: &mut [f32]) {
            assert_eq!(src.len(), dst.len());
            let mut s = src.chunks_exact(8);
            let mut d = dst.chunks_exact_mut(8);
            for (s, d) in (&mut s).zip(&mut d) {
                // SAFETY: as in `to_half`.
                unsafe {
                    let v = _mm256_cvtph_ps(_mm_loadu_si128(s.as_ptr().cast::<__m128i>()));
                    _mm256_storeu_ps(d.as_mut_ptr(), v);
                }
            }
            for (s, d) in s.remainder().iter().zip(d.into_remainder()) {
                *d = s.to_f32();
            }
        }
    }
}

/// Quantise a filled block of `m` texels into the two textures' bytes.
#[inline(always)]
fn encode_block<C: Convert>(
    m: usize,
    level_zero: bool,
    codec: &Codec,
    out1: &mut [u8],
    out2: &mut [u8],
    s: &mut HalfScratch,
    st: &mut PackStats,
) {
    // The base variance, and the codec's name in the caches of level 0's repairs.
    let (bv, owner) = (codec.bv, codec.owner);
    let HalfScratch {
        t,
        h,
        d,
        nearest,
        sq,
        sq_h,
        sq_back,
        truth,
        err,
        pending,
    } = s;
    h.resize(8 * m, f16::ZERO);
    d.resize(8 * m, 0.0);
    C::to_half(t, h);
    C::to_f32(h, d);
    let ch = |c: usize| c * m..(c + 1) * m;
    nearest.clear();
    for c in [MXY, MXX, MYY] {
        nearest.extend_from_slice(&h[ch(c)]);
    }

    // Level 0's fast repair, which is the nearest PSD texel. The float covariance there is
    // exactly diagonal, `(bv, bv, 0)`, so with B as decoded: M.xy = nearest(B.x B.y) (the
    // least |covariance|, which also relaxes the determinant most); each diagonal starts at
    // the code nearest `B.x^2 + bv` raised to at least `roundup(B.x^2)` (no code below
    // either has less error and stays non-negative); while the determinant is negative,
    // the diagonal whose next code has the smaller error moves up. Visiting the codes of
    // both diagonals in order of error, the first PSD texel has the least error (a larger
    // code is never less PSD). Above level 0 the covariance is not zero: those levels keep
    // plain rounding, and the texels it leaves indefinite go to the nearest-PSD search
    // (with `d` as decoded above). Products of two halves have 22 significant bits: exact
    // in f32.
    if level_zero {
        sq.resize(3 * m, 0.0);
        {
            let (bx, by) = (&d[ch(BX)], &d[ch(BY)]);
            let (sxx, rest) = sq.split_at_mut(m);
            let (syy, sxy) = rest.split_at_mut(m);
            for ((((sxx, syy), sxy), &x), &y) in sxx.iter_mut().zip(syy).zip(sxy).zip(bx).zip(by) {
                *sxx = x * x;
                *syy = y * y;
                *sxy = x * y;
            }
        }
        sq_h.resize(3 * m, f16::ZERO);
        sq_back.resize(3 * m, 0.0);
        C::to_half(sq, sq_h);
        C::to_f32(sq_h, sq_back);
        let bv32 = bv as f32;
        for (j, c) in [MXX, MYY].into_iter().enumerate() {
            let (q, back, exact) = (&sq_h[ch(j)], &sq_back[ch(j)], &sq[ch(j)]);
            for (((cur, q), &back), &exact) in h[ch(c)].iter_mut().zip(q).zip(back).zip(exact) {
                let up = (q.to_bits() + (back < exact) as u16).min(HALF_MAX);
                // With no base variance the nearest code to B.x^2 is at most `up`.
                let near = if bv32 > 0.0 {
                    f16::from_f32(exact + bv32).to_bits()
                } else {
                    0
                };
                *cur = f16::from_bits(up.max(near));
            }
        }
        h[ch(MXY)].copy_from_slice(&sq_h[ch(2)]);
        decode_m::<C>(h, d, m);

        // Two branch-free rounds over the block leave few texels for the search. The next
        // codes of both diagonals are decoded in bulk (into the squares' scratch, no longer
        // needed); their errors against `B^2 + bv` pick the one to raise.
        for _ in 0..2 {
            for (j, c) in [MXX, MYY].into_iter().enumerate() {
                for (next, cur) in sq_h[ch(j)].iter_mut().zip(&h[ch(c)]) {
                    *next = f16::from_bits((cur.to_bits() + 1).min(HALF_MAX));
                }
            }
            C::to_f32(&sq_h[..2 * m], &mut sq_back[..2 * m]);
            let mut any = false;
            {
                let dm = Channels::of(d, m);
                let (hxx, hyy) = h[MXX * m..(MYY + 1) * m].split_at_mut(m);
                let (nxx, nyy) = sq_h[..2 * m].split_at(m);
                let (vxx, vyy) = sq_back[..2 * m].split_at(m);
                let (sxx, syy) = sq[..2 * m].split_at(m);
                for i in 0..m {
                    let [vx, vy, cxy] = dm.cov(i);
                    let fail = vx * vy < cxy * cxy;
                    any |= fail;
                    let ex = (vxx[i] - sxx[i] - bv32).abs();
                    let ey = (vyy[i] - syy[i] - bv32).abs();
                    // Bit masks, not branches: about half the texels fail at random.
                    let mx = ((fail & (ex <= ey)) as u16).wrapping_neg();
                    let my = ((fail & (ex > ey)) as u16).wrapping_neg();
                    hxx[i] = f16::from_bits((nxx[i].to_bits() & mx) | (hxx[i].to_bits() & !mx));
                    hyy[i] = f16::from_bits((nyy[i].to_bits() & my) | (hyy[i].to_bits() & !my));
                }
            }
            if !any {
                break;
            }
            decode_m::<C>(h, d, m);
        }
    }

    // Each texel's covariance error, and whether its decoded covariance is PSD (a straight
    // pass over the channels); the rest go through the nudge loop.
    let level0_truth = [bv, bv, 0.0];
    err.resize(m, 0.0);
    let mut all_psd = true;
    {
        let dm = Channels::of(d, m);
        if level_zero {
            for (i, e) in err.iter_mut().enumerate() {
                let (psd, v) = dm.check(i, level0_truth);
                all_psd &= psd;
                *e = v;
            }
        } else {
            for (i, (e, t)) in err.iter_mut().zip(&truth[..m]).enumerate() {
                let (psd, v) = dm.check(i, *t);
                all_psd &= psd;
                *e = v;
            }
        }
    }
    if !all_psd {
        // The texels to repair, listed without a branch (at level 0 about half of them, at
        // random: a filter's branch mispredicted on every other texel).
        pending.resize(m, 0);
        let mut n = 0;
        for (i, e) in err.iter().enumerate() {
            pending[n] = i;
            n += e.is_nan() as usize;
        }
        pending.truncate(n);
        for group in pending.chunks(4) {
            // Above level 0, four texels at a time through the first bound's lanes, where
            // the CPU has them; what they do not settle is searched from where they left it.
            let lanes = if level_zero {
                [FirstBound::Unknown; 4]
            } else {
                let b = |c: usize| {
                    std::array::from_fn(|j| group.get(j).map_or(0.0, |&i| d[c * m + i] as f64))
                };
                let t = std::array::from_fn(|k| {
                    std::array::from_fn(|j| group.get(j).map_or(0.0, |&i| truth[i][k]))
                });
                C::first_bound(b(BX), b(BY), t)
            };
            for (&i, lane) in group.iter().zip(lanes) {
                if let FirstBound::Settled(e, codes) = lane {
                    for (c, code) in [MXX, MYY, MXY].into_iter().zip(codes) {
                        h[c * m + i] = f16::from_bits(code as u16);
                    }
                    err[i] = e;
                    continue;
                }
                let lin: [f64; 8] = std::array::from_fn(|c| d[c * m + i] as f64);
                let mut q: [u32; 8] = std::array::from_fn(|c| h[c * m + i].to_bits() as u32);
                err[i] = match lane {
                    FirstBound::Search(bound) => search(&HalfCodes, &lin, &mut q, &truth[i], bound),
                    _ if level_zero => level0_cached(owner, &HalfCodes, &lin, &mut q, bv)
                        .unwrap_or_else(|| fix_texel(&HalfCodes, &lin, &mut q, &level0_truth)),
                    _ => fix_texel(&HalfCodes, &lin, &mut q, &truth[i]),
                };
                for (c, &code) in q.iter().enumerate() {
                    h[c * m + i] = f16::from_bits(code as u16);
                }
            }
        }
    }
    // In 4 lanes: one chain of dependent `max` per texel would cost more than the rest of
    // this loop (no NaN is left, so the order does not matter).
    let mut lanes = [0.0f64; 4];
    let mut quads = err.chunks_exact(4);
    for q in &mut quads {
        for (l, &e) in lanes.iter_mut().zip(q) {
            *l = l.max(e);
        }
    }
    let max_err = quads
        .remainder()
        .iter()
        .chain(&lanes)
        .fold(0.0f64, |a, &e| a.max(e));
    st.max_cov_error = st.max_cov_error.max(max_err);

    // Texels whose M codes differ from plain rounding.
    {
        let (hxy, hxx, hyy) = (&h[ch(MXY)], &h[ch(MXX)], &h[ch(MYY)]);
        let (nxy, nxx, nyy) = (&nearest[ch(0)], &nearest[ch(1)], &nearest[ch(2)]);
        let mut fixes = 0u32;
        for i in 0..m {
            let moved = (hxy[i].to_bits() != nxy[i].to_bits())
                | (hxx[i].to_bits() != nxx[i].to_bits())
                | (hyy[i].to_bits() != nyy[i].to_bits());
            fixes += moved as u32;
        }
        st.psd_fixes += fixes as u64;
    }

    // Interleave: lean1 = channels 0..4, lean2 = channels 4..8, little-endian halves.
    for (half, out) in [(&h[..4 * m], out1), (&h[4 * m..], out2)] {
        let (c0, rest) = half.split_at(m);
        let (c1, rest) = rest.split_at(m);
        let (c2, c3) = rest.split_at(m);
        for ((((o, a), b), c), e) in out.chunks_exact_mut(8).zip(c0).zip(c1).zip(c2).zip(c3) {
            o[0..2].copy_from_slice(&a.to_bits().to_le_bytes());
            o[2..4].copy_from_slice(&b.to_bits().to_le_bytes());
            o[4..6].copy_from_slice(&c.to_bits().to_le_bytes());
            o[6..8].copy_from_slice(&e.to_bits().to_le_bytes());
        }
    }
}

/// The decoded B and M channels of a block, sliced once (no bounds checks in the loops).
struct Channels<'a> {
    bx: &'a [f32],
    by: &'a [f32],
    mxx: &'a [f32],
    myy: &'a [f32],
    mxy: &'a [f32],
}

impl<'a> Channels<'a> {
    fn of(d: &'a [f32], m: usize) -> Self {
        let c = |k: usize| &d[k * m..(k + 1) * m];
        Self {
            bx: c(BX),
            by: c(BY),
            mxx: c(MXX),
            myy: c(MYY),
            mxy: c(MXY),
        }
    }

    /// Texel `i`'s covariance error against `t` and whether its covariance is PSD (the error
    /// is NaN where it is not: a texel to repair). Branch-free (`&`, selects) so that its loop
    /// vectorises; the comparisons of `is_psd` and the error of `cov_error`.
    #[inline(always)]
    fn check(&self, i: usize, t: [f64; 3]) -> (bool, f64) {
        let c = self.cov(i);
        let psd = (c[0] >= 0.0) & (c[1] >= 0.0) & (c[0] * c[1] >= c[2] * c[2]);
        let e = (c[0] - t[0])
            .abs()
            .max((c[1] - t[1]).abs())
            .max((c[2] - t[2]).abs());
        (psd, if psd { e } else { f64::NAN })
    }

    /// The decoded covariance of texel `i`, as [`covariance`] computes it (in f64: products
    /// of halves are exact there).
    #[inline(always)]
    fn cov(&self, i: usize) -> [f64; 3] {
        let (bx, by) = (self.bx[i] as f64, self.by[i] as f64);
        [
            self.mxx[i] as f64 - bx * bx,
            self.myy[i] as f64 - by * by,
            self.mxy[i] as f64 - bx * by,
        ]
    }
}

/// Re-decode the M channels after their codes changed.
#[inline(always)]
fn decode_m<C: Convert>(h: &[f16], d: &mut [f32], m: usize) {
    C::to_f32(&h[MXY * m..(MXY + 1) * m], &mut d[MXY * m..(MXY + 1) * m]);
    C::to_f32(&h[MXX * m..(MYY + 1) * m], &mut d[MXX * m..(MYY + 1) * m]);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mip::Precision;
    use crate::storage::StorageFormat;
    use glam::Vec3;

    /// A row as the packer reads it: level-0 unit normals up to grazing (slopes to 12), or
    /// (above level 0) moments of random means with a random spread.
    enum Row {
        Normals(Vec<Vec3>),
        Moments(Vec<[f32; 8]>),
    }

    fn row(n: usize, level_zero: bool, seed: u64) -> Row {
        let mut state = seed | 1;
        let mut rnd = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut texel = || {
            let (bx, by) = ((rnd() - 0.5) * 24.0, (rnd() - 0.5) * 24.0);
            let (sx, sy) = (rnd() * 4.0, rnd() * 4.0);
            let c = (rnd() - 0.5) * 2.0 * (sx * sy).sqrt();
            (bx, by, sx, sy, c)
        };
        if level_zero {
            Row::Normals(
                (0..n)
                    .map(|_| {
                        let (bx, by, ..) = texel();
                        Vec3::new(bx as f32, by as f32, 1.0).normalize()
                    })
                    .collect(),
            )
        } else {
            Row::Moments(
                (0..n)
                    .map(|_| {
                        let (bx, by, sx, sy, c) = texel();
                        let n = glam::DVec3::new(-bx, -by, 1.0).normalize();
                        [
                            n.x,
                            n.y,
                            n.z,
                            bx * by + c,
                            bx,
                            by,
                            bx * bx + sx,
                            by * by + sy,
                        ]
                        .map(|v| v as f32)
                    })
                    .collect(),
            )
        }
    }

    /// The AVX2 + F16C build of the row encoder (fill included) gives the portable build's
    /// bytes and counts, for rows of whole and partial blocks (and remainders of the 8-wide
    /// conversions), at level 0 and above, with and without a base variance.
    #[test]
    fn the_f16c_encoder_matches_the_portable_one() {
        #[cfg(target_arch = "x86_64")]
        if crate::simd::for_test("avx2 and f16c", crate::simd::has_avx2_f16c()) {
            let mut fixes = 0;
            for (n, level_zero, seed, bv) in [
                (512, true, 1, 0.0),
                (512, false, 2, 0.0),
                (1100, true, 3, 1.0 / 64.0),
                (1100, false, 4, 1.0 / 64.0),
                (37, true, 5, 0.0),
                (5, false, 6, 0.0),
            ] {
                let codec = Codec::new(StorageFormat::Rgba16F, 1.0, bv, Precision::F32);
                let r = row(n, level_zero, seed);
                let level = match &r {
                    Row::Normals(v) => LevelRow::Normals(v),
                    Row::Moments(v) => LevelRow::F32(v),
                };
                let run = |avx: bool| {
                    let mut s = HalfScratch::default();
                    let (mut o1, mut o2) = (vec![0u8; 8 * n], vec![0u8; 8 * n]);
                    let mut st = PackStats::default();
                    if avx {
                        // SAFETY: the features were checked above.
                        unsafe {
                            codec.encode_half_row_avx2(level, &mut o1, &mut o2, &mut s, &mut st)
                        };
                    } else {
                        codec.encode_half_row_body::<Portable>(
                            level, &mut o1, &mut o2, &mut s, &mut st,
                        );
                    }
                    (o1, o2, st)
                };
                let (a, b) = (run(false), run(true));
                assert_eq!(a, b, "row of {n}, level zero {level_zero}");
                fixes += a.2.psd_fixes;
            }
            assert!(fixes > 100, "the rows exercise the repair ({fixes} texels)");
            return;
        }
        eprintln!(
            "the_f16c_encoder_matches_the_portable_one: no AVX2/F16C here, nothing to compare"
        );
    }
}
