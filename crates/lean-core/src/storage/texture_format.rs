//! The format a bake stores its textures in, as the user picks it: one of the uncompressed
//! storage formats, or block compression (the roughness layout's BC5 normals and BC4
//! roughness, [`super::block`]).

use super::StorageFormat;

/// A bake's texture format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TextureFormat {
    /// Every channel uncompressed, in a storage format's channel type.
    Plain(StorageFormat),
    /// Block-compressed: BC5 for a normal texture, BC4 for a one-channel texture.
    Bc,
}

impl Default for TextureFormat {
    fn default() -> Self {
        TextureFormat::Plain(StorageFormat::default())
    }
}

crate::named!(TextureFormat, "format", [
    TextureFormat::Plain(StorageFormat::Rgba16F) => "rgba16f",
    TextureFormat::Plain(StorageFormat::Rgba32F) => "rgba32f",
    TextureFormat::Plain(StorageFormat::Rgba16Unorm) => "rgba16",
    TextureFormat::Plain(StorageFormat::Rgba8Unorm) => "rgba8",
    TextureFormat::Bc => "bc",
]);

impl From<StorageFormat> for TextureFormat {
    fn from(f: StorageFormat) -> Self {
        TextureFormat::Plain(f)
    }
}

impl TextureFormat {
    /// Every format, the uncompressed ones widest first.
    pub const ALL: [TextureFormat; 5] = [
        TextureFormat::Plain(StorageFormat::Rgba32F),
        TextureFormat::Plain(StorageFormat::Rgba16F),
        TextureFormat::Plain(StorageFormat::Rgba16Unorm),
        TextureFormat::Plain(StorageFormat::Rgba8Unorm),
        TextureFormat::Bc,
    ];

    /// The uncompressed storage format, if it is one.
    pub fn plain(self) -> Option<StorageFormat> {
        match self {
            TextureFormat::Plain(f) => Some(f),
            TextureFormat::Bc => None,
        }
    }

    /// The channel type the values are quantised to: a plain format's own, and 8-bit unorm
    /// for block compression (its encoder takes 8-bit texels).
    pub fn channel_type(self) -> StorageFormat {
        self.plain().unwrap_or(StorageFormat::Rgba8Unorm)
    }
}
