//! Tiled, MIP-mapped OpenEXR (levels rounded down, as GPUs size them), channels R, G, B, A in
//! half (rgba16f) or float (rgba32f), ZIP compression (lossless). Scanline files cannot hold
//! MIP levels (the exr crate panics on them), hence tiles.

use lean_core::names::Named;
use std::io::{Cursor, Seek, Write};
use std::path::Path;

use exr::block::chunk::{Chunk, CompressedBlock, CompressedTileBlock, TileCoordinates};
use exr::block::writer::{
    ChunksWriter, ParallelBlocksCompressor, SequentialBlocksCompressor, write_chunks_with,
};
use exr::block::{BlockIndex, UncompressedBlock};
use exr::math::RoundingMode;
use exr::meta::attribute::{LevelMode, TileDescription};
use exr::meta::header::Header;
use exr::meta::{BlockDescription, TileIndices};
use exr::prelude::*;
use half::f16;
use lean_core::storage::{PackStats, PackedChain, Packer, StorageFormat, TextureShape};
use lean_core::{Error, Result};

use crate::bake_id::BakeId;
use crate::stream::{BandSink, Progress};
use crate::texture::{LoadedTexture, Texture, TextureLevels};

pub use crate::level_one::{LevelOneStore, PackedLevelOne};

mod literals;
mod zip;

const TILE: usize = 64;
const NAMES: [&str; 4] = ["R", "G", "B", "A"];

/// How an EXR file's tiles are compressed; every choice is lossless.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ExrCompression {
    /// Deflate over blocks of 16 lines (OpenEXR's ZIP).
    #[default]
    Zip,
    /// Wavelet transform and Huffman coding (OpenEXR's PIZ).
    Piz,
    /// Run-length encoding.
    Rle,
    /// Stored as they are.
    None,
}

lean_core::named!(ExrCompression, "EXR compression", [
    ExrCompression::Zip => "zip",
    ExrCompression::Piz => "piz",
    ExrCompression::Rle => "rle",
    ExrCompression::None => "none",
]);

impl ExrCompression {
    fn exr(self) -> Compression {
        match self {
            ExrCompression::Zip => Compression::ZIP16,
            ExrCompression::Piz => Compression::PIZ,
            ExrCompression::Rle => Compression::RLE,
            ExrCompression::None => Compression::Uncompressed,
        }
    }
}

/// The layer attribute that holds the bake id (32 hex digits, text).
pub const ID_ATTRIBUTE: &str = "leanbakeBakeId";

/// The layer's name (`lean1`, `lean2`, `normal`, `roughness`) and the bake id.
fn layer_attributes(name: &str, id: &BakeId) -> LayerAttributes {
    let mut attributes = LayerAttributes::named(name);
    attributes.other.insert(
        Text::new_or_panic(ID_ATTRIBUTE),
        AttributeValue::Text(Text::new_or_panic(id.to_hex())),
    );
    attributes
}

/// Write one texture of a float-format chain, its layer stamped with the bake id.
pub fn write(
    chain: &PackedChain,
    texture: Texture,
    id: &BakeId,
    compression: ExrCompression,
    w: &mut (impl Write + Seek),
) -> Result<()> {
    let name = match texture {
        Texture::Lean1 => "lean1",
        Texture::Lean2 => "lean2",
    };
    write_levels(
        &TextureLevels::of_chain(chain, texture),
        name,
        id,
        compression,
        w,
    )
}

/// Write any texture in a float format, one channel (`R`) or four (`R`, `G`, `B`, `A`), in a
/// layer named `name` stamped with the bake id.
pub fn write_levels(
    data: &TextureLevels<'_>,
    name: &str,
    id: &BakeId,
    compression: ExrCompression,
    w: &mut (impl Write + Seek),
) -> Result<()> {
    let half = match data.format {
        StorageFormat::Rgba16F => true,
        StorageFormat::Rgba32F => false,
        other => {
            return Err(Error::Parameter(format!(
                "EXR cannot hold {} data",
                other.name()
            )));
        }
    };
    let n = data.channels as usize;
    let cb = data.format.channel_bytes();
    let channels: SmallVec<[AnyChannel<Levels<FlatSamples>>; 4]> = (0..n)
        .map(|c| {
            let level_data = data
                .levels
                .iter()
                .map(|&(_, _, bytes)| {
                    let samples = bytes.chunks_exact(n * cb).map(|t| &t[c * cb..(c + 1) * cb]);
                    if half {
                        FlatSamples::F16(
                            samples.map(|s| f16::from_le_bytes([s[0], s[1]])).collect(),
                        )
                    } else {
                        FlatSamples::F32(
                            samples
                                .map(|s| f32::from_le_bytes(s.try_into().expect("4 bytes")))
                                .collect(),
                        )
                    }
                })
                .collect();
            AnyChannel::new(
                NAMES[c],
                Levels::Mip {
                    rounding_mode: RoundingMode::Down,
                    level_data,
                },
            )
        })
        .collect();
    let (width, height, _) = data.levels[0];
    let attributes = layer_attributes(name, id);
    let layer = Layer::new(
        (width as usize, height as usize),
        attributes,
        Encoding {
            compression: compression.exr(),
            blocks: Blocks::Tiles(Vec2(TILE, TILE)),
            line_order: LineOrder::Increasing,
        },
        AnyChannels::sort(channels),
    );
    Image::from_layer(layer)
        .write()
        .to_buffered(w)
        .map_err(|e| match e {
            exr::error::Error::Io(io) => Error::Io(io),
            other => Error::Unsupported(format!("EXR write: {other}")),
        })
}

/// Read an EXR written by [`write()`] (all levels, channels R, G, B, A).
pub fn read(bytes: &[u8]) -> Result<LoadedTexture> {
    let guarded = std::panic::catch_unwind(|| read_all_flat_layers_levels(bytes));
    let image = guarded
        .map_err(|_| Error::input("corrupt", "the EXR decoder failed on this file"))?
        .map_err(|e| Error::input("corrupt", format!("cannot decode EXR: {e}")))?;
    let list = &image.layer_data.channel_data.list;
    let find = |n: &str| list.iter().find(|c| c.name.to_string() == n);
    // One channel (R) for the roughness texture, four for the others.
    let names = if list.len() == 1 {
        &NAMES[..1]
    } else {
        &NAMES[..]
    };
    let chans: Vec<&AnyChannel<Levels<FlatSamples>>> = names
        .iter()
        .map(|n| find(n).ok_or_else(|| Error::input("corrupt", format!("EXR lacks channel {n}"))))
        .collect::<Result<_>>()?;
    let format = match chans[0].sample_data.levels_as_slice()[0] {
        FlatSamples::F16(_) => StorageFormat::Rgba16F,
        _ => StorageFormat::Rgba32F,
    };
    let level_maps: Vec<&[FlatSamples]> = chans
        .iter()
        .map(|c| c.sample_data.levels_as_slice())
        .collect();
    let size = image.layer_data.size;
    let mut levels = Vec::new();
    for k in 0..level_maps[0].len() {
        let (lw, lh) = (
            lean_core::mip::level_size(size.x() as u32, k as u32),
            lean_core::mip::level_size(size.y() as u32, k as u32),
        );
        let n = lw as usize * lh as usize;
        let mut out = Vec::with_capacity(n * format.channel_bytes() * names.len());
        let per: Vec<Vec<f32>> = level_maps
            .iter()
            .map(|l| l[k].values_as_f32().collect())
            .collect();
        if per.iter().any(|p| p.len() != n) {
            return Err(Error::input(
                "corrupt",
                format!("EXR level {k} has the wrong size"),
            ));
        }
        for i in 0..n {
            for p in &per {
                match format {
                    StorageFormat::Rgba16F => {
                        out.extend_from_slice(&f16::from_f32(p[i]).to_le_bytes())
                    }
                    _ => out.extend_from_slice(&p[i].to_le_bytes()),
                }
            }
        }
        levels.push((lw, lh, out));
    }
    Ok(LoadedTexture {
        format,
        channels: names.len() as u8,
        block: None,
        levels,
        bake_id: id_of(&image.layer_data.attributes),
    })
}

fn id_of(attributes: &LayerAttributes) -> Option<BakeId> {
    match attributes.other.get(&Text::new_or_panic(ID_ATTRIBUTE))? {
        AttributeValue::Text(t) => BakeId::from_hex(&t.to_string()),
        _ => None,
    }
}

/// The bake id in an EXR file's header (only the header is read).
pub fn bake_id(file: impl std::io::Read) -> Result<Option<BakeId>> {
    let meta = exr::meta::MetaData::read_from_buffered(file, false)
        .map_err(|e| Error::input("corrupt", format!("cannot read the EXR header: {e}")))?;
    Ok(meta.headers.first().and_then(|h| id_of(&h.own_attributes)))
}

/// The longest an EXR file with this header can be: the header, each part's offset table,
/// and its chunks uncompressed with their headers (EXR stores a chunk raw where compression
/// would not shrink it, so no chunk is longer). Deep and subsampled images are refused here
/// as `unsupported-format`: no texture this crate writes is either.
pub fn length_bound(head: &[u8]) -> Result<u64> {
    let guarded = std::panic::catch_unwind(|| {
        exr::meta::MetaData::read_from_buffered(Cursor::new(head), false)
    });
    let meta = guarded
        .map_err(|_| Error::input("corrupt", "the EXR decoder failed on this header"))?
        .map_err(|e| Error::input("corrupt", format!("cannot read the EXR header: {e}")))?;
    let mut bound = head.len() as u64;
    for h in &meta.headers {
        if h.deep {
            return Err(Error::input(
                "unsupported-format",
                "a deep EXR image (samples per pixel vary): leanbake reads flat images",
            ));
        }
        if let Some(c) = h.channels.list.iter().find(|c| c.sampling != Vec2(1, 1)) {
            return Err(Error::input(
                "unsupported-format",
                format!(
                    "EXR channel {} is subsampled ({}x{}): leanbake reads full-resolution channels",
                    c.name, c.sampling.0, c.sampling.1
                ),
            ));
        }
        bound += h.chunk_count as u64 * 8 + h.max_pixel_file_bytes() as u64;
    }
    Ok(bound)
}

/// What an EXR header says, for [`crate::describe`]: the texel type its R (G, B, A)
/// channels make, size, levels, compression and bake id. `length` is the upper bound of
/// [`length_bound`].
pub(crate) fn describe(head: &[u8]) -> Result<crate::describe::Facts> {
    let length = length_bound(head)?;
    let meta = exr::meta::MetaData::read_from_buffered(Cursor::new(head), false)
        .map_err(|e| Error::input("corrupt", format!("cannot read the EXR header: {e}")))?;
    let h = meta
        .headers
        .first()
        .ok_or_else(|| Error::input("corrupt", "the EXR has no layer"))?;
    let list = &h.channels.list;
    let names: Vec<String> = list.iter().map(|c| c.name.to_string()).collect();
    let channels = match names.len() {
        1 if names[0] == "R" => 1,
        4 if NAMES.iter().all(|n| names.iter().any(|m| m == n)) => 4,
        _ => {
            return Err(Error::input(
                "unsupported-format",
                format!("EXR channels {names:?}: leanbake writes R, or R, G, B and A"),
            ));
        }
    };
    let format = match list[0].sample_type {
        SampleType::F16 => StorageFormat::Rgba16F,
        SampleType::F32 => StorageFormat::Rgba32F,
        SampleType::U32 => {
            return Err(Error::input(
                "unsupported-format",
                "EXR samples of type u32: leanbake writes half or float",
            ));
        }
    };
    let (width, height) = (h.layer_size.x() as u32, h.layer_size.y() as u32);
    let levels = match h.blocks {
        BlockDescription::Tiles(t) if t.level_mode == LevelMode::MipMap => {
            lean_core::mip::level_count(width.max(1), height.max(1))
        }
        _ => 1,
    };
    Ok(crate::describe::Facts {
        texel: (format, channels, None),
        width,
        height,
        levels,
        compression: Some(format!("{:?}", h.compression).to_lowercase()),
        bake_id: id_of(&h.own_attributes),
        role: None,
        length,
    })
}

type MipImage = Image<Layer<AnyChannels<Levels<FlatSamples>>>>;

fn read_all_flat_layers_levels(bytes: &[u8]) -> exr::error::Result<MipImage> {
    exr::prelude::read()
        .no_deep_data()
        .all_resolution_levels()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_buffered(Cursor::new(bytes))
}

/// The header of one texture of a packer's chain, as [`write()`] makes it: tiled 64x64,
/// MIP levels rounded down, channels A, B, G, R (sorted, as EXR stores them).
fn chain_header(
    packer: &Packer<'_>,
    texture: Texture,
    id: &BakeId,
    compression: ExrCompression,
) -> Result<Header> {
    let name = match texture {
        Texture::Lean1 => "lean1",
        Texture::Lean2 => "lean2",
    };
    header(
        packer.format(),
        4,
        packer.chain().level_dims(0),
        name,
        (id, compression),
    )
}

/// The header of a texture of `channels` (1 or 4) in `format` with level 0 `size`, in a layer
/// named `name`, as [`write_levels`] makes it: tiled 64x64, MIP levels rounded down, the
/// channels sorted by name as EXR stores them (A, B, G, R; or R).
fn header(
    format: StorageFormat,
    channels: u8,
    (w, h): (u32, u32),
    name: &str,
    (id, compression): (&BakeId, ExrCompression),
) -> Result<Header> {
    let sample = match format {
        StorageFormat::Rgba16F => SampleType::F16,
        StorageFormat::Rgba32F => SampleType::F32,
        other => {
            return Err(Error::Parameter(format!(
                "EXR cannot hold {} data",
                other.name()
            )));
        }
    };
    let channels = sorted_channels(channels)
        .map(|c| ChannelDescription::named(NAMES[c], sample))
        .collect();
    Ok(Header::new(
        Text::new_or_panic("lean"),
        (w as usize, h as usize),
        channels,
    )
    .with_encoding(
        compression.exr(),
        BlockDescription::Tiles(TileDescription {
            tile_size: Vec2(TILE, TILE),
            level_mode: LevelMode::MipMap,
            rounding_mode: RoundingMode::Down,
        }),
        LineOrder::Increasing,
    )
    .with_attributes(layer_attributes(name, id)))
}

/// The texel's channel indices of a texture of `n` channels in the order EXR stores them,
/// sorted by name: A, B, G, R (3, 2, 1, 0), or R.
fn sorted_channels(n: u8) -> impl Iterator<Item = usize> {
    (0..n as usize).rev()
}

/// Pack and write both textures of a chain as two EXR files at once, one band of 64 rows
/// (a row of tiles) of one level at a time, so neither the packed chain nor a second copy of
/// it per channel is ever in memory (a 4096^2 pair held both: 912 MiB). Tiles are compressed
/// on the exr crate's threads. Level 1 comes from `level_one` where the pass packed it (the
/// chain then does not keep it). The levels read back equal [`write()`]'s of `pack_chain`'s
/// result.
pub fn write_pair_streamed<W: Write + Seek + Send>(
    packer: &Packer<'_>,
    level_one: Option<&PackedLevelOne>,
    id: &BakeId,
    compression: ExrCompression,
    lean1: (&Path, &mut W),
    lean2: (&Path, &mut W),
) -> Result<PackStats> {
    let h1 = chain_header(packer, Texture::Lean1, id, compression)?;
    let h2 = chain_header(packer, Texture::Lean2, id, compression)?;
    let bytes_per_sample = packer.format().bytes_per_texel() / 4;
    let tiles: Vec<TileIndices> = h1.blocks_increasing_y_order().collect();
    let mut stats = PackStats::default();
    let ((p1, w1), (p2, w2)) = (lean1, lean2);
    let mut failure: Option<Error> = None;
    let mut read_failure: Option<Error> = None;
    let outer = write_chunks_with(w1, SmallVec::from_elem(h1, 1), true, |meta1, writer1| {
        let inner = write_chunks_with(
            &mut *w2,
            SmallVec::from_elem(h2, 1),
            true,
            |meta2, writer2| {
                let mut c1 = Compressor::new(&meta1, writer1, compression)?;
                let mut c2 = Compressor::new(&meta2, writer2, compression)?;
                // The bands of packed rows, in file order: (first tile, end, level, first row).
                let band_of = |t: &TileIndices| {
                    (t.location.level_index.x(), t.location.tile_index.y() * TILE)
                };
                let mut bands = Vec::new();
                let mut start = 0;
                while start < tiles.len() {
                    let (k, y0) = band_of(&tiles[start]);
                    let n = tiles[start..]
                        .iter()
                        .take_while(|t| band_of(t) == (k, y0))
                        .count();
                    bands.push((start, start + n, k, y0));
                    start += n;
                }
                // The crate's tile list sizes edge tiles by their index, not their position:
                // the sizes are computed here.
                let height =
                    |k: usize, y0: usize| TILE.min(packer.chain().level_dims(k).1 as usize - y0);
                // Level 1 packed during the pass is read back from its scratch file.
                let pack = |&(_, _, k, y0): &(usize, usize, usize, usize),
                            buf: &mut (Vec<u8>, Vec<u8>)|
                 -> Result<PackStats> {
                    if let (1, Some(p)) = (k, level_one) {
                        p.read_rows(y0, height(k, y0), (&mut buf.0, &mut buf.1))?;
                        return Ok(PackStats::default());
                    }
                    let rows = y0 as u32..(y0 + height(k, y0)) as u32;
                    let n = packer.row_bytes(k) * rows.len();
                    buf.0.resize(n, 0);
                    buf.1.resize(n, 0);
                    Ok(packer.pack_rows(k, rows, &mut buf.0, &mut buf.1))
                };
                // A read error stops the writer; it is reported as it is.
                let mut checked = |packed: Result<PackStats>| match packed {
                    Ok(st) => {
                        stats = stats.merge(st);
                        Ok(())
                    }
                    Err(e) => {
                        read_failure = Some(e);
                        Err(exr::error::Error::Aborted)
                    }
                };
                let Some(first) = bands.first() else {
                    return Ok(());
                };
                let (mut cur, mut next) = <((Vec<u8>, Vec<u8>), (Vec<u8>, Vec<u8>))>::default();
                checked(pack(first, &mut cur))?;
                for (i, &(start, end, k, y0)) in bands.iter().enumerate() {
                    let h = height(k, y0);
                    let (s1, s2) = (&cur.0[..], &cur.1[..]);
                    let lw = packer.chain().level_dims(k).0 as usize;
                    let row_bytes = packer.row_bytes(k);
                    let blocks = |packed: &[u8]| -> Vec<Tile> {
                        let band = Rows {
                            bytes: packed,
                            row_bytes,
                            width: lw,
                            y0,
                            height: h,
                        };
                        band_tiles(&tiles, start..end, &band, (4, bytes_per_sample))
                    };
                    // The next band is packed on the pool while this one is compressed and
                    // written (the compressors stay on this thread: in_place_scope).
                    let mut packed = None;
                    rayon::in_place_scope(|scope| {
                        if let Some(b) = bands.get(i + 1) {
                            let (packed, next) = (&mut packed, &mut next);
                            scope.spawn(move |_| *packed = Some(pack(b, next)));
                        }
                        // Both files' tiles at once: the pool balances them.
                        let (a, b) =
                            rayon::join(|| c1.add_band(blocks(s1)), || c2.add_band(blocks(s2)));
                        a.and(b)
                    })?;
                    if let Some(packed) = packed {
                        checked(packed)?;
                    }
                    std::mem::swap(&mut cur, &mut next);
                }
                Ok(())
            },
        );
        if let Err(e) = inner {
            failure = Some(exr_error(p2, e));
            return Err(exr::error::Error::Aborted);
        }
        Ok(())
    });
    if let Some(p) = level_one {
        stats = stats.merge(p.stats);
    }
    match (read_failure.or(failure), outer) {
        (Some(e), _) => Err(e),
        (None, Err(e)) => Err(exr_error(p1, e)),
        (None, Ok(())) => Ok(stats),
    }
}

/// One texture of `shape` (half or float, 1 or 4 channels) as an EXR file written as
/// `produce` makes it ([`crate::stream::write_one`]): each row of tiles is cut, compressed
/// and written as soon as its rows have come, so at most one row of tiles is held.
pub(crate) fn write_streamed<W: Write + Seek + Send, T>(
    shape: &TextureShape,
    name: &str,
    (id, compression): (&BakeId, ExrCompression),
    (path, w): (&Path, &mut W),
    progress: Progress,
    produce: impl FnOnce(&mut dyn BandSink) -> Result<T>,
) -> Result<T> {
    if shape.block.is_some() {
        return Err(Error::Parameter(
            "EXR cannot hold block-compressed data".into(),
        ));
    }
    let header = header(
        shape.format,
        shape.channels,
        shape.sizes[0],
        name,
        (id, compression),
    )?;
    let tiles: Vec<TileIndices> = header.blocks_increasing_y_order().collect();
    let mut outcome: Option<Result<T>> = None;
    let written = write_chunks_with(w, SmallVec::from_elem(header, 1), true, |meta, writer| {
        let compressor = Compressor::new(&meta, writer, compression)?;
        let mut sink = TileSink {
            path,
            shape,
            tiles: &tiles,
            next_tile: 0,
            compressor,
            progress,
            rows: Vec::new(),
            y0: 0,
        };
        let made = produce(&mut sink).and_then(|t| sink.progress.complete(path).map(|()| t));
        let failed = made.is_err();
        outcome = Some(made);
        if failed {
            Err(exr::error::Error::Aborted)
        } else {
            Ok(())
        }
    });
    match (outcome, written) {
        (Some(Err(e)), _) => Err(e),
        (_, Err(e)) => Err(exr_error(path, e)),
        (Some(Ok(t)), Ok(())) => Ok(t),
        (None, Ok(())) => unreachable!("the writer calls back once"),
    }
}

fn exr_error(path: &Path, e: exr::error::Error) -> Error {
    match e {
        exr::error::Error::Io(io) => Error::Io(io).with_path(path),
        other => Error::Unsupported(format!("EXR write: {other}")).with_path(path),
    }
}

/// The sink of [`write_streamed`]: the rows of the row of tiles under way.
struct TileSink<'a, 'w, W: ChunksWriter> {
    path: &'a Path,
    shape: &'a TextureShape,
    /// Every tile in file order, and the index of the next to write.
    tiles: &'a [TileIndices],
    next_tile: usize,
    compressor: Compressor<'w, W>,
    progress: Progress,
    /// Rows of the level under way not yet written, from its row `y0`.
    rows: Vec<u8>,
    y0: usize,
}

impl<W: ChunksWriter + Send> BandSink for TileSink<'_, '_, W> {
    fn put(&mut self, k: usize, bytes: &[u8]) -> Result<()> {
        let step = self.progress.take(k, bytes.len(), self.path)?;
        if step.begins {
            self.y0 = 0;
        }
        self.rows.extend_from_slice(bytes);
        let (lw, lh) = self.shape.sizes[k];
        let (lw, lh) = (lw as usize, lh as usize);
        let cb = self.shape.format.channel_bytes();
        let row_bytes = lw * self.shape.channels as usize * cb;
        loop {
            let h = TILE.min(lh - self.y0);
            if h == 0 || self.rows.len() < h * row_bytes {
                break;
            }
            let across = lw.div_ceil(TILE);
            let band = self.next_tile..self.next_tile + across;
            debug_assert!(self.tiles[band.clone()].iter().all(|t| {
                let at = (t.location.level_index.x(), t.location.tile_index.y() * TILE);
                at == (k, self.y0)
            }));
            let rows = Rows {
                bytes: &self.rows,
                row_bytes,
                width: lw,
                y0: self.y0,
                height: h,
            };
            let tiles = band_tiles(self.tiles, band.clone(), &rows, (self.shape.channels, cb));
            self.compressor
                .add_band(tiles)
                .map_err(|e| exr_error(self.path, e))?;
            self.next_tile = band.end;
            self.rows.drain(..h * row_bytes);
            self.y0 += h;
        }
        Ok(())
    }

    fn skip(&mut self, k: usize) -> Result<()> {
        Err(crate::stream::placed_elsewhere(k, self.path))
    }
}

/// One tile of a band: its index in the file's chunk order, its coordinates and its data.
type Tile = (usize, TileCoordinates, UncompressedBlock);

/// The tile compressor of one file: ZIP done here on rayon's pool ([`zip`], a faster deflate
/// than the crate's), or the exr crate's for the other compressions, on a pool of its own
/// (as many threads as the bake's pool) or on this thread where it declines one.
enum Compressor<'w, W: ChunksWriter> {
    Zip(&'w mut W),
    Parallel(ParallelBlocksCompressor<'w, W>),
    Sequential(SequentialBlocksCompressor<'w, W>),
}

impl<'w, W: ChunksWriter> Compressor<'w, W> {
    fn new(
        meta: &'w exr::meta::MetaData,
        writer: &'w mut W,
        compression: ExrCompression,
    ) -> exr::error::Result<Self> {
        match compression {
            ExrCompression::Zip => return Ok(Compressor::Zip(writer)),
            // The crate declines a pool for uncompressed files only; ask first, since a
            // declined request keeps the writer borrowed.
            ExrCompression::None => {
                return Ok(Compressor::Sequential(
                    writer.sequential_blocks_compressor(meta),
                ));
            }
            ExrCompression::Piz | ExrCompression::Rle => {}
        }
        let threads = rayon::current_num_threads();
        ParallelBlocksCompressor::new_with_thread_pool(meta, writer, || {
            rayon::ThreadPoolBuilder::new().num_threads(threads).build()
        })
        .map(Compressor::Parallel)
        .ok_or_else(|| {
            exr::error::Error::NotSupported("cannot start the EXR compression threads".into())
        })
    }

    /// A band's tiles, compressed and written in file order.
    fn add_band(&mut self, tiles: Vec<Tile>) -> exr::error::UnitResult {
        match self {
            Compressor::Zip(writer) => {
                use rayon::prelude::*;
                let chunks: Vec<(usize, Chunk)> = tiles
                    .into_par_iter()
                    .map(|(index, coordinates, block)| {
                        let compressed_block = CompressedBlock::Tile(CompressedTileBlock {
                            coordinates,
                            compressed_pixels_le: zip::compress(&block.data),
                        });
                        let chunk = Chunk {
                            layer_index: 0,
                            compressed_block,
                        };
                        (index, chunk)
                    })
                    .collect();
                for (index, chunk) in chunks {
                    writer.write_chunk(index, chunk)?;
                }
                Ok(())
            }
            Compressor::Parallel(p) => tiles
                .into_iter()
                .try_for_each(|(index, _, block)| p.add_block_to_compression_queue(index, block)),
            Compressor::Sequential(s) => tiles
                .into_iter()
                .try_for_each(|(index, _, block)| s.compress_block(index, block)),
        }
    }
}

/// Rows of one level that make a row of tiles: `height` rows of `width` texels from row
/// `y0`, `row_bytes` each.
struct Rows<'a> {
    bytes: &'a [u8],
    row_bytes: usize,
    width: usize,
    y0: usize,
    height: usize,
}

/// The tiles `range` of `tiles` (one row of tiles) cut from `rows` of texels of `channels`
/// samples, `bytes_per_sample` each. The crate's tile list sizes edge tiles by their index,
/// not their position: the sizes are computed here.
fn band_tiles(
    tiles: &[TileIndices],
    range: std::ops::Range<usize>,
    rows: &Rows<'_>,
    texel: (u8, usize),
) -> Vec<Tile> {
    range
        .map(|index| {
            let location = tiles[index].location;
            let x0 = location.tile_index.x() * TILE;
            let size = Vec2(TILE.min(rows.width - x0), rows.height);
            let block = UncompressedBlock {
                index: BlockIndex {
                    layer: 0,
                    pixel_position: Vec2(x0, rows.y0),
                    pixel_size: size,
                    level: location.level_index,
                },
                data: tile_data(rows.bytes, rows.row_bytes, x0, size, texel),
            };
            (index, location, block)
        })
        .collect()
}

/// A tile's samples as EXR lays out an uncompressed block: line by line, each line the
/// tile's samples of each channel in turn, in [`sorted_channels`] order (native endian), from
/// rows of interleaved texels of `channels` channels.
fn tile_data(
    rows: &[u8],
    row_bytes: usize,
    x0: usize,
    size: Vec2<usize>,
    (channels, bytes_per_sample): (u8, usize),
) -> Vec<u8> {
    let texel = channels as usize * bytes_per_sample;
    let mut out = Vec::with_capacity(size.area() * texel);
    for line in rows.chunks_exact(row_bytes).take(size.height()) {
        let texels = &line[x0 * texel..(x0 + size.width()) * texel];
        for channel in sorted_channels(channels) {
            for t in texels.chunks_exact(texel) {
                let s = &t[channel * bytes_per_sample..(channel + 1) * bytes_per_sample];
                // Stored little-endian; EXR blocks take native-endian samples.
                match bytes_per_sample {
                    2 => out.extend_from_slice(&u16::from_le_bytes([s[0], s[1]]).to_ne_bytes()),
                    _ => out.extend_from_slice(
                        &u32::from_le_bytes(s.try_into().expect("4 bytes")).to_ne_bytes(),
                    ),
                }
            }
        }
    }
    out
}
