//! The data format descriptor: written for the texel types leanbake writes, and checked on
//! read (colour model, transfer function, bytesPlane, typeSize); any other is refused as
//! `unsupported-format`.

use lean_core::Result;
use lean_core::storage::StorageFormat;
use lean_core::storage::block::BlockFormat;

use super::{corrupt, u32_at, unsupported};

/// The start of a basic data format descriptor with `samples` samples to follow: its sizes,
/// Khronos' basic descriptor type, version 1.3, colour model `model`, BT.709 primaries,
/// linear transfer (the data is never sRGB), no flags, the texel block dimensions and
/// `bytesPlane0`.
pub(super) fn descriptor_head(samples: u32, model: u8, block_dim: [u8; 4], plane0: u8) -> Vec<u8> {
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
pub(super) fn block_format_descriptor(block: BlockFormat, supercompressed: bool) -> Vec<u8> {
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
pub(super) fn data_format_descriptor(
    format: StorageFormat,
    channels: u8,
    supercompressed: bool,
) -> Vec<u8> {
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

/// The largest data format descriptor a reader takes (this crate's are under 100 bytes).
pub(super) const MAX_DFD_BYTES: u32 = 4096;

/// Refuse a data format descriptor that does not describe `texel` as this crate writes it:
/// the colour model, the transfer function (linear: a normal, moment or roughness texture
/// is never sRGB), `bytesPlane0` and each sample's bits, channel and float/signed
/// qualifiers (sample bounds, primaries and flags are not read). A descriptor that does not
/// hold together is `corrupt`; a sound one of another kind is `unsupported-format`.
pub(super) fn check_descriptor(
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
pub(super) fn sized_plane0(
    (format, channels, block): (StorageFormat, u8, Option<BlockFormat>),
) -> u8 {
    match block {
        Some(b) => b.block_bytes() as u8,
        None => (format.channel_bytes() * channels as usize) as u8,
    }
}
