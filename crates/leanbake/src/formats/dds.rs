//! DDS with a DX10 header, one texture with its full MIP chain, via `ddsfile`.

use std::io::Write;

use ddsfile::{AlphaMode, D3D10ResourceDimension, Dds, DxgiFormat, NewDxgiParams};
use lean_core::storage::{PackedChain, StorageFormat};
use lean_core::{Error, Result};

use super::{LoadedTexture, Texture};

/// The DXGI format of a storage format.
pub fn dxgi_format(format: StorageFormat) -> DxgiFormat {
    match format {
        StorageFormat::Rgba16F => DxgiFormat::R16G16B16A16_Float,
        StorageFormat::Rgba32F => DxgiFormat::R32G32B32A32_Float,
        StorageFormat::Rgba16Unorm => DxgiFormat::R16G16B16A16_UNorm,
        StorageFormat::Rgba8Unorm => DxgiFormat::R8G8B8A8_UNorm,
    }
}

fn storage_format(dxgi: DxgiFormat) -> Option<StorageFormat> {
    StorageFormat::ALL
        .into_iter()
        .find(|&f| dxgi_format(f) == dxgi)
}

/// Write the header with `ddsfile`, then stream the levels (no second copy of the data).
pub fn write(chain: &PackedChain, texture: Texture, w: &mut impl Write) -> Result<()> {
    let top = &chain.levels[0];
    let mut dds = Dds::new_dxgi(NewDxgiParams {
        height: top.height,
        width: top.width,
        depth: None,
        format: dxgi_format(chain.format),
        mipmap_levels: Some(chain.levels.len() as u32),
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
    w.write_all(&header)?;
    let mut written = 0;
    for k in 0..chain.levels.len() {
        let bytes = texture.bytes(chain, k);
        w.write_all(bytes)?;
        written += bytes.len();
    }
    debug_assert_eq!(
        written, expected,
        "level sizes follow the same rule as ddsfile"
    );
    Ok(())
}

/// Read a DDS written by [`write`].
pub fn read(bytes: &[u8]) -> Result<LoadedTexture> {
    let dds = Dds::read(bytes)
        .map_err(|e| Error::input("corrupt", format!("not a readable DDS: {e}")))?;
    let dxgi = dds
        .get_dxgi_format()
        .ok_or_else(|| Error::input("unsupported-format", "DDS has no DX10 header"))?;
    let format = storage_format(dxgi).ok_or_else(|| {
        Error::input(
            "unsupported-format",
            format!("DDS format {dxgi:?} is not a LEAN storage format"),
        )
    })?;
    let (w, h) = (dds.get_width(), dds.get_height());
    let count = dds.get_num_mipmap_levels().max(1) as usize;
    let bpt = format.bytes_per_texel();
    let mut levels = Vec::with_capacity(count);
    let mut off = 0usize;
    for k in 0..count as u32 {
        let (lw, lh) = (
            lean_core::mip::level_size(w, k),
            lean_core::mip::level_size(h, k),
        );
        let len = lw as usize * lh as usize * bpt;
        let data = dds
            .data
            .get(off..off + len)
            .ok_or_else(|| Error::input("corrupt", format!("DDS is truncated in MIP level {k}")))?;
        levels.push((lw, lh, data.to_vec()));
        off += len;
    }
    Ok(LoadedTexture { format, levels })
}
