//! The metadata sidecar written beside a bake's first texture (`<first file name>.json`):
//! one schema for every layout (the LEAN pair is the layout with roles `lean1` and `lean2`),
//! what a reader needs to unpack the textures and what ties them to one bake
//! (docs/FORMATS.md describes every field). Sidecars of schema 1 still read (`v1`).

mod seal;
mod v1;

use std::path::{Path, PathBuf};

use lean_core::layout::Layout;
use lean_core::mip::EdgeMode;
use lean_core::names::Named;
use lean_core::normal::{DecodeStats, YConvention};
use lean_core::storage::{StorageFormat, TextureFormat};
use lean_core::{Error, Result};
use serde::{Deserialize, Serialize};

pub use seal::{UNSEALED_GENERATOR, seal};

use crate::digest::FileDigest;

/// The schema this build writes. 1: the pair's own shape (`lean1`, `lean2`, `integrity`) and
/// the other layouts' (no `sidecar_version` field); 2: one shape for every layout, the pair's
/// textures listed with roles like any other's.
pub const SIDECAR_VERSION: u32 = 2;

/// Contents of a sidecar, of any layout.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sidecar {
    /// [`SIDECAR_VERSION`] of the schema (1 where read from a sidecar that had none).
    pub sidecar_version: u32,
    /// [`lean_core::LAYOUT_VERSION`] of the textures.
    pub layout_version: u32,
    /// `leanbake <version>`.
    pub generator: String,
    /// Which textures these are (`lean`, `roughness`, `clean`).
    pub layout: Layout,
    /// The format the textures' texel types come from (`rgba16f`, `rgba32f`, `rgba16`,
    /// `rgba8`; `bc`: block-compressed, the layouts' other than the pair).
    pub format: TextureFormat,
    /// Y convention of the *input* (`y-up`, `y-down`).
    pub input_y_convention: YConvention,
    /// Y convention of the stored normals: the input's in the roughness layout (an engine
    /// reads the baked map as it read the input), Y-up in the pair and CLEAN.
    pub normal_y_convention: YConvention,
    /// `wrap` or `clamp`: the sampler address mode the textures were made for.
    pub wrap: EdgeMode,
    pub z_min: f32,
    pub width: u32,
    pub height: u32,
    pub levels: u32,
    /// The pair's packing scale `sc` (1 for float formats; the pair only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scale: Option<f32>,
    /// The pair's `--base-power` whose variance was baked in, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub base_power_baked: Option<f64>,
    /// Base variance added at bake time (the pair's `M.xx`, `M.yy`; CLEAN's `m`), if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub base_variance_baked: Option<f64>,
    /// The roughness layout's constant base roughness (`--base-roughness`), if that was the base.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub base_roughness: Option<f32>,
    /// The roughness map the base came from (`--roughness`, `--orm`), if it did.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub roughness_input: Option<InputInfo>,
    /// Largest |stored - exact| roughness over every texel and level (the storage's cost).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_roughness_error: Option<f64>,
    /// Largest base specular power the stored variance supports (covariance error <= 1/s;
    /// the pair and CLEAN).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_supported_power: Option<f64>,
    /// The covariance error that bound comes from.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_covariance_error: Option<f64>,
    /// CLEAN in BC6H: what a reader subtracts from R and G to get `B` (unsigned BC6H holds
    /// no negative slopes).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slope_offset: Option<f64>,
    /// CLEAN in BC6H: what a reader subtracts from B (the channel) to get `m`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub moment_offset: Option<f64>,
    /// The textures in the order they were given, each with its digest as written; their
    /// roles are one of [`Layout::role_sets`].
    pub textures: Vec<TextureRecord>,
    pub input: InputInfo,
    pub counts: Counts,
    /// 32 hex digits, [`crate::bake_id::BakeId`], also in every texture's header.
    pub bake_id: String,
    /// [`seal`] of every other field: an edit of any of them (a reader unpacks with `scale`,
    /// `format`, `wrap`, ...) makes the bake `corrupt`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seal: Option<String>,
}

/// One texture of a bake.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TextureRecord {
    /// What it holds (`lean1`, `normal`, `roughness`, ...: [`Layout::roles`]).
    pub role: String,
    /// File name, relative to the sidecar.
    pub file: String,
    /// Texel type (`rgba16f`, `r16f`, `rgba8`, `r8`, `bc5`, ...).
    pub texel: String,
    pub digest: FileDigest,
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

/// The most bytes a sidecar may have: the baker's are about 2 KiB, so anything near this is
/// not one (and is refused before it is read).
pub const MAX_SIDECAR_BYTES: u64 = 1 << 20;

/// Sidecar path for a bake's first texture (lean1 of a pair).
pub fn path_for(first: &Path) -> PathBuf {
    let mut name = first.file_name().unwrap_or_default().to_os_string();
    name.push(".json");
    first.with_file_name(name)
}

impl Sidecar {
    /// Read and check a sidecar of any layout and schema: its size, its seal (on the fields
    /// as the file holds them), its versions, and that its fields make one bake of its
    /// layout (roles, plain file names, the figures the layout's reader needs).
    pub fn read(path: &Path) -> Result<Self> {
        let text = read_text(path)?;
        let fields: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| not_a_sidecar(path, e))?;
        let parse = |e: serde_json::Error| not_a_sidecar(path, e);
        // Schema 1 had no `sidecar_version`, and its pair no `layout` field.
        let read = match fields.get("sidecar_version") {
            Some(_) => Read::Current(Sidecar::deserialize(&fields).map_err(parse)?),
            None if fields.get("layout").is_some() => {
                Read::V1Layouts(v1::Layouts::deserialize(&fields).map_err(parse)?)
            }
            None => Read::V1Pair(v1::Pair::deserialize(&fields).map_err(parse)?),
        };
        if let Read::Current(s) = &read
            && s.sidecar_version != SIDECAR_VERSION
        {
            return Err(Error::input(
                "bad-sidecar",
                format!(
                    "sidecar schema {} (this build reads 1 and {SIDECAR_VERSION}): \
                     written by a newer leanbake?",
                    s.sidecar_version
                ),
            )
            .with_path(path));
        }
        check_version(read.layout_version(), path)?;
        seal::check(&fields, path)?;
        let side = match read {
            Read::Current(s) => s,
            Read::V1Layouts(s) => s.into_current(path)?,
            Read::V1Pair(s) => s.into_current(path)?,
        };
        side.check(path)?;
        Ok(side)
    }

    /// This sidecar with its [`seal`] set (the last step before it is written).
    pub fn sealed(mut self) -> Self {
        self.seal = None;
        let text = serde_json::to_string(&self).expect("a sidecar serialises");
        self.seal = Some(seal::of_text(&text));
        self
    }

    /// The pair's packing scale `sc` (1 where the layout stores floats unscaled).
    pub fn scale(&self) -> f32 {
        self.scale.unwrap_or(1.0)
    }

    /// The storage format of uncompressed textures (`None` for `bc`).
    pub fn storage_format(&self) -> Option<StorageFormat> {
        match self.format {
            TextureFormat::Plain(f) => Some(f),
            TextureFormat::Bc => None,
        }
    }

    /// The record of the texture with `role`, if the bake has one.
    pub fn texture(&self, role: &str) -> Option<&TextureRecord> {
        self.textures.iter().find(|t| t.role == role)
    }

    /// The fields make one bake of the layout: roles of one of its sets, plain file names
    /// (a name with a folder in it would point a check at a file outside the bake's
    /// folder), and, for the pair, an uncompressed format and the figures its reader
    /// unpacks with.
    fn check(&self, path: &Path) -> Result<()> {
        let bad = |why: String| Err(Error::input("bad-sidecar", why).with_path(path));
        let listed: Vec<&str> = self.textures.iter().map(|t| t.role.as_str()).collect();
        let sets = self.layout.role_sets();
        if !sets.iter().any(|roles| *roles == listed) {
            let expected: Vec<String> = sets.iter().map(|r| r.join(", ")).collect();
            return bad(format!(
                "a {} bake has the textures {}, but the sidecar lists {}",
                self.layout.name(),
                expected.join(" or "),
                if listed.is_empty() {
                    "none".to_string()
                } else {
                    listed.join(", ")
                }
            ));
        }
        if let Some(t) = self
            .textures
            .iter()
            .find(|t| Path::new(&t.file).file_name() != Some(std::ffi::OsStr::new(&t.file)))
        {
            return bad(format!(
                "texture file name '{}' is not a plain file name",
                t.file
            ));
        }
        if self.layout == Layout::Lean {
            if self.storage_format().is_none() {
                return bad(format!(
                    "a LEAN pair in format '{}' (pairs are uncompressed)",
                    self.format.name()
                ));
            }
            let missing: Vec<&str> = [
                ("scale", self.scale.is_none()),
                ("max_supported_power", self.max_supported_power.is_none()),
                ("max_covariance_error", self.max_covariance_error.is_none()),
            ]
            .into_iter()
            .filter_map(|(name, absent)| absent.then_some(name))
            .collect();
            if !missing.is_empty() {
                return bad(format!(
                    "a LEAN pair's sidecar without {}",
                    missing.join(", ")
                ));
            }
        }
        Ok(())
    }
}

/// A sidecar as parsed, in its schema.
enum Read {
    Current(Sidecar),
    V1Layouts(v1::Layouts),
    V1Pair(v1::Pair),
}

impl Read {
    fn layout_version(&self) -> u32 {
        match self {
            Read::Current(s) => s.layout_version,
            Read::V1Layouts(s) => s.layout_version,
            Read::V1Pair(s) => s.layout_version,
        }
    }
}

fn read_text(path: &Path) -> Result<String> {
    let cannot = |e: std::io::Error| {
        Error::input("bad-sidecar", format!("cannot read the LEAN sidecar: {e}")).with_path(path)
    };
    let (mut file, len) = crate::io::open_regular(path).map_err(|e| match e {
        Error::WithPath { source, .. } => match *source {
            Error::Io(io) => cannot(io),
            other => Error::input(
                "bad-sidecar",
                format!("the LEAN sidecar is {}", other.message()),
            )
            .with_path(path),
        },
        other => other,
    })?;
    let too_large = |len: u64| {
        Error::input(
            "bad-sidecar",
            format!(
                "{len} bytes: not a LEAN sidecar (they are at most {} KiB)",
                MAX_SIDECAR_BYTES >> 10
            ),
        )
        .with_path(path)
    };
    if len > MAX_SIDECAR_BYTES {
        return Err(too_large(len));
    }
    // One byte past the ceiling tells a file that grew since its length was read.
    let bytes = crate::io::read_head(&mut file, MAX_SIDECAR_BYTES + 1).map_err(cannot)?;
    if bytes.len() as u64 > MAX_SIDECAR_BYTES {
        return Err(too_large(bytes.len() as u64));
    }
    String::from_utf8(bytes).map_err(|e| {
        Error::input("bad-sidecar", format!("not a LEAN sidecar: {e}")).with_path(path)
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
