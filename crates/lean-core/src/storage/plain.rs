//! Textures other than the thesis pair (the roughness layout's normal and roughness maps):
//! each level's values in a storage format's channel type, one or four channels a texel, or
//! block-compressed ([`super::block`]). Unlike the pair they carry no packing scale: every
//! value is already in the range its texel type stores (0..1 for unorm), and each channel is
//! rounded to the nearest code.

use half::f16;
use half::slice::HalfFloatSliceExt;

use super::block::BlockFormat;
use super::{StorageFormat, round_code};
use crate::names::Named;

/// One level of a [`PlainTexture`]: tightly packed rows, top row first, little-endian
/// channels; or rows of 4x4 blocks, top first.
#[derive(Debug, Clone, PartialEq)]
pub struct PlainLevel {
    pub width: u32,
    pub height: u32,
    pub bytes: Vec<u8>,
}

/// A texture with its MIP chain, in `format`'s channel type with `channels` (1 or 4) a texel,
/// or compressed in `block` (then `format` is the 8-bit unorm its encoder took, and
/// `channels` those the blocks decode to).
#[derive(Debug, Clone, PartialEq)]
pub struct PlainTexture {
    pub format: StorageFormat,
    pub channels: u8,
    pub block: Option<BlockFormat>,
    pub levels: Vec<PlainLevel>,
}

impl PlainTexture {
    /// The channels of texel `(x, y)` of level `k` as stored, in the texel type's units
    /// (unorm in 0..1, floats as they are; a block texture's decoded), the channels a texel
    /// lacks 0.
    pub fn texel(&self, k: usize, x: u32, y: u32) -> [f32; 4] {
        let level = &self.levels[k];
        if let Some(block) = self.block {
            return block.decode_texel(level.width, &level.bytes, x, y);
        }
        let (cb, n) = (self.format.channel_bytes(), self.channels as usize);
        let at = (y as usize * level.width as usize + x as usize) * n * cb;
        std::array::from_fn(|c| {
            if c < n {
                self.format.channel_value(&level.bytes[at + c * cb..])
            } else {
                0.0
            }
        })
    }

    /// The texel type's name: the storage format's for four channels (`rgba16f`), for one
    /// `r8`, `r16`, `r16f` or `r32f`, and the block format's (`bc5`).
    pub fn type_name(&self) -> &'static str {
        self.shape().type_name()
    }

    /// A texture of `shape` from each level's bytes, level 0 first.
    pub fn from_shape(shape: TextureShape, levels: Vec<Vec<u8>>) -> Self {
        Self {
            format: shape.format,
            channels: shape.channels,
            block: shape.block,
            levels: shape
                .sizes
                .iter()
                .zip(levels)
                .map(|(&(width, height), bytes)| PlainLevel {
                    width,
                    height,
                    bytes,
                })
                .collect(),
        }
    }

    /// Its texel type and level sizes.
    pub fn shape(&self) -> TextureShape {
        TextureShape {
            format: self.format,
            channels: self.channels,
            block: self.block,
            sizes: self.levels.iter().map(|l| (l.width, l.height)).collect(),
        }
    }
}

/// What a file's header says of a texture before its texels: its texel type (as
/// [`PlainTexture`]'s) and every level's size, level 0 first. A texture written as it is made
/// is described by its shape first.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TextureShape {
    pub format: StorageFormat,
    pub channels: u8,
    pub block: Option<BlockFormat>,
    /// Every level's `(width, height)`, level 0 first.
    pub sizes: Vec<(u32, u32)>,
}

impl TextureShape {
    /// The shape of a full chain of `level0` in a texel type.
    pub fn chain(
        format: StorageFormat,
        channels: u8,
        block: Option<BlockFormat>,
        level0: (u32, u32),
    ) -> Self {
        let count = crate::mip::level_count(level0.0, level0.1);
        let sizes = (0..count)
            .map(|k| {
                (
                    crate::mip::level_size(level0.0, k),
                    crate::mip::level_size(level0.1, k),
                )
            })
            .collect();
        Self {
            format,
            channels,
            block,
            sizes,
        }
    }

    /// Bytes of level `k`.
    pub fn level_bytes(&self, k: usize) -> usize {
        level_bytes(self.format, self.channels, self.block, self.sizes[k])
    }

    /// Bytes of a row of level `k`'s units: a row of texels, or of 4x4 blocks.
    pub fn row_bytes(&self, k: usize) -> usize {
        let w = self.sizes[k].0;
        let across = match self.block {
            Some(_) => w.div_ceil(4),
            None => w,
        };
        across as usize * self.unit_bytes()
    }

    /// The unit a level is made of: a texel's bytes, or a 4x4 block's.
    pub fn unit_bytes(&self) -> usize {
        match self.block {
            Some(b) => b.block_bytes(),
            None => self.format.channel_bytes() * self.channels as usize,
        }
    }

    /// The texel type's name ([`PlainTexture::type_name`]).
    pub fn type_name(&self) -> &'static str {
        match self.block {
            Some(b) => b.name(),
            None => texel_type_name(self.format, self.channels),
        }
    }
}

/// The order in which a file holds its levels, which a texture written as it is made
/// follows: DDS and EXR hold level 0 first, KTX2 the smallest level first.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LevelOrder {
    FinestFirst,
    CoarsestFirst,
}

impl LevelOrder {
    /// The levels of a chain of `count` in this order.
    pub fn levels(self, count: usize) -> Box<dyn Iterator<Item = usize>> {
        match self {
            LevelOrder::FinestFirst => Box::new(0..count),
            LevelOrder::CoarsestFirst => Box::new((0..count).rev()),
        }
    }
}

/// Every texel type a bake writes, as `(format, channels, block)`: each storage format with
/// four channels and with one, then the block formats (8-bit unorm, the channels their
/// blocks decode to).
pub fn texel_types() -> impl Iterator<Item = (StorageFormat, u8, Option<BlockFormat>)> {
    let plain = StorageFormat::ALL
        .into_iter()
        .flat_map(|f| [(f, 4, None), (f, 1, None)]);
    let blocks = BlockFormat::ALL
        .into_iter()
        .map(|b| (StorageFormat::Rgba8Unorm, b.channels() as u8, Some(b)));
    plain.chain(blocks)
}

/// The widest side a texture file may claim: 65536 (twice any GPU's limit), so that a level's
/// byte count (at most 2^36) is computed without overflow from a hostile header.
pub const MAX_TEXTURE_SIDE: u32 = 1 << 16;

/// Bytes of a `width` x `height` level of a texel type: `channels` of `format` a texel, or
/// whole 4x4 blocks of `block`. Sides are at most [`MAX_TEXTURE_SIDE`].
pub fn level_bytes(
    format: StorageFormat,
    channels: u8,
    block: Option<BlockFormat>,
    (width, height): (u32, u32),
) -> usize {
    match block {
        Some(b) => b.level_bytes(width, height),
        None => width as usize * height as usize * format.channel_bytes() * channels as usize,
    }
}

/// [`PlainTexture::type_name`] of a format and channel count.
pub fn texel_type_name(format: StorageFormat, channels: u8) -> &'static str {
    match (channels, format) {
        (1, StorageFormat::Rgba8Unorm) => "r8",
        (1, StorageFormat::Rgba16Unorm) => "r16",
        (1, StorageFormat::Rgba16F) => "r16f",
        (1, StorageFormat::Rgba32F) => "r32f",
        _ => format.name(),
    }
}

impl StorageFormat {
    /// Bytes of one channel.
    pub fn channel_bytes(self) -> usize {
        self.bytes_per_texel() / 4
    }

    /// Append `v` as one channel: unorm clamps to 0..1 and rounds to the nearest code, half
    /// and float round to nearest (a value beyond half's range becomes infinite: callers
    /// store values in 0..1).
    pub fn put_channel(self, v: f32, out: &mut Vec<u8>) {
        let at = out.len();
        out.resize(at + self.channel_bytes(), 0);
        self.write_channel(v, &mut out[at..]);
    }

    /// Write `v` as one channel into the first [`StorageFormat::channel_bytes`] of `out`,
    /// rounded as [`StorageFormat::put_channel`] rounds it.
    #[inline]
    pub fn write_channel(self, v: f32, out: &mut [u8]) {
        match self {
            StorageFormat::Rgba8Unorm => out[0] = (v.clamp(0.0, 1.0) * 255.0).round() as u8,
            StorageFormat::Rgba16Unorm => out[..2]
                .copy_from_slice(&((v.clamp(0.0, 1.0) * 65535.0).round() as u16).to_le_bytes()),
            StorageFormat::Rgba16F => out[..2].copy_from_slice(&f16::from_f32(v).to_le_bytes()),
            StorageFormat::Rgba32F => out[..4].copy_from_slice(&v.to_le_bytes()),
        }
    }

    /// The value of one stored channel (the first [`StorageFormat::channel_bytes`] of `bytes`),
    /// as a GPU sampling it reads it.
    pub fn channel_value(self, bytes: &[u8]) -> f32 {
        match self {
            StorageFormat::Rgba8Unorm => bytes[0] as f32 / 255.0,
            StorageFormat::Rgba16Unorm => u16::from_le_bytes([bytes[0], bytes[1]]) as f32 / 65535.0,
            StorageFormat::Rgba16F => f16::from_le_bytes([bytes[0], bytes[1]]).to_f32(),
            StorageFormat::Rgba32F => f32::from_le_bytes(bytes[..4].try_into().expect("4 bytes")),
        }
    }

    /// [`StorageFormat::write_channel`] of every value of `values`, one after the other into
    /// `out` (a channel's bytes each), the format matched once: half converts a slice at a
    /// time (F16C where the CPU has it, which rounds as `f16::from_f32` does).
    pub fn write_channels(self, values: &[f32], out: &mut [u8]) {
        let out = &mut out[..values.len() * self.channel_bytes()];
        match self {
            StorageFormat::Rgba16F => {
                let mut halves = [f16::ZERO; CHUNK];
                for (v, o) in values.chunks(CHUNK).zip(out.chunks_mut(2 * CHUNK)) {
                    let h = &mut halves[..v.len()];
                    h.convert_from_f32_slice(v);
                    for (o, h) in o.chunks_exact_mut(2).zip(h.iter()) {
                        o.copy_from_slice(&h.to_le_bytes());
                    }
                }
            }
            StorageFormat::Rgba8Unorm => {
                for (v, o) in values.iter().zip(out.iter_mut()) {
                    *o = round_code((v.clamp(0.0, 1.0) * 255.0) as f64) as u8;
                }
            }
            StorageFormat::Rgba16Unorm => {
                for (v, o) in values.iter().zip(out.chunks_exact_mut(2)) {
                    let code = round_code((v.clamp(0.0, 1.0) * 65535.0) as f64) as u16;
                    o.copy_from_slice(&code.to_le_bytes());
                }
            }
            StorageFormat::Rgba32F => {
                for (v, o) in values.iter().zip(out.chunks_exact_mut(4)) {
                    o.copy_from_slice(&v.to_le_bytes());
                }
            }
        }
    }

    /// [`StorageFormat::channel_value`] of every channel in `bytes`, into `out` (one value a
    /// channel), the format matched once.
    pub fn read_channels(self, bytes: &[u8], out: &mut [f32]) {
        let cb = self.channel_bytes();
        let bytes = &bytes[..out.len() * cb];
        match self {
            StorageFormat::Rgba16F => {
                let mut halves = [f16::ZERO; CHUNK];
                for (b, o) in bytes.chunks(2 * CHUNK).zip(out.chunks_mut(CHUNK)) {
                    let h = &mut halves[..o.len()];
                    for (h, b) in h.iter_mut().zip(b.chunks_exact(2)) {
                        *h = f16::from_le_bytes([b[0], b[1]]);
                    }
                    h.convert_to_f32_slice(o);
                }
            }
            _ => {
                for (o, b) in out.iter_mut().zip(bytes.chunks_exact(cb)) {
                    *o = self.channel_value(b);
                }
            }
        }
    }
}

/// Values [`StorageFormat::write_channels`] and [`StorageFormat::read_channels`] convert at a
/// time (on the stack).
const CHUNK: usize = 256;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn channels_round_to_the_nearest_code_and_read_back() {
        for f in StorageFormat::ALL {
            for v in [0.0f32, 1.0, 0.5, 0.123_456, 1.0 / 3.0] {
                let mut b = Vec::new();
                f.put_channel(v, &mut b);
                assert_eq!(b.len(), f.channel_bytes());
                let back = f.channel_value(&b);
                // Half of one code: 1/510, 1/131070, half's relative 2^-11, float's exact.
                let tol = match f {
                    StorageFormat::Rgba8Unorm => 0.5 / 255.0,
                    StorageFormat::Rgba16Unorm => 0.5 / 65535.0,
                    StorageFormat::Rgba16F => v * 2f32.powi(-11),
                    StorageFormat::Rgba32F => 0.0,
                };
                assert!((back - v).abs() <= tol + 1e-7, "{f:?} {v} -> {back}");
            }
        }
        let mut b = Vec::new();
        StorageFormat::Rgba8Unorm.put_channel(1.5, &mut b);
        StorageFormat::Rgba8Unorm.put_channel(-0.5, &mut b);
        assert_eq!(b, [255, 0], "unorm clamps");
        assert_eq!(texel_type_name(StorageFormat::Rgba16F, 1), "r16f");
        assert_eq!(texel_type_name(StorageFormat::Rgba16F, 4), "rgba16f");
    }

    /// The slice conversions against one channel at a time, on what rounds hard: ties between
    /// two codes, values past a half's range and below its normals, signed zeros, out of
    /// unorm's range, NaN; lengths that are not a multiple of the chunk.
    #[test]
    fn whole_slices_convert_as_channels_one_at_a_time() {
        let mut values = vec![
            0.0f32,
            -0.0,
            1.0,
            0.5,
            -1.5,
            65504.0,
            65520.0,
            1e6,
            -1e6,
            f32::INFINITY,
            f32::NAN,
            6e-8,
            3e-8,
            1e-40,
            1.0 + f32::EPSILON * 1024.0,
            255.5 / 255.0,
            0.5 / 255.0,
            f32::MAX,
        ];
        // Ties between two unorm codes, either side of each.
        for code in [0u32, 1, 2, 127, 254, 255, 256, 1000, 32767, 65533, 65534] {
            for scale in [255.0f32, 65535.0] {
                let tie = (code as f32 + 0.5) / scale;
                values.extend([tie, tie.next_up(), tie.next_down()]);
            }
        }
        values.extend([0.49999997 / 255.0, 1.4999999 / 255.0, 0.49999997 / 65535.0]);
        // Exact ties between two halves at every exponent, either side of each.
        for e in -24..16 {
            let tie = (1.0f32 + 1.0 / 2048.0) * 2f32.powi(e);
            values.extend([tie, tie.next_up(), tie.next_down(), -tie]);
        }
        let mut state = 12345u32;
        for _ in 0..1000 {
            state = state.wrapping_mul(1664525).wrapping_add(1013904223);
            values.push(f32::from_bits(state) % 70000.0);
        }
        for f in StorageFormat::ALL {
            let cb = f.channel_bytes();
            for n in [0, 1, 255, 256, 257, values.len()] {
                let v = &values[..n];
                let mut whole = vec![0u8; n * cb];
                f.write_channels(v, &mut whole);
                let mut one = vec![0u8; n * cb];
                for (x, o) in v.iter().zip(one.chunks_exact_mut(cb)) {
                    f.write_channel(*x, o);
                }
                assert!(whole == one, "{f:?} {n}: written");
                let mut back = vec![0.0f32; n];
                f.read_channels(&whole, &mut back);
                for (b, c) in back.iter().zip(whole.chunks_exact(cb)) {
                    assert_eq!(b.to_bits(), f.channel_value(c).to_bits(), "{f:?}: read");
                }
            }
        }
    }
}
