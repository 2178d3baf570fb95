//! Decoding texels into unit tangent-space normals (SPEC section 1), counting every repair.

use glam::Vec3;
use rayon::prelude::*;
use serde::Serialize;

use crate::error::{Error, Result};
use crate::input::{RawImage, Samples};

/// Default `z_min`: cos 85 deg. Slopes stay below tan 85 deg ~ 11.4, so second moments
/// stay below ~131, well inside float16 and with usable unorm precision.
pub const DEFAULT_Z_MIN: f32 = 0.087_155_74;

/// Decoded lengths further than this from 1 count as "not unit" (8-bit quantisation alone
/// gives at most ~0.01).
pub const UNIT_TOLERANCE: f32 = 0.05;

/// Y convention of the input's green channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum YConvention {
    /// OpenGL / glTF: green = +Y (the default, and what the outputs use).
    #[default]
    YUp,
    /// DirectX: green = -Y; converted by negating y on decode.
    YDown,
}

/// How float (EXR) samples encode a normal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FloatEncoding {
    /// Decide from the data: signed when any x/y sample is clearly negative or x, y do not
    /// average near 0.5; unorm-encoded otherwise.
    #[default]
    Auto,
    /// Components stored directly in [-1, 1].
    Signed,
    /// Components stored as `c = n*0.5 + 0.5`, like an integer map.
    Unorm,
}

/// Which channels hold the normal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ChannelLayout {
    /// x, y, z in R, G, B.
    #[default]
    Rgb,
    /// x, y in R, G; `z = sqrt(max(0, 1 - x^2 - y^2))` (BC5-style).
    Rg,
}

/// Options for [`decode_normals`].
#[derive(Debug, Clone, Copy)]
pub struct DecodeOptions {
    pub y: YConvention,
    /// Normals with `z < z_min` are tilted back to `z = z_min` (direction of xy kept).
    pub z_min: f32,
    pub float_encoding: FloatEncoding,
    /// `None`: RGB when the image has three colour channels, RG for a two-channel EXR.
    pub layout: Option<ChannelLayout>,
}

impl Default for DecodeOptions {
    fn default() -> Self {
        Self {
            y: YConvention::YUp,
            z_min: DEFAULT_Z_MIN,
            float_encoding: FloatEncoding::Auto,
            layout: None,
        }
    }
}

/// What decoding found and repaired. Every texel is counted in `texels`; the other counts
/// may overlap.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct DecodeStats {
    pub texels: u64,
    /// NaN or Inf samples; the texel became (0, 0, 1).
    pub non_finite: u64,
    /// Decoded vector of (near) zero length; the texel became (0, 0, 1).
    pub zero_length: u64,
    /// Decoded `z <= 0` (before the clamp).
    pub z_nonpositive: u64,
    /// Tilted back to `z = z_min`.
    pub clamped: u64,
    /// Decoded length further than [`UNIT_TOLERANCE`] from 1.
    pub non_unit: u64,
    /// Mean decoded length over finite, non-zero texels.
    pub mean_length: f64,
    /// Integer RGB input: texels that would be unit length (within [`UNIT_TOLERANCE`]) if blue
    /// held `z` directly in 0..1 instead of `z*0.5+0.5` (the `invalid-z` hypothesis test).
    pub blue_direct_unit: u64,
}

impl DecodeStats {
    /// Texels that were replaced by the flat normal.
    pub fn invalid(&self) -> u64 {
        self.non_finite + self.zero_length
    }
}

/// A map of unit normals, row-major, top row first.
#[derive(Debug, Clone, PartialEq)]
pub struct NormalMap {
    width: u32,
    height: u32,
    data: Vec<Vec3>,
}

impl NormalMap {
    /// Build from unit normals (not checked: callers that build maps by hand own that).
    pub fn new(width: u32, height: u32, data: Vec<Vec3>) -> Result<Self> {
        if width == 0 || height == 0 || data.len() != width as usize * height as usize {
            return Err(Error::Parameter(format!(
                "normal map of {width}x{height} needs {} texels, got {}",
                width as u64 * height as u64,
                data.len()
            )));
        }
        Ok(Self {
            width,
            height,
            data,
        })
    }

    /// Build by evaluating `f(x, y)` per texel; the result is normalised.
    pub fn from_fn(width: u32, height: u32, f: impl Fn(u32, u32) -> Vec3) -> Self {
        let data = (0..height)
            .flat_map(|y| (0..width).map(move |x| (x, y)))
            .map(|(x, y)| f(x, y).normalize())
            .collect();
        Self {
            width,
            height,
            data,
        }
    }

    pub fn width(&self) -> u32 {
        self.width
    }
    pub fn height(&self) -> u32 {
        self.height
    }
    /// All normals, row-major.
    pub fn data(&self) -> &[Vec3] {
        &self.data
    }
    /// Normal at (x, y).
    #[inline]
    pub fn get(&self, x: u32, y: u32) -> Vec3 {
        self.data[y as usize * self.width as usize + x as usize]
    }
}

/// Decode `raw` into unit normals.
///
/// Steps per texel: read x, y, z (integer: `2c - 1`; float: see [`FloatEncoding`]), negate y
/// for [`YConvention::YDown`], rebuild z for RG, replace non-finite or zero vectors by
/// (0,0,1), normalise, and tilt normals below `z_min` back to `z_min`.
pub fn decode_normals(raw: &RawImage, opts: &DecodeOptions) -> Result<(NormalMap, DecodeStats)> {
    if !(opts.z_min > 0.0 && opts.z_min < 1.0) {
        return Err(Error::Parameter(format!(
            "z_min must be in (0, 1), got {}",
            opts.z_min
        )));
    }
    let layout = match opts.layout {
        Some(l) => l,
        None if raw.channels == 2 && raw.info.container == "exr" => ChannelLayout::Rg,
        None => ChannelLayout::Rgb,
    };
    if !raw.has_color() && layout == ChannelLayout::Rgb {
        return Err(Error::input(
            "height-map",
            "greyscale image: this is a height map, not a normal map (use --from-height)",
        ));
    }
    let signed = raw.is_float() && float_is_signed(raw, opts.float_encoding);
    let y_sign = if opts.y == YConvention::YDown {
        -1.0
    } else {
        1.0
    };
    let z_min = opts.z_min;
    let xy_max = (1.0 - z_min * z_min).sqrt();
    let width = raw.width as usize;

    let sampler = Sampler {
        signed,
        y_sign,
        layout,
        z_min,
        xy_max,
        channels: raw.channels as usize,
        // The blue-as-z-in-0..1 hypothesis of `invalid-z` applies to integer RGB input.
        count_blue_direct: !raw.is_float() && raw.channels >= 3 && layout == ChannelLayout::Rgb,
    };
    // Rows decode in parallel straight into the map; each yields its partial counts, reduced
    // in row order so the result does not depend on the thread count.
    let mut data = vec![Vec3::Z; raw.texels()];
    let row_len = width * sampler.channels;
    let rows: Vec<(DecodeStats, f64)> = match &raw.samples {
        Samples::U8(v) => sampler.decode(v, row_len, &mut data, width, |s| s as f32 / 255.0),
        Samples::U16(v) => sampler.decode(v, row_len, &mut data, width, |s| s as f32 / 65535.0),
        Samples::F32(v) => sampler.decode(v, row_len, &mut data, width, |s| s),
    };
    let mut stats = DecodeStats::default();
    let mut length_sum = 0.0f64;
    for (st, row_length_sum) in rows {
        stats.texels += st.texels;
        stats.non_finite += st.non_finite;
        stats.zero_length += st.zero_length;
        stats.z_nonpositive += st.z_nonpositive;
        stats.clamped += st.clamped;
        stats.non_unit += st.non_unit;
        stats.blue_direct_unit += st.blue_direct_unit;
        length_sum += row_length_sum;
    }
    let measured = stats.texels - stats.invalid();
    stats.mean_length = if measured > 0 {
        length_sum / measured as f64
    } else {
        0.0
    };
    Ok((
        NormalMap {
            width: raw.width,
            height: raw.height,
            data,
        },
        stats,
    ))
}

/// How one decode reads texels (the options, resolved once).
struct Sampler {
    signed: bool,
    y_sign: f32,
    layout: ChannelLayout,
    z_min: f32,
    xy_max: f32,
    channels: usize,
    count_blue_direct: bool,
}

impl Sampler {
    /// Decode all rows of `samples` (in the file's sample type `S`) into `out`.
    fn decode<S: Copy + Sync>(
        &self,
        samples: &[S],
        row_len: usize,
        out: &mut [Vec3],
        width: usize,
        unit: impl Fn(S) -> f32 + Sync,
    ) -> Vec<(DecodeStats, f64)> {
        out.par_chunks_mut(width)
            .zip(samples.par_chunks(row_len))
            .map(|(out, row)| {
                let mut st = DecodeStats {
                    texels: width as u64,
                    ..Default::default()
                };
                let mut length_sum = 0.0f64;
                for (n, px) in out.iter_mut().zip(row.chunks_exact(self.channels)) {
                    let read = |c: usize| {
                        let v = unit(px[c]);
                        if self.signed { v } else { 2.0 * v - 1.0 }
                    };
                    let x = read(0);
                    let y = read(1) * self.y_sign;
                    let z = match self.layout {
                        ChannelLayout::Rgb => read(2),
                        ChannelLayout::Rg => (1.0 - x * x - y * y).max(0.0).sqrt(),
                    };
                    if self.count_blue_direct {
                        // |length - 1| < 0.05 with blue read as z itself.
                        let b = unit(px[2]);
                        let l2 = x * x + y * y + b * b;
                        st.blue_direct_unit += (l2 > 0.9025 && l2 < 1.1025) as u64;
                    }
                    *n = repair(
                        Vec3::new(x, y, z),
                        self.z_min,
                        self.xy_max,
                        &mut st,
                        &mut length_sum,
                    );
                }
                (st, length_sum)
            })
            .collect()
    }
}

/// One texel's repair; `length_sum` accumulates the decoded lengths of measured texels.
#[inline]
fn repair(v: Vec3, z_min: f32, xy_max: f32, st: &mut DecodeStats, length_sum: &mut f64) -> Vec3 {
    if !v.is_finite() {
        st.non_finite += 1;
        return Vec3::Z;
    }
    let len = v.length();
    if len < 1e-6 {
        st.zero_length += 1;
        return Vec3::Z;
    }
    *length_sum += len as f64;
    if (len - 1.0).abs() > UNIT_TOLERANCE {
        st.non_unit += 1;
    }
    let n = v / len;
    if n.z <= 0.0 {
        st.z_nonpositive += 1;
    }
    if n.z >= z_min {
        return n;
    }
    st.clamped += 1;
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
