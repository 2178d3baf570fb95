//! The channel encoding of one storage format at one scale: linear moments to normalised
//! channel values to codes and back, row by row, with the PSD repair ([`super::psd`]) on
//! every texel whose rounded covariance is not positive semi-definite.

use std::sync::Arc;

use half::f16;

use super::level0_memo::{Level0Memo, level0_cached, new_owner};
use super::packer::{PackStats, RowScratch};
use super::psd::{Quanta, cov_error, fix_texel, is_psd, level0_nearest};
use super::{StorageFormat, round_code};
use crate::mip::{LevelRow, Precision};
use crate::moments::moments_of;

/// Covariance `(xx, yy, xy)` of a layout-order texel, plus `bv` on the diagonal.
#[inline]
pub(super) fn covariance(v: &[f64; 8], bv: f64) -> [f64; 3] {
    [
        v[MXX] + bv - v[BX] * v[BX],
        v[MYY] + bv - v[BY] * v[BY],
        v[MXY] - v[BX] * v[BY],
    ]
}

/// A unorm code's normalised value as the GPU reads it, `q as f32 / max`, without the
/// division (the repair decodes codes by the tens of millions): the f64 product is within
/// 2^-52 of the quotient, which lies at least 2^-33 from any tie of f32 rounding (`q 2^n` is
/// even, a tie's odd numerator times `max` odd), so it rounds to the same f32. Checked for
/// every code in the tests.
#[inline(always)]
pub(super) fn unorm_value(q: u32, max: f32) -> f32 {
    (q as f64 * (1.0 / max as f64)) as f32
}

/// The unorm code (of largest code `max`) nearest a normalised value `t`, clamped to 0..=1
/// (NaN gives 0): [`unorm_value`]'s inverse.
#[inline(always)]
fn unorm_code(t: f64, max: f32) -> u32 {
    round_code(t.clamp(0.0, 1.0) * max as f64)
}

/// Channel encoding of one format at one scale (plus, when packing, what is added to the
/// moments and the precision level 0's are computed in).
#[derive(Clone)]
pub(super) struct Codec {
    pub(super) format: StorageFormat,
    pub(super) sc: f64,
    /// Base variance baked into M.xx and M.yy.
    pub(super) bv: f64,
    /// Level-0 moments in f64 (a chain filtered in f64) rather than f32.
    pub(super) f64_moments: bool,
    /// In rgba8, every code's linear value in each channel (`linear(c, dequantise(q))`): the
    /// PSD repair, which nearly every rgba8 texel needs, asks for them over and over.
    pub(super) values8: Option<Box<[[f64; 256]; 8]>>,
    /// In rgba8, level 0's repairs by slope codes (shared by the packing threads).
    pub(super) level0: Option<Arc<Level0Memo>>,
    /// This codec's name in the threads' caches of level-0 repairs (16-bit formats).
    pub(super) owner: u64,
}

/// Channel indices in layout order: lean1 = 0..4, lean2 = 4..8.
pub(super) const MXY: usize = 3;
pub(super) const BX: usize = 4;
pub(super) const BY: usize = 5;
pub(super) const MXX: usize = 6;
pub(super) const MYY: usize = 7;

impl Codec {
    /// The codec that packs a chain of `precision` in `format` at scale `sc`, adding `bv`.
    pub(super) fn new(format: StorageFormat, sc: f32, bv: f64, precision: Precision) -> Self {
        let mut codec = Self {
            format,
            sc: sc as f64,
            bv,
            f64_moments: precision == Precision::F64,
            values8: None,
            level0: None,
            owner: new_owner(),
        };
        if format == StorageFormat::Rgba8Unorm {
            let value = |c: usize, q: usize| codec.linear(c, codec.dequantise(q as u32));
            let table = Box::new(std::array::from_fn(|c| {
                std::array::from_fn(|q| value(c, q))
            }));
            codec.values8 = Some(table);
            codec.level0 = Some(Arc::new(Level0Memo::new()));
        }
        codec
    }

    /// Linear value of channel `c` from its bit code (the shader's unpack of one channel).
    #[inline]
    pub(super) fn value(&self, c: usize, q: u32) -> f64 {
        match &self.values8 {
            Some(table) => table[c][q as usize],
            None => self.linear(c, self.dequantise(q)),
        }
    }

    /// Linear value -> normalised channel value `t` (before the bit encoding).
    #[inline]
    pub(super) fn pack(&self, c: usize, v: f64) -> f64 {
        if self.format.is_float() {
            return v;
        }
        self.pack_unorm_channel(c, v)
    }

    /// [`Self::pack`] in a unorm format.
    #[inline]
    fn pack_unorm_channel(&self, c: usize, v: f64) -> f64 {
        let sc2 = self.sc * self.sc;
        match c {
            0 | 1 => v * 0.5 + 0.5,
            2 => v,
            MXY => (v / sc2) * 0.5 + 0.5,
            BX | BY => (v / self.sc) * 0.5 + 0.5,
            _ => v / sc2,
        }
    }

    /// [`Self::pack`] of a unorm texel's eight values at once, as f32 (the bit encoding's
    /// input): the same operations per channel, without matching each channel and format.
    #[inline]
    fn pack_unorm(&self, v: &[f64; 8]) -> [f32; 8] {
        let (sc, sc2) = (self.sc, self.sc * self.sc);
        [
            v[0] * 0.5 + 0.5,
            v[1] * 0.5 + 0.5,
            v[2],
            (v[MXY] / sc2) * 0.5 + 0.5,
            (v[BX] / sc) * 0.5 + 0.5,
            (v[BY] / sc) * 0.5 + 0.5,
            v[MXX] / sc2,
            v[MYY] / sc2,
        ]
        .map(|t| t as f32)
    }

    /// Normalised channel values of both textures -> linear values (the shader's unpack).
    pub(super) fn unpack(&self, a: [f64; 4], b: [f64; 4]) -> [f64; 8] {
        if self.format.is_float() {
            return [a[0], a[1], a[2], a[3], b[0], b[1], b[2], b[3]];
        }
        let (sc, sc2) = (self.sc, self.sc * self.sc);
        [
            2.0 * a[0] - 1.0,
            2.0 * a[1] - 1.0,
            a[2],
            (2.0 * a[3] - 1.0) * sc2,
            (2.0 * b[0] - 1.0) * sc,
            (2.0 * b[1] - 1.0) * sc,
            b[2] * sc2,
            b[3] * sc2,
        ]
    }

    /// Bit code of a normalised value (nearest).
    #[inline]
    pub(super) fn quantise(&self, t: f64) -> u32 {
        match self.format {
            StorageFormat::Rgba32F => (t as f32).to_bits(),
            StorageFormat::Rgba16F => f16::from_f32(t as f32).to_bits() as u32,
            StorageFormat::Rgba16Unorm | StorageFormat::Rgba8Unorm => {
                unorm_code(t, self.format.unorm_max())
            }
        }
    }

    /// Normalised value of a bit code, as the GPU reads it (f32).
    #[inline]
    pub(super) fn dequantise(&self, q: u32) -> f64 {
        match self.format {
            StorageFormat::Rgba32F => f32::from_bits(q) as f64,
            StorageFormat::Rgba16F => f16::from_bits(q as u16).to_f32() as f64,
            StorageFormat::Rgba16Unorm | StorageFormat::Rgba8Unorm => {
                unorm_value(q, self.format.unorm_max()) as f64
            }
        }
    }

    /// Codes in value order: unorm codes already are; float codes are sign-magnitude, so map
    /// them to signed integers (both zeros to 0).
    pub(super) fn ordered(&self, q: u32) -> i64 {
        let (sign, mag) = match self.format {
            StorageFormat::Rgba32F => (q >> 31, q & 0x7fff_ffff),
            StorageFormat::Rgba16F => (q >> 15, q & 0x7fff),
            _ => return q as i64,
        };
        if sign == 1 { -(mag as i64) } else { mag as i64 }
    }

    pub(super) fn code_of_ordered(&self, o: i64) -> Option<u32> {
        let (sign_bit, max) = match self.format {
            StorageFormat::Rgba32F => (0x8000_0000u32, 0x7f7f_ffffi64),
            StorageFormat::Rgba16F => (0x8000, 0x7bff),
            StorageFormat::Rgba16Unorm => return (0..=65535).contains(&o).then_some(o as u32),
            StorageFormat::Rgba8Unorm => return (0..=255).contains(&o).then_some(o as u32),
        };
        // `max` is the largest finite magnitude: never step into Inf or NaN.
        if o.abs() > max {
            None
        } else if o >= 0 {
            Some(o as u32)
        } else {
            Some(sign_bit | (-o) as u32)
        }
    }

    /// Linear value of channel `c` from its normalised value `t`.
    #[inline]
    pub(super) fn linear(&self, c: usize, t: f64) -> f64 {
        if self.format.is_float() {
            return t;
        }
        self.linear_unorm(c, t)
    }

    /// [`Self::linear`] in a unorm format.
    #[inline]
    fn linear_unorm(&self, c: usize, t: f64) -> f64 {
        let (sc, sc2) = (self.sc, self.sc * self.sc);
        match c {
            0 | 1 => 2.0 * t - 1.0,
            2 => t,
            MXY => (2.0 * t - 1.0) * sc2,
            BX | BY => (2.0 * t - 1.0) * sc,
            _ => t * sc2,
        }
    }

    /// Visit texels `range` of `row` as the values to store (base variance added to M.xx and
    /// M.yy) with the float chain's covariance, or `None` at level 0, where it is exactly
    /// `(bv, bv, 0)`: a single normal has no spread. A float format storing an f32 chain gets
    /// level-0 moments computed in f32, the values it stores (they widen to f64 exactly).
    pub(super) fn texels(
        &self,
        row: LevelRow<'_>,
        range: std::ops::Range<usize>,
        mut visit: impl FnMut(usize, [f64; 8], Option<[f64; 3]>),
    ) {
        let bv = self.bv;
        let with_bv = |mut v: [f64; 8]| {
            v[MXX] += bv;
            v[MYY] += bv;
            v
        };
        match row {
            LevelRow::Normals(ns) if self.format.is_float() && !self.f64_moments => {
                let bvf = bv as f32;
                for (i, &n) in ns[range].iter().enumerate() {
                    let mut v = moments_of::<f32>(n);
                    v[MXX] += bvf;
                    v[MYY] += bvf;
                    visit(i, v.map(f64::from), None);
                }
            }
            LevelRow::Normals(ns) => {
                for (i, &n) in ns[range].iter().enumerate() {
                    visit(i, with_bv(moments_of::<f64>(n)), None);
                }
            }
            LevelRow::F32(vs) => {
                for (i, v) in vs[range].iter().enumerate() {
                    let v = v.map(f64::from);
                    visit(i, with_bv(v), Some(covariance(&v, bv)));
                }
            }
            LevelRow::F64(vs) => {
                for (i, &v) in vs[range].iter().enumerate() {
                    visit(i, with_bv(v), Some(covariance(&v, bv)));
                }
            }
        }
    }

    /// Quantise one row of a level. The bulk of the work is vectorised (half conversion of the
    /// whole row at once) and checked in a fast path; texels whose decoded covariance is not
    /// PSD take the slow path that nudges their codes.
    pub(super) fn encode_row(
        &self,
        row: LevelRow<'_>,
        out1: &mut [u8],
        out2: &mut [u8],
        s: &mut RowScratch,
        st: &mut PackStats,
    ) {
        if self.format == StorageFormat::Rgba16F {
            return self.encode_half_row(row, out1, out2, &mut s.half, st);
        }
        let float = self.format.is_float();
        s.t.clear();
        s.truth.clear();
        // Normalised channel values (f32, as the bit encoding takes them) and, above level 0,
        // the float chain's covariance the stored texel is measured against.
        let RowScratch { t, truth, .. } = s;
        self.texels(row, 0..row.len(), |_, v, cov| {
            if float {
                t.extend(v.iter().map(|&x| x as f32));
            } else {
                t.extend_from_slice(&self.pack_unorm(&v));
            }
            truth.extend(cov);
        });
        let level0 = [self.bv, self.bv, 0.0];
        let level_zero = s.truth.is_empty();
        let n = s.t.len();
        s.codes.resize(n, 0);
        s.dec.resize(n, 0.0);
        // `quantise` and `dequantise`, the format matched once for the row.
        let codes = s.codes.iter_mut().zip(s.dec.iter_mut()).zip(&s.t);
        match self.format {
            StorageFormat::Rgba32F => {
                for ((c, d), &t) in codes {
                    *c = t.to_bits();
                    *d = t;
                }
            }
            StorageFormat::Rgba8Unorm | StorageFormat::Rgba16Unorm => {
                let max = self.format.unorm_max();
                for ((c, d), &t) in codes {
                    *c = unorm_code(t as f64, max);
                    *d = unorm_value(*c, max);
                }
            }
            StorageFormat::Rgba16F => unreachable!("half rows are encoded above"),
        }
        let bpt = self.format.bytes_per_texel();
        for x in 0..n / 8 {
            let mut q: [u32; 8] = s.codes[x * 8..x * 8 + 8].try_into().unwrap();
            let d: [f32; 8] = s.dec[x * 8..x * 8 + 8].try_into().unwrap();
            let truth = s.truth.get(x).copied().unwrap_or(level0);
            let lin: [f64; 8] = if float {
                d.map(|v| v as f64)
            } else {
                std::array::from_fn(|c| self.linear(c, d[c] as f64))
            };
            let err = self.checked_error(&lin, &mut q, &truth, level_zero, st);
            st.max_cov_error = st.max_cov_error.max(err);
            let off = x * bpt;
            self.write4(&q[0..4], &mut out1[off..off + bpt]);
            self.write4(&q[4..8], &mut out2[off..off + bpt]);
        }
    }

    /// The covariance error of a texel whose codes `q` decode to `lin`, after the PSD repair
    /// where it is needed (level 0's in closed form, the search above it).
    #[inline]
    pub(super) fn checked_error(
        &self,
        lin: &[f64; 8],
        q: &mut [u32; 8],
        truth: &[f64; 3],
        level_zero: bool,
        st: &mut PackStats,
    ) -> f64 {
        let cov = covariance(lin, 0.0);
        if is_psd(&cov) {
            return cov_error(&cov, truth);
        }
        st.psd_fixes += 1;
        match UnormCodes::of(self) {
            Some(unorm) => self.repair(&unorm, lin, q, truth, level_zero),
            None => self.repair(self, lin, q, truth, level_zero),
        }
    }

    /// The PSD repair of a texel with codes `c` (this codec's, or the same codes specialised):
    /// level 0's remembered or in closed form, else the search.
    #[inline]
    fn repair(
        &self,
        c: &impl Quanta,
        lin: &[f64; 8],
        q: &mut [u32; 8],
        truth: &[f64; 3],
        level_zero: bool,
    ) -> f64 {
        if level_zero {
            let settled = match (&self.level0, self.format) {
                (Some(memo), _) => memo.nearest(c, lin, q, self.bv),
                (None, StorageFormat::Rgba16Unorm) => level0_cached(self.owner, c, lin, q, self.bv),
                _ => level0_nearest(c, lin, q, self.bv),
            };
            if let Some(e) = settled {
                return e;
            }
        }
        fix_texel(c, lin, q, truth)
    }

    #[inline]
    pub(super) fn write4(&self, q: &[u32], out: &mut [u8]) {
        match self.format {
            StorageFormat::Rgba32F => {
                for (i, v) in q.iter().enumerate() {
                    out[i * 4..i * 4 + 4].copy_from_slice(&v.to_le_bytes());
                }
            }
            StorageFormat::Rgba16F | StorageFormat::Rgba16Unorm => {
                for (i, v) in q.iter().enumerate() {
                    out[i * 2..i * 2 + 2].copy_from_slice(&(*v as u16).to_le_bytes());
                }
            }
            StorageFormat::Rgba8Unorm => {
                for (i, v) in q.iter().enumerate() {
                    out[i] = *v as u8;
                }
            }
        }
    }

    pub(super) fn read4(&self, bytes: &[u8]) -> [f64; 4] {
        std::array::from_fn(|i| {
            let q = match self.format {
                StorageFormat::Rgba32F => {
                    u32::from_le_bytes(bytes[i * 4..i * 4 + 4].try_into().unwrap())
                }
                StorageFormat::Rgba16F | StorageFormat::Rgba16Unorm => {
                    u16::from_le_bytes(bytes[i * 2..i * 2 + 2].try_into().unwrap()) as u32
                }
                StorageFormat::Rgba8Unorm => bytes[i] as u32,
            };
            self.dequantise(q)
        })
    }
}

/// A unorm codec's codes for the PSD repair's search, the format known: the same values and
/// codes as [`Codec`]'s, without matching the format at every step and decode (the search
/// takes tens of them a texel, and in rgba8 most texels above level 0 are searched).
struct UnormCodes<'c> {
    codec: &'c Codec,
    max: u32,
}

impl<'c> UnormCodes<'c> {
    fn of(codec: &'c Codec) -> Option<Self> {
        (!codec.format.is_float()).then(|| Self {
            codec,
            max: codec.format.unorm_max() as u32,
        })
    }
}

impl Quanta for UnormCodes<'_> {
    #[inline]
    fn step_up(&self, q: u32) -> Option<u32> {
        (q < self.max).then_some(q + 1)
    }
    #[inline]
    fn step_down(&self, q: u32) -> Option<u32> {
        q.checked_sub(1)
    }
    #[inline]
    fn value(&self, c: usize, q: u32) -> f64 {
        match &self.codec.values8 {
            Some(table) => table[c][q as usize],
            None => self
                .codec
                .linear_unorm(c, unorm_value(q, self.max as f32) as f64),
        }
    }
    #[inline]
    fn code_near(&self, c: usize, v: f64) -> u32 {
        unorm_code(self.codec.pack_unorm_channel(c, v), self.max as f32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The whole-texel packing gives each channel's `pack`, bit for bit, at scales with
    /// inexact reciprocals, on values across and beyond each channel's range, and NaN.
    #[test]
    fn a_texel_packs_as_its_channels_do() {
        let mut rand = crate::storage::psd::tests::uniform(0xc0de);
        for format in [StorageFormat::Rgba8Unorm, StorageFormat::Rgba16Unorm] {
            for sc in [1.0, 0.37, 3.0, 1.0 / 64.0] {
                let codec = Codec::new(format, sc, 0.0, Precision::F64);
                for i in 0..20_000 {
                    let sc2 = (sc * sc) as f64;
                    let v: [f64; 8] = std::array::from_fn(|c| match (i % 50, c) {
                        (0, _) => f64::NAN,
                        // M.xx and M.yy a few ulps from a tie of f32 rounding (a midpoint
                        // between two f32s, times sc^2): where another order of operations
                        // rounds the other way.
                        (1..=25, MXX | MYY) => {
                            let f = (rand() as f32).max(1e-3);
                            let mid = (f as f64 + f64::from(f32::from_bits(f.to_bits() + 1))) / 2.0;
                            let nudge = (rand() * 8.0) as i64 - 4;
                            f64::from_bits(((mid * sc2).to_bits() as i64 + nudge) as u64)
                        }
                        _ => (rand() - 0.5) * 4.0 * sc2,
                    });
                    let ours = codec.pack_unorm(&v).map(f32::to_bits);
                    let each: [u32; 8] =
                        std::array::from_fn(|c| (codec.pack(c, v[c]) as f32).to_bits());
                    assert_eq!(ours, each, "{v:?} at sc {sc}");
                }
            }
        }
    }

    /// The search's unorm codes are the codec's: every code's steps and value in every
    /// channel, and the code nearest values across each channel's range (midpoints between
    /// codes included, nudged by an ulp either way), NaN and out-of-range values.
    #[test]
    fn unorm_codes_are_the_codecs() {
        let mut rand = crate::storage::psd::tests::uniform(0xfeed);
        for format in [StorageFormat::Rgba8Unorm, StorageFormat::Rgba16Unorm] {
            for sc in [1.0, 0.37, 3.0] {
                let codec = Codec::new(format, sc, 0.0, Precision::F64);
                let unorm = UnormCodes::of(&codec).unwrap();
                for q in 0..=format.unorm_max() as u32 {
                    assert_eq!(unorm.step_up(q), Quanta::step_up(&codec, q), "{q}");
                    assert_eq!(unorm.step_down(q), Quanta::step_down(&codec, q), "{q}");
                    for c in 0..8 {
                        let (ours, theirs) = (unorm.value(c, q), Quanta::value(&codec, c, q));
                        assert_eq!(ours.to_bits(), theirs.to_bits(), "channel {c}, code {q}");
                        // Halfway to the next code's value, and an ulp to each side.
                        let next = Quanta::value(&codec, c, (q + 1).min(unorm.max));
                        let mid = (theirs + next) / 2.0;
                        for v in [
                            mid,
                            mid.next_up(),
                            mid.next_down(),
                            theirs,
                            rand() * 8.0 - 4.0,
                        ] {
                            let (ours, theirs) = (unorm.code_near(c, v), codec.code_near(c, v));
                            assert_eq!(ours, theirs, "channel {c}, value {v}");
                        }
                    }
                }
                for c in 0..8 {
                    assert_eq!(unorm.code_near(c, f64::NAN), codec.code_near(c, f64::NAN));
                }
            }
        }
    }

    /// Unorm codes decode as the GPU's `q / max` in f32 does, for every code of both formats.
    #[test]
    fn unorm_codes_decode_to_the_f32_quotient() {
        for format in [StorageFormat::Rgba8Unorm, StorageFormat::Rgba16Unorm] {
            let codec = Codec::new(format, 1.0, 0.0, Precision::F32);
            let max = format.unorm_max();
            for q in 0..=max as u32 {
                let quotient = (q as f32 / max) as f64;
                assert_eq!(codec.dequantise(q).to_bits(), quotient.to_bits(), "{q}");
            }
        }
    }
}
