//! What a texture file's header says about it, for `leanbake info` and tools like it: the
//! container (from its magic bytes, not its name), texel type, size, levels,
//! supercompression, bake id and layout role. Only the header is read.

use std::path::Path;

use lean_core::storage::StorageFormat;
use lean_core::storage::block::BlockFormat;
use lean_core::{Error, Result};

use crate::Container;
use crate::bake_id::BakeId;
use crate::container::HEAD_BYTES;
use crate::{dds, exr, ktx2};

/// The facts a texture file's header states.
#[derive(Debug, Clone, PartialEq)]
pub struct Facts {
    /// The storage format, channels a texel and block format (`None`: uncompressed).
    pub texel: (StorageFormat, u8, Option<BlockFormat>),
    pub width: u32,
    pub height: u32,
    pub levels: u32,
    /// Supercompression (KTX2) or EXR compression; `None` for none.
    pub compression: Option<String>,
    pub bake_id: Option<BakeId>,
    /// The `leanbake.role` a KTX2 file names (`lean1`, `roughness`, ...).
    pub role: Option<String>,
    /// The longest the file may be, from its header (exact for DDS and KTX2).
    pub length: u64,
}

/// A described file: its container and header facts.
#[derive(Debug, Clone, PartialEq)]
pub struct Description {
    pub container: Container,
    pub facts: Facts,
    /// The file's length on disk.
    pub file_length: u64,
}

/// The container whose magic bytes start `head`.
pub fn sniff(head: &[u8]) -> Option<Container> {
    if head.starts_with(b"DDS ") {
        Some(Container::Dds)
    } else if head.starts_with(&ktx2::IDENTIFIER) {
        Some(Container::Ktx2)
    } else if head.starts_with(&lean_core::input::EXR_MAGIC) {
        Some(Container::Exr)
    } else {
        None
    }
}

/// Describe the texture at `path` from its header. A file that breaks its container's rules
/// is refused as `corrupt`; a valid one this crate does not handle as `unsupported-format`;
/// one whose length disagrees with its header as `corrupt`.
pub fn describe(path: &Path) -> Result<Description> {
    let (mut file, len) = crate::io::open_regular(path)?;
    let head = crate::io::read_head(&mut file, len.min(HEAD_BYTES))
        .map_err(|e| Error::Io(e).with_path(path))?;
    let container = sniff(&head)
        .ok_or_else(|| {
            Error::input(
                "unsupported-format",
                "not a DDS, KTX2 or EXR file (no magic bytes of any)",
            )
        })
        .map_err(|e| e.with_path(path))?;
    let facts = match container {
        Container::Dds => dds::describe(&head),
        Container::Ktx2 => ktx2::describe(&head),
        Container::Exr => exr::describe(&head),
    }
    .map_err(|e| e.with_path(path))?;
    let exact = container != Container::Exr;
    if len > facts.length || (exact && len < facts.length) {
        return Err(Error::input(
            "corrupt",
            format!(
                "the file is {len} bytes, its header describes {}{}",
                if exact { "" } else { "at most " },
                facts.length
            ),
        )
        .with_path(path));
    }
    Ok(Description {
        container,
        facts,
        file_length: len,
    })
}
