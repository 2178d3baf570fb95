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
    /// [`seal`] of every other field: an edit of any of them (a reader unpacks with
    /// `scale`, `format`, `wrap`, ...) makes the bake `corrupt`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seal: Option<String>,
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
    /// [`seal`] of every other field, as in [`Sidecar::seal`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seal: Option<String>,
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
            s.check_seal(path)?;
            Ok(AnySidecar::Layout(s))
        }
    }
}

/// The most bytes a sidecar may have: the baker's are about 2 KiB, so anything near this is
/// not one (and is refused before it is read).
pub const MAX_SIDECAR_BYTES: u64 = 1 << 20;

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

/// The generator of sidecars written before seals: theirs verify without one.
pub const UNSEALED_GENERATOR: &str = "leanbake 0.1.0";

/// The seal of a sidecar's fields (given as JSON without the `seal` field): SHA-256 of their
/// canonical text (keys sorted at every depth, no white space, numbers as serde_json writes
/// them), the first 16 bytes in hex. The textures' digests and the bake id are among the
/// fields, so a sealed sidecar binds everything a reader unpacks with to the textures.
pub fn seal(fields: &serde_json::Value) -> String {
    use sha2::{Digest, Sha256};
    let mut text = String::new();
    canonical(fields, &mut text);
    let digest = Sha256::digest(format!("leanbake sidecar seal 1\n{text}").as_bytes());
    digest[..16].iter().map(|b| format!("{b:02x}")).collect()
}

fn canonical(v: &serde_json::Value, out: &mut String) {
    use serde_json::Value;
    match v {
        Value::Object(map) => {
            let mut keys: Vec<&String> = map.keys().collect();
            keys.sort();
            out.push('{');
            for (i, k) in keys.into_iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                out.push_str(&Value::String(k.clone()).to_string());
                out.push(':');
                canonical(&map[k], out);
            }
            out.push('}');
        }
        Value::Array(items) => {
            out.push('[');
            for (i, item) in items.iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                canonical(item, out);
            }
            out.push(']');
        }
        other => out.push_str(&other.to_string()),
    }
}

/// What both sidecar types share for sealing.
trait Sealable: Serialize + Clone {
    fn seal_field(&mut self) -> &mut Option<String>;
    fn seal_value(&self) -> Option<&str>;
    fn generator(&self) -> &str;

    /// The seal its other fields call for.
    fn expected_seal(&self) -> String {
        let mut unsealed = self.clone();
        *unsealed.seal_field() = None;
        // Through the text, as the file holds it: `to_value` would widen an f32 field to
        // the f64 it converts to, which the file's shortest f32 digits do not parse back to.
        let text = serde_json::to_string(&unsealed).expect("a sidecar serialises");
        seal(&serde_json::from_str(&text).expect("serde_json reads what it writes"))
    }

    /// `corrupt` where the seal does not match (a field was edited), or is missing from a
    /// sidecar of a generator that seals.
    fn check_seal(&self, path: &Path) -> Result<()> {
        let expected = self.expected_seal();
        match self.seal_value() {
            Some(s) if s == expected => Ok(()),
            Some(_) => Err(Error::input(
                "corrupt",
                "the sidecar was edited after its bake: its fields do not match its seal",
            )
            .with_path(path)),
            None if self.generator() == UNSEALED_GENERATOR => Ok(()),
            None => Err(Error::input(
                "corrupt",
                format!(
                    "the sidecar has no seal, but its generator ({}) writes one: it was edited",
                    self.generator()
                ),
            )
            .with_path(path)),
        }
    }
}

/// Both sidecar types hold `seal` and `generator` fields: one implementation serves them,
/// with the public `sealed` the bake calls.
macro_rules! sealable {
    ($($t:ty),*) => {$(
        impl Sealable for $t {
            fn seal_field(&mut self) -> &mut Option<String> {
                &mut self.seal
            }
            fn seal_value(&self) -> Option<&str> {
                self.seal.as_deref()
            }
            fn generator(&self) -> &str {
                &self.generator
            }
        }

        impl $t {
            /// This sidecar with its [`seal`] set (the last step before it is written).
            pub fn sealed(mut self) -> Self {
                self.seal = Some(self.expected_seal());
                self
            }
        }
    )*};
}

sealable!(Sidecar, LayoutSidecar);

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
        s.check_seal(path)?;
        Ok(s)
    }
}
