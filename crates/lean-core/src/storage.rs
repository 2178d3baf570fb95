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

pub mod block;
mod codec;
mod early;
mod level0_memo;
mod packer;
mod plain;
mod psd;
mod rgba16f;
mod texture_format;

use codec::{BX, BY, Codec, MXX, MXY, MYY, covariance};
pub use early::{EarlyPacker, PackScratch};
pub use packer::{KeptLevelOne, PackOptions, PackStats, PackedChain, PackedLevel, Packer};
use packer::{RowScratch, check_base_variance};
pub use plain::{
    LevelOrder, MAX_TEXTURE_SIDE, PlainLevel, PlainTexture, TextureShape, level_bytes,
    texel_type_name, texel_types,
};
pub use texture_format::TextureFormat;

use crate::error::{Error, Param, Result};
use crate::mip::LeanChain;
use crate::moments::LeanTexel;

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

    /// A unorm format's largest code (255 or 65535); 1 for the float formats, which have none.
    pub(crate) fn unorm_max(self) -> f32 {
        match self {
            StorageFormat::Rgba8Unorm => 255.0,
            StorageFormat::Rgba16Unorm => 65535.0,
            StorageFormat::Rgba16F | StorageFormat::Rgba32F => 1.0,
        }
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
            level_one: None,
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
        // No value table: a texel reads each code once.
        let c = Codec {
            format: self,
            sc: sc as f64,
            bv: 0.0,
            f64_moments: false,
            values8: None,
            level0: None,
            owner: 0,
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
/// `x.round() as u32` for `x` in 0..=65535 (NaN gives 0, as the cast of NaN does) without a
/// call (SSE2 has no rounding instruction): the whole part and the fraction, both exact,
/// rounded half up, which for non-negative `x` is `round`'s half away from zero.
#[inline]
pub(crate) fn round_code(x: f64) -> u32 {
    let whole = x as u32;
    whole + (x - whole as f64 >= 0.5) as u32
}

fn clip_bound(max_b: f32, bv: f64) -> f32 {
    ((max_b as f64).powi(2) + bv).sqrt() as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The auto scale's 1/64 floor is a default: a scale the user gives may be smaller for a
    /// nearly flat map (finer codes for its slopes), and only a scale below the map's largest
    /// slope is refused, naming that slope.
    #[test]
    fn a_given_scale_below_the_auto_floor_stores_a_nearly_flat_map() {
        use crate::mip::{EdgeMode, LeanChain, Precision};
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
