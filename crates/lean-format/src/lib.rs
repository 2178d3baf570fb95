//! # lean-format
//!
//! The files of a LEAN bake, for the baker that writes them and every program that reads
//! them: the texture containers ([`dds`], [`exr`], [`ktx2`], chosen by [`Container`]), the sidecar
//! beside them ([`sidecar`]), the bake id that ties a pair together ([`bake_id`]), the
//! digests the sidecar records ([`digest`]), and the check that a pair on disk is one bake's
//! ([`pair`]). Both writers take a [`lean_core::storage::PackedChain`] (or stream from a
//! [`lean_core::storage::Packer`]); both readers return the levels' raw bytes in the chain's
//! format, so round trips compare byte for byte. Layouts and guarantees: docs/FORMATS.md.

pub mod bake_id;
mod band;
mod container;
pub mod dds;
pub mod describe;
pub mod digest;
pub mod early;
pub mod exr;
pub mod io;
pub mod ktx2;
pub mod level_one;
pub mod outputs;
pub mod pair;
pub mod placed;
pub mod sidecar;
pub mod spill;
pub mod stream;
mod texture;

pub use container::{Container, Stamp, read_bake_id, read_texture, read_texture_with_digest};
pub use texture::{LoadedTexture, Texture, TextureLevels};
