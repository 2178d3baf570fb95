//! DDS with a DX10 header, one texture with its full MIP chain, via `ddsfile`.

use std::io::Write;
use std::path::Path;

use ddsfile::{AlphaMode, D3D10ResourceDimension, Dds, DxgiFormat, NewDxgiParams};
use lean_core::storage::block::BlockFormat;
use lean_core::storage::{PackStats, PackedChain, Packer, StorageFormat, TextureShape};
use lean_core::{Error, Result};

use crate::bake_id::BakeId;
use crate::io::Sink;
use crate::texture::{LoadedTexture, Texture, TextureLevels};

/// The DXGI format of a storage format's four-channel texel type.
pub fn dxgi_format(format: StorageFormat) -> DxgiFormat {
    dxgi_format_of(format, 4)
}

/// The DXGI format of a storage format's texel type with `channels` (1 or 4) a texel.
pub fn dxgi_format_of(format: StorageFormat, channels: u8) -> DxgiFormat {
    match (channels, format) {
        (1, StorageFormat::Rgba16F) => DxgiFormat::R16_Float,
        (1, StorageFormat::Rgba32F) => DxgiFormat::R32_Float,
        (1, StorageFormat::Rgba16Unorm) => DxgiFormat::R16_UNorm,
        (1, StorageFormat::Rgba8Unorm) => DxgiFormat::R8_UNorm,
        (_, StorageFormat::Rgba16F) => DxgiFormat::R16G16B16A16_Float,
        (_, StorageFormat::Rgba32F) => DxgiFormat::R32G32B32A32_Float,
        (_, StorageFormat::Rgba16Unorm) => DxgiFormat::R16G16B16A16_UNorm,
        (_, StorageFormat::Rgba8Unorm) => DxgiFormat::R8G8B8A8_UNorm,
    }
}

/// The DXGI format of a block format.
pub fn dxgi_block_format(block: BlockFormat) -> DxgiFormat {
    match block {
        BlockFormat::Bc4 => DxgiFormat::BC4_UNorm,
        BlockFormat::Bc5 => DxgiFormat::BC5_UNorm,
        BlockFormat::Bc7 => DxgiFormat::BC7_UNorm,
        BlockFormat::Bc6h => DxgiFormat::BC6H_UF16,
    }
}

/// The DXGI format of a texel type `(format, channels, block)`.
fn dxgi_of((format, channels, block): (StorageFormat, u8, Option<BlockFormat>)) -> DxgiFormat {
    match block {
        Some(b) => dxgi_block_format(b),
        None => dxgi_format_of(format, channels),
    }
}

/// The texel type of a DXGI format this crate writes: `(format, channels, block)`.
fn texel_type(dxgi: DxgiFormat) -> Option<(StorageFormat, u8, Option<BlockFormat>)> {
    lean_core::storage::texel_types().find(|&t| dxgi_of(t) == dxgi)
}

/// Where the bake id lives: `DDS_HEADER.dwReserved1[0..6]` (after the 4-byte magic and the
/// header's first seven words), which no reader interprets and tools use for a signature
/// (NVTT writes `NVTT` in word 9). Word 0 holds `LEAN`, word 1 the record's version (1),
/// words 2-5 the 16 bytes of the id.
const ID_AT: usize = 4 + 7 * 4;
const ID_MAGIC: &[u8; 4] = b"LEAN";
const ID_VERSION: u32 = 1;

/// Write the bake id into a header's reserved words.
fn stamp(header: &mut [u8], id: &BakeId) {
    header[ID_AT..ID_AT + 4].copy_from_slice(ID_MAGIC);
    header[ID_AT + 4..ID_AT + 8].copy_from_slice(&ID_VERSION.to_le_bytes());
    header[ID_AT + 8..ID_AT + 24].copy_from_slice(&id.0);
}

/// The bake id in a DDS file's first bytes, if it carries one.
pub fn bake_id(head: &[u8]) -> Option<BakeId> {
    let rec = head.get(ID_AT..ID_AT + 24)?;
    if !head.starts_with(b"DDS ") || &rec[..4] != ID_MAGIC || rec[4..8] != ID_VERSION.to_le_bytes()
    {
        return None;
    }
    Some(BakeId(rec[8..24].try_into().expect("16 bytes")))
}

/// `DDS_PIXELFORMAT.dwFlags` (file offset 80) and the bit count and masks after the FourCC.
const PIXEL_FORMAT_FLAGS_AT: usize = 4 + 72 + 4;
const DDPF_FOURCC: u32 = 0x4;

/// With a DX10 header the pixel format says FourCC and nothing else: `ddsfile` also sets
/// DDPF_RGB with zero masks, which Pillow and ImageMagick then follow and read as zeros.
fn fourcc_only(header: &mut [u8]) {
    let at = PIXEL_FORMAT_FLAGS_AT;
    header[at..at + 4].copy_from_slice(&DDPF_FOURCC.to_le_bytes());
    // dwRGBBitCount and the four masks follow the FourCC (at 84).
    header[at + 8..at + 28].fill(0);
}

/// The DX10 header of a `width` x `height` texture with `levels` MIP levels, via `ddsfile`,
/// stamped with the bake id, and the byte count of the data that must follow it.
fn header(
    width: u32,
    height: u32,
    levels: usize,
    format: DxgiFormat,
    id: &BakeId,
) -> Result<(Vec<u8>, usize)> {
    let mut dds = Dds::new_dxgi(NewDxgiParams {
        height,
        width,
        depth: None,
        format,
        mipmap_levels: Some(levels as u32),
        array_layers: None,
        caps2: None,
        is_cubemap: false,
        resource_dimension: D3D10ResourceDimension::Texture2D,
        alpha_mode: AlphaMode::Straight,
    })
    .map_err(|e| Error::Unsupported(format!("DDS header: {e}")))?;
    let expected = dds.data.len();
    dds.data = Vec::new();
    let mut header = Vec::with_capacity(148);
    dds.write(&mut header)
        .map_err(|e| Error::Unsupported(format!("DDS header: {e}")))?;
    fourcc_only(&mut header);
    stamp(&mut header, id);
    Ok((header, expected))
}

/// The header of any texture of `shape`, stamped with the bake id: what precedes its levels
/// when they are written as they are made ([`crate::stream`]).
pub(crate) fn shape_header(shape: &TextureShape, id: &BakeId) -> Result<Vec<u8>> {
    let (width, height) = shape.sizes[0];
    let texel = (shape.format, shape.channels, shape.block);
    Ok(header(width, height, shape.sizes.len(), dxgi_of(texel), id)?.0)
}

/// Write the header with `ddsfile`, then stream the levels (no second copy of the data).
pub fn write(chain: &PackedChain, texture: Texture, id: &BakeId, w: &mut impl Write) -> Result<()> {
    write_levels(&TextureLevels::of_chain(chain, texture), id, w)
}

/// Write any texture: the header for its texel type, then its levels in order.
pub fn write_levels(data: &TextureLevels<'_>, id: &BakeId, w: &mut impl Write) -> Result<()> {
    let (width, height, _) = data.levels[0];
    let texel = (data.format, data.channels, data.block);
    let (header, expected) = header(width, height, data.levels.len(), dxgi_of(texel), id)?;
    w.write_all(&header)?;
    let mut written = 0;
    for &(_, _, bytes) in &data.levels {
        w.write_all(bytes)?;
        written += bytes.len();
    }
    debug_assert_eq!(
        written, expected,
        "level sizes follow the same rule as ddsfile"
    );
    Ok(())
}

/// Bytes of one texture's rows packed per band by [`write_pair_streamed`] in a bake: small
/// enough for the four band buffers to stay cheap, large enough that the per-band
/// hand-over between packing and writing costs nothing.
pub const BAND_BYTES: usize = 2 << 20;

/// Pack and write both textures of a chain as two DDS files at once. Each band of rows is
/// quantised into a reused buffer and written while the next band is quantised, so the packed
/// chain never sits in memory (at 4096^2 that is 358 MiB of fresh pages never touched) and
/// the copy into the page cache overlaps the packing. The bytes equal [`write()`]'s of
/// `pack_chain`'s result for any `band_bytes` (at least one row per band). Write errors name
/// the file they happened in.
pub fn write_pair_streamed<W: Sink>(
    packer: &Packer<'_>,
    id: &BakeId,
    lean1: (&Path, &mut W),
    lean2: (&Path, &mut W),
    band_bytes: usize,
) -> Result<PackStats> {
    let head = chain_header(packer, id)?;
    put(lean1.0, &mut *lean1.1, &head)?;
    put(lean2.0, &mut *lean2.1, &head)?;
    stream_levels(packer, 0, lean1, lean2, band_bytes)
}

/// Write `bytes` to `w`; an error names `path`, the file `w` writes.
fn put(path: &Path, w: &mut impl Write, bytes: &[u8]) -> Result<()> {
    w.write_all(bytes).map_err(|e| Error::Io(e).with_path(path))
}

/// The DDS header of a packer's chain.
pub(crate) fn chain_header(packer: &Packer<'_>, id: &BakeId) -> Result<Vec<u8>> {
    let chain = packer.chain();
    let (w, h) = chain.level_dims(0);
    let (head, _) = header(w, h, chain.level_count(), dxgi_format(packer.format()), id)?;
    debug_assert_eq!(head.len() as u64, HEADER_LEN);
    Ok(head)
}

/// Bytes of the header before the first level: magic, `DDS_HEADER` and `DDS_HEADER_DXT10`.
pub const HEADER_LEN: u64 = 4 + 124 + 20;

/// Levels `first..` of [`write_pair_streamed`], appended to both writers.
pub fn stream_levels<W: Sink>(
    packer: &Packer<'_>,
    first: usize,
    lean1: (&Path, &mut W),
    lean2: (&Path, &mut W),
    band_bytes: usize,
) -> Result<PackStats> {
    let chain = packer.chain();
    let ((p1, w1), (p2, w2)) = (lean1, lean2);
    // Every (level, rows) band in file order.
    let bands: Vec<(usize, std::ops::Range<u32>)> = (first..chain.level_count())
        .flat_map(|k| {
            let rows = (band_bytes / packer.row_bytes(k)).max(1) as u32;
            let h = chain.level_dims(k).1;
            (0..h.div_ceil(rows)).map(move |b| (k, b * rows..((b + 1) * rows).min(h)))
        })
        .collect();
    let pack = |(k, rows): &(usize, std::ops::Range<u32>), buf: &mut (Vec<u8>, Vec<u8>)| {
        let n = packer.row_bytes(*k) * rows.len();
        buf.0.resize(n, 0);
        buf.1.resize(n, 0);
        packer.pack_rows(*k, rows.clone(), &mut buf.0, &mut buf.1)
    };
    let Some(band0) = bands.first() else {
        return Ok(PackStats::default());
    };
    let (mut cur, mut next) = Default::default();
    let mut stats = pack(band0, &mut cur);
    for i in 0..bands.len() {
        let (written, packed) = rayon::join(
            || {
                put(p1, w1, &cur.0)?;
                put(p2, w2, &cur.1)?;
                let back = |p: &Path, w: &mut W| {
                    w.start_writeback().map_err(|e| Error::Io(e).with_path(p))
                };
                back(p1, w1)?;
                back(p2, w2)
            },
            || bands.get(i + 1).map(|b| pack(b, &mut next)),
        );
        written?;
        if let Some(st) = packed {
            stats = stats.merge(st);
        }
        std::mem::swap(&mut cur, &mut next);
    }
    Ok(stats)
}

/// The exact length of a DDS file of a texel type leanbake writes, from its first 148 bytes
/// ([`crate::Container::length_bound`]).
pub fn length_bound(head: &[u8]) -> Result<u64> {
    let h = parse_head(head)?;
    let data: u64 = (0..h.levels)
        .map(|k| {
            let dims = (
                lean_core::mip::level_size(h.width, k),
                lean_core::mip::level_size(h.height, k),
            );
            lean_core::storage::level_bytes(h.texel.0, h.texel.1, h.texel.2, dims) as u64
        })
        .sum();
    Ok(HEADER_LEN + data)
}

/// What a DDS header says, for [`crate::describe`].
pub(crate) fn describe(head: &[u8]) -> Result<crate::describe::Facts> {
    let h = parse_head(head)?;
    Ok(crate::describe::Facts {
        texel: h.texel,
        width: h.width,
        height: h.height,
        levels: h.levels,
        compression: None,
        bake_id: bake_id(head),
        role: None,
        length: length_bound(head)?,
    })
}

/// What a DDS header says: size, level count and texel type.
pub(crate) struct Head {
    pub width: u32,
    pub height: u32,
    pub levels: u32,
    pub texel: (StorageFormat, u8, Option<BlockFormat>),
}

/// The header of a DDS file of a texel type leanbake writes, checked: a DX10 header for one
/// 2D texture, a size and level count a texture can have.
pub(crate) fn parse_head(head: &[u8]) -> Result<Head> {
    let word = |at: usize| {
        head.get(at..at + 4)
            .map(|b| u32::from_le_bytes(b.try_into().expect("4 bytes")))
    };
    if !head.starts_with(b"DDS ") {
        return Err(Error::input("corrupt", "not a DDS file (no DDS magic)"));
    }
    if word(84) != Some(u32::from_le_bytes(*b"DX10")) {
        return Err(Error::input("unsupported-format", "DDS has no DX10 header"));
    }
    let (Some(h), Some(w), Some(mips), Some(raw)) = (word(12), word(16), word(28), word(128))
    else {
        return Err(Error::input("corrupt", "DDS is truncated in its header"));
    };
    let (dimension, array) = (word(132).unwrap_or(0), word(140).unwrap_or(0));
    if dimension != D3D10ResourceDimension::Texture2D as u32 || array > 1 {
        return Err(Error::input(
            "unsupported-format",
            format!("DDS is not one 2D texture (dimension {dimension}, array size {array})"),
        ));
    }
    let texel = lean_core::storage::texel_types()
        .find(|&t| dxgi_of(t) as u32 == raw)
        .ok_or_else(|| {
            Error::input(
                "unsupported-format",
                format!("DDS format {raw} is not a texel type leanbake writes"),
            )
        })?;
    let side = 1..=lean_core::storage::MAX_TEXTURE_SIDE;
    let full = lean_core::mip::level_count(w.max(1), h.max(1));
    if !side.contains(&w) || !side.contains(&h) || mips > full {
        return Err(Error::input(
            "corrupt",
            format!("DDS header says {w}x{h} with {mips} levels, not a texture"),
        ));
    }
    Ok(Head {
        width: w,
        height: h,
        levels: mips.max(1),
        texel,
    })
}

/// Read a DDS written by [`write()`].
pub fn read(bytes: &[u8]) -> Result<LoadedTexture> {
    let dds = Dds::read(bytes)
        .map_err(|e| Error::input("corrupt", format!("not a readable DDS: {e}")))?;
    let dxgi = dds
        .get_dxgi_format()
        .ok_or_else(|| Error::input("unsupported-format", "DDS has no DX10 header"))?;
    let (format, channels, block) = texel_type(dxgi).ok_or_else(|| {
        Error::input(
            "unsupported-format",
            format!("DDS format {dxgi:?} is not a texel type leanbake writes"),
        )
    })?;
    let (w, h) = (dds.get_width(), dds.get_height());
    let side = 1..=lean_core::storage::MAX_TEXTURE_SIDE;
    if !side.contains(&w) || !side.contains(&h) {
        return Err(Error::input(
            "corrupt",
            format!("DDS header says {w}x{h}, not a texture size"),
        ));
    }
    let count = dds.get_num_mipmap_levels().max(1) as usize;
    let mut levels = Vec::with_capacity(count);
    let mut off = 0usize;
    for k in 0..count as u32 {
        let (lw, lh) = (
            lean_core::mip::level_size(w, k),
            lean_core::mip::level_size(h, k),
        );
        let len = lean_core::storage::level_bytes(format, channels, block, (lw, lh));
        let data = dds
            .data
            .get(off..off + len)
            .ok_or_else(|| Error::input("corrupt", format!("DDS is truncated in MIP level {k}")))?;
        levels.push((lw, lh, data.to_vec()));
        off += len;
    }
    Ok(LoadedTexture {
        format,
        channels,
        block,
        levels,
        bake_id: bake_id(bytes),
    })
}
