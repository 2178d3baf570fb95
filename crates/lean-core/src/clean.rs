//! CLEAN mapping (Olano & Baker 2010, section 5): the isotropic variant of LEAN in one texture,
//! `(B.x, B.y, m, 1)` with `m = (M.xx + M.yy) / 2`, the mean of the two second moments. It
//! filters linearly like LEAN (every channel is a footprint average), and its lobe is the
//! isotropic Gaussian centred on `B` with the per-axis variance `m - |B|^2 / 2` (the mean of
//! `Sigma.xx` and `Sigma.yy`): half the bytes of the pair, at the price of the covariance's
//! anisotropy and correlation.

mod texture;

pub use texture::{
    CleanBands, CleanLevelOne, CleanStorage, CleanTexture, HandedLevelOne, LevelOneMoments,
    PackedLevelOne, check_format, texture, texture_with,
};

use crate::storage::TextureFormat;

/// Bytes a texel of a CLEAN texture in `format`: one RGBA texel, or a 16-byte BC6H block
/// per 16 texels.
pub fn bytes_per_texel(format: TextureFormat) -> f64 {
    match format {
        TextureFormat::Plain(f) => f.bytes_per_texel() as f64,
        TextureFormat::Bc => 1.0,
    }
}

use glam::DVec2;

use crate::eval::Lobe;
use crate::mip::LeanChain;

/// One CLEAN texel, in linear units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CleanTexel {
    /// Mean slope `B`.
    pub b: [f64; 2],
    /// `(M.xx + M.yy) / 2`.
    pub m: f64,
}

impl CleanTexel {
    /// Texel `(x, y)` of level `k` of `chain`.
    pub fn of_chain(chain: &LeanChain, k: usize, x: u32, y: u32) -> Self {
        Self::from_moments(chain.texel_f64(k, x, y))
    }

    /// From a chain texel's eight moments (layout order).
    pub fn from_moments(t: [f64; 8]) -> Self {
        Self {
            b: [t[4], t[5]],
            m: (t[6] + t[7]) / 2.0,
        }
    }

    /// The four channels a CLEAN texture stores: `(B.x, B.y, m, 1)`.
    pub fn channels(&self) -> [f64; 4] {
        [self.b[0], self.b[1], self.m, 1.0]
    }

    /// From a texel's stored channels (the fourth, 1, is not read).
    pub fn from_channels(c: [f64; 4]) -> Self {
        Self {
            b: [c[0], c[1]],
            m: c[2],
        }
    }

    /// The slope variance per axis, `m - |B|^2 / 2`, clamped at 0 (rounding can leave it
    /// slightly negative where the footprint is flat).
    pub fn variance(&self) -> f64 {
        (self.m - (self.b[0] * self.b[0] + self.b[1] * self.b[1]) / 2.0).max(0.0)
    }

    /// The lobe: isotropic, centred on `B`, the per-axis variance plus `base_variance`, with
    /// the guards of [`Lobe::from_covariance`].
    pub fn lobe(&self, base_variance: f64) -> Lobe {
        let v = self.variance();
        Lobe::from_covariance(DVec2::from(self.b), [v, v, 0.0], base_variance)
    }
}
