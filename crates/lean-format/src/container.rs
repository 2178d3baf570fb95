//! Which container a file is, what a bake stamps into each, and reading any back: the
//! dispatch to the codecs ([`crate::dds`], [`crate::exr`], [`crate::ktx2`]).

use lean_core::names::Named;
use std::path::Path;

use lean_core::storage::{PackedChain, PlainTexture, StorageFormat, TextureFormat};
use lean_core::{Error, Result};

use crate::bake_id::BakeId;
use crate::dds;
use crate::digest::FileDigest;
use crate::exr::{self, ExrCompression};
use crate::ktx2::{self, Ktx2Options};
use crate::texture::{LoadedTexture, Texture, TextureLevels};

/// A file container, chosen from the output's extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Container {
    Dds,
    Exr,
    Ktx2,
}

lean_core::named!(Container, "container", [
    Container::Dds => "dds",
    Container::Exr => "exr",
    Container::Ktx2 => "ktx2",
]);

/// What a bake writes into each file beside its texels: the bake id every container carries,
/// what only KTX2 has room for (key-value entries, supercompression), and how EXR files are
/// compressed.
#[derive(Debug, Clone, Default)]
pub struct Stamp {
    pub id: BakeId,
    pub ktx2: Ktx2Options,
    /// How EXR files' tiles are compressed.
    pub exr: ExrCompression,
}

impl Container {
    /// From a path's extension (case-insensitive).
    pub fn from_path(path: &Path) -> Result<Self> {
        path.extension()
            .and_then(|e| e.to_str())
            .and_then(|e| Self::from_name(&e.to_ascii_lowercase()))
            .ok_or_else(|| {
                Error::Parameter(format!(
                    "{}: output extension must be .dds, .exr or .ktx2",
                    path.display()
                ))
            })
    }

    /// Extension without the dot (its name).
    pub fn extension(self) -> &'static str {
        self.name()
    }

    /// Refuse format/container pairs that cannot hold the data exactly.
    pub fn check_format(self, format: impl Into<TextureFormat>) -> Result<()> {
        let format = format.into();
        if self == Container::Exr && !format.plain().is_some_and(StorageFormat::is_float) {
            let what = match format {
                TextureFormat::Bc => "block-compressed (use .dds or .ktx2)",
                _ => "a unorm format (use .dds, or rgba16f/rgba32f)",
            };
            return Err(Error::Parameter(format!(
                "EXR stores half or float channels; format {} is {what}",
                format.name()
            )));
        }
        Ok(())
    }

    /// Write one texture of the chain to `w`, stamped with the bake id.
    pub fn write(
        self,
        chain: &PackedChain,
        texture: Texture,
        id: &BakeId,
        w: &mut (impl std::io::Write + std::io::Seek),
    ) -> Result<()> {
        let stamp = Stamp {
            id: *id,
            ..Stamp::default()
        };
        self.write_stamped(chain, texture, &stamp, w)
    }

    /// [`Container::write`] with everything the container can carry beside the texels.
    pub fn write_stamped(
        self,
        chain: &PackedChain,
        texture: Texture,
        stamp: &Stamp,
        w: &mut (impl std::io::Write + std::io::Seek),
    ) -> Result<()> {
        match self {
            Container::Dds => dds::write(chain, texture, &stamp.id, w),
            Container::Exr => exr::write(chain, texture, &stamp.id, stamp.exr, w),
            Container::Ktx2 => ktx2::write_levels(
                &TextureLevels::of_chain(chain, texture),
                &stamp.id,
                &stamp.ktx2,
                w,
            ),
        }
    }

    /// Write a texture of another layout to `w` (its layer or role named `name`), with the
    /// stamp.
    pub fn write_plain(
        self,
        texture: &PlainTexture,
        name: &str,
        stamp: &Stamp,
        w: &mut (impl std::io::Write + std::io::Seek),
    ) -> Result<()> {
        let levels = TextureLevels::of_plain(texture);
        match self {
            Container::Dds => dds::write_levels(&levels, &stamp.id, w),
            Container::Exr => exr::write_levels(&levels, name, &stamp.id, stamp.exr, w),
            Container::Ktx2 => ktx2::write_levels(&levels, &stamp.id, &stamp.ktx2, w),
        }
    }
}

/// The bytes a texture reader reads before it knows how long the file may be: every header
/// this crate writes fits (a KTX2 level index of 15 levels, an EXR header of 16 levels).
pub(crate) const HEAD_BYTES: u64 = 64 << 10;

impl Container {
    /// The longest a file of this container with this header (its first bytes, up to
    /// `HEAD_BYTES`) can be: DDS and KTX2 exactly from the header, EXR from the size its
    /// uncompressed chunks would have. A header that breaks its container's rules or names a
    /// texel type no reader here takes is refused from these bytes alone.
    pub fn length_bound(self, head: &[u8]) -> Result<u64> {
        match self {
            Container::Dds => dds::length_bound(head),
            Container::Ktx2 => ktx2::length_bound(head),
            Container::Exr => exr::length_bound(head),
        }
    }
}

/// The bake id of a texture file, reading only its header.
pub fn read_bake_id(path: &Path) -> Result<Option<BakeId>> {
    let container = Container::from_path(path)?;
    let (mut file, _) = crate::io::open_regular(path)?;
    bake_id_of(container, &mut file).map_err(|e| e.with_path(path))
}

/// [`read_bake_id`] of a file already open, from its current position (its start).
pub(crate) fn bake_id_of(container: Container, file: &mut std::fs::File) -> Result<Option<BakeId>> {
    use std::io::Read;
    match container {
        Container::Dds => {
            let mut head = Vec::with_capacity(dds::HEADER_LEN as usize);
            file.take(dds::HEADER_LEN).read_to_end(&mut head)?;
            Ok(dds::bake_id(&head))
        }
        Container::Exr => exr::bake_id(std::io::BufReader::new(file)),
        Container::Ktx2 => ktx2::bake_id(&mut std::io::BufReader::new(file)),
    }
}

/// Read a texture written by [`Container::write`] (DDS or EXR by extension).
pub fn read_texture(path: &Path) -> Result<LoadedTexture> {
    read_texture_with_digest(path).map(|(t, _)| t)
}

/// [`read_texture`], and the digest of the file's bytes as read (the pair readers compare it
/// with the sidecar's).
pub fn read_texture_with_digest(path: &Path) -> Result<(LoadedTexture, FileDigest)> {
    let container = Container::from_path(path)?;
    let (mut file, len) = crate::io::open_regular(path)?;
    let io = |e: std::io::Error| Error::Io(e).with_path(path);
    // What the header says the file holds bounds what is read: a damaged or hostile header
    // is refused from its first bytes, a file longer than its header says is not read whole.
    let mut bytes = crate::io::read_head(&mut file, len.min(HEAD_BYTES)).map_err(io)?;
    let bound = container
        .length_bound(&bytes)
        .map_err(|e| e.with_path(path))?;
    if len > bound {
        return Err(Error::input(
            "corrupt",
            format!("the file is {len} bytes, but its header describes at most {bound}"),
        )
        .with_path(path));
    }
    std::io::Read::read_to_end(&mut std::io::Read::take(&mut file, bound), &mut bytes)
        .map_err(io)?;
    let result = match container {
        Container::Dds => dds::read(&bytes),
        Container::Exr => exr::read(&bytes),
        Container::Ktx2 => ktx2::read(&bytes),
    };
    let texture = result.map_err(|e| e.with_path(path))?;
    Ok((texture, FileDigest::of_bytes(&bytes)))
}
