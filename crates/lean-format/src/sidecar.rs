//! The metadata sidecar written beside the first output (`<lean1 file name>.json`), which the
//! runtime needs to unpack the textures (docs/FORMATS.md describes every field).

use std::path::{Path, PathBuf};

use lean_core::layout::Layout;
use lean_core::mip::EdgeMode;
use lean_core::normal::{DecodeStats, YConvention};
use lean_core::storage::{StorageFormat, TextureFormat};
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

/// The sidecar of a bake in a layout other than the thesis pair (`<first texture>.json`):
/// what an engine's importer needs, and what ties the textures to one bake.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LayoutSidecar {
    /// [`lean_core::LAYOUT_VERSION`].
    pub layout_version: u32,
    pub generator: String,
    /// Which textures these are (`roughness`, `clean`).
    pub layout: Layout,
    /// The format the textures' texel types come from (`rgba16f`: the normal texture in
    /// rgba16f, the roughness texture in r16f; `bc`: BC5 and BC4).
    pub format: TextureFormat,
    /// Y convention of the input.
    pub input_y_convention: YConvention,
    /// Y convention of the normal texture: the input's, kept so that an engine reads the
    /// baked map as it read the input.
    pub normal_y_convention: YConvention,
    /// `wrap` or `clamp`: the sampler address mode the textures were made for.
    pub wrap: EdgeMode,
    pub z_min: f32,
    pub width: u32,
    pub height: u32,
    pub levels: u32,
    /// The constant base roughness (`--base-roughness`), if that was the base.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub base_roughness: Option<f32>,
    /// The roughness map the base came from (`--roughness`), if it did.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub roughness_input: Option<InputInfo>,
    /// Largest |stored - exact| roughness over every texel and level (the storage's cost).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_roughness_error: Option<f64>,
    /// The clean layout's base variance `1/S` added to `m` (`--base-power S`), if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub base_variance_baked: Option<f64>,
    /// The clean layout's largest base specular power its stored variance supports
    /// (`1 / max_covariance_error`, capped as the pair's is).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_supported_power: Option<f64>,
    /// The clean layout's largest |stored - exact| per-axis variance `m - |B|^2 / 2`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_covariance_error: Option<f64>,
    /// The clean layout in BC6H: what a reader subtracts from R and G to get `B` (unsigned
    /// BC6H holds no negative slopes).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slope_offset: Option<f64>,
    /// The clean layout in BC6H: what a reader subtracts from B (the channel) to get `m`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub moment_offset: Option<f64>,
    /// The textures in the order they were given, each with its digest as written.
    pub textures: Vec<TextureRecord>,
    pub input: InputInfo,
    pub counts: Counts,
    /// 32 hex digits, [`crate::bake_id::BakeId`], also in every texture's header.
    pub bake_id: String,
}

/// One texture of a [`LayoutSidecar`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TextureRecord {
    /// What it holds (`normal`, `roughness`: [`Layout::roles`]).
    pub role: String,
    /// File name, relative to the sidecar.
    pub file: String,
    /// Texel type (`rgba16f`, `r16f`, `rgba8`, `r8`, ...).
    pub texel: String,
    pub digest: FileDigest,
}

/// A sidecar of either kind, as read from a file.
#[derive(Debug, Clone, PartialEq)]
pub enum AnySidecar {
    /// The thesis pair's (no `layout` field, or `lean`).
    Lean(Sidecar),
    Layout(LayoutSidecar),
}

/// Read a sidecar of either kind: one with a `layout` field is a [`LayoutSidecar`].
pub fn read_any(path: &Path) -> Result<AnySidecar> {
    let text = read_text(path)?;
    let value: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| not_a_sidecar(path, e))?;
    match value.get("layout").and_then(|l| l.as_str()) {
        None => Sidecar::parse(&text, path).map(AnySidecar::Lean),
        Some(_) => {
            let s: LayoutSidecar =
                serde_json::from_value(value).map_err(|e| not_a_sidecar(path, e))?;
            check_version(s.layout_version, path)?;
            Ok(AnySidecar::Layout(s))
        }
    }
}

fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| {
        Error::input("bad-sidecar", format!("cannot read the LEAN sidecar: {e}")).with_path(path)
    })
}

fn not_a_sidecar(path: &Path, e: serde_json::Error) -> Error {
    Error::input("bad-sidecar", format!("not a LEAN sidecar: {e}")).with_path(path)
}

fn check_version(version: u32, path: &Path) -> Result<()> {
    if version != lean_core::LAYOUT_VERSION {
        return Err(Error::input(
            "bad-sidecar",
            format!(
                "layout version {version} (this build reads {})",
                lean_core::LAYOUT_VERSION
            ),
        )
        .with_path(path));
    }
    Ok(())
}

/// Sidecar path for a lean1 texture path (or a layout's first texture).
pub fn path_for(lean1: &Path) -> PathBuf {
    let mut name = lean1.file_name().unwrap_or_default().to_os_string();
    name.push(".json");
    lean1.with_file_name(name)
}

impl Sidecar {
    /// Read and check a LEAN pair's sidecar.
    pub fn read(path: &Path) -> Result<Self> {
        Self::parse(&read_text(path)?, path)
    }

    fn parse(text: &str, path: &Path) -> Result<Self> {
        let s: Sidecar = serde_json::from_str(text).map_err(|e| not_a_sidecar(path, e))?;
        check_version(s.layout_version, path)?;
        Ok(s)
    }
}
