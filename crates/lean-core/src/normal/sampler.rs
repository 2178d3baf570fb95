//! The row decoder: samples of any type to unit normals with every repair counted, eight
//! texels at a time, with an AVX2 build where the CPU has it.

use glam::Vec3;
use rayon::prelude::*;

use super::map::NormalMap;
use super::stats::{DecodeStats, Tally};
use super::{ChannelLayout, DecodeOptions, FloatEncoding, UNIT_TOLERANCE, YConvention};
use crate::error::{Error, Result};
use crate::input::{RawImage, Samples};

/// Decode `raw` into unit normals.
///
/// Steps per texel: read x, y, z (integer: `2c - 1`; float: see [`FloatEncoding`]), negate y
/// for [`YConvention::YDown`], rebuild z for RG, replace non-finite or zero vectors by
/// (0,0,1), normalise, and tilt normals below `z_min` back to `z_min`.
pub fn decode_normals(raw: &RawImage, opts: &DecodeOptions) -> Result<(NormalMap, DecodeStats)> {
    let sampler = Sampler::new(raw, opts)?;
    // Rows decode in parallel straight into the map; each yields its partial counts, reduced
    // in row order so the result does not depend on the thread count.
    let width = raw.width as usize;
    let mut data = vec![Vec3::Z; raw.texels()];
    let row_len = width * sampler.channels;
    let rows: Vec<Tally> = match &raw.samples {
        Samples::U8(v) => sampler.decode_all(v, row_len, &mut data, width),
        Samples::U16(v) => sampler.decode_all(v, row_len, &mut data, width),
        Samples::F32(v) => sampler.decode_all(v, row_len, &mut data, width),
    };
    let stats = Tally::total(rows);
    Ok((NormalMap::of_vectors(raw.width, raw.height, data), stats))
}

/// A sample type of a decoded image: unorm integers, or floats.
pub(crate) trait Sample: Copy + Sync {
    /// The signed component: `2 c / max - 1` for an integer code `c` (looked up in `table`,
    /// see [`signed_code`]), a float as stored when `signed`, else `2 v - 1`.
    fn component(self, signed: bool, table: &Components) -> f32;
}
impl Sample for u8 {
    #[inline]
    fn component(self, _: bool, table: &Components) -> f32 {
        table.u8[self as usize]
    }
}
impl Sample for u16 {
    #[inline]
    fn component(self, _: bool, table: &Components) -> f32 {
        match &table.u16 {
            Some(t) => t[self as usize],
            None => signed_code(self as i32, 65535),
        }
    }
}
impl Sample for f32 {
    #[inline]
    fn component(self, signed: bool, _: &Components) -> f32 {
        if signed { self } else { 2.0 * self - 1.0 }
    }
}

/// `2 c / max - 1` for an integer code `c`, correctly rounded: `(2c - max) / max` has an exact
/// numerator. (Computing `2 (c / max) - 1` in f32 cancels near the middle code, where a
/// near-flat normal's x and y live: up to 1.5e-5 relative error, which the z clamp
/// magnifies into a visible turn of a downward normal's direction.)
#[inline]
fn signed_code(c: i32, max: i32) -> f32 {
    (2 * c - max) as f32 / max as f32
}

/// `2 c / max - 1` for every integer code `c` (integer samples are never `signed`).
#[derive(Debug, Clone)]
pub(crate) struct Components {
    u8: [f32; 256],
    /// Only for 16-bit images (256 KiB).
    u16: Option<Box<[f32]>>,
}

impl Components {
    fn new(raw: &RawImage) -> Self {
        Self {
            u8: std::array::from_fn(|c| signed_code(c as i32, 255)),
            u16: matches!(raw.samples, Samples::U16(_))
                .then(|| (0..=65535).map(|c| signed_code(c, 65535)).collect()),
        }
    }
}

/// How one decode reads texels (the options, resolved once).
#[derive(Debug, Clone)]
pub(crate) struct Sampler {
    signed: bool,
    y_sign: f32,
    layout: ChannelLayout,
    z_min: f32,
    xy_max: f32,
    /// `DecodeOptions::xy_scale`.
    xy_scale: f32,
    channels: usize,
    count_blue_direct: bool,
    table: Components,
}

impl Sampler {
    /// Resolve `opts` for `raw` (only its header is read, but for float samples, whose
    /// encoding [`FloatEncoding::Auto`] decides from the data).
    pub(crate) fn new(raw: &RawImage, opts: &DecodeOptions) -> Result<Self> {
        opts.check()?;
        let layout = match opts.layout {
            Some(l) => l,
            None if raw.channels == 2 && raw.info.container == "exr" => ChannelLayout::Rg,
            None => ChannelLayout::Rgb,
        };
        if !raw.has_color() && layout == ChannelLayout::Rgb {
            return Err(Error::input(
                "height-map",
                "greyscale image: this is a height map, not a normal map (convert it with height::normals_from_height)",
            ));
        }
        let z_min = opts.z_min;
        Ok(Self {
            signed: raw.is_float() && float_is_signed(raw, opts.float_encoding),
            y_sign: if opts.y == YConvention::YDown {
                -1.0
            } else {
                1.0
            },
            layout,
            z_min,
            xy_max: (1.0 - z_min * z_min).sqrt(),
            xy_scale: opts.xy_scale,
            channels: raw.channels as usize,
            // The blue-as-z-in-0..1 hypothesis of `invalid-z` applies to integer RGB input.
            count_blue_direct: !raw.is_float() && raw.channels >= 3 && layout == ChannelLayout::Rgb,
            table: Components::new(raw),
        })
    }

    /// Decode texels `texels` (row-major indices) of `raw` into `out`, without counting.
    pub(super) fn decode_texels(
        &self,
        raw: &RawImage,
        texels: std::ops::Range<usize>,
        out: &mut [Vec3],
    ) {
        let px = texels.start * self.channels..texels.end * self.channels;
        let mut none = Tally::default();
        match &raw.samples {
            Samples::U8(v) => self.decode_row::<_, false>(&v[px], out, &mut none),
            Samples::U16(v) => self.decode_row::<_, false>(&v[px], out, &mut none),
            Samples::F32(v) => self.decode_row::<_, false>(&v[px], out, &mut none),
        }
    }

    /// Samples per texel.
    pub(crate) fn channels(&self) -> usize {
        self.channels
    }

    /// Decode all rows of `samples` into `out`, rows in parallel, one tally per row.
    fn decode_all<S: Sample>(
        &self,
        samples: &[S],
        row_len: usize,
        out: &mut [Vec3],
        width: usize,
    ) -> Vec<Tally> {
        out.par_chunks_mut(width)
            .zip(samples.par_chunks(row_len))
            .map(|(out, row)| {
                let mut t = Tally::default();
                self.decode_row::<_, true>(row, out, &mut t);
                t
            })
            .collect()
    }

    /// Decode the texels of `px` (whole texels of interleaved samples) into `out`; with
    /// `COUNT`, tally what was repaired (the one decode both map forms share, so they hold
    /// the same normals bit for bit).
    ///
    /// Texels go [`LANES`] at a time: the common case (finite, non-zero, above `z_min`) is
    /// straight-line arithmetic the compiler vectorises, and a group holding any other texel
    /// is redone by [`repair`] one texel at a time (the same operations, so the same bits).
    #[inline]
    pub(crate) fn decode_row<S: Sample, const COUNT: bool>(
        &self,
        px: &[S],
        out: &mut [Vec3],
        t: &mut Tally,
    ) {
        crate::simd::dispatch!(
            avx2 => self.decode_row_avx2::<S, COUNT>(px, out, t),
            self.decode_row_body::<S, COUNT>(px, out, t),
        )
    }

    /// [`Sampler::decode_row_body`] compiled for AVX2 (the same operations, so the same bits,
    /// on twice as many lanes).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn decode_row_avx2<S: Sample, const COUNT: bool>(
        &self,
        px: &[S],
        out: &mut [Vec3],
        t: &mut Tally,
    ) {
        self.decode_row_body::<S, COUNT>(px, out, t)
    }

    #[inline(always)]
    fn decode_row_body<S: Sample, const COUNT: bool>(
        &self,
        px: &[S],
        out: &mut [Vec3],
        t: &mut Tally,
    ) {
        if COUNT {
            t.st.texels += out.len() as u64;
        }
        let ch = self.channels;
        let read = |s: S| s.component(self.signed, &self.table);
        for (out, px) in out.chunks_mut(LANES).zip(px.chunks(LANES * ch)) {
            let k = out.len();
            let (mut x, mut y, mut z) = ([0.0f32; LANES], [0.0f32; LANES], [1.0f32; LANES]);
            for i in 0..k {
                x[i] = read(px[i * ch]);
                y[i] = read(px[i * ch + 1]) * self.y_sign;
                z[i] = match self.layout {
                    ChannelLayout::Rgb => read(px[i * ch + 2]),
                    ChannelLayout::Rg => (1.0 - x[i] * x[i] - y[i] * y[i]).max(0.0).sqrt(),
                };
            }
            // The stored vectors' lengths are what the validation counts: a scaled map is
            // no less unit-length for being scaled.
            let stored = (self.xy_scale != 1.0).then(|| {
                let mut l = [0.0f32; LANES];
                for i in 0..k {
                    l[i] = (x[i] * x[i] + y[i] * y[i] + z[i] * z[i]).sqrt();
                    x[i] *= self.xy_scale;
                    y[i] *= self.xy_scale;
                }
                l
            });
            // Vec3::length and Vec3 / f32, written out lane-wise.
            let mut len = [0.0f32; LANES];
            let mut n = [[0.0f32; LANES]; 3];
            let mut plain = true;
            for i in 0..LANES {
                len[i] = (x[i] * x[i] + y[i] * y[i] + z[i] * z[i]).sqrt();
                n[0][i] = x[i] / len[i];
                n[1][i] = y[i] / len[i];
                n[2][i] = z[i] / len[i];
                // NaN or Inf anywhere makes the length non-finite; NaN fails the comparisons.
                plain &= len[i] <= f32::MAX && len[i] >= 1e-6 && n[2][i] >= self.z_min;
            }
            if !plain {
                for i in 0..k {
                    let v = Vec3::new(x[i], y[i], z[i]);
                    out[i] = repair::<COUNT>(v, self.z_min, self.xy_max, t);
                }
            } else {
                for i in 0..k {
                    out[i] = Vec3::new(n[0][i], n[1][i], n[2][i]);
                }
                if COUNT {
                    // The group's lengths summed in f64 (one add to the row's sum per group:
                    // no chain of dependent adds per texel).
                    let mut l64 = [0.0f64; LANES];
                    let mut non_unit = 0u32;
                    let counted = stored.as_ref().unwrap_or(&len);
                    for (w, &l) in l64.iter_mut().zip(&counted[..k]) {
                        *w = l as f64;
                        non_unit += ((l - 1.0).abs() > UNIT_TOLERANCE) as u32;
                    }
                    // A tree, not a chain of dependent adds.
                    let [a, b, c, d, e, f, g, h] = l64;
                    t.length_sum += ((a + b) + (c + d)) + ((e + f) + (g + h));
                    t.st.non_unit += non_unit as u64;
                }
            }
            if COUNT && self.count_blue_direct {
                let mut direct = 0u32;
                for i in 0..k {
                    // |length - 1| < 0.05 with blue read as z itself: blue's unit value
                    // c / max is (z + 1) / 2 to within an ulp, plenty for a 5% test.
                    let b = 0.5 * z[i] + 0.5;
                    let l2 = x[i] * x[i] + y[i] * y[i] + b * b;
                    direct += ((l2 > 0.9025) & (l2 < 1.1025)) as u32;
                }
                t.st.blue_direct_unit += direct as u64;
            }
        }
    }
}

/// Texels decoded together (two SSE or one AVX register of f32).
const LANES: usize = 8;

/// One texel's repair; with `COUNT`, tallied.
#[inline]
fn repair<const COUNT: bool>(v: Vec3, z_min: f32, xy_max: f32, t: &mut Tally) -> Vec3 {
    if !v.is_finite() {
        if COUNT {
            t.st.non_finite += 1;
        }
        return Vec3::Z;
    }
    let mut len = v.length();
    let mut v = v;
    let mut scale = 1.0f32;
    if len == f32::INFINITY {
        // Finite components whose squares overflow (floats beyond ~1.8e19): normalise the
        // vector scaled by its largest component instead.
        scale = v.abs().max_element();
        v /= scale;
        len = v.length();
    }
    if len < 1e-6 {
        if COUNT {
            t.st.zero_length += 1;
        }
        return Vec3::Z;
    }
    if COUNT {
        let true_len = len as f64 * scale as f64;
        t.length_sum += true_len;
        if (true_len - 1.0).abs() > UNIT_TOLERANCE as f64 {
            t.st.non_unit += 1;
        }
    }
    let n = v / len;
    if COUNT && n.z <= 0.0 {
        t.st.z_nonpositive += 1;
    }
    if n.z >= z_min {
        return n;
    }
    if COUNT {
        t.st.clamped += 1;
    }
    let xy = glam::Vec2::new(n.x, n.y);
    let l = xy.length();
    if l < 1e-12 {
        // Straight down: no direction to keep. Treat as flat rather than invent a tilt.
        return Vec3::Z;
    }
    let xy = xy * (xy_max / l);
    Vec3::new(xy.x, xy.y, z_min)
}

/// Decide whether float samples are signed normals or unorm-encoded ones.
fn float_is_signed(raw: &RawImage, enc: FloatEncoding) -> bool {
    match enc {
        FloatEncoding::Signed => true,
        FloatEncoding::Unorm => false,
        FloatEncoding::Auto => {
            let n = raw.texels();
            let (mut min, mut sum) = (f64::INFINITY, 0.0f64);
            let mut count = 0usize;
            for i in 0..n {
                for c in 0..2 {
                    let v = raw.sample(i, c);
                    if v.is_finite() {
                        min = min.min(v as f64);
                        sum += v as f64;
                        count += 1;
                    }
                }
            }
            let mean = if count > 0 { sum / count as f64 } else { 0.0 };
            min < -0.01 || !(0.25..=0.75).contains(&mean)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The AVX2 build of the row decoder gives the portable build's normals and counts,
    /// including hard texels (NaN, zero, downward, huge) and a partial group at the row's end.
    #[test]
    fn the_avx2_decoder_matches_the_portable_one() {
        #[cfg(target_arch = "x86_64")]
        if crate::simd::for_test("avx2", crate::simd::has_avx2()) {
            let mut v: Vec<f32> = (0..3 * 61)
                .map(|i| ((i * 7919) % 200) as f32 / 100.0 - 1.0)
                .collect();
            v[3..6].copy_from_slice(&[f32::NAN, 0.0, 1.0]);
            v[6..9].copy_from_slice(&[0.0, 0.0, 0.0]);
            v[9..12].copy_from_slice(&[0.1, 0.0, -1.0]);
            v[12..15].copy_from_slice(&[3e19, 1e19, 1.0]);
            let raw = RawImage {
                width: 61,
                height: 1,
                channels: 3,
                channel_names: Vec::new(),
                samples: Samples::F32(v.clone()),
                info: crate::input::SourceInfo {
                    container: "exr",
                    ..Default::default()
                },
            };
            let opts = DecodeOptions {
                float_encoding: FloatEncoding::Signed,
                ..DecodeOptions::default()
            };
            let sampler = Sampler::new(&raw, &opts).unwrap();
            let (mut a, mut b) = (vec![Vec3::ZERO; 61], vec![Vec3::ZERO; 61]);
            let (mut ta, mut tb) = (Tally::default(), Tally::default());
            sampler.decode_row_body::<f32, true>(&v, &mut a, &mut ta);
            // SAFETY: AVX2 was checked above.
            unsafe { sampler.decode_row_avx2::<f32, true>(&v, &mut b, &mut tb) };
            let bits = |v: &[Vec3]| {
                v.iter()
                    .flat_map(|n| n.to_array().map(f32::to_bits))
                    .collect::<Vec<_>>()
            };
            assert_eq!(bits(&a), bits(&b));
            assert_eq!(ta.st, tb.st);
            assert_eq!(ta.length_sum.to_bits(), tb.length_sum.to_bits());
            assert!(ta.st.non_finite == 1 && ta.st.zero_length == 1 && ta.st.clamped >= 1);
            return;
        }
        eprintln!("the_avx2_decoder_matches_the_portable_one: no AVX2 here, nothing to compare");
    }
}
