//! Containers for the LEAN pair: DDS (DX10 header) and tiled, MIP-mapped OpenEXR.
//!
//! Both writers take a [`PackedChain`] and one of its two textures; both readers return the
//! levels' raw bytes in the chain's format so round trips compare byte for byte.

pub mod dds;
pub mod exr;

use std::path::Path;

use lean_core::storage::{PackedChain, StorageFormat};
use lean_core::{Error, Result};

/// Which texture of the pair.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Texture {
    /// `(N.x, N.y, N.z, M.xy)`
    Lean1,
    /// `(B.x, B.y, M.xx, M.yy)`
    Lean2,
}

impl Texture {
    /// The level bytes of this texture in a packed chain.
    pub fn bytes<'a>(&self, chain: &'a PackedChain, level: usize) -> &'a [u8] {
        match self {
            Texture::Lean1 => &chain.levels[level].lean1,
            Texture::Lean2 => &chain.levels[level].lean2,
        }
    }
}

/// A file container, chosen from the output's extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Container {
    Dds,
    Exr,
}

impl Container {
    /// From a path's extension (case-insensitive).
    pub fn from_path(path: &Path) -> Result<Self> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase())
        {
            Some(e) if e == "dds" => Ok(Container::Dds),
            Some(e) if e == "exr" => Ok(Container::Exr),
            _ => Err(Error::Parameter(format!(
                "{}: output extension must be .dds or .exr",
                path.display()
            ))),
        }
    }

    /// Extension without the dot.
    pub fn extension(self) -> &'static str {
        match self {
            Container::Dds => "dds",
            Container::Exr => "exr",
        }
    }

    /// Refuse format/container pairs that cannot hold the data exactly.
    pub fn check_format(self, format: StorageFormat) -> Result<()> {
        if self == Container::Exr && !format.is_float() {
            return Err(Error::Parameter(format!(
                "EXR stores half or float channels; --format {} is a unorm format (use .dds, or rgba16f/rgba32f)",
                format.name()
            )));
        }
        Ok(())
    }

    /// Write one texture of the chain to `w`.
    pub fn write(
        self,
        chain: &PackedChain,
        texture: Texture,
        w: &mut (impl std::io::Write + std::io::Seek),
    ) -> Result<()> {
        match self {
            Container::Dds => dds::write(chain, texture, w),
            Container::Exr => exr::write(chain, texture, w),
        }
    }
}

/// A texture read back from a file: its format and each level's `(width, height, bytes)`.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadedTexture {
    pub format: StorageFormat,
    pub levels: Vec<(u32, u32, Vec<u8>)>,
}

/// Read a texture written by [`Container::write`] (DDS or EXR by extension).
pub fn read_texture(path: &Path) -> Result<LoadedTexture> {
    let bytes = std::fs::read(path).map_err(|e| Error::Io(e).with_path(path))?;
    let result = match Container::from_path(path)? {
        Container::Dds => dds::read(&bytes),
        Container::Exr => exr::read(&bytes),
    };
    result.map_err(|e| e.with_path(path))
}
