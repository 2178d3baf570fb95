//! Bevy as a client of leanbake's outputs. The crate exists for its tests (`tests/loader.rs`:
//! Bevy's image loader on every output) and, with `--features material`, for
//! docs/FORMATS.md's `StandardMaterial` snippet compiled against Bevy ([`material`]).

#[cfg(feature = "material")]
pub mod material;
