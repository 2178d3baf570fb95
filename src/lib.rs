//! # leansss
//!
//! LEAN mapping with screen-space subsurface scattering: this facade re-exports the parts.
//!
//! * [`core`]: the math (decode, moments, MIP chains, storage, evaluation, validation, profiles).
//! * [`bake`]: the offline baker's library (file formats, sidecar, pipeline, watch mode).
//! * [`shaders`]: the WGSL shader pack with validation and export.
//! * [`runtime`]: the wgpu runtime that renders the thesis scene.

pub use lean_core as core;
pub use lean_runtime as runtime;
pub use lean_shaders as shaders;
pub use leanbake as bake;
