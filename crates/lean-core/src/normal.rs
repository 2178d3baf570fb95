//! Decoding texels into unit tangent-space normals (SPEC section 1), counting every repair.

use crate::error::{Error, Param, Result};

mod map;
mod sampler;
mod stats;

pub use map::NormalMap;
pub use sampler::decode_normals;
pub(crate) use sampler::{Sample, Sampler};
pub use stats::DecodeStats;
pub(crate) use stats::Tally;

/// Default `z_min`: cos 85 deg. Slopes stay below tan 85 deg ~ 11.4, so second moments
/// stay below ~131, well inside float16 and with usable unorm precision.
pub const DEFAULT_Z_MIN: f32 = 0.087_155_74;

/// Decoded lengths further than this from 1 count as "not unit" (8-bit quantisation alone
/// gives at most ~0.01).
pub const UNIT_TOLERANCE: f32 = 0.05;

/// Y convention of the input's green channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum YConvention {
    /// OpenGL / glTF: green = +Y (the default, and what the outputs use).
    #[default]
    YUp,
    /// DirectX: green = -Y; converted by negating y on decode.
    YDown,
}

crate::named!(YConvention, "Y convention", [YConvention::YUp => "y-up", YConvention::YDown => "y-down"]);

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
    /// The decoded x and y are multiplied by this before the normal is renormalised (glTF's
    /// `normalTexture.scale`: `normalize((2c - 1) * (s, s, 1))`); 1 leaves them as stored.
    pub xy_scale: f32,
}

impl DecodeOptions {
    /// Refuse values no decode can use: `z_min` outside (0, 1).
    pub fn check(&self) -> Result<()> {
        if !(self.z_min > 0.0 && self.z_min < 1.0) {
            return Err(Error::invalid(
                Param::ZMin,
                format!("{} must be in (0, 1)", self.z_min),
            ));
        }
        if !(self.xy_scale.is_finite() && self.xy_scale > 0.0) {
            return Err(Error::invalid(
                Param::NormalScale,
                format!("{} must be a positive number", self.xy_scale),
            ));
        }
        Ok(())
    }
}

impl Default for DecodeOptions {
    fn default() -> Self {
        Self {
            y: YConvention::YUp,
            z_min: DEFAULT_Z_MIN,
            float_encoding: FloatEncoding::Auto,
            layout: None,
            xy_scale: 1.0,
        }
    }
}
