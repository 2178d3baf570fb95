//! The metadata sidecar written beside the first output (`<lean1 file name>.json`), which the
//! runtime needs to unpack the textures (docs/FORMATS.md describes every field).

use std::path::{Path, PathBuf};

use lean_core::mip::EdgeMode;
use lean_core::normal::{DecodeStats, YConvention};
use lean_core::storage::StorageFormat;
use lean_core::{Error, Result};
use serde::{Deserialize, Serialize};

use crate::digest::FileDigest;

/// Contents of a sidecar.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sidecar {
    /// [`lean_core::LAYOUT_VERSION`] of the textures.
    pub layout_version: u32,
    /// `leanbake <version>`.
    pub generator: String,
    /// Storage format (`rgba16f`, `rgba32f`, `rgba16`, `rgba8`).
    pub format: StorageFormat,
    /// The thesis packing's `sc` (1 for float formats).
    pub scale: f32,
    /// Y convention of the *input* (`y-up`, `y-down`); the textures are always Y-up.
    pub input_y_convention: YConvention,
    /// Base variance added to `M.xx`, `M.yy` at bake time; `null` for pure moments.
    pub base_variance_baked: Option<f64>,
    /// The `--base-power` it came from, if any.
    pub base_power_baked: Option<f64>,
    /// `wrap` or `clamp`: the sampler address mode the textures were made for.
    pub wrap: EdgeMode,
    pub z_min: f32,
    pub width: u32,
    pub height: u32,
    pub levels: u32,
    /// File names (relative to the sidecar) of the two textures.
    pub lean1: String,
    pub lean2: String,
    pub input: InputInfo,
    pub counts: Counts,
    /// Largest base specular power the stored data supports (covariance error <= 1/s).
    pub max_supported_power: f64,
    /// The covariance error that bound comes from.
    pub max_covariance_error: f64,
    /// The bake's id (also in both textures' headers) and each texture's digest as written;
    /// absent in sidecars written before bake ids, whose pairs cannot be verified.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub integrity: Option<Integrity>,
}

/// What ties the pair to one bake (docs/FORMATS.md, "Bake id").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Integrity {
    /// 32 hex digits, [`crate::bake_id::BakeId`].
    pub bake_id: String,
    pub lean1: FileDigest,
    pub lean2: FileDigest,
}

/// Where the textures came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InputInfo {
    pub file: String,
    /// SHA-256 of the input file's bytes, hex.
    pub sha256: String,
}

/// Texel counts from decoding.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Counts {
    pub texels: u64,
    pub clamped: u64,
    pub non_unit: u64,
    pub invalid: u64,
    pub non_finite: u64,
    pub z_nonpositive: u64,
    pub psd_fixes: u64,
}

impl Counts {
    pub fn new(stats: &DecodeStats, psd_fixes: u64) -> Self {
        Self {
            texels: stats.texels,
            clamped: stats.clamped,
            non_unit: stats.non_unit,
            invalid: stats.invalid(),
            non_finite: stats.non_finite,
            z_nonpositive: stats.z_nonpositive,
            psd_fixes,
        }
    }
}

/// Sidecar path for a lean1 texture path.
pub fn path_for(lean1: &Path) -> PathBuf {
    let mut name = lean1.file_name().unwrap_or_default().to_os_string();
    name.push(".json");
    lean1.with_file_name(name)
}

impl Sidecar {
    /// Read and check a sidecar.
    pub fn read(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            Error::input("bad-sidecar", format!("cannot read the LEAN sidecar: {e}"))
                .with_path(path)
        })?;
        let s: Sidecar = serde_json::from_str(&text).map_err(|e| {
            Error::input("bad-sidecar", format!("not a LEAN sidecar: {e}")).with_path(path)
        })?;
        if s.layout_version != lean_core::LAYOUT_VERSION {
            return Err(Error::input(
                "bad-sidecar",
                format!(
                    "layout version {} (this build reads {})",
                    s.layout_version,
                    lean_core::LAYOUT_VERSION
                ),
            )
            .with_path(path));
        }
        Ok(s)
    }
}
