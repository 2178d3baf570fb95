//! Storage formats for the LEAN pair and the thesis packing (SPEC section 3).
//!
//! Float formats store the values as they are (`sc = 1`). Unorm formats use the thesis
//! packing with a scale `sc >= max |B|`:
//!
//! ```text
//! lean1 = (N.x*0.5+0.5, N.y*0.5+0.5, N.z, (M.xy/sc^2)*0.5+0.5)
//! lean2 = ((B/sc)*0.5+0.5, M.xx/sc^2, M.yy/sc^2)
//! ```
//!
//! Quantisation keeps the covariance positive semi-definite: a texel's stored `M` is nudged
//! by whole quanta until the decoded `M - B B^T` is PSD (rounding alone breaks this at
//! level 0, where the true covariance is exactly zero). The largest covariance error the
//! stored chain shows against the float chain bounds the usable base specular power:
//! `s_max = 1 / error`.

use crate::names::Named;
use half::f16;
use psd::{cov_error, fix_texel, is_psd, level0_nearest};
use rayon::prelude::*;

pub mod block;
mod early;
mod plain;
mod psd;
mod rgba16f;
mod texture_format;

pub use early::{EarlyPacker, PackScratch};
pub use plain::{
    MAX_TEXTURE_SIDE, PlainLevel, PlainTexture, level_bytes, texel_type_name, texel_types,
};
pub use texture_format::TextureFormat;

use crate::error::{Error, Param, Result};
use crate::mip::{LeanChain, LevelRow, Precision};
use crate::moments::{LeanTexel, moments_of};

/// Largest specular power ever reported (beyond this a lobe is a mirror for any renderer).
pub const MAX_REPORTED_POWER: f64 = 1.0e6;

/// GPU texel format of both LEAN textures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub enum StorageFormat {
    /// Four half floats (the default: exact moments for slopes up to ~250, s in the thousands).
    #[default]
    Rgba16F,
    /// Four floats.
    Rgba32F,
    /// Four 16-bit unorm channels with the thesis packing.
    Rgba16Unorm,
    /// Four 8-bit unorm channels with the thesis packing.
    Rgba8Unorm,
}

crate::named!(StorageFormat, "storage format", [
    StorageFormat::Rgba16F => "rgba16f",
    StorageFormat::Rgba32F => "rgba32f",
    StorageFormat::Rgba16Unorm => "rgba16",
    StorageFormat::Rgba8Unorm => "rgba8",
]);

impl StorageFormat {
    /// All formats, widest first.
    pub const ALL: [StorageFormat; 4] = [
        StorageFormat::Rgba32F,
        StorageFormat::Rgba16F,
        StorageFormat::Rgba16Unorm,
        StorageFormat::Rgba8Unorm,
    ];

    /// Bytes per texel of one texture.
    pub fn bytes_per_texel(self) -> usize {
        match self {
            StorageFormat::Rgba32F => 16,
            StorageFormat::Rgba16F | StorageFormat::Rgba16Unorm => 8,
            StorageFormat::Rgba8Unorm => 4,
        }
    }

    /// Float formats store values unscaled.
    pub fn is_float(self) -> bool {
        matches!(self, StorageFormat::Rgba16F | StorageFormat::Rgba32F)
    }

    /// Largest finite value a channel can hold (before packing).
    fn max_value(self) -> f64 {
        match self {
            StorageFormat::Rgba16F => f16::MAX.to_f64(),
            StorageFormat::Rgba32F => f32::MAX as f64,
            _ => 1.0,
        }
    }

    /// Choose `sc` for a chain: 1 for float formats; for unorm ones `sqrt(max|B|^2 + v)` over
    /// level 0 with `v` the baked base variance (coarser levels only average, so level 0
    /// bounds them: `|B| <= sc` and `M <= sc^2`), never below 1/64.
    pub fn auto_scale(self, chain: &LeanChain, base_variance: f64) -> f32 {
        self.auto_scale_for(chain.normals().max_abs_slope(), base_variance)
    }

    /// [`StorageFormat::auto_scale`] for a map whose largest `|B.x|` or `|B.y|` is `max_b`.
    fn auto_scale_for(self, max_b: f32, base_variance: f64) -> f32 {
        if self.is_float() {
            return 1.0;
        }
        (clip_bound(max_b, base_variance) * (1.0 + 4.0 * f32::EPSILON)).max(1.0 / 64.0)
    }

    /// Quantise the whole chain into this format.
    pub fn pack_chain(self, chain: &LeanChain, opts: &PackOptions) -> Result<PackedChain> {
        Ok(self.packer(chain, opts)?.pack_all())
    }

    /// A [`Packer`] for `chain`: the options checked and `sc` chosen, nothing quantised yet.
    pub fn packer<'a>(self, chain: &'a LeanChain, opts: &PackOptions) -> Result<Packer<'a>> {
        let bv = check_base_variance(opts)?;
        let sc = self.scale_for(chain.normals().max_abs_slope(), opts.scale, bv)?;
        Ok(Packer {
            chain,
            scale: sc,
            codec: Codec::new(self, sc, bv, chain.precision()),
        })
    }

    /// Refuse a scale this format cannot take whatever the map: one that is not a positive
    /// number, or any but 1 for a float format (what can be checked before the map is read).
    pub fn check_scale(self, scale: Option<f32>) -> Result<()> {
        match scale {
            Some(s) if !(s.is_finite() && s > 0.0) => Err(Error::invalid(
                Param::Scale,
                format!("{s} must be a positive number"),
            )),
            Some(s) if self.is_float() && s != 1.0 => Err(Error::invalid(
                Param::Scale,
                format!(
                    "{s}: {} stores moments unscaled (sc = 1); the scale applies to rgba16 and rgba8",
                    self.name()
                ),
            )),
            _ => Ok(()),
        }
    }

    /// The `sc` to pack a map whose largest `|B.x|` or `|B.y|` is `max_b` with: `scale` if
    /// given (refused when values would clip), else [`StorageFormat::auto_scale`]'s. Float
    /// formats take 1 and refuse second moments beyond their range.
    fn scale_for(self, max_b: f32, scale: Option<f32>, bv: f64) -> Result<f32> {
        self.check_scale(scale)?;
        if self.is_float() {
            // Squaring is monotonic in f32, so this is the largest (n.x/n.z)^2 or (n.y/n.z)^2.
            let max_m = max_b.powi(2);
            let max_m = max_m as f64 + bv;
            if max_m > self.max_value() {
                return Err(Error::invalid(
                    Param::Format,
                    format!(
                        "{0}: second moments reach {max_m:.4e}, beyond {0}'s largest value {1:.4e} (use rgba32f, or a larger z_min)",
                        self.name(),
                        self.max_value()
                    ),
                ));
            }
            return Ok(1.0);
        }
        let clip = clip_bound(max_b, bv);
        match scale {
            None => Ok(self.auto_scale_for(max_b, bv)),
            // The 1/64 floor of the auto scale is a default, not a limit: a nearly flat map
            // may be stored at a smaller scale the user chose.
            Some(s) if s < clip => Err(Error::invalid(
                Param::Scale,
                format!("{s} is below the largest slope {clip:.6} in the map: values would clip"),
            )),
            Some(s) => Ok(s),
        }
    }

    /// Decode one texel from its stored bytes (as a GPU sampling it would, in f32).
    pub fn decode_texel(self, sc: f32, lean1: &[u8], lean2: &[u8]) -> LeanTexel {
        let c = Codec {
            format: self,
            sc: sc as f64,
            bv: 0.0,
            f64_moments: false,
        };
        let (a, b) = (c.read4(lean1), c.read4(lean2));
        LeanTexel::from_array(c.unpack(a, b).map(|v| v as f32))
    }

    /// Decode a whole level of stored bytes.
    pub fn decode_level(self, sc: f32, lean1: &[u8], lean2: &[u8]) -> Vec<LeanTexel> {
        let bpt = self.bytes_per_texel();
        lean1
            .chunks_exact(bpt)
            .zip(lean2.chunks_exact(bpt))
            .map(|(a, b)| self.decode_texel(sc, a, b))
            .collect()
    }
}

/// The smallest unorm `sc` that stores a map whose largest `|B.x|` or `|B.y|` is `max_b`
/// without clipping: `sqrt(max_b^2 + bv)` (the auto scale rounds it up a hair and takes at
/// least 1/64).
fn clip_bound(max_b: f32, bv: f64) -> f32 {
    ((max_b as f64).powi(2) + bv).sqrt() as f32
}

/// The base variance of `opts`, refused unless finite and non-negative.
fn check_base_variance(opts: &PackOptions) -> Result<f64> {
    let bv = opts.base_variance;
    if !(bv.is_finite() && bv >= 0.0) {
        return Err(Error::invalid(
            Param::BaseVariance,
            format!("{bv} must be finite and non-negative"),
        ));
    }
    Ok(bv)
}

/// Options for [`StorageFormat::pack_chain`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PackOptions {
    /// Unorm `sc`; `None` picks [`StorageFormat::auto_scale`]. Float formats refuse any but 1.
    pub scale: Option<f32>,
    /// Base (microfacet) variance to bake into `M.xx` and `M.yy`; 0 stores pure moments.
    pub base_variance: f64,
}

/// One quantised level of both textures (tightly packed rows, little-endian channels).
#[derive(Debug, Clone, PartialEq)]
pub struct PackedLevel {
    pub width: u32,
    pub height: u32,
    pub lean1: Vec<u8>,
    pub lean2: Vec<u8>,
}

/// A quantised chain plus what quantisation cost.
#[derive(Debug, Clone, PartialEq)]
pub struct PackedChain {
    pub format: StorageFormat,
    /// The `sc` of the thesis packing (1 for float formats).
    pub scale: f32,
    pub levels: Vec<PackedLevel>,
    /// Largest |entry| of (stored covariance - float covariance) over all texels and levels.
    pub max_cov_error: f64,
    /// Largest base specular power this stored chain supports: `1 / max_cov_error`, capped.
    pub max_power: f64,
    /// Texels whose stored moments were nudged to keep the covariance PSD.
    pub psd_fixes: u64,
}

impl PackedChain {
    /// What quantising the chain cost.
    pub fn stats(&self) -> PackStats {
        PackStats {
            max_cov_error: self.max_cov_error,
            psd_fixes: self.psd_fixes,
        }
    }
}

/// Quantises a chain band by band, for writers that stream (DDS) rather than hold the whole
/// packed chain; [`StorageFormat::pack_chain`] is the same work all at once.
pub struct Packer<'a> {
    chain: &'a LeanChain,
    scale: f32,
    codec: Codec,
}

impl Packer<'_> {
    pub fn format(&self) -> StorageFormat {
        self.codec.format
    }

    /// The `sc` of the thesis packing (1 for float formats).
    pub fn scale(&self) -> f32 {
        self.scale
    }

    /// The chain being packed.
    pub fn chain(&self) -> &LeanChain {
        self.chain
    }

    /// Bytes of one row of level `k` in one texture.
    pub fn row_bytes(&self, k: usize) -> usize {
        self.chain.level_dims(k).0 as usize * self.codec.format.bytes_per_texel()
    }

    /// Quantise the whole chain, every level in memory.
    pub fn pack_all(&self) -> PackedChain {
        let mut stats = PackStats::default();
        let levels = (0..self.chain.level_count())
            .map(|k| {
                let (w, h) = self.chain.level_dims(k);
                let bytes = self.row_bytes(k) * h as usize;
                let (mut lean1, mut lean2) = (vec![0u8; bytes], vec![0u8; bytes]);
                stats = stats.merge(self.pack_rows(k, 0..h, &mut lean1, &mut lean2));
                PackedLevel {
                    width: w,
                    height: h,
                    lean1,
                    lean2,
                }
            })
            .collect();
        PackedChain {
            format: self.format(),
            scale: self.scale,
            levels,
            max_cov_error: stats.max_cov_error,
            max_power: stats.max_power(),
            psd_fixes: stats.psd_fixes,
        }
    }

    /// Quantise rows `rows` of level `k` into `lean1` and `lean2` (tightly packed, exactly
    /// `rows.len()` rows each), rows in parallel. A row's bytes do not depend on the band it
    /// is packed in, nor on the thread count.
    pub fn pack_rows(
        &self,
        k: usize,
        rows: std::ops::Range<u32>,
        lean1: &mut [u8],
        lean2: &mut [u8],
    ) -> PackStats {
        let row_bytes = self.row_bytes(k);
        let n = rows.len();
        assert!(
            lean1.len() == n * row_bytes && lean2.len() == n * row_bytes,
            "pack_rows: buffers must hold exactly {n} rows"
        );
        lean1
            .par_chunks_mut(row_bytes)
            .zip(lean2.par_chunks_mut(row_bytes))
            .enumerate()
            .fold(
                || (RowScratch::default(), Vec::new(), PackStats::default()),
                |(mut scratch, mut normals, mut st), (i, (r1, r2))| {
                    let y = rows.start + i as u32;
                    let row = self.chain.row(k, y, &mut normals);
                    self.codec.encode_row(row, r1, r2, &mut scratch, &mut st);
                    (scratch, normals, st)
                },
            )
            .map(|(_, _, st)| st)
            .reduce(PackStats::default, PackStats::merge)
    }
}

/// What quantising some texels cost.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PackStats {
    /// Largest |entry| of (stored covariance - float covariance).
    pub max_cov_error: f64,
    /// Texels whose stored M differs from plain rounding (the PSD repair).
    pub psd_fixes: u64,
}

impl PackStats {
    /// Both sets of texels together.
    pub fn merge(self, o: Self) -> Self {
        Self {
            max_cov_error: self.max_cov_error.max(o.max_cov_error),
            psd_fixes: self.psd_fixes + o.psd_fixes,
        }
    }

    /// The largest base specular power these texels support: `1 / max_cov_error`, capped.
    pub fn max_power(&self) -> f64 {
        if self.max_cov_error > 0.0 {
            (1.0 / self.max_cov_error).min(MAX_REPORTED_POWER)
        } else {
            MAX_REPORTED_POWER
        }
    }
}

/// Per-thread buffers of the packer, reused from row to row.
#[derive(Default)]
struct RowScratch {
    /// Normalised channel values, 8 per texel.
    t: Vec<f32>,
    /// The float chain's covariance (xx, yy, xy) per texel, base variance included (empty at
    /// level 0, where it is known exactly).
    truth: Vec<[f64; 3]>,
    codes: Vec<u32>,
    /// What the codes decode to (normalised).
    dec: Vec<f32>,
    half: rgba16f::HalfScratch,
}

/// Covariance `(xx, yy, xy)` of a layout-order texel, plus `bv` on the diagonal.
#[inline]
fn covariance(v: &[f64; 8], bv: f64) -> [f64; 3] {
    [
        v[MXX] + bv - v[BX] * v[BX],
        v[MYY] + bv - v[BY] * v[BY],
        v[MXY] - v[BX] * v[BY],
    ]
}

/// Channel encoding of one format at one scale (plus, when packing, what is added to the
/// moments and the precision level 0's are computed in).
struct Codec {
    format: StorageFormat,
    sc: f64,
    /// Base variance baked into M.xx and M.yy.
    bv: f64,
    /// Level-0 moments in f64 (a chain filtered in f64) rather than f32.
    f64_moments: bool,
}

/// Channel indices in layout order: lean1 = 0..4, lean2 = 4..8.
const MXY: usize = 3;
const BX: usize = 4;
const BY: usize = 5;
const MXX: usize = 6;
const MYY: usize = 7;

impl Codec {
    /// The codec that packs a chain of `precision` in `format` at scale `sc`, adding `bv`.
    fn new(format: StorageFormat, sc: f32, bv: f64, precision: Precision) -> Self {
        Self {
            format,
            sc: sc as f64,
            bv,
            f64_moments: precision == Precision::F64,
        }
    }

    /// Linear value -> normalised channel value `t` (before the bit encoding).
    #[inline]
    fn pack(&self, c: usize, v: f64) -> f64 {
        if self.format.is_float() {
            return v;
        }
        let sc2 = self.sc * self.sc;
        match c {
            0 | 1 => v * 0.5 + 0.5,
            2 => v,
            MXY => (v / sc2) * 0.5 + 0.5,
            BX | BY => (v / self.sc) * 0.5 + 0.5,
            _ => v / sc2,
        }
    }

    /// Normalised channel values of both textures -> linear values (the shader's unpack).
    fn unpack(&self, a: [f64; 4], b: [f64; 4]) -> [f64; 8] {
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
    fn quantise(&self, t: f64) -> u32 {
        match self.format {
            StorageFormat::Rgba32F => (t as f32).to_bits(),
            StorageFormat::Rgba16F => f16::from_f32(t as f32).to_bits() as u32,
            StorageFormat::Rgba16Unorm => (t.clamp(0.0, 1.0) * 65535.0).round() as u32,
            StorageFormat::Rgba8Unorm => (t.clamp(0.0, 1.0) * 255.0).round() as u32,
        }
    }

    /// Normalised value of a bit code, as the GPU reads it (f32).
    #[inline]
    fn dequantise(&self, q: u32) -> f64 {
        match self.format {
            StorageFormat::Rgba32F => f32::from_bits(q) as f64,
            StorageFormat::Rgba16F => f16::from_bits(q as u16).to_f32() as f64,
            StorageFormat::Rgba16Unorm => (q as f32 / 65535.0) as f64,
            StorageFormat::Rgba8Unorm => (q as f32 / 255.0) as f64,
        }
    }

    /// Codes in value order: unorm codes already are; float codes are sign-magnitude, so map
    /// them to signed integers (both zeros to 0).
    fn ordered(&self, q: u32) -> i64 {
        let (sign, mag) = match self.format {
            StorageFormat::Rgba32F => (q >> 31, q & 0x7fff_ffff),
            StorageFormat::Rgba16F => (q >> 15, q & 0x7fff),
            _ => return q as i64,
        };
        if sign == 1 { -(mag as i64) } else { mag as i64 }
    }

    fn code_of_ordered(&self, o: i64) -> Option<u32> {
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
    fn linear(&self, c: usize, t: f64) -> f64 {
        if self.format.is_float() {
            return t;
        }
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
    fn texels(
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
    fn encode_row(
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
                t.extend((0..8).map(|c| self.pack(c, v[c]) as f32));
            }
            truth.extend(cov);
        });
        let level0 = [self.bv, self.bv, 0.0];
        let level_zero = s.truth.is_empty();
        let n = s.t.len();
        s.codes.resize(n, 0);
        s.dec.resize(n, 0.0);
        if self.format == StorageFormat::Rgba32F {
            for ((c, d), &t) in s.codes.iter_mut().zip(s.dec.iter_mut()).zip(&s.t) {
                *c = t.to_bits();
                *d = t;
            }
        } else {
            for ((c, d), &t) in s.codes.iter_mut().zip(s.dec.iter_mut()).zip(&s.t) {
                *c = self.quantise(t as f64);
                *d = self.dequantise(*c) as f32;
            }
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
    fn checked_error(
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
        if level_zero && let Some(e) = level0_nearest(self, lin, q, self.bv) {
            return e;
        }
        fix_texel(self, lin, q, truth)
    }

    #[inline]
    fn write4(&self, q: &[u32], out: &mut [u8]) {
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

    fn read4(&self, bytes: &[u8]) -> [f64; 4] {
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The auto scale's 1/64 floor is a default: a scale the user gives may be smaller for a
    /// nearly flat map (finer codes for its slopes), and only a scale below the map's largest
    /// slope is refused, naming that slope.
    #[test]
    fn a_given_scale_below_the_auto_floor_stores_a_nearly_flat_map() {
        use crate::mip::{EdgeMode, LeanChain};
        use crate::normal::NormalMap;
        let map = NormalMap::from_fn(8, 6, |x, y| {
            glam::Vec3::new(0.005 * (x % 2) as f32, -0.003 * (y % 3) as f32, 1.0)
        });
        let chain = LeanChain::build(&map, EdgeMode::Wrap, Precision::F32);
        let max_b = map.max_abs_slope();
        assert!(max_b > 0.0049 && max_b < 1.0 / 64.0, "{max_b}");
        let format = StorageFormat::Rgba16Unorm;
        assert_eq!(format.auto_scale(&chain, 0.0), 1.0 / 64.0);
        let given = |scale| {
            let opts = PackOptions {
                scale: Some(scale),
                base_variance: 0.0,
            };
            format.pack_chain(&chain, &opts)
        };
        let packed = given(0.01).expect("0.01 is above every slope");
        assert_eq!(packed.scale, 0.01);
        let level = &packed.levels[0];
        let decoded = format.decode_level(packed.scale, &level.lean1, &level.lean2);
        // Half a 16-bit code of B/sc, at sc = 0.01, plus f32 rounding.
        let tol = 0.01 / 65535.0 + 1e-7;
        for (t, n) in decoded.iter().zip(map.data().iter()) {
            let (bx, by) = ((n.x / n.z) as f64, (n.y / n.z) as f64);
            assert!((t.b[0] as f64 - bx).abs() <= tol && (t.b[1] as f64 - by).abs() <= tol);
        }
        let err = given(0.004).unwrap_err().to_string();
        assert!(
            err.contains(&format!("below the largest slope {max_b:.6}")),
            "{err}"
        );
    }
}
