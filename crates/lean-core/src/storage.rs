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

use half::f16;
use rayon::prelude::*;
use serde::Serialize;

use crate::error::{Error, Result};
use crate::mip::LeanChain;
use crate::moments::LeanTexel;

/// Largest specular power ever reported (beyond this a lobe is a mirror for any renderer).
pub const MAX_REPORTED_POWER: f64 = 1.0e6;

/// GPU texel format of both LEAN textures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Default, Hash)]
#[serde(rename_all = "kebab-case")]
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

impl StorageFormat {
    /// All formats, widest first.
    pub const ALL: [StorageFormat; 4] = [
        StorageFormat::Rgba32F,
        StorageFormat::Rgba16F,
        StorageFormat::Rgba16Unorm,
        StorageFormat::Rgba8Unorm,
    ];

    /// Name used on the command line and in sidecars.
    pub fn name(self) -> &'static str {
        match self {
            StorageFormat::Rgba16F => "rgba16f",
            StorageFormat::Rgba32F => "rgba32f",
            StorageFormat::Rgba16Unorm => "rgba16",
            StorageFormat::Rgba8Unorm => "rgba8",
        }
    }

    /// Parse a [`StorageFormat::name`].
    pub fn from_name(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|f| f.name() == s)
    }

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
        if self.is_float() {
            return 1.0;
        }
        let max_b = chain
            .normals()
            .data()
            .par_iter()
            .map(|n| (n.x / n.z).abs().max((n.y / n.z).abs()))
            .reduce(|| 0.0f32, f32::max);
        // Round up a hair so that B/sc never exceeds 1 after f32 rounding.
        let bound = ((max_b as f64).powi(2) + base_variance).sqrt() as f32;
        (bound * (1.0 + 4.0 * f32::EPSILON)).max(1.0 / 64.0)
    }

    /// Quantise the whole chain into this format.
    pub fn pack_chain(self, chain: &LeanChain, opts: &PackOptions) -> Result<PackedChain> {
        let bv = opts.base_variance;
        if !(bv.is_finite() && bv >= 0.0) {
            return Err(Error::Parameter(format!(
                "base variance {bv} must be finite and non-negative"
            )));
        }
        let sc = self.check_scale(chain, opts.scale, bv)?;
        let codec = Codec {
            format: self,
            sc: sc as f64,
        };
        let bpt = self.bytes_per_texel();
        let mut levels = Vec::with_capacity(chain.level_count());
        let mut stats = PackStats::default();
        for k in 0..chain.level_count() {
            let (w, h) = chain.level_dims(k);
            let row_bytes = w as usize * bpt;
            let mut lean1 = vec![0u8; row_bytes * h as usize];
            let mut lean2 = vec![0u8; row_bytes * h as usize];
            let level_stats = lean1
                .par_chunks_mut(row_bytes)
                .zip(lean2.par_chunks_mut(row_bytes))
                .enumerate()
                .map(|(y, (r1, r2))| {
                    let mut st = PackStats::default();
                    let row: Vec<[f64; 8]> = (0..w)
                        .map(|x| {
                            let mut t = chain.texel_f64(k, x, y as u32);
                            t[MXX] += bv;
                            t[MYY] += bv;
                            t
                        })
                        .collect();
                    codec.encode_row(&row, r1, r2, &mut st);
                    st
                })
                .reduce(PackStats::default, PackStats::merge);
            stats = stats.merge(level_stats);
            levels.push(PackedLevel {
                width: w,
                height: h,
                lean1,
                lean2,
            });
        }
        let max_power = if stats.max_cov_error > 0.0 {
            (1.0 / stats.max_cov_error).min(MAX_REPORTED_POWER)
        } else {
            MAX_REPORTED_POWER
        };
        Ok(PackedChain {
            format: self,
            scale: sc,
            levels,
            max_cov_error: stats.max_cov_error,
            max_power,
            psd_fixes: stats.psd_fixes,
        })
    }

    fn check_scale(self, chain: &LeanChain, scale: Option<f32>, bv: f64) -> Result<f32> {
        if self.is_float() {
            if let Some(s) = scale.filter(|&s| s != 1.0) {
                return Err(Error::Parameter(format!(
                    "--scale {s}: float formats store moments unscaled (sc = 1); the scale applies to rgba16 and rgba8"
                )));
            }
            let max_m = chain
                .normals()
                .data()
                .par_iter()
                .map(|n| (n.x / n.z).powi(2).max((n.y / n.z).powi(2)))
                .reduce(|| 0.0f32, f32::max);
            let max_m = max_m as f64 + bv;
            if max_m > self.max_value() {
                return Err(Error::Parameter(format!(
                    "second moments reach {max_m:.4e}, beyond {}'s largest value {:.4e}: raise --z-min or use rgba32f",
                    self.name(),
                    self.max_value()
                )));
            }
            return Ok(1.0);
        }
        let auto = self.auto_scale(chain, bv);
        match scale {
            None => Ok(auto),
            Some(s) if !(s.is_finite() && s > 0.0) => Err(Error::Parameter(format!(
                "--scale {s} must be a positive number"
            ))),
            Some(s) if s < auto / (1.0 + 4.0 * f32::EPSILON) => Err(Error::Parameter(format!(
                "--scale {s} is below the largest slope {:.6} in the map: values would clip",
                auto / (1.0 + 4.0 * f32::EPSILON)
            ))),
            Some(s) => Ok(s),
        }
    }

    /// Decode one texel from its stored bytes (as a GPU sampling it would, in f32).
    pub fn decode_texel(self, sc: f32, lean1: &[u8], lean2: &[u8]) -> LeanTexel {
        let c = Codec {
            format: self,
            sc: sc as f64,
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

#[derive(Debug, Clone, Copy, Default)]
struct PackStats {
    max_cov_error: f64,
    psd_fixes: u64,
}

impl PackStats {
    fn merge(self, o: Self) -> Self {
        Self {
            max_cov_error: self.max_cov_error.max(o.max_cov_error),
            psd_fixes: self.psd_fixes + o.psd_fixes,
        }
    }
}

/// Channel encoding of one format at one scale.
struct Codec {
    format: StorageFormat,
    sc: f64,
}

/// Channel indices in layout order: lean1 = 0..4, lean2 = 4..8.
const MXY: usize = 3;
const BX: usize = 4;
const BY: usize = 5;
const MXX: usize = 6;
const MYY: usize = 7;

impl Codec {
    /// Linear value -> normalised channel value `t` (before the bit encoding).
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
    fn quantise(&self, t: f64) -> u32 {
        match self.format {
            StorageFormat::Rgba32F => (t as f32).to_bits(),
            StorageFormat::Rgba16F => f16::from_f32(t as f32).to_bits() as u32,
            StorageFormat::Rgba16Unorm => (t.clamp(0.0, 1.0) * 65535.0).round() as u32,
            StorageFormat::Rgba8Unorm => (t.clamp(0.0, 1.0) * 255.0).round() as u32,
        }
    }

    /// Normalised value of a bit code, as the GPU reads it (f32).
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

    /// The next code up (larger value), if any.
    fn step_up(&self, q: u32) -> Option<u32> {
        self.code_of_ordered(self.ordered(q) + 1)
    }

    /// The next code down (smaller value), if any.
    fn step_down(&self, q: u32) -> Option<u32> {
        self.code_of_ordered(self.ordered(q) - 1)
    }

    /// Linear value of channel `c` from its bit code (the shader's unpack of one channel).
    #[inline]
    fn value(&self, c: usize, q: u32) -> f64 {
        self.linear(c, self.dequantise(q))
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

    /// Quantise a row of texels. The bulk of the work is vectorised (half conversion of the
    /// whole row at once); texels whose decoded covariance is not PSD take the slow path that
    /// nudges their codes.
    fn encode_row(&self, row: &[[f64; 8]], out1: &mut [u8], out2: &mut [u8], st: &mut PackStats) {
        let n = row.len() * 8;
        // Flat, pre-sized loops: this is the packer's inner loop.
        let mut t: Vec<f32> = Vec::with_capacity(n);
        if self.format.is_float() {
            for v in row {
                t.extend(v.iter().map(|&x| x as f32));
            }
        } else {
            for v in row {
                for (c, &x) in v.iter().enumerate() {
                    t.push(self.pack(c, x) as f32);
                }
            }
        }
        let mut codes = vec![0u32; n];
        let mut dec = vec![0f32; n];
        match self.format {
            StorageFormat::Rgba16F => {
                use half::slice::HalfFloatSliceExt;
                let mut h = vec![f16::ZERO; n];
                h.convert_from_f32_slice(&t);
                h.convert_to_f32_slice(&mut dec);
                for (c, v) in codes.iter_mut().zip(&h) {
                    *c = v.to_bits() as u32;
                }
            }
            _ => {
                for i in 0..n {
                    codes[i] = self.quantise(t[i] as f64);
                    dec[i] = self.dequantise(codes[i]) as f32;
                }
            }
        }
        let bpt = self.format.bytes_per_texel();
        for (x, truth) in row.iter().enumerate() {
            let mut q: [u32; 8] = codes[x * 8..x * 8 + 8].try_into().unwrap();
            let d: [f32; 8] = dec[x * 8..x * 8 + 8].try_into().unwrap();
            self.fix_texel(truth, &mut q, &d, st);
            let off = x * bpt;
            self.write4(&q[0..4], &mut out1[off..off + bpt]);
            self.write4(&q[4..8], &mut out2[off..off + bpt]);
        }
    }

    /// Make one texel's decoded covariance PSD (nudging codes of M by whole quanta) and record
    /// its covariance error against `t`. `d` holds the dequantised values of `q`.
    fn fix_texel(&self, t: &[f64; 8], q: &mut [u32; 8], d: &[f32; 8], st: &mut PackStats) {
        let lin = |c: usize| self.linear(c, d[c] as f64);
        // B is never nudged: only M moves, so decode B once.
        let (bx, by) = (lin(BX), lin(BY));
        let mut fixed = false;
        // Diagonals first: M.xx >= B.x^2 after decoding. A larger M.xx raises the variance.
        let mut var = [0.0f64; 2];
        for (slot, (m, b)) in [(MXX, bx), (MYY, by)].into_iter().enumerate() {
            let mut v = lin(m) - b * b;
            for _ in 0..64 {
                if v >= 0.0 {
                    break;
                }
                match self.step_up(q[m]) {
                    Some(n) => q[m] = n,
                    None => break,
                }
                v = self.value(m, q[m]) - b * b;
                fixed = true;
            }
            var[slot] = v;
        }
        // Then the determinant: shrink |cov_xy| toward 0, or raise the smaller variance.
        let mut sxy = lin(MXY) - bx * by;
        for _ in 0..256 {
            let [sxx, syy] = var;
            if sxx * syy - sxy * sxy >= 0.0 {
                break;
            }
            fixed = true;
            let toward = if sxy > 0.0 {
                self.step_down(q[MXY])
            } else {
                self.step_up(q[MXY])
            };
            let improved = toward.and_then(|n| {
                let sxy2 = self.value(MXY, n) - bx * by;
                (sxy2.abs() < sxy.abs()).then_some((n, sxy2))
            });
            match improved {
                Some((n, s2)) => {
                    q[MXY] = n;
                    sxy = s2;
                }
                None => {
                    let (slot, m, b) = if sxx <= syy {
                        (0, MXX, bx)
                    } else {
                        (1, MYY, by)
                    };
                    match self.step_up(q[m]) {
                        Some(n) => q[m] = n,
                        None => break,
                    }
                    var[slot] = self.value(m, q[m]) - b * b;
                }
            }
        }
        if fixed {
            st.psd_fixes += 1;
        }
        // Covariance error of what is stored against the float chain.
        let truth = [
            t[MXX] - t[BX] * t[BX],
            t[MYY] - t[BY] * t[BY],
            t[MXY] - t[BX] * t[BY],
        ];
        let err = (var[0] - truth[0])
            .abs()
            .max((var[1] - truth[1]).abs())
            .max((sxy - truth[2]).abs());
        st.max_cov_error = st.max_cov_error.max(err);
    }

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
