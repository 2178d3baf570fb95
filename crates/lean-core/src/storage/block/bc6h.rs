//! A BC6H encoder for signed half floats (`BC6H_SF16`), the one block format that holds
//! signed, unbounded values such as slopes as they are. Intel's ISPC compressor (the crate
//! the other block formats use) encodes unsigned BC6H only: a negative input comes back as
//! 65504. The baker stores the CLEAN texture's slopes offset to be positive in unsigned
//! BC6H instead (ISPC's encoder, all modes, an endpoint bit more); this encoder is what the
//! accuracy study measures that choice against (`lean_core::accuracy`, docs/FORMATS.md).
//! It is the project's own, small and exact to the D3D11 specification
//! (section 19.5.10): the four one-region modes (11 to 14: 10-bit endpoints, or 11, 12 and
//! 16-bit bases with 9, 8 and 4-bit deltas; 4-bit indices), every one tried on every block
//! and the one with the least squared error kept. The two-region modes (3-bit indices, 32
//! partitions) are left out: they help blocks split by a sharp edge, which is not what
//! decides the moments' cancellation (docs/FORMATS.md).
//!
//! BC6H interpolates in the integer domain of the half-float bit patterns (sign and
//! magnitude), so its palette is roughly logarithmic: the encoder fits the endpoints there,
//! along the block's principal axis, then refines them by least squares, and picks each
//! texel's index by its error in real values. Decoding is `bcdec_rs`'s, independent of this.

use half::f16;

/// Interpolation weights of a 4-bit index, out of 64.
const WEIGHTS: [i32; 16] = [0, 4, 9, 13, 17, 21, 26, 30, 34, 38, 43, 47, 51, 55, 60, 64];

/// A one-region mode: its 5 mode bits, the endpoint (or base) precision, and the delta's.
#[derive(Clone, Copy)]
struct Mode {
    bits: u32,
    base: u32,
    delta: Option<u32>,
}

const MODES: [Mode; 4] = [
    Mode {
        bits: 0b00011,
        base: 10,
        delta: None,
    },
    Mode {
        bits: 0b00111,
        base: 11,
        delta: Some(9),
    },
    Mode {
        bits: 0b01011,
        base: 12,
        delta: Some(8),
    },
    Mode {
        bits: 0b01111,
        base: 16,
        delta: Some(4),
    },
];

/// A `width` x `height` level of three signed channels a texel, row-major, padded to whole
/// blocks by repeating the last column and row (as `BlockFormat::encode` pads).
pub fn encode_level(width: u32, height: u32, values: &[f32]) -> Vec<u8> {
    use rayon::prelude::*;
    assert_eq!(values.len(), width as usize * height as usize * 3);
    let bw = width.div_ceil(4) as usize;
    let bh = height.div_ceil(4) as usize;
    let mut out = vec![0u8; bw * bh * 16];
    out.par_chunks_mut(16).enumerate().for_each(|(i, dst)| {
        let (bx, by) = (i % bw, i / bw);
        let texels: [[f32; 3]; 16] = std::array::from_fn(|t| {
            let x = (bx * 4 + t % 4).min(width as usize - 1);
            let y = (by * 4 + t / 4).min(height as usize - 1);
            let at = (y * width as usize + x) * 3;
            [values[at], values[at + 1], values[at + 2]]
        });
        dst.copy_from_slice(&encode_block(&texels));
    });
    out
}

/// Texel `(x, y)` of a level [`encode_level`] wrote, decoded signed (`bcdec_rs`).
pub fn decode_texel(width: u32, bytes: &[u8], x: u32, y: u32) -> [f32; 3] {
    let at = ((y / 4) as usize * width.div_ceil(4) as usize + (x / 4) as usize) * 16;
    let block = decode_block(&bytes[at..at + 16]);
    let t = ((y % 4) * 4 + x % 4) as usize * 3;
    [block[t], block[t + 1], block[t + 2]]
}

/// Every texel of a level [`encode_level`] wrote, three values each, row-major, each block
/// decoded once.
pub fn decode_level(width: u32, height: u32, bytes: &[u8]) -> Vec<f32> {
    let (w, bw) = (width as usize, width.div_ceil(4) as usize);
    let mut out = vec![0f32; w * height as usize * 3];
    for (i, block) in bytes.chunks_exact(16).enumerate() {
        let texels = decode_block(block);
        let (bx, by) = (i % bw, i / bw);
        for t in 0..16 {
            let (x, y) = (bx * 4 + t % 4, by * 4 + t / 4);
            if x < w && y < height as usize {
                out[(y * w + x) * 3..][..3].copy_from_slice(&texels[t * 3..t * 3 + 3]);
            }
        }
    }
    out
}

/// One block's 16 texels, row-major, decoded signed (`bcdec_rs`).
fn decode_block(block: &[u8]) -> [f32; 48] {
    let mut out = [0f32; 48];
    bcdec_rs::bc6h_float(block, &mut out, 12, true);
    out
}

/// Encode one 4x4 block: 16 texels row-major, three channels each. Non-finite values are
/// stored as 0 and magnitudes beyond half's largest, 65504, as 65504.
pub fn encode_block(texels: &[[f32; 3]; 16]) -> [u8; 16] {
    MODES
        .into_iter()
        .map(|mode| encode_in(mode, texels))
        .min_by(|a, b| a.2.total_cmp(&b.2))
        .expect("four modes")
        .0
}

/// One block in one mode: its bytes, the texels as they decode, and the squared error.
fn encode_in(mode: Mode, texels: &[[f32; 3]; 16]) -> ([u8; 16], [[f32; 3]; 16], f64) {
    let target: [[f64; 3]; 16] = std::array::from_fn(|t| texels[t].map(|v| to_unq(holdable(v))));
    let want: [[f32; 3]; 16] = std::array::from_fn(|t| texels[t].map(holdable));
    let (lo, hi) = principal_extent(&target);
    let mut ends = quantize_ends(mode, lo, hi);
    let mut indices = pick_indices(mode, &ends, &want);
    for _ in 0..2 {
        let Some((lo, hi)) = least_squares(&indices, &target) else {
            break;
        };
        let refit = quantize_ends(mode, lo, hi);
        let refit_indices = pick_indices(mode, &refit, &want);
        if refit_indices.1 >= indices.1 {
            break;
        }
        (ends, indices) = (refit, refit_indices);
    }
    let unq = ends.map(|e| e.map(|v| unquantize(v, mode.base)));
    let decoded = indices
        .0
        .map(|i| std::array::from_fn(|c| palette_value(unq[0][c], unq[1][c], WEIGHTS[i as usize])));
    (pack(mode, ends, indices.0), decoded, indices.1)
}

/// A value the block can hold: finite, within half's range.
fn holdable(v: f32) -> f32 {
    if v.is_finite() {
        v.clamp(-65504.0, 65504.0)
    } else {
        0.0
    }
}

/// The unquantised integer (before the final 31/32 scaling) that decodes closest to `v`.
fn to_unq(v: f32) -> f64 {
    let h = f16::from_f32(v).to_bits();
    let magnitude = (h & 0x7fff) as f64 * 32.0 / 31.0;
    if h & 0x8000 != 0 {
        -magnitude
    } else {
        magnitude
    }
}

/// The block's extent along its principal axis in the unquantised domain: the two points
/// on the axis through the mean that bound every texel's projection.
fn principal_extent(target: &[[f64; 3]; 16]) -> ([f64; 3], [f64; 3]) {
    let mean: [f64; 3] = std::array::from_fn(|c| target.iter().map(|t| t[c]).sum::<f64>() / 16.0);
    let mut cov = [[0.0f64; 3]; 3];
    for t in target {
        for i in 0..3 {
            for j in 0..3 {
                cov[i][j] += (t[i] - mean[i]) * (t[j] - mean[j]);
            }
        }
    }
    // Power iteration from the widest channel's axis.
    let widest = (0..3)
        .max_by(|&a, &b| cov[a][a].total_cmp(&cov[b][b]))
        .unwrap_or(0);
    let mut axis = [0.0; 3];
    axis[widest] = 1.0;
    for _ in 0..8 {
        let next: [f64; 3] = std::array::from_fn(|i| (0..3).map(|j| cov[i][j] * axis[j]).sum());
        let len = next.iter().map(|v| v * v).sum::<f64>().sqrt();
        if len < 1e-12 {
            break;
        }
        axis = next.map(|v| v / len);
    }
    let proj = |t: &[f64; 3]| (0..3).map(|c| (t[c] - mean[c]) * axis[c]).sum::<f64>();
    let (lo, hi) = target
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |a, t| {
            (a.0.min(proj(t)), a.1.max(proj(t)))
        });
    (
        std::array::from_fn(|c| mean[c] + lo * axis[c]),
        std::array::from_fn(|c| mean[c] + hi * axis[c]),
    )
}

/// The endpoints that reproduce the indices best: the least-squares line through the
/// targets at the indices' weights (`None` when every texel has the same weight).
fn least_squares(
    indices: &([u8; 16], f64),
    target: &[[f64; 3]; 16],
) -> Option<([f64; 3], [f64; 3])> {
    let (mut aa, mut ab, mut bb) = (0.0, 0.0, 0.0);
    let (mut at, mut bt) = ([0.0f64; 3], [0.0f64; 3]);
    for (t, &i) in target.iter().zip(&indices.0) {
        let w = WEIGHTS[i as usize] as f64 / 64.0;
        let (a, b) = (1.0 - w, w);
        (aa, ab, bb) = (aa + a * a, ab + a * b, bb + b * b);
        for c in 0..3 {
            at[c] += a * t[c];
            bt[c] += b * t[c];
        }
    }
    let det = aa * bb - ab * ab;
    if det.abs() < 1e-9 {
        return None;
    }
    Some((
        std::array::from_fn(|c| (at[c] * bb - bt[c] * ab) / det),
        std::array::from_fn(|c| (bt[c] * aa - at[c] * ab) / det),
    ))
}

/// The mode's quantised endpoints nearest `lo` and `hi`, the second held within the delta's
/// reach of the first.
fn quantize_ends(mode: Mode, lo: [f64; 3], hi: [f64; 3]) -> [[i32; 3]; 2] {
    let e0 = lo.map(|v| quantize(v, mode.base));
    let limit = (1 << (mode.base - 1)) - 1;
    let e1 = std::array::from_fn(|c| {
        let e = quantize(hi[c], mode.base);
        match mode.delta {
            // Symmetric, so that the delta still fits when `pack` swaps the endpoints.
            Some(d) => {
                let reach = (1 << (d - 1)) - 1;
                (e0[c] + (e - e0[c]).clamp(-reach, reach)).clamp(-limit, limit)
            }
            None => e,
        }
    });
    [e0, e1]
}

/// The `bits`-bit signed endpoint whose unquantised value is nearest `unq`.
fn quantize(unq: f64, bits: u32) -> i32 {
    let limit = (1i32 << (bits - 1)) - 1;
    let guess = (unq / (1u32 << (16 - bits)) as f64).round() as i32;
    (guess - 1..=guess + 1)
        .map(|e| e.clamp(-limit, limit))
        .min_by(|&a, &b| {
            let da = (unquantize(a, bits) as f64 - unq).abs();
            let db = (unquantize(b, bits) as f64 - unq).abs();
            da.total_cmp(&db)
        })
        .expect("three candidates")
}

/// The specification's unquantisation of a signed endpoint.
fn unquantize(e: i32, bits: u32) -> i32 {
    if bits >= 16 {
        return e;
    }
    let magnitude = e.abs();
    let unq = if magnitude == 0 {
        0
    } else if magnitude >= (1 << (bits - 1)) - 1 {
        0x7fff
    } else {
        ((magnitude << 15) + 0x4000) >> (bits - 1)
    };
    if e < 0 { -unq } else { unq }
}

/// The value a palette entry decodes to: interpolation, then the 31/32 scaling to half bits.
fn palette_value(a: i32, b: i32, weight: i32) -> f32 {
    let v = (a * (64 - weight) + b * weight + 32) >> 6;
    let scaled = if v < 0 {
        -((-v * 31) >> 5)
    } else {
        (v * 31) >> 5
    };
    let bits = if scaled < 0 {
        0x8000 | (-scaled) as u16
    } else {
        scaled as u16
    };
    f16::from_bits(bits).to_f32()
}

/// Each texel's nearest palette entry, and the block's squared error with them.
fn pick_indices(mode: Mode, ends: &[[i32; 3]; 2], want: &[[f32; 3]; 16]) -> ([u8; 16], f64) {
    let unq = ends.map(|e| e.map(|v| unquantize(v, mode.base)));
    let palette: [[f32; 3]; 16] = std::array::from_fn(|i| {
        std::array::from_fn(|c| palette_value(unq[0][c], unq[1][c], WEIGHTS[i]))
    });
    let mut indices = [0u8; 16];
    let mut total = 0.0;
    for (t, w) in want.iter().enumerate() {
        let err = |p: &[f32; 3]| (0..3).map(|c| ((p[c] - w[c]) as f64).powi(2)).sum::<f64>();
        let (i, e) = palette
            .iter()
            .enumerate()
            .map(|(i, p)| (i, err(p)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .expect("16 entries");
        indices[t] = i as u8;
        total += e;
    }
    (indices, total)
}

/// The block's 128 bits. The first texel's index has its top bit implied 0, so where it is
/// 8 or more the endpoints swap and every index `i` becomes `15 - i` (the weights are
/// symmetric, so the texels decode the same).
fn pack(mode: Mode, mut ends: [[i32; 3]; 2], mut indices: [u8; 16]) -> [u8; 16] {
    if indices[0] >= 8 {
        ends.swap(0, 1);
        indices = indices.map(|i| 15 - i);
    }
    let mut w = Bits::default();
    w.put(mode.bits, 5);
    let [base, other] = ends;
    let low = |v: i32, n: u32| (v as u32) & ((1 << n) - 1);
    for b in base {
        w.put(low(b, mode.base), 10);
    }
    for (b, o) in base.into_iter().zip(other) {
        // The second endpoint itself, or its delta from the base.
        let x = if mode.delta.is_some() { o - b } else { o };
        let base_high = low(b, mode.base) >> 10;
        match mode.base {
            10 => w.put(low(x, 10), 10),
            11 => {
                w.put(low(x, 9), 9);
                w.put(base_high, 1);
            }
            // Modes 13 and 14 store the base's high bits reversed (MSB first).
            12 => {
                w.put(low(x, 8), 8);
                w.put_reversed(base_high, 2);
            }
            _ => {
                w.put(low(x, 4), 4);
                w.put_reversed(base_high, 6);
            }
        }
    }
    w.put(indices[0] as u32, 3);
    for &i in &indices[1..] {
        w.put(i as u32, 4);
    }
    debug_assert_eq!(w.at, 128);
    w.value.to_le_bytes()
}

/// A little-endian bit writer.
#[derive(Default)]
struct Bits {
    value: u128,
    at: u32,
}

impl Bits {
    fn put(&mut self, v: u32, n: u32) {
        self.value |= ((v & ((1u64 << n) - 1) as u32) as u128) << self.at;
        self.at += n;
    }

    /// `n` bits of `v`, the highest first.
    fn put_reversed(&mut self, v: u32, n: u32) {
        for i in (0..n).rev() {
            self.put((v >> i) & 1, 1);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn decode(block: &[u8; 16]) -> [[f32; 3]; 16] {
        let mut out = [0f32; 48];
        bcdec_rs::bc6h_float(block, &mut out, 12, true);
        std::array::from_fn(|t| [out[t * 3], out[t * 3 + 1], out[t * 3 + 2]])
    }

    /// One step of the palette between two values: what one-region BC6H can promise at
    /// most, in half-bit units, 1/15 of the range plus the endpoint's own rounding.
    fn half_bits(v: f32) -> f64 {
        to_unq(v) * 31.0 / 32.0
    }

    #[test]
    fn constants_decode_within_a_half_float_step() {
        for v in [
            0.0f32, 1.0, -1.0, 0.3, -0.0071, 1234.5, 65504.0, -65504.0, 1e-6,
        ] {
            let back = decode(&encode_block(&[[v, -v, v * 0.5]; 16]));
            for t in back {
                for (got, want) in t.iter().zip([v, -v, v * 0.5]) {
                    let step = f16::from_f32(want).to_f32().abs() * 2f32.powi(-10) + 6e-8;
                    assert!((got - want).abs() <= 2.0 * step, "{want} -> {got}");
                }
            }
        }
    }

    #[test]
    fn every_mode_is_decoded_as_written() {
        // A ramp in one channel, constants in the others (BC6H shares each texel's index
        // across its channels, so only a ramp along one line has a bound), wide and narrow,
        // signed, so that each mode wins somewhere.
        for (scale, offset) in [(1.0f32, 0.0f32), (0.01, 0.5), (1e-4, -0.25), (100.0, -50.0)] {
            for ramp in 0..3 {
                let texels: [[f32; 3]; 16] = std::array::from_fn(|t| {
                    std::array::from_fn(|c| {
                        if c == ramp {
                            offset + scale * t as f32 / 15.0
                        } else {
                            0.1 * c as f32 - offset
                        }
                    })
                });
                let back = decode(&encode_block(&texels));
                let bits: Vec<f64> = texels.iter().map(|p| half_bits(p[ramp])).collect();
                let range = bits.iter().fold(0.0f64, |a, &b| a.max((b - bits[0]).abs()));
                for (t, (got, want)) in back.iter().zip(&texels).enumerate() {
                    for c in 0..3 {
                        // Some palette entry lies within half the widest palette step (5/64
                        // of the range) in the half-bit domain, plus the endpoints' rounding
                        // (10-bit endpoints: 62 half-bit units); the texel's entry is the
                        // nearest in value, so no farther in value than that one.
                        let bound = if c == ramp {
                            range * 2.5 / 64.0 + 64.0
                        } else {
                            64.0
                        };
                        let b = half_bits(want[c]);
                        let reach = (from_half_bits(b + bound) - want[c])
                            .abs()
                            .max((from_half_bits(b - bound) - want[c]).abs());
                        assert!(
                            (got[c] - want[c]).abs() <= reach * 1.0001,
                            "{scale} texel {t} ch {c}: {} -> {}",
                            want[c],
                            got[c]
                        );
                    }
                }
            }
        }
    }

    /// The value of a signed half-bit integer (sign and magnitude), the magnitude capped
    /// at half's largest finite.
    fn from_half_bits(b: f64) -> f32 {
        let m = (b.abs().round() as u16).min(0x7bff);
        let v = f16::from_bits(m).to_f32();
        if b < 0.0 { -v } else { v }
    }

    /// Every mode's bit layout: an independent decoder reads each block as this encoder's
    /// own palette model says it decodes, texel for texel, for ranges from one value to
    /// several octaves, signed and not (a wide block in a delta mode clamps its delta, which
    /// still decodes as modelled).
    #[test]
    fn an_independent_decoder_reads_every_mode_as_written() {
        for mode in MODES {
            for (scale, offset) in [(0.0f32, 0.7f32), (1e-3, 0.5), (0.05, -0.3), (3.0, 1.0)] {
                let texels: [[f32; 3]; 16] = std::array::from_fn(|t| {
                    let x = t as f32 / 15.0;
                    [
                        offset + scale * x,
                        -offset + 0.5 * scale * x,
                        offset * 0.25 - scale * x,
                    ]
                });
                let (bytes, model, _) = encode_in(mode, &texels);
                assert_eq!(bytes[0] & 0x1f, mode.bits as u8, "mode bits");
                assert_eq!(
                    decode(&bytes),
                    model,
                    "mode {:05b} {scale} {offset}",
                    mode.bits
                );
            }
        }
    }

    #[test]
    fn non_finite_values_are_stored_as_zero() {
        let mut texels = [[0.5f32, -0.5, 0.25]; 16];
        texels[3] = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY];
        let back = decode(&encode_block(&texels));
        assert!(back.iter().flatten().all(|v| v.is_finite()));
        assert!(back[3].iter().all(|v| v.abs() < 0.6));
        assert!((back[0][0] - 0.5).abs() < 0.05);
    }
}
