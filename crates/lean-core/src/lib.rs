//! # lean-core
//!
//! The math of LEAN mapping (Olano & Baker 2010) as the leansss baker and runtime use it:
//!
//! 1. [`input`] reads a normal-map file into a [`input::RawImage`] (PNG/TGA/TIFF/JPEG, 8/16-bit,
//!    float EXR), keeping what validation needs to know (bit depth, palette, sRGB tags).
//! 2. [`normal`] decodes texels into unit tangent-space normals (`n = 2c - 1`, Y convention,
//!    RG reconstruction, `z >= z_min` clamp) and counts what it had to repair.
//! 3. [`moments`] turns normals into first and second slope moments `B`, `M` (SPEC section 2).
//! 4. [`mip`] filters the moments into a full MIP chain with an exact, non-negative box.
//! 5. [`storage`] packs each level into one of four GPU formats with the thesis layout,
//!    choosing the scale `sc` and measuring the largest specular power the format supports.
//! 6. [`eval`] evaluates the LEAN lobe with the numerical guards: the CPU reference for the
//!    shaders.
//!
//! [`validate`] inspects inputs for the mistakes art pipelines make ([`srgb`]: values pushed
//! through the sRGB curve), [`height`] converts height
//! maps to normals, [`accuracy`] compares filtering methods with the ground-truth mixture, and
//! [`profile`] holds the sum-of-Gaussians diffusion profiles for the SSS passes;
//! [`roughness`] exports the chain as a normal map plus the roughness each level needs, and
//! [`clean`] as CLEAN's one isotropic texture.
//!
//! ```
//! use lean_core::{mip::{LeanChain, EdgeMode}, normal::NormalMap, storage::StorageFormat};
//! // A 4x4 map of one tilted normal: zero covariance at every level.
//! let n = glam::Vec3::new(0.3, 0.0, 1.0).normalize();
//! let map = NormalMap::from_fn(4, 4, |_, _| n);
//! let chain = LeanChain::build(&map, EdgeMode::Wrap, lean_core::mip::Precision::F32);
//! assert_eq!(chain.level_count(), 3);
//! let packed = StorageFormat::Rgba16F.pack_chain(&chain, &Default::default()).unwrap();
//! assert_eq!(packed.scale, 1.0);
//! ```

pub mod accuracy;
pub mod clean;
pub mod error;
pub mod eval;
pub mod ggx;
pub mod height;
pub mod input;
pub mod layout;
pub mod mip;
pub mod moments;
pub mod names;
pub mod normal;
pub mod pass;
pub mod pixel;
pub mod profile;
pub mod roughness;
pub mod screen;
mod simd;
pub mod srgb;
pub mod storage;
pub mod validate;

pub use error::{Error, Param, Result};

/// Version of the texture layout written by this crate (recorded in every sidecar).
pub const LAYOUT_VERSION: u32 = 1;
