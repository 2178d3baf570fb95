//! Tiled, MIP-mapped OpenEXR (levels rounded down, as GPUs size them), channels R, G, B, A in
//! half (rgba16f) or float (rgba32f), ZIP compression (lossless). Scanline files cannot hold
//! MIP levels (the exr crate panics on them), hence tiles.

use std::io::{Cursor, Seek, Write};

use exr::math::RoundingMode;
use exr::prelude::*;
use half::f16;
use lean_core::storage::{PackedChain, StorageFormat};
use lean_core::{Error, Result};

use super::{LoadedTexture, Texture};
use crate::bake_id::BakeId;

const TILE: usize = 64;
const NAMES: [&str; 4] = ["R", "G", "B", "A"];

/// The layer attribute that holds the bake id (32 hex digits, text).
pub const ID_ATTRIBUTE: &str = "leanbakeBakeId";

/// Write one texture of a float-format chain, its layer stamped with the bake id.
pub fn write(
    chain: &PackedChain,
    texture: Texture,
    id: &BakeId,
    w: &mut (impl Write + Seek),
) -> Result<()> {
    let half = match chain.format {
        StorageFormat::Rgba16F => true,
        StorageFormat::Rgba32F => false,
        other => {
            return Err(Error::Parameter(format!(
                "EXR cannot hold {} data",
                other.name()
            )));
        }
    };
    let channels: SmallVec<[AnyChannel<Levels<FlatSamples>>; 4]> = (0..4)
        .map(|c| {
            let level_data = (0..chain.levels.len())
                .map(|k| {
                    let bytes = texture.bytes(chain, k);
                    if half {
                        FlatSamples::F16(
                            bytes
                                .chunks_exact(8)
                                .map(|t| f16::from_le_bytes([t[c * 2], t[c * 2 + 1]]))
                                .collect(),
                        )
                    } else {
                        FlatSamples::F32(
                            bytes
                                .chunks_exact(16)
                                .map(|t| {
                                    f32::from_le_bytes(t[c * 4..c * 4 + 4].try_into().unwrap())
                                })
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
    let top = &chain.levels[0];
    let mut attributes = LayerAttributes::named(match texture {
        Texture::Lean1 => "lean1",
        Texture::Lean2 => "lean2",
    });
    attributes.other.insert(
        Text::new_or_panic(ID_ATTRIBUTE),
        AttributeValue::Text(Text::new_or_panic(id.to_hex())),
    );
    let layer = Layer::new(
        (top.width as usize, top.height as usize),
        attributes,
        Encoding {
            compression: Compression::ZIP16,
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
    let chans: Vec<&AnyChannel<Levels<FlatSamples>>> = NAMES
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
        let mut out = Vec::with_capacity(n * format.bytes_per_texel());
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
