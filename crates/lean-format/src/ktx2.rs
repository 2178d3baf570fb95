//! KTX 2.0 (Khronos), one 2D texture with its full MIP chain: the header, the level index,
//! a basic data format descriptor, key-value data carrying the bake id and the sidecar's
//! essentials, and the levels smallest first as the specification orders them, optionally
//! zstd-supercompressed one level at a time. Written and read here without a KTX library;
//! the tests check every file with an independent parser (`ktx-parse`).

use lean_core::storage::StorageFormat;
use lean_core::storage::block::BlockFormat;
use lean_core::{Error, Result};

use crate::bake_id::BakeId;
use crate::texture::TextureLevels;

mod descriptor;
mod kvd;
mod read;
mod stream;
mod uastc;

use descriptor::{block_format_descriptor, data_format_descriptor};
use kvd::key_value_data;
pub(crate) use read::describe;
pub use read::{bake_id, length_bound, metadata, read};
pub(crate) use stream::{FileShape, LevelFile};
pub use stream::{early_offsets, write_pair_streamed};
pub use uastc::{UastcChannels, write_uastc};

/// The file identifier: `«KTX 20»\r\n\x1A\n`.
pub(crate) const IDENTIFIER: [u8; 12] = [
    0xAB, 0x4B, 0x54, 0x58, 0x20, 0x32, 0x30, 0xBB, 0x0D, 0x0A, 0x1A, 0x0A,
];

/// Bytes before the level index: the identifier, nine header words, the index's four words
/// and two double words.
const LEVEL_INDEX_AT: usize = 12 + 9 * 4 + 4 * 4 + 2 * 8;

/// The key of the bake id (32 hex digits). Keys starting `KTX`/`ktx` are the standard's;
/// this project's start `leanbake.`.
pub const ID_KEY: &str = "leanbake.bakeId";

/// `supercompressionScheme` values this crate writes and reads.
const SCHEME_NONE: u32 = 0;
const SCHEME_ZSTD: u32 = 2;

/// The most levels a 2D texture can have (a 2^31-wide one), and the largest key-value block
/// a reader accepts: bounds against hostile files.
const MAX_LEVELS: u32 = 32;
const MAX_KVD_BYTES: u32 = 1 << 20;

/// The Vulkan format of a storage format's texel type with `channels` (1 or 4) a texel.
pub fn vk_format(format: StorageFormat, channels: u8) -> u32 {
    match (channels, format) {
        (1, StorageFormat::Rgba8Unorm) => 9,   // VK_FORMAT_R8_UNORM
        (1, StorageFormat::Rgba16Unorm) => 70, // VK_FORMAT_R16_UNORM
        (1, StorageFormat::Rgba16F) => 76,     // VK_FORMAT_R16_SFLOAT
        (1, StorageFormat::Rgba32F) => 100,    // VK_FORMAT_R32_SFLOAT
        (_, StorageFormat::Rgba8Unorm) => 37,  // VK_FORMAT_R8G8B8A8_UNORM
        (_, StorageFormat::Rgba16Unorm) => 91, // VK_FORMAT_R16G16B16A16_UNORM
        (_, StorageFormat::Rgba16F) => 97,     // VK_FORMAT_R16G16B16A16_SFLOAT
        (_, StorageFormat::Rgba32F) => 109,    // VK_FORMAT_R32G32B32A32_SFLOAT
    }
}

/// The Vulkan format of a block format.
pub fn vk_block_format(block: BlockFormat) -> u32 {
    match block {
        BlockFormat::Bc4 => 139,  // VK_FORMAT_BC4_UNORM_BLOCK
        BlockFormat::Bc5 => 141,  // VK_FORMAT_BC5_UNORM_BLOCK
        BlockFormat::Bc7 => 145,  // VK_FORMAT_BC7_UNORM_BLOCK
        BlockFormat::Bc6h => 143, // VK_FORMAT_BC6H_UFLOAT_BLOCK
    }
}

/// The Vulkan format of a texel type `(format, channels, block)`.
fn vk_of((format, channels, block): (StorageFormat, u8, Option<BlockFormat>)) -> u32 {
    match block {
        Some(b) => vk_block_format(b),
        None => vk_format(format, channels),
    }
}

/// The texel type of a Vulkan format this crate writes: `(format, channels, block)`.
fn texel_type(vk: u32) -> Option<(StorageFormat, u8, Option<BlockFormat>)> {
    lean_core::storage::texel_types().find(|&t| vk_of(t) == vk)
}

/// How a KTX2 file is written beyond its texels.
#[derive(Debug, Clone, Default)]
pub struct Ktx2Options {
    /// zstd-supercompress every level at this level (1 to 22); `None` stores them as they are.
    pub zstd: Option<i32>,
    /// Key-value entries besides the bake id (`leanbake.layout`, `leanbake.role`, ...),
    /// written sorted by key as the specification requires.
    pub metadata: Vec<(String, String)>,
    /// `KTXwriter`: the program and version (empty: not written).
    pub writer: String,
}

/// Write a texture as a KTX2 file to `w`.
pub fn write_levels(
    data: &TextureLevels<'_>,
    id: &BakeId,
    options: &Ktx2Options,
    w: &mut impl std::io::Write,
) -> Result<()> {
    // The unit a level is made of: a texel, or a 4x4 block.
    let texel = match data.block {
        Some(b) => b.block_bytes(),
        None => data.format.channel_bytes() * data.channels as usize,
    };
    let dfd = match data.block {
        Some(b) => block_format_descriptor(b, options.zstd.is_some()),
        None => data_format_descriptor(data.format, data.channels, options.zstd.is_some()),
    };
    let levels: Vec<&[u8]> = data.levels.iter().map(|l| l.2).collect();
    let (width, height, _) = data.levels[0];
    let texel_type = (data.format, data.channels, data.block);
    let file = FileParts {
        format: format_words(texel_type),
        size: (width, height),
        unit: texel,
        dfd: &dfd,
    };
    write_file(&file, &levels, id, options, w)
}

/// What a whole KTX2 file needs beside its levels: the header's `vkFormat` and `typeSize`,
/// level 0's size, the bytes of the unit its levels are made of (a texel or a block), and
/// its data format descriptor.
struct FileParts<'a> {
    format: (u32, u32),
    size: (u32, u32),
    unit: usize,
    dfd: &'a [u8],
}

/// Write a KTX2 file whose levels (largest first) are `levels`, each zstd-compressed on the
/// pool where `options` asks: the header, the level index, the descriptor, the key-value
/// data, then the levels smallest first, as the specification orders them.
fn write_file(
    file: &FileParts<'_>,
    levels: &[&[u8]],
    id: &BakeId,
    options: &Ktx2Options,
    w: &mut impl std::io::Write,
) -> Result<()> {
    let count = levels.len();
    let payloads: Vec<std::borrow::Cow<'_, [u8]>> = match options.zstd {
        None => levels.iter().map(|&l| l.into()).collect(),
        Some(level) => {
            use rayon::prelude::*;
            levels
                .par_iter()
                .map(|l| {
                    zstd::bulk::compress(l, level)
                        .map(Into::into)
                        .map_err(zstd_error)
                })
                .collect::<Result<_>>()?
        }
    };
    let kvd = key_value_data(id, options);
    let mut at = head_len(count, file.dfd, &kvd);
    // Levels go smallest first; without supercompression each starts on a multiple of
    // lcm(unit size, 4), with it anywhere.
    let align = level_alignment(file.unit, options);
    let mut offsets = vec![0usize; count];
    for k in (0..count).rev() {
        at = at.next_multiple_of(align);
        offsets[k] = at;
        at += payloads[k].len();
    }
    let index: Vec<[u64; 3]> = (0..count)
        .map(|k| [offsets[k], payloads[k].len(), levels[k].len()].map(|v| v as u64))
        .collect();
    let head = head_bytes(file.format, file.size, options, &index, file.dfd, &kvd);
    w.write_all(&head)?;
    let mut written = head.len();
    for k in (0..count).rev() {
        let pad = offsets[k] - written;
        w.write_all(&[0u8; 16][..pad])?;
        w.write_all(&payloads[k])?;
        written = offsets[k] + payloads[k].len();
    }
    Ok(())
}

/// Where a file's first level may start: the header, the level index, the descriptor and
/// the key-value data come first.
fn head_len(count: usize, dfd: &[u8], kvd: &[u8]) -> usize {
    LEVEL_INDEX_AT + 24 * count + dfd.len() + kvd.len()
}

/// The alignment of each level's data: lcm(texel or block size, 4), or none under
/// supercompression.
fn level_alignment(texel: usize, options: &Ktx2Options) -> usize {
    match options.zstd {
        None => lcm(texel, 4),
        Some(_) => 1,
    }
}

/// The header's `vkFormat` and `typeSize` of a texel type: typeSize 1 for block-compressed
/// formats, as the specification requires, else a channel's bytes.
fn format_words(texel_type: (StorageFormat, u8, Option<BlockFormat>)) -> (u32, u32) {
    let (format, _, block) = texel_type;
    let type_size = match block {
        Some(_) => 1,
        None => format.channel_bytes() as u32,
    };
    (vk_of(texel_type), type_size)
}

/// Everything before the first level: the header, the level index (per level
/// `[byteOffset, byteLength, uncompressedByteLength]`), `dfd` and `kvd`.
fn head_bytes(
    (vk_format, type_size): (u32, u32),
    (width, height): (u32, u32),
    options: &Ktx2Options,
    index: &[[u64; 3]],
    dfd: &[u8],
    kvd: &[u8],
) -> Vec<u8> {
    let count = index.len();
    let dfd_at = LEVEL_INDEX_AT + 24 * count;
    let kvd_at = dfd_at + dfd.len();
    let mut head = Vec::with_capacity(kvd_at + kvd.len());
    head.extend_from_slice(&IDENTIFIER);
    let scheme = if options.zstd.is_some() {
        SCHEME_ZSTD
    } else {
        SCHEME_NONE
    };
    for v in [
        vk_format,
        type_size,
        width,
        height,
        0, // pixelDepth: 2D
        0, // layerCount: not an array
        1, // faceCount
        count as u32,
        scheme,
        dfd_at as u32,
        dfd.len() as u32,
        kvd_at as u32,
        kvd.len() as u32,
    ] {
        head.extend_from_slice(&v.to_le_bytes());
    }
    head.extend_from_slice(&0u64.to_le_bytes()); // sgdByteOffset: none
    head.extend_from_slice(&0u64.to_le_bytes()); // sgdByteLength
    for level in index {
        for v in level {
            head.extend_from_slice(&v.to_le_bytes());
        }
    }
    head.extend_from_slice(dfd);
    head.extend_from_slice(kvd);
    head
}

fn zstd_error(e: std::io::Error) -> Error {
    Error::Unsupported(format!("zstd: {e}"))
}

fn lcm(a: usize, b: usize) -> usize {
    let gcd = |mut a: usize, mut b: usize| {
        while b != 0 {
            (a, b) = (b, a % b);
        }
        a
    };
    a / gcd(a, b) * b
}

fn corrupt(message: impl Into<String>) -> Error {
    Error::input("corrupt", message)
}

fn u32_at(b: &[u8], at: usize) -> Result<u32> {
    b.get(at..at + 4)
        .map(|s| u32::from_le_bytes(s.try_into().expect("4 bytes")))
        .ok_or_else(|| corrupt("KTX2 header is truncated"))
}

fn u64_at(b: &[u8], at: usize) -> Result<u64> {
    b.get(at..at + 8)
        .map(|s| u64::from_le_bytes(s.try_into().expect("8 bytes")))
        .ok_or_else(|| corrupt("KTX2 header is truncated"))
}

fn unsupported(message: impl Into<String>) -> Error {
    Error::input("unsupported-format", message)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample_file(zstd: Option<i32>) -> Vec<u8> {
        let levels: Vec<Vec<u8>> = [(5u32, 3u32), (2, 1), (1, 1)]
            .iter()
            .map(|&(w, h)| (0..w * h * 8).map(|i| (i * 37 % 251) as u8).collect())
            .collect();
        let data = TextureLevels {
            format: StorageFormat::Rgba16F,
            channels: 4,
            block: None,
            levels: vec![
                (5, 3, &levels[0][..]),
                (2, 1, &levels[1][..]),
                (1, 1, &levels[2][..]),
            ],
        };
        let options = Ktx2Options {
            zstd,
            metadata: vec![("leanbake.role".into(), "lean1".into())],
            writer: "test".into(),
        };
        let mut out = Vec::new();
        write_levels(&data, &BakeId([7; 16]), &options, &mut out).unwrap();
        out
    }

    #[test]
    fn hostile_files_are_refused_without_panicking() {
        for zstd in [None, Some(3)] {
            let good = sample_file(zstd);
            let t = read(&good).unwrap();
            assert_eq!(t.bake_id, Some(BakeId([7; 16])));
            assert_eq!(t.levels.len(), 3);
            // Every truncation is an error, never a panic.
            for n in 0..good.len() {
                assert!(read(&good[..n]).is_err(), "truncated at {n}");
            }
            // Every single-byte change is read or refused, never a panic.
            for i in 0..good.len() {
                let mut bad = good.clone();
                bad[i] ^= 0xA5;
                let _ = read(&bad);
            }
            // A changed format, size, level count or level length is refused.
            for field in [12, 20, 24, 40, LEVEL_INDEX_AT + 16] {
                let mut bad = good.clone();
                bad[field] ^= 0x01;
                assert!(
                    read(&bad).is_err(),
                    "field at byte {field} changed and read"
                );
            }
        }
        // A level index that claims more than the file holds allocates nothing.
        let mut huge = sample_file(None);
        huge[LEVEL_INDEX_AT + 16..LEVEL_INDEX_AT + 24].copy_from_slice(&u64::MAX.to_le_bytes());
        assert!(read(&huge).is_err());
    }

    #[test]
    fn the_descriptor_says_what_the_khronos_tables_say() {
        // RGBA16F: 4 + 24 + 4 * 16 bytes, bytesPlane0 = 8, each sample 16 bits FLOAT|SIGNED.
        let d = data_format_descriptor(StorageFormat::Rgba16F, 4, false);
        assert_eq!(d.len(), 4 + 24 + 64);
        assert_eq!(u32::from_le_bytes(d[0..4].try_into().unwrap()), 92);
        assert_eq!(d[20], 8, "bytesPlane0");
        let sample = u32::from_le_bytes(d[28..32].try_into().unwrap());
        assert_eq!(sample & 0xffff, 0, "bit offset of R");
        assert_eq!((sample >> 16) & 0xff, 15, "16 bits, stored minus one");
        assert_eq!(sample >> 24, 0xC0, "R, float, signed");
        let alpha = u32::from_le_bytes(d[28 + 48..32 + 48].try_into().unwrap());
        assert_eq!(alpha & 0xffff, 48);
        assert_eq!(alpha >> 24, 0xC0 | 15);
        // R8: one sample of 8 bits, 0..255.
        let d = data_format_descriptor(StorageFormat::Rgba8Unorm, 1, false);
        assert_eq!(
            data_format_descriptor(StorageFormat::Rgba8Unorm, 1, true)[20],
            0,
            "unsized"
        );
        assert_eq!(d.len(), 4 + 24 + 16);
        assert_eq!(u32::from_le_bytes(d[40..44].try_into().unwrap()), 255);
        assert_eq!(lcm(16, 4), 16);
        assert_eq!(lcm(2, 4), 4);
    }
}
