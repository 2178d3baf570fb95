//! What decoding found and repaired: the counts a bake reports ([`DecodeStats`]), gathered
//! row by row ([`Tally`]) and summed in row order.

use serde::Serialize;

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
    /// Decoded length further than `UNIT_TOLERANCE` from 1.
    pub non_unit: u64,
    /// Mean decoded length over finite, non-zero texels.
    pub mean_length: f64,
    /// Integer RGB input: texels that would be unit length (within `UNIT_TOLERANCE`) if blue
    /// held `z` directly in 0..1 instead of `z*0.5+0.5` (the `invalid-z` hypothesis test).
    pub blue_direct_unit: u64,
}

impl DecodeStats {
    /// Texels that were replaced by the flat normal.
    pub fn invalid(&self) -> u64 {
        self.non_finite + self.zero_length
    }
}

/// One row's counts while decoding.
#[derive(Default)]
pub(crate) struct Tally {
    pub(super) st: DecodeStats,
    /// Sum of the decoded lengths of measured texels.
    pub(super) length_sum: f64,
}

impl Tally {
    /// The rows' counts, summed in row order (independent of the thread count).
    pub(crate) fn total(rows: Vec<Tally>) -> DecodeStats {
        let mut stats = DecodeStats::default();
        let mut length_sum = 0.0f64;
        for t in rows {
            let st = t.st;
            stats.texels += st.texels;
            stats.non_finite += st.non_finite;
            stats.zero_length += st.zero_length;
            stats.z_nonpositive += st.z_nonpositive;
            stats.clamped += st.clamped;
            stats.non_unit += st.non_unit;
            stats.blue_direct_unit += st.blue_direct_unit;
            length_sum += t.length_sum;
        }
        let measured = stats.texels - stats.invalid();
        stats.mean_length = if measured > 0 {
            length_sum / measured as f64
        } else {
            0.0
        };
        stats
    }
}
