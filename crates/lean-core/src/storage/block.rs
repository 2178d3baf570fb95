//! Block compression: BC5 for the roughness layout's normal texture (X and Y; engines
//! rebuild Z), BC4 for its roughness texture and BC7 for an ORM texture, the formats games
//! ship normal, roughness and packed material maps in (1, 0.5 and 1 bytes a texel), and
//! BC6H (unsigned half floats) for the CLEAN texture's moments (1 byte a texel). Encoding is
//! Intel's ISPC texture compressor through `intel_tex_2` (docs/DEPENDENCIES.md says why);
//! it lacks signed BC6H, which [`bc6h`] encodes for the accuracy study. Decoding, so the
//! baker can measure what the compression cost, is this module's own for BC4/BC5 (the D3D
//! specification's palette) and `bcdec_rs`'s for BC6H and BC7 (modes and partition tables).
//!
//! The encoder compresses whole 4x4 blocks only: a level whose sides are not multiples of 4
//! (every level past 4x4, and odd sizes) is padded by repeating its last column and row, so
//! the padding texels change no block's endpoints more than an edge texel would.

use rayon::prelude::*;

use super::StorageFormat;

pub mod bc6h;

// The encoder's archive also holds its ASTC compressor, C++ whose unwinding tables name
// libstdc++'s personality routine; on Linux nothing else links the C++ runtime.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
#[link(name = "stdc++")]
unsafe extern "C" {}

/// A block-compressed texel type: 4x4 texels a block.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BlockFormat {
    /// One unorm channel, 8 bytes a block (two 8-bit endpoints, 3-bit indices).
    Bc4,
    /// Two BC4 blocks, red then green: 16 bytes a block.
    Bc5,
    /// Four unorm channels, 16 bytes a block (the encoder's opaque settings: A decodes to
    /// 254/255 or 1, as mode 6's shared p-bit leaves it; an ORM texture's A is not read).
    Bc7,
    /// Three unsigned half-float channels, 16 bytes a block (`BC6H_UF16`; no alpha).
    Bc6h,
}

crate::named!(BlockFormat, "block format", [
    BlockFormat::Bc4 => "bc4",
    BlockFormat::Bc5 => "bc5",
    BlockFormat::Bc7 => "bc7",
    BlockFormat::Bc6h => "bc6h",
]);

/// How hard the BC6H encoder searches (ISPC's profiles): each step down trades some error
/// for a lot of time. A 4096^2 clean bake (`cargo bench -p leanbake --bench bc6h_quality`,
/// docs/BENCHMARKS.md): `fast` in 46% of `basic`'s time with 14% more RMSE (0.5% more on the
/// water map), `very-fast` in 26% with 39% more, `slow` in 3.5 times with 3% less. `fast`
/// is the default: past it the search buys at most a seventh of the error for 2 to 7 times
/// the time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Bc6hQuality {
    /// One-partition modes only, no refinement.
    VeryFast,
    /// Two-partition modes tried where one partition is poor, one refinement.
    #[default]
    Fast,
    /// Every mode, two refinements (the encoder's own default profile).
    Basic,
    /// The exhaustive search.
    Slow,
}

crate::named!(Bc6hQuality, "BC6H quality", [
    Bc6hQuality::VeryFast => "very-fast",
    Bc6hQuality::Fast => "fast",
    Bc6hQuality::Basic => "basic",
    Bc6hQuality::Slow => "slow",
]);

impl Bc6hQuality {
    pub const ALL: [Bc6hQuality; 4] = [
        Bc6hQuality::VeryFast,
        Bc6hQuality::Fast,
        Bc6hQuality::Basic,
        Bc6hQuality::Slow,
    ];

    fn settings(self) -> intel_tex_2::bc6h::EncodeSettings {
        match self {
            Bc6hQuality::VeryFast => intel_tex_2::bc6h::very_fast_settings(),
            Bc6hQuality::Fast => intel_tex_2::bc6h::fast_settings(),
            Bc6hQuality::Basic => intel_tex_2::bc6h::basic_settings(),
            Bc6hQuality::Slow => intel_tex_2::bc6h::slow_settings(),
        }
    }
}

impl BlockFormat {
    pub const ALL: [BlockFormat; 4] = [
        BlockFormat::Bc4,
        BlockFormat::Bc5,
        BlockFormat::Bc7,
        BlockFormat::Bc6h,
    ];

    /// Bytes of one 4x4 block.
    pub fn block_bytes(self) -> usize {
        match self {
            BlockFormat::Bc4 => 8,
            BlockFormat::Bc5 | BlockFormat::Bc7 | BlockFormat::Bc6h => 16,
        }
    }

    /// Channels a texel decodes to.
    pub fn channels(self) -> usize {
        match self {
            BlockFormat::Bc4 => 1,
            BlockFormat::Bc5 => 2,
            BlockFormat::Bc7 => 4,
            BlockFormat::Bc6h => 3,
        }
    }

    /// The channel type its encoder takes: 8-bit unorm, or half floats for BC6H.
    pub fn source_format(self) -> StorageFormat {
        match self {
            BlockFormat::Bc6h => StorageFormat::Rgba16F,
            _ => StorageFormat::Rgba8Unorm,
        }
    }

    /// Bytes of one texel of the surface the encoder reads: a byte a channel, or BC6H's four
    /// half floats (RGB and an alpha it ignores).
    fn surface_texel_bytes(self) -> usize {
        match self {
            BlockFormat::Bc6h => 8,
            _ => self.channels(),
        }
    }

    /// One texel's `channels()` values as the encoder reads them: 8-bit codes of values
    /// clamped to 0..1, or for BC6H halves of values clamped to 0..65504 (a non-finite one
    /// 0) and an alpha of 1.
    fn put_surface_texel(self, values: &[f32], out: &mut [u8]) {
        if self == BlockFormat::Bc6h {
            let rgba = [values[0], values[1], values[2], 1.0];
            for (c, v) in rgba.into_iter().enumerate() {
                let v = if v.is_finite() {
                    v.clamp(0.0, 65504.0)
                } else {
                    0.0
                };
                out[c * 2..c * 2 + 2].copy_from_slice(&half::f16::from_f32(v).to_le_bytes());
            }
        } else {
            for (o, v) in out.iter_mut().zip(values) {
                *o = super::round_code((v.clamp(0.0, 1.0) * 255.0) as f64) as u8;
            }
        }
    }

    /// Bytes of a `width` x `height` level: whole blocks, a partial one rounded up.
    pub fn level_bytes(self, width: u32, height: u32) -> usize {
        blocks(width) * blocks(height) * self.block_bytes()
    }

    /// Compress a level: `channels()` values a texel, row-major. The unorm formats take
    /// values in 0..1 (clamped), each first rounded to the nearest of 256 codes (half a
    /// code, 1/510, before the blocks' own error); BC6H takes values of 0 or more, each
    /// first rounded to half (a negative or non-finite one is stored as 0, one past 65504
    /// as 65504). BC6H at the default quality ([`Bc6hQuality`]).
    pub fn encode(self, width: u32, height: u32, values: &[f32]) -> Vec<u8> {
        self.encode_with(Bc6hQuality::default(), width, height, values)
    }

    /// [`BlockFormat::encode`], BC6H at `quality` (the other formats have one setting).
    pub fn encode_with(
        self,
        quality: Bc6hQuality,
        width: u32,
        height: u32,
        values: &[f32],
    ) -> Vec<u8> {
        let c = self.channels();
        assert_eq!(values.len(), width as usize * height as usize * c);
        let (bw, bh) = (blocks(width), blocks(height));
        let row_bytes = bw * self.block_bytes();
        let texel_bytes = self.surface_texel_bytes();
        let mut out = vec![0u8; bh * row_bytes];
        // One row of blocks at a time, in parallel: four padded texel rows, then the kernel.
        out.par_chunks_mut(row_bytes)
            .enumerate()
            .for_each(|(by, dst)| {
                let stride = bw * 4 * texel_bytes;
                let mut texels = vec![0u8; 4 * stride];
                for row in 0..4 {
                    let y = (by * 4 + row).min(height as usize - 1);
                    for x in 0..bw * 4 {
                        let sx = x.min(width as usize - 1);
                        let at = (y * width as usize + sx) * c;
                        self.put_surface_texel(
                            &values[at..at + c],
                            &mut texels[row * stride + x * texel_bytes..][..texel_bytes],
                        );
                    }
                }
                let (w, h, stride) = ((bw * 4) as u32, 4, stride as u32);
                match self {
                    BlockFormat::Bc4 => intel_tex_2::bc4::compress_blocks_into(
                        &intel_tex_2::RSurface {
                            data: &texels,
                            width: w,
                            height: h,
                            stride,
                        },
                        dst,
                    ),
                    BlockFormat::Bc5 => intel_tex_2::bc5::compress_blocks_into(
                        &intel_tex_2::RgSurface {
                            data: &texels,
                            width: w,
                            height: h,
                            stride,
                        },
                        dst,
                    ),
                    BlockFormat::Bc6h => intel_tex_2::bc6h::compress_blocks_into(
                        &quality.settings(),
                        &intel_tex_2::RgbaSurface {
                            data: &texels,
                            width: w,
                            height: h,
                            stride,
                        },
                        dst,
                    ),
                    BlockFormat::Bc7 => intel_tex_2::bc7::compress_blocks_into(
                        &intel_tex_2::bc7::opaque_basic_settings(),
                        &intel_tex_2::RgbaSurface {
                            data: &texels,
                            width: w,
                            height: h,
                            stride,
                        },
                        dst,
                    ),
                }
            });
        out
    }

    /// Decode a level compressed by [`BlockFormat::encode`] (or any encoder) to
    /// `channels()` values a texel, row-major, as a GPU samples them (unrounded).
    pub fn decode(self, width: u32, height: u32, bytes: &[u8]) -> Vec<f32> {
        assert_eq!(bytes.len(), self.level_bytes(width, height));
        let (c, w) = (self.channels(), width as usize);
        let mut out = vec![0.0f32; w * height as usize * c];
        for (i, block) in bytes.chunks_exact(self.block_bytes()).enumerate() {
            let (bx, by) = (i % blocks(width), i / blocks(width));
            let texels = self.decode_block(block);
            for (t, v) in texels.iter().enumerate() {
                let (x, y) = (bx * 4 + t % 4, by * 4 + t / 4);
                if x < w && y < height as usize {
                    out[(y * w + x) * c..][..c].copy_from_slice(&v[..c]);
                }
            }
        }
        out
    }

    /// One block's 16 texels, row-major, `channels()` values each (the rest 0).
    fn decode_block(self, block: &[u8]) -> [[f32; 4]; 16] {
        let mut out = [[0.0f32; 4]; 16];
        match self {
            BlockFormat::Bc4 | BlockFormat::Bc5 => {
                for ch in 0..self.channels() {
                    let texels = decode_bc4(block[ch * 8..ch * 8 + 8].try_into().expect("8 bytes"));
                    for (t, v) in texels.into_iter().enumerate() {
                        out[t][ch] = v;
                    }
                }
            }
            BlockFormat::Bc6h => {
                let mut rgb = [0f32; 48];
                bcdec_rs::bc6h_float(block, &mut rgb, 12, false);
                for (t, px) in rgb.chunks_exact(3).enumerate() {
                    out[t][..3].copy_from_slice(px);
                }
            }
            BlockFormat::Bc7 => {
                let mut rgba = [0u8; 64];
                bcdec_rs::bc7(block, &mut rgba, 16);
                for (t, px) in rgba.chunks_exact(4).enumerate() {
                    out[t] = std::array::from_fn(|c| px[c] as f32 / 255.0);
                }
            }
        }
        out
    }
}

impl BlockFormat {
    /// Texel `(x, y)` of a `width`-wide level's blocks, its `channels()` values (the rest 0).
    pub fn decode_texel(self, width: u32, bytes: &[u8], x: u32, y: u32) -> [f32; 4] {
        let (bx, by) = ((x / 4) as usize, (y / 4) as usize);
        let at = (by * blocks(width) + bx) * self.block_bytes();
        let t = ((y % 4) * 4 + x % 4) as usize;
        self.decode_block(&bytes[at..at + self.block_bytes()])[t]
    }
}

/// Blocks along a side of `texels`.
fn blocks(texels: u32) -> usize {
    texels.div_ceil(4) as usize
}

/// One BC4 unorm block's 16 texels, row-major (D3D11 functional specification, 19.5.3):
/// two endpoints and eight (r0 > r1) or six interpolated values plus 0 and 1.
pub fn decode_bc4(block: [u8; 8]) -> [f32; 16] {
    let (r0, r1) = (block[0] as f32 / 255.0, block[1] as f32 / 255.0);
    let palette: [f32; 8] = if block[0] > block[1] {
        std::array::from_fn(|i| match i {
            0 => r0,
            1 => r1,
            i => ((8 - i) as f32 * r0 + (i - 1) as f32 * r1) / 7.0,
        })
    } else {
        std::array::from_fn(|i| match i {
            0 => r0,
            1 => r1,
            6 => 0.0,
            7 => 1.0,
            i => ((6 - i) as f32 * r0 + (i - 1) as f32 * r1) / 5.0,
        })
    };
    let mut bits = [0u8; 8];
    bits[..6].copy_from_slice(&block[2..]);
    let indices = u64::from_le_bytes(bits);
    std::array::from_fn(|t| palette[((indices >> (3 * t)) & 7) as usize])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bc4_palettes_follow_the_specification() {
        // r0 > r1: index 2 is (6 r0 + r1) / 7; every texel index 2 here.
        let idx2: u64 = (0..16).fold(0, |a, t| a | (2 << (3 * t)));
        let mut b = [200u8, 60, 0, 0, 0, 0, 0, 0];
        b[2..].copy_from_slice(&idx2.to_le_bytes()[..6]);
        let v = decode_bc4(b);
        assert!(
            v.iter()
                .all(|&x| (x - (6.0 * 200.0 + 60.0) / 7.0 / 255.0).abs() < 1e-6)
        );
        // r0 <= r1: indices 6 and 7 are 0 and 1, index 2 is (4 r0 + r1) / 5.
        let mixed: u64 = 6 | (7 << 3) | (2 << 6);
        let mut b = [60u8, 200, 0, 0, 0, 0, 0, 0];
        b[2..].copy_from_slice(&mixed.to_le_bytes()[..6]);
        let v = decode_bc4(b);
        assert_eq!((v[0], v[1]), (0.0, 1.0));
        assert!((v[2] - (4.0 * 60.0 + 200.0) / 5.0 / 255.0).abs() < 1e-6);
        assert!((v[3] - 60.0 / 255.0).abs() < 1e-6, "index 0 is r0");
    }

    /// BC6H: a constant within a half-float step, a smooth ramp of positive values within
    /// a few per cent (the encoder's palette interpolates the half-float bit patterns, so its
    /// steps are relative), negatives stored as 0.
    #[test]
    fn bc6h_holds_positive_halves_on_odd_sizes() {
        let f = BlockFormat::Bc6h;
        for (q, (w, h)) in Bc6hQuality::ALL
            .into_iter()
            .flat_map(|q| [(1, 1), (2, 3), (5, 7), (13, 6)].map(|s| (q, s)))
        {
            let n = (w * h) as usize;
            let constant: Vec<f32> = (0..n).flat_map(|_| [3.25f32, 0.0071, 1000.0]).collect();
            let back = f.decode(w, h, &f.encode_with(q, w, h, &constant));
            for (a, b) in constant.iter().zip(&back) {
                assert!((a - b).abs() <= a * 2e-3, "{w}x{h}: {a} -> {b}");
            }
            let ramp: Vec<f32> = (0..n * 3)
                .map(|i| {
                    let t = i / 3;
                    let (x, y) = ((t % w as usize) as f32, (t / w as usize) as f32);
                    2.0 + 0.05 * x + 0.02 * y + (i % 3) as f32
                })
                .collect();
            let back = f.decode(w, h, &f.encode_with(q, w, h, &ramp));
            for (a, b) in ramp.iter().zip(&back) {
                assert!((a - b).abs() <= 0.02 * a, "{q:?} {w}x{h}: {a} -> {b}");
            }
        }
        let back = f.decode(1, 1, &f.encode(1, 1, &[-1.0, f32::NAN, 70000.0]));
        assert_eq!(&back[..2], &[0.0, 0.0]);
        assert!((back[2] - 65504.0).abs() <= 65504.0 * 2e-3);
    }

    /// Each BC6H search, on texels whose three channels vary independently within each
    /// block (as a CLEAN texture's moments do): its RMSE against the values it was given
    /// falls (within 2%) as the search grows, and the two ends make different blocks.
    #[test]
    fn bc6h_searches_trade_time_for_error_in_order() {
        let (w, h) = (64u32, 64u32);
        let mut seed = 0x8bad_f00du32;
        let values: Vec<f32> = (0..w * h * 3)
            .map(|i| {
                seed ^= seed << 13;
                seed ^= seed >> 17;
                seed ^= seed << 5;
                let t = i / 3;
                let smooth = 1.0 + 0.3 * ((t % w) as f32 * 0.2 + (i % 3) as f32).sin();
                smooth + (seed % 1000) as f32 * 2e-4
            })
            .collect();
        let f = BlockFormat::Bc6h;
        let rmse = |q: Bc6hQuality| {
            let back = f.decode(w, h, &f.encode_with(q, w, h, &values));
            let se: f64 = values
                .iter()
                .zip(&back)
                .map(|(a, b)| ((a - b) as f64).powi(2))
                .sum();
            (se / values.len() as f64).sqrt()
        };
        let errors = Bc6hQuality::ALL.map(rmse);
        for pair in errors.windows(2) {
            assert!(pair[1] <= pair[0] * 1.02, "{errors:?}");
        }
        assert!(errors[0] > errors[3], "{errors:?}");
        assert_ne!(
            f.encode_with(Bc6hQuality::VeryFast, w, h, &values),
            f.encode_with(Bc6hQuality::Basic, w, h, &values)
        );
    }

    /// A smooth ramp, a step and constants survive within the bounds the format allows:
    /// constants exactly (to the 8-bit code), a ramp within a block's range over 14. BC7's
    /// alpha is within one code of 1 (the encoder's opaque settings), as an ORM texture's is.
    #[test]
    fn round_trips_odd_sizes_within_the_formats_error() {
        for (w, h) in [(1, 1), (2, 3), (5, 7), (13, 6), (16, 16)] {
            // BC6H's palette is not uniform in value (bc6h.rs tests it).
            for f in BlockFormat::ALL
                .into_iter()
                .filter(|&f| f != BlockFormat::Bc6h)
            {
                let c = f.channels();
                let n = (w * h) as usize;
                let opaque = |i: usize, v: f32| {
                    if f == BlockFormat::Bc7 && i % c == 3 {
                        1.0
                    } else {
                        v
                    }
                };
                let ramp: Vec<f32> = (0..n * c)
                    .map(|i| {
                        let t = i / c;
                        let (x, y) = (t % w as usize, t / w as usize);
                        let v =
                            (x as f32 * 0.03 + y as f32 * 0.011 + (i % c) as f32 * 0.2).min(1.0);
                        opaque(i, v)
                    })
                    .collect();
                let bytes = f.encode(w, h, &ramp);
                assert_eq!(bytes.len(), f.level_bytes(w, h));
                let back = f.decode(w, h, &bytes);
                // A block spans at most 3 * (0.03 + 0.011) = 0.123: 0.123 / 14 + 1/510 < 0.011.
                for (a, b) in ramp.iter().zip(&back) {
                    assert!((a - b).abs() < 0.011, "{f:?} {w}x{h}: {a} -> {b}");
                }
                let constant: Vec<f32> = (0..n * c).map(|i| opaque(i, 0.37)).collect();
                let back = f.decode(w, h, &f.encode(w, h, &constant));
                for (a, b) in constant.iter().zip(back) {
                    let want = (a * 255.0).round() / 255.0;
                    assert!((b - want).abs() < 1e-6, "{f:?} {w}x{h}: {b}");
                }
            }
        }
    }
}
