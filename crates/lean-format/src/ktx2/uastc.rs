//! UASTC in KTX 2.0: Basis Universal's 4x4 block format, which glTF's `KHR_texture_basisu`
//! carries and viewers transcode to whatever their GPU takes (BC7, ASTC, ETC2). The levels
//! are the bake's own: each is handed to the encoder as given (its `source_mipmap_images`),
//! never regenerated, so every level keeps the variance the bake put in it.
//!
//! Binomial's encoder (through `basis-universal`) writes a `.basis` file; its UASTC slices
//! are the raw 16-byte blocks a KTX2 level holds, so they are taken from there and put in a
//! KTX2 container written here, with the data format descriptor the KTX specification gives
//! UASTC (colour model 166) and, optionally, zstd supercompression.

use basis_universal::{
    BasisTextureFormat, ColorSpace, Compressor, CompressorParams, UASTC_QUALITY_DEFAULT,
};
use lean_core::{Error, Result};

use super::descriptor::descriptor_head;
use super::{FileParts, Ktx2Options, write_file};
use crate::bake_id::BakeId;

/// Bytes of one UASTC block.
const BLOCK_BYTES: usize = 16;

/// `KHR_DF_MODEL_UASTC`.
const MODEL_UASTC: u8 = 166;

/// Which channels a UASTC texture's texels carry, as its descriptor's one sample says
/// (`KHR_DF_CHANNEL_UASTC_*`): transcoders choose their target formats by it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UastcChannels {
    /// Red, green, blue; alpha is opaque.
    Rgb,
    /// All four.
    Rgba,
}

impl UastcChannels {
    fn id(self) -> u32 {
        match self {
            UastcChannels::Rgb => 0,
            UastcChannels::Rgba => 3,
        }
    }
}

/// Encode RGBA8 levels (each `(width, height, texels)`, largest first, every level a MIP
/// level of the one before) as UASTC, and write them as one KTX2 file to `w`.
pub fn write_uastc(
    levels: &[(u32, u32, &[u8])],
    channels: UastcChannels,
    id: &BakeId,
    options: &Ktx2Options,
    w: &mut impl std::io::Write,
) -> Result<()> {
    let blocks = encode(levels)?;
    let plane0 = if options.zstd.is_some() {
        0
    } else {
        BLOCK_BYTES as u8
    };
    let mut dfd = descriptor_head(1, MODEL_UASTC, [3, 3, 0, 0], plane0);
    // One 128-bit sample: the block, its channels as the id says; lower 0, upper all ones.
    for v in [(127 << 16) | (channels.id() << 24), 0, 0, u32::MAX] {
        dfd.extend_from_slice(&u32::to_le_bytes(v));
    }
    let (width, height, _) = levels[0];
    let file = FileParts {
        // vkFormat VK_FORMAT_UNDEFINED and typeSize 1, as the specification has for UASTC.
        format: (0, 1),
        size: (width, height),
        unit: BLOCK_BYTES,
        dfd: &dfd,
    };
    let blocks: Vec<&[u8]> = blocks.iter().map(Vec::as_slice).collect();
    write_file(&file, &blocks, id, options, w)
}

/// Each level's UASTC blocks, row by row, from Binomial's encoder given the levels as they
/// are (linear metrics: the texels are data, not colour).
fn encode(levels: &[(u32, u32, &[u8])]) -> Result<Vec<Vec<u8>>> {
    let (width, height, _) = *levels.first().ok_or_else(|| unsupported("no levels"))?;
    if width % 4 != 0 || height % 4 != 0 {
        return Err(unsupported(format!(
            "UASTC in glTF needs sides that are multiples of 4; this texture is {width}x{height}"
        )));
    }
    for &(w, h, texels) in levels {
        assert_eq!(texels.len(), w as usize * h as usize * 4, "RGBA8 texels");
    }
    basis_universal::encoder_init();
    let mut params = CompressorParams::new();
    params.set_basis_format(BasisTextureFormat::UASTC4x4);
    params.set_uastc_quality_level(UASTC_QUALITY_DEFAULT);
    params.set_color_space(ColorSpace::Linear);
    params.set_generate_mipmaps(false);
    params.set_print_status_to_stdout(false);
    let (w, h, t) = levels[0];
    params.source_image_mut(0).init(t, w, h, 4);
    for (k, &(w, h, t)) in levels.iter().enumerate().skip(1) {
        params
            .source_mipmap_image_mut(0, k as u32 - 1)
            .init(t, w, h, 4);
    }
    let threads = rayon::current_num_threads().max(1) as u32;
    let mut compressor = Compressor::new(threads);
    // SAFETY: `params` outlives `compressor`'s use of it (both end in this function), and
    // every source image was initialised above with its own size and texels.
    unsafe {
        if !compressor.init(&params) {
            return Err(unsupported("the UASTC encoder refused its parameters"));
        }
        compressor
            .process()
            .map_err(|e| unsupported(format!("the UASTC encoder failed: {e:?}")))?;
    }
    slices(compressor.basis_file(), levels)
}

/// The UASTC blocks of each level of a `.basis` file's one image: its header gives where
/// the slice descriptors are (`basis_file_header` of `basisu_file_headers.h`, little-endian
/// packed integers), each descriptor its level's blocks.
fn slices(basis: &[u8], levels: &[(u32, u32, &[u8])]) -> Result<Vec<Vec<u8>>> {
    let int = |at: usize, n: usize| -> Result<usize> {
        let b = basis
            .get(at..at + n)
            .ok_or_else(|| unsupported("the UASTC encoder's output is truncated"))?;
        Ok(b.iter().rev().fold(0usize, |v, &x| (v << 8) | x as usize))
    };
    let total_slices = int(14, 3)?;
    let descriptors = int(65, 4)?;
    if total_slices != levels.len() || int(20, 1)? != 1 {
        return Err(unsupported(format!(
            "the UASTC encoder wrote {total_slices} slices for {} levels",
            levels.len()
        )));
    }
    let mut out = Vec::with_capacity(levels.len());
    for (k, &(w, h, _)) in levels.iter().enumerate() {
        let d = descriptors + 23 * k;
        let (level, blocks_x, blocks_y) = (int(d + 3, 1)?, int(d + 9, 2)?, int(d + 11, 2)?);
        let (offset, size) = (int(d + 13, 4)?, int(d + 17, 4)?);
        let expected = (w as usize).div_ceil(4) * (h as usize).div_ceil(4) * BLOCK_BYTES;
        if level != k || blocks_x * blocks_y * BLOCK_BYTES != expected || size != expected {
            return Err(unsupported(format!(
                "the UASTC encoder's slice {k} is not level {k}'s {expected} bytes of blocks"
            )));
        }
        let data = basis
            .get(offset..offset + size)
            .ok_or_else(|| unsupported("the UASTC encoder's output is truncated"))?;
        out.push(data.to_vec());
    }
    Ok(out)
}

fn unsupported(message: impl Into<String>) -> Error {
    Error::input("unsupported-format", message)
}
