//! KTX 2.0 (Khronos), one 2D texture with its full MIP chain: the header, the level index,
//! a basic data format descriptor, key-value data carrying the bake id and the sidecar's
//! essentials, and the levels smallest first as the specification orders them, optionally
//! zstd-supercompressed one level at a time. Written and read here without a KTX library;
//! the tests check every file with an independent parser (`ktx-parse`).

use lean_core::storage::StorageFormat;
use lean_core::storage::block::BlockFormat;
use lean_core::{Error, Result};

use crate::bake_id::BakeId;
use crate::{LoadedTexture, TextureLevels};

mod stream;
pub use stream::write_pair_streamed;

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

/// The start of a basic data format descriptor with `samples` samples to follow: its sizes,
/// Khronos' basic descriptor type, version 1.3, colour model `model`, BT.709 primaries,
/// linear transfer (the data is never sRGB), no flags, the texel block dimensions and
/// `bytesPlane0`.
fn descriptor_head(samples: u32, model: u8, block_dim: [u8; 4], plane0: u8) -> Vec<u8> {
    let block_size = 24 + 16 * samples;
    let mut d = Vec::with_capacity(4 + block_size as usize);
    let word = |d: &mut Vec<u8>, v: u32| d.extend_from_slice(&v.to_le_bytes());
    word(&mut d, 4 + block_size); // dfdTotalSize
    word(&mut d, 0); // vendorId 0 (Khronos), descriptorType 0 (basic format)
    word(&mut d, 2 | (block_size << 16)); // versionNumber 2 (1.3), descriptorBlockSize
    d.extend_from_slice(&[model, 1, 1, 0]); // colorModel, BT709, LINEAR, flags 0
    d.extend_from_slice(&block_dim);
    d.extend_from_slice(&[plane0, 0, 0, 0, 0, 0, 0, 0]); // bytesPlane0..7
    d
}

/// The basic data format descriptor of a block format: colour model BC4 (131), BC5 (132),
/// BC6H (133) or BC7 (134), BT.709, linear, 4x4 texel blocks; one 64-bit sample per channel
/// for BC4/BC5 (BC5: red, then green at bit 64), one 128-bit sample (channel 0, the colour)
/// for BC6H and BC7; lower 0 and upper `u32::MAX` as the Khronos Data Format specification
/// gives them for unsigned normalised BC formats, and for BC6H's unsigned floats the FLOAT
/// qualifier with lower 0.0 and upper 1.0. Unsized when supercompressed.
fn block_format_descriptor(block: BlockFormat, supercompressed: bool) -> Vec<u8> {
    // (bitOffset, bitLength - 1, channel id) of each sample.
    let sample_list: &[(u32, u32, u32)] = match block {
        BlockFormat::Bc4 => &[(0, 63, 0)],
        BlockFormat::Bc5 => &[(0, 63, 0), (64, 63, 1)],
        BlockFormat::Bc7 | BlockFormat::Bc6h => &[(0, 127, 0)],
    };
    let samples = sample_list.len() as u32;
    let model = match block {
        BlockFormat::Bc4 => 131,
        BlockFormat::Bc5 => 132,
        BlockFormat::Bc6h => 133,
        BlockFormat::Bc7 => 134,
    };
    // (qualifiers, sampleLower, sampleUpper).
    let (qualifiers, lower, upper) = match block {
        BlockFormat::Bc6h => (0x80, 0.0f32.to_bits(), 1.0f32.to_bits()),
        _ => (0, 0, u32::MAX),
    };
    let plane0 = if supercompressed {
        0
    } else {
        block.block_bytes() as u8
    };
    // texelBlockDimension 4x4x1x1 (each minus 1).
    let mut d = descriptor_head(samples, model, [3, 3, 0, 0], plane0);
    let word = |d: &mut Vec<u8>, v: u32| d.extend_from_slice(&v.to_le_bytes());
    for &(offset, length, channel) in sample_list {
        word(
            &mut d,
            offset | (length << 16) | ((channel | qualifiers) << 24),
        );
        word(&mut d, 0); // samplePosition 0..3
        word(&mut d, lower);
        word(&mut d, upper);
    }
    d
}

/// The basic data format descriptor of an uncompressed RGBA-family texel type: colour model
/// RGBSDA, BT.709 primaries, linear transfer (the data is never sRGB), one sample per
/// channel. A supercompressed file's descriptor is unsized (`bytesPlane0` 0), as the
/// specification asks: its levels have no fixed texel size until inflated.
fn data_format_descriptor(format: StorageFormat, channels: u8, supercompressed: bool) -> Vec<u8> {
    let bytes = format.channel_bytes() as u32;
    let float = format.is_float();
    let samples = channels as u32;
    let plane0 = if supercompressed { 0 } else { bytes * samples };
    // Colour model RGBSDA (1); texelBlockDimension 1x1x1x1 (each minus 1).
    let mut d = descriptor_head(samples, 1, [0, 0, 0, 0], plane0 as u8);
    let word = |d: &mut Vec<u8>, v: u32| d.extend_from_slice(&v.to_le_bytes());
    for c in 0..samples {
        // Channel ids: R 0, G 1, B 2, A 15; float samples are qualified FLOAT | SIGNED.
        let id = if c == 3 { 15 } else { c };
        let qualifiers = if float { 0x80 | 0x40 } else { 0 };
        let bit_offset = c * bytes * 8;
        let bit_length = bytes * 8 - 1;
        word(
            &mut d,
            bit_offset | (bit_length << 16) | ((id | qualifiers) << 24),
        );
        word(&mut d, 0); // samplePosition 0..3
        let (lower, upper) = if float {
            ((-1.0f32).to_bits(), 1.0f32.to_bits())
        } else {
            (0, (1u32 << (bytes * 8)) - 1)
        };
        word(&mut d, lower);
        word(&mut d, upper);
    }
    d
}

/// The key-value data: every entry `length, key NUL value NUL, padding to 4`, sorted by key.
fn key_value_data(id: &BakeId, options: &Ktx2Options) -> Vec<u8> {
    let mut entries: Vec<(String, String)> = options.metadata.clone();
    if !options.writer.is_empty() {
        entries.push(("KTXwriter".into(), options.writer.clone()));
    }
    // Rows are stored top to bottom: right, down.
    entries.push(("KTXorientation".into(), "rd".into()));
    entries.push((ID_KEY.into(), id.to_hex()));
    entries.sort_by(|a, b| a.0.as_bytes().cmp(b.0.as_bytes()));
    let mut out = Vec::new();
    for (key, value) in entries {
        let len = key.len() + 1 + value.len() + 1;
        out.extend_from_slice(&(len as u32).to_le_bytes());
        out.extend_from_slice(key.as_bytes());
        out.push(0);
        out.extend_from_slice(value.as_bytes());
        out.push(0);
        out.resize(out.len().next_multiple_of(4), 0);
    }
    out
}

/// Write a texture as a KTX2 file to `w`.
pub fn write_levels(
    data: &TextureLevels<'_>,
    id: &BakeId,
    options: &Ktx2Options,
    w: &mut impl std::io::Write,
) -> Result<()> {
    let (width, height, _) = data.levels[0];
    let count = data.levels.len();
    // The unit a level is made of: a texel, or a 4x4 block.
    let texel = match data.block {
        Some(b) => b.block_bytes(),
        None => data.format.channel_bytes() * data.channels as usize,
    };
    let payloads: Vec<std::borrow::Cow<'_, [u8]>> = match options.zstd {
        None => data.levels.iter().map(|l| l.2.into()).collect(),
        Some(level) => {
            use rayon::prelude::*;
            data.levels
                .par_iter()
                .map(|l| {
                    zstd::bulk::compress(l.2, level)
                        .map(Into::into)
                        .map_err(zstd_error)
                })
                .collect::<Result<_>>()?
        }
    };
    let dfd = match data.block {
        Some(b) => block_format_descriptor(b, options.zstd.is_some()),
        None => data_format_descriptor(data.format, data.channels, options.zstd.is_some()),
    };
    let kvd = key_value_data(id, options);
    let mut at = head_len(count, &dfd, &kvd);
    // Levels go smallest first; without supercompression each starts on a multiple of
    // lcm(texel size, 4), with it anywhere.
    let align = level_alignment(texel, options);
    let mut offsets = vec![0usize; count];
    for k in (0..count).rev() {
        at = at.next_multiple_of(align);
        offsets[k] = at;
        at += payloads[k].len();
    }
    let index: Vec<[u64; 3]> = (0..count)
        .map(|k| [offsets[k], payloads[k].len(), data.levels[k].2.len()].map(|v| v as u64))
        .collect();
    let texel_type = (data.format, data.channels, data.block);
    let head = head_bytes(texel_type, (width, height), options, &index, &dfd, &kvd);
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

/// Everything before the first level: the header, the level index (per level
/// `[byteOffset, byteLength, uncompressedByteLength]`), `dfd` and `kvd`.
fn head_bytes(
    texel_type: (StorageFormat, u8, Option<BlockFormat>),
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
    let (format, _, block) = texel_type;
    // typeSize 1 for block-compressed formats, as the specification requires.
    let type_size = match block {
        Some(_) => 1,
        None => format.channel_bytes() as u32,
    };
    for v in [
        vk_of(texel_type),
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

/// The parsed header and index of a KTX2 file.
struct Header {
    vk_format: u32,
    width: u32,
    height: u32,
    level_count: u32,
    scheme: u32,
    kvd: std::ops::Range<usize>,
    /// Per level: `(byteOffset, byteLength, uncompressedByteLength)`.
    levels: Vec<(u64, u64, u64)>,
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

/// The largest data format descriptor a reader takes (this crate's are under 100 bytes).
const MAX_DFD_BYTES: u32 = 4096;

fn unsupported(message: impl Into<String>) -> Error {
    Error::input("unsupported-format", message)
}

/// The header and level index from a file's first bytes (at least the level index and the
/// data format descriptor). What the file is comes before whether it is sound: a valid file
/// this reader does not take (1D, 3D, an array, a cube, `levelCount` 0, a format or
/// descriptor leanbake does not write) is `unsupported-format`, never `corrupt`.
fn header(b: &[u8]) -> Result<Header> {
    if !b.starts_with(&IDENTIFIER) {
        return Err(corrupt("not a KTX2 file (no KTX 20 identifier)"));
    }
    let word = |i: usize| u32_at(b, 12 + 4 * i);
    let (vk_format, type_size, width, height) = (word(0)?, word(1)?, word(2)?, word(3)?);
    let (depth, layers, faces, level_count, scheme) =
        (word(4)?, word(5)?, word(6)?, word(7)?, word(8)?);
    let kind = match (height, depth, layers, faces) {
        (0, ..) => Some("a 1D texture".to_string()),
        (_, d, ..) if d > 0 => Some(format!("a 3D texture ({width}x{height}x{d})")),
        (_, _, l, _) if l > 0 => Some(format!("an array of {l} layers")),
        (.., 6) => Some("a cube map".to_string()),
        (.., 1) => None,
        (.., f) => return Err(corrupt(format!("KTX2 faceCount {f} (1 or 6)"))),
    };
    if let Some(kind) = kind {
        return Err(unsupported(format!(
            "KTX2 file holds {kind}: leanbake reads one 2D texture"
        )));
    }
    if level_count == 0 {
        return Err(unsupported(
            "KTX2 levelCount 0 asks the loader to make the MIP levels: leanbake reads stored levels",
        ));
    }
    if scheme != SCHEME_NONE && scheme != SCHEME_ZSTD {
        return Err(unsupported(format!(
            "KTX2 supercompression scheme {scheme} (this reader takes none and zstd)"
        )));
    }
    let texel = texel_type(vk_format).ok_or_else(|| {
        unsupported(format!(
            "KTX2 vkFormat {vk_format} is not a texel type leanbake writes"
        ))
    })?;
    let side = 1..=lean_core::storage::MAX_TEXTURE_SIDE;
    if !side.contains(&width) || !side.contains(&height) || level_count > MAX_LEVELS {
        return Err(corrupt(format!(
            "KTX2 header says {width}x{height} with {level_count} levels"
        )));
    }
    let full = lean_core::mip::level_count(width, height);
    if level_count > full {
        return Err(corrupt(format!(
            "KTX2 texture has {level_count} MIP levels; a {width}x{height} chain has at most {full}"
        )));
    }
    let want_type_size = match texel.2 {
        Some(_) => 1,
        None => texel.0.channel_bytes() as u32,
    };
    if type_size != want_type_size {
        return Err(corrupt(format!(
            "KTX2 typeSize {type_size}; vkFormat {vk_format} has {want_type_size}"
        )));
    }
    let (dfd_at, dfd_len) = (word(9)? as usize, word(10)?);
    if dfd_at != LEVEL_INDEX_AT + 24 * level_count as usize {
        return Err(corrupt(format!(
            "KTX2 data format descriptor at byte {dfd_at}, not right after the level index"
        )));
    }
    if dfd_len > MAX_DFD_BYTES {
        return Err(unsupported(format!(
            "KTX2 data format descriptor of {dfd_len} bytes"
        )));
    }
    let dfd = b
        .get(dfd_at..dfd_at + dfd_len as usize)
        .ok_or_else(|| corrupt("KTX2 data format descriptor is truncated"))?;
    check_descriptor(dfd, texel, scheme != SCHEME_NONE)?;
    let (kvd_at, kvd_len) = (word(11)? as usize, word(12)?);
    if kvd_len > MAX_KVD_BYTES {
        return Err(corrupt(format!("KTX2 key-value data of {kvd_len} bytes")));
    }
    // The key-value data follows the descriptor, or is absent with offset 0; supercompression
    // global data is BasisLZ's only.
    let kvd_where = if kvd_len == 0 {
        0
    } else {
        dfd_at + dfd_len as usize
    };
    if kvd_at != kvd_where {
        return Err(corrupt(format!(
            "KTX2 key-value data at byte {kvd_at}, where it must be at {kvd_where}"
        )));
    }
    let (sgd_at, sgd_len) = (u64_at(b, 64)?, u64_at(b, 72)?);
    if sgd_at != 0 || sgd_len != 0 {
        return Err(corrupt(format!(
            "KTX2 supercompression global data ({sgd_len} bytes at {sgd_at}) without BasisLZ"
        )));
    }
    let levels = (0..level_count as usize)
        .map(|k| {
            let at = LEVEL_INDEX_AT + 24 * k;
            Ok((u64_at(b, at)?, u64_at(b, at + 8)?, u64_at(b, at + 16)?))
        })
        .collect::<Result<_>>()?;
    Ok(Header {
        vk_format,
        width,
        height,
        level_count,
        scheme,
        kvd: kvd_at..kvd_at + kvd_len as usize,
        levels,
    })
}

/// Refuse a data format descriptor that does not describe `texel` as this crate writes it:
/// the colour model, the transfer function (linear: a normal, moment or roughness texture
/// is never sRGB), `bytesPlane0` and each sample's bits, channel and float/signed
/// qualifiers (sample bounds, primaries and flags are not read). A descriptor that does not
/// hold together is `corrupt`; a sound one of another kind is `unsupported-format`.
fn check_descriptor(
    dfd: &[u8],
    texel: (StorageFormat, u8, Option<BlockFormat>),
    supercompressed: bool,
) -> Result<()> {
    let total = u32_at(dfd, 0).map_err(|_| corrupt("KTX2 data format descriptor is empty"))?;
    let version_and_size = u32_at(dfd, 8)?;
    let block_size = (version_and_size >> 16) as usize;
    // One basic block: 24 bytes and 16 a sample, dfdTotalSize four more.
    if total as usize != dfd.len()
        || block_size + 4 != dfd.len()
        || block_size < 24 + 16
        || !(block_size - 24).is_multiple_of(16)
    {
        return Err(corrupt(format!(
            "KTX2 data format descriptor sizes disagree (dfdTotalSize {total}, block {block_size}, {} bytes)",
            dfd.len()
        )));
    }
    if u32_at(dfd, 4)? == 0 && version_and_size & 0xffff != 2 {
        return Err(corrupt(format!(
            "KTX2 basic descriptor version {} (the specification's is 2, KDF 1.3)",
            version_and_size & 0xffff
        )));
    }
    // Colour primaries are enumerated 0 to 12; bytesPlane1..7 are 0 (one plane).
    if dfd[13] > 12 || dfd[21..28].iter().any(|&b| b != 0) {
        return Err(corrupt(format!(
            "KTX2 data format descriptor with colour primaries {} or a second plane",
            dfd[13]
        )));
    }
    let want = match texel.2 {
        Some(b) => block_format_descriptor(b, supercompressed),
        None => data_format_descriptor(texel.0, texel.1, supercompressed),
    };
    // Each sample: bitOffset, bitLength, channel id and qualifiers (its first word).
    let samples = |d: &[u8], size: usize| -> Vec<u32> {
        (0..(size - 24) / 16)
            .map(|i| u32_at(d, 4 + 24 + 16 * i).unwrap_or(0))
            .collect()
    };
    let want_size = (u32_at(&want, 8)? >> 16) as usize;
    let (model, transfer, plane0) = (dfd[12], dfd[14], dfd[20]);
    let what = if u32_at(dfd, 4)? != 0 {
        "a vendor or type other than Khronos' basic descriptor".to_string()
    } else if model != want[12] {
        format!("colour model {model} (leanbake writes {})", want[12])
    } else if transfer != 1 {
        format!("transfer function {transfer} (leanbake writes 1, linear)")
    } else if plane0 != want[20] && !(supercompressed && plane0 == sized_plane0(texel)) {
        format!("bytesPlane0 {plane0} (leanbake writes {})", want[20])
    } else if samples(dfd, block_size) != samples(&want, want_size) {
        "samples other than those leanbake writes".to_string()
    } else {
        return Ok(());
    };
    Err(unsupported(format!(
        "KTX2 data format descriptor with {what} for this vkFormat"
    )))
}

/// `bytesPlane0` of an uncompressed texel type (a block's bytes for a block format). A
/// supercompressed file may give it (KTX 2.0.3 does) or 0 (what this crate writes).
fn sized_plane0((format, channels, block): (StorageFormat, u8, Option<BlockFormat>)) -> u8 {
    match block {
        Some(b) => b.block_bytes() as u8,
        None => (format.channel_bytes() * channels as usize) as u8,
    }
}

/// The key-value entries of a key-value block, values without their terminating NUL,
/// checked against the specification's rules (section 3.11 and the `KTX` keys of 3.12):
/// keys UTF-8, unique and sorted by their bytes; keys starting with `KTX` or `ktx` only the
/// specification's, with the values it allows. A 2D texture's `KTXorientation` other than
/// `rd` (rows top to bottom) and `KTXcubemapIncomplete` are `unsupported-format`.
fn entries(kvd: &[u8]) -> Result<Vec<(String, Vec<u8>)>> {
    let mut out: Vec<(String, Vec<u8>)> = Vec::new();
    let mut at = 0;
    while at + 4 <= kvd.len() {
        let len = u32_at(kvd, at)? as usize;
        let entry = kvd
            .get(at + 4..at + 4 + len)
            .ok_or_else(|| corrupt("KTX2 key-value entry runs past its block"))?;
        let nul = entry
            .iter()
            .position(|&c| c == 0)
            .ok_or_else(|| corrupt("KTX2 key without its NUL"))?;
        let key = std::str::from_utf8(&entry[..nul])
            .map_err(|_| corrupt("KTX2 key is not UTF-8"))?
            .to_string();
        if nul == 0 {
            return Err(corrupt("KTX2 key-value entry with an empty key"));
        }
        if let Some((last, _)) = out.last()
            && last.as_bytes() >= key.as_bytes()
        {
            return Err(corrupt(format!(
                "KTX2 keys out of order or repeated: '{key}' after '{last}'"
            )));
        }
        let raw = &entry[nul + 1..];
        check_reserved(&key, raw)?;
        let mut value = raw.to_vec();
        if value.last() == Some(&0) {
            value.pop();
        }
        out.push((key, value));
        at = (at + 4 + len).next_multiple_of(4);
    }
    check_writer(&out)?;
    Ok(out)
}

/// The specification's rules for the keys it reserves (`KTX...`, and no other `ktx...`).
fn check_reserved(key: &str, raw: &[u8]) -> Result<()> {
    let text = || -> Result<&str> {
        let Some((&0, body)) = raw.split_last() else {
            return Err(corrupt(format!("KTX2 {key} value without its NUL")));
        };
        std::str::from_utf8(body).map_err(|_| corrupt(format!("KTX2 {key} value is not UTF-8")))
    };
    match key {
        "KTXorientation" => match text()? {
            "rd" => Ok(()),
            o if o.len() == 2
                && matches!(o.as_bytes()[0], b'r' | b'l')
                && matches!(o.as_bytes()[1], b'd' | b'u') =>
            {
                Err(unsupported(format!(
                    "KTX2 orientation '{o}': leanbake reads rows top to bottom, left to right (rd)"
                )))
            }
            o => Err(corrupt(format!(
                "KTX2 KTXorientation '{o}' is not a 2D orientation"
            ))),
        },
        "KTXswizzle" => match text()? {
            s if s.len() == 4 && s.bytes().all(|c| b"rgba01".contains(&c)) => Ok(()),
            s => Err(corrupt(format!(
                "KTX2 KTXswizzle '{s}' (4 of r, g, b, a, 0, 1)"
            ))),
        },
        "KTXwriter" | "KTXwriterScParams" => text().map(|_| ()),
        "KTXglFormat" | "KTXdxgiFormat__" | "KTXmetalPixelFormat" => Err(corrupt(format!(
            "KTX2 {key} is only for vkFormat 0 (VK_FORMAT_UNDEFINED)"
        ))),
        "KTXcubemapIncomplete" => Err(unsupported(
            "KTX2 incomplete cube map: leanbake reads one 2D texture",
        )),
        "KTXmapRange" => Err(unsupported(
            "KTX2 values remapped by KTXmapRange: leanbake reads the stored values as they are",
        )),
        "KTXanimData" | "KTXastcDecodeMode" => Ok(()),
        k if k.len() >= 3 && k[..3].eq_ignore_ascii_case("ktx") => Err(corrupt(format!(
            "KTX2 key '{k}' is reserved by the specification but not one of its keys"
        ))),
        _ => Ok(()),
    }
}

/// `KTXwriterScParams` needs `KTXwriter` beside it.
fn check_writer(entries: &[(String, Vec<u8>)]) -> Result<()> {
    let has = |k: &str| entries.iter().any(|(key, _)| key == k);
    if has("KTXwriterScParams") && !has("KTXwriter") {
        return Err(corrupt("KTX2 KTXwriterScParams without KTXwriter"));
    }
    Ok(())
}

fn id_of(kvd: &[u8]) -> Result<Option<BakeId>> {
    Ok(entries(kvd)?
        .into_iter()
        .find(|(k, _)| k == ID_KEY)
        .and_then(|(_, v)| BakeId::from_hex(std::str::from_utf8(&v).ok()?)))
}

/// The bake id of a KTX2 file, reading its header, level index and key-value data only.
pub fn bake_id(file: &mut (impl std::io::Read + std::io::Seek)) -> Result<Option<BakeId>> {
    use std::io::SeekFrom;
    let mut head = vec![0u8; LEVEL_INDEX_AT + 24 * MAX_LEVELS as usize + MAX_DFD_BYTES as usize];
    let n = read_up_to(file, &mut head)?;
    head.truncate(n);
    let h = header(&head)?;
    let mut kvd = vec![0u8; h.kvd.len()];
    file.seek(SeekFrom::Start(h.kvd.start as u64))?;
    file.read_exact(&mut kvd)
        .map_err(|_| corrupt("KTX2 key-value data is truncated"))?;
    id_of(&kvd)
}

/// The length a KTX2 file needs, from its header and level index: the end of its last level
/// or of its key-value data, whichever is later ([`crate::Container::length_bound`]).
pub fn length_bound(head: &[u8]) -> Result<u64> {
    let h = header(head)?;
    let levels = h
        .levels
        .iter()
        .map(|&(offset, length, _)| offset.checked_add(length))
        .try_fold(h.kvd.end as u64, |end, e| e.map(|e| end.max(e)))
        .ok_or_else(|| corrupt("KTX2 level index points past any file"))?;
    Ok(levels)
}

/// What a KTX2 header says, for [`crate::describe`]: the texel type, size, levels,
/// supercompression, bake id and `leanbake.role` (where the key-value data is in `head`).
pub(crate) fn describe(head: &[u8]) -> Result<crate::describe::Facts> {
    let h = header(head)?;
    let texel = texel_type(h.vk_format).expect("checked by the header");
    let kvd = head.get(h.kvd.clone());
    let entries = kvd.map(entries).transpose()?.unwrap_or_default();
    let value = |key: &str| {
        entries
            .iter()
            .find(|(k, _)| k == key)
            .and_then(|(_, v)| String::from_utf8(v.clone()).ok())
    };
    Ok(crate::describe::Facts {
        texel,
        width: h.width,
        height: h.height,
        levels: h.level_count,
        compression: (h.scheme == SCHEME_ZSTD).then(|| "zstd".to_string()),
        bake_id: value(ID_KEY).and_then(|v| BakeId::from_hex(&v)),
        role: value("leanbake.role"),
        length: length_bound(head)?,
    })
}

fn read_up_to(r: &mut impl std::io::Read, buf: &mut [u8]) -> Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match r.read(&mut buf[n..])? {
            0 => break,
            m => n += m,
        }
    }
    Ok(n)
}

/// The key-value entries of a KTX2 file (for tools and tests).
pub fn metadata(bytes: &[u8]) -> Result<Vec<(String, Vec<u8>)>> {
    let h = header(bytes)?;
    let kvd = bytes
        .get(h.kvd.clone())
        .ok_or_else(|| corrupt("KTX2 key-value data is truncated"))?;
    entries(kvd)
}

/// Read a KTX2 file written by [`write_levels`] (any uncompressed texel type it writes,
/// supercompressed or not). Every length is checked against the level's size before anything
/// is allocated for it, so a hostile file costs at most its own size.
pub fn read(bytes: &[u8]) -> Result<LoadedTexture> {
    let h = header(bytes)?;
    let (format, channels, block) = texel_type(h.vk_format).ok_or_else(|| {
        Error::input(
            "unsupported-format",
            format!(
                "KTX2 vkFormat {} is not a texel type leanbake writes",
                h.vk_format
            ),
        )
    })?;
    let mut levels = Vec::with_capacity(h.level_count as usize);
    for (k, &(offset, length, raw)) in h.levels.iter().enumerate() {
        let (lw, lh) = (
            lean_core::mip::level_size(h.width, k as u32),
            lean_core::mip::level_size(h.height, k as u32),
        );
        let want = lean_core::storage::level_bytes(format, channels, block, (lw, lh)) as u64;
        if raw != want {
            return Err(corrupt(format!(
                "KTX2 level {k} holds {raw} bytes, a {lw}x{lh} level {want}"
            )));
        }
        let stored = usize::try_from(offset)
            .ok()
            .zip(usize::try_from(length).ok())
            .and_then(|(o, l)| bytes.get(o..o.checked_add(l)?))
            .ok_or_else(|| corrupt(format!("KTX2 is truncated in MIP level {k}")))?;
        let data = match h.scheme {
            SCHEME_ZSTD => {
                let out = zstd::bulk::decompress(stored, want as usize)
                    .map_err(|e| corrupt(format!("KTX2 level {k} does not decompress: {e}")))?;
                if out.len() as u64 != want {
                    return Err(corrupt(format!(
                        "KTX2 level {k} decompresses to {} bytes, not {want}",
                        out.len()
                    )));
                }
                out
            }
            _ if length != want => {
                return Err(corrupt(format!(
                    "KTX2 level {k} stores {length} bytes, not {want}"
                )));
            }
            _ => stored.to_vec(),
        };
        levels.push((lw, lh, data));
    }
    let kvd = bytes
        .get(h.kvd.clone())
        .ok_or_else(|| corrupt("KTX2 key-value data is truncated"))?;
    Ok(LoadedTexture {
        format,
        channels,
        block,
        levels,
        bake_id: id_of(kvd)?,
    })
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
