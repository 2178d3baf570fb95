//! The sRGB transfer curve as evidence and as a repair. A colour tag on a normal map says
//! nothing (authoring tools tag every PNG), so values are read as linear (SPEC section 1);
//! what is evidence is the content: values pushed through the sRGB encoding curve decode, as
//! linear, to normals that are too long and lean towards +x +y (flat (0, 0, 1) becomes about
//! (0.47, 0.47, 1.0), length 1.2), while decoding them through the curve first gives unit
//! normals.

use crate::input::{RawImage, Samples};

/// The sRGB decoding curve (IEC 61966-2-1), encoded value in [0, 1] to linear.
pub fn to_linear(c: f64) -> f64 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// The sRGB encoding curve, linear in [0, 1] to encoded (values outside are clamped first,
/// as a display does).
pub fn from_linear(v: f64) -> f64 {
    let v = v.clamp(0.0, 1.0);
    if v <= 0.003_130_8 {
        v * 12.92
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

/// How far from unit normals the texels decode, read both ways: the mean length error plus
/// the mean tilt `|mean x| + |mean y|` (a real map's slopes average near zero; the curve
/// pushes both towards +0.47).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Evidence {
    /// With the values read as linear.
    pub as_linear: f64,
    /// With the values decoded through the sRGB curve first.
    pub through_curve: f64,
    /// Texels sampled.
    pub samples: usize,
}

/// [`Evidence::as_linear`] above which a map is out of the range of real maps (the ten in
/// `../shared/data/normal_maps` measure 0.004-0.31, their sRGB-encoded copies 1.03-1.15:
/// docs/VALIDATION.md).
pub const LINEAR_ERROR_THRESHOLD: f64 = 0.4;

/// The curve's decode must bring the score at least this much closer to unit normals.
pub const IMPROVEMENT_FACTOR: f64 = 3.0;

/// Texels sampled (evenly over the image) by [`evidence`].
const SAMPLES: usize = 1 << 16;

/// The evidence of an integer RGB(A) image (`None` for float images, which are not stored
/// through a transfer curve, and for fewer than three channels, whose z is not stored).
pub fn evidence(raw: &RawImage) -> Option<Evidence> {
    if raw.is_float() || raw.channels < 3 {
        return None;
    }
    let n = raw.texels();
    let step = n.div_ceil(SAMPLES).max(1);
    // 8-bit codes through the curve from a table (65,536 texels x 3 powf otherwise).
    let table: Option<Vec<f64>> = matches!(raw.samples, Samples::U8(_))
        .then(|| (0..256).map(|q| to_linear(q as f64 / 255.0)).collect());
    let curve = |c: f64| match &table {
        Some(t) => t[(c * 255.0).round() as usize],
        None => to_linear(c),
    };
    // Per reading: summed length error, summed x, summed y.
    let mut sums = [[0.0f64; 3]; 2];
    let mut count = 0usize;
    for i in (0..n).step_by(step) {
        let c = [0, 1, 2].map(|k| raw.sample(i, k) as f64);
        for (sum, linear) in sums.iter_mut().zip([false, true]) {
            let v = c.map(|c| 2.0 * if linear { curve(c) } else { c } - 1.0);
            let length = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            sum[0] += (length - 1.0).abs();
            sum[1] += v[0];
            sum[2] += v[1];
        }
        count += 1;
    }
    let score = |s: [f64; 3]| (s[0] + s[1].abs() + s[2].abs()) / count as f64;
    Some(Evidence {
        as_linear: score(sums[0]),
        through_curve: score(sums[1]),
        samples: count,
    })
}

impl Evidence {
    /// The values were pushed through the sRGB curve.
    pub fn srgb_encoded(&self) -> bool {
        self.as_linear > LINEAR_ERROR_THRESHOLD
            && self.through_curve * IMPROVEMENT_FACTOR < self.as_linear
    }
}

/// The image with its integer samples decoded through the sRGB curve (`--decode-srgb`), as
/// 16-bit samples so that the curve's dark end keeps its precision. Float images are
/// returned as they are.
pub fn decode_curve(raw: RawImage) -> RawImage {
    let max = |bits: u32| ((1u32 << bits) - 1) as f64;
    let table = |bits: u32| -> Vec<u16> {
        (0..=max(bits) as u32)
            .map(|q| (to_linear(q as f64 / max(bits)) * 65535.0).round() as u16)
            .collect()
    };
    let samples = match &raw.samples {
        Samples::U8(v) => {
            let t = table(8);
            Samples::U16(v.iter().map(|&q| t[q as usize]).collect())
        }
        Samples::U16(v) => {
            let t = table(16);
            Samples::U16(v.iter().map(|&q| t[q as usize]).collect())
        }
        Samples::F32(_) => return raw,
    };
    RawImage { samples, ..raw }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_curve_matches_its_definition_at_known_points() {
        assert_eq!(to_linear(0.0), 0.0);
        assert!((to_linear(1.0) - 1.0).abs() < 1e-12);
        // 0.5 encoded is 0.2140 linear (the standard's tables).
        assert!((to_linear(0.5) - 0.214_041).abs() < 1e-6);
        // Continuous at the junction.
        let j = 0.04045;
        assert!((j / 12.92 - ((j + 0.055) / 1.055f64).powf(2.4)).abs() < 1e-7);
    }

    #[test]
    fn the_encoding_inverts_the_curve_and_clamps_like_a_display() {
        // 0.2140 linear is 0.5 encoded (the standard's tables); below the junction it is x12.92.
        assert!((from_linear(0.214_041) - 0.5).abs() < 1e-6);
        assert!((from_linear(0.001) - 0.012_92).abs() < 1e-12);
        for i in 0..=1000 {
            let c = i as f64 / 1000.0;
            assert!((from_linear(to_linear(c)) - c).abs() < 1e-9, "{c}");
        }
        assert_eq!(from_linear(-0.5), 0.0);
        assert!((from_linear(7.0) - 1.0).abs() < 1e-12);
    }
}
