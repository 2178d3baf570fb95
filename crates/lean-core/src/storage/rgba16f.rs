//! The RGBA16F row encoder: the default format and the bake's hot loop.
//!
//! A block of texels is held channel-major (one slice per channel) so that every step is a
//! plain loop over slices: the half conversions run on whole channels (F16C where the CPU has
//! it), and the PSD repair is branch-free arithmetic on codes. Only texels whose determinant
//! stays negative after that go through the per-texel nudge loop ([`fix_texel`]).

use half::f16;
use half::slice::HalfFloatSliceExt;

use super::{
    BX, BY, Codec, HalfCodes, MXX, MXY, MYY, PackStats, cov_error, covariance, fix_texel, is_psd,
};
use crate::mip::LevelRow;

/// Texels per block: the scratch (about 100 bytes a texel) stays in the L2 cache.
const BLOCK: usize = 512;

/// Largest finite half: the nudge loop never steps into Inf either.
const HALF_MAX: u16 = 0x7bff;

/// Reused buffers of one thread's blocks. `t`, `h` and `d` are channel-major: channel `c` of
/// texel `i` is at `c * m + i` for a block of `m` texels.
#[derive(Default)]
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
        let n = row.len();
        for start in (0..n).step_by(BLOCK) {
            let m = BLOCK.min(n - start);
            let range = start..start + m;
            self.fill(row, range.clone(), s);
            let level_zero = matches!(row, LevelRow::Normals(_));
            let bytes = range.start * 8..range.end * 8;
            encode_block(
                m,
                level_zero,
                self.bv,
                &mut out1[bytes.clone()],
                &mut out2[bytes],
                s,
                st,
            );
        }
    }

    /// The values of texels `range` of `row`, channel-major into `s.t`, and (above level 0)
    /// their float covariance into `s.truth`.
    fn fill(&self, row: LevelRow<'_>, range: std::ops::Range<usize>, s: &mut HalfScratch) {
        let m = range.len();
        s.t.resize(8 * m, 0.0);
        s.truth.clear();
        let HalfScratch { t, truth, .. } = s;
        self.texels(row, range, |i, v, cov| {
            for (c, x) in v.into_iter().enumerate() {
                t[c * m + i] = x as f32;
            }
            truth.extend(cov);
        });
    }
}

/// Quantise a filled block of `m` texels into the two textures' bytes.
fn encode_block(
    m: usize,
    level_zero: bool,
    bv: f64,
    out1: &mut [u8],
    out2: &mut [u8],
    s: &mut HalfScratch,
    st: &mut PackStats,
) {
    let HalfScratch {
        t,
        h,
        d,
        nearest,
        sq,
        sq_h,
        sq_back,
        truth,
    } = s;
    h.resize(8 * m, f16::ZERO);
    d.resize(8 * m, 0.0);
    h.convert_from_f32_slice(t);
    h.convert_to_f32_slice(d);
    let ch = |c: usize| c * m..(c + 1) * m;
    nearest.clear();
    for c in [MXY, MXX, MYY] {
        nearest.extend_from_slice(&h[ch(c)]);
    }

    // The PSD repair's diagonal: M.xx = max(nearest(M.xx), roundup(B.x^2)) with B.x as decoded,
    // exactly where the nudge loop stops (likewise M.yy). At level 0 the float covariance is
    // exactly diagonal, so M.xy = nearest(B.x B.y), the code closest to a zero stored
    // covariance. Products of two halves have 22 significant bits: exact in f32.
    sq.resize(3 * m, 0.0);
    {
        let (bx, by) = (&d[ch(BX)], &d[ch(BY)]);
        let (sxx, rest) = sq.split_at_mut(m);
        let (syy, sxy) = rest.split_at_mut(m);
        for i in 0..m {
            sxx[i] = bx[i] * bx[i];
            syy[i] = by[i] * by[i];
            sxy[i] = bx[i] * by[i];
        }
    }
    sq_h.resize(3 * m, f16::ZERO);
    sq_back.resize(3 * m, 0.0);
    sq_h.convert_from_f32_slice(sq);
    sq_h.convert_to_f32_slice(sq_back);
    for (j, c) in [MXX, MYY].into_iter().enumerate() {
        let (q, back, exact) = (&sq_h[ch(j)], &sq_back[ch(j)], &sq[ch(j)]);
        for (i, cur) in h[ch(c)].iter_mut().enumerate() {
            let up = (q[i].to_bits() + (back[i] < exact[i]) as u16).min(HALF_MAX);
            // M >= 0, so a set sign bit can only be -0.
            let bits = cur.to_bits();
            let bits = bits * (bits & 0x8000 == 0) as u16;
            *cur = f16::from_bits(up.max(bits));
        }
    }
    if level_zero {
        h[ch(MXY)].copy_from_slice(&sq_h[ch(2)]);
    }
    decode_m(h, d, m);

    // The determinant, as the nudge loop repairs it once M.xy cannot get closer to B.x B.y:
    // raise the smaller variance by one code. At level 0 two branch-free rounds leave few
    // texels for the loop (above level 0 the loop first moves M.xy, so it keeps them all).
    if level_zero {
        for _ in 0..2 {
            let mut any = false;
            for i in 0..m {
                let [vx, vy, cxy] = cov_at(d, m, i);
                let fail = vx * vy < cxy * cxy;
                any |= fail;
                let c = if vx <= vy { MXX } else { MYY };
                let k = c * m + i;
                h[k] = f16::from_bits((h[k].to_bits() + fail as u16).min(HALF_MAX));
            }
            if !any {
                break;
            }
            decode_m(h, d, m);
        }
    }

    let level0_truth = [bv, bv, 0.0];
    let mut max_err = 0.0f64;
    for i in 0..m {
        let truth = truth.get(i).copied().unwrap_or(level0_truth);
        let cov = cov_at(d, m, i);
        let err = if is_psd(&cov) {
            cov_error(&cov, &truth)
        } else {
            let lin: [f64; 8] = std::array::from_fn(|c| d[c * m + i] as f64);
            let mut q: [u32; 8] = std::array::from_fn(|c| h[c * m + i].to_bits() as u32);
            let e = fix_texel(&HalfCodes, &lin, &mut q, &truth);
            for (c, &code) in q.iter().enumerate() {
                h[c * m + i] = f16::from_bits(code as u16);
            }
            e
        };
        max_err = max_err.max(err);
    }
    st.max_cov_error = st.max_cov_error.max(max_err);
    st.psd_fixes += (0..m)
        .filter(|&i| {
            [MXY, MXX, MYY]
                .iter()
                .enumerate()
                .any(|(j, &c)| h[c * m + i].to_bits() != nearest[j * m + i].to_bits())
        })
        .count() as u64;

    // Interleave: lean1 = channels 0..4, lean2 = channels 4..8, little-endian halves.
    for (i, (o1, o2)) in out1
        .chunks_exact_mut(8)
        .zip(out2.chunks_exact_mut(8))
        .enumerate()
    {
        for c in 0..4 {
            o1[2 * c..2 * c + 2].copy_from_slice(&h[c * m + i].to_bits().to_le_bytes());
            o2[2 * c..2 * c + 2].copy_from_slice(&h[(c + 4) * m + i].to_bits().to_le_bytes());
        }
    }
}

/// Re-decode the M channels after their codes changed.
fn decode_m(h: &[f16], d: &mut [f32], m: usize) {
    h[MXY * m..(MXY + 1) * m].convert_to_f32_slice(&mut d[MXY * m..(MXY + 1) * m]);
    h[MXX * m..(MYY + 1) * m].convert_to_f32_slice(&mut d[MXX * m..(MYY + 1) * m]);
}

/// The decoded covariance of texel `i` (in f64: products of halves are exact there).
#[inline]
fn cov_at(d: &[f32], m: usize, i: usize) -> [f64; 3] {
    covariance(&std::array::from_fn(|c| d[c * m + i] as f64), 0.0)
}
