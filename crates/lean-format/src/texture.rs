//! The texture types every codec shares, below them all: which texture of the pair
//! ([`Texture`]), any texture's levels as the writers take them ([`TextureLevels`]) and a
//! texture as the readers return it ([`LoadedTexture`]).

use lean_core::storage::block::BlockFormat;
use lean_core::storage::{PackedChain, PlainTexture, StorageFormat};

use crate::bake_id::BakeId;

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

/// Any texture's levels as a writer takes them: the texel type (a storage format's channel
/// type, one or four channels a texel; or a block format, whose blocks decode to `channels`
/// of 8-bit unorm `format`) and each level's `(width, height, bytes)`.
#[derive(Debug, Clone)]
pub struct TextureLevels<'a> {
    pub format: StorageFormat,
    pub channels: u8,
    pub block: Option<BlockFormat>,
    pub levels: Vec<(u32, u32, &'a [u8])>,
}

impl<'a> TextureLevels<'a> {
    /// One texture of a packed LEAN chain.
    pub fn of_chain(chain: &'a PackedChain, texture: Texture) -> Self {
        Self {
            format: chain.format,
            channels: 4,
            block: None,
            levels: (0..chain.levels.len())
                .map(|k| {
                    let l = &chain.levels[k];
                    (l.width, l.height, texture.bytes(chain, k))
                })
                .collect(),
        }
    }

    /// A plain texture of another layout.
    pub fn of_plain(t: &'a PlainTexture) -> Self {
        Self {
            format: t.format,
            channels: t.channels,
            block: t.block,
            levels: t
                .levels
                .iter()
                .map(|l| (l.width, l.height, &l.bytes[..]))
                .collect(),
        }
    }
}

/// A texture read back from a file: its texel type, each level's `(width, height, bytes)`
/// and the bake id it carries (`None`: written before bake ids, or not by leanbake).
#[derive(Debug, Clone, PartialEq)]
pub struct LoadedTexture {
    pub format: StorageFormat,
    /// Channels a texel: 4 (the LEAN pair, the normal texture) or 1 (the roughness texture);
    /// for a block format those its blocks decode to.
    pub channels: u8,
    /// The block format of a block-compressed texture (its levels hold 4x4 blocks).
    pub block: Option<BlockFormat>,
    pub levels: Vec<(u32, u32, Vec<u8>)>,
    pub bake_id: Option<BakeId>,
}
