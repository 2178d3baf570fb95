//! Sidecars of schema 1, which had no `sidecar_version` field: the LEAN pair's (fields
//! `lean1`, `lean2`, `integrity`; no `layout`) and the other layouts' (a `layout` field and a
//! texture list, as today). Both are read into the current [`Sidecar`]; nothing writes them.

use lean_core::layout::Layout;
use lean_core::mip::EdgeMode;
use lean_core::names::Named;
use lean_core::normal::YConvention;
use lean_core::storage::{StorageFormat, TextureFormat};
use lean_core::{Error, Result};
use serde::Deserialize;

use super::{Counts, InputInfo, Sidecar, TextureRecord};
use crate::digest::FileDigest;

/// The thesis pair's sidecar of schema 1.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct Pair {
    pub(super) layout_version: u32,
    generator: String,
    format: StorageFormat,
    scale: f32,
    input_y_convention: YConvention,
    base_variance_baked: Option<f64>,
    base_power_baked: Option<f64>,
    wrap: EdgeMode,
    z_min: f32,
    width: u32,
    height: u32,
    levels: u32,
    lean1: String,
    lean2: String,
    input: InputInfo,
    counts: Counts,
    max_supported_power: f64,
    max_covariance_error: f64,
    /// Absent in sidecars written before bake ids.
    #[serde(default)]
    integrity: Option<Integrity>,
    #[serde(default)]
    seal: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Integrity {
    bake_id: String,
    lean1: FileDigest,
    lean2: FileDigest,
}

impl Pair {
    /// The current model of this bake: the layout `lean` with roles lean1 and lean2, the
    /// digests and id from `integrity` (a pair without one, from before bake ids, cannot be
    /// tied to its textures and is refused as `unverifiable`).
    pub(super) fn into_current(self, path: &std::path::Path) -> Result<Sidecar> {
        let Some(integrity) = self.integrity else {
            return Err(Error::input(
                "unverifiable",
                "the sidecar has no bake id (written by a leanbake before bake ids): bake the pair again",
            )
            .with_path(path));
        };
        let texel = self.format.name().to_string();
        let record = |role: &str, file: String, digest: FileDigest| TextureRecord {
            role: role.to_string(),
            file,
            texel: texel.clone(),
            digest,
        };
        Ok(Sidecar {
            sidecar_version: 1,
            layout_version: self.layout_version,
            generator: self.generator,
            layout: Layout::Lean,
            format: self.format.into(),
            input_y_convention: self.input_y_convention,
            // The pair's textures were always stored Y-up.
            normal_y_convention: YConvention::YUp,
            wrap: self.wrap,
            z_min: self.z_min,
            width: self.width,
            height: self.height,
            levels: self.levels,
            scale: Some(self.scale),
            base_power_baked: self.base_power_baked,
            base_variance_baked: self.base_variance_baked,
            base_roughness: None,
            roughness_input: None,
            max_roughness_error: None,
            max_supported_power: Some(self.max_supported_power),
            max_covariance_error: Some(self.max_covariance_error),
            slope_offset: None,
            moment_offset: None,
            textures: vec![
                record("lean1", self.lean1, integrity.lean1),
                record("lean2", self.lean2, integrity.lean2),
            ],
            input: self.input,
            counts: self.counts,
            bake_id: integrity.bake_id,
            seal: self.seal,
        })
    }
}

/// Any other layout's sidecar of schema 1: the current fields but `sidecar_version`, with
/// the layout figures the pair's sidecar now shares (`scale`, `base_power_baked`) absent.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct Layouts {
    pub(super) layout_version: u32,
    generator: String,
    layout: Layout,
    format: TextureFormat,
    input_y_convention: YConvention,
    normal_y_convention: YConvention,
    wrap: EdgeMode,
    z_min: f32,
    width: u32,
    height: u32,
    levels: u32,
    #[serde(default)]
    base_roughness: Option<f32>,
    #[serde(default)]
    roughness_input: Option<InputInfo>,
    #[serde(default)]
    max_roughness_error: Option<f64>,
    #[serde(default)]
    base_variance_baked: Option<f64>,
    #[serde(default)]
    max_supported_power: Option<f64>,
    #[serde(default)]
    max_covariance_error: Option<f64>,
    #[serde(default)]
    slope_offset: Option<f64>,
    #[serde(default)]
    moment_offset: Option<f64>,
    textures: Vec<TextureRecord>,
    input: InputInfo,
    counts: Counts,
    bake_id: String,
    #[serde(default)]
    seal: Option<String>,
}

impl Layouts {
    pub(super) fn into_current(self, path: &std::path::Path) -> Result<Sidecar> {
        if self.layout == Layout::Lean {
            // Schema 1 wrote the pair in its own shape only.
            return Err(Error::input(
                "bad-sidecar",
                "a schema-1 sidecar with layout 'lean' (schema 1 wrote pairs without a layout field)",
            )
            .with_path(path));
        }
        Ok(Sidecar {
            sidecar_version: 1,
            layout_version: self.layout_version,
            generator: self.generator,
            layout: self.layout,
            format: self.format,
            input_y_convention: self.input_y_convention,
            normal_y_convention: self.normal_y_convention,
            wrap: self.wrap,
            z_min: self.z_min,
            width: self.width,
            height: self.height,
            levels: self.levels,
            scale: None,
            base_power_baked: None,
            base_variance_baked: self.base_variance_baked,
            base_roughness: self.base_roughness,
            roughness_input: self.roughness_input,
            max_roughness_error: self.max_roughness_error,
            max_supported_power: self.max_supported_power,
            max_covariance_error: self.max_covariance_error,
            slope_offset: self.slope_offset,
            moment_offset: self.moment_offset,
            textures: self.textures,
            input: self.input,
            counts: self.counts,
            bake_id: self.bake_id,
            seal: self.seal,
        })
    }
}
